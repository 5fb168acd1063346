"""The design-stage commands: design, check, paper, schema."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import CheckFailed
from ..options import ControllerKind
from ._core import app, boundary, command_line
from .lazy import wf_design


@app.command()
@boundary
def design(
    model: Annotated[Path, typer.Argument(help="Model spec (kind: state_space).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Controller spec to write.")],
    config: Annotated[Optional[Path], typer.Option("--config", "-c",
                                                   help="Design config (kind: design_config).")] = None,
    kind: Annotated[ControllerKind, typer.Option("--kind", help="Controller kind.")] = ControllerKind.uie_lqg,
    phase_margin: Annotated[float, typer.Option("--phase-margin", help="PID: target [deg].")] = 60.0,
    wc: Annotated[Optional[float], typer.Option("--wc", help="PID: crossover [rad/s].")] = None,
    form: Annotated[str, typer.Option("--form", help="PID: pidf, pid, pi or pd.")] = "pidf",
    b: Annotated[float, typer.Option("--b", help="PID: P setpoint weight.")] = 1.0,
    c: Annotated[float, typer.Option("--c", help="PID: D setpoint weight.")] = 1.0,
):
    """Design a controller from a model: UIE-integrated LQG (default), plain LQG, or PID."""
    if kind is ControllerKind.pid:
        if config is not None:
            raise typer.BadParameter("--config applies to uie-lqg and lqg, not pid", param_hint="--config")
        from .pid_cmd import tune

        tune(model, output, phase_margin, wc, form, b, c)
        return
    ctrl = wf_design.design_file(model, output, config, kind=kind.value, command=command_line())
    g = ctrl.gains.as_dict()
    typer.echo(f"wrote {output}: K_x={_fmt(g['K_x'])} K_w={g['K_w']:.4g} K_r={g['K_r']:.4g} "
               f"L={_fmt(g['L'])} K_d={g['K_d']:.4g}")


def _fmt(v):
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"


@app.command()
@boundary
def check(
    controller: Annotated[Path, typer.Argument(help="Controller spec.")],
    plant: Annotated[Path, typer.Option("--plant", "-p", help="Actual plant (model spec).")],
):
    """Check a controller against an actual plant: closed-loop poles and small gain (A.16).

    Exit 0 when the check holds, 1 when it does not.
    """
    res = wf_design.check_file(controller, plant)
    typer.echo(res.message)
    if not res.success:
        raise CheckFailed("robustness check does not hold", source=str(controller),
                          hint=f"against {plant}")


@app.command()
@boundary
def paper(
    output: Annotated[Path, typer.Option("-o", "--output", help="Output directory.")] = Path("build/paper"),
    check_: Annotated[bool, typer.Option("--check", help="Exit 1 when a table drifts.")] = False,
    data: Annotated[Optional[Path], typer.Option("--data", help="datasets/paper directory.")] = None,
    stage: Annotated[Optional[list[str]], typer.Option(
        "--stage", help="Only these stages (design, robustness, pid, simulate, identify, "
                        "wind-tunnel).")] = None,
    synthetic: Annotated[Optional[Path], typer.Option(
        "--synthetic", help="Synthetic logs for the identify stage (default datasets/synthetic).")] = None,
    reuse: Annotated[bool, typer.Option(
        "--reuse", help="Check the tables already regenerated in -o (by make's stages).")] = False,
):
    """Regenerate the paper's tables (CSV and Markdown) and, with --check, gate on drift."""
    from ..paper import STAGES, check_existing, run_paper
    from .progress import stage_progress

    stages = tuple(stage) if stage else STAGES
    if reuse:
        result = check_existing(output, stages)
    else:
        with stage_progress() as progress:
            result = run_paper(output, data, progress=progress, stages=stages, synthetic_dir=synthetic)
    for t in result.tables:
        if not reuse:
            typer.echo(f"  {output / (t.name + '.md')}")
    typer.echo(result.drift_table())
    if check_ and not result.success:
        worst = result.failures[0]
        raise CheckFailed(
            f"{len(result.failures)} value(s) drifted; first: {worst.table} {worst.item} = "
            f"{worst.value:.6g}, printed {worst.reference:.6g}", source=str(output))
    typer.echo(f"tables written to {output}/" + ("; all within tolerance" if result.success else ""))


@app.command()
@boundary
def schema(
    output: Annotated[Path, typer.Option("-o", "--output", help="Directory for *.schema.json.")]
    = Path("configs/schemas"),
):
    """Write a JSON Schema for each spec, for editor autocompletion."""
    for path in wf_design.write_schemas(output):
        typer.echo(f"wrote {path}")
