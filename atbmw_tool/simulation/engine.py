"""The closed-loop simulator: a sampled controller on an LTI or nonlinear plant.

Sampling (``mode="discrete"``, the default): the controller runs at ``dt`` (default 1 ms)
as its exact ZOH discretization; the plant input is held over each sample (ZOH). For LTI
plants the plant discretization is exact (matrix exponential); the pneumatic cylinder is
integrated by fixed-step RK4 with ``substeps`` sub-steps per sample. ``mode="continuous"``
runs the continuous-time controller instead: for an LTI plant without saturation or
quantization the continuous closed loop is discretized exactly; otherwise both run at
``dt / substeps`` (an approximation of continuous time that converges as substeps grows).

Per sample k: ``y_k = C x_k``; ``y_meas = Q(y_k + n_k)`` (noise, then quantization);
the controller maps ``(r_k, y_meas)`` to ``u_k``; the plant receives
``sat(u_k) + d_k`` (LTI: disturbance at the input channel; pneumatic: ``d`` is a force).
When the controller has an anti-windup input (``aw``), it receives ``sat(u_k) - u_k``.

Every run goes through one compiled per-sample kernel
(:func:`atbmw_tool.simulation.kernel.closed_loop`; numba is imported on the first run, not
with this module), which writes every log channel in one pass. :func:`simulate_batch` runs
its many-plant form in parallel and keeps running sums only. Noise is drawn with numpy from
the seed and disturbances are evaluated before the loop, so the results do not depend on
the JIT or on the number of threads.

Signals are 1-D arrays over time; ``x_hat`` is ``(n_samples, n_states)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from ..errors import SimulationError
from ..linalg import single_blas_thread
from ..options import SimulationOptions
from ..models import as_model, html_repr, short_repr
from ..lti.discretize import zoh
from .loop_inputs import (_check_plant, _check_units, _check_x0, _controller_arrays, _controller_lti,
                          _disturbance, _exact_continuous, _grid, _has_friction, _is_lti, _offsets,
                          _plant_arrays, _raise_on_status, _sample_time, _xhat_cols, StartState,
                          bumpless_start, check_discrete_plant, closed_loop_discrete,
                          friction_batch_arrays,
                          friction_info, friction_substeps_at, plant_units)
from .metrics import rms
from .saturation import tail_samples, wound_up_from_sums
from .stability import warn_if_unstable

__all__ = ["SimResult", "BatchResult", "simulate", "simulate_batch", "closed_loop_discrete",
           "plant_units", "DEFAULT_DT", "SimulationOptions", "StartState"]

DEFAULT_DT = 1e-3
#: Samples between the blow-up checks of simulate_batch (and its time chunks).
BATCH_CHUNK = 1000


# ------------------------------------------------------------------ results

@dataclass(frozen=True, eq=False)
class SimResult:
    """One simulated run, every signal sampled at ``t``.

    Attributes
    ----------
    t, r, y, y_meas, u, u_c, d_e_hat, d : (N,) arrays
        Time [s], reference, true plant output, measured output, applied input (after
        saturation), LQG effort, UIE estimate and the disturbance (units of the plant's
        output, input, input, input, and the disturbance's own). For a PID controller
        ``u_c`` is the PID output before saturation and ``d_e_hat`` is 0.
    x_hat : (N, n) array or None
        Observer states of an LQG/UIE-LQG controller.
    plant_states : (N, n_p) array
        The plant's own states (an input delay's line of past inputs is not included).
    info : dict
        Units, options, and the names of the columns.

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.synthesis import KalmanWeights, LqiWeights, UieWeights
    >>> paper_B = at.DesignConfig(lqi=LqiWeights(q=[350, 0, 9e-4]), kalman=KalmanWeights(qn=[5e4, 5e4]),
    ...                           uie=UieWeights(qd=2e8, tau=0.01))
    >>> cat_I = at.StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    >>> ctrl = at.design_uie_lqg(cat_I, paper_B)
    >>> t = np.arange(0, 2, 1e-3); r = np.where(t >= 0.5, 5.0, 0.0)
    >>> run = at.simulate(ctrl, cat_I, t, r)
    >>> sorted(run.columns())[:4], run.y.shape
    (['d', 'd_e_hat', 'r', 't'], (2000,))
    """

    t: np.ndarray
    r: np.ndarray
    y: np.ndarray
    y_meas: np.ndarray
    u: np.ndarray
    u_c: np.ndarray
    d_e_hat: np.ndarray
    d: np.ndarray
    x_hat: np.ndarray | None
    plant_states: np.ndarray
    info: dict = field(default_factory=dict)

    def columns(self) -> dict[str, np.ndarray]:
        """The log columns: t, r, y, y_meas, u, u_c, d_e_hat, d, x_hat_1..n."""
        cols = {"t": self.t, "r": self.r, "y": self.y, "y_meas": self.y_meas, "u": self.u,
                "u_c": self.u_c, "d_e_hat": self.d_e_hat, "d": self.d}
        if self.x_hat is not None:
            for i in range(self.x_hat.shape[1]):
                cols[f"x_hat_{i + 1}"] = self.x_hat[:, i]
        return cols

    def to_dataframe(self):
        """The columns as a pandas DataFrame (pandas imported lazily)."""
        import pandas as pd

        return pd.DataFrame(self.columns())

    @property
    def error(self) -> np.ndarray:
        return self.y - self.r

    __repr__ = short_repr
    _repr_html_ = html_repr

    def _summary(self) -> dict:
        info, n = self.info, self.t.size
        dt = info.get("dt", float(self.t[1] - self.t[0]) if n > 1 else float("nan"))
        yu, uu = info.get("output_unit", ""), info.get("input_unit", "")
        e = self.error
        d = {"kind": "simulation", "samples": f"{n} ({float(self.t[-1] - self.t[0]):g} s)",
             "dt": f"{dt:g} s", "mode": str(info.get("mode", "discrete")),
             "RMS error": f"{rms(e):.4g} {yu}".strip(),
             "max |u|": f"{float(np.abs(self.u).max()):.4g} {uu}".strip()}
        lim = info.get("u_limits")
        d["limits"] = "none" if lim is None else f"u in [{lim[0]:g}, {lim[1]:g}] {uu}".strip()
        if info.get("quantization"):
            d["quantization"] = f"{info['quantization']:g} {yu}".strip()
        if info.get("noise_std"):
            d["noise"] = f"std {info['noise_std']:g} {yu}, seed {info.get('seed')}"
        return d

    def stepinfo(self, *, settling_threshold: float = 0.02, y_init: float | None = None):
        """Step metrics (MATLAB ``stepinfo``) of every step of the run's reference.

        Parameters
        ----------
        settling_threshold : float
            Settling band as a fraction of each step (0.02 = 2 %).
        y_init : float, optional
            Initial value of a step at ``t[0]`` (a reference that starts at a non-zero
            constant); ``y[0]`` by default. See [at.stepinfo][atbmw_tool.stepinfo].

        Returns
        -------
        list of StepMetrics
        """
        from .step_metrics import stepinfo

        return stepinfo(self.t, self.y, self.r, settling_threshold=settling_threshold, y_init=y_init)

    def plot(self, path=None):
        """Tracking (y, r) and control effort (u, with the saturation limits) against time.

        Parameters
        ----------
        path : str or Path, optional
            Also write the figure there (PNG, SVG or PDF, by extension).

        Returns
        -------
        matplotlib.figure.Figure
            Made without pyplot (no window); Jupyter shows it inline.
        """
        from matplotlib.figure import Figure

        yu, uu = self.info.get("output_unit", ""), self.info.get("input_unit", "")
        fig = Figure(figsize=(7.0, 4.8), layout="constrained")
        ax_y, ax_u = fig.subplots(2, 1, sharex=True)
        ax_y.plot(self.t, self.r, "--", color="0.4", label="r")
        ax_y.plot(self.t, self.y, color="C0", label="y")
        ax_y.set_ylabel(f"output [{yu}]" if yu else "output")
        ax_u.plot(self.t, self.u, color="C1", label="u")
        lim = self.info.get("u_limits")
        if lim is not None:
            for v in lim:
                ax_u.axhline(v, color="C3", lw=0.8, ls=":")
        ax_u.set_ylabel(f"input [{uu}]" if uu else "input")
        ax_u.set_xlabel("t [s]")
        for ax in (ax_y, ax_u):
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        if path is not None:
            fig.savefig(path)
        return fig


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Metrics of many runs, without their traces.

    Attributes
    ----------
    rms_error, max_error, iae : (n_plants,) arrays
        Of ``y - r``.
    alpha_II : (n_plants,) array
        ``RMS(y - y_reference)`` against the reference run's output.
    nrte : (n_plants,) array
        ``alpha_II / alpha_I * 100`` with alpha_I of the reference run, in percent.
    alpha_I : float
    stable : (n_plants,) bool array
        False where the run blew up (non-finite or beyond ``blowup_limit``).
    max_abs_u : (n_plants,) array
        Largest applied ``|u|`` (after saturation).
    saturated_fraction : (n_plants,) array
        Fraction of the samples where the command was clipped (``|u|`` beyond the limits).
    wound_up : (n_plants,) bool array
        The run wound up (:mod:`~atbmw_tool.simulation.saturation`: it ends saturated, or
        its error at the end is larger than at its first saturation); False where unstable.

    Unstable members have NaN metrics; ``stable`` says which.
    """

    rms_error: np.ndarray
    max_error: np.ndarray
    iae: np.ndarray
    alpha_II: np.ndarray
    nrte: np.ndarray
    alpha_I: float
    stable: np.ndarray
    max_abs_u: np.ndarray
    saturated_fraction: np.ndarray
    wound_up: np.ndarray

    __repr__ = short_repr
    _repr_html_ = html_repr

    def _summary(self) -> dict:
        ok = self.stable
        q = (lambda a: "-" if not ok.any() else  # noqa: E731
             ", ".join(f"p{p} {np.nanpercentile(a[ok], p):.4g}" for p in (5, 50, 95)))
        return {"kind": "batch", "plants": f"{ok.size} ({int(ok.sum())} stable)",
                "NRTE [%]": q(self.nrte), "max |u|": q(self.max_abs_u)}


def _run(controller, plant, signals, opts, x0, xi0=None, k_dt=None):
    """Build the kernel's arguments, run it, and return the log channels.

    ``signals``: ``(r, d, noise)`` on the grid; ``opts.dt`` is the run's sample time;
    ``x0``/``xi0`` the plant's and the controller's initial state (``xi0`` None: zeros);
    ``k_dt``: the controller at ``dt`` when the caller holds it."""
    from . import kernel

    r, d, noise = signals
    dt = opts.dt
    offsets = _offsets(controller, plant)
    friction = _has_friction(plant)
    lti = _is_lti(plant) and not friction
    n_p = plant.n_states
    exact = opts.mode == "continuous" and lti and opts.u_limits is None and opts.quantization is None
    fine = int(opts.substeps) if opts.mode == "continuous" and not exact else 1
    h = dt / fine
    if exact:
        k, ctrl, loop, (i_uc, i_de) = _exact_continuous(controller, plant, dt, (x0, xi0), offsets)
        xh_index = np.zeros(0, dtype=np.int64)
    else:
        k = k_dt if k_dt is not None and fine == 1 else _controller_lti(controller, h)
        ctrl, i_uc, i_de = _controller_arrays(k, offsets[:2], xi0)
        loop = _plant_arrays(plant, h, x0, offsets[2:])
        xh_index = np.asarray(_xhat_cols(k), dtype=np.int64)
    sub = max(1, int(opts.substeps) // fine) if not lti else 1
    if friction:  # the stability rule of the smooth sign at the step the input is held over
        sub = friction_substeps_at(plant, h)
    lo, hi = opts.u_limits if opts.u_limits is not None else (-np.inf, np.inf)
    lag, weight = _friction_delay(plant, dt, fine) if friction else (0, 0.0)
    settings = kernel.Settings(float(lo), float(hi), float(opts.quantization or 0.0), float(h),
                               fine, int(sub), opts.check_every, np.inf, lag, weight)
    N, n_x = r.size, loop.A.shape[0]  # n_x: the plant's states and its delay line
    logs = kernel.Logs(*(np.empty(N) for _ in range(5)), np.empty((N, xh_index.size)),
                       np.empty((N, n_x)), xh_index, i_uc, i_de)
    status = np.zeros(2, dtype=np.int64)
    kernel.closed_loop(ctrl, loop, kernel.Signals(r, d, noise, np.zeros(0), 0, N), settings, logs,
                       status)
    _raise_on_status(status, logs.y, logs.u, dt)
    xhat, xp = logs.x_hat, logs.plant_states
    if exact:
        xi = [n_p + i for i in _xhat_cols(k)]
        xhat = xp[:, xi]
    return (logs.y, logs.y_meas, logs.u, logs.u_c, logs.d_e_hat, (xhat if xhat.shape[1] else None),
            xp[:, :n_p])


# ------------------------------------------------------------------ main entry

@single_blas_thread
def simulate(controller, plant, t, r, *, disturbance=None, options: SimulationOptions = SimulationOptions(),
             start: StartState = StartState()) -> SimResult:
    """Simulate ``controller`` on ``plant`` tracking ``r``.

    Parameters
    ----------
    controller : UieLqgController or PidController
        Anything whose ``as_lti(dt)`` has inputs ``(r, y[, aw])`` and ``u`` as output 0.
    plant : StateSpaceModel or PneumaticCylinder
        Continuous-time SISO LTI model (D = 0), a discrete one sampled at the run's ``dt``
        (stepped as is; ``mode="discrete"`` only), or the nonlinear pneumatic cylinder.
    t, r : (N,) arrays
        Reference samples on a uniform grid of step ``dt`` (a grid of another step is
        refused: resample it first, e.g. with ``np.interp``).
    disturbance : callable, (N,) array or None
        ``d(t)``: at the plant input (LTI, input units) or the load force (pneumatic, N).
        An :class:`~atbmw_tool.simulation.expressions.Expression` is evaluated with checks.
    options : SimulationOptions
        Sample time (``dt``: the controller's own by default, as ``atbmw simulate``, so a
        2 ms controller runs at 2 ms), saturation, quantization, noise and its seed, mode,
        RK4 sub-steps (the pneumatic plant) and the samples between the checks for a
        non-finite state.
    start : StartState
        The initial plant state ``x0``, or a bumpless start at rest at ``y0`` (LTI plants)
        with the controller's input ``u0``.

    Returns
    -------
    SimResult
        ``info["path"]`` is ``"linear"`` for an LTI plant without saturation and
        quantization, ``"loop"`` otherwise (both run the compiled kernel); with ``y0``,
        ``info["y0"]`` and ``info["u0"]`` record the start.

    Examples
    --------
    Actuator B's UIE-LQG of Table II on its nominal model: no mismatch, so the unknown-input
    estimate stays at zero (the paper's Fig. 7), and y settles on the 5 mm step.

    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.synthesis import KalmanWeights, LqiWeights, UieWeights
    >>> paper_B = at.DesignConfig(lqi=LqiWeights(q=[350, 0, 9e-4]), kalman=KalmanWeights(qn=[5e4, 5e4]),
    ...                           uie=UieWeights(qd=2e8, tau=0.01))
    >>> cat_I = at.StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    >>> ctrl = at.design_uie_lqg(cat_I, paper_B)
    >>> t = np.arange(0, 2, 1e-3); r = np.where(t >= 0.5, 5.0, 0.0)
    >>> run = at.simulate(ctrl, cat_I, t, r)
    >>> round(float(run.y[-1]), 3), bool(np.abs(run.d_e_hat).max() < 1e-9)
    (5.001, True)
    """
    opts = options
    plant = _check_plant(plant)
    _check_units(controller, plant)
    dt, dt_from = _sample_time(controller, opts.dt)
    check_discrete_plant(plant, dt, opts.mode)  # a discrete plant runs as is, at its own dt
    x0 = _check_x0(start.x0, plant.n_states)
    xi0, y0, u0 = None, start.y0, start.u0
    if y0 is not None or u0 is not None:
        x0, xi0, y0, u0 = bumpless_start(controller, plant, y0, u0, x0, opts.u_limits)
    t_grid, r_grid = _grid(t, r, dt, dt_from=dt_from)
    opts = replace(opts, dt=dt)
    # The discrete controller, built once for the stability check and the run.
    k = _controller_lti(controller, dt) if opts.mode == "discrete" else None
    warn_if_unstable(controller, plant, dt=dt, mode=opts.mode, lti=k)  # the library runs it anyway
    d = _disturbance(disturbance, t_grid, t)
    N = t_grid.size
    rng = np.random.default_rng(opts.seed)
    noise = rng.standard_normal(N) * opts.noise_std if opts.noise_std > 0 else np.zeros(N)
    u_unit, y_unit = plant_units(plant)
    info = {"dt": dt, "mode": opts.mode, "u_limits": opts.u_limits, "quantization": opts.quantization,
            "noise_std": opts.noise_std, "seed": opts.seed, "substeps": opts.substeps,
            "input_unit": u_unit, "output_unit": y_unit}
    if xi0 is not None:
        info.update(y0=y0, u0=u0)
    info.update(friction_info(plant, dt, opts))  # nothing without friction
    linear = _is_lti(plant) and not (opts.u_limits or opts.quantization or "friction" in info)
    with np.errstate(over="ignore", invalid="ignore"):  # blow-ups are detected and reported
        y, y_meas, u, u_c, de, x_hat, xp = _run(controller, plant, (r_grid, d, noise), opts, x0,
                                                xi0=xi0, k_dt=k)
    return SimResult(t=t_grid, r=r_grid, y=y, y_meas=y_meas, u=u, u_c=u_c, d_e_hat=de, d=d,
                     x_hat=x_hat, plant_states=xp, info={**info, "path": "linear" if linear else "loop"})


# ------------------------------------------------------------------ batch

def _friction_delay(plant, dt: float, fine: int) -> tuple[int, float]:
    """The kernel's ``(input_lag, input_lag_weight)`` of a friction plant's input delay: its
    whole samples and fraction; the delayed input is read from the logged samples, so a
    controller stepped faster than the sample time (``fine > 1``) is refused with a delay."""
    if not getattr(plant, "delay", 0.0):
        return 0, 0.0
    if fine != 1:
        raise SimulationError("a friction plant's input delay is held at the sample time: the "
                              "controller must run at it", field="delay",
                              hint="simulate with the controller's dt as the sample time")
    from ..lti.discretize import delay_split

    lag, frac = delay_split(float(plant.delay), dt)
    return lag, frac / dt


@single_blas_thread
def simulate_batch(controller, plants, t, r, *, disturbance=None,
                   options: SimulationOptions = SimulationOptions(), reference_output=None,
                   progress: Callable[[int, int], None] | None = None) -> BatchResult:
    """Run one controller on many LTI plants at once and return their metrics.

    The plants run in parallel (numba threads, one plant per task) and keep only running
    sums, so memory is O(n_plants), not O(n_plants * N); the results do not depend on the
    number of threads. Noise, when asked for, is drawn in chunks of
    :data:`BATCH_CHUNK` samples for all plants (numpy, from ``seed``).

    Parameters
    ----------
    controller : UieLqgController or PidController
    plants : sequence of StateSpaceModel
        All with the same number of states and operating point (continuous, SISO, D = 0).
    t, r : (N,) arrays
        On a uniform grid of step ``dt``.
    disturbance
        As for :func:`simulate`.
    options : SimulationOptions
        ``dt`` (the controller's by default), ``u_limits``, ``quantization``, ``noise_std``
        and ``seed`` as for :func:`simulate`; ``blowup_limit``: a run whose plant state
        exceeds this magnitude (or turns non-finite) at a check, every :data:`BATCH_CHUNK`
        samples, is marked unstable and no longer advanced. ``mode``, ``substeps`` and
        ``check_every`` are not read (the plants are LTI and run sampled).
    reference_output : (N,) array, optional
        ``y_I`` for alpha_II and NRTE; by default the run on the controller's nominal model
        (same options, no noise).
    progress : callable(done, total), optional
        Called with the number of samples done after every chunk.

    Returns
    -------
    BatchResult
        Unstable members have ``stable = False`` and NaN metrics.

    Examples
    --------
    The nominal model and the Category II plant (the wing's un-modelled dynamics) in one
    call; NRTE is against the nominal run, so it is 0 for the first plant.

    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.synthesis import KalmanWeights, LqiWeights, UieWeights
    >>> paper_B = at.DesignConfig(lqi=LqiWeights(q=[350, 0, 9e-4]), kalman=KalmanWeights(qn=[5e4, 5e4]),
    ...                           uie=UieWeights(qd=2e8, tau=0.01))
    >>> cat_I = at.StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    >>> cat_II = at.StateSpaceModel(A=[[0, 1], [5.49, -59.61]], B=[[0.113], [26.7]], C=[[1, 0]])
    >>> ctrl = at.design_uie_lqg(cat_I, paper_B)
    >>> t = np.arange(0, 2, 1e-3); r = np.where(t >= 0.5, 5.0, 0.0)
    >>> batch = at.simulate_batch(ctrl, [cat_I, cat_II], t, r)
    >>> np.round(batch.nrte, 2).tolist(), batch.stable.tolist()
    ([0.0, 17.17], [True, True])

    Saturation is counted per plant:

    >>> from atbmw_tool.synthesis.pid import PidController
    >>> plants = [at.StateSpaceModel(A=[[-a]], B=[[1.0]], C=[[1.0]]) for a in (1.0, 2.0)]
    >>> t = np.linspace(0.0, 10.0, 10001)
    >>> res = simulate_batch(PidController(K_P=2.0, K_I=0.0, K_D=0.0, N=1.0), plants, t, np.ones_like(t),
    ...                      reference_output=np.full(t.size, 2 / 3),
    ...                      options=SimulationOptions(u_limits=(-1.5, 1.5)))
    >>> res.stable.tolist(), np.round(res.saturated_fraction, 4).tolist()
    ([True, True], [0.0183, 0.0203])
    """
    opts = options
    plants = _check_batch_plants(controller, plants)
    dt, dt_from = _sample_time(controller, opts.dt)
    t_grid, r_grid = _grid(t, r, dt, dt_from=dt_from)
    d = _disturbance(disturbance, t_grid, t)
    N = t_grid.size
    if reference_output is None:
        nominal = getattr(controller, "nominal_model", None)
        if nominal is None:
            raise SimulationError("give reference_output (y_I) for a controller without a nominal model")
        nominal_opts = SimulationOptions(dt=dt, u_limits=opts.u_limits, quantization=opts.quantization)
        y_I = simulate(controller, nominal, t_grid, r_grid, disturbance=d, options=nominal_opts).y
    else:
        y_I = np.asarray(reference_output, dtype=float).ravel()
        if y_I.size != N:
            raise SimulationError(f"reference_output has {y_I.size} samples, the grid {N}")
    alpha_I = rms(y_I - r_grid)
    if not alpha_I > 0:
        import warnings

        from ..errors import AtbmwWarning

        warnings.warn("the reference run tracks r exactly (alpha_I = 0): NRTE is undefined (NaN) for "
                      "every plant", AtbmwWarning, stacklevel=2)
    sums, alive = _batch_sums(controller, plants, (r_grid, d, y_I), replace(opts, dt=dt), progress)
    nan = np.where(alive, 1.0, np.nan)
    a2 = np.sqrt(sums[:, 3] / N) * nan
    wound = wound_up_from_sums(sums[:, 6], sums[:, 7], sums[:, 1], sums[:, 8], tail_samples(N))
    return BatchResult(rms_error=np.sqrt(sums[:, 0] / N) * nan, max_error=sums[:, 1] * nan,
                       iae=sums[:, 2] * dt * nan, alpha_II=a2,
                       nrte=100.0 * a2 / alpha_I if alpha_I > 0 else a2 * np.nan,
                       alpha_I=alpha_I, stable=alive, max_abs_u=sums[:, 4] * nan,
                       saturated_fraction=sums[:, 5] / N * nan, wound_up=wound & alive)


def _check_batch_plants(controller, plants) -> list:
    plants = list(plants)
    if not plants:
        raise SimulationError("simulate_batch needs at least one plant")
    plants = [as_model(p) for p in plants]
    for p in plants:
        if not _is_lti(p):
            raise SimulationError("simulate_batch takes LTI plants (StateSpaceModel)")
        _check_plant(p, batch=True)
        _check_units(controller, p)
    n_p = plants[0].n_states
    if any(p.n_states != n_p for p in plants):
        raise SimulationError("all plants of a batch must have the same number of states")
    if any((p.u0, p.y0) != (plants[0].u0, plants[0].y0) for p in plants):
        raise SimulationError("all plants of a batch must share one operating point (u0, y0)",
                              field="u0")
    return plants


def _batch_sums(controller, plants, signals, opts, progress):
    """Run the batch kernel chunk by chunk: ``(sums (b, 9), alive (b,))``.

    ``signals``: ``(r, d, y_I)`` on the grid; ``opts.dt`` is the run's sample time."""
    from . import kernel

    r_grid, d, y_I = signals
    dt = opts.dt
    u_c0, y_c0, u_p0, y_p0 = _offsets(controller, plants[0])
    ctrl, _, _ = _controller_arrays(_controller_lti(controller, dt), (u_c0, y_c0))
    b, n_p, N = len(plants), plants[0].n_states, r_grid.size
    B = kernel.BLOCK
    n_blk = -(-b // B)
    # Plant-last blocks; the padding plants (zeros) are dropped at the end.
    Ad = np.zeros((n_blk * B, n_p, n_p))
    Bd = np.zeros((n_blk * B, n_p))
    Cp = np.zeros((n_blk * B, n_p))
    fric, sub = None, 1  # friction plants: continuous A, B with (C A, P) and one sub-step count
    with np.errstate(over="ignore", invalid="ignore"):  # a non-finite step marks the plant
        if any(_has_friction(p) for p in plants):
            fric, sub = friction_batch_arrays(plants, dt, Ad, Bd, Cp)
        else:
            for j, p in enumerate(plants):
                A_, B_ = zoh(p.A, p.B, dt)
                Ad[j], Bd[j], Cp[j] = A_, B_[:, 0], p.C[0]
    alive = np.isfinite(Ad).all(axis=(1, 2)) & np.isfinite(Bd).all(axis=1)
    alive[b:] = True
    blocks = lambda a: np.ascontiguousarray(np.moveaxis(a.reshape((n_blk, B) + a.shape[1:]), 1, -1))  # noqa: E731
    none = np.zeros((n_blk, 0, B))
    cv, law = (none, none) if fric is None else (blocks(fric[0]), blocks(fric[1]))
    stack = kernel.Plant(kernel.LTI if fric is None else kernel.FRICTION, blocks(Ad), blocks(Bd),
                         blocks(Cp), np.zeros((1, 3)), cv, law, np.zeros(20), np.zeros(1),
                         float(u_p0), float(y_p0))
    alive_blk = np.ascontiguousarray(alive.reshape(n_blk, B))
    lo, hi = opts.u_limits if opts.u_limits is not None else (-np.inf, np.inf)
    settings = kernel.Settings(float(lo), float(hi), float(opts.quantization or 0.0), float(dt), 1,
                               int(sub), BATCH_CHUNK, opts.blowup_limit)
    tail_start = N - tail_samples(N)
    X, XI = np.zeros((n_blk, n_p, B)), np.zeros((n_blk, ctrl.A.shape[0], B))
    sums = np.zeros((n_blk, 9, B))
    sums[:, 6] = -1.0  # |e| at the first saturation: none yet
    rng = np.random.default_rng(opts.seed)
    step = kernel.closed_loop_metrics if fric is None else kernel.closed_loop_metrics_friction
    for c0 in range(0, N, BATCH_CHUNK):
        c1 = min(N, c0 + BATCH_CHUNK)
        noise = none
        if opts.noise_std > 0:  # drawn (samples, plants) as before; padded, then per block
            draw = np.zeros((c1 - c0, n_blk * B))
            draw[:, :b] = rng.standard_normal((c1 - c0, b)) * opts.noise_std
            noise = np.ascontiguousarray(draw.reshape(c1 - c0, n_blk, B).transpose(1, 0, 2))
        chunk = kernel.Signals(r_grid[c0:c1], d[c0:c1], noise, y_I[c0:c1], c0, tail_start)
        step(ctrl, stack, chunk, settings, X, XI, sums, alive_blk)
        if progress is not None:
            progress(c1, N)
    sums = np.moveaxis(sums, 2, 1).reshape(n_blk * B, 9)[:b]
    return sums, alive_blk.reshape(-1)[:b].copy()
