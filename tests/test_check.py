"""atbmw check and the loop check behind it (``check_loop``, which ``at.check`` runs): exit codes,
the practical gates on the sampled loop (or --continuous) and their overrides, the (A.16)
certificate where M(s) is stable and its warning where M(s) is unstable.

``at.check`` against the command is in tests/test_api_parity.py; check's bad inputs are the
``check-`` rows of tests/test_bad_input.py."""

from __future__ import annotations

import re

import numpy as np
import pytest
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.analysis import loop_margins
from atbmw_tool.analysis.sampled import sampled_margins
from atbmw_tool.io.convert import load

from .conftest import MODEL, PAPER, design_table_ii_b, invoke, ok

runner = CliRunner()
MODELS = PAPER / "models"
CONFIGS = PAPER / "configs"
ACTUATORS = ("B", "L", "M", "N", "O")


# ----------------------------------------------------------------- exit codes

def test_check_exit_codes(tmp_path):
    ctrl = tmp_path / "c.yaml"
    assert invoke("design", PAPER / "models" / "B_catI.yaml", "--config",
                  PAPER / "configs" / "table_II_B.yaml", "-o", ctrl).exit_code == 0
    r = invoke("check", ctrl, "--plant", PAPER / "models" / "B_catII.yaml")
    assert r.exit_code == 0 and "stable" in r.output and "holds" in r.output
    # actuator O's Table II design violates (A.16) at low frequency on its Category II plant,
    # where M(s) is unstable: no certificate either way, so a warning, exit 0
    octrl = tmp_path / "o.yaml"
    invoke("design", PAPER / "models" / "O_catI.yaml", "--config", PAPER / "configs" / "table_II_O.yaml",
           "-o", octrl)
    r = invoke("check", octrl, "--plant", PAPER / "models" / "O_catII.yaml")
    assert r.exit_code == 0 and "VIOLATED" in r.output and "warning:" in r.output
    assert "error:" not in r.output
    # a practical gate that fails exits 1 naming it
    r = invoke("check", octrl, "--plant", PAPER / "models" / "O_catII.yaml", "--min-phase-margin", "60")
    assert r.exit_code == 1 and "check fails: phase margin 50.96 deg" in r.output  # sampled
    r = invoke("check", octrl, "--plant", PAPER / "models" / "O_catII.yaml", "--min-phase-margin",
               "60", "--continuous")
    assert r.exit_code == 1 and "check fails: phase margin 51.24 deg" in r.output
    # unit mismatch
    plant = tmp_path / "p.yaml"
    plant.write_text(MODEL.replace("unit: mm", "unit: m"))
    r = invoke("check", ctrl, "--plant", plant)
    assert r.exit_code == 1 and "output unit 'm' differs" in r.output
    # a model given where a controller is expected
    r = invoke("check", plant, "--plant", plant)
    assert r.exit_code == 1 and "expected 'uie_lqg' or 'lqg'" in r.output


# ----------------------------------------------------------------- the gates and their overrides

@pytest.mark.parametrize("act", ACTUATORS)
def test_table_II_uie_lqg_designs_pass_check_on_cat_II(tmp_path, act):
    ctrl = tmp_path / "c.yaml"
    ok("design", MODELS / f"{act}_catI.yaml", "--config", CONFIGS / f"table_II_{act}.yaml", "-o", ctrl)
    r = invoke("check", ctrl, "--plant", MODELS / f"{act}_catII.yaml")
    assert r.exit_code == 0, r.output
    for gate in ("phase margin", "gain margin", "sensitivity peak Ms", "delay margin"):
        assert re.search(rf"^{gate}: .*: ok$", r.output, re.M), r.output


def test_B_downward_gain_margin_is_43_dB(designs):
    """B's Table II design on Cat II may lose 43 dB of loop gain."""
    from atbmw_tool.analysis.loop_check import check_loop

    res = check_loop(load(designs / "uie.yaml"), load(MODELS / "B_catII.yaml"))
    m = res.continuous  # the continuous loop's figure
    assert m.upward_gain_margin_db == np.inf
    assert m.downward_gain_margin_db == pytest.approx(43.36, abs=0.01)
    assert m.gain_margin_summary == "upward inf, downward 43.36 dB"
    # independent: |L| at the phase crossover by python-control
    import control

    m = res.continuous
    wpc = m.phase_crossover_frequencies[m.gain_margins < 1].max()
    k = load(designs / "uie.yaml").as_lti().to_control()
    plant = load(MODELS / "B_catII.yaml").to_control() if hasattr(load(MODELS / "B_catII.yaml"),
                                                                 "to_control") else None
    if plant is not None:
        L = -control.series(plant, k[0, 1])
        mag = abs(L(1j * wpc))
        assert -20 * np.log10(1 / mag) == pytest.approx(m.downward_gain_margin_db, abs=1e-6)


def test_check_pid_spec_and_its_failing_gate(tmp_path):
    """N's PID (60 deg on Cat I) has Ms 2.05 on Cat II in the continuous loop: check
    --continuous names the gate; the override passes. The sampled loop that runs (the ZOH
    PIDF at 1 ms) has Ms 1.89 there, so the default check passes, showing both."""
    pid = tmp_path / "pid.yaml"
    ok("tune-pid", MODELS / "N_catI.yaml", "-o", pid)
    r = invoke("check", pid, "--plant", MODELS / "N_catII.yaml", "--continuous")
    assert r.exit_code == 1
    assert r.output.strip().splitlines()[-1] == (
        f"error: {pid}: check fails: sensitivity peak Ms 2.05 (gate <= 2) on the continuous "
        f"loop (against {MODELS / 'N_catII.yaml'})")
    assert "small gain (A.16): not applicable" in r.output
    r = invoke("check", pid, "--plant", MODELS / "N_catII.yaml", "--max-sensitivity", "2.1",
               "--continuous")
    assert r.exit_code == 0, r.output
    r = invoke("check", pid, "--plant", MODELS / "N_catII.yaml")
    assert r.exit_code == 0, r.output
    assert "sensitivity peak Ms: 1.892 [continuous 2.05] (gate <= 2): ok" in r.output


def test_check_gate_overrides(designs):
    ctrl = designs / "uie.yaml"
    plant = MODELS / "B_catII.yaml"
    for opt, value, gate in (("--min-phase-margin", "70", "phase margin"),
                             ("--min-gain-margin", "50", "gain margin"),
                             ("--max-sensitivity", "1.05", "sensitivity peak Ms"),
                             ("--min-delay-margin", "0.1", "delay margin")):
        r = invoke("check", ctrl, "--plant", plant, opt, value)
        assert r.exit_code == 1, r.output
        assert re.search(rf"error: .*check fails: {gate} ", r.output), r.output


def test_delay_margin_gate_follows_dt(tmp_path):
    """Continuous delay margin 68 ms: passes at dt = 1 ms (gate 2 ms), fails at dt = 40 ms
    (gate 80 ms); the sampled loop at 40 ms, which is what would run, is unstable."""
    ok("design", MODELS / "B_catI.yaml", "--config", CONFIGS / "table_II_B.yaml", "--dt", "0.04",
       "-o", tmp_path / "c.yaml")
    r = invoke("check", tmp_path / "c.yaml", "--plant", MODELS / "B_catII.yaml", "--continuous")
    assert r.exit_code == 1 and "check fails: delay margin 68.19 ms (gate >= 80 ms = 2 dt)" in r.output
    r = invoke("check", tmp_path / "c.yaml", "--plant", MODELS / "B_catII.yaml")
    assert r.exit_code == 1 and "check fails: sampled closed-loop stability" in r.output
    assert "on the sampled loop (dt = 0.04 s)" in r.output


# ----------------------------------------------------------------- the sampled loop and --continuous

def test_check_gates_the_sampled_loop_and_switches_with_continuous(tmp_path):
    ctrl = design_table_ii_b(tmp_path)
    plant = MODELS / "B_catII.yaml"
    s = sampled_margins(load(ctrl), load(plant))
    c = loop_margins(load(ctrl), plant=load(plant))
    r = runner.invoke(app, ["check", str(ctrl), "--plant", str(plant)])
    assert r.exit_code == 0, r.output
    assert "gates judged on the sampled loop (dt = 0.001 s)" in r.output
    pm = next(x for x in r.output.splitlines() if x.startswith("phase margin:"))
    assert re.match(rf"phase margin: {s.phase_margin:.4g} deg .*\[continuous "
                    rf"{c.phase_margin:.4g} deg", pm), pm
    # a gate between the two values: passes on one loop, fails on the other
    gate = f"{0.5 * (s.Ms + c.Ms):.6f}"
    lo_on_sampled = s.Ms < c.Ms
    r = runner.invoke(app, ["check", str(ctrl), "--plant", str(plant), "--max-sensitivity", gate])
    assert (r.exit_code == 0) == lo_on_sampled, r.output
    r = runner.invoke(app, ["check", str(ctrl), "--plant", str(plant), "--max-sensitivity", gate,
                            "--continuous"])
    assert (r.exit_code == 0) != lo_on_sampled, r.output
    assert "gates judged on the continuous loop" in r.output


# ----------------------------------------------------------------- the small-gain condition (A.16)

def test_check_a16_is_a_warning_where_m_is_unstable(tmp_path):
    """O's UIE-LQG violates (A.16) on Cat II, where M(s) is unstable: one warning, exit 0."""
    ctrl = tmp_path / "o.yaml"
    ok("design", MODELS / "O_catI.yaml", "--config", CONFIGS / "table_II_O.yaml", "-o", ctrl)
    r = invoke("check", ctrl, "--plant", MODELS / "O_catII.yaml")
    assert r.exit_code == 0, r.output
    warns = [x for x in r.output.splitlines() if x.startswith("warning: ")]
    assert len(warns) == 1 and "(A.16) violated" in warns[0] and "M(s) is unstable" in warns[0]


def _integrating(a22=-50.0, b2=2000.0):
    from atbmw_tool.models import StateSpaceModel

    return StateSpaceModel(A=[[0.0, 1.0], [0.0, a22]], B=[[0.0], [b2]], C=[[1.0, 0.0]])


def test_check_certifies_with_a16_on_an_integrating_plant(tmp_path):
    """Stable M(s): (A.16) is a valid certificate, and its violation fails the check."""
    from atbmw_tool.synthesis import design_uie_lqg
    from atbmw_tool.analysis.loop_check import check_loop
    from atbmw_tool.models import StateSpaceModel

    nominal = _integrating()
    ctrl = design_uie_lqg(nominal)
    near = StateSpaceModel(A=[[0.0, 1.0], [0.0, -52.0]], B=[[0.0], [2050.0]], C=[[1.0, 0.0]])
    res = check_loop(ctrl, near)
    assert res.robustness.m_stable
    assert "M(s) stable (a valid certificate)" in res.message
    assert res.success, res.message
    # four times the gain: still stable, every practical gate holds with the invariant default
    # weights (PM 54.8 deg, Ms 1.62), but (A.16) fails on a stable M(s): that alone fails
    hot = StateSpaceModel(A=[[0.0, 1.0], [0.0, -50.0]], B=[[0.0], [8000.0]], C=[[1.0, 0.0]])
    res = check_loop(ctrl, hot)
    assert res.stable and res.robustness.m_stable and not res.robustness.small_gain_holds
    assert res.failed == ["small gain (A.16)"] and not res.success
    assert "VIOLATED" in res.message and "a valid certificate" in res.message
