"""Path-in, path-out steps behind the CLI commands.

Each step validates its inputs, attributes errors to the file they come from, and
writes its outputs atomically.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

from .. import stop
from ..errors import AtbmwError, DataError, ExpressionError, SimulationError
from ..io.atomic import check_output_path
from ..io.convert import load, provenance, save
from ..options import SimulateOptions
from .export_spec import pick_limits


_LOG_SUFFIXES = (".parquet", ".csv")


def _is_file(text: str) -> bool:
    # An expression can be longer than a file name may be (OSError) or contain NUL (ValueError).
    try:
        return bool(text) and Path(text).is_file()
    except (OSError, ValueError):
        return False


def _file_and_column(text: str) -> tuple[str, str | None] | None:
    """``FILE`` or ``FILE:COLUMN`` when ``text`` names a log, else None (a scenario/expression)."""
    if Path(text).suffix.lower() in _LOG_SUFFIXES or _is_file(text):
        return text, None
    head, sep, col = text.rpartition(":")
    if sep and Path(head).suffix.lower() in _LOG_SUFFIXES:
        return head, col
    return None


def _reference(reference: str, *, actuator, duration, dt, unit=None):
    """(t, r, source description) from a scenario name or a log file with columns t, r.

    ``unit`` is the plant's output unit; a log whose ``r`` records another unit is refused.
    """
    from ..io.logs import read_log
    from ..simulation.references import scenario

    if _file_and_column(reference) is None:
        t, r = scenario(reference, duration=duration, dt=dt, actuator=actuator)
        return t, r, None
    log = read_log(reference)
    t, _ = log.time_seconds("t")
    r = log.column("r")
    if unit is not None and log.unit("r") and log.unit("r") != unit:
        raise DataError(f"reference column 'r' has unit '{log.unit('r')}', the plant output unit "
                        f"'{unit}'", source=reference, field="r",
                        hint=f"convert the reference to {unit}")
    from ..io.logs import _finite_columns

    _finite_columns({"t": t, "r": r}, reference)
    import numpy as np

    if np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise DataError(f"t is not strictly increasing at row {k + 1}", source=reference, field="t")
    if duration is not None:
        if t[-1] - t[0] < duration - 1e-9:
            raise DataError(f"reference lasts {t[-1] - t[0]:.6g} s, shorter than the requested "
                            f"duration {duration:.6g} s", source=reference, field="t",
                            hint="shorten --duration or extend the reference")
        keep = t <= t[0] + duration + 1e-9
        t, r = t[keep], r[keep]
    return (*_on_run_grid(t, r, dt, reference), reference)


def _on_run_grid(t, r, dt, source):
    """A reference log sampled at another rate than the run is resampled, and says so."""
    import warnings

    from ..errors import AtbmwWarning
    from ..timegrid import grid_step_mismatch, resampled_onto

    why = grid_step_mismatch(t, dt)
    if why is None:
        return t, r
    warnings.warn(f"{source}: {why}; the reference is resampled linearly onto the run's "
                  f"{dt:.6g} s grid", AtbmwWarning, stacklevel=3)
    return resampled_onto(t, r, dt)


def _disturbance_arg(text: str | None, t_ref):
    """An Expression, or an array from FILE:COLUMN, or None."""
    if text is None:
        return None, None
    if not text.strip():
        raise DataError("empty expression", field="--disturbance",
                        hint="give an expression of t such as '0.5*sin(2*t)', or FILE:COLUMN")
    from ..io.logs import read_log
    from ..simulation.expressions import parse_expression

    file_col = _file_and_column(text)
    if file_col is not None:
        path, col = file_col
        log = read_log(path)
        d = log.column(col or "d")
        t, _ = log.time_seconds("t")
        import numpy as np

        return (lambda tt: np.interp(tt, t, d)), path
    try:
        return parse_expression(text), None
    except AtbmwError as exc:
        raise exc.with_context(field="--disturbance") from None


def simulate_file(controller_path: Path, plant_path: Path, reference: str, output: Path,
                  options: SimulateOptions = SimulateOptions(), *, command: str | None = None):
    """Simulate a controller spec on a plant spec and write the log (.parquet or .csv).

    ``options.run.dt`` defaults to the controller's sample time. On an LTI plant the
    closed-loop poles come first: an unstable loop is refused (nothing written) unless
    ``options.allow_unstable``, and then simulated with a warning. A nonlinear plant's run
    whose state leaves the documented bound
    (:data:`atbmw_tool.simulation.stability.STATE_BOUND`) is refused.

    The saturation is the one the spec records unless ``options.run.u_limits`` overrides it
    (an override that differs is warned about in one line). A run that winds up
    (:mod:`atbmw_tool.simulation.saturation`) is warned about in one line; see
    :func:`saturation_of` for its fractions. ``options.y0`` starts the plant at rest there
    and the controller bumplessly (:class:`~atbmw_tool.simulation.loop_inputs.StartState`);
    a scenario reference is then moved to start at ``y0`` (``-r step:5 --y0 10`` steps from
    10 to 15), a log's is used as recorded.

    With ``options.scenario`` (``"wind-tunnel"`` or a scenario spec file), ``reference`` is
    ``high-lift`` (Case 1) or ``case2`` and the load, precision and seed come from the
    scenario (:mod:`atbmw_tool.simulation.scenarios`); ``options.wind=False`` runs Group 1
    (no load).

    Parameters
    ----------
    controller_path, plant_path : Path
        The controller spec (uie_lqg, lqg or pid) and the plant spec.
    reference : str
        A scenario (``step:5``, ``high-lift``, ...) or a log with columns t, r.
    output : Path
        The log to write (.parquet or .csv).
    options : SimulateOptions
        The command's options.
    command : str, optional
        The command line, for the log's provenance.
    """
    from ..simulation.warm import start_lti_kernel

    start_lti_kernel()  # loads (or compiles) the kernel while the inputs below are read
    from ..io.convert import load_plant
    from ..io.logs import check_log_path
    from ..models import StateSpaceModel
    from ..simulation.loop_inputs import plant_units
    from ..simulation.stability import check_state_bound

    check_output_path(output)
    check_log_path(output)
    ctrl = load(controller_path, expect=("uie_lqg", "lqg", "pid"))
    plant = load_plant(plant_path)
    check_controller_units(controller_path, plant_path, plant)
    dt = float(ctrl.dt) if options.run.dt is None else options.run.dt
    lti = isinstance(plant, StateSpaceModel)
    if lti and not options.allow_unstable:
        _refuse_unstable(ctrl, plant, controller_path, plant_path, dt=dt, mode=options.run.mode)
    run = replace(options.run, dt=dt, u_limits=pick_limits(ctrl, options.run.u_limits).limits)
    stop.check("simulate")
    if options.scenario is not None:
        res, seed, disturbance, dist_src = _simulate_scenario(ctrl, plant, plant_path, reference,
                                                              options, run)
        ref_src = None
    else:
        res, ref_src, dist_src = _simulate_plain(ctrl, plant, plant_path, reference, options, run)
        seed, disturbance = run.seed, options.disturbance
    if not lti:
        check_state_bound(res.t, res.plant_states, names=tuple(getattr(plant, "state_names", ())))
    _warn_wind_up(res, plant_units(plant)[1])
    from .rest_noise import noise_at_rest

    noise = noise_at_rest(res, ctrl, plant)
    if noise is not None:
        res.info["noise_at_rest"] = noise
    write_simulation_log(output, res, (ctrl, plant),
                         RunSources(controller_path, plant_path, ref_src, dist_src),
                         RunRecord(reference, options.actuator, disturbance, seed), command)
    return res


class RunSources(NamedTuple):
    """The files a run read: the two specs, the reference and the disturbance logs (or None).

    Attributes
    ----------
    controller, plant : Path
        The controller and plant spec files.
    reference, disturbance : str, optional
        The reference and disturbance logs, when the run read them.

    Examples
    --------
    >>> from pathlib import Path
    >>> import atbmw_tool as at
    >>> at.RunSources(Path("ctrl.yaml"), Path("B_catII.yaml")).reference is None
    True
    """

    controller: Path
    plant: Path
    reference: str | None = None
    disturbance: str | None = None


class RunRecord(NamedTuple):
    """What a simulation log's metadata records of the run: its reference, actuator,
    disturbance and noise seed as given, and the label a report names it by (if any).

    Attributes
    ----------
    reference : str
        The reference as given (a scenario name or a log).
    actuator, disturbance : str, optional
    seed : int, optional
        The noise seed.
    label : str, optional
        The name reports give the run.

    Examples
    --------
    >>> import atbmw_tool as at
    >>> at.RunRecord("high-lift", actuator="B", label="UIE-LQG").label
    'UIE-LQG'
    """

    reference: str
    actuator: str | None = None
    disturbance: str | None = None
    seed: int | None = None
    label: str | None = None


def saturation_of(res):
    """The :class:`~atbmw_tool.simulation.saturation.SaturationSummary` of a simulated run."""
    from ..simulation.saturation import saturation_summary

    return saturation_summary(res.t, res.y - res.r, res.u, res.info.get("u_limits"))


def _warn_wind_up(res, unit: str) -> None:
    import warnings

    from ..errors import AtbmwWarning

    line = saturation_of(res).warning(unit)
    if line:
        warnings.warn(line, AtbmwWarning, stacklevel=3)


def _refuse_unstable(ctrl, plant, controller_path, plant_path, *, dt: float, mode: str) -> None:
    """An unstable closed loop on an LTI plant is refused before any work (one line, exit 1)."""
    from ..simulation.stability import closed_loop_stability

    try:
        loop = closed_loop_stability(ctrl, plant, dt=dt, mode=mode)
    except AtbmwError as exc:
        raise exc.with_context(source=str(plant_path)) from None
    if not loop.stable:
        raise SimulationError(f"{loop.message}; nothing was simulated", source=str(controller_path),
                              hint=f"on {plant_path}; pass --allow-unstable to run it anyway")


def _simulate_plain(ctrl, plant, plant_path, reference, options, run):
    """A run without a scenario: (SimResult, reference file or None, disturbance file or None).

    ``options``: the command's :class:`SimulateOptions`; ``run``: its loop options with the
    sample time and the limits resolved."""
    from ..simulation.engine import StartState, plant_units, simulate

    t, r, ref_src = _reference(reference, actuator=options.actuator, duration=options.duration,
                               dt=run.dt, unit=plant_units(plant)[1])
    y0 = options.y0
    if y0 is not None and ref_src is None:
        r = r + y0  # a scenario starts where the actuator rests (a log's r is used as recorded)
    dist, dist_src = _disturbance_arg(options.disturbance, t)
    try:
        res = simulate(ctrl, plant, t, r, disturbance=dist, options=run, start=StartState(y0=y0))
    except ExpressionError as exc:
        raise exc.with_context(field="--disturbance") from None
    except AtbmwError as exc:
        about_plant = exc.field and (exc.field.endswith(".unit") or exc.field in ("A", "B", "C", "D"))
        src = plant_path if about_plant else None
        raise exc.with_context(source=str(src) if src else None) from None
    return res, ref_src, dist_src


def default_scenario_duration(reference: str) -> float:
    """Seconds of a wind-tunnel run: 60 for ``high-lift`` (Case 1), 30 for ``case2``."""
    return 60.0 if reference == "high-lift" else 30.0


def _simulate_scenario(ctrl, plant, plant_path, reference, options, run):
    """A wind-tunnel run: (SimResult, the run's seed, a load description, the spec file).

    ``options``: the command's :class:`SimulateOptions` (the flags a scenario refuses are
    read there); ``run``: its loop options with the sample time and the limits resolved."""
    import numpy as np

    from ..io.scenario_spec import default_wind_tunnel_spec, load_wind_tunnel_scenario
    from ..simulation.scenarios import (CASES, aerodynamic_load, run_seed, simulate_wind_tunnel,
                                        wind_reference)
    from ..timegrid import check_run_length

    scenario, actuator, wind, dt = options.scenario, options.actuator, options.wind, run.dt
    given = options.run
    others = {"--disturbance": options.disturbance, "--quantization": given.quantization,
              "--noise-std": given.noise_std or None, "--u-limits": given.u_limits,
              "--y0": options.y0, "--mode continuous": None if given.mode == "discrete" else given.mode}
    spec = default_wind_tunnel_spec() if scenario == "wind-tunnel" else Path(scenario)
    if scenario != "wind-tunnel" and not _is_file(scenario):
        raise DataError(f"unknown scenario {scenario!r}", field="--scenario",
                        hint="give 'wind-tunnel' or a scenario spec file (kind: wind_tunnel_scenario)")
    sc = load_wind_tunnel_scenario(spec)
    for flag, value in others.items():
        if value is not None:
            raise DataError(f"{flag} cannot be combined with --scenario", field=flag,
                            hint="the scenario spec sets the load, the precision and the dither")
    if reference not in CASES:
        raise DataError(f"the wind-tunnel scenario runs -r {' or -r '.join(CASES)}, not {reference!r}",
                        field="--reference")
    if actuator is None:
        raise DataError("the wind-tunnel scenario needs an actuator", field="--actuator",
                        hint="give --actuator B (or L, M, N, O)")
    duration = options.duration
    T = default_scenario_duration(reference) if duration is None else float(duration)
    if not (np.isfinite(T) and T > 0):
        raise DataError(f"duration must be positive, got {duration}", field="--duration")
    check_run_length(T, dt)
    t = np.arange(int(round(T / dt)) + 1) * dt
    try:
        r = wind_reference(reference, actuator, t, sc)
        load = aerodynamic_load(sc if wind else sc.replace(wind_speed=0.0), reference, actuator, t)
        seed = run_seed(sc, actuator, "A", 0) if run.seed is None else int(run.seed)
        res = simulate_wind_tunnel(ctrl, plant, t, r, load=load, scenario=sc, seed=seed, options=run)
    except AtbmwError as exc:
        about_plant = exc.field and (exc.field.endswith(".unit") or exc.field in ("A", "B", "C", "D", "plant"))
        raise exc.with_context(source=str(plant_path) if about_plant else None) from None
    what = f"wind-tunnel scenario {spec} ({sc.wind_speed if wind else 0.0:g} m/s)"
    return res, seed, what, str(spec)


def write_simulation_log(output, res, loop, sources: RunSources, described: RunRecord,
                         command: str | None) -> Path:
    """Write the run ``res`` as the log ``atbmw simulate -o OUTPUT`` writes.

    Its columns carry their units (the plant's input and output units, ``state`` for the
    observer's states); its metadata records the controller and plant specs of ``sources``
    (path and sha256), ``described``, the run's options and the provenance of every file the
    run read, with the ``command`` line. ``loop`` is the ``(controller, plant)`` that ran.

    Parameters
    ----------
    output : str or Path
        The log to write (``.parquet``, ``.csv`` or ``.mat``).
    res : SimResult
        The run: its signals become the log's columns.
    loop : (controller, plant)
        What ran.
    sources : RunSources
        The controller and plant spec files (path and sha256 recorded) and the other files
        the run read.
    described : RunRecord
        How the run was set up (reference, disturbance, options), recorded in the metadata.
    command : str or None
        The command line recorded in the provenance.

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np, atbmw_tool as at
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> plant = at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [10]], C=[[1, 0]])
    >>> ctrl = at.design_uie_lqg(plant)
    >>> _ = at.save(ctrl, d / "ctrl.yaml"), at.save(plant, d / "plant.yaml")
    >>> t = np.arange(1001) * 1e-3
    >>> res = at.simulate(ctrl, plant, t, np.ones_like(t))
    >>> at.write_simulation_log(d / "run.parquet", res, (ctrl, plant),
    ...                         at.RunSources(d / "ctrl.yaml", d / "plant.yaml"),
    ...                         at.RunRecord("step"), "atbmw simulate").name
    'run.parquet'
    """
    from ..io.convert import sha256_file
    from ..io.logs import write_log
    from ..simulation.loop_inputs import plant_units

    ctrl, plant = loop
    controller_path, plant_path = sources.controller, sources.plant

    u_unit, y_unit = plant_units(plant)
    d_unit = getattr(plant, "force_unit", u_unit)
    units = {"t": "s", "r": y_unit, "y": y_unit, "y_meas": y_unit, "u": u_unit, "u_c": u_unit,
             "d_e_hat": u_unit, "d": d_unit}
    cols = res.columns()
    units.update({k: "state" for k in cols if k.startswith("x_hat_")})
    inputs = [controller_path, plant_path] + [Path(f) for f in (sources.reference, sources.disturbance)
                                              if f]
    meta = {"kind": "simulation", **({"label": described.label} if described.label else {}),
            "controller": {"path": str(controller_path),
                                                 "sha256": sha256_file(controller_path),
                                                 "kind": getattr(ctrl, "kind", "pid")},
            "plant": {"path": str(plant_path), "sha256": sha256_file(plant_path)},
            "reference": described.reference, "actuator": described.actuator,
            "disturbance": described.disturbance, "seed": described.seed,
            "options": {k: v for k, v in res.info.items() if k != "noise_at_rest"},
            "provenance": provenance(inputs, command)}
    if res.info.get("noise_at_rest") is not None:
        meta["noise_at_rest"] = res.info["noise_at_rest"].as_dict()
    return write_log(output, cols, units=units, metadata=meta)


def check_controller_units(controller_path, plant_path, plant) -> None:
    """The plant's units must be those of the nominal model the controller spec records.

    Every controller kind may record it (a PID from ``tune-pid`` does); one without is not
    checked.
    """
    from ..io.convert import load_spec
    from ..simulation.loop_inputs import check_nominal_units

    _, spec = load_spec(controller_path)
    check_nominal_units(getattr(spec, "nominal_model", None), plant, error=DataError,
                        plant_name=str(plant_path), controller_name=str(controller_path),
                        nominal_name=f"the model {controller_path} was designed from",
                        source=str(plant_path))


def linearize_plant(plant, *, position_mm: float | None = None, u0: float = 0.0,
                    force0: float = 0.0, source: str | None = None):
    """``(model, description)``: a nonlinear plant linearized at an operating point.

    The one implementation behind ``atbmw linearize`` and :func:`atbmw_tool.api.linearize`.
    """
    try:
        x0 = plant.initial_state(position_mm)
        model = plant.linearize(x0, u0, force0)
    except AtbmwError as exc:
        raise exc.with_context(source=source) from None
    from ..simulation.pneumatic import LINEAR_STATE_UNITS

    pos = plant.rest_position_mm if position_mm is None else position_mm
    desc = (f"Linearization of {source or 'the plant'} at x = {pos:g} mm, v = 0, p_a = p_b = "
            f"{plant.params.null_pressure:g} Pa, u = {u0:g} V, F_L = {force0:g} N. "
            f"States: {', '.join(f'{n} [{u}]' for n, u in zip(plant.state_names, LINEAR_STATE_UNITS))}.")
    return model, desc


def linearize_file(plant_path: Path, output: Path, *, position_mm: float | None = None,
                   u0: float = 0.0, force0: float = 0.0, command: str | None = None):
    """Linearize a nonlinear plant spec at an operating point into a model spec."""
    check_output_path(output)
    plant = load(plant_path, expect=("pneumatic_cylinder",))
    model, desc = linearize_plant(plant, position_mm=position_mm, u0=u0, force0=force0,
                                  source=str(plant_path))
    save(model.replace(name=f"{Path(plant_path).stem}_linearized"), output, description=desc,
         prov=provenance([plant_path], command))
    return model
