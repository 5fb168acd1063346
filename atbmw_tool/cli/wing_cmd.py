"""``atbmw wing``: a truss section with active struts, each under its own controller."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ._core import app, boundary, command_line
from .conventions import AtbmwTyper
from .lazy import _Lazy

wf_wing = _Lazy("atbmw_tool.workflows.wing")
wf_sweep = _Lazy("atbmw_tool.workflows.wing_sweep")
wf_linearize = _Lazy("atbmw_tool.workflows.wing_linearize")

wing_app = AtbmwTyper(help="A wing section: its struts' controllers on the coupled truss.",
                      no_args_is_help=True, prefix="wing")
app.add_typer(wing_app, name="wing")

WingArg = Annotated[Path, typer.Argument(help="Wing spec (kind: wing).")]
Controllers = Annotated[list[str], typer.Option(
    "--controller", "-c", help="NAME=CTRL.yaml: strut NAME's controller (uie_lqg, lqg or pid); "
                               "one per active strut.")]
References = Annotated[list[str], typer.Option(
    "--reference", "-r", help="NAME=REF, REF as in `atbmw simulate -r` (high-lift, step:A:T0, a "
                              "log FILE:COLUMN); a strut without one holds r = 0.")]
Output = Annotated[Path, typer.Option("-o", "--output", help="Log to write (.parquet or .csv).")]
Coupling = Annotated[float, typer.Option(
    "--coupling", help="Factor alpha on the passive members' and the skin's stiffness (0: none).")]
Duration = Annotated[Optional[float], typer.Option("--duration", help="Run length [s].")]
Limits = Annotated[Optional[list[str]], typer.Option(
    "--u-limits", help="NAME=LO:HI: strut NAME's saturation (input units), over the wing spec's; "
                       "repeatable.")]
NoiseStd = Annotated[float, typer.Option("--noise-std", help="Sensor noise std on every stroke [mm].")]
Seed = Annotated[Optional[int], typer.Option("--seed", help="Noise seed.")]
AllowUnstable = Annotated[bool, typer.Option(
    "--allow-unstable", help="Simulate an unstable coupled loop anyway (with a warning).")]
At = Annotated[str, typer.Option("--at", metavar="NAME",
                                 help="The active strut whose actuator's model is written.")]
Others = Annotated[str, typer.Option(
    "--others", metavar="locked|free|closed",
    help="The other struts: held at their drawn length, unpowered (back-driven through the truss), "
         "or under their sampled controllers (-c; the model is then discrete at their dt).")]
OtherControllers = Annotated[Optional[list[str]], typer.Option(
    "--controller", "-c", metavar="NAME=CTRL.yaml",
    help="With --others closed: strut NAME's controller, one per other strut; the --at strut's "
         "own gives its sampled margins on the model.")]
ModelOutput = Annotated[Path, typer.Option("-o", "--output", metavar="MODEL.yaml",
                                           help="Model spec to write (kind: state_space).")]


@wing_app.command("simulate")
@boundary
def simulate(
    wing: WingArg,
    controller: Controllers,
    reference: References,
    output: Output,
    coupling: Coupling = 1.0,
    duration: Duration = None,
    u_limits: Limits = None,
    noise_std: NoiseStd = 0.0,
    seed: Seed = None,
    allow_unstable: AllowUnstable = False,
):
    """Run every active strut's controller on the coupled wing (one compiled loop) and write a
    log: t, NAME.r, NAME.y, NAME.u, NAME.u_c, NAME.d_e_hat per strut, profile.NODE.dx|dy.

    The linear sampled loop's spectral radius is computed first: an unstable loop exits 1
    unless --allow-unstable.
    """
    import numpy as np

    from ..options import WingSimulateOptions

    ctrls, refs, limits = wf_wing.parse_wing_options(controller, reference, u_limits)
    options = WingSimulateOptions(coupling=coupling, duration=duration, u_limits=limits,
                                  noise_std=noise_std,
                                  seed=seed, allow_unstable=allow_unstable)
    res, summaries = wf_wing.wing_simulate_file(wing, ctrls, refs, output, options,
                                                command=command_line())
    typer.echo(f"wrote {output}: {res.t.size} samples, {len(res.channels)} struts, coupling "
               f"{coupling:g}, spectral radius {res.info['spectral_radius']:.6g}")
    for j, name in enumerate(res.channels):
        e = res.y[:, j] - res.r[:, j]
        typer.echo(f"  {name}: RMS error {np.sqrt(np.mean(e * e)):.4g} mm, max |error| "
                   f"{np.abs(e).max():.4g} mm, max |u| {np.abs(res.u[:, j]).max():.4g}; "
                   f"{summaries[j].line()}")


@wing_app.command("linearize")
@boundary
def linearize(
    wing: WingArg,
    at: At,
    output: ModelOutput,
    others: Others = "free",
    controller: OtherControllers = None,
    coupling: Coupling = 1.0,
):
    """Write the SISO model strut NAME's actuator sees inside the wing (voltage -> its stroke in
    mm), the wing's Category II model from the drawing: the other struts locked, free (the
    default) or closed under their controllers (a discrete model at their dt).
    """
    ctrls = wf_linearize.parse_controllers(controller)
    model, margins = wf_linearize.wing_linearize_file(wing, at, output, others, ctrls, coupling,
                                                      command=command_line())
    domain = f"discrete at dt = {model.dt:g} s" if model.dt else "continuous"
    typer.echo(f"wrote {output}: strut {at} inside the wing, the others {others}, coupling "
               f"{coupling:g}; {model.n_states} states, {domain}")
    if margins is not None:
        typer.echo(f"  {at}'s controller on it (sampled): PM {margins.phase_margin:.4g} deg at "
                   f"{margins.gain_crossover_frequency:.4g} rad/s, GM up "
                   f"{margins.upward_gain_margin_db:.4g} dB, down "
                   f"{margins.downward_gain_margin_db:.4g} dB, "
                   f"{'stable' if margins.stable else 'UNSTABLE'}")


Sets = Annotated[list[str], typer.Option(
    "--set", help="LABEL=DIR (NAME.yaml for every strut) or LABEL=PATTERN with {name}: a "
                  "controller set; repeatable.")]
SweepRefs = Annotated[Optional[list[str]], typer.Option(
    "--reference", "-r", help="NAME=REF as in `wing simulate`; a strut without one holds r = 0.")]
SweepDir = Annotated[Path, typer.Option("-o", "--output", help="Directory to write.")]
AlphaMax = Annotated[float, typer.Option("--alpha-max", help="Largest coupling factor alpha.")]
Alphas = Annotated[int, typer.Option("--alphas", help="Grid points of alpha from 0 to --alpha-max.")]
Perturb = Annotated[float, typer.Option(
    "--perturb", help="Scatter P of every passive member's and skin spring's stiffness, +-P %.")]
Draws = Annotated[int, typer.Option("--draws", help="Random stiffness draws besides the drawn wing.")]
SweepSeed = Annotated[int, typer.Option("--seed", help="Draw i comes from SeedSequence([SEED, i]).")]
Gate = Annotated[str, typer.Option(
    "--spec", help="Gate METRIC OP NUMBER on every strut (nrte, rms_error, max_abs_u, "
                   "saturated_fraction).")]
Bound = Annotated[bool, typer.Option(
    "--bound/--no-bound", help="Also run the centralized MIMO LQI + Kalman bound, designed on "
                               "the full coupled model of every draw and alpha.")]
Workers = Annotated[Optional[int], typer.Option("--workers", help="Worker processes of the embedded cluster (1: this process, no cluster).")]
Scheduler = Annotated[Optional[str], typer.Option("--scheduler", help="tcp://HOST:PORT of a running Dask scheduler.")]


@wing_app.command("sweep")
@boundary
def sweep(
    wing: WingArg,
    sets: Sets,
    output: SweepDir,
    reference: SweepRefs = None,
    alpha_max: AlphaMax = 4.0,
    alphas: Alphas = 9,
    perturb: Perturb = 0.0,
    draws: Draws = 0,
    seed: SweepSeed = 0,
    duration: Duration = None,
    spec: Gate = "nrte<=6",
    bound: Bound = True,
    workers: Workers = None,
    scheduler: Scheduler = None,
):
    """The coupling study: every controller set on the wing as alpha scales the passive members
    and the skin from 0 to --alpha-max, with their stiffnesses drawn at +-P %; each strut's NRTE
    against the set's own run at alpha = 0, and the first alpha at which a set fails --spec or
    goes unstable. Writes DIR/coupling.parquet, DIR/summary.json and DIR/summary.md.
    """
    from .progress import progress as plant_progress

    labels = wf_wing.parse_sets(sets)
    _, refs, _ = wf_wing.parse_wing_options([], reference or [], [])
    options = wf_sweep.WingSweepOptions(alpha_max=alpha_max, alphas=alphas, percent=perturb,
                                        draws=draws, seed=seed, duration=duration, gate=spec,
                                        bound=bound, workers=workers, scheduler=scheduler)
    with plant_progress("wing sweep", "draws", rate=True) as update:
        bar = None if update is None else (lambda done, total, elapsed: update(done, total))
        summary = wf_sweep.wing_sweep_file(wing, labels, refs, output, options, progress=bar,
                                           command=command_line())
    typer.echo(wf_sweep.summary_markdown(summary).rstrip())
    typer.echo(f"wrote {output}/coupling.parquet, summary.json and summary.md")
