"""The crossing engine of the loop margins: roots of a loop's response on a frequency grid,
refined by Brent's method, and the crossings of the negative real axis, continuous or sampled.

One search serves :func:`atbmw_tool.analysis.margins.loop_margins` and
:func:`atbmw_tool.analysis.sampled.sampled_margins`: the gain crossovers
(:func:`gain_crossovers`), the phase crossovers (:func:`negative_axis_crossings`), the
sensitivity peaks (:func:`sensitivity_peaks`) and the bandwidth (:func:`bandwidth`), where
the sampled loop differs from the continuous one only by its Nyquist end (``w_max``). Degenerate loops are read as
python-control's ``stability_margins`` reads them: a phase that is -180 deg to rounding over
an interval (``1/s^2``) has no phase crossover there, a point where ``|L|`` is zero to
rounding (a loop zero on the axis, the ZOH zero at ``z = -1`` of a double integrator) is no
crossing with a finite gain margin, and the ends ``w = 0`` (``z = 1``) and Nyquist
(``z = -1``) are not tested where the loop has a pole (an integrator). "To rounding" is
relative to the terms the response is summed from (:func:`response_scale`).
"""

from __future__ import annotations

import numpy as np

from .roots import find_root, minimize_bounded

__all__ = ["ROUNDING", "PHASE_SCREEN", "bandwidth", "flat_runs", "gain_crossovers",
           "negative_axis_crossings", "refine_peak", "response_scale", "roots_on_grid",
           "sensitivity_peaks"]

#: A response value (or its imaginary part) at most this fraction of
#: :func:`response_scale` is zero to rounding: four orders above the error of the solve
#: that computes it (about ``eps`` times the scale), and below what a pole-zero pair
#: cancelling to 1e-8 leaves.
ROUNDING = 1e-12

#: Grid points with ``|Im L| <= PHASE_SCREEN |L|`` are the only ones whose imaginary part
#: is compared with the rounding level (on a normal loop: none, or the few points next to
#: a crossing).
PHASE_SCREEN = 1e-4


def response_scale(A, B, C, D, p) -> np.ndarray:
    """``|C| |(pI - A)^-1| |B| + |D|`` (elementwise absolute values) at the complex points ``p``.

    The size of the terms a SISO response ``C (pI - A)^-1 B + D`` is summed from, inside
    the solve as well as after it: its rounding error is a small multiple of ``eps`` times
    this, so a value below ``ROUNDING`` times it is zero to rounding (a zero of the loop, or
    the imaginary part of a real response).

    Parameters
    ----------
    A, B, C, D : arrays
        The SISO system, ``(n, n), (n, 1), (1, n), (1, 1)``.
    p : complex array
        Points ``s`` (or ``z`` for a sampled loop).

    Returns
    -------
    (len(p),) float array
        ``inf`` at a point on a pole.

    Examples
    --------
    The ZOH of ``1/s^2`` at ``dt = 0.1`` has its zero at ``z = -1``: the response computed
    there is zero to rounding.

    >>> dt = 0.1
    >>> A, B = np.array([[1.0, dt], [0.0, 1.0]]), np.array([[dt ** 2 / 2], [dt]])
    >>> C, D = np.array([[1.0, 0.0]]), np.zeros((1, 1))
    >>> L = (C @ np.linalg.solve(-np.eye(2) - A, B) + D)[0, 0]
    >>> bool(abs(L) <= ROUNDING * response_scale(A, B, C, D, [-1.0])[0])
    True
    """
    p = np.atleast_1d(np.asarray(p, dtype=complex)).ravel()
    n = A.shape[0]
    if n == 0:
        return np.full(p.shape, abs(float(D[0, 0])))
    M = p[:, None, None] * np.eye(n) - A
    with np.errstate(all="ignore"):
        try:
            Minv = np.linalg.solve(M, np.broadcast_to(np.eye(n, dtype=complex), (p.size, n, n)))
        except np.linalg.LinAlgError:  # a point on a pole: one by one
            if p.size == 1:
                return np.array([np.inf])
            return np.concatenate([response_scale(A, B, C, D, [pi]) for pi in p])
        return (np.abs(C) @ np.abs(Minv) @ np.abs(B))[:, 0, 0] + abs(float(D[0, 0]))


def roots_on_grid(f, w: np.ndarray, values: np.ndarray, bracket=None) -> list[float]:
    """Roots of ``f(w)`` (scalar function of w > 0) bracketed by sign changes of ``values``.

    ``bracket`` (``w.size - 1`` booleans), when given, says which grid intervals may hold a
    wanted root; the others are not refined.
    """
    x = np.log(w)
    roots = []
    sign = np.sign(values)
    exact = np.flatnonzero(sign == 0)
    roots.extend(float(w[i]) for i in exact)
    change = sign[:-1] * sign[1:] < 0
    idx = np.flatnonzero(change if bracket is None else change & bracket)
    for i in idx:
        # Work in log-frequency so the tolerance is relative.
        fa, fb = f(np.exp(x[i])), f(np.exp(x[i + 1]))
        if not (np.isfinite(fa) and np.isfinite(fb)):
            continue
        if fa == 0 or fb == 0 or fa * fb > 0:
            # The grid value sat on the root to rounding: take the end nearer to zero.
            roots.append(float(w[i] if abs(fa) <= abs(fb) else w[i + 1]))
            continue
        r = find_root(lambda lx: f(np.exp(lx)), x[i], x[i + 1], xtol=1e-14,
                      rtol=4 * np.finfo(float).eps, maxiter=200)
        roots.append(float(np.exp(r)))
    return sorted(set(roots))


def refine_peak(fun, w: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """Maximum of ``fun`` near the grid maximum of ``values``, refined in log-frequency."""
    i = int(np.nanargmax(values))
    best_w, best = float(w[i]), float(values[i])
    lo, hi = np.log10(w[max(i - 1, 0)]), np.log10(w[min(i + 1, w.size - 1)])
    if hi > lo:
        res = minimize_bounded(lambda lw: -float(fun(np.array([10.0 ** lw]))[0]), lo, hi,
                               xatol=1e-12)
        if np.isfinite(res.fun) and -res.fun > best:
            best_w, best = float(10.0 ** res.x), float(-res.fun)
    return best, best_w


def gain_crossovers(lp, w, Lw, *, w_max: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
    """Gain crossovers ``|L| = 1`` below ``w_max``: ``(frequencies, phase margins in deg)``.

    The roots of ``log |L|`` bracketed on the grid, refined by :func:`roots_on_grid`; the
    phase margin of each is ``180 deg + arg L`` wrapped into ``(-180, 180]``.

    Parameters
    ----------
    lp : callable
        ``lp(w)`` is the loop at the frequencies ``w`` (continuous or sampled).
    w, Lw : (N,) arrays
        The grid (rad/s) and ``lp(w)``.
    w_max : float
        Crossovers at or above it are dropped (Nyquist, ``pi/dt``, for a sampled loop).

    Returns
    -------
    (k,) float array, (k,) float array

    Examples
    --------
    ``L = 1/s`` crosses over at 1 rad/s with 90 deg of phase margin:

    >>> lp = lambda x: 1.0 / (1j * np.asarray(x))
    >>> w = np.logspace(-2, 2, 41)
    >>> wgc, pm = gain_crossovers(lp, w, lp(w))
    >>> wgc.round(9).tolist(), pm.round(9).tolist()
    ([1.0], [90.0])
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        wgc = roots_on_grid(lambda x: float(np.log(abs(lp(np.array([x]))[0]))), w,
                            np.log(np.abs(Lw)))
        wgc = [x for x in wgc if x < w_max]
        pms = np.degrees(np.angle(-lp(np.array(wgc)))) if wgc else np.zeros(0)
    return np.array(wgc, dtype=float), np.asarray(pms, dtype=float)


def sensitivity_peaks(lp, w, Lw, *, w_max: float = np.inf) -> tuple[float, float, float, float]:
    """The peaks of ``|1/(1 + L)|`` and ``|L/(1 + L)|``: ``(Ms, w_Ms, Mt, w_Mt)``.

    Each is the grid maximum refined by :func:`refine_peak`; the search never evaluates
    the loop above ``w_max`` (Nyquist for a sampled loop), and the frequencies are clipped
    to it. At a loop pole on the grid ``|T|`` is taken as 1.

    Parameters
    ----------
    lp : callable
        ``lp(w)`` is the loop at the frequencies ``w``.
    w, Lw : (N,) arrays
        The grid (rad/s) and ``lp(w)``.
    w_max : float

    Returns
    -------
    (float, float, float, float)

    Examples
    --------
    ``L = 1/s``: ``|S| = w / |1 + jw|`` and ``|T| = 1 / |1 + jw|`` peak at 1, at the grid's
    ends.

    >>> lp = lambda x: 1.0 / (1j * np.asarray(x))
    >>> w = np.logspace(-3, 3, 61)
    >>> [round(v, 5) for v in sensitivity_peaks(lp, w, lp(w))]
    [1.0, 1000.0, 1.0, 0.001]
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        Sv, Tv = np.abs(1.0 / (1.0 + Lw)), np.abs(Lw / (1.0 + Lw))
        Tv = np.where(np.isfinite(Tv), Tv, 1.0)

        def clip(x):
            return np.minimum(x, w_max)

        Ms, w_ms = refine_peak(lambda x: np.abs(1.0 / (1.0 + lp(clip(x)))), w, Sv)
        Mt, w_mt = refine_peak(lambda x: np.abs(lp(clip(x)) / (1.0 + lp(clip(x)))), w, Tv)
    return Ms, min(w_ms, w_max), Mt, min(w_mt, w_max)


def bandwidth(fun, w, dc: float, *, drop_db: float = 3.0) -> float:
    """The first frequency where ``|fun|`` falls ``drop_db`` below ``dc``, refined by Brent.

    The first grid point below the level brackets the crossing with the point before it
    (or ``w = 0``), and :func:`~atbmw_tool.lti.roots.find_root` refines it.

    Parameters
    ----------
    fun : callable
        ``fun(w)`` is the closed-loop response ``r -> y`` at the frequencies ``w``
        (continuous or sampled).
    w : (N,) array
        The grid (rad/s).
    dc : float
        ``|fun|`` at DC.
    drop_db : float

    Returns
    -------
    float
        ``inf`` if ``|fun|`` never drops on the grid, ``nan`` if ``dc`` is zero or not finite.

    Examples
    --------
    ``1/(s + 1)`` is 3 dB down at ``sqrt(10^0.3 - 1)``, just below 1 rad/s:

    >>> T = lambda x: 1.0 / (1.0 + 1j * np.asarray(x))
    >>> round(bandwidth(T, np.logspace(-2, 2, 41), 1.0), 9)
    0.997628345
    """
    if not np.isfinite(dc) or dc == 0:
        return float("nan")
    level = dc * 10.0 ** (-drop_db / 20.0)
    below = np.flatnonzero(np.abs(fun(w)) < level)
    if below.size == 0:
        return float("inf")
    i = int(below[0])
    lo = 0.0 if i == 0 else float(w[i - 1])
    return float(find_root(lambda x: abs(fun(np.array([x]))[0]) - level, lo, float(w[i]),
                           xtol=1e-14 * max(float(w[i]), 1.0), maxiter=200))


def _rounding_zero(lp, points, values) -> np.ndarray:
    """Which ``values`` (parts of ``L`` at ``points``) are zero to rounding (``ROUNDING``)."""
    scale = response_scale(lp.A, lp.B, lp.C, lp.D, points)
    return np.abs(values) <= ROUNDING * scale


def flat_runs(lp, w, Lw) -> np.ndarray:
    """Grid points inside a stretch where ``L`` is real and negative to rounding.

    A point is flat when ``Re L < 0`` and ``|Im L|`` is zero to rounding; a flat point
    next to another flat one lies where the phase is -180 deg to rounding over an interval
    (``1/s^2``), where the sign of ``Im L`` is noise and there is no crossing.

    Parameters
    ----------
    lp : loop
        Its state space ``A, B, C, D`` and ``point(w)``, the evaluation point of ``w``
        (``s = j w`` or ``z = exp(j w dt)``).
    w : (k,) array
        The grid's frequencies [rad/s].
    Lw : (k,) complex array
        The loop's response on the grid.

    Returns
    -------
    (k,) bool array

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> lp = SimpleNamespace(A=np.array([[0.0, 1.0], [0.0, 0.0]]), B=np.array([[0.0], [1.0]]),
    ...                      C=np.array([[1.0, 0.0]]), D=np.zeros((1, 1)), point=lambda w: 1j * w)
    >>> w = np.logspace(-1, 1, 5)
    >>> flat_runs(lp, w, 1.0 / (1j * w) ** 2).tolist()   # 1/s^2: -180 deg everywhere
    [True, True, True, True, True]
    """
    flat = np.zeros(w.size, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        near = np.isfinite(Lw) & (np.real(Lw) < 0) & (np.abs(np.imag(Lw)) <= PHASE_SCREEN
                                                       * np.abs(Lw))
    idx = np.flatnonzero(near)
    if idx.size < 2 or not np.any(np.diff(idx) == 1):
        return flat
    flat[idx] = _rounding_zero(lp, lp.point(w[idx]), np.imag(Lw[idx]))
    run = np.zeros(w.size, dtype=bool)
    pair = flat[:-1] & flat[1:]
    run[:-1] |= pair
    run[1:] |= pair
    return run


def _on_pole(poles, p) -> bool:
    """A loop pole within ``1e-9 max(1, max |pole|)`` of the point ``p`` (an integrator at
    ``s = 0`` or ``z = 1`` to rounding): ``L`` is infinite there, or finite only by rounding,
    with a sign that means nothing."""
    poles = np.asarray(poles, dtype=complex)
    if poles.size == 0:
        return False
    return bool(np.min(np.abs(poles - p)) <= 1e-9 * max(1.0, np.max(np.abs(poles))))


def negative_axis_crossings(lp, w, Lw, ends=(), poles=()) -> tuple[list[float], list[float]]:
    """Crossings of the negative real axis: ``(frequencies, gain margins as ratios)``.

    The one search of the continuous loop (:func:`atbmw_tool.analysis.margins.loop_margins`) and of the sampled loop
    (:func:`atbmw_tool.analysis.sampled.sampled_margins`).

    Parameters
    ----------
    lp : loop
        The loop of :mod:`atbmw_tool.analysis.margins` (continuous or sampled):
        ``lp(w)`` evaluates it at frequencies, ``lp.at(p)`` at points ``s`` (``z``),
        ``lp.point(w)`` maps frequencies to points; ``lp.A, lp.B, lp.C, lp.D`` realize it.
    w, Lw : (N,) arrays
        The grid (rad/s) and ``lp(w)``.
    ends : sequence of (float, complex)
        Frequencies where ``L`` is real and the exact points there (``(0, 0)``, or
        ``(0, 1)`` and ``(pi/dt, -1)`` for a sampled loop), tested as crossings on their
        own unless a loop pole is on them (:func:`_on_pole`).
    poles : complex array
        The loop's poles (``s``, or ``z`` for a sampled loop).

    Returns
    -------
    (list of float, list of float)
        By frequency.

    Notes
    -----
    Inside the grid: the roots of ``Im L / |L| = sin(arg L)`` kept where ``Re L < 0``;
    roots where the sign flips through a pole or zero (not a crossing) are discarded. Only
    grid intervals with ``Re L`` not positive at both ends are refined: a sign change there
    is a crossing of the positive axis, which would be discarded, and refining those was
    most of the search. Nor are intervals inside a stretch where the phase is -180 deg to
    rounding (:func:`flat_runs`): the sign of ``Im L`` flips there on noise alone. A root
    or an end where ``|L|`` is zero to rounding is no crossing (its gain margin would be
    ``1/rounding``).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        sinphase = np.imag(Lw) / np.abs(Lw)

        def fs(x):
            v = lp(np.array([x]))[0]
            return float(v.imag / abs(v))

        right = np.real(Lw) > 0
        values = np.where(np.isfinite(sinphase), sinphase, 0.0)
        run = flat_runs(lp, w, Lw)
        if run.any():
            values = np.where(run, np.nan, values)  # neither a root nor a sign change
        roots = roots_on_grid(fs, w, values, bracket=~(right[:-1] & right[1:]))
    wpc, gms = [], []
    for x in roots:
        v = lp(np.array([x]))[0]
        if np.isfinite(v) and v.real < 0 and abs(v.imag) <= 1e-7 * abs(v) and abs(v) > 0 \
                and not _rounding_zero(lp, lp.point([x]), [v])[0]:
            wpc.append(x)
            gms.append(1.0 / abs(v))
    for x, p in ends:
        if _on_pole(poles, p):
            continue
        v = lp.at(np.array([p]))[0]
        if np.isfinite(v) and v.real < 0 and abs(v.imag) <= 1e-9 * max(abs(v), 1.0) \
                and not _rounding_zero(lp, [p], [v])[0]:
            at = int(np.searchsorted(np.array(wpc, dtype=float), x))
            wpc.insert(at, float(x))
            gms.insert(at, -1.0 / v.real)
    return wpc, gms
