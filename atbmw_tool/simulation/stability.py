"""Is a simulation safe to run? Closed-loop poles before an LTI run, a state bound after one.

An unstable closed loop simulated for seconds produces numbers like 1e29 that look like a
result. :func:`closed_loop_stability` computes the poles of the loop the simulation will run
(the sampled loop in ``mode="discrete"``: the controller's ZOH form at ``dt`` and the ZOH
plant; the continuous loop in ``mode="continuous"``) so the caller can refuse or warn
before any work. :func:`check_state_bound` is the documented bound of a nonlinear plant's
run: every plant state must stay finite and within :data:`STATE_BOUND` in magnitude (SI
units), or the run is reported as diverged at the first sample that left it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import AtbmwWarning, SimulationFailure
from ..models import StateSpaceModel
from ..lti.connect import servo_loop
from ..lti.discretize import delayed_zoh
from .loop_inputs import check_discrete_plant

__all__ = ["LoopStability", "closed_loop_stability", "matrix_stability", "warn_if_unstable",
           "check_state_bound",
           "STATE_BOUND", "POLE_TOLERANCE"]

#: A plant state (in SI units: m, m/s, Pa, ...) beyond this magnitude means the run diverged.
STATE_BOUND = 1e9
#: Poles within this distance of the stability boundary (``|z| = 1`` or ``Re s = 0``,
#: relative) count as marginal, not unstable: rounding moves an exact integrator by ~1e-15.
POLE_TOLERANCE = 1e-9


@dataclass(frozen=True, eq=False)
class LoopStability:
    """The closed-loop poles of a simulation's loop and whether they are stable.

    Attributes
    ----------
    stable : bool
        No pole outside the stability region (beyond :data:`POLE_TOLERANCE`).
    poles : (n,) complex array
        ``z`` of the sampled loop (``mode="discrete"``) or ``s`` of the continuous one.
    dt : float or None
        Sample time of ``z``; None for continuous poles.
    worst : complex
        The least stable pole, as ``s`` in rad/s (``log(z) / dt`` for a sampled loop).
    """

    stable: bool
    poles: np.ndarray
    dt: float | None
    worst: complex

    @property
    def message(self) -> str:
        """One line naming the least stable pole."""
        s = self.worst
        where = f"s = {s.real:.4g}{'' if abs(s.imag) < 1e-12 else f' ± {abs(s.imag):.4g}j'} rad/s"
        if self.dt is not None:
            with np.errstate(all="ignore"):
                z = np.exp(s * self.dt)
            where += f", |z| = {abs(z):.6g} at dt = {self.dt:g} s"
        state = "stable" if self.stable else "UNSTABLE"
        return f"closed loop {state}: least stable pole at {where}"


def closed_loop_stability(controller, plant: StateSpaceModel, *, dt: float = 1e-3,
                          mode: str = "discrete", lti=None) -> LoopStability:
    """Poles of the loop ``simulate`` runs for ``controller`` on the LTI ``plant``.

    Parameters
    ----------
    controller : UieLqgController or PidController
        Anything with ``as_lti(dt)`` taking inputs ``(r, y, ...)`` and giving ``u`` first.
    plant : StateSpaceModel
        SISO, strictly proper: continuous-time (sampled by ZOH), or discrete at ``dt`` (its
        matrices as is; another ``dt``, or ``mode="continuous"``, is refused in one line).
    dt : float
        Controller sample time in s.
    mode : {"discrete", "continuous"}
        The sampled loop (ZOH controller and plant) or the continuous one.
    lti : LTISystem, optional
        ``controller.as_lti(dt)`` (discrete mode) when the caller already holds it.

    Returns
    -------
    LoopStability

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> plant = StateSpaceModel(A=[[1.0]], B=[[1.0]], C=[[1.0]])   # 1/(s - 1)
    >>> closed_loop_stability(PidController(K_P=3.0, K_I=1.0, K_D=0.0, N=0.0), plant).stable
    True
    >>> closed_loop_stability(PidController(K_P=0.5, K_I=0.0, K_D=0.0, N=0.0), plant).stable
    False
    """
    # A plant fast enough to overflow the one-sample transition is reported, not warned about.
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        check_discrete_plant(plant, dt, mode)  # a discrete plant: its own matrices, at its dt only
        if mode != "discrete":
            A = servo_loop(controller.as_lti(None), plant)[0]
        else:
            k = lti if lti is not None else controller.as_lti(dt)
            D = plant.D if plant.D is not None else np.zeros((1, 1))
            sampled = ((plant.A, plant.B, plant.C, D) if plant.dt is not None
                       else delayed_zoh(plant.A, plant.B, plant.C, plant.D, dt, plant.delay))
            A = servo_loop(k, sampled)[0]
    if not np.all(np.isfinite(A)):
        # The one-sample transition overflows: as unstable as a loop gets.
        worst = complex(np.max(np.linalg.eigvals(plant.A).real)) if np.isfinite(plant.A).all() \
            else complex(np.inf)
        return LoopStability(stable=False, poles=np.array([np.inf + 0j]), dt=dt, worst=worst)
    return matrix_stability(A, dt=dt if mode == "discrete" else None)


def matrix_stability(A, *, dt: float | None = None) -> LoopStability:
    """Stability of a closed loop given by its state matrix (``z`` poles when ``dt`` is given).

    For a caller that already holds the loop matrix (the simulation engine builds it), this
    avoids discretizing the controller and plant a second time.

    Parameters
    ----------
    A : (n, n) array
        Closed-loop state matrix: discrete (sample time ``dt``) or continuous (``dt=None``).
    dt : float, optional

    Returns
    -------
    LoopStability

    Examples
    --------
    >>> import numpy as np
    >>> matrix_stability(np.diag([0.5, 1.01]), dt=1e-3).stable
    False
    """
    A = np.asarray(A, dtype=float)
    if not np.all(np.isfinite(A)):
        return LoopStability(stable=False, poles=np.array([np.inf + 0j]), dt=dt,
                             worst=complex(np.inf))
    poles = np.linalg.eigvals(A) if A.size else np.zeros(0, complex)
    if dt is not None:
        with np.errstate(divide="ignore"):
            s = np.log(poles.astype(complex)) / dt
        unstable = np.abs(poles) > 1.0 + POLE_TOLERANCE
    else:
        s = poles.astype(complex)
        scale = max(1.0, float(np.max(np.abs(s)))) if s.size else 1.0
        unstable = s.real > POLE_TOLERANCE * scale
    worst = complex(s[int(np.argmax(s.real))]) if s.size else complex(-np.inf)
    return LoopStability(stable=not bool(np.any(unstable)), poles=poles, dt=dt, worst=worst)


def warn_if_unstable(controller, plant, *, dt: float = 1e-3, mode: str = "discrete",
                     lti=None) -> None:
    """Warn (:class:`AtbmwWarning`) when the LTI loop about to be simulated is unstable.

    The library runs it anyway: a user may want to see an unstable run. Nonlinear plants
    are not analysed here (see :func:`check_state_bound`).

    Parameters
    ----------
    controller, plant, dt, mode, lti
        As for :func:`closed_loop_stability`.

    Examples
    --------
    >>> import warnings
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> plant = StateSpaceModel(A=[[1.0]], B=[[1.0]], C=[[1.0]])
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     warn_if_unstable(PidController(K_P=0.5, K_I=0.0, K_D=0.0, N=0.0), plant)
    >>> "UNSTABLE" in str(w[0].message)
    True
    """
    if not isinstance(plant, StateSpaceModel):
        return
    res = closed_loop_stability(controller, plant, dt=dt, mode=mode, lti=lti)
    if not res.stable:
        warnings.warn(f"simulating an unstable loop: {res.message}", AtbmwWarning, stacklevel=4)


def check_state_bound(t, states, *, bound: float = STATE_BOUND,
                      names: tuple[str, ...] | None = None) -> None:
    """Raise :class:`SimulationFailure` naming the time where a plant state left the bound.

    Parameters
    ----------
    t : (N,) array
        Sample times in s.
    states : (N, n_states) array
        The plant state trajectory.
    bound : float
        Largest magnitude a state may reach (SI units); default :data:`STATE_BOUND`.
    names : tuple of str, optional
        State names for the message.

    Examples
    --------
    >>> import numpy as np
    >>> check_state_bound(np.arange(3) * 1e-3, np.array([[0.0], [1.0], [2.0]]))
    >>> check_state_bound(np.arange(3) * 1e-3, np.array([[0.0], [1.0], [2e9]]))
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.SimulationFailure: the run diverged: plant state x_1 left |x| <= 1e+09 at t = 0.002 s (the loop is unstable on this plant; check the controller)
    """
    x = np.asarray(states, dtype=float)
    if x.ndim != 2 or x.size == 0:
        return
    with np.errstate(invalid="ignore"):
        out = ~np.isfinite(x) | (np.abs(x) > bound)
    rows = np.flatnonzero(out.any(axis=1))
    if rows.size:
        i = int(rows[0])
        j = int(np.flatnonzero(out[i])[0])
        name = names[j] if names and j < len(names) else f"x_{j + 1}"
        raise SimulationFailure(f"the run diverged: plant state {name} left |x| <= {bound:g} at "
                                f"t = {float(np.asarray(t)[i]):.6g} s",
                                hint="the loop is unstable on this plant; check the controller")
