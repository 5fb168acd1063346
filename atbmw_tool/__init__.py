"""atbmw: actuator identification, UIE-integrated LQG design, simulation and reports.

The top-level API mirrors the CLI::

    import atbmw_tool as at
    model = at.load("datasets/paper/models/B_catI.yaml")
    ctrl = at.design_uie_lqg(model)
    at.save(ctrl, "B_uie_lqg.yaml")
    run = at.simulate(ctrl, at.load("datasets/paper/models/B_catII.yaml"), t, r)

Signals are 1-D arrays over time; state trajectories are ``(n_samples, n_states)``.
Names are resolved lazily (PEP 562), so ``import atbmw_tool`` and the CLI start fast.
"""

from ._lazy import lazy_exports
from ._version import __version__

__all__, __getattr__, __dir__ = lazy_exports(__name__, {"_version": ("__version__",), "api": (
    "load", "load_model", "save", "identify", "design_uie_lqg", "tune_pid",
    "margins", "simulate", "simulate_batch", "provenance", "stepinfo", "DesignConfig",
    "StateSpaceModel", "UieLqgController", "PidController", "SimResult", "IdentResult",
    "AtbmwError", "export", "replay", "sweep", "design_to_targets", "DesignTargets",
    "check", "nrte", "report", "linearize",
    "check_recovery", "RecoveryTargets", "bumpless_state", "hold_input", "identify_friction",
    # what the paper's tables are built from (atbmw_tool.paper uses only this API)
    "scenario", "parse_expression", "rms", "SimulationOptions", "WindTunnelScenario",
    "load_wind_tunnel_scenario", "wind_reference", "aerodynamic_load", "run_seed",
    "simulate_wind_tunnel", "write_simulation_log", "RunSources", "RunRecord",
    "generate_datasets", "identify_file", "LogSelection", "load_spec", "read_yaml",
    "generate_lead_screw_datasets",
    "write_text_atomic", "check_stop", "SpecError", "wing_simulate")})
