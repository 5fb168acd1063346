"""Identification commands: identify, datasets generate, datasets lead-screw."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import DataError
from ..options import (ORDER_RANGE, Detrend, Focus, IdentifyFileOptions, IdentifyOptions, Init,
                       InitialState, Structure)
from ._core import JsonOption, app, boundary, command_line
from .conventions import QUIET_HELP, AtbmwTyper
from .lazy import json_output, wf_datasets, wf_identify
from .progress import count_progress


@app.command()
@boundary
def identify(
    ctx: typer.Context,
    log: Annotated[Path, typer.Argument(help="Log: Parquet (native), CSV or MATLAB .mat.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Model spec to write.")],
    time: Annotated[str, typer.Option("--time", help="Time column; its unit comes from a 't [ms]' name or the log's metadata (ms, us and ns are converted to [s]).")] = "t",
    time_unit: Annotated[Optional[str], typer.Option("--time-unit", help="Unit of the time column when the log records none: s, ms, us or ns.")] = None,
    decimal: Annotated[str, typer.Option("--decimal", help="Decimal separator of a CSV log: '.' or ','.")] = ".",
    input: Annotated[str, typer.Option("--input", help="Input column.")] = "u",
    output_col: Annotated[str, typer.Option("--output-col", "--y", help="Output column.")] = "y",
    dt: Annotated[Optional[float], typer.Option("--dt", help="Sample time [s] if the log has no time.")] = None,
    input_unit: Annotated[Optional[str], typer.Option("--input-unit", help="Unit when the log has none.")] = None,
    output_unit: Annotated[Optional[str], typer.Option("--output-unit", help="Unit when the log has none.")] = None,
    t_range: Annotated[Optional[tuple[float, float]], typer.Option("--range", help="T0 T1 [s].")] = None,
    detrend: Annotated[Detrend, typer.Option("--detrend")] = Detrend.none,
    structure: Annotated[Structure, typer.Option("--structure")] = Structure.companion,
    order: Annotated[int, typer.Option("--order", min=ORDER_RANGE[0], max=ORDER_RANGE[1], help="States of --structure free.")] = 2,
    fix: Annotated[Optional[list[str]], typer.Option("--fix", help="NAME=VALUE, repeatable (e.g. b1=0).")] = None,
    focus: Annotated[Focus, typer.Option("--focus")] = Focus.prediction,
    initial_state: Annotated[InitialState, typer.Option("--initial-state")] = InitialState.estimate,
    init: Annotated[Init, typer.Option("--init")] = Init.auto,
    validation: Annotated[Optional[Path], typer.Option("--validation", help="Validation log.")] = None,
    plot: Annotated[Optional[Path], typer.Option("--plot", help="Directory for fit.png and residuals.png.")] = None,
    allow_poor_fit: Annotated[bool, typer.Option("--allow-poor-fit", help="Exit 0 even if the fit failed.")] = False,
    quiet: Annotated[bool, typer.Option("-q", "--quiet", help=QUIET_HELP)] = False,
    max_memory: Annotated[Optional[float], typer.Option(
        "--max-memory", help="Refuse fits estimated to need more GB (default: 80 % of RAM).")] = None,
    friction: Annotated[Optional[str], typer.Option("--friction", help="Estimate friction at the input (output error): coulomb[,viscous][,offset][,stribeck=V_ST]. See docs/friction.md.")] = None,
    loop: Annotated[Optional[str], typer.Option("--loop", help="Known loop of a closed-loop record, e.g. pd:kp=160.18,kv=243.45,u_limits=-10:10 (with --friction).")] = None,
    reference: Annotated[Optional[str], typer.Option("--reference", help="Reference column driving --loop.")] = None,
    physical: Annotated[Optional[str], typer.Option("--physical", help="gtau=G (force per input unit): report M, Fv, Fc, offset (with --friction).")] = None,
    friction_smoothing: Annotated[Optional[float], typer.Option("--friction-smoothing", help="v_s of the smooth Coulomb sign [output unit/s] (default 1 % of the typical speed).")] = None,
    delay: Annotated[str, typer.Option("--delay", help="Input dead time: 'auto' (estimated) or SECONDS (held); exact, fractional by the modified z-transform.")] = "0",
    as_json: JsonOption = False,
):
    """Identify a continuous-time state-space model (prediction-error method, like ssest/pem)."""
    sel = wf_identify.LogSelection(time=None if dt is not None else time, input=input, output=output_col,
                          dt=dt, input_unit=input_unit, output_unit=output_unit, t_range=t_range,
                          detrend=detrend.value, time_unit=time_unit, decimal=decimal)
    _check_friction_options(ctx, friction, as_json,
                            loop or reference or physical or friction_smoothing is not None)
    if friction is not None:
        from .lazy import wf_identify_friction

        opts = wf_identify_friction.FrictionOptions(
            friction, loop=loop, reference=reference, physical=physical,
            smoothing=friction_smoothing, structure=structure.value, order=order,
            fix=wf_identify.parse_fix(fix), allow_poor_fit=allow_poor_fit,
            max_memory=None if max_memory is None else int(max_memory * 1e9),
            delay=_delay(delay, log))
        _identify_friction(log, output, sel, opts, validation, plot)
        return
    fixed = wf_identify.parse_fix(fix)
    try:
        fit = IdentifyOptions(structure=structure, order=order, fix=fixed, focus=focus,
                              initial_state=initial_state, init=init, delay=_delay(delay, log))
    except DataError as exc:  # e.g. --order with the companion form: named with the log
        raise exc.with_context(source=str(log)) from None
    options = IdentifyFileOptions(fit, allow_poor_fit=allow_poor_fit,
                                  max_memory=None if max_memory is None else int(max_memory * 1e9))
    with count_progress("identifying", quiet, unit="evaluations") as bar:
        progress = (lambda nfev, cost: bar(min(nfev, 200), 200)) if bar else None
        res = wf_identify.identify_file(log, output, sel, options, validation=validation,
                                        plot_dir=plot, progress=progress, command=command_line())
    if as_json:
        typer.echo(json_output.dumps(json_output.identify(res, output)))
    else:
        _fit_summary(res, output)
    _residual_verdict(res)


def _delay(text: str, log) -> float | str:
    """``--delay`` checked (``auto`` or seconds >= 0), a refusal naming the log."""
    from ..options import check_delay

    try:
        return check_delay(text)
    except DataError as exc:
        raise exc.with_context(source=str(log)) from None


def _residual_verdict(res) -> None:
    """The residual tests' one line: printed when they pass, a warning when they fail."""
    rt = res.residual_tests
    verdict = rt.verdict(known_loop=getattr(res, "loop", None) is not None)
    if rt.passed:
        typer.echo(verdict, err=True)
        return
    import warnings

    from ..errors import AtbmwWarning

    warnings.warn(verdict, AtbmwWarning, stacklevel=1)


def _check_friction_options(ctx: typer.Context, friction, as_json, friction_only: bool):
    """The options that need --friction, and those of the linear fit that it cannot take."""
    if friction is None and friction_only:
        raise DataError("--loop, --reference, --physical and --friction-smoothing need --friction",
                        field="--friction", hint="e.g. --friction coulomb")
    if friction is None:
        return
    if as_json:
        raise typer.BadParameter("--json prints the linear fit's summary; with --friction read "
                                 "the written spec", param_hint="--json")
    from typer._click.core import ParameterSource

    # The friction fit is always output error estimating x0, from its own start: these
    # options of the linear fit would be silently ignored.
    given = [f"--{n.replace('_', '-')}" for n in ("focus", "initial_state", "init")
             if ctx.get_parameter_source(n) not in (ParameterSource.DEFAULT, None)]
    if given:
        raise typer.BadParameter(f"{', '.join(given)} set(s) the linear fit; the friction fit "
                                 "is always output error (docs/friction.md)", param_hint=given[0])


def _identify_friction(log, output, sel, opts, validation, plot):
    """The friction fit of ``log`` with its options ``opts``, and its summary lines."""
    from .lazy import wf_identify_friction as wf

    res = wf.identify_friction_file(log, output, sel, opts, validation=validation,
                                    command=command_line(), plot_dir=plot)
    params = ", ".join(f"{k} = {v:.6g} +- {res.std.get(k, 0.0):.2g}" for k, v in res.parameters.items())
    terms = ", ".join(f"{k} = {res.term_value(k):.6g} +- {res.std.get(k, 0.0):.2g}" for k in opts.terms)
    typer.echo(f"wrote {output}: {params}; friction {terms} {res.model.input.unit} "
               f"(smoothing v_s = {res.friction.smoothing:g} {res.model.output.unit}/s, "
               f"{res.substeps} RK4 sub-steps)")
    fit = res.fit
    typer.echo(f"fit: simulation {fit['estimation']['simulation']:.4f} %"
               + (f" (validation: {fit['validation']['simulation']:.4f} %)" if fit.get("validation") else ""))
    if res.input_check:
        typer.echo(f"known loop: simulated input vs logged, {res.input_check['input_rms_error_percent']:.3g} % "
                   f"(relative RMS)")
    if res.physical:
        ph, sd = res.physical, res.physical["std"]
        typer.echo("physical (gtau = {:g}): ".format(ph["gtau"]) + ", ".join(
            f"{k} = {ph[k]:.6g} +- {sd[k]:.2g}" for k in ("M", "Fv", "Fc", "offset")))
    _delay_line(res)
    _residual_verdict(res)


def _delay_line(res) -> None:
    """The input dead time of the model, with its σ when it was estimated."""
    if "delay" in res.std:
        typer.echo(f"delay: {res.model.delay * 1e3:.4g} ms +- {res.std['delay'] * 1e3:.2g} ms "
                   "(estimated)")
    elif res.model.delay:
        typer.echo(f"delay: {res.model.delay * 1e3:.4g} ms (held)")


def _fit_summary(res, output) -> None:
    params = ", ".join(f"{k} = {v:.6g} +- {res.std.get(k, 0.0):.2g}" for k, v in res.parameters.items())
    fit = res.fit.get("estimation", {})
    typer.echo(f"wrote {output}: {params}")
    typer.echo("fit: " + ", ".join(f"{h} {v:.2f} %" for h, v in fit.items())
               + (" (validation: " + ", ".join(f"{h} {v:.2f} %" for h, v in res.fit["validation"].items())
                  + ")" if res.fit.get("validation") else ""))
    _delay_line(res)


datasets_app = AtbmwTyper(help="Synthetic datasets.", no_args_is_help=True, prefix="datasets")
app.add_typer(datasets_app, name="datasets")


@datasets_app.command("generate")
@boundary
def generate(
    output: Annotated[Path, typer.Option("-o", "--output", help="Directory for the logs.")] = Path("datasets/synthetic"),
    models: Annotated[Optional[Path], typer.Option("--models", help="Directory of model specs.")] = None,
    only: Annotated[Optional[list[str]], typer.Option("--model", help="Only this model (file stem), repeatable.")] = None,
):
    """Write PRBS and chirp logs (60 s, 1 kHz, 40 and 20 dB SNR, estimation + validation)."""
    from ..paper import default_data_dir

    src = models or default_data_dir() / "models"
    with count_progress("generating", unit="logs") as bar:
        paths = wf_datasets.generate_datasets(src, output, only=only, progress=bar)
    typer.echo(f"wrote {len(paths)} logs to {output}/")


@datasets_app.command("lead-screw")
@boundary
def lead_screw(
    output: Annotated[Path, typer.Option("-o", "--output", help="Directory for the two logs.")],
    seed: Annotated[int, typer.Option("--seed", help="Seed of the excitation and the noise (>= 0).")] = 0,
    duration: Annotated[float, typer.Option("--duration", help="Length of each log [s].")] = 40.0,
):
    """Write PRBS and chirp logs (1 kHz) of a lead-screw actuator whose truth is known.

    The truth, 40/(s (0.02 s + 1)) mm/V behind a 150 rad/s drive, 3 ms dead time, 0.25 V
    Coulomb friction, 0.005 mm quantization and 0.02 mm noise, is in the logs' metadata.
    """
    with count_progress("generating", unit="logs") as bar:
        paths = wf_datasets.generate_lead_screw_datasets(output, seed=seed, duration=duration,
                                                         progress=bar)
    typer.echo(f"wrote {', '.join(p.name for p in paths)} to {output}/")
