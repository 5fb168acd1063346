"""The ``atbmw`` console script: stop requests are handled from its first line on.

SIGINT and SIGTERM become a stop request (:mod:`atbmw_tool.stop`) before the CLI's own
imports (Typer, the command modules), so a signal in them ends the run with one line and
exit 130 or 143 instead of a traceback, and one that an import swallows is still seen.
"""

from __future__ import annotations


def main() -> None:
    """Console-script entry point."""
    import os
    import sys

    from .. import stop

    # The CLI validates its own specs and uses no pydantic plugin: skip the entry-point scan
    # of every installed package that pydantic's first validator would make (20-100 ms).
    os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")

    stop.install()
    try:
        from .app import main as run
    except KeyboardInterrupt:
        sys.stderr.write(f"error: interrupted by {stop.signal_name(stop.requested())} before the "
                         "command started; nothing was written\n")
        raise SystemExit(stop.exit_code()) from None
    run()
