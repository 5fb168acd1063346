"""``actuators.yaml`` of an ``atbmw init`` project: the pydantic model and its loader.

Every block maps one to one onto a command's options (``identify``, ``design`` by targets,
``simulate``), and every value is validated when the file is read, by the same functions
the commands use (:func:`~atbmw_tool.options.check_simulation_options`, the identification
choices, :class:`~atbmw_tool.tuning.targets.DesignTargets`), so a misspelt key or a bad
value stops ``atbmw init --makefile`` (:func:`atbmw_tool.workflows.init.load_actuators`) (and so ``make``) with one line naming the field,
before any stage runs. Unknown keys are refused with the closest allowed one.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from .specs import Number, PositiveNumber, Strict

__all__ = ["ActuatorsSpec", "ActuatorSpec", "ACTUATOR_NAME"]

#: Actuator names: they name make targets and build folders.
ACTUATOR_NAME = r"^[A-Za-z0-9][A-Za-z0-9_-]*$"

Text = Annotated[str, Field(min_length=1, max_length=500)]
Unit = Annotated[str, Field(min_length=1, max_length=40)]


def _check(fn, *args, **kwargs):
    """Run one of the commands' validators; its error becomes the field's (pydantic) error."""
    from ..errors import AtbmwError

    try:
        return fn(*args, **kwargs)
    except AtbmwError as exc:
        where = f"{exc.field.lstrip('-').replace('-', '_')}: " if exc.field else ""
        raise ValueError(where + exc.message + (f" ({exc.hint})" if exc.hint else "")) from None


class Columns(Strict):
    """Column names of the actuator's log."""

    time: Text = "t"
    input: Text = "u"
    output: Text = "y"


class Units(Strict):
    """Units of the input and output columns (``identify --input-unit/--output-unit``)."""

    input: Unit
    output: Unit


class IdentifyBlock(Strict):
    """Options of ``atbmw identify`` (same names, underscores for dashes)."""

    structure: Literal["companion", "free"] = "companion"
    order: int | None = Field(None, description="states of structure: free")
    fix: dict[str, Number] = Field(default_factory=dict, description="parameter -> held value")
    focus: Literal["prediction", "simulation"] | None = None
    initial_state: Literal["estimate", "zero"] | None = None
    init: Literal["auto", "subspace", "arx"] | None = None
    detrend: Literal["none", "mean", "linear"] | None = None
    range: tuple[Number, Number] | None = Field(None, description="T0 T1 [s]")
    time_unit: Literal["s", "ms", "us", "ns"] | None = None
    validation: Text | None = Field(None, description="a validation log")

    @model_validator(mode="after")
    def _order(self):
        from ..options import check_order

        if self.order is not None:
            _check(check_order, self.structure, self.order)
        return self


class DesignBlock(Strict):
    """Targets of ``atbmw design --bandwidth ...`` (design by targets)."""

    kind: Literal["uie-lqg", "lqg", "pid"] = "uie-lqg"
    bandwidth: PositiveNumber
    phase_margin: Number | None = None
    gain_margin: Number | None = None
    max_sensitivity: Number | None = None
    u_max: Number | None = None
    step: Number | None = None
    robust_to: list[Text] = Field(default_factory=list,
                                  description="plant specs, or 'identified'")
    best_effort: bool = False
    dt: PositiveNumber | None = Field(None, description="sample time [s] (default 0.001)")

    @model_validator(mode="after")
    def _targets(self):
        from ..tuning.targets import DesignTargets

        given = {k: getattr(self, k) for k in ("phase_margin", "gain_margin", "max_sensitivity",
                                                 "u_max", "step", "dt") if getattr(self, k) is not None}
        _check(DesignTargets, bandwidth=self.bandwidth, **given)
        return self


class SimulateBlock(Strict):
    """Options of ``atbmw simulate`` (same names, underscores for dashes)."""

    reference: Text = "step"
    duration: PositiveNumber | None = 5.0
    actuator: Text | None = None
    disturbance: Text | None = Field(None, description="expression of t, or FILE:COLUMN")
    u_limits: tuple[Number, Number] | None = None
    quantization: Number | None = None
    noise_std: Number = 0.0
    seed: int | None = None
    dt: PositiveNumber | None = None
    mode: Literal["discrete", "continuous"] = "discrete"

    @model_validator(mode="after")
    def _options(self):
        from ..options import check_simulation_options

        _check(check_simulation_options, mode=self.mode, u_limits=self.u_limits,
               quantization=self.quantization, noise_std=self.noise_std, seed=self.seed)
        return self


class ActuatorSpec(Strict):
    """One actuator: its log, columns, units and the options of every stage."""

    log: Text
    columns: Columns = Field(default_factory=Columns)
    units: Units
    identify: IdentifyBlock = Field(default_factory=IdentifyBlock)
    design: DesignBlock
    simulate: SimulateBlock = Field(default_factory=SimulateBlock)
    plant: Text | None = Field(None, description="plant spec for check and simulate "
                                                 "(default: the identified model)")


class ActuatorsSpec(Strict):
    """``kind: actuators``: the project file of ``atbmw init``."""

    schema_version: Literal[1]
    kind: Literal["actuators"]
    actuators: dict[str, ActuatorSpec] = Field(min_length=1)

    @field_validator("actuators")
    @classmethod
    def _names(cls, v):
        import re

        for name in v:
            if not re.match(ACTUATOR_NAME, name):
                raise ValueError(f"actuator name {name!r} must be letters, digits, '_' or '-'")
        return v
