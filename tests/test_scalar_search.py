"""Brent's root finder and bounded minimizer against scipy.optimize (the independent oracle).

Sources:

- ``find_root`` ports scipy's ``scipy/optimize/Zeros/brentq.c`` (the C code behind
  :func:`scipy.optimize.brentq`); ``minimize_bounded`` ports ``_minimize_scalar_bounded``
  in ``scipy/optimize/_optimize.py`` (``minimize_scalar(method="bounded")``).
- The root-finding collections are scipy's own, imported from
  ``scipy/optimize/_tstutils.py`` (``get_tests``), the module scipy's
  ``scipy/optimize/tests/test_zeros.py`` runs its bracketing solvers on:

  * ``"aps"``: the 154 cases ``aps.01.00`` ... ``aps.15.30`` (functions ``aps01_f`` ...
    ``aps15_f`` with their parameter sets and brackets) of G. E. Alefeld, F. A. Potra and
    Y. Shi, "Algorithm 748: Enclosing Zeros of Continuous Functions", ACM TOMS 21 (1995);
  * ``"chandrupatla"``: the 45 cases ``fun1.1`` ... ``fun9.5`` of T. R. Chandrupatla, "A
    new hybrid quadratic/bisection algorithm for finding the zero of a nonlinear function
    without using derivatives", Adv. Eng. Softw. 28 (1997), among them ``x**9`` and
    ``x**19`` on ``[-1, 4]`` ... ``[-10, 100]``;
  * ``"original"``: scipy's six original benchmark functions on ``[0.5, sqrt(3)]``;
  * ``"complex"``: six complex-valued cases with starting values instead of a bracket;
    only ``complex.01.03`` (``z**3 - 8``, root 2) has a real root of a real-valued
    function, and it runs on a bracket built from its starting value.

  ``_tstutils`` is private to scipy; where it cannot be imported these collections are
  skipped (nothing else stands in for them).
- The single-case root tests follow ``test_zeros.py`` (the tolerance on a flat step, the
  bracket check whose product under- or overflows, a maximum number of iterations, NaN
  values, bad tolerances, function-call counts); the bounded-minimizer tests follow
  ``TestOptimizeScalar`` in ``scipy/optimize/tests/test_optimize.py`` (``fminbound`` and
  ``minimize_scalar(method="bounded")``).

Every comparison is bit for bit: the same points evaluated in the same order, the same
result, the same number of calls. Where brentq's C arithmetic divides by zero (an
interpolation denominator that underflows, as for ``x**19`` near 0), IEEE 754 gives
``±inf`` or NaN and brentq bisects; ``find_root`` reproduces that division and bisects too.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

import atbmw_tool.lti.roots as scalar_search
from atbmw_tool.lti.roots import find_root, minimize_bounded

try:
    from scipy.optimize._tstutils import get_tests
except ImportError:  # private to scipy: without it the collections are skipped
    get_tests = None

EPS = np.finfo(float).eps
# (xtol, rtol): scipy's test_zeros.py setting, brentq's default, and a loose one
TOLERANCES = [(4 * EPS, 4 * EPS), (2e-12, 4 * EPS), (1e-6, 1e-10)]


# ------------------------------------------------------------------ helpers

def _bits(x):
    """``x`` as the hex string of its double (tells ``-0.0`` from ``0.0``)."""
    return float(x).hex()


def _recorded(f, args=()):
    """``x -> f(x, *args)``, and the list of ``(x, f(x))`` it appends each call to."""
    calls = []

    def g(x):
        x = float(x)  # scipy's bounded search passes numpy floats: the same double
        fx = f(x, *args)
        calls.append((x, float(fx)))
        return fx

    return g, calls


def _converged_as_brentq(f, a, b, *, xtol, rtol):
    """:func:`_compare_with_brentq` with the default 100 iterations and, where both report no
    convergence there, with 1000; the root, the evaluations, and whether 100 were enough."""
    ours, calls = _compare_with_brentq(f, a, b, xtol=xtol, rtol=rtol)
    if ours is not RuntimeError:
        return ours, calls, True
    ours, calls = _compare_with_brentq(f, a, b, xtol=xtol, rtol=rtol, maxiter=1000)
    assert ours is not RuntimeError and ours is not ValueError, "brentq converges here"
    return ours, calls, False


def _compare_with_brentq(f, a, b, *, args=(), xtol, rtol, maxiter=100):
    """Run ``brentq`` and ``find_root`` on ``f`` and assert they behave identically.

    Parameters
    ----------
    f : callable
        ``f(x, *args) -> float``.
    a, b : float
        The bracket.
    args : tuple
        Extra arguments of ``f``.
    xtol, rtol : float
        The tolerances, passed to both.
    maxiter : int
        The iteration limit, passed to both.

    Returns
    -------
    outcome : float or type
        ``find_root``'s root, or the exception class it raised (``ValueError`` for a
        bracket without a sign change or a NaN, ``RuntimeError`` for no convergence).
    calls : list of (float, float)
        The points ``find_root`` evaluated ``f`` at, in order, with the values.
    """
    g_ref, ref_calls = _recorded(f, args)
    g_ours, our_calls = _recorded(f, args)
    try:
        ref, info = brentq(g_ref, a, b, xtol=xtol, rtol=rtol, maxiter=maxiter,
                           full_output=True, disp=False)
    except ValueError:
        ref, info = ValueError, None
    try:
        ours = find_root(g_ours, a, b, xtol=xtol, rtol=rtol, maxiter=maxiter)
    except (ValueError, RuntimeError) as exc:
        ours = type(exc)
    # the same points, in the same order, bit for bit
    assert [(_bits(x), _bits(fx)) for x, fx in our_calls] == \
        [(_bits(x), _bits(fx)) for x, fx in ref_calls]
    if info is None:
        assert ours is ValueError
    elif info.converged:
        assert ours is not RuntimeError and ours is not ValueError
        assert _bits(ours) == _bits(ref)
        assert info.function_calls == len(our_calls)
        if our_calls[0][1] != 0 and our_calls[1][1] != 0:
            # each iteration evaluates f once, but the last, which finds the tolerance met
            assert info.iterations == len(our_calls) - 1
    else:
        assert ours is RuntimeError
        assert info.iterations == maxiter and info.function_calls == len(our_calls)
    return ours, our_calls


def _assert_within_tolerance(root, calls, xtol, rtol):
    """brentq's guarantee: ``f(root) == 0``, or ``f`` changes sign within
    ``xtol + rtol * |root|`` of ``root`` (between ``root`` and an evaluated point)."""
    values = dict(calls)
    assert root in values, "the root returned is a point where f was evaluated"
    f_root = values[root]
    if f_root == 0:
        return
    tol = (xtol + rtol * abs(root)) * (1 + 4 * EPS)  # the C test rounds the difference
    assert any(fx != 0 and (fx < 0) != (f_root < 0) and abs(x - root) <= tol
               for x, fx in calls)


def _collection(name):
    """The cases of one of scipy's collections, as pytest parameters named by their ID."""
    if get_tests is None:
        return [pytest.param(None, marks=pytest.mark.skip(
            reason="scipy.optimize._tstutils is not importable"))]
    return [pytest.param(tc, id=tc["ID"]) for tc in get_tests(name)]


# ------------------------------------------------------------------ scipy's collections

# Chandrupatla's multiple roots ((x-3)**3, 6 (x-2)**5, x**9, x**19) on wide brackets: the
# iterations brentq needs at each of TOLERANCES where that is more than its default 100
# (None: 100 or fewer); with 100 it reports no convergence, as find_root does
SLOW = {
    "fun3.1": (131, 105, None), "fun3.2": (156, 130, None), "fun3.3": (165, 141, None),
    "fun3.4": (189, 167, 117), "fun3.5": (242, 214, 117),
    "fun4.1": (131, 103, None), "fun4.2": (137, 112, None), "fun4.3": (165, 142, None),
    "fun4.4": (185, 164, 113), "fun4.5": (226, 203, 152),
    "fun5.1": (139, 109, None), "fun5.2": (143, 117, None), "fun5.3": (142, 117, None),
    "fun5.4": (148, 126, None), "fun5.5": (152, 129, None),
    "fun6.1": (121, None, None), "fun6.2": (123, 105, None), "fun6.3": (123, 104, None),
    "fun6.4": (134, 108, None), "fun6.5": (134, 114, None),
}


def _check_case(tc):
    """One collection case at each tolerance: identical to brentq (both reporting no
    convergence in 100 iterations where ``SLOW`` lists the case, and converging with
    1000), within the tolerance of a sign change and of the listed root, and identical
    when the iterations run out one short."""
    f, args, a, b, root = tc["f"], tc.get("args", ()), tc["a"], tc["b"], tc["root"]
    slow = SLOW.get(tc["ID"], (None,) * len(TOLERANCES))
    for (xtol, rtol), needs in zip(TOLERANCES, slow):
        ours, calls = _compare_with_brentq(f, a, b, args=args, xtol=xtol, rtol=rtol)
        assert (ours is RuntimeError) == (needs is not None)
        if needs is not None:
            ours, calls = _compare_with_brentq(f, a, b, args=args, xtol=xtol, rtol=rtol,
                                               maxiter=1000)
            assert len(calls) - 1 == needs
        assert ours is not RuntimeError and ours is not ValueError, "brentq converges here"
        _assert_within_tolerance(ours, calls, xtol, rtol)
        # scipy's acceptance in test_zeros.py: near the listed root, or f exactly 0 there
        assert abs(ours - root) <= xtol + rtol * abs(root) or f(ours, *args) == 0
        if calls[0][1] != 0 and calls[1][1] != 0:  # not a root at an end of the bracket
            needed = len(calls) - 1  # iterations: the last one evaluates nothing
            short, _ = _compare_with_brentq(f, a, b, args=args, xtol=xtol, rtol=rtol,
                                            maxiter=needed - 1)
            assert short is RuntimeError
            again, _ = _compare_with_brentq(f, a, b, args=args, xtol=xtol, rtol=rtol,
                                            maxiter=needed)
            assert _bits(again) == _bits(ours)


@pytest.mark.parametrize("tc", _collection("aps"))
def test_aps_collection_matches_brentq(tc):
    _check_case(tc)


@pytest.mark.parametrize("tc", _collection("chandrupatla"))
def test_chandrupatla_collection_matches_brentq(tc):
    _check_case(tc)


@pytest.mark.parametrize("tc", _collection("original"))
def test_original_collection_matches_brentq(tc):
    _check_case(tc)


def _real_members_of_complex():
    """The cases of scipy's ``"complex"`` collection that a real bracketing solver applies
    to (real arguments, a real root), each with the bracket ``[root - |x0 - root|, x0]``
    built from its starting value ``x0``."""
    if get_tests is None:
        return _collection("complex")
    out = []
    for tc in get_tests("complex"):
        if all(np.isrealobj(v) for v in tc["args"]) and np.isrealobj(tc["root"]):
            root, x0 = float(tc["root"]), float(tc["x0"])
            out.append(pytest.param(dict(tc, a=root - abs(x0 - root), b=x0, root=root),
                                    id=tc["ID"]))
    return out


@pytest.mark.parametrize("tc", _real_members_of_complex())
def test_complex_collection_real_members_match_brentq(tc):
    _check_case(tc)


def test_the_collections_have_their_published_sizes():
    if get_tests is None:
        pytest.skip("scipy.optimize._tstutils is not importable")
    sizes = {name: len(get_tests(name)) for name in ("aps", "chandrupatla", "original",
                                                       "complex")}
    assert sizes == {"aps": 154, "chandrupatla": 45, "original": 6, "complex": 6}
    # the other five complex cases have complex arguments or a complex root
    assert [p.id for p in _real_members_of_complex()] == ["complex.01.03"]


# ------------------------------------------------------------------ vanishing denominators

def test_x19_on_minus1_4_converges_as_brentq_does(monkeypatch):
    """``x**19`` on ``[-1, 4]`` (Chandrupatla's fun6.1): the divided differences underflow, an
    interpolation denominator is 0, and brentq's IEEE division makes it bisect (a plain
    Python ``/`` raises ZeroDivisionError there)."""
    zero_divisors = []
    divide = scalar_search._ieee_divide

    def counting(num, den):
        if den == 0:
            zero_divisors.append(num)
        return divide(num, den)

    monkeypatch.setattr(scalar_search, "_ieee_divide", counting)
    in_100 = []
    for xtol, rtol in TOLERANCES:
        ours, calls, fast = _converged_as_brentq(lambda x: x ** 19, -1.0, 4.0, xtol=xtol,
                                                 rtol=rtol)
        _assert_within_tolerance(ours, calls, xtol, rtol)
        assert abs(ours) <= xtol + rtol * abs(ours) or ours ** 19 == 0
        in_100.append(fast)
    assert zero_divisors, "the run went through a vanishing denominator"
    # at xtol = rtol = 4 eps brentq needs 121 iterations (see SLOW["fun6.1"])
    assert in_100 == [False, True, True]
    # the defaults (brentq's rtol is 4 eps of the float type; find_root's 4 * 2.2e-16)
    assert abs(find_root(lambda x: x ** 19, -1.0, 4.0)) < 2e-12


@pytest.mark.parametrize("k", [3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 25, 31, 41])
@pytest.mark.parametrize("a,b", [(-1.0, 4.0), (-2.0, 5.0), (-1.0, 10.0), (-5.0, 50.0),
                                 (-10.0, 100.0), (-4.0, 1.0), (-3.0, 3.0 + 2 ** -20)])
def test_odd_powers_match_brentq(k, a, b):
    """``x**k`` for odd ``k``: the higher the power, the earlier its values underflow."""
    for xtol, rtol in TOLERANCES:
        ours, calls, _ = _converged_as_brentq(lambda x: x ** k, a, b, xtol=xtol, rtol=rtol)
        _assert_within_tolerance(ours, calls, xtol, rtol)
        # the only sign change is at 0; x**k is exactly 0 below about 1e-323 ** (1/k)
        assert abs(ours) <= xtol + rtol * abs(ours) or ours ** k == 0


SPECIAL_CASES = [
    # exact zeros at an interpolation point
    ("secant lands on the zero", lambda x: 2.0 * x - 1.0, 0.0, 3.0),
    ("secant lands on the zero, reversed", lambda x: 0.5 - x, -1.0, 1.0),
    ("inverse quadratic exact", lambda x: math.sqrt(x + 1.0) - 1.0, -0.5, 3.0),
    ("a flat zero around 1", lambda x: 0.0 if abs(x - 1.0) < 1e-3 else x - 1.0, -3.0, 7.0),
    ("a zero at the bracket's end", lambda x: x - 2.0, 2.0, 5.0),
    # values that under- or overflow in the interpolation
    ("cubic scaled by 1e-300", lambda x: 1e-300 * (x ** 3 - 2 * x - 5), 2.0, 3.0),
    ("cubic scaled by 2**-1070", lambda x: 2.0 ** -1070 * (x ** 3 - 2 * x - 5), 2.0, 3.0),
    ("cubic scaled by 1e300", lambda x: 1e300 * (x ** 3 - 2 * x - 5), 2.0, 3.0),
    ("fifth power scaled by 1e-250", lambda x: 1e-250 * (x - 0.3) ** 5, -1.0, 2.0),
    ("1e-200 x through -0.5 .. 0.4", lambda x: 1e-200 * x, -0.5, 0.4),
    ("exp(x) - exp(-400), product underflows", lambda x: math.exp(x) - math.exp(-400.0),
     -450.0, -350.0),
    ("exp(x) - exp(400), product overflows", lambda x: math.exp(x) - math.exp(400.0),
     350.0, 450.0),
    # the cases of the first version of this file
    ("Wallis's cubic", lambda x: x ** 3 - 2 * x - 5, 2.0, 3.0),
    ("cos x - x", lambda x: math.cos(x) - x, 0.0, 1.0),
    ("exp x - 1e6", lambda x: math.exp(x) - 1e6, 0.0, 20.0),
    ("a fifth-order root", lambda x: (x - 1.0) ** 5, 0.0, 3.0),
    ("a near step", lambda x: math.atan(1e4 * (x - 0.3)), -1.0, 1.0),
    ("the identity", lambda x: x, -1.0, 0.5),
    ("log x + 40, root at 4.2e-18", lambda x: math.log(x) + 40.0, 1e-30, 1.0),
]


@pytest.mark.parametrize("f,a,b", [pytest.param(*c[1:], id=c[0]) for c in SPECIAL_CASES])
def test_special_cases_match_brentq(f, a, b):
    for xtol, rtol in TOLERANCES:
        ours, calls = _compare_with_brentq(f, a, b, xtol=xtol, rtol=rtol, maxiter=200)
        assert ours is not RuntimeError and ours is not ValueError
        _assert_within_tolerance(ours, calls, xtol, rtol)


def test_exact_zeros_end_the_search_where_they_are_hit():
    assert find_root(lambda x: 2.0 * x - 1.0, 0.0, 3.0) == 0.5  # the first secant step
    assert find_root(lambda x: x - 2.0, 2.0, 5.0) == 2.0  # a root at an end is returned
    assert math.copysign(1.0, find_root(lambda x: 1e-200 * x, -0.5, -0.0)) == -1.0


def test_ieee_divide_gives_what_c_gives():
    """``_ieee_divide`` against numpy's float64 division (C's ``/``), zeros and specials
    included."""
    specials = [1.0, -1.0, 2.5, 0.0, -0.0, math.inf, -math.inf, math.nan, 5e-324]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for num in specials:
            for den in specials + [4.0, -4.0]:
                got = scalar_search._ieee_divide(num, den)
                expected = float(np.float64(num) / np.float64(den))
                assert (math.isnan(got) and math.isnan(expected)) or \
                    _bits(got) == _bits(expected), (num, den)


# ------------------------------------------------------------------ scipy's single cases

def test_tolerance_on_a_flat_step_is_not_doubled():
    """test_zeros.py: with ``|f(0)| < |f(1)|`` and a flat step, brentq used to stop at 0,
    ``2 * (xtol + rtol |x|)`` from the root; the result is within the tolerance."""
    def f(x):
        return -0.1 if x < 0.5 else x - 0.6

    atol, rtol = 0.51, 4 * EPS
    ours, calls = _compare_with_brentq(f, 0.0, 1.0, xtol=atol, rtol=rtol)
    assert abs(ours - 0.6) <= atol + rtol * 0.6


@pytest.mark.parametrize("a,b,root", [(-450.0, -350.0, -400.0), (350.0, 450.0, 400.0)])
def test_bracket_check_whose_product_under_or_overflows(a, b, root):
    """test_zeros.py: ``f(a) * f(b)`` under- or overflows; the signs still bracket."""
    c = np.exp(root)
    ours, _ = _compare_with_brentq(lambda x: np.exp(x) - c, a, b, xtol=2e-12, rtol=4 * EPS)
    np.testing.assert_allclose(root, ours)


@pytest.mark.parametrize("maxiter,converged", [(10, False), (100, True)])
def test_maximum_iterations(maxiter, converged):
    """test_zeros.py: a cubic on ``[-30, 30]`` with tolerances 1e-6 needs more than 10
    iterations; with 10 brentq reports non-convergence and ``find_root`` raises."""
    def f(x):
        return ((1.2 * x - 2.3) * x + 3.4) * x - 4.5

    ours, calls = _compare_with_brentq(f, -30.0, 30.0, xtol=1e-6, rtol=1e-6, maxiter=maxiter)
    assert (ours is not RuntimeError) == converged
    if converged:
        assert len(calls) - 1 < maxiter
    else:
        assert len(calls) == maxiter + 2
        with pytest.raises(RuntimeError, match="no convergence in 10 iterations"):
            find_root(f, -30.0, 30.0, xtol=1e-6, rtol=1e-6, maxiter=maxiter)


def test_function_calls_are_counted_as_brentq_counts_them():
    """test_zeros.py: brentq reports as many calls as ``f`` received."""
    _, calls = _compare_with_brentq(lambda x: x ** 2 - 1, 0.0, 10.0, xtol=2e-12, rtol=4 * EPS)
    _, info = brentq(lambda x: x ** 2 - 1, 0.0, 10.0, full_output=True)
    assert len(calls) == info.function_calls


def test_underflowing_values_and_a_negative_zero_end():
    """test_zeros.py: ``1e-200 x``; the same signs are refused, a sign change converges,
    and ``-0.0`` at an end is a root."""
    f = lambda x: 1e-200 * x  # noqa: E731
    with pytest.raises(ValueError, match="opposite signs"):
        find_root(f, -0.5, -0.4)
    ours, _ = _compare_with_brentq(f, -0.5, 0.4, xtol=2e-12, rtol=4 * EPS)
    assert abs(ours) <= 1e-8
    ours, _ = _compare_with_brentq(f, -0.5, -0.0, xtol=2e-12, rtol=4 * EPS)
    assert ours == 0


def test_find_root_refuses_a_bracket_without_a_sign_change():
    with pytest.raises(ValueError, match="opposite signs"):
        find_root(lambda x: x * x + 1.0, -1.0, 1.0)
    _compare_with_brentq(lambda x: x * x + 1.0, -1.0, 1.0, xtol=2e-12, rtol=4 * EPS)


def test_find_root_refuses_nan_and_a_same_sign_bracket_whose_product_underflows():
    """A NaN has no sign (scipy's brentq refuses it too, test_zeros.py), and
    1e-170 * 1e-170 underflows to 0: the bracket check compares signs, not the product."""
    with pytest.raises(ValueError, match="NaN"):
        find_root(lambda x: math.nan if 0.3 < x < 0.6 else x - 0.45, 0.0, 1.0)
    with pytest.raises(ValueError, match="NaN"):
        find_root(lambda x: math.nan, 0.0, 1.0)
    with pytest.raises(ValueError, match="opposite signs"):
        find_root(lambda x: 1e-170 * (1 + x * x), 1.0, 2.0)


def test_find_root_refuses_the_tolerances_brentq_refuses():
    """test_zeros.py: ``xtol <= 0`` and ``rtol < 4 eps`` are refused."""
    for xtol, rtol in ((-1e-6, 4 * EPS), (0.0, 4 * EPS), (1e-6, 2 * EPS)):
        with pytest.raises(ValueError):
            brentq(lambda x: x - 0.1, -1e8, 1e7, xtol=xtol, rtol=rtol)
        with pytest.raises(ValueError, match="xtol"):
            find_root(lambda x: x - 0.1, -1e8, 1e7, xtol=xtol, rtol=rtol)
    with pytest.raises(ValueError, match="finite"):
        minimize_bounded(lambda x: x, 0.0, math.inf)


# ------------------------------------------------------------------ the bounded minimizer

def _compare_with_bounded(f, lo, hi, *, xatol=1e-5, maxfun=500):
    """Run ``minimize_scalar(method="bounded")`` and ``minimize_bounded`` and assert the same
    evaluation points and the same result, bit for bit; return ``minimize_bounded``'s."""
    g_ref, ref_calls = _recorded(f)
    g_ours, our_calls = _recorded(f)
    ref = minimize_scalar(g_ref, bounds=(lo, hi), method="bounded",
                          options={"xatol": xatol, "maxiter": maxfun})
    ours = minimize_bounded(g_ours, lo, hi, xatol=xatol, maxfun=maxfun)
    assert [(_bits(x), _bits(fx)) for x, fx in our_calls] == \
        [(_bits(x), _bits(fx)) for x, fx in ref_calls]
    assert (_bits(ours.x), _bits(ours.fun)) == (_bits(ref.x), _bits(ref.fun))
    assert ours.nfev == ref.nfev == len(our_calls)
    assert ours.success == ref.success
    return ours


MIN_CASES = [
    (lambda x: (x - 1.0) ** 2, 0.0, 3.0, 1.0),
    (lambda x: math.cos(x), 2.0, 5.0, math.pi),
    (lambda x: -math.sin(x) / (x + 0.1), 0.0, 3.0, None),
    (lambda x: abs(x - 0.25), 0.0, 1.0, 0.25),            # a kink
    (lambda x: x, 0.0, 1.0, 0.0),                          # the minimum on the bound
    (lambda x: 1e-9 * (x - 7.5) ** 4 + 3.0, 5.0, 10.0, None),  # flat to rounding near 7.5
    (lambda x: (x - 1.5) ** 2 - 0.8, 0.0, 1.0, 1.0),        # test_optimize.py's, bound active
    (lambda x: (x - 1.5) ** 2 - 0.8, 1.0, 5.0, 1.5),
    (lambda x: x ** 2 + 0.1 * math.sin(x), -1.0, 1.0, None),
    (lambda x: x ** 4, -0.1, 0.2, 0.0),
]


@pytest.mark.parametrize("f,lo,hi,exact", MIN_CASES)
def test_minimize_bounded_matches_scipy_bounded(f, lo, hi, exact):
    for xatol in (1e-5, 1e-10, 1e-12):
        ours = _compare_with_bounded(f, lo, hi, xatol=xatol)
        assert ours.success
        if exact is not None:
            assert abs(ours.x - exact) <= 1e-4


def test_fminbound_cases():
    """test_optimize.py's ``test_fminbound``/``test_fminbound_scalar``/``test_minimize_scalar``
    (bounded): ``(x - 1.5)**2 - 0.8`` on ``[0, 1]`` (bound active) and ``[1, 5]``."""
    def fun(x, a=1.5):
        return (x - a) ** 2 - 0.8

    assert abs(_compare_with_bounded(fun, 0, 1).x - 1) <= 1e-4
    assert abs(_compare_with_bounded(fun, 1, 5).x - 1.5) <= 1e-6
    assert abs(minimize_bounded(fun, 1, np.array(5)).x - 1.5) <= 1e-6
    with pytest.raises(ValueError):
        minimize_scalar(fun, bounds=(5, 1), method="bounded")
    with pytest.raises(ValueError, match="lo < hi"):
        minimize_bounded(fun, 5, 1)


def test_equal_bounds_are_refused():
    """scipy's ``fminbound(f, 0, 0)`` returns 0 after one call (test_optimize.py); this
    port documents ``lo < hi`` and refuses an empty interval."""
    assert minimize_scalar(lambda x: x ** 2, bounds=(0, 0), method="bounded").x == 0
    with pytest.raises(ValueError, match="lo < hi"):
        minimize_bounded(lambda x: x, 1.0, 1.0)


def test_result_attributes():
    res = _compare_with_bounded(lambda x: (x - 1.5) ** 2 - 0.8, -10, 10)
    for name in ("x", "fun", "success", "nfev", "message"):
        assert hasattr(res, name)


def test_nan_values_end_in_failure():
    """test_optimize.py's ``test_nan_values``: NaN from the fifth call on, 20 calls at most."""
    def counted():
        count = [0]

        def func(x):
            count[0] += 1
            return np.nan if count[0] > 4 else x ** 2 + 0.1 * np.sin(x)

        return func

    ours = minimize_bounded(counted(), -1, 1, maxfun=20)
    ref = minimize_scalar(counted(), bounds=(-1, 1), method="bounded", options={"maxiter": 20})
    assert not ours.success and not ref.success
    assert _bits(ours.x) == _bits(ref.x) and ours.nfev == ref.nfev
    m = minimize_bounded(lambda x: float("nan"), 0.0, 1.0)
    assert not m.success


def test_defaults_and_a_tight_xatol():
    """test_optimize.py: ``x**2`` on ``[1, 100]`` with ``xatol = 1e-10`` stops at the bound 1."""
    ours = _compare_with_bounded(lambda x: x ** 2, 1, 100, xatol=1e-10)
    np.testing.assert_allclose(ours.x, 1)


def test_non_finite_bounds_are_refused():
    for bounds in ((1, np.inf), (np.nan, 1)):
        with pytest.raises(ValueError, match="finite scalars"):
            minimize_scalar(np.sin, bounds=bounds, method="bounded")
        with pytest.raises(ValueError, match="finite lo < hi"):
            minimize_bounded(np.sin, *bounds)


def test_maximum_evaluations_end_in_failure():
    """test_optimize.py: three calls at most on ``(x - 1)**2`` over ``[-2, 10]``."""
    ours = _compare_with_bounded(lambda x: (x - 1) ** 2, -2, 10, maxfun=3)
    assert not ours.success and ours.nfev == 3 and "maximum" in ours.message
    m = minimize_bounded(lambda x: math.sin(5 * x), 0.0, 10.0, xatol=1e-12, maxfun=5)
    assert not m.success and "maximum" in m.message
