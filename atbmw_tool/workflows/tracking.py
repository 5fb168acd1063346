"""``atbmw nrte``: NRTE and tracking metrics of two runs (logs or SimResults in, numbers out).

Apart from :mod:`.simulate` because it reads logs only: no spec, so neither pydantic nor
the design modules are imported for it.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import DataError

__all__ = ["nrte_files"]


def _run_signals(run):
    """``(t, y, r, unit of y, source)`` of a run: a log file or a :class:`SimResult`."""
    if isinstance(run, (str, Path)):
        from ..io.logs import read_log

        lg = read_log(run)
        return lg.time_seconds("t")[0], lg.column("y"), lg.column("r"), lg.unit("y"), str(run)
    if all(hasattr(run, a) for a in ("t", "y", "r")):
        unit = (getattr(run, "info", None) or {}).get("output_unit")
        return run.t, run.y, run.r, unit, "(in-memory run)"
    raise DataError(f"a run is a log file or a SimResult, got {type(run).__name__}", field="run")


def nrte_files(run_I, run_II) -> dict:
    """alpha_I, alpha_II, NRTE and error norms from two runs (log files or SimResults)."""
    import numpy as np

    from ..simulation.metrics import alpha_I, alpha_II, nrte, tracking_metrics

    ta, ya, ra, ua, _ = _run_signals(run_I)
    tb, yb, rb, ub, src = _run_signals(run_II)
    if ta.size != tb.size or not np.allclose(ta, tb, rtol=0, atol=1e-9):
        raise DataError("the two runs are not on the same time grid", source=src, field="t",
                        hint="simulate both with the same reference, duration and dt")
    if not np.allclose(ra, rb, rtol=0, atol=1e-12):
        raise DataError("the two runs track different references", source=src, field="r")
    if ua and ub and ua != ub:
        raise DataError(f"output units differ: '{ua}' and '{ub}'", source=src, field="y")
    return {"alpha_I": alpha_I(ya, ra), "alpha_II": alpha_II(yb, ya), "nrte_percent": nrte(ya, yb, ra),
            "run_I": tracking_metrics(ta, ya, ra), "run_II": tracking_metrics(tb, yb, rb),
            "unit": ua or "?"}
