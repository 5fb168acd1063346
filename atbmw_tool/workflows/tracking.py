"""``atbmw nrte``: NRTE and tracking metrics of two runs (logs in, numbers out).

Apart from :mod:`.simulate` because it reads logs only: no spec, so neither pydantic nor
the design modules are imported for it.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import DataError

__all__ = ["nrte_files"]


def nrte_files(run_I: Path, run_II: Path) -> dict:
    """alpha_I, alpha_II, NRTE and error norms from two simulation logs."""
    import numpy as np

    from ..io.logs import read_log
    from ..simulation.metrics import alpha_I, alpha_II, nrte, tracking_metrics

    a, b = read_log(run_I), read_log(run_II)
    ta, tb = a.time_seconds("t")[0], b.time_seconds("t")[0]
    if ta.size != tb.size or not np.allclose(ta, tb, rtol=0, atol=1e-9):
        raise DataError("the two runs are not on the same time grid", source=str(run_II), field="t",
                        hint="simulate both with the same reference, duration and dt")
    ra, rb = a.column("r"), b.column("r")
    if not np.allclose(ra, rb, rtol=0, atol=1e-12):
        raise DataError("the two runs track different references", source=str(run_II), field="r")
    ya, yb = a.column("y"), b.column("y")
    if a.unit("y") and b.unit("y") and a.unit("y") != b.unit("y"):
        raise DataError(f"output units differ: '{a.unit('y')}' and '{b.unit('y')}'",
                        source=str(run_II), field="y")
    return {"alpha_I": alpha_I(ya, ra), "alpha_II": alpha_II(yb, ya), "nrte_percent": nrte(ya, yb, ra),
            "run_I": tracking_metrics(ta, ya, ra), "run_II": tracking_metrics(tb, yb, rb),
            "unit": a.unit("y") or "?"}
