"""Design by targets that a real actuator can trust: the own-actuator case, delay and lag
families (and the members between those checked), honest kinds and best effort, the
guards' messages, the final-gate extension point, and design agreeing with check."""

import math

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.analysis.loop_check import CheckGates, check_loop
from atbmw_tool.analysis.sampled import sampled_margins
from atbmw_tool.tuning.target_verify import GateOutcome
from atbmw_tool.tuning.targets import DesignTargets, design_to_targets, family_members
from atbmw_tool.errors import DesignError
from atbmw_tool.io.convert import load, save
from atbmw_tool.models import StateSpaceModel

from .conftest import PAPER
from .realistic_actuators import _block, _model, realistic_set
from .sampled_oracle import controller_ru, controller_yu, judge

runner = CliRunner()
B1, B2 = PAPER / "models" / "B_catI.yaml", PAPER / "models" / "B_catII.yaml"


def own_actuator():
    """40/(s (0.02 s + 1)) mm/V, and its true plant: a 3 ms delay (Pade 2), a 150 rad/s pole."""
    T = 0.003
    lag, integ = _block([1.0], [0.02, 1.0]), _block([40.0], [1.0, 0.0])
    nominal = _model([lag, integ], "mm", "own")
    true = _model([_block([T ** 2 / 12, -T / 2, 1.0], [T ** 2 / 12, T / 2, 1.0]),
                   _block([1.0], [1 / 150, 1.0]), lag, integ], "mm", "own_true")
    return nominal, true


def _holds(m, t: DesignTargets, tol_deg=0.1, tol_db=0.1):
    return (m.stable and m.phase_margin >= t.phase_margin - tol_deg
            and m.two_sided_gain_margin_db >= t.gain_margin - tol_db
            and 20 * math.log10(m.Ms / t.max_sensitivity) <= tol_db
            and m.delay_margin >= t.min_delay_margin * (1 - 1e-3))


@pytest.mark.parametrize("kind", ["uie-lqg", "lqg", "pid"])
def test_own_actuator_with_a_3_ms_delay_and_a_150_rad_s_pole(tmp_path, kind):
    nominal, true = own_actuator()
    save(nominal, tmp_path / "own.yaml")
    save(true, tmp_path / "true.yaml")
    out = tmp_path / "c.yaml"
    r = runner.invoke(app, ["design", str(tmp_path / "own.yaml"), "--bandwidth", "15",
                            "--phase-margin", "45", "--kind", kind, "--robust-to",
                            str(tmp_path / "true.yaml"), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "targets judged on the sampled loop (dt = 0.001 s)" in r.output
    assert "MISSED" not in r.output and r.output.count(" met") >= 10
    ctrl = load(out)
    assert ctrl.kind == kind.replace("-", "_")
    t = DesignTargets(bandwidth=15.0)
    for plant in (nominal, true):  # python-control, the sampled loop
        j = judge(controller_yu(ctrl, 1e-3), controller_ru(ctrl, 1e-3), plant, 1e-3)
        assert j["stable"] and j["PM"] >= 44.9 and j["GM"] >= 5.9 and j["Ms"] <= 2.0 * 1.0116
        assert j["DM"] >= 2e-3
    assert abs(judge(controller_yu(ctrl, 1e-3), controller_ru(ctrl, 1e-3), nominal, 1e-3)
               ["bandwidth"] / 15 - 1) <= 0.1 + 1e-3
    spec = yaml.safe_load(out.read_text())["spec"]
    assert spec["targets"]["loop"] == "sampled" and spec["targets"]["max_sensitivity"] == 2
    assert spec["objective"].startswith("largest ") and spec["feasible"] is True
    assert "continuous" in spec["achieved"]["nominal"]
    # design and check agree, with the same limits
    gates = CheckGates(min_phase_margin=45, min_gain_margin=6, max_sensitivity=2)
    for plant in (nominal, true):
        assert all(g.passed for g in check_loop(ctrl, plant, gates=gates).gates)


@pytest.mark.parametrize("family,kind", [("delay", "uie-lqg"), ("lag", "pid")])
def test_family_members_between_the_checked_ones_hold(family, kind):
    """The family is checked at D/4, D/2, 3D/4, D; a dense sweep of 33 members (exact
    delays on the sampled loop) holds too, to 0.1 deg and 0.1 dB."""
    nominal, _ = own_actuator()
    t = DesignTargets(bandwidth=15.0)
    kw = {"robust_delay": 0.006} if family == "delay" else {"robust_lag": 0.01}
    res = design_to_targets(nominal, t, kind=kind, **kw)
    assert res.success, res.message
    assert res.families[family]["members"] == family_members(list(kw.values())[0])
    assert sum(k.startswith(family) for k in res.achieved) == 4
    from atbmw_tool.tuning.targets import _lagged

    for x in np.linspace(0, list(kw.values())[0], 33):
        if family == "delay":
            m = sampled_margins(res.controller, nominal, delay=x)
        else:
            m = sampled_margins(res.controller, _lagged(nominal, x) if x else nominal)
        assert _holds(m, t), (x, m.message)


def test_family_validation():
    t = DesignTargets(bandwidth=10.0)
    nominal, _ = own_actuator()
    for kw, match in (({"robust_delay": -1.0}, "positive number of seconds"),
                      ({"robust_lag": float("nan")}, "positive number of seconds"),
                      ({"robust_delay": 0.2}, "longer than 1/bandwidth")):
        with pytest.raises(DesignError, match=match):
            design_to_targets(nominal, t, **kw)
    with pytest.raises(DesignError, match="property of the sampled loop"):
        design_to_targets(nominal, DesignTargets(bandwidth=10.0, continuous=True),
                          robust_delay=0.003)


def test_defaults_are_checks_gates_and_can_be_switched_off():
    t = DesignTargets(bandwidth=10.0)
    assert t.active() == {"gain_margin": 6.0, "max_sensitivity": 2.0, "delay_margin": 0.002}
    off = DesignTargets(bandwidth=10.0, gain_margin=0, max_sensitivity=math.inf, delay_margin=0)
    assert off.active() == {}
    assert CheckGates().min_gain_margin == t.gain_margin
    assert CheckGates().max_sensitivity == t.max_sensitivity


def test_a_final_gate_drops_in_and_is_applied_in_objective_order():
    """The extension point: gates run on the ranked candidates; a gate that refuses the
    best one makes the search hand back the next one, and one that refuses all binds."""
    model = load(B1)
    t = DesignTargets(bandwidth=12.0)
    base = design_to_targets(model, t, kind="pid")
    seen = []

    def below_best(ctrl, plants, targets):
        seen.append(ctrl.K_I)
        assert set(plants) == {"nominal"} and targets is t
        return GateOutcome(ctrl.K_I < base.controller.K_I * 0.999, "recovery", ctrl.K_I,
                           "integral gain too large to recover")

    res = design_to_targets(model, t, kind="pid", final_gates=[below_best])
    assert res.success and res.controller.K_I < base.controller.K_I
    assert seen == sorted(seen, reverse=True) and len(seen) >= 2

    def never(ctrl, plants, targets):
        return GateOutcome(False, "recovery", 0.5, "recovery takes 3 s (max 1 s)")

    res = design_to_targets(model, t, kind="pid", final_gates=[never])
    assert not res.success and res.binding == "recovery"
    assert "recovery binds: recovery takes 3 s" in res.message


def test_guard_messages_name_the_guard_the_pole_and_a_fix():
    """At 4 ms, 60 rad/s needs an observer faster than 0.5/dt = 125 rad/s: the message names
    the guard, the pole, and the sample time that would allow it."""
    nominal, _ = own_actuator()
    res = design_to_targets(nominal, DesignTargets(bandwidth=60.0, dt=0.004), kind="lqg")
    assert not res.success and res.binding == "sample_rate"
    assert "sample_rate binds: the controller's own pole at " in res.message
    assert "faster than 0.5/dt = 125 rad/s; use --dt " in res.message
    fix = float(res.message.split("use --dt ")[1].split()[0])
    pole = float(res.message.split("own pole at ")[1].split()[0])
    assert fix < 0.004 and fix * pole <= 0.5
    res = design_to_targets(nominal, DesignTargets(bandwidth=60.0, dt=fix), kind="lqg")
    assert res.success, res.message


def test_unmoved_plant_poles_never_bind():
    """A 584 rad/s drive pole and a 0.5 ms Pade delay (poles at 6928 rad/s) in the true plant
    are not the controller's doing: the design is met (the old guard refused both)."""
    lag, integ = _block([1.0], [0.02, 1.0]), _block([40.0], [1.0, 0.0])
    T = 0.0005
    true = _model([_block([T ** 2 / 12, -T / 2, 1.0], [T ** 2 / 12, T / 2, 1.0]),
                   _block([1.0], [1 / 584.0, 1.0]), lag, integ], "mm", "fast")
    res = design_to_targets(_model([lag, integ], "mm", "own"), DesignTargets(bandwidth=20.0),
                            robust_to={"true": true})
    assert res.success, res.message
    assert res.achieved["true"]["moved_pole"] > 500  # reported, not a guard on this loop


def test_uie_that_does_nothing_is_written_as_a_plain_lqg(tmp_path):
    """Best effort after a refusal: the closest design's UIE is off, and it says so."""
    out = tmp_path / "c.yaml"
    r = runner.invoke(app, ["design", str(B1), "--bandwidth", "60", "--u-max", "1", "--step",
                            "1", "--best-effort", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "MISSED" in r.output
    line = next(x for x in r.output.splitlines() if x.startswith("peak |u|"))
    assert line.split()[-1] == "MISSED" and "(max 1)" in r.output
    doc = yaml.safe_load(out.read_text())
    if doc["kind"] == "uie_lqg":  # then its UIE really acts
        from atbmw_tool.tuning.target_eval import uie_effect_db

        ctrl = load(out)
        assert abs(uie_effect_db(ctrl, ctrl.nominal_model, DesignTargets(bandwidth=60.0))) >= 1
    else:
        assert doc["kind"] == "lqg" and "plain LQG" in r.output


def test_robust_to_identified_says_it_covers_parameters_only(tmp_path):
    """The line names what the model already has (a delay, a drive lag), not as missing."""
    from atbmw_tool.workflows.design_targets import IDENTIFIED_COVERAGE, identified_coverage

    assert "--robust-to-delay" in IDENTIFIED_COVERAGE and "--robust-to-lag" in IDENTIFIED_COVERAGE
    assert "parameter uncertainty" in IDENTIFIED_COVERAGE
    nominal, _ = own_actuator()
    line = identified_coverage(nominal.replace(delay=0.003), {"structure": "lag"})
    assert "the model has its 3 ms delay and its drive lag" in line
    assert "(a delay, a drive lag)" not in line and "--robust-to PLANT.yaml" in line
    assert identified_coverage(nominal, {"structure": "companion"}) == IDENTIFIED_COVERAGE


def test_realistic_case_continuous_and_sampled_margins_differ_and_both_are_recorded():
    c = realistic_set()[4]
    res = design_to_targets(c.nominal, DesignTargets(bandwidth=c.bandwidth), kind="pid",
                            robust_to={"true": c.true})
    assert res.success
    a = res.achieved["true"]
    assert a["continuous"]["phase_margin"] != pytest.approx(a["phase_margin"], abs=0.05)
    assert a["met"]["phase_margin"]


def test_a_near_miss_that_meets_every_target_exactly_is_written_not_refused():
    """A lead screw with its drive lag and a 3 ms delay at 12 rad/s: no UIE-LQG candidate
    passes the screening with a UIE worth its name, and the closest design, verified exactly,
    meets every target as the plain LQG it is. It is written as ``kind: lqg`` with a note,
    not refused naming a guard that holds ("sample_rate binds" at a slack of 0.44), and
    python-control agrees on the sampled loop with the exact 3-sample delay."""
    model = StateSpaceModel(A=[[0.0, 1.0, 0.0], [0.0, -50.0, 2000.0], [0.0, 0.0, -150.0]],
                            B=[[0.0], [0.0], [150.0]], C=[[1.0, 0.0, 0.0]], delay=0.003)
    res = design_to_targets(model, DesignTargets(bandwidth=12.0), kind="uie-lqg")
    assert res.success and res.controller.kind == "lqg", res.message
    assert any("plain LQG" in n and "meets every target" in n for n in res.notes), res.notes
    # designed as the LQG it is, with the LQG's checks (the UIE's filter fails them here)
    assert set(res.controller.checks.riccati_residuals) == {"lqi", "kalman"}
    j = judge(controller_yu(res.controller, 1e-3), controller_ru(res.controller, 1e-3), model,
              1e-3)
    assert j["stable"] and j["PM"] >= 44.9 and j["GM"] >= 5.9 and j["Ms"] <= 2.0 * 1.0116, j
    assert abs(j["bandwidth"] / 12.0 - 1) <= 0.1 + 1e-3, j
