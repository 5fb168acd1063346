"""One loop, one answer: every command that reports a loop's margins reports the same numbers.

``atbmw check``, ``atbmw margins --json``, :func:`atbmw_tool.margins`, ``atbmw sweep --margins``
and the report's summary all judge the sampled loop that runs (the controller at its ``dt``,
the plant by exact ZOH), broken at the plant input. They are held to one another on the
README's quick-start UIE-LQG and on an LQG designed to the same targets, both on B Cat II,
whose sampled loops have a gain margin on each side of 0 dB (a lower one below 1, an upper
one above). The independent reference is the loop python-control builds (its ``c2d`` of the
plant, its evaluation of the discrete loop), searched on a dense grid and refined by brentq.
"""

from __future__ import annotations

import json

import control
import numpy as np
import pandas as pd
import pytest
from scipy.optimize import brentq

import atbmw_tool as at
from atbmw_tool.reports.build import build_report

from .conftest import PAPER, invoke, ok

B_I, B_II = PAPER / "models" / "B_catI.yaml", PAPER / "models" / "B_catII.yaml"


@pytest.fixture(scope="module")
def controllers(tmp_path_factory):
    """The quick-start UIE-LQG (README) and an LQG to the same targets."""
    d = tmp_path_factory.mktemp("one_loop")
    targets = ["--bandwidth", "12", "--phase-margin", "45", "--robust-to", B_II, "-q"]
    ok("design", B_I, *targets, "-o", d / "uie.yaml")
    ok("design", B_I, "--kind", "lqg", *targets, "-o", d / "lqg.yaml")
    return {"uie": d / "uie.yaml", "lqg": d / "lqg.yaml"}


@pytest.fixture(scope="module")
def reference(controllers):
    """``at.margins`` of each controller on B Cat II, the figures every other path must give."""
    plant = at.load(B_II)
    return {k: at.margins(at.load(p), plant) for k, p in controllers.items()}


@pytest.mark.parametrize("kind", ["uie", "lqg"])
def test_the_loop_is_sampled_and_has_a_gain_margin_on_each_side(reference, kind):
    m = reference[kind]
    assert m.domain == "sampled" and m.dt == 1e-3 and m.stable
    assert m.gain_margins.min() < 1 < m.gain_margins.max()


@pytest.mark.parametrize("kind", ["uie", "lqg"])
def test_a_dense_grid_on_python_controls_loop_finds_the_same_crossings(controllers, reference,
                                                                       kind):
    """The loop L = -K_uy P_d from python-control (the controller's r and y columns at its dt,
    ``c2d`` of the plant), crossings bracketed on 50 000 points up to Nyquist, refined by brentq."""
    ctrl, plant = at.load(controllers[kind]), at.load(B_II)
    k, dt = ctrl.as_lti(ctrl.dt), ctrl.dt
    loop = -control.ss(k.A, k.B[:, 1:2], k.C[0:1], k.D[0:1, 1:2], dt) * control.c2d(
        control.ss(plant.A, plant.B, plant.C, plant.D), dt, "zoh")

    def L(w):
        return np.asarray(loop(np.exp(1j * np.asarray(w) * dt))).ravel()

    w = np.logspace(-3, np.log10(np.pi / dt), 50_000)[:-1]
    Lw = L(w)

    def roots(f, fw):
        i = np.flatnonzero(np.sign(fw[:-1]) != np.sign(fw[1:]))
        return np.array([brentq(f, w[j], w[j + 1], xtol=1e-13) for j in i])

    wgc = roots(lambda x: abs(L(x)[0]) - 1, np.abs(Lw) - 1)
    wpc = roots(lambda x: L(x)[0].imag, Lw.imag)
    wpc = wpc[L(wpc).real < 0]
    m = reference[kind]
    np.testing.assert_allclose(m.gain_crossover_frequencies, wgc, rtol=1e-9)
    np.testing.assert_allclose(m.phase_margins, 180 + np.degrees(np.angle(L(wgc))), atol=1e-9)
    # below Nyquist; margins adds z = -1, where the sampled loop's response is real
    inside = m.phase_crossover_frequencies < np.pi / dt * (1 - 1e-12)
    np.testing.assert_allclose(m.phase_crossover_frequencies[inside], wpc, rtol=1e-9)
    np.testing.assert_allclose(m.gain_margins[inside], -1 / L(wpc).real, rtol=1e-9)


@pytest.mark.parametrize("kind", ["uie", "lqg"])
def test_check_and_margins_json_print_at_margins(controllers, reference, kind):
    m = reference[kind]
    r = invoke("check", controllers[kind], "-p", B_II, "--json", "-q")
    judged = json.loads(r.stdout)["loops"]["sampled"]
    r = invoke("margins", controllers[kind], "-p", B_II, "--json", "-q")
    printed = json.loads(r.stdout)["loops"]["sampled"]
    for out in (judged, printed):
        assert out["phase_margin"] == m.phase_margin
        assert out["gain_margin_db"] == m.gain_margin_db
        assert out["upward_gain_margin_db"] == m.upward_gain_margin_db
        assert out["downward_gain_margin_db"] == m.downward_gain_margin_db
        assert out["gain_crossover_frequency"] == m.gain_crossover_frequency
        assert out["delay_margin"] == m.delay_margin and out["Ms"] == m.Ms


def test_the_report_summary_and_margins_table_show_at_margins(controllers, reference, tmp_path):
    res = build_report([], tmp_path / "report", controllers=list(controllers.values()),
                       plant=B_II)
    labels = {"uie": "uie", "lqg": "lqg"}
    for kind, m in reference.items():
        row = next(r for r in res.summary if r.controller == labels[kind])
        assert row.metrics["phase_margin"] == m.phase_margin
        assert row.metrics["gain_margin_db"] == m.gain_margin_db
        assert row.metrics["upward_gain_margin_db"] == m.upward_gain_margin_db
        assert row.metrics["downward_gain_margin_db"] == m.downward_gain_margin_db
        loop = next(c for c in res.controllers if c.controller == labels[kind])
        assert loop.margins.gain_margins.tolist() == m.gain_margins.tolist()
    md = res.markdown.read_text()
    m = reference["uie"]
    assert (f"{m.downward_gain_margin_db:.2f} dB @ {m.downward_gain_margin_frequency:.4g} "
            "rad/s") in md


def test_sweep_margins_of_the_plant_itself_are_at_margins(controllers, reference, tmp_path):
    """A sweep whose population is B Cat II alone: its row's margins, batched, are the loop's."""
    for kind in ("uie", "lqg"):
        out = tmp_path / kind
        ok("sweep", controllers[kind], "-p", B_I, "--plants", B_II, "-r", "step", "--duration",
           "1", "--seed", "1", "--margins", "--workers", "1", "-q", "-o", out)
        rows = pd.concat(pd.read_parquet(f) for f in sorted((out / "runs").glob("*.parquet")))
        m = reference[kind]
        assert rows["phase_margin"].iloc[0] == pytest.approx(m.phase_margin, abs=1e-9)
        assert rows["gain_margin_db"].iloc[0] == pytest.approx(m.gain_margin_db, abs=1e-9)
        for side in ("upward_gain_margin_db", "downward_gain_margin_db"):
            assert rows[side].iloc[0] == pytest.approx(getattr(m, side), abs=1e-9)
