"""Figures as PNG files. matplotlib is imported inside each function, with the Agg backend.

Readability rules, checked by a test that lays every figure out with matplotlib's renderer:
legends sit outside the axes (to the right), curves are labelled by controller kind and
plant ("UIE-LQG · B Cat II", never a file name), each controller keeps one colour in every
figure (:func:`colour_map`; its runs on different plants differ by line style), the control
effort is drawn against its saturation limits (:func:`control_figure`), and the Bode plot
spans :data:`BODE_DECADES` decades either side of the crossover with the magnitude clipped to
the band it takes there.

Every figure is reproducible byte for byte: drawn under matplotlib's default style
(whatever the user's ``matplotlibrc`` says), with a fixed SVG hash salt, and saved as a
PNG without the ``Software`` text chunk, so the same data and the same matplotlib give
the same file. Long signals are reduced to their min/max envelope before plotting, which
keeps every peak visible and the drawing time bounded.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_path

__all__ = ["bode_margins", "save_figure", "report_style", "Curve", "tracking_figure",
           "signals_figure", "small_gain_figure", "envelope", "PNG_DPI", "control_figure",
           "curve_label", "plant_label", "kind_label", "colour_map", "legend_outside",
           "BODE_DECADES", "LINE_STYLES"]

#: Resolution of every saved PNG.
PNG_DPI = 110
#: Signals longer than this are plotted as their min/max envelope.
MAX_PLOT_POINTS = 20_000
#: ``|M(jw)|`` below this is rounding of ``P/P_n - 1 = 0`` and is not drawn.
M_ROUNDING = 1e-12
#: The Bode plot spans this many decades below and above the crossover.
BODE_DECADES = 2.5
#: The magnitude axis never extends beyond this many dB from 0 dB.
BODE_MAX_DB = 80.0
#: Line styles of one controller's runs on its first, second, ... plant.
LINE_STYLES = ("-", "--", ":", "-.")
_PALETTE = tuple(f"C{i}" for i in range(10))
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
    import re

    if not name:
        return "unknown plant"
    stem = Path(str(name)).name
    stem = re.sub(r"\.(ya?ml|parquet|csv|mat|json)$", "", stem, flags=re.I)
    m = re.fullmatch(r"(.+?)_cat(I{1,3}|IV|V)", stem)
    if m:
        return f"{m.group(1).replace('_', ' ')} Cat {m.group(2)}"
    return stem.replace("_", " ")


def curve_label(kind: str | None, plant: str | None) -> str:
    """``"UIE-LQG · B Cat II"``: controller kind and plant, the label of a run's curves.

    Parameters
    ----------
    kind : str or None
        Controller kind (``uie_lqg``, ``lqg``, ``pid``).
    plant : str or None
        Plant path or name (see :func:`plant_label`).

    Returns
    -------
    str

    Examples
    --------
    >>> curve_label("uie_lqg", "B_catII.yaml")
    'UIE-LQG · B Cat II'
    """
    return f"{kind_label(kind)} \u00b7 {plant_label(plant)}"


def colour_map(keys) -> dict:
    """One colour per distinct key (a controller), in order of first appearance.

    Parameters
    ----------
    keys : iterable of hashable
        Controller identities (e.g. their sha256), repeats allowed.

    Returns
    -------
    dict
        Key -> matplotlib colour (``"C0"``, ``"C1"``, ...; cycling after ten).

    Examples
    --------
    >>> colour_map(["a", "b", "a"])
    {'a': 'C0', 'b': 'C1'}
    """
    out: dict = {}
    for k in keys:
        if k not in out:
            out[k] = _PALETTE[len(out) % len(_PALETTE)]
    return out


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
                                                       "path.simplify": True}):
        yield plt


def save_figure(fig, path: str | Path) -> Path:
    """Write ``fig`` as PNG atomically and close it.

    The PNG carries no ``Software`` chunk and a white background, so it is reproducible.
    """
    plt = _plt()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=PNG_DPI, bbox_inches="tight", facecolor="white",
                        metadata={"Software": None})
    finally:
        plt.close(fig)
    return Path(path)


def _bode_window(margins) -> tuple[float, float]:
    """``BODE_DECADES`` decades either side of the crossover, inside the computed grid."""
    w = np.asarray(margins.frequencies, dtype=float)
    centre = next((float(x) for x in (margins.gain_crossover_frequency,
                                      margins.phase_crossover_frequency, margins.Ms_frequency)
                   if np.isfinite(x) and x > 0), float(np.sqrt(w[0] * w[-1])))
    lo, hi = centre * 10 ** -BODE_DECADES, centre * 10 ** BODE_DECADES
    return max(lo, float(w[0])), min(hi, float(w[-1]))


def _band(values: np.ndarray, must: list[float], pad: float, limit: float | None = None):
    v = values[np.isfinite(values)]
    lo, hi = (float(v.min()), float(v.max())) if v.size else (-1.0, 1.0)
    if limit is not None:
        lo, hi = max(lo, -limit), min(hi, limit)
    for m in must:
        if np.isfinite(m):
            lo, hi = min(lo, m), max(hi, m)
    return lo - pad, hi + pad


def bode_margins(margins, path: str | Path, title: str = "Loop at the plant input",
                 colour: str = "C0") -> Path:
    """Bode plot of ``L(jw)`` with the gain and phase margins marked.

    The frequency axis spans :data:`BODE_DECADES` decades either side of the gain
    crossover (else the phase crossover, else the sensitivity peak); the magnitude axis
    covers the band ``|L|`` takes there (at most :data:`BODE_MAX_DB` from 0 dB) and the
    margin markers; legends sit outside the axes.

    Parameters
    ----------
    margins : MarginsResult
        From :func:`atbmw_tool.design.margins.loop_margins`.
    path : str or Path
        The PNG to write.
    title : str
    colour : str
        The controller's colour (:func:`colour_map`).

    Returns
    -------
    Path
    """
    plt = _plt()
    w = margins.frequencies
    L = margins.loop_response
    mag = 20 * np.log10(np.maximum(np.abs(L), 1e-300))
    phase = np.degrees(np.unwrap(np.angle(L)))
    # Put the phase crossover branch near -180 deg, as MATLAB's margin plot does.
    k = int(np.argmin(np.abs(mag)))
    phase -= 360.0 * np.round((phase[k] + 180.0) / 360.0 - 0.5 * np.sign(margins.phase_margin)
                              if np.isfinite(margins.phase_margin) else 0.0)
    w_lo, w_hi = _bode_window(margins)
    inside = (w >= w_lo) & (w <= w_hi)
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8.5, 5.5))
    ax1.semilogx(w, mag, color=colour, label="|L(jw)|")
    ax1.axhline(0.0, color="0.5", lw=0.8, ls="--")
    ax2.semilogx(w, phase, color=colour, label="arg L(jw)")
    ax2.axhline(-180.0, color="0.5", lw=0.8, ls="--")
    wc = margins.gain_crossover_frequency
    if np.isfinite(wc):
        ax1.axvline(wc, color="k", lw=0.8)
        ax2.axvline(wc, color="k", lw=0.8,
                    label=f"PM {margins.phase_margin:.1f} deg at {wc:.3g} rad/s")
        ax2.plot([wc, wc], [-180.0, -180.0 + margins.phase_margin], color="k", lw=2.5)
    wp = margins.phase_crossover_frequency
    gm_marks = []
    if np.isfinite(wp) and w_lo <= wp <= w_hi:
        ax2.axvline(wp, color="0.45", lw=0.8)
        ax1.axvline(wp, color="0.45", lw=0.8,
                    label=f"GM {margins.gain_margin_db:.1f} dB at {wp:.3g} rad/s")
        ax1.plot([wp, wp], [0.0, -margins.gain_margin_db], color="0.45", lw=2.5)
        gm_marks.append(-margins.gain_margin_db)
    elif np.isfinite(wp):
        ax1.plot([], [], color="0.45", lw=0.8,
                 label=f"GM {margins.gain_margin_db:.1f} dB at {wp:.3g} rad/s (off the plot)")
    ax1.set_xlim(w_lo, w_hi)
    ax1.set_ylim(*_band(mag[inside], [0.0] + gm_marks, 5.0, BODE_MAX_DB))
    pm_mark = -180.0 + margins.phase_margin if np.isfinite(margins.phase_margin) else np.nan
    ax2.set_ylim(*_band(phase[inside], [-180.0, pm_mark], 10.0))
    ax1.set_ylabel("magnitude [dB]")
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [rad/s]")
    ax1.set_title(f"{title}: Ms {margins.Ms:.2f}, delay margin {margins.delay_margin * 1e3:.3g} ms")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        legend_outside(ax)
    return save_figure(fig, path)


# ----------------------------------------------------------------- time-domain figures

@dataclass(frozen=True, eq=False)
class Curve:
    """One line of a figure: a label and its samples, with optional line properties."""

    label: str
    x: np.ndarray
    y: np.ndarray
    style: dict = field(default_factory=dict)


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


def _unit(u: str | None) -> str:
    return u if u else "unit n/a"


def _plot(ax, c: Curve, **defaults):
    x, y = envelope(c.x, c.y)
    ax.plot(x, y, label=c.label, **{"lw": 1.1, **defaults, **c.style})


def _finish(ax, legend_cols: int = 1, legend: bool = True):
    ax.grid(True, alpha=0.3)
    if legend:
        legend_outside(ax, ncol=legend_cols)


def tracking_figure(path: str | Path, *, references: list[Curve], outputs: list[Curve],
                    errors: list[Curve], t_unit: str | None, y_unit: str | None,
                    title: str) -> Path:
    """Reference and outputs against time (top) and the tracking errors (bottom).

    Parameters
    ----------
    path : path of the PNG to write.
    references : curves of ``r(t)`` (one per distinct reference signal).
    outputs : curves of ``y(t)``, one per run.
    errors : curves of ``e(t) = y(t) - r(t)``, one per run, same order as ``outputs``
        (drawn in the same colours and styles; the top legend names them).
    t_unit, y_unit : units of time and of the output, from the log metadata.
    title : str
    """
    with report_style() as plt:
        fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(9.5, 6.0),
                                       gridspec_kw={"height_ratios": [2.2, 1.0]})
        for c in references:
            _plot(ax1, c, color="k", ls="--", lw=1.4)
        for i, c in enumerate(outputs):
            _plot(ax1, c, color=f"C{i % 10}")
        for i, (c, o) in enumerate(zip(errors, outputs + [None] * len(errors))):
            style = {k: v for k, v in (o.style if o is not None else {}).items() if k != "label"}
            _plot(ax2, Curve(c.label, c.x, c.y, {**style, **c.style}), color=f"C{i % 10}", lw=0.9)
        ax2.axhline(0.0, color="0.5", lw=0.8)
        ax1.set_ylabel(f"r(t), y(t) [{_unit(y_unit)}]")
        ax2.set_ylabel(f"e = y - r [{_unit(y_unit)}]")
        ax2.set_xlabel(f"time t [{_unit(t_unit)}]")
        ax1.set_title(title)
        _finish(ax1, legend_cols=1 if len(outputs) < 9 else 2)
        _finish(ax2, legend=False)
        return save_figure(fig, path)


def signals_figure(path: str | Path, *, curves: list[Curve], t_unit: str | None,
                   quantity: str, unit: str | None, title: str) -> Path:
    """Signals against time on one axis (RTD, the UIE estimate, the LQG effort).

    Parameters
    ----------
    path : path of the PNG to write.
    curves : the signals, each with its legend label.
    t_unit : unit of time.
    quantity : y-axis name, e.g. ``"RTD(t)"``; mathtext is allowed.
    unit : its unit, from the log metadata.
    title : str
    """
    with report_style() as plt:
        fig, ax = plt.subplots(figsize=(9.5, 4.2))
        for i, c in enumerate(curves):
            _plot(ax, c, color=f"C{i % 10}")
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_ylabel(f"{quantity} [{_unit(unit)}]")
        ax.set_xlabel(f"time t [{_unit(t_unit)}]")
        ax.set_title(title)
        _finish(ax, legend_cols=1 if len(curves) < 9 else 2)
        return save_figure(fig, path)


def control_figure(path: str | Path, *, curves: list[Curve], limits: list, t_unit: str | None,
                   unit: str | None, title: str) -> Path:
    """The control effort ``u(t)`` of each run against its saturation limits.

    Parameters
    ----------
    path : str or Path
        The PNG to write.
    curves : list of Curve
        ``u(t)`` of each run (colour and style in ``Curve.style``).
    limits : list of (lo, hi) or None
        The saturation limits each run was simulated with (input units), same order as
        ``curves``; None for a run without. Limits shared by every run are drawn once.
    t_unit, unit : str or None
        Units of time and of ``u``.
    title : str

    Returns
    -------
    Path
    """
    with report_style() as plt:
        fig, ax = plt.subplots(figsize=(9.5, 4.2))
        for i, c in enumerate(curves):
            _plot(ax, c, color=f"C{i % 10}")
        distinct = []
        for lim in limits:
            if lim is not None and tuple(lim) not in distinct:
                distinct.append(tuple(lim))
        u = unit or "unit n/a"
        for j, (lo, hi) in enumerate(distinct):
            who = "" if len(distinct) == 1 else " of " + ", ".join(
                c.label for c, lim in zip(curves, limits) if lim is not None and tuple(lim) == (lo, hi))
            for k, level in enumerate((lo, hi)):
                ax.axhline(level, color="k", lw=1.2, ls=LINE_STYLES[(j + 1) % len(LINE_STYLES)],
                           label=f"saturation [{lo:g}, {hi:g}] {u}{who}" if k == 0 else None)
        if not distinct:
            ax.plot([], [], " ", label="no saturation limits recorded (simulate --u-limits)")
        ax.set_ylabel(f"u(t) [{_unit(unit)}]")
        ax.set_xlabel(f"time t [{_unit(t_unit)}]")
        ax.set_title(title)
        _finish(ax, legend_cols=1 if len(curves) < 9 else 2)
        return save_figure(fig, path)


def small_gain_figure(robustness, path: str | Path, *, title: str) -> Path:
    """The small-gain test (A.16): ``|M(jw)|`` and ``|1 + 1/(H P_n)|`` against w, log-log.

    The worst frequency (smallest gap) is marked with the margin. Where ``|M|`` is zero to
    rounding (below :data:`M_ROUNDING`; the plant *is* the nominal model) there is nothing
    to draw on a log axis, and the figure says so.

    Parameters
    ----------
    robustness : RobustnessResult
        From :func:`atbmw_tool.design.robustness.check_robustness`.
    path : path of the PNG to write.
    title : str
    """
    w = np.asarray(robustness.frequencies, dtype=float)
    m = np.asarray(robustness.m_magnitude, dtype=float)
    b = np.asarray(robustness.bound, dtype=float)
    with report_style() as plt:
        fig, ax = plt.subplots(figsize=(9.5, 4.6))
        # |P/P_n - 1| below ~1e3 eps is rounding of a zero, not a mismatch worth a log axis.
        m_pos = np.where(m > M_ROUNDING, m, np.nan)
        b_pos = np.where(b > 0, b, np.nan)
        ax.loglog(w, b_pos, color="C0", lw=1.3, label="|1 + 1/(H(jw) P_n(jw))| (bound)")
        if np.any(np.isfinite(m_pos)):
            ax.loglog(w, m_pos, color="C3", lw=1.3, label="|M(jw)| = |P/P_n - 1|")
        else:
            # A legend entry, not free text: it cannot overlap the curves.
            ax.plot([], [], " ", label=f"|M(jw)| < {M_ROUNDING:g} everywhere (plant = nominal model)")
        wk = float(robustness.worst_frequency)
        holds = "holds" if robustness.small_gain_holds else "VIOLATED"
        if np.isfinite(wk) and wk > 0:
            ax.axvline(wk, color="C2", lw=0.9, ls="--",
                       label=f"worst w = {wk:.4g} rad/s, margin {robustness.margin:.4g} ({holds})")
            i = int(np.argmin(np.abs(np.log(w / wk))))
            for arr, colour in ((b_pos, "C0"), (m_pos, "C3")):
                if np.isfinite(arr[i]):
                    ax.plot([w[i]], [arr[i]], "o", color=colour, ms=5)
        ax.set_xlabel("frequency w [rad/s]")
        ax.set_ylabel("magnitude [-]")
        # An unstable M(s) voids the small-gain theorem's premise: say so where it is seen.
        ax.set_title(title if robustness.m_stable
                     else f"{title}\nM(s) unstable: (A.16) is indicative only")
        ax.grid(True, which="both", alpha=0.3)
        legend_outside(ax)
        return save_figure(fig, path)
