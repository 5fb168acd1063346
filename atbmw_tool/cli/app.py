"""The ``atbmw`` entry point: the Typer app with every command module registered."""

from __future__ import annotations

from . import (commands, export_cmd, identify_cmd, init_cmd, pid_cmd,  # noqa: F401 - register
               simulate_cmd, stepinfo_cmd, sweep_cmd)
import typer

from ._core import app, boundary, command_line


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


__all__ = ["app", "main", "boundary", "command_line"]
