"""The design-stage commands: design, check, paper, schema."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import CheckFailed
from ..options import ControllerKind, TunePidOptions
from ._core import JsonOption, app, boundary, command_line
from .lazy import _Lazy, json_output, wf_design
from .pid_cmd import tune

wf_targets = _Lazy("atbmw_tool.workflows.design_targets")

#: The recovery check's options (design and check).
SettlingTimeOption = Annotated[Optional[float], typer.Option(
    "--settling-time", help="Recovery: |y - r| <= 2 % of A from T s after the step (2.5).")]
MaxOvershootOption = Annotated[Optional[float], typer.Option(
    "--max-overshoot", help="Recovery: largest overshoot [% of A] of the saturated steps (25); "
                            "the linear loop's is --overshoot.")]
_RobustDelay = Annotated[Optional[float], typer.Option(
    "--robust-to-delay", help="With --bandwidth: an input delay up to D [s] on the model (exact "
                              "in the sampled loop).")]
_RobustLag = Annotated[Optional[float], typer.Option(
    "--robust-to-lag", help="With --bandwidth: an extra first-order lag up to TAU [s].")]
_NoiseStd = Annotated[Optional[float], typer.Option(
    "--noise-std", help="With --bandwidth: white measurement noise per sample (output units); "
                        "reports the rms of u it causes (sampled loop, exact H2).")]
_UNoiseRms = Annotated[Optional[float], typer.Option(
    "--u-noise-rms", help="With --noise-std: largest rms of u that noise may cause.")]
_Overshoot = Annotated[Optional[float], typer.Option(
    "--overshoot", help="With --bandwidth: largest overshoot [%] of the linear sampled loop's "
                        "step r -> y (saturated steps: --max-overshoot).")]
_RollOff = Annotated[Optional[float], typer.Option(
    "--roll-off", help="With --bandwidth: |K(y -> u)| at Nyquist at least DB below its value "
                       "at the crossover.")]


@app.command()
@boundary
def design(
    model: Annotated[Path, typer.Argument(help="Model spec (kind: state_space or zpk).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Controller spec to write.")],
    config: Annotated[Optional[Path], typer.Option("--config",
                                                   help="Design config (kind: design_config).")] = None,
    kind: Annotated[ControllerKind, typer.Option("--kind", help="Controller kind.")] = ControllerKind.uie_lqg,
    bandwidth: Annotated[Optional[float], typer.Option(
        "--bandwidth", help="Design by targets: -3 dB bandwidth of r -> y [rad/s] (±10 %).")] = None,
    phase_margin: Annotated[Optional[float], typer.Option(
        "--phase-margin", help="Minimum [deg] with --bandwidth (default 45); PID target otherwise "
                               "(default 60).")] = None,
    gain_margin: Annotated[Optional[float], typer.Option(
        "--gain-margin", help="With --bandwidth: minimum two-sided gain margin [dB] (default 6; 0: none).")] = None,
    max_sensitivity: Annotated[Optional[float], typer.Option(
        "--max-sensitivity", help="With --bandwidth: maximum Ms (default 2; inf: none).")] = None,
    delay_margin: Annotated[Optional[float], typer.Option(
        "--delay-margin", help="With --bandwidth: minimum delay margin [s] (default 2 dt; 0: none).")] = None,
    u_max: Annotated[Optional[float], typer.Option(
        "--u-max", help="With --bandwidth: peak |u| allowed for a reference step of --step.")] = None,
    step: Annotated[Optional[float], typer.Option(
        "--step", help="Reference step amplitude for --u-max (output units).")] = None,
    noise_std: _NoiseStd = None,
    u_noise_rms: _UNoiseRms = None,
    overshoot: _Overshoot = None,
    roll_off: _RollOff = None,
    robust_to: Annotated[Optional[list[str]], typer.Option(
        "--robust-to", help="Plant spec the targets must also hold on (repeatable), or "
                            "'identified' for the model's identification covariance.")] = None,
    robust_to_delay: _RobustDelay = None,
    robust_to_lag: _RobustLag = None,
    continuous: Annotated[bool, typer.Option(
        "--continuous", help="With --bandwidth: judge the targets on the continuous loop instead "
                             "of the sampled one.")] = False,
    best_effort: Annotated[bool, typer.Option(
        "--best-effort", help="Infeasible targets: write the closest design with a warning.")] = False,
    force: Annotated[bool, typer.Option(
        "--force", help="--robust-to identified: sample the covariance even when the model's "
                        "residual tests failed.")] = False,
    wc: Annotated[Optional[float], typer.Option("--wc", help="PID: crossover [rad/s].")] = None,
    form: Annotated[str, typer.Option("--form", help="PID: pidf, pid, pi or pd.")] = "pidf",
    b: Annotated[float, typer.Option("--b", help="PID: P setpoint weight.")] = 1.0,
    c: Annotated[float, typer.Option("--c", help="PID: D setpoint weight.")] = 1.0,
    dt: Annotated[float, typer.Option("--dt", help="Sample time [s] the controller will run at (recorded in the spec).")] = 0.001,
    u_limits: Annotated[Optional[tuple[float, float]], typer.Option(
        "--u-limits", help="The actuator's saturation LO HI (input units), recorded in the spec "
                           "for simulate, export, replay and sweep.")] = None,
    max_step: Annotated[Optional[float], typer.Option(
        "--max-step", help="With --bandwidth and --u-limits: recovery from saturation after "
                           "steps of +A and -A, a final gate (docs/saturation.md).")] = None,
    settling_time: SettlingTimeOption = None,
    max_overshoot: MaxOvershootOption = None,
    as_json: JsonOption = False,
):
    """Design a controller from a model: UIE-integrated LQG (default), plain LQG, or PID.

    With --bandwidth (and optional margin, Ms and effort targets) the weights are searched
    so that every target holds; without it, the weights come from --config or the defaults.
    """
    recovery = _recovery_targets(u_limits, max_step, settling_time, max_overshoot)
    targets = dict(gain_margin=gain_margin, max_sensitivity=max_sensitivity,
                   delay_margin=delay_margin, u_max=u_max, step=step, noise_std=noise_std,
                   u_noise_rms=u_noise_rms, overshoot=overshoot, roll_off=roll_off)
    families = dict(robust_delay=robust_to_delay, robust_lag=robust_to_lag)
    given = (bandwidth, recovery, *targets.values(), *families.values())
    if any(v is not None for v in given) or bool(robust_to) or best_effort or continuous or force:
        _refuse_without_bandwidth(bandwidth, wc, config, step=step, u_max=u_max,
                                  noise=(noise_std, u_noise_rms))
        fields = dict(phase_margin=phase_margin, dt=dt, continuous=continuous, **targets)
        t = wf_targets.DesignTargets(bandwidth=bandwidth, **{  # None: the default; bad: exit 1
            k: v for k, v in fields.items() if v is not None})
        _design_by_targets(model, output, wf_targets.DesignTargetsOptions(
            t, kind=kind.value, robust_to=tuple(robust_to or ()), best_effort=best_effort,
            u_limits=u_limits, recovery=recovery, force=force, **families), as_json=as_json)
        return
    if kind is ControllerKind.pid:
        if config is not None:
            raise typer.BadParameter("--config applies to uie-lqg and lqg, not pid", param_hint="--config")
        tune(model, output, TunePidOptions(
            phase_margin=60.0 if phase_margin is None else phase_margin, wc=wc, form=form, b=b,
            c=c, dt=dt, u_limits=u_limits), as_json=as_json)
        return
    _print_design(wf_design.design_file(model, output, config, kind=kind.value,
                                        command=command_line(), dt=dt, u_limits=u_limits),
                  output, as_json)


def _print_design(ctrl, output, as_json: bool) -> None:
    """The designed controller's gains, or its JSON summary."""
    if as_json:
        typer.echo(json_output.dumps(json_output.design(ctrl, output)))
        return
    g = ctrl.gains.as_dict()
    typer.echo(f"wrote {output}: K_x={_fmt(g['K_x'])} K_w={g['K_w']:.4g} K_r={g['K_r']:.4g} "
               f"L={_fmt(g['L'])} K_d={g['K_d']:.4g}")


def _recovery_targets(u_limits, max_step, settling_time, max_overshoot):
    """The recovery gate's targets (None without --max-step); bad values are one line, exit 1."""
    if max_step is None:
        if settling_time is not None or max_overshoot is not None:
            raise typer.BadParameter("--settling-time and --max-overshoot need --max-step",
                                     param_hint="--max-step")
        return None
    if u_limits is None:
        raise typer.BadParameter("--max-step needs --u-limits: recovery is from the actuator's "
                                 "saturation", param_hint="--u-limits")
    return wf_targets.make_recovery(u_limits=u_limits, max_step=max_step,
                                    settling_time=settling_time, max_overshoot=max_overshoot)


def _refuse_without_bandwidth(bandwidth, wc, config, *, step, u_max, noise) -> None:
    """The options design by targets needs (--bandwidth, --u-max with --step) or excludes
    (--wc, --config): a usage error naming the option."""
    if bandwidth is None:
        raise typer.BadParameter("the targets --gain-margin, --max-sensitivity, --delay-margin, "
                                 "--u-max, --step, --noise-std, --u-noise-rms, --overshoot, "
                                 "--roll-off, --max-step, --robust-to, --robust-to-delay, "
                                 "--robust-to-lag, --continuous and --best-effort need "
                                 "--bandwidth", param_hint="--bandwidth")
    if wc is not None:
        raise typer.BadParameter("--wc and --bandwidth exclude each other: give the crossover or "
                                 "the bandwidth target", param_hint="--wc")
    if config is not None:
        raise typer.BadParameter("--config and --bandwidth exclude each other: weights or targets",
                                 param_hint="--config")
    if noise[1] is not None and noise[0] is None:
        raise typer.BadParameter("--u-noise-rms needs --noise-std: it bounds the rms of u that "
                                 "measurement noise of that std causes", param_hint="--noise-std")
    if (step is None) != (u_max is None):
        missing, given = ("--u-max", "--step") if u_max is None else ("--step", "--u-max")
        raise typer.BadParameter(f"{given} needs {missing}: the effort target is the peak |u| "
                                 "for a reference step", param_hint=missing)


def _design_by_targets(model, output, options, *, as_json=False):
    """Design by targets (``options``: the workflow's DesignTargetsOptions) and print the table."""
    from .progress import activity

    with activity("design by targets"):
        res = wf_targets.design_targets_file(model, output, options, command=command_line())
    if as_json:
        typer.echo(json_output.dumps(json_output.design(res.controller, output, res)))
        return
    typer.echo(wf_targets.targets_table(res))
    if res.gate is not None:
        typer.echo(f"{res.gate.name} [{'met' if res.gate.success else 'NOT met'}]: "
                   f"{res.gate.summary}")
    typer.echo(f"wrote {output}: {res.message}")


def _fmt(v):
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"


@app.command()
@boundary
def check(
    controller: Annotated[Path, typer.Argument(help="Controller spec (uie_lqg, lqg or pid).")],
    plant: Annotated[Path, typer.Option("--plant", "-p", help="Actual plant (model spec).")],
    min_phase_margin: Annotated[float, typer.Option("--min-phase-margin", help="Gate [deg].")] = 30.0,
    min_gain_margin: Annotated[float, typer.Option(
        "--min-gain-margin", help="Gate [dB], upwards and downwards.")] = 6.0,
    max_sensitivity: Annotated[float, typer.Option("--max-sensitivity", help="Gate on Ms.")] = 2.0,
    min_delay_margin: Annotated[Optional[float], typer.Option(
        "--min-delay-margin", help="Gate [s] (default: twice the spec's dt).")] = None,
    continuous: Annotated[bool, typer.Option(
        "--continuous", help="Gate the continuous loop instead of the sampled one.")] = False,
    u_limits: Annotated[Optional[tuple[float, float]], typer.Option(
        "--u-limits", help="Recovery check: actuator saturation LO HI (default: the spec's).")] = None,
    max_step: Annotated[Optional[float], typer.Option(
        "--max-step", help="Recovery check: steps of +A and -A under the limits (output units).")] = None,
    settling_time: SettlingTimeOption = None,
    max_overshoot: MaxOvershootOption = None,
    noise_std: Annotated[Optional[float], typer.Option(
        "--noise-std", help="White measurement noise per sample (output units) the u noise rms "
                            "is printed for (default: the std the spec records).")] = None,
    u_noise_rms: Annotated[Optional[float], typer.Option(
        "--u-noise-rms", help="Gate: largest rms of u that the noise causes (input units); "
                              "needs --noise-std or a std the spec records.")] = None,
    overshoot: Annotated[Optional[float], typer.Option(
        "--overshoot", help="Gate: largest overshoot [%] of the linear sampled loop's step "
                            "r -> y (saturated steps: --max-overshoot).")] = None,
    as_json: JsonOption = False,
):
    """Check a controller against an actual plant: closed-loop poles, practical gates
    (phase margin, two-sided gain margin, Ms, delay margin) and small gain (A.16); with
    --max-step, recovery from saturation (steps of +A and -A under --u-limits on the nominal
    model and the plant; docs/saturation.md).

    The gates judge the sampled loop that runs (the ZOH plant at the spec's dt under the
    discrete controller); the continuous loop's values are printed beside them, labelled.
    The linear sampled loop's step overshoot and the rms of u that measurement noise causes
    (for --noise-std, else the spec's recorded std, else per unit of noise) are printed too,
    and gated with --overshoot and --u-noise-rms.
    Exit 0 when everything holds, 1 naming what failed. (A.16) fails the check only where
    M(s) is stable; elsewhere its violation is a warning.
    """
    if max_step is None and (settling_time, max_overshoot, u_limits) != (None, None, None):
        raise typer.BadParameter("--u-limits, --settling-time and --max-overshoot are options of "
                                 "the recovery check: give --max-step", param_hint="--max-step")
    if u_noise_rms is not None and noise_std is None \
            and wf_design.recorded_noise_std(controller) is None:
        raise typer.BadParameter("--u-noise-rms needs the measurement noise std: give "
                                 "--noise-std (the spec records none)", param_hint="--noise-std")
    gates = wf_design.check_gates(min_phase_margin=min_phase_margin, min_gain_margin=min_gain_margin,
                                  max_sensitivity=max_sensitivity, min_delay_margin=min_delay_margin,
                                  continuous=continuous, u_noise_rms=u_noise_rms, overshoot=overshoot)
    rec = None
    if max_step is not None:  # checked (bad values: one line) before the loop check runs
        rec = wf_design.recovery_file(controller, plant, u_limits=u_limits, max_step=max_step,
                                      settling_time=settling_time, max_overshoot=max_overshoot)
    res = wf_design.check_file(controller, plant, gates=gates, noise_std=noise_std)
    if as_json:
        typer.echo(json_output.dumps(json_output.check(res, rec, controller, plant)))
    else:
        typer.echo(res.message)
        if rec is not None:
            typer.echo(rec.message)
    if not res.success or (rec is not None and not rec.success):
        failed = res.failed + ([] if rec is None else rec.failed)
        raise CheckFailed(f"check fails: {', '.join(failed)} on the {res.judged}",
                          source=str(controller), hint=f"against {plant}")


@app.command()
@boundary
def paper(
    output: Annotated[Path, typer.Option("-o", "--output", help="Output directory.")] = Path("build/paper"),
    check_: Annotated[bool, typer.Option("--check", help="Exit 1 when a table drifts.")] = False,
    data: Annotated[Optional[Path], typer.Option("--data", help="datasets/paper directory.")] = None,
    stage: Annotated[Optional[list[str]], typer.Option(
        "--stage", help="Only these stages (design, robustness, pid, simulate, identify, "
                         "spec_design, wind-tunnel, sweep).")] = None,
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
