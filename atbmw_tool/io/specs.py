"""Pydantic models of every spec file (schema_version 1).

All models forbid unknown keys. Numbers are strict (a string is never a number),
finite, and bounded by :data:`MAX_ABS` in magnitude, so a typo cannot turn into an
overflow deep inside a solver. The blocks that hold a dataclass's fields (weights,
filter, gains, checks) are derived from it (:mod:`atbmw_tool.io.derived`).
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal, Union

from pydantic import Field, field_validator, model_validator

from ..synthesis.config import DesignConfig, KalmanWeights, LqiWeights, UieWeights
from ..synthesis.controller import DesignChecks, UieLqgGains
from ..synthesis.pid import PidController
from ..synthesis.uie import LowPassFilter
from .derived import spec_model
from .spec_types import MAX_ABS, Complex, Matrix, Number, PositiveNumber, Strict, rectangular

__all__ = [
    "MAX_ABS", "Number", "Matrix", "SignalSpec", "InputFile", "Provenance", "ModelSpec", "ZpkSpec",
    "FrictionSpec", "PhysicalSpec",
    "LqiBlock", "KalmanBlock", "UieBlock", "FilterSpec", "DesignWeights", "DesignConfigSpec",
    "GainsSpec", "ChecksSpec", "ControllerSpec",
]

Delay = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, le=MAX_ABS,
                               description="exact input dead time [s] (>= 0)")]
#: The way out for a state_space spec with a coefficient beyond :data:`MAX_ABS` (a stiff
#: chain's companion form, typically): the hint of that refusal.
STIFF_HINT = "give it as kind: zpk (poles, zeros, gain) or as a balanced realization"


class SignalSpec(Strict):
    """A channel: its name and its unit (e.g. ``{name: voltage, unit: V}``)."""

    name: str = Field(min_length=1, max_length=100,
        description="The channel's name, e.g. `voltage` or `displacement`.")
    unit: str = Field(min_length=1, max_length=40,
        description="The channel's unit, e.g. `V` or `mm`.")


class InputFile(Strict):
    path: str = Field(description="The input file's path, as it was given.")
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$",
        description="The SHA-256 of the file's content (64 lowercase hex digits).")


class Provenance(Strict):
    """Where a file came from: tool and dependency versions, inputs and their hashes."""

    tool_version: str | None = Field(None, description="The atbmw version that wrote the file.")
    command: str | None = Field(None, description="The command line that wrote the file.")
    inputs: list[InputFile] = Field(default_factory=list,
        description="The files it was computed from, each with its sha256.")
    dependencies: dict[str, str] = Field(default_factory=dict,
        description="Package name -> version of the libraries that computed it.")
    conversions: list[str] = Field(default_factory=list,
                                   description="explicit conversions of the inputs (time units)")


#: The header fields every spec kind shares (``kind`` is each class's own).
SchemaVersion = Annotated[Literal[1], Field(description="The spec format's version: 1.")]
Label = Annotated[str | None, Field(description="An optional short label, e.g. the file's stem.")]
Description = Annotated[str | None, Field(
    description="An optional free-text description of what the spec is.")]
ProvenanceBlock = Annotated[Provenance | None, Field(
    description="Where the file came from, written by the tool: its version, the command line, "
                "the input files with their sha256, the dependencies' versions.")]


def given(**blocks) -> dict:
    """The blocks that are given (not None, not empty), in order: a spec writes no others.

    Examples
    --------
    >>> given(name="B", description=None, provenance={})
    {'name': 'B'}
    """
    return {k: v for k, v in blocks.items() if v}


def spec_header(kind: str, name: str | None = None, description: str | None = None) -> dict:
    """A spec's ``schema_version`` and ``kind``, with its name and description when given.

    Examples
    --------
    >>> spec_header("zpk", name="B")
    {'schema_version': 1, 'kind': 'zpk', 'name': 'B'}
    """
    return {"schema_version": 1, "kind": kind, **given(name=name, description=description)}


class OperatingPoint(Strict):
    """A linearization's operating point: the model maps ``u - input`` to ``y - output``."""

    input: Number = Field(0.0,
        description="The input at the operating point (input units): the model's input is `u "
                    "- input`.")
    output: Number = Field(0.0,
        description="The output at the operating point (output units): the model's output is "
                    "`y - output`.")


class FrictionSpec(Strict):
    """Friction at the input channel: ``x' = A x + B (u - F(v))``, ``v = C A x``, or, with
    ``drive_state`` j, on state j's output: ``x' = A x + B u - a_j F(v)``.

    ``F(v) = (coulomb + (static - coulomb) exp(-(v/stribeck_velocity)^2)) tanh(v/smoothing)
    + viscous v + offset``, in the model's input units; or, with ``unit`` (e.g. ``N``) and
    ``gain`` (force per input unit, e.g. 35.15 N/V), as forces. The values are checked by
    ``atbmw_tool.friction.Friction`` (signs, a smoothing with a Coulomb level); see
    docs/friction.md.
    """

    coulomb: Number = Field(0.0, description="Coulomb level F_c >= 0 (input units, or unit)")
    viscous: Number = Field(0.0, description="viscous F_v >= 0 per (output unit/s)")
    offset: Number = Field(0.0, description="constant force (either sign)")
    smoothing: Number | None = Field(
        None, description="v_s > 0 of the smooth sign tanh(v/v_s) [output unit/s]")
    static: Number | None = Field(None, description="Stribeck static level F_s >= 0")
    stribeck_velocity: Number | None = Field(None, description="Stribeck v_st > 0 [output unit/s]")
    unit: str | None = Field(None, min_length=1, max_length=40,
                             description="force unit of the coefficients (with gain)")
    gain: Number | None = Field(None, description="force per input unit (with unit), > 0")
    drive_state: int | None = Field(
        None, ge=0, description="the friction acts on this state's output where it drives the "
        "others (a drive's lag; the lag structure's state 2), not at the input")

    @model_validator(mode="after")
    def _complete(self):
        if (self.unit is None) != (self.gain is None):
            raise ValueError("unit and gain go together: coefficients given as forces need the "
                             "gain (force per input unit) that converts them")
        return self


class PhysicalSpec(Strict):
    """``M q'' = gtau u - Fv q' - Fc sign(q') - offset``: the physical parameters of a fit."""

    gtau: PositiveNumber = Field(description="drive gain, force per input unit")
    M: Number = Field(description="Moving mass M (unit in `units`).")
    Fv: Number = Field(description="Viscous friction coefficient Fv (unit in `units`).")
    Fc: Number = Field(description="Coulomb friction level Fc (force).")
    offset: Number = Field(description="Constant force offset (force, either sign).")
    units: dict[str, str] = Field(default_factory=dict,
        description="Parameter name -> its unit (M, Fv, Fc, offset).")
    std: dict[str, Number] = Field(default_factory=dict,
        description="Parameter name -> its standard deviation from the fit.")


class ModelSpec(Strict):
    """``kind: state_space``: ``x' = A x + B u``, ``y = C x + D u``."""

    schema_version: SchemaVersion
    kind: Literal["state_space"] = Field(description="`state_space`.")
    name: Label = None
    description: Description = None
    domain: Literal["continuous", "discrete"] = Field("continuous",
        description="`continuous` (x' = A x + B u) or `discrete` (x[k+1] = A x[k] + B u[k], "
                    "with `dt`).")
    dt: PositiveNumber | None = Field(None, description="sample time in s (discrete only)")
    A: Matrix = Field(description="State matrix, n x n (rows of equal length).")
    B: Matrix = Field(description="Input matrix, n rows (one per state), one column per input.")
    C: Matrix = Field(description="Output matrix, one row per output, n columns (one per state).")
    D: Matrix | None = Field(None, description="zeros when omitted")
    input: SignalSpec = Field(
        description="The input channel: `{name, unit}`, e.g. `{name: voltage, unit: V}`.")
    output: SignalSpec = Field(
        description="The output channel: `{name, unit}`, e.g. `{name: displacement, unit: "
                    "mm}`.")
    operating_point: OperatingPoint | None = Field(None, description="for linearizations")
    friction: FrictionSpec | None = Field(None, description="friction at the input channel")
    delay: Delay = 0.0
    physical: PhysicalSpec | None = Field(None, description="from identify --physical")
    provenance: ProvenanceBlock = None
    identification: dict | None = Field(None, description="estimation results, from atbmw identify")

    @field_validator("A", "B", "C", "D")
    @classmethod
    def _rect(cls, v, info):
        return None if v is None else rectangular(info.field_name, v)

    @model_validator(mode="after")
    def _shapes(self):
        n = len(self.A)
        if len(self.A[0]) != n:
            raise ValueError(f"A must be square, got {n}x{len(self.A[0])}")
        if len(self.B) != n:
            raise ValueError(f"B must have {n} rows (one per state), got {len(self.B)}")
        if len(self.C[0]) != n:
            raise ValueError(f"C must have {n} columns (one per state), got {len(self.C[0])}")
        if self.D is not None and (len(self.D) != len(self.C) or len(self.D[0]) != len(self.B[0])):
            raise ValueError(f"D must be {len(self.C)}x{len(self.B[0])}, got "
                             f"{len(self.D)}x{len(self.D[0])}")
        if self.domain == "discrete" and self.dt is None:
            raise ValueError("a discrete model needs dt (the sample time in s)")
        if self.domain == "continuous" and self.dt is not None:
            raise ValueError("dt is only allowed with domain: discrete")
        if self.friction is not None and (self.domain == "discrete" or n < 2):
            raise ValueError("friction needs a continuous-time model with at least two states "
                             "(it acts on the velocity v = C A x)")
        if self.delay and self.domain == "discrete":
            raise ValueError("delay needs domain: continuous (a discrete model holds its delay "
                             "as delay states)")
        return self


#: A root of a zpk spec: ``[re, im]``, or a plain number for a real root.
Root = Union[Number, Complex]


class ZpkSpec(Strict):
    """``kind: zpk``: ``G(s) = gain prod(s - zeros) / prod(s - poles)``, times ``e^{-s delay}``.

    Roots are ``[re, im]`` pairs (a plain number is a real root); complex ones come in
    conjugate pairs. It loads as a state-space model in a balanced real series form
    (``atbmw_tool.lti.zpk.zpk_realization``), never the companion form of the
    expanded polynomials.
    """

    schema_version: SchemaVersion
    kind: Literal["zpk"] = Field(description="`zpk`.")
    name: Label = None
    description: Description = None
    poles: list[Root] = Field(min_length=1, description="[re, im] or a real number")
    zeros: list[Root] = Field(default_factory=list, description="[re, im] or a real number")
    gain: Number = Field(description="k of k prod(s - z) / prod(s - p), not the static gain")
    delay: Delay = 0.0
    input: SignalSpec = Field(
        description="The input channel: `{name, unit}`, e.g. `{name: voltage, unit: V}`.")
    output: SignalSpec = Field(
        description="The output channel: `{name, unit}`, e.g. `{name: stroke, unit: mm}`.")
    operating_point: OperatingPoint | None = Field(None, description="for linearizations")
    provenance: ProvenanceBlock = None
    #: A zpk model is linear and identified by no one: readers of a model spec's blocks see none.
    friction: ClassVar[None] = None
    physical: ClassVar[None] = None
    identification: ClassVar[None] = None

    def roots(self, which: str) -> list[complex]:
        """The ``zeros`` or ``poles`` as complex numbers."""
        return _complex(getattr(self, which))

    @field_validator("poles", "zeros")
    @classmethod
    def _pairs(cls, v, info):
        from ..errors import AtbmwError
        from ..lti.zpk import conjugate_pairs

        try:
            conjugate_pairs(_complex(v), info.field_name)
        except AtbmwError as exc:
            raise ValueError(f"{exc.message} ({exc.hint})") from None
        poles = info.data.get("poles")
        if info.field_name == "zeros" and poles is not None and len(v) > len(poles):
            raise ValueError(f"improper: {len(v)} zeros, {len(poles)} poles (give at most as "
                             "many zeros as poles)")
        return v

    @field_validator("gain")
    @classmethod
    def _nonzero(cls, v):
        if v == 0:
            raise ValueError("must be nonzero (k of k prod(s - z) / prod(s - p))")
        return v


def _complex(roots) -> list[complex]:
    return [complex(*r) if isinstance(r, list) else complex(r) for r in roots]


def _one_form(self):
    general = [self.A_f, self.B_f, self.C_f]
    if self.tau is not None and any(x is not None for x in general):
        raise ValueError("give either tau or A_f, B_f, C_f, not both")
    if self.tau is None and any(x is None for x in general):
        raise ValueError("give tau, or all of A_f, B_f and C_f")
    return self


def _filter_or_tau(self):
    if self.filter is not None and self.tau is not None:
        raise ValueError("give either uie.tau or uie.filter, not both")
    return self


LqiBlock = spec_model(LqiWeights, "LqiBlock", """\
    Integral-action LQR: ``Q = diag(q)`` (or a full matrix) over ``[x; x_w]``, ``R = r``.

    Without ``q``: Bryson-scaled ``Q = (output_weight / g0^2) blkdiag(C'C, (integral_ratio w0)^2)``
    (invariant; see atbmw_tool.synthesis.config). Default ``r``: 1.
    """)
KalmanBlock = spec_model(KalmanWeights, "KalmanBlock", """\
    Kalman observer. ``qn`` given: noise on every state (G = I), the paper's form.

    Without ``qn``: noise through B of intensity ``noise_ratio rn / g0^2`` (invariant).
    """)
FilterSpec = spec_model(
    LowPassFilter, "FilterSpec",
    """UIE filter: ``{tau}`` for ``1/(tau s + 1)``, or the general ``{A_f, B_f, C_f}``.""",
    build=LowPassFilter.of, validators={"_one_form": model_validator(mode="after")(_one_form)})
UieBlock = spec_model(UieWeights, "UieBlock", """\
    Dual LQR of the UIE: ``Q_d = qd I`` (or diagonal/full), ``R_d = rd``; filter ``tau``.

    Without ``qd``: ``Q_d = (qd_ratio rd / g0^2) B B'``; without ``tau``: ``tau_ratio / w0``.
    ``projection``: ``pinv`` (the paper's ``K_d = pinv(B) K_v'``, default with ``qd``) or
    ``invariant`` (``(B'WB)^-1 B'W K_v'``, ``W = P^-1``; default without ``qd``).
    """, validators={"_filter": model_validator(mode="after")(_filter_or_tau)})
DesignWeights = spec_model(DesignConfig, "DesignWeights",
                           """The three weight blocks of a UIE-LQG design.""")


class DesignConfigSpec(DesignWeights):
    """``kind: design_config``: weights for ``atbmw design``."""

    schema_version: SchemaVersion
    kind: Literal["design_config"] = Field(description="`design_config`.")
    name: Label = None
    description: Description = None
    provenance: ProvenanceBlock = None


GainsSpec = spec_model(UieLqgGains, "GainsSpec",
                       """``u_c = -K_x x_hat - K_w x_w + K_r r``; observer ``L``; UIE gain ``K_d``.""")
ChecksSpec = spec_model(DesignChecks, "ChecksSpec",
                        """What the design verified. Complex numbers are written as ``[re, im]``.""",
                        required=True)


def _ordered_limits(v, info):
    if v is not None and not v[0] < v[1]:
        raise ValueError(f"u_limits must be [LO, HI] with LO < HI, got {list(v)}")
    return v


#: The actuator's saturation ``[LO, HI]`` (input units) recorded by ``design --u-limits`` or
#: ``tune-pid --u-limits``; ``simulate``, ``export``, ``replay`` and ``sweep`` use it.
ULimits = Annotated[list[Number], Field(min_length=2, max_length=2)]


class ControllerSpec(Strict):
    """``kind: uie_lqg`` (or ``lqg`` with ``K_d = 0``): a designed controller."""

    schema_version: SchemaVersion
    kind: Literal["uie_lqg", "lqg"] = Field(
        description="`uie_lqg`, or `lqg` for the plain LQG servo (K_d = 0).")
    name: Label = None
    description: Description = None
    nominal_model: ModelSpec = Field(
        description="The continuous-time model the controller was designed on (an inline "
                    "`state_space` spec).")
    dt: PositiveNumber = Field(0.001, description="sample time [s] the controller runs at")
    discretization: Literal["zoh"] = Field("zoh", description=(
        "how the controller runs at dt: zoh, every block exact for its inputs held over the "
        "sample (c2d(..., 'zoh')), the observer on the ZOH model of the plant, the integrator of r - y and the UIE filter each so; the one rule the tool runs"))
    config: DesignWeights | None = Field(None,
        description="The weights of the design (the lqi, kalman and uie blocks of a "
                    "design_config), when it was designed by weights.")
    gains: GainsSpec = Field(description="The LQI, observer and UIE gains.")
    filter: FilterSpec = Field(description="The UIE filter G_f.")
    checks: ChecksSpec | None = Field(None,
        description="What the design verified (written by `atbmw design`).")
    u_limits: ULimits | None = Field(None, description="actuator saturation [LO, HI] (input units)")
    anti_windup: bool = Field(True, description="feed the saturation back (false: as before "
                                                 "anti-windup, for comparisons)")
    spec: dict | None = Field(None, description="design by targets: targets, achieved, weights")
    provenance: ProvenanceBlock = None

    _limits = field_validator("u_limits")(_ordered_limits)

    @model_validator(mode="after")
    def _sizes(self):
        n = len(self.nominal_model.A)
        if len(self.gains.K_x) != n:
            raise ValueError(f"gains.K_x needs {n} entries (one per state of nominal_model), "
                             f"got {len(self.gains.K_x)}")
        if len(self.gains.L) != n:
            raise ValueError(f"gains.L needs {n} entries, got {len(self.gains.L)}")
        if self.kind == "lqg" and self.gains.K_d != 0:
            raise ValueError("kind lqg means K_d = 0; use kind uie_lqg for a nonzero K_d")
        return self


PidGainsSpec = spec_model(PidController, "PidGainsSpec",
                          """Parallel PIDF gains: ``C(s) = K_P + K_I/s + K_D N s/(s + N)``.""",
                          block="gains")


class PidSpec(Strict):
    """``kind: pid``: a 2-DOF PIDF, ``u = K_P(b r - y) + K_I/s (r - y) + K_D N s/(s+N) (c r - y)``."""

    schema_version: SchemaVersion
    kind: Literal["pid"] = Field(description="`pid`.")
    name: Label = None
    description: Description = None
    form: Literal["pidf", "pid", "pi", "pd"] = Field("pidf",
        description="Structure label: `pidf`, `pid`, `pi` (K_D = 0) or `pd` (K_I = 0).")
    dt: PositiveNumber = Field(0.001, description="sample time [s] the controller runs at")
    discretization: Literal["zoh"] = Field("zoh", description=(
        "how the controller runs at dt: zoh, every block exact for its inputs held over the "
        "sample (c2d(..., 'zoh')), the derivative filter N s/(s + N) with the rest of the PIDF's state space; the one rule the tool runs"))
    gains: PidGainsSpec = Field(
        description="The parallel PIDF gains K_P, K_I, K_D and the derivative filter N.")
    b: Number = Field(1.0,
        description="Setpoint weight of the proportional term (1: error feedback).")
    c: Number = Field(1.0,
        description="Setpoint weight of the derivative term (1: error feedback, 0: no "
                    "derivative kick on a reference step).")
    aw_gain: Number | None = Field(None, ge=0, description="anti-windup back-calculation gain [1/s]")
    u_limits: ULimits | None = Field(None, description="actuator saturation [LO, HI] (input units)")
    nominal_model: ModelSpec | None = Field(None, description="the model it was tuned on")
    tuning: dict | None = Field(None, description="target and achieved margins")
    spec: dict | None = Field(None, description="design by targets: targets, achieved, weights")
    provenance: ProvenanceBlock = None

    _limits = field_validator("u_limits")(_ordered_limits)
