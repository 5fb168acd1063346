"""Design targets on noise, overshoot and roll-off, judged on the sampled loop, verified by
python-control.

The own actuator (:mod:`tests.own_actuator`): ``design --bandwidth 15 --phase-margin 45
--robust-to true.yaml --noise-std 0.02 --u-noise-rms 0.3 --overshoot 10 --u-limits -12 12
--max-step 200`` for each kind. Every written design is judged independently on both plants
(:mod:`tests.sampled_oracle`): the noise-to-u rms from the impulse response of python-control's
closed loop ``n -> u`` summed in a numpy loop, the overshoot from python-control's step
response, the margins from python-control's frequency response.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from atbmw_tool.analysis.step_response import noise_to_u_gain, sampled_overshoot
from atbmw_tool.cli.app import app
from atbmw_tool.io.convert import load
from atbmw_tool.lti.connect import servo_loop
from atbmw_tool.lti.norms import discrete_h2_norm
from atbmw_tool.synthesis.pid import PidController
from atbmw_tool.tuning.targets import DesignTargets, design_to_targets
from atbmw_tool.errors import DesignError

from . import own_actuator as own
from .sampled_oracle import (controller_ru, controller_yu, judge, noise_to_u_rms,
                             step_overshoot)

DT = 1e-3


@pytest.fixture(scope="module")
def designs(own_actuator_dir):
    out = {kind: own.designed(own_actuator_dir, kind) for kind in own.KINDS}
    out["pid 0.05"] = own.designed(own_actuator_dir, "pid", u_noise_rms=0.05)
    return out


@pytest.mark.parametrize("kind", [*own.KINDS, "pid 0.05"])
def test_written_designs_meet_every_target_under_python_control(designs, kind):
    r, path = designs[kind]
    assert r.exit_code == 0, r.output
    assert "MISSED" not in r.output
    assert "u rms (noise 0.02)" in r.output and "overshoot [%]" in r.output
    ctrl = load(path)
    limit = 0.05 if kind == "pid 0.05" else own.U_NOISE_RMS
    spec = yaml.safe_load(path.read_text())["spec"]
    assert spec["targets"]["noise_std"] == own.NOISE_STD
    assert spec["targets"]["u_noise_rms"] == limit and spec["targets"]["overshoot"] == 10
    for name, plant in zip(("nominal", "true"), own.plants()):
        rms = noise_to_u_rms(ctrl, plant, DT, own.NOISE_STD)
        over = step_overshoot(ctrl, plant, DT)
        j = judge(controller_yu(ctrl, DT), controller_ru(ctrl, DT), plant, DT)
        assert rms <= limit * (1 + 1e-6), (name, rms)
        assert over <= own.OVERSHOOT + 0.05, (name, over)
        assert j["stable"] and j["PM"] >= 45 - 0.1 and j["GM"] >= 6 - 0.1, (name, j)
        assert j["Ms"] <= 2 * 1.0116, (name, j)
        # the spec records what python-control finds
        ach = spec["achieved"][name]
        assert ach["u_noise_rms"] == pytest.approx(rms, rel=1e-6)
        assert ach["overshoot"] == pytest.approx(over, abs=0.05)


def test_the_pid_is_a_2dof_pidf_with_the_derivative_on_the_measurement(designs):
    for key in ("pid", "pid 0.05"):
        ctrl = load(designs[key][1])
        assert ctrl.c == 0.0 and 0.0 <= ctrl.b <= 1.0
    # a tighter noise bound lowers the derivative filter's high-frequency gain K_P + K_D N
    hf = [load(designs[k][1]) for k in ("pid", "pid 0.05")]
    assert hf[1].K_P + hf[1].K_D * hf[1].N < hf[0].K_P + hf[0].K_D * hf[0].N


def test_an_infeasible_noise_bound_is_refused_naming_it(tmp_path):
    r, path = own.design(tmp_path, "pid", u_noise_rms=1e-4)
    assert r.exit_code == 1 and not path.exists()
    assert "u_noise_rms binds" in r.output and "noise-to-u rms" in r.output


def test_noise_std_alone_reports_without_gating(tmp_path):
    paths = own.write_plants(tmp_path)
    r = CliRunner().invoke(app, ["design", str(paths["nominal"]), "--bandwidth", "15",
                                 "--noise-std", "0.02", "--kind", "lqg", "-o",
                                 str(tmp_path / "c.yaml")])
    assert r.exit_code == 0, r.output
    row = next(line for line in r.output.splitlines() if line.startswith("u rms (noise 0.02)"))
    assert "(report)" in row and "met" not in row
    ctrl = load(tmp_path / "c.yaml")
    nominal = own.plants()[0]
    value = float(row.split()[-1])
    assert value == pytest.approx(noise_to_u_rms(ctrl, nominal, DT, 0.02), rel=1e-3)


def test_u_noise_rms_without_noise_std_is_a_usage_error(tmp_path):
    paths = own.write_plants(tmp_path)
    r = CliRunner().invoke(app, ["design", str(paths["nominal"]), "--bandwidth", "15",
                                 "--u-noise-rms", "0.3", "-o", str(tmp_path / "c.yaml")])
    assert r.exit_code == 2 and "--u-noise-rms needs --noise-std" in r.output


@pytest.mark.parametrize("field,value,match", [
    ("noise_std", -1.0, "noise_std: must be a finite number > 0"),
    ("overshoot", float("nan"), "overshoot: must be a finite number >= 0"),
    ("roll_off", -3.0, "roll_off: must be a finite number >= 0"),
    ("u_noise_rms", 0.3, "u_noise_rms: needs noise_std")])
def test_bad_targets_name_the_field(field, value, match):
    with pytest.raises(DesignError, match=match):
        DesignTargets(bandwidth=10.0, **{field: value})


# ----------------------------------------------------------------- the figures themselves

def test_h2_norm_matches_scipy_and_an_impulse_sum():
    from scipy.linalg import solve_discrete_lyapunov

    rng = np.random.default_rng(7)
    for n in (1, 3, 8, 14):   # both the batched solve (n <= 12) and scipy's one by one
        A = rng.standard_normal((5, n, n))
        A *= 0.95 / np.abs(np.linalg.eigvals(A)).max(axis=1)[:, None, None]
        B, C, D = rng.standard_normal((5, n, 1)), rng.standard_normal((5, 1, n)), \
            rng.standard_normal((5, 1, 1))
        got = discrete_h2_norm(A, B, C, D)
        for i in range(5):
            X = solve_discrete_lyapunov(A[i], B[i] @ B[i].T)
            ref = math.sqrt((C[i] @ X @ C[i].T + D[i] @ D[i].T)[0, 0])
            x, total = B[i, :, 0], D[i, 0, 0] ** 2
            for _ in range(2000):
                total += float(C[i, 0] @ x) ** 2
                x = A[i] @ x
            assert got[i] == pytest.approx(ref, rel=1e-10)
            assert got[i] == pytest.approx(math.sqrt(total), rel=1e-8)


def test_noise_gain_and_overshoot_against_python_control_on_the_true_plant(designs):
    nominal, true = own.plants()
    for kind in own.KINDS:
        ctrl = load(designs[kind][1])
        assert own.NOISE_STD * noise_to_u_gain(ctrl, true) == pytest.approx(
            noise_to_u_rms(ctrl, true, DT, own.NOISE_STD), rel=1e-8)
        assert sampled_overshoot(ctrl, true) == pytest.approx(step_overshoot(ctrl, true, DT),
                                                              abs=0.02)


def test_measurement_noise_enters_the_loop_as_the_controller_reads_it():
    """``servo_loop(measurement_noise=True)``: the noise column equals the ``y`` one of the
    controller; a PI on 1/(s+1) gives python-control's ``n -> u`` transfer."""
    import control as ct

    pi = PidController(K_P=2.0, K_I=3.0, K_D=0.0, N=0.0)
    k = pi.as_lti()
    A, B, C, D = servo_loop(k, ([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), measurement_noise=True)
    ours = ct.ss(A, B[:, -1:], C[1:2], D[1:2, -1:])   # n is the last input
    ref = ct.feedback(-ct.tf([2.0, 3.0], [1.0, 0.0]), ct.tf([1.0], [1.0, 1.0]), sign=+1)
    w = np.logspace(-2, 2, 9)
    assert np.allclose(ours(1j * w), ref(1j * w), rtol=1e-12)


def test_roll_off_is_the_controller_gain_drop_from_crossover_to_nyquist():
    """The roll-off target's figure against python-control's frequency response of the
    discrete controller on both plants; a PIDF cannot roll off 6 dB here (at most about 1 dB:
    ``|K|`` tends to ``K_P + K_D N``): refused naming roll_off."""
    nominal, true = own.plants()
    res = design_to_targets(nominal, DesignTargets(bandwidth=15.0, roll_off=6.0),
                            kind="uie-lqg", robust_to={"true": true})
    assert res.success and res.controller.kind == "uie_lqg", res.message
    Cyu = controller_yu(res.controller, DT)
    for name, plant in (("nominal", nominal), ("true", true)):
        j = judge(Cyu, controller_ru(res.controller, DT), plant, DT)
        mag = np.abs(Cyu(np.exp(1j * np.array([j["crossover"], math.pi / DT]) * DT)).ravel())
        independent = 20 * math.log10(mag[0] / mag[1])
        assert res.achieved[name]["roll_off"] == pytest.approx(independent, abs=1e-3)
        assert independent >= 6.0 - 1e-3
    bad = design_to_targets(nominal, DesignTargets(bandwidth=15.0, roll_off=6.0), kind="pid")
    assert not bad.success and bad.binding == "roll_off"
    assert "roll-off" in bad.message
