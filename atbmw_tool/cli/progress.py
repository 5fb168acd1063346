"""Progress on stderr for work that takes more than about two seconds, sized to the work.

On a terminal, a rich bar (``done/total UNIT``, with the rate and the time left when the
caller gives them). Off a terminal (a log file, CI), a line per tenth of the work, or per
step when there are fewer than ten, starting once the work has run :data:`DELAY_S` seconds,
so quick runs print nothing::

    sweep: 120/400 plants (30 %), 6 s, 20 plants/s, about 14 s left

``-q/--quiet`` (:func:`~atbmw_tool.cli.conventions.quiet`) turns both off.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time

from .conventions import quiet as _quiet_flag

#: Off a terminal, no line before the work has run this long [s].
DELAY_S = 2.0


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
    """

    def __init__(self, description: str, unit: str = "", *, delay: float | None = None,
                 write=None, clock=time.monotonic, rate: bool = False):
        self.description, self.unit, self.rate = description, unit, rate
        self.delay = DELAY_S if delay is None else delay
        self._write = write or (lambda text: print(text, file=sys.stderr, flush=True))
        self._clock = clock
        self._t0 = clock()
        self._last = None  # the step of the last line printed
        self._lock = threading.Lock()

    def update(self, done: float, total: float, label: str | None = None) -> None:
        """Report ``done`` of ``total`` (``label``: what runs now, e.g. a stage's name)."""
        with self._lock:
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
    if quiet or _quiet_flag():
        yield None
        return
    if not sys.stderr.isatty():
        yield LineProgress(description, unit, rate=rate).update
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
