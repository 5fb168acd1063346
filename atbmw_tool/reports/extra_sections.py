"""The sections after the actuators: identification, the wind tunnel, the sweep.

* ``--identified MODEL.yaml ...``: model specs with an ``identification:`` block (written by
  ``atbmw identify``): parameters with their standard deviations, fit %, residual tests.
* ``--wind-tunnel DIR``: the output of the paper stage ``wind-tunnel`` (``table_VII.csv``,
  ``table_VIII.csv``, and the Case 2 runs under ``runs/``): Tables VII and VIII with the
  printed values, a figure of both, and Figs. 10-13.
* ``--sweep DIR``: a sweep directory (``atbmw sweep``): the yield, quantiles and worst
  cases, and histograms of its metrics.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..errors import DataError
from .figures import Column, Curve, Panel, plant_label
from .tables import NA, Bullets, Heading, Paragraph, Table, fmt
from .visual import NEUTRAL_COLOUR, controller_key

__all__ = ["check_wind_tunnel_dir", "identification_section", "wind_tunnel_section",
           "sweep_section", "load_identified"]

_TABLES = ("table_VII", "table_VIII")


# ----------------------------------------------------------------- identification

def load_identified(paths) -> list:
    """``(path, spec)`` of each identified model; a model without identification is a DataError."""
    from ..io.convert import load_spec

    out = []
    for p in paths:
        _, spec = load_spec(p, expect=("state_space",))
        if getattr(spec, "identification", None) is None:
            raise DataError("this model records no identification", source=str(p),
                            field="identification", hint="give models written by 'atbmw identify'")
        out.append((Path(p), spec))
    return out


def _ident_value(ident, *keys):
    for k in keys:
        ident = ident.get(k) if isinstance(ident, dict) else getattr(ident, k, None)
        if ident is None:
            return None
    return ident


def identification_section(ctx, models) -> None:
    """A table of every identified model: parameters +- std, fit %, residual tests."""
    ctx.blocks.append(Heading("Identification", 2, "identification"))
    rows = []
    for path, spec in models:
        ident = spec.identification
        ident = ident.model_dump() if hasattr(ident, "model_dump") else dict(ident)
        params = ident.get("parameters") or {}
        text = ", ".join(f"{k} = {fmt(v.get('value'), '.5g')} \u00b1 {fmt(v.get('std'), '.2g')}"
                         + (" (fixed)" if v.get("fixed") else "") for k, v in params.items())
        fit = ident.get("fit_percent") or {}
        tests = ident.get("residual_tests") or {}
        passed = [k for k in ("autocorrelation", "cross_correlation")
                  if isinstance(tests.get(k), dict) and tests[k].get("passed")]
        rows.append((spec.name or plant_label(str(path)), str(ident.get("structure", NA)), text,
                     fmt(_ident_value(fit, "estimation", "simulation"), ".4g"),
                     fmt(_ident_value(fit, "validation", "simulation"), ".4g"),
                     f"{len(passed)}/2 pass", "yes" if ident.get("success") else "NO"))
    ctx.blocks.append(Paragraph(
        "Prediction-error identification (atbmw identify): each parameter with its standard "
        "deviation, the fit % = 100 (1 - NRMSE) of the simulated output on the estimation and "
        "validation logs, and the residual whiteness and input cross-correlation tests (99 % band)."))
    ctx.blocks.append(Table(
        headers=("model", "structure", "parameters \u00b1 std", "fit % (estimation)",
                 "fit % (validation)", "residual tests", "converged"),
        rows=tuple(rows), caption="Identified models.", numeric_columns=frozenset({3, 4})))


# ----------------------------------------------------------------- wind tunnel

def check_wind_tunnel_dir(directory) -> Path:
    """The directory, refused unless it holds ``table_VII.csv`` and ``table_VIII.csv``."""
    d = Path(directory)
    if not d.is_dir():
        raise DataError("not an existing directory", source=str(d), field="--wind-tunnel",
                        hint="give the output directory of 'atbmw paper --stage wind-tunnel'")
    for name in _TABLES:
        if not (d / f"{name}.csv").is_file():
            raise DataError(f"{name}.csv is missing", source=str(d), field="--wind-tunnel",
                            hint="give the output directory of 'atbmw paper --stage wind-tunnel'")
    return d


def _read_csv(path: Path) -> tuple[list, list]:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise DataError(f"cannot read the table ({exc})", source=str(path)) from None
    if not rows:
        raise DataError("the table is empty", source=str(path))
    return rows[0], rows[1:]


def _nrte_table(path: Path, title: str, notes: list) -> tuple[Table, dict]:
    """Regenerated (printed) NRTE per test and actuator, and ``{test: {actuator: value}}``."""
    head, body = _read_csv(path)
    acts = [h[:-4] for h in head if h.endswith(" [%]") and "printed" not in h]
    values, cells = {}, []
    for row in body:
        rec = dict(zip(head, row))
        test = rec.get(head[0], "")
        values[test] = {}
        line = [test]
        for a in acts:
            try:
                v = float(rec.get(f"{a} [%]", "nan"))
            except ValueError:
                v = float("nan")
            values[test][a] = v
            line.append(f"{fmt(v, '.3g')} ({rec.get(f'{a} printed [%]', '-')})")
        cells.append(tuple(line))
    table = Table(headers=("test",) + tuple(f"{a} [%]" for a in acts), rows=tuple(cells),
                  caption=f"{title}: regenerated NRTE, the printed value in parentheses. " + " ".join(notes),
                  numeric_columns=frozenset(range(1, len(acts) + 1)))
    return table, values


def _md_notes(path: Path) -> list:
    if not path.is_file():
        return []
    return [line[2:].strip() for line in path.read_text(encoding="utf-8").splitlines()
            if line.startswith("- Gate")]


def wind_tunnel_section(ctx, directory: Path, test_refs: dict) -> None:
    """Tables VII and VIII, their figure, and Figs. 10-13 (from the Case 2 runs, when present)."""
    ctx.blocks.append(Heading("Wind tunnel", 2, "wind-tunnel"))
    ctx.blocks.append(Paragraph(
        "The wind-tunnel experiments of Section V in simulation: Case 1 (the high-lift "
        "reference) for every actuator under Tests A (UIE-LQG of Table II), B (UIE-LQG of Table "
        "V) and C (PID of Table VI), four repeats each, without (Group 1) and with wind (Group 2)."))
    panels, cats = [], []
    for name, title in (("table_VII", "Table VII: NRTE of Group 2 (wind) against Group 1"),
                        ("table_VIII", "Table VIII: NRTE between repeats of Group 1")):
        table, values = _nrte_table(directory / f"{name}.csv", title,
                                    _md_notes(directory / f"{name}.md"))
        ctx.blocks.append(table)
        cats = list(values)
        panels.append({"y_label": f"{title.split(':')[0]}: NRTE [%]", "yscale": "log",
                       "points": _points(ctx, values, test_refs)})
    acts = list(dict.fromkeys(a for p in panels for a in (pt["actuator"] for pt in p["points"])))
    name = ctx.names.take("wind_tunnel_tables")
    ctx.figure("wind_tunnel", name, "time_figures.markers_figure",
               "Tables VII and VIII at a glance: the NRTE of every actuator (marker) under each "
               "test (colour of its controller), log scale.",
               panels=panels, categories=cats, title="Wind tunnel: Tables VII and VIII",
               legend=[(f"actuator {a}", {"color": "0.3", "ls": "none", "marker": ctx.vl.marker(a)})
                       for a in acts])
    _case2(ctx, directory, test_refs)


def _test_letter(text: str) -> str | None:
    t = text.strip()
    return t[5] if t.lower().startswith("test ") and len(t) > 5 else None


def _points(ctx, values, test_refs) -> list:
    out = []
    for test, by_act in values.items():
        letter = _test_letter(test)
        ref = test_refs.get(letter)
        key = ref.key if ref is not None else f"other:test {letter}"
        for a, v in by_act.items():
            out.append({"category": test, "value": v, "key": key, "actuator": a,
                        "colour": ctx.colour(ref) if ref is not None else NEUTRAL_COLOUR,
                        "marker": ctx.vl.marker(a)})
    return out


def _case2(ctx, directory: Path, test_refs: dict) -> None:
    from ..io.logs import read_log
    from ..io.scenario_spec import default_wind_tunnel_spec, load_wind_tunnel_scenario
    from ..simulation.scenarios import lift_coefficient
    from . import wind_tunnel_figures as W

    runs_dir = directory / "runs"
    paths = {(x, g): runs_dir / W.CASE2_RUN.format(test=x, group=g) for x in "ABC" for g in (1, 2)}
    if not all(p.is_file() for p in paths.values()):
        ctx.notes.append("Wind tunnel: no Case 2 runs under runs/, so no Figs. 10-13.")
        return
    logs = {k: read_log(p) for k, p in paths.items()}
    tests = {x: (logs[(x, 1)].column("t"), logs[(x, 1)].column("r"), logs[(x, 1)].column("y"),
                 logs[(x, 2)].column("y")) for x in "ABC"}
    limits = W.shared_limits(tests)
    spec = directory / "wind_tunnel.yaml"
    scenario = load_wind_tunnel_scenario(spec if spec.is_file() else default_wind_tunnel_spec())
    t = logs[("A", 2)].column("t")
    ctx.figure("wind_tunnel", ctx.names.take("fig10_case2_load"), "wind_tunnel_figures.case2_load_figure",
               W.FIGURE_CAPTIONS[W.FIGURE_NAMES[0]], t=t, cl=lift_coefficient(scenario, "case2", t),
               d=logs[("A", 2)].column("d"), unit=logs[("A", 2)].units.get("d") or "V")
    for fig, x in zip(W.FIGURE_NAMES[1:], "ABC"):
        ref = test_refs.get(x)
        key = ref.key if ref is not None else controller_key(*W.TEST_CONTROLLERS[x])
        ctx.figure("wind_tunnel", ctx.names.take(fig[:-4]), "wind_tunnel_figures.case2_test_figure",
                   W.FIGURE_CAPTIONS[fig], test=tests[x], colour=ctx.vl.colour(key),
                   key=key, title=W._TITLES[x], limits=limits,
                   unit=logs[(x, 1)].units.get("y") or "mm")


# ----------------------------------------------------------------- sweep

def sweep_section(ctx, directory: Path, summary: dict, rows: dict) -> None:
    """The sweep's summary, quantiles and worst cases, and histograms of its metrics."""
    from .sweep_report import METRIC_NAMES, _label, _spec_bounds, _summary_blocks

    ctx.blocks.append(Heading("Sweep", 2, "sweep"))
    params = [c for c in rows if c.startswith(("A[", "B[", "C[")) or c in ("extra_lag", "delay")]
    ctx.blocks.append(Paragraph(f"A robustness sweep (atbmw sweep) over {summary['n']} plants"
                                + (f", sampled parameters {', '.join(params)}" if params else "") + "."))
    ctx.blocks += _summary_blocks(summary, params)
    panels = []
    for m in ("nrte", "rms_error", "max_abs_u", "phase_margin", "gain_margin_db", "small_gain_margin"):
        if m not in rows:
            continue
        v = np.asarray(rows[m], dtype=float)
        v = v[np.isfinite(v)]
        if v.size < 2 or np.ptp(v) == 0:
            continue
        counts, edges = np.histogram(v, bins=min(40, max(10, int(np.sqrt(v.size)))))
        x = np.repeat(edges, 2)[1:-1]
        y = np.repeat(counts, 2).astype(float)
        vl = tuple((b, f"spec {b:g}") for b in _spec_bounds(summary, m))
        panels.append(Panel(METRIC_NAMES.get(m, m.replace("_", " ")),
                            (Curve("plants", x, y, {"color": NEUTRAL_COLOUR}, f"other:histogram {m}"),),
                            NEUTRAL_COLOUR, vlines=vl, x_label=_label(m, summary)))
    if not panels:
        return
    cols = 3 if len(panels) > 2 else len(panels)
    grid = [panels[i:i + cols] + [None] * (cols - len(panels[i:i + cols]))
            for i in range(0, len(panels), cols)]
    ctx.figure("sweep", ctx.names.take("sweep_histograms"), "time_figures.panels_figure",
               "Histograms of the sweep's metrics over its plants (counts of plants per bin); a "
               "spec's bound is dashed, or noted at the edge when it lies far beyond the data.",
               rows=grid, columns=[Column("number of plants", shared=False)] * cols,
               x_label="", title="Sweep: distribution of each metric", legend=(),
               size=(3.3, 1.9), sharex=False)
    if summary.get("failures"):
        ctx.blocks.append(Bullets((f"{summary['failures']} plant(s) fail; see the sweep's own "
                                   "report (atbmw report --sweep DIR) for where they fall.",)))
