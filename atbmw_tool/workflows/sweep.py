"""``atbmw sweep``: a controller on a sampled population of plants, chunk by chunk on Dask.

Layout of the output directory::

    DIR/sweep.json                the manifest: everything that determines the rows
    DIR/runs/part-<chunk>.parquet one row per plant, written by the worker, atomically
    DIR/summary.json, summary.md  n, failures, yields, quantiles, worst cases, the bound
    DIR/worker.log                the Dask workers' WARNING-and-above records (never the terminal)

A part file exists only when complete (temporary file, then rename), so an interrupted
sweep resumes from the parts present (``resume=True``); the manifest must match.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import AtbmwWarning, DataError
from ..io.atomic import check_output_dir, write_text_atomic
from ..io.sweep_parts import part_path as _part_path, read_rows, write_part
from ..options import SweepOptions
from ..models import html_repr, short_repr

__all__ = ["SweepJob", "SweepResult", "run_chunk", "sweep_file", "read_rows", "NOISE_GROUP",
           "DEFAULT_CHUNK"]

#: With sensor noise, plants are simulated in aligned groups of this many, each group's noise
#: seeded from ``SeedSequence([seed, 1, group])``; chunks are then multiples of it.
NOISE_GROUP = 16
DEFAULT_CHUNK = 1000
#: Margins are evaluated in id-aligned groups of this many plants (bit-identical rows).
MARGIN_GROUP = 64
_MANIFEST = "sweep.json"
#: The Dask workers' log in the sweep directory: WARNING and above, never the terminal.
WORKER_LOG = "worker.log"


@dataclass(frozen=True, eq=False)
class SweepJob:
    """Everything a worker needs to run a chunk (scattered once to every worker)."""

    controller: object
    plan: object
    t: np.ndarray
    r: np.ndarray
    d: np.ndarray
    y_nominal: np.ndarray
    dt: float
    u_limits: tuple | None
    quantization: float | None
    noise_std: float
    seed: int
    margins: bool
    runs_dir: str
    n: int = 0
    meta: dict = field(default_factory=dict)
    #: The controller's nominal model P_n (a PID's comes from its spec), for the small-gain gap.
    nominal_model: object = None
    progress_topic: str | None = None  # the driver's progress events (chunk_reporter)


@dataclass(frozen=True)
class SweepResult:
    """What a sweep wrote and its summary."""

    directory: Path
    summary: dict
    n_chunks: int
    chunks_run: int
    seconds: float
    plants_per_second: float

    def _summary(self) -> dict:
        s = self.summary if isinstance(self.summary, dict) else {}
        d = {"kind": "sweep", "directory": str(self.directory),
             "plants": str(s.get("n", "?")), "failures": str(s.get("failures", "?"))}
        d["speed"] = f"{self.plants_per_second:.4g} plants/s ({self.seconds:.3g} s)"
        return d

    __repr__ = short_repr
    _repr_html_ = html_repr


def _simulate_groups(job: SweepJob, plants, ids, report=None):
    """simulate_batch over the chunk, in aligned noise groups when there is noise."""
    from ..simulation.engine import SimulationOptions, simulate_batch

    kw = dict(disturbance=job.d, reference_output=job.y_nominal)
    if job.noise_std <= 0:
        groups = [np.arange(len(plants))]
    else:
        g = ids // NOISE_GROUP
        groups = [np.flatnonzero(g == v) for v in np.unique(g)]
    cols = {k: np.empty(len(plants)) for k in ("nrte", "rms_error", "max_error", "iae",
                                                "max_abs_u", "saturated_fraction")}
    bounded = np.empty(len(plants), dtype=bool)
    wound_up = np.zeros(len(plants), dtype=bool)
    for g0, grp in zip(np.cumsum([0] + [len(g) for g in groups]), groups):
        sub, prog = [plants[i] for i in grp], None
        if report is not None:  # plants done so far: the group's share of the samples run
            prog = lambda c1, N, g0=g0, k=len(grp): report(g0 + k * c1 / N)  # noqa: E731
        seed = None
        if job.noise_std > 0:
            ss = np.random.SeedSequence([job.seed, 1, int(ids[grp[0]] // NOISE_GROUP)])
            seed = int(ss.generate_state(1)[0])
        opts = SimulationOptions(seed=seed, dt=job.dt, u_limits=job.u_limits,
                                 quantization=job.quantization, noise_std=job.noise_std)
        res = simulate_batch(job.controller, sub, job.t, job.r, options=opts, progress=prog, **kw)
        for k in cols:
            cols[k][grp] = getattr(res, k)
        bounded[grp] = res.stable
        wound_up[grp] = res.wound_up
    cols["wound_up"] = wound_up
    return cols, bounded


def run_chunk(job: SweepJob, chunk: int, start: int, stop: int) -> dict:
    """Run plants ``start..stop-1`` and write ``runs/part-<chunk>.parquet`` atomically.

    Parameters
    ----------
    job : SweepJob
    chunk : int
        Chunk id (names the part file).
    start, stop : int
        Plant ids ``[start, stop)``.

    Returns
    -------
    dict
        ``chunk``, ``n``, ``seconds``, ``margins_seconds``, ``path``.

    Examples
    --------
    >>> run_chunk  # doctest: +ELLIPSIS
    <function run_chunk at ...>
    """
    from ..sweeps.engine import chunk_reporter
    from ..sweeps.loops import closed_loop_radius
    from ..sweeps.sampling import sample_plants

    t0, c0 = time.perf_counter(), time.process_time()
    ids = np.arange(start, stop, dtype=np.int64)
    plants, values = sample_plants(job.plan, ids)
    radius = closed_loop_radius(job.controller, plants, job.dt)
    report = chunk_reporter(job.progress_topic, chunk)
    metrics, bounded = _simulate_groups(job, plants, ids, report)
    cols: dict = {"id": ids}
    for j, c in enumerate(job.plan.columns):
        cols[c] = values[:, j]
    cols.update(stable=(radius < 1.0) & bounded, max_pole_radius=radius, bounded=bounded)
    cols.update(metrics)
    t_m = 0.0
    if job.margins:
        t1 = time.perf_counter()
        cols.update(_aligned_margins(job, plants, start, stop))
        t_m = time.perf_counter() - t1
    path = _part_path(job.runs_dir, chunk)
    write_part(path, cols, job.meta)
    return {"chunk": int(chunk), "n": int(ids.size), "seconds": time.perf_counter() - t0,
            "cpu_seconds": time.process_time() - c0, "margins_seconds": t_m, "path": str(path)}


def _aligned_margins(job: SweepJob, plants, start: int, stop: int) -> dict:
    """The sampled loops' margins (as ``atbmw check``) in id-aligned groups of MARGIN_GROUP plants.

    A vectorized evaluation may round the last bit differently with the batch's size and
    contents; evaluating always the same groups (sampling the few plants of a group that
    fall outside this chunk) keeps every row bit-identical for any chunking.
    """
    from ..sweeps.loops import MARGIN_COLUMNS, batch_margins
    from ..sweeps.sampling import sample_plants

    g0 = start // MARGIN_GROUP * MARGIN_GROUP
    g1 = min(job.n, -(-stop // MARGIN_GROUP) * MARGIN_GROUP)
    before, _ = sample_plants(job.plan, np.arange(g0, start)) if g0 < start else ([], None)
    after, _ = sample_plants(job.plan, np.arange(stop, g1)) if stop < g1 else ([], None)
    every = list(before) + list(plants) + list(after)
    out = {k: np.empty(len(every)) for k in MARGIN_COLUMNS}
    for a in range(0, len(every), MARGIN_GROUP):
        m = batch_margins(job.controller, job.nominal_model, every[a:a + MARGIN_GROUP], dt=job.dt)
        for k in out:
            out[k][a:a + MARGIN_GROUP] = getattr(m, k)
    keep = slice(start - g0, start - g0 + len(plants))
    return {k: v[keep] for k, v in out.items()}


# ------------------------------------------------------------------ the driver

def _load_plants(path: Path, nominal) -> tuple:
    """``--plants FILE_OR_DIR``: one model spec, or every ``*.yaml`` of a directory (sorted)."""
    from ..io.convert import load

    p = Path(path)
    files = sorted(p.glob("*.yaml")) + sorted(p.glob("*.yml")) if p.is_dir() else [p]
    if not files:
        raise DataError("no model specs (*.yaml) in the directory", source=str(p), field="--plants")
    plants = []
    for f in files:
        m = load(f, expect=("state_space",))
        if m.n_states != nominal.n_states:
            raise DataError(f"{m.n_states} states, the --plant model {nominal.n_states}",
                            source=str(f), field="A", hint="all plants of a sweep need the same order")
        if (m.input.unit, m.output.unit) != (nominal.input.unit, nominal.output.unit):
            raise DataError(f"units ({m.input.unit}, {m.output.unit}) differ from the --plant "
                            f"model's ({nominal.input.unit}, {nominal.output.unit})", source=str(f),
                            field="input.unit")
        plants.append(m)
    return tuple(plants), [str(f) for f in files]


def _covariance_entries(block: dict, model, source: str) -> tuple:
    """(entries, mean, covariance) of the identified model parameters from the block."""
    cov = block.get("covariance")
    if cov is None:
        raise DataError("the identification block stores only standard deviations, not the full "
                        "parameter covariance that --from-identification samples from",
                        source=source, field="identification.covariance",
                        hint="re-identify the model with this atbmw version, or use --perturb")
    try:
        if isinstance(cov, dict) and ("matrix" in cov or "values" in cov):
            names = [str(n) for n in (cov.get("parameters") or cov.get("names") or [])]
            raw = cov.get("matrix", cov.get("values"))
            matrix = np.array([[np.nan if v is None else float(v) for v in row] for row in raw])
        elif isinstance(cov, dict):
            names = list(cov)
            matrix = np.array([[float(cov[a].get(b, 0.0)) for b in names] for a in names])
        else:
            raise TypeError
    except (TypeError, ValueError, AttributeError):
        raise DataError("unreadable covariance: expected {parameters: [...], matrix: [[...]]}",
                        source=source, field="identification.covariance") from None
    if matrix.shape != (len(names), len(names)) or not np.isfinite(matrix).all():
        raise DataError(f"covariance is {matrix.shape} for {len(names)} parameters or not finite",
                        source=source, field="identification.covariance")
    structure = block.get("structure", "companion")
    params = block.get("parameters") or {}
    entries, keep = [], []
    for k, name in enumerate(names):
        if name not in params:
            continue  # innovations gain, initial state: not part of the plant
        entry = _structure_entry(structure, name, model.n_states)
        if entry is None:
            continue
        keep.append(k)
        entries.append((name,) + entry)
    if not entries:
        raise DataError("the covariance names none of the model's parameters", source=source,
                        field="identification.covariance")
    idx = np.array(keep)
    mean = np.array([e[4] * getattr(model, e[1])[e[2], e[3]] for e in entries])
    return tuple(entries), mean, matrix[np.ix_(idx, idx)]


def _structure_entry(structure: str, name: str, n: int):
    """(matrix, row, col, sign) of an identified parameter: A = sign * theta at that entry."""
    if structure == "companion":
        return {"a21": ("A", 1, 0, 1.0), "a22": ("A", 1, 1, 1.0), "b1": ("B", 0, 0, 1.0),
                "b2": ("B", 1, 0, 1.0)}.get(name)
    if structure == "free" and len(name) > 1 and name[0] in "ab" and name[1:].isdigit():
        i = int(name[1:]) - 1
        if 0 <= i < n:
            return ("A", i, 0, -1.0) if name[0] == "a" else ("B", i, 0, 1.0)
    return None


def _build_plan(plant_path, nominal, o: SweepOptions):
    """The sampling plan of the population ``o`` names, and what it read (``{"plants": files}``)."""
    from ..io.option_text import parse_perturbation, parse_range
    from ..io.yamlio import read_yaml
    from ..sweeps.sampling import SamplingPlan

    perturb, from_identification, sigma_limit = o.perturb, o.from_identification, o.sigma_limit
    extra_lag, delay, plants = o.extra_lag, o.delay, o.plants
    given = [bool(perturb), bool(from_identification), plants is not None]
    if sum(given) != 1:
        raise DataError("give exactly one of --perturb, --from-identification or --plants",
                        field="--perturb")
    lag = parse_range(extra_lag, "--extra-lag") if extra_lag else None
    dly = parse_range(delay, "--delay") if delay else None
    kw = dict(extra_lag=lag, delay=dly, seed=o.seed, distribution=o.distribution)
    info: dict = {}
    try:
        if perturb:
            perts = tuple(parse_perturbation(p, nominal) for p in perturb)
            names = [p.column for p in perts]
            if len(set(names)) != len(names):
                raise DataError("the same entry is perturbed twice", field="--perturb")
            return SamplingPlan(nominal, perturbations=perts, **kw), info
        if from_identification:
            if not (math.isfinite(sigma_limit) and sigma_limit > 0):
                raise DataError(f"--sigma-limit must be positive, got {sigma_limit:g}",
                                field="--sigma-limit")
            block = read_yaml(plant_path).get("identification")
            if not block:
                raise DataError("the model has no identification block", field="identification",
                                hint="--from-identification needs a model written by `atbmw identify`")
            entries, mean, cov = _covariance_entries(block, nominal, str(plant_path))
            return SamplingPlan(nominal, covariance_entries=entries, mean=mean, covariance=cov,
                                sigma_limit=float(sigma_limit), **kw), info
    except DataError as exc:
        raise exc.with_context(source=str(plant_path) if from_identification else None) from None
    given_plants, files = _load_plants(plants, nominal)
    info["plants"] = files
    return SamplingPlan(nominal, plants=given_plants, **kw), info


def _check_counts(n, chunk, noise_std, n_given):
    if n_given is not None:
        if n is None:
            n = n_given
        elif n != n_given:
            raise DataError(f"--n {n} differs from the {n_given} plants given", field="--n",
                            hint="drop --n with --plants")
    if n is None:
        raise DataError("give the number of plants with --n", field="--n")
    if isinstance(n, bool) or int(n) != n or int(n) <= 0:
        raise DataError(f"--n must be a positive number of plants, got {n}", field="--n")
    chunk = DEFAULT_CHUNK if chunk is None else chunk
    if isinstance(chunk, bool) or int(chunk) != chunk or int(chunk) <= 0:
        raise DataError(f"--chunk must be a positive number of plants, got {chunk}", field="--chunk")
    chunk = int(chunk)
    if noise_std > 0 and chunk % NOISE_GROUP:
        rounded = -(-chunk // NOISE_GROUP) * NOISE_GROUP
        warnings.warn(f"--chunk {chunk} rounded up to {rounded}: with sensor noise, chunks are "
                      f"multiples of {NOISE_GROUP} plants (noise seeded per group)", AtbmwWarning,
                      stacklevel=3)
        chunk = rounded
    return int(n), chunk


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()


def _prepare_dir(out: Path, key: dict, resume: bool) -> dict | None:
    """Check ``out`` before any work; the stored manifest when resuming."""
    check_output_dir(out, "sweep output")
    manifest = out / _MANIFEST
    if manifest.exists():
        if not resume:
            raise DataError("the directory holds another sweep (sweep.json)", source=str(out),
                            hint="pass --resume to continue it, or choose another -o directory")
        try:
            stored = json.loads(manifest.read_text())
        except (OSError, ValueError):
            raise DataError("unreadable sweep.json", source=str(manifest)) from None
        differ = [k for k in sorted(set(key) | set(stored.get("key", {})))
                  if stored.get("key", {}).get(k) != key.get(k)]
        if differ:
            raise DataError(f"--resume: this sweep differs from the one in the directory in "
                            f"{', '.join(differ)}", source=str(manifest),
                            hint="rerun with the same options, or choose another -o directory")
        return stored
    if resume:
        raise DataError("--resume: the directory holds no sweep to continue", source=str(out),
                        hint="drop --resume to start one")
    if out.exists() and any(p.name != WORKER_LOG for p in out.iterdir()):
        raise DataError("the directory is not empty and holds no sweep", source=str(out),
                        hint="choose a new or empty -o directory")
    return None


@contextlib.contextmanager
def _worker_log(out: Path):
    """``DIR/worker.log``; DIR, made here if missing, goes again when no sweep started in it."""
    made = not out.exists()
    out.mkdir(exist_ok=True)
    log = out / WORKER_LOG
    try:
        yield log
    except BaseException:
        if made and not (out / _MANIFEST).exists():
            with contextlib.suppress(OSError):
                log.unlink(missing_ok=True)
                out.rmdir()
        raise


def _clean_temporaries(runs: Path) -> None:
    for tmp in runs.glob(".part-*.tmp"):
        try:
            tmp.unlink()
        except OSError:
            pass


def _load_pair(controller_path, plant_path):
    """The controller, the LTI nominal plant and the controller's nominal model (for NRTE).

    A UIE-LQG carries its nominal model; a PID spec records it (``tune-pid`` and
    ``design --kind pid`` write ``nominal_model:``) and, without one, the nominal run is on
    the ``--plant`` model, as the warning says.
    """
    from ..io.convert import load, load_spec, model_from_spec
    from ..models import require_siso_continuous
    from .simulate import check_controller_units

    ctrl = load(controller_path, expect=("uie_lqg", "lqg", "pid"))
    nominal = load(plant_path, expect=("state_space",))
    try:
        require_siso_continuous(nominal, "a sweep", error=DataError, strictly_proper=True)
    except DataError as exc:
        raise exc.with_context(source=str(plant_path)) from None
    check_controller_units(controller_path, plant_path, nominal)
    own = getattr(ctrl, "nominal_model", None)
    if own is None:
        recorded = getattr(load_spec(controller_path)[1], "nominal_model", None)
        own = model_from_spec(recorded) if recorded is not None else None
    if own is None:
        warnings.warn(f"{controller_path} records no nominal model: the nominal run (NRTE's "
                      f"reference) and the small-gain gap use the --plant model {plant_path}",
                      AtbmwWarning, stacklevel=3)
        own = nominal
    return ctrl, nominal, own


def _sweep_key(controller_path, plant_path, o: SweepOptions, plan_info, nom_run) -> dict:
    """Everything that shapes the rows (a resume must match it); recorded in sweep.json.
    ``o`` is resolved: its dt, limits, n and chunk are the run's."""
    from ..io.convert import sha256_file

    return {"version": 1, "controller_sha256": sha256_file(controller_path),
            "plant_sha256": sha256_file(plant_path), "perturb": list(o.perturb or []),
            "distribution": o.distribution, "from_identification": bool(o.from_identification),
            "sigma_limit": float(o.sigma_limit) if o.from_identification else None,
            "plants": [sha256_file(f) for f in plan_info.get("plants", [])],
            "extra_lag": o.extra_lag, "delay": o.delay, "n": o.n, "chunk": o.chunk,
            "signals_sha256": _digest(nom_run.t, nom_run.r, nom_run.d), "dt": float(o.dt),
            "u_limits": list(o.u_limits) if o.u_limits else None,
            "quantization": o.quantization, "noise_std": o.noise_std, "seed": o.seed,
            "margins": bool(o.margins)}


def sweep_file(controller_path, plant_path, output, options: SweepOptions, *, progress=None,
               command: str | None = None) -> SweepResult:
    """Run a sweep and write ``DIR/runs/part-*.parquet``, ``summary.json`` and ``summary.md``.

    Paths in (``controller_path``, ``plant_path``: the nominal model), ``output`` the sweep
    directory, ``options`` the command's options (:class:`~atbmw_tool.options.SweepOptions`;
    :func:`atbmw_tool.api.sweep` describes them), ``progress(done, total, elapsed)`` and the
    command line for the manifest; the result out.
    """
    from ..options import SimulationOptions
    from ..simulation.engine import simulate
    from ..sweeps.engine import ChunkRun, dask_client, run_chunks
    from ..io.option_text import parse_spec
    from .export_spec import pick_limits
    from .simulate import _disturbance_arg, _reference

    o = options
    opts = SimulationOptions(u_limits=o.u_limits, quantization=o.quantization,
                             noise_std=o.noise_std, seed=o.seed)
    if opts.seed is None:
        raise DataError("give the sweep's seed with --seed K", field="--seed")
    spec_list = [parse_spec(s) for s in o.specs or ()]
    out = Path(output)
    check_output_dir(out, "sweep output")
    ctrl, nominal, ctrl_nominal = _load_pair(controller_path, plant_path)
    opts = replace(opts, u_limits=pick_limits(ctrl, opts.u_limits).limits)  # the spec's unless overridden
    # as `simulate`: the controller's sample time by default (1 ms for older specs)
    dt = float(ctrl.dt) if o.dt is None else o.dt
    plan, plan_info = _build_plan(plant_path, nominal, replace(o, seed=opts.seed))
    n, chunk = _check_counts(o.n, o.chunk, opts.noise_std,
                             len(plan.plants) if plan.plants else None)
    o = replace(o, dt=dt, n=n, chunk=chunk, u_limits=opts.u_limits, seed=opts.seed)
    t, r, _ = _reference(o.reference, actuator=o.actuator, duration=o.duration, dt=dt,
                         unit=nominal.output.unit)
    dist, _ = _disturbance_arg(o.disturbance, t)
    nom_run = simulate(ctrl, ctrl_nominal, t, r, disturbance=dist, options=SimulationOptions(
        dt=dt, u_limits=opts.u_limits, quantization=opts.quantization))
    alpha_I = float(np.sqrt(np.mean((nom_run.y - nom_run.r) ** 2)))
    if not (np.isfinite(alpha_I) and alpha_I > 0):
        raise DataError(f"the nominal run's tracking error alpha_I is {alpha_I:g}, so NRTE (relative "
                        "to it) is undefined", field="--reference",
                        hint="use a reference that moves within --duration")
    key = _sweep_key(controller_path, plant_path, o, plan_info, nom_run)
    _prepare_dir(out, key, o.resume)
    chunks = [(c, a, min(n, a + chunk)) for c, a in enumerate(range(0, n, chunk))]
    name = f"sweep-{hashlib.sha256(json.dumps(key).encode()).hexdigest()[:10]}-{time.time_ns()}"
    meta = {"controller": str(controller_path), "plant": str(plant_path), "reference": o.reference,
            "columns": list(plan.columns), "seed": opts.seed}
    job = SweepJob(controller=ctrl, plan=plan, t=nom_run.t, r=nom_run.r, d=nom_run.d,
                   y_nominal=nom_run.y, dt=float(dt), u_limits=opts.u_limits,
                   quantization=opts.quantization, noise_std=opts.noise_std, seed=opts.seed,
                   margins=bool(o.margins), runs_dir=str((out / "runs").resolve()), n=n, meta=meta,
                   nominal_model=ctrl_nominal, progress_topic=f"{name}-progress")
    t0 = time.perf_counter()
    with _worker_log(out) as log, dask_client(workers=o.workers, scheduler=o.scheduler,
                                               log_path=log) as client:
        runs = out / "runs"
        runs.mkdir(parents=True, exist_ok=True)
        manifest = {"kind": "sweep", "key": key, "command": command, "columns": list(plan.columns),
                    "reference": o.reference, "actuator": o.actuator, "duration": o.duration,
                    "disturbance": o.disturbance, "controller": str(controller_path),
                    "plant": str(plant_path), "n_chunks": len(chunks), **plan_info}
        if not (out / _MANIFEST).exists():
            write_text_atomic(out / _MANIFEST, json.dumps(manifest, indent=2))
        todo = [c for c in chunks if not _part_path(runs, c[0]).exists()]
        try:
            records = run_chunks(client, run_chunk, job, todo, progress=progress,
                                 run=ChunkRun(name=name, log_path=log,
                                              progress_topic=job.progress_topic))
        finally:
            _clean_temporaries(runs)
    seconds = time.perf_counter() - t0
    summary = write_summary(out, spec_list, plan.columns, n=n, records=records, seconds=seconds,
                            units=(nominal.input.unit, nominal.output.unit))
    done = sum(r["n"] for r in records)
    return SweepResult(directory=out, summary=summary, n_chunks=len(chunks), chunks_run=len(todo),
                       seconds=seconds, plants_per_second=done / seconds if seconds > 0 else 0.0)


def write_summary(out: Path, specs, param_columns, *, n: int, records=(), seconds=None,
                  units=("", "")) -> dict:
    """Read every part, check each plant is there exactly once, write summary.json/.md."""
    from ..sweeps.summary import summarize

    cols = read_rows(out)
    ids = cols["id"]
    if ids.size != n or not np.array_equal(ids, np.arange(n)):
        dup = int(ids.size - np.unique(ids).size)
        raise DataError(f"the parts hold {ids.size} rows ({dup} duplicated) for {n} plants",
                        source=str(out / "runs"), hint="rerun with --resume")
    summary = summarize(cols, specs, param_columns)
    summary["specs"] = [s.text for s in specs]
    summary["units"] = {"input": units[0], "output": units[1], "nrte": "%"}
    if records:
        margins_s = sum(r.get("margins_seconds", 0.0) for r in records)
        done = sum(r["n"] for r in records)
        summary["timing"] = {"seconds": seconds, "plants_run": done,
                             "task_seconds": sum(r["seconds"] for r in records),
                             "task_cpu_seconds": sum(r.get("cpu_seconds", 0.0) for r in records),
                             "margins_seconds_per_plant": margins_s / done if done else None}
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=2, allow_nan=False,
                                                       default=_json_default))
    write_text_atomic(out / "summary.md", summary_markdown(summary))
    return summary


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(type(x).__name__)


def _fmt(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def summary_markdown(s: dict) -> str:
    """The summary as Markdown: counts, yields, the bound, quantiles and worst cases."""
    lines = ["# Sweep summary", "",
             f"- plants: {s['n']}, failures: {s['failures']} (unstable: {s['unstable']})"
             + (f", wound up: {s['wound_up']}" if s.get("wound_up") is not None else ""),
             f"- overall yield: {100 * s['overall_yield']:.2f} %",
             f"- failure probability <= {100 * s['failure_probability_upper']:.3g} % "
             f"(one-sided Clopper-Pearson, {100 * s['confidence']:.0f} %)", ""]
    if s["yield"]:
        lines += ["| spec | yield [%] |", "|---|---|"]
        lines += [f"| `{k}` | {100 * v:.2f} |" for k, v in s["yield"].items()] + [""]
    lines += ["| metric | p5 | p50 | p95 | p99 | worst | worst id |", "|---|---|---|---|---|---|---|"]
    for m, q in s["quantiles"].items():
        w = s["worst"].get(m) or {}
        lines.append(f"| {m} | " + " | ".join(_fmt(q.get(f"p{p}")) for p in (5, 50, 95, 99))
                     + f" | {_fmt(w.get('value'))} | {_fmt(w.get('id'))} |")
    worst = s["worst"].get("nrte")
    if worst and worst["parameters"]:
        lines += ["", f"Worst NRTE (plant {worst['id']}): " + ", ".join(
            f"{k} = {v:.6g}" for k, v in worst["parameters"].items())]
    return "\n".join(lines) + "\n"
