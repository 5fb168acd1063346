"""The wind-tunnel scenario: load, precision, seeds, Tables VII and VIII and their gates."""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.synthesis import design_uie_lqg
from atbmw_tool.errors import SimulationError
from atbmw_tool.io.convert import load, load_model
from atbmw_tool.io.logs import read_log
from atbmw_tool.io.scenario_spec import default_wind_tunnel_spec, load_wind_tunnel_scenario
from atbmw_tool.paper.gates import published_values
from atbmw_tool.paper.pid_tables import pid_from_printed_gains
from atbmw_tool.paper.wind_tunnel import Case1Runs, case1_runs, pair_nrte, table_vii, table_viii
from atbmw_tool.simulation.scenarios import (WindTunnelScenario, aerodynamic_load, grid_offset,
                                             lift_coefficient, morphing_fraction, run_seed,
                                             simulate_wind_tunnel, wind_reference)

from .conftest import PAPER

runner = CliRunner()
ACTS = ("B", "L", "M", "N", "O")


@pytest.fixture(scope="module")
def b_setup():
    """Test A's controller of B (Table II weights), B's Category II plant, the spec's scenario."""
    ctrl = design_uie_lqg(load_model(PAPER / "models" / "B_catI.yaml"),
                          load(PAPER / "configs" / "table_II_B.yaml"))
    return ctrl, load_model(PAPER / "models" / "B_catII.yaml"), load_wind_tunnel_scenario(
        default_wind_tunnel_spec())


def _short_case2(seconds=4.0):
    t = np.arange(int(seconds / 1e-3) + 1) * 1e-3
    return t, wind_reference("case2", "B", t)


# ----------------------------------------------------------------- the load

def test_load_closed_form_after_the_ramp():
    s = WindTunnelScenario()
    t = np.array([15.0])  # Case 2: B at 6 mm (m = 1), N and O flapping at sin(3 pi) = 0
    cl = 2 * math.pi * math.radians(8.0) + 2 * 2 * math.pi * 8e-3 / 0.591
    q = 0.5 * 1.204 * 20.0 ** 2
    expected = -0.2 * q * 0.591 * 0.150 * cl / (50.0 / 12.0)
    assert lift_coefficient(s, "case2", t)[0] == pytest.approx(cl, rel=1e-6)
    assert aerodynamic_load(s, "case2", "B", t)[0] == pytest.approx(expected, rel=1e-6)


def test_load_is_quasi_steady_in_the_references():
    s = WindTunnelScenario()
    t = np.linspace(0, 60, 601)
    m = morphing_fraction("high-lift", t)
    assert m[0] == 0.0 and 0.9 <= m.max() <= 1.0 + 1e-12
    d = aerodynamic_load(s, "high-lift", "O", t)
    assert d[0] == 0.0  # the fade-in starts from zero
    after = t >= s.wind_ramp_s
    # d = -(share q S / kF) (a alpha + 2 a h_morph m / c): affine in m once the wind is on
    k = -0.2 * s.dynamic_pressure * s.area / s.force_per_volt
    np.testing.assert_allclose(d[after], k * (2 * math.pi * math.radians(8) + 2 * 2 * math.pi *
                                              8e-3 / 0.591 * m[after]), rtol=1e-9)


def test_case2_flapping_makes_the_lift_fluctuate_at_the_stated_frequency():
    s = WindTunnelScenario()
    t = np.arange(0, 30, 1e-2)
    flap = lift_coefficient(s, "case2", t) - lift_coefficient(s.replace(flap_amplitude_mm=0.0), "case2", t)
    spectrum = np.abs(np.fft.rfft(flap))
    f = np.fft.rfftfreq(t.size, 1e-2)
    assert f[np.argmax(spectrum)] == pytest.approx(0.1, abs=0.02)
    assert np.ptp(flap) == pytest.approx(2 * 2 * 2 * math.pi * 2e-3 / 0.591, rel=1e-3)


# ----------------------------------------------------------------- precision and seeds

def test_zero_load_gives_group_2_equal_to_group_1(b_setup):
    ctrl, plant, s = b_setup
    t, r = _short_case2()
    seed = run_seed(s, "B", "A", 2)
    g1 = simulate_wind_tunnel(ctrl, plant, t, r, load=None, scenario=s, seed=seed)
    g2 = simulate_wind_tunnel(ctrl, plant, t, r, scenario=s, seed=seed,
                              load=aerodynamic_load(s.replace(wind_speed=0.0), "case2", "B", t))
    np.testing.assert_array_equal(g1.y, g2.y)
    np.testing.assert_array_equal(g1.y_meas, g2.y_meas)
    windy = simulate_wind_tunnel(ctrl, plant, t, r, scenario=s, seed=seed,
                                 load=aerodynamic_load(s, "case2", "B", t))
    assert np.abs(windy.y - g1.y).max() > 1e-4  # the wind is seen


def test_zero_wind_case1_runs_give_identical_groups(b_setup):
    ctrl, plant, s = b_setup
    runs = case1_runs({"A": {"B": ctrl}}, {"B": plant}, s.replace(wind_speed=0.0), repeats=2,
                      duration=6.0)
    np.testing.assert_array_equal(runs.y[1]["A"]["B"], runs.y[2]["A"]["B"])
    assert not np.array_equal(runs.y[1]["A"]["B"][0], runs.y[1]["A"]["B"][1])


def test_quantization_step_shows_in_y_meas(b_setup):
    ctrl, plant, s = b_setup
    t, r = _short_case2()
    res = simulate_wind_tunnel(ctrl, plant, t, r, scenario=s, seed=run_seed(s, "B", "A", 0))
    c = res.info["grid_offset"]
    assert c == grid_offset(s, run_seed(s, "B", "A", 0)) and 0 < abs(c) < 0.05
    steps = (res.y_meas - c) / 0.1
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    levels = np.unique(np.round(steps))
    assert levels.size >= 5  # r climbs to ~0.5 mm in 4 s: several 0.1 mm levels
    jumps = np.abs(np.diff(res.y_meas))
    assert set(np.round(jumps[jumps > 1e-12] / 0.1).astype(int)) <= {1, 2}
    # quantization (q / sqrt(12)) and dither (q / sqrt(12)) add up to about q / sqrt(6)
    assert np.sqrt(np.mean((res.y - res.y_meas) ** 2)) == pytest.approx(0.1 / math.sqrt(6), rel=0.15)


def test_same_seed_identical_other_seeds_differ(b_setup):
    ctrl, plant, s = b_setup
    t, r = _short_case2(3.0)
    load_ = aerodynamic_load(s, "case2", "B", t)
    runs = [simulate_wind_tunnel(ctrl, plant, t, r, load=load_, scenario=s, seed=run_seed(s, "B", "A", k))
            for k in (0, 0, 1, 2)]
    np.testing.assert_array_equal(runs[0].y, runs[1].y)
    assert not np.array_equal(runs[0].y, runs[2].y) and not np.array_equal(runs[2].y, runs[3].y)
    noisy = s.replace(noise_std_mm=0.03)
    a, b = (simulate_wind_tunnel(ctrl, plant, t, r, scenario=noisy, seed=7) for _ in range(2))
    np.testing.assert_array_equal(a.y_meas, b.y_meas)


def test_run_seed_is_the_documented_function():
    s = WindTunnelScenario(base_seed=500)
    seeds = {(a, x, k): run_seed(s, a, x, k) for a in ACTS for x in "ABC" for k in range(4)}
    assert seeds[("B", "A", 0)] == 500 and seeds[("O", "C", 3)] == 500 + 400 + 20 + 3
    assert len(set(seeds.values())) == len(seeds)


@pytest.mark.parametrize("change, match", [
    ({"precision_mm": -0.1}, "precision_mm must be at least 0"),
    ({"wind_speed": "fast"}, "wind_speed must be a number"),
    ({"strut_share": {"X": 0.2}}, "unknown actuator 'X'"),
    ({"wind_speed": float("nan")}, "wind_speed must be finite"),
])
def test_scenario_refuses_bad_numbers(change, match):
    with pytest.raises(SimulationError, match=match):
        WindTunnelScenario(**change)


# ----------------------------------------------------------------- the tables and their gates

def _fake_runs(scale_by_actuator, wind_by_test):
    """Case 1 runs built by hand: repeats differ by +-eps, wind shifts by w(test)."""
    t = np.linspace(0, 1, 101)
    r = {a: np.sin(2 * np.pi * t) for a in ACTS}
    y = {1: {}, 2: {}}
    for test, w in wind_by_test.items():
        y[1][test], y[2][test] = {}, {}
        for a in ACTS:
            base = r[a] + 0.1  # RMS error 0.1
            eps = scale_by_actuator[a]
            reps = np.vstack([base + eps * k for k in range(4)])
            y[1][test][a], y[2][test][a] = reps, reps + w
    return Case1Runs(t=t, r=r, y=y)


def test_table_viii_gate_o_largest():
    pub = published_values(PAPER)
    good = table_viii(_fake_runs({"B": 0.001, "L": 0.002, "M": 0.002, "N": 0.003, "O": 0.01},
                                 {"A": 0, "B": 0, "C": 0}), pub)
    assert all(g.ok for g in good.gates) and len(good.gates) == 3
    # pairs (i, j) differ by |i - j| eps; run i's RMS error is 0.1 + i eps
    expected = np.mean([abs(i - j) * 0.01 / (0.1 + 0.01 * i) * 100 for i in range(4) for j in range(4)
                        if i != j])
    assert good.rows[0][5] == pytest.approx(expected, rel=1e-9)
    assert good.rows[0][6:11] == [pub["table_VIII_percent"]["A"][a] for a in ACTS]
    bad = table_viii(_fake_runs({"B": 0.02, "L": 0.002, "M": 0.002, "N": 0.003, "O": 0.01},
                                {"A": 0, "B": 0, "C": 0}), pub)
    assert not any(g.ok for g in bad.gates)


def test_table_vii_gates():
    pub = published_values(PAPER)
    eps = {a: 0.001 for a in ACTS}
    good = table_vii(_fake_runs(eps, {"A": 0.01, "B": 0.012, "C": 0.05}), pub)
    assert all(g.ok for g in good.gates) and len(good.gates) == 4 * len(ACTS)
    # mean over repeats k of 0.01 / (0.1 + 0.001 k)
    assert good.rows[0][1] == pytest.approx(np.mean([1.0 / (0.1 + 0.001 * k) for k in range(4)]))
    assert [row[0].split(":")[0] for row in good.rows] == ["Test A", "Test B", "Test C"]
    assert good.header[1:11] == [f"{a} [%]" for a in ACTS] + [f"{a} printed [%]" for a in ACTS]
    pid_good = table_vii(_fake_runs(eps, {"A": 0.01, "B": 0.012, "C": 0.015}), pub)
    assert [g.ok for g in pid_good.gates if "/ Test C" in g.item].count(False) == 2 * len(ACTS)
    far = table_vii(_fake_runs(eps, {"A": 0.001, "B": 0.012, "C": 0.05}), pub)
    assert not all(g.ok for g in far.gates if "Test A / Test B" in g.item)


def test_pair_nrte_is_the_mean_over_ordered_pairs():
    rng = np.random.default_rng(0)
    r = np.zeros(50)
    ys = rng.normal(size=(4, 50))
    mean, alpha, diff = pair_nrte(ys, r)
    ref = np.mean([np.sqrt(np.mean((ys[j] - ys[i]) ** 2)) / np.sqrt(np.mean(ys[i] ** 2)) * 100
                   for i in range(4) for j in range(4) if i != j])
    assert mean == pytest.approx(ref, rel=1e-12) and alpha.shape == (4,)
    assert diff == pytest.approx(np.mean([np.sqrt(np.mean((ys[j] - ys[i]) ** 2)) for i in range(4)
                                          for j in range(4) if i != j]), rel=1e-12)


@pytest.mark.slow  # reads build/paper, which make paper builds before the slow suite
def test_wind_tunnel_stage_gates_pass():
    from atbmw_tool.paper import check_existing

    from .paper_build import built_paper

    out = built_paper()
    res = check_existing(out, stages=("wind-tunnel",))
    assert {t.name for t in res.tables} == {"table_VII", "table_VIII"}
    for t in res.tables:
        failed = [g.item for g in t.gates if not g.ok]
        assert t.gates and not failed, failed
    assert (out / "runs" / "wind_tunnel_case2_B_test_C_group_2.parquet").exists()


# ----------------------------------------------------------------- the CLI

def test_cli_scenario_runs_and_groups_share_the_seed(tmp_path):
    ctrl = tmp_path / "c.yaml"
    pid = PAPER / "published.yaml"
    assert pid.exists()
    r = runner.invoke(app, ["design", str(PAPER / "models" / "B_catI.yaml"), "--config",
                            str(PAPER / "configs" / "table_II_B.yaml"), "-o", str(ctrl)])
    assert r.exit_code == 0, r.output
    common = [str(ctrl), "-p", str(PAPER / "models" / "B_catII.yaml"), "-r", "case2", "--actuator", "B",
              "--scenario", "wind-tunnel", "--duration", "3"]
    r = runner.invoke(app, ["simulate", *common, "-o", str(tmp_path / "g2.parquet")])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["simulate", *common, "--no-wind", "-o", str(tmp_path / "g1.parquet")])
    assert r.exit_code == 0, r.output
    g1, g2 = read_log(tmp_path / "g1.parquet"), read_log(tmp_path / "g2.parquet")
    assert np.all(g1.column("d") == 0) and g2.column("d").min() < -0.9
    assert g1.metadata["seed"] == g2.metadata["seed"] == 16000
    s = WindTunnelScenario()
    c = grid_offset(s, 16000)
    steps = (g1.column("y_meas") - c) / 0.1
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    calm = tmp_path / "calm.yaml"
    calm.write_text(default_wind_tunnel_spec().read_text().replace("wind_speed: 20.0", "wind_speed: 0"))
    r = runner.invoke(app, ["simulate", *common[:-3], str(calm), "--duration", "3", "-o",
                            str(tmp_path / "g2calm.parquet")])
    assert r.exit_code == 0, r.output
    np.testing.assert_array_equal(read_log(tmp_path / "g2calm.parquet").column("y"), g1.column("y"))


def test_printed_pid_runs_under_the_scenario(b_setup):
    _, plant, s = b_setup
    t, r = _short_case2(2.0)
    pid = pid_from_printed_gains(published_values(PAPER)["table_VI"]["B"])
    res = simulate_wind_tunnel(pid, plant, t, r, load=aerodynamic_load(s, "case2", "B", t), scenario=s,
                               seed=1)
    assert np.isfinite(res.y).all() and np.abs(res.y - r).max() < 1.0


@pytest.mark.parametrize("actuator, reference", [("N", "case2"), ("O", "high-lift"), ("M", "case2")])
def test_cli_scenario_for_any_actuator(tmp_path, actuator, reference):
    ctrl = tmp_path / "c.yaml"
    r = runner.invoke(app, ["design", str(PAPER / "models" / f"{actuator}_catI.yaml"), "--config",
                            str(PAPER / "configs" / f"table_II_{actuator}.yaml"), "-o", str(ctrl)])
    assert r.exit_code == 0, r.output
    out = tmp_path / "run.parquet"
    r = runner.invoke(app, ["simulate", str(ctrl), "-p", str(PAPER / "models" / f"{actuator}_catII.yaml"),
                            "-r", reference, "--actuator", actuator, "--scenario", "wind-tunnel",
                            "--duration", "3", "-o", str(out)])
    assert r.exit_code == 0, r.output
    log = read_log(out)
    s = WindTunnelScenario()
    np.testing.assert_allclose(log.column("r"), wind_reference(reference, actuator, log.column("t"), s),
                               atol=1e-12)
    np.testing.assert_allclose(log.column("d"), aerodynamic_load(s, reference, actuator, log.column("t")),
                               atol=1e-12)
    assert log.metadata["seed"] == run_seed(s, actuator, "A", 0)
