"""``atbmw stepinfo``: step metrics of a simulated or logged run (path in, table out)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["stepinfo_file", "format_stepinfo"]


def stepinfo_file(run_path: Path, *, settling_threshold: float = 0.02, y_column: str | None = None,
                  r_column: str | None = None, y_init: float | None = None,
                  actuator: str | None = None):
    """Step metrics of every step of ``r`` in a run log (Parquet or CSV with t, r, y).

    Parameters
    ----------
    run_path : Path
        A run written by ``atbmw simulate`` (or any log with the columns).
    settling_threshold : float
        Settling band as a fraction of each step (0.02 = 2 %).
    y_column, r_column : str, optional
        Column names of the output and the reference (default ``y`` and ``r``, or a wing
        run's ``NAME.y`` and ``NAME.r``).
    y_init : float, optional
        Initial output of a step at ``t[0]`` (a reference that starts at a non-zero
        constant); ``y[0]`` by default.
    actuator : str, optional
        The strut of a wing run (``atbmw wing simulate``'s log).

    Returns
    -------
    metrics : list of StepMetrics
    unit : str or None
        The output's unit recorded in the log.

    Examples
    --------
    >>> import tempfile, numpy as np
    >>> from atbmw_tool.io.logs import write_log
    >>> t = np.arange(0, 2, 1e-3); r = np.where(t >= 0.5, 1.0, 0.0)
    >>> y = np.where(t >= 0.5, 1 - np.exp(-(t - 0.5) / 0.05), 0.0)
    >>> p = Path(tempfile.mkdtemp()) / "run.parquet"
    >>> _ = write_log(p, {"t": t, "r": r, "y": y}, units={"t": "s", "r": "mm", "y": "mm"})
    >>> m, unit = stepinfo_file(p)
    >>> len(m), unit, round(m[0].rise_time, 3)
    (1, 'mm', 0.11)
    """
    from ..io.logs import read_log
    from ..simulation.step_metrics import stepinfo

    from .tracking import run_columns

    log = read_log(run_path)
    y_default, r_default = run_columns(log, actuator)
    y_column, r_column = y_column or y_default, r_column or r_default
    t, y, r = log.column("t"), log.column(y_column), log.column(r_column)
    return (stepinfo(t, y, r, settling_threshold=settling_threshold, y_init=y_init,
                     source=str(run_path)), log.unit(y_column))


def format_stepinfo(metrics, unit: str | None = None) -> str:
    """A plain-text table of step metrics, one row per step.

    Parameters
    ----------
    metrics : list of StepMetrics
    unit : str, optional
        Output unit for the value columns.

    Returns
    -------
    str

    Examples
    --------
    >>> from atbmw_tool.simulation.step_metrics import stepinfo
    >>> import numpy as np
    >>> t = np.arange(0, 1, 1e-3); r = (t >= 0.1) * 1.0
    >>> print(format_stepinfo(stepinfo(t, r, r)).splitlines()[0].split()[:3])
    ['step', 't0[s]', 'r']
    """
    u = f"[{unit}]" if unit else ""
    head = (f"{'step':>4} {'t0[s]':>9} {'r' + u:>16} {'rise[s]':>9} {'settle[s]':>9} "
            f"{'over[%]':>8} {'under[%]':>8} {'peak' + u:>12} {'t_peak[s]':>9} {'e_ss' + u:>11}")
    rows = [head]
    for i, m in enumerate(metrics, 1):
        rows.append(f"{i:>4} {m.step_time:>9.4g} {m.r_before:>7.4g}->{m.r_after:<7.4g} "
                    f"{m.rise_time:>9.4g} {m.settling_time:>9.4g} {m.overshoot:>8.3f} "
                    f"{m.undershoot:>8.3f} {m.peak:>12.5g} {m.peak_time:>9.4g} "
                    f"{m.steady_state_error:>11.3g}")
    return "\n".join(rows)
