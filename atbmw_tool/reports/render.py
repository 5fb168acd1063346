"""Drawing a report's figures, in parallel processes when there are several cores.

A report queues `FigureJob` objects (a drawing function of this package, its output
path and plain-data arguments) on a `FigurePool` as it computes its tables; worker
processes draw them meanwhile. Each drawing function is a pure function of its arguments,
so the files are the same byte for byte whether they are drawn here or in worker
processes, in any order.

The workers are forked (with matplotlib and the drawing modules already imported, so they
start at once) when the pool is made, before the report reads any log, so no reader thread
is forked; forking also leaves the main module alone (``spawn`` and ``forkserver`` import it
again in each worker, which breaks a script without an ``if __name__ == "__main__"``
guard). Where ``fork`` does not exist, or with one job or one core, the figures are drawn
in this process.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["FigureJob", "FigurePool", "default_jobs", "MAX_JOBS"]

#: At most this many drawing processes by default.
MAX_JOBS = 4
_PRELOAD = ["atbmw_tool.reports.time_figures", "atbmw_tool.reports.loop_figures",
            "atbmw_tool.reports.wind_tunnel_figures"]


@dataclass(frozen=True, eq=False)
class FigureJob:
    """One figure to draw: ``module.function(path, **kwargs)``.

    Attributes
    ----------
    function : str
        ``"time_figures.panels_figure"``: a module of `atbmw_tool.reports` and a function.
    path : Path
    kwargs : dict
        Plain data (arrays, strings, frozen dataclasses): it crosses a process boundary.
    """

    function: str
    path: Path
    kwargs: dict = field(default_factory=dict)


def _run(job: FigureJob) -> Path:
    module, name = job.function.rsplit(".", 1)
    fn = getattr(importlib.import_module(f"atbmw_tool.reports.{module}"), name)
    return Path(fn(job.path, **job.kwargs))


def default_jobs() -> int:
    """The cores this process may use, at most `MAX_JOBS`."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        n = os.cpu_count() or 1
    return max(1, min(MAX_JOBS, n))


def _warm() -> None:
    """Nothing: makes a worker start (and import matplotlib) while the report is computed."""


class FigurePool:
    """Draws figures as they are queued, in ``processes`` worker processes (or here, at the end).

    Use as a context manager; `submit` a job as soon as its data is ready, then
    `finish` waits for every figure (and raises the first drawing error).
    """

    def __init__(self, processes: int | None = None, expected: int = 2):
        n = default_jobs() if processes is None else max(1, int(processes))
        self.processes = max(1, min(n, expected))
        self.jobs: list[FigureJob] = []
        self._futures: list = []
        self._pool = None
        if self.processes > 1:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            try:
                ctx = mp.get_context("fork")
            except ValueError:  # no fork (Windows, macOS without it): draw here
                return
            for name in _PRELOAD:  # imported once, here: the forked workers inherit them
                importlib.import_module(name)
            from .figures import _plt

            _plt()
            self._pool = ProcessPoolExecutor(max_workers=self.processes, mp_context=ctx)
            for _ in range(self.processes):  # fork now, before any reader thread exists
                self._pool.submit(_warm)

    def submit(self, job: FigureJob) -> None:
        self.jobs.append(job)
        if self._pool is not None:
            self._futures.append(self._pool.submit(_run, job))

    def finish(self) -> list[Path]:
        """Every figure drawn; their paths in the order submitted."""
        if self._pool is None:
            return [_run(j) for j in self.jobs]
        try:
            return [f.result() for f in self._futures]
        finally:
            self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

