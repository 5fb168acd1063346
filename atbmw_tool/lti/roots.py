"""Brent's scalar root finder and bounded minimizer, in plain Python.

The margins, bandwidths and small-gain infima refine a grid value with a handful of calls
to one of these two searches. :mod:`scipy.optimize` has both (``brentq``,
``minimize_scalar(method="bounded")``) but importing it costs about 0.6 s (it pulls in
linprog, scipy.sparse and scipy.special), several times what ``atbmw check`` computes;
these are the same algorithms (R. P. Brent, *Algorithms for Minimization without
Derivatives*, 1973, ch. 4 and 5), and the tests compare them with scipy's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["find_root", "ScalarMinimum", "minimize_bounded"]

_EPS = 2.2e-16  # the machine epsilon as scipy's bounded search rounds it (same steps)
_GOLDEN = 0.5 * (3.0 - math.sqrt(5.0))


def _ieee_divide(num: float, den: float) -> float:
    """``num / den`` as IEEE 754 arithmetic (and so scipy's C code) computes it.

    Python raises :class:`ZeroDivisionError` on a zero divisor; IEEE 754 gives ``±inf``
    (signed by both operands) for a nonzero numerator and NaN for ``0 / 0`` or ``NaN / 0``.

    Parameters
    ----------
    num, den : float
        Numerator and divisor.

    Returns
    -------
    float
    """
    if den != 0:  # also a NaN divisor: Python gives NaN without raising
        return num / den
    if num == 0 or math.isnan(num):
        return math.nan
    return math.copysign(math.inf, num) * math.copysign(1.0, den)


def find_root(f, a: float, b: float, *, xtol: float = 2e-12, rtol: float = 4 * _EPS,
              maxiter: int = 100) -> float:
    """A root of ``f`` in ``[a, b]`` by Brent's method (``f(a)`` and ``f(b)`` of opposite sign).

    Inverse quadratic interpolation or the secant step where it shortens the bracket fast
    enough, bisection otherwise; the result is within ``xtol + rtol * |x|`` of a sign change,
    or a point where ``f`` is exactly 0.

    Parameters
    ----------
    f : callable
        ``f(x) -> float``.
    a, b : float
        The bracket.
    xtol, rtol : float
        Absolute and relative tolerance on the root.
    maxiter : int
        Most iterations; each evaluates ``f`` once but the one that finds the tolerance
        met, so ``f`` is called ``maxiter + 2`` times at most.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If ``f(a)`` and ``f(b)`` have the same sign, ``f`` returns NaN (as
        :func:`scipy.optimize.brentq` does: a NaN has no sign to bracket with), or
        ``xtol <= 0`` or ``rtol < 4 * 2.2e-16``.
    RuntimeError
        If the tolerance is not reached within ``maxiter`` iterations.

    Notes
    -----
    A line-by-line port of scipy's ``scipy/optimize/Zeros/brentq.c``, evaluating ``f`` at
    the same points in the same order. Where an interpolation denominator vanishes (the
    function values, or their divided differences, underflow: e.g. ``x**19`` near 0) the
    C code's IEEE division gives ``±inf`` or NaN, the step fails the acceptance test and
    the iteration bisects; :func:`_ieee_divide` reproduces that division here.

    Examples
    --------
    >>> round(find_root(lambda x: x * x - 2.0, 0.0, 2.0), 12)
    1.414213562373
    >>> abs(find_root(lambda x: x ** 19, -1.0, 4.0)) < 2e-12  # bisects where x**19 underflows
    True
    """
    if not (xtol > 0 and rtol >= 4 * _EPS):
        raise ValueError(f"find_root: needs xtol > 0 and rtol >= 4 eps, got {xtol}, {rtol}")

    def value(x):
        fx = float(f(x))
        if math.isnan(fx):
            raise ValueError(f"find_root: f({x!r}) is NaN")
        return fx

    x_pre, x_cur = float(a), float(b)
    f_pre, f_cur = value(x_pre), value(x_cur)
    if f_pre == 0:
        return x_pre
    if f_cur == 0:
        return x_cur
    if (f_pre < 0) == (f_cur < 0):  # signs, not the product, which can underflow
        raise ValueError("find_root: f(a) and f(b) must have opposite signs")
    x_blk = f_blk = s_pre = s_cur = 0.0
    for _ in range(maxiter):
        if f_pre != 0 and f_cur != 0 and (f_pre < 0) != (f_cur < 0):
            x_blk, f_blk = x_pre, f_pre
            s_pre = s_cur = x_cur - x_pre
        if abs(f_blk) < abs(f_cur):  # keep the best point in x_cur
            x_pre, x_cur, x_blk = x_cur, x_blk, x_cur
            f_pre, f_cur, f_blk = f_cur, f_blk, f_cur
        delta = 0.5 * (xtol + rtol * abs(x_cur))
        s_bis = 0.5 * (x_blk - x_cur)
        if f_cur == 0 or abs(s_bis) < delta:
            return x_cur
        if abs(s_pre) > delta and abs(f_cur) < abs(f_pre):
            if x_pre == x_blk:  # secant
                s_try = _ieee_divide(-f_cur * (x_cur - x_pre), f_cur - f_pre)
            else:  # inverse quadratic interpolation
                d_pre = _ieee_divide(f_pre - f_cur, x_pre - x_cur)
                d_blk = _ieee_divide(f_blk - f_cur, x_blk - x_cur)
                s_try = _ieee_divide(-f_cur * (f_blk * d_blk - f_pre * d_pre),
                                     d_blk * d_pre * (f_blk - f_pre))
            # MIN(|s_pre|, 3 |s_bis| - delta) as C's macro takes it: the second unless the
            # first is smaller (Python's min keeps the first where either is NaN)
            s_max = 3 * abs(s_bis) - delta
            s_max = abs(s_pre) if abs(s_pre) < s_max else s_max
            # a step that is not finite (a vanishing denominator) fails the comparison, as
            # in C, and bisects
            if 2 * abs(s_try) < s_max:
                s_pre, s_cur = s_cur, s_try
            else:
                s_pre = s_cur = s_bis
        else:
            s_pre = s_cur = s_bis
        x_pre, f_pre = x_cur, f_cur
        x_cur += s_cur if abs(s_cur) > delta else (delta if s_bis > 0 else -delta)
        f_cur = value(x_cur)
    raise RuntimeError(f"find_root: no convergence in {maxiter} iterations")


@dataclass(frozen=True)
class ScalarMinimum:
    """The result of :func:`minimize_bounded`.

    Attributes
    ----------
    x, fun : float
        The minimizer found and ``f(x)``.
    success : bool
        ``False`` when ``maxfun`` was reached or ``f`` returned NaN.
    nfev : int
        Evaluations of ``f``.
    message : str
    """

    x: float
    fun: float
    success: bool
    nfev: int
    message: str


def _parabolic_step(points, values, e, bracket):
    """Brent's parabola through ``points = (x, w, v)``: the step from ``x``, or ``None`` when
    it is longer than half the step before last (``e``) or leaves the bracket."""
    (x, w, v), (fx, fw, fv), (a, b) = points, values, bracket
    r = (x - w) * (fx - fv)
    q = (x - v) * (fx - fw)
    p = (x - v) * q - (x - w) * r
    q = 2.0 * (q - r)
    if q > 0.0:
        p = -p
    q = abs(q)
    if abs(p) < abs(0.5 * q * e) and q * (a - x) < p < q * (b - x):
        return p / q
    return None


def minimize_bounded(f, lo: float, hi: float, *, xatol: float = 1e-5,
                     maxfun: int = 500) -> ScalarMinimum:
    """A local minimum of ``f`` on ``[lo, hi]`` by Brent's golden-section/parabolic search.

    Parameters
    ----------
    f : callable
        ``f(x) -> float``.
    lo, hi : float
        The interval (``lo < hi``).
    xatol : float
        Absolute tolerance on the minimizer.
    maxfun : int
        Most evaluations of ``f``.

    Returns
    -------
    ScalarMinimum

    Examples
    --------
    >>> m = minimize_bounded(lambda x: (x - 1.0) ** 2, 0.0, 3.0, xatol=1e-10)
    >>> round(m.x, 8), m.success
    (1.0, True)
    """
    a, b = float(lo), float(hi)
    if not (a < b and math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"minimize_bounded: needs finite lo < hi, got {lo}, {hi}")
    sqrt_eps = math.sqrt(_EPS)
    x = w = v = a + _GOLDEN * (b - a)
    fx = fw = fv = float(f(x))
    nfev, d, e = 1, 0.0, 0.0
    fu = math.inf
    while True:
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * abs(x) + xatol / 3.0
        tol2 = 2.0 * tol1
        if abs(x - xm) <= tol2 - 0.5 * (b - a):
            break
        step = (_parabolic_step((x, w, v), (fx, fw, fv), e, (a, b)) if abs(e) > tol1
                else None)
        if step is not None:
            e, d = d, step
            if (x + d - a) < tol2 or (b - (x + d)) < tol2:  # the trial point near a bound
                d = tol1 if xm >= x else -tol1
        else:
            e = (a - x) if x >= xm else (b - x)
            d = _GOLDEN * e
        u = x + (d if abs(d) >= tol1 else math.copysign(tol1, d) if d != 0 else tol1)
        fu = float(f(u))
        nfev += 1
        if fu <= fx:
            if u >= x:
                a = x
            else:
                b = x
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu <= fv or v == x or v == w:
                v, fv = u, fu
        if nfev >= maxfun:
            return ScalarMinimum(x=x, fun=fx, success=False, nfev=nfev,
                                 message=f"maximum number of evaluations ({maxfun}) reached")
    if math.isnan(x) or math.isnan(fx) or math.isnan(fu):
        return ScalarMinimum(x=x, fun=fx, success=False, nfev=nfev, message="f returned NaN")
    return ScalarMinimum(x=x, fun=fx, success=True, nfev=nfev, message="converged")
