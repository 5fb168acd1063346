"""``atbmw nrte``: NRTE and tracking metrics of two runs (logs or SimResults in, numbers out).

Apart from :mod:`.simulate` because it reads logs only: no spec, so neither pydantic nor
the design modules are imported for it.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import DataError

__all__ = ["nrte_files", "run_columns"]


def run_columns(log, actuator: str | None = None) -> tuple[str, str]:
    """The output and reference columns of a run log: ``y`` and ``r``, or a wing run's
    ``NAME.y`` and ``NAME.r`` of the strut ``actuator`` (which a wing run requires).

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.io.logs import Log
    >>> run_columns(Log({"t": np.zeros(2), "B.y": np.zeros(2), "B.r": np.zeros(2)},
    ...                 metadata={"struts": ["B"]}), "B")
    ('B.y', 'B.r')
    """
    struts = log.metadata.get("struts") or []
    if struts and "y" not in log.columns:
        if actuator is None or actuator not in struts:
            what = "a wing run: give --actuator NAME" if actuator is None else (
                f"no strut {actuator!r} in this wing run")
            raise DataError(what, source=log.source, field="--actuator",
                            hint=f"the struts are {', '.join(struts)}")
        return f"{actuator}.y", f"{actuator}.r"
    return "y", "r"


def _run_signals(run, actuator=None):
    """``(t, y, r, unit of y, source)`` of a run: a log file or a :class:`SimResult`
    (a wing run's log: the strut ``actuator``'s columns)."""
    if isinstance(run, (str, Path)):
        from ..io.logs import read_log

        lg = read_log(run)
        y, r = run_columns(lg, actuator)
        return lg.time_seconds("t")[0], lg.column(y), lg.column(r), lg.unit(y), str(run)
    if hasattr(run, "channels"):  # a wing run (MimoResult): one strut's columns
        if actuator is None:
            raise DataError("a wing run: give the strut (actuator=NAME)", field="actuator",
                            hint=f"the struts are {', '.join(run.channels)}")
        j = run.index(actuator)
        return run.t, run.y[:, j], run.r[:, j], "mm", "(in-memory wing run)"
    if all(hasattr(run, a) for a in ("t", "y", "r")):
        unit = (getattr(run, "info", None) or {}).get("output_unit")
        return run.t, run.y, run.r, unit, "(in-memory run)"
    raise DataError(f"a run is a log file or a SimResult, got {type(run).__name__}", field="run")


def nrte_files(run_I, run_II, actuator: str | None = None):
    """alpha_I, alpha_II, NRTE and error norms from two runs (log files or SimResults);
    of a wing run's log, the strut ``actuator``'s (either run may be one)."""
    import numpy as np

    from ..simulation.metrics import NrteResult, alpha_I, alpha_II, nrte, tracking_metrics

    ta, ya, ra, ua, _ = _run_signals(run_I, actuator)
    tb, yb, rb, ub, src = _run_signals(run_II, actuator)
    if ta.size != tb.size or not np.allclose(ta, tb, rtol=0, atol=1e-9):
        raise DataError("the two runs are not on the same time grid", source=src, field="t",
                        hint="simulate both with the same reference, duration and dt")
    if not np.allclose(ra, rb, rtol=0, atol=1e-12):
        raise DataError("the two runs track different references", source=src, field="r")
    if ua and ub and ua != ub:
        raise DataError(f"output units differ: '{ua}' and '{ub}'", source=src, field="y")
    return NrteResult(alpha_I=alpha_I(ya, ra), alpha_II=alpha_II(yb, ya),
                      nrte_percent=nrte(ya, yb, ra), run_I=tracking_metrics(ta, ya, ra),
                      run_II=tracking_metrics(tb, yb, rb), unit=ua or "?")
