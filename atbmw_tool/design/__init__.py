"""Controller design: integral-action LQR, Kalman observer, UIE, PID tuning, margins, robustness.

Names are imported lazily from their modules (PEP 562) so that a command needing only the
UIE-LQG does not load the PID tuner and its optimizers.
"""

_EXPORTS = {
    "config": ("DesignConfig", "KalmanWeights", "LqiWeights", "UieWeights"),
    "controller": ("DesignChecks", "UieLqgController", "UieLqgGains", "design_uie_lqg"),
    "kalman": ("kalman_gain",),
    "lqi": ("augment_integral", "feedforward_gain", "lqi_gains"),
    "margins": ("MarginsResult", "loop_margins"),
    "pid": ("PID_FORMS", "PidController"),
    "pid_tuning": ("PidTuneResult", "crossover_limit", "tune_pid"),
    "robustness": ("RobustnessResult", "check_robustness", "closed_loop"),
    "sampled": ("sampled_margins",),
    "uie": ("LowPassFilter", "uie_gain"),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'atbmw_tool.design' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f".{module}", __name__), name)


def __dir__():
    return __all__
