"""The public API, mirroring the CLI: a notebook can do whatever a command does."""

from __future__ import annotations

from .design import DesignConfig, UieLqgController, design_uie_lqg
from .errors import AtbmwError
from .io.convert import load, load_model, provenance, save
from .models import StateSpaceModel

__all__ = ["load", "load_model", "save", "design_uie_lqg", "provenance", "spec_classes",
           "DesignConfig", "UieLqgController", "StateSpaceModel", "AtbmwError"]


def spec_classes() -> dict:
    """Name -> pydantic class of every spec kind, for JSON Schema export."""
    from .io import specs as S

    from .io.plant_specs import PneumaticCylinderSpec

    return {"model": S.ModelSpec, "design_config": S.DesignConfigSpec,
            "controller": S.ControllerSpec, "pid": S.PidSpec,
            "pneumatic_cylinder": PneumaticCylinderSpec}
