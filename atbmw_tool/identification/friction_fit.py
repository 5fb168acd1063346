"""Output-error identification of a structured model with friction at its input.

Model (:mod:`atbmw_tool.friction`; the structure of :mod:`.structures`)::

    x' = A(p) x + B(p) (u - F(C A x)),   y = C x + e,
    F(v) = F_c tanh(v / v_s) [+ Stribeck] + F_v v + F_0

Open loop, ``u`` is the logged input. In a known loop (:class:`.known_loop.KnownLoop`) the
record is closed-loop: the simulation runs the loop from the logged reference ``r`` to
``y``, and the logged input only checks the simulated one.

Criterion: output error (simulation focus), ``V = mean(e^2)`` with ``e = y - y_sim(theta)``,
``theta = [p_free, friction terms, x0]``. A friction plant has no closed-form
sensitivities (the linear ones through ``lfilter`` do not carry over), so the Jacobian is
**central finite differences of the compiled simulation** (:func:`kernel.closed_loop`, the
simulator's own FRICTION plant; ``2 d`` runs per Jacobian), and the optimiser is
:func:`scipy.optimize.least_squares` (``trf``, with ``F_c, F_v, F_s >= 0`` as bounds). The
covariance is Gauss-Newton's ``sigma^2 (J^T J)^-1``, ``sigma^2 = sum e^2 / (N - d)``.

Starts: the linear prediction-error fit (:func:`.pem.identify`) of the same structure; the
Coulomb level from a short scan of the loss; viscous friction, when estimated, takes over
the linear damping (``a22`` is held at 0 unless fixed). The RK4 sub-steps are fixed for a
start (the rule of :func:`~atbmw_tool.friction.friction_substeps` with a margin), so the
loss is a smooth function of ``theta``, and checked at the end.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import least_squares

from ..errors import DataError
from ..linalg import single_blas_thread
from ..friction import Friction, friction_substeps, velocity_row
from ..models import Signal, StateSpaceModel
from . import diagnostics as dg
from .known_loop import KnownLoop, default_smoothing
from ..lti.discretize import delay_split
from .pem import IdentResult, _params_dict, _statistics
from .structures import make_structure

__all__ = ["FrictionIdentResult", "FrictionFitOptions", "identify_friction", "simulate_record", "JACOBIAN"]

#: How the Jacobian is computed (recorded in the identification block).
JACOBIAN = "central finite differences of the compiled simulation (kernel FRICTION plant)"
#: Relative finite-difference step (of max(|theta_i|, its scale)).
_FD_STEP = 1e-6
#: Sub-steps held during a start: the rule's count at the start times this margin.
_SUBSTEP_MARGIN = 1.5
#: Relative cost change that ends a fit whose delay is estimated (least_squares' ``ftol``).
_DELAY_FTOL = 1e-6
#: Coulomb levels scanned for a start, as fractions of the input's RMS.
_COULOMB_SCAN = (0.02, 0.05, 0.1, 0.2, 0.35)


@dataclass(frozen=True, eq=False)
class FrictionIdentResult(IdentResult):
    """:class:`~atbmw_tool.identification.pem.IdentResult` of a fit with friction.

    Additional attributes
    ---------------------
    friction : Friction
        The estimated law (also ``model.friction``), in input units.
    substeps : int
        RK4 sub-steps per sample of the fit's simulation.
    jacobian : str
    loop : dict or None
        The known loop (``KnownLoop.as_dict()``).
    input_check : dict or None
        In a known loop: the simulated input against the logged one (relative error, %).
    physical : dict or None
        ``M, Fv, Fc, offset`` and their std, with ``gtau``.
    """

    friction: Friction | None = None
    substeps: int = 1
    jacobian: str = JACOBIAN
    loop: dict | None = None
    input_check: dict | None = None
    physical: dict | None = None

    def term_value(self, term: str) -> float:
        """The estimate of a friction term (``stribeck`` is the static level ``F_s``) or of the
        ``delay`` fitted with them."""
        if term == "delay":
            return float(self.model.delay)
        return float(getattr(self.friction, "static" if term == "stribeck" else term) or 0.0)


def friction_placements(st) -> tuple:
    """Where a structure's friction may act (``Friction.drive_state``): at the input in every
    structure, and in the lag structure also on the drive's output (state 2), where a screw's
    friction acts, past the drive's lag. The fit tries each in turn until one passes its
    residual tests, and keeps the least error of those it tried."""
    return (None, 2) if st.name == "lag" else (None,)


class _Simulator:
    """The record's simulation at a parameter vector, through the compiled kernel."""

    def __init__(self, st, dt: float, drive: np.ndarray, loop: KnownLoop | None, *, v_s: float,
                 v_st: float | None, d: np.ndarray | None = None):
        from ..simulation.loop_inputs import _controller_arrays

        self.st, self.dt, self.drive, self.v_s, self.v_st = st, dt, drive, v_s, v_st
        N, n = drive.size, st.order
        from ..simulation.kernel_inputs import Controller, Logs, Signals

        if loop is None:  # u = r: the logged input drives the plant
            self.ctrl = Controller(np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((1, 0)),
                                   np.array([[1.0, 0.0]]), np.zeros((1, 0)), np.zeros(0), False,
                                   0.0, 0.0)
            self.limits = (-np.inf, np.inf)
        else:  # the loop's record runs without its anti-windup input
            self.ctrl = _controller_arrays(loop.as_lti(dt))[0]._replace(use_aw=False)
            self.limits = loop.u_limits or (-np.inf, np.inf)
        d = np.zeros(N) if d is None else d
        self.signals = Signals(drive, d, np.zeros(N), np.zeros(0), 0, N)
        self.logs = Logs(*(np.empty(N) for _ in range(5)), np.empty((N, 0)), np.empty((N, n)),
                         np.zeros(0, dtype=np.int64), -1, -1)
        self.sub = 1
        self.drive_state = None  # where the friction acts (set per start)
        self.runs = 0

    def plant(self, p, fvals: dict):
        A, B, C = self.st.matrices(p)
        law = Friction(coulomb=max(fvals.get("coulomb", 0.0), 0.0),
                       viscous=max(fvals.get("viscous", 0.0), 0.0), offset=fvals.get("offset", 0.0),
                       smoothing=self.v_s,
                       static=None if self.v_st is None else max(fvals.get("stribeck", 0.0), 0.0),
                       stribeck_velocity=self.v_st, drive_state=self.drive_state)
        return A, B, C, law

    def run(self, p, fvals: dict, x0) -> tuple[np.ndarray, np.ndarray]:
        """``(y, u)`` simulated (``y`` non-finite where the run blew up); ``fvals["delay"]``
        (s) is the plant's input dead time (the kernel's ``Settings.input_lag``)."""
        from ..simulation import kernel

        A, B, C, law = self.plant(p, fvals)
        lag, frac = delay_split(float(fvals.get("delay", 0.0)), self.dt)
        n = self.st.order
        y0 = float(C[0] @ x0)
        xi0 = np.full(self.ctrl.A.shape[0], y0)  # the PD memory starts at the output
        ctrl = self.ctrl._replace(xi0=xi0)
        G = np.zeros((n, 3))
        G[:, 0] = law.column(A, B)
        plant = kernel.Plant(kernel.FRICTION, np.array(A, dtype=float, order="C"),
                             np.array(B[:, 0], dtype=float), np.array(C[0], dtype=float),
                             G, np.array(velocity_row(A, C), dtype=float),
                             np.array(law.kernel_parameters(), dtype=float), np.zeros(20),
                             np.array(x0, dtype=float), 0.0, 0.0)
        settings = kernel.Settings(float(self.limits[0]), float(self.limits[1]), 0.0, float(self.dt),
                                   1, int(self.sub), 1000, np.inf, lag, frac / self.dt)
        status = np.zeros(2, dtype=np.int64)
        with np.errstate(all="ignore"):
            kernel.closed_loop(ctrl, plant, self.signals, settings, self.logs, status)
        self.runs += 1
        y, u = self.logs.y.copy(), self.logs.u.copy()
        if status[0] != kernel.OK:
            y[int(status[1]):] = np.nan
        return y, u

    def substeps_at(self, p, fvals: dict) -> int:
        A, B, C, law = self.plant(p, fvals)
        return friction_substeps(A, B, C, law, self.dt)


@dataclass(frozen=True)
class _Layout:
    """Where each part of ``theta`` sits: free structure parameters, friction terms (and
    ``delay`` when it is estimated), x0; ``delay`` is the held dead time otherwise."""

    free: np.ndarray
    terms: tuple
    n_x0: int
    p_fixed: np.ndarray
    delay: float = 0.0

    def split(self, theta):
        k = self.free.size
        p = self.p_fixed.copy()
        p[self.free] = theta[:k]
        fvals = {"delay": self.delay, **dict(zip(self.terms, theta[k:k + len(self.terms)]))}
        return p, fvals, theta[k + len(self.terms):]

    def names(self, st) -> tuple:
        return (tuple(st.param_names[i] for i in self.free) + self.terms
                + tuple(f"x0_{i + 1}" for i in range(self.n_x0)))


def simulate_record(model: StateSpaceModel, t, drive, *, loop: KnownLoop | None = None,
                    x0=None, disturbance=None) -> tuple[np.ndarray, np.ndarray]:
    """Simulate a record of ``model`` (with its friction) as the fit does: ``(y, u)``.

    Parameters
    ----------
    model : StateSpaceModel
        With or without friction (its linear structure as it is).
    t : (N,) array
    drive : (N,) array
        The input (open loop) or the loop's reference (with ``loop``).
    loop : KnownLoop, optional
    x0 : (n,) array, optional
    disturbance : (N,) array, optional
        Added at the input (input units), e.g. a force over the drive gain.
    """
    from ..simulation.engine import SimulationOptions, StartState, simulate

    class _OpenLoop:  # u = r
        dt = float(t[1] - t[0])

        def as_lti(self, dt):
            from ..lti.systems import LTISystem

            return LTISystem(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)),
                             np.array([[1.0, 0.0]]), dt, ("r", "y"), ("u",), ())

    ctrl = loop if loop is not None else _OpenLoop()
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an open-loop integrator is not asymptotically stable
        run = simulate(ctrl, model, t, drive, disturbance=disturbance,
                       options=SimulationOptions(u_limits=None if loop is None else loop.u_limits),
                       start=StartState(x0=x0))
    return run.y, run.u


# ----------------------------------------------------------------------------------------------

def _linear_start(t, u, y, st, opts):
    """The linear prediction-error fit of the structure (and of the delay, when it is
    estimated): the start of the friction fit."""
    from ..options import IdentifyOptions
    from .pem import identify

    fit = IdentifyOptions(structure=st.name, order=st.order, fix=dict(opts.fix or {}),
                          delay=opts.delay)
    import warnings

    with warnings.catch_warnings():  # the start's own soft problems are not the fit's
        warnings.simplefilter("ignore")
        res = identify(t, u, y, fit, input=opts.input, output=opts.output)
    if not np.all(np.isfinite(list(res.parameters.values()))):
        raise DataError("the linear start of the friction fit failed: " + res.message,
                        field="--friction", hint="check the log, --fix and --structure first")
    return np.array([res.parameters[n] for n in st.param_names]), res


def _layout(st, fix: dict, terms: tuple, p_lin: np.ndarray, delay: float) -> _Layout:
    p = p_lin.copy()
    held = dict(fix)
    if "viscous" in terms and "a22" in st.param_names and "a22" not in held:
        held["a22"] = 0.0  # the viscous term takes over the linear damping
    for k, v in held.items():
        p[st.param_names.index(k)] = float(v)
    free = np.array([i for i, n in enumerate(st.param_names) if n not in held], dtype=int)
    return _Layout(free=free, terms=tuple(terms), n_x0=st.order, p_fixed=p, delay=delay)


def _start_terms(terms, p_lin, st, u, delay: float) -> list[dict]:
    """Friction starts: a scan of Coulomb levels (viscous from the linear damping, the delay
    from the linear fit)."""
    base = {"viscous": 0.0, "offset": 0.0, "stribeck": 0.0, "delay": delay}
    if "viscous" in terms and "a22" in st.param_names and "b2" in st.param_names:
        a22, b2 = p_lin[st.param_names.index("a22")], p_lin[st.param_names.index("b2")]
        base["viscous"] = max(0.0, -0.5 * a22 / b2) if b2 else 0.0
    rms = float(np.sqrt(np.mean(np.asarray(u) ** 2)))
    scan = _COULOMB_SCAN if "coulomb" in terms else (0.0,)
    out = []
    for f in scan:
        s = dict(base, coulomb=f * rms)
        s["stribeck"] = s["coulomb"]
        out.append({k: s[k] for k in terms})
    return out


def _white(sim: _Simulator, lay: _Layout, res, record: tuple) -> bool:
    """Whether a fit's simulation error passes the residual tests: then the place its friction
    acts describes the record, and the other place need not be tried."""
    u, y = record
    ys, _ = sim.run(*lay.split(res.x))
    e = y - ys
    return bool(np.all(np.isfinite(e)) and dg.residual_tests(e, u).passed)


def _best_start(sim: _Simulator, lay: _Layout, y, thetas: list) -> np.ndarray:
    """The start of least output error (each simulated once); sets the simulator's sub-steps
    to the rule's count at it, with a margin."""
    best = None
    for theta0 in thetas:
        sim.sub = max(1, int(np.ceil(_SUBSTEP_MARGIN * sim.substeps_at(*lay.split(theta0)[:2]))))
        p, fv, xx = lay.split(theta0)
        ys, _ = sim.run(p, fv, xx)
        loss = float(np.mean((ys - y) ** 2)) if np.all(np.isfinite(ys)) else np.inf
        if best is None or loss < best[0]:
            best = (loss, theta0, sim.sub)
    _, theta0, sim.sub = best
    return theta0


def _refine(sim: _Simulator, lay: _Layout, theta0, y, bounds, max_nfev):
    """The fit from ``theta0``; refitted at the rule's sub-steps if it moved to a stiffer plant."""
    res, scale = _fit_start(sim, lay, theta0, y, bounds, max_nfev)
    need = sim.substeps_at(*lay.split(res.x)[:2])
    if need > sim.sub:
        sim.sub = int(np.ceil(_SUBSTEP_MARGIN * need))
        res, scale = _fit_start(sim, lay, res.x, y, bounds, max_nfev)
    return res, scale


def _swapped_lags(p: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lag structure's other realization of the same linear part, its two lags swapped.

    The transfer function is symmetric in them, so the linear fit cannot tell the drive's lag
    from the mechanics'; the friction, which acts between them, can: both are friction starts.
    ``k2`` keeps the numerator ``-k2 a33``; ``x3`` keeps the velocity's rate at the start.
    """
    a22, k2, a33 = p
    k2s = k2 * a33 / a22
    x = np.array(x0, dtype=float)
    x[2] = (a22 * x[1] + k2 * x[2] - a33 * x[1]) / k2s
    return np.array([a33, k2s, a22]), x


def _fit_start(sim: _Simulator, lay: _Layout, theta0, y, bounds, max_nfev):
    """One ``least_squares`` run (central differences of the compiled simulation)."""
    scale = np.std(y) + 1e-300

    def fun(theta):
        p, fvals, x0 = lay.split(theta)
        ys, _ = sim.run(p, fvals, x0)
        e = (ys - y) / scale
        return np.where(np.isfinite(e), e, 1e6)

    # a fitted delay's loss has a kink at whole samples (where the held input's switch crosses
    # a sample instant), at which the gradient tests cannot be met: stop on the cost instead
    tol = _DELAY_FTOL if "delay" in lay.terms else 1e-8
    res = least_squares(fun, theta0, jac="3-point", bounds=bounds, method="trf", x_scale="jac",
                        diff_step=_FD_STEP ** 0.5, max_nfev=max_nfev, ftol=tol)
    return res, scale


@dataclass(frozen=True)
class FrictionFitOptions:
    """The options of :func:`identify_friction`.

    Attributes
    ----------
    terms : tuple of str
        Friction terms to estimate: ``coulomb``, ``viscous``, ``offset``, ``stribeck``.
    stribeck_velocity : float or None
        ``v_st`` (needed with ``stribeck``; the static level is estimated).
    structure : {"companion", "free"}
    order : int
        States of the ``free`` structure.
    fix : dict or None
        Structure parameters held, e.g. ``{"a21": 0, "b1": 0}``.
    smoothing : float or None
        ``v_s`` of the smooth sign (output units per s); default
        :func:`.known_loop.default_smoothing`.
    gtau : float or None
        Force per input unit: adds the physical parameters ``M, Fv, Fc, offset``.
    max_nfev : int
        Residual evaluations per start (each is ``2 d + 1`` simulations).
    input, output : Signal
        Names and units of the input and the output (the model's signals).
    delay : float or "auto"
        The input dead time (s), held; ``"auto"`` estimates it (the linear fit's delay search
        gives the start, then it is fitted with the other parameters).
    """

    terms: tuple = ("coulomb",)
    stribeck_velocity: float | None = None
    structure: str = "companion"
    order: int = 2
    fix: dict | None = None
    smoothing: float | None = None
    gtau: float | None = None
    max_nfev: int = 60
    input: Signal = Signal("u", "V")
    output: Signal = Signal("y", "mm")
    delay: float | str = 0.0

    def __post_init__(self):
        from ..options import check_delay

        object.__setattr__(self, "delay", check_delay(self.delay))


@single_blas_thread
def identify_friction(t, u, y, *, options: FrictionFitOptions = FrictionFitOptions(),
                      loop: KnownLoop | None = None, reference=None,
                      validation: tuple | None = None) -> FrictionIdentResult:
    """Output-error fit of a structured model with friction at its input (module docstring).

    The public :func:`atbmw_tool.api.identify_friction` takes the options as keywords.

    Parameters
    ----------
    t, u, y : (N,) arrays
        The record: time [s], logged input, output.
    options : FrictionFitOptions
        The friction terms, the structure, the held parameters, the smoothing, the force per
        input unit, the evaluation budget and the model's signals.
    loop : KnownLoop, optional
        The controller of a closed-loop record; then ``reference`` drives the simulation.
    reference : (N,) array, optional
    validation : (t, u, y[, reference]) tuple, optional

    Returns
    -------
    FrictionIdentResult
        The linear part as the model, its ``friction`` block, every estimate's σ.

    Examples
    --------
    The lead screw 40/(s (0.02 s + 1)) mm/V with 0.25 V of Coulomb friction, 5 s of PRBS:

    >>> import numpy as np
    >>> import atbmw_tool as at
    >>> from atbmw_tool.friction import Friction
    >>> from atbmw_tool.identification import prbs
    >>> t = np.arange(5000) * 1e-3
    >>> u = prbs(t.size, 1e-3, seed=1)
    >>> screw = at.StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [2000]], C=[[1, 0]])
    >>> y, _ = simulate_record(screw.replace(friction=Friction(coulomb=0.25, smoothing=0.5)), t, u)
    >>> res = identify_friction(t, u, y, options=FrictionFitOptions(fix={"a21": 0.0, "b1": 0.0}))
    >>> round(res.term_value("coulomb"), 2), round(res.parameters["b2"] / -res.parameters["a22"])
    (0.25, 40)
    """
    from .record_checks import check_record

    opts = options
    t, u, y, dt = check_record(t, u, y)
    if loop is not None and reference is None:
        raise DataError("a known loop needs the reference it was driven by", field="--reference")
    drive = u if loop is None else np.asarray(reference, dtype=float).ravel()
    if drive.size != t.size or not np.all(np.isfinite(drive)):
        raise DataError(f"the reference must have {t.size} finite samples", field="--reference")
    v_s = default_smoothing(t, y)  # refuses a record without motion
    v_s = v_s if opts.smoothing is None else float(opts.smoothing)
    if not v_s > 0:
        raise DataError(f"the smoothing v_s must be > 0, got {v_s:g}", field="friction.smoothing")
    st = make_structure(opts.structure, opts.order)
    from dataclasses import replace

    from .delay_search import hold_zeros_for_delay

    opts = replace(opts, fix=hold_zeros_for_delay(st, dict(opts.fix or {}), opts.delay))
    p_lin, lin = _linear_start(t, u, y, st, opts)
    terms = tuple(opts.terms) + (("delay",) if opts.delay == "auto" else ())
    lay = _layout(st, dict(opts.fix or {}), terms, p_lin, float(lin.model.delay))
    sim = _Simulator(st, dt, drive, loop, v_s=v_s, v_st=opts.stribeck_velocity)
    x0 = np.array(lin.x0, dtype=float)
    lo = np.r_[np.full(lay.free.size, -np.inf),
               [0.0 if k != "offset" else -np.inf for k in lay.terms], np.full(lay.n_x0, -np.inf)]
    hi = np.r_[np.full(lay.free.size, np.inf),
               [0.1 * dt * t.size if k == "delay" else np.inf for k in lay.terms],
               np.full(lay.n_x0, np.inf)]
    bounds = (lo, hi)
    starts = [(p_lin, x0)] + ([_swapped_lags(p_lin, x0)] if st.name == "lag" and not opts.fix
                              else [])
    fits = []
    for placement in friction_placements(st):  # in turn, until one passes its residual tests
        sim.drive_state = placement
        theta0 = _best_start(sim, lay, y, [np.r_[ps[lay.free], [f[k] for k in lay.terms], xs]
                                            for ps, xs in starts for f in _start_terms(
                                                lay.terms, ps, st, u, float(lin.model.delay))])
        res, scale = _refine(sim, lay, theta0, y, bounds, opts.max_nfev)
        fits.append((res, scale, sim.sub, placement))
        if _white(sim, lay, res, (u, y)):
            break
    res, scale, sim.sub, sim.drive_state = min(fits, key=lambda f: f[0].cost)
    return _friction_result(sim, lay, (res, scale), (t, u, y), opts, loop, validation, lin)


def _friction_result(sim, lay, fitted, record, opts, loop, validation, lin) -> FrictionIdentResult:
    """The result of the fit ``fitted = (least_squares result, residual scale)`` of ``record =
    (t, u, y)``, with the fit on ``validation`` and the known loop's input check."""
    from .covariance import sandwich_covariance

    (res, scale), (t, u, y), st, gtau = fitted, record, sim.st, opts.gtau
    p, fvals, x0 = lay.split(res.x)
    A, B, C, law = sim.plant(p, fvals)
    ys, us = sim.run(p, fvals, x0)
    e = y - ys
    finite = bool(np.all(np.isfinite(e)))
    sandwich = sandwich_covariance(res.jac * scale, e) if finite and y.size > res.x.size else None
    stats = _statistics(sandwich, lay.names(st), st.param_names, e, u)
    model = StateSpaceModel(A, B, C, dt=None, input=opts.input, output=opts.output, friction=law,
                            delay=float(fvals["delay"]))
    fit = {"estimation": {"simulation": dg.nrmse_fit(y, ys)}}
    val_tests = None
    if validation:
        val_fit, val_tests = _validation_fit(sim, (p, fvals, model), validation, loop)
        fit["validation"] = {"simulation": val_fit}
    check = None
    if loop is not None:
        check = {"input_rms_error_percent": float(100 * np.linalg.norm(us - u) / np.linalg.norm(u)),
                 "output_error_percent": float(100 * np.linalg.norm(e) / np.linalg.norm(y))}
    values = dict(zip(st.param_names, p.tolist()), **{k: float(v) for k, v in fvals.items()})
    phys = None
    if gtau is not None:
        from .known_loop import physical_parameters

        phys = dict(physical_parameters(gtau, values, stats["free_names"], stats["covariance"]),
                    gtau=float(gtau))
    return FrictionIdentResult(
        model=model, parameters=_params_dict(st, p), K=np.zeros(st.order),
        x0=np.asarray(x0, float).copy(), dt=sim.dt, fit=fit, success=bool(res.status > 0 and finite),
        status=int(res.status) if finite else -2,
        message=str(res.message) if finite else "the friction simulation blew up",
        nfev=int(sim.runs), structure=st.name, focus="simulation",
        init=f"linear PEM ({lin.init}) + Coulomb scan", starts=(), friction=law, substeps=sim.sub,
        loop=None if loop is None else loop.as_dict(), input_check=check, physical=phys,
        validation_residual_tests=val_tests, **stats)


def _validation_fit(sim: _Simulator, fitted: tuple, validation: tuple, loop):
    """The simulation fit (%) of the fitted ``(p, fvals, model)`` on ``validation`` =
    ``(t, u, y[, reference])``, from the record's first output at rest, and the residual tests
    of that simulation error (None if it is not finite); a delayed model runs on the fit's own
    simulator."""
    p, fvals, model = fitted
    tv, uv, yv = validation[:3]
    x0 = [yv[0]] + [0.0] * (sim.st.order - 1)
    drive_v = uv if loop is None else validation[3]
    if model.delay:
        other = _Simulator(sim.st, sim.dt, np.asarray(drive_v, dtype=float), loop, v_s=sim.v_s,
                           v_st=sim.v_st)
        other.sub, other.drive_state = sim.sub, sim.drive_state
        yv_sim, _ = other.run(p, fvals, np.array(x0, dtype=float))
    else:
        yv_sim, _ = simulate_record(model, tv, drive_v, loop=loop, x0=x0)
    ev = np.asarray(yv, dtype=float) - yv_sim
    tests = dg.residual_tests(ev, uv) if np.all(np.isfinite(ev)) else None
    return dg.nrmse_fit(yv, yv_sim), tests
