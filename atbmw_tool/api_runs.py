"""The public API's runs: simulate, simulate_batch, nrte, stepinfo, linearize, report and sweep.

Re-exported by :mod:`atbmw_tool.api` (see its table); the shared helpers that turn spec files
and python-control systems into the package's objects live here too.
"""

from __future__ import annotations

from pathlib import Path

from .io.convert import load, load_model
from .models import as_model
from .options import SimulationOptions
from .simulation.engine import SimResult, simulate as _simulate, simulate_batch as _simulate_batch
from .simulation.loop_inputs import StartState

__all__ = ["simulate", "simulate_batch", "nrte", "report", "linearize", "stepinfo", "sweep",
           "wing_simulate"]

_CONTROLLERS = ("uie_lqg", "lqg", "pid")


def _loaded(obj, kinds=_CONTROLLERS):
    """``obj``, or the object (of one of ``kinds``: a controller by default) its spec file holds."""
    return load(obj, expect=kinds) if isinstance(obj, (str, Path)) else obj


def _model(obj, input_unit, output_unit, *, plants: bool = False):
    """A model (or, with ``plants``, a plant: a nonlinear one too) from an object or a spec file."""
    if isinstance(obj, (str, Path)):
        from .io.convert import load_plant

        obj = load_plant(obj) if plants else load_model(obj)
    return as_model(obj, input_unit=input_unit, output_unit=output_unit)


def simulate(controller, plant, t, r, *, disturbance=None, dt: float | None = None,
             u_limits: tuple[float, float] | None = None, quantization: float | None = None,
             noise_std: float = 0.0, seed: int | None = None, mode: str = "discrete",
             substeps: int = 10, x0=None, check_every: int = 1000, y0: float | None = None,
             u0: float | None = None, input_unit: str | None = None,
             output_unit: str | None = None) -> SimResult:
    """Simulate ``controller`` on ``plant`` tracking ``r``, like ``atbmw simulate``.

    The controller runs at its own sample time (``controller.dt``) unless ``dt`` is given,
    and ``t`` must be a uniform grid of that step: a grid of another step is refused with
    one line naming both (the CLI resamples a reference log instead, and says so). See
    `atbmw_tool.simulation.engine.simulate` for the loop.

    Parameters
    ----------
    controller : UieLqgController, PidController, str or Path
        The controller in the loop (UIE-LQG, LQG or PID), or its spec file.
    plant : StateSpaceModel, PneumaticCylinder, control.StateSpace, control.TransferFunction, str or Path
        The plant it drives: a SISO LTI model (with friction or an input delay too), the
        nonlinear pneumatic cylinder, or a spec file of either.
    t : (N,) array
        The time grid in s: uniform, of step ``dt``.
    r : (N,) array
        The reference samples on ``t`` (output units).
    disturbance : callable, (N,) array or None
        ``d(t)`` at the plant input (input units), or the load force of the pneumatic plant.
    dt : float, optional
        Sample time (s); the controller's by default.
    u_limits : (lo, hi), optional
        Saturation of the plant input in input units; None (the default): none.
    quantization : float, optional
        Sensor resolution in output units: the measured output is rounded to a multiple
        of it; None (the default): none.
    noise_std : float
        Standard deviation of the white noise added to the measured output, per sample
        (output units); 0 (the default): none.
    seed : int, optional
        Seed of that noise (numpy's default generator); None draws a fresh one.
    mode : {"discrete", "continuous"}
        ``"discrete"`` (the default): the controller runs sampled at ``dt`` (its exact ZOH
        form), as it does when exported; ``"continuous"``: the continuous-time controller.
    substeps : int
        RK4 sub-steps per sample of the pneumatic plant.
    x0 : (n_p,) array, optional
        Initial plant state.
    check_every : int
        Samples between the checks for a non-finite state.
    y0 : float, optional
        Output (output units) at which the run starts at rest, the controller started
        bumplessly there (LTI plants, not with ``x0``), as ``atbmw simulate --y0``.
    u0 : float, optional
        With ``y0``: the input the controller starts at; by default the input that holds
        the plant at ``y0``.
    input_unit : str, optional
        Unit of a python-control plant's input; unitless without it.
    output_unit : str, optional
        Unit of a python-control plant's output; unitless without it.

    Returns
    -------
    SimResult

    Examples
    --------
    A 2 ms controller on a 2 ms grid: 2 s is 1001 samples, as ``atbmw simulate`` gives.

    >>> import numpy as np, control, atbmw_tool as at
    >>> from dataclasses import replace
    >>> plant = at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [10]], C=[[1, 0]])
    >>> ctrl = replace(at.design_uie_lqg(plant), dt=0.002)
    >>> t = np.arange(1001) * 0.002
    >>> run = at.simulate(ctrl, plant, t, np.ones_like(t))
    >>> run.t.size, run.info["dt"]
    (1001, 0.002)
    >>> at.simulate(ctrl, plant, np.arange(0, 2, 1e-3), np.ones(2000))
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.SimulationError: reference.t: t steps by 0.001 s, the controller's dt is 0.002 s (give t on a 0.002 s grid (np.arange(t0, t1 + dt / 2, dt)), or resample r onto it first)
    """
    options = SimulationOptions(mode=mode, u_limits=u_limits, quantization=quantization,
                                noise_std=noise_std, substeps=substeps, seed=seed, dt=dt,
                                check_every=check_every)
    return _simulate(_loaded(controller), _model(plant, input_unit, output_unit, plants=True),
                     t, r, disturbance=disturbance, options=options,
                     start=StartState(x0=x0, y0=y0, u0=u0))


def simulate_batch(controller, plants, t, r, *, disturbance=None, dt: float | None = None,
                   u_limits: tuple[float, float] | None = None, quantization: float | None = None,
                   noise_std: float = 0.0, seed: int | None = None, reference_output=None,
                   blowup_limit: float = 1e9, progress=None, input_unit: str | None = None,
                   output_unit: str | None = None):
    """Run one controller on many LTI plants at once and return their metrics.

    See `atbmw_tool.simulation.engine.simulate_batch`.

    Parameters
    ----------
    controller : UieLqgController, PidController, str or Path
        The one controller run on every plant (UIE-LQG, LQG or PID), or its spec file.
    plants : sequence of StateSpaceModel, control.StateSpace or control.TransferFunction
        All with the same number of states and operating point.
    t : (N,) array
        The time grid in s: uniform, of step ``dt``.
    r : (N,) array
        The reference samples on ``t`` (output units), the same for every plant.
    disturbance : callable, (N,) array or None
        ``d(t)`` at every plant's input (input units).
    dt : float, optional
        Sample time (s); the controller's by default.
    u_limits : (lo, hi), optional
        Saturation of the plant input in input units; None (the default): none.
    quantization : float, optional
        Sensor resolution in output units; None (the default): none.
    noise_std : float
        Standard deviation of the white noise on the measured output, per sample (output
        units); 0 (the default): none.
    seed : int, optional
        Seed of that noise, drawn for all plants at once (numpy's default generator).
    reference_output : (N,) array, optional
        ``y_I`` for NRTE; the run on the controller's nominal model by default.
    blowup_limit : float
        A plant state beyond this magnitude marks the run unstable.
    progress : callable(done, total), optional
        Called after every chunk of 1000 samples with the samples done and their total.
    input_unit : str, optional
        Unit of the python-control plants' input; unitless without it.
    output_unit : str, optional
        Unit of the python-control plants' output; unitless without it.

    Returns
    -------
    BatchResult

    Examples
    --------
    >>> import numpy as np, control, atbmw_tool as at
    >>> plant = at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [10]], C=[[1, 0]])
    >>> ctrl = at.design_uie_lqg(plant)
    >>> t = np.arange(2001) * 1e-3
    >>> res = at.simulate_batch(ctrl, [plant, control.tf(11, [1, 11, 0])], t, np.ones_like(t),
    ...                         input_unit="V", output_unit="mm")
    >>> res.stable.tolist(), float(res.nrte[0])
    ([True, True], 0.0)
    """
    options = SimulationOptions(u_limits=u_limits, quantization=quantization, noise_std=noise_std,
                                seed=seed, dt=dt, blowup_limit=blowup_limit)
    return _simulate_batch(_loaded(controller),
                           [_model(p, input_unit, output_unit) for p in plants], t, r,
                           disturbance=disturbance, options=options,
                           reference_output=reference_output, progress=progress)


def nrte(run_I, run_II, *, actuator: str | None = None):
    """NRTE of eq. (17)-(18) between two runs, with RMS error, max error and IAE (``atbmw nrte``).

    Parameters
    ----------
    run_I : SimResult, str or Path
        The Group 1 run (the plant without the un-modelled dynamics), or its log: its
        tracking error ``alpha_I`` (of ``y_I`` from ``r``) is the NRTE's denominator.
    run_II : SimResult, str or Path
        The Group 2 run (with the un-modelled dynamics), or its log, on the grid and
        reference of ``run_I``: ``alpha_II`` is its output's deviation from ``y_I``.
    actuator : str, optional
        The strut of a wing run (``at.wing_simulate``'s result or its log), in either run.

    Returns
    -------
    NrteResult
        ``alpha_I``, ``alpha_II``, ``nrte_percent``, ``run_I``/``run_II`` (TrackingMetrics:
        rms_error, max_error, iae) and the output ``unit``; ``as_dict()`` for plain numbers.

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> cat_I = at.StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    >>> cat_II = at.StateSpaceModel(A=[[0, 1], [5.49, -59.61]], B=[[0.113], [26.7]], C=[[1, 0]])
    >>> ctrl = at.design_uie_lqg(cat_I)
    >>> t = np.arange(3001) * 1e-3; r = np.where(t >= 0.5, 5.0, 0.0)
    >>> m = at.nrte(at.simulate(ctrl, cat_I, t, r), at.simulate(ctrl, cat_II, t, r))
    >>> sorted(m.as_dict()), bool(0 < m.nrte_percent < 100)
    (['alpha_I', 'alpha_II', 'nrte_percent', 'run_I', 'run_II', 'unit'], True)
    """
    from .workflows.tracking import nrte_files

    return nrte_files(run_I, run_II, actuator)


def report(runs, output, *, controllers=(), plant=None, title: str = "atbmw report"):
    """Write ``report.md`` and a self-contained ``report.html``, like ``atbmw report``.

    Parameters
    ----------
    runs : list of str or Path
        Simulation logs written by ``atbmw simulate`` (they carry the metadata the report
        pairs and labels runs by).
    output : str or Path
        The report directory.
    controllers : list of str or Path
        Controller specs for the margins and small-gain section.
    plant : str or Path, optional
        The plant the loop analysis is computed on.
    title : str
        The reports' heading (also the HTML page's title); ``"atbmw report"`` by default.

    Returns
    -------
    ReportResult
        ``html``, ``markdown``, ``figures``.

    Examples
    --------
    >>> res = report(["run_I.parquet"], "out", controllers=["B.yaml"])  # doctest: +SKIP
    >>> report  # doctest: +ELLIPSIS
    <function report at ...>
    """
    from .options import ReportOptions
    from .workflows.report import report_files

    return report_files([Path(r) for r in runs], Path(output),
                        controllers=[Path(c) for c in controllers],
                        plant=Path(plant) if plant is not None else None,
                        options=ReportOptions(title=title))


def linearize(plant, *, position: float | None = None, u0: float = 0.0,
              force: float = 0.0) -> StateSpaceModel:
    """Linearize a nonlinear plant at an operating point, like ``atbmw linearize``.

    Parameters
    ----------
    plant : PneumaticCylinder, str or Path
        The nonlinear plant, or its spec (``kind: pneumatic_cylinder``).
    position : float, optional
        Rod position (mm); the spec's rest position by default.
    u0 : float
        Valve command (V).
    force : float
        Load force (N).

    Returns
    -------
    StateSpaceModel
        In deviations from the operating point, which it records (``u0``, ``y0``).

    Examples
    --------
    >>> import atbmw_tool as at
    >>> m = at.linearize("configs/pneumatic_cylinder.yaml")
    >>> m.n_states, m.input.unit, m.output.unit
    (4, 'V', 'mm')
    """
    from .workflows.simulate import linearize_plant

    source = str(plant) if isinstance(plant, (str, Path)) else None
    plant = _loaded(plant, ("pneumatic_cylinder",))
    if not hasattr(plant, "linearize"):
        from .errors import SpecError

        raise SpecError(f"{type(plant).__name__} is not a nonlinear plant", field="plant")
    model, _ = linearize_plant(plant, position_mm=position, u0=u0, force0=force, source=source)
    return model


def stepinfo(t, y=None, r=None, *, settling_threshold: float = 0.02,
             rise_limits: tuple[float, float] = (0.1, 0.9), y_init: float | None = None,
             actuator: str | None = None):
    """Step metrics (MATLAB ``stepinfo``) for every step of a run's reference (``atbmw stepinfo``).

    Parameters
    ----------
    t : (N,) array, SimResult, str or Path
        Time (s), strictly increasing; or a run (then ``y`` and ``r`` are its own), or a run log.
    y : (N,) array, optional
        Output.
    r : (N,) array, optional
        Reference; a step is a jump within one sample larger than 1 % of its range, and a
        reference that starts at a non-zero constant is a step at ``t[0]``.
    settling_threshold : float
        Settling band as a fraction of each step (0.02).
    rise_limits : (float, float)
        Rise-time levels as fractions of the step ((0.1, 0.9)).
    y_init : float, optional
        Initial output of the step at ``t[0]``; ``y[0]`` by default (MATLAB's default is 0).
    actuator : str, optional
        The strut of a wing run (``at.wing_simulate``'s result or its log).

    Returns
    -------
    list of StepMetrics
        See `atbmw_tool.simulation.step_metrics.stepinfo`.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 1, 1e-3); r = (t >= 0.1) * 1.0
    >>> len(stepinfo(t, r, r))
    1
    >>> y = 1 - np.exp(-t / 0.05)  # a recorded step response: r = 1 from the first sample
    >>> round(stepinfo(t, y, np.ones_like(t))[0].rise_time, 4)
    0.1099
    """
    from .simulation.step_metrics import stepinfo as _stepinfo

    if isinstance(t, (str, Path)):
        from .workflows.step_metrics import stepinfo_file

        return stepinfo_file(Path(t), settling_threshold=settling_threshold, y_init=y_init,
                             actuator=actuator)[0]
    if hasattr(t, "channels") or isinstance(t, SimResult):  # a run (a wing run: one strut's)
        from .workflows.tracking import _run_signals

        t, y, r = _run_signals(t, actuator)[:3]
    return _stepinfo(t, y, r, settling_threshold=settling_threshold, rise_limits=rise_limits,
                     y_init=y_init)


def sweep(controller, plant, output, *, seed: int, reference: str, n: int | None = None,
          perturb=None, distribution: str = "uniform", from_identification: bool = False,
          sigma_limit: float = 3.0, plants=None, extra_lag: str | None = None,
          delay: str | None = None, actuator: str | None = None, duration: float | None = None,
          disturbance: str | None = None, u_limits=None, quantization=None, noise_std: float = 0.0,
          specs=(), margins: bool = False, workers: int | None = None,
          scheduler: str | None = None, chunk: int | None = None, resume: bool = False,
          dt: float | None = None, progress=None):
    """Run ``controller`` on a sampled population of plants, like ``atbmw sweep`` (spec files in).

    Parameters
    ----------
    controller : str or Path
        The controller spec (uie_lqg, lqg or pid) run on every plant.
    plant : str or Path
        The nominal plant's model spec: the population is drawn around it (and its
        ``identification`` block gives the covariance of ``from_identification``).
    output : str or Path
        Sweep directory: ``runs/part-*.parquet``, ``summary.json``, ``summary.md``, ``sweep.json``.
    seed : int
        Plant ``i`` is drawn from ``SeedSequence([seed, i])``.
    reference : str
        Scenario or log, as ``simulate -r``.
    n : int, optional
        Number of plants (the count of ``plants`` by default).
    perturb : list of str, optional
        ``NAME=±P%`` items (``a22``, ``A[2,1]``, 1-based; ``+-`` accepted).
    distribution : {"uniform", "normal"}
        Of ``perturb``; normal reads P as 3 sigma (truncated there).
    from_identification : bool
        Sample the identification block's full parameter covariance instead.
    sigma_limit : float
        Truncation of those samples, in standard deviations.
    plants : str or Path, optional
        A model spec or a directory of them: the population itself.
    extra_lag : str, optional
        ``"MIN:MAX"`` seconds: a first-order lag ``1 / (tau s + 1)`` at each plant's input,
        its time constant ``tau`` drawn uniformly from that range per plant.
    delay : str, optional
        ``"MIN:MAX"`` seconds: an input delay (third-order Padé) at each plant's input,
        drawn uniformly from that range per plant.
    actuator : str, optional
        The strut (B, L, M, N or O) whose profile a ``high-lift`` reference is.
    duration : float, optional
        Run length in s: the built-in reference's own length by default; a log reference
        is cut to it.
    disturbance : str, optional
        A load at every plant's input (input units): an expression of ``t``, or a log
        column ``FILE.parquet:COLUMN``.
    u_limits : (lo, hi), optional
        Saturation of the plant input in input units; the controller spec's by default (an
        override that differs from it is warned about in one line).
    quantization : float, optional
        Sensor resolution in output units; None (the default): none.
    noise_std : float
        Standard deviation of the white noise on the measured output, per sample (output
        units); 0 (the default): none.
    specs : sequence of str
        Requirements such as ``"nrte<=5"`` (NRTE in %).
    margins : bool
        Add phase, gain and small-gain margins to every row.
    workers : int, optional
        Worker processes of the embedded LocalCluster (one per core by default).
    scheduler : str, optional
        ``tcp://HOST:PORT`` of an existing Dask cluster.
    chunk : int, optional
        Plants per task (1000 by default).
    resume : bool
        Continue the sweep in ``output`` from its complete part files.
    dt : float, optional
        Sample time (s) of the runs; the controller's by default.
    progress : callable(done, total, elapsed), optional
        Called with the plants done, their total and the seconds elapsed: at the start,
        then as the chunks finish.

    Returns
    -------
    SweepResult
        ``directory``, ``summary`` (the dict of ``summary.json``), chunk counts, timing.

    Examples
    --------
    >>> res = sweep("ctrl.yaml", "B_catI.yaml", "out", seed=1, reference="step", n=100,
    ...             perturb=["a22=±20%"], specs=["nrte<=6"])  # doctest: +SKIP
    >>> res.summary["yield"]["nrte<=6"]  # doctest: +SKIP
    1.0
    """
    from .options import SweepOptions
    from .workflows.sweep import sweep_file

    options = SweepOptions(seed=seed, reference=reference, n=n, perturb=tuple(perturb or ()),
                           distribution=distribution, from_identification=from_identification,
                           sigma_limit=sigma_limit, plants=plants, extra_lag=extra_lag,
                           delay=delay, actuator=actuator, duration=duration,
                           disturbance=disturbance, u_limits=u_limits, quantization=quantization,
                           noise_std=noise_std, specs=tuple(specs or ()), margins=margins, dt=dt,
                           workers=workers, scheduler=scheduler, chunk=chunk, resume=resume)
    return sweep_file(controller, plant, output, options, progress=progress)


def wing_simulate(wing, controllers: dict, references: dict, *, t=None, duration: float | None = None,
                  coupling: float = 1.0, u_limits: dict | None = None, noise_std: float = 0.0,
                  seed: int | None = None, allow_unstable: bool = False):
    """Run every active strut's controller on the coupled wing, like ``atbmw wing simulate``.

    Parameters
    ----------
    wing : Wing, str or Path
        A wing (``at.load`` of a ``kind: wing`` spec) or its spec file.
    controllers : dict of str -> controller, str or Path
        One controller (UIE-LQG, LQG, PID, or its spec file) per active strut.
    references : dict of str -> str or (N,) array
        Per strut, a ``simulate -r`` form (``"high-lift"``, ``"step:5:1"``, a log
        ``"FILE:COLUMN"``) or samples on ``t``; a strut left out holds r = 0.
    t : (N,) array, optional
        The grid of array references (step: the controllers' dt).
    duration : float, optional
        Run length in s for the string forms.
    coupling : float
        The factor ``alpha`` on the passive members' and the skin's stiffness (0: none).
    u_limits : dict of str -> (lo, hi), optional
        Per strut, over the wing spec's saturation.
    noise_std : float
        Standard deviation of the sensor noise on every strut's stroke (mm), per sample;
        0 (the default): none.
    seed : int, optional
        Seed of that noise: one stream per strut, from ``SeedSequence(seed).spawn``.
    allow_unstable : bool
        Run an unstable linear loop anyway (with a warning).

    Returns
    -------
    MimoResult
        ``y``, ``u``, ``u_c``, ``d_e_hat``, ``r`` (N, n struts), ``outputs`` (the profile).

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> wing = at.load("configs/wing/prototype.yaml")
    >>> ctrls = {n: at.design_uie_lqg(wing.actuators[n]) for n in wing.struts}
    >>> run = at.wing_simulate(wing, ctrls, {"B": "step:2:0.5"}, duration=8.0)
    >>> run.channels, round(float(run.y[-1, 0]), 2)
    (('B', 'L', 'M', 'N', 'O'), 2.0)
    """
    import numpy as np

    from .options import WingSimulateOptions
    from .workflows.wing import checked_controllers, run_wing, wing_references

    wing = _loaded(wing, ("wing",))
    ctrls = list(checked_controllers(
        wing, {k: _loaded(v) for k, v in controllers.items()},
        {k: v for k, v in controllers.items() if isinstance(v, (str, Path))}).values())
    options = WingSimulateOptions(coupling=coupling, duration=duration, u_limits=dict(u_limits or {}),
                                  noise_std=noise_std, seed=seed, allow_unstable=allow_unstable)
    forms = {k: v for k, v in references.items() if isinstance(v, str)}
    arrays = {k: np.asarray(v, dtype=float) for k, v in references.items() if not isinstance(v, str)}
    if arrays and forms:
        from .errors import DataError

        raise DataError("give every reference as a form or every one as samples on t",
                        field="references")
    if arrays:
        grid = np.asarray(t, dtype=float)
        R = np.zeros((grid.size, len(wing.struts)))
        for j, name in enumerate(wing.struts):
            if name in arrays:
                R[:, j] = arrays[name]
    else:
        grid, R, _ = wing_references(wing.struts, forms, duration=duration, dt=float(ctrls[0].dt))
    return run_wing(wing, ctrls, grid, R, options)
