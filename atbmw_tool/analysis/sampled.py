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

The input delay, the plant's own ``delay`` plus any extra one, ``tau = m dt + f``
(``0 <= f < dt``), is exact, not a Pade approximation: the modified z-transform
``x[k+1] = Ad x[k] + G0 u[k-m] + G1 u[k-m-1]`` with ``G0 = int_0^{dt-f} e^{As} ds B`` and
``G1 = e^{A(dt-f)} int_0^f e^{As} ds B``, realized with ``m`` (``m + 1`` when ``f > 0``)
delay states (:func:`atbmw_tool.lti.discretize.delayed_zoh`).

The ZOH is :func:`atbmw_tool.lti.discretize.expm` (scipy's), the loops are built by
:mod:`atbmw_tool.lti.connect`, and the margins are the continuous loop's function on them
(:func:`~atbmw_tool.analysis.margins.margins_of`, the crossing engine of
:mod:`atbmw_tool.lti.crossings`); python-control is the tests' oracle.
"""

from __future__ import annotations

import numpy as np

from ..errors import DesignError
from ..lti.discretize import delayed_zoh
from ..lti.systems import LTISystem
from ..models import StateSpaceModel, require_siso_continuous
from .margins import (MarginsResult, _sorted_distinct, controller_loop, frequency_grid, margins_of,
                      user_grid)

__all__ = ["sampled_plant", "sampled_margins", "unit_circle_grid"]


def sampled_plant(plant: StateSpaceModel, dt: float, delay: float = 0.0) -> LTISystem:
    """The plant as the controller sees it at ``dt``: exact ZOH, with an input delay.

    Parameters
    ----------
    plant : StateSpaceModel
        Continuous SISO plant, or a discrete one sampled at ``dt`` (used as is; one at
        another ``dt`` is refused).
    dt : float
    delay : float
        An input delay (s) added to the plant's own ``delay`` (if it has one): the
        total is exact (modified z-transform, :func:`~atbmw_tool.lti.discretize.delayed_zoh`).
        Continuous plants only.

    Returns
    -------
    LTISystem
        Discrete (``dt`` set), input ``u``, output ``y``.

    Examples
    --------
    A 1.5-sample delay adds two lag states to ``1/(s + 1)``:

    >>> P = StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])
    >>> sampled_plant(P, 0.1, delay=0.15).state_names
    ('x_1', 'u_lag_1', 'u_lag_2')
    """
    if isinstance(plant, StateSpaceModel) and plant.dt is not None:
        _check_sampled_as_is(plant, float(dt), float(delay))
        Ad, Bd, Cd, Dd = plant.A, plant.B, plant.C, plant.D
    else:
        plant = require_siso_continuous(plant, "the sampled loop", field="plant")
        Ad, Bd, Cd, Dd = delayed_zoh(plant.A, plant.B, plant.C, plant.D, dt,
                                     float(delay) + plant.delay)
    nq = Ad.shape[0] - plant.n_states
    names = tuple(f"x_{i + 1}" for i in range(plant.n_states)) + tuple(
        f"u_lag_{i + 1}" for i in range(nq))
    return LTISystem(Ad, Bd, Cd, Dd, float(dt), ("u",), ("y",), names)


def _check_sampled_as_is(plant: StateSpaceModel, dt: float, delay: float) -> None:
    """Refuse a discrete plant the loop cannot use as it is: sampled at another ``dt``, not
    SISO, or with an extra delay."""
    if abs(plant.dt - dt) > 1e-12 * dt:
        raise DesignError(f"the plant is sampled at dt = {plant.dt:g} s, the loop runs at "
                          f"{dt:g} s", field="dt",
                          hint="give the continuous plant, or one sampled at the controller's dt")
    if not plant.is_siso:
        raise DesignError(f"the sampled loop supports single-input single-output models; this "
                          f"one has {plant.n_inputs} inputs and {plant.n_outputs} outputs",
                          field="B")
    if delay:
        raise DesignError("an extra input delay needs a continuous plant", field="delay",
                          hint="give the delay as delay states of the discrete model")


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
        An extra input delay (s), on top of the plant's own ``delay``; exact (modified
        z-transform).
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
    lp = controller_loop(controller.as_lti(dt), sampled_plant(plant, dt, float(delay)), dt)
    zp = np.linalg.eigvals(lp.A) if lp.A.size else np.zeros(0, complex)
    if w is None:
        nz = zp[np.abs(zp) > 1e-12]
        s = np.log(nz.astype(complex)) / dt
        # a pole at z = 1 to rounding (a repeated integrator's) is an integrator, not a
        # frequency: the grid would reach down to where L is rounding noise
        w = unit_circle_grid(dt, np.where(np.abs(s) * dt < 1e-10, 0.0, s))
    else:
        w = user_grid(w, np.pi / dt)
    A_cl = lp.closed[0]
    poles = np.linalg.eigvals(A_cl) if A_cl.size else np.zeros(0, complex)
    poles = poles[np.argsort(-np.abs(poles), kind="stable")]
    return margins_of(lp, w, zp, poles, bool(np.all(np.abs(poles) < 1.0)))
