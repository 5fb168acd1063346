"""``atbmw wing``: a truss section with active struts, each under its own controller."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ._core import app, boundary, command_line
from .conventions import AtbmwTyper
from .lazy import _Lazy

wf_wing = _Lazy("atbmw_tool.workflows.wing")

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
