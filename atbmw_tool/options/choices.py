"""Every option enumeration and range, and their checks, shared by the CLI and the numerics.

The CLI builds its choices from these enumerations (Typer accepts ``str`` enums), and the
numerics validate against the same objects, so a choice or a range can never drift between
them. Each check raises the bad-input error of its layer (a ``ValueError``) naming the field.
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass, field
from enum import Enum

from ..errors import DataError, IdentificationError, SimulationError

__all__ = ["Structure", "Focus", "Init", "Method", "Jacobian", "InitialState", "Detrend",
           "ORDER_RANGE", "ControllerKind", "PidForm", "SimulationMode", "SimulationOptions",
           "check_choice", "check_u_limits", "check_order", "check_count", "check_delay",
           "check_seed"]


class Structure(str, Enum):
    """Model structure of an identification."""

    companion = "companion"
    free = "free"
    lag = "lag"


class Focus(str, Enum):
    """What an identification minimizes: one-step prediction errors or the output error."""

    prediction = "prediction"
    simulation = "simulation"


class Init(str, Enum):
    """Initial estimate of an identification."""

    auto = "auto"
    subspace = "subspace"
    arx = "arx"


class Method(str, Enum):
    """``scipy.optimize.least_squares`` method."""

    trf = "trf"
    lm = "lm"


class Jacobian(str, Enum):
    """Jacobian of the prediction errors: analytic sensitivities or finite differences."""

    sensitivity = "sensitivity"
    fd = "fd"


class InitialState(str, Enum):
    """Whether the initial state of an identification is estimated or zero."""

    estimate = "estimate"
    zero = "zero"


class Detrend(str, Enum):
    """Detrending of a log before identification."""

    none = "none"
    mean = "mean"
    linear = "linear"


#: Orders accepted by ``structure="free"`` (inclusive).
ORDER_RANGE = (1, 8)


class ControllerKind(str, Enum):
    """The controller ``atbmw design`` makes (the CLI spelling; specs write ``uie_lqg``)."""

    uie_lqg = "uie-lqg"
    lqg = "lqg"
    pid = "pid"


class PidForm(str, Enum):
    """Structure of a PID: filtered PIDF, PID (filter fixed high), PI or PD."""

    pidf = "pidf"
    pid = "pid"
    pi = "pi"
    pd = "pd"


class SimulationMode(str, Enum):
    """The controller of a simulation: sampled (ZOH) or continuous-time."""

    discrete = "discrete"
    continuous = "continuous"


def check_choice(name: str, value, allowed: type[Enum], error=IdentificationError) -> str:
    """The plain string value of ``value`` when it is one of ``allowed``; else a bad-input error.

    Parameters
    ----------
    name : str
        Field name for the message.
    value : str or Enum
        The option given.
    allowed : Enum class
        One of the enumerations of this module.
    error : exception class
        The bad-input error to raise.

    Examples
    --------
    >>> check_choice("focus", "simulation", Focus)
    'simulation'
    """
    text = value.value if isinstance(value, Enum) else value
    choices = [m.value for m in allowed]
    if text not in choices:
        raise error(f"unknown {name} {text!r}; expected one of {', '.join(choices)}", field=name)
    return text


def check_order(structure: str, order, error=IdentificationError) -> int:
    """The model order, checked against the structure and :data:`ORDER_RANGE`.

    Parameters
    ----------
    structure : str
        ``"companion"`` (always order 2) or ``"free"``.
    order : int
        Number of states.
    error : exception class
        The bad-input error to raise.

    Examples
    --------
    >>> check_order("free", 3)
    3
    """
    lo, hi = ORDER_RANGE
    if structure == Structure.companion.value and order != 2:
        raise error(f"the companion structure has order 2, got order={order}",
                                  field="order")
    if structure == Structure.lag.value and order not in (2, 3):
        raise error(f"the lag structure has order 3, got order={order}", field="order")
    if structure == Structure.lag.value:
        return 3
    if isinstance(order, bool) or not isinstance(order, int) and not hasattr(order, "__index__") \
            or not lo <= int(order) <= hi:
        raise error(f"order must be an integer from {lo} to {hi}, got {order!r}", field="order")
    return int(order)


def check_delay(delay) -> float | str:
    """An input dead time to fit: ``"auto"`` or a finite number of seconds ``>= 0``.

    Examples
    --------
    >>> check_delay("0.003"), check_delay("auto")
    (0.003, 'auto')
    """
    if isinstance(delay, str) and delay.strip().lower() == "auto":
        return "auto"
    try:
        value = float(delay)
    except (TypeError, ValueError):
        value = float("nan")
    if isinstance(delay, bool) or not (math.isfinite(value) and value >= 0):
        raise DataError(f"the delay must be 'auto' or a number of seconds >= 0, got {delay!r}",
                        field="delay", hint="e.g. --delay auto or --delay 0.003")
    return value


def check_count(name: str, value):
    """A positive integer option of the fit (``n_starts``, ``max_nfev``), as given.

    Examples
    --------
    >>> check_count("n_starts", 3)
    3
    """
    if not (isinstance(value, numbers.Integral) and value >= 1):
        raise DataError(f"{name} must be a positive integer, got {value!r}", field=name)
    return value


@dataclass(frozen=True)
class SimulationOptions:
    """The options of one simulation (``simulate``) or of a batch (``simulate_batch``).

    Validated at construction (an invalid value raises the
    ``atbmw_tool.errors.SimulationError`` naming its field); ``u_limits``,
    ``quantization``, ``noise_std``, ``substeps`` and ``seed`` are normalized to the types
    listed.

    Attributes
    ----------
    mode : {"discrete", "continuous"}
        Sampled controller (ZOH) or the continuous-time controller.
    u_limits : (float, float) or None
        Actuator saturation ``(lo, hi)`` in input units; None: none.
    quantization : float or None
        Sensor resolution in output units; None: none.
    noise_std : float
        Standard deviation of white sensor noise, output units (0: none).
    substeps : int
        RK4 sub-steps per sample for nonlinear plants (and, in continuous mode with
        saturation or quantization, controller sub-samples per sample).
    seed : int or None
        Seed of the noise (numpy's default generator).
    dt : float or None
        Controller sample time in s; None: the controller's own.
    check_every : int
        Samples between the checks of a single run for a non-finite state.
    blowup_limit : float
        A batch member whose plant state exceeds this magnitude at a check is unstable.

    Examples
    --------
    >>> SimulationOptions(u_limits=[-10, 10], dt=2e-3).u_limits
    (-10.0, 10.0)
    >>> SimulationOptions(check_every=0)
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.SimulationError: check_every: check_every must be a positive integer, got 0
    """

    mode: str = "discrete"
    u_limits: tuple[float, float] | None = None
    quantization: float | None = None
    noise_std: float = 0.0
    substeps: int = 10
    seed: int | None = None
    dt: float | None = None
    check_every: int = 1000
    blowup_limit: float = 1e9

    def __post_init__(self):
        put = functools.partial(object.__setattr__, self)
        put("mode", check_choice("mode", self.mode, SimulationMode, SimulationError))
        put("u_limits", check_u_limits(self.u_limits))
        quantization = self.quantization
        if quantization is not None:
            quantization = float(quantization)
            if not (math.isfinite(quantization) and quantization > 0):
                raise SimulationError(f"quantization must be a positive step, got {quantization:g}",
                                      field="quantization")
        put("quantization", quantization)
        noise_std = float(self.noise_std)
        if not (math.isfinite(noise_std) and noise_std >= 0):
            raise SimulationError(f"noise_std must be >= 0, got {noise_std:g}", field="noise_std")
        put("noise_std", noise_std)
        substeps = self.substeps
        if isinstance(substeps, bool) or int(substeps) != substeps or int(substeps) < 1:
            raise SimulationError("substeps must be at least 1", field="substeps")
        put("substeps", int(substeps))
        put("seed", check_seed(self.seed))
        every = self.check_every
        if isinstance(every, bool) or int(every) != every or every < 1:
            raise SimulationError(f"check_every must be a positive integer, got {every!r}",
                                  field="check_every")
        put("check_every", int(every))
        put("blowup_limit", float(self.blowup_limit))


def check_seed(seed) -> int | None:
    """A seed is ``None`` or a non-negative integer.

    Parameters
    ----------
    seed : int or None

    Examples
    --------
    >>> check_seed(7)
    7
    """
    if seed is None:
        return None
    if isinstance(seed, bool) or not hasattr(seed, "__index__") or int(seed) < 0:
        raise SimulationError(f"seed must be a non-negative integer, got {seed!r}", field="seed")
    return int(seed)


def check_u_limits(u_limits, error=SimulationError, field: str = "u_limits"):
    """An actuator saturation ``(lo, hi)``: two finite numbers with ``lo < hi``, or None.

    The one check of ``--u-limits`` wherever it is taken (design, tune-pid, simulate,
    export, replay, sweep, check) and of the limits a spec records.

    Parameters
    ----------
    u_limits : (lo, hi) or None
        In input units.
    error : exception class
        The bad-input error to raise.
    field : str
        Field name for the message.

    Returns
    -------
    (float, float) or None

    Examples
    --------
    >>> check_u_limits([-12, 12])
    (-12.0, 12.0)
    >>> check_u_limits((5, -5))
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.SimulationError: u_limits: u_limits must be two finite numbers lo < hi, got (5, -5) (e.g. --u-limits -12 12, in input units)
    """
    if u_limits is None:
        return None
    try:
        lo, hi = (float(u_limits[0]), float(u_limits[1]))
        if len(u_limits) != 2:
            raise ValueError
    except (TypeError, ValueError, IndexError):
        lo = hi = math.nan
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        shown = tuple(u_limits) if isinstance(u_limits, (list, tuple)) else u_limits
        raise error(f"u_limits must be two finite numbers lo < hi, got {shown}", field=field,
                    hint="e.g. --u-limits -12 12, in input units")
    return lo, hi
