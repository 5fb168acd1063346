import shutil

import pytest
import yaml
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.paper import GAIN_ABS_TOL, KD_REL_TOL, STAGES, check_existing, run_paper

from .conftest import PAPER, ROOT
from .paper_build import built_paper

runner = CliRunner()


@pytest.fixture(scope="module")
def built():
    """``build/paper`` from ``make paper`` and its gates, read back as ``paper --check --reuse`` does."""
    out = built_paper()
    return out, check_existing(out)


def test_gain_tables_within_tolerance(tmp_path):
    res = run_paper(tmp_path, stages=("design",))
    assert res.success, [(g.item, g.deviation) for g in res.failures]
    kd = [g for g in res.gates if g.item.endswith("K_d")]
    assert len(kd) == 10 and all(abs(g.deviation) <= KD_REL_TOL for g in kd)
    absolute = [g for g in res.gates if g.mode == "abs"]
    assert len(absolute) == 60 and all(abs(g.deviation) <= GAIN_ABS_TOL for g in absolute)
    assert (tmp_path / "controllers" / "table_II_B.yaml").exists()


@pytest.mark.slow  # reads build/paper, which make paper builds before the slow suite
def test_full_paper_run_passes_every_gate(built):
    out, res = built
    assert res.success, [(g.item, g.describe()) for g in res.failures]
    for name in ("table_II", "table_V", "robustness_table_II", "table_III", "table_VI", "table_IV",
                 "pneumatic_case", "table_I_identified", "table_II_identified", "table_V_identified",
                 "table_VII", "table_VIII",  # the wind-tunnel tables
                 "table_sweep"):  # table_sweep: the robustness sweep
        assert (out / f"{name}.csv").stat().st_size > 100
        assert (out / f"{name}.md").read_text().startswith("# ")
    iv = {g.item: g for g in res.gates if g.table == "table_IV"}
    for act in "BLMNO":
        assert iv[f"{act} UIE-LQG NRTE [%]"].value <= 6.0
        assert iv[f"{act} LQG, K_d = 0 / UIE-LQG"].value >= 5.0
        assert iv[f"{act} PID / UIE-LQG"].value >= 5.0
    pn = {g.item: g for g in res.gates if g.table == "pneumatic_case"}
    assert pn["PID / UIE-LQG RMS error"].value >= 3.0
    # Table VII's ordering per actuator, Table VIII's O-largest per test
    vii = {g.item: g for g in res.gates if g.table == "table_VII"}
    assert len(vii) == 20 and all(vii[f"{a} Test {x} / Test C"].value <= 0.5 for a in "BLMNO" for x in "AB")
    viii = [g for g in res.gates if g.table == "table_VIII"]
    assert len(viii) == 3 and all(g.value >= 1.0 for g in viii)


@pytest.mark.slow  # the design and PID stages again, compared with make paper's (10 s)
def test_tables_are_deterministic(tmp_path, built):
    """A stage computed again, in this process, gives make paper's bytes (the simulations'
    bytes: tests/test_reproducible.py). One stage per directory, so the paper is not
    computed twice."""
    out, _ = built
    for stage, names in (("design", ("table_II.csv", "table_V.csv")),
                         ("pid", ("table_III.csv", "table_VI.csv"))):
        run_paper(tmp_path / stage, stages=(stage,))
        for name in names:
            assert (tmp_path / stage / name).read_bytes() == (out / name).read_bytes(), name


def test_check_gate_fails_on_drift(tmp_path):
    data = tmp_path / "paper"
    shutil.copytree(PAPER, data)
    pub = yaml.safe_load((data / "published.yaml").read_text())
    pub["table_II"]["M"]["K_d"] = 38.0  # 1.4 % away from the regenerated 37.47
    (data / "published.yaml").write_text(yaml.safe_dump(pub))
    r = runner.invoke(app, ["paper", "--check", "-o", str(tmp_path / "out"), "--data", str(data),
                            "--stage", "design"])
    assert r.exit_code == 1
    assert "M K_d" in r.output and "NO" in r.output
    r = runner.invoke(app, ["paper", "--check", "-o", str(tmp_path / "out2"), "--stage", "design"])
    assert r.exit_code == 0, r.output


@pytest.mark.slow  # reads build/paper
def test_reuse_checks_existing_gates(tmp_path, built):
    out, _ = built
    r = runner.invoke(app, ["paper", "--check", "--reuse", "-o", str(out)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["paper", "--check", "--reuse", "-o", str(tmp_path)])
    assert r.exit_code == 1 and "regenerated table is missing" in r.output


@pytest.mark.slow  # reads build/paper
def test_identified_models_round_trip(built):
    out, res = built
    gates = [g for g in res.gates if g.table == "table_I_identified"]
    assert len(gates) == 50 and all(g.ok for g in gates)
    assert (out / "identified" / "B_catI.yaml").exists()


def test_unknown_stage_is_an_error(tmp_path):
    r = runner.invoke(app, ["paper", "-o", str(tmp_path), "--stage", "nope"])
    assert r.exit_code == 1 and "unknown paper stage" in r.output


def _paper_runs():
    import importlib.util

    spec = importlib.util.spec_from_file_location("paper_runs", ROOT / "tools" / "paper_runs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_stage_computed_records_one_line_where_the_log_is_asked_for(tmp_path, monkeypatch):
    log = tmp_path / "runs.log"
    monkeypatch.setenv("ATBMW_PAPER_LOG", str(log))
    run_paper(tmp_path / "out", stages=("design",))
    assert log.read_text() == f"design\t{(tmp_path / 'out').resolve()}\n"
    monkeypatch.delenv("ATBMW_PAPER_LOG")
    run_paper(tmp_path / "out2", stages=("design",))
    assert log.read_text().count("\n") == 1


def test_the_once_per_run_rule_names_what_broke_it(tmp_path):
    judge = _paper_runs().judge
    build = tmp_path / "paper"
    build.mkdir()
    once = [f"{s}\t{build}" for s in STAGES] + [f"identify_logs {m}\t{build / 'identified'}"
                                                 for m in ("B", "L")]
    report, breaches = judge(once + [f"design\t{tmp_path / 'a'}", f"pid\t{tmp_path / 'b'}"],
                             build, STAGES)
    assert breaches == [] and report[0].endswith("2 models identified")
    _, breaches = judge(once + [f"simulate\t{build}"], build, STAGES)
    assert breaches == [f"{build}: stage simulate computed 2 times, not once"]
    _, breaches = judge(once[1:], build, STAGES)
    assert breaches == [f"{build}: stage design computed 0 times, not once"]
    again = [f"{s}\t{tmp_path / 'x'}" for s in ("design", "wind-tunnel")]
    _, breaches = judge(once + again, build, STAGES)
    assert len(breaches) == 1 and "2 stages (design, wind-tunnel)" in breaches[0]
    twice = [f"identify_logs {m}\t{tmp_path / 'y'}" for m in ("B", "L")]
    assert "identified the paper's models again" in judge(once + twice, build, STAGES)[1][0]
