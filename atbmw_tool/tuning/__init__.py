"""Tuning: design by targets and the PID's phase-margin tuning.

Names are imported lazily from their modules (PEP 562), so a command that needs one of
them does not load the others.
"""

_EXPORTS = {
    "pid_tuning": ('PidTuneResult', 'crossover_limit', 'tune_pid'),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f".{module}", __name__), name)


def __dir__():
    return __all__
