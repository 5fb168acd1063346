"""Figure layout in inches, so a figure is saved without ``bbox_inches="tight"``.

``bbox_inches="tight"`` draws every figure twice (once to measure it); laying the axes out
from known sizes instead saves about a third of a report's drawing time. Fixed margins
hold the tick labels and axis labels; legends outside the axes are measured (their text
only, not the whole figure) and the figure is widened or lengthened to hold them. A test
checks that every legend, title and label lies inside the saved figure.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["arrange", "text_width", "Edges", "LEFT", "RIGHT", "TOP", "BOTTOM", "TITLE_LINE",
           "GAP_W"]

#: Margins in inches: y tick labels and label (left), x tick labels and label (bottom).
LEFT, RIGHT, TOP, BOTTOM = 0.85, 0.2, 0.3, 0.55
#: Height of one line of an axes title (inches).
TITLE_LINE = 0.19
#: Gap between columns of axes, for the right column's y tick labels and label (inches).
GAP_W = 0.95


def text_width(fig, artist) -> float:
    """Width in inches of a legend or text, measured on the figure's renderer."""
    renderer = fig.canvas.get_renderer()
    return artist.get_window_extent(renderer).width / fig.dpi


class Edges(NamedTuple):
    """The figure's margins around its grid of axes, in inches.

    Examples
    --------
    >>> Edges(top=0.5)
    Edges(left=0.85, right=0.2, top=0.5, bottom=0.55)
    """

    left: float = LEFT
    right: float = RIGHT
    top: float = TOP
    bottom: float = BOTTOM


def arrange(fig, cells, *, widths, heights, edges: Edges = Edges(), wgaps=None,
            hgaps=None) -> tuple[float, float]:
    """Place axes on a grid given in inches and size the figure to it.

    Parameters
    ----------
    fig : matplotlib Figure
    cells : list of (axes, (row0, row1), (col0, col1))
        Each axes spans rows ``row0..row1 - 1`` and columns ``col0..col1 - 1`` (top row 0).
    widths, heights : list of float
        Column widths and row heights (inches).
    edges : Edges
        The margins (inches).
    wgaps, hgaps : list of float, optional
        Gaps after each column but the last, and below each row but the last (inches);
        default `GAP_W` and 0.5.

    Returns
    -------
    (float, float)
        The figure's size in inches.
    """
    wgaps = list(wgaps) if wgaps is not None else [GAP_W] * (len(widths) - 1)
    hgaps = list(hgaps) if hgaps is not None else [0.5] * (len(heights) - 1)
    left, right, top, bottom = edges
    xs = [left]
    for w, g in zip(widths[:-1], wgaps):
        xs.append(xs[-1] + w + g)
    ys = [top]
    for h, g in zip(heights[:-1], hgaps):
        ys.append(ys[-1] + h + g)
    W = xs[-1] + widths[-1] + right
    H = ys[-1] + heights[-1] + bottom
    fig.set_size_inches(W, H)
    for ax, (r0, r1), (c0, c1) in cells:
        x0 = xs[c0]
        x1 = xs[c1 - 1] + widths[c1 - 1]
        y0 = ys[r0]
        y1 = ys[r1 - 1] + heights[r1 - 1]
        ax.set_position([x0 / W, 1.0 - y1 / H, (x1 - x0) / W, (y1 - y0) / H])
    return W, H
