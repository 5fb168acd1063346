"""What ``atbmw export`` exports: the controller (or plant) read from its spec, its limits,
and the provenance recorded with it. Shared by the C, .mat and JSON export
(:mod:`.export`) and the FMU export (:mod:`.fmu`)."""

from __future__ import annotations

from pathlib import Path

from .._version import __version__
from ..errors import AtbmwWarning, DataError, SpecError
from ..io.convert import load, sha256_file

__all__ = ["CONTROLLER_KINDS", "choice", "load_controller", "spec_nominal", "pick_limits",
           "export_info", "with_source"]

CONTROLLER_KINDS = ("uie_lqg", "lqg", "pid")


def choice(value, allowed, what):
    """``value`` if it is one of ``allowed``, else a DataError naming ``--what``."""
    if value not in allowed:
        raise DataError(f"unknown {what} {value!r}", field=f"--{what}",
                        hint=f"one of: {', '.join(str(a) for a in allowed)}")
    return value


def load_controller(controller):
    """(controller object, path or None)."""
    if isinstance(controller, (str, Path)):
        return load(controller, expect=CONTROLLER_KINDS), Path(controller)
    if not hasattr(controller, "as_lti"):
        raise SpecError(f"{type(controller).__name__} is not a controller", field="controller")
    return controller, None


def spec_nominal(ctrl, path):
    """The model a PID spec records it was tuned on (units, holding input), else None."""
    if path is None or getattr(ctrl, "nominal_model", None) is not None:
        return None
    from ..io.convert import load_spec, model_from_spec

    _, spec = load_spec(path)
    return model_from_spec(spec.nominal_model) if spec.nominal_model is not None else None


def pick_limits(ctrl, u_limits, fallback=None):
    """The :class:`~atbmw_tool.simulation.saturation.ULimitsChoice` of ``u_limits``, else
    ``fallback`` (a replayed log's), else the spec's limits (one warning when the limits used
    differ from the spec's)."""
    import warnings

    from ..simulation.saturation import resolve_u_limits

    picked = resolve_u_limits(getattr(ctrl, "u_limits", None), u_limits, fallback=fallback)
    if picked.warning:
        warnings.warn(picked.warning, AtbmwWarning, stacklevel=3)
    return picked


def export_info(path: Path | None, command: str | None) -> dict:
    """The provenance written into exported code: spec, its sha256, tool version, command."""
    return {"spec": str(path) if path else "(in-memory controller)",
            "spec_sha256": sha256_file(path) if path else "n/a", "tool_version": __version__,
            "command": command or "atbmw_tool.export()"}


def with_source(exc, path):
    """``exc`` with the spec file as its source when the field is one of the spec's."""
    if exc.field in ("dt", "u_limits", "kind") and path is not None:
        return exc.with_context(source=str(path))
    return exc
