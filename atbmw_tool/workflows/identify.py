"""Path-in, path-out steps of identification: logs to model specs, synthetic datasets.

Kept apart from :mod:`atbmw_tool.workflows` because identification has its own options
(columns, units, range, detrending) and its own outputs (the ``identification`` block).
"""

from __future__ import annotations
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
import numpy as np
from .. import stop
from ..errors import AtbmwWarning, DataError, IdentificationError
from ..io.atomic import check_output_dir, check_output_path
from ..io.convert import provenance, save, sha256_file
from ..io.option_text import parse_fix
from ..io.logs import _finite_columns, read_log
from ..timegrid import uniform_dt
from ..io.yamlio import plain
from ..models import Signal
from ..options import Detrend, IdentifyFileOptions, IdentifyOptions


DETRENDS = tuple(d.value for d in Detrend)


#: Peak memory of a fit per sample, measured (0.44 GB for 1e6 samples, companion, 3 starts,
#: K and x0 estimated), with margin. A 10-million-sample log needs about 5 GB.
BYTES_PER_SAMPLE = 500


#: ``IdentResult.status`` of a fit whose prediction is non-finite or blows up.
DIVERGED = -2


def physical_memory() -> int:
    """Installed memory in bytes (0 when unknown)."""
    import os

    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 0


def check_memory(n_samples: int, source: str, max_bytes: int | None = None) -> int:
    """Refuse a fit up front when its estimated peak memory exceeds ``max_bytes``.

    ``max_bytes`` defaults to 80 % of the installed memory. Returns the estimate.
    """
    need = int(n_samples) * BYTES_PER_SAMPLE
    limit = max_bytes if max_bytes is not None else int(0.8 * physical_memory())
    if limit and need > limit:
        raise DataError(f"identifying {n_samples:,} samples needs about {need / 1e9:.1f} GB, more "
                        f"than the {limit / 1e9:.1f} GB allowed", source=source,
                        hint="cut the log with --range, decimate it, or raise --max-memory")
    return need


@dataclass(frozen=True, kw_only=True)
class LogSelection:
    """Which columns of a log form the record, and how to prepare them.

    Checked at construction (``detrend``, ``dt``, ``t_range``), each raising the
    ``atbmw_tool.errors.DataError`` (an [AtbmwError][atbmw_tool.AtbmwError]) naming its
    field.

    Attributes
    ----------
    time : str or None
        Time column (None: the samples are ``dt`` apart).
    input : str
        The column of the actuator's input ``u``.
    output : str
        The column of the measured output ``y``.
    dt : float or None
        Sample time in s when the log has no time column.
    input_unit : str or None
        Unit of the input column when the log records none.
    output_unit : str or None
        Unit of the output column when the log records none.
    t_range : (float, float) or None
        The part of the record kept, ``T0 < T1`` in s.
    detrend : {"none", "mean", "linear"}
    time_unit : str or None
        Unit of the time column when the log records none: s, ms, us or ns.
    decimal : str
        Decimal separator of a CSV log.

    Examples
    --------
    >>> LogSelection(input="vir", output="qm", dt=1e-3).time
    't'
    """

    time: str | None = "t"
    input: str = "u"
    output: str = "y"
    dt: float | None = None
    input_unit: str | None = None
    output_unit: str | None = None
    t_range: tuple[float, float] | None = None
    detrend: str = "none"
    time_unit: str | None = None
    decimal: str = "."

    def __post_init__(self):
        dt, t_range = self.dt, self.t_range
        if self.detrend not in DETRENDS:
            raise DataError(f"unknown detrend {self.detrend!r}", field="detrend",
                            hint=f"one of {', '.join(DETRENDS)}")
        if dt is not None and not (math.isfinite(dt) and dt > 0):
            raise DataError(f"dt must be a positive sample time, got {dt}", field="dt")
        if t_range is not None and not (t_range[0] < t_range[1]):
            raise DataError(f"range must be T0 < T1, got {t_range}", field="range")


def _unit(log, column: str, flag: str | None, what: str, path: str, warn: bool = True) -> str:
    recorded = log.unit(column)
    if recorded and flag and recorded != flag:
        raise DataError(f"the log records {what} unit '{recorded}' for '{column}', "
                        f"--{what}-unit says '{flag}'", source=path, field=column,
                        hint="drop the flag or convert the log")
    unit = recorded or flag
    if not unit and warn:
        warnings.warn(f"{path}: no unit for {what} column '{column}'; recorded as 'unknown' "
                      f"(give --{what}-unit)", AtbmwWarning, stacklevel=3)
    return unit or "unknown"


def read_record(path: str | Path, sel: LogSelection, *, warn_units: bool = True):
    """``(t, u, y, Signal_in, Signal_out, info)`` from a log, validated and prepared."""
    src = str(path)
    mat_vars = tuple(v for v in (sel.input, sel.output, sel.time if sel.dt is None else None) if v)
    log = read_log(path, mat_variables=mat_vars if str(path).lower().endswith(".mat") else None,
                   decimal=sel.decimal)
    u = log.column(sel.input)
    y = log.column(sel.output)
    if u.size != y.size:
        raise DataError(f"columns '{sel.input}' ({u.size} samples) and '{sel.output}' ({y.size}) "
                        "differ in length", source=src, field=sel.output)
    conversion = None
    if sel.dt is not None:
        t = np.arange(u.size) * sel.dt
    else:
        if sel.time is None:
            raise DataError("give a time column (--time) or a sample time (--dt)", source=src)
        t, conversion = log.time_seconds(sel.time, sel.time_unit)
        if t.size != u.size:
            raise DataError(f"time column '{sel.time}' has {t.size} samples, the signals {u.size}",
                            source=src, field=sel.time)
    _finite_columns({sel.input: u, sel.output: y}, src)
    uniform_dt(t, source=src, name=sel.time or "t")
    if sel.t_range is not None:
        keep = (t >= sel.t_range[0]) & (t <= sel.t_range[1])
        if keep.sum() < 2:
            raise DataError(f"range {sel.t_range[0]:g}..{sel.t_range[1]:g} s keeps {int(keep.sum())} "
                            f"samples (the log spans {t[0]:g}..{t[-1]:g} s)", source=src, field="range")
        t, u, y = t[keep], u[keep], y[keep]
    if sel.detrend == "mean":
        u, y = u - u.mean(), y - y.mean()
    elif sel.detrend == "linear":
        from scipy.signal import detrend

        u, y = detrend(u), detrend(y)
    if np.ptp(u) == 0:
        raise DataError(f"input '{sel.input}' is constant: not persistently exciting", source=src,
                        field=sel.input, hint="identification needs an input that varies")
    log.check_units({"--input-unit": (sel.input, sel.input_unit),
                     "--output-unit": (sel.output, sel.output_unit)})
    if sel.dt is None:
        log.check_sampling(t, sel.time, conversion["unit"] if conversion else None)
    sig_in = Signal(sel.input, _unit(log, sel.input, sel.input_unit, "input", src, warn_units))
    sig_out = Signal(sel.output, _unit(log, sel.output, sel.output_unit, "output", src, warn_units))
    info = {"path": src, "sha256": sha256_file(path), "columns": {"time": sel.time,
            "input": sel.input, "output": sel.output}, "range": list(sel.t_range) if sel.t_range else None,
            "detrend": sel.detrend, "n_samples": int(t.size)}
    if conversion is not None:
        info["time_unit"] = conversion["unit"]
        if conversion["divisor"] != 1.0:
            info["time_conversion"] = (f"{src}: column '{conversion['column']}' converted from "
                                       f"{conversion['unit']} to s (divided by "
                                       f"{conversion['divisor']:g})")
    return t, u, y, sig_in, sig_out, info


def check_held_delay(res, delay, source: str) -> None:
    """Refuse (nothing written) a fit at a held delay that did not converge or that simulates
    worse than the record's mean: the delay does not describe the log."""
    if delay in (0.0, "auto"):
        return
    sim = res.fit.get("estimation", {}).get("simulation", float("nan"))
    if res.success and sim >= 0:
        return
    what = "did not converge" if not res.success else f"simulates at {sim:.3g} % (below the mean's 0 %)"
    raise IdentificationError(f"the fit at the held delay of {delay:g} s {what}: the delay does "
                              "not describe the log", source=source, field="--delay",
                              hint="try --delay auto, or check the delay's unit (seconds)")


def _uncertainty(res) -> dict:
    """How far the σ can be trusted, the σ white residuals would give, the delay and the
    physical parameters of the lag structure, for the identification block."""
    out = {"std_method": res.covariance_method or "Gauss-Newton sigma^2 (J^T J)^-1",
           "std_trusted": bool(res.residual_tests.passed),
           "std_white": {k: plain(v) for k, v in res.std_white.items()}}
    if not res.residual_tests.passed:
        out["std_note"] = ("not trustworthy: the residual tests failed, so the model's error is "
                           "not the white noise the σ describe (the model is biased)")
    if res.validation_residual_tests is not None:
        out["validation_residual_tests"] = plain(res.validation_residual_tests.as_dict())
    if res.model.delay or "delay" in res.std:
        out["delay"] = {"value": float(res.model.delay), "unit": "s",
                        "std": plain(res.std.get("delay")), "estimated": "delay" in res.std}
    if res.structure == "lag":
        from ..identification.structures import lag_physical

        phys = lag_physical(res.parameters, np.atleast_2d(res.covariance), tuple(res.free_names))
        out["physical"] = {k: {"value": float(phys[k]), "std": plain(phys["std"][k])}
                           for k in ("K", "tau1", "tau2")}
    return out


def identification_block(res, info: dict, val_info: dict | None, options: dict) -> dict:
    """The ``identification`` block of the model spec."""
    params = {name: {"value": float(v), "std": plain(res.std.get(name)),
                     "fixed": name in options.get("fix", {})} for name, v in res.parameters.items()}
    extra = {k: plain(v) for k, v in res.std.items() if k not in res.parameters}
    fit = plain(res.fit)
    return {
        "method": "prediction-error (continuous-time innovations form, exact ZOH)",
        "structure": res.structure, "focus": res.focus, "init": res.init,
        "options": plain(options),
        "parameters": params,
        "innovations_gain": plain(res.K), "initial_state": plain(res.x0),
        "other_std": extra,
        # The full covariance of the free parameters (structure ones first, then any
        # innovations-gain / initial-state ones), for --robust-to identified.
        "covariance": {"parameters": [str(n) for n in res.free_names],
                       "matrix": [plain(row) for row in np.atleast_2d(res.covariance)]},
        "loss": plain(res.loss), "mse": plain(res.mse), "fpe": plain(res.fpe),
        "aic": plain(res.aic), "bic": plain(res.bic),
        "fit_percent": fit,
        "fit_note": "fit % = 100 (1 - NRMSE); 'simulation' = pure simulation from the estimated x0 "
                    "(MATLAB compare with Inf horizon), 'one-step' = one-step-ahead prediction",
        "residual_tests": plain(res.residual_tests.as_dict()),
        "residual_verdict": res.residual_tests.verdict(known_loop=getattr(res, "loop", None)
                                                         is not None),
        **_uncertainty(res),
        "sample_time": float(res.dt), "n_samples": int(res.n_samples),
        "success": bool(res.success), "status": int(res.status), "message": str(res.message),
        "nfev": int(res.nfev),
        "estimation_log": info, "validation_log": val_info,
    }


def _simulated(res, u) -> np.ndarray:
    """The fit's simulated output (from its estimated initial state), for the friction hint."""
    from ..identification import diagnostics as dg

    with np.errstate(all="ignore"):
        return dg.predict(dg.innovations(res.model, res.dt), u, u, x0=res.x0, horizon=None)


def _gains(res, val, fit: IdentifyOptions):
    """The estimation and validation fits' gains with their σ (None without validation)."""
    from ..identification import identify
    from ..identification.hints import gain_with_std

    if val is None or not res.success:
        return None
    tv, uv, yv = val
    rv = identify(tv, uv, yv, fit)
    if not rv.success:
        return None
    dur = res.dt * res.n_samples
    return tuple(gain_with_std(r.model, r.covariance, r.free_names, r.parameters,
                               fit.structure, fit.order, dur) for r in (res, rv))


def recorded_options(fit: IdentifyOptions) -> dict:
    """The fit's options as the model spec records them (``identification.options``)."""
    return {"structure": fit.structure, "order": fit.order, "fix": fit.fix, "focus": fit.focus,
            "initial_state": fit.initial_state, "init": fit.init}


def _stoppable(progress):
    """The fit's per-evaluation callback: a stop request ends the fit there, then ``progress``."""
    def step(nfev: int, cost: float) -> None:
        stop.check("identify")
        if progress is not None:
            progress(nfev, cost)

    return step


def identify_file(log_path: Path, output: Path, sel: LogSelection,
                  options: IdentifyFileOptions | None = None, *, validation: Path | None = None,
                  plot_dir: Path | None = None, progress=None, command: str | None = None):
    """Identify a model from a log and write it as a model spec (plus optional plots).

    Parameters
    ----------
    log_path : Path
        The estimation log (Parquet, CSV or MATLAB .mat).
    output : Path
        The model spec to write.
    sel : LogSelection
        The log's columns and their preparation (also applied to ``validation``).
    options : IdentifyFileOptions, optional
        The fit, whether a failed fit is accepted, the memory limit; the defaults without.
    validation : Path, optional
        A validation log (same columns and units).
    plot_dir : Path, optional
        Directory for the fit's figures.
    progress : callable(int, float), optional
        Called after every residual evaluation (see [at.identify][atbmw_tool.identify]).
    command : str, optional
        The command line recorded in the spec's provenance.

    Returns
    -------
    IdentResult

    Examples
    --------
    >>> from pathlib import Path
    >>> import atbmw_tool as at
    >>> res = at.identify_file(Path("B_catI_prbs_40dB_est.parquet"), Path("B_identified.yaml"),
    ...                        at.LogSelection())  # doctest: +SKIP
    """
    from ..identification import identify

    options = IdentifyFileOptions() if options is None else options
    fit = options.fit
    check_output_path(output)
    if plot_dir is not None:
        check_output_dir(plot_dir, "plot")
    t, u, y, sig_in, sig_out, info = read_record(log_path, sel)
    check_memory(t.size, str(log_path), options.max_memory)
    val, val_info = None, None
    if validation is not None:
        # Its units are compared with the estimation log's below: no separate warning.
        tv, uv, yv, vin, vout, val_info = read_record(validation, sel, warn_units=False)
        if (vin.unit, vout.unit) != (sig_in.unit, sig_out.unit):
            raise DataError(f"validation units ({vin.unit}, {vout.unit}) differ from the estimation "
                            f"log's ({sig_in.unit}, {sig_out.unit})", source=str(validation))
        val = (tv, uv, yv)
    try:
        res = identify(t, u, y, fit, progress=_stoppable(progress), input=sig_in, output=sig_out,
                       validation=val)
    except (DataError, IdentificationError) as exc:
        raise exc.with_context(source=str(log_path)) from None
    from ..identification.hints import identification_hints

    for hint in identification_hints(t, u, y, np.linalg.eigvals(res.model.A), res.fit,
                                     ysim=_simulated(res, u), gains=_gains(res, val, fit)):
        warnings.warn(f"hint: {hint}", AtbmwWarning, stacklevel=2)
    if plot_dir is not None:
        from ..reports.ident_figures import identification_figures

        Path(plot_dir).mkdir(exist_ok=True)
        identification_figures(res, t, u, y, Path(plot_dir), val)
    check_held_delay(res, fit.delay, str(log_path))
    # The model last: once it is in place the command has only its summary left to print.
    block = identification_block(res, info, val_info, recorded_options(fit))
    model = res.model.replace(name=Path(output).stem)
    save(model, output, identification=block,
         description=f"Identified from {log_path} ({fit.structure}, focus {fit.focus})",
         prov=provenance([log_path] + ([validation] if validation else []), command,
                         conversions=[i["time_conversion"] for i in (info, val_info or {})
                                      if "time_conversion" in i]))
    if not res.success and not options.allow_poor_fit:
        # Kept, as a non-converged fit is: its starting point, marked, for inspection.
        what = "identification diverged" if res.status == DIVERGED else "the fit did not converge"
        advice = ("try --focus prediction, another --init, or check the --fix values; "
                  if res.status == DIVERGED else "")
        raise IdentificationError(f"{what}: {res.message}", source=str(log_path),
                                  hint=f"{advice}the model was written to {output} with success: "
                                       "false; pass --allow-poor-fit to accept it")
    return res

