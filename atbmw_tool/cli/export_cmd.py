"""The deployment commands: export (C99, .mat, JSON, FMU) and replay (check a log against the design)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import CheckFailed
from ._core import app, boundary, command_line
from .lazy import _Lazy

wf_export = _Lazy("atbmw_tool.workflows.export")


@app.command()
@boundary
def export(
    controller: Annotated[Path, typer.Argument(
        help="Controller spec (uie_lqg, lqg or pid); with --format fmu also an LTI plant "
             "(state_space).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Directory to write into.")],
    fmt: Annotated[str, typer.Option(
        "--format", "-f", help="c (NAME.h, NAME.c), mat, json or fmu (NAME.fmu, co-simulation; "
                               "needs the extra atbmw_tool[fmu]).")] = "c",
    dt: Annotated[Optional[float], typer.Option(
        "--dt", help="Sample time [s] (default: the controller's, 0.001 if it records none; "
                     "a plant FMU needs it).")] = None,
    precision: Annotated[str, typer.Option("--precision", help="C arithmetic: double or float.")] = "double",
    name: Annotated[Optional[str], typer.Option(
        "--name", help="C identifier prefix and file stem (default: the spec's file stem).")] = None,
    u_limits: Annotated[Optional[tuple[float, float]], typer.Option(
        "--u-limits", help="Actuator saturation LO HI (input units).")] = None,
    check: Annotated[bool, typer.Option(
        "--check", help="Compile the C on this host (strict flags) and compare NAME_step with the "
                        "design over a 10 s test run; exit 1 beyond 1e-10 (double) or 5e-3 "
                        "(float) x max|u|.")] = False,
    fmi: Annotated[Optional[int], typer.Option(
        "--fmi", help="FMU: FMI version, 2 (default) or 3.")] = None,
    sources_only: Annotated[bool, typer.Option(
        "--sources-only", help="FMU: sources only, no binary (nothing is compiled).")] = False,
):
    """Write the sampled controller (the exact ZOH that simulate runs) as C99, .mat, JSON or an FMU."""
    options = wf_export.ExportOptions(format=fmt, dt=dt, precision=precision, name=name,
                                      u_limits=u_limits, check=check, fmi=fmi,
                                      sources_only=sources_only)
    res = wf_export.export_controller(controller, output, options, command=command_line())
    k = res.realization
    what = (f", {precision}, {res.name}_step" if fmt == "c" else "")
    if res.fmu is not None:
        f = res.fmu
        what = (f", {precision}, FMI {f['fmi']}.0 co-simulation, "
                + (f"binary {f['platform']}" if f["platform"] else "sources only")
                + f", {f['size']} bytes")
    typer.echo(f"wrote {', '.join(str(p) for p in res.paths)}: {k.kind}, {k.n_states} states, "
               f"dt = {k.dt:g} s" + what)
    if res.check is not None:
        c = res.check
        typer.echo(f"check: {c['command']} compiles cleanly; max |u_C - u_design| / max |u| = "
                   f"{c['deviation']:.3g} over {c['samples']} samples (limit {c['limit']:g})")
        if not c["passed"]:
            raise CheckFailed(f"the compiled code deviates from the design by {c['deviation']:.3g} "
                              f"x max|u| (limit {c['limit']:g})", source=str(controller),
                              field="--check", hint="report this with the generated files")


@app.command()
@boundary
def replay(
    controller: Annotated[Path, typer.Argument(help="Controller spec (uie_lqg, lqg or pid).")],
    log: Annotated[Path, typer.Argument(help="Log with columns t, r, the measured output and u.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Parquet log of the replay.")],
    y_column: Annotated[Optional[str], typer.Option(
        "--output-col", "--y", help="Measured output column (default: y_meas, else y).")] = None,
    tolerance: Annotated[Optional[float], typer.Option(
        "--tolerance", help="Largest accepted max |u_replay - u_log| (input units; default "
                            "1e-9 x max(1, max |u_log|), 5e-3 x max(1, max |u_log|) when the log "
                            "records float precision).")] = None,
    u_limits: Annotated[Optional[tuple[float, float]], typer.Option(
        "--u-limits", help="Saturation LO HI (default: the log's recorded one).")] = None,
):
    """Run the sampled controller over a recorded (t, r, y) log; exit 1 if u deviates beyond --tolerance."""
    rep = wf_export.replay(controller, log, y_column=y_column, tolerance=tolerance,
                           u_limits=u_limits, output=output, command=command_line())
    lim = "none" if rep.u_limits is None else f"[{rep.u_limits[0]:g}, {rep.u_limits[1]:g}] ({rep.u_limits_source})"
    typer.echo(f"wrote {output}: {rep.t.size} samples, y from '{rep.y_column}', saturation {lim}")
    if rep.max_deviation is None:
        typer.echo("no u column in the log: nothing to compare")
        return
    typer.echo(f"max |u_replay - u_log| = {rep.max_deviation:.6g} at t = {rep.t_max_deviation:.6g} s "
               f"(tolerance {rep.tolerance:.3g})")
    if not rep.passed:
        raise CheckFailed(f"max |u_replay - u_log| = {rep.max_deviation:.6g} at t = "
                          f"{rep.t_max_deviation:.6g} s exceeds the tolerance {rep.tolerance:.3g}",
                          source=str(log), field="u",
                          hint=rep.likely_cause)
