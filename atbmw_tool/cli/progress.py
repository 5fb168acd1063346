"""Progress on stderr for work that takes more than about two seconds, sized to the work.

On a terminal, a rich bar (``done/total UNIT``, with the rate and the time left when the
caller gives them). Off a terminal (a log file, CI), a line per tenth of the work, or per
step when there are fewer than ten, starting once the work has run :data:`DELAY_S` seconds,
so quick runs print nothing::

    sweep: 120/400 plants (30 %), 6 s, 20 plants/s, about 14 s left

``-q/--quiet`` (:func:`~atbmw_tool.cli.conventions.quiet`) turns both off, as does the
environment variable ``ATBMW_PROGRESS=off`` (for a whole session: the test suite sets it, so
that a slow machine never adds lines to an output a test compares).
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time

from .conventions import quiet as _quiet_flag

#: Off a terminal, no line before the work has run this long [s].
DELAY_S = 2.0


def _off(quiet: bool) -> bool:
    """No progress: ``quiet``, ``-q`` on the command line, or ``ATBMW_PROGRESS=off``."""
    return quiet or _quiet_flag() or os.environ.get("ATBMW_PROGRESS", "").lower() in (
        "off", "0", "no")


class LineProgress:
    """Progress as lines: one per tenth of the work (per step below ten steps).

    Parameters
    ----------
    description : str
        What is running (``sweep``, ``identifying``).
    unit : str
        What is counted (``plants``, ``stages``); empty for none.
    delay : float, optional
        Seconds before the first line (none when the work is done sooner; default
        :data:`DELAY_S`).
    write : callable(str), optional
        Where a line goes (default: stderr).
    clock : callable() -> float, optional
        Seconds (default :func:`time.monotonic`).
    rate : bool
        Print the rate and the time left.

    Examples
    --------
    >>> now = [0.0]
    >>> p = LineProgress("sweep", "plants", delay=2.0, write=print, clock=lambda: now[0], rate=True)
    >>> p.update(100, 400); now[0] = 3.0; p.update(150, 400); p.update(155, 400)
    sweep: 150/400 plants (37 %), 3 s, 50 plants/s, about 5 s left
    >>> now[0] = 8.0; p.update(400, 400)
    sweep: 400/400 plants (100 %), 8 s, 50 plants/s
    >>> q = LineProgress("identifying", "evaluations", delay=0, write=print, clock=lambda: 3.0)
    >>> q.update(20, 200); q.update(62, 200); q.finish()
    identifying: 20/200 evaluations (10 %), 0 s
    identifying: 62/200 evaluations (31 %), 0 s
    identifying: done, 62 evaluations, 0 s
    """

    def __init__(self, description: str, unit: str = "", *, delay: float | None = None,
                 write=None, clock=time.monotonic, rate: bool = False):
        self.description, self.unit, self.rate = description, unit, rate
        self.delay = DELAY_S if delay is None else delay
        self._write = write or (lambda text: print(text, file=sys.stderr, flush=True))
        self._clock = clock
        self._t0 = clock()
        self._last = None  # the step of the last line printed
        self._last_done = self._total = None  # the last update's count and total
        self._lock = threading.Lock()

    def update(self, done: float, total: float, label: str | None = None) -> None:
        """Report ``done`` of ``total`` (``label``: what runs now, e.g. a stage's name)."""
        with self._lock:
            self._last_done, self._total = done, total
            elapsed = self._clock() - self._t0
            if total <= 0 or elapsed < self.delay:
                return
            steps = min(10, int(total)) if total >= 1 else 10
            step = int(steps * min(done, total) / total)
            if self._last is not None and step <= self._last and done < total:
                return
            if self._last == steps:
                return
            self._last = step
            self._write(self._line(done, total, elapsed, label))

    def finish(self) -> None:
        """A last line when lines were printed but the count stopped short of its total (an
        estimated total, such as an identification's evaluation budget)."""
        with self._lock:
            if self._last is None or self._last_done is None or self._last_done >= self._total:
                return
            unit = f" {self.unit}" if self.unit else ""
            self._write(f"{self.description}: done, {int(self._last_done):,}{unit}, "
                        f"{self._clock() - self._t0:.0f} s")

    def _line(self, done, total, elapsed, label) -> str:
        what = f"{self.description} ({label})" if label else self.description
        unit = f" {self.unit}" if self.unit else ""
        done = int(done)  # a running chunk's share of its plants is a fraction
        text = (f"{what}: {done:,}/{int(total):,}{unit} ({int(100 * done / total)} %), "
                f"{elapsed:.0f} s")
        if self.rate and done > 0 and elapsed > 0:
            per_s = done / elapsed
            text += f", {per_s:,.0f}{unit}/s"
            if done < total:
                text += f", about {(total - done) / per_s:.0f} s left"
        return text


@contextlib.contextmanager
def progress(description: str, unit: str = "", *, quiet: bool = False, rate: bool = False):
    """Yield ``update(done, total, label=None)``, or None under ``-q`` (or ``quiet``).

    A rich bar on a terminal, :class:`LineProgress` lines otherwise.
    """
    if _off(quiet):
        yield None
        return
    if not sys.stderr.isatty():
        lines = LineProgress(description, unit, rate=rate)
        yield lines.update
        lines.finish()
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    unit_text = f" {unit}" if unit else ""
    columns = [TextColumn("{task.description:<18}"), BarColumn(),
               TextColumn("{task.completed:,.0f}/{task.total:,.0f}" + unit_text),
               TimeElapsedColumn()]
    if rate:
        columns.append(TextColumn("{task.fields[rate]}"))
    t0 = time.monotonic()
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(description, total=1, rate="")

        def update(done: float, total: float, label: str | None = None) -> None:
            fields = {}
            if rate:
                elapsed = time.monotonic() - t0
                per_s = done / elapsed if done and elapsed > 0 else 0.0
                left = f", ETA {(total - done) / per_s:.0f} s" if per_s > 0 and done < total else ""
                fields["rate"] = f"{per_s:,.0f}{unit_text}/s{left}" if per_s else ""
            bar.update(task, completed=done, total=total, description=label or description,
                       **fields)

        yield update


@contextlib.contextmanager
def stage_progress(quiet: bool = False):
    """Yield ``progress(name, done, total)`` for a run of named stages (``atbmw paper``)."""
    with progress("paper", "stages", quiet=quiet) as update:
        yield None if update is None else (lambda name, done, total: update(done, total, name))


@contextlib.contextmanager
def count_progress(description: str, quiet: bool = False, unit: str = ""):
    """Yield ``progress(done, total)`` for loops with a known length."""
    with progress(description, unit, quiet=quiet) as update:
        yield None if update is None else (lambda done, total: update(done, total))


@contextlib.contextmanager
def activity(description: str, *, every: float = 10.0, quiet: bool = False):
    """Show that work of no known size is running: a spinner with the elapsed time on a
    terminal; off a terminal, a line every ``every`` seconds once :data:`DELAY_S` have
    passed (``design: running, 12 s``). Nothing under ``-q``, and nothing for quick work.

    Examples
    --------
    >>> with activity("design", quiet=True):
    ...     pass
    """
    if _off(quiet):
        yield
        return
    if sys.stderr.isatty():
        from rich.console import Console

        with Console(stderr=True).status(f"{description}..."):
            yield
        return
    done, t0 = threading.Event(), time.monotonic()

    def beat():
        wait = max(DELAY_S, every)
        while not done.wait(wait):
            print(f"{description}: running, {time.monotonic() - t0:.0f} s", file=sys.stderr,
                  flush=True)
            wait = every

    thread = threading.Thread(target=beat, name="atbmw-activity", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
