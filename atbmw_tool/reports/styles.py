"""How a report draws its runs: labels by controller kind and plant, one colour per controller.

A run is labelled "UIE-LQG · B Cat II" (never by file name); each controller (by the sha256
its runs record, or of its spec) keeps one colour in every figure, and its runs on different
plants differ by line style.
"""

from __future__ import annotations

import numpy as np

from . import figures as F
from .runs import Run, _meta_str

__all__ = ["run_styles", "u_limits"]


def u_limits(run: Run) -> tuple[float, float] | None:
    """The saturation limits a run was simulated with, from its metadata (None if none).

    Parameters
    ----------
    run : Run

    Returns
    -------
    (float, float) or None
    """
    opts = run.meta.get("options") if isinstance(run.meta, dict) else None
    lim = opts.get("u_limits") if isinstance(opts, dict) else None
    if isinstance(lim, (list, tuple)) and len(lim) == 2 and all(
            isinstance(v, (int, float)) and np.isfinite(v) for v in lim):
        return float(lim[0]), float(lim[1])
    return None


def _key(run: Run):
    return run.controller_sha or run.controller_name


def run_styles(runs: list, ctrls: list = ()) -> tuple[dict, dict]:
    """``({id(run): (label, style)}, {controller key: colour})`` for a report's figures.

    Parameters
    ----------
    runs : list of Run
    ctrls : list of ControllerInput
        Controllers given to the report; their sha256 keys share the colours of their runs.

    Returns
    -------
    (dict, dict)
    """
    colours = F.colour_map([_key(r) for r in runs] + [c.sha256 for c in ctrls])
    labels = {id(r): F.curve_label(r.controller_kind, _meta_str(r.meta, "plant", "path"))
              for r in runs}
    base = dict(labels)
    for r in runs:  # two controllers of one kind on one plant: add the controller's name
        if any(base[id(o)] == base[id(r)] and _key(o) != _key(r) for o in runs):
            labels[id(r)] = f"{base[id(r)]} ({r.controller_name.split(' (')[0]})"
    plants: dict = {}
    styles = {}
    for r in runs:
        seen = plants.setdefault(_key(r), [])
        if r.plant_sha not in seen:
            seen.append(r.plant_sha)
        ls = F.LINE_STYLES[seen.index(r.plant_sha) % len(F.LINE_STYLES)]
        styles[id(r)] = (labels[id(r)], {"color": colours[_key(r)], "ls": ls})
    return styles, colours
