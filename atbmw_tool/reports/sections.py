"""The time-domain parts of an actuator's section: tracking, un-modelled dynamics, effort.

Each builder appends blocks to a `ReportContext`, queues the figures it needs
(drawn later, possibly in parallel: `atbmw_tool.reports.render`) and returns the table
rows it computed. Runs and controllers are named by `atbmw_tool.reports.naming`;
colours, line styles and markers come from the report's
`VisualLanguage`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..simulation.metrics import alpha_I, alpha_II, nrte, rtd, tracking_metrics
from .figures import Column, Curve, Panel, plant_label, reduced
from .render import FigureJob
from .results import PairMetrics, RunMetrics
from .runs import _meta_str
from .styles import u_limits
from .tables import NA, Figure, Heading, Paragraph, Table, fmt
from .visual import MAX_CURVES, REFERENCE_COLOUR, GUIDE_COLOUR

__all__ = ["ReportContext", "FIGURE_KINDS", "tracking_section", "unmodelled_section",
           "effort_section", "saturated_intervals", "anchor", "actuator_title", "pair_rows"]

#: Line width of signals that carry noise (errors, effort, the UIE's estimates): thin and
#: solid or dashed, never dotted, so the noise reads as a band and not as a texture.
NOISY_WIDTH = 0.8
FIGURE_KINDS = ("overview", "tracking", "rtd", "uie", "u", "loop", "small_gain", "step",
                "wind_tunnel", "sweep")


def actuator_title(actuator) -> str:
    """``"Actuator B"``; runs that record no actuator are ``"Runs without an actuator"``."""
    return f"Actuator {actuator}" if actuator else "Runs without an actuator"


_title = actuator_title


def anchor(*parts: str) -> str:
    """An HTML id from text: ``anchor("actuator", "B")`` -> ``"actuator-b"``."""
    text = "-".join(p for p in parts if p)
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


class _Names:
    """Unique, filesystem-safe figure file names."""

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


@dataclass(eq=False)
class ReportContext:
    """What the section builders share."""

    fig_dir: Path
    vl: object = None  # VisualLanguage
    run_ref: dict = field(default_factory=dict)  # id(run) -> ControllerRef
    blocks: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    names: _Names = field(default_factory=_Names)
    figures: dict = field(default_factory=lambda: {k: [] for k in FIGURE_KINDS})
    pool: object = None  # FigurePool: figures are drawn as they are queued

    def ref(self, run):
        return self.run_ref[id(run)]

    def run_name(self, run) -> str:
        return f"{self.ref(run).label} \u00b7 {self.plant(run)}"

    @staticmethod
    def plant(run) -> str:
        return plant_label(_meta_str(run.meta, "plant", "path"))

    def colour(self, ref) -> str:
        return self.vl.colour(ref.key)

    def rank(self, label: str) -> int:
        """A controller's place in the visual language's order (tables follow it)."""
        order = [k.split(":", 1)[1] for k, _ in self.vl.colours]
        return order.index(label) if label in order else len(order)

    def style(self, run, noisy: bool = False) -> dict:
        """The run's colour and line style; ``noisy`` signals (e, u, the UIE's) drawn thin."""
        style = {"color": self.colour(self.ref(run)), "ls": self.vl.line_style(self.plant(run))}
        return {**style, "lw": NOISY_WIDTH} if noisy else style

    def figure(self, kind: str, name: str, function: str, caption: str, **kwargs) -> None:
        """Queue ``function(fig_dir/name, **kwargs)`` and add the figure to the page."""
        path = self.fig_dir / name
        job = FigureJob(function, path, kwargs)
        if self.pool is not None:
            self.pool.submit(job)
        else:  # no pool (a section built on its own): draw now
            from .render import _run

            _run(job)
        self.figures[kind].append(path)
        self.blocks.append(Figure(f"figures/{name}", caption, alt=caption))


def _by_controller(ctx, runs) -> list:
    """``[(ref, [runs])]`` in the visual language's controller order."""
    groups: dict = {}
    for r in runs:
        groups.setdefault(ctx.ref(r).ident, (ctx.ref(r), []))[1].append(r)
    order = [k for k, _ in ctx.vl.colours]
    return sorted(groups.values(), key=lambda g: order.index(g[0].key) if g[0].key in order else 99)


def _chunks(items, size=MAX_CURVES):
    return [items[i:i + size] for i in range(0, len(items), size)] or [[]]


def _style_legend(ctx, runs, *, reference: bool = True) -> list:
    entries = [("r(t), the reference", {"color": REFERENCE_COLOUR, "ls": "-", "lw": 0.9})] \
        if reference else []
    for p in dict.fromkeys(ctx.plant(r) for r in runs):
        entries.append((f"on {p}", {"color": GUIDE_COLOUR, "ls": ctx.vl.line_style(p), "lw": 1.4}))
    return entries


def _distinct_refs(runs) -> list:
    kept = []
    for run in sorted(runs, key=lambda r: -r.t.size):
        n = run.t.size
        if not any(np.array_equal(k.t[:n], run.t) and np.array_equal(k.r[:n], run.r) for k in kept):
            kept.append(run)
    return kept


# ----------------------------------------------------------------- tracking

def tracking_section(ctx: ReportContext, actuator, groups, pairs_nrte: dict) -> list[RunMetrics]:
    """r, y and e per controller (small multiples; Figs. 5, 11-13) and the error norms."""
    rows = []
    ctx.blocks.append(Heading(f"{_title(actuator)}: tracking", 3, anchor("actuator", actuator or "runs", "tracking")))
    for g in groups:
        unit = g.y_unit or NA
        panel_rows = []
        for ref, runs in _by_controller(ctx, g.runs):
            for part in _chunks(runs):
                refs = [reduced(Curve("r(t)", k.t, k.r, {"color": REFERENCE_COLOUR, "lw": 0.9},
                                      "reference", "ref")) for k in _distinct_refs(part)]
                ys = [reduced(Curve(ctx.plant(r), r.t, r.y, ctx.style(r), ref.key)) for r in part]
                es = [reduced(Curve(ctx.plant(r), r.t, r.y - r.r, ctx.style(r, noisy=True), ref.key))
                      for r in part]
                rms = ", ".join(f"{fmt(tracking_metrics(r.t, r.y, r.r).rms_error, '.3g')} "
                                f"({ctx.plant(r)})" for r in part)
                n = pairs_nrte.get(ref.ident)
                head = (f"NRTE {fmt(n, '.3g')} % \u00b7 " if n is not None else "") + f"RMS e {rms} {unit}"
                colour = ctx.colour(ref)
                panel_rows.append([Panel(ref.label, tuple(refs + ys), colour),
                                   Panel(head, tuple(es), colour, hlines=((0.0, "zero"),))])
        name = ctx.names.take("tracking", actuator or "", _slug(g.reference))
        ctx.figure("tracking", name, "time_figures.panels_figure",
                   f"Tracking on actuator {actuator or '-'}, reference {g.reference}: r(t) and y(t) "
                   f"per controller (left) and the error e = y - r on one shared scale (right), "
                   f"each plant in its line style.",
                   rows=panel_rows, columns=[Column(f"r, y [{unit}]"), Column(f"e = y - r [{unit}]")],
                   x_label=f"time t [{g.t_unit or 's'}]",
                   title=f"Tracking, actuator {actuator or '-'}, reference {g.reference}",
                   legend=_style_legend(ctx, g.runs))
        for run in g.runs:
            m = tracking_metrics(run.t, run.y, run.r)
            rows.append(RunMetrics(run=ctx.run_name(run), controller=ctx.ref(run).label,
                                   plant=ctx.plant(run), reference=run.reference, role=run.role,
                                   unit=run.units.get("y") or NA, rms_error=m.rms_error,
                                   max_error=m.max_error, iae=m.iae, actuator=actuator))
    rows.sort(key=lambda r: (ctx.rank(r.controller), r.reference, r.plant))
    ctx.blocks.append(Table(
        headers=("controller", "plant", "reference", "group", "RMS error", "max |error|",
                 "IAE [unit s]", "unit"),
        rows=tuple((r.controller, r.plant, r.reference, r.role.split(" (")[0], fmt(r.rms_error, ".4g"),
                    fmt(r.max_error, ".4g"), fmt(r.iae, ".4g"), r.unit) for r in rows),
        caption="Tracking error norms per run (e = y - r; IAE by the rectangle rule).",
        numeric_columns=frozenset({4, 5, 6})))
    return rows


def _slug(reference: str) -> str:
    if "/" in reference or "\\" in reference:
        return Path(reference.split(":")[0]).stem
    return reference


# ----------------------------------------------------------------- un-modelled dynamics

def pair_rows(ctx: ReportContext, pairs: list) -> list[PairMetrics]:
    """eq. (17)-(18) for every pair."""
    rows = []
    for p in pairs:
        try:
            value = nrte(p.g1.y, p.g2.y, p.g1.r)
        except DataError:
            value = float("nan")
            ctx.notes.append(f"{ctx.run_name(p.g1)}: alpha_I is zero, NRTE is undefined.")
        rows.append(PairMetrics(
            controller=ctx.ref(p.g1).label, reference=p.g1.reference, group1=ctx.run_name(p.g1),
            group2=ctx.run_name(p.g2), rule=p.rule, unit=p.g1.units.get("y") or NA,
            alpha_I=alpha_I(p.g1.y, p.g1.r), alpha_II=alpha_II(p.g2.y, p.g1.y), nrte_percent=value,
            actuator=p.g1.actuator))
    return rows


def unmodelled_section(ctx: ReportContext, actuator, groups, pairs, rows) -> None:
    """NRTE table, RTD(t) (Fig. 6), and the UIE's d_e_hat and u_c (Figs. 7, 8)."""
    ctx.blocks.append(Heading(f"{_title(actuator)}: un-modelled dynamics", 3,
                              anchor("actuator", actuator or "runs", "unmodelled")))
    if rows:
        rows = sorted(rows, key=lambda r: (ctx.rank(r.controller), r.reference))
        ctx.blocks.append(Table(
            headers=("controller", "reference", "Group 1 (without)", "Group 2 (with)", "alpha_I",
                     "alpha_II", "NRTE [%]", "unit"),
            rows=tuple((r.controller, r.reference, r.group1.split(" \u00b7 ")[-1],
                        r.group2.split(" \u00b7 ")[-1], fmt(r.alpha_I, ".4g"), fmt(r.alpha_II, ".4g"),
                        fmt(r.nrte_percent, ".4g"), r.unit) for r in rows),
            caption="NRTE = alpha_II / alpha_I x 100 %, alpha_I = RMS(y_I - r), alpha_II = "
                    "RMS(y_II - y_I) (eq. 17-18): how much the un-modelled dynamics move the output.",
            numeric_columns=frozenset({4, 5, 6})))
    else:
        ctx.blocks.append(Paragraph("No pair of runs with and without un-modelled dynamics: no "
                                    "NRTE, RTD or Fig. 6-8 comparison."))
    for g in groups:
        members = set(map(id, g.runs))
        gp = [p for p in pairs if id(p.g1) in members]
        if gp:
            _rtd_figure(ctx, actuator, g, gp, {r.group1: r.nrte_percent for r in rows})
        _uie_figure(ctx, actuator, g)


def _rtd_figure(ctx, actuator, g, gp, nrte_by_run) -> None:
    order = [k for k, _ in ctx.vl.colours]
    gp = sorted(gp, key=lambda p: order.index(ctx.ref(p.g1).key) if ctx.ref(p.g1).key in order else 99)
    curves = [reduced(Curve(f"{ctx.ref(p.g1).label} (NRTE {fmt(nrte_by_run.get(ctx.run_name(p.g1)), '.3g')} %)",
                            p.g1.t, rtd(p.g2.y, p.g1.y),
                            {"color": ctx.colour(ctx.ref(p.g1)), "ls": "-"}, ctx.ref(p.g1).key))
              for p in gp]
    unit = g.y_unit or NA
    for i, part in enumerate(_chunks(curves)):
        name = ctx.names.take("rtd", actuator or "", _slug(g.reference))
        ctx.figure("rtd", name, "time_figures.curves_figure",
                   f"RTD(t) = y_II(t) - y_I(t), actuator {actuator or '-'}: the output with minus "
                   f"without the un-modelled dynamics, per controller, in {unit} (Fig. 6).",
                   curves=part, x_label=f"time t [{g.t_unit or 's'}]",
                   y_label=f"RTD = y_II - y_I [{unit}]", hlines=((0.0, "zero"),),
                   title=f"Deviation due to the un-modelled dynamics, actuator {actuator or '-'}")


def _uie_figure(ctx, actuator, g) -> None:
    uie = [r for r in g.runs if r.is_uie and "d_e_hat" in r.columns and "u_c" in r.columns]
    if not uie:
        return
    rows = []
    for ref, runs in _by_controller(ctx, uie):
        for part in _chunks(runs):
            colour = ctx.colour(ref)
            rows.append([Panel(f"{ref.label}: {what}", tuple(
                reduced(Curve(ctx.plant(r), r.t, r.columns[col], ctx.style(r, noisy=True), ref.key))
                for r in part),
                colour, hlines=((0.0, "zero"),)) for col, what in (
                ("d_e_hat", "UIE estimate d_e_hat (Fig. 7)"), ("u_c", "LQG part u_c (Fig. 8)"))])
    units = {r.units.get("u") for r in uie} - {None}
    unit = ", ".join(sorted(units)) or NA
    name = ctx.names.take("uie", actuator or "", _slug(g.reference))
    ctx.figure("uie", name, "time_figures.panels_figure",
               f"The UIE-LQG's estimate of the equivalent unknown input d_e_hat(t) (Fig. 7) and its "
               f"LQG component u_c(t) (Fig. 8), actuator {actuator or '-'}, per plant.",
               rows=rows, columns=[Column(f"d_e_hat [{unit}]"), Column(f"u_c [{unit}]")],
               x_label=f"time t [{g.t_unit or 's'}]",
               title=f"UIE signals, actuator {actuator or '-'}, reference {g.reference}",
               legend=_style_legend(ctx, uie, reference=False))


# ----------------------------------------------------------------- effort

def saturated_intervals(t, u, limits, *, max_intervals: int = 200) -> tuple:
    """``(t0, t1)`` intervals where ``u`` sits on a limit; close ones merged to at most
    ``max_intervals`` (short gaps first), so shading stays cheap.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(6.0); u = np.array([0, 1, 1, 0, -1, 0.0])
    >>> saturated_intervals(t, u, (-1.0, 1.0))
    ((1.0, 3.0), (4.0, 5.0))
    """
    if limits is None:
        return ()
    lo, hi = limits
    tol = 1e-9 * max(hi - lo, 1e-300)
    on = (u <= lo + tol) | (u >= hi - tol)
    if not on.any():
        return ()
    edges = np.diff(np.concatenate([[0], on.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    t_end = np.append(t, t[-1] + (t[-1] - t[-2] if t.size > 1 else 0.0))
    iv = [[float(t[a]), float(t_end[b])] for a, b in zip(starts, ends)]
    while len(iv) > max_intervals:
        gaps = [iv[k + 1][0] - iv[k][1] for k in range(len(iv) - 1)]
        k = int(np.argmin(gaps))
        iv[k][1] = iv[k + 1][1]
        del iv[k + 1]
    return tuple(tuple(x) for x in iv)


def effort_section(ctx: ReportContext, actuator, groups) -> list[dict]:
    """u(t) per controller; limits drawn only when the runs had them, saturated time shaded."""
    ctx.blocks.append(Heading(f"{_title(actuator)}: control effort", 3, anchor("actuator", actuator or "runs", "effort")))
    rows = []
    for g in groups:
        panel_rows = []
        for ref, runs in _by_controller(ctx, g.runs):
            for part in _chunks(runs):
                lims = {u_limits(r) for r in part} - {None}
                shade, parts = [], []
                for r in part:
                    u = r.columns["u"]
                    iv = saturated_intervals(r.t, u, u_limits(r))
                    shade += iv
                    frac = float(np.mean((u <= u_limits(r)[0] + 1e-9) | (u >= u_limits(r)[1] - 1e-9))) \
                        if u_limits(r) else float("nan")
                    rows.append({"controller": ref.label, "plant": ctx.plant(r),
                                 "max_abs_u": float(np.max(np.abs(u))), "limits": u_limits(r),
                                 "saturated_fraction": frac, "unit": r.units.get("u") or NA})
                    parts.append(f"{fmt(rows[-1]['max_abs_u'], '.3g')} ({ctx.plant(r)})")
                hl = tuple((v, f"limit {v:g}") for lim in sorted(lims) for v in lim)
                title = f"{ref.label}: max |u| " + ", ".join(parts)
                if lims:
                    title += f"; saturated {fmt(100 * np.nanmax([x['saturated_fraction'] for x in rows[-len(part):]]), '.3g')} % of the time"
                panel_rows.append([Panel(title, tuple(
                    reduced(Curve(ctx.plant(r), r.t, r.columns["u"], ctx.style(r, noisy=True), ref.key))
                    for r in part), ctx.colour(ref), shade=tuple(shade), hlines=hl)])
        unit = ", ".join(sorted({r.units.get("u") for r in g.runs} - {None})) or NA
        any_lim = any(u_limits(r) for r in g.runs)
        name = ctx.names.take("u", actuator or "", _slug(g.reference))
        ctx.figure("u", name, "time_figures.panels_figure",
                   f"Control effort u(t) per controller, actuator {actuator or '-'}, on one shared "
                   "scale" + ("; the saturation limits each run had are drawn and the time on a "
                              "limit is shaded." if any_lim else "; the runs had no saturation limits."),
                   rows=panel_rows, columns=[Column(f"u [{unit}]")],
                   x_label=f"time t [{g.t_unit or 's'}]", size=(8.4, 1.25),
                   title=f"Control effort, actuator {actuator or '-'}, reference {g.reference}",
                   legend=_style_legend(ctx, g.runs, reference=False))
    rows.sort(key=lambda r: (ctx.rank(r["controller"]), r["plant"]))
    ctx.blocks.append(Table(
        headers=("controller", "plant", "max |u|", "saturation limits", "time saturated [%]", "unit"),
        rows=tuple((r["controller"], r["plant"], fmt(r["max_abs_u"], ".4g"),
                    f"[{r['limits'][0]:g}, {r['limits'][1]:g}]" if r["limits"] else "none",
                    fmt(100 * r["saturated_fraction"], ".3g") if r["limits"] else NA, r["unit"])
                   for r in rows),
        caption="Peak effort and the time spent on a saturation limit per run.",
        numeric_columns=frozenset({2, 4})))
    return rows
