"""The sandwich covariance for coloured residuals against exact and Monte-Carlo references.

References, none of them the function under test: the exact covariance of least squares
under AR(1) noise, ``(X^T X)^-1 X^T Sigma_v X (X^T X)^-1``, with ``Sigma_v`` applied through
its tridiagonal inverse (``scipy.linalg.solve_banded``) and checked against the dense
``scipy.linalg.toeplitz`` matrix; the dense Toeplitz product for the windowed middle term;
the coverage of the true parameters over many noise seeds, for a linear regression and for
an output-error fit by ``scipy.optimize.least_squares``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.linalg import solve_banded, toeplitz
from scipy.optimize import least_squares
from scipy.signal import lfilter
from scipy.signal.windows import bartlett

from atbmw_tool.errors import AtbmwWarning, DataError
from atbmw_tool.identification.covariance import (choose_lags, lag_window, residual_autocovariance,
                                                  sandwich_covariance)

RHO = 0.9          # AR(1) pole of the noise
Z95 = 1.959963984540054


def ar1(rng, n: int, rho: float = RHO, burn: int = 500) -> np.ndarray:
    """A stationary AR(1) record ``v_k = rho v_{k-1} + w_k``, ``w`` unit white."""
    return lfilter([1.0], [1.0, -rho], rng.standard_normal(n + burn))[burn:]


def regressors(n: int, seed: int = 100) -> np.ndarray:
    """Low-pass regressors: a constant and two first-order filtered white noises."""
    rng = np.random.default_rng(seed)
    return np.column_stack([np.ones(n), ar1(rng, n, 0.95), ar1(rng, n, 0.8)])


def ar1_times(X: np.ndarray, rho: float = RHO) -> np.ndarray:
    """``Sigma_v X`` for unit-innovation AR(1) noise, through the tridiagonal ``Sigma_v^-1``."""
    n = X.shape[0]
    ab = np.zeros((3, n))
    ab[0, 1:] = ab[2, :-1] = -rho
    ab[1, :] = 1.0 + rho ** 2
    ab[1, 0] = ab[1, -1] = 1.0
    return solve_banded((1, 1), ab, X)


def exact_ls_covariance(X: np.ndarray, rho: float = RHO) -> np.ndarray:
    """``(X^T X)^-1 X^T Sigma_v X (X^T X)^-1`` for AR(1) noise."""
    Gi = np.linalg.inv(X.T @ X)
    return Gi @ (X.T @ ar1_times(X, rho)) @ Gi


def test_the_banded_reference_is_the_dense_ar1_toeplitz():
    X = regressors(1200)
    Sigma = toeplitz(RHO ** np.arange(1200) / (1 - RHO ** 2))
    np.testing.assert_allclose(ar1_times(X), Sigma @ X, rtol=1e-9, atol=1e-9)


# ------------------------------------------------------------------ (a) exact covariance
def test_linear_regression_ar1_noise_matches_the_exact_covariance():
    n = 40000
    X = regressors(n)
    exact_sd = np.sqrt(np.diag(exact_ls_covariance(X)))
    rng = np.random.default_rng(7)
    y = X @ np.array([1.0, -0.5, 2.0]) + ar1(rng, n)
    beta = np.linalg.lstsq(X, y, rcond=None)[0]
    res = sandwich_covariance(X, y - X @ beta)
    np.testing.assert_allclose(res.std, exact_sd, rtol=0.20)
    # the white sigma are several times too small: the comparison can fail
    assert np.all(exact_sd / res.white_std > 2.2), exact_sd / res.white_std
    assert np.all(res.inflation > 2.0) and 0 < res.lags <= n // 10 and not res.capped
    assert res.method == (f"sandwich, residual autocovariance, Bartlett window, "
                          f"L={res.lags} lags")


@pytest.mark.parametrize("window", ["bartlett", "parzen"])
def test_middle_term_is_the_dense_windowed_toeplitz_product(window):
    rng = np.random.default_rng(3)
    n, d, L = 700, 3, 41
    J = rng.standard_normal((n, d)).cumsum(axis=0) / 10
    e = ar1(rng, n, 0.7)
    r = np.array([e[k:] @ e[:n - k] for k in range(L + 1)]) / n * (n / (n - d))
    x = np.arange(L + 1) / (L + 1)
    w = (1 - x) if window == "bartlett" else np.where(x <= 0.5, 1 - 6 * x**2 + 6 * x**3,
                                                      2 * (1 - x) ** 3)
    col = np.zeros(n)
    col[:L + 1] = w * r
    Gi = np.linalg.inv(J.T @ J)
    P = Gi @ J.T @ toeplitz(col) @ J @ Gi
    res = sandwich_covariance(J, e, lags=L, window=window)
    np.testing.assert_allclose(res.covariance, P, rtol=1e-9, atol=1e-12 * np.abs(P).max())
    np.testing.assert_allclose(res.white, (e @ e) / (n - d) * Gi, rtol=1e-9)
    assert res.window == window and res.lags == L


def test_windows_and_autocovariance_against_plain_references():
    np.testing.assert_allclose(lag_window(9), bartlett(2 * 9 + 3)[10:20], atol=1e-15)
    e = np.random.default_rng(4).standard_normal(333)
    loop = [sum(e[k] * e[k - lag] for k in range(lag, 333)) / 333 for lag in range(6)]
    np.testing.assert_allclose(residual_autocovariance(e, 5), loop, rtol=1e-12)
    # windowed autocovariance of an oscillating record stays positive semidefinite
    osc = lfilter([1.0], [1.0, -1.8, 0.97], np.random.default_rng(5).standard_normal(3000))
    for window in ("bartlett", "parzen"):
        c = lag_window(150, window) * residual_autocovariance(osc, 150)
        col = np.zeros(600)
        col[:151] = c
        assert np.linalg.eigvalsh(toeplitz(col)).min() > -1e-10 * c[0]


# ------------------------------------------------------------------ (b) Monte-Carlo coverage
def _regression_coverage(seeds: range, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coverage counts of the 95 % intervals (sandwich, white) per parameter, and the mean
    sandwich variance over the seeds."""
    X = regressors(n)
    truth = np.array([1.0, -0.5, 2.0])
    hit_s, hit_w, var = np.zeros(3, int), np.zeros(3, int), np.zeros(3)
    for seed in seeds:
        y = X @ truth + ar1(np.random.default_rng(seed), n)
        beta = np.linalg.lstsq(X, y, rcond=None)[0]
        res = sandwich_covariance(X, y - X @ beta)
        hit_s += np.abs(beta - truth) <= Z95 * res.std
        hit_w += np.abs(beta - truth) <= Z95 * res.white_std
        var += res.std ** 2 / len(seeds)
    return hit_s, hit_w, var


def test_regression_coverage_over_200_seeds():
    n, seeds = 4000, range(1000, 1200)
    hit_s, hit_w, var = _regression_coverage(seeds, n)
    cover_s, cover_w = hit_s / len(seeds), hit_w / len(seeds)
    print(f"\nregression, AR(1) rho={RHO}, N={n}, 200 seeds: sandwich covers {hit_s.tolist()}, "
          f"white covers {hit_w.tolist()}")
    assert np.all((cover_s >= 0.89) & (cover_s <= 0.99)), cover_s
    assert np.all(cover_w < 0.7) and np.all(hit_w < hit_s), (cover_w, cover_s)
    # the mean sandwich variance is the exact one up to the downward bias of the window and
    # of the fitted residuals (the constant regressor's is the largest: about 16 % at N=4000)
    ratio = var / np.diag(exact_ls_covariance(regressors(n)))
    assert np.all((ratio > 0.75) & (ratio < 1.05)), ratio


# ------------------------------------------------------------------ (c) white residuals
def test_white_residuals_agree_with_the_classical_sigma():
    rng = np.random.default_rng(11)
    n = 40000
    J = np.column_stack([np.ones(n), ar1(rng, n, 0.95), rng.standard_normal(n)])
    e = rng.standard_normal(n)
    auto = sandwich_covariance(J, e)
    assert auto.lags <= 100
    np.testing.assert_allclose(auto.inflation, 1.0, atol=0.05)
    for lags in (0, 50, 200):
        res = sandwich_covariance(J, e, lags=lags)
        np.testing.assert_allclose(res.inflation, 1.0, atol=0.02 if lags == 0 else 0.08)
    np.testing.assert_allclose(sandwich_covariance(J, e, lags=0).covariance,
                               (e @ e) / (n - 3) * np.linalg.inv(J.T @ J), rtol=1e-9)


def test_lag_rule_grows_with_the_correlation_time():
    rng = np.random.default_rng(12)
    white = [choose_lags(rng.standard_normal(20000))[0] for _ in range(10)]
    assert sorted(white)[5] == 0                       # the median white record needs no lag
    short = choose_lags(ar1(rng, 20000, 0.5))[0]
    long = choose_lags(ar1(rng, 20000, 0.97))[0]
    assert 0 < short < long <= 2000, (short, long)
    # a random walk never decorrelates: the cap N/10, with a warning
    walk = np.cumsum(rng.standard_normal(5000))
    assert choose_lags(walk) == (500, True)
    with pytest.warns(AtbmwWarning, match=r"lasts too long for the window's cap of N/10 = 500 lags"):
        res = sandwich_covariance(np.ones((5000, 1)), walk - walk.mean())
    assert res.capped and res.lags == 500 and res.method.endswith("(capped at N/10)")


# ------------------------------------------------------------------ (d) output-error fit
def _oe_coverage(seeds: range, n: int = 3000) -> tuple[np.ndarray, np.ndarray]:
    """Coverage counts (sandwich, white) of ``[b, a]`` for the output-error fit of
    ``y = b / (1 - a z^-1) u + AR(1)`` by ``least_squares``."""
    truth = np.array([0.5, 0.8])
    u = lfilter([1.0], [1.0, -0.7], np.random.default_rng(500).standard_normal(n))
    y0 = lfilter([truth[0]], [1.0, -truth[1]], u)
    hit_s, hit_w = np.zeros(2, int), np.zeros(2, int)
    for seed in seeds:
        y = y0 + 0.5 * ar1(np.random.default_rng(seed), n)
        fit = least_squares(lambda th: y - lfilter([th[0]], [1.0, -th[1]], u), [0.3, 0.5],
                            bounds=([-np.inf, -0.999], [np.inf, 0.999]))
        assert fit.success
        res = sandwich_covariance(fit.jac, fit.fun)
        hit_s += np.abs(fit.x - truth) <= Z95 * res.std
        hit_w += np.abs(fit.x - truth) <= Z95 * res.white_std
    return hit_s, hit_w


def test_output_error_fit_coverage_over_50_seeds():
    seeds = range(2000, 2050)
    hit_s, hit_w = _oe_coverage(seeds)
    print(f"\noutput-error [b, a], 50 seeds: sandwich covers {hit_s.tolist()}, "
          f"white covers {hit_w.tolist()}")
    assert np.all(hit_s >= 43), hit_s                  # 86 %: 95 % less 3 binomial sd
    assert np.all(hit_w < hit_s) and np.all(hit_w <= 40), (hit_w, hit_s)


@pytest.mark.slow
def test_output_error_fit_coverage_over_400_seeds():
    hit_s, hit_w = _oe_coverage(range(3000, 3400))
    print(f"\noutput-error [b, a], 400 seeds: sandwich covers {hit_s.tolist()}, "
          f"white covers {hit_w.tolist()}")
    assert np.all((hit_s >= 356) & (hit_s <= 396)), hit_s    # 0.89 .. 0.99
    assert np.all(hit_w < 300), hit_w


# ------------------------------------------------------------------ (e) shapes and refusals
def test_result_shapes_and_immutability():
    rng = np.random.default_rng(21)
    J = rng.standard_normal((2000, 4)).cumsum(axis=0)
    res = sandwich_covariance(J, ar1(rng, 2000, 0.6), window="parzen")
    assert res.covariance.shape == res.white.shape == (4, 4)
    assert res.std.shape == res.white_std.shape == res.inflation.shape == (4,)
    assert isinstance(res.lags, int) and "Parzen window" in res.method
    assert np.linalg.eigvalsh(res.covariance).min() >= -1e-12 * np.abs(res.covariance).max()
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.lags = 3
    with pytest.raises(ValueError, match="read-only"):
        res.covariance[0, 0] = 1.0
    # a parameter the data do not see: zero sigma, no inflation defined
    J0 = np.column_stack([J[:, 0], np.zeros(2000)])
    res0 = sandwich_covariance(J0, rng.standard_normal(2000), lags=5)
    assert res0.std[1] == 0.0 and np.isnan(res0.inflation[1]) and np.isfinite(res0.inflation[0])


@pytest.mark.parametrize("J, e, kwargs, match", [
    (np.full((100, 2), np.nan), np.zeros(100), {}, r"Jacobian has NaN or infinite"),
    (np.ones((100, 2)), np.r_[np.inf, np.zeros(99)], {}, r"residuals have NaN or infinite"),
    (np.ones((3, 3)), np.ones(3), {}, r"more samples than parameters, got N = 3, d = 3"),
    (np.ones((2, 5)), np.ones(2), {}, r"more samples than parameters"),
    (np.ones(100), np.ones(100), {}, r"\(N, d\) array, got shape \(100,\)"),
    (np.ones((100, 2)), np.ones(99), {}, r"\(N,\) array with N = 100"),
    (np.ones((100, 2)), np.ones(100), {"lags": 100}, r"lags must be an integer in \[0, 99\]"),
    (np.ones((100, 2)), np.ones(100), {"lags": -1}, r"lags must be an integer"),
    (np.ones((100, 2)), np.ones(100), {"lags": 2.5}, r"lags must be an integer"),
    (np.ones((100, 2)), np.ones(100), {"window": "hann"}, r"unknown lag window 'hann'"),
])
def test_refusals(J, e, kwargs, match):
    with pytest.raises(DataError, match=match):
        sandwich_covariance(J, e, **kwargs)
