"""Figures as PNG files. matplotlib is imported inside each function, with the Agg backend.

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
           "signals_figure", "small_gain_figure", "envelope", "PNG_DPI"]

#: Resolution of every saved PNG.
PNG_DPI = 110
#: Signals longer than this are plotted as their min/max envelope.
MAX_PLOT_POINTS = 20_000
#: ``|M(jw)|`` below this is rounding of ``P/P_n - 1 = 0`` and is not drawn.
M_ROUNDING = 1e-12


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


def bode_margins(margins, path: str | Path, title: str = "Loop at the plant input") -> Path:
    """Bode plot of ``L(jw)`` with the gain and phase margins marked."""
    plt = _plt()
    w = margins.frequencies
    L = margins.loop_response
    mag = 20 * np.log10(np.maximum(np.abs(L), 1e-300))
    phase = np.degrees(np.unwrap(np.angle(L)))
    # Put the phase crossover branch near -180 deg, as MATLAB's margin plot does.
    k = int(np.argmin(np.abs(mag)))
    phase -= 360.0 * np.round((phase[k] + 180.0) / 360.0 - 0.5 * np.sign(margins.phase_margin)
                              if np.isfinite(margins.phase_margin) else 0.0)
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 5.5))
    ax1.semilogx(w, mag, color="C0", label="|L(jw)|")
    ax1.axhline(0.0, color="0.5", lw=0.8, ls="--")
    ax2.semilogx(w, phase, color="C0", label="arg L(jw)")
    ax2.axhline(-180.0, color="0.5", lw=0.8, ls="--")
    wc = margins.gain_crossover_frequency
    if np.isfinite(wc):
        ax1.axvline(wc, color="C3", lw=0.8)
        ax2.axvline(wc, color="C3", lw=0.8,
                    label=f"PM {margins.phase_margin:.1f} deg at {wc:.3g} rad/s")
        ax2.plot([wc, wc], [-180.0, -180.0 + margins.phase_margin], color="C3", lw=2.5)
    wp = margins.phase_crossover_frequency
    if np.isfinite(wp):
        ax2.axvline(wp, color="C2", lw=0.8)
        ax1.axvline(wp, color="C2", lw=0.8,
                    label=f"GM {margins.gain_margin_db:.1f} dB at {wp:.3g} rad/s")
        ax1.plot([wp, wp], [0.0, -margins.gain_margin_db], color="C2", lw=2.5)
    ax1.set_ylabel("magnitude [dB]")
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [rad/s]")
    ax1.set_title(f"{title}: Ms {margins.Ms:.2f}, delay margin {margins.delay_margin * 1e3:.3g} ms")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="best", fontsize=8)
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


def _finish(ax, legend_cols: int = 1):
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=8, ncol=legend_cols)


def tracking_figure(path: str | Path, *, references: list[Curve], outputs: list[Curve],
                    errors: list[Curve], t_unit: str | None, y_unit: str | None,
                    title: str) -> Path:
    """Reference and outputs against time (top) and the tracking errors (bottom).

    Parameters
    ----------
    path : path of the PNG to write.
    references : curves of ``r(t)`` (one per distinct reference signal).
    outputs : curves of ``y(t)``, one per run.
    errors : curves of ``e(t) = y(t) - r(t)``, one per run, same order as ``outputs``.
    t_unit, y_unit : units of time and of the output, from the log metadata.
    title : str
    """
    with report_style() as plt:
        fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8.0, 6.0),
                                       gridspec_kw={"height_ratios": [2.2, 1.0]})
        for c in references:
            _plot(ax1, c, color="k", ls="--", lw=1.4)
        for i, c in enumerate(outputs):
            _plot(ax1, c, color=f"C{i % 10}")
        for i, c in enumerate(errors):
            _plot(ax2, c, color=f"C{i % 10}", lw=0.9)
        ax2.axhline(0.0, color="0.5", lw=0.8)
        ax1.set_ylabel(f"r(t), y(t) [{_unit(y_unit)}]")
        ax2.set_ylabel(f"e = y - r [{_unit(y_unit)}]")
        ax2.set_xlabel(f"time t [{_unit(t_unit)}]")
        ax1.set_title(title)
        _finish(ax1, legend_cols=1 if len(outputs) < 4 else 2)
        _finish(ax2)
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
        fig, ax = plt.subplots(figsize=(8.0, 4.2))
        for i, c in enumerate(curves):
            _plot(ax, c, color=f"C{i % 10}")
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_ylabel(f"{quantity} [{_unit(unit)}]")
        ax.set_xlabel(f"time t [{_unit(t_unit)}]")
        ax.set_title(title)
        _finish(ax, legend_cols=1 if len(curves) < 5 else 2)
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
        fig, ax = plt.subplots(figsize=(8.0, 4.6))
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
        ax.legend(loc="best", fontsize=8)
        return save_figure(fig, path)
