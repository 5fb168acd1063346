"""The margins of many loops at once, found as ``sampled_margins`` and ``loop_margins`` find them.

:func:`atbmw_tool.analysis.sampled.sampled_margins` computes one plant's sampled loop (the
controller ``as_lti(dt)``, the plant by exact ZOH behind its own input delay) on the unit
circle ``z = exp(j w dt)``, ``0 < w <= pi/dt``, and
:func:`atbmw_tool.analysis.margins.loop_margins` the continuous one at ``s = j w``. Here the
same search runs over a stack of plants in one pass (:func:`stack_margins`):

* the loop ``L = -G_uy P`` on one shared grid: ``G_uy`` once, the plants by the batched modal
  response (:func:`atbmw_tool.lti.freqresp.modal_frequency_response`);
* gain crossovers ``|L| = 1`` (below Nyquist), phase crossovers ``sin(arg L) = 0`` with
  ``Re L < 0`` inside the grid, and the ends where ``L`` is real (``z = 1`` and ``z = -1``,
  or ``s = 0``) tested on their own, with the rules of
  :func:`atbmw_tool.lti.crossings.negative_axis_crossings` (no end on a loop pole, no
  stretch flat at -180 deg to rounding, no crossing where ``|L|`` is zero to rounding);
* every bracketed root refined on the exact response of the loop's state space by
  Chandrupatla's method (scipy's elementwise ``find_root``), batched, to the tolerance of the
  Brent search of :func:`atbmw_tool.lti.crossings.roots_on_grid`;
* the headline margins of each plant chosen by
  :func:`atbmw_tool.analysis.margins.headline_margins`.
"""

from __future__ import annotations

import numpy as np

from ..analysis.margins import gain_margins_by_side, headline_margins
from ..analysis.sampled import unit_circle_grid
from ..errors import DesignError
from ..lti.connect import loop_at_input
from ..lti.crossings import PHASE_SCREEN, _rounding_zero, flat_runs
from ..lti.freqresp import evaluation_points, modal_frequency_response, siso_response

__all__ = ["bracketed_roots", "stack_margins"]

#: Refinement stops when the bracket (in log-frequency) is this wide plus ``4 eps |x|``: the
#: tolerance of the Brent search of :func:`atbmw_tool.lti.crossings.roots_on_grid`.
ROOT_XTOL = 1e-14
_MAX_STEPS = 100


def bracketed_roots(f_grid, x, f, allowed=None):
    """Roots of each row of ``f_grid`` along ``x``: sign changes refined by Chandrupatla's method
    (:func:`scipy.optimize.elementwise.find_root`), all at once.

    Parameters
    ----------
    f_grid : (b, k) array
        A function of ``x`` per row (plant), on the grid; a ``nan`` is neither a root nor
        part of a sign change.
    x : (k,) array
        The grid, ascending (log-frequency).
    f : callable
        ``f(rows, xs)`` is the exact function of row ``rows[i]`` at ``xs[i]``.
    allowed : (b, k - 1) bool array, optional
        Which grid intervals may hold a wanted root; the others are not refined.

    Returns
    -------
    rows : (c,) int array
    roots : (c,) float array
        The grid points where ``f_grid`` is exactly 0, then the refined roots of the
        intervals where it changes sign between two finite values; an interval whose exact
        ends do not bracket a root gives its end nearer to zero.

    Examples
    --------
    >>> x = np.linspace(0.0, 2.0, 5)
    >>> f = lambda rows, xs: xs ** 2 - 2.0 - rows
    >>> rows, r = bracketed_roots(f(np.arange(2)[:, None], x[None, :]), x, f)
    >>> rows.tolist(), bool(np.allclose(r, np.sqrt([2.0, 3.0]), rtol=0.0, atol=1e-13))
    ([0, 1], True)
    """
    from scipy.optimize import elementwise

    with np.errstate(invalid="ignore"):
        sign = np.sign(f_grid)
        change = np.isfinite(f_grid[:, :-1]) & np.isfinite(f_grid[:, 1:]) & (
            sign[:, :-1] * sign[:, 1:] < 0)
    if allowed is not None:
        change &= allowed
    zr, zk = np.nonzero(sign == 0)
    rows, k = np.nonzero(change)
    xa, xb = x[k], x[k + 1]
    with np.errstate(all="ignore"):
        ya, yb = f(rows, xa), f(rows, xb)
        ok = np.isfinite(ya) & np.isfinite(yb)
        rows, xa, xb, ya, yb = rows[ok], xa[ok], xb[ok], ya[ok], yb[ok]
        bracket = np.sign(ya) * np.sign(yb) < 0
        roots = np.where(np.abs(ya) <= np.abs(yb), xa, xb)
        i = np.flatnonzero(bracket)
        roots[i] = elementwise.find_root(
            lambda xs, r: f(r.astype(int), xs), (xa[i], xb[i]), args=(rows[i],),
            tolerances={"xatol": ROOT_XTOL, "xrtol": 4 * np.finfo(float).eps},
            maxiter=_MAX_STEPS).x
    return np.concatenate([zr, rows]), np.concatenate([x[zk], roots])


def _pointwise(sys, rows, p) -> np.ndarray:
    """The response of system ``rows[i]`` of a SISO stack ``sys = (A, B, C, D)`` at the point
    ``p[i]``: that of ``A - p[i] I`` at 0."""
    A, B, C, D = sys
    p = np.asarray(p, dtype=complex)
    if p.size == 0:
        return np.zeros(0, complex)
    A = A[rows] - p[:, None, None] * np.eye(A.shape[-1])
    return siso_response(A, B[rows], C[rows], D[rows], [0.0])[:, 0]


class _LoopStack:
    """The loops of a stack of plants under one controller ``k``, both continuous (``dt``
    None) or both sampled at ``dt``."""

    def __init__(self, k, plant, dt: float | None):
        self.k, self.plant, self.dt = k, plant, dt
        self.A, self.B, self.C, self.D = loop_at_input(k, plant)
        self.H = (k.A, k.B[:, 1:2], k.C[0:1], k.D[0:1, 1:2])
        b = plant[0].shape[0]
        self.controller_poles = np.linalg.eigvals(k.A) if k.A.size else np.zeros(0, complex)
        self.plant_poles = np.linalg.eigvals(plant[0])
        kp = np.broadcast_to(self.controller_poles, (b, self.controller_poles.size))
        self.poles = np.concatenate([self.plant_poles, kp], axis=1)
        self.nyquist = np.pi / dt if dt else np.inf

    def ends(self) -> tuple:
        """The frequencies where ``L`` is real and their points: ``z = 1``, ``z = -1``
        (sampled) or ``s = 0`` (continuous)."""
        return ((0.0, 1.0 + 0j), (self.nyquist, -1.0 + 0j)) if self.dt else ((0.0, 0j),)

    def on_grid(self, w) -> np.ndarray:
        """``(b, len(w))`` values of ``L``: ``-G_uy`` once, the plants by the modal response."""
        p = evaluation_points(w, self.dt)
        P = modal_frequency_response(*self.plant, p)[..., 0, 0]
        return -siso_response(*self.H, p)[None, :] * P

    def at(self, rows, p) -> np.ndarray:
        """``L`` of loop ``rows[i]`` at the point ``p[i]`` (its state space, exactly)."""
        return _pointwise((self.A, self.B, self.C, self.D), rows, p)

    def at_w(self, rows, lw) -> np.ndarray:
        """``L`` of loop ``rows[i]`` at the log-frequency ``lw[i]``."""
        return self.at(rows, evaluation_points(np.exp(lw), self.dt))

    def one(self, r: int):
        """Loop ``r`` on its own, as :func:`~atbmw_tool.lti.crossings.flat_runs` reads a loop."""
        return _OneLoop(self.A[r], self.B[r], self.C[r], self.D[r], self.dt)


class _OneLoop:
    """One loop's state space and its points ``s = j w`` (``z = exp(j w dt)``)."""

    def __init__(self, A, B, C, D, dt):
        self.A, self.B, self.C, self.D, self.dt = A, B, C, D, dt

    def point(self, w) -> np.ndarray:
        return evaluation_points(w, self.dt)


def _gain_crossovers(loops, w, L):
    """``(rows, frequencies, phase margins in deg)`` of every gain crossover below Nyquist."""
    with np.errstate(divide="ignore", invalid="ignore"):
        rows, lx = bracketed_roots(np.log(np.abs(L)), np.log(w),
                                   lambda r, x: np.log(np.abs(loops.at_w(r, x))))
    wx = np.exp(lx)
    keep = wx < loops.nyquist
    rows, lx = rows[keep], lx[keep]
    return rows, wx[keep], np.degrees(np.angle(-loops.at_w(rows, lx)))


def _phase_values(loops, w, L):
    """``sin(arg L)`` on the grid with the flat stretches at -180 deg as ``nan`` (no root), and
    the intervals that may hold a crossing of the negative axis (``Re L`` not positive at both
    ends): :func:`~atbmw_tool.lti.crossings.negative_axis_crossings`'s screen.

    A stretch is looked for (:func:`~atbmw_tool.lti.crossings.flat_runs`) only on the loops
    where a point near -180 deg is a root or ends a sign change: elsewhere marking it changes
    no root.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        sinphase = L.imag / np.abs(L)
        values = np.where(np.isfinite(sinphase), sinphase, 0.0)
        right = L.real > 0
        near = np.isfinite(L) & (L.real < 0) & (np.abs(L.imag) <= PHASE_SCREEN * np.abs(L))
    sign = np.sign(values)
    change = sign[:, :-1] * sign[:, 1:] < 0
    touched = sign == 0
    touched[:, :-1] |= change
    touched[:, 1:] |= change
    for r in np.flatnonzero(np.any(near & touched, axis=1)):
        values[r, flat_runs(loops.one(r), w, L[r])] = np.nan
    return values, ~(right[:, :-1] & right[:, 1:])


def _phase_crossovers(loops, w, L):
    """``(rows, frequencies, gain margins as ratios, L, points)`` of the phase crossovers
    inside the grid (below Nyquist) and at its ends; the test that ``|L|`` is not zero to
    rounding there is left to the caller (:func:`_group_margins`)."""
    inner = w < loops.nyquist * (1 - 1e-7)
    values, allowed = _phase_values(loops, w[inner], L[:, inner])

    def sinphase(r, x):
        v = loops.at_w(r, x)
        return v.imag / np.abs(v)

    with np.errstate(divide="ignore", invalid="ignore"):
        rows, lx = bracketed_roots(values, np.log(w[inner]), sinphase, allowed)
        v = loops.at_w(rows, lx)
        ok = np.isfinite(v) & (v.real < 0) & (np.abs(v.imag) <= 1e-7 * np.abs(v)) & (np.abs(v) > 0)
        out = [(rows[ok], np.exp(lx[ok]), 1.0 / np.abs(v[ok]), v[ok],
                evaluation_points(np.exp(lx[ok]), loops.dt))]
        for x, p in loops.ends():
            dist = np.abs(loops.poles - p).min(axis=1, initial=np.inf)
            on_pole = dist <= 1e-9 * np.maximum(1.0, np.abs(loops.poles).max(axis=1, initial=0.0))
            r = np.flatnonzero(~on_pole)
            v = loops.at(r, np.full(r.size, p))
            ok = np.isfinite(v) & (v.real < 0) & (np.abs(v.imag) <= 1e-9 * np.maximum(np.abs(v), 1))
            out.append((r[ok], np.full(ok.sum(), x), -1.0 / v[ok].real, v[ok],
                        np.full(ok.sum(), p)))
    return tuple(np.concatenate(parts) for parts in zip(*out))


def _group_margins(loops, w) -> tuple[np.ndarray, ...]:
    """Headline ``(phase margin deg, gain margin dB)`` of every loop of the stack, each chosen
    from its crossings by :func:`~atbmw_tool.analysis.margins.headline_margins`, and its
    upward and downward gain margins (dB, as ``MarginsResult`` defines them)."""
    b = loops.A.shape[0]
    with np.errstate(all="ignore"):
        L = loops.on_grid(w)
    gr, wgc, pms = _gain_crossovers(loops, w, L)
    pr, wpc, gms, v, z = _phase_crossovers(loops, w, L)
    pm, gm_db = np.full(b, np.inf), np.full(b, np.inf)
    up, down = np.full(b, np.inf), np.full(b, np.inf)
    for r in range(b):
        g, p = gr == r, pr == r
        keep = ~_rounding_zero(loops.one(r), z[p], v[p]) if p.any() else np.zeros(0, bool)
        order = np.argsort(wpc[p][keep], kind="stable")
        gg = np.argsort(wgc[g], kind="stable")
        # the delay margin, the only figure that depends on stability, is not used
        gm, _, pm[r], *_ = headline_margins(wgc[g][gg], pms[g][gg], wpc[p][keep][order],
                                            gms[p][keep][order], True)
        gm_db[r] = 20.0 * np.log10(gm) if np.isfinite(gm) else np.inf
        up[r], _, down[r], _ = gain_margins_by_side(gms[p][keep], wpc[p][keep])
    return pm, gm_db, up, down


def stack_margins(k, stacks, dt: float | None, b: int, w=None) -> tuple[np.ndarray, ...]:
    """Headline phase (deg) and gain (dB) margins of the loops of many plants, and their
    upward and downward gain margins (dB).

    Parameters
    ----------
    k : LTISystem
        The controller realization (inputs ``(r, y, ...)``, output 0 ``u``):
        ``controller.as_lti(dt)`` for the sampled loops, ``controller.as_lti()`` for the
        continuous ones.
    stacks : list of (rows, (A, B, C, D))
        The plants (sampled at ``dt``, exact ZOH behind their own delays; or continuous),
        stacked by state dimension, with the plant indices of each stack.
    dt : float or None
        Sample time (s) of the sampled loops; None for the continuous ones.
    b : int
        Number of plants.
    w : (N,) array, optional
        Grid (rad/s), in ``(0, pi/dt]`` for the sampled loops; by default, per stack,
        :func:`~atbmw_tool.analysis.sampled.unit_circle_grid` of the controller's and every
        plant's nonzero poles (``log(z)/dt``), as ``sampled_margins`` builds its own; needed
        for the continuous loops.

    Returns
    -------
    (b,) array, (b,) array, (b,) array, (b,) array
        Phase margin, headline gain margin, upward and downward gain margins; ``inf`` where
        the loop has no such crossover.

    Examples
    --------
    >>> from atbmw_tool.lti.discretize import zoh
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> pid = PidController(K_P=2.0, K_I=0.5, K_D=0.05, N=100.0, dt=1e-3)
    >>> A, B = np.array([[[0.0, 1.0], [0.0, -10.0]]]), np.array([[[0.0], [10.0]]])
    >>> plant = zoh(A, B, 1e-3) + (np.array([[[1.0, 0.0]]]), np.zeros((1, 1, 1)))
    >>> pm, gm, up, down = stack_margins(pid.as_lti(1e-3), [(np.arange(1), plant)], 1e-3, 1)
    >>> bool(0 < pm[0] < 90), bool(gm[0] > 0), bool(up[0] == gm[0]), float(down[0])
    (True, True, True, inf)
    """
    if w is None and not dt:
        raise DesignError("the continuous loops need a frequency grid", field="w")
    out = tuple(np.full(b, np.inf) for _ in range(4))
    for rows, plant in stacks:
        loops = _LoopStack(k, plant, dt)
        grid = w
        if grid is None:
            z = np.concatenate([loops.controller_poles, loops.plant_poles.ravel()])
            z = z[np.abs(z) > 1e-12]
            grid = unit_circle_grid(dt, np.log(z.astype(complex)) / dt)
        for o, v in zip(out, _group_margins(loops, np.asarray(grid, dtype=float))):
            o[rows] = v
    return out
