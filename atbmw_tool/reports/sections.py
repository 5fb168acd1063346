"""The sections of a report, one builder each: tracking, un-modelled dynamics, margins, provenance.

Each builder appends its blocks to a :class:`ReportContext`, records the figures it drew
and returns the table rows it computed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._version import __version__
from ..errors import AtbmwError, DataError, SpecError
from ..simulation.metrics import alpha_I, alpha_II, nrte, rtd, tracking_metrics
from . import figures as F
from .results import ControllerMetrics, PairMetrics, RunMetrics
from .runs import ControllerInput, Run, _meta_str
from .styles import u_limits
from .tables import (NA, Bullets, Code, Figure, Heading, Paragraph, Table, fmt, fmt_at)

#: Kinds of controller that the small-gain test (A.16) applies to.
_OBSERVER_KINDS = ("uie_lqg", "lqg")
FIGURE_KINDS = ("tracking", "u", "rtd", "d_e_hat", "u_c", "bode", "small_gain")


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


def _distinct_references(runs: list[Run]) -> list[F.Curve]:
    """One curve per distinct reference; a shorter run of the same reference adds nothing."""
    kept: list[Run] = []
    # Longest first, so a 20 s run of a 60 s scenario is recognised as its prefix.
    for run in sorted(runs, key=lambda r: -r.t.size):
        n = run.t.size
        if any(np.array_equal(k.t[:n], run.t) and np.array_equal(k.r[:n], run.r) for k in kept):
            continue
        kept.append(run)
    kept.sort(key=runs.index)
    return [F.Curve("r(t) (reference)" if i == 0 else f"r(t) of {run.label}", run.t, run.r)
            for i, run in enumerate(kept)]


def controller_numbers(c: ControllerInput, plant_model, plant_path: Path):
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


def _controller_section(c: ControllerInput, m, rob, plant_path: Path, fig_dir: Path, names: _Names,
                        colour: str = "C0"):
    """The figures and the table row of one controller's margins."""
    figs = []
    pname = plant_path.stem
    title = F.curve_label(c.kind, pname)  # figures name no files; the caption does
    caption = f"{c.name} ({c.kind}) on {pname}"
    name = names.take("bode", c.name, pname)
    with F.report_style():
        F.bode_margins(m, fig_dir / name, title=title, colour=colour)
    figs.append(("bode", name, f"Bode plot of the loop broken at the plant input, {caption}, "
                               "with the gain and phase margins marked."))
    if rob is not None:
        name = names.take("small_gain", c.name, pname)
        F.small_gain_figure(rob, fig_dir / name, title=f"Small-gain test (A.16), {title}")
        figs.append(("small_gain", name, f"Small-gain test (A.16), {caption}: |M(jw)| against "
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


def provenance_section(runs: list[Run], ctrls: list[ControllerInput], plant, plant_sha, command) -> list:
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


@dataclass(eq=False)
class ReportContext:
    """What the section builders share: the blocks so far, figure names and files, notes."""

    fig_dir: Path
    blocks: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    names: _Names = field(default_factory=_Names)
    figures: dict = field(default_factory=lambda: {k: [] for k in FIGURE_KINDS})
    #: id(run) -> (label, line style) and controller key -> colour (report.styles.run_styles)
    styles: dict = field(default_factory=dict)
    colours: dict = field(default_factory=dict)

    def style(self, run: Run) -> tuple[str, dict]:
        """A run's label ("UIE-LQG · B Cat II") and line properties."""
        return self.styles.get(id(run), (run.label, {}))

    def figure(self, kind: str, name: str, caption: str, alt: str) -> None:
        """Record a figure written as ``fig_dir/name`` and add it to the page."""
        self.figures[kind].append(self.fig_dir / name)
        self.blocks.append(Figure(f"figures/{name}", caption, alt=alt))


def tracking_section(ctx: ReportContext, runs: list[Run], groups: list) -> list[RunMetrics]:
    """r(t), y(t) and e(t) per reference (Figs. 5, 11-13) and the table of error norms."""
    if not runs:
        return []
    ctx.blocks.append(Heading("Tracking", 2, "tracking"))
    ctx.blocks.append(Paragraph("Reference r(t) and output y(t) of every run, grouped by reference "
                                "(the paper's Figs. 5 and 11-13), with the tracking error "
                                "e = y - r below."))
    for g in groups:
        name = ctx.names.take("tracking", _ref_slug(g.reference), g.actuator or "")
        F.tracking_figure(
            ctx.fig_dir / name, references=_distinct_references(g.runs),
            outputs=[F.Curve(f"y(t): {ctx.style(r)[0]}", r.t, r.y, ctx.style(r)[1]) for r in g.runs],
            errors=[F.Curve(f"e(t): {ctx.style(r)[0]}", r.t, r.y - r.r, ctx.style(r)[1])
                    for r in g.runs],
            t_unit=g.t_unit, y_unit=g.y_unit, title=f"Tracking, {g.title}")
        ctx.figure("tracking", name, f"Tracking, {g.title}: r(t) and y(t) "
                   f"[{g.y_unit or NA}] against t [{g.t_unit or NA}].", alt=f"tracking {g.title}")
        _control_figure(ctx, g)
    rows = []
    for run in runs:
        m = tracking_metrics(run.t, run.y, run.r)
        rows.append(RunMetrics(run=run.label, controller=run.controller_name,
                               plant=run.plant_name, reference=run.reference,
                               role=run.role, unit=run.units.get("y") or NA,
                               rms_error=m.rms_error, max_error=m.max_error, iae=m.iae))
    ctx.blocks.append(Table(
        headers=("run", "controller", "plant", "reference", "role", "unit", "RMS error",
                 "max error", "IAE [unit s]"),
        rows=tuple((r.run, r.controller, r.plant, r.reference, r.role, r.unit,
                    fmt(r.rms_error, ".6g"), fmt(r.max_error, ".6g"), fmt(r.iae, ".6g"))
                   for r in rows),
        caption="Tracking error norms per run (e = y - r; IAE by the rectangle rule).",
        code_columns=frozenset({0}), numeric_columns=frozenset({6, 7, 8})))
    return rows


def _control_figure(ctx: ReportContext, g) -> None:
    """u(t) of every run of a reference group, against the saturation limits it ran with."""
    name = ctx.names.take("u", _ref_slug(g.reference), g.actuator or "")
    F.control_figure(
        ctx.fig_dir / name, curves=[F.Curve(f"u(t): {ctx.style(r)[0]}", r.t, r.columns["u"],
                                            ctx.style(r)[1]) for r in g.runs],
        limits=[u_limits(r) for r in g.runs], t_unit=g.t_unit,
        unit=_unit_label([r.units.get("u") for r in g.runs]), title=f"Control effort, {g.title}")
    ctx.figure("u", name, f"Control effort u(t), {g.title}, against the saturation limits each "
               "run was simulated with.", alt=f"control effort {g.title}")


_PAIRING_TEXT = (
    "Runs are paired when they share the controller (sha256 recorded in the log), the "
    "reference and the actuator, and differ in plant. Group 1 (without un-modelled "
    "dynamics) is the run whose plant is a file the controller was designed from "
    "(sha256 in the controller's provenance, when the controller is given); else the "
    "only run with a *catI* plant file; else the first given. RTD(t) = y_II(t) - y_I(t), "
    "alpha_I = RMS(y_I - r), alpha_II = RMS(y_II - y_I), NRTE = alpha_II / alpha_I x 100 % "
    "(eq. 17-18).")


def _pair_metrics(ctx: ReportContext, pairs: list) -> list[PairMetrics]:
    rows = []
    for p in pairs:
        try:
            value = nrte(p.g1.y, p.g2.y, p.g1.r)
        except DataError:
            value = float("nan")
            ctx.notes.append(f"{p.g1.label}: alpha_I is zero, NRTE is undefined.")
        rows.append(PairMetrics(
            controller=p.g1.controller_name, reference=p.g1.reference, group1=p.g1.label,
            group2=p.g2.label, rule=p.rule, unit=p.g1.units.get("y") or NA,
            alpha_I=alpha_I(p.g1.y, p.g1.r), alpha_II=alpha_II(p.g2.y, p.g1.y),
            nrte_percent=value))
    return rows


def _pair_table(rows: list[PairMetrics]) -> Table:
    return Table(
        headers=("controller", "reference", "Group 1 run", "Group 2 run", "Group 1 by",
                 "unit", "alpha_I", "alpha_II", "NRTE [%]"),
        rows=tuple((r.controller, r.reference, r.group1, r.group2, r.rule, r.unit,
                    fmt(r.alpha_I, ".6g"), fmt(r.alpha_II, ".6g"), fmt(r.nrte_percent, ".4f"))
                   for r in rows),
        caption="NRTE: normalized relative tracking error, eq. (17)-(18).",
        code_columns=frozenset({2, 3}), numeric_columns=frozenset({6, 7, 8}))


def _rtd_figure(ctx: ReportContext, g, pairs: list) -> None:
    members = set(map(id, g.runs))
    gp = [p for p in pairs if id(p.g1) in members]
    if not gp:
        return
    name = ctx.names.take("rtd", _ref_slug(g.reference), g.actuator or "")
    curves = [F.Curve(f"{F.kind_label(p.g1.controller_kind)}: "
                      f"{F.plant_label(_meta_str(p.g2.meta, 'plant', 'path'))} - "
                      f"{F.plant_label(_meta_str(p.g1.meta, 'plant', 'path'))}", p.g1.t,
                      rtd(p.g2.y, p.g1.y), {"color": ctx.style(p.g1)[1].get("color", "C0")})
              for p in gp]
    F.signals_figure(ctx.fig_dir / name, curves=curves, t_unit=g.t_unit,
                     quantity="RTD(t) = y_with - y_without", unit=g.y_unit,
                     title=f"Relative tracking deviation, {g.title}")
    ctx.figure("rtd", name, f"RTD(t) = y with minus y without un-modelled dynamics, {g.title} "
               "(Fig. 6).", alt=f"RTD {g.title}")


def _uie_figures(ctx: ReportContext, g) -> None:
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
            label = f"{ctx.style(r)[0]}, {_short_role(r.role)}" + (f" [{u}]" if mixed else "")
            curves.append(F.Curve(label, r.t, r.columns[col], ctx.style(r)[1]))
        name = ctx.names.take(col, _ref_slug(g.reference), g.actuator or "")
        What = f"{what[0].upper()}{what[1:]}"
        F.signals_figure(ctx.fig_dir / name, curves=curves, t_unit=g.t_unit,
                         quantity=quantity, unit=_unit_label(units), title=f"{What}, {g.title}")
        ctx.figure(col, name, f"{What} ({col}) of the UIE-LQG runs, with and without un-modelled "
                   f"dynamics, {g.title} (Fig. {fig_no}).", alt=f"{col} {g.title}")
    if not uie:
        ctx.notes.append(f"{g.title}: no UIE-LQG run, so no d_e_hat (Fig. 7) or u_c (Fig. 8) figure.")


def unmodelled_section(ctx: ReportContext, runs: list[Run], groups: list,
                       pairs: list) -> list[PairMetrics]:
    """Pairs with and without un-modelled dynamics: NRTE table, RTD, d_e_hat and u_c (Figs. 6-8)."""
    if not runs:
        return []
    ctx.blocks.append(Heading("Un-modelled dynamics", 2, "unmodelled"))
    ctx.blocks.append(Paragraph(_PAIRING_TEXT))
    rows = _pair_metrics(ctx, pairs)
    if rows:
        ctx.blocks.append(_pair_table(rows))
    else:
        ctx.blocks.append(Paragraph("No pair of runs with and without un-modelled dynamics was "
                                    "found, so there is no RTD, NRTE or Fig. 6-8 comparison."))
    for g in groups:
        _rtd_figure(ctx, g, pairs)
        _uie_figures(ctx, g)
    return rows


def margins_section(ctx: ReportContext, ctrls: list[ControllerInput], plant: Path | None,
                    numbers: dict) -> list[ControllerMetrics]:
    """Loop margins and the small-gain test of each controller on the plant, table then figures."""
    if not ctrls:
        if plant is not None:
            ctx.notes.append("A plant was given without any controller: no margins computed.")
        return []
    ctx.blocks.append(Heading("Loop margins and robustness", 2, "margins"))
    if plant is None:
        ctx.blocks.append(Paragraph("No plant was given, so no margins were computed."))
        return []
    ctx.blocks.append(Paragraph(
        f"The loop is broken at the plant input (L = -G_uy P) on {Path(plant).name}. "
        "GM and PM follow MATLAB's margin; the delay margin is the smallest extra loop "
        "delay that destabilizes the loop. The small-gain test is (A.16): "
        "|M(jw)| < |1 + 1/(H P_n)| with M = P/P_n - 1; its margin is the smallest gap."))
    rows, fig_blocks = [], []
    for c in ctrls:
        m, rob = numbers[id(c)]
        row, figs = _controller_section(c, m, rob, Path(plant), ctx.fig_dir, ctx.names,
                                        ctx.colours.get(c.sha256, "C0"))
        rows.append(row)
        for kind, fname, caption in figs:
            ctx.figures[kind].append(ctx.fig_dir / fname)
            fig_blocks.append(Figure(f"figures/{fname}", caption, alt=caption))
    # The table first, then the figures it summarizes.
    ctx.blocks.append(_margins_table(rows))
    ctx.blocks += fig_blocks
    return rows


def step_section(ctx: ReportContext, runs: list[Run]) -> list[tuple[str, object]]:
    """MATLAB ``stepinfo`` metrics for every step of every run whose reference has steps.

    Returns ``(run label, StepMetrics)`` pairs; runs without a step (high-lift) are left out,
    and the section is omitted when no run has one.
    """
    from ..simulation.step_metrics import find_steps, stepinfo

    rows = []
    for run in runs:
        if find_steps(run.r).size:
            rows += [(run.label, m) for m in stepinfo(run.t, run.y, run.r, source=str(run.path))]
    if not rows:
        return rows
    ctx.blocks.append(Heading("Step response", 2, "steps"))
    ctx.blocks.append(Paragraph(
        "For every step of a run's reference (a jump within one sample larger than 1 % of its "
        "range): rise time 10-90 %, settling time to 2 %, overshoot and undershoot in % of the "
        "step in y, peak and peak time, steady-state error r - y at the end of the segment "
        "(times from the step instant), as MATLAB's stepinfo."))
    ctx.blocks.append(Table(
        headers=("run", "step at [s]", "r before -> after", "rise time [s]", "settling time [s]",
                 "overshoot [%]", "undershoot [%]", "peak", "peak time [s]",
                 "steady-state error"),
        rows=tuple((label, fmt(m.step_time, ".6g"), f"{fmt(m.r_before, '.4g')} -> "
                    f"{fmt(m.r_after, '.4g')}", fmt(m.rise_time, ".4g"),
                    fmt(m.settling_time, ".4g"), fmt(m.overshoot, ".4g"),
                    fmt(m.undershoot, ".4g"), fmt(m.peak, ".6g"), fmt(m.peak_time, ".4g"),
                    fmt(m.steady_state_error, ".4g")) for label, m in rows),
        caption="Step metrics per step of the reference (atbmw stepinfo).",
        code_columns=frozenset({0}), numeric_columns=frozenset({1, 3, 4, 5, 6, 7, 8, 9})))
    return rows
