"""The step response of the sampled loop that runs: the controller at its ``dt`` on the ZOH plant.

This is the loop ``simulate`` runs (discrete mode, no saturation, quantization or noise),
written as one linear recursion: with ``k = controller.as_lti(dt)``, the plant held and
sampled exactly (``A_d = e^{A dt}``), ``y_k = C x_k``, ``u_k = C_k xc_k + D_kr r_k + D_ky y_k``,
``x_{k+1} = A_d x_k + B_d u_k`` and ``xc_{k+1} = A_k xc_k + B_kr r_k + B_ky y_k``: the
servo loop (:func:`~atbmw_tool.lti.connect.servo_loop`) of the controller on
:func:`~atbmw_tool.analysis.sampled.sampled_plant` (with the plant's input delay, if it has one).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..lti.connect import servo_loop
from ..lti.freqresp import siso_response
from ..lti.norms import discrete_h2_norm
from .sampled import sampled_plant

__all__ = ["StepRun", "sampled_step", "step_horizon", "sampled_step_extremes",
           "noise_to_u_gain", "sampled_overshoot", "overshoot_percent", "sampled_loop_figures"]

#: :func:`sampled_step_extremes` is exact at every sample up to this one, then it takes
#: ``_SPARSE_STEPS`` geometrically spaced samples to the end.
_DENSE_STEPS = 600
_SPARSE_STEPS = 300


@dataclass(frozen=True, eq=False)
class StepRun:
    """A step response: time (s), reference, output and control effort, each ``(N,)``."""

    t: np.ndarray
    r: np.ndarray
    y: np.ndarray
    u: np.ndarray


def step_horizon(bandwidth: float, crossover: float, *, cycles: float = 12.0,
                 lo: float = 0.5, hi: float = 60.0) -> float:
    """A duration long enough to settle: ``cycles / w`` with ``w`` the bandwidth (else the
    crossover), clipped to ``[lo, hi]`` seconds.

    Examples
    --------
    >>> step_horizon(12.0, 17.0)
    1.0
    """
    w = next((float(x) for x in (bandwidth, crossover) if np.isfinite(x) and x > 0), 1.0)
    return float(np.clip(cycles / w, lo, hi))


def sampled_step(controller, plant, *, t_end: float, amplitude: float = 1.0,
                 t_step: float | None = None, dt: float | None = None) -> StepRun:
    """Step the reference from 0 to ``amplitude`` at ``t_step`` and run the sampled loop.

    Parameters
    ----------
    controller : UieLqgController or PidController
        ``as_lti(dt)`` with inputs ``(r, y, ...)`` and ``u`` as output 0.
    plant : StateSpaceModel
        Continuous-time, SISO, strictly proper.
    t_end : float
        Duration (s).
    amplitude : float
        Step size in the plant's output unit.
    t_step : float, optional
        When the step comes (default ``t_end / 20``, so the output before it is visible).
    dt : float, optional
        Controller sample time (default: the one the controller records, else 1 ms).

    Returns
    -------
    StepRun

    Examples
    --------
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> plant = StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])
    >>> run = sampled_step(PidController(K_P=2.0, K_I=4.0, K_D=0.0, N=0.0), plant, t_end=10.0)
    >>> round(float(run.y[-1]), 4)
    1.0
    """
    if plant.dt is not None or (plant.D is not None and np.any(plant.D != 0)):
        raise DesignError("a step response needs a continuous, strictly proper plant", field="D")
    (A, B, C, D), dt = _sampled_loop(controller, plant, dt, 0.0)
    n = int(round(t_end / dt)) + 1
    t = np.arange(n) * dt
    t0 = t_end / 20.0 if t_step is None else float(t_step)
    r = np.where(t >= t0, float(amplitude), 0.0)
    x = np.zeros(A.shape[0])
    X = np.empty((n, x.size))
    b = B[:, 0]
    for i in range(n):
        X[i] = x
        x = A @ x + b * r[i]
    y = X @ C[0]
    u = X @ C[1] + D[1, 0] * r
    return StepRun(t=t, r=r, y=y, u=u)


def sampled_step_extremes(A, Br, C, D, n_end: int) -> tuple[np.ndarray, np.ndarray]:
    """Largest and smallest value of each output of the unit-step responses of stacked stable
    sampled systems, over the samples ``0 .. n_end``.

    By eigen-decomposition, exact at every sample up to ``_DENSE_STEPS`` and then on a
    geometric set of samples; a defective system is iterated sample by sample.

    Parameters
    ----------
    A : (k, N, N) array
    Br : (k, N, 1) array
    C : (k, p, N) array
    D : (k, p, 1) array
    n_end : int

    Returns
    -------
    (high, low) : (k, p) arrays

    Examples
    --------
    ``x[k+1] = 0.5 x[k] + 0.5 r``, ``y = x``: the step rises from 0 towards 1.

    >>> hi, lo = sampled_step_extremes(np.array([[[0.5]]]), np.array([[[0.5]]]),
    ...                                np.array([[[1.0]]]), np.array([[[0.0]]]), 40)
    >>> round(float(hi[0, 0]), 9), float(lo[0, 0])
    (1.0, 0.0)
    """
    ks = np.arange(0, min(n_end, _DENSE_STEPS) + 1)
    if n_end > _DENSE_STEPS:
        ks = np.unique(np.concatenate([ks, np.geomspace(_DENSE_STEPS, n_end, _SPARSE_STEPS)
                                       .astype(int)]))
    p = C.shape[1]
    high, low = np.full((A.shape[0], p), np.nan), np.full((A.shape[0], p), np.nan)
    lam, V = np.linalg.eig(A)
    cond = np.linalg.cond(V)
    good = np.isfinite(cond) & (cond < 1e9)
    if np.any(good):
        lg, Vg = lam[good], V[good]
        coef = np.linalg.solve(Vg, Br[good].astype(complex))[..., 0]
        ow = C[good].astype(complex) @ Vg                       # (g, p, N)
        with np.errstate(all="ignore"):
            loglam = np.log(np.where(lg == 0, 1e-300, lg))
            # x[k] = sum_{j<k} A^j B: (1 - lam^k) / (1 - lam) per mode
            phi = -np.expm1(ks[None, :, None] * loglam[:, None, :]) / (1.0 - lg)[:, None, :]
        out = np.real(np.einsum("kmn,kpn->kpm", phi, ow * coef[:, None, :])) + D[good]
        high[good], low[good] = out.max(axis=2), out.min(axis=2)
    for i in np.flatnonzero(~good):  # defective: iterate
        x = np.zeros(A.shape[1])
        out = [C[i] @ x + D[i, :, 0]]
        for _ in range(n_end):
            x = A[i] @ x + Br[i, :, 0]
            out.append(C[i] @ x + D[i, :, 0])
        high[i], low[i] = np.max(out, axis=0), np.min(out, axis=0)
    return high, low


def _sampled_loop(controller, plant, dt, delay):
    dt = float(dt or getattr(controller, "dt", None) or 1e-3)
    return servo_loop(controller.as_lti(dt), sampled_plant(plant, dt, delay),
                      measurement_noise=True), dt


def noise_to_u_gain(controller, plant, *, dt: float | None = None, delay: float = 0.0) -> float:
    """The rms of ``u`` per unit of white measurement noise on the sampled loop that runs.

    The controller reads ``y + n`` at each sample, ``n`` white with standard deviation 1;
    the figure is the exact H2 norm of the sampled closed loop from ``n`` to ``u``
    (:func:`~atbmw_tool.lti.norms.discrete_h2_norm`, a discrete Lyapunov equation). A noise
    of standard deviation ``sigma`` gives ``sigma`` times it.

    Parameters
    ----------
    controller : UieLqgController or PidController
    plant : StateSpaceModel
        Continuous SISO plant.
    dt : float, optional
        The controller's ``dt`` by default.
    delay : float
        An extra input delay (s), exact.

    Returns
    -------
    float
        ``inf`` when the sampled loop is unstable.

    Examples
    --------
    A proportional gain of 2 on ``1/s`` passes the noise at once and then through the loop:

    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> P = StateSpaceModel(A=[[0.0]], B=[[1.0]], C=[[1.0]])
    >>> g = noise_to_u_gain(PidController(K_P=2.0, K_I=0.0, K_D=0.0, N=0.0, dt=0.01), P)
    >>> # u = -2 (y + n), y[k+1] = 0.98 y[k] - 0.02 n[k]: 2 sqrt(1 + 0.02^2 / (1 - 0.98^2))
    >>> round(g, 9), round(2 * (1 + 0.02 ** 2 / (1 - 0.98 ** 2)) ** 0.5, 9)
    (2.010075631, 2.010075631)
    """
    return _noise_gain(_sampled_loop(controller, plant, dt, delay)[0])


def _noise_gain(loop) -> float:
    A, B, C, D = loop
    return float(discrete_h2_norm(A, B[:, -1:], C[1:2], D[1:2, -1:]))


def sampled_overshoot(controller, plant, *, dt: float | None = None, delay: float = 0.0,
                      t_end: float | None = None) -> float:
    """Overshoot (%) of the sampled loop's step response ``r -> y`` over its final value.

    Every sample up to :data:`_DENSE_STEPS`, then geometrically spaced ones to ``t_end``
    (by default 60 time constants of the slowest closed-loop pole, at most 600 s).

    Returns
    -------
    float
        ``max(0, 100 (max_k y[k] / y_final - 1))``; nan when the sampled loop is unstable.

    Examples
    --------
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> P = StateSpaceModel(A=[[0.0, 1.0], [0.0, -1.0]], B=[[0.0], [1.0]], C=[[1.0, 0.0]])
    >>> c = PidController(K_P=4.0, K_I=0.0, K_D=0.0, N=0.0, dt=0.001)
    >>> # zeta = 0.25 continuous: 100 exp(-pi zeta / sqrt(1 - zeta^2)) = 44.43 %
    >>> round(sampled_overshoot(c, P), 1)
    44.5
    """
    return _overshoot(*_sampled_loop(controller, plant, dt, delay), t_end)


def sampled_loop_figures(controller, plant, *, dt: float | None = None,
                         delay: float = 0.0) -> tuple[float, float]:
    """:func:`noise_to_u_gain` and :func:`sampled_overshoot` of one sampled loop, built once.

    Examples
    --------
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> P = StateSpaceModel(A=[[0.0]], B=[[1.0]], C=[[1.0]])
    >>> c = PidController(K_P=2.0, K_I=0.0, K_D=0.0, N=0.0, dt=0.01)
    >>> sampled_loop_figures(c, P) == (noise_to_u_gain(c, P), sampled_overshoot(c, P))
    True
    """
    loop, dt = _sampled_loop(controller, plant, dt, delay)
    return _noise_gain(loop), _overshoot(loop, dt, None)


def _overshoot(loop, dt: float, t_end) -> float:
    A, B, C, D = loop
    radius = float(np.abs(np.linalg.eigvals(A)).max())
    if radius >= 1.0:
        return float("nan")
    if t_end is None:
        t_end = min(60.0 * dt / max(-np.log(max(radius, 1e-300)), 1e-12), 600.0)
    Br, Cy, Dy = B[None, :, :1], C[None, :1], D[None, :1, :1]
    final = np.real(siso_response(A[None], Br, Cy, Dy, [1.0])[:, 0])
    high, low = sampled_step_extremes(A[None], Br, Cy, Dy, int(np.ceil(t_end / dt)))
    return float(overshoot_percent(high[:, 0], low[:, 0], final)[0])


def overshoot_percent(high, low, final) -> np.ndarray:
    """Overshoot (%) of step responses from their extremes and final values (arrays):
    ``max(0, 100 (peak / final - 1))``, the peak the extreme on the final value's side.

    Examples
    --------
    >>> overshoot_percent(np.array([1.2, 0.1]), np.array([0.0, -2.2]), np.array([1.0, -2.0]))
    array([20., 10.])
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        peak = np.where(final >= 0, high, low)
        return np.maximum(100.0 * (peak / final - 1.0), 0.0)
