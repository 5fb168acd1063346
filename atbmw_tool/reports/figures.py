"""Figure primitives shared by every figure: labels, curves, panels, style, saving.

matplotlib is imported inside functions only, with the Agg backend. The figures themselves
live in `time_figures` (tracking, effort, deviations, step
responses), `loop_figures` (Bode with every crossover, Nyquist,
small gain) and `wind_tunnel_figures`; their colours, line styles
and markers come from `visual`.

Readability rules, checked by a test that lays every figure out with matplotlib's renderer:
legends sit outside every axes (below the panels or to their right), curves are labelled by
controller and plant ("UIE-LQG (Table II)", "B Cat II", never a file name), at most
`MAX_CURVES` data curves share an axes.

Every figure is reproducible byte for byte: drawn under matplotlib's default style
(whatever the user's ``matplotlibrc`` says), with a fixed SVG hash salt, and saved as a
PNG without the ``Software`` text chunk, so the same data and the same matplotlib give
the same file. Long signals are reduced to their min/max envelope before plotting, which
keeps every peak visible and the drawing time bounded.
"""

from __future__ import annotations

from typing import NamedTuple

import contextlib
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_path
from .layout import TITLE_LINE, Edges, arrange, text_width

__all__ = ["save_figure", "near_data", "report_style", "Curve", "Panel", "Column", "envelope", "PNG_DPI",
           "plant_label", "kind_label", "legend_outside", "reduced", "lean_log_axis",
           "PANEL_POINTS", "BODE_DECADES", "BODE_MAX_DB", "SCI_LIMITS", "MIN_TICKS",
           "fold_offsets", "legends_room", "save_column"]

#: Resolution of every saved PNG.
PNG_DPI = 110
#: Signals longer than this are plotted as their min/max envelope.
MAX_PLOT_POINTS = 20_000
#: A panel of small multiples draws at most about this many points per curve (its width in
#: pixels is about 600, so the envelope still shows every peak).
PANEL_POINTS = 3_000
#: The Bode plot spans this many decades below and above the crossovers.
BODE_DECADES = 2.5
#: The magnitude axis never extends beyond this many dB from 0 dB.
BODE_MAX_DB = 80.0
#: Tick labels switch to a power of ten outside 1e-3 .. 1e4 (``0.000125`` is ``1.25`` at 1e-4),
#: and an offset is taken off once it saves two digits (``0.034716`` .. ``0.034728``).
SCI_LIMITS = (-3, 4)
#: A log axis shows at least this many tick labels.
MIN_TICKS = 3
_KINDS = {"uie_lqg": "UIE-LQG", "lqg": "LQG", "pid": "PID"}


def kind_label(kind: str | None) -> str:
    """``"uie_lqg"`` -> ``"UIE-LQG"``; unknown kinds as given, None as ``"controller"``.

    Parameters
    ----------
    kind : str or None

    Returns
    -------
    str

    Examples
    --------
    >>> kind_label("pid"), kind_label(None)
    ('PID', 'controller')
    """
    return _KINDS.get(kind, kind) if kind else "controller"


def plant_label(name: str | None) -> str:
    """A plant's display name from its file or model name, without directory or extension.

    ``B_catII.yaml`` -> ``"B Cat II"``; other names keep their stem, underscores as spaces.

    Parameters
    ----------
    name : str or None
        A path, file name or model name.

    Returns
    -------
    str

    Examples
    --------
    >>> plant_label("datasets/paper/models/B_catII.yaml"), plant_label("dc_motor.yaml")
    ('B Cat II', 'dc motor')
    """
    if not name:
        return "unknown plant"
    stem = Path(str(name)).name
    stem = re.sub(r"\.(ya?ml|parquet|csv|mat|json)$", "", stem, flags=re.I)
    m = re.fullmatch(r"(.+?)_cat(I{1,3}|IV|V)", stem)
    if m:
        return f"{m.group(1).replace('_', ' ')} Cat {m.group(2)}"
    return stem.replace("_", " ")


# ----------------------------------------------------------------- curves and panels

@dataclass(frozen=True, eq=False)
class Curve:
    """One line of a figure: a label, its samples, line properties and its visual key.

    ``key`` is the controller key of `controller_key` (or
    ``other:<what>``); a curve whose ``role`` is ``"ref"`` is a reference (``r(t)``).
    """

    label: str | None
    x: np.ndarray
    y: np.ndarray
    style: dict = field(default_factory=dict)
    key: str = "other:signal"
    role: str = "data"


@dataclass(frozen=True, eq=False)
class Panel:
    """One axes of small multiples: a title (in the controller's colour), its curves, extras.

    ``shade`` lists ``(t0, t1)`` intervals to shade (saturation); ``hlines`` lists
    ``(value, what)`` guides (saturation limits, zero) and ``vlines`` vertical ones (a spec's
    bound, noted at the edge when it lies far from the data); ``marks`` lists
    ``(x, y, what, marker)`` points (step characteristics); ``x_label`` replaces the
    figure's x label under this panel (panels of different quantities).
    """

    title: str
    curves: tuple = ()
    title_colour: str = "black"
    shade: tuple = ()
    hlines: tuple = ()
    marks: tuple = ()
    vlines: tuple = ()
    x_label: str | None = None


class Column(NamedTuple):
    """One column of small multiples: its y-axis label, and whether its panels share one
    y scale (the errors, to compare them)."""

    label: str
    shared: bool = True


def envelope(x, y, max_points: int = MAX_PLOT_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Reduce ``(x, y)`` to at most about ``max_points`` samples, keeping each bucket's min and max.

    Plotting 50 million samples would take minutes and draw the same pixels; the
    envelope draws the same picture (every peak survives) from a bounded number of points.
    """
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    n = y.size
    if n <= max_points:
        return x, y
    k = int(np.ceil(n / max(max_points // 2, 1)))
    m = n // k
    blocks = y[: m * k].reshape(m, k)
    base = np.arange(m) * k
    idx = np.unique(np.concatenate([base + np.nanargmin(blocks, axis=1),
                                    base + np.nanargmax(blocks, axis=1),
                                    np.arange(m * k, n), [0, n - 1]]))
    return x[idx], y[idx]


def reduced(c: Curve, max_points: int = PANEL_POINTS) -> Curve:
    """``c`` reduced to its envelope (before it is sent to a drawing process)."""
    x, y = envelope(c.x, c.y, max_points)
    return Curve(c.label, x, y, c.style, c.key, c.role)


# ----------------------------------------------------------------- style, legends, saving

def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


@contextlib.contextmanager
def report_style():
    """matplotlib's default style plus fixed salts, so a figure does not depend on rc files."""
    plt = _plt()
    with plt.style.context("default"), plt.rc_context({"svg.hashsalt": "atbmw",
                                                       "path.simplify": True,
                                                       "axes.titlesize": 9.5,
                                                       "axes.labelsize": 9,
                                                       "xtick.labelsize": 8,
                                                       "ytick.labelsize": 8,
                                                       "axes.formatter.limits": SCI_LIMITS,
                                                       "axes.formatter.offset_threshold": 2}):
        yield plt


def near_data(value: float, lo: float, hi: float) -> bool:
    """Whether a bound drawn at ``value`` keeps the data ``[lo, hi]`` readable: within half
    the data's span beyond them (farther, it would squeeze the data into a sliver of the axis,
    so the figures name it at the edge instead).

    Examples
    --------
    >>> near_data(1.4, 0.0, 1.0), near_data(10.0, 0.0, 1.0)
    (True, False)
    """
    reach = 0.5 * (hi - lo)
    return lo - reach <= value <= hi + reach


def lean_log_axis(axis) -> None:
    """A log axis without minor ticks, with plain labels and at least `MIN_TICKS` of them.

    matplotlib's default labels a log axis in mathtext (``10^{-2}``) and adds eight minor
    ticks per decade; both are most of a Bode plot's drawing time. On a span of less than
    two decades the decades alone give one or two ticks: then 1, 2 and 5 of each decade
    are labelled, then every integer multiple, then evenly spaced values (`_log_ticks`).
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    class FewLogTicks(LogLocator):
        """matplotlib's log locator with `_log_ticks` for the tick values."""

        def tick_values(self, vmin, vmax):
            return _log_ticks(*sorted((vmin, vmax)))

    axis.set_major_locator(FewLogTicks())
    axis.set_minor_locator(NullLocator())
    axis.set_major_formatter(FuncFormatter(_log_label))


def _log_ticks(lo: float, hi: float) -> np.ndarray:
    """Ticks of a log axis on ``[lo, hi]``: decades, else 1-2-5, else multiples, else linear,
    never fewer than `MIN_TICKS` in view.

    Examples
    --------
    >>> _log_ticks(3.0, 3000.0).tolist()
    [1.0, 10.0, 100.0, 1000.0, 10000.0]
    >>> [float(v) for v in _log_ticks(15.0, 300.0) if 15 <= v <= 300]
    [20.0, 50.0, 100.0, 200.0]
    >>> [float(v) for v in _log_ticks(40.0, 140.0) if 40 <= v <= 140]
    [40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0]
    """
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= 0:
        return np.array([])
    lo = max(lo, hi * 1e-300)
    e0, e1 = int(np.floor(np.log10(lo))), int(np.ceil(np.log10(hi)))
    step = max(1, -(-(e1 - e0) // 8))
    decades = 10.0 ** np.arange(e0, e1 + 1, step, dtype=float)
    for subs in ((1.0,), (1.0, 2.0, 5.0), tuple(range(1, 10))):
        ticks = decades if len(subs) == 1 else np.outer(decades, subs).ravel()
        inside = ticks[(ticks >= lo * (1 - 1e-9)) & (ticks <= hi * (1 + 1e-9))]
        if inside.size >= MIN_TICKS:
            return ticks
    from matplotlib.ticker import MaxNLocator

    return np.asarray(MaxNLocator(4, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi))


def _log_label(v: float, _pos=None) -> str:
    """``0.01``, ``1``, ``1000``, ``0.035``; ``1e-05`` and ``1e+06`` written ``1e-5`` and ``1e6``."""
    if v <= 0 or not np.isfinite(v):
        return ""
    text = f"{v:.3g}"
    if "e" not in text:
        return text
    m, e = text.split("e")
    return f"{m}e{int(e)}"


def _scaled_label(label: str, order: int, offset: float) -> str:
    """``"RTD [mm]"`` with ticks in ``10^order`` units and ``offset`` taken off them.

    Examples
    --------
    >>> _scaled_label("RTD = y_II - y_I [mm]", -4, 0.0)
    'RTD = y_II - y_I [1e-4 mm]'
    >>> _scaled_label("RMS error [mm]", -6, 0.0347)
    'RMS error - 0.0347 [1e-6 mm]'
    >>> _scaled_label("count", 3, 0.0)
    'count [1e3]'
    """
    name, unit = label, ""
    m = re.fullmatch(r"(.*?)\s*\[([^\]]*)\]\s*", label, flags=re.S)
    if m:
        name, unit = m.group(1), m.group(2)
    if offset:
        name = f"{name} {'-' if offset > 0 else '+'} {abs(offset):.6g}"
    scale = f"1e{order}" if order else ""
    inside = " ".join(p for p in (scale, unit) if p)
    return f"{name} [{inside}]" if inside else name


def fold_offsets(fig) -> None:
    """Write each axis's power of ten and offset into its label instead of beside its ticks.

    matplotlib writes ``1e-4`` (or ``+3.47e-2``) above a y axis, where it collides with a
    left-aligned panel title; the label ``"RTD [1e-4 mm]"`` says the same. This reads the
    formatter's choice from the tick locations without rendering; `save_figure` calls it,
    and a second call changes nothing.
    """
    from matplotlib.ticker import ScalarFormatter

    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            fmt = axis.get_major_formatter()
            label = axis.get_label_text()
            if (not isinstance(fmt, ScalarFormatter) or not label or not axis.get_visible()
                    or not axis.offsetText.get_visible()):  # folded already
                continue
            fmt.set_locs(axis.get_majorticklocs())
            if fmt.get_offset():
                # The exponent the tick labels were formatted with: matplotlib 3.11 made the
                # attribute private without a public replacement (older versions: public).
                oom = getattr(fmt, "_orderOfMagnitude", None)
                oom = fmt.orderOfMagnitude if oom is None else oom
                axis.set_label_text(_scaled_label(label, oom, fmt.offset))
                axis.offsetText.set_visible(False)


def legend_outside(ax, ncol: int = 1, **kwargs):
    """A legend to the right of ``ax``, outside its data area (None when nothing is labelled).

    Parameters
    ----------
    ax : matplotlib Axes
    ncol : int
        Legend columns.
    **kwargs
        Passed to ``Axes.legend``.

    Returns
    -------
    matplotlib Legend or None
    """
    if not ax.get_legend_handles_labels()[0]:
        return None
    opts = {"loc": "upper left", "bbox_to_anchor": (1.02, 1.0), "borderaxespad": 0.0,
            "fontsize": 8, "ncol": ncol, "frameon": False}
    return ax.legend(**{**opts, **kwargs})


def save_figure(fig, path: str | Path, tight: bool = True) -> Path:
    """Write ``fig`` as PNG atomically and close it.

    The PNG carries no ``Software`` chunk and a white background, so it is reproducible.
    ``tight=False`` keeps the figure's own size: for figures laid out by
    `arrange` (``bbox_inches="tight"`` draws them twice).
    """
    plt = _plt()
    try:
        fold_offsets(fig)
        with atomic_path(path) as tmp:
            # zlib level 3: a third of the default level 6's encoding time, files ~10 % larger.
            fig.savefig(tmp, format="png", dpi=PNG_DPI, bbox_inches="tight" if tight else None,
                        facecolor="white", metadata={"Software": None},
                        pil_kwargs={"compress_level": 3})
    finally:
        plt.close(fig)
    return Path(path)


def legends_room(fig, axes) -> float:
    """A grid and an outside legend (`legend_outside`) on each of ``axes``; the inches the
    widest legend needs to their right (0.3 with none)."""
    legs = []
    for ax in axes:
        ax.grid(True, alpha=0.3)
        legs.append(legend_outside(ax))
    return max((text_width(fig, leg) for leg in legs if leg is not None), default=0.0) + 0.3


def save_column(fig, axes, path, *, width: float, heights, title_lines: int) -> Path:
    """Stack ``axes`` in one column ``width`` inches wide (rows ``heights``, 0.2 apart) under
    ``title_lines`` lines of title, their legends outside on the right, and save the figure."""
    room = legends_room(fig, axes)
    arrange(fig, [(ax, (k, k + 1), (0, 1)) for k, ax in enumerate(axes)], widths=[width],
            heights=heights, hgaps=[0.2] * (len(axes) - 1),
            edges=Edges(top=0.3 + title_lines * TITLE_LINE, right=room + 0.1))
    return save_figure(fig, path, tight=False)
