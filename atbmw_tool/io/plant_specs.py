"""Plant specs beyond ``kind: state_space`` and their conversion: the zero-pole-gain model
(``kind: zpk``, loaded as a balanced real realization) and the nonlinear pneumatic cylinder
(``kind: pneumatic_cylinder``)."""

from __future__ import annotations

from dataclasses import fields
from typing import Literal

from pydantic import Field

from ..errors import AtbmwError
from ..simulation.pneumatic import PneumaticCylinder, PneumaticParameters
from .specs import (Description, Label, Number, ProvenanceBlock, SchemaVersion, Strict, ZpkSpec,
                    given, spec_header)

__all__ = ["PneumaticParametersSpec", "PneumaticCylinderSpec", "cylinder_from_spec",
           "spec_from_cylinder", "model_from_zpk_spec"]

_DEFAULTS = PneumaticParameters()


def _num(name: str, desc: str):
    return Field(getattr(_DEFAULTS, name), description=desc)


class PneumaticParametersSpec(Strict):
    """Parameters of the double-acting cylinder and its proportional valve (SI units).

    Defaults (see ``atbmw_tool.simulation.pneumatic.PneumaticParameters`` for the references).
    """

    bore: Number = _num("bore", "bore diameter [m]")
    rod_diameter: Number = _num("rod_diameter", "rod diameter [m]")
    double_rod: bool = Field(_DEFAULTS.double_rod, description="through-rod cylinder (equal areas)")
    stroke: Number = _num("stroke", "stroke [m]")
    mass: Number = _num("mass", "moving mass [kg]")
    viscous_friction: Number = _num("viscous_friction", "viscous friction beta [N s/m]")
    supply_pressure: Number = _num("supply_pressure", "absolute supply pressure [Pa]")
    atmospheric_pressure: Number = _num("atmospheric_pressure", "absolute exhaust pressure [Pa]")
    null_pressure: Number = _num("null_pressure", "chamber pressure at valve null [Pa]")
    temperature: Number = _num("temperature", "air temperature [K]")
    gas_constant: Number = _num("gas_constant", "specific gas constant of air [J/(kg K)]")
    polytropic_index: Number = _num("polytropic_index", "1.4 adiabatic, 1.0 isothermal")
    dead_volume_a: Number = _num("dead_volume_a", "dead volume of chamber a [m^3]")
    dead_volume_b: Number = _num("dead_volume_b", "dead volume of chamber b [m^3]")
    valve_max_area: Number = _num("valve_max_area", "orifice area fully open at max_voltage [m^2]")
    valve_leakage: Number = _num("valve_leakage", "null leakage as a fraction of valve_max_area")
    max_voltage: Number = _num("max_voltage", "valve command limit [V]")
    critical_pressure_ratio: Number = _num("critical_pressure_ratio", "ISO 6358 b")
    root_band: Number = _num("root_band", "orifice-law regularisation band")


class PneumaticCylinderSpec(Strict):
    """``kind: pneumatic_cylinder``: the nonlinear plant of the paper's Section IV.

    States (x, v, p_a, p_b) in m, m/s, Pa, Pa; input valve command [V]; output rod
    position [mm]; disturbance: load force [N].
    """

    schema_version: SchemaVersion
    kind: Literal["pneumatic_cylinder"] = Field(description="`pneumatic_cylinder`.")
    name: Label = None
    description: Description = None
    parameters: PneumaticParametersSpec = Field(default_factory=PneumaticParametersSpec,
        description="The cylinder's and the valve's physical parameters (each omitted one "
                    "takes the built-in cylinder's).")
    references: dict[str, str] = Field(default_factory=dict,
                                       description="where each parameter value comes from")
    initial_position_mm: Number = Field(75.0, description="rest position at t = 0 [mm]")
    provenance: ProvenanceBlock = None


def cylinder_from_spec(spec: PneumaticCylinderSpec) -> PneumaticCylinder:
    try:
        params = PneumaticParameters(**spec.parameters.model_dump())
        cyl = PneumaticCylinder(params, rest_position_mm=float(spec.initial_position_mm))
    except AtbmwError as exc:
        raise exc.with_context(field="parameters") from None
    try:
        cyl.initial_state()  # validates the position against the stroke
    except AtbmwError as exc:
        exc.field = "initial_position_mm"
        raise
    return cyl


def spec_from_cylinder(cyl: PneumaticCylinder, *, name: str | None = None,
                       description: str | None = None, references: dict | None = None,
                       prov: dict | None = None) -> dict:
    return {**spec_header("pneumatic_cylinder", name, description),
            "parameters": {f.name: getattr(cyl.params, f.name) for f in fields(cyl.params)},
            **given(references=references), "initial_position_mm": cyl.rest_position_mm,
            **given(provenance=prov)}


def model_from_zpk_spec(spec: ZpkSpec):
    """The :class:`~atbmw_tool.models.StateSpaceModel` of a ``kind: zpk`` spec.

    Realized by :func:`atbmw_tool.lti.zpk.zpk_realization` (balanced real sections), with
    the spec's delay, channels and operating point.

    Examples
    --------
    >>> spec = ZpkSpec(schema_version=1, kind="zpk", poles=[0.0, -14.75], gain=11.36,
    ...                delay=0.003, input={"name": "u", "unit": "V"},
    ...                output={"name": "y", "unit": "mm"})
    >>> m = model_from_zpk_spec(spec)
    >>> m.n_states, m.delay, sorted(m.poles.real.round(9).tolist())
    (2, 0.003, [-14.75, 0.0])
    """
    from ..lti.zpk import zpk_realization
    from ..models import Signal, StateSpaceModel

    A, B, C, D = zpk_realization(spec.roots("zeros"), spec.roots("poles"), spec.gain)
    op = spec.operating_point
    return StateSpaceModel(A=A, B=B, C=C, D=D, name=spec.name, delay=spec.delay,
                           input=Signal(spec.input.name, spec.input.unit),
                           output=Signal(spec.output.name, spec.output.unit),
                           u0=op.input if op else 0.0, y0=op.output if op else 0.0)


def spec_classes() -> dict:
    """Name -> pydantic class of every spec kind, for JSON Schema export.

    Examples
    --------
    >>> sorted(spec_classes())
    ['actuators', 'controller', 'design_config', 'model', 'pid', 'pneumatic_cylinder', 'wing', 'zpk']
    """
    from . import specs as S
    from .actuators_spec import ActuatorsSpec
    from .wing_spec import WingSpec

    return {"model": S.ModelSpec, "design_config": S.DesignConfigSpec,
            "controller": S.ControllerSpec, "pid": S.PidSpec,
            "pneumatic_cylinder": PneumaticCylinderSpec, "actuators": ActuatorsSpec,
            "zpk": S.ZpkSpec, "wing": WingSpec}
