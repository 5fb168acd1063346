"""``atbmw report --sweep DIR -o OUT``: histograms of a sweep's metrics and a parameter scatter.

The scatter draws every pair of sampled parameters (or each parameter against NRTE when
only one was sampled): passing plants as small grey dots, failures (unstable, or missing a
``--spec``) as vermillion crosses, and the worst plant in NRTE and in each spec'd metric as a
black star (colours of `atbmw_tool.reports.visual`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..io.atomic import check_output_dir, write_text_atomic
from ..io.sweep_parts import read_rows, read_summary
from .figures import near_data, report_style, save_figure
from .visual import OKABE_ITO
from .html import page, render_blocks
from .tables import Bullets, Figure, Heading, Paragraph, Table, fmt, to_markdown

__all__ = ["SweepReport", "build_sweep_report"]

_HIST_METRICS = ("nrte", "rms_error", "max_error", "max_abs_u", "saturated_fraction",
                 "phase_margin", "gain_margin_db", "small_gain_margin")
#: At most this many parameter pairs are drawn.
MAX_PAIRS = 6


@dataclass(frozen=True)
class SweepReport:
    """What `build_sweep_report` wrote."""

    html: Path
    markdown: Path
    figures: tuple[Path, ...]


def _failed(rows: dict, summary: dict) -> np.ndarray:
    """Failures recomputed from the rows and the summary's specs (its id list is capped)."""
    from ..io.option_text import parse_spec

    ok = rows["stable"].astype(bool).copy()
    for text in summary.get("specs", []):
        spec = parse_spec(text)
        ok &= spec.passes(rows[spec.metric])
    if int((~ok).sum()) != summary["failures"]:
        raise DataError(f"the rows give {int((~ok).sum())} failures, the summary {summary['failures']}",
                        source=str(summary.get("_source", "summary.json")),
                        hint="the summary is stale: rerun the sweep with --resume")
    return ~ok


def _spec_bounds(summary: dict, metric: str) -> list[float]:
    from ..io.option_text import parse_spec

    return [parse_spec(s).bound for s in summary.get("specs", []) if parse_spec(s).metric == metric]


def _histograms(rows, summary, fig_dir: Path) -> list[Path]:
    out = []
    present = [m for m in _HIST_METRICS if m in rows and np.isfinite(rows[m]).any()]
    with report_style() as plt:
        for m in present:
            v = rows[m][np.isfinite(rows[m])]
            fig, ax = plt.subplots(figsize=(6.0, 3.2))
            ax.hist(v, bins=min(60, max(10, int(math.sqrt(v.size)))), color=OKABE_ITO[5],
                    gid=f"data|other:histogram {m}")
            for b in _spec_bounds(summary, m):
                if near_data(b, float(v.min()), float(v.max())):
                    ax.axvline(b, color=OKABE_ITO[6], ls="--", label=f"spec {b:g}", gid="ref|spec")
                else:  # far beyond the data: named in the legend, the data keep the axis
                    side = "right" if b > v.max() else "left"
                    ax.plot([], [], ls="none", label=f"spec {b:g} (off the axis, {side})",
                            gid="ref|spec")
            q = summary["quantiles"].get(m, {})
            for p, style in (("p95", ":"), ("p99", "-.")):
                if q.get(p) is not None:
                    ax.axvline(q[p], color="k", ls=style, lw=0.8, label=f"{p[1:]} % {q[p]:.4g}",
                               gid=f"ref|{p}")
            ax.set_xlabel(_label(m, summary))
            ax.set_ylabel("number of plants")
            ax.set_title(METRIC_NAMES.get(m, m.replace("_", " ")))
            ax.legend(fontsize=8)
            out.append(save_figure(fig, fig_dir / f"hist_{m}.png"))
    return out


#: What each metric is called in a figure.
METRIC_NAMES = {"nrte": "NRTE", "rms_error": "RMS error", "max_error": "max error",
                "max_abs_u": "max |u|", "saturated_fraction": "saturated fraction",
                "phase_margin": "phase margin", "gain_margin_db": "gain margin",
                "small_gain_margin": "small-gain margin"}


def _label(metric: str, summary: dict) -> str:
    """``"RMS error [mm]"``: the metric in plain words with its unit (``[-]`` if it has none)."""
    units = summary.get("units", {})
    unit = {"nrte": "%", "rms_error": units.get("output", ""), "max_error": units.get("output", ""),
            "max_abs_u": units.get("input", ""), "phase_margin": "deg", "gain_margin_db": "dB"}
    return f"{METRIC_NAMES.get(metric, metric.replace('_', ' '))} [{unit.get(metric) or '-'}]"


def _scatter(rows, summary, params, fig_dir: Path) -> Path | None:
    if not params:
        return None
    pairs = list(itertools.combinations(params, 2))[:MAX_PAIRS] if len(params) > 1 \
        else [(params[0], "nrte")]
    failed = _failed(rows, summary)
    from ..io.option_text import parse_spec

    judged = {"nrte"} | {parse_spec(t).metric for t in summary.get("specs", [])}
    worst_ids = {w["id"] for m, w in summary.get("worst", {}).items() if w and m in judged}
    worst = np.isin(rows["id"], list(worst_ids))
    cols = min(3, len(pairs))
    nrows = -(-len(pairs) // cols)
    with report_style() as plt:
        fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.6 * nrows), squeeze=False)
        for ax, (a, b) in zip(axes.flat, pairs):
            ok = ~failed
            ax.plot(rows[a][ok], rows[b][ok], ".", color="0.6", ms=3, label="pass",
                    gid="data|other:pass")
            ax.plot(rows[a][failed], rows[b][failed], "x", color=OKABE_ITO[6], ms=5, label="fail",
                    gid="data|other:fail")
            ax.plot(rows[a][worst], rows[b][worst], "*", color="k", ms=11, label="worst case",
                    gid="ref|worst case")
            ax.set_xlabel(a)
            ax.set_ylabel(b)
        for ax in list(axes.flat)[len(pairs):]:
            ax.set_visible(False)
        axes.flat[0].legend(fontsize=8)
        fig.tight_layout()
        return save_figure(fig, fig_dir / "parameters.png")


def _summary_blocks(summary: dict, params) -> list:
    s = summary
    blocks = [Bullets((f"plants: {s['n']}, failures: {s['failures']} (unstable: {s['unstable']})",
                       f"overall yield: {100 * s['overall_yield']:.2f} %",
                       f"failure probability <= {100 * s['failure_probability_upper']:.3g} % "
                       f"(one-sided Clopper-Pearson, {100 * s['confidence']:.0f} %)"))]
    if s["yield"]:
        blocks.append(Table(("spec", "yield [%]"),
                            tuple((k, f"{100 * v:.2f}") for k, v in s["yield"].items()),
                            caption="Yield per spec", code_columns=frozenset({0}),
                            numeric_columns=frozenset({1})))
    qrows = []
    for m, q in s["quantiles"].items():
        w = s["worst"].get(m) or {}
        qrows.append((m,) + tuple(fmt(q.get(f"p{p}")) for p in (5, 50, 95, 99))
                     + (fmt(w.get("value")), str(w.get("id", "n/a"))))
    blocks.append(Table(("metric", "p5", "p50", "p95", "p99", "worst", "worst id"), tuple(qrows),
                        caption="Quantiles and worst cases",
                        numeric_columns=frozenset(range(1, 7))))
    wrows = [(m, str(w["id"])) + tuple(fmt(w["parameters"].get(p)) for p in params)
             for m, w in s["worst"].items() if w]
    if params and wrows:
        blocks.append(Table(("worst in", "id") + tuple(params), tuple(wrows),
                            caption="Parameters of the worst cases",
                            numeric_columns=frozenset(range(1, 2 + len(params)))))
    return blocks


def build_sweep_report(sweep_dir: str | Path, out_dir: str | Path, *,
                       title: str = "atbmw sweep report") -> SweepReport:
    """Write ``report.md``, ``report.html`` and ``figures/*.png`` for a sweep directory.

    Parameters
    ----------
    sweep_dir : str or Path
        Written by ``atbmw sweep`` (``runs/part-*.parquet`` and ``summary.json``).
    out_dir : str or Path
        Report directory (created).
    title : str

    Returns
    -------
    SweepReport

    Examples
    --------
    >>> build_sweep_report("no/such/sweep", "out")
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.DataError: no/such/sweep/summary.json: not found (is this a sweep directory? run `atbmw sweep ... -o DIR`)
    """
    summary = read_summary(sweep_dir)
    rows = read_rows(sweep_dir)
    if rows["id"].size != summary.get("n"):
        raise DataError(f"{rows['id'].size} rows for the summary's {summary.get('n')} plants",
                        source=str(Path(sweep_dir) / "runs"), hint="rerun the sweep with --resume")
    out = check_output_dir(out_dir, "report")
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    params = [c for c in rows if c.startswith(("A[", "B[", "C[")) or c in ("extra_lag", "delay")]
    hists = _histograms(rows, summary, fig_dir)
    scatter = _scatter(rows, summary, params, fig_dir)
    blocks = [Heading(title, 1), Paragraph(f"Sweep {sweep_dir}: {summary['n']} plants.")]
    blocks += _summary_blocks(summary, params)
    blocks.append(Heading("Distributions"))
    blocks += [Figure(f"figures/{p.name}", f"Histogram of {p.stem[5:]}") for p in hists]
    if scatter is not None:
        blocks += [Heading("Where failures fall"),
                   Figure("figures/parameters.png", "Sampled parameters: pass (grey), fail (vermillion x), "
                          "worst cases (black star)")]
    md = write_text_atomic(out / "report.md", to_markdown(blocks))
    html = write_text_atomic(out / "report.html", page(title, render_blocks(blocks)))
    return SweepReport(html=html, markdown=md,
                       figures=tuple(hists) + ((scatter,) if scatter else ()))
