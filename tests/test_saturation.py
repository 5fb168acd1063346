"""Saturation-safe controllers: the anti-windup scheme, the wind-up verdict, the bumpless start.

The scheme is checked against a hand-written per-sample recursion of the controller's
equations (observer fed u_c + (u_s - u), integral conditioned with K_aw = 1/K_r), the
steady state of the bumpless start against python-control's ZOH of the controller, and the
recovery of the paper's Table II UIE-LQG on every Category II plant.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import atbmw_tool as at
from atbmw_tool.synthesis.bumpless import bumpless_state, hold_input, rest_state
from atbmw_tool.synthesis.pid import PidController
from atbmw_tool.errors import SimulationError
from atbmw_tool.models import StateSpaceModel
from atbmw_tool.lti.discretize import zoh
from atbmw_tool.simulation.recovery import RecoveryTargets, check_recovery
from atbmw_tool.simulation.saturation import (resolve_u_limits, saturation_summary,
                                              wound_up_from_sums)

from .conftest import PAPER

ACTUATORS = "BLMNO"
#: The own actuator of the trial: 40/(s (0.02 s + 1)) mm/V.
OWN = StateSpaceModel(A=[[0.0, 1.0], [0.0, -50.0]], B=[[0.0], [2000.0]], C=[[1.0, 0.0]])


def paper_uie(act):
    return at.design_uie_lqg(at.load(PAPER / "models" / f"{act}_catI.yaml"),
                             at.load(PAPER / "configs" / f"table_II_{act}.yaml"))


def cat_ii(act):
    return at.load(PAPER / "models" / f"{act}_catII.yaml")


@pytest.fixture(scope="module")
def own_uie():
    """The trial's UIE-LQG: designed by targets at 15 rad/s, PM 45 deg, 12 V for a 5 mm step."""
    from atbmw_tool.tuning.targets import DesignTargets, design_to_targets

    res = design_to_targets(OWN, DesignTargets(bandwidth=15.0, phase_margin=45.0, u_max=12.0,
                                               step=5.0), kind="uie-lqg")
    assert res.success, res.message
    return res.controller


def step(t0=0.5, amp=20.0, T=6.0, dt=1e-3):
    t = np.arange(int(round(T / dt)) + 1) * dt
    return t, np.where(t >= t0, amp, 0.0)


# ----------------------------------------------------------------- the scheme

def test_anti_windup_gains_follow_the_stated_rules(own_uie):
    g = own_uie.gains
    K_r, K_w = float(g.K_r[0, 0]), float(g.K_w[0, 0])
    Ti = K_r / -K_w  # the LQI's integral time
    assert Ti > 0 and own_uie.anti_windup_gain == pytest.approx(1.0 / (-K_w * Ti), rel=1e-15)
    k = own_uie.as_lti()
    assert k.input_names == ("r", "y", "aw")
    np.testing.assert_array_equal(k.B[:2, 2], OWN.B[:, 0])    # the observer sees u_c + aw
    assert k.B[2, 2] == 1.0 / K_r and not np.any(k.B[3:, 2])  # x_w conditioned; filter not fed
    kd = own_uie.as_lti(1e-3)
    Ad, Bd = zoh(OWN.A, OWN.B, 1e-3)
    np.testing.assert_array_equal(kd.B[:2, 2], Bd[:, 0])
    assert kd.B[2, 2] == pytest.approx(1e-3 / K_r, rel=1e-15)
    off = replace(own_uie, anti_windup=False)
    assert off.as_lti().input_names == ("r", "y") and off.anti_windup_gain == 0.0
    pid = PidController(K_P=4.0, K_I=2.0, K_D=0.5, N=40.0)  # Tt = sqrt(Ti Td) (Astrom-Hagglund)
    assert pid.anti_windup_gain == pytest.approx(1.0 / np.sqrt(2.0 * 0.125), rel=1e-15)


def _recursion(ctrl, plant, r, lo, hi, dt=1e-3):
    """The controller's equations sample by sample, written out (not its state-space form)."""
    m, g, f = ctrl.nominal_model, ctrl.gains, ctrl.filter
    Ad, Bd = zoh(m.A, m.B, dt)
    _, Gamma = zoh(m.A, np.eye(m.n_states), dt)
    Ld = (Gamma @ g.L)[:, 0]
    Phi, Gf = zoh(f.A_f, f.B_f, dt)
    Pd, Pb = zoh(plant.A, plant.B, dt)
    K_x, K_w, K_r, K_d = g.K_x[0], g.K_w[0, 0], g.K_r[0, 0], g.K_d[0, 0]
    x, xh, xw, xf = np.zeros(plant.n_states), np.zeros(m.n_states), 0.0, np.zeros(f.order)
    ys, us = [], []
    for ri in r:
        y = plant.C[0] @ x
        e_y = y - m.C[0] @ xh
        d = f.C_f[0] @ xf + K_d * e_y
        u_c = -K_x @ xh - K_w * xw + K_r * ri
        u = u_c - d
        u_s = min(max(u, lo), hi)
        xh = Ad @ xh + Bd[:, 0] * (u_c + (u_s - u)) + Ld * e_y   # what reached the plant
        xw = xw + dt * ((ri - y) + (u_s - u) / K_r)               # the realizable reference
        xf = Phi @ xf + Gf[:, 0] * d
        x = Pd @ x + Pb[:, 0] * u_s
        ys.append(y)
        us.append(u_s)
    return np.array(ys), np.array(us)


def test_saturated_run_equals_the_written_out_scheme(own_uie):
    t, r = step(amp=20.0, T=4.0)
    run = at.simulate(own_uie, OWN, t, r, u_limits=(-1.0, 1.0))
    y, u = _recursion(own_uie, OWN, r, -1.0, 1.0)
    assert np.mean(np.abs(run.u) == 1.0) > 0.1  # saturated a good part of the run
    np.testing.assert_allclose(run.u, u, rtol=0, atol=1e-10)
    np.testing.assert_allclose(run.y, y, rtol=0, atol=1e-10 * 20)


def test_without_saturation_nothing_changes(own_uie):
    """aw = 0 unless u_s != u: bit for bit the controller without the anti-windup input."""
    t, r = step(amp=1.0, T=3.0)
    off = replace(own_uie, anti_windup=False)
    for kw in ({}, {"u_limits": (-1e6, 1e6)}, {"mode": "continuous"}):
        a, b = at.simulate(own_uie, OWN, t, r, **kw), at.simulate(off, OWN, t, r, **kw)
        assert a.u.tobytes() == b.u.tobytes() and a.y.tobytes() == b.y.tobytes(), kw
    plants = [OWN.replace(B=OWN.B * s) for s in (0.8, 1.2)]
    a, b = (at.simulate_batch(c, plants, t, r, u_limits=(-1e6, 1e6)) for c in (own_uie, off))
    assert a.rms_error.tobytes() == b.rms_error.tobytes()
    assert not a.wound_up.any() and not a.saturated_fraction.any()


@pytest.mark.parametrize("mode", ["discrete", "continuous"])
def test_the_uie_lqg_recovers_where_it_wound_up(own_uie, mode):
    t, r = step(amp=20.0, T=6.0)
    kw = dict(u_limits=(-1.0, 1.0), mode=mode, substeps=4)
    fixed = at.simulate(own_uie, OWN, t, r, **kw)
    before = at.simulate(replace(own_uie, anti_windup=False), OWN, t, r, **kw)
    e, e0 = fixed.y - fixed.r, before.y - before.r
    after = t >= 3.0
    assert np.abs(e[after]).max() <= 0.4 and np.max(e) <= 0.25 * 20
    assert np.abs(e0[after]).max() > 4.0  # the observer fed u_c: it drifts away
    lim = (-1.0, 1.0)
    assert not saturation_summary(t, e, fixed.u, lim).wound_up
    assert saturation_summary(t, e0, before.u, lim).wound_up


# ----------------------------------------------------------------- the wind-up verdict

def test_wound_up_both_ways():
    t = np.arange(1000) * 1e-3
    grows = saturation_summary(t, 5.0 + 1000 * t, np.full(t.size, 12.0), (-12.0, 12.0))
    assert grows.wound_up and grows.tail_fraction == 1.0
    assert grows.warning("mm") == ("u saturated 100 % of the last 0.1 s and |e| grew from 5 to "
                                   "1004 mm: the loop winds up")
    e = 200.0 * np.exp(-5 * t)
    u = np.where(t < 0.3, 12.0, 3.0)
    settles = saturation_summary(t, e, u, (-12.0, 12.0))
    assert not settles.wound_up and settles.warning() is None
    assert settles.fraction == pytest.approx(0.3) and settles.tail_fraction == 0.0
    assert settles.line() == "u limits [-12, 12]: saturated 30 % of the run, 0 % of the last 0.1 s"
    # ends at the limit with a small error: it cannot hold the output (ends saturated)
    held = saturation_summary(t, np.full(t.size, 0.5), np.full(t.size, 12.0), (-12.0, 12.0))
    assert held.wound_up
    # noise around a settled output is no growth
    noisy = saturation_summary(t, np.where(t < 0.01, 1.0, 0.001), np.where(t < 0.01, 12.0, 0.0),
                               (-12.0, 12.0))
    assert not noisy.wound_up
    assert not saturation_summary(t, e, u, None).wound_up
    assert wound_up_from_sums([5.0, -1.0], [900.0, 0.0], [900.0, 0.0], [0.0, 0.0], 10).tolist() \
        == [True, False]


def test_batch_wound_up_matches_single_runs(own_uie):
    """Type-0 variants a in [0, 200]: holding 20 mm needs a/100 V, beyond 1 V for a > 100."""
    plants = [OWN.replace(A=[[0, 1], [-a, -50]]) for a in (0.0, 50.0, 90.0, 130.0, 200.0)]
    t, r = step(amp=20.0, T=5.0)
    batch = at.simulate_batch(own_uie, plants, t, r, u_limits=(-1.0, 1.0))
    single = [saturation_summary(t, s.y - s.r, s.u, (-1.0, 1.0)).wound_up
              for s in (at.simulate(own_uie, p, t, r, u_limits=(-1.0, 1.0)) for p in plants)]
    assert batch.wound_up.tolist() == single == [False, False, False, True, True]
    assert batch.stable.all()


def test_resolve_u_limits():
    assert resolve_u_limits(None).limits is None
    assert resolve_u_limits((-12, 12)).limits == (-12.0, 12.0)
    same = resolve_u_limits((-12, 12), (-12, 12))
    assert same.source == "--u-limits" and same.warning is None
    log = resolve_u_limits((-12, 12), fallback=(-5, 5))
    assert log.limits == (-5.0, 5.0) and "log metadata [-5, 5] differs" in log.warning
    assert resolve_u_limits(None, (-1, 1)).warning is None  # the spec records none
    with pytest.raises(SimulationError, match="u_limits must be two finite numbers"):
        resolve_u_limits(None, (5, -5))


# ----------------------------------------------------------------- recovery, paper actuators

@pytest.mark.parametrize("act", ACTUATORS)
def test_table_ii_uie_lqg_recovers_on_cat_ii(act):
    """2 mm step, limits at half the unsaturated peak |u| (all far above the holding voltage
    at 2 mm, so no case is excluded): settled within 2 % 3 s after the step, overshoot <= 25 %."""
    ctrl, plant = paper_uie(act), cat_ii(act)
    t, r = step(amp=2.0, T=6.0)
    peak = np.abs(at.simulate(ctrl, plant, t, r).u).max()
    lim = 0.5 * peak
    assert abs(hold_input(plant, 2.0)) < 0.05 * lim
    run = at.simulate(ctrl, plant, t, r, u_limits=(-lim, lim))
    e = run.y - run.r
    assert np.mean(np.abs(run.u) >= lim) > 0.005  # saturated for a while
    assert np.abs(e[t >= 3.5]).max() <= 0.02 * 2.0
    assert np.max(e) <= 0.25 * 2.0
    res = check_recovery(ctrl, {act: plant}, RecoveryTargets(u_limits=(-lim, lim), max_step=2.0,
                                                             settling_time=3.0))
    assert res.success, res.message


def test_recovery_fails_and_says_why(own_uie):
    targets = RecoveryTargets(u_limits=(-1.0, 1.0), max_step=20.0)
    ok = check_recovery(own_uie, {"own": OWN}, targets)
    assert ok.success and [c.step for c in ok.cases] == [20.0, -20.0]
    bad = check_recovery(replace(own_uie, anti_windup=False), {"own": OWN}, targets)
    assert not bad.success and bad.failed[0].startswith("recovery (2 of 2 steps; own +20: ")
    assert all(c.wound_up for c in bad.cases)
    strict = check_recovery(own_uie, {"own": OWN}, replace(targets, max_overshoot=0.0))
    assert not strict.success and "overshoot" in strict.cases[0].note
    assert check_recovery(own_uie, {"own": OWN}, replace(targets, settling_time=0.2)).failed
    with pytest.raises(SimulationError, match="--max-overshoot"):
        RecoveryTargets(u_limits=(-1, 1), max_step=1.0, max_overshoot=-1.0)


# ----------------------------------------------------------------- the bumpless start

@pytest.mark.parametrize("which", ["uie_lqg", "lqg", "pid"])
def test_bumpless_state_is_the_sampled_controllers_steady_state(own_uie, which):
    import control

    ctrl = {"uie_lqg": own_uie, "lqg": own_uie.without_uie(),
            "pid": PidController(K_P=2.0, K_I=3.0, K_D=0.1, N=60.0, b=0.7, c=0.4)}[which]
    y0, u0 = 10.0, 0.3
    x = bumpless_state(ctrl, y0, u0)
    K = control.c2d(ctrl.as_lti().to_control(), 1e-3, "zoh")  # an independent ZOH
    A, B, C, D = (np.asarray(M) for M in (K.A, K.B, K.C, K.D))
    w = np.array([y0, y0, 0.0][:B.shape[1]])
    np.testing.assert_allclose(A @ x + B @ w, x, rtol=0, atol=1e-9 * max(1, np.abs(x).max()))
    assert (C @ x + D @ w)[0] == pytest.approx(u0, abs=1e-9)


def test_bumpless_uie_estimates_the_load_it_holds(own_uie):
    """At rest with a measured u0 the nominal model does not need, d_e_hat is what u0 holds."""
    x = bumpless_state(own_uie, 10.0, 0.25)
    np.testing.assert_allclose(x[:2], rest_state(OWN, 10.0)[0], atol=1e-9)
    k = own_uie.as_lti()
    d_e_hat = k.C[2] @ x + (k.D[2, 0] + k.D[2, 1]) * 10.0
    assert d_e_hat == pytest.approx(-0.25, abs=1e-9)
    b = at.load(PAPER / "models" / "B_catI.yaml")
    assert hold_input(b, 10.0) == pytest.approx(-0.006 / (0.099 * 14.75 + 11.36), rel=1e-9)


def test_simulate_y0_starts_at_rest(own_uie):
    plant = cat_ii("B")  # open-loop unstable: held at 10 mm by -1.64 V
    ctrl = paper_uie("B")
    t = np.arange(0, 2.0, 1e-3)
    r = np.full(t.size, 10.0)
    run = at.simulate(ctrl, plant, t, r, y0=10.0)
    _, u_hold = rest_state(plant, 10.0)
    assert run.info["y0"] == 10.0 and run.info["u0"] == u_hold
    assert np.abs(run.y - 10.0).max() <= 1e-9 and np.abs(run.u - u_hold).max() <= 1e-9
    cold = at.simulate(ctrl, plant, t, r, x0=rest_state(plant, 10.0)[0])  # zero controller state
    assert np.abs(cold.y - 10.0).max() > 1.0
    with pytest.raises(SimulationError, match="x0 or y0"):
        at.simulate(ctrl, plant, t, r, y0=10.0, x0=[0.0, 0.0])
