"""The ``atbmw`` command line: a thin Typer layer over the public API."""
