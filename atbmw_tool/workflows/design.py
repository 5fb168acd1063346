"""Path-in, path-out steps behind the CLI commands.

Each step validates its inputs, attributes errors to the file they come from, and
writes its outputs atomically.
"""

from __future__ import annotations
import math
from dataclasses import replace
from pathlib import Path
from ..synthesis import design_uie_lqg
from ..errors import AtbmwError
from ..io.atomic import check_output_path, write_text_atomic
from ..io.convert import load, provenance, save


_WEIGHT_FIELDS = ("lqi", "kalman", "uie")


def _check_dt(dt: float) -> None:
    from ..errors import DesignError

    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 0 < dt <= 10.0):
        raise DesignError(f"the sample time must be in (0, 10] s, got {dt}", field="--dt")


def named_after_file(model, path):
    """The model, named after its file when its spec gives no name (warnings name it)."""
    return model if model.name else model.replace(name=Path(path).stem)


def design_file(model_path: Path, output: Path, config_path: Path | None = None, *,
                kind: str = "uie-lqg", command: str | None = None, dt: float = 0.001,
                u_limits=None):
    """Design a controller from a model spec (and optional design config) into ``output``.

    ``dt`` is the sample time (s) the controller is meant to run at; it is recorded in the
    spec (``check`` gates the delay margin on it, ``simulate`` runs at it). ``u_limits`` is
    the actuator's saturation, recorded for ``simulate``, ``export``, ``replay`` and ``sweep``.
    """
    from ..options import check_u_limits

    check_output_path(output)
    _check_dt(dt)
    u_limits = check_u_limits(u_limits, field="--u-limits")
    nominal = named_after_file(load(model_path, expect=("state_space",)), model_path)
    cfg = load(config_path, expect=("design_config",)) if config_path else None
    try:
        ctrl = design_uie_lqg(nominal, cfg, uie=kind != "lqg")
    except AtbmwError as exc:
        is_weight = bool(exc.field) and exc.field.split(".")[0] in _WEIGHT_FIELDS
        source = config_path if (is_weight and config_path) else model_path
        raise exc.with_context(source=str(source)) from None
    ctrl = replace(ctrl, dt=float(dt), u_limits=u_limits)
    inputs = [model_path] + ([config_path] if config_path else [])
    save(ctrl, output, prov=provenance(inputs, command))
    return ctrl


def check_gates(*, min_phase_margin: float = 30.0, min_gain_margin: float = 6.0,
                max_sensitivity: float = 2.0, min_delay_margin: float | None = None,
                continuous: bool = False, u_noise_rms: float | None = None,
                overshoot: float | None = None):
    """The :class:`~atbmw_tool.analysis.loop_check.CheckGates` of ``atbmw check``'s options.

    Degrees, dB both ways, Ms, seconds (``min_delay_margin=None``: twice the spec's ``dt``);
    ``u_noise_rms`` in input units, ``overshoot`` in % of the linear sampled loop's step
    (None: not gated). A value that is not a finite number >= 0 is a one-line DesignError.

    Examples
    --------
    >>> check_gates(overshoot=10).overshoot
    10.0
    """
    from ..analysis.loop_check import CheckGates

    return CheckGates(min_phase_margin=min_phase_margin, min_gain_margin=min_gain_margin,
                      max_sensitivity=max_sensitivity, min_delay_margin=min_delay_margin,
                      continuous=continuous, u_noise_rms=u_noise_rms, overshoot=overshoot)


def recorded_noise_std(controller) -> float | None:
    """The measurement noise std a controller spec was designed for (``spec.targets.noise_std``,
    written by design by targets with ``--noise-std``); None for an object or a spec without it.

    Examples
    --------
    >>> recorded_noise_std("datasets/paper/models/B_catI.yaml") is None
    True
    """
    if not isinstance(controller, (str, Path)):
        return None
    from ..errors import DataError
    from ..io.convert import load_spec

    _, spec = load_spec(controller)
    record = getattr(spec, "spec", None)
    targets = record.get("targets") if isinstance(record, dict) else None
    value = targets.get("noise_std") if isinstance(targets, dict) else None
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not (math.isfinite(value) and value >= 0):
        raise DataError(f"the recorded noise std must be a finite number >= 0, got {value!r}",
                        source=str(controller), field="spec.targets.noise_std",
                        hint="give --noise-std, or design again with --noise-std")
    return float(value)


def check_file(controller_path: Path, plant_path: Path, *, gates=None,
               noise_std: float | None = None):
    """Stability, practical gates and (A.16) of a controller spec (any kind) on a plant spec.

    ``gates`` are the thresholds (:func:`check_gates`; its defaults when omitted), judged on
    the sampled loop at the spec's ``dt`` unless ``gates.continuous``. The overshoot and the
    noise-to-u rms of the linear sampled loop are always computed; the rms is for
    ``noise_std`` (output units), else for the std the spec records
    (:func:`recorded_noise_std`), else per unit of noise. Returns a
    :class:`~atbmw_tool.analysis.loop_check.LoopCheck`; its ``warnings`` are emitted as
    :class:`~atbmw_tool.errors.AtbmwWarning` (one line each in the CLI).
    """
    import warnings

    from ..analysis.loop_check import check_loop
    from ..errors import AtbmwWarning

    gates = gates if gates is not None else check_gates()
    source = "--noise-std"
    if noise_std is None:
        noise_std, source = recorded_noise_std(controller_path), "recorded in the spec"
    ctrl, plant = _controller_and_plant(controller_path, plant_path)
    try:
        res = check_loop(ctrl, plant, gates=gates, noise_std=noise_std, noise_source=source)
    except AtbmwError as exc:
        src = controller_path if exc.field == "--u-noise-rms" else plant_path
        raise exc.with_context(source=str(src) if isinstance(src, (str, Path)) else None) from None
    for w in res.warnings:
        warnings.warn(w, AtbmwWarning, stacklevel=2)
    return res


def _controller_and_plant(controller, plant):
    """The controller and the plant of a check, each a spec file or an object (the API's),
    with their units checked (a python-control plant is converted, unitless)."""
    from ..models import as_model
    from ..simulation.loop_inputs import check_nominal_units
    from .simulate import check_controller_units

    ctrl = load(controller, expect=("uie_lqg", "lqg", "pid")) if isinstance(controller, (str, Path)) \
        else controller
    if isinstance(plant, (str, Path)):
        model = load(plant, expect=("state_space",))
    else:
        model = as_model(plant, field="plant")
    if isinstance(controller, (str, Path)) and isinstance(plant, (str, Path)):
        check_controller_units(controller, plant, model)
    else:
        from ..errors import DataError

        check_nominal_units(getattr(ctrl, "nominal_model", None), model, error=DataError,
                            plant_name=str(plant) if isinstance(plant, (str, Path)) else None,
                            source=str(plant) if isinstance(plant, (str, Path)) else None)
    return ctrl, model


def recovery_file(controller_path: Path, plant_path: Path, *, u_limits=None, max_step: float,
                  settling_time: float | None = None, max_overshoot: float | None = None):
    """``atbmw check --max-step A``: recovery from saturation on the spec's nominal model (when
    it records one) and the plant (:func:`~atbmw_tool.simulation.recovery.check_recovery`).

    ``u_limits`` defaults to the limits the spec records; without either it is bad input.
    """
    from ..errors import DataError
    from ..io.convert import load_spec, model_from_spec
    from ..simulation.recovery import MAX_OVERSHOOT, SETTLING_TIME, RecoveryTargets, check_recovery
    from .simulate import check_controller_units

    ctrl = load(controller_path, expect=("uie_lqg", "lqg", "pid"))
    limits = ctrl.u_limits if u_limits is None else u_limits
    if limits is None:
        raise DataError("the recovery check needs the actuator's limits: the spec records none",
                        source=str(controller_path), field="--u-limits",
                        hint="give --u-limits LO HI, or design with --u-limits")
    targets = RecoveryTargets(u_limits=limits, max_step=max_step,
                              settling_time=SETTLING_TIME if settling_time is None else settling_time,
                              max_overshoot=MAX_OVERSHOOT if max_overshoot is None else max_overshoot)
    _, spec = load_spec(controller_path)
    plants = {}
    if getattr(spec, "nominal_model", None) is not None:
        plants["nominal"] = model_from_spec(spec.nominal_model)
    plant = load(plant_path, expect=("state_space",))
    check_controller_units(controller_path, plant_path, plant)
    plants[Path(plant_path).stem] = plant
    try:
        return check_recovery(ctrl, plants, targets)
    except AtbmwError as exc:
        raise exc.with_context(source=str(controller_path)) from None


def write_schemas(output: Path) -> list[Path]:
    """Write one JSON Schema per spec kind into ``output`` (created if missing).

    Parameters
    ----------
    output : Path
        Directory for ``<kind>.schema.json``.

    Returns
    -------
    list of Path
        The files written.
    """
    import json

    from ..io.plant_specs import spec_classes

    output.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, cls in spec_classes().items():
        doc = cls.model_json_schema()
        doc["$schema"] = "https://json-schema.org/draft/2020-12/schema"
        doc["title"] = f"atbmw {name} spec"
        paths.append(write_text_atomic(output / f"{name}.schema.json", json.dumps(doc, indent=2) + "\n"))
    return paths
