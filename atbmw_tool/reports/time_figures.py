"""Time-domain figures: small multiples (tracking, errors, effort, UIE signals), a few curves on
one axes (deviations, overviews), and step responses with their characteristics marked.

The data arrive as `Panel` and
`Curve` objects whose colours, line styles and keys come
from `visual`; these functions only lay them out. Each is a pure
function of its arguments (plain arrays and strings), so a report can draw its figures in
several processes and get the same files.
"""

from __future__ import annotations

import numpy as np

from .figures import lean_log_axis, legend_outside, near_data, report_style, save_figure
from .layout import TITLE_LINE, Edges, arrange, text_width
from .visual import GUIDE_COLOUR, data_line, ref_hline, ref_line, ref_point, ref_vline

__all__ = ["panels_figure", "curves_figure", "markers_figure", "step_marks"]


def _draw_curve(ax, c) -> None:
    props = {"colour": c.style.get("color", GUIDE_COLOUR), "ls": c.style.get("ls", "-"),
             "lw": c.style.get("lw", 1.1)}
    extra = {k: v for k, v in c.style.items() if k not in ("color", "ls", "lw")}
    if c.role == "ref":
        ref_line(ax, c.x, c.y, what=c.key, label=c.label, **props, **extra)
    else:
        data_line(ax, c.x, c.y, key=c.key, label=c.label, **props, **extra)


def _draw_panel(ax, p) -> None:
    for t0, t1 in p.shade:
        ax.axvspan(t0, t1, color=p.title_colour, alpha=0.15, lw=0, gid="ref|saturated")
    for value, what in p.hlines:
        ref_hline(ax, value, what=what)
    for c in p.curves:
        _draw_curve(ax, c)
    _bounds(ax, p)
    for x, y, what, marker in p.marks:
        ref_point(ax, x, y, what=what, colour=p.title_colour, marker=marker, ms=6,
                  mfc="white" if marker in ("o", "s") else p.title_colour)
    ax.set_title(p.title, color=p.title_colour, loc="left")
    ax.grid(True, alpha=0.3)


def _bounds(ax, p) -> None:
    """A panel's vertical bounds: lines near its data, an edge note for one far outside.

    A bound more than half the data's span beyond them would squeeze the data into a sliver
    of the axis (a histogram against a gate ten times its values); it is written at the
    edge it lies beyond instead, with an arrow pointing there.
    """
    xs = [np.asarray(c.x, float) for c in p.curves if c.role != "ref" and np.size(c.x)]
    x = np.concatenate(xs) if xs else np.array([])
    lo, hi = (float(np.nanmin(x)), float(np.nanmax(x))) if x.size else (np.nan, np.nan)
    for value, what in p.vlines:
        if not x.size or near_data(value, lo, hi):
            ref_vline(ax, value, what=what, colour="#D55E00", ls="--")
            continue
        right = value > hi
        ax.annotate(f"{what} \u2192" if right else f"\u2190 {what}", xy=(0.98 if right else 0.02, 0.95),
                    xycoords="axes fraction", ha="right" if right else "left", va="top",
                    fontsize=7.5, color="#D55E00", gid=f"ref|{what}")


def panels_figure(path, *, rows, columns, x_label: str, title: str, legend=(),
                  size: tuple[float, float] = (4.4, 1.35), sharex: bool = True):
    """Small multiples: ``rows[i][j]`` is the panel of row ``i``, column ``j`` (None: empty).

    Parameters
    ----------
    path : str or Path
    rows : list of list of Panel or None
        Typically one row per controller and one column per quantity.
    columns : list of Column
        Each column's y-axis label and whether its panels share one y scale.
    x_label, title : str
    legend : list of (label, line properties)
        A figure legend below the panels (line styles and the reference).
    size : (float, float)
        Width and height of one panel's axes (inches).
    sharex : bool
        One x scale for every panel (time); False for panels of different quantities.

    Returns
    -------
    Path
    """
    n_rows, n_cols = len(rows), len(columns)
    width, height = size
    lines = [max((p.title.count("\n") + 1 for p in r if p is not None), default=1) for r in rows]
    with report_style() as plt:
        fig, axes = plt.subplots(n_rows, n_cols, sharex=sharex, squeeze=False)
        for j in range(n_cols):
            col = [axes[i, j] for i in range(n_rows) if rows[i][j] is not None]
            if columns[j].shared:
                for ax in col[1:]:
                    ax.sharey(col[0])
        for i, row in enumerate(rows):
            for j, panel in enumerate(row):
                ax = axes[i, j]
                if panel is None:
                    ax.set_visible(False)
                    continue
                _draw_panel(ax, panel)
                ax.set_ylabel(columns[j].label)
        for j in range(n_cols):
            for i in range(n_rows):
                if rows[i][j] is not None and (not sharex or i == n_rows - 1 or rows[i + 1][j] is None):
                    axes[i, j].set_xlabel(rows[i][j].x_label or x_label)
                    axes[i, j].tick_params(labelbottom=True)
        n_leg = -(-len(legend) // 4) if legend else 0
        ticks = 0.12 if sharex else 0.5
        W, H = arrange(fig, [(axes[i, j], (i, i + 1), (j, j + 1)) for i in range(n_rows)
                             for j in range(n_cols)],
                       widths=[width] * n_cols, heights=[height] * n_rows,
                       edges=Edges(top=0.42 + TITLE_LINE * lines[0] + 0.05,
                                   bottom=0.6 + 0.2 * n_leg),
                       hgaps=[ticks + TITLE_LINE * lines[i + 1] + 0.1 for i in range(n_rows - 1)])
        fig.suptitle(title, fontsize=11, y=1.0 - 0.1 / H, va="top")
        if legend:
            from matplotlib.lines import Line2D

            fig.legend([Line2D([], [], **props) for _, props in legend],
                       [label for label, _ in legend], loc="lower center",
                       ncol=min(len(legend), 4), bbox_to_anchor=(0.5, 0.05 / H),
                       bbox_transform=fig.transFigure, fontsize=8, frameon=False)
        return save_figure(fig, path, tight=False)


def curves_figure(path, *, curves, x_label: str, y_label: str, title: str,
                  hlines=(), xscale: str = "linear", yscale: str = "linear"):
    """At most four data curves (plus references) on one axes, legend to the right.

    Parameters
    ----------
    path : str or Path
    curves : list of Curve
    x_label, y_label, title : str
    hlines : list of (value, what)
    xscale, yscale : str

    Returns
    -------
    Path
    """
    with report_style() as plt:
        fig, ax = plt.subplots()
        for value, what in hlines:
            ref_hline(ax, value, what=what)
        for c in curves:
            _draw_curve(ax, c)
        ax.set_xscale(xscale)
        ax.set_yscale(yscale)
        ax.set_xlabel(x_label)
        ax.set_ylabel(y_label)
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        leg = legend_outside(ax)
        extra = text_width(fig, leg) + 0.25 if leg is not None else 0.0
        arrange(fig, [(ax, (0, 1), (0, 1))], widths=[7.0], heights=[3.0],
                edges=Edges(top=0.3 + TITLE_LINE, right=0.2 + extra))
        return save_figure(fig, path, tight=False)


#: Characters per line of a category's tick label, and the width of its slot (inches).
CATEGORY_CHARS, CATEGORY_WIDTH = 18, 1.3


def _wrap(label: str) -> str:
    """A category label on lines of at most `CATEGORY_CHARS` characters, so slots never collide."""
    import textwrap

    head, sep, tail = label.partition(" (")
    parts = [head] + ([f"({tail}"] if sep else [])
    return "\n".join(line for part in parts for line in textwrap.wrap(part, CATEGORY_CHARS))


def markers_figure(path, *, panels, categories, title: str, legend=()):
    """Points per category (x): colour per controller, marker per actuator, one axes per panel.

    Parameters
    ----------
    path : str or Path
    panels : list of dict
        ``{"y_label", "yscale", "points", "limits"}``; ``points`` are dicts ``{"category",
        "value", "key", "colour", "marker"}`` (markers only: points, not curves) and
        ``limits`` are ``(value, text)`` guides (gates).
    categories : list of str
        The x-axis categories, in order (shared by the panels); those without a finite value
        in any panel are left out.
    title : str
    legend : list of (label, line properties)
        Proxies to the right of the last panel (the actuators' markers, the gates).

    Returns
    -------
    Path
    """
    from matplotlib.lines import Line2D

    have = {pt["category"] for p in panels for pt in p["points"] if np.isfinite(pt["value"])}
    cats = [c for c in categories if c in have]
    with report_style() as plt:
        fig, axes = plt.subplots(1, len(panels), squeeze=False)
        x = {c: i for i, c in enumerate(cats)}
        for ax, p in zip(axes[0], panels):
            for value, text in p.get("limits", ()):
                ref_hline(ax, value, what=f"limit {text}", ls="-.", colour=GUIDE_COLOUR)
            seen: dict = {}
            for pt in p["points"]:
                if pt["category"] not in x or not np.isfinite(pt["value"]):
                    continue
                k = seen.setdefault(pt["category"], [0])
                dx = 0.07 * (k[0] - 2)
                k[0] += 1
                data_line(ax, [x[pt["category"]] + dx], [pt["value"]], key=pt["key"],
                          colour=pt["colour"], ls="none", marker=pt["marker"], ms=7)
            ax.set_xticks(range(len(cats)), [_wrap(c) for c in cats], fontsize=7.5)
            colours = {pt["category"]: pt["colour"] for pt in p["points"]}
            for tick, c in zip(ax.get_xticklabels(), cats):
                tick.set_color(colours.get(c, "black"))
            ax.set_xlim(-0.6, len(cats) - 0.4)
            ax.set_yscale(p.get("yscale", "linear"))
            if p.get("yscale") == "log":
                lean_log_axis(ax.yaxis)
            ax.set_ylabel(p["y_label"])
            ax.grid(True, axis="y", alpha=0.3)
        leg = None
        if legend:
            leg = axes[0, -1].legend([Line2D([], [], **props) for _, props in legend],
                                     [label for label, _ in legend], loc="upper left",
                                     bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=8,
                                     frameon=False)
        extra = text_width(fig, leg) + 0.25 if leg is not None else 0.0
        n_lines = max((_wrap(c).count("\n") + 1 for c in cats), default=1)
        W, H = arrange(fig, [(ax, (0, 1), (k, k + 1)) for k, ax in enumerate(axes[0])],
                       widths=[max(3.0, CATEGORY_WIDTH * len(cats))] * len(panels), heights=[2.9],
                       edges=Edges(top=0.55, bottom=0.35 + 0.14 * n_lines, right=0.2 + extra))
        fig.suptitle(title, fontsize=11, y=1.0 - 0.08 / H, va="top")
        return save_figure(fig, path, tight=False)


def step_marks(t, y, m) -> tuple:
    """The marked points of a step response: 10 % and 90 % crossings, settling, peak.

    ``m`` is a `StepMetrics` of the segment
    starting at ``m.step_time``; returns ``(x, y, what, marker)`` tuples in the run's clock.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    seg = t >= m.step_time
    ts, ys = t[seg], y[seg]
    y0 = float(y[~seg][-1]) if (~seg).any() else float(ys[0])
    dy = m.steady_state_value - y0
    out = []
    for frac, what in ((0.1, "rise_10"), (0.9, "rise_90")):
        level = y0 + frac * dy
        hit = np.flatnonzero((ys - level) * np.sign(dy) >= 0)
        if hit.size and np.isfinite(m.rise_time):
            k = int(hit[0])
            tk = ts[k] if k == 0 else float(np.interp(level, sorted([ys[k - 1], ys[k]]),
                                                      sorted([ts[k - 1], ts[k]])))
            out.append((tk, level, what, "^"))
    if np.isfinite(m.settling_time):
        tset = m.step_time + m.settling_time
        out.append((tset, float(np.interp(tset, ts, ys)), "settling", "s"))
    if np.isfinite(m.peak_time):
        out.append((m.step_time + m.peak_time, m.peak, "peak", "o"))
    return tuple(out)


