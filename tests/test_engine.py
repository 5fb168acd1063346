"""Closed-loop simulator: exactness, UIE behaviour of the paper's Figs. 6-8, batch, errors,
unstable loops (refused, or run with a warning)."""

import warnings

import control
import numpy as np
import pytest

import atbmw_tool as at
from atbmw_tool.errors import AtbmwWarning, SimulationError, SimulationFailure
from atbmw_tool.io.convert import load
from atbmw_tool.models import StateSpaceModel
from atbmw_tool.simulation.engine import SimulationOptions, StartState, simulate, simulate_batch
from atbmw_tool.simulation.metrics import nrte, rms
from atbmw_tool.simulation.references import scenario
from atbmw_tool.timegrid import resampled_onto

from .conftest import PAPER, invoke, ok

MODELS = PAPER / "models"
CONFIGS = PAPER / "configs"


def paper_ctrl(act="B"):
    return at.design_uie_lqg(at.load(PAPER / "models" / f"{act}_catI.yaml"),
                             at.load(PAPER / "configs" / f"table_II_{act}.yaml"))


def plant(act, cat):
    return at.load(PAPER / "models" / f"{act}_cat{cat}.yaml")


def exact_discrete_run(ctrl, model, r, d, dt):
    """Reference: python-control's c2d of the plant, then the plain sample recursion."""
    K = ctrl.as_lti(dt)
    P = control.c2d(model.to_control(), dt, method="zoh")
    x = np.zeros(P.nstates)
    xi = np.zeros(K.A.shape[0])
    ys, us, des = [], [], []
    for k in range(r.size):
        y = (P.C @ x)[0]
        out = K.C @ xi + K.D[:, :2] @ np.array([r[k], y])  # no saturation: aw = 0
        ys.append(y)
        us.append(out[0])
        des.append(out[2])
        xi = K.A @ xi + K.B[:, :2] @ np.array([r[k], y])
        x = P.A @ x + P.B[:, 0] * (out[0] + d[k])
    return np.array(ys), np.array(us), np.array(des)


def test_lti_run_equals_exact_discrete_solution():
    ctrl = paper_ctrl("B")
    t, r = scenario("high-lift", duration=20.0, actuator="B")
    d = 0.3 * np.sin(0.7 * t)
    res = simulate(ctrl, plant("B", "II"), t, r, disturbance=d)
    y, u, de = exact_discrete_run(ctrl, plant("B", "II"), r, d, 1e-3)
    scale = np.abs(y).max()
    assert np.abs(res.y - y).max() <= 1e-9 * scale
    assert np.abs(res.u - u).max() <= 1e-9 * np.abs(u).max()
    assert np.abs(res.d_e_hat - de).max() <= 1e-9 * np.abs(de).max()
    # the per-sample loop (forced by inert saturation) agrees too
    loop = simulate(ctrl, plant("B", "II"), t, r, disturbance=d, options=SimulationOptions(u_limits=(-1e9, 1e9)))
    assert loop.info["path"] == "loop" and res.info["path"] == "linear"
    assert np.abs(loop.y - y).max() <= 1e-9 * scale


def test_uie_cancels_constant_input_disturbance():
    ctrl = paper_ctrl("M")
    # The slow integral-action pole (about -0.002 rad/s) sets how long the last transient
    # lingers, so run to steady state: 3000 s at 5 ms.
    dt = 5e-3
    t = np.arange(0, 3000.0 + 1e-9, dt)
    res = simulate(ctrl, plant("M", "I"), t, np.zeros_like(t), disturbance=np.full_like(t, 2.0), options=SimulationOptions(dt=dt))
    assert np.abs(res.y[-1000:]).max() < 1e-6
    assert res.d_e_hat[-1] == pytest.approx(2.0, rel=1e-6)
    # After 30 s the UIE has removed the disturbance's effect; the plain LQG has not.
    k30 = int(30 / dt)
    lqg = simulate(ctrl.without_uie(), plant("M", "I"), t[: k30 + 1], np.zeros(k30 + 1), disturbance=np.full(k30 + 1, 2.0), options=SimulationOptions(dt=dt))
    assert abs(lqg.y[-1]) > 100 * abs(res.y[k30])


def test_no_mismatch_no_disturbance_keeps_d_e_hat_zero():
    """Paper Fig. 7: without un-modelled dynamics d_e_hat stays at 0."""
    ctrl = paper_ctrl("B")
    t, r = scenario("high-lift", actuator="B")
    res = simulate(ctrl, plant("B", "I"), t, r)
    assert np.abs(res.d_e_hat).max() < 1e-9 * np.abs(res.u).max()
    np.testing.assert_allclose(res.u, res.u_c, atol=1e-9 * np.abs(res.u).max())


def test_mismatch_is_absorbed_by_d_e_hat_not_u_c():
    """Paper Fig. 8: u_c barely changes with mismatch while d_e_hat absorbs it."""
    ctrl = paper_ctrl("B")
    t, r = scenario("high-lift", actuator="B")
    run_I = simulate(ctrl, plant("B", "I"), t, r)
    run_II = simulate(ctrl, plant("B", "II"), t, r)
    du_c = rms(run_II.u_c - run_I.u_c)
    assert du_c < 0.05 * rms(run_II.d_e_hat)
    assert rms(run_II.d_e_hat) > 0.1 * rms(run_II.u)
    # and the tracking deviation is small: the paper's Table IV claim
    assert nrte(run_I.y, run_II.y, r) < 6.0
    lqg_I = simulate(ctrl.without_uie(), plant("B", "I"), t, r)
    lqg_II = simulate(ctrl.without_uie(), plant("B", "II"), t, r)
    assert nrte(lqg_I.y, lqg_II.y, r) > 5 * nrte(run_I.y, run_II.y, r)


def test_saturation_quantization_noise():
    ctrl = paper_ctrl("L")
    t, r = scenario("step:5", duration=3.0)
    res = simulate(ctrl, plant("L", "II"), t, r, options=SimulationOptions(u_limits=(-2.0, 2.0), quantization=0.1, noise_std=0.01, seed=7))
    assert res.u.max() <= 2.0 and res.u.min() >= -2.0 and res.u_c.max() > 2.0
    q = res.y_meas / 0.1
    np.testing.assert_allclose(q, np.round(q), atol=1e-9)
    again = simulate(ctrl, plant("L", "II"), t, r, options=SimulationOptions(u_limits=(-2.0, 2.0), quantization=0.1, noise_std=0.01, seed=7))
    np.testing.assert_array_equal(res.y, again.y)
    other = simulate(ctrl, plant("L", "II"), t, r, options=SimulationOptions(u_limits=(-2.0, 2.0), quantization=0.1, noise_std=0.01, seed=8))
    assert not np.array_equal(res.y_meas, other.y_meas)


def test_continuous_mode_converges_to_discrete_as_dt_shrinks():
    ctrl = paper_ctrl("N")
    t, r = scenario("case2", duration=10.0)
    errs = []
    for dt in (1e-3, 2.5e-4):
        # same reference in both, so only the controller's sampling differs; simulate refuses a
        # grid of another step than dt, so the 1 ms reference is resampled here, explicitly
        tt, rr = resampled_onto(t, r, dt)
        cont = simulate(ctrl, plant("N", "II"), tt, rr, options=SimulationOptions(mode="continuous", dt=dt))
        disc = simulate(ctrl, plant("N", "II"), tt, rr, options=SimulationOptions(dt=dt))
        errs.append(np.abs(disc.y - cont.y).max())
    assert errs[1] < 0.35 * errs[0]
    # the continuous loop with nonlinear elements (sub-stepped) agrees with its exact form
    fine = simulate(ctrl, plant("N", "II"), t, r, options=SimulationOptions(mode="continuous", u_limits=(-1e9, 1e9), substeps=20))
    exact = simulate(ctrl, plant("N", "II"), t, r, options=SimulationOptions(mode="continuous"))
    assert np.abs(fine.y - exact.y).max() < 0.1 * errs[0]


def test_batch_matches_single_runs():
    ctrl = paper_ctrl("O")
    t, r = scenario("high-lift", duration=20.0, actuator="O")
    base = plant("O", "II")
    plants = [base.replace(A=base.A * s) for s in (1.0, 0.9, 1.1)]
    res = simulate_batch(ctrl, plants, t, r, options=SimulationOptions(u_limits=(-10, 10)))
    y_I = simulate(ctrl, plant("O", "I"), t, r, options=SimulationOptions(u_limits=(-10, 10))).y
    for j, p in enumerate(plants):
        single = simulate(ctrl, p, t, r, options=SimulationOptions(u_limits=(-10, 10)))
        assert res.rms_error[j] == pytest.approx(rms(single.y - r), rel=1e-9)
        assert res.nrte[j] == pytest.approx(nrte(y_I, single.y, r), rel=1e-9)
        assert res.max_abs_u[j] == pytest.approx(np.abs(single.u).max(), rel=1e-9)
    assert res.stable.all()


def test_batch_marks_blowups():
    ctrl = paper_ctrl("B")
    t, r = scenario("step", duration=5.0)
    bad = StateSpaceModel(A=[[0, 1], [400.0, 50.0]], B=[[0.0], [-30.0]], C=[[1, 0]])
    res = simulate_batch(ctrl, [plant("B", "II"), bad], t, r)
    assert list(res.stable) == [True, False] and np.isnan(res.nrte[1])


def test_blowup_reports_time():
    ctrl = paper_ctrl("B")
    t, r = scenario("step", duration=30.0)
    bad = StateSpaceModel(A=[[0, 1], [400.0, 50.0]], B=[[0.0], [-30.0]], C=[[1, 0]])
    with pytest.raises(SimulationFailure, match=r"blew up: non-finite state at t = [0-9.]+ s"):
        simulate(ctrl, bad, t, r, options=SimulationOptions(u_limits=(-1e300, 1e300), check_every=10))


@pytest.mark.parametrize("t,r,match", [
    ([0, 1, 0.5, 2], [0, 0, 0, 0], "not strictly increasing"),
    ([0, 1, 2, 3], [0, np.nan, 0, 0], r"r contains NaN or Inf \(first at t = 1 s\)"),
    ([0, 1], [0], "differ in length"),
])
def test_bad_reference(t, r, match):
    with pytest.raises(SimulationError, match=match):
        simulate(paper_ctrl("B"), plant("B", "II"), np.array(t, float), np.array(r, float))


def test_unit_mismatch_is_an_error():
    p = plant("B", "II")
    from atbmw_tool.models import Signal

    with pytest.raises(SimulationError, match="output unit 'm' differs"):
        simulate(paper_ctrl("B"), p.replace(output=Signal("position", "m")), [0, 1], [0, 0])


def test_scenarios():
    t, r = scenario("case2")
    assert t[-1] == pytest.approx(30.0) and r[0] == pytest.approx(0.0, abs=1e-12)
    assert r.max() == pytest.approx(6.0) and t[np.argmax(r)] == pytest.approx(15.0)
    t, r = scenario("high-lift", actuator="B")
    assert t.size == 60001 and np.abs(np.diff(r, 2)).max() < 1e-6  # smooth (C2)
    with pytest.raises(at.AtbmwError, match="unknown scenario"):
        scenario("sine")
    with pytest.raises(at.AtbmwError, match="needs an actuator"):
        scenario("high-lift")


# ----------------------------------------------------------------- hardening

@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_seed_must_be_a_non_negative_integer(seed):
    t, r = scenario("step", duration=0.1)
    with pytest.raises(SimulationError, match="seed must be a non-negative integer"):
        simulate(paper_ctrl(), plant("B", "II"), t, r, options=SimulationOptions(noise_std=0.01, seed=seed))


def test_run_length_is_refused_before_allocation():
    from atbmw_tool.errors import DataError
    from atbmw_tool.timegrid import MAX_SIMULATION_SAMPLES, check_run_length

    assert check_run_length(60.0, 1e-3) == 60_001
    with pytest.raises(DataError, match=r"duration 1e\+09 s at dt = 0.001 s is 1e\+12 samples"):
        scenario("step", duration=1e9)
    too_long = MAX_SIMULATION_SAMPLES * 1e-3
    with pytest.raises(DataError, match=r"more than the 5e\+07"):
        simulate(paper_ctrl(), plant("B", "II"), np.array([0.0, too_long]), np.zeros(2))


def test_overflowing_plant_reports_the_first_sample():
    p = plant("B", "II")
    A = p.A.copy()
    A[1, 0] = 1e15  # poles at +-3.2e7 rad/s: exp(3.2e4) per 1 ms sample overflows
    t, r = scenario("step", duration=0.5)
    with pytest.raises(SimulationFailure, match=r"blew up: non-finite state at t = 0.001 s .*3.16e\+07"):
        simulate(paper_ctrl(), p.replace(A=A), t, r)


# ----------------------------------------------------------------- unstable loops

UNSTABLE_PID = "schema_version: 1\nkind: pid\nform: pi\ngains: {K_P: -1.0, K_I: 0.0, K_D: 0.0, N: 0.0}\n"


def test_allow_unstable_runs_and_warns(tmp_path):
    spec = tmp_path / "pid.yaml"
    spec.write_text(UNSTABLE_PID)
    out = tmp_path / "run.parquet"
    r = invoke("simulate", spec, "-p", MODELS / "B_catII.yaml", "-r", "step", "--duration", "1",
               "--allow-unstable", "-o", out)
    assert r.exit_code == 0 and out.exists(), r.output
    warns = [x for x in r.output.splitlines() if x.startswith("warning: ")]
    assert warns == ["warning: simulating an unstable loop: closed loop UNSTABLE: least stable pole "
                     "at s = 0.647 rad/s, |z| = 1.00065 at dt = 0.001 s"], r.output


def test_unstable_pole_matches_the_plant_algebra():
    """K_P = -1 on B Cat II: the continuous closed loop is A + B C, an independent eigenvalue."""
    from atbmw_tool.synthesis.pid import PidController
    from atbmw_tool.simulation.stability import closed_loop_stability

    plant = load(MODELS / "B_catII.yaml")
    pid = PidController(K_P=-1.0, K_I=0.0, K_D=0.0, N=0.0, form="pi")
    cont = closed_loop_stability(pid, plant, mode="continuous")
    # u = -K_P y: A_cl = A - B K_P C (K_P = -1 -> A + B C)
    expected = np.linalg.eigvals(plant.A + plant.B @ plant.C).real.max()
    assert cont.worst.real == pytest.approx(expected, rel=1e-12)
    disc = closed_loop_stability(pid, plant, dt=1e-3)
    # the sampled loop (ZOH, 1 ms) moves the pole by O(dt)
    assert not disc.stable and disc.worst.real == pytest.approx(expected, rel=1e-3)


def test_api_simulate_warns_and_runs():
    from atbmw_tool.synthesis.pid import PidController

    plant = load(MODELS / "B_catII.yaml")
    pid = PidController(K_P=-1.0, K_I=0.0, K_D=0.0, N=0.0, form="pi")
    t = np.arange(0, 1, 1e-3)
    with pytest.warns(AtbmwWarning, match=r"unstable loop: closed loop UNSTABLE: least stable pole"):
        res = simulate(pid, plant, t, np.ones_like(t))
    assert np.all(np.isfinite(res.y)) and abs(res.y[-1]) > abs(res.y[100])


def test_stable_api_simulate_does_not_warn(designs):
    t = np.arange(0, 0.5, 1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", AtbmwWarning)
        simulate(load(designs / "uie.yaml"), load(MODELS / "B_catII.yaml"), t, np.ones_like(t))


def test_batch_reports_its_unstable_member(designs):
    good = load(MODELS / "B_catII.yaml")
    bad = good.replace(A=good.A + np.array([[0.0, 0.0], [5000.0, 0.0]]))
    t = np.arange(0, 1.0, 1e-3)
    res = simulate_batch(load(designs / "uie.yaml"), [good, bad], t, np.ones_like(t))
    assert list(res.stable) == [True, False]
    assert np.isfinite(res.rms_error[0])


def test_nonlinear_run_leaving_the_state_bound_names_the_time():
    from atbmw_tool.simulation.stability import STATE_BOUND, check_state_bound

    t = np.arange(6) * 1e-3
    x = np.zeros((6, 4))
    x[4:, 2] = 2 * STATE_BOUND
    with pytest.raises(SimulationFailure, match=r"plant state p_a left \|x\| <= 1e\+09 at t = 0\.004 s"):
        check_state_bound(t, x, names=("x", "v", "p_a", "p_b"))
    x[3, 1] = np.nan
    with pytest.raises(SimulationFailure, match=r"state v .* at t = 0\.003 s"):
        check_state_bound(t, x, names=("x", "v", "p_a", "p_b"))


def test_single_runs_and_batches_set_up_with_blas_on_one_thread(monkeypatch):
    # The set-up multiplies small matrices; OpenBLAS's pool costs more than it gains there, so
    # simulate and simulate_batch both run with BLAS limited to one thread.
    from threadpoolctl import threadpool_info

    import atbmw_tool.simulation.engine as engine

    seen = []
    real = engine._sample_time

    def spy(*args, **kwargs):
        seen.append(max((p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"),
                        default=1))
        return real(*args, **kwargs)

    monkeypatch.setattr(engine, "_sample_time", spy)
    plant = StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])
    pid = at.PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=1.0)
    t = np.arange(0.0, 0.05, 1e-3)
    engine.simulate(pid, plant, t, np.ones_like(t))
    engine.simulate_batch(pid, [plant, plant], t, np.ones_like(t), reference_output=np.full(t.size, 0.5))
    assert seen == [1, 1]
