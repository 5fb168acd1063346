"""A discrete plant (``domain: discrete``) at the controller's dt in simulate and check.

References are independent of the code under test: a plain numpy loop of the controller's
``to_control(dt)`` around the model's own (A, B, C), scipy's ``cont2discrete`` (ZOH) of a
continuous plant, and ``at.margins`` of the sampled loop.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.signal import cont2discrete

import atbmw_tool as at
from atbmw_tool.errors import SimulationError
from atbmw_tool.simulation.stability import closed_loop_stability

from .conftest import PAPER, ROOT, invoke, ok


STRUTS = ("B", "L", "M", "N", "O")


# ----------------------------------------------------------------- fixtures

@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """L's Table II UIE-LQG, its Category I plant P, ZOH c2d(P) at 1 ms and at 2 ms."""
    d = tmp_path_factory.mktemp("discrete_plant")
    ok("design", PAPER / "models" / "L_catI.yaml", "--config", PAPER / "configs" / "table_II_L.yaml",
       "-q", "-o", d / "L.yaml")
    P = at.load(PAPER / "models" / "L_catI.yaml")
    for dt, name in ((1e-3, "c2d.yaml"), (2e-3, "c2d_2ms.yaml")):
        Ad, Bd, Cd, Dd, _ = cont2discrete((P.A, P.B, P.C, P.D), dt, method="zoh")
        at.save(at.StateSpaceModel(A=Ad, B=Bd, C=Cd, D=Dd, dt=dt, input=P.input, output=P.output),
                d / name)
    return d


@pytest.fixture(scope="module")
def wing(tmp_path_factory):
    """Strut L of the wing prototype with the other struts under their controllers (the CLI's
    ``wing linearize --others closed``): a discrete model at 1 ms."""
    d = tmp_path_factory.mktemp("wing_closed")
    for s in STRUTS:
        ok("design", PAPER / "models" / f"{s}_catI.yaml", "--config",
           PAPER / "configs" / f"table_II_{s}.yaml", "-q", "-o", d / f"{s}.yaml")
    args = [a for s in STRUTS for a in ("-c", f"{s}={d / f'{s}.yaml'}")]
    ok("wing", "linearize", ROOT / "configs" / "wing" / "prototype.yaml", "--at", "L", "--others",
       "closed", *args, "-o", d / "L_closed.yaml")
    return d


def numpy_loop(ctrl, model, r, u_limits=None):
    """The sampled loop by hand: ``y = C x``, the controller's ``to_control(dt)`` maps
    ``(r, y, u_s - u)`` to ``u``, the plant gets ``u_s = sat(u)``: ``x+ = A x + B u_s``."""
    k = ctrl.to_control(ctrl.dt)
    Ak, Bk, Ck, Dk = (np.asarray(m, dtype=float) for m in (k.A, k.B, k.C, k.D))
    A, B, C = (np.asarray(m, dtype=float) for m in (model.A, model.B, model.C))
    lo, hi = u_limits if u_limits is not None else (-np.inf, np.inf)
    x, xk = np.zeros(A.shape[0]), np.zeros(Ak.shape[0])
    ys, us = np.empty(r.size), np.empty(r.size)
    for i, ri in enumerate(r):
        y = float(C[0] @ x)
        u = float(Ck[0] @ xk + Dk[0, 0] * ri + Dk[0, 1] * y)
        us_ = min(max(u, lo), hi)
        w = np.array([ri, y, us_ - u])[:Bk.shape[1]]
        xk = Ak @ xk + Bk @ w
        x = A @ x + B[:, 0] * us_
        ys[i], us[i] = y, us_
    return ys, us


# ----------------------------------------------------------------- simulate

@pytest.mark.parametrize("u_limits", [None, (-3.0, 3.0)])
def test_simulate_steps_the_discrete_model_as_is(files, u_limits):
    ctrl, model = at.load(files / "L.yaml"), at.load(files / "c2d.yaml")
    t = np.arange(0, 1.5, 1e-3)
    r = np.where(t >= 0.1, 2.0, 0.0)
    res = at.simulate(ctrl, model, t, r, u_limits=u_limits)
    y, u = numpy_loop(ctrl, model, r, u_limits)
    assert np.max(np.abs(res.y - y)) <= 1e-12 * max(1.0, np.abs(y).max())
    assert np.max(np.abs(res.u - u)) <= 1e-12 * max(1.0, np.abs(u).max())
    if u_limits is not None:
        assert np.abs(u).max() == pytest.approx(3.0)  # the limits bind: anti-windup is exercised


def test_simulate_on_c2d_equals_simulate_on_the_continuous_plant(files):
    ctrl = at.load(files / "L.yaml")
    P, Pd = at.load(PAPER / "models" / "L_catI.yaml"), at.load(files / "c2d.yaml")
    t = np.arange(0, 2, 1e-3)
    r = np.where(t >= 0.2, 5.0, 0.0) - np.where(t >= 1.2, 8.0, 0.0)
    a, b = at.simulate(ctrl, P, t, r), at.simulate(ctrl, Pd, t, r)
    assert np.max(np.abs(a.y - b.y)) <= 1e-10 * np.ptp(a.y)
    assert np.max(np.abs(a.u - b.u)) <= 1e-10 * np.ptp(a.u)
    assert np.ptp(a.y) > 7.0  # from 5 to -3


def test_stability_of_the_discrete_model_uses_its_matrices(files):
    """The spectral radius equals that of the closed loop built by hand from (A, B, C)."""
    ctrl, model = at.load(files / "L.yaml"), at.load(files / "c2d.yaml")
    k = ctrl.to_control(ctrl.dt)
    Ak, Bk, Ck, Dk = (np.asarray(m, dtype=float) for m in (k.A, k.B, k.C, k.D))
    A, B, C = model.A, model.B, model.C
    # r = 0, aw = 0 (no limits): u = Ck xk + Dk_y C x, x+ = A x + B u, xk+ = Ak xk + Bk_y C x
    top = np.hstack([A + Dk[0, 1] * B @ C, B @ Ck[:1]])
    bot = np.hstack([Bk[:, 1:2] @ C, Ak])
    rho = np.abs(np.linalg.eigvals(np.vstack([top, bot]))).max()
    got = closed_loop_stability(ctrl, model, dt=1e-3)
    assert got.stable and rho < 1
    assert np.abs(got.poles).max() == pytest.approx(rho, abs=1e-12)


def test_bumpless_start_at_rest_on_a_discrete_plant(files):
    ctrl, model = at.load(files / "L.yaml"), at.load(files / "c2d.yaml")
    t = np.arange(0, 0.5, 1e-3)
    res = at.simulate(ctrl, model, t, np.full(t.size, 4.0), y0=4.0)
    # the rest of x = A x + B u, y = C x = 4, solved here
    n = model.n_states
    M = np.block([[model.A - np.eye(n), model.B], [model.C, np.zeros((1, 1))]])
    z = np.linalg.solve(M, np.r_[np.zeros(n), 4.0])
    assert np.max(np.abs(res.y - 4.0)) <= 1e-9
    assert np.max(np.abs(res.u - z[n])) <= 1e-9 * max(1.0, abs(z[n]))


def test_the_cli_simulates_a_discrete_plant(files, tmp_path):
    out = tmp_path / "x.parquet"
    ok("simulate", files / "L.yaml", "--plant", files / "c2d.yaml", "-r", "step:1",
       "--duration", "1", "-o", out)
    import pandas as pd

    log = pd.read_parquet(out)
    ctrl, model = at.load(files / "L.yaml"), at.load(files / "c2d.yaml")
    y, _ = numpy_loop(ctrl, model, log["r"].to_numpy())
    assert np.max(np.abs(log["y"].to_numpy() - y)) <= 1e-12 * np.abs(y).max()


# ----------------------------------------------------------------- check

def _json(*args):
    r = invoke("check", *args, "--json")
    assert r.exit_code in (0, 1), r.output
    return json.loads(r.stdout)


SAMPLED_KEYS = ("phase_margin", "gain_crossover_frequency", "upward_gain_margin_db",
                "delay_margin", "Ms", "Mt", "bandwidth", "spectral_radius")


def test_check_on_c2d_gives_the_sampled_margins_of_the_continuous_plant(files):
    cont = _json(files / "L.yaml", "--plant", PAPER / "models" / "L_catI.yaml")
    disc = _json(files / "L.yaml", "--plant", files / "c2d.yaml")
    a, b = cont["loops"]["sampled"], disc["loops"]["sampled"]
    for key in SAMPLED_KEYS:
        assert b[key] == pytest.approx(a[key], rel=1e-9), key
    assert disc["noise"]["gain"] == pytest.approx(cont["noise"]["gain"], rel=1e-9)
    assert disc["overshoot"] == pytest.approx(cont["overshoot"], rel=1e-9, abs=1e-9)
    assert "continuous" in cont["loops"] and cont["small_gain"] is not None
    assert list(disc["loops"]) == ["sampled"] and disc["small_gain"] is None
    text = ok("check", files / "L.yaml", "--plant", files / "c2d.yaml").stdout
    skipped = [ln for ln in text.splitlines() if ln.startswith("not computed:")]
    assert len(skipped) == 1 and "continuous-time plant" in skipped[0] and "(A.16)" in skipped[0]
    assert "continuous" not in text.replace(skipped[0], "")
    assert "Traceback" not in text


def test_the_wing_model_runs_and_its_margins_are_at_margins(wing, tmp_path):
    ctrl, model = at.load(wing / "L.yaml"), at.load(wing / "L_closed.yaml")
    assert model.dt == pytest.approx(1e-3) and model.n_states >= 20
    ref = at.margins(ctrl, model)
    got = _json(wing / "L.yaml", "--plant", wing / "L_closed.yaml")["loops"]["sampled"]
    for key in ("phase_margin", "gain_crossover_frequency", "upward_gain_margin_db",
                "delay_margin", "Ms"):
        assert got[key] == pytest.approx(getattr(ref, key), rel=1e-12), key
    out = tmp_path / "x.parquet"
    ok("simulate", wing / "L.yaml", "--plant", wing / "L_closed.yaml", "-r", "step:1",
       "--duration", "2", "-o", out)
    import pandas as pd

    log = pd.read_parquet(out)
    y, _ = numpy_loop(ctrl, model, log["r"].to_numpy())
    assert np.max(np.abs(log["y"].to_numpy() - y)) <= 1e-12 * np.abs(y).max()
    assert abs(y[-1] - 1.0) < 0.05  # it tracks the step


# ----------------------------------------------------------------- bad input

def _one_line(r):
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert r.exit_code == 1 and len(lines) == 1 and "Traceback" not in r.output, r.output
    return lines[0]


def test_a_discrete_plant_at_another_dt_is_refused(files, tmp_path):
    out = tmp_path / "x.parquet"
    line = _one_line(invoke("simulate", files / "L.yaml", "--plant", files / "c2d_2ms.yaml",
                            "-r", "step:1", "--duration", "1", "-o", out))
    assert "dt = 0.002 s" in line and "0.001" in line
    assert not out.exists()
    line = _one_line(invoke("check", files / "L.yaml", "--plant", files / "c2d_2ms.yaml"))
    assert "dt = 0.002 s" in line and "0.001" in line


def test_the_continuous_mode_with_a_discrete_plant_is_refused(files, tmp_path):
    out = tmp_path / "x.parquet"
    line = _one_line(invoke("simulate", files / "L.yaml", "--plant", files / "c2d.yaml", "-r",
                            "step:1", "--duration", "1", "--mode", "continuous", "-o", out))
    assert "continuous-time plant" in line and "dt = 0.001 s" in line
    assert not out.exists()
    line = _one_line(invoke("check", files / "L.yaml", "--plant", files / "c2d.yaml",
                            "--continuous"))
    assert "continuous-time plant" in line and "--continuous" in line


def test_the_library_refuses_what_it_cannot_run_as_is(files):
    ctrl, model = at.load(files / "L.yaml"), at.load(files / "c2d.yaml")
    t = np.arange(0, 0.1, 1e-3)
    with pytest.raises(SimulationError, match="dt"):
        at.simulate_batch(ctrl, [model], t, np.ones_like(t))
    with pytest.raises(SimulationError, match="dt = 0.002"):
        at.simulate(ctrl, at.load(files / "c2d_2ms.yaml"), t, np.ones_like(t))
    with pytest.raises(SimulationError, match="continuous-time plant"):
        at.simulate(ctrl, model, t, np.ones_like(t), mode="continuous")


def test_the_small_gain_test_refuses_a_discrete_plant(files):
    from atbmw_tool.analysis.robustness import check_robustness
    from atbmw_tool.errors import DesignError

    with pytest.raises(DesignError, match=r"continuous-time plant.*dt = 0\.001 s"):
        check_robustness(at.load(files / "L.yaml"), at.load(files / "c2d.yaml"))
