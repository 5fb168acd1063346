"""``atbmw wing linearize``: the SISO model one strut's actuator sees inside the wing.

Path in, path out: a ``kind: wing`` spec, the strut, what the other struts do (``locked``,
``free``, or ``closed`` under their controller specs), the coupling factor, and the model
spec to write (:func:`atbmw_tool.wing.linearize.strut_model`; continuous for ``locked`` and
``free``, discrete at the controllers' ``dt`` for ``closed``). The spec's description says
how the model was obtained, its provenance names the wing and the controllers.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import DataError, WingError
from ..io.atomic import check_output_path

__all__ = ["wing_linearize_file", "parse_controllers"]

_HOW = {
    "locked": "the other strokes held at their drawn length (delta_j = 0): the actuator loaded by "
              "alpha K_c[i, i] / g_i = {load:.6g} V/mm alone; continuous",
    "free": "the other actuators unpowered (u_j = 0), back-driven through the truss with their "
            "own dynamics: the ({name}, {name}) channel of the coupled plant; continuous",
    "closed": "the other actuators under their sampled controllers (r = 0, no saturation): the "
              "ZOH of the coupled plant at dt = {dt:g} s with them closed around their channels; "
              "discrete, u_{name} held over the sample",
}


def parse_controllers(controllers) -> dict:
    """The command line's ``NAME=CTRL.yaml`` list as ``{strut: Path}``, each name once."""
    from ..io.option_text import parse_named

    return {k: Path(v) for k, v in parse_named(controllers or [], "--controller",
                                                "NAME=CTRL.yaml", "L=L_uie.yaml").items()}


def _description(wing, wing_path, at: str, others: str, coupling: float, model) -> str:
    i = wing.struts.index(at)
    load = float(wing.condensed.at(coupling)[i, i]) / float(wing.force_gains[at])
    how = _HOW[others].format(load=load, name=at, dt=model.dt or 0.0)
    return (f"strut {at}'s actuator inside the wing {wing.name or Path(wing_path).name} "
            f"(u_{at} -> stroke {at}, mm) at coupling {coupling:g}, from the drawing: {how}")


def wing_linearize_file(wing_path: Path, at: str, output: Path, others: str = "free",
                        controllers: dict | None = None, coupling: float = 1.0, *,
                        command: str | None = None):
    """Write the SISO model strut ``at``'s actuator sees inside the wing as a model spec.

    Parameters
    ----------
    wing_path : Path
        The ``kind: wing`` spec.
    at : str
        The active strut.
    output : Path
        The model spec to write (``kind: state_space``).
    others : {"locked", "free", "closed"}
        What the other struts do (:func:`atbmw_tool.wing.linearize.strut_model`).
    controllers : dict of str -> Path, optional
        ``closed`` only: a controller spec for every other strut; one for ``at`` itself
        gives the margins of its sampled loop on the model.
    coupling : float
        The factor ``alpha`` on the passive members and the skin (0: none).
    command : str, optional
        The command line, for the provenance.

    Returns
    -------
    (StateSpaceModel, MarginsResult or None)
        The model written, and the sampled margins of ``at``'s controller on it (when given).
    """
    from ..io.convert import load, provenance, save
    from ..wing.linearize import OTHERS, strut_model
    from .wing import _check_struts, load_wing_controllers

    check_output_path(output)
    wing = load(wing_path, expect=("wing",))
    _check_struts([at], wing.struts, "--at", str(wing_path))
    if others not in OTHERS:
        raise DataError(f"must be one of {', '.join(OTHERS)}, got {others!r}", field="--others")
    controllers = dict(controllers or {})
    if controllers and others != "closed":
        raise DataError(f"controllers are used with --others closed only (--others {others})",
                        field="--controller", hint="pass --others closed, or leave out -c")
    ctrls = (load_wing_controllers(wing, wing_path, controllers,
                                   required=[n for n in wing.struts if n != at])
             if others == "closed" else {})
    try:
        model = strut_model(wing, at, others, ctrls, coupling)
    except WingError as exc:
        raise exc.with_context(source=str(wing_path)) from None
    mine = ctrls.get(at)
    margins = None
    if mine is not None:
        from ..analysis.sampled import sampled_margins

        margins = sampled_margins(mine, model)
    inputs = [Path(wing_path)] + [Path(controllers[n]) for n in wing.struts if n in controllers]
    save(model, output, description=_description(wing, wing_path, at, others, coupling, model),
         prov=provenance(inputs, command))
    return model, margins
