"""The input dead time in identification, the lag structure and the residual verdict.

References: python-control's exact ZOH times ``z^-m`` for whole-sample delays; a plain
simulation 100 times finer for a fractional delay; central differences for the gains'
derivatives; the lead screw's synthetic logs (:mod:`atbmw_tool.identification.synthetic_actuator`,
itself checked against python-control) for the estimates; the finite-difference Jacobian for
the delayed predictor's sensitivities.
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
import scipy.linalg

from atbmw_tool.errors import AtbmwWarning, DataError
from atbmw_tool.identification.delayed_input import (delayed_gains, delayed_gains_with_derivatives,
                                                     lagged_inputs)
from atbmw_tool.identification.diagnostics import residual_tests
from atbmw_tool.identification.pem import identify
from atbmw_tool.identification.structures import free, lag, lag_physical, transfer_coefficients
from atbmw_tool.identification.synthetic_actuator import LeadScrew, lead_screw_record
from atbmw_tool.lti.discretize import delay_split
from atbmw_tool.options import IdentifyOptions

DT = 1e-3
#: The lead screw's truth: 40 mm/V/s, poles 50 and 150 rad/s (a22, k2, a33 of the lag form).
A_TRUE = np.array([[0.0, 1.0, 0.0], [0.0, -50.0, 2000.0], [0.0, 0.0, -150.0]])
B_TRUE = np.array([[0.0], [0.0], [150.0]])


def _run(Ad, G, C, U):
    """A plain loop: ``x[k+1] = Ad x[k] + G U[:, k]``, ``y = C x``."""
    x, out = np.zeros(Ad.shape[0]), []
    for k in range(U.shape[1]):
        out.append(float(C @ x))
        x = Ad @ x + G @ U[:, k]
    return np.array(out)


@pytest.mark.parametrize("m", [0, 1, 3, 7])
def test_whole_sample_delay_is_python_controls_zoh_times_z_to_the_minus_m(m):
    u = np.random.default_rng(m).standard_normal(300)
    Ad = scipy.linalg.expm(A_TRUE * DT)
    U = lagged_inputs(np.r_[np.zeros(m + 1), u], m, False)[:, m + 1:]
    y = _run(Ad, delayed_gains(A_TRUE, B_TRUE, DT, 0.0), np.array([1.0, 0, 0]), U)
    P = control.c2d(control.ss(A_TRUE, B_TRUE, [[1, 0, 0]], 0), DT, "zoh")
    ref = control.forced_response(P * control.tf([1], [1] + [0] * m, DT), U=u).outputs
    np.testing.assert_allclose(y, ref, atol=1e-10 * np.ptp(ref))


def test_a_fractional_delay_is_the_fine_simulation_of_the_held_input():
    tau, fine = 3.4e-3, 100
    u = np.random.default_rng(1).standard_normal(200)
    m, f = delay_split(tau, DT)
    assert (m, round(f / DT, 9)) == (3, 0.4)
    U = lagged_inputs(np.r_[np.zeros(m + 2), u], m, True)[:, m + 2:]
    y = _run(scipy.linalg.expm(A_TRUE * DT), delayed_gains(A_TRUE, B_TRUE, DT, f),
             np.array([1.0, 0, 0]), U)
    # the held input delayed by tau on a grid 100 times finer, switching exactly on it
    h = DT / fine
    t_fine = np.arange(u.size * fine) * h
    k = np.floor((t_fine - tau) / DT + 1e-9).astype(int)
    w = np.where(k >= 0, u[np.clip(k, 0, None)], 0.0)
    E = scipy.linalg.expm(np.block([[A_TRUE * h, B_TRUE * h], [np.zeros((1, 4))]]))
    x, ref = np.zeros(3), []
    for i in range(t_fine.size):
        if i % fine == 0:
            ref.append(x[0])
        x = E[:3, :3] @ x + E[:3, 3] * w[i]
    np.testing.assert_allclose(y, ref, atol=1e-9 * np.ptp(ref))


@pytest.mark.parametrize("f", [0.0, 0.3e-3])
def test_the_gains_derivatives_are_their_central_differences(f):
    st = lag()
    p = np.array([-50.0, 2000.0, -150.0])
    A, B, _ = st.matrices(p)
    G, dG = delayed_gains_with_derivatives(A, B, DT, f, st.dA, st.dB)
    np.testing.assert_array_equal(G, delayed_gains(A, B, DT, f))
    for i in range(3):
        h = 1e-6 * max(1.0, abs(p[i]))
        hi, lo = p.copy(), p.copy()
        hi[i] += h
        lo[i] -= h
        num = (delayed_gains(*st.matrices(hi)[:2], DT, f)
               - delayed_gains(*st.matrices(lo)[:2], DT, f)) / (2 * h)
        np.testing.assert_allclose(dG[i], num, rtol=1e-6, atol=1e-9 * np.max(np.abs(G)))


def test_the_lag_structure_is_the_lead_screws_transfer_function():
    A, B, C = lag().matrices(np.array([-50.0, 2000.0, -150.0]))
    num, den = transfer_coefficients(A, B, C)
    ref = control.tf([40 * 150], np.polymul([0.02, 1, 0], [1, 150]))
    np.testing.assert_allclose(num[-1] / den[-2], 40.0, rtol=1e-12)
    np.testing.assert_allclose(np.sort(np.roots(den).real), np.sort(ref.poles().real), atol=1e-9)
    phys = lag_physical({"a22": -150.0, "k2": 6000.0, "a33": -50.0})  # the lags either way round
    assert phys["K"] == pytest.approx(40.0) and phys["tau1"] == pytest.approx(0.02)


def _screw(seconds=10.0, seed=3, **truth):
    rec = lead_screw_record(LeadScrew(**{"coulomb": 0.0, **truth}), "prbs", duration=seconds,
                            seed=seed)
    return rec.t, rec.u, rec.y


def test_a_held_delay_recovers_the_noiseless_lead_screw():
    t, u, y = _screw(seconds=4.0, quantization=0.0, noise_std=0.0)
    res = identify(t, u, y, IdentifyOptions(structure="lag", delay=0.003, focus="simulation"))
    phys = lag_physical(res.parameters)
    assert res.success and res.model.delay == 0.003
    assert phys["K"] == pytest.approx(40.0, rel=1e-5)
    assert (phys["tau1"], phys["tau2"]) == pytest.approx((0.02, 1 / 150), rel=1e-4)
    assert "delay" not in res.std  # held, not estimated


def test_auto_delay_finds_the_dead_time_with_its_sigma():
    t, u, y = _screw(seconds=10.0)
    res = identify(t, u, y, IdentifyOptions(structure="lag", delay="auto"))
    phys = lag_physical(res.parameters)
    assert res.success and res.residual_tests.passed, res.residual_tests.verdict()
    assert abs(res.model.delay - 0.003) < max(3 * res.std["delay"], 1e-4)
    assert 0 < res.std["delay"] < 2e-4
    assert phys["K"] == pytest.approx(40.0, rel=0.01)
    assert res.free_names[-1] == "delay" and res.covariance.shape == (10, 10)
    assert any(label.startswith("delay ") for label, _ in res.starts)  # the grid, recorded


def test_a_fractional_delay_is_found_between_the_samples():
    t, u, y = _screw(seconds=10.0, delay=2.5e-3, noise_std=0.005, quantization=0.0)
    res = identify(t, u, y, IdentifyOptions(structure="lag", delay="auto"))
    assert res.model.delay == pytest.approx(2.5e-3, abs=1e-4)
    assert delay_split(res.model.delay, DT)[1] > 0


@pytest.mark.parametrize("delay", [0.003, 0.0034])
def test_the_delayed_sensitivities_match_central_differences(delay):
    from atbmw_tool.identification.predictor import Predictor, Unknowns

    t, u, y = _screw(seconds=3.0)
    st, p = lag(), np.array([-48.0, 1900.0, -140.0])
    pred = Predictor(st, p, Unknowns(np.arange(3), K=False, x0=True), DT, u, y, delay=delay)
    theta = pred.pack(p, None, np.array([0.01, 0.0, 0.0]))
    S = pred.sensitivities(theta)
    for i in range(theta.size):
        h = 1e-5 * max(abs(theta[i]), 1e-2)
        hi, lo = theta.copy(), theta.copy()
        hi[i] += h
        lo[i] -= h
        central = (pred.residuals(lo) - pred.residuals(hi)) / (2 * h)  # d yhat = -d e
        # the structure rows to 1e-4; the initial-state rows are filtered through the
        # integrator's all-pole recursion in another order (1e-3 without a delay as well)
        tol = 1e-4 if i < 3 else 1e-2
        np.testing.assert_allclose(S[i], central, atol=tol * np.max(np.abs(central)))


def test_a_free_structure_holds_its_zeros_when_the_delay_is_estimated():
    t, u, y = _screw(seconds=5.0)
    with pytest.warns(AtbmwWarning, match=r"zeros \(b1, b2\) are held at 0"):
        res = identify(t, u, y, IdentifyOptions(structure="free", order=3, delay="auto",
                                                fix={"a3": 0.0}))
    assert res.parameters["b1"] == 0.0 and res.parameters["b2"] == 0.0
    assert res.std["b1"] == 0.0 and abs(res.model.delay - 0.003) < 5e-4


@pytest.mark.parametrize("delay, match", [(-1, "delay must be 'auto' or a number"),
                                          ("soon", "delay must be 'auto' or a number"),
                                          (True, "delay must be 'auto' or a number")])
def test_a_bad_delay_is_refused(delay, match):
    with pytest.raises(DataError, match=match):
        IdentifyOptions(delay=delay)


def test_a_delay_longer_than_a_tenth_of_the_record_is_refused():
    t, u, y = _screw(seconds=1.0)
    with pytest.raises(DataError, match=r"longer than a tenth of the record"):
        identify(t, u, y, IdentifyOptions(delay=0.2))


def test_the_verdict_names_the_likely_cause():
    rng = np.random.default_rng(0)
    e, u = rng.standard_normal(20000), rng.standard_normal(20000)
    assert residual_tests(e, u).verdict().startswith("residual tests pass")
    late = residual_tests(e + 0.2 * np.r_[np.zeros(4), u[:-4]], u)  # the input, 4 samples late
    assert not late.cross_passed and "--delay auto" in late.verdict()
    fed_back = residual_tests(e, np.r_[0.0, e[:-1]] + u)  # the input follows past residuals
    assert "closed-loop" in fed_back.verdict()
    coloured = residual_tests(np.convolve(e, np.ones(5), "same"), u)
    assert coloured.cross_passed and "coloured" in coloured.verdict()


def test_the_family_band_holds_99_percent_over_all_lags():
    rng = np.random.default_rng(1)
    fails = sum(not residual_tests(rng.standard_normal(4000), rng.standard_normal(4000)).passed
                for _ in range(300))
    assert fails <= 12  # about 2 % expected (1 % per test); the pointwise band fails ~55 %


def test_free_structure_helper_leaves_a_held_delay_alone():
    from atbmw_tool.identification.delay_search import hold_zeros_for_delay

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert hold_zeros_for_delay(free(3), {}, 0.003) == {}


@pytest.mark.parametrize("where, drive_state", [("input", None), ("plant", 2)])
def test_friction_at_either_place_simulates_as_the_lead_screws_own_integrator(where, drive_state):
    """The fit's simulator (the kernel's FRICTION plant, its delayed input, RK4 at 10 sub-steps)
    against the lead screw's independent RK4 at the same 10 kHz: the same numbers."""
    from atbmw_tool.identification.friction_fit import _Simulator
    from atbmw_tool.identification.synthetic_actuator import lead_screw_response

    u = lead_screw_record(LeadScrew(), "prbs", duration=4.0, seed=2).u
    x = lead_screw_response(LeadScrew(friction_at=where), u)
    sim = _Simulator(lag(), DT, u, None, v_s=0.5, v_st=None)
    sim.sub, sim.drive_state = 10, drive_state
    y, _ = sim.run(np.array([-50.0, 2000.0, -150.0]), {"coulomb": 0.25, "delay": 0.003},
                   np.zeros(3))
    np.testing.assert_allclose(y, x, atol=1e-10 * np.ptp(x))
    sim.drive_state = 2 if drive_state is None else None  # the other place is another plant
    y_other, _ = sim.run(np.array([-50.0, 2000.0, -150.0]), {"coulomb": 0.25, "delay": 0.003},
                         np.zeros(3))
    assert np.max(np.abs(y_other - x)) > 1e-3 * np.ptp(x)
