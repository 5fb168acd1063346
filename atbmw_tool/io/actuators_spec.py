"""``actuators.yaml`` of an ``atbmw init`` project: the pydantic model and its loader.

Every block maps one to one onto a command's options (``identify``, ``design`` by targets,
``simulate``), and every value is validated when the file is read, by the same functions
the commands use (:class:`~atbmw_tool.options.SimulationOptions`, the identification
choices, :class:`~atbmw_tool.tuning.targets.DesignTargets`), so a misspelt key or a bad
value stops ``atbmw init --makefile`` (:func:`atbmw_tool.workflows.init.load_actuators`) (and so ``make``) with one line naming the field,
before any stage runs. Unknown keys are refused with the closest allowed one.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from .specs import Number, PositiveNumber, SchemaVersion, Strict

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

    time: Text = Field("t", description="The time column of the log.")
    input: Text = Field("u", description="The input column of the log.")
    output: Text = Field("y", description="The output column of the log.")


class Units(Strict):
    """Units of the input and output columns (``identify --input-unit/--output-unit``)."""

    input: Unit = Field(description="Unit of the input column, e.g. `V`.")
    output: Unit = Field(description="Unit of the output column, e.g. `mm`.")


class IdentifyBlock(Strict):
    """Options of ``atbmw identify`` (same names, underscores for dashes)."""

    structure: Literal["companion", "free"] = Field("companion",
        description="Model structure: `companion` (canonical form) or `free` (every entry "
                    "free, with `order`).")
    order: int | None = Field(None, description="states of structure: free")
    fix: dict[str, Number] = Field(default_factory=dict, description="parameter -> held value")
    focus: Literal["prediction", "simulation"] | None = Field(None,
        description="Fit the one-step `prediction` or the `simulation` error.")
    initial_state: Literal["estimate", "zero"] | None = Field(None,
        description="`estimate` the initial state, or take it `zero`.")
    init: Literal["auto", "subspace", "arx"] | None = Field(None,
        description="Initial estimate: `auto`, `subspace` or `arx`.")
    detrend: Literal["none", "mean", "linear"] | None = Field(None,
        description="Remove `none`, the `mean` or a `linear` trend before the fit.")
    range: tuple[Number, Number] | None = Field(None, description="T0 T1 [s]")
    time_unit: Literal["s", "ms", "us", "ns"] | None = Field(None,
        description="Unit of the time column when the log records none: s, ms, us or ns.")
    validation: Text | None = Field(None, description="a validation log")

    @model_validator(mode="after")
    def _order(self):
        from ..options import check_order

        if self.order is not None:
            _check(check_order, self.structure, self.order)
        return self


class DesignBlock(Strict):
    """Targets of ``atbmw design --bandwidth ...`` (design by targets)."""

    kind: Literal["uie-lqg", "lqg", "pid"] = Field("uie-lqg",
        description="The controller: `uie-lqg`, `lqg` or `pid`.")
    bandwidth: PositiveNumber = Field(
        description="-3 dB bandwidth of r -> y on the nominal model [rad/s].")
    phase_margin: Number | None = Field(None, description="Minimum phase margin [deg].")
    gain_margin: Number | None = Field(None, description="Minimum gain margin [dB].")
    max_sensitivity: Number | None = Field(None, description="Maximum peak sensitivity Ms.")
    u_max: Number | None = Field(None,
        description="Largest peak |u| (input units) for a reference step of `step`; with "
                    "`step`.")
    step: Number | None = Field(None,
        description="Amplitude (output units) of the step that `u_max` bounds; with `u_max`.")
    robust_to: list[Text] = Field(default_factory=list,
                                  description="plant specs, or 'identified'")
    best_effort: bool = Field(False,
        description="Write the closest design when no design meets the targets.")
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

    reference: Text = Field("step",
        description="Scenario (`step[:A[:T0]]`, `chirp...`, `high-lift`, `case2`) or a log "
                    "with columns t, r.")
    duration: PositiveNumber | None = Field(5.0, description="Run length [s].")
    actuator: Text | None = Field(None,
        description="B, L, M, N or O (for the high-lift and case2 references).")
    disturbance: Text | None = Field(None, description="expression of t, or FILE:COLUMN")
    u_limits: tuple[Number, Number] | None = Field(None,
        description="Actuator saturation [LO, HI] (input units).")
    quantization: Number | None = Field(None, description="Sensor resolution (output units).")
    noise_std: Number = Field(0.0, description="Sensor noise standard deviation (output units).")
    seed: int | None = Field(None, description="Seed of the sensor noise.")
    dt: PositiveNumber | None = Field(None,
        description="Controller sample time [s] (default: the controller spec's).")
    mode: Literal["discrete", "continuous"] = Field("discrete",
        description="`discrete` (the sampled controller) or `continuous`.")

    @model_validator(mode="after")
    def _options(self):
        from ..options import SimulationOptions

        _check(SimulationOptions, mode=self.mode, u_limits=self.u_limits,
               quantization=self.quantization, noise_std=self.noise_std, seed=self.seed)
        return self


class ActuatorSpec(Strict):
    """One actuator: its log, columns, units and the options of every stage."""

    log: Text = Field(
        description="The actuator's log (Parquet, CSV or MATLAB .mat), from the project "
                    "folder.")
    columns: Columns = Field(default_factory=Columns, description="The log's column names.")
    units: Units = Field(description="The units of the input and output columns.")
    identify: IdentifyBlock = Field(default_factory=IdentifyBlock,
        description="Options of `atbmw identify`.")
    design: DesignBlock = Field(description="Targets of `atbmw design` (design by targets).")
    simulate: SimulateBlock = Field(default_factory=SimulateBlock,
        description="Options of `atbmw simulate`.")
    plant: Text | None = Field(None, description="plant spec for check and simulate "
                                                 "(default: the identified model)")


class ActuatorsSpec(Strict):
    """``kind: actuators``: the project file of ``atbmw init``."""

    schema_version: SchemaVersion
    kind: Literal["actuators"] = Field(description="`actuators`.")
    actuators: dict[str, ActuatorSpec] = Field(min_length=1,
        description="Actuator name -> its log, columns, units and the options of every stage.")

    @field_validator("actuators")
    @classmethod
    def _names(cls, v):
        import re

        for name in v:
            if not re.match(ACTUATOR_NAME, name):
                raise ValueError(f"actuator name {name!r} must be letters, digits, '_' or '-'")
        return v
