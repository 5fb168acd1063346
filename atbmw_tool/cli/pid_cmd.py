"""PID commands: tune-pid and margins."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ..options import PidForm, TunePidOptions
from ._core import JsonOption, app, boundary, command_line
from .lazy import json_output, wf_tune


def tune(model: Path, output: Path, options: TunePidOptions, *, as_json: bool = False) -> None:
    """Tune a PID (``atbmw tune-pid``, ``atbmw design --kind pid``) and print its gains."""
    res = wf_tune.tune_pid_file(model, output, options, command=command_line())
    if as_json:
        typer.echo(json_output.dumps(json_output.design(res.controller, output)))
        return
    g = res.controller
    typer.echo(f"wrote {output}: K_P={g.K_P:.4g} K_I={g.K_I:.4g} K_D={g.K_D:.4g} N={g.N:.4g}; "
               f"PM {res.phase_margin:.2f} deg at {res.wc:.4g} rad/s, Ms {res.margins.Ms:.3f}")


@app.command("tune-pid")
@boundary
def tune_pid(
    model: Annotated[Path, typer.Argument(help="Model spec (kind: state_space or zpk).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="PID spec to write.")],
    phase_margin: Annotated[float, typer.Option("--phase-margin", help="Target [deg], in (0, 90).")] = 60.0,
    wc: Annotated[Optional[float], typer.Option("--wc", help="Crossover [rad/s]; chosen if omitted.")] = None,
    form: Annotated[PidForm, typer.Option("--form", help="Controller form.")] = PidForm.pidf,
    b: Annotated[float, typer.Option("--b", help="Setpoint weight of the P term.")] = 1.0,
    c: Annotated[float, typer.Option("--c", help="Setpoint weight of the D term.")] = 1.0,
    dt: Annotated[float, typer.Option("--dt", help="Sample time [s] the PID will run at (recorded in the spec).")] = 0.001,
    u_limits: Annotated[Optional[tuple[float, float]], typer.Option(
        "--u-limits", help="The actuator's saturation LO HI (input units), recorded in the spec.")] = None,
):
    """Tune a PIDF C(s) = K_P + K_I/s + K_D N s/(s+N) to a phase-margin target (MATLAB pidtune)."""
    tune(model, output, TunePidOptions(phase_margin=phase_margin, wc=wc, form=form.value, b=b, c=c,
                                       dt=dt, u_limits=u_limits))


@app.command()
@boundary
def margins(
    controller: Annotated[Path, typer.Argument(help="Controller spec (uie_lqg, lqg or pid).")],
    plant: Annotated[Path, typer.Option("--plant", "-p", help="Plant (model spec).")],
    plot: Annotated[Optional[Path], typer.Option("--plot", help="Bode plot PNG with the margins.")] = None,
    as_json: JsonOption = False,
):
    """Gain, phase and delay margins, Ms, Mt, bandwidth and stability of the loop (allmargin):
    the sampled loop that runs (ZOH plant at the spec's dt, discrete controller) beside the
    continuous one."""
    import math

    sampled, cont = wf_tune.margins_file(controller, plant, plot)
    if as_json:
        typer.echo(json_output.dumps(json_output.Margins(
            controller=str(controller), plant=str(plant), loops=[sampled, cont])))
        return

    def f(x, unit="", scale=1.0):
        return "none" if not math.isfinite(x) else f"{x * scale:.4g}{unit}"

    note = wf_tune.friction_note(plant)
    if note:
        typer.echo(f"plant:         {note}")
    def rows(m):
        def gm(db, w):
            return f"{f(db, ' dB')} at {f(w, ' rad/s')}" if math.isfinite(db) else "inf"

        return [f"{'yes' if m.stable else 'NO'} ({m.pole_summary})",
                gm(m.upward_gain_margin_db, m.upward_gain_margin_frequency),
                gm(m.downward_gain_margin_db, m.downward_gain_margin_frequency),
                f"{f(m.phase_margin, ' deg')} at {f(m.gain_crossover_frequency, ' rad/s')}",
                f(m.delay_margin, " ms", 1e3), f"{f(m.Ms)}, {f(m.Mt)}",
                f(m.bandwidth, " rad/s")]

    labels = ["stable:", "GM upward:", "GM downward:", "phase margin:", "delay margin:",
              "Ms, Mt:", "bandwidth:"]
    left = rows(sampled)
    right = rows(cont) if cont is not None else ["n/a: the plant's input delay is exact only "
                                                 "on the sampled loop"] + [""] * 6
    width = max(len(x) for x in left + [f"sampled (dt = {sampled.dt:g} s)"]) + 2
    typer.echo(f"{'':<15}{f'sampled (dt = {sampled.dt:g} s)':<{width}}continuous")
    for lab, a, c in zip(labels, left, right):
        typer.echo(f"{lab:<15}{a:<{width}}{c}")
    if plot is not None:
        typer.echo(f"wrote {plot} (the sampled loop at dt = {sampled.dt:g} s)")
