"""Brent's root finder and bounded minimizer against scipy.optimize (the independent oracle)."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from atbmw_tool.scalar_search import find_root, minimize_bounded

ROOT_CASES = [
    (lambda x: x ** 3 - 2 * x - 5, 2.0, 3.0),            # Wallis's cubic
    (lambda x: math.cos(x) - x, 0.0, 1.0),
    (lambda x: math.exp(x) - 1e6, 0.0, 20.0),
    (lambda x: (x - 1.0) ** 5, 0.0, 3.0),                 # a fifth-order root: bisection territory
    (lambda x: math.atan(1e4 * (x - 0.3)), -1.0, 1.0),     # a near step
    (lambda x: x, -1.0, 0.5),
    (lambda x: math.log(x) + 40.0, 1e-30, 1.0),            # root at 4.2e-18
]


@pytest.mark.parametrize("f,a,b", ROOT_CASES)
def test_find_root_matches_brentq(f, a, b):
    for xtol, rtol in ((2e-12, 8.9e-16), (1e-14, 4 * np.finfo(float).eps), (1e-4, 1e-10)):
        ours = find_root(f, a, b, xtol=xtol, rtol=rtol, maxiter=200)
        ref = brentq(f, a, b, xtol=xtol, rtol=rtol, maxiter=200)
        assert abs(ours - ref) <= 2 * (xtol + rtol * abs(ref))
        # a sign change within the tolerance of the result
        tol = xtol + rtol * abs(ours)
        lo, hi = max(a, ours - tol), min(b, ours + tol)
        assert f(lo) * f(hi) <= 0 or f(ours) == 0


def test_find_root_refuses_a_bracket_without_a_sign_change():
    with pytest.raises(ValueError, match="opposite signs"):
        find_root(lambda x: x * x + 1.0, -1.0, 1.0)
    assert find_root(lambda x: x - 2.0, 2.0, 5.0) == 2.0  # a root at an end is returned


MIN_CASES = [
    (lambda x: (x - 1.0) ** 2, 0.0, 3.0, 1.0),
    (lambda x: math.cos(x), 2.0, 5.0, math.pi),
    (lambda x: -math.sin(x) / (x + 0.1), 0.0, 3.0, None),
    (lambda x: abs(x - 0.25), 0.0, 1.0, 0.25),            # a kink
    (lambda x: x, 0.0, 1.0, 0.0),                          # the minimum on the bound
    (lambda x: 1e-9 * (x - 7.5) ** 4 + 3.0, 5.0, 10.0, None),  # flat to rounding near 7.5
]


@pytest.mark.parametrize("f,lo,hi,exact", MIN_CASES)
def test_minimize_bounded_matches_scipy_bounded(f, lo, hi, exact):
    for xatol in (1e-5, 1e-10, 1e-12):
        ours = minimize_bounded(f, lo, hi, xatol=xatol)
        ref = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": xatol})
        assert ours.success and ref.success
        # both stop within Brent's tolerance sqrt(eps)|x| + xatol/3 of a minimum
        tol = math.sqrt(np.finfo(float).eps) * abs(ref.x) + xatol
        assert abs(ours.x - ref.x) <= 2 * tol
        assert ours.fun <= ref.fun + 1e-9 * (1 + abs(ref.fun))
        assert abs(ours.nfev - ref.nfev) <= 2  # the same search, to rounding of the steps
        if exact is not None:
            assert abs(ours.x - exact) <= 1e-4


def test_minimize_bounded_reports_failure():
    m = minimize_bounded(lambda x: math.sin(5 * x), 0.0, 10.0, xatol=1e-12, maxfun=5)
    assert not m.success and "maximum" in m.message
    m = minimize_bounded(lambda x: float("nan"), 0.0, 1.0)
    assert not m.success
    with pytest.raises(ValueError, match="lo < hi"):
        minimize_bounded(lambda x: x, 1.0, 1.0)


def test_find_root_refuses_nan_and_a_same_sign_bracket_whose_product_underflows():
    """A NaN has no sign (scipy's brentq refuses it too), and 1e-170 * 1e-170 underflows to 0:
    the bracket check compares signs, not the product."""
    with pytest.raises(ValueError, match="NaN"):
        find_root(lambda x: math.nan if 0.3 < x < 0.6 else x - 0.45, 0.0, 1.0)
    with pytest.raises(ValueError, match="opposite signs"):
        find_root(lambda x: 1e-170 * (1 + x * x), 1.0, 2.0)
    with pytest.raises(ValueError, match="xtol"):
        find_root(lambda x: x, -1.0, 1.0, xtol=0.0)
    with pytest.raises(ValueError, match="finite"):
        minimize_bounded(lambda x: x, 0.0, math.inf)
