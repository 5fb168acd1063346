"""Reading the inputs of a report: simulation logs and controller specs, paired into Groups 1 and 2.

See `atbmw_tool.reports.build` for the pairing rules.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..io.convert import sha256_file
from ..io.logs import read_log

__all__ = ["REQUIRED_COLUMNS", "Run", "ControllerInput", "Pair", "RefGroup", "load_run",
           "load_controller", "pair_runs", "ref_groups", "file_sha256"]

#: Columns every simulation log must have.
REQUIRED_COLUMNS = ("t", "r", "y", "u")
_CAT_I = re.compile(r"cat[_-]?I(?![IVX])", re.IGNORECASE)


def file_sha256(path: Path) -> str:
    """sha256 of an input file; an unreadable file is a one-line DataError."""
    try:
        return sha256_file(path)
    except OSError as exc:
        raise DataError(f"cannot read the file ({exc.strerror})", source=str(path)) from None


def _meta_str(meta, *keys) -> str | None:
    """``meta[k1][k2]...`` if it is a string; None for anything missing or of another type."""
    for k in keys:
        if not isinstance(meta, dict):
            return None
        meta = meta.get(k)
    return meta if isinstance(meta, str) and meta else None


@dataclass(eq=False)
class Run:
    path: Path
    label: str
    sha256: str
    columns: dict
    units: dict
    meta: dict
    role: str = "unpaired"

    @property
    def t(self):
        return self.columns["t"]

    @property
    def r(self):
        return self.columns["r"]

    @property
    def y(self):
        return self.columns["y"]

    @property
    def controller_sha(self):
        return _meta_str(self.meta, "controller", "sha256")

    @property
    def controller_kind(self):
        return _meta_str(self.meta, "controller", "kind")

    @property
    def plant_sha(self):
        return _meta_str(self.meta, "plant", "sha256")

    @property
    def controller_name(self) -> str:
        p = _meta_str(self.meta, "controller", "path")
        name = Path(p).stem if p else "unknown controller"
        kind = self.controller_kind
        return f"{name} ({kind})" if kind else name

    @property
    def plant_name(self) -> str:
        p = _meta_str(self.meta, "plant", "path")
        return Path(p).stem if p else "unknown plant"

    @property
    def reference(self) -> str:
        ref = _meta_str(self.meta, "reference")
        return ref if ref else "unrecorded"

    @property
    def actuator(self) -> str | None:
        return _meta_str(self.meta, "actuator")

    @property
    def is_uie(self) -> bool:
        kind = self.controller_kind
        # A log without metadata that carries the UIE estimate is taken as a UIE-LQG run.
        return kind == "uie_lqg" or (kind is None and "d_e_hat" in self.columns)


def load_run(path: Path) -> Run:
    log = read_log(path)
    src = str(path)
    missing = [c for c in REQUIRED_COLUMNS if c not in log.columns]
    if missing:
        more = f" (also missing: {', '.join(missing[1:])})" if len(missing) > 1 else ""
        raise DataError(f"not a simulation log: column '{missing[0]}' is missing{more}", source=src,
                        field=missing[0],
                        hint="give logs written by 'atbmw simulate' (columns t, r, y, u)")
    cols = {k: np.asarray(v, dtype=float) for k, v in log.columns.items()}
    for name in (*REQUIRED_COLUMNS, "u_c", "d_e_hat"):
        if name in cols:
            bad = np.flatnonzero(~np.isfinite(cols[name]))
            if bad.size:
                raise DataError(f"column '{name}' has NaN or Inf (first at row {bad[0]})",
                                source=src, field=name)
    t, conversion = log.time_seconds("t")  # a run logged in ms is plotted in s
    cols["t"] = t
    units = dict(log.units)
    if conversion is not None:
        units["t"] = "s"
    if t.size < 2:
        raise DataError("a simulation log needs at least two samples", source=src, field="t")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise DataError(f"time is not strictly increasing at row {k + 1}", source=src, field="t")
    meta = log.metadata if isinstance(log.metadata, dict) else {}
    return Run(path=path, label=path.name, sha256=file_sha256(path), columns=cols,
                units=units, meta=meta)


@dataclass(eq=False)
class ControllerInput:
    path: Path
    name: str
    kind: str
    obj: object
    sha256: str
    design_inputs: frozenset  # sha256 of the files it was designed from
    nominal_units: tuple | None  # (input unit, output unit) of the nominal model
    spec_name: str | None = None  # the spec's ``name``
    noise_std: float | None = None  # the measurement noise std it was designed for


def _designed_noise_std(spec) -> float | None:
    """``spec.targets.noise_std`` of a controller designed by targets with ``--noise-std``."""
    record = getattr(spec, "spec", None)
    targets = record.get("targets") if isinstance(record, dict) else None
    value = targets.get("noise_std") if isinstance(targets, dict) else None
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)
    return float(value) if ok and value >= 0 else None


def load_controller(path: Path) -> ControllerInput:
    from ..io.convert import load, load_spec

    kinds = ("uie_lqg", "lqg", "pid")
    obj = load(path, expect=kinds)
    kind, spec = load_spec(path, expect=kinds)
    prov = getattr(spec, "provenance", None)
    inputs = frozenset(i.sha256 for i in prov.inputs) if prov is not None else frozenset()
    nom = getattr(spec, "nominal_model", None)
    units = (nom.input.unit, nom.output.unit) if nom is not None else None
    name = getattr(spec, "name", None)
    return ControllerInput(path=path, name=path.stem, kind=kind, obj=obj, sha256=file_sha256(path),
                           design_inputs=inputs, nominal_units=units,
                           spec_name=name if isinstance(name, str) and name.strip() else None,
                           noise_std=_designed_noise_std(spec))


# ----------------------------------------------------------------- pairing

@dataclass(eq=False)
class Pair:
    g1: Run
    g2: Run
    rule: str


def _group1(runs: list[Run], controller: ControllerInput | None) -> tuple[Run, str]:
    if controller is not None and controller.design_inputs:
        for run in runs:
            if run.plant_sha in controller.design_inputs:
                return run, "plant is the controller's nominal model (sha256)"
    named = [run for run in runs if _CAT_I.search(run.plant_name)]
    if len(named) == 1:
        return named[0], "plant file named *catI*"
    return runs[0], "first given run"


def pair_runs(runs: list[Run], controllers: dict[str, ControllerInput],
               notes: list[str], name=None) -> list[Pair]:
    """Pair each Group 1 run with its Group 2 runs; ``name(run)`` names runs in ``notes``."""
    name = name or (lambda run: run.label)
    sets: dict[tuple, list[Run]] = {}
    for run in runs:
        if run.controller_sha is None or run.plant_sha is None:
            notes.append(f"{name(run)}: no controller/plant sha256 recorded, so it is not paired.")
            continue
        sets.setdefault((run.controller_sha, run.reference, run.actuator), []).append(run)
    pairs = []
    for members in sets.values():
        if len({m.plant_sha for m in members}) < 2:
            continue
        g1, rule = _group1(members, controllers.get(members[0].controller_sha))
        for other in members:
            if other is g1:
                continue
            a, b = name(other), name(g1)
            if other.plant_sha == g1.plant_sha:
                notes.append(f"{a}: same controller, plant and reference as {b}; not paired.")
                continue
            if other.t.size != g1.t.size or not np.allclose(other.t, g1.t, rtol=0, atol=1e-9):
                notes.append(f"{a} and {b}: different time grids, not paired "
                             "(simulate both with the same reference, duration and dt).")
                continue
            if not np.allclose(other.r, g1.r, rtol=0, atol=1e-12):
                notes.append(f"{a} and {b}: different reference signals, not paired.")
                continue
            if other.units.get("y") != g1.units.get("y"):
                notes.append(f"{a} and {b}: output units differ, not paired.")
                continue
            g1.role = "Group 1 (without un-modelled dynamics)"
            other.role = "Group 2 (with un-modelled dynamics)"
            pairs.append(Pair(g1, other, rule))
    return pairs


@dataclass(eq=False)
class RefGroup:
    reference: str
    actuator: str | None
    t_unit: str | None
    y_unit: str | None
    runs: list = field(default_factory=list)

    @property
    def title(self) -> str:
        act = f", actuator {self.actuator}" if self.actuator else ""
        return f"reference {self.reference}{act}"


def ref_groups(runs: list[Run]) -> list[RefGroup]:
    groups: dict[tuple, RefGroup] = {}
    for run in runs:
        key = (run.reference, run.actuator, run.units.get("t"), run.units.get("y"))
        if key not in groups:
            groups[key] = RefGroup(*key)
        groups[key].runs.append(run)
    return list(groups.values())

