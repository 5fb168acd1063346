"""The report's wing section: a wing run's profile, animation, strut tracking and table, the
--actuator mapping onto the per-actuator section, the coupling study, and the bad inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.io.logs import read_log
from atbmw_tool.options import ReportOptions
from atbmw_tool.reports.build import build_report
from atbmw_tool.reports.tables import fmt
from atbmw_tool.reports.wing_section import N_FRAMES, shape_instants

from .conftest import ROOT, design_table_ii

PROTOTYPE = ROOT / "configs" / "wing" / "prototype.yaml"
STRUTS = "BLMNO"
runner = CliRunner()


def invoke(*args, ok: bool = True):
    r = runner.invoke(app, [str(a) for a in args])
    if ok:
        assert r.exit_code == 0, r.output
    return r


def _wing_copy(path):
    """The prototype wing written to ``path``, its actuator models by absolute path."""
    path.write_text(PROTOTYPE.read_text().replace("../../datasets/", f"{ROOT}/datasets/"))
    return path


def _controllers(d):
    return [a for s in STRUTS for a in ("-c", f"{s}={d / f'{s}.yaml'}")]


# Building the wing report (five designs, a run, a small study, the figures and the GIF) costs
# about 6 CPU-s: the tests that read it run in the slow suite, with the tutorial's report.
needs_the_report = pytest.mark.slow


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """Five UIE-LQGs, a 3 s wing run (B saturating on +-3 V), a small coupling study with
    draws, and the report of both (built through the API, one drawing process)."""
    d = design_table_ii(tmp_path_factory.mktemp("wing_report"))
    wing = PROTOTYPE
    run = d / "wing_run.parquet"
    invoke("wing", "simulate", wing, *_controllers(d), "-r", "B=step:4:0.5", "-r", "L=step:2:1",
           "-r", "M=high-lift", "--u-limits", "B=-3:3", "--duration", "3", "-o", run)
    study = d / "study"
    invoke("wing", "sweep", wing, "--set", f"II={d}", "-r", "B=step:2:0.5", "-r", "L=step:2:0.5",
           "--duration", "2", "--alpha-max", "2", "--alphas", "3", "--perturb", "10", "--draws",
           "2", "--seed", "1", "--workers", "1", "-o", study)
    res = build_report([run], d / "rep", options=ReportOptions(wing_sweep=study, jobs=1))
    return {"dir": d, "wing": wing, "run": run, "study": study, "res": res,
            "log": read_log(run), "md": (d / "rep" / "report.md").read_text()}


def _md_rows(md: str, first_header: str) -> list[list[str]]:
    """The body rows of the Markdown table whose header starts with ``| first_header |``."""
    lines = md.splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith(f"| {first_header} |"))
    rows = []
    for line in lines[k + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip().replace("\\", "") for c in line.strip("|").split(" | ")])
    return rows


@needs_the_report
def test_the_strut_table_is_numpy_on_the_log_columns(made):
    log, res = made["log"], made["res"]
    rows = {r[0]: r for r in _md_rows(made["md"], "strut")}
    wing_rows = {m.actuator: m for m in res.runs if m.role == "wing strut"}
    assert sorted(wing_rows) == sorted(rows) == sorted(STRUTS)
    lims = log.metadata["options"]["u_limits"]
    for j, s in enumerate(STRUTS):
        e = log.column(f"{s}.y") - log.column(f"{s}.r")
        u = log.column(f"{s}.u")
        rms, emax = np.sqrt(np.mean(e * e)), np.max(np.abs(e))
        assert wing_rows[s].rms_error == pytest.approx(rms, rel=1e-12, abs=0)
        assert wing_rows[s].max_error == pytest.approx(emax, rel=1e-12, abs=0)
        sat = np.mean((u <= lims[j][0]) | (u >= lims[j][1]))
        assert rows[s][3:6] == [fmt(rms, ".4g"), fmt(emax, ".4g"), fmt(np.max(np.abs(u)), ".4g")]
        assert rows[s][7] == fmt(100 * sat, ".3g")
    assert lims[0] == [-3.0, 3.0] and float(rows["B"][7]) > 0  # B saturates on its +-3 V
    assert rows["O"][7] == "0"  # O holds r = 0


@needs_the_report
def test_the_figures_are_a_profile_an_animation_the_tracking_and_the_study(made):
    figs = {p.name: p for p in made["res"].figures_by_kind["wing"]}
    assert sorted(figs) == ["wing_animation_wing_run.gif", "wing_coupling_nrte.png",
                            "wing_profile_wing_run.png", "wing_tracking_wing_run.png"]
    for name, p in figs.items():
        with Image.open(p) as im:
            assert im.format == ("GIF" if name.endswith(".gif") else "PNG")
            assert im.size[0] > 300 and im.size[1] > 100
            if im.format == "GIF":
                assert im.n_frames == N_FRAMES
            else:
                assert np.asarray(im.convert("L")).std() > 5  # drawn, not blank
        assert f"](figures/{name})" in made["md"]
    html = (made["dir"] / "rep" / "report.html").read_text()
    assert 'src="figures/wing_animation_wing_run.gif"' in html
    assert "magnified x " in made["md"] and "crowd where the shape changes most" in made["md"]


def test_the_instants_are_at_equal_steps_of_the_path_length():
    # D = (t/T)^2 moves monotonically: its path length is (t/T)^2, so the k-th of five
    # instants is at T sqrt(k/4).
    t = np.linspace(0.0, 4.0, 40001)
    D = np.stack([(t / 4.0) ** 2, 0.5 * (t / 4.0) ** 2], axis=1)
    got = t[shape_instants(t, D, 5)]
    np.testing.assert_allclose(got, 4.0 * np.sqrt(np.arange(5) / 4.0), atol=2e-4)
    still = shape_instants(t, np.zeros((t.size, 3)), 4)
    assert t[still].tolist() == pytest.approx([0.0, 4 / 3, 8 / 3, 4.0], abs=1e-3)


@needs_the_report
def test_the_coupling_table_is_the_studys_summary(made):
    summary = json.loads((made["study"] / "summary.json").read_text())
    ours = _md_rows(made["md"], "alpha")
    theirs = _md_rows((made["study"] / "summary.md").read_text(), "alpha")
    assert ours == theirs and len(ours) == 3
    labels = list(summary["sets"])
    assert labels == ["II", "MIMO bound"]
    for k, row in enumerate(ours):
        for lb, cell in zip(labels, row[1:]):
            r = summary["sets"][lb]["rows"][k]
            assert r["draws"] == 3
            assert cell.startswith(f"{r['nominal_nrte']:.3g} ({r['p95_nrte']:.3g}) / "
                                   f"{100 * r['pass_fraction']:.0f} %")
    first = {r[0]: r[1] for r in _md_rows(made["md"], "set")}
    for lb in labels:
        fa = summary["sets"][lb]["fails_at"]
        assert first[lb] == ("none on the grid" if fa is None else f"{fa:g}")


@needs_the_report
def test_the_wing_sweep_alone_is_a_report(made, tmp_path):
    out = tmp_path / "rep"
    invoke("report", "--wing-sweep", made["study"], "-o", out)
    md = (out / "report.md").read_text()
    assert "## Wing coupling study" in md and "## Wing\n" not in md
    assert sorted(p.name for p in (out / "figures").glob("*.png")) == ["wing_coupling_nrte.png"]


@needs_the_report  # and a second report of the wing run (4 s)
def test_actuator_maps_a_strut_onto_the_per_actuator_section(made, tmp_path):
    out = tmp_path / "rep"
    invoke("report", made["run"], "--actuator", "B", "--self-contained", "--jobs", "1", "-o", out)
    md = (out / "report.md").read_text()
    assert "## Wing" in md and "## Actuator B" in md
    log = made["log"]
    e = log.column("B.y") - log.column("B.r")
    rms = fmt(np.sqrt(np.mean(e * e)), ".4g")
    tracking = [r for r in _md_rows(md, "controller") if "prototype strut B" in r]
    assert tracking and tracking[0][4] == rms
    effort = [r for r in _md_rows(md.split("### Actuator B: control effort", 1)[1], "controller")
              if "prototype strut B" in r]
    assert effort[0][2] == fmt(np.max(np.abs(log.column("B.u"))), ".4g")
    assert effort[0][3] == "[-3, 3]"
    assert "data:image/gif;base64," in (out / "report.html").read_text()


@needs_the_report
def test_actuator_naming_no_strut_is_one_line(made, tmp_path):
    out = tmp_path / "rep"
    r = invoke("report", made["run"], "--actuator", "Z", "-o", out, ok=False)
    assert r.exit_code == 1
    line = r.stderr.strip()
    assert "\n" not in line and "no strut 'Z'" in line and "B, L, M, N, O" in line
    assert not out.exists()


@needs_the_report
def test_a_moved_or_changed_wing_spec_is_one_line(made, tmp_path):
    wing = _wing_copy(tmp_path / "wing.yaml")
    run = tmp_path / "short.parquet"
    invoke("wing", "simulate", wing, *_controllers(made["dir"]), "-r", "B=step:1",
           "--duration", "0.2", "-o", run)
    out = tmp_path / "rep"
    wing.write_text(wing.read_text() + "\n# edited after the run\n")
    r = invoke("report", run, "-o", out, ok=False)
    line = r.stderr.strip()
    assert r.exit_code == 1 and "\n" not in line
    assert str(run) in line and "wing.sha256" in line and "changed since the run" in line
    assert not out.exists()
    wing.unlink()
    r = invoke("report", run, "-o", out, ok=False)
    line = r.stderr.strip()
    assert r.exit_code == 1 and "\n" not in line
    assert str(run) in line and "wing.path" in line and "missing" in line
    assert not out.exists()
