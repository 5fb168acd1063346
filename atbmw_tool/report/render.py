"""Drawing a report's figures, in parallel processes when there are several cores.

A report collects :class:`FigureJob` objects (a drawing function of this package, its output
path and plain-data arguments) while it computes its tables, then draws them all. Each
drawing function is a pure function of its arguments, so the files are the same byte for
byte whether they are drawn here or in worker processes, in any order.

Workers come from a ``forkserver`` that imports matplotlib once (a fresh process, so the
report's own threads, e.g. pyarrow's, are not forked); where that start method does not
exist, or with one job or one core, the figures are drawn in this process.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["FigureJob", "draw_figures", "default_jobs", "MAX_JOBS"]

#: At most this many drawing processes by default.
MAX_JOBS = 4
_PRELOAD = ["atbmw_tool.report.time_figures", "atbmw_tool.report.loop_figures",
            "atbmw_tool.report.wind_tunnel_figures"]


@dataclass(frozen=True, eq=False)
class FigureJob:
    """One figure to draw: ``module.function(path, **kwargs)``.

    Attributes
    ----------
    function : str
        ``"time_figures.panels_figure"``: a module of :mod:`atbmw_tool.report` and a function.
    path : Path
    kwargs : dict
        Plain data (arrays, strings, frozen dataclasses): it crosses a process boundary.
    """

    function: str
    path: Path
    kwargs: dict = field(default_factory=dict)


def _run(job: FigureJob) -> Path:
    module, name = job.function.rsplit(".", 1)
    fn = getattr(importlib.import_module(f"atbmw_tool.report.{module}"), name)
    return Path(fn(job.path, **job.kwargs))


def default_jobs() -> int:
    """The cores this process may use, at most :data:`MAX_JOBS`."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        n = os.cpu_count() or 1
    return max(1, min(MAX_JOBS, n))


def draw_figures(jobs: list[FigureJob], processes: int | None = None) -> list[Path]:
    """Draw every job; return the paths in the order of ``jobs``.

    Parameters
    ----------
    jobs : list of FigureJob
    processes : int, optional
        Drawing processes; by default :func:`default_jobs`. 1 draws here.

    Returns
    -------
    list of Path
    """
    n = default_jobs() if processes is None else max(1, int(processes))
    n = min(n, len(jobs))
    if n <= 1:
        return [_run(j) for j in jobs]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    try:
        ctx = mp.get_context("forkserver")
    except ValueError:  # no forkserver (Windows): draw here
        return [_run(j) for j in jobs]
    ctx.set_forkserver_preload(_PRELOAD)
    # The largest figures first, so the last one to finish is a small one.
    order = sorted(range(len(jobs)), key=lambda i: -_weight(jobs[i]))
    out: list = [None] * len(jobs)
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
        futures = {i: pool.submit(_run, jobs[i]) for i in order}
        for i, f in futures.items():
            out[i] = f.result()
    return out


def _weight(job: FigureJob) -> int:
    rows = job.kwargs.get("rows")
    if rows:
        return sum(p is not None for r in rows for p in r)
    return 3 if job.kwargs.get("nyquist") is not None else 2
