"""Input checks of the simulator and the compiled kernel's arguments.

:mod:`~atbmw_tool.simulation.engine` validates its inputs here (the reference grid, the
disturbance, the plant and its units) and turns controllers and plants into the plain
arrays that :mod:`~atbmw_tool.simulation.kernel` takes. No numba here: the kernel module is
imported inside the functions that need its constants.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import AtbmwError, SimulationError, SimulationFailure
from ..models import StateSpaceModel, as_model, check_units
from ..lti.connect import interconnect
from ..lti.systems import LTISystem
from ..lti.discretize import delayed_zoh, zoh
from ..timegrid import check_run_length, grid_step_mismatch

__all__ = ["closed_loop_discrete", "plant_units", "bumpless_start", "StartState",
           "check_discrete_plant"]


@dataclass(frozen=True)
class StartState:
    """Where a simulation starts.

    Attributes
    ----------
    x0 : (n_p,) array or None
        Initial plant state (LTI: zeros; pneumatic: rest at its ``initial_state()``).
    y0 : float or None
        A bumpless start at rest at ``y0`` (output units; LTI plants, not with ``x0``): the
        plant at its rest state there, the controller at
        :func:`~atbmw_tool.synthesis.bumpless.bumpless_state` with the input that holds the
        plant there (``u0``), as ``NAME_init_at(&s, y0, u0)`` of the exported C.
    u0 : float or None
        With ``y0``: the input the controller starts at, by default the plant's holding
        input (what a measurement on the actuator gives).

    Examples
    --------
    >>> StartState(y0=10.0).x0 is None
    True
    """

    x0: object = None
    y0: float | None = None
    u0: float | None = None


# ------------------------------------------------------------------ helpers

def _index(names, name):
    return names.index(name) if name in names else None


def _controller_lti(controller, dt: float | None) -> LTISystem:
    try:
        k = controller.as_lti(dt)
    except AttributeError:
        raise SimulationError(f"{type(controller).__name__} is not a controller (no as_lti)") from None
    if k.input_names[:2] != ("r", "y") or k.output_names[0] != "u":
        raise SimulationError("controller must take inputs (r, y) and give u first")
    return k


def _grid(t, r, dt, *, dt_from: str = "dt"):
    """``(grid, r on it)``: ``t`` must be a uniform grid of step ``dt`` (``dt_from`` names where
    that dt comes from, for the message); a grid that is not is refused, never resampled."""
    t = np.asarray(t, dtype=float).ravel()
    r = np.asarray(r, dtype=float).ravel()
    if t.size != r.size:
        raise SimulationError(f"t and r differ in length ({t.size} and {r.size})", field="reference")
    if t.size < 2:
        raise SimulationError("the reference needs at least two samples", field="reference")
    on_grid = _on_grid(t, r, dt)
    if on_grid is not None:
        return on_grid, r
    if not np.isfinite(t).all():
        raise SimulationError("t contains NaN or Inf", field="reference.t")
    if not np.isfinite(r).all():
        bad = np.flatnonzero(~np.isfinite(r))
        raise SimulationError(f"r contains NaN or Inf (first at t = {t[bad[0]]:.6g} s)",
                              field="reference.r")
    steps = np.diff(t)
    if steps.min() <= 0:
        k = int(np.flatnonzero(steps <= 0)[0])
        raise SimulationError(f"t is not strictly increasing (at sample {k + 1}, t = {t[k + 1]:.6g} s)",
                              field="reference.t")
    if not (np.isfinite(dt) and dt > 0):
        raise SimulationError(f"dt must be a positive sample time, got {dt}", field="dt")
    check_run_length(float(t[-1] - t[0]), dt, field="reference.t")
    why = grid_step_mismatch(t, dt)
    if why is not None:
        raise SimulationError(f"{why}, {dt_from} is {dt:.6g} s", field="reference.t",
                              hint=f"give t on a {dt:.6g} s grid (np.arange(t0, t1 + dt / 2, dt)), or "
                                   "resample r onto it first")
    n = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    grid = t[0] + np.arange(n) * dt
    if t.size == n:
        off = t - grid
        np.abs(off, out=off)
        if off.max() <= 1e-9 * max(1.0, abs(t[-1])):
            return grid, r
    return grid, np.interp(grid, t, r)


def _on_grid(t, r, dt):
    """The grid when ``t`` already lies on it and ``r`` is finite, else None (then
    :func:`_grid`'s full checks run and name what is wrong).

    Three passes over the samples instead of seven: ``t`` within the tolerance of a grid
    of step ``dt > 2 tol`` is finite and strictly increasing, and a finite sum of ``r``
    means every sample is finite (one non-finite sample makes the sum non-finite).
    """
    t0, t1 = float(t[0]), float(t[-1])
    if not (np.isfinite(dt) and dt > 0 and np.isfinite(t0) and np.isfinite(t1) and t1 > t0):
        return None
    tol = 1e-9 * max(1.0, abs(t1))
    try:
        check_run_length(t1 - t0, dt, field="reference.t")
    except AtbmwError:
        return None
    n = int(np.floor((t1 - t0) / dt + 1e-9)) + 1
    if n != t.size or not dt > 2 * tol:
        return None
    grid = t0 + np.arange(n) * dt
    off = t - grid
    np.abs(off, out=off)
    if not off.max() <= tol or not np.isfinite(r.sum()):
        return None
    return grid


def _disturbance(disturbance, t_grid, t_ref):
    if disturbance is None:
        return np.zeros_like(t_grid)
    if callable(disturbance):
        evaluate = getattr(disturbance, "evaluate", None)
        d = np.asarray(evaluate(t_grid) if evaluate else disturbance(t_grid), dtype=float)
        d = np.broadcast_to(d, t_grid.shape).astype(float)
    else:
        d = np.asarray(disturbance, dtype=float).ravel()
        if d.size == t_grid.size:
            pass
        elif d.size == np.asarray(t_ref).size:
            d = np.interp(t_grid, np.asarray(t_ref, dtype=float).ravel(), d)
        else:
            raise SimulationError(f"disturbance has {d.size} samples, the reference {np.size(t_ref)}",
                                  field="disturbance")
    bad = np.flatnonzero(~np.isfinite(d))
    if bad.size:
        raise SimulationError(f"disturbance is NaN or Inf at t = {t_grid[bad[0]]:.6g} s",
                              field="disturbance")
    return d


def _is_lti(plant) -> bool:
    return isinstance(plant, StateSpaceModel)


def _has_friction(plant) -> bool:
    """An LTI model with friction at its input (simulated by RK4, not by its ZOH)."""
    return isinstance(plant, StateSpaceModel) and plant.friction is not None


def friction_substeps_at(plant, h: float) -> int:
    """RK4 sub-steps per step ``h`` of a friction plant (:func:`~atbmw_tool.friction.friction_substeps`)."""
    from ..friction import friction_substeps

    return friction_substeps(plant.A, plant.B, plant.C, plant.friction, h)


def _check_plant(plant, batch: bool = False):
    """The plant, checked: a python-control system is converted (:func:`~atbmw_tool.models.as_model`).

    An input delay is simulated exactly (:func:`sampled_lti_plant`) by :func:`simulate`, with
    friction by the kernel's delayed input (``Settings.input_lag``); a delayed plant in a batch
    is refused. A discrete plant is stepped as is (:func:`check_discrete_plant` checks its
    ``dt`` against the run's); one in a batch, or one with friction, is refused.
    """
    plant = as_model(plant, field="plant")
    if _is_lti(plant):
        if plant.dt is not None and batch:
            raise SimulationError(f"simulate_batch takes continuous-time plants; this one is "
                                  f"discrete (dt = {plant.dt:g} s)", field="dt",
                                  hint="simulate the discrete plant with simulate()")
        if plant.dt is not None and plant.friction is not None:
            raise SimulationError("friction needs a continuous-time plant; this one is discrete "
                                  f"(dt = {plant.dt:g} s)", field="dt",
                                  hint="give the continuous plant with its friction")
        if not plant.is_siso:
            raise SimulationError("the plant must be SISO", field="B")
        if np.any(plant.D):
            raise SimulationError("the plant must be strictly proper (D = 0)", field="D")
        if plant.delay and batch:
            raise SimulationError(f"simulate_batch cannot hold the plant's input delay of "
                                  f"{plant.delay:g} s exactly", field="delay",
                                  hint="simulate the delayed plant with simulate()")
    elif not all(hasattr(plant, a) for a in ("step", "output", "initial_state")):
        raise SimulationError(f"{type(plant).__name__} is not a plant")
    return plant


def check_discrete_plant(plant, dt: float, mode: str = "discrete") -> None:
    """A discrete LTI plant is stepped as is, so only by a sampled run at its own ``dt``.

    Nothing to check for a continuous plant or a nonlinear one. A discrete plant in
    ``mode="continuous"``, or sampled at another ``dt`` than the run's, is refused in one
    line (:class:`~atbmw_tool.errors.SimulationError`, field ``dt``).

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> plant = StateSpaceModel(A=[[0.9]], B=[[0.1]], C=[[1.0]], dt=2e-3)
    >>> check_discrete_plant(plant, 2e-3)
    >>> check_discrete_plant(plant, 1e-3)
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.SimulationError: dt: the plant is discrete at dt = 0.002 s, the run samples at dt = 0.001 s (run at the plant's dt (--dt 0.002), or give the continuous plant)
    """
    if not (_is_lti(plant) and plant.dt is not None):
        return
    if mode != "discrete":
        raise SimulationError(f"the continuous mode needs a continuous-time plant; this one is "
                              f"discrete (dt = {plant.dt:g} s)", field="dt",
                              hint="simulate the sampled loop (mode discrete), or give the "
                                   "continuous plant")
    if abs(float(plant.dt) - float(dt)) > 1e-12 * float(dt):
        raise SimulationError(f"the plant is discrete at dt = {plant.dt:g} s, the run samples at "
                              f"dt = {dt:g} s", field="dt",
                              hint=f"run at the plant's dt (--dt {plant.dt:g}), or give the "
                                   "continuous plant")


def _offsets(controller, plant) -> tuple[float, float, float, float]:
    """``(u_c0, y_c0, u_p0, y_p0)``: operating points of the controller's nominal model and of
    an LTI plant (a linearization maps ``u - u0`` to ``y - y0``); zeros otherwise."""
    nom = getattr(controller, "nominal_model", None)
    u_c0, y_c0 = (nom.u0, nom.y0) if nom is not None else (0.0, 0.0)
    u_p0, y_p0 = (plant.u0, plant.y0) if _is_lti(plant) else (0.0, 0.0)
    return u_c0, y_c0, u_p0, y_p0


def plant_units(plant) -> tuple[str, str]:
    """(input unit, output unit) of an LTI model or a nonlinear plant."""
    if _is_lti(plant):
        return plant.input.unit, plant.output.unit
    return plant.input_unit, plant.output_unit


def check_nominal_units(nominal, plant, *, error=SimulationError, plant_name: str | None = None,
                        nominal_name: str = "the controller's nominal model",
                        controller_name: str | None = None, source=None):
    """The plant's (input, output) units must be those of the controller's nominal model.

    ``nominal`` is a model or a model spec (anything with ``input.unit`` and ``output.unit``),
    or None (nothing to check). Simulate's side of :func:`atbmw_tool.models.check_units`, the
    one unit check; ``plant_name`` is the file the hint names as the one to convert.
    """
    check_units(nominal, plant_units(plant), error=error, nominal_name=nominal_name,
                plant_name=plant_name, controller_name=controller_name, source=source)


def _check_units(controller, plant):
    check_nominal_units(getattr(controller, "nominal_model", None), plant)


# ------------------------------------------------------------------ linear fast path

def closed_loop_discrete(k: LTISystem, Ad, Bd, Cp) -> LTISystem:
    """Discrete closed loop of controller ``k`` and ZOH plant ``(Ad, Bd, Cp)``.

    Inputs ``(r, d, n)`` (reference, input disturbance, measurement noise); outputs
    ``(y, y_meas, <controller outputs>)``; states ``[x_plant; x_controller]``.
    """
    n_p, q = Ad.shape[0], k.C.shape[0]
    adder = (np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), np.ones((1, 2)))
    k_out = ("u",) + tuple(f"_k{j}" for j in range(1, q))
    A, B, C, D = interconnect(
        [((Ad, Bd, Cp, np.zeros((1, 1))), ("u_p",), ("y",)),
         (adder, ("u", "d"), ("u_p",)),  # the input disturbance adds to u
         (adder, ("y", "n"), ("y_meas",)),  # the measurement noise adds to y
         ((k.A, k.B[:, :2], k.C, k.D[:, :2]), ("r", "y_meas"), k_out)],
        inputs=("r", "d", "n"), outputs=("y", "y_meas") + k_out)
    states = tuple(f"x_{i + 1}" for i in range(n_p)) + k.state_names
    return LTISystem(A, B, C, D, k.dt, ("r", "d", "n"), ("y", "y_meas") + k.output_names, states)


# ------------------------------------------------------------------ kernel arguments

def _kernel_array(a) -> np.ndarray:
    """A writable C-contiguous float64 copy: numba compiles one kernel per array type, and a
    read-only view (a frozen model's matrix) is another type than a fresh array."""
    return np.array(a, dtype=float, order="C")


def _controller_arrays(k: LTISystem, offsets=(0.0, 0.0), xi0=None):
    """``(Controller, i_uc, i_de)``: the kernel's controller (``Bk``'s columns r, y, aw;
    ``offsets``: its ``(u0, y0)``; ``xi0``: its initial state, zeros by default) and the
    rows of u_c and d_e_hat in its outputs (-1: absent)."""
    from .kernel_inputs import Controller

    iaw = _index(k.input_names, "aw")
    n_k = k.A.shape[0]
    Bk = np.zeros((n_k, 3))
    Bk[:, :2] = k.B[:, :2]
    if iaw is not None:
        Bk[:, 2] = k.B[:, iaw]
    z0 = np.zeros(n_k) if xi0 is None else _kernel_array(xi0)
    ctrl = Controller(_kernel_array(k.A), Bk, _kernel_array(k.C), _kernel_array(k.D[:, :2]),
                      np.zeros((k.C.shape[0], 0)), z0, iaw is not None, float(offsets[0]),
                      float(offsets[1]))
    i_uc, i_de = _index(k.output_names, "u_c"), _index(k.output_names, "d_e_hat")
    return ctrl, -1 if i_uc is None else i_uc, -1 if i_de is None else i_de


def _require_finite_step(Ad, Bd, plant: StateSpaceModel, dt: float) -> None:
    """The one-sample transition must be finite, or the run blows up at the first step."""
    if np.all(np.isfinite(Ad)) and np.all(np.isfinite(Bd)):
        return
    growth = float(np.max(np.linalg.eigvals(plant.A).real)) if np.isfinite(plant.A).all() else np.inf
    raise SimulationFailure(f"simulation blew up: non-finite state at t = {dt:.6g} s (the one-sample "
                          f"transition overflows; the plant has a pole with real part {growth:.3g} "
                          "rad/s)", field="A", hint="check the plant's A matrix and its units")


def _zoh_checked(plant: StateSpaceModel, A, B, h: float):
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below
        Ad, Bd = zoh(A, B, h)
    _require_finite_step(Ad, Bd, plant, h)
    return Ad, Bd


def sampled_lti_plant(plant: StateSpaceModel, h: float, x0=None):
    """``(Ad, Bd, Cd, z0)``: the LTI plant as the simulation steps it at ``h``, exactly.

    A discrete plant (sampled at ``h``) is its own ``(A, B, C)``. Without an input delay:
    the ZOH ``(exp(A h), int exp(A s) ds B, C)``. With one: the
    modified z-transform of :func:`atbmw_tool.lti.discretize.delayed_zoh`, states
    ``[x; u[k-1], ..., u[k-q]]`` (the plant's first, then the delay line). ``z0`` starts
    the plant at ``x0`` (zeros by default); the delay line holds the input that holds
    ``x0`` at rest when ``x0`` is an equilibrium (a start at rest has been held there),
    zeros otherwise.

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> plant = StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]], delay=0.0035)
    >>> Ad, Bd, Cd, z0 = sampled_lti_plant(plant, 1e-3)
    >>> Ad.shape, z0.tolist()
    ((5, 5), [0.0, 0.0, 0.0, 0.0, 0.0])
    """
    n_p = plant.n_states
    x = np.zeros(n_p) if x0 is None else np.asarray(x0, dtype=float).ravel()
    if plant.dt is not None:  # already sampled: its own matrices, at its own dt only
        check_discrete_plant(plant, h)
        return plant.A, plant.B, plant.C, _kernel_array(x)
    if not plant.delay:
        Ad, Bd = _zoh_checked(plant, plant.A, plant.B, h)
        return Ad, Bd, plant.C, _kernel_array(x)
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below
        Ad, Bd, Cd, _ = delayed_zoh(plant.A, plant.B, plant.C, plant.D, h, plant.delay)
    _require_finite_step(Ad, Bd, plant, h)
    z0 = np.zeros(Ad.shape[0])
    z0[:n_p] = x
    if x.any():
        u, *_ = np.linalg.lstsq(plant.B, -plant.A @ x, rcond=None)
        if np.allclose(plant.A @ x + plant.B @ u, 0.0, atol=1e-9 * np.abs(plant.A @ x).max()):
            z0[n_p:] = u[0]
    return Ad, Bd, Cd, z0


def _plant_arrays(plant, h: float, x0, offsets=(0.0, 0.0)):
    """The kernel's :class:`~.kernel_inputs.Plant` of an LTI plant at ``h``, a friction plant
    (its continuous ``A``, ``B``, ``C A`` and friction) or the pneumatic cylinder
    (``offsets``: the plant's ``(u0, y0)``)."""
    from .kernel_inputs import FRICTION, LTI, PNEUMATIC, Plant

    u0, y0 = float(offsets[0]), float(offsets[1])
    if _has_friction(plant):
        from ..friction import velocity_row

        n_p = plant.n_states
        if not (np.isfinite(plant.A).all() and np.isfinite(plant.B).all()):
            raise SimulationError("the plant's A and B must be finite", field="A")
        z0 = np.zeros(n_p) if x0 is None else _kernel_array(np.ravel(x0))
        G = np.zeros((n_p, 3))
        G[:, 0] = plant.friction.column(plant.A, plant.B)
        return Plant(FRICTION, _kernel_array(plant.A), _kernel_array(plant.B[:, 0]),
                     _kernel_array(plant.C[0]), G,
                     _kernel_array(velocity_row(plant.A, plant.C)),
                     _kernel_array(plant.friction.kernel_parameters()), np.zeros(20), z0, u0, y0)
    if _is_lti(plant):
        Ad, Bd, Cd, z0 = sampled_lti_plant(plant, h, x0)
        n = Ad.shape[0]
        return Plant(LTI, _kernel_array(Ad), _kernel_array(Bd[:, 0]), _kernel_array(Cd[0]),
                     np.zeros((n, 3)), np.zeros(n), np.zeros(8), np.zeros(20), z0, u0, y0)
    if not hasattr(plant, "kernel_parameters"):
        raise SimulationError(f"{type(plant).__name__} has no compiled model: the simulator takes "
                              "LTI plants (StateSpaceModel) and the pneumatic cylinder", field="kind")
    z0 = plant.initial_state() if x0 is None else np.asarray(x0, dtype=float).ravel()
    return Plant(PNEUMATIC, np.zeros((4, 4)), np.zeros(4), np.zeros(4), np.zeros((4, 3)),
                 np.zeros(4), np.zeros(8), _kernel_array(plant.kernel_parameters()),
                 z0.astype(float).copy(), u0, y0)


def friction_info(plant, dt: float, opts) -> dict:
    """``{friction, friction_substeps}`` of a run on a friction plant (``{}`` otherwise)."""
    if not _has_friction(plant):
        return {}
    h = dt / (int(opts.substeps) if opts.mode == "continuous" else 1)
    return {"friction": plant.friction.as_dict(), "friction_substeps": friction_substeps_at(plant, h)}


def friction_batch_arrays(plants, dt: float, A, B, C):
    """Fill ``A``, ``B``, ``C`` (padded stacks) with the plants' continuous matrices; return
    ``((C A (b, n), P (b, 8)), substeps)`` for the batch kernel's friction branch.

    A plant without friction gets ``F = 0`` (integrated by the same RK4); the sub-steps are
    the largest any plant needs at ``dt``.
    """
    from ..friction import Friction, velocity_row

    CV = np.zeros(B.shape)
    P = np.tile(Friction().kernel_parameters(), (B.shape[0], 1))
    sub = 1
    for j, p in enumerate(plants):
        A[j], B[j], C[j] = p.A, p.B[:, 0], p.C[0]
        CV[j] = velocity_row(p.A, p.C)
        if p.friction is not None:
            if p.friction.drive_state is not None:
                raise SimulationError("simulate_batch holds friction at the input only; this "
                                      "plant's acts past its drive (friction.drive_state)",
                                      field="friction.drive_state",
                                      hint="simulate it with simulate()")
            P[j] = p.friction.kernel_parameters()
            sub = max(sub, friction_substeps_at(p, dt))
    return (CV, P), sub


def _check_x0(x0, n: int):
    if x0 is None:
        return None
    x0 = np.asarray(x0, dtype=float).ravel()
    if x0.size != n or not np.isfinite(x0).all():
        raise SimulationError(f"x0 must be {n} finite numbers (the plant's states), got {x0.size}",
                              field="x0")
    return x0


def _rest_form(plant):
    """The plant whose ``A x + B u = 0`` is its rest: itself, or for a discrete plant (rest
    at ``x = A x + B u``) the same with ``A - I``."""
    if plant.dt is None:
        return plant
    from types import SimpleNamespace

    return SimpleNamespace(A=plant.A - np.eye(plant.n_states), B=plant.B, C=plant.C,
                           y0=plant.y0, u0=plant.u0)


def bumpless_start(controller, plant, y0, u0, x0, u_limits):
    """``(x0, xi0, y0, u0)`` of a start at rest at ``y0`` (see ``simulate``)."""
    from ..synthesis.bumpless import bumpless_state, rest_state

    if y0 is None:
        raise SimulationError("u0 needs y0 (the position the run starts at rest at)", field="u0")
    if x0 is not None:
        raise SimulationError("give x0 or y0, not both", field="y0")
    if not _is_lti(plant):
        raise SimulationError("a start at rest at y0 needs an LTI plant (the pneumatic cylinder "
                              "starts at its spec's rest position)", field="y0")
    try:
        x_p, u_hold = rest_state(_rest_form(plant.linear_part), y0)
        if plant.friction is not None:  # at rest F(0) = offset: the input holds that too
            u_hold += plant.friction.offset
        u_start = u_hold if u0 is None else u0
        xi0 = bumpless_state(controller, y0, u_start)
    except AtbmwError as exc:
        raise SimulationError(exc.message, field=exc.field, hint=exc.hint) from None
    if u_limits is not None and not (u_limits[0] <= u_start <= u_limits[1]):
        import warnings

        from ..errors import AtbmwWarning

        warnings.warn(f"the input that holds the plant at y0 = {y0:g}, {u_start:.4g}, is beyond "
                      f"the u limits [{u_limits[0]:g}, {u_limits[1]:g}]: the start cannot be at "
                      "rest", AtbmwWarning, stacklevel=3)
    return x_p, xi0, float(y0), float(u_start)


def _exact_continuous(controller, plant, dt: float, start, offsets):
    """``(k, Controller, Plant, (i_uc, i_de))``: the continuous closed loop discretized
    exactly, as the kernel's CLOSED_LOOP plant (``start``: ``(x0, xi0)``, either None;
    ``offsets``: ``(u_c0, y_c0, u_p0, y_p0)``). A plant with an input delay is refused: a
    dead time is no finite state."""
    from .kernel_inputs import CLOSED_LOOP, Controller, Plant

    if plant.delay:
        raise SimulationError(f"the continuous mode cannot hold the plant's input delay of "
                              f"{plant.delay:g} s exactly", field="delay",
                              hint="simulate the sampled loop (mode discrete), where it is exact")

    k = _controller_lti(controller, None)
    clc = closed_loop_discrete(k, plant.A, plant.B, plant.C)  # continuous: same algebra
    Ad, Bd = _zoh_checked(plant, clc.A, clc.B, dt)
    n_p, n_k, n_o = plant.n_states, k.A.shape[0], k.C.shape[0]
    x0, xi0 = start
    u_c0, y_c0, u_p0, y_p0 = (float(v) for v in offsets)
    z0 = np.zeros(n_p + n_k)
    if x0 is not None:
        z0[:n_p] = x0
    if xi0 is not None:
        z0[n_p:] = xi0
    k_arrays, i_uc, i_de = _controller_arrays(k)
    Cx = np.hstack([np.zeros((n_o, n_p)), k.C])
    ctrl = Controller(np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((n_o, 0)), k_arrays.D,
                      _kernel_array(Cx), np.zeros(0), False, u_c0, y_c0)
    n = Ad.shape[0]
    loop = Plant(CLOSED_LOOP, _kernel_array(Ad), np.zeros(n), _kernel_array(clc.C[0]),
                 _kernel_array(Bd), np.zeros(n), np.zeros(8), np.zeros(20), z0, u_p0, y_p0)
    return k, ctrl, loop, (i_uc, i_de)


def _xhat_cols(k: LTISystem):
    return [i for i, s in enumerate(k.state_names) if s.startswith("x_hat_")]


def _sample_time(controller, dt) -> tuple[float, str]:
    """``(dt, where it comes from)``: the given one, else the controller's (every controller
    records the sample time it runs at)."""
    if dt is not None:
        return dt, "dt"
    own = getattr(controller, "dt", None)
    if own is None:
        raise SimulationError(f"{type(controller).__name__} records no sample time", field="dt",
                              hint="give dt=")
    return float(own), "the controller's dt"


def _raise_on_status(status, y, u, dt: float) -> None:
    from . import kernel

    code, i = int(status[0]), int(status[1])
    if code == kernel.OK:
        return
    if code == kernel.PLANT_NON_FINITE:
        raise SimulationFailure("the pneumatic cylinder integration blew up (non-finite state) at "
                                f"t = {i * dt:.6g} s", field="dt", hint="use a smaller dt or more substeps")
    seen = np.flatnonzero(~np.isfinite(y[: i + 1]) | ~np.isfinite(u[: i + 1]))
    when = (seen[0] if seen.size else i) * dt
    raise SimulationFailure(f"simulation blew up: non-finite state at t = {when:.6g} s",
                            hint="the loop is unstable on this plant; check the controller")
