"""``atbmw wing sweep``: the coupling study of a wing on the Dask sweep engine (path in, dir out).

Controller sets (each: one controller spec per active strut) run on the wing as the coupling
factor ``alpha`` goes from 0 to ``alpha_max`` and the passive stiffnesses scatter by +- P %
(:mod:`atbmw_tool.wing.study`). The draws are chunked over the workers
(:func:`atbmw_tool.sweeps.engine.run_chunks`); each chunk writes ``DIR/parts/part-K.parquet``
atomically, so a rerun chunk overwrites the same file. The result is
``DIR/coupling.parquet`` (one row per set, alpha, draw and strut), ``DIR/summary.json`` and
``DIR/summary.md``: per set and alpha, the worst strut's NRTE (nominal draw, median and 95th
percentile over the draws), the fraction of draws that pass the gate on every strut, the
unstable and wound-up draws, and the first alpha at which the set fails its gate or goes
unstable.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import stop
from ..errors import DataError
from ..io.atomic import check_output_dir, write_text_atomic

__all__ = ["WingSweepOptions", "load_sets", "wing_sweep_file", "run_study_chunk", "study_summary",
           "summary_markdown"]

#: Per-strut metrics a gate may name.
GATE_METRICS = ("nrte", "rms_error", "max_abs_u", "saturated_fraction")
#: Most draws per chunk (a task of the Dask engine); fewer, so that every worker gets about
#: four chunks, when the draws are few.
CHUNK_DRAWS = 25


@dataclass(frozen=True)
class WingSweepOptions:
    """The options of ``atbmw wing sweep``.

    Attributes
    ----------
    alpha_max : float
        The largest coupling factor (> 0).
    alphas : int
        Grid points from 0 to ``alpha_max`` (>= 2).
    percent : float
        Scatter of every passive member's and skin spring's stiffness, +- percent (0 <= P < 100).
    draws : int
        Random draws of the stiffnesses besides the drawn wing itself (draw 0).
    seed : int
        Draw ``i`` comes from ``SeedSequence([seed, i])``.
    duration : float or None
        Run length in s (None: the references' own).
    gate : str
        ``METRIC OP NUMBER`` on every strut, as ``sweep --spec`` (``nrte<=6``).
    bound : bool
        Also run the centralized MIMO LQI + Kalman bound on every draw and alpha.
    workers, scheduler : optional
        The embedded cluster's worker processes (1: the draws run in this process, without a
        cluster), or a running scheduler's address.

    Examples
    --------
    >>> WingSweepOptions(alpha_max=4.0, alphas=9).alphas
    9
    """

    alpha_max: float = 4.0
    alphas: int = 9
    percent: float = 0.0
    draws: int = 0
    seed: int = 0
    duration: float | None = None
    gate: str = "nrte<=6"
    bound: bool = True
    workers: int | None = None
    scheduler: str | None = None

    def __post_init__(self):
        checks = (("--alpha-max", math.isfinite(self.alpha_max) and self.alpha_max > 0, "> 0"),
                  ("--alphas", int(self.alphas) >= 2, "at least 2 (0 and alpha_max)"),
                  ("--perturb", 0 <= self.percent < 100, "in [0, 100) percent"),
                  ("--draws", int(self.draws) >= 0, ">= 0"),
                  ("--seed", int(self.seed) >= 0, ">= 0"))
        for field, good, what in checks:
            if not good:
                raise DataError(f"must be {what}", field=field)


def _gate(text: str):
    from ..io.option_text import parse_spec

    spec = parse_spec(text)
    if spec.metric not in GATE_METRICS:
        raise DataError(f"the coupling study gates each strut's {', '.join(GATE_METRICS)}, not "
                        f"{spec.metric!r}", field="--spec", hint="e.g. --spec 'nrte<=6'")
    return spec


def load_sets(wing, wing_path, sets: dict) -> dict:
    """``{label: controllers in strut order}`` from ``{label: DIR or PATTERN}``: a directory
    holding ``NAME.yaml`` for every strut, or a path with ``{name}`` in it."""
    from .wing import load_wing_controllers

    out = {}
    for label, where in sets.items():
        if "{name}" in where:
            paths = {n: Path(where.replace("{name}", n)) for n in wing.struts}
        elif Path(where).is_dir():
            paths = {n: Path(where) / f"{n}.yaml" for n in wing.struts}
        else:
            raise DataError(f"set {label!r}: {where!r} is neither a directory nor a pattern with "
                            "{name}", field="--set", hint="e.g. --set UIE-LQG=designs/{name}_uie.yaml")
        for n, p in paths.items():
            if not p.is_file():
                raise DataError(f"set {label!r}: no controller for strut {n!r} ({p} not found)",
                                field="--set", hint="design one controller per active strut")
        out[label] = list(load_wing_controllers(wing, wing_path, paths).values())
    return out


def _bases(job, loops) -> dict:
    """Each set's (and the bound's) outputs at zero coupling, nominal stiffness."""
    from ..simulation.mimo import run_loop
    from ..wing.study import BOUND, bound_loop

    plant = job.wing.plant(0.0)
    runs = dict(loops)
    if job.bound:
        runs[BOUND] = bound_loop(plant, next(iter(loops.values())).dt, job.wing.limits())
    return {label: run_loop(loop, plant, job.t, job.R, outputs=False).y
            for label, loop in runs.items()}


def _loops(job) -> dict:
    from ..simulation.mimo import prepare_loop

    n = len(job.wing.struts)
    return {label: prepare_loop(ctrls, n, u_limits=job.wing.limits(), dt=float(ctrls[0].dt))
            for label, ctrls in job.sets.items()}


def run_study_chunk(shared, chunk: int, start: int, stop: int) -> dict:
    """A worker's task: draws ``start .. stop - 1`` of every alpha and set, written as
    ``parts/part-CHUNK.parquet`` (atomically); returns ``{"chunk", "n"}``."""
    import pandas as pd

    from ..io.atomic import write_with
    from ..sweeps.engine import chunk_reporter
    from ..wing.study import evaluate_draws

    job, parts = shared
    report = chunk_reporter("wing-sweep", chunk)
    rows = evaluate_draws(job, range(start, stop), _loops(job), progress=report)
    frame = pd.DataFrame(rows)
    write_with(Path(parts) / f"part-{chunk:05d}.parquet",
               lambda p: frame.to_parquet(p, index=False))
    return {"chunk": chunk, "n": stop - start}


def wing_sweep_file(wing_path: Path, sets: dict, references: dict, output: Path,
                    options: WingSweepOptions = WingSweepOptions(), *, progress=None,
                    command: str | None = None) -> dict:
    """Run the coupling study and write ``DIR/coupling.parquet``, ``summary.json`` and
    ``summary.md``.

    Parameters
    ----------
    wing_path : Path
        The ``kind: wing`` spec.
    sets : dict of str -> str
        ``{label: DIR or PATTERN}`` (see :func:`load_sets`).
    references : dict of str -> str
        Per strut, a ``simulate -r`` form; a strut left out holds r = 0.
    output : Path
        The directory to write.
    options : WingSweepOptions
    progress : callable(done, total, elapsed), optional
    command : str, optional

    Returns
    -------
    dict
        The summary (``summary.json``'s content).
    """
    import pandas as pd

    from ..io.convert import load, provenance
    from ..sweeps.engine import ChunkRun, dask_client, default_workers, run_chunks
    from ..wing.study import StudyJob
    from .wing import wing_references

    gate = _gate(options.gate)
    check_output_dir(output)
    wing = load(wing_path, expect=("wing",))
    if not sets:
        raise DataError("no controller set", field="--set", hint="give --set LABEL=DIR at least once")
    ctrl_sets = load_sets(wing, wing_path, sets)
    dts = {label: float(c[0].dt) for label, c in ctrl_sets.items()}
    if len(set(dts.values())) > 1:
        raise DataError(f"the sets run at different sample times: {dts}", field="--set",
                        hint="design every set at the same dt")
    t, R, _ = wing_references(wing.struts, references, duration=options.duration,
                              dt=next(iter(dts.values())))
    job = StudyJob(wing, ctrl_sets, np.linspace(0.0, options.alpha_max, int(options.alphas)),
                   float(options.percent), int(options.seed), t, R, bool(options.bound))
    job = replace(job, bases=_bases(job, _loops(job)))
    n_draws = 1 + int(options.draws)
    workers = options.workers
    if workers is None and options.scheduler is None:
        workers = default_workers()
    size = max(1, min(CHUNK_DRAWS, math.ceil(n_draws / (4 * (workers or 1)))))
    chunks = [(k, a, min(a + size, n_draws)) for k, a in enumerate(range(0, n_draws, size))]
    if options.scheduler is None:
        workers = max(1, min(len(chunks), workers))
    output.mkdir(exist_ok=True)
    parts = output / "parts"
    parts.mkdir(exist_ok=True)
    if workers == 1 and options.scheduler is None:  # one worker: this process, no cluster
        for cid, a, b in chunks:
            stop.check("wing sweep")
            run_study_chunk((job, str(parts)), cid, a, b)
            if progress is not None:
                progress(b, n_draws, 0.0)
    else:
        with dask_client(workers=workers, scheduler=options.scheduler,
                         log_path=output / "worker.log") as client:
            run_chunks(client, run_study_chunk, (job, str(parts)), chunks, progress=progress,
                       run=ChunkRun(name=f"wing-sweep-{options.seed}",
                                    log_path=output / "worker.log", progress_topic="wing-sweep"))
    frame = pd.concat([pd.read_parquet(parts / f"part-{k:05d}.parquet") for k, _, _ in chunks],
                      ignore_index=True)
    from ..io.atomic import write_with

    write_with(output / "coupling.parquet", lambda p: frame.to_parquet(p, index=False))
    summary = study_summary(frame, gate, list(sets) + (["MIMO bound"] if options.bound else []))
    summary.update(wing=str(wing_path), controller_sets={k: str(v) for k, v in sets.items()},
                   references=references, options={**options.__dict__},
                   provenance=provenance([Path(wing_path)], command))
    write_text_atomic(output / "summary.json", json.dumps(summary, indent=2, default=_plain) + "\n")
    write_text_atomic(output / "summary.md", summary_markdown(summary))
    return summary


def _plain(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(type(o).__name__)


def study_summary(frame, gate, labels) -> dict:
    """Per set and alpha: the worst strut's NRTE (nominal, p50, p95 over draws), the draws
    passing ``gate`` on every strut, the unstable and wound-up draws; and each set's first
    failing alpha (``None``: it passes on the whole grid)."""
    from ..io.yamlio import plain

    out = {"kind": "wing_coupling_study", "gate": gate.text, "sets": {}}
    for label in labels:
        rows, fail, unstable_at = [], None, None
        sub = frame[frame["set"] == label]
        for alpha, at_alpha in sub.groupby("alpha", sort=True):
            by_draw = at_alpha.groupby("draw")
            worst = by_draw["nrte"].max()
            stable = by_draw["stable"].all()
            vals, st = at_alpha[gate.metric].to_numpy(), at_alpha["stable"].to_numpy()
            held = np.isnan(vals) & st  # a strut held at r = 0 has no NRTE: not judged
            passed = at_alpha.assign(ok=st & (gate.passes(vals) | held)).groupby("draw")["ok"].all()
            row = {"alpha": float(alpha), "nominal_nrte": plain(worst.get(0, np.nan)),
                   "p50_nrte": plain(np.nanpercentile(worst, 50) if worst.notna().any() else np.nan),
                   "p95_nrte": plain(np.nanpercentile(worst, 95) if worst.notna().any() else np.nan),
                   "pass_fraction": float(passed.mean()), "unstable": int((~stable).sum()),
                   "wound_up": int(by_draw["wound_up"].any().sum()), "draws": int(worst.size)}
            if fail is None and row["pass_fraction"] < 1.0:
                fail = row["alpha"]
            if unstable_at is None and row["unstable"]:
                unstable_at = row["alpha"]
            rows.append(row)
        out["sets"][label] = {"rows": rows, "fails_at": fail, "unstable_at": unstable_at}
    return out


def summary_markdown(summary: dict) -> str:
    """The coupling table: one row per alpha, per set the worst strut's NRTE and the pass rate
    (the tables of :func:`atbmw_tool.reports.wing_section.study_table`)."""
    from ..reports.wing_section import study_table

    lines = [f"# Coupling study ({summary['gate']} on every strut)"]
    for table in study_table(summary):
        lines += ["", "| " + " | ".join(table.headers) + " |", "|" + "---|" * len(table.headers)]
        lines += ["| " + " | ".join(row) + " |" for row in table.rows]
    return "\n".join(lines) + "\n"
