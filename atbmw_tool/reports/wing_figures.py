"""Figures of the wing section: the morphing profile at a few instants, its animation (GIF),
and the coupling study's NRTE against the coupling factor.

The data arrive as plain arrays (see :func:`atbmw_tool.reports.wing_section._geometry` for
the geometry); matplotlib is imported inside the functions only. Passive members are thin
grey, the skin black, each active strut in its own colour (the colours of the strut tracking
figure); the drawn configuration is light grey underneath. Displacements are magnified by a
stated factor: the strokes are a few mm on a chord of some 600 mm.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.atomic import atomic_path
from .figures import legend_outside, lean_log_axis, report_style, save_figure
from .layout import TITLE_LINE, Edges, arrange, text_width
from .visual import GUIDE_COLOUR, NEUTRAL_COLOUR, data_line, ref_hline, ref_line, ref_point, ref_vline

__all__ = ["profile_figure", "profile_animation", "coupling_figure", "GIF_DPI", "GIF_FPS"]

#: Resolution and frame rate of the animation (small files).
GIF_DPI = 100
GIF_FPS = 12
_SKIN = "#000000"
_DRAWN = "0.82"


def _strut_colours(geometry) -> dict:
    from .wing_section import strut_colour

    return {s: strut_colour(k) for k, s in enumerate(geometry["struts"])}


def _style(kind: str, name: str, colours: dict) -> dict:
    if kind == "strut":
        return {"colour": colours.get(name, NEUTRAL_COLOUR), "lw": 2.2, "key": f"other:strut {name}"}
    if kind == "skin":
        return {"colour": _SKIN, "lw": 1.5, "key": "other:skin"}
    return {"colour": GUIDE_COLOUR, "lw": 0.8, "key": "other:passive member"}


def _draw_section(ax, geometry, pts, colours, *, names: bool) -> list:
    """The members at node positions ``pts`` (drawn configuration underneath); the lines."""
    xy = geometry["xy"]
    lines = []
    for name, a, b, _ in geometry["members"]:
        ref_line(ax, xy[[a, b], 0], xy[[a, b], 1], what="drawn configuration", colour=_DRAWN,
                 lw=0.7)
    for name, a, b, kind in sorted(geometry["members"], key=lambda m: m[3] == "strut"):
        st = _style(kind, name, colours)
        lines.append(data_line(ax, pts[[a, b], 0], pts[[a, b], 1], key=st["key"],
                               colour=st["colour"], lw=st["lw"], solid_capstyle="round"))
        if names and kind == "strut":
            ax.annotate(name, (pts[[a, b], 0].mean(), pts[[a, b], 1].mean()), xytext=(4, 0),
                        textcoords="offset points", fontsize=7.5, color=st["colour"],
                        fontweight="bold", va="center",
                        bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8})
    for i in geometry["fixed"]:
        ref_point(ax, xy[i, 0], xy[i, 1], what="fixed node", colour="black", marker="^", ms=5)
    return lines


def _limits(geometry, shapes, pad: float = 10.0) -> tuple:
    pts = np.concatenate([geometry["xy"][None], shapes])
    return (float(pts[..., 0].min()) - pad, float(pts[..., 0].max()) + pad,
            float(pts[..., 1].min()) - pad, float(pts[..., 1].max()) + pad)


def _legend_entries(geometry, colours) -> list:
    from matplotlib.lines import Line2D

    out = [(Line2D([], [], color=_DRAWN, lw=0.7), "drawn configuration"),
           (Line2D([], [], color=_SKIN, lw=1.5), "skin"),
           (Line2D([], [], color=GUIDE_COLOUR, lw=0.8), "passive member"),
           (Line2D([], [], color="black", ls="none", marker="^", ms=5), "fixed node")]
    out += [(Line2D([], [], color=colours[s], lw=2.2), f"strut {s}") for s in geometry["struts"]]
    return out


def _drawn(geometry, displacements, magnification: float):
    """The struts' colours, the displaced shapes (magnified) and their extent."""
    shapes = geometry["xy"][None] + magnification * np.asarray(displacements)
    return _strut_colours(geometry), shapes, _limits(geometry, shapes)


def profile_figure(path, *, geometry, t, displacements, magnification: float, strokes, title: str):
    """The section displaced by the profile at each instant: one panel per instant.

    Parameters
    ----------
    path : str or Path
    geometry : dict
        ``nodes`` (names), ``xy`` (nodes, 2) [mm], ``members`` ``(name, i, j, kind)`` with
        kind ``"passive"``, ``"skin"`` or ``"strut"``, ``fixed`` (node indices), ``struts``.
    t : (n,) array
        The instants [s].
    displacements : (n, nodes, 2) array
        Each node's displacement at each instant [mm].
    magnification : float
        The drawn displacement is this times the logged one.
    strokes : dict of str -> (n,) array
        Each strut's output y at the instants [mm], for the panel titles.
    title : str

    Returns
    -------
    Path
    """
    colours, shapes, (x0, x1, y0, y1) = _drawn(geometry, displacements, magnification)
    width = 7.4
    height = width * (y1 - y0) / (x1 - x0)
    n = len(t)
    with report_style() as plt:
        fig, axes = plt.subplots(n, 1, sharex=True, squeeze=False)
        for k, ax in enumerate(axes[:, 0]):
            _draw_section(ax, geometry, shapes[k], colours, names=k == 0)
            ax.set_xlim(x0, x1)
            ax.set_ylim(y0, y1)
            ax.set_ylabel("y [mm]")
            ax.grid(True, alpha=0.25)
            text = ", ".join(f"{s} {float(v[k]):+.2f}" for s, v in strokes.items())
            ax.set_title(f"t = {float(t[k]):.3g} s; strut outputs y: {text} mm", loc="left")
        axes[-1, 0].set_xlabel(f"x along the chord [mm] (displacements magnified x {magnification:g})")
        entries = _legend_entries(geometry, colours)
        n_leg = -(-len(entries) // 5)
        W, H = arrange(fig, [(ax, (k, k + 1), (0, 1)) for k, ax in enumerate(axes[:, 0])],
                       widths=[width], heights=[height] * n,
                       edges=Edges(top=0.45 + TITLE_LINE, bottom=0.8 + 0.2 * n_leg),
                       hgaps=[0.12 + TITLE_LINE + 0.1] * (n - 1))
        fig.suptitle(title, fontsize=11, y=1.0 - 0.1 / H, va="top")
        fig.legend([h for h, _ in entries], [lb for _, lb in entries], loc="lower center",
                   ncol=5, bbox_to_anchor=(0.5, 0.05 / H), bbox_transform=fig.transFigure,
                   fontsize=8, frameon=False,
                   title=f"displacements magnified x {magnification:g}", title_fontsize=8)
        return save_figure(fig, path, tight=False)


def profile_animation(path, *, geometry, t, displacements, magnification: float, limits,
                      title: str):
    """A GIF of the section over the run, one frame per instant of ``t``.

    Parameters
    ----------
    path : str or Path
        Written atomically.
    geometry : dict
        As :func:`profile_figure`'s.
    t : (n,) array
        The frames' times [s].
    displacements : (n, nodes, 2) array
        [mm]
    magnification : float
    limits : (x0, x1, y0, y1)
        The drawn shapes' extent [mm] (padded here).
    title : str

    Returns
    -------
    Path
    """
    from PIL import Image

    colours, shapes, (x0, x1, y0, y1) = _drawn(geometry, displacements, magnification)
    x0, x1 = min(x0, limits[0] - 10.0), max(x1, limits[1] + 10.0)
    y0, y1 = min(y0, limits[2] - 10.0), max(y1, limits[3] + 10.0)
    width = 6.0
    order = sorted(geometry["members"], key=lambda m: m[3] == "strut")
    with report_style() as plt:
        fig, ax = plt.subplots()
        lines = _draw_section(ax, geometry, shapes[0], colours, names=True)
        texts = [c for c in ax.texts]
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_xlabel("x along the chord [mm]")
        ax.set_ylabel("y [mm]")
        arrange(fig, [(ax, (0, 1), (0, 1))], widths=[width],
                heights=[width * (y1 - y0) / (x1 - x0)], edges=Edges(top=0.3 + TITLE_LINE))
        head = ax.set_title("", loc="left")
        moving = [*lines, *texts, head]
        for artist in moving:  # drawn per frame over the static rest (blitting)
            artist.set_animated(True)
        fig.set_dpi(GIF_DPI)
        fig.canvas.draw()
        background = fig.canvas.copy_from_bbox(fig.bbox)
        frames = []
        for k in range(len(t)):
            _move(lines, texts, order, shapes[k])
            head.set_text(f"{title}: t = {float(t[k]):.2f} s, displacements "
                          f"magnified x {magnification:g}")
            fig.canvas.restore_region(background)
            for artist in moving:
                fig.draw_artist(artist)
            rgba = np.asarray(fig.canvas.buffer_rgba())
            frames.append(Image.fromarray(rgba[..., :3].copy()))
        with atomic_path(path) as tmp:
            frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:],
                           duration=int(round(1000 / GIF_FPS)), loop=0)
        plt.close(fig)
    return Path(path)


def _move(lines, texts, order, pts) -> None:
    """Move each member's line (and the struts' names) to the node positions ``pts``."""
    names = iter(texts)
    for line, (name, a, b, kind) in zip(lines, order):
        line.set_data(pts[[a, b], 0], pts[[a, b], 1])
        if kind == "strut":
            label = next(names, None)
            if label is not None:
                label.xy = (pts[[a, b], 0].mean(), pts[[a, b], 1].mean())


def coupling_figure(path, *, sets, gate, title: str):
    """The worst strut's NRTE against the coupling factor, one curve per controller set.

    Parameters
    ----------
    path : str or Path
    sets : list of dict
        ``label``, ``alpha``, ``nominal``, ``p50``, ``p95`` (arrays, NaN where unstable),
        ``draws``, ``fails_at`` (alpha or None), ``bound`` (the MIMO bound's set: drawn
        dashed with squares), ``colour``.
    gate : float or None
        The NRTE gate [%], drawn as a horizontal line.
    title : str

    Returns
    -------
    Path
    """
    values = np.concatenate([np.concatenate([s["nominal"], s["p95"]]) for s in sets])
    pos = values[np.isfinite(values) & (values > 0)]
    if gate:
        pos = np.append(pos, gate)
    log = pos.size > 1 and pos.max() / pos.min() > 100.0
    with report_style() as plt:
        fig, ax = plt.subplots()
        for s in sets:
            a, nom = np.asarray(s["alpha"]), np.asarray(s["nominal"], dtype=float)
            key = f"other:set {s['label']}"
            if s["draws"] > 1 and np.isfinite(s["p95"]).any():
                lo = np.fmin(nom, s["p50"])
                ax.fill_between(a, np.where(lo > 0, lo, np.nan) if log else lo, s["p95"],
                                color=s["colour"], alpha=0.18, lw=0, gid=f"data|{key}",
                                label=f"{s['label']}: up to p95 over {s['draws']} draws")
            shown = np.where(nom > 0, nom, np.nan) if log else nom
            data_line(ax, a, shown, key=key, colour=s["colour"], ls="--" if s["bound"] else "-",
                      marker="s" if s["bound"] else "o", ms=4.5, label=s["label"])
            if s["fails_at"] is not None:
                ref_vline(ax, s["fails_at"], what=f"fails {s['label']}", colour=s["colour"],
                          label=f"{s['label']} fails at alpha = {s['fails_at']:g}")
        if gate:
            ref_hline(ax, gate, what="gate", colour="#D55E00", ls="-.", lw=1.0,
                      label=f"gate NRTE = {gate:g} %")
        if log:
            ax.set_yscale("log")
            lean_log_axis(ax.yaxis)
        ax.set_xlabel("coupling factor alpha [-] (the coupling stiffness between the struts x alpha)")
        ax.set_ylabel("worst strut's NRTE [%]")
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        leg = legend_outside(ax)
        extra = text_width(fig, leg) + 0.25 if leg is not None else 0.0
        arrange(fig, [(ax, (0, 1), (0, 1))], widths=[6.0], heights=[3.2],
                edges=Edges(top=0.3 + TITLE_LINE, right=0.2 + extra))
        return save_figure(fig, path, tight=False)
