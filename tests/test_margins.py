"""Loop margins against python-control, closed forms and the paper's PID tables; the margins
command (sampled and continuous loops side by side, the Bode plot)."""

import control
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.synthesis import design_uie_lqg
from atbmw_tool.analysis.margins import BANDWIDTH_DROP_DB, loop_margins
from atbmw_tool.synthesis.pid import PidController
from atbmw_tool.analysis.sampled import sampled_margins
from atbmw_tool.errors import DesignError
from atbmw_tool.io.convert import load
from atbmw_tool.models import StateSpaceModel

from .conftest import PAPER, companion, design_table_ii_b

PUBLISHED = yaml.safe_load((PAPER / "published.yaml").read_text())
ACTUATORS = PUBLISHED["actuators"]
MODELS, CONFIGS = PAPER / "models", PAPER / "configs"
runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def model(cat, act):
    return companion(**PUBLISHED["table_I"][cat][act])


def paper_pid(table, act):
    g = PUBLISHED[table][act]
    return PidController(g["K_P"], g["K_I"], g["K_D"], g["N"])


def reference_loop(pid, plant):
    """C(s) P(s) built independently as python-control transfer functions."""
    s = control.tf("s")
    C = pid.K_P + pid.K_I / s + pid.K_D * pid.N * s / (s + pid.N)
    return control.minreal(C, verbose=False) * control.tf(plant.to_control())


def ss_model(sys):
    A, B, C, D = control.ssdata(control.ss(sys))
    return StateSpaceModel(A=A, B=B, C=C, D=D)


# ----------------------------------------------------------------- paper tables vs python-control

@pytest.mark.parametrize("table,cat", [("table_III", "category_I"), ("table_VI", "category_II"),
                                       ("table_III", "category_II")])
@pytest.mark.parametrize("act", ACTUATORS)
def test_paper_gains_match_python_control(table, cat, act):
    pid, plant = paper_pid(table, act), model(cat, act)
    m = loop_margins(pid, plant=plant)
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(reference_loop(pid, plant))
    assert m.stable
    assert m.phase_margin == pytest.approx(pm, abs=0.1)
    assert m.gain_crossover_frequency == pytest.approx(wgc, rel=1e-3)
    assert m.gain_margin == pytest.approx(gm, rel=1e-3)
    assert m.phase_crossover_frequency == pytest.approx(wpc, rel=1e-3)
    assert m.Ms == pytest.approx(1.0 / sm, rel=1e-4)


def test_paper_table_iii_margins_on_category_i():
    """design-weights.md: the Table III PIDs give 69-73 deg at 8.7-9.7 rad/s on Category I.

    The document rounds to whole degrees and to 0.1 rad/s, so the bounds are the rounding
    intervals of those numbers.
    """
    for act in ACTUATORS:
        m = loop_margins(paper_pid("table_III", act), plant=model("category_I", act))
        assert m.stable
        assert 68.5 <= m.phase_margin < 73.5, act
        assert 8.65 <= m.gain_crossover_frequency < 9.75, act
        assert m.Ms < 1.3 and m.Mt < 1.02
        # Open-loop unstable plant + integrator: the gain margin is a lower one, far below 0 dB.
        assert m.gain_margins.min() < 0.01


# ----------------------------------------------------------------- closed forms

@pytest.mark.parametrize("K", [0.5, 2.0, 4.0])
def test_textbook_loop(K):
    # L = K / (s (s + 1) (s + 2)): phase -180 deg at w = sqrt(2), where |L| = K/6.
    m = loop_margins(ss_model(control.tf(K, [1, 3, 2, 0])))
    assert m.stable
    assert m.gain_margin == pytest.approx(6.0 / K, rel=1e-10)
    assert m.gain_margin_db == pytest.approx(20 * np.log10(6.0 / K), abs=1e-8)
    assert m.phase_crossover_frequency == pytest.approx(np.sqrt(2.0), rel=1e-10)
    # |L(jw)| = 1  <=>  w^6 + 5 w^4 + 4 w^2 - K^2 = 0 (a cubic in w^2).
    r = np.roots([1, 5, 4, -K ** 2])
    wc = np.sqrt(r[np.isreal(r) & (r.real > 0)].real[0])
    pm = 90.0 - np.degrees(np.arctan(wc) + np.arctan(wc / 2))
    assert m.gain_crossover_frequency == pytest.approx(wc, rel=1e-10)
    assert m.phase_margin == pytest.approx(pm, abs=1e-8)
    assert m.delay_margin == pytest.approx(np.radians(pm) / wc, rel=1e-9)
    assert m.status == 0 and "stable" in m.message


def test_textbook_loop_unstable_above_k6():
    m = loop_margins(ss_model(control.tf(8.0, [1, 3, 2, 0])))
    assert not m.stable and m.status == 2
    assert m.gain_margin == pytest.approx(6.0 / 8.0)
    assert m.phase_margin < 0
    assert m.delay_margin == 0.0 and m.Ms == np.inf and np.isnan(m.bandwidth)
    assert not m.success and "UNSTABLE" in m.message


def test_first_order_bandwidth_and_peaks():
    a = 5.0  # L = a/s: T = a/(s + a), S = s/(s + a)
    m = loop_margins(ss_model(control.tf(a, [1, 0])))
    level = 10 ** (-BANDWIDTH_DROP_DB / 20)
    assert m.bandwidth == pytest.approx(a * np.sqrt(1 / level ** 2 - 1), rel=1e-10)
    assert m.phase_margin == pytest.approx(90.0)
    assert m.gain_crossover_frequency == pytest.approx(a)
    assert m.gain_margin == np.inf and np.isnan(m.phase_crossover_frequency)
    assert m.Ms == pytest.approx(1.0, abs=1e-6) and m.Mt == pytest.approx(1.0, abs=1e-6)


def test_no_gain_crossover():
    m = loop_margins(ss_model(control.tf(0.5, [1, 1])))
    assert m.stable and m.status == 1
    assert m.phase_margin == np.inf and np.isnan(m.gain_crossover_frequency)
    assert m.delay_margin == np.inf


def test_lightly_damped_loop_matches_python_control():
    # A PI on a plant with a zeta = 0.002 resonance: the phase crossover and the
    # sensitivity peak sit inside a resonance 0.12 rad/s wide.
    zeta, wn = 0.002, 30.0
    P = control.tf(wn ** 2, [1, 2 * zeta * wn, wn ** 2]) * control.tf(1, [0.1, 1])
    pid = PidController(0.002, 0.3, 0.0, 0.0, form="pi")
    m = loop_margins(pid, plant=ss_model(P))
    L = control.tf([0.002, 0.3], [1, 0]) * P
    gms, pms, sms, wpcs, wgcs, _ = control.stability_margins(L, returnall=True)
    assert m.stable
    np.testing.assert_allclose(m.gain_margins, gms, rtol=1e-6)
    np.testing.assert_allclose(m.phase_crossover_frequencies, wpcs, rtol=1e-8)
    np.testing.assert_allclose(m.phase_margins, pms, atol=1e-6)
    np.testing.assert_allclose(m.gain_crossover_frequencies, wgcs, rtol=1e-8)
    assert m.Ms == pytest.approx(1 / np.min(sms), rel=1e-6)
    assert m.Ms > 2  # the resonance, not the crossover, sets the peak
    assert m.Ms_frequency == pytest.approx(wn, rel=0.01)


# ----------------------------------------------------------------- UIE-LQG

@pytest.mark.parametrize("act", ["B", "N"])
def test_uie_lqg_margins(act):
    plant = model("category_I", act)
    ctrl = design_uie_lqg(plant)
    m = loop_margins(ctrl, plant=plant)
    assert m.stable
    assert all(np.isfinite(v) for v in (m.phase_margin, m.gain_margin, m.Ms, m.Mt, m.delay_margin))
    assert 0 < m.phase_margin < 90 and m.Ms < 2
    # The return ratio at the plant input is -G_uy P.
    k = ctrl.as_lti().to_control()
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(-k[0, 1] * plant.to_control())
    assert m.phase_margin == pytest.approx(pm, abs=0.1)
    assert m.gain_crossover_frequency == pytest.approx(wgc, rel=1e-3)
    assert m.gain_margin == pytest.approx(gm, rel=1e-3)
    np.testing.assert_allclose(np.sort(m.closed_loop_poles.real),
                               np.sort(ctrl.checks.closed_loop_poles.real),
                               rtol=1e-6, atol=1e-9)


# ----------------------------------------------------------------- results and errors

def test_result_as_dict_and_custom_grid():
    pid, plant = paper_pid("table_III", "B"), model("category_I", "B")
    m = loop_margins(pid, plant=plant)
    d = m.as_dict()
    assert d["phase_margin"] == m.phase_margin and d["stable"] is True
    assert isinstance(d["gain_margins"], list)
    assert m.frequencies.flags.writeable is False
    m2 = loop_margins(pid, plant=plant, w=np.logspace(-4, 4, 3000))
    assert m2.phase_margin == pytest.approx(m.phase_margin, abs=1e-9)


def test_margin_errors():
    plant = model("category_I", "B")
    pid = paper_pid("table_III", "B")
    with pytest.raises(DesignError, match="a plant is needed"):
        loop_margins(pid)
    with pytest.raises(DesignError, match="continuous-time model"):
        loop_margins(pid, plant=plant.replace(dt=0.001))
    with pytest.raises(DesignError, match="single-input single-output"):
        loop_margins(pid, plant=StateSpaceModel(A=[[-1.0]], B=[[1.0, 2.0]], C=[[1.0]]))
    with pytest.raises(DesignError, match="at least 10 finite positive"):
        loop_margins(pid, plant=plant, w=[0.0, 1.0])


# ----------------------------------------------------------------- the margins command

def test_margins_on_paper_pid_and_uie(tmp_path):
    pid = tmp_path / "pid.yaml"
    pid.write_text("schema_version: 1\nkind: pid\ngains: {K_P: 10.57, K_I: 0.80, K_D: 0.26, N: 18.43}\n")
    png = tmp_path / "bode.png"
    r = invoke("margins", pid, "--plant", PAPER / "models" / "B_catI.yaml", "--plot", png)
    assert r.exit_code == 0, r.output
    pm = float(r.output.split("phase margin:")[1].split("deg")[0])
    assert 69.0 <= pm <= 73.0  # design-weights.md: the printed gains give 69-73 deg
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    ctrl = tmp_path / "c.yaml"
    invoke("design", PAPER / "models" / "B_catI.yaml", "--config", PAPER / "configs" / "table_II_B.yaml", "-o", ctrl)
    r = invoke("margins", ctrl, "--plant", PAPER / "models" / "B_catII.yaml")
    assert r.exit_code == 0 and "stable:        yes" in r.output


def test_margins_prints_sampled_and_continuous_side_by_side(tmp_path):
    ctrl = design_table_ii_b(tmp_path)
    r = runner.invoke(app, ["margins", str(ctrl), "--plant", str(MODELS / "B_catII.yaml")])
    assert r.exit_code == 0, r.output
    head = r.output.splitlines()[0]
    assert "sampled (dt = 0.001 s)" in head and "continuous" in head
    s = sampled_margins(load(ctrl), load(MODELS / "B_catII.yaml"))
    c = loop_margins(load(ctrl), plant=load(MODELS / "B_catII.yaml"))
    line = next(x for x in r.output.splitlines() if x.startswith("phase margin:"))
    assert f"{s.phase_margin:.4g} deg" in line and f"{c.phase_margin:.4g} deg" in line
    assert line.index(f"{s.phase_margin:.4g}") < line.index(f"{c.phase_margin:.4g}")
