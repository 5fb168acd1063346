"""What a new user hit on the way in, each fixed and pinned: a PID sweep, stepinfo on a recorded
step response, replay of the float C code, the unit message and the uncontrollability warning."""

import json
import re
import warnings

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool.cli.app import app
from atbmw_tool.errors import AtbmwWarning
from atbmw_tool.io.logs import read_log, write_log
from atbmw_tool.workflows.cbuild import compile_controller, find_cc

from .conftest import PAPER, ROOT

runner = CliRunner()
B_CATI = PAPER / "models" / "B_catI.yaml"
B_CATII = PAPER / "models" / "B_catII.yaml"
CONFIG_B = PAPER / "configs" / "table_II_B.yaml"


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


# ----------------------------------------------------------------- sweep with a PID

@pytest.mark.parametrize("make_pid", [["tune-pid", B_CATI], ["design", B_CATI, "--kind", "pid"]],
                         ids=["tune-pid", "design-kind-pid"])
def test_sweep_takes_a_pid_with_its_recorded_nominal_model(tmp_path, make_pid):
    pid = tmp_path / "pid.yaml"
    assert invoke(*make_pid, "-o", pid).exit_code == 0
    out = tmp_path / "sweep"
    r = invoke("sweep", pid, "--plant", B_CATI, "--perturb", "a22=±10%", "--n", "16", "-r", "step",
               "--duration", "2", "--seed", "1", "--margins", "--workers", "1", "-o", out)
    assert r.exit_code == 0, r.output
    assert "warning" not in r.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n"] == 16 and summary["unstable"] == 0
    rows = pq.read_table(sorted((out / "runs").glob("part-*.parquet"))[0]).to_pydict()
    # the nominal run is on the PID's recorded model: plant 0's NRTE, recomputed from two single
    # runs (the PID on its nominal model and on plant 0) with the same reference
    from atbmw_tool.simulation.references import scenario

    ctrl, nominal = at.load(pid), at.load(B_CATI)
    t, ref = scenario("step", duration=2.0, dt=1e-3)
    y_I = at.simulate(ctrl, nominal, t, ref).y
    A = nominal.A.copy()
    A[1, 1] = rows["A[2,2]"][0]
    y_II = at.simulate(ctrl, nominal.replace(A=A), t, ref).y
    e = np.sqrt(np.mean((y_II - y_I) ** 2)) / np.sqrt(np.mean((y_I - ref) ** 2)) * 100
    assert rows["nrte"][0] == pytest.approx(e, rel=1e-6)
    assert all(np.isfinite(rows["phase_margin"])) and all(np.isfinite(rows["small_gain_margin"]))


def test_sweep_of_a_pid_without_nominal_model_uses_the_plant_and_says_so(tmp_path):
    pid = tmp_path / "pid.yaml"
    pid.write_text("schema_version: 1\nkind: pid\nform: pi\ngains: {K_P: 5.0, K_I: 2.0, K_D: 0.0, "
                   "N: 0.0}\n")
    out = tmp_path / "sweep"
    r = invoke("sweep", pid, "--plant", B_CATI, "--perturb", "a22=±10%", "--n", "16", "-r", "step",
               "--duration", "2", "--seed", "1", "--workers", "1", "-o", out)
    assert r.exit_code == 0, r.output
    assert re.search(r"warning: .*pid\.yaml records no nominal model: .*--plant model", r.output)


# ----------------------------------------------------------------- stepinfo on a recorded step

def _first_order(t, y0, y1, tau=0.1):
    return y1 + (y0 - y1) * np.exp(-(t - t[0]) / tau)


def test_stepinfo_of_a_recorded_step_response(tmp_path):
    """r = 1 from the first sample: a step at t[0] from y[0] (MATLAB stepinfo(y, t, y(end), y(1)))."""
    import control

    t = np.arange(0, 3, 1e-3) + 10.0  # a log's own clock
    y = _first_order(t, 0.2, 1.0)
    log = tmp_path / "step.parquet"
    write_log(log, {"t": t, "r": np.ones_like(t), "y": y}, units={"t": "s", "r": "mm", "y": "mm"})
    r = invoke("stepinfo", log, "--json")
    assert r.exit_code == 0, r.output
    step = json.loads(r.output)["steps"][0]
    assert step["step_time"] == 10.0 and step["r_before"] == pytest.approx(0.2) and step["r_after"] == 1.0
    ref = control.step_info(y - 0.2, T=t - t[0], yfinal=0.8)  # independent: python-control
    assert step["rise_time"] == pytest.approx(ref["RiseTime"], abs=2e-3)
    assert step["rise_time"] == pytest.approx(0.1 * np.log(9), abs=1e-4)  # the closed form
    # MATLAB's default y_init = 0 is --y-init 0: the step is then 0 -> 1
    r0 = json.loads(invoke("stepinfo", log, "--json", "--y-init", "0").output)["steps"][0]
    assert r0["r_before"] == 0.0 and r0["rise_time"] < step["rise_time"]
    # a reference that starts at 0 has no step at t[0]; the later steps are unchanged
    t2 = np.arange(0, 4, 1e-3)
    r2 = np.where(t2 >= 1.0, 1.0, 0.0)
    y2 = np.where(t2 >= 1.0, 1 - np.exp(-(t2 - 1.0) / 0.1), 0.0)
    ms = at.stepinfo(t2, y2, r2)
    assert [m.step_time for m in ms] == [1.0]
    # a y_init that makes no step at t[0] is refused with one line
    with pytest.raises(at.AtbmwError, match="y_init"):
        at.stepinfo(t2, y2, r2, y_init=0.0)


# ----------------------------------------------------------------- replay of the float C code

@pytest.fixture(scope="module")
def sim_log(tmp_path_factory):
    d = tmp_path_factory.mktemp("replay_float")
    ctrl, run = d / "B_uie.yaml", d / "run.parquet"
    for args in (("design", B_CATI, "--config", CONFIG_B, "-o", ctrl),
                 ("simulate", ctrl, "--plant", B_CATII, "-r", "high-lift", "--actuator", "B",
                  "--duration", "20", "--u-limits", "-2", "2", "--quantization", "0.01", "-o", run)):
        assert invoke(*args).exit_code == 0
    return ctrl, run


def _hardware_log(path, src, u, *, float32: bool, metadata=None):
    """A log as firmware would record it: t, r, y_meas and the u the C code computed."""
    lg = read_log(src)
    cols = {"t": lg.column("t"), "r": lg.column("r"), "y_meas": lg.column("y_meas")}
    arrays = {f"{k} [{'s' if k == 't' else 'mm'}]": pa.array(v) for k, v in cols.items()}
    arrays["u [V]"] = pa.array(np.asarray(u, np.float32 if float32 else np.float64))
    meta = {"options": lg.metadata["options"], **(metadata or {})}
    table = pa.table(arrays).replace_schema_metadata({b"atbmw": json.dumps(meta).encode()})
    pq.write_table(table, path)
    return path


@pytest.mark.skipif(find_cc() is None, reason="no C compiler (.ci/run installs gcc)")
def test_replay_of_the_float_c_code_passes_at_its_default_tolerance(tmp_path, sim_log):
    ctrl, run = sim_log
    at.export(at.load(ctrl), "c", tmp_path, precision="float", name="b_f32", u_limits=(-2, 2))
    lg = read_log(run)
    u_f32, _, _ = compile_controller(tmp_path, "b_f32", "float").run(lg.column("r"), lg.column("y_meas"))
    log = _hardware_log(tmp_path / "hw.parquet", run, u_f32, float32=True)
    r = invoke("replay", ctrl, log, "-o", tmp_path / "rep.parquet")
    assert r.exit_code == 0, r.output
    m = re.search(r"max \|u_replay - u_log\| = ([0-9.e+-]+) .*\(tolerance ([0-9.e+-]+)\)", r.output)
    dev, tol = float(m.group(1)), float(m.group(2))
    assert 1e-6 < dev < tol and tol == pytest.approx(5e-3 * max(1.0, np.abs(u_f32).max()), rel=1e-3)
    # the same numbers stored as double, without a precision record: refused, naming the cause
    log64 = _hardware_log(tmp_path / "hw64.parquet", run, u_f32, float32=False)
    r = invoke("replay", ctrl, log64, "-o", tmp_path / "rep64.parquet")
    assert r.exit_code == 1
    assert "the size of float arithmetic" in r.output and "precision: float" in r.output, r.output
    # ... and accepted once the log records its precision
    log_meta = _hardware_log(tmp_path / "hwm.parquet", run, u_f32, float32=False,
                             metadata={"precision": "float"})
    assert invoke("replay", ctrl, log_meta, "-o", tmp_path / "repm.parquet").exit_code == 0


def test_replay_hint_names_the_likely_cause(tmp_path, sim_log):
    ctrl, run = sim_log
    lg = read_log(run)
    u = lg.column("u")
    # far off: another controller
    rep = at.replay(at.load(ctrl), _hardware_log(tmp_path / "a.parquet", run, u + 0.5, float32=False))
    assert not rep.passed and "not produced by this controller" in rep.likely_cause
    # a clipped log replayed without limits (the simulate log's record of them removed)
    tight = tmp_path / "tight.parquet"
    assert invoke("simulate", ctrl, "--plant", B_CATII, "-r", "high-lift", "--actuator", "B",
                  "--duration", "20", "--u-limits", "-0.5", "0.5", "-o", tight).exit_code == 0
    lg_opts = dict(read_log(tight).metadata["options"], u_limits=None)
    table = pq.read_table(tight)
    meta = json.loads(table.schema.metadata[b"atbmw"])
    meta["options"] = lg_opts
    clipped = tmp_path / "clipped.parquet"
    pq.write_table(table.replace_schema_metadata({b"atbmw": json.dumps(meta).encode()}), clipped)
    rep = at.replay(at.load(ctrl), clipped)
    assert not rep.passed and "--u-limits" in rep.likely_cause, rep.likely_cause


# ----------------------------------------------------------------- messages that name their file

def test_unit_mismatch_names_the_file_to_convert(tmp_path):
    ctrl = tmp_path / "ctrl.yaml"
    assert invoke("design", B_CATI, "--config", CONFIG_B, "-o", ctrl).exit_code == 0
    plant = tmp_path / "plant_m.yaml"
    plant.write_text(B_CATII.read_text().replace("unit: mm", "unit: m"))
    for args in (["check", ctrl, "--plant", plant],
                 ["simulate", ctrl, "--plant", plant, "-r", "step", "-o", tmp_path / "r.parquet"]):
        r = invoke(*args)
        assert r.exit_code == 1
        assert f"(convert {plant} to mm, or redesign {ctrl} from a model in m)" in r.output, r.output
        assert f"the output unit of the model {ctrl} was designed from" in r.output
    r = invoke("design", B_CATI, "--bandwidth", "10", "--robust-to", plant, "-o", tmp_path / "x.yaml")
    assert r.exit_code == 1 and f"convert {plant} to mm" in r.output and str(B_CATI) in r.output


def test_the_uncontrollability_warning_names_its_model(tmp_path):
    lin = tmp_path / "lin.yaml"
    assert invoke("linearize", ROOT / "configs" / "pneumatic_cylinder.yaml", "-o", lin).exit_code == 0
    r = invoke("design", lin, "--config", ROOT / "configs" / "pneumatic_design.yaml", "-o", tmp_path / "c.yaml")
    assert r.exit_code == 0
    assert "warning: the model 'lin_linearized' is nearly uncontrollable" in r.output or \
        "warning: the model 'pneumatic_cylinder_linearized' is nearly uncontrollable" in r.output, r.output
    unnamed = tmp_path / "unnamed.yaml"
    unnamed.write_text("\n".join(ln for ln in lin.read_text().splitlines() if not ln.startswith("name:")))
    r = invoke("design", unnamed, "--config", ROOT / "configs" / "pneumatic_design.yaml", "-o", tmp_path / "d.yaml")
    assert "warning: the model 'unnamed' is nearly uncontrollable" in r.output, r.output
    # the paper's pneumatic case (atbmw paper --check) designs on the in-memory linearization
    cyl = at.load(ROOT / "configs" / "pneumatic_cylinder.yaml")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        at.design_uie_lqg(cyl.linearize(cyl.initial_state()), at.load(ROOT / "configs" / "pneumatic_design.yaml"))
    texts = [str(w.message) for w in caught if issubclass(w.category, AtbmwWarning)]
    assert any("the model 'pneumatic_cylinder' is nearly uncontrollable" in t for t in texts), texts
