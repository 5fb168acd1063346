"""The small-gain test (A.16) over the whole frequency axis: closed-form limits and the infimum.

The gap of (A.16) is ``g(w) = |1 + 1/(H(jw) P_n(jw))| - |M(jw)|`` with ``H = -G_uy`` (the
controller's y -> u channel, negated), ``P_n`` the nominal model, ``P`` the plant and
``M = P/P_n - 1``. Its infimum over ``w`` in ``[0, inf)`` is one of

* the ``w -> 0`` limit, in closed form from the leading low-frequency terms ``c s^k`` of
  ``H``, ``P_n`` and ``P`` (:func:`asymptote`): an integrator in ``H`` sends the bound to 1,
  and ``|M|`` tends to ``|P(0)/P_n(0) - 1|`` (or 1, or infinity, by the orders at ``s = 0``);
* the ``w -> inf`` limit, in closed form from the leading high-frequency terms;
* the lowest interior local minimum of ``g`` on a log grid that reaches two decades beyond
  every pole and zero of ``H``, ``P_n`` and ``P``, refined by a bounded scalar search.

Each finite closed-form limit is checked against the exact gap six decades below (above) the
slowest (fastest) nonzero pole or zero; a limit that disagrees (say, a slow pole taken for an
integrator) is not used, and the grid's end stands in for it (``binding == "grid_edge"``), so
the answer is never silently a limit of the wrong order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..lti.freqresp import siso_response
from ..lti.roots import minimize_bounded
from ..lti.zeros import transmission_zeros

__all__ = ["asymptote", "SmallGainInfimum", "small_gain_infimum", "small_gain_grid",
           "gap_limit", "LIMIT_CHECK_RTOL", "CHECK_REACH"]

#: A closed-form limit must agree with the exact gap this well (relative to 1 + |limit|) ...
LIMIT_CHECK_RTOL = 1e-5
#: ... this factor beyond the slowest (fastest) nonzero pole or zero.
CHECK_REACH = 1e6
#: Poles and zeros within this fraction of the largest one (and 1) count as at the origin.
ORIGIN_TOL = 1e-9
#: An interior minimum lies this far (relative to 1 + |gap|) below a neighbour.
MIN_DEPTH = 1e-12
#: The grid reaches this factor beyond the slowest and the fastest nonzero pole or zero.
GRID_REACH = 100.0


def _poles_zeros(A, B, C, D) -> tuple[np.ndarray, np.ndarray]:
    if A.shape[0] == 0:
        return np.zeros(0, complex), np.zeros(0, complex)
    return np.linalg.eigvals(A), transmission_zeros(A, B, C, D)


def asymptote(A, B, C, D, *, at: str = "zero") -> tuple[int, float]:
    """The leading term ``c s^k`` of a real SISO ``F(s) = C (sI - A)^-1 B + D``.

    From the zero-pole-gain form ``F = g prod(s - z_i) / prod(s - p_j)`` (zeros are the
    invariant zeros, so uncontrollable or unobservable modes cancel): as ``s -> 0``,
    ``k`` is the number of zeros minus poles at the origin (within :data:`ORIGIN_TOL`) and
    ``c = g prod(-z_i) / prod(-p_j)`` over the others; as ``s -> inf``, ``k`` is the number
    of zeros minus poles and ``c = g``.

    Parameters
    ----------
    A, B, C, D : arrays
        A SISO state space.
    at : {"zero", "infinity"}

    Returns
    -------
    (int, float)
        ``(k, c)``; ``(0, 0.0)`` when ``F`` is identically zero.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[0.0, 1.0], [0.0, -2.0]]); B = np.array([[0.0], [3.0]])
    >>> C = np.array([[1.0, 0.0]]); D = np.zeros((1, 1))
    >>> k, c = asymptote(A, B, C, D)               # 3 / (s (s + 2)) ~ 1.5 / s
    >>> k, round(c, 12)
    (-1, 1.5)
    >>> k, c = asymptote(A, B, C, D, at="infinity")   # ~ 3 / s^2
    >>> k, round(c, 12)
    (-2, 3.0)
    """
    poles, zeros = (np.asarray(v, dtype=complex) for v in _poles_zeros(A, B, C, D))
    scale = max([1.0] + [float(v) for v in np.abs(np.concatenate([poles, zeros]))])
    # The gain g, from F at a point off the imaginary axis where nothing is close.
    mid = np.abs(np.concatenate([poles, zeros]))
    mid = mid[mid > ORIGIN_TOL * scale]
    r0 = float(np.exp(np.mean(np.log(mid)))) if mid.size else 1.0
    s0 = r0 * np.exp(0.3j * np.pi)
    with np.errstate(all="ignore"):
        f0 = siso_response(A, B, C, D, [s0])[0]
    if f0 == 0 or not np.isfinite(f0):
        return 0, 0.0
    log_g = np.log(f0) + np.sum(np.log(s0 - poles)) - np.sum(np.log(s0 - zeros))
    if at == "infinity":
        return int(zeros.size - poles.size), float(np.real(np.exp(log_g)))
    if at != "zero":
        raise ValueError(f"at must be 'zero' or 'infinity', got {at!r}")
    p0 = np.abs(poles) <= ORIGIN_TOL * scale
    z0 = np.abs(zeros) <= ORIGIN_TOL * scale
    log_c = log_g + np.sum(np.log(-zeros[~z0])) - np.sum(np.log(-poles[~p0]))
    return int(z0.sum() - p0.sum()), float(np.real(np.exp(log_c)))


def gap_limit(h, pn, p, *, at: str = "zero") -> float:
    """The limit of the (A.16) gap from the leading terms ``(k, c)`` of ``H``, ``P_n``, ``P``.

    Parameters
    ----------
    h, pn, p : (int, float)
        :func:`asymptote` of ``H = -G_uy``, ``P_n`` and ``P`` at the same end.
    at : {"zero", "infinity"}
        Which end: a term ``c s^k`` vanishes there when ``k > 0`` (at zero) or ``k < 0``
        (at infinity), and diverges in the other case.

    Returns
    -------
    float
        ``lim (|1 + 1/(H P_n)| - |P/P_n - 1|)``; ``inf`` or ``-inf`` when one side
        diverges, ``nan`` when both do or a term vanishes identically.

    Examples
    --------
    >>> round(gap_limit((-1, 5.0), (0, 2.0), (0, 2.2)), 12)   # integrator in H: bound 1, |M| = 0.1
    0.9
    >>> gap_limit((0, 5.0), (-1, 2.0), (-2, 1.0), at="infinity")   # bound -> inf, |M| -> 1
    inf
    """
    (kh, ch), (kn, cn), (kp, cp) = h, pn, p
    if ch == 0 or cn == 0 or cp == 0:
        return float("nan")
    sign = 1 if at == "zero" else -1  # +1: s^k -> 0 for k > 0

    def lim(k, c, one_plus_inverse: bool):
        if k * sign > 0:  # the term vanishes
            return float("inf") if one_plus_inverse else 1.0
        if k * sign < 0:  # it diverges
            return 1.0 if one_plus_inverse else float("inf")
        return abs(1.0 + 1.0 / c) if one_plus_inverse else abs(c - 1.0)

    bound = lim(kh + kn, ch * cn, True)
    m = lim(kp - kn, cp / cn, False)
    if np.isinf(bound) and np.isinf(m):
        return float("nan")
    return float(bound - m)


def small_gain_grid(characteristic, *, w_min: float = 1e-3, w_max: float = 1e4,
                    n_points: int = 4000) -> np.ndarray:
    """The log grid of the gap: ``n_points`` over ``[w_min, w_max]``, extended at that density.

    The grid reaches :data:`GRID_REACH` beyond the slowest and the fastest nonzero pole or
    zero in ``characteristic``; inside ``[w_min, w_max]`` it is ``np.logspace(log10(w_min),
    log10(w_max), n_points)`` exactly.

    Parameters
    ----------
    characteristic : (k,) complex array
        Poles and zeros of ``H``, ``P_n`` and ``P``.
    w_min, w_max : float
    n_points : int

    Returns
    -------
    (N,) array
    """
    lo, hi = np.log10(w_min), np.log10(w_max)
    core = np.logspace(lo, hi, n_points)
    mag = np.abs(np.asarray(characteristic, dtype=complex).ravel())
    scale = max(1.0, float(mag.max())) if mag.size else 1.0
    mag = mag[np.isfinite(mag) & (mag > ORIGIN_TOL * scale)]
    if not mag.size:
        return core
    step = (hi - lo) / (n_points - 1)
    below = int(max(0, np.ceil((lo - np.log10(mag.min() / GRID_REACH)) / step)))
    above = int(max(0, np.ceil((np.log10(mag.max() * GRID_REACH) - hi) / step)))
    parts = [lo - step * np.arange(below, 0, -1), np.log10(core), hi + step * np.arange(1, above + 1)]
    return np.concatenate([10.0 ** parts[0], core, 10.0 ** parts[2]])


@dataclass(frozen=True)
class SmallGainInfimum:
    """Where the gap of (A.16) is smallest over ``[0, inf)``.

    Attributes
    ----------
    margin : float
        The infimum.
    frequency : float
        Where it binds (rad/s): ``0.0`` for the ``w -> 0`` limit, ``inf`` for ``w -> inf``.
    binding : {"dc", "interior", "high_frequency", "grid_edge"}
    dc_limit, high_frequency_limit : float
        The closed-form limits (``nan`` when not determined or not confirmed).
    interior_margin, interior_frequency : float
        The lowest interior local minimum of the gap, refined (``nan`` when the gap has none).
    """

    margin: float
    frequency: float
    binding: str
    dc_limit: float
    high_frequency_limit: float
    interior_margin: float
    interior_frequency: float


def _confirmed(limit: float, gap_fun, w_check: float) -> float:
    """``limit`` when the exact gap at ``w_check`` agrees with it, else nan."""
    if not np.isfinite(limit):
        return limit if np.isinf(limit) else float("nan")
    g = float(gap_fun(np.array([w_check]))[0])
    return limit if abs(g - limit) <= LIMIT_CHECK_RTOL * (1.0 + abs(limit)) else float("nan")


def _interior(gap_fun, w: np.ndarray, gap: np.ndarray) -> tuple[float, float]:
    """The lowest interior local minimum of ``gap`` on ``w``, refined in log-frequency."""
    g = np.where(np.isfinite(gap), gap, np.inf)
    # A minimum lies below one neighbour by more than rounding and not above the other: the
    # plateaus towards 0 and infinity (flat to rounding) have none.
    tol = MIN_DEPTH * (1.0 + np.abs(g[1:-1]))
    left, mid, right = g[:-2], g[1:-1], g[2:]
    inner = np.flatnonzero(((mid <= left) & (mid < right - tol))
                           | ((mid < left - tol) & (mid <= right))) + 1
    if not inner.size:
        return float("nan"), float("nan")
    i = int(inner[np.argmin(g[inner])])
    best_w, best = float(w[i]), float(g[i])
    lo, hi = np.log10(w[i - 1]), np.log10(w[i + 1])
    res = minimize_bounded(lambda lw: float(gap_fun(np.array([10.0 ** lw]))[0]), lo, hi,
                           xatol=1e-10)
    if res.success and res.fun < best:
        best_w, best = float(10.0 ** res.x), float(res.fun)
    return best, best_w


def small_gain_infimum(gap_fun, w: np.ndarray, gap: np.ndarray, terms0, terms_inf,
                       characteristic) -> SmallGainInfimum:
    """The infimum of the (A.16) gap over ``[0, inf)`` (see the module docstring).

    Parameters
    ----------
    gap_fun : callable
        ``w (array) -> gap (array)``, the exact gap.
    w, gap : (N,) arrays
        The grid (:func:`small_gain_grid`) and the gap on it.
    terms0, terms_inf : tuple of three (int, float)
        :func:`asymptote` of ``H``, ``P_n`` and ``P`` at ``s = 0`` and ``s = inf``.
    characteristic : (k,) complex array
        Their poles and zeros (where the limits are checked).

    Returns
    -------
    SmallGainInfimum
    """
    mag = np.abs(np.asarray(characteristic, dtype=complex))
    scale = max(1.0, float(mag.max())) if mag.size else 1.0
    mag = mag[mag > ORIGIN_TOL * scale]
    slow = float(mag.min()) if mag.size else 1.0
    fast = float(mag.max()) if mag.size else 1.0
    with np.errstate(all="ignore"):
        dc = _confirmed(gap_limit(*terms0), gap_fun, slow / CHECK_REACH)
        hf = _confirmed(gap_limit(*terms_inf, at="infinity"), gap_fun, fast * CHECK_REACH)
    inner, w_inner = _interior(gap_fun, w, gap)
    cands = [(inner, w_inner, "interior")]
    cands.append((dc, 0.0, "dc") if not np.isnan(dc) else (float(gap[0]), float(w[0]), "grid_edge"))
    cands.append((hf, float("inf"), "high_frequency") if not np.isnan(hf)
                 else (float(gap[-1]), float(w[-1]), "grid_edge"))
    value, freq, binding = min((c for c in cands if not np.isnan(c[0])), key=lambda c: c[0],
                               default=(float("nan"), float("nan"), "grid_edge"))
    return SmallGainInfimum(margin=float(value), frequency=float(freq), binding=binding,
                            dc_limit=float(dc), high_frequency_limit=float(hf),
                            interior_margin=float(inner), interior_frequency=float(w_inner))
