"""Every option of the tool, in one place that the CLI, the API and the numerics share.

:mod:`.choices` holds the enumerations, ranges and checks (the CLI builds its choices from
the enumerations, Typer accepts ``str`` enums, and the numerics validate against the same
objects, so a choice or a range can never drift between them; each check raises the
bad-input error of its layer naming the field) and :class:`SimulationOptions`;
:mod:`.commands` one options object per command.
"""

from .choices import (ORDER_RANGE, ControllerKind, Detrend, Focus, Init, InitialState, Jacobian,
                      Method, PidForm, SimulationMode, SimulationOptions, Structure, check_choice,
                      check_count, check_delay, check_order, check_seed, check_u_limits)
from .commands import (IdentifyFileOptions, IdentifyOptions, ReportOptions, SimulateOptions,
                       SweepOptions, TunePidOptions, WingSimulateOptions)

__all__ = ["Structure", "Focus", "Init", "Method", "Jacobian", "InitialState", "Detrend",
           "ORDER_RANGE", "ControllerKind", "PidForm", "SimulationMode", "SimulationOptions",
           "check_choice", "check_u_limits", "check_order", "check_count", "check_delay",
           "check_seed", "TunePidOptions", "IdentifyOptions",
           "IdentifyFileOptions", "SimulateOptions", "ReportOptions", "SweepOptions",
           "WingSimulateOptions"]
