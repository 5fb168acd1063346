"""``atbmw report``: simulation logs and controller specs in, a Markdown + HTML report out.

This is a presentation layer: every number comes from the tool's own numerics
(:mod:`atbmw_tool.simulation.metrics`, :func:`~atbmw_tool.design.margins.loop_margins`,
:func:`~atbmw_tool.design.robustness.check_robustness`); here they are only arranged,
formatted and drawn.

Output layout (``out_dir``)::

    report.md          Markdown (GitHub-flavoured), figures linked by relative path
    report.html        one self-contained page: inline CSS, no JavaScript, no external URL
    figures/*.png      one PNG per figure, referenced as ``figures/NAME.png`` by both

The figures are separate PNG files referenced by relative path (not base64-embedded):
the directory opens offline in any browser, the Markdown renders on any forge, and each
figure can be reused on its own. Copy the directory as a whole.

Runs with and without un-modelled dynamics
------------------------------------------
Runs are paired when they share the controller (its sha256 recorded in the log), the
reference and the actuator, and differ in plant. Within such a set the Group 1 run
(nominal plant, "without un-modelled dynamics") is chosen by the first rule that
applies:

1. its plant's sha256 is one of the inputs recorded in the provenance of the controller
   spec, i.e. the controller was designed from that very file (only when the controller
   file is given with ``controllers``);
2. exactly one of the runs has a plant file named ``*catI*`` (not ``*catII*``), the
   paper's Category I (nominal) models;
3. otherwise, the first of them in the order given.

Every other run of the set is a Group 2 run paired with it, provided both are on the
same time grid and track the same reference (a note in the report says why not
otherwise). ``RTD(t) = y_II(t) - y_I(t)``; ``alpha_I``, ``alpha_II`` and NRTE follow
eq. (17)-(18).

Everything written is deterministic: no timestamps, inputs named as given, PNGs without
a software tag. Building twice from the same inputs gives identical files.
"""

from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._version import __version__
from ..errors import AtbmwError, DataError, SpecError
from ..io.atomic import check_output_dir, write_text_atomic
from ..io.logs import read_log
from ..simulation.metrics import alpha_I, alpha_II, nrte, rtd, tracking_metrics
from . import figures as F
from .html import esc, href, page, render_block, render_blocks
from .tables import (NA, Bullets, Code, Figure, Heading, Paragraph, Table, csv_table, fmt,
                     fmt_at, to_markdown)

__all__ = ["build_report", "report_index", "ReportResult", "RunMetrics", "PairMetrics",
           "ControllerMetrics", "REQUIRED_COLUMNS"]

#: Columns every simulation log must have.
REQUIRED_COLUMNS = ("t", "r", "y", "u")
#: Kinds of controller that the small-gain test (A.16) applies to.
_OBSERVER_KINDS = ("uie_lqg", "lqg")
_CAT_I = re.compile(r"cat[_-]?I(?![IVX])", re.IGNORECASE)
_FIGURE_SUFFIXES = {".png", ".svg", ".jpg", ".jpeg", ".gif", ".webp"}


# ----------------------------------------------------------------- results

@dataclass(frozen=True)
class RunMetrics:
    """Error norms of one run (``e = y - r``), in the output unit ``unit``."""

    run: str
    controller: str
    plant: str
    reference: str
    role: str
    unit: str
    rms_error: float
    max_error: float
    iae: float


@dataclass(frozen=True)
class PairMetrics:
    """eq. (17)-(18) for one Group 1 / Group 2 pair of runs."""

    controller: str
    reference: str
    group1: str
    group2: str
    rule: str
    unit: str
    alpha_I: float
    alpha_II: float
    nrte_percent: float


@dataclass(frozen=True)
class ControllerMetrics:
    """Loop margins of a controller on the plant, and the small-gain test when it applies."""

    controller: str
    kind: str
    plant: str
    gain_margin_db: float
    phase_crossover_frequency: float
    phase_margin: float
    gain_crossover_frequency: float
    delay_margin: float
    delay_margin_frequency: float
    Ms: float
    Mt: float
    bandwidth: float
    stable: bool
    small_gain_margin: float | None = None
    small_gain_frequency: float | None = None
    small_gain_holds: bool | None = None
    m_stable: bool | None = None


@dataclass(frozen=True)
class ReportResult:
    """What :func:`build_report` wrote and computed.

    Attributes
    ----------
    markdown, html : Path
        ``out_dir/report.md`` and ``out_dir/report.html``.
    figures : tuple of Path
        Every PNG written, in report order.
    figures_by_kind : dict
        ``"tracking" | "rtd" | "d_e_hat" | "u_c" | "bode" | "small_gain"`` -> tuple of Path.
    runs, pairs, controllers : tuples of RunMetrics, PairMetrics, ControllerMetrics
        The numbers in the tables, unformatted.
    notes : tuple of str
        Why something was left out (unpaired runs, skipped figures).
    """

    markdown: Path
    html: Path
    figures: tuple[Path, ...]
    figures_by_kind: dict
    runs: tuple[RunMetrics, ...]
    pairs: tuple[PairMetrics, ...]
    controllers: tuple[ControllerMetrics, ...]
    notes: tuple[str, ...] = ()


# ----------------------------------------------------------------- inputs

def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
    except OSError as exc:
        raise DataError(f"cannot read the file ({exc.strerror})", source=str(path)) from None
    return h.hexdigest()


def _meta_str(meta, *keys) -> str | None:
    """``meta[k1][k2]...`` if it is a string; None for anything missing or of another type."""
    for k in keys:
        if not isinstance(meta, dict):
            return None
        meta = meta.get(k)
    return meta if isinstance(meta, str) and meta else None


@dataclass(eq=False)
class _Run:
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


def _load_run(path: Path) -> _Run:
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
    t = cols["t"]
    if t.size < 2:
        raise DataError("a simulation log needs at least two samples", source=src, field="t")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise DataError(f"time is not strictly increasing at row {k + 1}", source=src, field="t")
    meta = log.metadata if isinstance(log.metadata, dict) else {}
    return _Run(path=path, label=path.name, sha256=_sha256(path), columns=cols,
                units=dict(log.units), meta=meta)


@dataclass(eq=False)
class _Controller:
    path: Path
    name: str
    kind: str
    obj: object
    sha256: str
    design_inputs: frozenset  # sha256 of the files it was designed from
    nominal_units: tuple | None  # (input unit, output unit) of the nominal model


def _load_controller(path: Path) -> _Controller:
    from ..io.convert import load, load_spec

    kinds = ("uie_lqg", "lqg", "pid")
    obj = load(path, expect=kinds)
    kind, spec = load_spec(path, expect=kinds)
    prov = getattr(spec, "provenance", None)
    inputs = frozenset(i.sha256 for i in prov.inputs) if prov is not None else frozenset()
    nom = getattr(spec, "nominal_model", None)
    units = (nom.input.unit, nom.output.unit) if nom is not None else None
    return _Controller(path=path, name=path.stem, kind=kind, obj=obj, sha256=_sha256(path),
                       design_inputs=inputs, nominal_units=units)


# ----------------------------------------------------------------- pairing

@dataclass(eq=False)
class _Pair:
    g1: _Run
    g2: _Run
    rule: str


def _group1(runs: list[_Run], controller: _Controller | None) -> tuple[_Run, str]:
    if controller is not None and controller.design_inputs:
        for run in runs:
            if run.plant_sha in controller.design_inputs:
                return run, "plant is the controller's nominal model (sha256)"
    named = [run for run in runs if _CAT_I.search(run.plant_name)]
    if len(named) == 1:
        return named[0], "plant file named *catI*"
    return runs[0], "first given run"


def _pair_runs(runs: list[_Run], controllers: dict[str, _Controller],
               notes: list[str]) -> list[_Pair]:
    sets: dict[tuple, list[_Run]] = {}
    for run in runs:
        if run.controller_sha is None or run.plant_sha is None:
            notes.append(f"{run.label}: no controller/plant sha256 recorded, so it is not paired.")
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
            if other.plant_sha == g1.plant_sha:
                notes.append(f"{other.label}: same controller, plant and reference as {g1.label}; "
                             "not paired.")
                continue
            if other.t.size != g1.t.size or not np.allclose(other.t, g1.t, rtol=0, atol=1e-9):
                notes.append(f"{other.label} and {g1.label}: different time grids, not paired "
                             "(simulate both with the same reference, duration and dt).")
                continue
            if not np.allclose(other.r, g1.r, rtol=0, atol=1e-12):
                notes.append(f"{other.label} and {g1.label}: different reference signals, not paired.")
                continue
            if other.units.get("y") != g1.units.get("y"):
                notes.append(f"{other.label} and {g1.label}: output units differ, not paired.")
                continue
            g1.role = "Group 1 (without un-modelled dynamics)"
            other.role = "Group 2 (with un-modelled dynamics)"
            pairs.append(_Pair(g1, other, rule))
    return pairs


# ----------------------------------------------------------------- figure helpers

class _Names:
    """Unique, filesystem-safe figure file names, derived from the inputs only."""

    def __init__(self):
        self.used: set[str] = set()

    def take(self, *parts: str) -> str:
        base = "_".join(p for p in parts if p)
        base = re.sub(r"[^A-Za-z0-9._-]+", "-", base).strip("-.") or "figure"
        base = base[:80]
        name, k = base, 2
        while name.lower() in self.used:
            name, k = f"{base}-{k}", k + 1
        self.used.add(name.lower())
        return f"{name}.png"


def _unit_label(units: list[str | None]) -> str | None:
    distinct = sorted({u for u in units if u})
    return ", ".join(distinct) if distinct else None


def _short_role(role: str) -> str:
    """``"Group 1 (without un-modelled dynamics)"`` -> ``"without un-modelled dynamics"``."""
    return role.split(" (", 1)[1].rstrip(")") if " (" in role else role


def _ref_slug(reference: str) -> str:
    # A reference read from a file is named by the file, not by its full path.
    if "/" in reference or "\\" in reference:
        return Path(reference.split(":")[0]).stem
    return reference


@dataclass(eq=False)
class _RefGroup:
    reference: str
    actuator: str | None
    t_unit: str | None
    y_unit: str | None
    runs: list = field(default_factory=list)

    @property
    def title(self) -> str:
        act = f", actuator {self.actuator}" if self.actuator else ""
        return f"reference {self.reference}{act}"


def _ref_groups(runs: list[_Run]) -> list[_RefGroup]:
    groups: dict[tuple, _RefGroup] = {}
    for run in runs:
        key = (run.reference, run.actuator, run.units.get("t"), run.units.get("y"))
        if key not in groups:
            groups[key] = _RefGroup(*key)
        groups[key].runs.append(run)
    return list(groups.values())


def _distinct_references(runs: list[_Run]) -> list[F.Curve]:
    """One curve per distinct reference; a shorter run of the same reference adds nothing."""
    kept: list[_Run] = []
    # Longest first, so a 20 s run of a 60 s scenario is recognised as its prefix.
    for run in sorted(runs, key=lambda r: -r.t.size):
        n = run.t.size
        if any(np.array_equal(k.t[:n], run.t) and np.array_equal(k.r[:n], run.r) for k in kept):
            continue
        kept.append(run)
    kept.sort(key=runs.index)
    return [F.Curve("r(t) (reference)" if i == 0 else f"r(t) of {run.label}", run.t, run.r)
            for i, run in enumerate(kept)]


# ----------------------------------------------------------------- the report

def _make_out_dirs(out: Path) -> None:
    try:
        out.mkdir(exist_ok=True)
        (out / "figures").mkdir(exist_ok=True)
    except OSError as exc:
        raise DataError(f"cannot create the report directory ({exc.strerror})", source=str(out)) from None


def _run_label_collisions(runs: list[_Run]) -> None:
    # Two runs named alike in different folders: show the path as given instead.
    names = [r.label for r in runs]
    for run in runs:
        if names.count(run.label) > 1:
            run.label = str(run.path)


def build_report(runs: list[Path], out_dir: Path, *, controllers: list[Path] = (),
                 plant: Path | None = None, title: str = "atbmw report",
                 command: str | None = None) -> ReportResult:
    """Write ``report.md``, ``report.html`` and ``figures/*.png`` into ``out_dir``.

    Parameters
    ----------
    runs : list of Path
        Simulation logs written by ``atbmw simulate`` (columns ``t, r, y, u``; ``u_c``
        and ``d_e_hat`` are drawn when present). Order matters only for the fallback
        Group 1 rule (see the module docstring).
    out_dir : Path
        Created if missing; its parent must exist.
    controllers : list of Path, optional
        Controller specs (``uie_lqg``, ``lqg``, ``pid``). With ``plant``, each gets a
        Bode plot with its margins and a margins table row; UIE-LQG and LQG controllers
        also get the small-gain curve of (A.16). They also settle which run of a pair has
        the nominal plant.
    plant : Path, optional
        A ``state_space`` model spec: the plant the loop margins are computed on.
    title : str
        Report title.
    command : str, optional
        The command line that built the report, shown in the provenance block.

    Returns
    -------
    ReportResult

    Raises
    ------
    DataError
        A log is unreadable or not a simulation log (names the file and the column), the
        output directory's parent is missing, or there is nothing to report.
    SpecError, DesignError
        A controller or plant spec is invalid, or margins cannot be computed on it.

    Figures
    -------
    Per reference (and actuator): tracking ``r, y`` and ``e = y - r`` (Figs. 5, 11-13);
    when pairs exist, ``RTD(t)`` (Fig. 6), and for UIE-LQG runs ``d_e_hat(t)`` (Fig. 7)
    and ``u_c(t)`` (Fig. 8). Per controller on ``plant``: Bode with margins and, for
    UIE-LQG/LQG, the small-gain curve.
    """
    run_paths = [Path(p) for p in runs]
    ctrl_paths = [Path(p) for p in controllers]
    if not run_paths and not ctrl_paths:
        raise DataError("nothing to report: give at least one run or a controller with a plant",
                        source=str(out_dir))
    for group, what in ((run_paths, "run"), (ctrl_paths, "controller")):
        seen = set()
        for p in group:
            key = os.path.normpath(str(p))
            if key in seen:
                raise DataError(f"{what} given twice", source=str(p), hint="give each file once")
            seen.add(key)
    out = check_output_dir(out_dir, "report")  # before any work
    fig_dir = out / "figures"

    loaded = [_load_run(p) for p in run_paths]
    _run_label_collisions(loaded)
    ctrls = [_load_controller(p) for p in ctrl_paths]
    plant_model, plant_sha = None, None
    if plant is not None:
        from ..io.convert import load_model

        plant_model = load_model(plant)
        plant_sha = _sha256(Path(plant))
        # Margins first: a controller they fail on stops the build before any file is written.
        numbers = {id(c): _controller_numbers(c, plant_model, Path(plant)) for c in ctrls}
    # Every input is read and validated before anything is created on disk.
    _make_out_dirs(out)
    by_sha = {}
    for c in ctrls:
        by_sha.setdefault(c.sha256, c)

    notes: list[str] = []
    pairs = _pair_runs(loaded, by_sha, notes)
    names = _Names()
    figs_by_kind: dict[str, list[Path]] = {k: [] for k in
                                          ("tracking", "rtd", "d_e_hat", "u_c", "bode", "small_gain")}
    blocks: list = [Heading(title, 1)]
    blocks.append(Paragraph(
        f"{len(loaded)} run(s), {len(pairs)} pair(s) with/without un-modelled dynamics, "
        f"{len(ctrls)} controller(s)" + (f" on plant {Path(plant).name}." if plant else ".")))

    # --- tracking (Figs. 5, 11-13) and the run table
    run_rows: list[RunMetrics] = []
    groups = _ref_groups(loaded)
    if loaded:
        blocks.append(Heading("Tracking", 2, "tracking"))
        blocks.append(Paragraph("Reference r(t) and output y(t) of every run, grouped by reference "
                                "(the paper's Figs. 5 and 11-13), with the tracking error "
                                "e = y - r below."))
        for g in groups:
            name = names.take("tracking", _ref_slug(g.reference), g.actuator or "")
            path = F.tracking_figure(
                fig_dir / name, references=_distinct_references(g.runs),
                outputs=[F.Curve(f"y(t): {r.label} ({r.controller_name} on {r.plant_name})", r.t, r.y)
                         for r in g.runs],
                errors=[F.Curve(f"e(t): {r.label}", r.t, r.y - r.r) for r in g.runs],
                t_unit=g.t_unit, y_unit=g.y_unit, title=f"Tracking, {g.title}")
            figs_by_kind["tracking"].append(path)
            blocks.append(Figure(f"figures/{name}", f"Tracking, {g.title}: r(t) and y(t) "
                                 f"[{g.y_unit or NA}] against t [{g.t_unit or NA}].",
                                 alt=f"tracking {g.title}"))
        for run in loaded:
            m = tracking_metrics(run.t, run.y, run.r)
            run_rows.append(RunMetrics(run=run.label, controller=run.controller_name,
                                       plant=run.plant_name, reference=run.reference,
                                       role=run.role, unit=run.units.get("y") or NA,
                                       rms_error=m.rms_error, max_error=m.max_error, iae=m.iae))
        blocks.append(Table(
            headers=("run", "controller", "plant", "reference", "role", "unit", "RMS error",
                     "max error", "IAE [unit s]"),
            rows=tuple((r.run, r.controller, r.plant, r.reference, r.role, r.unit,
                        fmt(r.rms_error, ".6g"), fmt(r.max_error, ".6g"), fmt(r.iae, ".6g"))
                       for r in run_rows),
            caption="Tracking error norms per run (e = y - r; IAE by the rectangle rule).",
            code_columns=frozenset({0}), numeric_columns=frozenset({6, 7, 8})))

    # --- un-modelled dynamics (Figs. 6-8) and the pair table
    pair_rows: list[PairMetrics] = []
    if loaded:
        blocks.append(Heading("Un-modelled dynamics", 2, "unmodelled"))
        blocks.append(Paragraph(
            "Runs are paired when they share the controller (sha256 recorded in the log), the "
            "reference and the actuator, and differ in plant. Group 1 (without un-modelled "
            "dynamics) is the run whose plant is a file the controller was designed from "
            "(sha256 in the controller's provenance, when the controller is given); else the "
            "only run with a *catI* plant file; else the first given. RTD(t) = y_II(t) - y_I(t), "
            "alpha_I = RMS(y_I - r), alpha_II = RMS(y_II - y_I), NRTE = alpha_II / alpha_I x 100 % "
            "(eq. 17-18)."))
        for p in pairs:
            try:
                value = nrte(p.g1.y, p.g2.y, p.g1.r)
            except DataError:
                value = float("nan")
                notes.append(f"{p.g1.label}: alpha_I is zero, NRTE is undefined.")
            pair_rows.append(PairMetrics(
                controller=p.g1.controller_name, reference=p.g1.reference, group1=p.g1.label,
                group2=p.g2.label, rule=p.rule, unit=p.g1.units.get("y") or NA,
                alpha_I=alpha_I(p.g1.y, p.g1.r), alpha_II=alpha_II(p.g2.y, p.g1.y),
                nrte_percent=value))
        if pair_rows:
            blocks.append(Table(
                headers=("controller", "reference", "Group 1 run", "Group 2 run", "Group 1 by",
                         "unit", "alpha_I", "alpha_II", "NRTE [%]"),
                rows=tuple((r.controller, r.reference, r.group1, r.group2, r.rule, r.unit,
                            fmt(r.alpha_I, ".6g"), fmt(r.alpha_II, ".6g"), fmt(r.nrte_percent, ".4f"))
                           for r in pair_rows),
                caption="NRTE: normalized relative tracking error, eq. (17)-(18).",
                code_columns=frozenset({2, 3}), numeric_columns=frozenset({6, 7, 8})))
        else:
            blocks.append(Paragraph("No pair of runs with and without un-modelled dynamics was "
                                    "found, so there is no RTD, NRTE or Fig. 6-8 comparison."))
        for g in groups:
            members = set(map(id, g.runs))
            gp = [p for p in pairs if id(p.g1) in members]
            if gp:
                name = names.take("rtd", _ref_slug(g.reference), g.actuator or "")
                curves = [F.Curve(f"{p.g1.controller_name}: {p.g2.label} - {p.g1.label}", p.g1.t,
                                  rtd(p.g2.y, p.g1.y)) for p in gp]
                path = F.signals_figure(fig_dir / name, curves=curves, t_unit=g.t_unit,
                                        quantity="RTD(t) = y_with - y_without", unit=g.y_unit,
                                        title=f"Relative tracking deviation, {g.title}")
                figs_by_kind["rtd"].append(path)
                blocks.append(Figure(f"figures/{name}", f"RTD(t) = y with minus y without "
                                     f"un-modelled dynamics, {g.title} (Fig. 6).",
                                     alt=f"RTD {g.title}"))
            uie = [r for r in g.runs if r.is_uie]
            for col, quantity, what, fig_no in (
                    ("d_e_hat", r"$\hat{d}_e(t)$", "UIE estimate of the equivalent unknown input", 7),
                    ("u_c", r"$u_c(t)$", "LQG component of the control effort", 8)):
                have = [r for r in uie if col in r.columns]
                if not have:
                    continue
                units = [r.units.get(col) for r in have]
                mixed = len({u for u in units if u}) > 1
                curves = []
                for r, u in zip(have, units):
                    label = f"{r.controller_name}, {_short_role(r.role)}: {r.label}" + (f" [{u}]" if mixed else "")
                    curves.append(F.Curve(label, r.t, r.columns[col]))
                name = names.take(col, _ref_slug(g.reference), g.actuator or "")
                path = F.signals_figure(fig_dir / name, curves=curves, t_unit=g.t_unit,
                                        quantity=quantity, unit=_unit_label(units),
                                        title=f"{what[0].upper()}{what[1:]}, {g.title}")
                figs_by_kind[col].append(path)
                blocks.append(Figure(f"figures/{name}", f"{what[0].upper()}{what[1:]} ({col}) of "
                                     f"the UIE-LQG runs, with and without un-modelled dynamics, "
                                     f"{g.title} (Fig. {fig_no}).", alt=f"{col} {g.title}"))
            if not uie:
                notes.append(f"{g.title}: no UIE-LQG run, so no d_e_hat (Fig. 7) or u_c (Fig. 8) figure.")

    # --- controllers on the plant
    ctrl_rows: list[ControllerMetrics] = []
    if ctrls:
        blocks.append(Heading("Loop margins and robustness", 2, "margins"))
        if plant_model is None:
            blocks.append(Paragraph("No plant was given, so no margins were computed."))
        else:
            blocks.append(Paragraph(
                f"The loop is broken at the plant input (L = -G_uy P) on {Path(plant).name}. "
                "GM and PM follow MATLAB's margin; the delay margin is the smallest extra loop "
                "delay that destabilizes the loop. The small-gain test is (A.16): "
                "|M(jw)| < |1 + 1/(H P_n)| with M = P/P_n - 1; its margin is the smallest gap."))
            fig_blocks = []
            for c in ctrls:
                m, rob = numbers[id(c)]
                row, figs = _controller_section(c, m, rob, Path(plant), fig_dir, names)
                ctrl_rows.append(row)
                for kind, fname, caption in figs:
                    figs_by_kind[kind].append(fig_dir / fname)
                    fig_blocks.append(Figure(f"figures/{fname}", caption, alt=caption))
            # The table first, then the figures it summarizes.
            blocks.append(_margins_table(ctrl_rows))
            blocks += fig_blocks
    elif plant is not None:
        notes.append("A plant was given without any controller: no margins computed.")

    if notes:
        blocks.append(Heading("Notes", 2, "notes"))
        blocks.append(Bullets(tuple(notes)))
    blocks += _provenance(loaded, ctrls, plant, plant_sha, command)

    md_path = write_text_atomic(out / "report.md", to_markdown(blocks))
    html_path = write_text_atomic(out / "report.html", page(title, render_blocks(blocks)))
    all_figs = tuple(p for k in figs_by_kind for p in figs_by_kind[k])
    return ReportResult(markdown=md_path, html=html_path, figures=all_figs,
                        figures_by_kind={k: tuple(v) for k, v in figs_by_kind.items()},
                        runs=tuple(run_rows), pairs=tuple(pair_rows), controllers=tuple(ctrl_rows),
                        notes=tuple(notes))


def _controller_numbers(c: _Controller, plant_model, plant_path: Path):
    """Margins and, for UIE-LQG/LQG, the small-gain test of one controller on the plant."""
    from ..design.margins import loop_margins
    from ..design.robustness import check_robustness

    if c.nominal_units is not None and c.nominal_units != (plant_model.input.unit,
                                                           plant_model.output.unit):
        raise SpecError(f"plant units ({plant_model.input.unit} -> {plant_model.output.unit}) differ "
                        f"from the controller's nominal model ({c.nominal_units[0]} -> "
                        f"{c.nominal_units[1]})", source=str(plant_path), field="input.unit",
                        hint="give a plant in the controller's units")
    try:
        m = loop_margins(c.obj, plant=plant_model)
        rob = check_robustness(c.obj, plant_model) if c.kind in _OBSERVER_KINDS else None
    except AtbmwError as exc:
        raise exc.with_context(source=str(c.path)) from None
    return m, rob


def _controller_section(c: _Controller, m, rob, plant_path: Path, fig_dir: Path, names: _Names):
    """The figures and the table row of one controller's margins."""
    figs = []
    pname = plant_path.stem
    title = f"{c.name} ({c.kind}) on {pname}"
    name = names.take("bode", c.name, pname)
    with F.report_style():
        F.bode_margins(m, fig_dir / name, title=title)
    figs.append(("bode", name, f"Bode plot of the loop broken at the plant input, {title}, "
                               "with the gain and phase margins marked."))
    if rob is not None:
        name = names.take("small_gain", c.name, pname)
        F.small_gain_figure(rob, fig_dir / name, title=f"Small-gain test (A.16), {title}")
        figs.append(("small_gain", name, f"Small-gain test (A.16), {title}: |M(jw)| against "
                                         "|1 + 1/(H P_n)|, worst frequency marked."))
    row = ControllerMetrics(
        controller=c.name, kind=c.kind, plant=pname, gain_margin_db=m.gain_margin_db,
        phase_crossover_frequency=m.phase_crossover_frequency, phase_margin=m.phase_margin,
        gain_crossover_frequency=m.gain_crossover_frequency, delay_margin=m.delay_margin,
        delay_margin_frequency=m.delay_margin_frequency, Ms=m.Ms, Mt=m.Mt, bandwidth=m.bandwidth,
        stable=m.stable,
        small_gain_margin=None if rob is None else float(rob.margin),
        small_gain_frequency=None if rob is None else float(rob.worst_frequency),
        small_gain_holds=None if rob is None else bool(rob.small_gain_holds),
        m_stable=None if rob is None else bool(rob.m_stable))
    return row, figs


def _margins_table(rows: list[ControllerMetrics]) -> Table:
    def a16(r):
        if r.small_gain_holds is None:
            return "n/a (PID)"
        text = "holds" if r.small_gain_holds else "VIOLATED"
        return text + ("" if r.m_stable else "; M(s) unstable, indicative")

    return Table(
        headers=("controller", "kind", "plant", "GM", "PM", "delay margin", "Ms", "Mt",
                 "bandwidth [rad/s]", "closed loop", "small-gain margin", "(A.16)"),
        rows=tuple((r.controller, r.kind, r.plant,
                    fmt_at(r.gain_margin_db, r.phase_crossover_frequency, ".2f", "dB"),
                    fmt_at(r.phase_margin, r.gain_crossover_frequency, ".2f", "deg"),
                    fmt_at(r.delay_margin * 1e3, r.delay_margin_frequency, ".4g", "ms"),
                    fmt(r.Ms), fmt(r.Mt), fmt(r.bandwidth),
                    "stable" if r.stable else "UNSTABLE",
                    NA if r.small_gain_margin is None
                    else fmt_at(r.small_gain_margin, r.small_gain_frequency, ".4g"),
                    a16(r)) for r in rows),
        caption="Margins at the plant input and the small-gain margin of (A.16).",
        numeric_columns=frozenset({3, 4, 5, 6, 7, 8, 10}))


def _provenance(runs: list[_Run], ctrls: list[_Controller], plant, plant_sha, command) -> list:
    import matplotlib

    blocks: list = [Heading("Provenance", 2, "provenance")]
    blocks.append(Bullets((f"atbmw_tool {__version__} (this report)",
                           f"matplotlib {matplotlib.__version__} (figures)",
                           f"numpy {np.__version__}")))
    blocks.append(Paragraph("Command:"))
    blocks.append(Code(command if command else "(not recorded: built from Python)"))
    inputs = [("run", str(r.path), r.sha256) for r in runs]
    inputs += [("controller", str(c.path), c.sha256) for c in ctrls]
    if plant is not None:
        inputs.append(("plant", str(plant), plant_sha))
    blocks.append(Table(headers=("role", "file", "sha256"), rows=tuple(inputs),
                        caption="Input files, hashed by this report (sha256).",
                        code_columns=frozenset({1, 2})))
    if runs:
        known = {c.sha256: str(c.path) for c in ctrls}
        if plant_sha:
            known.setdefault(plant_sha, str(plant))
        rows = []
        for r in runs:
            checks = []
            for what, sha in (("controller", r.controller_sha), ("plant", r.plant_sha)):
                if sha and sha in known:
                    checks.append(f"{what} = {known[sha]}")
            rows.append((r.label,
                         _meta_str(r.meta, "controller", "path") or NA, r.controller_sha or NA,
                         _meta_str(r.meta, "plant", "path") or NA, r.plant_sha or NA,
                         _meta_str(r.meta, "provenance", "tool_version") or NA,
                         "; ".join(checks) or "-"))
        blocks.append(Table(
            headers=("run", "controller (recorded)", "controller sha256", "plant (recorded)",
                     "plant sha256", "tool version", "matches an input"),
            rows=tuple(rows), caption="What each run records about its controller and plant.",
            code_columns=frozenset({0, 1, 2, 3, 4})))
        deps: dict[str, dict[str, list[str]]] = {}
        for r in runs:
            recorded = r.meta.get("provenance", {}).get("dependencies", {}) \
                if isinstance(r.meta.get("provenance"), dict) else {}
            if not isinstance(recorded, dict):
                continue
            for pkg, ver in recorded.items():
                deps.setdefault(str(pkg), {}).setdefault(str(ver), []).append(r.label)
        if deps:
            rows = []
            for pkg in sorted(deps):
                versions = deps[pkg]
                for ver in sorted(versions):
                    who = "all runs" if len(versions) == 1 and len(versions[ver]) == len(runs) \
                        else ", ".join(versions[ver])
                    rows.append((pkg, ver, who))
            blocks.append(Table(headers=("package", "version", "recorded by"), rows=tuple(rows),
                                caption="Dependency versions recorded in the run metadata."))
        else:
            blocks.append(Paragraph("The runs record no dependency versions."))
    return blocks


# ----------------------------------------------------------------- the index page

def _walk_files(root: Path) -> list[Path]:
    out = []
    # os.walk without following links: a symlink loop cannot hang the index.
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        for f in filenames:
            if not f.startswith("."):
                out.append(Path(dirpath) / f)
    return sorted(out, key=lambda p: p.relative_to(root).as_posix())


def report_index(paper_dir: Path, *, title: str = "atbmw outputs") -> Path:
    """Write ``paper_dir/index.html`` linking every table, figure and report found under it.

    CSV files are rendered as HTML tables (up to 200 rows each) and linked; Markdown
    tables are linked; figures (PNG, SVG, JPEG, GIF, WebP) are shown as thumbnails
    linking to the full image; HTML pages and ``report.md`` files are listed as reports.
    Hidden files and folders (``.name``) are ignored. Entries are sorted by their path
    relative to ``paper_dir``, so the page is deterministic.

    Parameters
    ----------
    paper_dir : Path
        An existing directory, e.g. the output of ``atbmw paper``.
    title : str

    Returns
    -------
    Path
        ``paper_dir/index.html``.
    """
    root = Path(paper_dir)
    if not root.is_dir():
        raise DataError("not an existing directory" if not root.exists() else "not a directory",
                        source=str(root), hint="give the output directory of 'atbmw paper'")
    index = root / "index.html"
    tables, markdown, figures, reports = [], [], [], []
    for p in _walk_files(root):
        rel = p.relative_to(root).as_posix()
        suffix = p.suffix.lower()
        if p == index:
            continue
        if suffix == ".csv":
            tables.append((rel, p))
        elif suffix == ".md":
            (reports if p.name.lower() == "report.md" else markdown).append(rel)
        elif suffix in _FIGURE_SUFFIXES:
            figures.append(rel)
        elif suffix in (".html", ".htm"):
            reports.append(rel)

    parts = [f"<h1>{esc(title)}</h1>",
             f"<p>{len(tables)} CSV table(s), {len(markdown)} Markdown table(s), "
             f"{len(figures)} figure(s), {len(reports)} report(s) under this directory.</p>"]
    if tables or markdown:
        parts.append('<h2 id="tables">Tables</h2>')
        for rel, p in tables:
            parts.append(f'<h3><a href="{esc(href(rel))}">{esc(rel)}</a></h3>')
            try:
                parts.append(render_block(csv_table(p)))
            except DataError as exc:
                parts.append(f"<p>(not rendered: {esc(exc.message)})</p>")
        if markdown:
            parts.append("<h3>Markdown</h3>")
            parts.append('<ul class="files">' + "".join(
                f'<li><a href="{esc(href(rel))}">{esc(rel)}</a></li>' for rel in markdown) + "</ul>")
    if figures:
        parts.append('<h2 id="figures">Figures</h2><div class="thumbs">')
        for rel in figures:
            parts.append(f'<figure><a href="{esc(href(rel))}"><img src="{esc(href(rel))}" '
                         f'alt="{esc(rel)}"></a><figcaption>{esc(rel)}</figcaption></figure>')
        parts.append("</div>")
    if reports:
        parts.append('<h2 id="reports">Reports</h2>')
        parts.append("<ul>" + "".join(f'<li><a href="{esc(href(rel))}">{esc(rel)}</a></li>'
                                      for rel in reports) + "</ul>")
    if not (tables or markdown or figures or reports):
        parts.append("<p>No tables, figures or reports were found.</p>")
    parts.append(f"<p><small>atbmw_tool {esc(__version__)}</small></p>")
    return write_text_atomic(index, page(title, "\n".join(parts)))
