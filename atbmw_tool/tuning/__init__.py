"""Tuning: design by targets and the PID"s phase-margin tuning.

Names are imported lazily from their modules (:mod:`atbmw_tool._lazy`).
"""

from .._lazy import lazy_exports

_EXPORTS = {
    "pid_tuning": ("PidTuneResult", "crossover_limit", "tune_pid"),
}
__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
