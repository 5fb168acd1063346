"""The nonlinear pneumatic cylinder (paper Section IV) and its linearization."""

from dataclasses import replace

import control
import numpy as np
import pytest

from atbmw_tool.synthesis import DesignConfig, KalmanWeights, LqiWeights, UieWeights, design_uie_lqg
from atbmw_tool.analysis import closed_loop
from atbmw_tool.errors import DesignFailure, SimulationError
from atbmw_tool.lti.zeros import controllability, observability
from atbmw_tool.simulation.pneumatic import (GAMMA_AIR, LINEAR_STATE_SCALE, PneumaticCylinder,
                                           PneumaticParameters)

CYL = PneumaticCylinder()
P = CYL.params
S = np.diag(LINEAR_STATE_SCALE)

#: Weights found for a stable design with |u| well inside 10 V for a 10 mm step.
PNEUMATIC_DESIGN = DesignConfig(lqi=LqiWeights(q=[0.1, 0, 0, 0, 1.0], r=1.0),
                                kalman=KalmanWeights(qn=5e4, rn=1.0),
                                uie=UieWeights(qd=1e4, rd=1.0, tau=1e-3))


def simulate(cyl, x, u, force, T, dt=1e-3, substeps=10):
    traj = [x]
    for _ in range(int(round(T / dt))):
        x = cyl.step(x, u, force, dt, substeps)
        traj.append(x)
    return np.array(traj)


def test_operating_point_is_an_equilibrium():
    x0 = CYL.initial_state()
    np.testing.assert_array_equal(x0, [0.075, 0.0, 3.3e5, 3.3e5])
    assert CYL.output(x0) == 75.0
    f = CYL.derivatives(x0, 0.0, 0.0)
    assert f[0] == 0.0 and f[1] == 0.0
    # The null flows (supply in, exhaust out) balance up to rounding of ~1e-3 Pa/s terms.
    assert np.all(np.abs(f[2:]) <= 1e-9)
    # Any position is a rest state at null: the balance is per chamber.
    assert np.all(np.abs(CYL.derivatives(CYL.initial_state(20.0), 0.0, 0.0)) <= 1e-9)


def test_single_rod_operating_point_is_not_an_equilibrium():
    cyl = PneumaticCylinder(replace(P, double_rod=False))
    A_a, A_b = cyl.params.areas
    assert A_a == pytest.approx(np.pi / 4 * 0.032 ** 2) and A_a > A_b
    acc = cyl.derivatives(cyl.initial_state(), 0.0, 0.0)[1]
    expected = (3.3e5 - P.atmospheric_pressure) * (A_a - A_b) / P.mass
    assert acc == pytest.approx(expected, rel=1e-12)  # ~26 N push, as documented


@pytest.mark.parametrize("k", [GAMMA_AIR, 1.0])
def test_closed_valve_follows_polytropic_law(k):
    cyl = PneumaticCylinder(replace(P, valve_leakage=0.0, polytropic_index=k))
    x0 = cyl.initial_state()
    np.testing.assert_array_equal(cyl.derivatives(x0, 0.0, 0.0), 0.0)
    traj = simulate(cyl, x0, 0.0, 80.0, T=0.3, dt=1e-3, substeps=10)
    A_a, A_b = cyl.params.areas
    x, p_a, p_b = traj[:, 0], traj[:, 2], traj[:, 3]
    assert x.min() < x0[0] - 2e-3  # pushed in by more than 2 mm
    V_a = P.dead_volume_a + A_a * x
    V_b = P.dead_volume_b + A_b * (P.stroke - x)
    for pv in (p_a * V_a ** k, p_b * V_b ** k):
        np.testing.assert_allclose(pv, pv[0], rtol=1e-6)
    # Statically the load is carried by the pressure difference.
    assert (p_a[-1] - p_b[-1]) * A_a == pytest.approx(80.0, rel=2e-2)


def fd_jacobian(cyl, x0, u0, F0, rel=1e-5):
    """Independent central differences in SI units, then scaled."""
    n = 4
    A = np.zeros((n, n))
    for i in range(n):
        h = rel * max(abs(x0[i]), {0: 1e-3, 1: 0.1, 2: 1e5, 3: 1e5}[i])
        e = np.zeros(n)
        e[i] = h
        A[:, i] = (cyl.derivatives(x0 + e, u0, F0) - cyl.derivatives(x0 - e, u0, F0)) / (2 * h)
    hu = rel
    B = (cyl.derivatives(x0, u0 + hu, F0) - cyl.derivatives(x0, u0 - hu, F0)) / (2 * hu)
    return S @ A @ np.linalg.inv(S), S @ B[:, None]


def assert_close_entrywise(actual, expected, rel):
    # Relative per entry; structural zeros compared against their row's scale.
    atol = rel * 1e-3 * np.max(np.abs(expected), axis=1, keepdims=True)
    assert np.all(np.abs(actual - expected) <= rel * np.abs(expected) + atol), (actual, expected)


@pytest.mark.parametrize("pos_mm,u0,F0",
                         [(75.0, 0.0, 0.0), (30.0, 1.5, 20.0), (120.0, -4.0, -50.0)])
def test_linearization_matches_finite_differences(pos_mm, u0, F0):
    x0 = CYL.initial_state(pos_mm) + np.array([0.0, 0.02, 0.4e5, -0.3e5])
    m = CYL.linearize(x0, u0, F0)
    A_fd, B_fd = fd_jacobian(CYL, x0, u0, F0)
    assert_close_entrywise(m.A, A_fd, 1e-6)
    assert_close_entrywise(m.B, B_fd, 1e-6)
    np.testing.assert_array_equal(m.C, [[1, 0, 0, 0]])
    np.testing.assert_array_equal(m.D, [[0]])


def test_linearization_matches_closed_form_at_rest():
    """At half stroke both null orifices are choked, so the Jacobian is known in closed form."""
    m = CYL.linearize()
    A_a, A_b = P.areas
    V_a = P.dead_volume_a + A_a * 0.075
    V_b = P.dead_volume_b + A_b * 0.075
    k, RT, p0, T = P.polytropic_index, P.gas_constant * P.temperature, 3.3e5, P.temperature
    c1 = np.sqrt(1.4 / 287 * (2 / 2.4) ** 6 / T)          # choked flux / pressure, s/m
    leak_e = P.valve_max_area * P.valve_leakage
    g_u = P.valve_max_area / P.max_voltage * 0.5 * c1 * (P.supply_pressure + p0)  # kg/(s V)
    A_si = np.array([
        [0, 1, 0, 0],
        [0, -P.viscous_friction / P.mass, A_a / P.mass, -A_b / P.mass],
        [0, -k * p0 * A_a / V_a, -k * RT / V_a * leak_e * c1, 0],
        [0, k * p0 * A_b / V_b, 0, -k * RT / V_b * leak_e * c1]])
    B_si = np.array([[0], [0], [k * RT / V_a * g_u], [-k * RT / V_b * g_u]])
    assert_close_entrywise(m.A, S @ A_si @ np.linalg.inv(S), 1e-6)
    assert_close_entrywise(m.B, S @ B_si, 1e-6)


def test_linearization_in_python_control():
    m = CYL.linearize()
    sys = control.ss(m.A, m.B, m.C, m.D)
    assert sys.nstates == 4 and m.to_control().nstates == 4
    assert np.linalg.matrix_rank(control.ctrb(m.A, m.B)) == 4
    assert np.linalg.matrix_rank(control.obsv(m.A, m.C)) == 4
    assert controllability(m.A, m.B)[0] and observability(m.A, m.C)[0]
    poles = np.sort_complex(control.poles(sys))
    np.testing.assert_allclose(poles, m.poles, atol=1e-9)
    # Integrator (position), slow common-mode pressure pole, air-spring resonance.
    assert abs(poles[-1]) < 1e-9
    assert np.sum(np.abs(poles.imag) > 10) == 2 and np.all(poles.real <= 1e-9)
    # python-control's frequency response equals the model's own.
    w = np.array([0.1, 10.0, 77.0, 1e3])
    np.testing.assert_allclose([complex(control.evalfr(sys, 1j * wi)) for wi in w],
                               m.frequency_response(w)[:, 0, 0], rtol=1e-9)


def test_open_loop_direction_and_pressure_bounds():
    x0 = CYL.initial_state()
    out = simulate(CYL, x0, 1.0, 0.0, T=0.2)
    back = simulate(CYL, out[-1], -1.0, 0.0, T=0.2)
    y_out, y_back = CYL.output(out), CYL.output(back)
    assert np.all(np.diff(y_out[5:]) > 0) and y_out[-1] > 85.0
    assert y_back[-1] < y_out[-1] - 10.0
    for traj in (out, back):
        assert CYL.check_state(traj) is None
        assert np.all(traj[:, 2:] > P.atmospheric_pressure)
        assert np.all(traj[:, 2:] < P.supply_pressure)


def test_hard_stop_and_check_state():
    traj = simulate(CYL, CYL.initial_state(), 10.0, 0.0, T=0.3)
    assert traj[-1, 0] == P.stroke and traj[-1, 1] == 0.0
    assert CYL.check_state(traj[-1]) is None
    assert traj[-1, 2] == pytest.approx(P.supply_pressure, rel=0.02)  # chamber a filled
    bad = CYL.initial_state()
    assert "stroke" in CYL.check_state(bad + [0.1, 0, 0, 0])
    assert "p_b" in CYL.check_state(bad * [1, 1, 1, 0.2])
    assert "p_a" in CYL.check_state(bad * [1, 1, 3, 1])
    assert "non-finite" in CYL.check_state(bad + [0, np.nan, 0, 0])
    batch = np.tile(bad, (4, 1))
    batch[2, 0] = -0.01
    assert CYL.check_state(batch).startswith("state 2:")


def test_batch_equals_single_calls(rng):
    X = np.array([CYL.initial_state(p) for p in (10.0, 40.0, 75.0, 110.0, 140.0)])
    X[:, 1] = rng.uniform(-0.3, 0.3, 5)
    X[:, 2:] = rng.uniform(1.2e5, 6.8e5, (5, 2))
    U = np.array([-10.0, -2.5, 0.0, 0.7, 12.0])
    F = rng.uniform(-100, 100, 5)
    D = CYL.derivatives(X, U, F)
    N = CYL.step(X, U, F, 1e-3)
    assert D.shape == N.shape == (5, 4)
    for i in range(5):
        np.testing.assert_allclose(D[i], CYL.derivatives(X[i], U[i], F[i]), rtol=1e-13, atol=0)
        np.testing.assert_allclose(N[i], CYL.step(X[i], U[i], F[i], 1e-3), rtol=1e-13, atol=0)
    # Scalars broadcast over the batch.
    np.testing.assert_allclose(CYL.derivatives(X, 1.0, 0.0)[3], CYL.derivatives(X[3], 1.0, 0.0))
    np.testing.assert_allclose(CYL.output(X), 1e3 * X[:, 0])


@pytest.mark.parametrize("name,value", [
    ("bore", -1.0), ("rod_diameter", 0.04), ("stroke", 0.0), ("mass", np.nan),
    ("supply_pressure", 9e4), ("null_pressure", 8e5), ("null_pressure", 1e5),
    ("polytropic_index", 1.6), ("valve_leakage", -0.1), ("critical_pressure_ratio", 1.2),
    ("double_rod", "yes"), ("temperature", "hot")])
def test_parameter_errors_name_the_field(name, value):
    with pytest.raises(SimulationError) as exc:
        PneumaticParameters(**{name: value}).validate()
    assert exc.value.field == name and name in str(exc.value)
    with pytest.raises(SimulationError):
        PneumaticCylinder(PneumaticParameters(**{name: value}))


def test_input_errors():
    x0 = CYL.initial_state()
    with pytest.raises(SimulationError, match="position"):
        CYL.initial_state(151.0)
    with pytest.raises(SimulationError, match="shape"):
        CYL.derivatives(x0[:3], 0.0, 0.0)
    with pytest.raises(SimulationError, match="match the batch"):
        CYL.derivatives(np.tile(x0, (3, 1)), [0.0, 1.0], 0.0)
    with pytest.raises(SimulationError, match="dt"):
        CYL.step(x0, 0.0, 0.0, 0.0)
    with pytest.raises(SimulationError, match="substeps"):
        CYL.step(x0, 0.0, 0.0, 1e-3, substeps=0)
    with pytest.raises(SimulationError, match="u0"):
        CYL.linearize(u0=10.0)


def test_uie_lqg_design_on_the_linearization():
    m = CYL.linearize()
    ctrl = design_uie_lqg(m, PNEUMATIC_DESIGN)
    assert ctrl.kind == "uie_lqg" and ctrl.checks.nominal_stable
    assert ctrl.checks.closed_loop_poles.real.max() < -1.0
    g = ctrl.gains
    assert 0.2 < g.K_r[0, 0] < 0.5 and g.K_w[0, 0] == pytest.approx(-1.0, rel=1e-6)

    # Linear closed loop: 10 mm step.
    t = np.linspace(0, 1.0, 5001)
    resp = control.forced_response(closed_loop(ctrl, m).to_control(), t, np.full_like(t, 10.0))
    y, u = resp.outputs[0], resp.outputs[1]
    assert np.abs(u).max() < 5.0 and y.max() < 12.0 and abs(y[-1] - 10.0) < 0.1

    # Same controller, sampled at 1 ms, on the nonlinear cylinder: 75 mm -> 85 mm.
    k = ctrl.as_lti(1e-3)
    xc, x = np.zeros(k.A.shape[0]), CYL.initial_state()
    ys, us = [], []
    for _ in range(600):
        e = np.array([10.0, CYL.output(x) - 75.0])
        u = float(k.C[0] @ xc + k.D[0, :2] @ e)  # inputs (r, y, aw): never saturated here
        xc = k.A @ xc + k.B[:, :2] @ e
        x = CYL.step(x, u, 0.0, 1e-3)
        assert CYL.check_state(x) is None
        ys.append(CYL.output(x))
        us.append(u)
    ys, us = np.array(ys), np.array(us)
    assert np.abs(us).max() < 5.0
    assert ys.max() < 87.0 and abs(ys[-100:] - 85.0).max() < 0.2


def test_default_weights_are_unreasonable_here():
    """Documented: the paper-style weights used before the invariant default (300 C'C,
    qn = 5e4 per state) ask ~170 V for a 10 mm step, and qd = 1e9 per state fails; the
    invariant default is checked and refused the same way (A.12) rather than returned unstable."""
    m = CYL.linearize()
    paper_style = DesignConfig(lqi=LqiWeights(q=[300.0, 0, 0, 0, 9e-4]),
                               kalman=KalmanWeights(qn=5e4), uie=UieWeights(qd=1e9, tau=0.01))
    with pytest.raises(DesignFailure, match="not Hurwitz"):
        design_uie_lqg(m, paper_style)
    ctrl = design_uie_lqg(m, replace(paper_style, uie=UieWeights(qd=1e4, tau=0.01)))
    assert ctrl.gains.K_r[0, 0] * 10 > 100
    try:
        default = design_uie_lqg(m, DesignConfig())
    except DesignFailure as exc:
        assert "closed loop is unstable" in exc.message or "not Hurwitz" in exc.message
    else:
        assert default.checks.nominal_stable


