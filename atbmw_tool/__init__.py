"""atbmw: actuator identification, UIE-integrated LQG design, simulation and reports.

The top-level API mirrors the CLI::

    import atbmw_tool as at
    model = at.load("datasets/paper/models/B_catI.yaml")
    ctrl = at.design_uie_lqg(model)
    at.save(ctrl, "B_uie_lqg.yaml")

Signals are 1-D arrays over time; state trajectories are ``(n_samples, n_states)``.
"""

from ._version import __version__
from .api import (AtbmwError, DesignConfig, PidController, SimResult, StateSpaceModel,
                  UieLqgController, design_uie_lqg, load, load_model, margins, provenance, save,
                  simulate, simulate_batch, tune_pid)

__all__ = ["__version__", "load", "load_model", "save", "design_uie_lqg", "tune_pid", "margins",
           "simulate", "simulate_batch", "provenance", "DesignConfig", "StateSpaceModel",
           "UieLqgController", "PidController", "SimResult", "AtbmwError"]
