"""The ``atbmw`` entry point: the Typer app with every command module registered."""

from __future__ import annotations

from . import (commands, export_cmd, identify_cmd, init_cmd, pid_cmd,  # noqa: F401 - register
               simulate_cmd, stepinfo_cmd, sweep_cmd)
from ._core import app, boundary, command_line


def _terminate(signum, frame):
    # Turn SIGTERM into an exception so atomic writes clean up their temporary file.
    raise KeyboardInterrupt


def main() -> None:
    """Console-script entry point."""
    import signal

    signal.signal(signal.SIGTERM, _terminate)
    app()


__all__ = ["app", "main", "boundary", "command_line"]
