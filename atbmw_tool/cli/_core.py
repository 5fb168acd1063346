"""The Typer application, its single error boundary and the command line for provenance.

The command modules import this leaf module and register on :data:`app`; ``cli.app``
imports them all, so nothing imports ``cli.app`` back.

Every command body runs inside :func:`boundary`: an :class:`AtbmwError` (or a file
system error) becomes one line ``error: FILE: field: message (hint)`` on stderr and
exit code 1; ``--debug`` shows the traceback instead. Usage errors are Typer's (exit 2).
"""

from __future__ import annotations

import functools
import shlex
import sys
from typing import Annotated, Optional

import typer

from .. import __version__, stop
from ..errors import AtbmwError, CheckFailed, UsageError
from .conventions import AtbmwTyper

# The conventions of every command (-h, -q/--quiet, examples and exit status in the help,
# metavars, old spellings) come from AtbmwTyper: see cli/conventions.py.
app = AtbmwTyper(
    name="atbmw",
    help="Actuator identification, UIE-integrated LQG design, simulation and reports.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # Plain help text: rich markup would eat every unit in brackets ("Sample time [s]").
    rich_markup_mode=None,
)

#: ``--json``, on the commands whose result is a table of numbers (workflows/json_output.py).
JsonOption = Annotated[bool, typer.Option(
    "--json", help="Print the result as one JSON object (its schema: the command's reference "
                   "page, docs/reference/json.md).")]

# The parsed --debug flag of the current invocation, set by the callback each time. Typer
# (0.29) vendors click and exposes no public way to reach the current context from here.
_invocation = {"debug": False}


def _debug() -> bool:
    return _invocation["debug"]


def _err(text: str) -> None:
    typer.echo(text, err=True)


def boundary(fn):
    """Turn the tool's errors into one line on stderr and exit code 1."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        import warnings

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            # As Python's default filters do: an unclosed file is a note for the developer of
            # the code that left it open (a signal landing in an import leaves one), not a
            # soft problem of the user's input.
            warnings.simplefilter("ignore", ResourceWarning)
            try:
                return _run(fn, args, kwargs)
            finally:
                # Soft problems (near-singular models, missing units, failed residual tests)
                # are reported on stderr as one line each, after the command's own output.
                seen = set()
                for w in caught:
                    text = " ".join(str(w.message).split())
                    if text not in seen and not issubclass(w.category, DeprecationWarning):
                        seen.add(text)
                        _err(f"warning: {text}")

    return wrapper


def _run(fn, args, kwargs):
    """Call a command; the tool's errors become one line on stderr and an exit code.

    A stop request (SIGINT, SIGTERM) ends the command with 130 or 143 even when the
    KeyboardInterrupt was swallowed on the way (see :mod:`atbmw_tool.stop`).
    """
    stop.begin(fn.__name__)
    try:
        stop.check()
        result = fn(*args, **kwargs)
    except BaseException as exc:  # noqa: BLE001 - a stop request outranks any other outcome
        if isinstance(exc, typer.Exit) and exc.exit_code == stop.exit_code():
            raise  # the command has reported its interruption itself (sweep: --resume)
        if isinstance(exc, KeyboardInterrupt) or stop.pending():
            _interrupted()
        _fail(exc)
        raise
    finally:
        late = stop.finish()
    if stop.pending():
        _interrupted()
    if late:
        _err(f"note: {stop.signal_name(stop.requested())} came after the output was written; "
             "nothing was left to stop")
    return result


def _interrupted():
    done = stop.written()
    how = "" if stop.requested() is None else f" by {stop.signal_name(stop.requested())}"
    if done:
        what = ", ".join(done) if len(done) <= 3 else f"{len(done)} files (the last {done[-1]})"
        _err(f"error: interrupted{how} after writing {what} (complete); nothing else was written")
    else:
        _err(f"error: interrupted{how}; no output was written and existing outputs are untouched")
    raise typer.Exit(stop.exit_code()) from None


def _fail(exc: BaseException):
    """The one line and the exit code of a tool error; other exceptions go on (tracebacks)."""
    if isinstance(exc, typer.Exit) or _debug():
        return
    if isinstance(exc, AtbmwError):
        _err(f"error: {exc.one_line()}")
    elif isinstance(exc, OSError):
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        _err(f"error: {where}{exc.strerror or exc}")
    elif isinstance(exc, MemoryError):
        _err("error: out of memory (cut the log with --range or use a shorter run)")
    else:
        return
    raise typer.Exit(2 if isinstance(exc, UsageError) else 1) from None


def command_line() -> str:
    """The command as typed, for provenance."""
    return "atbmw " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def _version(value: bool):
    if value:
        typer.echo(f"atbmw {__version__}")
        raise typer.Exit()


@app.callback()
def main_callback(
    ctx: typer.Context,
    version: Annotated[Optional[bool], typer.Option("--version", callback=_version,
                                                    is_eager=True, help="Show the version.")] = None,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks on errors.")] = False,
):
    """atbmw: from actuator logs to a verified controller."""
    ctx.obj = {"debug": debug}
    _invocation["debug"] = debug


__all__ = ["app", "boundary", "command_line", "CheckFailed", "JsonOption"]
