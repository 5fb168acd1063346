"""``atbmw stepinfo``: rise, settling, overshoot and steady-state error per reference step."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ._core import JsonOption, app, boundary
from .lazy import _Lazy, json_output

wf_step = _Lazy("atbmw_tool.workflows.step_metrics")


@app.command()
@boundary
def stepinfo(
    run: Annotated[Path, typer.Argument(help="Run log (Parquet or CSV with t, r, y).")],
    threshold: Annotated[float, typer.Option(
        "--settling-threshold", help="Settling band as a fraction of the step.")] = 0.02,
    as_json: JsonOption = False,
    y_init: Annotated[Optional[float], typer.Option(
        "--y-init", help="Initial output of a step at t[0] (a reference that starts at a non-zero "
                         "constant); default y[0]. MATLAB's stepinfo(y, t) default is 0.")] = None,
    actuator: Annotated[Optional[str], typer.Option(
        "--actuator", help="The strut of a wing run (atbmw wing simulate's log).")] = None,
):
    """Step metrics (MATLAB stepinfo) for every step of the run's reference r.

    A reference that starts at a non-zero constant (a recorded step response) is a step at
    t[0] from y[0], or from --y-init: MATLAB's stepinfo(y, t, y(end), y(1)).
    """
    if not 0 < threshold < 1:
        raise typer.BadParameter("must be in (0, 1), e.g. 0.02 for 2 %",
                                 param_hint="--settling-threshold")
    metrics, unit = wf_step.stepinfo_file(run, settling_threshold=threshold, y_init=y_init,
                                         actuator=actuator)
    if as_json:
        typer.echo(json_output.dumps(json_output.StepInfo(unit=unit, steps=metrics)))
    else:
        typer.echo(wf_step.format_stepinfo(metrics, unit))
