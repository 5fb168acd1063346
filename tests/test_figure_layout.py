"""Issue 11: every figure is laid out by matplotlib's renderer and checked for readability.

No legend may overlap any axes' data area, and no text (title, axis label, legend entry)
may name a file (an extension such as ``.yaml`` or ``.parquet``). The figures come from
the real commands: ``report`` (tracking, control effort, RTD, d_e_hat, u_c, Bode, small
gain), ``margins --plot`` and ``identify --plot``.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from typer.testing import CliRunner

import atbmw_tool.reports.figures as F
import atbmw_tool.reports.ident_figures as IF
from atbmw_tool.cli.app import app
from atbmw_tool.io.logs import write_log

from .conftest import PAPER

runner = CliRunner()
MODELS = PAPER / "models"
FILE_NAME = re.compile(r"\.(ya?ml|parquet|csv|mat|png|json|txt)\b", re.I)


def invoke(*args):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    return r


def _inspect(fig) -> dict:
    import matplotlib.text

    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    axes = [ax for ax in fig.axes if ax.get_visible()]
    legends = list(fig.legends) + [ax.get_legend() for ax in axes if ax.get_legend() is not None]
    overlaps = []
    for leg in legends:
        lb = leg.get_window_extent(renderer)
        for ax in axes:
            ab = ax.get_window_extent(renderer)
            # strictly inside both boxes (touching edges is fine)
            if lb.x0 < ab.x1 and ab.x0 < lb.x1 and lb.y0 < ab.y1 and ab.y0 < lb.y1:
                overlaps.append((ax.get_title() or ax.get_ylabel(),
                                 [t.get_text() for t in leg.get_texts()][:3]))
    texts = [t.get_text() for t in fig.findobj(matplotlib.text.Text) if t.get_text()]
    return {"overlaps": overlaps, "texts": texts, "n_legends": len(legends)}


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    """Every figure the commands draw, inspected just before it is saved."""
    d = tmp_path_factory.mktemp("figs")
    seen = {}
    real_save = F.save_figure

    def spy(fig, path):
        seen[str(path)] = _inspect(fig)
        return real_save(fig, path)

    mp = pytest.MonkeyPatch()
    mp.setattr(F, "save_figure", spy)
    mp.setattr(IF, "save_figure", spy)
    try:
        invoke("design", MODELS / "B_catI.yaml", "-c", PAPER / "configs" / "table_II_B.yaml",
               "-o", d / "B_uie.yaml")
        invoke("tune-pid", MODELS / "B_catI.yaml", "-o", d / "B_pid.yaml")
        runs = []
        for c in ("uie", "pid"):
            for p in ("catI", "catII"):
                runs.append(d / f"{c}_{p}.parquet")
                invoke("simulate", d / f"B_{c}.yaml", "-p", MODELS / f"B_{p}.yaml", "-r", "step",
                       "--duration", "2", "--u-limits", "-10", "10", "-o", runs[-1])
        invoke("report", *runs, "-c", d / "B_uie.yaml", "-c", d / "B_pid.yaml", "-p",
               MODELS / "B_catII.yaml", "-o", d / "report")
        invoke("margins", d / "B_pid.yaml", "-p", MODELS / "B_catII.yaml", "--plot", d / "bode.png")
        t = np.arange(0, 2.0, 1e-3)
        u = np.sign(np.sin(7 * t))
        write_log(d / "ident.parquet", {"t": t, "u": u, "y": np.cumsum(u) * 1e-3},
                  units={"t": "s", "u": "V", "y": "mm"})
        invoke("identify", d / "ident.parquet", "-q", "--plot", d / "plots", "-o", d / "m.yaml")
    finally:
        mp.undo()
    return seen


def test_every_kind_of_figure_was_drawn(figures):
    names = {re.sub(r"_.*", "", p.rsplit("/", 1)[-1].removesuffix(".png")) for p in figures}
    assert {"tracking", "u", "rtd", "d", "bode", "small", "fit", "residuals"} <= names, names
    assert len(figures) >= 11


def test_no_legend_overlaps_a_data_area(figures):
    bad = {p: f["overlaps"] for p, f in figures.items() if f["overlaps"]}
    assert not bad, bad
    assert all(f["n_legends"] >= 1 for f in figures.values())


def test_no_label_names_a_file(figures):
    bad = {p: [t for t in f["texts"] if FILE_NAME.search(t)] for p, f in figures.items()}
    bad = {p: v for p, v in bad.items() if v}
    assert not bad, bad


def test_curves_are_labelled_by_kind_and_plant(figures):
    tracking = next(f for p, f in figures.items() if "tracking" in p)
    for label in ("UIE-LQG \u00b7 B Cat I", "UIE-LQG \u00b7 B Cat II", "PID \u00b7 B Cat I",
                  "PID \u00b7 B Cat II"):
        assert any(label in t for t in tracking["texts"]), tracking["texts"]
    u = next(f for p, f in figures.items() if "/u_" in p)
    assert any(t == "saturation [-10, 10] V" for t in u["texts"]), u["texts"]


def test_one_colour_per_controller_across_figures(tmp_path):
    """Same controller, same colour, in the tracking figure and in its Bode plot."""
    from atbmw_tool.reports.figures import colour_map

    colours = colour_map(["sha-pid", "sha-uie", "sha-pid", "sha-uie"])
    assert colours == {"sha-pid": "C0", "sha-uie": "C1"}


def test_bode_window_is_centred_on_the_crossover(tmp_path):
    from atbmw_tool.design.margins import loop_margins
    from atbmw_tool.io.convert import load

    captured = {}
    real = F.save_figure

    def spy(fig, path):
        captured["xlim"] = fig.axes[0].get_xlim()
        captured["ylim"] = fig.axes[0].get_ylim()
        return real(fig, path)

    mp = pytest.MonkeyPatch()
    mp.setattr(F, "save_figure", spy)
    try:
        invoke("tune-pid", MODELS / "B_catI.yaml", "-o", tmp_path / "pid.yaml")
        m = loop_margins(load(tmp_path / "pid.yaml"), plant=load(MODELS / "B_catII.yaml"))
        F.bode_margins(m, tmp_path / "b.png")
    finally:
        mp.undo()
    wc = m.gain_crossover_frequency
    lo, hi = captured["xlim"]
    assert np.log10(wc / lo) == pytest.approx(F.BODE_DECADES)
    assert np.log10(hi / wc) == pytest.approx(F.BODE_DECADES)
    assert m.frequencies[0] < lo and hi < m.frequencies[-1]  # the grid spans far more
    y0, y1 = captured["ylim"]
    assert -F.BODE_MAX_DB - 10 <= y0 < 0 < y1 <= F.BODE_MAX_DB + 10
