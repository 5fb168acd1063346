"""The top of a report: a title block, the summary against the gates, the contents, an overview.

The summary has one row per actuator and controller: the key metric (NRTE when the runs
pair with and without un-modelled dynamics, else the RMS tracking error), the margins on
the analysed plant and a verdict against the gates given with ``--spec`` (the sweep's
grammar, ``METRIC OP NUMBER``; see :mod:`atbmw_tool.sweeps.summary`). A gate whose metric
a row does not have (no pair, no loop analysis) does not judge that row, and says so.
"""

from __future__ import annotations

import math
import os
import platform
import sys
from datetime import datetime, timezone

import numpy as np

from .._version import __version__
from .results import SummaryRow
from .sections import actuator_title
from .tables import NA, Heading, Paragraph, Table, Toc, fmt

__all__ = ["title_block", "summary_rows", "summary_section", "contents", "overview_figure",
           "inputs_date"]


def inputs_date(paths) -> str:
    """When the inputs were made: ``SOURCE_DATE_EPOCH`` if set, else the newest input's mtime (UTC).

    Deterministic for given input files, as reproducible builds require.
    """
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    try:
        stamp = float(epoch) if epoch else max(os.stat(p).st_mtime for p in paths)
    except (ValueError, OSError):
        return "unknown"
    return datetime.fromtimestamp(stamp, tz=timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def title_block(title: str, *, runs, refs, plants, actuators, references, extras, date: str) -> list:
    """The title and what was run, when and on what."""
    import matplotlib

    what = [f"{len(runs)} simulation run(s) of {len(refs)} controller(s)"] if runs or refs else []
    if any(actuators):
        what.append("actuators " + ", ".join(str(a) for a in actuators if a))
    if references:
        what.append("references " + ", ".join(sorted(references)))
    if plants:
        what.append(f"loop analysis on {len(plants)} plant(s): " + ", ".join(p.label for p in plants))
    what += extras
    deps = {}
    for r in runs:
        prov = r.meta.get("provenance") if isinstance(r.meta, dict) else None
        if isinstance(prov, dict) and isinstance(prov.get("dependencies"), dict):
            deps.update({str(k): str(v) for k, v in prov["dependencies"].items()})
    on = (f"atbmw_tool {__version__}, numpy {np.__version__}, matplotlib {matplotlib.__version__}, "
          f"Python {sys.version.split()[0]} on {platform.system()} {platform.machine()}")
    if deps:
        on += "; the runs record " + ", ".join(f"{k} {v}" for k, v in sorted(deps.items()))
    return [Heading(title, 1),
            Paragraph("What: " + "; ".join(what) + "."),
            Paragraph(f"When: inputs of {date} (the newest input file; SOURCE_DATE_EPOCH "
                      "overrides). On what: " + on + ".")]


def _worst(values, key=None):
    v = [x for x in values if x is not None and np.isfinite(x)]
    if not v:
        return None
    return max(v) if key is None else min(v, key=key)


#: The controller kind under test when a report holds it beside others (the baselines).
UNDER_TEST = "uie_lqg"


def gates_for(kind, specs, kinds) -> list:
    """The gates that judge a row of controller ``kind``: those naming its kind, and the
    unqualified ones when it is under test (the UIE-LQG beside baselines, else every kind).

    Examples
    --------
    >>> from atbmw_tool.sweeps.summary import Spec
    >>> g = [Spec("nrte", "<=", 6.0, "nrte<=6"), Spec("max_abs_u", "<=", 12.0, "pid: ...", "pid")]
    >>> [s.text for s in gates_for("pid", g, {"uie_lqg", "pid"})], len(gates_for("pid", g, {"pid"}))
    (['pid: ...'], 2)
    """
    under_test = kind == UNDER_TEST or UNDER_TEST not in kinds
    return [s for s in specs if s.kind == kind or (s.kind is None and under_test)]


def _rival(m: dict, mine: dict | None) -> str:
    """A baseline's key metric against the UIE-LQG's of the same actuator."""
    if mine is None:
        return "baseline"
    for key, name in (("nrte", "NRTE"), ("rms_error", "RMS error")):
        a, b = m.get(key), mine.get(key)
        if a is not None and b is not None and np.isfinite(a) and np.isfinite(b) and b > 0:
            return f"baseline: {name} {a / b:.3g}x the UIE-LQG's"
    return "baseline"


def summary_rows(order, *, runs_rows, pair_rows, effort_rows, loop_rows, specs) -> list[SummaryRow]:
    """One :class:`SummaryRow` per (actuator, controller label) of ``order``, judged by the
    gates that apply to its kind (:func:`gates_for`); a baseline beside the UIE-LQG that no
    gate names is shown with its ratio to the UIE-LQG's key metric."""
    rows = []
    kinds = {ref.kind for _, ref in order}
    for act, ref in order:
        def mine(items, get=lambda x: (x.actuator, x.controller)):
            return [x for x in items if get(x) == (act, ref.label)]

        pr, rr = mine(pair_rows), mine(runs_rows)
        g1 = [r for r in rr if str(r.role).startswith("Group 1")] or rr
        er = [e for e in effort_rows if e["actuator"] == act and e["controller"] == ref.label]
        lr = mine(loop_rows)
        m = {"nrte": _worst(p.nrte_percent for p in pr),
             "rms_error": _worst(r.rms_error for r in g1), "max_error": _worst(r.max_error for r in g1),
             "max_abs_u": _worst(e["max_abs_u"] for e in er),
             "saturated_fraction": _worst(e["saturated_fraction"] for e in er if e["limits"]),
             "phase_margin": _worst((r.margins.phase_margin for r in lr), key=abs),
             "gain_margin_db": _worst((r.margins.gain_margin_db for r in lr), key=abs),
             # the smallest over the plants; inf (no crossover on that side) is a value here
             "upward_gain_margin_db": min((r.margins.upward_gain_margin_db for r in lr),
                                          default=None),
             "downward_gain_margin_db": min((r.margins.downward_gain_margin_db for r in lr),
                                            default=None),
             "small_gain_margin": _worst((r.robustness.margin for r in lr
                                          if r.robustness is not None), key=lambda x: x),
             "max_pole_radius": _worst(r.max_pole_radius for r in lr),
             "stable": None if not lr else all(r.margins.stable for r in lr),
             "unit": (rr[0].unit if rr else NA), "plants": ", ".join(r.plant for r in lr),
             "u_unit": er[0].get("unit", NA) if er else NA}
        mine = gates_for(ref.kind, specs, kinds)
        rival = ref.kind != UNDER_TEST and UNDER_TEST in kinds
        verdict, failed = _verdict(m, mine) if mine or not rival else ("baseline", ())
        rows.append(SummaryRow(actuator=act, controller=ref.label, kind=ref.kind, metrics=m,
                               verdict=verdict, failed=failed))
    under = {r.actuator: r.metrics for r in rows if r.kind == UNDER_TEST}
    return [r if r.verdict != "baseline" else SummaryRow(
        actuator=r.actuator, controller=r.controller, kind=r.kind, metrics=r.metrics,
        verdict=_rival(r.metrics, under.get(r.actuator)), failed=()) for r in rows]


def _verdict(m: dict, specs) -> tuple[str, tuple]:
    if not specs:
        return "no gates", ()
    failed, missing = [], []
    for s in specs:
        v = m.get(s.metric)
        if v is None or not np.isfinite(v):
            missing.append(s.text)
        elif not bool(s.passes(np.array([v]))[0]):
            failed.append(f"{s.metric} {fmt(v, '.3g')} (gate {s.text})")
    if m.get("stable") is False:
        failed.insert(0, "closed loop unstable on the analysed plant")
    if failed:
        return "FAIL", tuple(failed)
    return ("not judged" if missing and len(missing) == len(specs) else "pass"), tuple(
        f"not judged: {t}" for t in missing)


def summary_section(rows: list[SummaryRow], specs) -> list:
    """The summary table, first after the title block."""
    gates = ("Gates (--spec): " + ", ".join(s.text for s in specs) + "." if specs else
             "No gates were given (--spec METRIC OP NUMBER, e.g. 'nrte<=6'), so no row is judged.")
    blocks = [Heading("Summary", 2, "summary"), Paragraph(gates)]
    if not rows:
        blocks.append(Paragraph("No single-actuator run or loop analysis to summarize; a wing "
                                "run's struts and a coupling study are summarized in their own "
                                "sections below."))
        return blocks

    def key_metric(m):
        if m["nrte"] is not None:
            return f"NRTE {fmt(m['nrte'], '.3g')} %"
        return f"RMS e {fmt(m['rms_error'], '.3g')} {m['unit']}" if m["rms_error"] is not None else NA

    def margins(m):
        if m["phase_margin"] is None:
            return NA
        def db(x):
            return fmt(x, ".3g") + (" dB" if x is not None and math.isfinite(x) else "")

        return (f"PM {fmt(m['phase_margin'], '.3g')} deg, GM upward "
                f"{db(m['upward_gain_margin_db'])}, downward "
                f"{db(m['downward_gain_margin_db'])} ({m['plants']})")

    def verdict(r):
        if r.verdict == "not judged":
            return "not judged (" + "; ".join(t.removeprefix("not judged: ") for t in r.failed) + \
                " has no value)"
        if r.verdict.startswith("baseline"):
            return r.verdict
        if r.verdict in ("pass", "no gates"):
            return r.verdict + (f" ({'; '.join(r.failed)})" if r.failed else "")
        return f"{r.verdict}: " + "; ".join(r.failed) if r.failed else r.verdict

    units = {r.metrics["unit"] for r in rows if r.metrics.get("unit") not in (None, NA)}
    y_unit = f" [{units.pop()}]" if len(units) == 1 else " [output unit]"
    u_units = {r.metrics.get("u_unit") for r in rows} - {None, NA}
    u_unit = f" [{u_units.pop()}]" if len(u_units) == 1 else " [input unit]"
    blocks.append(Table(
        headers=("actuator", "controller", "key metric", f"RMS e, Group 1{y_unit}",
                 f"max |u|{u_unit}", "margins", "small gain (A.16) [-]", "closed loop", "verdict"),
        rows=tuple((r.actuator or "-", r.controller, key_metric(r.metrics),
                    fmt(r.metrics["rms_error"], ".3g"), fmt(r.metrics["max_abs_u"], ".3g"),
                    margins(r.metrics), fmt(r.metrics["small_gain_margin"], ".3g"),
                    NA if r.metrics["stable"] is None else
                    ("stable" if r.metrics["stable"] else "UNSTABLE"), verdict(r)) for r in rows),
        caption="One row per actuator and controller: NRTE (eq. 17-18) where the runs pair with "
                "and without un-modelled dynamics, else the RMS error; margins and the small-gain "
                "margin on the analysed plant; the verdict against the gates that apply to the "
                "row (a gate without KIND: judges the UIE-LQG when baselines are beside it, "
                "and each baseline is shown with its ratio to the UIE-LQG).",
        numeric_columns=frozenset({3, 4, 6})))
    return blocks


def contents(sections) -> list:
    """The table of contents: ``sections`` are ``(text, anchor, level)``; the summary first."""
    return [Heading("Contents", 2, "contents"),
            Toc((("Summary", "summary", 1),) + tuple(sections))]


def overview_figure(ctx, rows: list[SummaryRow], specs) -> None:
    """NRTE (or RMS error) and phase margin of every controller, marker per actuator."""
    have_nrte = [r for r in rows if r.metrics["nrte"] is not None]
    metric = "nrte" if have_nrte else "rms_error"
    cats = list(dict.fromkeys(r.controller for r in rows))
    if len(rows) < 2 or len(cats) < 1:
        return
    refs = {(r.actuator, r.controller): r for r in rows}
    key_of = {label: key for key, label in ((k, k.split(":", 1)[1]) for k, _ in ctx.vl.colours)}

    def points(m):
        return [{"category": r.controller, "value": float(r.metrics[m]) if r.metrics[m] is not None
                 else float("nan"), "key": key_of.get(r.controller, f"other:{r.controller}"),
                 "colour": ctx.vl.colour(key_of.get(r.controller, "")), "marker": ctx.vl.marker(r.actuator)}
                for r in refs.values()]

    limits = [(s.bound, s.text) for s in specs if s.metric == metric]
    panels = [{"y_label": "NRTE [%]" if metric == "nrte" else "RMS error", "yscale": "log",
               "points": points(metric), "limits": limits}]
    pm_limits = []
    if any(r.metrics["phase_margin"] is not None for r in rows):
        from ..analysis.loop_check import CheckGates

        # without a --spec on it, the phase margin atbmw check gates by default
        pm = CheckGates().min_phase_margin
        pm_limits = [(s.bound, s.text) for s in specs if s.metric == "phase_margin"] or [
            (pm, f"phase margin >= {pm:g} deg (atbmw check)")]
        panels.append({"y_label": "phase margin [deg]", "yscale": "linear",
                       "points": points("phase_margin"), "limits": pm_limits})
    acts = list(dict.fromkeys(r.actuator for r in rows if any(
        r.metrics[m] is not None for m in (metric, "phase_margin"))))
    legend = [(actuator_title(a), {"color": "0.3", "ls": "none", "marker": ctx.vl.marker(a)})
              for a in acts] + [(f"gate {t}", {"color": "0.45", "ls": "-."})
                                for _, t in limits + pm_limits]
    ctx.blocks.append(Heading("At a glance", 2, "overview"))
    name = ctx.names.take("overview")
    what = "NRTE" if metric == "nrte" else "RMS tracking error"
    ctx.figure("overview", name, "time_figures.markers_figure",
               f"{what} (log scale) and phase margin of every controller: colour per "
               "controller, marker per actuator, the gates dash-dotted.",
               panels=panels, categories=cats, title=f"{what} and phase margin per controller",
               legend=legend)

