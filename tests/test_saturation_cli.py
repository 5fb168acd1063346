"""The own actuator of the trial, end to end: design with limits, a saturated step, C, replay.

Nominal 40/(s (0.02 s + 1)) mm/V; the true plant adds a 3 ms delay (Pade, order 2) and a
150 rad/s pole. Each controller is designed by targets (15 rad/s, PM 45 deg, 12 V for a 5 mm
step) with ``--u-limits -12 12 --max-step 200`` (the recovery gate) and ``--robust-to`` the
true plant, so every target and the recovery hold on the sampled loop of both plants.
"""

from __future__ import annotations

import ctypes
import re
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool.cli.app import app
from atbmw_tool.synthesis.bumpless import hold_input
from atbmw_tool.io.logs import read_log
from atbmw_tool.models import Signal, StateSpaceModel
from atbmw_tool.workflows.cbuild import compile_controller, find_cc
from atbmw_tool.api import export

from .conftest import PAPER

runner = CliRunner()
KINDS = ("uie-lqg", "lqg", "pid")
needs_cc = pytest.mark.skipif(find_cc() is None, reason="no C compiler (.ci/run installs gcc)")
V, MM = Signal("voltage", "V"), Signal("position", "mm")


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def own_plants():
    import control

    nominal = control.ss([[0.0, 1.0], [0.0, -50.0]], [[0.0], [2000.0]], [[1.0, 0.0]], [[0.0]])
    num, den = control.pade(0.003, 2)
    true = control.series(control.ss(control.tf(num, den)), control.ss(-150.0, 150.0, 1.0, 0.0),
                          nominal)  # u -> delay -> lag -> lead screw
    return [StateSpaceModel(A=s.A, B=s.B, C=s.C, input=V, output=MM) for s in (nominal, true)]


@pytest.fixture(scope="module")
def own(tmp_path_factory):
    d = tmp_path_factory.mktemp("own")
    nominal, true = own_plants()
    paths = {"nominal": d / "nominal.yaml", "true": d / "true.yaml"}
    at.save(nominal, paths["nominal"])
    at.save(true, paths["true"])
    for kind in KINDS:
        r = invoke("design", paths["nominal"], "--bandwidth", 15, "--phase-margin", 45, "--u-max", 12,
                   "--step", 5, "--kind", kind, "--u-limits", -12, 12, "--max-step", 200,
                   "--robust-to", paths["true"], "-o", d / f"{kind}.yaml")
        assert r.exit_code == 0, r.output
        assert "recovery [met]" in r.output
        paths[kind] = d / f"{kind}.yaml"
    return d, paths


def _run(own, kind, plant, amp, out, *extra):
    d, p = own
    r = invoke("simulate", p[kind], "--plant", p[plant], "-r", f"step:{amp}:0.5", "--duration", 10,
               "-o", d / out, *extra)
    assert r.exit_code == 0, r.output
    return r.output, read_log(d / out)


def _figures(log, amp):
    t, e = log.column("t"), log.column("y") - log.column("r")
    return np.abs(e[t >= 3.0]).max(), float(np.max(e[t >= 0.5]))


@pytest.mark.parametrize("kind", KINDS)
def test_200_mm_step_at_12_V_on_the_true_plant(own, kind):
    out, log = _run(own, kind, "true", 200, f"{kind}_200.parquet")  # the spec's limits
    assert list(log.metadata["options"]["u_limits"]) == [-12.0, 12.0]
    assert np.abs(log.column("u")).max() == 12.0
    assert "winds up" not in out and "differs from the limits" not in out
    assert re.search(r"u limits \[-12, 12\]: saturated [0-9.]+ % of the run, 0 % of the last 1 s",
                     out), out
    late, over = _figures(log, 200)
    assert late <= 4.0, late
    assert over <= (70.0 if kind == "pid" else 50.0), over


@pytest.mark.parametrize("plant", ["nominal", "true"])
@pytest.mark.parametrize("kind", KINDS)
def test_20_mm_step_at_1_V(own, kind, plant):
    out, log = _run(own, kind, plant, 20, f"{kind}_{plant}_20.parquet", "--u-limits", -1, 1)
    assert "warning: --u-limits [-1, 1] differs from the limits the spec records, [-12, 12]" in out
    assert "winds up" not in out
    assert np.mean(np.abs(log.column("u")) == 1.0) > 0.02
    late, over = _figures(log, 20)
    assert late <= 0.4 and over <= (7.0 if kind == "pid" else 5.0), (late, over)


def test_wind_up_warning_both_ways(own):
    d, p = own
    ctrl = at.load(p["uie-lqg"])
    at.save(replace(ctrl, anti_windup=False), d / "no_aw.yaml")
    assert "anti_windup: false" in (d / "no_aw.yaml").read_text()
    r = invoke("simulate", d / "no_aw.yaml", "--plant", p["true"], "-r", "step:200:0.5",
               "--duration", 10, "-o", d / "no_aw.parquet")
    assert r.exit_code == 0, r.output
    warned = [line for line in r.output.splitlines() if "the loop winds up" in line]
    assert len(warned) == 1, r.output
    assert re.match(r"warning: u saturated 100 % of the last 1 s and \|e\| grew from 200 to "
                    r"[0-9.]+ mm: the loop winds up$", warned[0]), warned
    out, _ = _run(own, "uie-lqg", "true", 200, "aw.parquet")
    assert "winds up" not in out
    r = invoke("check", d / "no_aw.yaml", "--plant", p["true"], "--max-step", 200)
    assert r.exit_code == 1 and "recovery (4 of 4 steps" in r.output, r.output
    r = invoke("check", p["uie-lqg"], "--plant", p["true"], "--max-step", 200)
    lines = r.output.splitlines()
    assert "recovery true step -200: settles" in r.output, r.output
    assert all(ln.endswith(": ok") for ln in lines if ln.startswith("recovery "))
    assert r.exit_code == 0, r.output  # robust to the true plant: every gate holds there


@needs_cc
@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("kind", KINDS)
def test_c_and_replay_agree_under_saturation(own, tmp_path, kind, precision):
    d, p = own
    _, log = _run(own, kind, "true", 200, f"{kind}_c.parquet")
    u_log = log.column("u")
    res = export(p[kind], "c", tmp_path, name="own", precision=precision)  # the spec's limits
    assert "#define own_U_MIN (-12.0" in res.files["own.h"]
    u = compile_controller(tmp_path, "own", precision).run(log.column("r"), log.column("y_meas"))[0]
    dev = np.abs(u - u_log).max() / np.abs(u_log).max()
    assert dev <= (1e-10 if precision == "double" else 5e-3), dev
    if precision == "double":
        r = invoke("replay", p[kind], d / f"{kind}_c.parquet", "-o", tmp_path / "rep.parquet")
        assert r.exit_code == 0, r.output
        assert "max |u_replay - u_log| = 0 at" in r.output
        assert "saturation [-12, 12] (log metadata)" in r.output


def _reset(compiled, buf):
    fn = getattr(compiled.library, f"{compiled.name}_reset")
    fn.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double]
    fn(ctypes.addressof(buf), 10.0, 0.0)


@needs_cc
def test_bumpless_start_in_c(own, tmp_path):
    _, p = own
    n = 1001  # 1 s
    for kind in KINDS:
        export(p[kind], "c", tmp_path / kind, name="own")
        cc = compile_controller(tmp_path / kind, "own")
        assert cc.hold_input(10.0) == 0.0  # an integrating actuator holds with 0 V
        u = cc.run_from(np.full(n, 10.0), np.full(n, 10.0), 10.0, 0.0)
        assert np.abs(u).max() <= 1e-9, (kind, np.abs(u).max())
        step, init, buf = cc.stepper()
        init()
        if kind != "pid":  # the zero state bumps (a PID with b = c = 1 does not: e = 0)
            assert abs(step(10.0, 10.0)) > 1.0
        _reset(cc, buf)  # NAME_reset: the same as NAME_init_at
        assert max(abs(step(10.0, 10.0)) for _ in range(n)) <= 1e-9
    b = at.load(PAPER / "models" / "B_catI.yaml")
    ctrl = at.design_uie_lqg(b, at.load(PAPER / "configs" / "table_II_B.yaml"))
    export(ctrl, "c", tmp_path / "b", name="b")
    cc = compile_controller(tmp_path / "b", "b")
    u0 = cc.hold_input(10.0)
    assert u0 == pytest.approx(hold_input(b, 10.0), rel=1e-12) and u0 != 0.0
    u = cc.run_from(np.full(n, 10.0), np.full(n, 10.0), 10.0, u0)
    assert np.abs(u - u0).max() <= 1e-9


def test_one_struct_layout_and_a_header_with_units(own):
    _, p = own
    layouts = {}
    for kind in KINDS:
        for precision in ("double", "float"):
            h = export(p[kind], "c", name="own", precision=precision).files["own.h"]
            assert "units: r and y in mm, u in V; sample time dt = 0.001 s (own_DT)" in h
            assert "void own_init_at(own_state *s, " in h and f"{precision} own_hold_input(" in h
            body = h.split("typedef struct {", 1)[1].split("} own_state;", 1)[0]
            layouts[kind, precision] = [re.sub(r"^\s*(double|float)\s+", "", ln).split(";")[0]
                                        for ln in body.strip().splitlines()]
        assert layouts[kind, "double"] == layouts[kind, "float"]
    assert layouts["uie-lqg", "double"] == ["x_hat[2]", "x_w", "x_f[1]", "c[4]", "u", "u_c", "d_e_hat"]
    assert layouts["lqg", "double"] == ["x_hat[2]", "x_w", "c[3]", "u", "u_c"]
    assert layouts["pid", "double"] == ["x_i", "x_d", "c[2]", "u", "u_c"]  # only PID state
    longest = max(len("own") + len(s) for s in ("_init", "_init_at", "_reset", "_hold_input"))
    assert longest <= 31 and at.export is not None


def test_simulate_y0_cli_and_its_replay(own, tmp_path):
    d, p = own
    for kind in KINDS:
        out = tmp_path / f"{kind}_y0.parquet"
        r = invoke("simulate", p[kind], "--plant", p["true"], "-r", "step:5:0.5", "--duration", 2,
                   "--y0", 10, "-o", out)
        assert r.exit_code == 0, r.output
        log = read_log(out)
        t, y, u = log.column("t"), log.column("y"), log.column("u")
        assert log.column("r")[0] == 10.0 and log.column("r")[-1] == 15.0
        assert np.abs(y[t < 0.5] - 10.0).max() <= 1e-9 and np.abs(u[t < 0.5]).max() <= 1e-9
        assert log.metadata["options"]["y0"] == 10.0
        r = invoke("replay", p[kind], out, "-o", tmp_path / "rep.parquet")
        assert r.exit_code == 0 and "max |u_replay - u_log| = 0 at" in r.output, r.output


def test_limits_belong_to_the_spec(own, tmp_path):
    _, p = own
    b = PAPER / "models" / "B_catI.yaml"
    for args in (("design", b, "--config", PAPER / "configs" / "table_II_B.yaml"), ("tune-pid", b),
                 ("design", b, "--kind", "lqg")):
        out = tmp_path / "c.yaml"
        r = invoke(*args, "--u-limits", -3, 4.5, "-o", out)
        assert r.exit_code == 0, r.output
        assert at.load(out).u_limits == (-3.0, 4.5)
        assert "u_limits: [-3.0, 4.5]" in out.read_text()
    r = invoke("export", out, "-o", tmp_path / "x", "--u-limits", -3, 4)
    assert r.exit_code == 0 and "differs from the limits the spec records, [-3, 4.5]" in r.output
    assert "#define c_U_MAX (4.0)" in (tmp_path / "x" / "c.h").read_text()
    r = invoke("design", p["nominal"], "--bandwidth", 15, "--u-max", 12, "--step", 5, "--kind",
               "lqg", "--u-limits", -12, 12, "--max-step", 200, "--max-overshoot", 1,
               "-o", tmp_path / "strict.yaml")
    assert r.exit_code == 1 and "recovery binds" in r.output, r.output
    assert not (tmp_path / "strict.yaml").exists()


def test_sweep_rows_flag_the_plants_that_wind_up(own, tmp_path):
    """Type-0 variants of the lead screw, a21 in [-200, 0]: holding 20 mm needs -a21/100 V, so
    beyond +-1 V about half the plants end saturated."""
    _, p = own
    nominal = StateSpaceModel(A=[[0.0, 1.0], [-100.0, -50.0]], B=[[0.0], [2000.0]],
                              C=[[1.0, 0.0]], input=V, output=MM)
    at.save(nominal, tmp_path / "type0.yaml")
    r = invoke("sweep", p["uie-lqg"], "--plant", tmp_path / "type0.yaml", "-r", "step:20:0.5",
               "--duration", 5, "--perturb", "A[2,1]=±100%", "--n", 40, "--seed", 3,
               "--u-limits", -1, 1, "--workers", 1, "--quiet", "-o", tmp_path / "sweep")
    assert r.exit_code == 0, r.output
    from atbmw_tool.io.sweep_parts import read_rows

    rows = read_rows(tmp_path / "sweep")
    a21, wound = rows["A[2,1]"], rows["wound_up"].astype(bool)
    assert rows["stable"].all() and 5 < wound.sum() < 35
    assert wound[a21 < -102].all() and not wound[a21 > -98].any()
    assert f"{int(wound.sum())} wound up" in r.output
    import json

    summary = json.loads((tmp_path / "sweep" / "summary.json").read_text())
    assert summary["wound_up"] == int(wound.sum())
    t = np.arange(0, 5.0005, 1e-3)
    ref = np.where(t >= 0.5, 20.0, 0.0)
    ctrl = at.load(p["uie-lqg"])
    from atbmw_tool.simulation.saturation import saturation_summary

    for i in (int(np.argmax(wound)), int(np.argmin(wound))):
        plant = nominal.replace(A=[[0.0, 1.0], [a21[i], -50.0]])
        run = at.simulate(ctrl, plant, t, ref, u_limits=(-1.0, 1.0))
        assert saturation_summary(run.t, run.y - run.r, run.u, (-1.0, 1.0)).wound_up == wound[i]
