"""Loop analysis of many plants at once: sampled closed-loop poles and batched margins.

Stability is decided from the poles of the sampled closed loop that the simulation runs
(controller discretized at ``dt``, plant by exact ZOH): one batched eigenvalue problem.

Margins (``--margins``) are by default those of that same sampled loop, as
:func:`atbmw_tool.analysis.sampled.sampled_margins` (what ``atbmw check`` and
``atbmw margins`` print) computes them: loop broken at the plant input, ``L = -G_uy P_d`` on
the unit circle up to Nyquist, the crossover closest to instability reported. On request
they are those of the continuous loop instead
(:func:`atbmw_tool.analysis.margins.loop_margins`). Every plant's response is evaluated on a
shared grid in one batched pass and the crossings refined together
(:mod:`atbmw_tool.sweeps.stacked_margins`). The small-gain gap of
:func:`atbmw_tool.analysis.robustness.check_robustness`
(``min_w |1 + 1/(H P_n)| - |P/P_n - 1|``, condition (A.16)) is a continuous-time test, defined
on the continuous nominal model: it is computed on the continuous loops in both cases.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..lti.connect import servo_loop
from ..lti.discretize import delayed_zoh, zoh
from ..lti.freqresp import modal_frequency_response, siso_response
from .stacked_margins import _pointwise, stack_margins

__all__ = ["closed_loop_radius", "BatchMargins", "batch_margins", "MARGIN_COLUMNS"]

#: Row columns added by ``--margins``.
MARGIN_COLUMNS = ("phase_margin", "gain_margin_db", "upward_gain_margin_db",
                  "downward_gain_margin_db", "small_gain_margin")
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


@dataclass(frozen=True, eq=False)
class BatchMargins:
    """Margins of a batch of plants.

    Attributes
    ----------
    phase_margin : (b,) array
        Degrees, the gain crossover with the smallest ``|PM|``; ``inf`` without crossover.
    gain_margin_db : (b,) array
        dB, the phase crossover with the smallest ``|log GM|``; ``inf`` without crossover.
    upward_gain_margin_db, downward_gain_margin_db : (b,) arrays
        dB, how far the loop gain may rise and fall (both positive for a stable loop; ``inf``
        without a phase crossover on that side), as ``MarginsResult`` defines them.
    small_gain_margin : (b,) array
        ``min_w |1 + 1/(H P_n)| - |P/P_n - 1|`` on the continuous loops (positive when
        (A.16) holds); ``nan`` for a plant with an input ``delay``.
    domain : {"sampled", "continuous"}
        Which loop the phase and gain margins are of.
    dt : float or None
        The sample time of the sampled loops (s).
    """

    phase_margin: np.ndarray
    gain_margin_db: np.ndarray
    upward_gain_margin_db: np.ndarray
    downward_gain_margin_db: np.ndarray
    small_gain_margin: np.ndarray
    domain: str = "sampled"
    dt: float | None = None


def _small_gain_sub(controller, nominal, plants, w_sg):
    """The small-gain gap of each plant (continuous loops; ``nan`` for a plant with a delay,
    which a continuous model cannot represent, as ``check_robustness`` refuses it)."""
    k = controller.as_lti()
    H = (k.A, k.B[:, 1:2], -k.C[0:1], -k.D[0:1, 1:2])   # -G_uy, the controller's y -> u
    resp = _stack(plants)
    with np.errstate(all="ignore"):
        sg = _small_gain(H, nominal, resp, w_sg)
        sg = _small_gain_dc(sg, H, nominal, plants, resp)
    return np.where([bool(p.delay) for p in plants], np.nan, sg)


def _small_gain_dc(sg, Ht, nominal, plants, resp):
    """The gap's closed-form w -> 0 limit where it is below the grid's minimum (as check_robustness).

    A limit is used only when the exact gap six decades below the slowest nonzero pole or zero
    agrees with it (:func:`~atbmw_tool.analysis.small_gain.small_gain_infimum`).
    """
    from ..analysis.small_gain import (CHECK_REACH, LIMIT_CHECK_RTOL, ORIGIN_TOL, _poles_zeros,
                                       asymptote, gap_limit)

    def dd(m):
        return m.D if m.D is not None else np.zeros((1, 1))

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
        Pn, P = siso_response(*Nt, sx), _pointwise(resp, np.array([j]), sx)
        g = float(np.abs(1.0 + 1.0 / (siso_response(*Ht, sx) * Pn))[0] - np.abs(P / Pn - 1.0)[0])
        if abs(g - limit) <= LIMIT_CHECK_RTOL * (1.0 + abs(limit)):
            out[j] = limit
    return out


def _small_gain(H, nominal, resp, w):
    s = 1j * w
    Hs = siso_response(*H, s)
    Pn = siso_response(nominal.A, nominal.B, nominal.C, nominal.D, s)
    P = modal_frequency_response(*resp, s)[..., 0, 0]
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
        gx = np.abs(1.0 + 1.0 / (siso_response(*H, sx) * Pnx)) \
            - np.abs(_pointwise(resp, r, sx) / Pnx - 1.0)
        best[r] = np.where(np.isfinite(gx) & (gx < best[r]), gx, best[r])
    return best


def batch_margins(controller, nominal, plants, *, dt: float | None = None,
                  continuous: bool = False, w=None, w_small_gain=None) -> BatchMargins:
    """Phase and gain margins (loop broken at the plant input) and the small-gain gap.

    By default the margins are those of the sampled loop that runs, as
    :func:`~atbmw_tool.analysis.sampled.sampled_margins` computes them plant by plant (and
    ``atbmw check`` and ``atbmw margins`` print them): the controller ``as_lti(dt)``, each
    plant by exact ZOH behind its own input ``delay``, on the unit circle ``z = exp(j w dt)``
    up to Nyquist with the ends ``z = 1`` and ``z = -1`` tested as phase crossovers. With
    ``continuous=True`` they are those of the continuous loop
    (:func:`~atbmw_tool.analysis.margins.loop_margins`). The small-gain gap (A.16) is a
    continuous-time test, defined on the continuous nominal model, in both cases.

    Parameters
    ----------
    controller : UieLqgController or PidController
        ``as_lti(dt)`` and ``as_lti()`` with inputs ``(r, y, ...)``, output 0 ``u``.
    nominal : StateSpaceModel
        The controller's nominal model ``P_n`` (for the small-gain gap).
    plants : sequence of StateSpaceModel
        Continuous SISO plants, all with the same number of states.
    dt : float, optional
        Sample time of the sampled loops (s); the controller's ``dt`` by default.
    continuous : bool
        The continuous loops' margins instead of the sampled ones'.
    w : (k,) array, optional
        Shared grid (rad/s) for the crossings. Sampled: in ``(0, pi/dt]``; by default
        :func:`~atbmw_tool.analysis.sampled.unit_circle_grid` of the controller's and the
        plants' poles. Continuous: by default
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
        ``small_gain_margin`` is ``nan`` for a plant with an input ``delay`` (which
        ``check_robustness`` refuses: a continuous model cannot represent it).

    Raises
    ------
    DesignError
        ``continuous=True`` and a plant has an input ``delay`` (as ``loop_margins``).

    Examples
    --------
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> plant = StateSpaceModel([[0.0, 1.0], [0.0, -10.0]], [[0.0], [10.0]], [[1.0, 0.0]])
    >>> pid = PidController(K_P=2.0, K_I=0.5, K_D=0.05, N=100.0, dt=1e-3)
    >>> m = batch_margins(pid, plant, [plant])
    >>> m.domain, bool(0 < m.phase_margin[0] < 90)
    ('sampled', True)
    >>> batch_margins(pid, plant, [plant], continuous=True).domain
    'continuous'
    """
    plants = list(plants)
    dt = None if continuous else float(controller.dt if dt is None else dt)
    w_sg = _small_gain_grid(controller, nominal, plants[0]) if w_small_gain is None \
        else np.asarray(w_small_gain, dtype=float)
    if continuous:
        from ..analysis.margins import refuse_delay

        for p in plants:
            refuse_delay(p, "the continuous margins (continuous=True)")
        k = controller.as_lti()
        if w is None:
            w = _continuous_grid(k, nominal, plants[0])
    else:
        k = controller.as_lti(dt)
        if w is not None:
            from ..analysis.margins import user_grid

            w = user_grid(w, np.pi / dt)
    out = [np.empty(len(plants)) for _ in range(5)]
    for a in range(0, len(plants), _SUB_BATCH):
        sub = plants[a:a + _SUB_BATCH]
        stacks = _sampled_stacks(sub, dt) if dt else [(np.arange(len(sub)), _stack(sub))]
        part = stack_margins(k, stacks, dt, len(sub), w) + (
            _small_gain_sub(controller, nominal, sub, w_sg),)
        for o, v in zip(out, part):
            o[a:a + _SUB_BATCH] = v
    return BatchMargins(*out, domain="continuous" if continuous else "sampled", dt=dt)


def _continuous_grid(k, nominal, plant) -> np.ndarray:
    """The default crossing grid of the continuous loops: the controller's, the nominal
    model's and the first plant's poles (:func:`~atbmw_tool.analysis.margins.frequency_grid`)."""
    from ..analysis.margins import frequency_grid

    return frequency_grid(np.concatenate([np.linalg.eigvals(k.A), np.linalg.eigvals(nominal.A),
                                          np.linalg.eigvals(plant.A)]))


def _small_gain_grid(controller, nominal, plant) -> np.ndarray:
    """``check_robustness``'s grid of the gap for the controller, the nominal model and
    ``plant`` (:func:`~atbmw_tool.analysis.small_gain.small_gain_grid`)."""
    from ..analysis.small_gain import _poles_zeros, small_gain_grid

    k = controller.as_lti()
    terms = [(k.A, k.B[:, 1:2], k.C[0:1], k.D[0:1, 1:2])] + [
        (m.A, m.B, m.C, m.D if m.D is not None else np.zeros((1, 1))) for m in (nominal, plant)]
    return small_gain_grid(np.concatenate([np.concatenate(_poles_zeros(*t)) for t in terms]))
