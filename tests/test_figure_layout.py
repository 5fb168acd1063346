"""Every figure is laid out by matplotlib's renderer and checked for readability and meaning.

The figures come from the real commands: ``report`` (overview, tracking, deviations, UIE
signals, effort, Bode with Nyquist, small gain, steps, the wind tunnel, the sweep),
``margins --plot`` and ``identify --plot``. For each we check that

* no legend overlaps any axes, and every text lies inside the saved figure;
* no text names a file;
* every line is tagged by the visual language (``data|...`` or ``ref|...``), at most four
  data curves share an axes, and a controller's curves have one colour in every figure;
* every gain and phase crossover that ``atbmw_tool.margins`` returns is marked on the Bode
  plot, and the delay margin's crossover;
* the small-gain worst point is where the infimum binds: at the closed-form w -> 0 limit
  (computed here from python-control's DC gains) or at a refined interior minimum (brute
  force on a dense grid of python-control frequency responses).
"""

from __future__ import annotations

import re

import control
import numpy as np
import pytest
from typer.testing import CliRunner

import atbmw_tool as at
import atbmw_tool.reports.figures as F
import atbmw_tool.reports.ident_figures as IF
import atbmw_tool.reports.loop_figures as LF
import atbmw_tool.reports.sweep_report as SR
import atbmw_tool.reports.time_figures as TF
from atbmw_tool.cli.app import app
from atbmw_tool.io.logs import write_log
from atbmw_tool.reports.visual import KIND_COLOURS, MAX_CURVES, MIN_LUMINANCE, visual_language

from .conftest import PAPER
from .report_inputs import small_sweep, wind_tunnel_dir

runner = CliRunner()
MODELS = PAPER / "models"
FILE_NAME = re.compile(r"\.(ya?ml|parquet|csv|mat|png|json|txt)\b", re.I)


def invoke(*args):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == 0, (r.output, r.exception)
    return r


def _colour(c) -> str:
    from matplotlib.colors import to_hex

    return to_hex(c)


# ----------------------------------------------------------------- readability of every axes

#: A snake_case word (``rms_error``, ``table_VII``); subscripts such as ``y_II`` or ``K_d`` are fine.
SNAKE = re.compile(r"\b[a-z]{2,}(?:_[A-Za-z0-9]+)+\b")
#: A unit in brackets: ``[mm]``, ``[%]``, ``[-]`` (dimensionless), ``[dB]``.
UNIT = re.compile(r"\[[^\]]+\]")
#: y labels of counts, the one kind of quantity without a unit.
COUNT_LABELS = frozenset({"number of plants"})
#: Pixels two boxes may share before they count as overlapping (anti-aliasing).
TOUCH = 0.5


def _hits(a, b) -> bool:
    return (min(a.x1, b.x1) - max(a.x0, b.x0) > TOUCH) and (min(a.y1, b.y1) - max(a.y0, b.y0) > TOUCH)


def _tick_labels(axis) -> list:
    """The visible, non-empty major tick labels inside the view, as drawn."""
    lo, hi = sorted(axis.get_view_interval())
    tol = 1e-9 * max(abs(lo), abs(hi), 1e-300)
    out = []
    for tick, loc in zip(axis.get_major_ticks(), axis.get_majorticklocs()):
        if not (lo - tol <= loc <= hi + tol) or not tick.get_visible():
            continue
        for label in (tick.label1, tick.label2):
            if label.get_visible() and label.get_text().strip():
                out.append(label)
    return out


def _number(text: str) -> bool:
    try:
        float(text.replace("\u2212", "-"))
    except ValueError:
        return False
    return True


def _axis_problems(name: str, axis, renderer, size) -> list:
    labels = _tick_labels(axis)
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in labels]
    out = []
    for (ta, a), (tb, b) in zip(boxes, boxes[1:]):
        if _hits(a, b):
            out.append(f"{name} tick labels {ta!r} and {tb!r} overlap")
    numeric = all(_number(t) for t, _ in boxes)  # categories (controllers, tests) may be 1 or 2
    if labels and len(labels) < 3 and numeric:
        out.append(f"{name} axis has {len(labels)} tick label(s): {[t for t, _ in boxes]}")
    label = axis.get_label()
    if label.get_visible() and label.get_text():
        lb = label.get_window_extent(renderer)
        for t, b in boxes:
            if _hits(lb, b):
                out.append(f"{name} label {label.get_text()!r} overlaps tick label {t!r}")
                break
        boxes.append((label.get_text(), lb))
    if size is not None:
        W, H = size
        for t, b in boxes:
            if b.x0 < -1 or b.y0 < -1 or b.x1 > W + 1 or b.y1 > H + 1:
                out.append(f"{name} text {t!r} is clipped by the figure's edge")
    return out


def _histogram_span(ax) -> float | None:
    """The share of the x range a histogram's data occupy (None: no histogram on ``ax``)."""
    xs = [np.asarray(ln.get_xdata(), float) for ln in ax.get_lines()
          if str(ln.get_gid()).startswith("data|other:histogram")]
    for p in ax.patches:
        if str(p.get_gid()).startswith("data|other:histogram"):
            xs.append(np.array([p.get_x(), p.get_x() + p.get_width()]))
    if not xs:
        return None
    x = np.concatenate(xs)
    lo, hi = ax.get_xlim()
    return float((np.nanmax(x) - np.nanmin(x)) / (hi - lo))


def _readability(fig, renderer, tight: bool) -> list:
    """Every readability problem of a drawn figure, one line each (see the module docstring)."""
    size = None if tight else (fig.bbox.width, fig.bbox.height)
    out = []
    titles = [fig._suptitle.get_text()] if fig._suptitle is not None else []
    for ax in (a for a in fig.axes if a.get_visible()):
        where = ax.get_title(loc="left") or ax.get_title() or ax.get_ylabel() or "axes"
        titles += [ax.get_title(loc=k) for k in ("left", "center", "right")]
        titles += [ax.get_xlabel(), ax.get_ylabel()]
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            if axis.get_visible():
                out += [f"{where}: {p}" for p in _axis_problems(name, axis, renderer, size)]
        if _tick_labels(ax.yaxis):
            y = ax.get_ylabel().strip()
            if not UNIT.search(y) and y not in COUNT_LABELS:
                out.append(f"{where}: y label {y!r} states no unit")
        share = _histogram_span(ax)
        if share is not None and share < 1 / 3:
            out.append(f"{where}: the histogram fills {100 * share:.0f} % of its x range")
    out += [f"snake_case text {t!r}" for t in titles if t and SNAKE.search(t)]
    return out


def _inspect(fig, tight: bool) -> dict:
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
    texts = [t for t in fig.findobj(matplotlib.text.Text) if t.get_text() and t.get_visible()]
    outside = []
    if not tight:  # the figure keeps its size: every drawn axes, label and legend lies on it
        W, H = fig.bbox.width, fig.bbox.height
        boxes = [(ax.get_title() or ax.get_ylabel(), ax.get_tightbbox(renderer)) for ax in axes]
        boxes += [("legend", leg.get_window_extent(renderer)) for leg in legends]
        boxes += [(t.get_text(), t.get_window_extent(renderer)) for t in fig.texts]
        for what, b in boxes:
            if b.x0 < -1 or b.y0 < -1 or b.x1 > W + 1 or b.y1 > H + 1:
                outside.append(what)
    lines = []
    for k, ax in enumerate(axes):
        for ln in ax.get_lines():
            lines.append({"axes": k, "gid": ln.get_gid(), "colour": _colour(ln.get_color()),
                          "ls": ln.get_linestyle(), "x": np.asarray(ln.get_xdata(), float),
                          "y": np.asarray(ln.get_ydata(), float)})
    return {"overlaps": overlaps, "texts": [t.get_text() for t in texts], "outside": outside,
            "problems": _readability(fig, renderer, tight),
            "n_legends": len(legends), "lines": lines, "n_axes": len(axes),
            "titles": [ax.get_title() for ax in axes],
            "left_titles": [ax.get_title(loc="left") for ax in axes], "xlims": [ax.get_xlim() for ax in axes]}


def _spy_on_figures():
    """``(seen, monkeypatch)``: every figure saved from now on is inspected into ``seen``."""
    seen = {}
    real_save = F.save_figure

    def spy(fig, path, tight=True):
        F.fold_offsets(fig)  # as save_figure does before it writes
        seen[str(path)] = _inspect(fig, tight)
        return real_save(fig, path, tight=tight)

    mp = pytest.MonkeyPatch()
    for module in (F, IF, LF, SR, TF):  # the wind-tunnel figures save through F.save_column
        mp.setattr(module, "save_figure", spy)
    return seen, mp


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """Controllers, plants and runs: B's UIE-LQG and PID on Category I and II, steps with limits."""
    d = tmp_path_factory.mktemp("figs")
    invoke("design", MODELS / "B_catI.yaml", "--config", PAPER / "configs" / "table_II_B.yaml",
           "-o", d / "B_uie.yaml")
    invoke("tune-pid", MODELS / "B_catI.yaml", "-o", d / "B_pid.yaml")
    runs = []
    for c in ("uie", "pid"):
        for p in ("catI", "catII"):
            runs.append(d / f"{c}_{p}.parquet")
            invoke("simulate", d / f"B_{c}.yaml", "-p", MODELS / f"B_{p}.yaml", "-r", "step",
                   "--duration", "2", "--u-limits", "-10", "10", "--actuator", "B", "-o", runs[-1])
    return d, runs


@pytest.fixture(scope="module")
def figures(made, tmp_path_factory):
    """Every figure the commands draw, inspected just before it is saved."""
    d, runs = made
    wind = wind_tunnel_dir(tmp_path_factory.mktemp("wind"), d / "B_uie.yaml", d / "B_pid.yaml")
    sweep = small_sweep(tmp_path_factory.mktemp("sweep") / "sweep", d / "B_uie.yaml")
    seen, mp = _spy_on_figures()
    try:
        invoke("report", *runs, "-c", d / "B_uie.yaml", "-c", d / "B_pid.yaml", "-p",
               MODELS / "B_catII.yaml", "--wind-tunnel", wind, "--sweep", sweep,
               "--spec", "nrte<=6", "--jobs", "1", "-o", d / "report")
        invoke("margins", d / "B_pid.yaml", "-p", MODELS / "B_catII.yaml", "--plot", d / "bode.png")
        t = np.arange(0, 2.0, 1e-3)
        u = np.sign(np.sin(7 * t))
        write_log(d / "ident.parquet", {"t": t, "u": u, "y": np.cumsum(u) * 1e-3},
                  units={"t": "s", "u": "V", "y": "mm"})
        invoke("identify", d / "ident.parquet", "-q", "--plot", d / "plots", "-o", d / "m.yaml")
    finally:
        mp.undo()
    return seen


def _kind(path: str) -> str:
    return re.sub(r"_.*", "", path.rsplit("/", 1)[-1].removesuffix(".png"))


def test_every_kind_of_figure_was_drawn(figures):
    names = {_kind(p) for p in figures}
    assert {"overview", "tracking", "rtd", "uie", "u", "loop", "small", "step", "fig10", "fig11",
            "fig12", "fig13", "wind", "sweep", "bode", "fit", "residuals"} <= names, names
    assert len(figures) == 18


def test_no_legend_overlaps_a_data_area(figures):
    bad = {p: f["overlaps"] for p, f in figures.items() if f["overlaps"]}
    assert not bad, bad


def test_every_text_lies_inside_the_figure(figures):
    bad = {p: f["outside"] for p, f in figures.items() if f["outside"]}
    assert not bad, bad


def test_no_label_names_a_file(figures):
    bad = {p: [t for t in f["texts"] if FILE_NAME.search(t)] for p, f in figures.items()}
    bad = {p: v for p, v in bad.items() if v}
    assert not bad, bad


def test_every_line_is_tagged_by_the_visual_language(figures):
    bad = {p: sorted({str(ln["gid"]) for ln in f["lines"]
                      if not str(ln["gid"]).startswith(("data|", "ref|"))})
           for p, f in figures.items()}
    bad = {p: v for p, v in bad.items() if v}
    assert not bad, bad


def test_at_most_four_data_curves_per_axes(figures):
    """Points (markers without a line) are not curves; reference lines are not data."""
    worst = {}
    for p, f in figures.items():
        for k in range(f["n_axes"]):
            n = sum(1 for ln in f["lines"] if ln["axes"] == k and str(ln["gid"]).startswith("data|")
                    and ln["ls"] not in ("None", "none", "", " "))
            worst[p] = max(worst.get(p, 0), n)
    assert max(worst.values()) <= MAX_CURVES, {p: n for p, n in worst.items() if n > MAX_CURVES}
    # The tracking figure draws r(t) in every panel: one reference per y panel.
    tracking = next(f for p, f in figures.items() if _kind(p) == "tracking")
    refs = {ln["axes"] for ln in tracking["lines"] if ln["gid"] == "ref|reference"}
    assert len(refs) == tracking["n_axes"] // 2


def test_a_controller_has_one_colour_in_every_figure(figures):
    colours: dict = {}
    for p, f in figures.items():
        for ln in f["lines"]:
            gid = str(ln["gid"])
            if gid.startswith("data|") and not gid.startswith("data|other:"):
                colours.setdefault(gid[5:], {}).setdefault(ln["colour"], set()).add(_kind(p))
    assert {"uie_lqg:B_uie", "pid:B_pid"} <= set(colours), colours.keys()
    bad = {k: v for k, v in colours.items() if len(v) > 1}
    assert not bad, bad
    # The first UIE-LQG is Okabe-Ito blue, the first PID bluish green: never red next to green.
    assert set(colours["uie_lqg:B_uie"]) == {KIND_COLOURS["uie_lqg"][0].lower()}
    assert set(colours["pid:B_pid"]) == {KIND_COLOURS["pid"][0].lower()}
    # ... and each appears in the tracking, effort, loop and step figures alike.
    assert {"tracking", "u", "loop", "step", "overview"} <= set().union(*colours["pid:B_pid"].values())


def _marks(f, prefix: str) -> list[float]:
    return sorted(float(str(ln["gid"]).split(":")[-1]) for ln in f["lines"]
                  if str(ln["gid"]).startswith(f"ref|{prefix}:"))


@pytest.mark.parametrize("which", ["uie", "pid"])
def test_every_crossover_of_margins_is_marked_on_the_bode_plot(figures, made, which):
    d, _ = made
    m = at.margins(at.load(d / f"B_{which}.yaml"), at.load(MODELS / "B_catII.yaml"))  # sampled
    fig = next(f for p, f in figures.items() if _kind(p) == "loop" and f"B_{which}" in p)
    gc = _marks(fig, "gain_crossover")
    pc = _marks(fig, "phase_crossover")
    # each crossover once on |L| and once on arg L
    np.testing.assert_allclose(gc[::2], np.sort(m.gain_crossover_frequencies), rtol=1e-12)
    assert len(gc) == 2 * m.gain_crossover_frequencies.size
    positive = np.sort(m.phase_crossover_frequencies[m.phase_crossover_frequencies > 0])
    np.testing.assert_allclose(pc[::2], positive, rtol=1e-12)
    assert _marks(fig, "delay_margin") == pytest.approx([m.delay_margin_frequency], rel=1e-12)
    title = fig["titles"][0]
    up = (f"{m.upward_gain_margin_db:.3g} dB (at {m.upward_gain_margin_frequency:.3g} rad/s)"
          if np.isfinite(m.upward_gain_margin_db) else "Inf")
    assert (f"Gm up {up}, down {m.downward_gain_margin_db:.3g} dB "
            f"(at {m.downward_gain_margin_frequency:.3g} rad/s)") in title
    assert f"Pm = {m.phase_margin:.3g} deg (at {m.gain_crossover_frequency:.3g} rad/s)" in title
    assert f"delay margin {m.delay_margin * 1e3:.3g} ms (at {m.delay_margin_frequency:.3g} rad/s)" in title
    # B Cat II is open-loop unstable: the Nyquist plot is there, -1 marked, its count stated.
    assert any(str(ln["gid"]) == "ref|minus_one" for ln in fig["lines"])
    assert any("N = -1, P = 1, Z = N + P = 0" in t and "indent radius 0.0001" in t
               for t in fig["titles"])


def test_the_pid_bode_of_margins_plot_marks_its_three_gain_crossovers(figures):
    bode = next(f for p, f in figures.items() if _kind(p) == "bode")
    assert len(_marks(bode, "gain_crossover")) == 6  # 12.9, 19.7 and 62.6 rad/s, twice


def test_every_bode_plot_is_the_sampled_loop_and_ends_at_the_nyquist_frequency(figures):
    """margins --plot and the report's loop figures draw the loop that runs (1 ms: pi/dt)."""
    bodes = [f for p, f in figures.items() if _kind(p) in ("bode", "loop")]
    assert bodes
    for f in bodes:
        x = np.concatenate([ln["x"] for ln in f["lines"] if ln["axes"] in (0, 1)
                            and str(ln["gid"]).startswith("data|")])
        assert x.max() == pytest.approx(np.pi / 1e-3, rel=1e-9), x.max()


def test_small_gain_worst_point_is_the_true_infimum(figures, made):
    d, _ = made
    ctrl, plant = at.load(d / "B_uie.yaml"), at.load(MODELS / "B_catII.yaml")
    k = ctrl.as_lti()
    H = control.ss(k.A, k.B[:, 1:2], -k.C[0:1], -k.D[0:1, 1:2])
    nom = ctrl.nominal_model
    Pn, P = control.ss(nom.A, nom.B, nom.C, nom.D), control.ss(plant.A, plant.B, plant.C, plant.D)
    assert np.min(np.abs(H.poles())) < 1e-9
    limit = 1.0 - abs(control.dcgain(P) / control.dcgain(Pn) - 1.0)   # bound -> 1: H integrates
    fig = next(f for p, f in figures.items() if _kind(p) == "small")
    (worst,) = [ln for ln in fig["lines"] if str(ln["gid"]).startswith("ref|small_gain_worst:uie")
                and ln["ls"] in ("None", "none")]
    assert ":dc:" in worst["gid"]
    assert worst["y"][0] == pytest.approx(limit, rel=1e-9)
    gap = next(ln for ln in fig["lines"] if ln["gid"] == "data|uie_lqg:B_uie" and ln["axes"] == 1)
    assert worst["x"][0] == gap["x"][0]  # at the left edge, standing for w -> 0
    # The near-touch is the refined interior minimum: brute force agrees.
    (near,) = [ln for ln in fig["lines"] if str(ln["gid"]).startswith("ref|small_gain_near:uie")
               and ln["ls"] in ("None", "none")]
    from scipy.optimize import minimize_scalar

    def gap(w):
        return (np.abs(1 + 1 / (np.asarray(H(1j * w)).ravel() * np.asarray(Pn(1j * w)).ravel()))
                - np.abs(np.asarray(P(1j * w)).ravel() / np.asarray(Pn(1j * w)).ravel() - 1))

    w = np.geomspace(1.0, 100.0, 20_001)
    i = int(np.argmin(gap(w)))  # the basin, refined between the grid's neighbours
    best = minimize_scalar(lambda lw: float(gap(np.array([10.0 ** lw]))[0]), method="bounded",
                           bounds=(np.log10(w[i - 1]), np.log10(w[i + 1])), options={"xatol": 1e-12})
    assert near["x"][0] == pytest.approx(10.0 ** best.x, rel=1e-4)
    assert near["y"][0] == pytest.approx(best.fun, abs=1e-9)


def test_wind_tunnel_figures_share_their_y_limits(figures):
    """Figs. 11-13 on one scale per panel, with Group 1 and Group 2 both drawn."""
    tests = [f for p, f in figures.items() if _kind(p) in ("fig11", "fig12", "fig13")]
    assert len(tests) == 3
    for f in tests:
        groups = {ln["ls"] for ln in f["lines"] if ln["axes"] == 0 and str(ln["gid"]).startswith("data|")}
        assert groups == {"-", "--"}  # Group 1 solid (wide, light), Group 2 dashed


def test_effort_draws_limits_only_when_there_are_some(figures):
    u = next(f for p, f in figures.items() if _kind(p) == "u")
    assert any(str(ln["gid"]) == "ref|limit 10" for ln in u["lines"])
    assert not any("no saturation limits" in t for t in u["texts"])


def test_bode_window_spans_every_crossover(tmp_path):
    from atbmw_tool.analysis.margins import loop_margins
    from atbmw_tool.io.convert import load

    captured = {}
    real = F.save_figure

    def spy(fig, path, tight=True):
        captured["xlim"] = fig.axes[0].get_xlim()
        captured["ylim"] = fig.axes[0].get_ylim()
        return real(fig, path, tight=tight)

    mp = pytest.MonkeyPatch()
    mp.setattr(LF, "save_figure", spy)
    try:
        invoke("tune-pid", MODELS / "B_catI.yaml", "-o", tmp_path / "pid.yaml")
        m = loop_margins(load(tmp_path / "pid.yaml"), plant=load(MODELS / "B_catII.yaml"))
        LF.bode_margins(m, tmp_path / "b.png")
    finally:
        mp.undo()
    marks = np.concatenate([m.gain_crossover_frequencies, m.phase_crossover_frequencies])
    marks = marks[marks > 0]
    lo, hi = captured["xlim"]
    assert np.log10(marks.min() / lo) == pytest.approx(F.BODE_DECADES)
    assert np.log10(hi / marks.max()) == pytest.approx(F.BODE_DECADES)
    assert m.frequencies[0] < lo and hi < m.frequencies[-1]  # the grid spans far more
    y0, y1 = captured["ylim"]
    assert -F.BODE_MAX_DB - 10 <= y0 < 0 < y1 <= F.BODE_MAX_DB + 10


# ----------------------------------------------------------------- readability

def _relative_luminance(colour: str) -> float:
    """WCAG 2's relative luminance of an sRGB colour (0 black, 1 white)."""
    c = np.array([int(colour.lstrip("#")[i:i + 2], 16) / 255 for i in (0, 2, 4)])
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return float(lin @ [0.2126, 0.7152, 0.0722])


def _assert_readable(figures):
    bad = {p.rsplit("/", 1)[-1]: f["problems"] for p, f in figures.items() if f["problems"]}
    assert not bad, bad


def _assert_one_palette(figures):
    """Every controller curve in its palette colour, none near black, no dots on a noisy signal."""
    palette = {c.lower() for cs in KIND_COLOURS.values() for c in cs}
    for p, f in figures.items():
        for ln in f["lines"]:
            gid = str(ln["gid"])
            if not gid.startswith("data|") or gid.startswith("data|other:"):
                continue
            assert ln["colour"] in palette, (p, gid, ln["colour"])
            assert _relative_luminance(ln["colour"]) >= MIN_LUMINANCE, (p, gid, ln["colour"])
            if _kind(p) in ("tracking", "u", "uie") and ln["ls"] not in ("None", "none"):
                assert ln["ls"] != ":", (p, gid)


def test_every_axes_is_readable(figures):
    """Tick labels apart, texts on the figure, >= 3 ticks, full histograms, units, plain titles."""
    _assert_readable(figures)


def test_the_palette_is_one_and_never_near_black():
    """Each controller colour has a WCAG luminance of at least 0.1 (Tol's indigo has 0.03)."""
    assert _relative_luminance("#332288") < MIN_LUMINANCE <= _relative_luminance("#117733")
    for kind, colours in KIND_COLOURS.items():
        assert len(set(colours)) == len(colours), kind
        for c in colours:
            assert _relative_luminance(c) >= MIN_LUMINANCE, (kind, c)
    vl = visual_language([("uie_lqg", "a"), ("uie_lqg", "b"), ("uie_lqg", "pneumatic")],
                         ["B Cat I", "B Cat II", "pneumatic cylinder"])
    assert vl.colour("uie_lqg:pneumatic") == KIND_COLOURS["uie_lqg"][2]
    assert vl.line_style("pneumatic cylinder") == "-"  # a plant without a category: solid


def test_every_figure_draws_controllers_in_the_one_palette(figures):
    _assert_one_palette(figures)


def test_the_overview_gates_its_phase_margin_panel(figures):
    """Without a --spec on it, the phase margin's gate is atbmw check's default, 30 deg."""
    from atbmw_tool.analysis.loop_check import CheckGates

    f = next(f for p, f in figures.items() if _kind(p) == "overview")
    gates = [ln for ln in f["lines"] if ln["axes"] == 1 and str(ln["gid"]).startswith("ref|limit")]
    assert [float(ln["y"][0]) for ln in gates] == [CheckGates().min_phase_margin] == [30.0]


def test_the_step_panels_share_one_time_axis(figures):
    f = next(f for p, f in figures.items() if _kind(p) == "step")
    assert f["n_axes"] == 4 and len(set(f["xlims"])) == 1, f["xlims"]
    lo, hi = f["xlims"][0]
    assert lo < 0 < hi  # time from the step: it is at 0 in every panel


def test_the_sweep_histograms_are_titled_in_words(figures):
    f = next(f for p, f in figures.items() if _kind(p) == "sweep")
    hists = {ln["axes"] for ln in f["lines"] if str(ln["gid"]).startswith("data|other:histogram ")}
    titles = [f["left_titles"][k] for k in sorted(hists)]
    assert titles and all(t and "_" not in t for t in titles), titles
    assert set(titles) <= {"NRTE", "RMS error", "max |u|", "phase margin", "gain margin",
                           "small-gain margin"}, titles
    assert "value (see the panel title)" not in f["texts"]


def test_a_gate_far_beyond_a_histogram_is_noted_at_the_edge_not_drawn(tmp_path):
    """NRTE of 0 .. 0.5 % against a 6 % gate: a line at 6 would leave the data 1/12 of the axis."""
    from atbmw_tool.reports.figures import Column, Curve, Panel

    edges = np.linspace(0.0, 0.5, 11)
    x, y = np.repeat(edges, 2)[1:-1], np.repeat(np.arange(10.0), 2)
    seen, mp = _spy_on_figures()
    try:
        for name, gate in (("far", 6.0), ("near", 0.4)):
            panel = Panel("NRTE", (Curve("plants", x, y, {}, "other:histogram nrte"),),
                          vlines=((gate, f"spec {gate:g}"),), x_label="NRTE [%]")
            TF.panels_figure(tmp_path / f"{name}.png", rows=[[panel]],
                             columns=[Column("number of plants")], x_label="", title="t")
    finally:
        mp.undo()
    far, near = (seen[str(tmp_path / f"{n}.png")] for n in ("far", "near"))
    assert not far["problems"] and not near["problems"], (far["problems"], near["problems"])
    assert not any(ln["gid"] == "ref|spec 6" for ln in far["lines"])
    assert "spec 6 \u2192" in far["texts"]
    (line,) = [ln for ln in near["lines"] if ln["gid"] == "ref|spec 0.4"]
    assert line["x"][0] == 0.4


def _quick_start(d):
    """The README's quick start, its report's figures inspected."""
    m = PAPER / "models"
    invoke("design", m / "B_catI.yaml", "--bandwidth", "12", "--phase-margin", "45",
           "--robust-to", m / "B_catII.yaml", "-o", d / "B.yaml")
    for cat in ("I", "II"):
        invoke("simulate", d / "B.yaml", "--plant", m / f"B_cat{cat}.yaml", "-r", "high-lift",
               "--actuator", "B", "-o", d / f"run_{cat}.parquet")
    seen, mp = _spy_on_figures()
    try:
        invoke("report", d / "run_I.parquet", d / "run_II.parquet", "-c", d / "B.yaml", "--plant",
               m / "B_catII.yaml", "--spec", "nrte<=6", "--jobs", "1", "-o", d / "report")
    finally:
        mp.undo()
    return seen


def _paper_report(out):
    """``make paper``'s report (the Makefile's ``report`` target) drawn again from build/paper."""
    from .paper_build import built_paper

    b = built_paper()
    acts = "BLMNO"
    runs = [p for a in acts for p in sorted((b / "runs").glob(f"{a}_*.parquet"))]
    runs += sorted((b / "runs").glob("pneumatic_*.parquet"))
    ctrls = [x for a in acts for c in ("uie_lqg_table_ii", "lqg_k_d_0_table_ii", "pid_paper_table_iii",
                                       "pid_atbmw_table_iii")
             for x in ("-c", b / "controllers" / f"{c}_{a}.yaml")]
    plants = [x for a in acts for x in ("--plant", MODELS / f"{a}_catII.yaml")]
    seen, mp = _spy_on_figures()
    try:
        invoke("report", *runs, *ctrls, *plants, "--spec", "nrte<=6", "--wind-tunnel", b,
               "--sweep", b / "sweep_table_II_B", "--jobs", "1", "-o", out)
    finally:
        mp.undo()
    return seen


@pytest.mark.slow
def test_every_figure_of_the_quick_start_is_readable(tmp_path):
    """Its deviation is about 1e-4 mm: the y ticks read 1.25 with the label in 1e-4 mm."""
    seen = _quick_start(tmp_path)
    assert {_kind(p) for p in seen} == {"tracking", "rtd", "uie", "u", "loop", "small", "step"}
    _assert_readable(seen)
    _assert_one_palette(seen)
    rtd = next(f for p, f in seen.items() if _kind(p) == "rtd")
    assert any(t == "RTD = y_II - y_I [1e-4 mm]" for t in rtd["texts"]), rtd["texts"]


@pytest.mark.slow
def test_every_figure_of_the_paper_report_is_readable(tmp_path):
    seen = _paper_report(tmp_path / "report")
    assert len(seen) >= 60 and any("pneumatic" in p for p in seen)
    _assert_readable(seen)
    _assert_one_palette(seen)
