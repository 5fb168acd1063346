import shutil

import pytest
import yaml
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.paper import GAIN_ABS_TOL, KD_REL_TOL, run_paper

from .conftest import PAPER

runner = CliRunner()


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    return out, run_paper(out, synthetic_dir=out / "synthetic")


def test_gain_tables_within_tolerance(tmp_path):
    res = run_paper(tmp_path, stages=("design",))
    assert res.success, [(g.item, g.deviation) for g in res.failures]
    kd = [g for g in res.gates if g.item.endswith("K_d")]
    assert len(kd) == 10 and all(abs(g.deviation) <= KD_REL_TOL for g in kd)
    absolute = [g for g in res.gates if g.mode == "abs"]
    assert len(absolute) == 60 and all(abs(g.deviation) <= GAIN_ABS_TOL for g in absolute)
    assert (tmp_path / "controllers" / "table_II_B.yaml").exists()


@pytest.mark.slow  # the whole paper in-process: a minute
def test_full_paper_run_passes_every_gate(full_run):
    out, res = full_run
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


@pytest.mark.slow  # the whole paper in-process: a minute
def test_tables_are_deterministic(tmp_path, full_run):
    out, _ = full_run
    run_paper(tmp_path, stages=("design", "robustness", "pid", "simulate"))
    for name in ("table_II.csv", "table_V.csv", "robustness_table_II.csv", "table_III.csv",
                 "table_VI.csv", "table_IV.csv", "pneumatic_case.csv"):
        assert (tmp_path / name).read_bytes() == (out / name).read_bytes()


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


@pytest.mark.slow  # the whole paper in-process: a minute
def test_reuse_checks_existing_gates(tmp_path, full_run):
    out, _ = full_run
    r = runner.invoke(app, ["paper", "--check", "--reuse", "-o", str(out)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["paper", "--check", "--reuse", "-o", str(tmp_path)])
    assert r.exit_code == 1 and "regenerated table is missing" in r.output


@pytest.mark.slow  # the whole paper in-process: a minute
def test_identified_models_round_trip(full_run):
    out, res = full_run
    gates = [g for g in res.gates if g.table == "table_I_identified"]
    assert len(gates) == 50 and all(g.ok for g in gates)
    assert (out / "identified" / "B_catI.yaml").exists()


def test_unknown_stage_is_an_error(tmp_path):
    r = runner.invoke(app, ["paper", "-o", str(tmp_path), "--stage", "nope"])
    assert r.exit_code == 1 and "unknown paper stage" in r.output
