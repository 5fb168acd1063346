"""A stop request (SIGINT, SIGTERM) that no library on the way can swallow.

:func:`install` (the CLI entry point calls it) makes SIGINT and SIGTERM record a
process-wide request as well as raise :class:`StopRequested`, a ``KeyboardInterrupt``.
Code on the way can swallow the exception: Arrow's C++ converter imports pandas on first
use and turns any Python error of that import into a status it drops, so a signal that
lands in that import used to vanish and the run went on to replace its output. Nothing
can unset the request; it is honoured at three places:

* every atomic write checks it on entry and immediately before its rename, and aborts
  with its temporary file removed (:func:`committing`);
* long loops call :func:`check` between steps (identification evaluations, sweep chunks,
  report figures, paper stages);
* the CLI boundary exits 130 (SIGINT) or 143 (SIGTERM) whenever it is set.

A request that comes after an output was renamed into place, before any further step or
write, finds a command that may have nothing left to do: it gets :data:`GRACE` seconds to
finish (exit 0, its output written before the signal), then it is interrupted. A second
signal always interrupts at once. So every run either exits non-zero with each output it
did not finish untouched, or exits 0 with outputs written before the signal.

With ``ATBMW_TRACE=1`` each step, write and signal prints ``atbmw-trace: EVENT`` on
stderr: the readiness marker the interrupt tests wait for before they signal.

Examples
--------
Nothing is requested until a signal arrives (or :func:`request` is called):

>>> from atbmw_tool import stop
>>> stop.requested() is None
True
>>> stop.check("a step")          # passes: no request
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from typing import Iterator

__all__ = ["StopRequested", "install", "reset", "request", "requested", "pending", "check",
           "committing", "begin", "started", "finish", "exit_code", "signal_name", "written",
           "trace", "GRACE"]

#: Seconds a command may take to finish once a stop request came after its last write.
GRACE = 1.0

_WORK, _COMMITTING, _WRITTEN, _DONE = "work", "committing", "written", "done"
_SIGNALS = ("SIGINT", "SIGTERM")


class StopRequested(KeyboardInterrupt):
    """Raised where a stop request is honoured; ``signum`` is the signal (None: none)."""

    def __init__(self, signum: int | None = None):
        super().__init__(signal_name(signum))
        self.signum = signum


class _Request:
    """The process's one stop request and where the running command stands."""

    def __init__(self):
        self.signum: int | None = None   # the first signal received
        self.late = False                # it came after a write, before any further step
        self.phase = _WORK
        self.written: list[str] = []     # outputs renamed into place by the current command
        self.installed = False
        self.started = False             # a command's boundary has begun


_REQ = _Request()


def trace(event: str) -> None:
    """Print ``atbmw-trace: EVENT`` on stderr when ``ATBMW_TRACE`` is set (else nothing)."""
    if os.environ.get("ATBMW_TRACE"):
        sys.stderr.write(f"atbmw-trace: {event}\n")
        sys.stderr.flush()


def signal_name(signum: int | None) -> str:
    """``"SIGTERM"`` for 15; ``"interrupt"`` when there is no signal.

    Examples
    --------
    >>> signal_name(2), signal_name(None)
    ('SIGINT', 'interrupt')
    """
    if signum is None:
        return "interrupt"
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def _on_signal(signum, frame) -> None:
    first = _REQ.signum is None
    if first:
        _REQ.signum = signum
    trace(f"signal {signal_name(signum)} in {_REQ.phase}")
    if _REQ.phase == _DONE:
        return
    if _REQ.phase == _COMMITTING or (_REQ.phase == _WRITTEN and first):
        # After the flag check of a rename: the output is complete. Let the command end.
        _REQ.late = True
        if hasattr(signal, "setitimer"):
            signal.setitimer(signal.ITIMER_REAL, GRACE)
        return
    _REQ.late = False
    raise StopRequested(_REQ.signum)


def _grace_over(signum, frame) -> None:
    if _REQ.late and _REQ.phase != _DONE:
        _REQ.late = False
        trace("grace over")
        raise StopRequested(_REQ.signum)


def install() -> None:
    """Handle SIGINT and SIGTERM (main thread only); a second call keeps the first's request."""
    global _REQ
    if _REQ.installed:
        return
    _REQ = _Request()
    if threading.current_thread() is not threading.main_thread():
        return
    for name in _SIGNALS:
        signal.signal(getattr(signal, name), _on_signal)
    if hasattr(signal, "SIGALRM"):
        signal.signal(signal.SIGALRM, _grace_over)
    _REQ.installed = True


def reset() -> None:
    """Forget the request and the command's state; the handlers stay (tests, a new run)."""
    global _REQ
    installed, _REQ = _REQ.installed, _Request()
    _REQ.installed = installed


def request(signum: int = signal.SIGINT) -> None:
    """Record a stop request as the signal handler does, without raising (for tests)."""
    if _REQ.signum is None:
        _REQ.signum = int(signum)


def requested() -> int | None:
    """The signal number of the stop request, or None."""
    return _REQ.signum


def pending() -> bool:
    """True when a stop request must end the command non-zero (it did not come too late)."""
    return _REQ.signum is not None and not _REQ.late


def written() -> list[str]:
    """Outputs the current command has renamed into place, in order."""
    return list(_REQ.written)


def exit_code() -> int:
    """128 + the signal: 130 for SIGINT (and an interrupt without a signal), 143 for SIGTERM."""
    return 128 + (_REQ.signum or signal.SIGINT)


def check(step: str | None = None) -> None:
    """Between two steps of a long loop: raise ``StopRequested`` if a stop was requested.

    A stop is requested by the first Ctrl-C (SIGINT) or SIGTERM of a command run by the CLI,
    which then finishes the file it is writing and exits; outside that nothing is requested
    and this returns at once.

    Parameters
    ----------
    step : str, optional
        The step about to start, recorded in the stop trace.

    Examples
    --------
    >>> import atbmw_tool as at
    >>> at.check_stop("paper design") is None
    True
    """
    if step is not None:
        trace(f"step {step}")
    if _REQ.phase != _DONE:
        _REQ.phase = _WORK
    if _REQ.signum is not None:
        _REQ.late = False
        raise StopRequested(_REQ.signum)


def _flag() -> int | None:
    # A call: a signal that has just arrived runs its handler before the flag is read.
    return _REQ.signum


@contextlib.contextmanager
def committing(target) -> Iterator[None]:
    """Around an output's rename: abort before it if a stop was requested, record it after."""
    _REQ.phase = _COMMITTING
    if _flag() is not None:
        _REQ.phase, _REQ.late = _WORK, False
        raise StopRequested(_REQ.signum)
    try:
        yield
    except BaseException:
        _REQ.phase = _WORK
        raise
    _REQ.written.append(str(target))
    _REQ.phase = _WRITTEN
    trace(f"wrote {target}")


def begin(command: str) -> None:
    """A command starts: no outputs yet (a request that came earlier still stands)."""
    _REQ.written, _REQ.phase, _REQ.late, _REQ.started = [], _WORK, False, True
    trace(f"start {command}")


def started() -> bool:
    """True once a command's boundary has begun (it reports its own interruption)."""
    return _REQ.started


def finish() -> bool:
    """The command is done: later signals find nothing to stop. True if a request came late."""
    _REQ.phase = _DONE
    if _REQ.installed:
        if hasattr(signal, "setitimer"):
            signal.setitimer(signal.ITIMER_REAL, 0)
        for name in _SIGNALS:
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    trace("finish")
    return _REQ.signum is not None and _REQ.late
