"""``atbmw export`` and ``atbmw replay``: path in, path out.

``export`` writes a controller spec as C99 (``NAME.h``, ``NAME.c``), a MATLAB ``.mat`` or a
JSON file of its sampled matrices. ``replay`` runs the sampled controller over a recorded
(t, r, y) log and compares with the recorded u. Every check runs before anything is
written; files are written atomically.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import AtbmwError, AtbmwWarning, DataError
from ..deploy.c import c_identifier, c_sources, check_c_name
from ..deploy.matfile import json_document, mat_variables
from ..deploy.realization import DiscreteController, discrete_controller
from ..deploy.replay import ReplayResult, compare_inputs, run_controller
from ..models import html_repr, short_repr
from ..io.atomic import (atomic_path, check_output_dir, check_output_path, write_bytes_atomic,
                         write_text_atomic)
from .export_spec import (choice as _choice, export_info as _info, load_controller as _load_controller,
                          pick_limits, spec_nominal as _spec_nominal, with_source as _with_source)

__all__ = ["EXPORT_FORMATS", "PRECISIONS", "ExportOptions", "ExportResult", "ReplayReport",
           "export_controller", "replay", "check_c_export",
           "DT_MATCH_TOL"]

EXPORT_FORMATS = ("c", "mat", "json", "fmu")
PRECISIONS = ("double", "float")
#: Largest relative difference between a log's sample time and the controller's dt.
DT_MATCH_TOL = 1e-6
#: Default replay tolerance, times max(1, max |u_log|), by the arithmetic the log records:
#: double replays a simulate log exactly (0); float C code is held to export --check's limit
#: (it reaches 1.5e-3 x max|u| for a UIE-LQG replayed open loop, tests/test_export.py).
REPLAY_TOLERANCE = {"double": 1e-9, "float": 5e-3}


@dataclass(frozen=True, eq=False)
class ExportResult:
    """What ``export`` produced.

    Attributes
    ----------
    name : str
        The C identifier prefix (and file stem).
    files : dict
        File name -> text (C, JSON), variables (``.mat``) or bytes (``.fmu``).
    paths : list of Path
        Files written (empty when no output directory was given).
    realization : DiscreteController
    check : dict or None
        With ``check=True``: ``deviation`` (max |u_C - u_design| / max |u_design|),
        ``limit``, ``samples``, ``passed`` and the compiler ``command``.
    fmu : dict or None
        For an FMU: ``fmi``, ``platform`` (its binary's folder, None for sources only),
        ``guid``, ``size`` (bytes) and ``start``.
    """

    name: str
    files: dict
    paths: list = field(default_factory=list)
    realization: DiscreteController | None = None
    check: dict | None = None
    fmu: dict | None = None

    def _summary(self) -> dict:
        ok = {None: "not run", True: "passed", False: "FAILED"}[(self.check or {}).get("passed")]
        return {"kind": "export", "name": self.name, "files": ", ".join(sorted(self.files)), "check": ok}

    __repr__, _repr_html_ = short_repr, html_repr


@dataclass(frozen=True, eq=False)
class ReplayReport:
    """What ``replay`` found.

    Attributes
    ----------
    result : ReplayResult
    t : (N,) array
    max_deviation : float or None
        ``max |u_replay - u_log|`` (None without a ``u`` column).
    t_max_deviation : float or None
    tolerance : float or None
    passed : bool
    y_column : str
    u_limits : (lo, hi) or None
    u_limits_source : str
        ``"--u-limits"``, ``"log metadata"``, ``"spec"`` or ``"none"``.
    output : Path or None
    precision : str
        The arithmetic the log records (``"float"`` or ``"double"``), which sets the
        default tolerance.
    likely_cause : str or None
        When the replay fails: what most likely explains the deviation.
    """

    result: ReplayResult
    t: np.ndarray
    max_deviation: float | None
    t_max_deviation: float | None
    tolerance: float | None
    passed: bool
    y_column: str
    u_limits: tuple | None
    u_limits_source: str
    output: Path | None = None
    precision: str = "double"
    likely_cause: str | None = None


@dataclass(frozen=True)
class ExportOptions:
    """The options of ``atbmw export`` (what :func:`export_controller` writes).

    Validated at construction: an unknown format or precision, ``check`` or the FMU options
    with a format they do not apply to, or a name that is no C identifier raise the
    :class:`~atbmw_tool.errors.DataError` naming the option.

    Attributes
    ----------
    format : {"c", "mat", "json", "fmu"}
        ``"fmu"``: a co-simulation FMU built on the C (``docs/fmu.md``).
    dt : float or None
        Sample time in s; None: the controller's own.
    precision : {"double", "float"}
        Arithmetic of the C code.
    name : str or None
        C identifier prefix and file stem; None: the spec file's stem made a C identifier
        (``"controller"`` for an object).
    u_limits : (float, float) or None
        Saturation of u in input units; None: the one the spec records.
    check : bool
        C only: compile the code with the strict flags on this host and compare ``NAME_step``
        with the design over a 10 s test run (see :func:`check_c_export`).
    fmi : {2, 3} or None
        FMU only: the FMI version (None: 2).
    sources_only : bool
        FMU only: no binary (nothing is compiled).

    Examples
    --------
    >>> ExportOptions(format="json").precision
    'double'
    >>> ExportOptions(format="mat", check=True)
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.DataError: --check: compiles C code; it does not apply to --format mat
    """

    format: str = "c"
    dt: float | None = None
    precision: str = "double"
    name: str | None = None
    u_limits: tuple[float, float] | None = None
    check: bool = False
    fmi: int | None = None
    sources_only: bool = False

    def __post_init__(self):
        fmt = self.format
        _choice(fmt, EXPORT_FORMATS, "format")
        _choice(self.precision, PRECISIONS, "precision")
        if self.check and fmt != "c":
            raise DataError(f"compiles C code; it does not apply to --format {fmt}",
                            field="--check")
        if fmt != "fmu" and (self.fmi is not None or self.sources_only):
            raise DataError(f"applies to --format fmu, not {fmt}",
                            field="--fmi" if self.fmi is not None else "--sources-only")
        if self.name is not None:
            check_c_name(self.name)


def export_controller(controller, output_dir=None, options: ExportOptions | None = None, *,
                      command: str | None = None) -> ExportResult:
    """Export a controller as C99, ``.mat``, JSON or an FMU (:func:`atbmw_tool.export` on options).

    Parameters
    ----------
    controller : UieLqgController, PidController, StateSpaceModel, str or Path
        The controller, or its spec file; for an FMU also an LTI plant (or its spec).
    output_dir : str or Path, optional
        Directory to write into (created if missing; its parent must exist). Nothing is
        written without it.
    options : ExportOptions, optional
        The format and its settings (C99 in double by default).
    command : str, optional
        Recorded in the header comment.

    Returns
    -------
    ExportResult

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> res = export_controller(PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0),
    ...                         options=ExportOptions(name="pi"))
    >>> sorted(res.files)
    ['pi.c', 'pi.h']
    """
    o = options if options is not None else ExportOptions()
    fmt, name = o.format, o.name
    if o.check:
        _require_cc()
    if output_dir is not None:
        check_output_dir(output_dir)
    if fmt == "fmu":
        from .fmu import fmu_export  # fmpy's headers, the compiler, zip: this format only

        name, files, k, details = fmu_export(controller, fmi=o.fmi, dt=o.dt,
                                             precision=o.precision, name=name,
                                             u_limits=o.u_limits, sources_only=o.sources_only)
        paths = _write(files, Path(output_dir)) if output_dir is not None else []
        return ExportResult(name=name, files=files, paths=paths, realization=k, fmu=details)
    ctrl, path = _load_controller(controller)
    name = name or (c_identifier(path.stem) if path else "controller")
    try:
        k = discrete_controller(ctrl, o.dt, pick_limits(ctrl, o.u_limits).limits,
                                nominal=_spec_nominal(ctrl, path))
    except AtbmwError as exc:
        raise _with_source(exc, path) from None
    info = _info(path, command)
    if fmt == "c":
        h, c = c_sources(k, name, o.precision, info=info, controller=ctrl)
        files = {f"{name}.h": h, f"{name}.c": c}
    elif fmt == "mat":
        files = {f"{name}.mat": mat_variables(k, info)}
    else:
        files = {f"{name}.json": json.dumps(json_document(k, info), indent=2) + "\n"}
    paths = _write(files, Path(output_dir)) if output_dir is not None else []
    report = check_c_export(ctrl, k, files, name, o.precision) if o.check else None
    return ExportResult(name=name, files=files, paths=paths, realization=k, check=report)


def _require_cc():
    from .cbuild import find_cc

    if find_cc() is None:
        raise DataError("--check needs a C compiler (cc, gcc or clang); none found",
                        field="--check", hint="install gcc, or export without --check")


def _test_run(ctrl, k: DiscreteController):
    """(r, y) of a 10 s test: steps and a ramp, closed on the nominal model when there is one
    (else a first-order lag of r stands in for the plant)."""
    n = int(round(10.0 / k.dt)) + 1
    t = np.arange(n) * k.dt
    r = k.y0 + np.where(t < 1, 0.0, 1.0) + np.where(t < 4, 0.0, -2.0) + np.clip(t - 7, 0, 2)
    nominal = getattr(ctrl, "nominal_model", None)
    if nominal is not None:
        from ..simulation.engine import SimulationOptions, simulate

        res = simulate(ctrl, nominal, t, r, options=SimulationOptions(dt=k.dt, u_limits=k.u_limits))
        return res.r, res.y_meas
    from scipy.signal import lfilter

    a = float(np.exp(-k.dt / 0.05))
    return r, lfilter([1 - a], [1, -a], r)


def check_c_export(ctrl, k: DiscreteController, files: dict, name: str, precision: str) -> dict:
    """Compile exported C with the strict flags and compare it with the design over a test run.

    Parameters
    ----------
    ctrl : UieLqgController or PidController
    k : DiscreteController
        What was exported.
    files : dict
        ``NAME.h`` and ``NAME.c`` texts.
    name : str
    precision : {"double", "float"}

    Returns
    -------
    dict
        ``deviation`` (max |u_C - u_design| / max |u_design|), ``limit`` (1e-10 for double,
        5e-3 for float), ``samples``, ``passed``, ``command``.

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> from atbmw_tool.workflows.cbuild import find_cc
    >>> res = export_controller(PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0),
    ...                         options=ExportOptions(name="pi"))
    >>> rep = check_c_export(None, res.realization, res.files, "pi", "double") if find_cc() else None
    >>> rep is None or (rep["passed"], rep["samples"]) == (True, 10001)
    True
    """
    import tempfile

    from .cbuild import FLOAT_FLAGS, STRICT_FLAGS, compile_controller

    r, y = _test_run(ctrl, k)
    u_design = run_controller(k, r, y).u
    with tempfile.TemporaryDirectory(prefix="atbmw_check_") as tmp:
        for fname, text in files.items():
            (Path(tmp) / fname).write_text(text)
        u_c = compile_controller(tmp, name, precision).run(r, y)[0]
    scale = max(float(np.abs(u_design).max()), np.finfo(float).tiny)
    dev = float(np.abs(u_c - u_design).max()) / scale
    limit = 1e-10 if precision == "double" else 5e-3
    flags = list(STRICT_FLAGS) + (list(FLOAT_FLAGS) if precision == "float" else [])
    return {"deviation": dev, "limit": limit, "samples": int(r.size), "passed": dev <= limit,
            "command": "cc " + " ".join(flags)}


def _write(files: dict, out: Path) -> list:
    if out.exists():
        for fname in files:  # e.g. a directory named NAME.c is refused before anything is written
            check_output_path(out / fname)
    out.mkdir(exist_ok=True)
    paths = []
    for fname, content in files.items():
        target = out / fname
        if isinstance(content, dict):
            import scipy.io

            with atomic_path(target) as tmp:
                with open(tmp, "wb") as fh:
                    scipy.io.savemat(fh, content)
        elif isinstance(content, bytes):
            write_bytes_atomic(target, content)
        else:
            write_text_atomic(target, content)
        paths.append(target)
    return paths


# ------------------------------------------------------------------ replay

class _LogColumns(NamedTuple):
    """The columns of a log that a replay reads, checked finite."""

    t: np.ndarray  #: (N,) time in s
    r: np.ndarray  #: (N,) reference
    y: np.ndarray  #: (N,) the measured output
    y_column: str  #: the measured output's column name
    u: np.ndarray | None  #: (N,) the recorded input, or None without a ``u`` column


def _log_columns(log, y_column: str | None) -> _LogColumns:
    """The replayed columns of a log, checked; t in seconds."""
    t, r = log.time_seconds("t")[0], log.column("r")
    if y_column is None:
        y_column = "y_meas" if "y_meas" in log.columns else "y"
    y = log.column(y_column)
    u = log.columns.get("u")
    for key, a in (("t", t), ("r", r), (y_column, y)) + ((("u", u),) if u is not None else ()):
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise DataError(f"column '{key}' has NaN or Inf (first at row {bad[0]})",
                            source=log.source, field=key)
    return _LogColumns(t, r, y, y_column, u)


def _limits_from_log(log):
    opts = (log.metadata or {}).get("options") or {}
    lim = opts.get("u_limits")
    if lim is None:
        return None
    try:
        lo, hi = (float(v) for v in lim)
    except (TypeError, ValueError):
        raise DataError(f"metadata options.u_limits is not two numbers: {lim!r}", source=log.source,
                        field="options.u_limits", hint="give --u-limits LO HI") from None
    from ..options import check_u_limits

    try:
        return check_u_limits((lo, hi), DataError, "options.u_limits")
    except DataError as exc:
        raise exc.with_context(source=log.source) from None


def _start_state(ctrl, lg):
    """The controller's initial state: bumpless at the log's ``y0``/``u0`` (a ``simulate --y0``
    run records them), else zero."""
    opts = (lg.metadata or {}).get("options") or {}
    if opts.get("y0") is None:
        return None
    from ..synthesis.bumpless import bumpless_state

    try:
        return bumpless_state(ctrl, float(opts["y0"]), float(opts["u0"]))
    except (TypeError, ValueError, KeyError):
        raise DataError(f"metadata options.y0/u0 are not two numbers: {opts.get('y0')!r}, "
                        f"{opts.get('u0')!r}", source=lg.source, field="options.y0") from None


def _as_log(log):
    from ..io.logs import Log, read_log

    if isinstance(log, (str, Path)):
        return read_log(log)
    if isinstance(log, Log):
        return log
    if isinstance(log, dict):
        return Log(columns={k: np.asarray(v, dtype=float).ravel() for k, v in log.items()},
                   source="(in-memory log)")
    raise DataError(f"a log is a file, a Log or a dict of columns, got {type(log).__name__}",
                    field="log")


def replay(controller, log, *, y_column: str | None = None, tolerance: float | None = None,
           u_limits: tuple[float, float] | None = None, output=None,
           command: str | None = None) -> ReplayReport:
    """Run a controller over a recorded (t, r, y) log (the API of ``atbmw replay``).

    Parameters
    ----------
    controller : UieLqgController, PidController, str or Path
        The controller, or its spec file; it runs sampled at its own ``dt``.
    log : str, Path, Log or dict
        Columns ``t``, ``r``, the measured output and optionally ``u``. Its sample time
        must equal the controller's dt.
    y_column : str, optional
        The measured output; ``y_meas`` if present, else ``y``.
    tolerance : float, optional
        Largest accepted ``max |u_replay - u_log|`` in input units; default
        ``1e-9 * max(1, max |u_log|)``, or ``5e-3 * max(1, max |u_log|)`` when the log records
        float precision (metadata ``precision: float``, or a float32 ``u`` column).
    u_limits : (lo, hi), optional
        Saturation; by default the one a ``simulate`` log records in its metadata, else the
        one the controller spec records (a choice that differs from the spec's is warned
        about in one line). A log of ``simulate --y0`` starts the controller bumplessly at
        the ``y0``, ``u0`` it records.
    output : str or Path, optional
        Parquet log of the replay to write.
    command : str, optional
        The command line recorded in the replay log's provenance (with ``output``).

    Returns
    -------
    ReplayReport

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.synthesis import PidController
    >>> t = np.arange(5) * 1e-3
    >>> rep = replay(PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0),
    ...              {"t": t, "r": np.ones(5), "y": np.zeros(5), "u": np.full(5, 2.0)})
    >>> rep.passed, round(rep.max_deviation, 6)
    (False, 0.004)
    """
    ctrl, path = _load_controller(controller)
    if output is not None:
        from ..io.logs import check_log_path

        check_output_path(output)
        check_log_path(output)  # .parquet or .csv, refused before any work otherwise
    lg = _as_log(log)
    cols = _log_columns(lg, y_column)
    t, r, y, y_col, u_log = cols
    _check_units(ctrl, lg, y_col, u_log is not None)
    picked = pick_limits(ctrl, u_limits, fallback=_limits_from_log(lg))
    u_limits, source = picked.limits, picked.source
    try:
        k = discrete_controller(ctrl, None, u_limits)
    except AtbmwError as exc:
        raise _with_source(exc, path) from None
    _check_sample_time(t, k.dt, lg.source)
    if ((lg.metadata or {}).get("options") or {}).get("mode") == "continuous":
        import warnings

        warnings.warn(f"{lg.source}: the log simulated the continuous-time controller (--mode "
                      "continuous); the sampled controller replayed here differs from it by design",
                      AtbmwWarning, stacklevel=2)
    res = run_controller(k, r, y, _start_state(ctrl, lg))
    dev = t_dev = tol = cause = None
    passed = True
    precision = _recorded_precision(lg)
    if u_log is not None:
        res = compare_inputs(res, u_log)
        dev, t_dev = res.max_deviation, float(t[res.index_max_deviation])
        scale = max(1.0, float(np.abs(u_log).max()))
        tol = float(tolerance) if tolerance is not None else REPLAY_TOLERANCE[precision] * scale
        passed = dev <= tol
        if not passed:
            cause = _likely_cause(dev, scale, precision, u_limits, u_log)
    if output is not None:
        _write_replay(output, lg, cols, res, path=path, command=command)
    return ReplayReport(result=res, t=t, max_deviation=dev, t_max_deviation=t_dev, tolerance=tol,
                        passed=passed, y_column=y_col, u_limits=u_limits, u_limits_source=source,
                        output=Path(output) if output is not None else None, precision=precision,
                        likely_cause=cause)


def _recorded_precision(lg) -> str:
    """``"float"`` when the log says it comes from float arithmetic (metadata ``precision``, or
    a float32 ``u`` column in a Parquet log), else ``"double"``."""
    said = (lg.metadata or {}).get("precision")
    if isinstance(said, str) and said.lower() in ("float", "float32", "single"):
        return "float"
    src = Path(lg.source) if lg.source else None
    if src is not None and src.suffix.lower() == ".parquet" and src.is_file():
        import pyarrow as pa
        import pyarrow.parquet as pq

        from ..io.logs import split_unit

        for f in pq.read_schema(src):
            if split_unit(f.name)[0] == "u" and pa.types.is_float32(f.type):
                return "float"
    return "double"


def _likely_cause(dev: float, scale: float, precision: str, u_limits, u_log) -> str:
    """What most likely explains a replay that exceeds its tolerance, in one clause."""
    rel = dev / scale
    if precision == "double" and rel <= REPLAY_TOLERANCE["float"]:
        return (f"a deviation of {rel:.2g} x max|u| is the size of float arithmetic: if the log "
                "comes from the float C code (export --precision float), record 'precision: float' "
                f"in its metadata or give --tolerance {REPLAY_TOLERANCE['float'] * scale:.3g}")
    peak = float(np.abs(u_log).max())
    if u_limits is None and peak > 0 and np.mean(np.abs(u_log) >= peak * (1 - 1e-9)) > 0.01:
        return (f"u_log stays at |u| = {peak:.4g} on {100 * np.mean(np.abs(u_log) >= peak * (1 - 1e-9)):.0f} "
                "% of the samples, as a saturated actuator does: give its --u-limits")
    return ("the log was not produced by this controller (another spec, dt or measured column), "
            "or with other limits")


def _check_units(ctrl, lg, y_col, has_u):
    """The log's units (where it records them) must be the controller's nominal model's."""
    nominal = getattr(ctrl, "nominal_model", None)
    if nominal is None:
        return
    want = {"r": nominal.output.unit, y_col: nominal.output.unit}
    if has_u:
        want["u"] = nominal.input.unit
    for col, unit in want.items():
        have = lg.unit(col)
        if have and have != unit:
            raise DataError(f"column '{col}' has unit '{have}', the controller's nominal model "
                            f"'{unit}'", source=lg.source, field=col,
                            hint=f"convert the log to {unit}")


def _check_sample_time(t, dt, source):
    from ..timegrid import uniform_dt

    dt_log = uniform_dt(t, source=source)
    if abs(dt_log - dt) > DT_MATCH_TOL * dt:
        raise DataError(f"sample time {dt_log:.9g} s differs from the controller's dt {dt:.9g} s",
                        source=source, field="t",
                        hint="record the log at the controller's sample time, or re-export the "
                             "controller at the log's")


def _write_replay(output, lg, cols: _LogColumns, res: ReplayResult, *, path, command):
    """The replay's Parquet/CSV log: the log's columns, the replayed signals, the errors."""
    from ..io.convert import provenance
    from ..io.logs import write_log

    t, r, y, y_col, u_log = cols
    data = {"t": t, "r": r, "y": y, "u": res.u, "u_c": res.u_c, "d_e_hat": res.d_e_hat}
    u_unit = lg.unit("u") or ""
    units = {"t": "s", "r": lg.unit("r") or "", "y": lg.unit(y_col) or "", "u": u_unit,
             "u_c": u_unit, "d_e_hat": u_unit}
    if u_log is not None:
        data.update({"u_log": u_log, "u_error": res.u - u_log})
        units.update({"u_log": u_unit, "u_error": u_unit})
    inputs = ([path] if path else []) + ([lg.source] if lg.source and Path(lg.source).is_file() else [])
    meta = {"kind": "replay", "y_column": y_col, "max_deviation": res.max_deviation,
            "provenance": provenance(inputs, command)}
    write_log(output, data, units={k: v for k, v in units.items() if v}, metadata=meta)

