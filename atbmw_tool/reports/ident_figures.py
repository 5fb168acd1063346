"""Figures of an identification: measured against predicted output, residual tests.

Lines are tagged and coloured by the visual language (`atbmw_tool.reports.visual`): the
measured output neutral, the simulated and one-step predictions Okabe-Ito blue and vermillion.
"""

from __future__ import annotations

from pathlib import Path

from .figures import _plt, legend_outside, save_figure
from .visual import NEUTRAL_COLOUR, OKABE_ITO, data_line, ref_gid

__all__ = ["identification_figures"]


def identification_figures(res, t, u, y, out_dir: Path, validation=None,
                           simulate=None) -> list[Path]:
    """``fit.png`` (measured vs simulated and one-step predicted) and ``residuals.png``.

    ``simulate(label, t, u, y) -> y_sim``: the simulation of a model the linear predictor
    cannot run (friction, a known loop); the fit is then output error and shows it alone.
    """
    from ..identification import compare, nrmse_fit

    plt = _plt()
    unit = res.model.output.unit
    records = [("estimation", t, u, y)] + ([("validation", *validation)] if validation else [])
    fig, axes = plt.subplots(len(records), 1, figsize=(8, 3.2 * len(records)), squeeze=False,
                             layout="constrained")
    for ax, (label, tt, uu, yy) in zip(axes[:, 0], records):
        x0 = res.x0 if label == "estimation" else None
        data_line(ax, tt, yy, key="other:measured", colour=NEUTRAL_COLOUR, lw=1.0, label="measured")
        if simulate is not None:
            y_sim = simulate(label, tt, uu, yy)
            data_line(ax, tt, y_sim, key="other:simulation", colour=OKABE_ITO[5], lw=1.0,
                      label=f"simulation, fit {nrmse_fit(yy, y_sim):.1f} %")
        else:
            y_sim, fit_sim = compare(res.model, tt, uu, yy, horizon="simulation", x0=x0)
            y_one, fit_one = compare(res.model, tt, uu, yy, horizon=1, K=res.K, x0=x0)
            data_line(ax, tt, y_sim, key="other:simulation", colour=OKABE_ITO[5], lw=1.0,
                      label=f"simulation, fit {fit_sim:.1f} %")
            data_line(ax, tt, y_one, key="other:one-step", colour=OKABE_ITO[6], lw=0.8, ls="--",
                      label=f"one-step, fit {fit_one:.1f} %")
        ax.set_title(f"{label} data")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{res.model.output.name} [{unit}]")
        legend_outside(ax)
        ax.grid(alpha=0.3)
    paths = [save_figure(fig, Path(out_dir) / "fit.png")]
    rt = res.residual_tests
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5.5), layout="constrained")
    for ax, lags, values, what in ((a1, rt.lags_auto, rt.autocorr, "residual autocorrelation"),
                                   (a2, rt.lags_cross, rt.crosscorr,
                                    "residual-input cross-correlation")):
        stem = ax.stem(lags, values, basefmt=" ", label=what)
        stem.markerline.set_gid(f"data|other:{what}")
        stem.baseline.set_gid(ref_gid("baseline"))
        stem.stemlines.set_gid(f"data|other:{what}")
        stem.markerline.set_color(OKABE_ITO[5])
        stem.stemlines.set_color(OKABE_ITO[5])
    for ax, passed, family in ((a1, rt.auto_passed, rt.family_band_auto),
                               (a2, rt.cross_passed, rt.family_band_cross)):
        ax.axhspan(-rt.band, rt.band, color=OKABE_ITO[3], alpha=0.2, gid=ref_gid("band"),
                   label=f"{rt.confidence * 100:.0f} % band per lag")
        for sign in (-1.0, 1.0):
            ax.axhline(sign * family, color=OKABE_ITO[6], linestyle="--", gid=ref_gid("band"),
                       label=(f"{rt.confidence * 100:.0f} % over all lags "
                              f"({'pass' if passed else 'FAIL'})") if sign > 0 else None)
        ax.set_xlabel("lag [samples]")
        ax.set_ylabel("correlation [-]")
        legend_outside(ax)
        ax.grid(alpha=0.3)
    a1.set_title("residual tests")
    paths.append(save_figure(fig, Path(out_dir) / "residuals.png"))
    return paths
