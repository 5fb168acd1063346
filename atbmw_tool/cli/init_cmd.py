"""``atbmw init DIR``: scaffold a project for a user's own actuators."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ._core import app, boundary
from .lazy import _Lazy

wf_init = _Lazy("atbmw_tool.workflows.init")


@app.command()
@boundary
def init(
    directory: Annotated[Path, typer.Argument(help="Project folder (created if missing).")],
    actuator: Annotated[Optional[list[str]], typer.Option(
        "--actuator", help="NAME=LOG, repeatable; default every log in DIR/logs.")] = None,
    input_col: Annotated[str, typer.Option("--input", help="Input column of the logs.")] = "u",
    output_col: Annotated[str, typer.Option("--output-col", "--y", help="Output column.")] = "y",
    time_col: Annotated[str, typer.Option("--time", help="Time column.")] = "t",
    input_unit: Annotated[Optional[str], typer.Option("--input-unit", help="When the logs record none.")] = None,
    output_unit: Annotated[Optional[str], typer.Option("--output-unit", help="When the logs record none.")] = None,
    bandwidth: Annotated[float, typer.Option("--bandwidth", help="Design target [rad/s] for every actuator.")] = 10.0,
    phase_margin: Annotated[float, typer.Option("--phase-margin", help="Minimum [deg].")] = 45.0,
    force: Annotated[bool, typer.Option("--force", help="Rewrite an existing actuators.yaml.")] = False,
    makefile: Annotated[bool, typer.Option(
        "--makefile", help="Only regenerate actuators.mk from actuators.yaml (make does this).")] = False,
):
    """Scaffold DIR: actuators.yaml, a Makefile (identify -> design by targets -> check ->
    simulate -> report per actuator, incremental) and a README."""
    if makefile:
        path = wf_init.write_actuators_mk(directory)
        typer.echo(f"wrote {path}")
        return
    logs = None
    if actuator:
        logs = {}
        for item in actuator:
            name, sep, log = item.partition("=")
            if not sep or not name or not log:
                raise typer.BadParameter(f"expected NAME=LOG, got {item!r}", param_hint="--actuator")
            logs[name] = Path(log)
    targets = dict(wf_init.DEFAULT_TARGETS, bandwidth=bandwidth, phase_margin=phase_margin)
    options = wf_init.InitOptions(input_col=input_col, output_col=output_col, time_col=time_col,
                                  input_unit=input_unit, output_unit=output_unit,
                                  targets=targets, force=force)
    written = wf_init.init_project(directory, logs, options)
    for p in written:
        typer.echo(f"wrote {p}")
    typer.echo(f"next: edit {directory / 'actuators.yaml'} (targets, units), then make -C {directory}")
