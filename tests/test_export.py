"""``atbmw export`` (C99, .mat, JSON) and ``atbmw replay``.

The generated C is compiled with the strict flags it promises, loaded by ctypes and driven
over the (r, y_meas) of 60 s saturated, quantized simulate logs; a closed loop with the C
controller reproduces simulate's NRTE on B's Table IV case. The float C code replays within its
default tolerance, and a failed replay names its likely cause.
"""

from __future__ import annotations

import json
import re
import subprocess

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import scipy.io
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool.cli.app import app
from atbmw_tool.synthesis import PidController, design_uie_lqg
from atbmw_tool.tuning import tune_pid
from atbmw_tool.errors import DataError, DesignError
from atbmw_tool.deploy.c import c_identifier, c_sources, check_c_name
from atbmw_tool.deploy.realization import discrete_controller, nyquist_dt
from atbmw_tool.deploy.replay import run_controller
from atbmw_tool.io.convert import load, save, sha256_file
from atbmw_tool.io.logs import read_log
from atbmw_tool.lti.discretize import zoh
from atbmw_tool.simulation.metrics import nrte
from atbmw_tool.simulation.references import scenario
from atbmw_tool.workflows.cbuild import FLOAT_FLAGS, STRICT_FLAGS, compile_controller, find_cc
from atbmw_tool.api import export
from atbmw_tool.workflows.export import replay

from .conftest import PAPER

runner = CliRunner()
B_CATI = PAPER / "models" / "B_catI.yaml"
B_CATII = PAPER / "models" / "B_catII.yaml"
CONFIG_B = PAPER / "configs" / "table_II_B.yaml"
LIMITS = (-2.0, 2.0)      # B's high-lift run needs up to 2.35 V: saturated 12-49 % of the time
QUANTIZATION = 0.01       # mm

needs_cc = pytest.mark.skipif(find_cc() is None, reason="no C compiler (.ci/run installs gcc)")


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def controllers():
    nominal = load(B_CATI)
    uie = design_uie_lqg(nominal, load(CONFIG_B))
    return {"uie_lqg": uie, "lqg": uie.without_uie(), "pid": tune_pid(nominal).controller}


@pytest.fixture(scope="module")
def runs(controllers):
    """60 s high-lift runs of each controller on B_catII, saturated and quantized."""
    t, r = scenario("high-lift", actuator="B")
    plant = load(B_CATII)
    return {kind: at.simulate(c, plant, t, r, u_limits=LIMITS, quantization=QUANTIZATION)
            for kind, c in controllers.items()}


# ----------------------------------------------------------------- compiled C against simulate

@needs_cc
@pytest.mark.parametrize("kind", ["uie_lqg", "lqg", "pid"])
@pytest.mark.parametrize("precision", ["double", "float"])
def test_compiled_c_reproduces_simulate(tmp_path, controllers, runs, kind, precision):
    res = runs[kind]
    assert np.mean(np.abs(res.u) >= LIMITS[1] - 1e-12) > 0.1  # saturation is exercised
    assert np.unique(res.y_meas).size < res.y_meas.size / 10  # and quantization
    out = export(controllers[kind], "c", tmp_path, precision=precision, name=f"b_{kind}",
                 u_limits=LIMITS)
    assert sorted(p.name for p in out.paths) == [f"b_{kind}.c", f"b_{kind}.h"]
    u, u_c, d_e_hat = compile_controller(tmp_path, f"b_{kind}", precision).run(res.r, res.y_meas)
    scale = np.abs(res.u).max()
    dev = np.abs(u - res.u).max() / scale
    if precision == "double":
        assert dev <= 1e-10, dev
        assert np.abs(u_c - res.u_c).max() <= 1e-10 * scale
        assert np.abs(d_e_hat - res.d_e_hat).max() <= 1e-10 * scale
    else:
        assert dev <= 5e-3, dev
    print(f"{kind} {precision}: max |u_C - u_simulate| / max |u| = {dev:.3g}")


@needs_cc
def test_operating_point_is_handled(tmp_path):
    """A linearization at (u0, y0): the C code works in deviation coordinates like simulate."""
    base = load(B_CATI)
    model = base.replace(u0=1.5, y0=40.0)
    ctrl = design_uie_lqg(model, load(CONFIG_B))
    t = np.arange(0, 5, 1e-3)
    r = 40.0 + 2.0 * (t > 0.5)
    res = at.simulate(ctrl, model, t, r, u_limits=(0.0, 3.5), quantization=QUANTIZATION)
    assert res.u.min() == 0.0 or res.u.max() == 3.5
    export(ctrl, "c", tmp_path, name="op", u_limits=(0.0, 3.5))
    u, u_c, _ = compile_controller(tmp_path, "op").run(res.r, res.y_meas)
    assert np.abs(u - res.u).max() <= 1e-10 * np.abs(res.u).max()
    assert np.abs(u_c - res.u_c).max() <= 1e-10 * np.abs(res.u).max()


@needs_cc
def test_closed_loop_with_c_controller_reproduces_table_iv_nrte(tmp_path, controllers):
    """B's Table IV case (UIE-LQG of Table II, high-lift, Category I and II): the plant
    simulated in Python (exact ZOH), the controller the compiled C."""
    ctrl = controllers["uie_lqg"]
    export(ctrl, "c", tmp_path, name="b_loop")
    step, init, _buf = compile_controller(tmp_path, "b_loop").stepper()
    t, r = scenario("high-lift", actuator="B")
    ys, ys_sim = {}, {}
    for cat, path in (("I", B_CATI), ("II", B_CATII)):
        plant = load(path)
        ys_sim[cat] = at.simulate(ctrl, plant, t, r).y
        Ad, Bd = zoh(plant.A, plant.B, 1e-3)
        Ad, bd, cp = Ad.tolist(), Bd[:, 0].tolist(), plant.C[0].tolist()
        n = len(bd)
        x = [0.0] * n
        y = np.empty(r.size)
        init()
        for i, ri in enumerate(r.tolist()):
            yi = sum(cp[j] * x[j] for j in range(n))
            y[i] = yi
            u = step(ri, yi)
            x = [sum(Ad[a][b] * x[b] for b in range(n)) + bd[a] * u for a in range(n)]
        ys[cat] = y
    nrte_c = nrte(ys["I"], ys["II"], r)
    nrte_sim = nrte(ys_sim["I"], ys_sim["II"], r)
    print(f"NRTE simulate {nrte_sim:.12g} %, C loop {nrte_c:.12g} %")
    assert abs(nrte_c - nrte_sim) <= 1e-9 * nrte_sim
    assert abs(nrte_c - nrte_sim) <= 1e-9


# ----------------------------------------------------------------- the code itself

@needs_cc
@pytest.mark.parametrize("limits", [LIMITS, None], ids=["limits", "no-limits"])
@pytest.mark.parametrize("precision", ["double", "float"])
def test_no_libm_no_malloc_no_mutable_globals(tmp_path, controllers, precision, limits):
    for kind, ctrl in controllers.items():
        name = f"k_{kind}"
        export(ctrl, "c", tmp_path, precision=precision, name=name, u_limits=limits)
        src = (tmp_path / f"{name}.c").read_text()
        assert "malloc" not in src and "math.h" not in src
        obj = tmp_path / f"{name}.o"
        flags = list(STRICT_FLAGS) + (list(FLOAT_FLAGS) if precision == "float" else [])
        proc = subprocess.run([find_cc(), *flags, "-c", str(tmp_path / f"{name}.c"), "-o", str(obj)],
                              capture_output=True, text=True)
        assert proc.returncode == 0 and not proc.stderr, proc.stderr
        symbols = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout
        table = [line.split()[-2:] for line in symbols.splitlines() if line.strip()]
        assert not [s for kind_, s in table if kind_ == "U"], symbols  # no call out: no libm, no libc
        assert not [s for kind_, s in table if kind_ in "DdBbCG"], symbols  # no mutable globals
        assert {s for kind_, s in table if kind_ == "T"} == {
            f"{name}_{f}" for f in ("init", "init_at", "reset", "hold_input", "step")}

def test_header_comment_and_constants(tmp_path, controllers, monkeypatch):
    spec = tmp_path / "B uie-lqg.yaml"
    save(controllers["uie_lqg"], spec)
    args = ["export", str(spec), "--u-limits", "-2", "2", "-o", str(tmp_path / "c")]
    monkeypatch.setattr("sys.argv", ["atbmw", *args])  # what command_line() records
    r = invoke(*args)
    assert r.exit_code == 0, r.output
    name = "B_uie_lqg"
    h = (tmp_path / "c" / f"{name}.h").read_text()
    c = (tmp_path / "c" / f"{name}.c").read_text()
    for text in (h, c):
        assert sha256_file(spec) in text
        assert f"atbmw {at.__version__}" in text
        assert "dt = 0.001 s" in text
        assert "discretization: exact zero-order hold" in text
        assert f"command: atbmw export '{spec}' --u-limits -2 2 -o {tmp_path / 'c'}" in text
    assert f"#define {name}_DT (0.001)" in h
    assert f"#define {name}_U_MIN (-2.0)" in h and f"#define {name}_U_MAX (2.0)" in h
    assert f"typedef struct {{" in h and f"}} {name}_state;" in h
    assert f"void {name}_init({name}_state *s);" in h
    assert f"double {name}_step({name}_state *s, double r, double y);" in h


def test_coefficients_round_trip(controllers, rng):
    """Every coefficient is printed %.17g (double) or %.9g (float) and parses back exactly."""
    from atbmw_tool.deploy.c_body import lit as _lit

    values = np.concatenate([rng.standard_normal(500) * 10.0 ** rng.integers(-12, 12, 500),
                             [1.0, -0.0, 1e15, 5e-324, 0.1, 1 / 3]])
    for v in values:
        assert float(_lit(v, "double")) == v
        assert np.float32(float(_lit(v, "float")[:-1])) == np.float32(v)
    for ctrl in controllers.values():
        k = discrete_controller(ctrl, u_limits=LIMITS)
        _, src = c_sources(k, "rt", "double", controller=ctrl)
        body = src.split("rt_step(", 1)[1]
        for v in np.concatenate([k.A.ravel(), k.B.ravel(), k.C.ravel(), k.D.ravel()]):
            if v != 0:
                assert _lit(abs(v), "double") in body, v
    pid = controllers["pid"]
    k = discrete_controller(pid, u_limits=LIMITS)
    _, src = c_sources(k, "rt", "float")
    body = src.split("rt_step(", 1)[1]
    delta = k.A - np.eye(k.n_states)
    for v in np.concatenate([delta.ravel(), k.B.ravel(), k.C.ravel(), k.D.ravel()]):
        if v != 0:
            assert _lit(abs(v), "float") in body, v


def test_names():
    assert c_identifier("B-uie lqg.v2") == "B_uie_lqg_v2"
    assert c_identifier("2024") == "c_2024"
    assert c_identifier("double") == "c_double"
    assert len(c_identifier("x" * 80)) <= 26
    for bad in ("3x", "a-b", "", "double", "x" * 27, "_hidden", "ä"):
        with pytest.raises(DataError, match="invalid name"):
            check_c_name(bad)
    assert check_c_name("act_B2") == "act_B2"


def test_nyquist_limit(controllers):
    ctrl = controllers["uie_lqg"]
    fastest = np.max(np.abs(np.linalg.eigvals(ctrl.as_lti().A)))
    limit = nyquist_dt(ctrl)
    assert limit == pytest.approx(np.pi / fastest, rel=1e-12)
    discrete_controller(ctrl, 0.99 * limit)
    for dt in (limit, 1.5 * limit):
        with pytest.raises(DesignError, match="Nyquist limit"):
            discrete_controller(ctrl, dt)
    pid = PidController(K_P=1.0, K_I=1.0, K_D=0.1, N=1000.0)
    with pytest.raises(DesignError, match=r"1000 rad/s"):
        discrete_controller(pid, 0.004)


# ----------------------------------------------------------------- mat and json

def test_mat_and_json_match_the_simulated_matrices(tmp_path, controllers):
    """Ad, Bd, Cd, Dd equal the controller's own ZOH (as_lti(dt)) and, for the PID,
    python-control's c2d; replaying with the JSON matrices reproduces simulate's u."""
    import control

    pid = controllers["pid"]
    export(pid, "mat", tmp_path, name="pid", u_limits=LIMITS)
    export(pid, "json", tmp_path, name="pid", u_limits=LIMITS)
    m = scipy.io.loadmat(tmp_path / "pid.mat")
    doc = json.loads((tmp_path / "pid.json").read_text())
    ref = control.c2d(pid.as_lti().to_control(), 1e-3, "zoh")
    for key, ref_m in (("Ad", ref.A), ("Bd", ref.B)):
        np.testing.assert_allclose(m[key], ref_m, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(np.array(doc[key]), ref_m, rtol=1e-12, atol=1e-15)
    assert m["dt"].item() == doc["dt"] == 1e-3
    assert m["limits"].ravel().tolist() == doc["limits"] == list(LIMITS)
    uie = controllers["uie_lqg"]
    export(uie, "json", tmp_path, name="uie")
    doc = json.loads((tmp_path / "uie.json").read_text())
    lti = uie.as_lti(1e-3)
    np.testing.assert_array_equal(np.array(doc["Ad"]), lti.A)
    np.testing.assert_array_equal(np.array(doc["Cd"]), lti.C)
    assert doc["limits"] is None and doc["inputs"] == ["r", "y", "aw"]


# ----------------------------------------------------------------- replay

def test_replay_of_a_simulate_log_is_exact(tmp_path, controllers, runs):
    for kind, ctrl in controllers.items():
        res = runs[kind]
        k = discrete_controller(ctrl, u_limits=LIMITS)
        rep = run_controller(k, res.r, res.y_meas)
        assert np.array_equal(rep.u, res.u), kind
        assert np.array_equal(rep.u_c, res.u_c) and np.array_equal(rep.d_e_hat, res.d_e_hat)


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("replay")
    ctrl, pid, run = d / "B_uie.yaml", d / "B_pid.yaml", d / "run.parquet"
    for args in (("design", B_CATI, "--config", CONFIG_B, "-o", ctrl), ("tune-pid", B_CATI, "-o", pid),
                 ("simulate", ctrl, "--plant", B_CATII, "-r", "high-lift", "--actuator", "B",
                  "--u-limits", "-2", "2", "--quantization", "0.01", "-o", run)):
        r = invoke(*args)
        assert r.exit_code == 0, r.output
    return ctrl, pid, run


def test_replay_cli_zero_deviation(tmp_path, cli_run):
    ctrl, _, run = cli_run
    out = tmp_path / "rep.parquet"
    r = invoke("replay", ctrl, run, "-o", out)
    assert r.exit_code == 0, r.output
    assert "max |u_replay - u_log| = 0 at" in r.output
    assert "saturation [-2, 2] (log metadata)" in r.output
    log, rep = read_log(run), read_log(out)
    assert np.array_equal(rep.column("u"), log.column("u"))
    assert np.all(rep.column("u_error") == 0)
    assert rep.unit("u") == "V" and rep.unit("y") == "mm"


def test_replay_cli_another_controller_fails_at_the_worst_time(tmp_path, cli_run):
    _, pid, run = cli_run
    out = tmp_path / "rep.parquet"
    r = invoke("replay", pid, run, "-o", out)
    assert r.exit_code == 1, r.output
    log = read_log(run)
    u_pid = replay(load(pid), log).result.u
    worst = int(np.argmax(np.abs(u_pid - log.column("u"))))
    t_worst = log.column("t")[worst]
    m = re.search(r"error: .*run\.parquet: u: max \|u_replay - u_log\| = ([0-9.e+-]+) at t = "
                  r"([0-9.e+-]+) s exceeds the tolerance", r.output)
    assert m, r.output
    assert float(m.group(2)) == pytest.approx(t_worst, abs=1e-6)
    assert float(m.group(1)) == pytest.approx(np.abs(u_pid - log.column("u")).max(), rel=1e-5)
    assert out.exists()  # the replay is kept for diagnosis


def test_replay_tolerance_and_limits_override(tmp_path, cli_run):
    ctrl, _, run = cli_run
    # without saturation the replay departs from the saturated log ...
    rep = replay(load(ctrl), read_log(run), u_limits=(-100, 100))
    assert rep.max_deviation > 0.1 and not rep.passed
    # ... and a loose enough tolerance accepts it
    rep2 = replay(load(ctrl), read_log(run), u_limits=(-100, 100), tolerance=rep.max_deviation)
    assert rep2.passed and rep2.u_limits_source == "--u-limits"


def test_api_is_exported():
    assert at.export is not None and at.replay is not None
    assert "export" in at.__all__ and "replay" in at.__all__


@needs_cc
def test_readme_firmware_loop_compiles_and_runs(tmp_path, controllers):
    """The export page's ten-line firmware loop, against a real export, with stub I/O."""
    from .conftest import ROOT

    text = (ROOT / "docs" / "export.md").read_text()
    loop = text.split("```c\n", 1)[1].split("```", 1)[0]
    # a bumpless start at the measured position (0 here, with no input: the zero state)
    assert len(loop.strip().splitlines()) == 10 and "B_uie_init_at(&s, read_position_mm(), 0.0)" in loop
    export(controllers["uie_lqg"], "c", tmp_path, name="B_uie", u_limits=LIMITS)
    (tmp_path / "loop.c").write_text(loop)
    (tmp_path / "main.c").write_text(
        "#include <stdio.h>\n#include <stdlib.h>\nvoid control_task(void);\n"
        "static int ticks = 0; static double y = 0.0, last_u = 0.0;\n"
        "double read_position_mm(void) { return y; }\ndouble reference_mm(void) { return 1.0; }\n"
        "void write_valve_volts(double u) { last_u = u; y += 1e-3 * u; }\n"
        "void wait_for_tick(void) { if (++ticks > 3) { printf(\"%.17g\\n\", last_u); exit(0); } }\n"
        "int main(void) { control_task(); return 1; }\n")
    exe = tmp_path / "loop"
    proc = subprocess.run([find_cc(), *STRICT_FLAGS, f"-I{tmp_path}", str(tmp_path / "loop.c"),
                           str(tmp_path / "main.c"), str(tmp_path / "B_uie.c"), "-o", str(exe)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    # The same three steps in Python: the stub plant integrates u, the reference is 1.
    k = discrete_controller(controllers["uie_lqg"], u_limits=LIMITS)
    r, y = [1.0], [0.0]
    for _ in range(2):
        y.append(y[-1] + 1e-3 * run_controller(k, r, y).u[-1])
        r.append(1.0)
    assert float(out) == pytest.approx(run_controller(k, r, y).u[-1], rel=1e-12)


class _WithDt:
    """A controller that records its own sample time (its ``dt`` attribute)."""

    def __init__(self, controller, dt):
        self._controller, self.dt = controller, dt

    def __getattr__(self, name):
        return getattr(self._controller, name)


def test_the_controllers_own_dt_is_used_and_dt_overrides(controllers):
    ctrl = controllers["uie_lqg"]
    res = export(_WithDt(ctrl, 0.002), "c", name="slow")
    assert "#define slow_DT (0.002)" in res.files["slow.h"]
    np.testing.assert_array_equal(res.realization.A, ctrl.as_lti(0.002).A)
    assert export(_WithDt(ctrl, 0.002), "json", dt=0.0005).realization.dt == 0.0005
    assert export(ctrl, "json").realization.dt == 1e-3  # none recorded: the paper's 1 ms
    t = np.arange(0, 0.1, 0.002)
    rep = replay(_WithDt(ctrl, 0.002), {"t": t, "r": np.ones(t.size), "y": np.zeros(t.size)})
    assert rep.max_deviation is None and rep.passed  # no u column: nothing to compare
    with pytest.raises(DataError, match="differs from the controller's dt 0.002 s"):
        replay(_WithDt(ctrl, 0.002), {"t": t / 2, "r": np.ones(t.size), "y": np.zeros(t.size)})


@needs_cc
@pytest.mark.parametrize("precision", ["double", "float"])
def test_stateless_p_controller(tmp_path, precision):
    """A P controller has no state: the code still compiles cleanly and saturates."""
    p = PidController(K_P=2.0, K_I=0.0, K_D=0.0, N=0.0, form="pd")
    export(p, "c", tmp_path, precision=precision, name="p_only", u_limits=(-1.0, 1.0))
    u, _, _ = compile_controller(tmp_path, "p_only", precision).run([0.1, 1.0, -1.0], [0.0, 0.0, 0.0])
    assert u.tolist() == pytest.approx([0.2, 1.0, -1.0], rel=1e-7)


def test_replay_warns_on_a_continuous_mode_log(tmp_path, cli_run):
    ctrl, _, _ = cli_run
    run = tmp_path / "cont.parquet"
    r = invoke("simulate", ctrl, "--plant", B_CATII, "-r", "step", "--duration", "1",
               "--mode", "continuous", "-o", run)
    assert r.exit_code == 0, r.output
    r = invoke("replay", ctrl, run, "--tolerance", "10", "-o", tmp_path / "rep.parquet")
    assert r.exit_code == 0, r.output
    assert re.search(r"warning: .*cont\.parquet: the log simulated the continuous-time controller",
                     r.output), r.output


@needs_cc
@pytest.mark.parametrize("precision", ["double", "float"])
def test_export_check_compiles_on_the_host(tmp_path, precision):
    ctrl = tmp_path / "B_uie.yaml"
    assert invoke("design", B_CATI, "--config", CONFIG_B, "-o", ctrl).exit_code == 0
    r = invoke("export", ctrl, "--precision", precision, "--u-limits", "-2", "2", "--check",
               "-o", tmp_path / "fw")
    assert r.exit_code == 0, r.output
    m = re.search(r"check: cc -std=c99 .*-Werror.* compiles cleanly; max \|u_C - u_design\| / "
                  r"max \|u\| = ([0-9.e+-]+) over 10001 samples", r.output)
    assert m, r.output
    assert float(m.group(1)) <= (1e-10 if precision == "double" else 5e-3)
    assert ("-Wconversion" in r.output) == (precision == "float")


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
