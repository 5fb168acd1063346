"""Loop analysis: margins (sampled and continuous), Nyquist, small gain, robustness, checks.

Names are imported lazily from their modules (:mod:`atbmw_tool._lazy`).
"""

from .._lazy import lazy_exports

_EXPORTS = {
    "margins": ("MarginsResult", "loop_margins"),
    "robustness": ("RobustnessResult", "check_robustness", "closed_loop"),
    "sampled": ("sampled_margins",),
}
__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
