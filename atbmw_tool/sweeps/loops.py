"""Loop analysis of many plants at once: sampled closed-loop poles and batched margins.

Stability is decided from the poles of the sampled closed loop that the simulation runs
(controller discretized at ``dt``, plant by exact ZOH): one batched eigenvalue problem.

Margins (``--margins``) follow :func:`atbmw_tool.analysis.margins.loop_margins` (loop broken at
the plant input, ``L = -G_uy P``, the crossover closest to instability reported) and the
small-gain gap of :func:`atbmw_tool.analysis.robustness.check_robustness`
(``min_w |1 + 1/(H P_n)| - |P/P_n - 1|``), but every plant's frequency response is evaluated
on one shared grid in a single batched pass (:func:`atbmw_tool.lti.freqresp.siso_response` over
the stack). Crossings are located on the grid and refined by two regula-falsi steps on the
exact response, also batched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..lti.connect import servo_loop
from ..lti.discretize import delayed_zoh, zoh
from ..lti.freqresp import modal_frequency_response, siso_response

__all__ = ["closed_loop_radius", "BatchMargins", "batch_margins", "MARGIN_COLUMNS"]

#: Row columns added by ``--margins``.
MARGIN_COLUMNS = ("phase_margin", "gain_margin_db", "small_gain_margin")
_SUB_BATCH = 256


def _stack(plants):
    """``(A, B, C, D)`` stacks ``(b, n, n), (b, n, 1), (b, 1, n), (b, 1, 1)`` of SISO plants."""
    return tuple(np.stack([getattr(p, key) for p in plants]) for key in "ABCD")


def _sampled_stacks(plants, dt: float) -> list:
    """The plants at ``dt`` (exact ZOH, behind each one's own input delay), stacked by state
    dimension: ``(rows, (A, B, C, D))`` pairs."""
    if not any(p.delay for p in plants):
        A, B, C, D = _stack(plants)
        return [(np.arange(len(plants)), zoh(A, B, dt) + (C, D))]
    sampled = [delayed_zoh(p.A, p.B, p.C, p.D, dt, p.delay) for p in plants]
    by_n: dict = {}
    for i, m in enumerate(sampled):
        by_n.setdefault(m[0].shape[0], []).append(i)
    return [(np.array(rows), tuple(np.stack([sampled[i][j] for i in rows]) for j in range(4)))
            for rows in by_n.values()]


def closed_loop_radius(controller, plants, dt: float) -> np.ndarray:
    """Spectral radius of each sampled closed loop (stable when < 1).

    Parameters
    ----------
    controller : UieLqgController or PidController
        ``as_lti(dt)`` with inputs ``(r, y, ...)``, output 0 = ``u``.
    plants : sequence of StateSpaceModel
        Continuous SISO, all with the same number of states; a plant's own input ``delay``
        (if any) is exact in its sampled model.
    dt : float
        Sample time (s).

    Returns
    -------
    (n_plants,) array

    Examples
    --------
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> pid = PidController(K_P=1.0, K_I=0.5, K_D=0.0, N=100.0)
    >>> bool(closed_loop_radius(pid, [StateSpaceModel([[-1.0]], [[1.0]], [[1.0]])], 1e-3)[0] < 1)
    True
    """
    k = controller.as_lti(dt)
    radius = np.full(len(plants), np.inf)
    for rows, plant in _sampled_stacks(plants, dt):
        with np.errstate(all="ignore"):
            Acl = servo_loop(k, plant)[0]
            ok = np.isfinite(Acl).all(axis=(1, 2))
            if ok.any():
                radius[rows[ok]] = np.abs(np.linalg.eigvals(Acl[ok])).max(axis=1)
    return radius


class _Plants:
    """A stack of SISO plants, their poles and their responses (:mod:`atbmw_tool.lti.freqresp`)."""

    def __init__(self, plants):
        self.A, self.B, self.C, self.D = _stack(plants)
        self.lam = np.linalg.eigvals(self.A)

    def on_grid(self, s: np.ndarray) -> np.ndarray:
        """``(b, len(s))`` responses at the shared points ``s``."""
        return modal_frequency_response(self.A, self.B, self.C, self.D, s)[..., 0, 0]

    def at(self, rows: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Response of plant ``rows[k]`` at ``s[k]``: that of ``A - s[k] I`` at 0."""
        A = self.A[rows] - s[:, None, None] * np.eye(self.A.shape[-1])
        return siso_response(A, self.B[rows], self.C[rows], self.D[rows], [0.0])[:, 0]


@dataclass(frozen=True, eq=False)
class BatchMargins:
    """Margins of a batch of plants.

    Attributes
    ----------
    phase_margin : (b,) array
        Degrees, the gain crossover with the smallest ``|PM|``; ``inf`` without crossover.
    gain_margin_db : (b,) array
        dB, the phase crossover with the smallest ``|log GM|``; ``inf`` without crossover.
    small_gain_margin : (b,) array
        ``min_w |1 + 1/(H P_n)| - |P/P_n - 1|`` (positive when (A.16) holds).
    """

    phase_margin: np.ndarray
    gain_margin_db: np.ndarray
    small_gain_margin: np.ndarray


def _crossings(f_grid, lw, refine):
    """Sign changes of ``f_grid`` (b, k) along log-frequency ``lw``; refined log-frequencies.

    Returns ``(rows, lx)``: plant index and log-frequency of each crossing.
    """
    fa, fb = f_grid[:, :-1], f_grid[:, 1:]
    with np.errstate(invalid="ignore"):
        hit = np.isfinite(fa) & np.isfinite(fb) & (np.sign(fa) * np.sign(fb) < 0)
    rows, k = np.nonzero(hit)
    xa, xb = lw[k].copy(), lw[k + 1].copy()
    ya, yb = fa[rows, k].copy(), fb[rows, k].copy()
    x = xa - ya * (xb - xa) / (yb - ya)
    for _ in range(2):
        y = refine(rows, x)
        left = np.sign(y) == np.sign(ya)
        xa, ya = np.where(left, x, xa), np.where(left, y, ya)
        xb, yb = np.where(left, xb, x), np.where(left, yb, y)
        with np.errstate(all="ignore"):
            x_new = xa - ya * (xb - xa) / (yb - ya)
        x = np.where(np.isfinite(x_new), x_new, x)
    return rows, x


def _reduce(rows, values, key, b):
    """Per plant, the value whose ``key`` is smallest (``inf`` where none)."""
    out = np.full(b, np.inf)
    best = np.full(b, np.inf)
    for r, v, kk in zip(rows, values, key):
        if kk < best[r]:
            best[r], out[r] = kk, v
    return out


def _margins_sub(controller, nominal, plants, w, w_sg):
    k = controller.as_lti()

    def H(s):
        return -siso_response(k.A, k.B[:, 1:2], k.C[0:1], k.D[0:1, 1:2], s)

    resp = _Plants(plants)
    b = len(plants)
    s = 1j * w
    lw = np.log(w)
    with np.errstate(all="ignore"):
        L = H(s)[None, :] * resp.on_grid(s)

        def L_at(rows, x):
            sx = 1j * np.exp(x)
            return H(sx) * resp.at(rows, sx)

        rows, x = _crossings(np.log(np.abs(L)), lw, lambda r, x: np.log(np.abs(L_at(r, x))))
        pms = np.degrees(np.angle(-L_at(rows, x)))
        pm = _reduce(rows, pms, np.abs(pms), b)

        def sinph(r, x):
            v = L_at(r, x)
            return v.imag / np.abs(v)

        rows, x = _crossings(L.imag / np.abs(L), lw, sinph)
        v = L_at(rows, x)
        keep = np.isfinite(v) & (v.real < 0)
        gm_db = -20.0 * np.log10(np.abs(v[keep]))
        gm = _reduce(rows[keep], gm_db, np.abs(gm_db), b)
        gm = _dc_gain_margin(gm, controller, resp, H)
        sg = _small_gain(H, nominal, resp, w_sg)
        sg = _small_gain_dc(sg, k, nominal, plants, resp)
    return pm, gm, sg


def _small_gain_dc(sg, k, nominal, plants, resp):
    """The gap's closed-form w -> 0 limit where it is below the grid's minimum (as check_robustness).

    A limit is used only when the exact gap six decades below the slowest nonzero pole or zero
    agrees with it (:func:`~atbmw_tool.analysis.small_gain.small_gain_infimum`).
    """
    from ..analysis.small_gain import (CHECK_REACH, LIMIT_CHECK_RTOL, ORIGIN_TOL, _poles_zeros,
                                       asymptote, gap_limit)

    def dd(m):
        return m.D if m.D is not None else np.zeros((1, 1))

    Ht = (k.A, k.B[:, 1:2], -k.C[0:1], -k.D[0:1, 1:2])
    Nt = (nominal.A, nominal.B, nominal.C, dd(nominal))
    h0, n0 = asymptote(*Ht), asymptote(*Nt)
    fixed = np.abs(np.concatenate([np.concatenate(_poles_zeros(*t)) for t in (Ht, Nt)]))
    out = sg.copy()
    for j, p in enumerate(plants):
        Pt = (p.A, p.B, p.C, dd(p))
        limit = gap_limit(h0, n0, asymptote(*Pt))
        if not np.isfinite(limit) or limit >= out[j]:
            continue
        mag = np.concatenate([fixed, np.abs(np.concatenate(_poles_zeros(*Pt)))])
        mag = mag[mag > ORIGIN_TOL * max(1.0, float(mag.max()))]
        sx = 1j * np.array([float(mag.min()) / CHECK_REACH])
        Pn, P = siso_response(*Nt, sx), resp.at(np.array([j]), sx)
        g = float(np.abs(1.0 + 1.0 / (siso_response(*Ht, sx) * Pn))[0] - np.abs(P / Pn - 1.0)[0])
        if abs(g - limit) <= LIMIT_CHECK_RTOL * (1.0 + abs(limit)):
            out[j] = limit
    return out


def _dc_gain_margin(gm, controller, resp, H):
    """A negative real finite DC loop gain is a phase crossover at w = 0 (as loop_margins)."""
    k = controller.as_lti()
    if np.abs(np.linalg.eigvals(k.A)).min(initial=np.inf) <= 1e-9:
        return gm
    with np.errstate(all="ignore"):
        far = np.abs(resp.lam).min(axis=1) > 1e-9 * np.maximum(1.0, np.abs(resp.lam).max(axis=1))
        rows = np.flatnonzero(far)
        L0 = H(np.zeros(1))[0] * resp.at(rows, np.zeros(rows.size, dtype=complex))
        for r, v in zip(rows, L0):
            if np.isfinite(v) and v.real < 0:
                cand = 20.0 * np.log10(-1.0 / v.real)
                if abs(cand) < abs(gm[r]):
                    gm[r] = cand
    return gm


def _small_gain(H, nominal, resp, w):
    s = 1j * w
    Hs = H(s)
    Pn = siso_response(nominal.A, nominal.B, nominal.C, nominal.D, s)
    P = resp.on_grid(s)
    gap = np.abs(1.0 + 1.0 / (Hs * Pn))[None, :] - np.abs(P / Pn[None, :] - 1.0)
    gap = np.where(np.isfinite(gap), gap, np.inf)
    i = np.argmin(gap, axis=1)
    best = gap[np.arange(gap.shape[0]), i]
    # Parabolic refinement in log-frequency through the minimum and its neighbours.
    inner = (i > 0) & (i < w.size - 1)
    r = np.flatnonzero(inner)
    if r.size:
        g0, g1, g2 = gap[r, i[r] - 1], gap[r, i[r]], gap[r, i[r] + 1]
        den = g0 - 2 * g1 + g2
        with np.errstate(all="ignore"):
            off = np.where(den > 0, 0.5 * (g0 - g2) / den, 0.0)
        lw = np.log(w)
        x = lw[i[r]] + np.clip(off, -1, 1) * (lw[1] - lw[0])
        sx = 1j * np.exp(x)
        Pnx = siso_response(nominal.A, nominal.B, nominal.C, nominal.D, sx)
        gx = np.abs(1.0 + 1.0 / (H(sx) * Pnx)) - np.abs(resp.at(r, sx) / Pnx - 1.0)
        best[r] = np.where(np.isfinite(gx) & (gx < best[r]), gx, best[r])
    return best


def batch_margins(controller, nominal, plants, *, w=None, w_small_gain=None) -> BatchMargins:
    """Phase and gain margins (loop broken at the plant input) and the small-gain gap.

    Parameters
    ----------
    controller : UieLqgController or PidController
        Continuous ``as_lti()`` with inputs ``(r, y, ...)``.
    nominal : StateSpaceModel
        The controller's nominal model ``P_n`` (for the small-gain gap).
    plants : sequence of StateSpaceModel
        Continuous SISO plants, all with the same number of states.
    w : (k,) array, optional
        Shared grid (rad/s) for the crossings; by default
        :func:`~atbmw_tool.analysis.margins.frequency_grid` of the controller's, the nominal
        model's and the first plant's poles (200 points a decade).
    w_small_gain : (k,) array, optional
        Grid of the small-gain gap; by default ``check_robustness``'s (4000 log-spaced points
        over 1e-3..1e4 rad/s, extended two decades beyond the poles and zeros of the
        controller, the nominal model and the first plant). The gap's closed-form ``w -> 0``
        limit counts too, so the value is the infimum ``check_robustness`` reports.

    Returns
    -------
    BatchMargins

    Examples
    --------
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> plant = StateSpaceModel([[0.0, 1.0], [0.0, -10.0]], [[0.0], [10.0]], [[1.0, 0.0]])
    >>> pid = PidController(K_P=2.0, K_I=0.5, K_D=0.05, N=100.0)
    >>> m = batch_margins(pid, plant, [plant])
    >>> bool(0 < m.phase_margin[0] < 90)
    True
    """
    from ..analysis.margins import frequency_grid

    plants = list(plants)
    if w is None:
        k = controller.as_lti()
        w = frequency_grid(np.concatenate([np.linalg.eigvals(k.A), np.linalg.eigvals(nominal.A),
                                           np.linalg.eigvals(plants[0].A)]))
    if w_small_gain is None:
        from ..analysis.small_gain import _poles_zeros, small_gain_grid

        k = controller.as_lti()
        terms = [(k.A, k.B[:, 1:2], k.C[0:1], k.D[0:1, 1:2])] + [
            (m.A, m.B, m.C, m.D if m.D is not None else np.zeros((1, 1))) for m in (nominal, plants[0])]
        w_small_gain = small_gain_grid(np.concatenate([np.concatenate(_poles_zeros(*t)) for t in terms]))
    w = np.asarray(w, dtype=float)
    out = [np.empty(len(plants)) for _ in range(3)]
    for a in range(0, len(plants), _SUB_BATCH):
        part = _margins_sub(controller, nominal, plants[a:a + _SUB_BATCH], w,
                            np.asarray(w_small_gain, dtype=float))
        for o, v in zip(out, part):
            o[a:a + _SUB_BATCH] = v
    return BatchMargins(*out)
