"""Step metrics per reference step, parity with MATLAB's documented stepinfo example, and a
recorded step response (a step at t[0] from y[0], or from --y-init)."""

import json

import control
import numpy as np
import pytest
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool import stepinfo
from atbmw_tool.cli.app import app
from atbmw_tool.errors import DataError
from atbmw_tool.io.logs import write_log
from atbmw_tool.simulation.step_metrics import find_steps

from .conftest import PAPER

runner = CliRunner()
H = control.tf([8, 18, 32], [1, 6, 14, 24])


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def matlab_example(dt=1e-3, t_end=20.0):
    T = np.arange(0, t_end, dt)
    _, y = control.step_response(H, T)
    # one sample before the step, so that the jump of r happens at t = 0
    return (np.concatenate([[-dt], T]), np.concatenate([[0.0], y]),
            np.concatenate([[0.0], np.ones_like(T)]))


def test_matlab_documented_example():
    """MATLAB doc (stepinfo): RiseTime 0.2087, SettlingTime 3.4972, SettlingMin 1.1956,
    SettlingMax 1.6871, Overshoot 26.5302 % / exact 26.543 %, Peak 1.6871 / exact 1.68725,
    PeakTime 0.5987 on MATLAB's grid / exact 0.6079."""
    t, y, r = matlab_example()
    (m,) = stepinfo(t, y, r)
    assert m.rise_time == pytest.approx(0.2087, abs=0.002)
    assert m.settling_time == pytest.approx(3.4972, abs=0.01)
    assert m.settling_min == pytest.approx(1.1956, abs=1e-3)
    assert m.settling_max == pytest.approx(1.6871, abs=1e-3)
    assert m.overshoot == pytest.approx(26.543, abs=0.05)
    assert m.undershoot == 0.0
    assert m.peak == pytest.approx(1.68725, abs=0.001)
    assert m.peak_time == pytest.approx(0.6079, abs=0.01)
    assert m.steady_state_value == pytest.approx(32 / 24, abs=1e-6)
    assert m.steady_state_error == pytest.approx(1 - 32 / 24, abs=1e-6)
    (m5,) = stepinfo(t, y, r, settling_threshold=0.005)
    assert m5.settling_time == pytest.approx(4.8896, abs=0.01)


def test_grid_independent_and_python_control_parity():
    """Interpolated crossings: a 10x coarser grid moves rise/settling by < 1e-4 s; the
    grid-based values agree with control.step_info to one sample."""
    fine = stepinfo(*matlab_example(1e-4))[0]
    coarse = stepinfo(*matlab_example(1e-3))[0]
    assert abs(fine.rise_time - coarse.rise_time) < 1e-4
    assert abs(fine.settling_time - coarse.settling_time) < 1e-4
    ref = control.step_info(H, T=np.arange(0, 20, 1e-4))
    assert fine.rise_time == pytest.approx(ref["RiseTime"], abs=2e-4)
    assert fine.settling_time == pytest.approx(ref["SettlingTime"], abs=2e-4)
    assert fine.overshoot == pytest.approx(ref["Overshoot"], abs=1e-3)


def _oracle_responses():
    """Segments (t, dy) of several shapes: overshoot, undershoot (non-minimum phase),
    negative steps, a first-order lag and a noisy oscillation."""
    T = np.arange(0, 8, 1e-3)
    rng = np.random.default_rng(7)
    out = [(T, control.step_response(H, T)[1])]
    out.append((T, -2.5 * control.step_response(control.tf([-1, 2], [1, 2, 2]), T)[1]))
    out.append((T, 3.0 * (1 - np.exp(-T / 0.4))))
    osc = 1 - np.exp(-T) * np.cos(9 * T) + 0.01 * rng.standard_normal(T.size)
    out.append((T, osc - osc[0]))
    out.append((T, -(osc - osc[0])))
    return out


@pytest.mark.parametrize("case", range(5))
@pytest.mark.parametrize("threshold, limits", [(0.02, (0.1, 0.9)), (0.005, (0.05, 0.95))])
def test_grid_metrics_equal_python_control_step_info(case, threshold, limits):
    """The numpy grid metrics are python-control's step_info values, bit for bit."""
    from atbmw_tool.simulation.step_metrics import _grid_metrics

    T, dy = _oracle_responses()[case]
    final = float(dy[-1])
    ref = control.step_info(dy, T=T, yfinal=final, SettlingTimeThreshold=threshold,
                            RiseTimeLimits=limits)
    ours = _grid_metrics(T, dy, final, limits[1])
    assert ours == {"settling_min": ref["SettlingMin"], "settling_max": ref["SettlingMax"],
                    "overshoot": ref["Overshoot"], "undershoot": ref["Undershoot"],
                    "peak": ref["Peak"], "peak_time": ref["PeakTime"]}
    if case == 1:
        assert ours["undershoot"] > 10  # the non-minimum-phase case does exercise undershoot


def test_each_step_of_a_staircase_with_offsets_and_negative_steps():
    dt = 1e-3
    t = np.arange(0, 12, dt)
    levels = [(0, 2.0), (3, 5.0), (6, 1.0), (9, -1.0)]
    r = np.zeros_like(t)
    for t0, v in levels:
        r[t >= t0] = v
    # exact first-order response (tau = 0.2 s) from each level to the next
    y = np.zeros_like(t)
    prev = levels[0][1]
    y[:] = prev
    for t0, v in levels[1:]:
        after = t >= t0 - 1e-12
        y[after] = prev + (v - prev) * (1 - np.exp(-(t[after] - t[after][0]) / 0.2))
        prev = v
    ms = stepinfo(t, y, r)
    assert [m.r_after for m in ms] == [5.0, 1.0, -1.0]  # the step at t = 0 has no "before"
    for m in ms:
        # first order: 10-90 % rise = tau ln 9, 2 % settling = tau ln 50
        assert m.rise_time == pytest.approx(0.2 * np.log(9), abs=1e-4)
        assert m.settling_time == pytest.approx(0.2 * np.log(50), abs=1e-4)
        assert m.overshoot == pytest.approx(0.0, abs=1e-9)
        assert abs(m.steady_state_error) < 1e-4
    assert ms[1].peak == pytest.approx(1.0, abs=1e-3) and ms[2].peak == pytest.approx(-1.0, abs=1e-3)


def test_find_steps_merges_runs_and_ignores_ramps():
    assert find_steps([0, 0, 0.5, 1, 1]).tolist() == [1]
    assert find_steps(np.linspace(0, 1, 200)).tolist() == []
    assert find_steps(np.sin(np.linspace(0, 6, 6000))).tolist() == []


def test_no_step_is_a_clear_message():
    t = np.linspace(0, 60, 60001)
    with pytest.raises(DataError, match="the reference has no step.*high-lift"):
        stepinfo(t, np.sin(t), np.sin(t))


def test_cli_on_a_simulated_step_run(tmp_path):
    ctrl = tmp_path / "B.yaml"
    r = runner.invoke(app, ["design", str(PAPER / "models" / "B_catI.yaml"), "--config",
                            str(PAPER / "configs" / "table_II_B.yaml"), "-o", str(ctrl)])
    assert r.exit_code == 0, r.output
    run = tmp_path / "run.parquet"
    r = runner.invoke(app, ["simulate", str(ctrl), "--plant", str(PAPER / "models" / "B_catI.yaml"),
                            "-r", "step", "--duration", "5", "-o", str(run)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["stepinfo", str(run)])
    assert r.exit_code == 0, r.output
    assert "rise[s]" in r.output and "[mm]" in r.output
    r = runner.invoke(app, ["stepinfo", str(run), "--json"])
    doc = json.loads(r.output)
    (m,) = doc["steps"]
    assert doc["unit"] == "mm" and 0 < m["rise_time"] < 1 and abs(m["steady_state_error"]) < 1e-2


def test_cli_no_step_exit_1_one_line(tmp_path):
    t = np.linspace(0, 1, 1001)
    p = tmp_path / "smooth.parquet"
    write_log(p, {"t": t, "r": np.sin(t), "y": np.sin(t)}, units={"t": "s", "r": "mm", "y": "mm"})
    r = runner.invoke(app, ["stepinfo", str(p)])
    assert r.exit_code == 1
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "no step" in lines[0] and str(p) in lines[0], r.output


# ----------------------------------------------------------------- a recorded step response

def _first_order(t, y0, y1, tau=0.1):
    return y1 + (y0 - y1) * np.exp(-(t - t[0]) / tau)


def test_stepinfo_of_a_recorded_step_response(tmp_path):
    """r = 1 from the first sample: a step at t[0] from y[0] (MATLAB stepinfo(y, t, y(end), y(1)))."""
    t = np.arange(0, 3, 1e-3) + 10.0  # a log's own clock
    y = _first_order(t, 0.2, 1.0)
    log = tmp_path / "step.parquet"
    write_log(log, {"t": t, "r": np.ones_like(t), "y": y}, units={"t": "s", "r": "mm", "y": "mm"})
    r = invoke("stepinfo", log, "--json")
    assert r.exit_code == 0, r.output
    step = json.loads(r.output)["steps"][0]
    assert step["step_time"] == 10.0 and step["r_before"] == pytest.approx(0.2) and step["r_after"] == 1.0
    ref = control.step_info(y - 0.2, T=t - t[0], yfinal=0.8)  # independent: python-control
    assert step["rise_time"] == pytest.approx(ref["RiseTime"], abs=2e-3)
    assert step["rise_time"] == pytest.approx(0.1 * np.log(9), abs=1e-4)  # the closed form
    # MATLAB's default y_init = 0 is --y-init 0: the step is then 0 -> 1
    r0 = json.loads(invoke("stepinfo", log, "--json", "--y-init", "0").output)["steps"][0]
    assert r0["r_before"] == 0.0 and r0["rise_time"] < step["rise_time"]
    # a reference that starts at 0 has no step at t[0]; the later steps are unchanged
    t2 = np.arange(0, 4, 1e-3)
    r2 = np.where(t2 >= 1.0, 1.0, 0.0)
    y2 = np.where(t2 >= 1.0, 1 - np.exp(-(t2 - 1.0) / 0.1), 0.0)
    ms = at.stepinfo(t2, y2, r2)
    assert [m.step_time for m in ms] == [1.0]
    # a y_init that makes no step at t[0] is refused with one line
    with pytest.raises(at.AtbmwError, match="y_init"):
        at.stepinfo(t2, y2, r2, y_init=0.0)
