"""The public API, mirroring the CLI: a notebook can do whatever a command does."""

from __future__ import annotations

from .design import (DesignConfig, PidController, UieLqgController, design_uie_lqg, loop_margins,
                     tune_pid)
from .errors import AtbmwError
from .io.convert import load, load_model, provenance, save
from .models import StateSpaceModel
from .simulation.engine import SimResult, simulate, simulate_batch


def identify(t, u, y, **kwargs):
    """Identify a continuous-time model from one record; see :func:`atbmw_tool.identification.identify`."""
    from .identification import identify as _identify

    return _identify(t, u, y, **kwargs)


def __getattr__(name: str):
    if name == "IdentResult":
        from .identification import IdentResult

        return IdentResult
    raise AttributeError(name)

__all__ = ["load", "load_model", "save", "identify", "design_uie_lqg", "tune_pid", "margins", "simulate",
           "simulate_batch", "provenance", "spec_classes", "DesignConfig", "UieLqgController",
           "PidController", "StateSpaceModel", "SimResult", "AtbmwError"]


def margins(controller, plant):
    """Loop margins (allmargin-style) of ``controller`` on ``plant``, broken at the plant input."""
    return loop_margins(controller, plant=plant)


def spec_classes() -> dict:
    """Name -> pydantic class of every spec kind, for JSON Schema export."""
    from .io import specs as S

    from .io.plant_specs import PneumaticCylinderSpec

    return {"model": S.ModelSpec, "design_config": S.DesignConfigSpec,
            "controller": S.ControllerSpec, "pid": S.PidSpec,
            "pneumatic_cylinder": PneumaticCylinderSpec}
