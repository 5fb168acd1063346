"""Controller synthesis: integral-action LQR, Kalman observer, UIE, the UIE-LQG and the PID.

Names are imported lazily from their modules (PEP 562), so a command that needs one of
them does not load the others.
"""

_EXPORTS = {
    "config": ('DesignConfig', 'KalmanWeights', 'LqiWeights', 'UieWeights'),
    "controller": ('DesignChecks', 'UieLqgController', 'UieLqgGains', 'design_uie_lqg'),
    "kalman": ('kalman_gain',),
    "lqi": ('augment_integral', 'feedforward_gain', 'lqi_gains'),
    "pid": ('PID_FORMS', 'PidController'),
    "uie": ('LowPassFilter', 'uie_gain'),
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
