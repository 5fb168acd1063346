"""Never a silent wrong result.

Time units, column units, formats by extension, CSV dialects, unstable loops, the
controller's sample time, check's practical gates, identify hints, help texts with units,
figures and "did you mean". The bad-input side of each item is in tests/test_bad_input.py
(block "time units, column units, formats, ..."); here are the good sides and the numbers.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
import scipy.io
import scipy.signal as sig
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.errors import AtbmwWarning, SimulationFailure
from atbmw_tool.io.convert import load, load_spec
from atbmw_tool.io.logs import read_log, write_log

from .conftest import PAPER

runner = CliRunner()
MODELS = PAPER / "models"
CONFIGS = PAPER / "configs"
ACTUATORS = ("B", "L", "M", "N", "O")


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def ok(*args):
    r = invoke(*args)
    assert r.exit_code == 0, r.output
    return r


# ----------------------------------------------------------------- the user's DC motor

@pytest.fixture(scope="module")
def dc_motor(tmp_path_factory):
    """The issue's actuator: 40/(s (0.02 s + 1)) mm/V behind a 3 ms lag, friction and noise.

    10 s at 1 kHz for estimation and 10 s for validation, PRBS with a 20 ms hold.
    """
    d = tmp_path_factory.mktemp("dc")
    rng = np.random.default_rng(3)
    dt, n = 1e-3, 20_000
    t = np.arange(n) * dt
    u = np.repeat(rng.choice([-1.0, 1.0], n // 20), 20)
    den = np.polymul([0.02, 1.0, 0.0], [0.003, 1.0])
    Ad, Bd, Cd, Dd, _ = sig.cont2discrete(sig.tf2ss([40.0], den), dt, method="zoh")
    u_eff = np.where(np.abs(u) > 0.05, u - 0.05 * np.sign(u), 0.0)  # Coulomb friction
    y = sig.dlsim((Ad, Bd, Cd, Dd, dt), u_eff)[1].ravel() + 0.01 * rng.standard_normal(n)
    h = n // 2
    paths = {"est": d / "est.parquet", "val": d / "val.parquet", "dir": d}
    write_log(paths["est"], {"t": t[:h], "u": u[:h], "y": y[:h]}, units={"t": "s", "u": "V", "y": "mm"})
    write_log(paths["val"], {"t": t[h:] - t[h], "u": u[h:], "y": y[h:] - y[h]},
              units={"t": "s", "u": "V", "y": "mm"})
    rows = list(zip(range(h), u[:h], y[:h]))
    (d / "ms.csv").write_text("t [ms],u [V],y [mm]\n" + "".join(
        f"{k},{float(a)!r},{float(b)!r}\n" for k, a, b in rows))
    (d / "s.csv").write_text("t [s],u [V],y [mm]\n" + "".join(
        f"{k / 1000!r},{float(a)!r},{float(b)!r}\n" for k, a, b in rows))
    (d / "ms_semicolon.csv").write_text("t [ms];u [V];y [mm]\n" + "".join(
        f"{k};{float(a)!r};{float(b)!r}\n".replace(".", ",") for k, a, b in rows))
    paths.update(ms=d / "ms.csv", s=d / "s.csv", ms_semicolon=d / "ms_semicolon.csv")
    return paths


def _model_numbers(path):
    m = load(path)
    return m.A, m.B, m.C, m.D


def test_time_in_ms_gives_the_same_model_as_seconds(dc_motor, tmp_path):
    """The issue's `t [ms]` log: converted to seconds, recorded, and the model is identical."""
    ok("identify", dc_motor["s"], "-q", "-o", tmp_path / "s.yaml")
    r = ok("identify", dc_motor["ms"], "-q", "-o", tmp_path / "ms.yaml")
    assert "records no unit" not in r.output
    for a, b in zip(_model_numbers(tmp_path / "s.yaml"), _model_numbers(tmp_path / "ms.yaml")):
        np.testing.assert_array_equal(a, b)  # bit for bit: k / 1000 is what '0.001 k' reads as
    _, spec = load_spec(tmp_path / "ms.yaml")
    assert spec.identification["sample_time"] == pytest.approx(1e-3, rel=1e-12)
    assert spec.identification["estimation_log"]["time_unit"] == "ms"
    assert spec.provenance.conversions == [f"{dc_motor['ms']}: column 't' converted from ms to s "
                                           "(divided by 1000)"]
    _, s_spec = load_spec(tmp_path / "s.yaml")
    assert s_spec.provenance.conversions == []
    # a21 = 0 within its std for an integrating actuator, a22 ~ -1/0.02 s - lag: not -0.05
    m = load(tmp_path / "ms.yaml")
    assert -60 < m.A[1, 1] < -40


def test_semicolon_csv_with_decimal_comma(dc_motor, tmp_path):
    ok("identify", dc_motor["s"], "-q", "-o", tmp_path / "s.yaml")
    ok("identify", dc_motor["ms_semicolon"], "--decimal", ",", "-q", "-o", tmp_path / "sc.yaml")
    for a, b in zip(_model_numbers(tmp_path / "s.yaml"), _model_numbers(tmp_path / "sc.yaml")):
        np.testing.assert_array_equal(a, b)


def test_time_unit_flag_and_parquet_metadata(dc_motor, tmp_path):
    """`--time-unit ms` on a unitless log, and 'ms' in the Parquet metadata, both convert."""
    log = read_log(dc_motor["est"])
    t_ms = np.arange(log.n_rows, dtype=float)
    write_log(tmp_path / "nounit.parquet", {"t": t_ms, "u": log.column("u"), "y": log.column("y")},
              units={"u": "V", "y": "mm"})
    write_log(tmp_path / "meta.parquet", {"t": t_ms, "u": log.column("u"), "y": log.column("y")},
              units={"t": "ms", "u": "V", "y": "mm"})
    ok("identify", dc_motor["est"], "-q", "-o", tmp_path / "s.yaml")
    ok("identify", tmp_path / "nounit.parquet", "--time-unit", "ms", "-q", "-o", tmp_path / "f.yaml")
    ok("identify", tmp_path / "meta.parquet", "-q", "-o", tmp_path / "m.yaml")
    ref = _model_numbers(tmp_path / "s.yaml")
    for other in ("f.yaml", "m.yaml"):
        for a, b in zip(ref, _model_numbers(tmp_path / other)):
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


def test_unitless_time_with_a_large_step_warns(dc_motor, tmp_path):
    log = read_log(dc_motor["est"])
    p = tmp_path / "ms_nounit.parquet"
    write_log(p, {"t": np.arange(log.n_rows, dtype=float), "u": log.column("u"),
                  "y": log.column("y")}, units={"u": "V", "y": "mm"})
    r = invoke("identify", p, "-q", "-o", tmp_path / "m.yaml")
    lines = [x for x in r.output.splitlines() if "records no unit" in x]
    assert len(lines) == 1 and lines[0].startswith("warning: "), r.output
    assert "steps by 1; read as seconds" in lines[0] and "--time-unit ms" in lines[0]


def test_column_units_in_names_for_every_format(tmp_path):
    """`u [V]`/`y [mm]` columns mean u and y with units in Parquet, CSV and .mat alike."""
    t = np.arange(5) * 1e-3
    cols = {"t [s]": t, "u [V]": np.ones(5), "y [mm]": np.arange(5.0)}
    write_log(tmp_path / "a.parquet", cols)
    (tmp_path / "a.csv").write_text("t [s]\tu [V]\ty [mm]\n" + "".join(
        f"{float(a)!r}\t1.0\t{float(b)!r}\n" for a, b in zip(t, range(5))))
    scipy.io.savemat(tmp_path / "a.mat", {k: v[:, None] for k, v in cols.items()})
    for name in ("a.parquet", "a.csv", "a.mat"):
        log = read_log(tmp_path / name)
        assert log.units == {"t": "s", "u": "V", "y": "mm"}, name
        np.testing.assert_array_equal(log.column("y"), np.arange(5.0))
        np.testing.assert_array_equal(log.column("y [mm]"), np.arange(5.0))
    # The name's unit agrees with the metadata's: accepted.
    write_log(tmp_path / "b.parquet", cols, units={"y [mm]": "mm"})
    assert read_log(tmp_path / "b.parquet").unit("y") == "mm"


# ----------------------------------------------------------------- formats by extension

@pytest.fixture(scope="module")
def designs(tmp_path_factory):
    d = tmp_path_factory.mktemp("designs")
    ok("design", MODELS / "B_catI.yaml", "--config", CONFIGS / "table_II_B.yaml", "-o", d / "uie.yaml")
    ok("tune-pid", MODELS / "B_catI.yaml", "-o", d / "pid.yaml")
    return d


def test_csv_simulation_log_round_trips_and_feeds_nrte_and_report(designs, tmp_path):
    ctrl = designs / "uie.yaml"
    for plant, name in (("B_catI", "g1"), ("B_catII", "g2")):
        for ext in ("csv", "parquet"):
            ok("simulate", ctrl, "-p", MODELS / f"{plant}.yaml", "-r", "step", "--duration", "1",
               "--u-limits", "-10", "10", "-o", tmp_path / f"{name}.{ext}")
    text = (tmp_path / "g1.csv").read_text()
    assert not text.startswith("PAR1") and "\nt [s],r [mm],y [mm]," in text
    assert '# atbmw kind: "simulation"' in text
    a, b = read_log(tmp_path / "g1.csv"), read_log(tmp_path / "g1.parquet")
    assert a.units == b.units and set(a.columns) == set(b.columns)
    for k in b.columns:
        np.testing.assert_array_equal(a.columns[k], b.columns[k])  # bit for bit
    meta_b = {k: v for k, v in b.metadata.items() if k != "units"}
    assert a.metadata == meta_b
    r_csv = ok("nrte", tmp_path / "g1.csv", tmp_path / "g2.csv").output
    r_pq = ok("nrte", tmp_path / "g1.parquet", tmp_path / "g2.parquet").output
    assert r_csv == r_pq
    rep = ok("report", tmp_path / "g1.csv", tmp_path / "g2.csv", "-o", tmp_path / "rep").output
    assert "figures" in rep
    md = (tmp_path / "rep" / "report.md").read_text()
    # paired by the metadata of the CSV comment block: one NRTE row, Group 1 on Cat I
    assert md.count("| uie | step | B Cat I | B Cat II |") == 1


# ----------------------------------------------------------------- unstable loops

UNSTABLE_PID = "schema_version: 1\nkind: pid\nform: pi\ngains: {K_P: -1.0, K_I: 0.0, K_D: 0.0, N: 0.0}\n"


def test_allow_unstable_runs_and_warns(tmp_path):
    spec = tmp_path / "pid.yaml"
    spec.write_text(UNSTABLE_PID)
    out = tmp_path / "run.parquet"
    r = invoke("simulate", spec, "-p", MODELS / "B_catII.yaml", "-r", "step", "--duration", "1",
               "--allow-unstable", "-o", out)
    assert r.exit_code == 0 and out.exists(), r.output
    warns = [x for x in r.output.splitlines() if x.startswith("warning: ")]
    assert warns == ["warning: simulating an unstable loop: closed loop UNSTABLE: least stable pole "
                     "at s = 0.647 rad/s, |z| = 1.00065 at dt = 0.001 s"], r.output


def test_unstable_pole_matches_the_plant_algebra():
    """K_P = -1 on B Cat II: the continuous closed loop is A + B C, an independent eigenvalue."""
    from atbmw_tool.design.pid import PidController
    from atbmw_tool.simulation.stability import closed_loop_stability

    plant = load(MODELS / "B_catII.yaml")
    pid = PidController(K_P=-1.0, K_I=0.0, K_D=0.0, N=0.0, form="pi")
    cont = closed_loop_stability(pid, plant, mode="continuous")
    # u = -K_P y: A_cl = A - B K_P C (K_P = -1 -> A + B C)
    expected = np.linalg.eigvals(plant.A + plant.B @ plant.C).real.max()
    assert cont.worst.real == pytest.approx(expected, rel=1e-12)
    disc = closed_loop_stability(pid, plant, dt=1e-3)
    # the sampled loop (ZOH, 1 ms) moves the pole by O(dt)
    assert not disc.stable and disc.worst.real == pytest.approx(expected, rel=1e-3)


def test_api_simulate_warns_and_runs():
    from atbmw_tool.design.pid import PidController
    from atbmw_tool.simulation.engine import simulate

    plant = load(MODELS / "B_catII.yaml")
    pid = PidController(K_P=-1.0, K_I=0.0, K_D=0.0, N=0.0, form="pi")
    t = np.arange(0, 1, 1e-3)
    with pytest.warns(AtbmwWarning, match=r"unstable loop: closed loop UNSTABLE: least stable pole"):
        res = simulate(pid, plant, t, np.ones_like(t))
    assert np.all(np.isfinite(res.y)) and abs(res.y[-1]) > abs(res.y[100])


def test_stable_api_simulate_does_not_warn(designs):
    from atbmw_tool.simulation.engine import simulate

    t = np.arange(0, 0.5, 1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", AtbmwWarning)
        simulate(load(designs / "uie.yaml"), load(MODELS / "B_catII.yaml"), t, np.ones_like(t))


def test_batch_reports_its_unstable_member(designs):
    from atbmw_tool.simulation.engine import simulate_batch

    good = load(MODELS / "B_catII.yaml")
    bad = good.replace(A=good.A + np.array([[0.0, 0.0], [5000.0, 0.0]]))
    t = np.arange(0, 1.0, 1e-3)
    res = simulate_batch(load(designs / "uie.yaml"), [good, bad], t, np.ones_like(t))
    assert list(res.stable) == [True, False]
    assert np.isfinite(res.rms_error[0])


def test_nonlinear_run_leaving_the_state_bound_names_the_time():
    from atbmw_tool.simulation.stability import STATE_BOUND, check_state_bound

    t = np.arange(6) * 1e-3
    x = np.zeros((6, 4))
    x[4:, 2] = 2 * STATE_BOUND
    with pytest.raises(SimulationFailure, match=r"plant state p_a left \|x\| <= 1e\+09 at t = 0\.004 s"):
        check_state_bound(t, x, names=("x", "v", "p_a", "p_b"))
    x[3, 1] = np.nan
    with pytest.raises(SimulationFailure, match=r"state v .* at t = 0\.003 s"):
        check_state_bound(t, x, names=("x", "v", "p_a", "p_b"))


# ----------------------------------------------------------------- dt of the controller

def test_controller_spec_records_dt(tmp_path):
    ok("design", MODELS / "B_catI.yaml", "--dt", "0.002", "-o", tmp_path / "c.yaml")
    ok("design", MODELS / "B_catI.yaml", "--kind", "pid", "--dt", "0.0005", "-o", tmp_path / "p.yaml")
    ok("tune-pid", MODELS / "B_catI.yaml", "--dt", "0.004", "-o", tmp_path / "q.yaml")
    assert load(tmp_path / "c.yaml").dt == 0.002
    assert load(tmp_path / "p.yaml").dt == 0.0005
    assert load(tmp_path / "q.yaml").dt == 0.004
    # an old spec without dt reads as 0.001 s
    old = tmp_path / "old.yaml"
    old.write_text(re.sub(r"\ndt: [^\n]+\n", "\n", (tmp_path / "c.yaml").read_text(), count=1))
    assert "\ndt:" not in old.read_text()
    assert load(old).dt == 0.001
    # simulate runs at the spec's dt by default
    ok("simulate", tmp_path / "c.yaml", "-p", MODELS / "B_catII.yaml", "-r", "step", "--duration",
       "1", "-o", tmp_path / "run.parquet")
    log = read_log(tmp_path / "run.parquet")
    assert log.metadata["options"]["dt"] == 0.002 and log.n_rows == 501


def test_dataclasses_have_dt():
    from atbmw_tool.design.controller import UieLqgController
    from atbmw_tool.design.pid import PidController

    assert PidController(K_P=1.0, K_I=0.0, K_D=0.0, N=0.0).dt == 0.001
    assert UieLqgController.__dataclass_fields__["dt"].default == 0.001


# ----------------------------------------------------------------- check

@pytest.mark.parametrize("act", ACTUATORS)
def test_table_II_uie_lqg_designs_pass_check_on_cat_II(tmp_path, act):
    ctrl = tmp_path / "c.yaml"
    ok("design", MODELS / f"{act}_catI.yaml", "--config", CONFIGS / f"table_II_{act}.yaml", "-o", ctrl)
    r = invoke("check", ctrl, "--plant", MODELS / f"{act}_catII.yaml")
    assert r.exit_code == 0, r.output
    for gate in ("phase margin", "gain margin", "sensitivity peak Ms", "delay margin"):
        assert re.search(rf"^{gate}: .*: ok$", r.output, re.M), r.output


def test_B_lower_gain_margin_is_minus_43_dB(designs):
    """The issue's figure: B's Table II design on Cat II may lose 43 dB of loop gain."""
    from atbmw_tool.design.loop_check import check_loop, two_sided_gain_margins

    res = check_loop(load(designs / "uie.yaml"), load(MODELS / "B_catII.yaml"))
    up, down = two_sided_gain_margins(res.continuous)  # the continuous loop's figure
    assert up == np.inf and down == pytest.approx(-43.36, abs=0.01)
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
        assert 20 * np.log10(1 / mag) == pytest.approx(down, abs=1e-6)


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


def test_m_of_an_integrating_plant_is_stable_after_cancellation():
    """Plant = model behind a 3 ms lag and a Pade delay: M = lag * Pade - 1 is stable."""
    from atbmw_tool.design.robustness import mismatch_poles
    from atbmw_tool.models import StateSpaceModel

    import control

    nominal = _integrating()
    lag = control.tf([1.0], [0.003, 1.0]) * control.tf(*control.pade(0.002, 2))
    P = control.ss(control.ss2tf(nominal.to_control()) * lag)
    plant = StateSpaceModel(A=P.A, B=P.B, C=P.C)
    poles = mismatch_poles(nominal, plant)
    expected = np.concatenate([np.roots([0.003, 1.0]), np.roots(control.pade(0.002, 2)[1])])
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(expected), rtol=1e-6)
    assert np.all(poles.real < 0)


def test_check_certifies_with_a16_on_an_integrating_plant(tmp_path):
    """Stable M(s): (A.16) is a valid certificate, and its violation fails the check."""
    from atbmw_tool.design import design_uie_lqg
    from atbmw_tool.design.loop_check import check_loop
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


# ----------------------------------------------------------------- identify hints

def test_identify_hints_on_a_non_integrating_fit(dc_motor, tmp_path):
    r = invoke("identify", dc_motor["est"], "--validation", dc_motor["val"], "--fix", "a21=-1.44",
               "-q", "-o", tmp_path / "m.yaml")
    assert r.exit_code == 0, r.output
    hints = [x for x in r.output.splitlines() if x.startswith("warning: hint: ")]
    assert len(hints) == 1, r.output
    assert "looks integrating" in hints[0] and "none within 0.01 rad/s of 0" in hints[0]
    for option in ("--fix a21=0", "--focus simulation", "--structure free --order 3"):
        assert option in hints[0]
    r = invoke("identify", dc_motor["est"], "--validation", dc_motor["val"], "-q",
               "-o", tmp_path / "good.yaml")
    assert r.exit_code == 0 and "hint:" not in r.output, r.output


def test_validation_gap_hint():
    from atbmw_tool.identification.hints import FIT_GAP, identification_hints

    t = np.arange(1000) * 1e-3
    u = np.sin(40 * t)
    fit = {"estimation": {"simulation": 87.0}, "validation": {"simulation": -44.0}}
    hints = identification_hints(t, u, u, np.array([-3.0]), fit)
    assert len(hints) == 1 and "validation fit (-44.0 %) is far below the estimation fit (87.0 %)" in hints[0]
    fit["validation"]["simulation"] = 87.0 - FIT_GAP + 0.1
    assert identification_hints(t, u, u, np.array([-3.0]), fit) == []


# ----------------------------------------------------------------- help texts

def _commands(group, prefix=()):
    import click

    for name, cmd in sorted(group.commands.items()):
        if isinstance(cmd, click.Group):
            yield from _commands(cmd, prefix + (name,))
        else:
            yield prefix + (name,), cmd


def test_help_shows_every_unit_in_brackets():
    import typer

    root = typer.main.get_command(app)
    n_units = 0
    for path, cmd in _commands(root):
        r = runner.invoke(app, [*path, "--help"], terminal_width=200)
        assert r.exit_code == 0, r.output
        text = " ".join(r.output.split())
        for param in cmd.params:
            for unit in re.findall(r"\[[^\[\]]+\]", getattr(param, "help", None) or ""):
                n_units += 1
                assert unit in text, f"{' '.join(path)} --help lost {unit}:\n{r.output}"
    assert n_units >= 12


# ----------------------------------------------------------------- did you mean

def test_did_you_mean_in_nested_blocks(tmp_path):
    cfg = (CONFIGS / "table_II_B.yaml").read_text()
    assert "\n  tau:" in cfg or "tau:" in cfg
    bad = tmp_path / "cfg.yaml"
    bad.write_text(cfg.replace("tau:", "tua:", 1))
    r = invoke("design", MODELS / "B_catI.yaml", "--config", bad, "-o", tmp_path / "c.yaml")
    assert r.exit_code == 1
    assert re.search(r"uie\.tua: unknown key \(did you mean `tau`\?\)", r.output), r.output
    bad.write_text(cfg.replace("kalman:", "kalmann:", 1))
    r = invoke("design", MODELS / "B_catI.yaml", "--config", bad, "-o", tmp_path / "c.yaml")
    assert "kalmann: unknown key (did you mean `kalman`?)" in r.output
    assert not (tmp_path / "c.yaml").exists()


def test_report_reads_a_run_logged_in_ms(designs, tmp_path):
    from atbmw_tool.reports.runs import load_run

    ok("simulate", designs / "uie.yaml", "-p", MODELS / "B_catII.yaml", "-r", "step", "--duration",
       "1", "-o", tmp_path / "s.parquet")
    log = read_log(tmp_path / "s.parquet")
    cols = dict(log.columns)
    cols["t"] = np.arange(log.n_rows, dtype=float)  # integer milliseconds
    units = {**log.units, "t": "ms"}
    write_log(tmp_path / "ms.csv", cols, units=units,
              metadata={k: v for k, v in log.metadata.items() if k != "units"})
    run = load_run(tmp_path / "ms.csv")
    assert run.units["t"] == "s"
    np.testing.assert_allclose(run.t, log.column("t"), rtol=0, atol=1e-12)  # k/1000 vs k*0.001
