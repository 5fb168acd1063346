"""The lead-screw actuator's synthetic logs, against independent references.

References: python-control's exact ZOH discretization of the frictionless plant with its
dead time as ``z^-3``; the quasi-static velocity of the friction-loaded plant (the root of
``v = K (u - F_c tanh(v / v_s))``, scipy's brentq); scipy's chirp; sample statistics of the
noise; and the logs the CLI writes, read back with the package's reader.
"""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest
import scipy.optimize
import scipy.signal
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.errors import DataError
from atbmw_tool.identification.synthetic_actuator import (LeadScrew, lead_screw_record,
                                                          lead_screw_response)
from atbmw_tool.io.logs import read_log

DT = 1e-3
LINEAR = LeadScrew(coulomb=0.0, quantization=0.0, noise_std=0.0)
runner = CliRunner()


def exact_sampled_response(u, dt=DT):
    """python-control: c2d('zoh') of 40 150 / (s (0.02 s + 1) (s + 150)) times z^-3."""
    s = control.tf("s")
    plant = 40.0 * 150.0 / (s * (0.02 * s + 1.0) * (s + 150.0))
    sampled = control.c2d(plant, dt, "zoh") * control.tf([1.0], [1.0, 0.0, 0.0, 0.0], dt)
    t = np.arange(u.size) * dt
    return control.forced_response(sampled, T=t, U=u).outputs


def quasi_static_velocity(u, truth=LeadScrew()):
    """The steady stroke velocity [mm/s] at a constant input u [V] with Coulomb friction."""
    K, c, vs = truth.gain, truth.coulomb, truth.smoothing
    f = lambda v: v - K * (u - c * np.tanh(v / vs))  # noqa: E731
    return scipy.optimize.brentq(f, -K * (abs(u) + c) - 1.0, K * (abs(u) + c) + 1.0, xtol=1e-14)


# ----------------------------------------------------------------- (a) the linear truth

@pytest.mark.parametrize("excitation", ["prbs", "chirp"])
def test_frictionless_noiseless_record_is_the_exact_zoh_response(excitation):
    rec = lead_screw_record(LINEAR, excitation, duration=40.0, seed=4)
    ref = exact_sampled_response(np.asarray(rec.u))
    span = np.ptp(ref)
    assert span > 10.0  # the record moves the stroke by tens of mm
    assert np.max(np.abs(rec.y_clean - ref)) < 1e-6 * span
    np.testing.assert_array_equal(rec.y, rec.y_clean)  # no noise, no quantization
    assert rec.y_clean[0] == 0.0 and np.all(rec.y_clean[:4] == 0.0)  # 3 ms dead time, from rest


def test_the_delay_is_thirty_substeps_of_the_held_input():
    u = np.zeros(200)
    u[50] = 1.0  # a 1 ms pulse at 50 ms
    x = lead_screw_response(LINEAR, u)
    assert np.all(x[:54] == 0.0)  # the pulse reaches the drive at 53 ms; x moves after 54 ms
    assert x[55] > 0
    np.testing.assert_allclose(x, exact_sampled_response(u), atol=1e-9 * np.ptp(x), rtol=0)


def test_a_delay_off_the_substep_grid_is_refused():
    with pytest.raises(DataError, match="whole number of sub-steps"):
        lead_screw_response(LeadScrew(delay=3.05e-3), np.ones(10))


@pytest.mark.parametrize("field, value", [("gain", 0.0), ("pole", -1.0), ("smoothing", 0.0),
                                          ("noise_std", -0.1), ("noise_ar", 1.0),
                                          ("delay", float("nan"))])
def test_a_bad_truth_is_refused_in_one_line(field, value):
    with pytest.raises(DataError) as err:
        LeadScrew(**{field: value})
    assert err.value.field == field and "\n" not in err.value.one_line()


# ----------------------------------------------------------------- (b) the friction

def test_a_slow_ramp_below_the_coulomb_level_barely_moves_the_stroke():
    T = 4.0
    t = np.arange(int(round(T / DT)) + 1) * DT
    u = 0.2 * t / T  # 0 -> 0.2 V, below the 0.25 V Coulomb level
    truth = LeadScrew(quantization=0.0, noise_std=0.0)
    x = lead_screw_response(truth, u)
    frictionless = truth.gain * 0.5 * 0.2 * T  # 16 mm: K times the integral of u
    # without friction, the ramp response of K H(s) / s (H(0) = 1) once the transient has
    # gone: K a (T^2 / 2 - m1 T + m2 / 2), m1 and m2 the moments of H's impulse response
    # (dead time + hold's dt/2 + two exponential lags)
    tau1, tau2 = 1 / truth.pole, 1 / truth.drive_pole
    m1 = truth.delay + DT / 2 + tau1 + tau2
    m2 = tau1 ** 2 + tau2 ** 2 + DT ** 2 / 12 + m1 ** 2
    ramp = truth.gain * (0.2 / T) * (T ** 2 / 2 - m1 * T + m2 / 2)
    np.testing.assert_allclose(lead_screw_response(LINEAR, u)[-1], ramp, rtol=1e-5)
    assert 0.0 < x[-1] < 0.1 * frictionless
    # quasi-static: the stroke is the integral of the friction-loaded steady velocity
    v_qs = np.array([quasi_static_velocity(ui) for ui in u])
    stroke = scipy.integrate.trapezoid(v_qs, t)
    np.testing.assert_allclose(x[-1], stroke, rtol=0.03)
    v_end = (x[-1] - x[-11]) / (10 * DT)
    np.testing.assert_allclose(v_end, quasi_static_velocity(0.2), rtol=0.03)
    # friction opposes the motion either way: the negative ramp is the mirror image
    np.testing.assert_allclose(lead_screw_response(truth, -u), -x, rtol=0, atol=1e-12)


def test_well_above_the_coulomb_level_friction_removes_its_level():
    u = np.ones(1501)  # 1 V for 1.5 s: v >> smoothing, so tanh = 1
    truth = LeadScrew(quantization=0.0, noise_std=0.0)
    x = lead_screw_response(truth, u)
    v = np.diff(x[-101:]) / DT
    np.testing.assert_allclose(v, truth.gain * (1.0 - truth.coulomb), rtol=1e-9)  # 30 mm/s


# ----------------------------------------------------------------- (c) the measurement

def test_quantization_and_white_noise_on_a_zero_input_record():
    n = 40001
    rec = lead_screw_record(LeadScrew(), np.zeros(n), seed=11)
    assert np.all(rec.y_clean == 0.0)  # at rest, friction does not move it
    steps = np.asarray(rec.y) / 0.005
    assert np.max(np.abs(steps - np.rint(steps))) < 1e-9
    assert np.unique(rec.y).size > 10
    np.testing.assert_allclose(np.std(rec.y), 0.02, rtol=0.05)
    y = rec.y - rec.y.mean()
    assert abs(np.dot(y[1:], y[:-1]) / np.dot(y, y)) < 0.03


def test_quantization_holds_on_a_moving_record():
    rec = lead_screw_record(LeadScrew(), "prbs", seed=2)
    steps = np.asarray(rec.y) / 0.005
    assert np.max(np.abs(steps - np.rint(steps))) < 1e-9
    np.testing.assert_allclose(np.std(rec.y - rec.y_clean), 0.02, rtol=0.05)


def test_ar1_noise_has_its_lag_one_autocorrelation_and_marginal_std():
    rec = lead_screw_record(LeadScrew(noise_ar=0.8), np.zeros(40001), seed=5)
    y = rec.y - rec.y.mean()
    r1 = np.dot(y[1:], y[:-1]) / np.dot(y, y)
    assert abs(r1 - 0.8) < 0.03, r1
    np.testing.assert_allclose(np.std(rec.y), 0.02, rtol=0.05)


# ----------------------------------------------------------------- (d) seeds and excitations

def test_a_seed_reproduces_its_record_and_another_seed_differs():
    a, b = (lead_screw_record(LeadScrew(), "prbs", duration=5.0, seed=7) for _ in range(2))
    c = lead_screw_record(LeadScrew(), "prbs", duration=5.0, seed=8)
    for f in ("t", "u", "y", "y_clean"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert not np.array_equal(a.u, c.u) and not np.array_equal(a.y, c.y)
    d, e = (lead_screw_record(LeadScrew(), "chirp", duration=5.0, seed=s) for s in (7, 8))
    np.testing.assert_array_equal(d.u, e.u)  # the chirp is deterministic, its noise is not
    assert not np.array_equal(d.y, e.y)
    # the excitation stream is separate: noise settings do not change the input
    quiet = lead_screw_record(LINEAR, "prbs", duration=5.0, seed=7)
    np.testing.assert_array_equal(quiet.u, a.u)
    with pytest.raises(DataError, match="non-negative"):
        lead_screw_record(LeadScrew(), "prbs", seed=-1)


def test_prbs_levels_and_uniform_holds():
    u = np.asarray(lead_screw_record(LINEAR, "prbs", duration=40.0, seed=3).u)
    assert set(np.unique(u)) == {-1.5, 1.5}
    edges = np.flatnonzero(np.diff(u)) + 1
    holds = np.diff(np.concatenate([[0], edges]))  # every complete hold, in samples
    assert holds.min() >= 20 and holds.max() <= 100
    assert abs(holds.mean() - 60.0) < 4.0  # uniform on 20..100: mean 60, sd 23 / sqrt(~660)
    assert np.all(np.diff(np.sign(u[np.concatenate([[0], edges])])) != 0)  # alternating


def test_chirp_is_scipys_logarithmic_sweep():
    rec = lead_screw_record(LINEAR, "chirp", duration=40.0)
    t = np.arange(40001) * DT
    ref = 1.5 * scipy.signal.chirp(t, f0=0.2, t1=40.0, f1=40.0, method="logarithmic", phi=-90)
    np.testing.assert_allclose(rec.u, ref, atol=1e-12)
    assert rec.u[0] == pytest.approx(0.0, abs=1e-12)


# ----------------------------------------------------------------- (e) the command

def test_the_command_writes_both_logs_with_units_truth_and_seed(tmp_path):
    out = tmp_path / "logs"
    r = runner.invoke(app, ["datasets", "lead-screw", "-o", str(out), "--seed", "3",
                            "--duration", "2"])
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in out.iterdir()) == ["lead_screw_chirp.parquet",
                                                     "lead_screw_prbs.parquet"]
    for kind in ("prbs", "chirp"):
        log = read_log(out / f"lead_screw_{kind}.parquet")
        assert log.units == {"t": "s", "u": "V", "y": "mm", "y_clean": "mm"}
        t = log.column("t")
        assert t.size == 2001 and np.allclose(np.diff(t), 1e-3)
        assert log.metadata["seed"] == 3 and log.metadata["excitation"] == kind
        assert log.metadata["truth"] == dataclasses.asdict(LeadScrew())
        assert log.metadata["truth"]["delay"] == 0.003 and log.metadata["truth"]["noise_ar"] == 0.0
        steps = log.column("y") / 0.005
        assert np.max(np.abs(steps - np.rint(steps))) < 1e-9
        assert 0.01 < np.std(log.column("y") - log.column("y_clean")) < 0.03
        assert np.max(np.abs(log.column("u"))) == pytest.approx(1.5, rel=1e-5)


@pytest.mark.parametrize("args, match", [(["--seed", "-1"], r"error: --seed: must be a non-negative"),
                                         (["--duration", "0"], r"error: --duration: must be a positive"),
                                         (["--duration", "nan"], r"error: --duration: must be a positive")])
def test_a_bad_option_is_refused_in_one_line_and_writes_nothing(tmp_path, args, match):
    out = tmp_path / "logs"
    r = runner.invoke(app, ["datasets", "lead-screw", "-o", str(out), *args])
    assert r.exit_code == 1, r.output
    assert "Traceback" not in r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and __import__("re").match(match, lines[0]), r.output
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_an_output_that_is_a_file_is_refused_and_kept(tmp_path):
    out = tmp_path / "logs"
    out.write_bytes(b"keep")
    r = runner.invoke(app, ["datasets", "lead-screw", "-o", str(out)])
    assert r.exit_code == 1
    assert r.output.strip().splitlines() == [f"error: {out}: the dataset path exists and is not a "
                                             "directory (give a directory)"]
    assert out.read_bytes() == b"keep"
