"""The sampled loop: the exact ZOH plant at ``dt`` under the discrete controller that runs.

``atbmw simulate`` and ``atbmw export`` run the controller as ``controller.as_lti(dt)``
(each sample: read ``y[k]``, output ``u[k]``, hold it over the sample). The loop that
really runs is therefore the discrete system formed by that controller and the exact
zero-order-hold model of the plant at ``dt``. Its margins are computed here the way
:func:`~atbmw_tool.analysis.margins.loop_margins` computes the continuous ones, on the unit
circle ``z = exp(j w dt)``, ``0 <= w <= pi/dt``:

* the loop is broken at the plant input, ``L(z) = -G_uy(z) P_d(z)``;
* gain crossovers ``|L| = 1``, phase margins ``180 deg + arg L``; phase crossovers
  ``arg L = -180 deg`` including ``w = 0`` and ``w = pi/dt`` (where ``L`` is real, unless
  a loop pole is there, or ``|L|`` is zero there to rounding, as the ZOH zero at ``z = -1``
  of a double integrator makes it), the gain margin two-sided as in ``check``; the search
  is the continuous loop's (:mod:`atbmw_tool.analysis.margins`), degenerate loops included;
* the delay margin in seconds, ``min_i PM_i / w_i``;
* ``Ms``, ``Mt`` the peaks of ``|1/(1 + L)|`` and ``|L/(1 + L)|`` on the circle;
* the bandwidth: the first frequency where the sampled ``|T_ry|`` is 3 dB below DC;
* stability from the eigenvalues of the sampled closed loop (inside the unit circle).

An input delay ``tau = m dt + f`` (``0 <= f < dt``) is exact, not a Pade approximation: the
modified z-transform ``x[k+1] = Ad x[k] + G0 u[k-m] + G1 u[k-m-1]`` with
``G0 = int_0^{dt-f} e^{As} ds B`` and ``G1 = e^{A(dt-f)} int_0^f e^{As} ds B``, realized
with ``m`` (``m + 1`` when ``f > 0``) delay states.

The ZOH is :func:`atbmw_tool.lti.discretize.expm` (scipy's), the crossings are refined by Brent's
root finder of :mod:`atbmw_tool.lti.roots` (:mod:`.crossings`); python-control is the
tests' oracle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..models import StateSpaceModel, require_siso_continuous
from ..lti.systems import LTISystem
from ..lti.discretize import zoh
from ..lti.discretize import delayed_zoh
from ..lti.roots import find_root
from ..lti.crossings import negative_axis_crossings, refine_peak, roots_on_grid
from .margins import (MarginsResult, _ro, _sorted_distinct, frequency_grid, headline_margins,
                      loop_at_plant_input)

__all__ = ["delayed_zoh", "sampled_plant", "sampled_margins", "unit_circle_grid",
           "discrete_feedback"]






def sampled_plant(plant: StateSpaceModel, dt: float, delay: float = 0.0) -> LTISystem:
    """The plant as the controller sees it at ``dt``: exact ZOH, with an input delay.

    Parameters
    ----------
    plant : StateSpaceModel
        Continuous SISO plant.
    dt : float
    delay : float

    Returns
    -------
    LTISystem
        Discrete (``dt`` set), input ``u``, output ``y``.
    """
    require_siso_continuous(plant, "the sampled loop", field="plant")
    Ad, Bd, Cd, Dd = delayed_zoh(plant.A, plant.B, plant.C, plant.D, dt, delay)
    nq = Ad.shape[0] - plant.n_states
    names = tuple(f"x_{i + 1}" for i in range(plant.n_states)) + tuple(
        f"u_lag_{i + 1}" for i in range(nq))
    return LTISystem(Ad, Bd, Cd, Dd, float(dt), ("u",), ("y",), names)


def discrete_feedback(kd, Ap, Bp, Cp, Dp):
    """The sampled closed loop of a discrete controller ``kd`` (inputs r, y; output 0 u).

    Returns ``(A, B_r, C_y, D_y, C_u, D_u)``, states ``[x_plant; x_controller]``.
    """
    from .loop_batch import _feedback

    A, Br, Yx, Yr, Ux, Ur = _feedback(kd, Ap[None], Bp[None], Cp[None],
                                      np.atleast_1d(float(np.asarray(Dp).ravel()[0])))
    return A[0], Br[0], Yx[0], Yr[0], Ux[0], Ur[0]


def unit_circle_grid(dt: float, characteristic, *, w_min: float = 1e-4,
                     points_per_decade: int = 200) -> np.ndarray:
    """A log grid on ``(0, pi/dt]`` (Nyquist included) dense across lightly damped modes.

    ``characteristic`` holds continuous-equivalent poles/zeros (``log(z)/dt``).
    """
    nyq = np.pi / dt
    w = frequency_grid(characteristic, w_min=w_min, w_max=nyq,
                       points_per_decade=points_per_decade)
    w = w[w < nyq * (1 - 1e-9)]
    tail = nyq * (1 - np.geomspace(1e-2, 1e-7, 40))  # approach Nyquist densely
    return _sorted_distinct(np.concatenate([w, tail, [nyq]]))


@dataclass(frozen=True, eq=False)
class _ZLoop:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float

    def at(self, z) -> np.ndarray:
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        n = self.A.shape[0]
        if n == 0:
            return np.full(z.shape, complex(self.D[0, 0]))
        M = z[:, None, None] * np.eye(n) - self.A
        with np.errstate(all="ignore"):
            try:
                X = np.linalg.solve(M, np.broadcast_to(self.B.astype(complex), (z.size, n, 1)))
            except np.linalg.LinAlgError:  # a point on a pole: evaluate one by one
                if z.size == 1:
                    return np.array([np.inf + 0j])
                return np.concatenate([self.at([zi]) for zi in z])
        return (self.C @ X)[:, 0, 0] + self.D[0, 0]

    def __call__(self, w) -> np.ndarray:
        return self.at(self.point(w))

    def point(self, w) -> np.ndarray:
        """The points ``z = exp(j w dt)`` of the frequencies ``w``."""
        return np.exp(1j * np.asarray(w, dtype=float) * self.dt)


def _loop_and_closed(controller, plant, dt, delay):
    kd = controller.as_lti(dt)
    if kd.input_names[:2] != ("r", "y"):
        raise DesignError(f"the controller inputs must start with (r, y), got {kd.input_names}")
    pd = sampled_plant(plant, dt, delay)
    Acl, Br, Yx, Yr, _, _ = discrete_feedback(kd, pd.A, pd.B, pd.C, pd.D)
    return _ZLoop(*loop_at_plant_input(kd, pd), dt), _ZLoop(Acl, Br, Yx, Yr, dt)


def _crossovers(lp: _ZLoop, w, Lw, nyq, zp):
    """Gain crossovers (w, PM deg) and phase crossovers (w, GM ratio), by frequency."""
    with np.errstate(divide="ignore", invalid="ignore"):
        wgc = roots_on_grid(lambda x: float(np.log(abs(lp(np.array([x]))[0]))), w,
                            np.log(np.abs(Lw)))
        wgc = [x for x in wgc if x < nyq]
        pms = np.degrees(np.angle(-lp(np.array(wgc)))) if wgc else np.zeros(0)
    inner = w < nyq * (1 - 1e-7)
    # L is real at z = 1 and z = -1
    wpc, gms = negative_axis_crossings(lp, w[inner], Lw[inner],
                                       ends=[(0.0, 1.0 + 0j), (nyq, -1.0 + 0j)], poles=zp)
    return np.array(wgc, float), np.asarray(pms, float), np.array(wpc, float), np.array(gms, float)


def _bandwidth(cl: _ZLoop, w) -> float:
    dc = abs(cl.at([1.0])[0])
    if not np.isfinite(dc) or dc == 0:
        return float("nan")
    level = dc * 10.0 ** (-3.0 / 20.0)
    mag = np.abs(cl(w))
    below = np.flatnonzero(mag < level)
    if below.size == 0:
        return float("inf")
    i = int(below[0])
    lo = 0.0 if i == 0 else float(w[i - 1])
    return float(find_root(lambda x: abs(cl(np.array([x]))[0]) - level, lo, float(w[i]),
                           xtol=1e-14 * max(float(w[i]), 1.0), maxiter=200))


def sampled_margins(controller, plant: StateSpaceModel, *, dt: float | None = None,
                    delay: float = 0.0, w=None) -> MarginsResult:
    """Margins of the sampled loop: the ZOH plant at ``dt`` under ``controller.as_lti(dt)``.

    Parameters
    ----------
    controller : UieLqgController or PidController
        Anything with ``as_lti(dt)`` (inputs ``(r, y, ...)``, output 0 ``u``) and ``dt``.
    plant : StateSpaceModel
        Continuous SISO plant.
    dt : float, optional
        Sample time (s); the controller's ``dt`` by default.
    delay : float
        An extra input delay (s), exact (modified z-transform).
    w : (N,) array, optional
        Frequency grid in ``(0, pi/dt]``; by default a log grid adapted to the loop.

    Returns
    -------
    MarginsResult
        ``domain == "sampled"``; ``closed_loop_poles`` are the eigenvalues ``z`` of the
        sampled closed loop (stable inside the unit circle); frequencies in rad/s.

    Examples
    --------
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> P = StateSpaceModel(A=[[0.0, 1.0], [0.0, -20.0]], B=[[0.0], [400.0]], C=[[1.0, 0.0]])
    >>> pid = PidController(K_P=0.5, K_I=0.5, K_D=0.01, N=200.0, dt=1e-3)
    >>> m = sampled_margins(pid, P)
    >>> m.domain, m.stable, bool(m.phase_margin < 90)
    ('sampled', True, True)
    """
    dt = float(controller.dt if dt is None else dt)
    lp, cl = _loop_and_closed(controller, plant, dt, float(delay))
    nyq = np.pi / dt
    zp = np.linalg.eigvals(lp.A) if lp.A.size else np.zeros(0, complex)
    if w is None:
        nz = zp[np.abs(zp) > 1e-12]
        w = unit_circle_grid(dt, np.log(nz.astype(complex)) / dt)
    else:
        w = _sorted_distinct(np.asarray(w, dtype=float).ravel())
        if w.size < 10 or not np.all(np.isfinite(w)) or w[0] <= 0 or w[-1] > nyq * (1 + 1e-12):
            raise DesignError("the frequency grid needs at least 10 frequencies in (0, pi/dt]",
                              field="w")
    Lw = lp(w)
    poles = np.linalg.eigvals(cl.A) if cl.A.size else np.zeros(0, complex)
    poles = poles[np.argsort(-np.abs(poles), kind="stable")]
    stable = bool(np.all(np.abs(poles) < 1.0))
    wgc, pms, wpc, gms = _crossovers(lp, w, Lw, nyq, zp)
    return _result(lp, cl, w, Lw, poles, stable, crossings=(wgc, pms, wpc, gms), dt=dt)


def _result(lp, cl, w, Lw, poles, stable, *, crossings, dt) -> MarginsResult:
    wgc, pms, wpc, gms = crossings
    gm, w_gm, pm, w_pm, dm, w_dm, dms = headline_margins(wgc, pms, wpc, gms, stable)
    if stable:
        with np.errstate(divide="ignore", invalid="ignore"):
            Sv, Tv = np.abs(1.0 / (1.0 + Lw)), np.abs(Lw / (1.0 + Lw))
            Tv = np.where(np.isfinite(Tv), Tv, 1.0)
            nyq = np.pi / dt
            clip = lambda x: np.minimum(x, nyq)  # noqa: E731
            Ms, w_ms = refine_peak(lambda x: np.abs(1.0 / (1.0 + lp(clip(x)))), w, Sv)
            Mt, w_mt = refine_peak(lambda x: np.abs(lp(clip(x)) / (1.0 + lp(clip(x)))), w, Tv)
        bw = _bandwidth(cl, w)
    else:
        Ms, w_ms, Mt, w_mt, bw = float("inf"), float("nan"), float("inf"), float("nan"), \
            float("nan")
    return MarginsResult(
        gain_margin=gm, gain_margin_db=float(20 * np.log10(gm)) if np.isfinite(gm) else float("inf"),
        phase_crossover_frequency=w_gm, phase_margin=pm, gain_crossover_frequency=w_pm,
        delay_margin=dm, delay_margin_frequency=w_dm, Ms=Ms, Ms_frequency=min(w_ms, np.pi / dt)
        if np.isfinite(w_ms) else w_ms, Mt=Mt, Mt_frequency=w_mt, bandwidth=bw, stable=stable,
        closed_loop_poles=_ro(poles), gain_margins=_ro(gms), phase_crossover_frequencies=_ro(wpc),
        phase_margins=_ro(pms), gain_crossover_frequencies=_ro(wgc), delay_margins=_ro(dms),
        frequencies=_ro(w), loop_response=_ro(Lw), domain="sampled", dt=dt)

