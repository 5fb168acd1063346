"""Figures as PNG files. matplotlib is imported inside each function, with the Agg backend."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.atomic import atomic_path

__all__ = ["bode_margins", "save_figure"]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path) -> Path:
    """Write ``fig`` as PNG atomically and close it."""
    plt = _plt()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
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
