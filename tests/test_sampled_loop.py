"""The sampled loop: margins of the ZOH plant under the discrete controller, against
python-control (the oracle), the exact delay (modified z-transform) against the plant's own
step response and the batched search figures against the exact ones (check's and margins'
printing of both loops is in test_check.py and test_margins.py; what they import, in
test_import_budget.py)."""

import math

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm

from atbmw_tool.synthesis import design_uie_lqg
from atbmw_tool.synthesis.pid import PidController
from atbmw_tool.analysis.sampled import sampled_margins
from atbmw_tool.lti.discretize import delayed_zoh
from atbmw_tool.tuning.target_eval import AnalysisPlant, ControllerStack, PlantSet, evaluate
from atbmw_tool.io.convert import load

from .conftest import PAPER
from .realistic_actuators import realistic_set
from .sampled_oracle import controller_ru, controller_yu, judge

MODELS, CONFIGS = PAPER / "models", PAPER / "configs"


def _cases():
    b1, b2 = load(MODELS / "B_catI.yaml"), load(MODELS / "B_catII.yaml")
    o1, o2 = load(MODELS / "O_catI.yaml"), load(MODELS / "O_catII.yaml")
    uie_b = design_uie_lqg(b1, load(CONFIGS / "table_II_B.yaml"))
    uie_o = design_uie_lqg(o1, load(CONFIGS / "table_II_O.yaml"))
    pid = PidController(K_P=2.0, K_I=4.0, K_D=0.05, N=300.0, dt=1e-3)
    c = realistic_set()[1]  # unstable, a lightly damped resonance in the true plant
    uie_c = design_uie_lqg(c.nominal)
    return [("uie B on Cat II", uie_b, b2), ("uie O on Cat II", uie_o, o2),
            ("lqg B on Cat I", uie_b.without_uie(), b1), ("pid on B Cat II", pid, b2),
            ("uie realistic true", uie_c, c.true), ("pid at 5 ms", PidController(
                K_P=2.0, K_I=4.0, K_D=0.05, N=80.0, dt=5e-3), b1)]


@pytest.mark.parametrize("name,ctrl,plant", _cases(), ids=[c[0] for c in _cases()])
def test_sampled_margins_match_python_control(name, ctrl, plant):
    """PM, two-sided GM, Ms, delay margin, bandwidth and stability of the sampled loop
    against python-control's c2d(P, dt, 'zoh') with the discrete controller that runs."""
    dt = ctrl.dt
    m = sampled_margins(ctrl, plant)
    o = judge(controller_yu(ctrl, dt), controller_ru(ctrl, dt), plant, dt)
    assert m.domain == "sampled" and m.dt == dt
    assert m.stable == o["stable"]
    assert m.spectral_radius == pytest.approx(o["radius"], abs=1e-9)
    assert m.phase_margin == pytest.approx(o["PM"], abs=1e-3)
    assert min(m.two_sided_gain_margin_db, 60) == pytest.approx(min(o["GM"], 60), abs=1e-3)
    assert m.Ms == pytest.approx(o["Ms"], rel=1e-5)
    assert m.delay_margin == pytest.approx(o["DM"], rel=1e-5)
    assert m.bandwidth == pytest.approx(o["bandwidth"], rel=1e-5)


@pytest.mark.parametrize("name,ctrl,plant", _cases(), ids=[c[0] for c in _cases()])
def test_every_phase_crossover_is_found(name, ctrl, plant):
    """Every crossing of the negative real axis inside (0, pi/dt), against the oracle's
    brute force (brentq on every sign change of Im L on its 40,000-point grid, kept where
    Re L < 0): the search skips intervals with Re L > 0 at both ends, and loses none."""
    dt = ctrl.dt
    m = sampled_margins(ctrl, plant)
    o = judge(controller_yu(ctrl, dt), controller_ru(ctrl, dt), plant, dt)
    inside = lambda x: x[(x > 1e-3) & (x < np.pi / dt * 0.999)]  # noqa: E731 - oracle's grid
    w, ref = inside(np.asarray(m.phase_crossover_frequencies)), inside(
        np.sort(o["phase_crossovers"]))
    assert w.size == ref.size
    assert w == pytest.approx(ref, rel=1e-8)


def test_pid_discretization_is_c2d_of_its_transfer_function():
    pid = PidController(K_P=2.0, K_I=4.0, K_D=0.05, N=300.0, dt=1e-3)
    k = pid.as_lti(1e-3)
    mine = ct.ss(k.A, k.B[:, 1:2], k.C, k.D[:, 1:2], 1e-3)
    z = np.exp(1j * np.array([0.3, 3.0, 30.0, 300.0, 3000.0]) * 1e-3)
    np.testing.assert_allclose(np.asarray(mine(z)).ravel(),
                               -np.asarray(controller_yu(pid, 1e-3)(z)).ravel(), rtol=1e-9)


@pytest.mark.parametrize("delay", [0.0, 0.3e-3, 1e-3, 2.5e-3, 3.0e-3, 4.7e-3])
def test_exact_delay_is_the_sampled_step_response(delay):
    """The modified z-transform: the pulse response of the discrete plant is
    s(k dt - delay) - s((k-1) dt - delay), s the continuous step response (by expm)."""
    A = np.array([[0.0, 1.0], [-400.0, -12.0]])
    B = np.array([[0.0], [400.0]])
    C = np.array([[1.0, 0.3]])
    dt = 1e-3

    def step(t):
        if t <= 0:
            return 0.0
        M = np.zeros((3, 3))
        M[:2, :2], M[:2, 2:] = A * t, B * t
        return float((C @ expm(M)[:2, 2])[0])

    Ad, Bd, Cd, Dd = delayed_zoh(A, B, C, np.zeros((1, 1)), dt, delay)
    x = np.zeros(Ad.shape[0])
    for k in range(12):
        y = float((Cd @ x)[0] + Dd[0, 0] * (1.0 if k == 0 else 0.0))
        expected = step(k * dt - delay) - step((k - 1) * dt - delay)
        assert y == pytest.approx(expected, abs=1e-12)
        x = Ad @ x + Bd[:, 0] * (1.0 if k == 0 else 0.0)


def test_whole_sample_delay_is_c2d_times_z_to_the_minus_m():
    P = load(MODELS / "B_catII.yaml")
    Ad, Bd, Cd, Dd = delayed_zoh(P.A, P.B, P.C, P.D, 1e-3, 3e-3)
    ref = ct.c2d(P.to_control(), 1e-3, "zoh") * ct.tf([1], [1, 0, 0, 0], 1e-3)
    z = np.exp(1j * np.array([0.5, 5.0, 50.0, 500.0]) * 1e-3)
    mine = Cd @ np.linalg.solve(z[:, None, None] * np.eye(Ad.shape[0]) - Ad, Bd)
    np.testing.assert_allclose(mine[:, 0, 0], np.asarray(ref(z)).ravel(), rtol=1e-9)


def test_a_delay_lowers_the_sampled_phase_margin_by_about_w_c_times_it():
    ctrl = design_uie_lqg(load(MODELS / "B_catI.yaml"), load(CONFIGS / "table_II_B.yaml"))
    P = load(MODELS / "B_catI.yaml")
    m0, m2 = sampled_margins(ctrl, P), sampled_margins(ctrl, P, delay=2e-3)
    drop = m0.phase_margin - m2.phase_margin
    assert drop == pytest.approx(math.degrees(m0.gain_crossover_frequency * 2e-3), rel=0.05)


def test_batched_search_figures_match_the_exact_sampled_margins():
    c = realistic_set()[4]
    ctrl = design_uie_lqg(c.nominal)
    pid = PidController(K_P=1.0 / abs(c.nominal.frequency_response([c.bandwidth])[0, 0, 0]),
                        K_I=1.0, K_D=0.001, N=300.0)
    plants = [AnalysisPlant("nominal", c.nominal), AnalysisPlant("true", c.true),
              AnalysisPlant("delay", c.nominal, delay=2.5e-3)]
    pset = PlantSet(plants, 1e-3, c.bandwidth)
    for k in (ctrl, pid):
        f = evaluate(ControllerStack.of([k], 1e-3), pset)
        for j, p in enumerate(plants):
            m = sampled_margins(k, p.model, delay=p.delay)
            assert bool(f.stable[0, j]) == m.stable
            if not m.stable:
                continue
            assert f.phase_margin[0, j] == pytest.approx(m.phase_margin, abs=0.05)
            assert min(f.gain_margin_db[0, j], 40) == pytest.approx(min(m.two_sided_gain_margin_db, 40), abs=0.05)
            assert f.Ms[0, j] == pytest.approx(m.Ms, rel=5e-3)
            assert f.bandwidth[0, j] == pytest.approx(m.bandwidth, rel=2e-3)
            assert f.delay_margin[0, j] == pytest.approx(m.delay_margin, rel=2e-3)
            assert f.radius[0, j] == pytest.approx(m.spectral_radius, abs=1e-12)


def test_pid_stack_is_the_pid_controller():
    """The search's closed-form PIDF stack equals PidController.as_lti (both realizations)."""
    c = realistic_set()[7]
    pid = PidController(K_P=0.7, K_I=3.0, K_D=0.02, N=250.0)
    pset = PlantSet([AnalysisPlant("nominal", c.nominal), AnalysisPlant("true", c.true)], 1e-3,
                    c.bandwidth)
    a = evaluate(ControllerStack.of([pid], 1e-3), pset, step=1.0, t_end=3.0)
    b = evaluate(ControllerStack.pid_gains([0.7], [3.0], [0.02], [250.0], 1e-3), pset, step=1.0,
                 t_end=3.0)
    for f in ("phase_margin", "gain_margin_db", "Ms", "bandwidth", "radius", "peak_u"):
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-9, err_msg=f)


def test_sampled_step_peak_is_the_simulation_peak():
    from atbmw_tool.simulation.engine import simulate

    c = realistic_set()[7]
    pid = PidController(K_P=0.7, K_I=3.0, K_D=0.02, N=250.0)
    pset = PlantSet([AnalysisPlant("nominal", c.nominal)], 1e-3, c.bandwidth)
    f = evaluate(ControllerStack.of([pid], 1e-3), pset, step=0.5, t_end=3.0)
    t = np.arange(0, 3.0, 1e-3)
    run = simulate(pid, c.nominal, t, np.full(t.size, 0.5))
    assert f.peak_u[0, 0] == pytest.approx(np.abs(run.u).max(), rel=1e-6)


def test_the_oracles_grid_response_is_python_controls(monkeypatch):
    """The judge's batched grid evaluation gives python-control's own values at every point
    (it solves the same ``(z I - A) x = B`` as python-control's loop), and a batch that
    differed from python-control's spot checks would stop the judge."""
    from . import sampled_oracle

    uie = design_uie_lqg(load(MODELS / "B_catI.yaml"), load(CONFIGS / "table_II_B.yaml"))
    Pd = ct.c2d(ct.ss(*(getattr(load(MODELS / "B_catII.yaml"), m) for m in "ABCD")), 1e-3, "zoh")
    L = controller_yu(uie, 1e-3) * Pd
    w = np.geomspace(1e-2, math.pi / 1e-3 * 0.999, 5000)
    got = sampled_oracle._resp(L, w, 1e-3)
    want = np.asarray(L(np.exp(1j * w * 1e-3)), dtype=complex).ravel()
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
    real_solve = np.linalg.solve  # python-control holds its own reference to numpy's solve
    monkeypatch.setattr(np.linalg, "solve", lambda a, b: 1.001 * real_solve(a, b))
    with pytest.raises(AssertionError, match="differs from python-control"):
        sampled_oracle._resp(L, w, 1e-3)
