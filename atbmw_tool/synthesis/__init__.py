"""Controller synthesis: integral-action LQR, Kalman observer, UIE, the UIE-LQG and the PID.

Names are imported lazily from their modules (:mod:`atbmw_tool._lazy`).
"""

from .._lazy import lazy_exports

_EXPORTS = {
    "config": ("DesignConfig", "KalmanWeights", "LqiWeights", "UieWeights"),
    "controller": ("DesignChecks", "UieLqgController", "UieLqgGains", "design_uie_lqg"),
    "kalman": ("kalman_gain",),
    "lqi": ("augment_integral", "feedforward_gain", "lqi_gains"),
    "pid": ("PID_FORMS", "PidController"),
    "uie": ("LowPassFilter", "uie_gain"),
}
__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
