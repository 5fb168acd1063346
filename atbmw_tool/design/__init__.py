"""Controller design: integral-action LQR, Kalman observer, UIE, robustness checks."""

from .config import DesignConfig, KalmanWeights, LqiWeights, UieWeights
from .controller import DesignChecks, UieLqgController, UieLqgGains, design_uie_lqg
from .kalman import kalman_gain
from .lqi import augment_integral, feedforward_gain, lqi_gains
from .margins import MarginsResult, loop_margins
from .pid import PID_FORMS, PidController, PidTuneResult, crossover_limit, tune_pid
from .robustness import RobustnessResult, check_robustness, closed_loop
from .uie import LowPassFilter, uie_gain

__all__ = [
    "DesignConfig", "KalmanWeights", "LqiWeights", "UieWeights", "DesignChecks",
    "UieLqgController", "UieLqgGains", "design_uie_lqg", "kalman_gain", "augment_integral",
    "feedforward_gain", "lqi_gains", "RobustnessResult", "check_robustness", "closed_loop",
    "LowPassFilter", "uie_gain", "MarginsResult", "loop_margins", "PID_FORMS", "PidController",
    "PidTuneResult", "crossover_limit", "tune_pid",
]
