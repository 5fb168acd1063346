"""Figures of a loop: Bode with every crossover marked, Nyquist, and the small-gain test (A.16).

* `loop_figure`: ``|L|`` and ``arg L`` with every gain crossover (0 dB, with its phase
  margin) and every phase crossover (-180 deg, with its gain margin) of
  `loop_margins` marked, the crossover that sets the delay
  margin marked apart, and a title in the form of MATLAB's ``margin``; with a
  `NyquistResult`, the Nyquist plot beside it, the -1 point,
  the count and its convention, and the indentation stated.
* `small_gain_figure`: ``|M(jw)|`` against each controller's bound
  ``|1 + 1/(H P_n)|`` (top) and the gap (bottom), the point where the infimum binds marked
  (at the left edge with "w -> 0" when the closed-form limit binds) and the interior
  near-touch marked when it does not bind.

Markers carry gids naming what they mark and the frequency (``ref|gain_crossover:<w>``,
``ref|phase_crossover:<w>``, ``ref|delay_margin:<w>``, ``ref|small_gain_worst:<key>:<w>``),
so a test can check that every crossover is on the plot.
"""

from __future__ import annotations

import numpy as np

from .figures import (BODE_DECADES, BODE_MAX_DB, lean_log_axis, legends_room,
                      report_style, save_column, save_figure)
from .layout import TITLE_LINE, Edges, arrange
from .visual import (GUIDE_COLOUR, NEUTRAL_COLOUR, REFERENCE_COLOUR, data_line, ref_hline, ref_line,
                     ref_point, ref_vline)

__all__ = ["loop_figure", "small_gain_figure", "margin_title", "bode_window", "bode_margins",
           "NYQUIST_MAX_MAGNITUDE"]

#: |L| beyond this is drawn on the circle of this radius (dotted), as python-control's
#: ``max_curve_magnitude`` does, so the loop at infinity stays on the plot.
NYQUIST_MAX_MAGNITUDE = 5.0


def _fmt_w(w: float) -> str:
    return f"{w:.3g} rad/s"


def margin_title(m) -> str:
    """MATLAB ``margin``'s title, with the gain margin on each side (``allmargin``'s list):
    ``Gm up 6.02 dB (at 3.1 rad/s), down Inf, Pm = 45.2 deg (at 1.2 rad/s)``, and a second
    line with the delay margin, Ms and the closed loop.
    """
    def side(db, w):
        return "Inf" if not np.isfinite(db) else f"{db:.3g} dB (at {_fmt_w(w)})"

    gm = (f"Gm up {side(m.upward_gain_margin_db, m.upward_gain_margin_frequency)}, down "
          f"{side(m.downward_gain_margin_db, m.downward_gain_margin_frequency)}")
    pm = ("Pm = Inf" if not np.isfinite(m.phase_margin) else
          f"Pm = {m.phase_margin:.3g} deg (at {_fmt_w(m.gain_crossover_frequency)})")
    if not m.stable:
        dm = "closed loop UNSTABLE"
    elif np.isfinite(m.delay_margin):
        dm = (f"delay margin {m.delay_margin * 1e3:.3g} ms (at {_fmt_w(m.delay_margin_frequency)}), "
              f"Ms {m.Ms:.3g}, closed loop stable")
    else:
        dm = f"delay margin Inf, Ms {m.Ms:.3g}, closed loop stable"
    return f"{gm}, {pm}\n{dm}"


def bode_window(m) -> tuple[float, float]:
    """`BODE_DECADES` decades beyond the lowest and highest crossover, inside the grid."""
    w = np.asarray(m.frequencies, dtype=float)
    marks = np.concatenate([np.asarray(m.gain_crossover_frequencies, dtype=float),
                            np.asarray(m.phase_crossover_frequencies, dtype=float)])
    marks = marks[np.isfinite(marks) & (marks > 0)]
    if not marks.size:
        marks = np.array([m.Ms_frequency]) if np.isfinite(m.Ms_frequency) else \
            np.array([np.sqrt(w[0] * w[-1])])
    lo, hi = marks.min() * 10 ** -BODE_DECADES, marks.max() * 10 ** BODE_DECADES
    return max(lo, float(w[0])), min(hi, float(w[-1]))


def _band(values: np.ndarray, must, pad: float, limit: float | None = None):
    v = values[np.isfinite(values)]
    lo, hi = (float(v.min()), float(v.max())) if v.size else (-1.0, 1.0)
    if limit is not None:
        lo, hi = max(lo, -limit), min(hi, limit)
    for x in must:
        if np.isfinite(x):
            lo, hi = min(lo, x), max(hi, x)
    return lo - pad, hi + pad


def _phase(m) -> np.ndarray:
    """The unwrapped phase, on the branch that puts the reported crossover near -180 deg."""
    L = np.asarray(m.loop_response)
    mag = 20 * np.log10(np.maximum(np.abs(L), 1e-300))
    phase = np.degrees(np.unwrap(np.angle(L)))
    k = int(np.argmin(np.abs(mag)))
    if np.isfinite(m.phase_margin):
        phase -= 360.0 * np.round((phase[k] + 180.0) / 360.0 - 0.5 * np.sign(m.phase_margin))
    return phase


def _bode(ax1, ax2, m, colour: str, key: str) -> None:
    w = np.asarray(m.frequencies)
    mag = 20 * np.log10(np.maximum(np.abs(np.asarray(m.loop_response)), 1e-300))
    phase = _phase(m)
    lw_ = np.log(w)
    at = lambda arr, x: float(np.interp(np.log(x), lw_, arr))  # noqa: E731
    data_line(ax1, w, mag, key=key, colour=colour, label="|L(jw)|")
    data_line(ax2, w, phase, key=key, colour=colour, label="arg L(jw)")
    ref_hline(ax1, 0.0, what="0 dB")
    ref_hline(ax2, -180.0, what="-180 deg")
    for x, pm in zip(m.gain_crossover_frequencies, m.phase_margins):
        reported = np.isclose(x, m.gain_crossover_frequency, rtol=1e-12)
        ph = at(phase, x)
        fill = colour if reported else "white"
        ref_point(ax1, x, 0.0, what=f"gain_crossover:{float(x)!r}", colour=colour, mfc=fill,
                  label=f"gain crossover {_fmt_w(x)}" + (" (Pm)" if reported else ""))
        ref_line(ax2, [x, x], [-180.0, ph], what=f"phase_margin:{float(x)!r}", colour=GUIDE_COLOUR, lw=1.6)
        ref_point(ax2, x, ph, what=f"gain_crossover:{float(x)!r}", colour=colour, mfc=fill,
                  label=f"PM {pm:.3g} deg at {_fmt_w(x)}")
    for x, gm in zip(m.phase_crossover_frequencies, m.gain_margins):
        if not x > 0:
            continue  # the DC crossover (w = 0) is in the title: no place on a log axis
        reported = np.isclose(x, m.phase_crossover_frequency, rtol=1e-12)
        fill = colour if reported else "white"
        mg = at(mag, x)
        ref_line(ax1, [x, x], [0.0, mg], what=f"gain_margin:{float(x)!r}", colour=GUIDE_COLOUR, lw=1.6)
        ref_point(ax1, x, mg, what=f"phase_crossover:{float(x)!r}", colour=colour, marker="s", mfc=fill,
                  label=f"GM {abs(20 * np.log10(gm)):.3g} dB {'up' if gm > 1 else 'down'} at "
                        f"{_fmt_w(x)}")
        ref_point(ax2, x, -180.0, what=f"phase_crossover:{float(x)!r}", colour=colour, marker="s",
                  mfc=fill, label=f"phase crossover {_fmt_w(x)}" + (" (Gm)" if reported else ""))
    if m.stable and np.isfinite(m.delay_margin_frequency):
        x = m.delay_margin_frequency
        ref_point(ax1, x, 0.0, what=f"delay_margin:{float(x)!r}", colour=REFERENCE_COLOUR, marker="D",
                  ms=9, mfc="none", mew=1.3,
                  label=f"delay margin {m.delay_margin * 1e3:.3g} ms (binds at {_fmt_w(x)})")


def _nyquist(ax, ny, colour: str, key: str) -> None:
    L = np.asarray(ny.response)
    R = NYQUIST_MAX_MAGNITUDE
    mag = np.abs(L)
    big = mag > R
    shown = np.where(big, L * R / np.where(big, mag, 1.0), L)
    inner = np.where(big, np.nan, 1.0)
    outer = np.where(big, 1.0, np.nan)
    data_line(ax, shown.real * inner, shown.imag * inner, key=key, colour=colour, label="L(jw), w >= 0")
    data_line(ax, shown.real * inner, -shown.imag * inner, key=key, colour=colour, ls="--",
              lw=0.9, label="mirror, w <= 0")
    if big.any():
        data_line(ax, shown.real * outer, shown.imag * outer, key=key, colour=colour, ls=":",
                  label=f"|L| > {R:g}, drawn at radius {R:g}")
        data_line(ax, shown.real * outer, -shown.imag * outer, key=key, colour=colour, ls=":")
    ref_point(ax, -1.0, 0.0, what="minus_one", colour=REFERENCE_COLOUR, marker="+", ms=11, mew=1.8,
              label="-1")
    t = np.linspace(0, 2 * np.pi, 181)
    ref_line(ax, np.cos(t), np.sin(t), what="unit_circle", colour=GUIDE_COLOUR, ls=":", lw=0.7)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("Re L [-]")
    ax.set_ylabel("Im L [-]")
    stable = "stable" if ny.stable else "UNSTABLE"
    poles = ny.imaginary_axis_poles
    where = ", ".join(sorted({f"s = {p.imag:+.3g}j" if p.imag else "s = 0" for p in poles})) or "none"
    ax.set_title(f"Nyquist: N = {ny.encirclements}, P = {ny.open_loop_rhp_poles}, "
                 f"Z = N + P = {ny.closed_loop_rhp_poles} ({stable})\n"
                 "N: clockwise encirclements of -1; P, Z: open- and closed-loop RHP poles\n"
                 f"indented right of {poles.size} imaginary-axis pole(s) ({where}), "
                 f"indent radius {ny.indent_radius:g}", fontsize=8)


def loop_figure(path, *, margins, nyquist=None, title: str, colour: str, key: str):
    """Bode of the loop (every crossover marked) and, given ``nyquist``, its Nyquist plot.

    Parameters
    ----------
    path : str or Path
        The PNG to write.
    margins : MarginsResult
    nyquist : NyquistResult, optional
        Drawn beside the Bode plot (for a loop whose plant is open-loop unstable).
    title : str
        What the loop is (controller on plant); the margins follow it as MATLAB's title does.
    colour, key : str
        The controller's colour and visual key.

    Returns
    -------
    Path
    """
    with report_style() as plt:
        fig = plt.figure()
        ax1 = fig.add_subplot()
        ax2 = fig.add_subplot(sharex=ax1)
        ax1.tick_params(labelbottom=False)
        _bode(ax1, ax2, margins, colour, key)
        ax1.set_xscale("log")
        lean_log_axis(ax1.xaxis)
        w_lo, w_hi = bode_window(margins)
        ax1.set_xlim(w_lo, w_hi)
        w = np.asarray(margins.frequencies)
        inside = (w >= w_lo) & (w <= w_hi)
        mag = 20 * np.log10(np.maximum(np.abs(np.asarray(margins.loop_response)), 1e-300))
        gms = [-20 * np.log10(g) for g, x in zip(margins.gain_margins,
                                                 margins.phase_crossover_frequencies) if x > 0]
        ax1.set_ylim(*_band(mag[inside], [0.0] + gms, 5.0, BODE_MAX_DB))
        ax2.set_ylim(*_band(_phase(margins)[inside], [-180.0], 10.0))
        ax1.set_ylabel("magnitude [dB]")
        ax2.set_ylabel("phase [deg]")
        ax2.set_xlabel("frequency [rad/s]")
        ax1.set_title(f"{title}\n{margin_title(margins)}", fontsize=9)
        room = legends_room(fig, (ax1, ax2))
        cells = [(ax1, (0, 1), (0, 1)), (ax2, (1, 2), (0, 1))]
        widths, wgaps = [5.2], []
        if nyquist is not None:
            ax3 = fig.add_subplot()
            _nyquist(ax3, nyquist, colour, key)
            cells.append((ax3, (0, 2), (1, 2)))
            widths.append(4.4)
            wgaps.append(room + 0.85)
        arrange(fig, cells, widths=widths, heights=[2.1, 2.1], hgaps=[0.2], wgaps=wgaps,
                edges=Edges(top=0.3 + 3 * TITLE_LINE,
                            right=0.25 if nyquist is not None else room + 0.1))
        return save_figure(fig, path, tight=False)


def bode_margins(margins, path, title: str = "Loop at the plant input", colour: str | None = None,
                 nyquist=None):
    """Bode plot of ``L(jw)`` with every crossover marked (and its Nyquist plot when given).

    The figure of ``atbmw margins --plot``: `loop_figure` in the first UIE-LQG colour.

    Parameters
    ----------
    margins : MarginsResult
    path : str or Path
    title : str
    colour : str, optional
    nyquist : NyquistResult, optional

    Returns
    -------
    Path
    """
    from .visual import CONTROLLER_COLOURS

    return loop_figure(path, margins=margins, nyquist=nyquist, title=title,
                       colour=colour or CONTROLLER_COLOURS[0], key="other:loop")


# ----------------------------------------------------------------- small gain (A.16)

def _gap_axis(ax, gaps) -> None:
    """A log axis for a positive gap; symmetric-log (ticks every other decade) when it is not."""
    from matplotlib.ticker import FixedLocator, FuncFormatter

    v = np.concatenate([np.asarray(g, dtype=float).ravel() for g in gaps])
    v = v[np.isfinite(v)]
    if v.size and v.min() > 0:
        ax.set_yscale("log")
        lean_log_axis(ax.yaxis)
        return
    ref_hline(ax, 0.0, what="zero gap", colour=REFERENCE_COLOUR, ls="-")
    nonzero = np.abs(v[v != 0])
    lin = float(10 ** np.floor(np.log10(nonzero.min()))) if nonzero.size else 1e-3
    top = float(10 ** np.ceil(np.log10(max(nonzero.max(), lin)))) if nonzero.size else 1.0
    ax.set_yscale("symlog", linthresh=lin)
    ax.set_ylim(-lin * 10 if v.min() >= -lin else v.min() * 1.5, top)
    decades = np.arange(np.log10(lin), np.log10(top) + 1, 2)
    ticks = sorted({0.0, *(10 ** decades), *(-(10 ** decades[10 ** decades <= -v.min() * 10]))})
    ax.yaxis.set_major_locator(FixedLocator(ticks))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: "0" if y == 0 else f"{y:.0e}"))


def _worst_marks(ax_top, ax_gap, entry, w0: float) -> None:
    rob, colour, key = entry["robustness"], entry["colour"], entry["key"]
    if rob.binding == "dc":
        x, where = w0, "w -> 0 (closed form)"
    elif rob.binding == "high_frequency":
        x, where = float(rob.frequencies[-1]), "w -> inf (closed form)"
    else:
        x, where = float(rob.worst_frequency), _fmt_w(rob.worst_frequency)
    holds = "holds" if rob.small_gain_holds else "VIOLATED"
    ref_point(ax_gap, x, rob.margin, what=f"small_gain_worst:{key}:{rob.binding}:{float(x)!r}",
              colour=colour, marker="*", ms=12, label=f"{entry['label']}: infimum {rob.margin:.3g} "
              f"at {where} ({holds})")
    if rob.binding != "interior" and np.isfinite(rob.interior_frequency):
        xi = float(rob.interior_frequency)
        ref_point(ax_gap, xi, rob.interior_margin, what=f"small_gain_near:{key}:{float(xi)!r}",
                  colour=colour, marker="o", mfc="white", ms=7,
                  label=f"{entry['label']}: near-touch {rob.interior_margin:.3g} at {_fmt_w(xi)}")
        ref_vline(ax_top, xi, what=f"small_gain_near:{key}", colour=colour)
    ref_vline(ax_top, x, what=f"small_gain_worst:{key}", colour=colour, ls="--")


def small_gain_figure(path, *, entries, title: str):
    """The small-gain test (A.16) of one or more controllers on one plant.

    Parameters
    ----------
    path : str or Path
    entries : list of dict
        ``{"label", "key", "colour", "robustness"}`` per controller (a RobustnessResult of
        `check_robustness`); controllers sharing a
        nominal model share ``|M|``, drawn once.
    title : str

    Returns
    -------
    Path
    """
    with report_style() as plt:
        fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True)
        drawn_m = []
        for e in entries:
            rob = e["robustness"]
            w = np.asarray(rob.frequencies)
            m = np.asarray(rob.m_magnitude)
            if not any(np.array_equal(m, d) for d in drawn_m):
                drawn_m.append(m)
                shown = np.where(m > 1e-12, m, np.nan)  # |M| = 0 to rounding: nothing to draw
                data_line(ax1, w, shown, key="other:mismatch", colour=NEUTRAL_COLOUR, lw=1.4,
                          label="|M(jw)| = |P/P_n - 1|")
            data_line(ax1, w, np.asarray(rob.bound), key=e["key"], colour=e["colour"],
                      label=f"|1 + 1/(H P_n)|, {e['label']}")
            data_line(ax2, w, np.asarray(rob.bound) - m, key=e["key"], colour=e["colour"],
                      label=f"gap, {e['label']}")
        w0 = float(min(np.asarray(e["robustness"].frequencies)[0] for e in entries))
        for e in entries:
            _worst_marks(ax1, ax2, e, w0)
        ax1.set_xscale("log")
        ax1.set_yscale("log")
        lean_log_axis(ax1.xaxis)
        lean_log_axis(ax1.yaxis)
        _gap_axis(ax2, [np.asarray(e["robustness"].bound) - np.asarray(e["robustness"].m_magnitude)
                        for e in entries] + [[e["robustness"].margin for e in entries]])
        ax1.set_ylabel("magnitude [-]")
        ax2.set_ylabel("gap = bound - |M| [-]")
        ax2.set_xlabel("frequency w [rad/s] (the left edge stands for w -> 0)")
        unstable = [e for e in entries if not e["robustness"].m_stable]
        ax1.set_title(title + ("\nM(s) unstable: (A.16) is indicative only" if unstable else ""))
        return save_column(fig, (ax1, ax2), path, width=6.3, heights=[2.6, 2.0], title_lines=2)
