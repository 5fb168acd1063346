"""The ``atbmw`` entry point: the Typer app with every command module registered."""

from __future__ import annotations

import sys
from contextlib import contextmanager

from . import (commands, export_cmd, identify_cmd, init_cmd, pid_cmd,  # noqa: F401 - register
               simulate_cmd, stepinfo_cmd, sweep_cmd, wing_cmd)
import typer

from ._core import app, boundary, command_line

#: Options of the app itself that may come before the command's name.
_APP_FLAGS = ("--debug",)


def main() -> None:
    """Console-script entry point.

    SIGINT and SIGTERM become a stop request (:mod:`atbmw_tool.stop`): a KeyboardInterrupt
    that atomic writes clean up after, and a flag that nothing can swallow. A request that
    came before or outside a command's boundary (Click's "Aborted!") still exits 130 or 143.
    """
    from .. import stop

    stop.install()
    code = 0
    try:
        with _only_the_invoked_command(sys.argv[1:]):
            app()
    except SystemExit as exc:
        code = exc.code
    except KeyboardInterrupt:  # while Typer builds the command, outside Click's own handling
        code = 1
    if stop.pending():
        if not stop.started():
            typer.echo(f"error: interrupted by {stop.signal_name(stop.requested())} before the "
                       "command started; nothing was written", err=True)
        code = stop.exit_code()
    raise SystemExit(code)


@contextmanager
def _only_the_invoked_command(args):
    """Register only the command (or group) that ``args`` name while Typer builds the CLI.

    Typer turns every registered command into Click parameters before it parses anything
    (about 0.1 s for all of them, a sixth of ``atbmw check``); the one being run is all
    a command line needs. Anything else (``--help``, ``--version``, no or an unknown
    name, which wants the suggestions) gets the whole app.
    """
    i = 0
    while i < len(args) and args[i] in _APP_FLAGS:
        i += 1
    name = args[i] if i < len(args) else None
    commands = [c for c in app.registered_commands
                if (c.name or typer.main.get_command_name(c.callback.__name__)) == name]
    groups = [g for g in app.registered_groups if g.name == name]
    if name is None or not (commands or groups):
        yield
        return
    saved = app.registered_commands, app.registered_groups
    app.registered_commands, app.registered_groups = commands, groups
    try:
        yield
    finally:
        app.registered_commands, app.registered_groups = saved


__all__ = ["app", "main", "boundary", "command_line"]
