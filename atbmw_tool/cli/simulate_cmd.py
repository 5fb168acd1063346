"""The simulation commands: simulate, nrte."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ..options import SimulateOptions, SimulationOptions
from ..options import SimulationMode as Mode
from ._core import JsonOption, app, boundary, command_line
from .lazy import _Lazy, json_output, wf_report, wf_simulate

wf_tracking = _Lazy("atbmw_tool.workflows.tracking")


@app.command()
@boundary
def simulate(
    controller: Annotated[Path, typer.Argument(help="Controller spec (uie_lqg, lqg or pid).")],
    plant: Annotated[Path, typer.Option("--plant", "-p", help="Plant spec (state_space, zpk or pneumatic_cylinder).")],
    reference: Annotated[str, typer.Option("--reference", "-r",
                                           help="Scenario (high-lift, case2, step[:A[:T0]], "
                                                "chirp[:A[:F0[:F1]]]) or a log with columns t, r.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Log to write: .parquet, or .csv with 'name [unit]' headers and '# atbmw KEY: JSON' metadata lines.")],
    actuator: Annotated[Optional[str], typer.Option("--actuator", help="B, L, M, N or O (high-lift).")] = None,
    disturbance: Annotated[Optional[str], typer.Option(
        "--disturbance", help="Expression of t (input units, or N for the pneumatic plant), "
                              "or FILE.parquet:COLUMN.")] = None,
    quantization: Annotated[Optional[float], typer.Option("--quantization",
                                                          help="Sensor resolution (output units).")] = None,
    noise_std: Annotated[float, typer.Option("--noise-std", help="Sensor noise std (output units).")] = 0.0,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Noise seed.")] = None,
    u_limits: Annotated[Optional[tuple[float, float]], typer.Option(
        "--u-limits", help="Actuator saturation LO HI (input units).")] = None,
    duration: Annotated[Optional[float], typer.Option("--duration", help="Run length [s].")] = None,
    dt: Annotated[Optional[float], typer.Option("--dt", help="Controller sample time [s] (default: the spec's dt, 0.001 s for older specs).")] = None,
    mode: Annotated[Mode, typer.Option("--mode", help="Sampled or continuous-time controller.")] = Mode.discrete,
    allow_unstable: Annotated[bool, typer.Option("--allow-unstable", help="Simulate an unstable closed loop anyway (with a warning).")] = False,
    scenario: Annotated[Optional[str], typer.Option(
        "--scenario", help="wind-tunnel (configs/wind_tunnel.yaml) or a scenario spec file: the "
                           "aerodynamic load, 0.1 mm precision and run seed; with -r high-lift or "
                           "-r case2 and --actuator.")] = None,
    wind: Annotated[bool, typer.Option("--wind/--no-wind",
                                       help="With --scenario: Group 2 (wind) or Group 1 (none).")] = True,
    y0: Annotated[Optional[float], typer.Option(
        "--y0", help="Start at rest at this output (LTI plants): the plant at its rest state, the "
                     "controller bumplessly (NAME_init_at of the exported C); a scenario "
                     "reference starts there too.")] = None,
):
    """Simulate a controller on a plant and write a log (t, r, y, u, u_c, d_e_hat, x_hat_*).

    On an LTI plant the closed-loop poles are computed first: an unstable loop exits 1,
    naming the pole, unless --allow-unstable.
    """
    run = SimulationOptions(mode=mode.value, u_limits=u_limits, quantization=quantization,
                            noise_std=noise_std, seed=seed, dt=dt)
    options = SimulateOptions(run=run, actuator=actuator, disturbance=disturbance, duration=duration,
                              y0=y0, allow_unstable=allow_unstable, scenario=scenario, wind=wind)
    res = wf_simulate.simulate_file(controller, plant, reference, output, options,
                                    command=command_line())
    import numpy as np

    e = res.y - res.r
    typer.echo(f"wrote {output}: {res.t.size} samples, RMS error {np.sqrt(np.mean(e * e)):.4g}, "
               f"max |error| {np.abs(e).max():.4g}, max |u| {np.abs(res.u).max():.4g}")
    typer.echo(wf_simulate.saturation_of(res).line())
    if res.info.get("friction"):
        law = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}"
                        for k, v in res.info["friction"].items())
        typer.echo(f"friction: {law} (RK4, {res.info['friction_substeps']} sub-steps per sample)")
    if res.info.get("noise_at_rest") is not None:
        typer.echo(res.info["noise_at_rest"].line())


@app.command()
@boundary
def nrte(
    run_I: Annotated[Path, typer.Argument(help="Group 1 run (nominal plant).")],
    run_II: Annotated[Path, typer.Argument(help="Group 2 run (actual plant).")],
    as_json: JsonOption = False,
    actuator: Annotated[Optional[str], typer.Option(
        "--actuator", help="The strut of a wing run (atbmw wing simulate's log), in either run.")] = None,
):
    """Normalized tracking error (NRTE, eq. 17-18) between two runs, with RMS error, max error and IAE."""
    m = wf_tracking.nrte_files(run_I, run_II, actuator)
    if as_json:
        typer.echo(json_output.dumps(json_output.Nrte.model_validate(m.as_dict())))
        return
    u = m.unit
    typer.echo(f"alpha_I  = {m.alpha_I:.6g} {u}")
    typer.echo(f"alpha_II = {m.alpha_II:.6g} {u}")
    typer.echo(f"NRTE     = {m.nrte_percent:.4f} %")
    for key in ("run_I", "run_II"):
        tm = getattr(m, key)
        typer.echo(f"{key}: RMS error {tm.rms_error:.6g} {u}, max error {tm.max_error:.6g} {u}, "
                   f"IAE {tm.iae:.6g} {u}*s")


@app.command()
@boundary
def linearize(
    plant: Annotated[Path, typer.Argument(help="Nonlinear plant spec (kind: pneumatic_cylinder).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Model spec to write.")],
    position: Annotated[Optional[float], typer.Option("--position", help="Rod position [mm] (default: the spec's rest position).")] = None,
    u0: Annotated[float, typer.Option("--u0", help="Valve command [V].")] = 0.0,
    force: Annotated[float, typer.Option("--force", help="Load force [N].")] = 0.0,
):
    """Linearize a nonlinear plant at an operating point into a model spec for `atbmw design`."""
    import numpy as np

    model = wf_simulate.linearize_file(plant, output, position_mm=position, u0=u0, force0=force,
                                     command=command_line())
    poles = ", ".join(f"{p:.4g}" for p in np.sort_complex(np.linalg.eigvals(model.A)))
    typer.echo(f"wrote {output}: {model.n_states} states, poles {poles}")


@app.command()
@boundary
def report(
    runs: Annotated[Optional[list[Path]], typer.Argument(help="Simulation logs (Parquet).")] = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="Report directory.")] = ...,
    controller: Annotated[Optional[list[Path]], typer.Option(
        "--controller", "-c", help="Controller spec (repeatable): margins, Bode, Nyquist, small gain, step.")] = None,
    plant: Annotated[Optional[list[Path]], typer.Option(
        "--plant", "-p", help="Plant for the loop analysis (repeatable: each controller on the "
                              "plants its runs used).")] = None,
    title: Annotated[str, typer.Option("--title")] = "atbmw report",
    label: Annotated[Optional[list[str]], typer.Option(
        "--label", help="KEY=TEXT: name a controller (KEY: its file name, stem or spec name); repeatable.")] = None,
    spec: Annotated[Optional[list[str]], typer.Option(
        "--spec", help="Gate METRIC OP NUMBER for the summary, e.g. 'nrte<=6' (as sweep); repeatable.")] = None,
    wind_tunnel: Annotated[Optional[Path], typer.Option(
        "--wind-tunnel", help="The output of 'atbmw paper --stage wind-tunnel': Tables VII, VIII, Figs. 10-13.")] = None,
    identified: Annotated[Optional[list[Path]], typer.Option(
        "--identified", help="An identified model spec (repeatable): the identification section.")] = None,
    self_contained: Annotated[bool, typer.Option(
        "--self-contained", help="Embed the figures in report.html (one file to share).")] = False,
    jobs: Annotated[Optional[int], typer.Option(
        "--jobs", min=1, help="Processes drawing the figures (default: the cores, at most 4).")] = None,
    index: Annotated[Optional[Path], typer.Option(
        "--index", help="Also write DIR/index.html linking every table, figure and report under DIR.")] = None,
    sweep: Annotated[Optional[Path], typer.Option(
        "--sweep", help="A sweep directory: alone, a sweep report (histograms, parameter scatter); "
                        "with runs, a sweep section.")] = None,
    actuator: Annotated[Optional[str], typer.Option(
        "--actuator", help="A strut of the wing runs (atbmw wing simulate's logs): its columns "
                           "also get the per-actuator section.")] = None,
    wing_sweep: Annotated[Optional[Path], typer.Option(
        "--wing-sweep", help="An 'atbmw wing sweep' directory: the coupling table and NRTE "
                             "against alpha per controller set.")] = None,
):
    """Write report.md and report.html: a summary against the gates, then a section per actuator
    (tracking, effort, margins, robustness, steps), identification, wind tunnel and sweep
    (or, with --sweep alone, a sweep report); a wing run (atbmw wing simulate) gets a wing
    section, --wing-sweep a coupling-study section."""
    if sweep is not None and not (runs or controller or plant or wind_tunnel or identified
                                  or wing_sweep):
        rep = wf_report.sweep_report_file(sweep, output, title=title)
        typer.echo(f"wrote {rep.html} ({len(rep.figures)} figures) and {rep.markdown}")
        return
    if not (runs or controller or wind_tunnel or identified or wing_sweep):
        raise typer.BadParameter("give simulation logs (RUNS...), --controller with --plant, "
                                 "--wind-tunnel, --identified, --wing-sweep DIR or --sweep DIR")
    from .progress import activity

    with activity("report"):
        from ..options import ReportOptions

        options = ReportOptions(title=title, labels=list(label or ()), specs=list(spec or ()),
                                wind_tunnel=wind_tunnel, sweep=sweep,
                                identified=list(identified or ()),
                                self_contained=self_contained, jobs=jobs, actuator=actuator,
                                wing_sweep=wing_sweep)
        res = wf_report.report_files(list(runs or ()), output, controllers=list(controller or ()),
                                     plant=list(plant or ()) or None, options=options,
                                     command=command_line())
    typer.echo(f"wrote {res.html} ({len(res.figures)} figures) and {res.markdown}")
    if index is not None:
        typer.echo(f"wrote {wf_report.index_file(index)}")
