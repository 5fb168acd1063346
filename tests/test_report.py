"""The report: figures, tables, HTML/Markdown, provenance, determinism, bad inputs, index page,
runs logged in milliseconds."""

from __future__ import annotations

import hashlib
import html as html_lib
import json
import os
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import atbmw_tool
from atbmw_tool.cli.app import app
from atbmw_tool.errors import AtbmwError, DataError, SpecError
from atbmw_tool.io.logs import read_log, write_log
from atbmw_tool.options import ReportOptions
from atbmw_tool.reports.build import build_report, report_index
from atbmw_tool.reports.figures import envelope
from atbmw_tool.reports.tables import Table, csv_table, fmt, fmt_at, to_markdown
from atbmw_tool.simulation.metrics import alpha_I, alpha_II, nrte, tracking_metrics

from .conftest import PAPER

MODELS = PAPER / "models"
CONFIGS = PAPER / "configs"
PLANT_II = MODELS / "B_catII.yaml"
runner = CliRunner()
#: The start of an absolute POSIX path (a slash not preceded by a path character).
ABSOLUTE = re.compile(r"(?<![\w.~-])/(tmp|work|root|home|usr|var|opt|mnt)/")


def invoke(*args):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    return r


def simulate_inputs(dest: Path, *, duration: float = 20.0) -> dict:
    """Design a UIE-LQG, a plain LQG and a PID for B, and simulate them on B Category I/II.

    Returns paths: ``uie``, ``lqg``, ``pid`` (controller specs) and ``runs`` (the five logs:
    UIE-LQG on I and II, LQG on I and II, PID on I).
    """
    dest.mkdir(parents=True, exist_ok=True)
    cfg = PAPER / "configs" / "table_II_B.yaml"
    paths = {"uie": dest / "B.yaml", "lqg": dest / "B_lqg.yaml", "pid": dest / "pid.yaml"}
    invoke("design", MODELS / "B_catI.yaml", "--config", cfg, "-o", paths["uie"])
    invoke("design", MODELS / "B_catI.yaml", "--config", cfg, "--kind", "lqg", "-o", paths["lqg"])
    invoke("tune-pid", MODELS / "B_catI.yaml", "-o", paths["pid"])
    runs = []
    for key, cats in (("uie", ("I", "II")), ("lqg", ("I", "II")), ("pid", ("I",))):
        for cat in cats:
            out = dest / f"{key}_cat{cat}.parquet"
            invoke("simulate", paths[key], "--plant", MODELS / f"B_cat{cat}.yaml", "-r", "high-lift",
                   "--actuator", "B", "--duration", duration, "-o", out)
            runs.append(out)
    paths["runs"] = runs
    return paths


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    return simulate_inputs(tmp_path_factory.mktemp("inputs"))


def _build(inputs, out: Path, **options):
    """The report of the shared inputs, the three controllers on B Cat II; ``options`` are
    ReportOptions fields."""
    return build_report(inputs["runs"], out, controllers=[inputs["uie"], inputs["lqg"], inputs["pid"]],
                        plant=PLANT_II, options=ReportOptions(**{"jobs": 2, **options}),
                        command="atbmw report runs -o out")


@pytest.fixture(scope="module")
def report(inputs, tmp_path_factory):
    return _build(inputs, tmp_path_factory.mktemp("report") / "out")


class _Imgs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.srcs, self.tags = [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        if tag == "img":
            self.srcs.append(dict(attrs)["src"])


def _imgs(html_text: str) -> _Imgs:
    p = _Imgs()
    p.feed(html_text)
    return p


def _md_table(md: str, first_header: str) -> list[list[str]]:
    """Rows (cells stripped) of the Markdown table whose first header cell is ``first_header``."""
    lines = md.splitlines()
    for i, line in enumerate(lines):
        if line.startswith(f"| {first_header} |"):
            head = [c.strip() for c in line.strip("|").split(" | ")]
            rows = []
            for row in lines[i + 2:]:
                if not row.startswith("|"):
                    break
                rows.append([c.strip().strip("`") for c in row.strip().strip("|").split(" | ")])
            return [head] + rows
    raise AssertionError(f"no table starting with {first_header!r}")


# ----------------------------------------------------------------- figures

EXPECTED_COUNTS = {"overview": 1, "tracking": 1, "rtd": 1, "uie": 1, "u": 1, "loop": 3,
                   "small_gain": 1, "step": 1, "wind_tunnel": 0, "sweep": 0}
#: The runs' names in the report: controller (its file stem: the specs have no name) and plant.
NAMES = ["B \u00b7 B Cat I", "B \u00b7 B Cat II", "B_lqg \u00b7 B Cat I", "B_lqg \u00b7 B Cat II",
         "pid \u00b7 B Cat I"]


def test_every_expected_figure_is_written(report):
    counts = {k: len(v) for k, v in report.figures_by_kind.items()}
    assert counts == EXPECTED_COUNTS
    assert len(report.figures) == sum(EXPECTED_COUNTS.values())
    assert all(p.parent.name == "figures" and p.parent.parent == report.html.parent
               for p in report.figures)


def test_figures_are_nontrivial_pngs(report):
    import matplotlib.image as mpimg

    for p in report.figures:
        data = p.read_bytes()
        assert len(data) > 5_000, p
        assert data[:8] == b"\x89PNG\r\n\x1a\n", p
        img = mpimg.imread(p)
        rgb = np.round(img[..., :3] * 255).astype(np.uint32)
        colours = np.unique((rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2])
        assert colours.size > 2, p
        # No software tag: the file does not change with the build environment's text chunks.
        assert b"Software" not in data, p


def test_html_links_every_figure_and_loads_nothing_from_the_network(report):
    text = report.html.read_text()
    parsed = _imgs(text)
    rel = sorted(p.relative_to(report.html.parent).as_posix() for p in report.figures)
    assert sorted(parsed.srcs) == rel
    for src in parsed.srcs:
        assert (report.html.parent / src).is_file()
    assert "<style>" in text and "script" not in parsed.tags and "link" not in parsed.tags
    assert "http://" not in text and "https://" not in text and "//" not in "".join(parsed.srcs)
    assert 'http-equiv="Content-Security-Policy"' in text


def test_markdown_links_every_figure(report):
    md = report.markdown.read_text()
    for p in report.figures:
        assert f"](figures/{p.name})" in md


# ----------------------------------------------------------------- tables

def test_nrte_table_equals_independent_metric(report, inputs):
    md = report.markdown.read_text()
    for key, label in (("uie", "B"), ("lqg", "B_lqg")):
        log_I = read_log(inputs["runs"][0 if key == "uie" else 2])
        log_II = read_log(inputs["runs"][1 if key == "uie" else 3])
        y1, y2, r = log_I.columns["y"], log_II.columns["y"], log_I.columns["r"]
        value = nrte(y1, y2, r)
        pair = next(p for p in report.pairs if p.controller == label)
        assert (pair.group1, pair.group2) == (f"{label} \u00b7 B Cat I", f"{label} \u00b7 B Cat II")
        assert pair.nrte_percent == value and pair.actuator == "B"
        assert pair.alpha_I == alpha_I(y1, r) and pair.alpha_II == alpha_II(y2, y1)
        assert f"| {label} | high-lift | B Cat I | B Cat II |" in md.replace("\\_", "_")
        assert f"| {value:.4g} | mm |" in md
    uie = next(p for p in report.pairs if p.controller == "B")
    lqg = next(p for p in report.pairs if p.controller == "B_lqg")
    # The point of the paper: the UIE makes the loop far less sensitive to the mismatch.
    assert uie.nrte_percent < lqg.nrte_percent


def test_run_table_equals_tracking_metrics(report, inputs):
    assert [r.run for r in report.runs] == NAMES
    for row, path in zip(report.runs, inputs["runs"]):
        log = read_log(path)
        m = tracking_metrics(log.columns["t"], log.columns["y"], log.columns["r"])
        assert (row.rms_error, row.max_error, row.iae) == (m.rms_error, m.max_error, m.iae)
        assert row.unit == "mm" and row.actuator == "B"
    table = _md_table(report.markdown.read_text(), "controller")
    assert table[0][:2] == ["controller", "plant"]
    assert table[1][table[0].index("RMS error")] == f"{report.runs[0].rms_error:.4g}"


def test_group_1_is_the_nominal_plant_run(report):
    roles = {r.run: r.role for r in report.runs}
    assert roles["B \u00b7 B Cat I"].startswith("Group 1")
    assert roles["B \u00b7 B Cat II"].startswith("Group 2")
    assert roles["pid \u00b7 B Cat I"] == "unpaired"
    assert all("nominal model" in p.rule for p in report.pairs)


def test_group_1_by_file_name_without_controllers_and_in_any_order(inputs, tmp_path):
    runs = list(reversed(inputs["runs"]))
    res = build_report(runs, tmp_path / "out")
    assert {(p.group1, p.group2) for p in res.pairs} == {
        ("B \u00b7 B Cat I", "B \u00b7 B Cat II"), ("B_lqg \u00b7 B Cat I", "B_lqg \u00b7 B Cat II")}
    assert all(p.rule == "plant file named *catI*" for p in res.pairs)
    assert res.controllers == () and res.figures_by_kind["loop"] == ()


def test_margins_table_matches_the_numerics(report, inputs):
    ctrl = atbmw_tool.load(inputs["uie"])
    plant = atbmw_tool.load(PLANT_II)
    m = atbmw_tool.margins(ctrl, plant)  # the report's table: the sampled loop check judges
    assert m.domain == "sampled"
    from atbmw_tool.analysis.robustness import check_robustness

    rob = check_robustness(ctrl, plant)
    row = next(r for r in report.controllers if r.controller == "B")
    assert row.margins.domain == "sampled" and row.margins.dt == ctrl.dt
    assert row.margins.phase_margin == m.phase_margin and row.margins.Ms == m.Ms
    assert row.margins.gain_margin_db == m.gain_margin_db and row.margins.stable
    assert row.robustness.margin == rob.margin and row.robustness.binding == rob.binding
    pid = next(r for r in report.controllers if r.kind == "pid")
    assert pid.robustness is None
    md = report.markdown.read_text()
    assert f"{m.phase_margin:.2f} deg @ {m.gain_crossover_frequency:.4g} rad/s" in md
    assert (f"{m.downward_gain_margin_db:.2f} dB @ {m.downward_gain_margin_frequency:.4g} "
            "rad/s") in md
    # B Cat II is open-loop unstable: every loop gets its Nyquist count, Z = 0 for a stable loop.
    assert all(r.nyquist.open_loop_rhp_poles == 1 and r.nyquist.closed_loop_rhp_poles == 0
               and r.margins.stable for r in report.controllers)


def test_provenance_block(report, inputs):
    md = report.markdown.read_text()
    for p in [*inputs["runs"], inputs["uie"], inputs["lqg"], inputs["pid"], PLANT_II]:
        assert hashlib.sha256(Path(p).read_bytes()).hexdigest() in md, p
    meta = read_log(inputs["runs"][0]).metadata
    assert meta["controller"]["sha256"] in md and meta["plant"]["sha256"] in md
    assert f"atbmw\\_tool {atbmw_tool.__version__}" in md
    deps = _md_table(md, "package")
    assert ["numpy", meta["provenance"]["dependencies"]["numpy"], "all runs"] in deps
    assert "atbmw report runs -o out" in md


def test_file_names_appear_only_in_the_appendix_and_relative(report, inputs):
    md = report.markdown.read_text()
    html = report.html.read_text()
    body, appendix = md.split("## Appendix: provenance")
    for p in [*inputs["runs"], inputs["uie"], inputs["pid"]]:
        assert Path(p).name not in body.replace("\\_", "_"), p
        assert Path(p).name in appendix.replace("\\_", "_"), p
    out = report.html.parent
    assert Path(os.path.relpath(inputs["runs"][0], out)).as_posix() in appendix.replace("\\_", "_")
    for text in (md, html):
        # No absolute path: every "/..." of a path is preceded by a relative part (..).
        assert not ABSOLUTE.search(text), ABSOLUTE.search(text)


def test_the_page_reads_top_down(report):
    html = report.html.read_text()
    order = [html.index(x) for x in ('id="summary"', 'id="contents"', "<img ",
                                     'id="actuator-b"', 'id="provenance"')]
    assert order == sorted(order)
    toc = re.findall(r'<a href="#([^"]+)"', html)
    ids = set(re.findall(r' id="([^"]+)"', html))
    assert toc and set(toc) <= ids
    assert {"actuator-b-tracking", "actuator-b-margins", "actuator-b-robustness",
            "actuator-b-steps"} <= set(toc)


def test_summary_row_per_controller_and_gates(inputs, tmp_path):
    res = _build(inputs, tmp_path / "out", specs=["nrte<=6", "phase_margin>=30", "lqg: nrte<=6"],
                 labels=["B.yaml=UIE-LQG (ours)"])
    by = {r.controller: r for r in res.summary}
    assert list(by) == ["UIE-LQG (ours)", "B_lqg", "pid"]
    uie = by["UIE-LQG (ours)"]
    pair = next(p for p in res.pairs if p.controller == "UIE-LQG (ours)")
    assert uie.metrics["nrte"] == pair.nrte_percent and uie.verdict == "pass"
    # A gate naming its kind judges the LQG (and fails it); unqualified gates judge the UIE-LQG.
    assert by["B_lqg"].verdict == "FAIL" and "nrte" in by["B_lqg"].failed[0]
    # No gate names the PID: a baseline, shown with its ratio to the UIE-LQG (RMS error: it was
    # run on Cat I only, so it has no NRTE).
    pid = by["pid"]
    assert pid.metrics["nrte"] is None and pid.failed == ()
    ratio = pid.metrics["rms_error"] / uie.metrics["rms_error"]
    assert pid.verdict == f"baseline: RMS error {ratio:.3g}x the UIE-LQG's"
    md = res.markdown.read_text()
    assert "Gates (--spec): nrte&lt;=6, phase_margin&gt;=30, lqg: nrte&lt;=6." in res.html.read_text()
    assert r"| RMS e, Group 1 \[mm\] | max \|u\| \[V\] |" in md  # units in the headers
    assert md.index("## Summary") < md.index("![")


def test_bad_gates_and_labels_are_refused_before_writing(inputs, tmp_path):
    with pytest.raises(DataError, match="--spec: 'nrte=6': expected METRIC OP NUMBER"):
        _build(inputs, tmp_path / "o1", specs=["nrte=6"])
    with pytest.raises(DataError, match="--label: 'B.yaml': expected KEY=TEXT"):
        _build(inputs, tmp_path / "o2", labels=["B.yaml"])
    with pytest.raises(DataError, match="no controller of the report"):
        _build(inputs, tmp_path / "o3", labels=["nope.yaml=X"])
    assert not any((tmp_path / f"o{i}").exists() for i in (1, 2, 3))


def test_two_controllers_with_one_name_are_told_apart(inputs, tmp_path):
    res = _build(inputs, tmp_path / "out", labels=["B.yaml=Ours", "B_lqg.yaml=Ours"])
    labels = {r.controller for r in res.summary}
    assert labels == {"Ours [B]", "Ours [B_lqg]", "pid"}


def test_self_contained_embeds_every_figure(inputs, tmp_path):
    res = _build(inputs, tmp_path / "out", self_contained=True)
    srcs = _imgs(res.html.read_text()).srcs
    assert len(srcs) == len(res.figures) and all(s.startswith("data:image/png;base64,") for s in srcs)
    import base64

    first = base64.b64decode(srcs[0].split(",", 1)[1])
    assert first == res.figures[0].read_bytes()


# ----------------------------------------------------------------- determinism

@pytest.fixture(scope="module")
def again(inputs, tmp_path_factory):
    return _build(inputs, tmp_path_factory.mktemp("again") / "out")


def test_two_builds_are_byte_identical(report, again):
    assert again.markdown.read_bytes() == report.markdown.read_bytes()
    assert again.html.read_bytes() == report.html.read_bytes()
    assert [p.name for p in again.figures] == [p.name for p in report.figures]
    for a, b in zip(report.figures, again.figures):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_rebuilding_in_place_gives_the_same_files(inputs, again):
    out = again.html.parent
    md, html = again.markdown.read_bytes(), again.html.read_bytes()
    second = _build(inputs, out)
    assert second.markdown.read_bytes() == md and second.html.read_bytes() == html
    assert not [p for p in out.rglob(".*")]  # no temporary files left behind


# ----------------------------------------------------------------- pairing edge cases

def test_runs_on_different_time_grids_are_not_paired(inputs, tmp_path):
    log = read_log(inputs["runs"][1])
    short = tmp_path / "uie_catII_short.parquet"
    write_log(short, {k: v[: v.size // 2] for k, v in log.columns.items()}, units=log.units,
              metadata={k: v for k, v in log.metadata.items() if k != "units"})
    res = build_report([inputs["runs"][0], short], tmp_path / "out")
    assert res.pairs == () and any("different time grids" in n for n in res.notes)
    assert "B \u00b7 B Cat I: " not in res.notes  # runs are named, not their files
    assert "uie_catII_short" not in " ".join(res.notes)
    assert "different time grids" in res.markdown.read_text()
    assert res.figures_by_kind["rtd"] == ()
    # The UIE estimate is still shown for both runs (unpaired).
    assert len(res.figures_by_kind["uie"]) == 1


def test_csv_log_without_metadata(tmp_path):
    t = np.linspace(0, 1, 101)
    p = tmp_path / "bench.csv"
    rows = "\n".join(f"{a},{np.sin(a)},{np.sin(a) * 0.98},{0.1 * a}" for a in t)
    p.write_text("t [s],r [mm],y [mm],u [V]\n" + rows + "\n")
    res = build_report([p], tmp_path / "out")
    assert res.runs[0].unit == "mm" and res.pairs == ()
    assert res.runs[0].controller == "unknown controller"
    assert len(res.figures_by_kind["tracking"]) == 1 and res.figures_by_kind["uie"] == ()


# ----------------------------------------------------------------- bad inputs

def _columns(n=50):
    t = np.arange(n) * 0.01
    return {"t": t, "r": np.ones(n), "y": np.ones(n) * 0.9, "u": np.zeros(n)}


@pytest.mark.parametrize("drop", ["t", "r", "y", "u"])
def test_log_missing_a_column_names_file_and_column(tmp_path, drop):
    cols = _columns()
    del cols[drop]
    p = write_log(tmp_path / "ident.parquet", cols)
    with pytest.raises(DataError) as exc:
        build_report([p], tmp_path / "out")
    line = exc.value.one_line()
    assert str(p) in line and f"column '{drop}'" in line and "not a simulation log" in line
    assert not (tmp_path / "out").exists()  # nothing is created for bad inputs


def test_nan_in_log_is_a_data_error(tmp_path):
    cols = _columns()
    cols["y"][7] = np.nan
    p = write_log(tmp_path / "nan.parquet", cols)
    with pytest.raises(DataError, match="row 7"):
        build_report([p], tmp_path / "out")


@pytest.mark.parametrize("name, content", [("run.parquet", b"not parquet at all"),
                                           ("run.yaml", b"kind: state_space\n"),
                                           ("empty.csv", b""),
                                           ("text.csv", b"t,r,y,u\n0,1,a,0\n")])
def test_unreadable_logs_raise_data_error(tmp_path, name, content):
    p = tmp_path / name
    p.write_bytes(content)
    with pytest.raises(DataError) as exc:
        build_report([p], tmp_path / "out")
    assert str(p) in exc.value.one_line()


def test_missing_log_file(tmp_path):
    with pytest.raises(DataError, match="not found"):
        build_report([tmp_path / "nope.parquet"], tmp_path / "out")


def test_out_dir_parent_missing(inputs, tmp_path):
    out = tmp_path / "no" / "such" / "dir"
    with pytest.raises(DataError) as exc:
        build_report(inputs["runs"][:1], out)
    line = exc.value.one_line()
    assert "does not exist" in line and "\n" not in line
    assert not (tmp_path / "no").exists()


def test_out_dir_is_a_file(inputs, tmp_path):
    out = tmp_path / "file"
    out.write_text("x")
    with pytest.raises(DataError, match="not a directory"):
        build_report(inputs["runs"][:1], out)


def test_out_dir_is_created(inputs, tmp_path):
    res = build_report(inputs["runs"][:1], tmp_path / "new")
    assert res.markdown.is_file() and (tmp_path / "new" / "figures").is_dir()


def test_bad_controller_and_plant_specs(inputs, tmp_path):
    with pytest.raises(SpecError, match="expected"):
        build_report([], tmp_path / "o1", controllers=[MODELS / "B_catI.yaml"], plant=PLANT_II)
    with pytest.raises(SpecError, match="expected"):
        build_report([], tmp_path / "o2", controllers=[inputs["uie"]], plant=inputs["pid"])
    with pytest.raises(AtbmwError):
        build_report([], tmp_path / "o3", controllers=[tmp_path / "missing.yaml"], plant=PLANT_II)


def test_nothing_to_report_and_duplicates(inputs, tmp_path):
    with pytest.raises(DataError, match="nothing to report"):
        build_report([], tmp_path / "out")
    with pytest.raises(DataError, match="given twice"):
        build_report([inputs["runs"][0], inputs["runs"][0]], tmp_path / "out")


def test_controllers_without_plant_only_note_it(inputs, tmp_path):
    res = build_report([], tmp_path / "out", controllers=[inputs["uie"]])
    assert res.controllers == () and "without --plant, so no loop is analysed" in \
        res.markdown.read_text()


def test_report_modules_do_not_import_matplotlib():
    code = ("import sys, atbmw_tool.reports.build, atbmw_tool.reports.html, "
            "atbmw_tool.reports.tables, atbmw_tool.reports.figures; "
            "print(any(m.startswith('matplotlib') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# ----------------------------------------------------------------- helpers

def test_fmt_and_markdown_escaping():
    assert fmt(float("nan")) == "n/a" and fmt(None) == "n/a"
    assert fmt(float("inf")) == "inf" and fmt(-float("inf")) == "-inf"
    assert fmt(-1e-9, ".2f") == "0.00" and fmt(True) == "yes"
    assert fmt_at(3.14159, 2.0, ".2f", "deg") == "3.14 deg @ 2 rad/s"
    assert fmt_at(float("inf"), float("nan"), ".2f", "dB") == "inf dB"
    md = to_markdown([Table(headers=("a|b", "c"), rows=(("x|y", "p_q"),), code_columns=frozenset({1}))])
    assert "a\\|b" in md and "x\\|y" in md and "`p_q`" in md
    with pytest.raises(ValueError):
        Table(headers=("a",), rows=(("1", "2"),))


def test_envelope_keeps_extremes():
    x = np.arange(1_000_000, dtype=float)
    y = np.sin(x / 5e4)
    y[123_457] = 9.0
    y[876_543] = -9.0
    xe, ye = envelope(x, y, max_points=2_000)
    assert xe.size <= 2_100 and ye.max() == 9.0 and ye.min() == -9.0
    assert xe[0] == 0 and xe[-1] == x[-1] and np.all(np.diff(xe) > 0)


# ----------------------------------------------------------------- index page

def test_report_index(tmp_path, report):
    root = tmp_path / "paper"
    (root / "sub").mkdir(parents=True)
    (root / "table_IV.csv").write_text("controller,B [%]\nUIE-LQG,1.09\n")
    (root / "table_IV.md").write_text("# Table IV: NRTE of Category I designs\n\n| a |\n|---|\n\n"
                                      "- Gate: UIE-LQG <= 6 %.\n")
    (root / "table_IV.gates.json").write_text(json.dumps([{"value": 1.09, "reference": 6.0,
                                                           "mode": "at_most", "tolerance": 0}]))
    (root / "table_II.csv").write_text("actuator,gain,value\nB,K_x[1],18.71\nB,<script>,1\n")
    (root / "table_II.md").write_text("| a |\n|---|\n| 1 |\n")
    (root / "robustness_table_II.csv").write_text("a\n1\n")
    (root / "table_I_identified.csv").write_text("a\n1\n")
    (root / "sub" / "b.csv").write_text("x\n1\n")
    (root / "sub" / "fig a.png").write_bytes(report.figures[0].read_bytes())
    (root / ".hidden.csv").write_text("h\n1\n")
    import shutil

    shutil.copytree(report.html.parent, root / "report_B")
    out = report_index(root)
    assert out == root / "index.html"
    text = out.read_text()
    assert "<td>&lt;script&gt;</td>" in text and "<script" not in text
    assert "18.71" in text and ".hidden" not in text
    assert 'href="sub/fig%20a.png"' in text and 'src="sub/fig%20a.png"' in text
    assert 'href="report_B/report.html"' in text and 'href="table_II.md"' in text
    # The paper's order (I ... VIII), then the project's own tables, then the rest.
    hrefs = [line.split('"')[1] for line in text.splitlines() if line.startswith("<h3><a href=")]
    assert hrefs == ["table_I_identified.csv", "table_II.csv", "table_IV.csv",
                     "robustness_table_II.csv", "sub/b.csv"]
    assert "Table IV: NRTE of Category I designs</a>" in text
    assert "Gate: UIE-LQG &lt;= 6 %. (1 of 1 gates hold)" in text
    # Figures are captioned by what they show (the report's captions), not by their paths.
    caption = json.loads((report.html.parent / "figures" / "captions.json").read_text())
    name = report.figures[0].name
    assert f"<figcaption>{html_lib.escape(caption[name], quote=True)}</figcaption>" in text
    assert f"<figcaption>report_B/figures/{name}</figcaption>" not in text
    assert "http://" not in text and "https://" not in text
    first = out.read_bytes()
    assert report_index(root).read_bytes() == first  # its own index.html is not listed


def test_report_index_bad_dir(tmp_path):
    with pytest.raises(DataError, match="not an existing directory"):
        report_index(tmp_path / "missing")
    f = tmp_path / "f"
    f.write_text("")
    with pytest.raises(DataError, match="not a directory"):
        report_index(f)


def test_csv_table_limits(tmp_path):
    p = tmp_path / "big.csv"
    p.write_text("a,b\n" + "".join(f"{i},{i * 2}\n" for i in range(300)))
    t = csv_table(p, max_rows=10)
    assert len(t.rows) == 10 and "290 more rows" in t.caption and t.numeric_columns == {0, 1}
    bad = tmp_path / "bad.csv"
    bad.write_bytes(b"\xff\xfe\x00a")
    with pytest.raises(DataError):
        csv_table(bad)


def test_metadata_is_plain_json(report):
    # The result is plain data: usable from a notebook or serialized by a CLI.
    from dataclasses import asdict

    json.dumps([asdict(r) for r in (*report.runs, *report.pairs)]
               + [r.as_dict() for r in report.controllers])


def test_plant_in_other_units_is_refused_before_writing(inputs, tmp_path):
    plant = tmp_path / "B_catII_m.yaml"
    plant.write_text(PLANT_II.read_text().replace("unit: mm", "unit: m"))
    with pytest.raises(SpecError, match="plant units") as exc:
        build_report(inputs["runs"][:1], tmp_path / "out", controllers=[inputs["uie"]], plant=plant)
    assert str(plant) in exc.value.one_line()
    assert not (tmp_path / "out").exists()


def test_small_gain_on_the_nominal_plant_draws_without_mismatch(inputs, tmp_path):
    # On its own nominal model M(jw) = 0 everywhere: nothing to draw on a log axis, no crash.
    res = build_report([], tmp_path / "out", controllers=[inputs["uie"]], plant=MODELS / "B_catI.yaml")
    (fig,) = res.figures_by_kind["small_gain"]
    assert fig.stat().st_size > 5_000
    assert res.controllers[0].robustness.small_gain_holds


# ----------------------------------------------------------------- step metrics

def test_step_metrics_section_for_runs_with_steps(inputs, tmp_path):
    """A step run gets stepinfo's numbers in the report (its actuator's section)."""
    from atbmw_tool.simulation.step_metrics import stepinfo

    step_run = tmp_path / "uie_step.parquet"
    invoke("simulate", inputs["uie"], "--plant", PLANT_II, "-r", "step:5:0.5", "--duration", 3,
           "--actuator", "B", "-o", step_run)
    res = build_report(inputs["runs"] + [step_run], tmp_path / "out", controllers=[inputs["uie"]],
                       plant=PLANT_II)
    log = read_log(step_run)
    expected = stepinfo(log.column("t"), log.column("y"), log.column("r"))
    assert [label for label, _ in res.steps] == ["B \u00b7 B Cat II"] * len(expected)
    got = res.steps[0][1]
    assert got.rise_time == pytest.approx(expected[0].rise_time, rel=1e-12)
    assert got.step_time == pytest.approx(0.5, abs=1e-3) and got.r_after == 5.0
    assert 0 < got.rise_time < 1 and abs(got.steady_state_error) < 0.05
    md = res.markdown.read_text()
    assert "### Actuator B: step response" in md
    rows = _md_table(md[md.index("### Actuator B: step response"):], "controller")
    assert rows[0][4].replace("\\", "") == "rise time [s]" and rows[1][2] == "run"
    assert rows[1][4] == f"{got.rise_time:.4g}" and rows[1][6] == f"{got.overshoot:.4g}"


def test_without_steps_the_sampled_loop_is_stepped(report, inputs):
    """The high-lift runs have no step: the report steps each analysed loop as simulate runs it."""
    from atbmw_tool.analysis.step_response import sampled_step, step_horizon
    from atbmw_tool.simulation.engine import simulate
    from atbmw_tool.simulation.step_metrics import stepinfo

    assert [label for label, _ in report.steps] == ["B \u00b7 B Cat II", "B_lqg \u00b7 B Cat II",
                                                    "pid \u00b7 B Cat II"]
    ctrl, plant = atbmw_tool.load(inputs["uie"]), atbmw_tool.load(PLANT_II)
    m = atbmw_tool.margins(ctrl, plant)  # the report's loop margins: the sampled loop
    step = sampled_step(ctrl, plant, t_end=step_horizon(m.bandwidth, m.gain_crossover_frequency))
    run = simulate(ctrl, plant, step.t, step.r)  # the engine, independently
    np.testing.assert_allclose(step.y, run.y, rtol=0, atol=1e-12)
    expected = stepinfo(run.t, run.y, run.r)[0]
    assert report.steps[0][1].settling_time == pytest.approx(expected.settling_time, rel=1e-9)
    assert "sampled loop" in report.markdown.read_text()


def test_identification_section(tmp_path):
    """Identified models: their parameters with standard deviations and fit, from their specs."""
    t = np.arange(0, 4.0, 1e-3)
    u = np.sign(np.sin(7 * t))
    write_log(tmp_path / "ident.parquet", {"t": t, "u": u, "y": np.cumsum(u) * 1e-3},
              units={"t": "s", "u": "V", "y": "mm"})
    invoke("identify", tmp_path / "ident.parquet", "-q", "-o", tmp_path / "m.yaml")
    from atbmw_tool.io.convert import load_spec

    _, spec = load_spec(tmp_path / "m.yaml")
    ident = spec.identification
    res = build_report([], tmp_path / "out", options=ReportOptions(identified=[tmp_path / "m.yaml"]))
    md = res.markdown.read_text()
    assert "## Identification" in md and res.figures == ()
    rows = _md_table(md[md.index("## Identification"):], "model")
    a22 = ident["parameters"]["a22"]
    assert f"a22 = {a22['value']:.5g} \u00b1 {a22['std']:.2g}" in rows[1][2].replace("\\", "")
    assert rows[1][3] == f"{ident['fit_percent']['estimation']['simulation']:.4g}"
    with pytest.raises(DataError, match="records no identification"):
        build_report([], tmp_path / "o2", options=ReportOptions(identified=[MODELS / "B_catI.yaml"]))


# ----------------------------------------------------------------- a run logged in ms

ok = invoke  # this module's invoke already asserts exit code 0


def test_report_reads_a_run_logged_in_ms(designs, tmp_path):
    from atbmw_tool.reports.runs import load_run

    ok("simulate", designs / "uie.yaml", "-p", MODELS / "B_catII.yaml", "-r", "step", "--duration",
       "1", "-o", tmp_path / "s.parquet")
    log = read_log(tmp_path / "s.parquet")
    cols = dict(log.columns)
    cols["t"] = np.arange(log.n_rows, dtype=float)  # integer milliseconds
    units = {**log.units, "t": "ms"}
    write_log(tmp_path / "ms.csv", cols, units=units,
              metadata={k: v for k, v in log.metadata.items() if k != "units"})
    run = load_run(tmp_path / "ms.csv")
    assert run.units["t"] == "s"
    np.testing.assert_allclose(run.t, log.column("t"), rtol=0, atol=1e-12)  # k/1000 vs k*0.001


def test_the_appendix_gives_paths_relative_to_the_report(inputs, tmp_path, monkeypatch):
    import os
    import shutil

    from atbmw_tool.reports.provenance import relative_command

    work = tmp_path / "work"
    (work / "runs").mkdir(parents=True)
    for p in inputs["runs"][:1]:
        shutil.copy(p, work / "runs" / Path(p).name)
    (work / "out").mkdir()
    monkeypatch.chdir(work)
    name = Path(inputs["runs"][0]).name
    res = build_report([Path("runs") / name], Path("out") / "rep", options=ReportOptions(jobs=1))
    md = res.markdown.read_text()
    given = [line for line in md.splitlines() if line.startswith("| run |")]
    assert given and f"`../../runs/{name}`" in given[0], given  # from out/rep to runs/
    assert os.path.exists(Path("out") / "rep" / f"../../runs/{name}")
    cmd = relative_command(f"atbmw report runs/{name} -o out/rep", Path("out") / "rep")
    assert cmd == f"atbmw report ../../runs/{name} -o ."  # the report directory itself
