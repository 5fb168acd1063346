"""What a run records about how it was simulated that its figures show (saturation limits).

Colours, line styles and markers are the visual language's (`atbmw_tool.reports.visual`).
"""

from __future__ import annotations

import numpy as np

from .runs import Run

__all__ = ["u_limits"]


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
