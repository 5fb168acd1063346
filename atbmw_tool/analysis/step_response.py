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
from .sampled import sampled_plant

__all__ = ["StepRun", "sampled_step", "step_horizon"]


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
    dt = float(dt or getattr(controller, "dt", None) or 1e-3)
    if plant.dt is not None or (plant.D is not None and np.any(plant.D != 0)):
        raise DesignError("a step response needs a continuous, strictly proper plant", field="D")
    n = int(round(t_end / dt)) + 1
    t = np.arange(n) * dt
    t0 = t_end / 20.0 if t_step is None else float(t_step)
    r = np.where(t >= t0, float(amplitude), 0.0)
    A, B, C, D = servo_loop(controller.as_lti(dt), sampled_plant(plant, dt))
    x = np.zeros(A.shape[0])
    X = np.empty((n, x.size))
    b = B[:, 0]
    for i in range(n):
        X[i] = x
        x = A @ x + b * r[i]
    y = X @ C[0]
    u = X @ C[1] + D[1, 0] * r
    return StepRun(t=t, r=r, y=y, u=u)
