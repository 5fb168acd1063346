"""``atbmw sweep``: a controller on a sampled population of plants, on Dask."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..options import SweepOptions
from ._core import app, boundary, command_line
from .conventions import QUIET_HELP
from .progress import progress as plant_progress
from .lazy import _Lazy

wf_sweep = _Lazy("atbmw_tool.workflows.sweep")


class Distribution(str, Enum):
    uniform = "uniform"
    normal = "normal"


@app.command()
@boundary
def sweep(
    controller: Annotated[Path, typer.Argument(help="Controller spec (uie_lqg, lqg or pid).")],
    plant: Annotated[Path, typer.Option("--plant", "-p", help="Nominal plant model spec (state_space or zpk).")],
    reference: Annotated[str, typer.Option("--reference", "-r", help="As in `atbmw simulate`.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Sweep directory to write.")],
    seed: Annotated[int, typer.Option("--seed", help="Seed K: plant i is drawn from SeedSequence([K, i]).")],
    perturb: Annotated[Optional[list[str]], typer.Option(
        "--perturb", help="NAME=±P% (or +-P%), NAME like a22 or A[2,1] (1-based); repeatable.")] = None,
    distribution: Annotated[Distribution, typer.Option(
        "--distribution", help="uniform over ±P%, or normal with P as 3 sigma (truncated there).")
    ] = Distribution.uniform,
    from_identification: Annotated[bool, typer.Option(
        "--from-identification", help="Sample the identification block's parameter covariance.")] = False,
    sigma_limit: Annotated[float, typer.Option(
        "--sigma-limit", help="Truncate --from-identification samples at this many sigma.")] = 3.0,
    plants: Annotated[Optional[Path], typer.Option(
        "--plants", help="A model spec or a directory of them: the population itself.")] = None,
    extra_lag: Annotated[Optional[str], typer.Option(
        "--extra-lag", help="TAU_MIN:TAU_MAX [s]: a first-order lag at each plant's input.")] = None,
    delay: Annotated[Optional[str], typer.Option(
        "--delay", help="D_MIN:D_MAX [s]: a delay (Padé, order 3) at each plant's input.")] = None,
    n: Annotated[Optional[int], typer.Option("--n", help="Number of plants.")] = None,
    actuator: Annotated[Optional[str], typer.Option("--actuator", help="B, L, M, N or O (high-lift).")] = None,
    duration: Annotated[Optional[float], typer.Option("--duration", help="Seconds.")] = None,
    disturbance: Annotated[Optional[str], typer.Option(
        "--disturbance", help="Expression of t (input units), or FILE.parquet:COLUMN.")] = None,
    u_limits: Annotated[Optional[tuple[float, float]], typer.Option(
        "--u-limits", help="Actuator saturation LO HI (input units).")] = None,
    quantization: Annotated[Optional[float], typer.Option("--quantization",
                                                          help="Sensor resolution (output units).")] = None,
    noise_std: Annotated[float, typer.Option("--noise-std", help="Sensor noise std (output units).")] = 0.0,
    spec: Annotated[Optional[list[str]], typer.Option(
        "--spec", help="Requirement METRIC OP NUMBER, e.g. 'nrte<=5' (NRTE in %); repeatable.")] = None,
    margins: Annotated[bool, typer.Option(
        "--margins", help="Also phase/gain margins and the small-gain margin per plant.")] = False,
    workers: Annotated[Optional[int], typer.Option(
        "--workers", help="Worker processes of the embedded cluster (default: one per core).")] = None,
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler", help="tcp://HOST:PORT of a running `dask scheduler`.")] = None,
    chunk: Annotated[Optional[int], typer.Option("--chunk", help="Plants per task (default 1000).")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the sweep in -o from its part files.")] = False,
    dt: Annotated[Optional[float], typer.Option(
        "--dt", help="Controller sample time [s] (default: the spec's dt, 0.001 s for older specs).")] = None,
    quiet: Annotated[bool, typer.Option("-q", "--quiet", help=QUIET_HELP)] = False,
):
    """Run a controller on N sampled plants (Dask) and write DIR/runs/part-*.parquet and a summary."""
    with plant_progress("sweep", "plants", quiet=quiet, rate=True) as update:
        progress = None if update is None else (lambda done, total, elapsed: update(done, total))
        try:
            options = SweepOptions(
                seed=seed, reference=reference, n=n, perturb=tuple(perturb or ()),
                distribution=distribution.value, from_identification=from_identification,
                sigma_limit=sigma_limit, plants=plants, extra_lag=extra_lag, delay=delay,
                actuator=actuator, duration=duration, disturbance=disturbance, u_limits=u_limits,
                quantization=quantization, noise_std=noise_std, specs=tuple(spec or ()),
                margins=margins, dt=dt, workers=workers, scheduler=scheduler, chunk=chunk,
                resume=resume)
            res = wf_sweep.sweep_file(controller, plant, output, options, progress=progress,
                                      command=command_line())
        except KeyboardInterrupt:
            from .. import stop

            typer.echo(f"error: interrupted; the complete part files stay in {output / 'runs'}; "
                       "rerun with --resume to continue", err=True)
            raise typer.Exit(stop.exit_code()) from None
    s = res.summary
    typer.echo(f"wrote {output}: {s['n']} plants ({res.chunks_run} of {res.n_chunks} chunks run, "
               f"{res.plants_per_second:,.0f} plants/s), {s['failures']} failures, "
               f"{s['wound_up']} wound up, "
               f"failure probability <= {100 * s['failure_probability_upper']:.3g} % (95 %)")
    for text, y in s["yield"].items():
        typer.echo(f"  yield {text}: {100 * y:.2f} %")
