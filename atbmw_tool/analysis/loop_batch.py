"""Loop figures of one controller on many plants at once, vectorized over frequency and plants.

The design-by-targets search (:mod:`atbmw_tool.tuning.targets`) evaluates hundreds of
candidate controllers on up to a few hundred plants. Each figure here is the grid
version of what :func:`atbmw_tool.analysis.margins.loop_margins` computes exactly
(same conventions: the loop broken at the plant input, ``L = -G_uy P``; the reported
phase margin is the crossover with the smallest ``|PM|``; the gain margin is
two-sided, the phase crossover with the smallest ``|GM in dB|``). Crossings are
interpolated linearly in log-frequency between grid points; the test suite checks
the figures against ``loop_margins``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..lti.connect import servo_loop
from ..lti.discretize import zoh
from ..lti.freqresp import frequency_response, siso_response

__all__ = ["PlantBatch", "LoopFigures", "controller_response", "loop_figures", "step_peak",
           "frequency_figures"]


@dataclass(frozen=True, eq=False)
class PlantBatch:
    """Plants of one state dimension, stacked, with their responses on a grid.

    Parameters
    ----------
    A : (k, n, n) array
    B : (k, n, 1) array
    C : (k, 1, n) array
    D : (k,) array
    w : (N,) array
        Frequency grid (rad/s).
    names : tuple of str
        One per plant.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    w: np.ndarray
    names: tuple

    def __post_init__(self):
        P = siso_response(self.A, self.B, self.C, self.D[:, None, None], 1j * self.w)
        object.__setattr__(self, "P", P)  # (k, N)

    @classmethod
    def from_models(cls, models, w, names=None) -> "PlantBatch":
        """Stack SISO ``StateSpaceModel`` objects of one order.

        Examples
        --------
        >>> from atbmw_tool.models import StateSpaceModel
        >>> m = StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])
        >>> b = PlantBatch.from_models([m, m], np.logspace(-1, 1, 5))
        >>> b.P.shape
        (2, 5)
        """
        A = np.stack([m.A for m in models])
        B = np.stack([m.B for m in models])
        C = np.stack([m.C for m in models])
        D = np.array([float(m.D[0, 0]) for m in models])
        names = tuple(names) if names is not None else tuple(str(i) for i in range(len(models)))
        return cls(A=A, B=B, C=C, D=D, w=np.asarray(w, dtype=float), names=names)


@dataclass(frozen=True, eq=False)
class LoopFigures:
    """Per-plant figures (arrays of shape (k,)); see the module docstring."""

    stable: np.ndarray
    phase_margin: np.ndarray
    gain_margin_db: np.ndarray
    Ms: np.ndarray
    bandwidth: np.ndarray
    peak_u: np.ndarray
    max_pole: np.ndarray
    fastest_pole: np.ndarray
    sampled_radius: np.ndarray
    crossover: np.ndarray


def controller_response(k, w) -> tuple[np.ndarray, np.ndarray]:
    """``G_ur(jw)`` and ``G_uy(jw)`` of a controller LTI (inputs r, y; output 0 = u).

    Parameters
    ----------
    k : LTISystem
        Continuous controller (``as_lti()``).
    w : (N,) array

    Returns
    -------
    G_ur, G_uy : (N,) complex arrays

    Examples
    --------
    >>> from atbmw_tool.models import LTISystem
    >>> k = LTISystem(np.zeros((1, 1)), np.array([[1.0, -1.0]]), np.array([[1.0]]),
    ...               np.zeros((1, 2)), None, ("r", "y"), ("u",), ("x",))
    >>> gr, gy = controller_response(k, np.array([1.0]))
    >>> complex(gr[0]), complex(gy[0])
    (-1j, 1j)
    """
    G = frequency_response(k.A, k.B[:, :2], k.C[0:1], k.D[0:1, :2], 1j * np.asarray(w, float))
    return G[:, 0, 0], G[:, 0, 1]


def _closed_loop(k, Ap, Bp, Cp, Dp):
    """Stacked servo loops ``(A, B_r, C_y, D_y, C_u, D_u)`` of ``k`` on plants ``(k,)``-stacked
    (``Dp`` of shape ``(k,)``), :func:`~atbmw_tool.lti.connect.servo_loop`."""
    A, B, C, D = servo_loop(k, (Ap, Bp, Cp, Dp[:, None, None]))
    return A, B[..., 0:1], C[..., 0:1, :], D[..., 0:1, 0:1], C[..., 1:2, :], D[..., 1:2, 0:1]


def sampled_radius(kd, plants: PlantBatch, dt: float) -> np.ndarray:
    """Spectral radius of the sampled loop: ZOH plants under the discretized controller.

    Parameters
    ----------
    kd : LTISystem
        The controller discretized at ``dt`` (``as_lti(dt)``), inputs ``(r, y)``.
    plants : PlantBatch
    dt : float

    Returns
    -------
    (k,) array
        Below 1 when the sampled closed loop is stable.

    Examples
    --------
    >>> from atbmw_tool.models import LTISystem, StateSpaceModel
    >>> ki = LTISystem(np.ones((1, 1)), np.array([[1e-3, -1e-3]]), np.array([[2.0]]),
    ...                np.zeros((1, 2)), 1e-3, ("r", "y"), ("u",), ("x",))
    >>> b = PlantBatch.from_models([StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])],
    ...                            np.logspace(-1, 1, 5))
    >>> bool(sampled_radius(ki, b, 1e-3)[0] < 1)
    True
    """
    cache = plants.__dict__.setdefault("_zoh", {})
    if dt not in cache:  # the plants' ZOH does not depend on the candidate controller
        cache[dt] = zoh(plants.A, plants.B, dt)
    Ad, Bd = cache[dt]
    A, *_ = _closed_loop(kd, Ad, Bd, plants.C, plants.D)
    return np.abs(np.linalg.eigvals(A)).max(axis=1)


def step_peak(A, Br, Cu, Du, t) -> np.ndarray:
    """Peak ``|u(t)|`` of unit-step responses of stacked stable systems, by eigen-decomposition.

    Parameters
    ----------
    A : (k, N, N) array
    Br : (k, N, 1) array
    Cu : (k, 1, N) array
    Du : (k, 1, 1) array
    t : (M,) array
        Time grid (s), starting at 0.

    Returns
    -------
    (k,) array

    Examples
    --------
    >>> A = np.array([[[-2.0]]]); B = np.array([[[2.0]]])
    >>> C = np.array([[[-1.0]]]); D = np.array([[[1.0]]])   # u = 1 - y, y -> 1
    >>> float(step_peak(A, B, C, D, np.linspace(0, 5, 50))[0])
    1.0
    """
    lam, V = np.linalg.eig(A)  # (k, N), (k, N, N)
    coef = np.linalg.solve(V, Br.astype(complex))[..., 0]  # (k, N)
    out_w = (Cu.astype(complex) @ V)[:, 0, :]  # (k, N)
    lt = lam[:, None, :] * t[None, :, None]
    with np.errstate(over="ignore", invalid="ignore"):
        small = np.abs(lam) < 1e-12
        phi = np.where(small[:, None, :], t[None, :, None],
                       np.expm1(lt) / np.where(small, 1.0, lam)[:, None, :])
    u = np.real(np.einsum("kmn,kn->km", phi, out_w * coef)) + Du[:, 0, 0][:, None]
    return np.max(np.abs(u), axis=1)


def _crossings(x: np.ndarray, f: np.ndarray, mask=None):
    """Per row, log-interpolated abscissae where ``f`` changes sign (list of arrays)."""
    sign = np.sign(f)
    idx = sign[:, :-1] * sign[:, 1:] < 0
    if mask is not None:
        idx &= mask
    rows, cols = np.nonzero(idx)
    fa, fb = f[rows, cols], f[rows, cols + 1]
    frac = fa / (fa - fb)
    xc = x[cols] + frac * (x[cols + 1] - x[cols])
    return rows, cols, frac, xc


def frequency_figures(L, T, dc, w, stable, *, nyquist: bool = False) -> dict:
    """Margins, Ms, bandwidth and delay margin of loops given on a frequency grid.

    Parameters
    ----------
    L : (k, N) complex array
        Return ratios on the grid ``w`` (``L(jw)``, or ``L(exp(j w dt))`` for a sampled
        loop, whose grid then ends at Nyquist).
    T : (k, N) complex array
        ``r -> y`` on the same grid.
    dc : (k,) array
        ``|T|`` at DC.
    w : (N,) array
    stable : (k,) bool array
    nyquist : bool
        The grid's last point is Nyquist, where a sampled ``L`` is real: a negative real
        value there is a phase crossover.

    Returns
    -------
    dict of (k,) arrays
        ``phase_margin`` (deg, the crossover of smallest ``|PM|``), ``gain_margin_db``
        (two-sided: the smallest ``|GM|`` in dB), ``Ms``, ``bandwidth``, ``crossover``
        (the highest gain crossover), ``delay_margin`` (s, ``min PM_i / w_i``).
    """
    x = np.log(w)
    kk = L.shape[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        magL = np.abs(L)
        rows, cols, frac, xc = _crossings(x, np.log(magL))
        ph = np.angle(-L)
        dph = np.angle(np.exp(1j * (ph[rows, cols + 1] - ph[rows, cols])))
        pm_i = np.degrees(np.angle(np.exp(1j * (ph[rows, cols] + frac * dph))))
        pm = np.full(kk, np.inf)
        wgc = np.zeros(kk)
        dm = np.full(kk, np.inf)
        if rows.size:
            np.maximum.at(wgc, rows, np.exp(xc))
            order = np.lexsort((np.abs(pm_i), rows))
            first = np.unique(rows[order], return_index=True)[1]
            pm[rows[order][first]] = pm_i[order][first]
            np.minimum.at(dm, rows, np.mod(np.radians(pm_i), 2 * np.pi) / np.exp(xc))
        neg = (L.real[:, :-1] < 0) & (L.real[:, 1:] < 0)
        rows, cols, frac, xc = _crossings(x, L.imag / magL, mask=neg)
        lg = np.log(magL)
        gm_i = -20 / np.log(10) * (lg[rows, cols] + frac * (lg[rows, cols + 1] - lg[rows, cols]))
        gm = np.full(kk, np.inf)
        if rows.size:
            np.minimum.at(gm, rows, np.abs(gm_i))
        if nyquist:
            at_nyq = L[:, -1].real < 0
            gm = np.where(at_nyq, np.minimum(gm, np.abs(20 * np.log10(magL[:, -1]))), gm)
        S = np.abs(1.0 / (1.0 + L))
        Ms = np.where(stable, np.nanmax(S, axis=1), np.inf)
        level = dc * 10 ** (-3 / 20)
        below = np.abs(T) < level[:, None]
        first = np.argmax(below, axis=1)
        has = below.any(axis=1)
        i1 = np.maximum(first, 1)
        m0, m1 = np.abs(T[np.arange(kk), i1 - 1]), np.abs(T[np.arange(kk), i1])
        fr = (m0 - level) / (m0 - m1)
        bw = np.exp(x[i1 - 1] + fr * (x[i1] - x[i1 - 1]))
        bw = np.where(has, bw, np.inf)
        bw = np.where(stable, bw, np.nan)
    return {"phase_margin": pm, "gain_margin_db": gm, "Ms": Ms, "bandwidth": bw,
            "crossover": wgc, "delay_margin": np.where(stable, dm, 0.0)}


def loop_figures(k, plants: PlantBatch, *, step: float | None = None,
                 t_end: float | None = None, sampled=None) -> LoopFigures:
    """Stability, margins, Ms, bandwidth and step effort of one controller on a plant batch.

    Parameters
    ----------
    k : LTISystem
        Continuous controller with inputs ``(r, y)`` and output 0 ``u``.
    plants : PlantBatch
    step : float, optional
        Reference step amplitude for ``peak_u`` (nan when not given).
    t_end : float, optional
        Horizon of the step response (s); default ``60 / w_grid_centre``.
    sampled : tuple of (LTISystem, float), optional
        The controller discretized at ``dt`` and ``dt``: fills ``sampled_radius``.

    Returns
    -------
    LoopFigures

    Examples
    --------
    >>> from atbmw_tool.models import LTISystem, StateSpaceModel
    >>> ki = LTISystem(np.zeros((1, 1)), np.array([[1.0, -1.0]]), np.array([[2.0]]),
    ...                np.zeros((1, 2)), None, ("r", "y"), ("u",), ("x",))
    >>> b = PlantBatch.from_models([StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])],
    ...                            np.logspace(-3, 3, 601))
    >>> f = loop_figures(ki, b)
    >>> bool(f.stable[0]), round(float(f.phase_margin[0]), 1)
    (True, 38.7)
    """
    w = plants.w
    gr, gy = controller_response(k, w)
    P = plants.P
    L = -gy[None, :] * P
    A, Br, Yx, Yr, Ux, Ur = _closed_loop(k, plants.A, plants.B, plants.C, plants.D)
    poles = np.linalg.eigvals(A)
    max_pole = poles.real.max(axis=1)
    fastest = np.abs(poles).max(axis=1)
    stable = max_pole < 0
    kk = P.shape[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        T = P * gr[None, :] / (1.0 + L)
        # DC of r -> y from the state space (the integrator makes the grid's low end ~1)
        dc = np.abs(siso_response(A, Br, Yx, Yr, [0.0])[:, 0])
    fr = frequency_figures(L, T, dc, w, stable)
    pm, gm, Ms, bw, wgc = fr["phase_margin"], fr["gain_margin_db"], fr["Ms"], fr["bandwidth"], \
        fr["crossover"]
    peak = np.full(kk, np.nan)
    if step is not None and np.any(stable):
        te = t_end if t_end is not None else 60.0 / np.sqrt(w[0] * w[-1])
        t = np.linspace(0.0, te, 1500)
        s = np.flatnonzero(stable)
        peak[s] = abs(step) * step_peak(A[s], Br[s], Ux[s], Ur[s], t)
    return LoopFigures(stable=stable, phase_margin=np.where(stable, pm, -np.inf),
                       gain_margin_db=np.where(stable, gm, 0.0), Ms=Ms, bandwidth=bw,
                       peak_u=peak, max_pole=max_pole, fastest_pole=fastest, crossover=wgc,
                       sampled_radius=(sampled_radius(sampled[0], plants, sampled[1])
                                       if sampled is not None else np.zeros(kk)))
