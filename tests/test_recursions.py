"""The identification's linear recursions (FIR numerators plus one all-pole pass) against
scipy.signal.lfilter and a plain Python loop over the samples."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal
import scipy.stats

from atbmw_tool.identification import residual_tests
from atbmw_tool.identification.structures import (all_pole, discretize, output_filter,
                                                  simulate_discrete, state_filter)


def _loop_all_pole(den, x):
    """``y[k] = (x[k] - sum_i den[i] y[k - i]) / den[0]``, one sample at a time."""
    y = np.zeros(x.size)
    for k in range(x.size):
        acc = x[k]
        for i in range(1, den.size):
            if k - i >= 0:
                acc -= den[i] * y[k - i]
        y[k] = acc / den[0]
    return y


@pytest.mark.parametrize("order", [1, 2, 3, 4, 6])
def test_all_pole_is_lfilter_sample_for_sample(order):
    rng = np.random.default_rng(order)
    den = np.poly(rng.uniform(0.3, 0.99999, order))
    for shape in ((3000,), (2, 3000), (2, 3, 3000)):
        x = rng.standard_normal(shape)
        ref = scipy.signal.lfilter([1.0], den, x, axis=-1)
        got = all_pole(den, x)
        assert got.shape == x.shape and got.flags["C_CONTIGUOUS"]
        assert np.array_equal(got, ref)


def test_all_pole_matches_a_plain_loop_and_scales_by_den0():
    rng = np.random.default_rng(7)
    den = np.array([2.0, -3.9, 1.9])            # roots 0.975 and 0.975: a double pole
    x = rng.standard_normal(2000)
    assert np.allclose(all_pole(den, x), _loop_all_pole(den, x), rtol=1e-12, atol=1e-12)
    assert np.allclose(all_pole(den, x), scipy.signal.lfilter([1.0], den, x), rtol=1e-12,
                       atol=1e-12)


def test_all_pole_propagates_non_finite_values_and_refuses_a_zero_leading_coefficient():
    den = np.poly([0.9, 0.5])
    x = np.ones(50)
    x[10] = np.inf
    y = all_pole(den, x)
    assert np.all(np.isfinite(y[:10])) and not np.isfinite(y[10])
    with pytest.raises(ValueError, match="den"):
        all_pole(np.array([0.0, 1.0]), x)
    assert all_pole(den, np.zeros((2, 0))).shape == (2, 0)


def test_state_and_output_filters_match_a_plain_loop_on_a_double_integrator():
    """A double integrator's Ad is a Jordan block (not diagonalisable)."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [3.0]])
    C = np.array([[1.0, 0.0]])
    Ad, Bd, _, _ = discretize(A, B, None, 1e-3)
    rng = np.random.default_rng(3)
    u = np.sign(rng.standard_normal(5000))
    x0 = np.array([0.2, -1.0])
    x, X, yref = x0.copy(), np.empty((2, u.size)), np.empty(u.size)
    for k in range(u.size):
        X[:, k] = x
        yref[k] = (C @ x)[0]
        x = Ad @ x + Bd[:, 0] * u[k]
    y, Xs = simulate_discrete(Ad, Bd, C, u, x0, states=True)
    assert np.allclose(Xs, X, rtol=1e-10, atol=1e-10)
    assert np.allclose(y, yref, rtol=1e-10, atol=1e-10)
    assert np.allclose(simulate_discrete(Ad, Bd, C, u, x0), yref, rtol=1e-10, atol=1e-10)
    # several signals at once (the sensitivities' (n, d, N) layout)
    V = np.zeros((2, 3, u.size))
    V[:, :, 0] = x0[:, None] * np.array([1.0, 2.0, -1.0])
    V[:, :, 1:] = Bd[:, :, None] * u[None, None, :-1]
    for j, s in enumerate((1.0, 2.0, -1.0)):
        Vj = np.empty((2, u.size))
        Vj[:, 0] = s * x0
        Vj[:, 1:] = Bd * u[None, :-1]
        assert np.array_equal(state_filter(Ad, V)[:, j], state_filter(Ad, Vj))
        assert np.array_equal(output_filter(Ad, C, V)[j], output_filter(Ad, C, Vj))


def test_residual_band_is_the_normal_quantile():
    rng = np.random.default_rng(0)
    e, u = rng.standard_normal(4000), rng.standard_normal(4000)
    for level in (0.9, 0.95, 0.99):
        rt = residual_tests(e, u, confidence=level)
        assert rt.band == scipy.stats.norm.ppf(0.5 + level / 2) / np.sqrt(4000)
