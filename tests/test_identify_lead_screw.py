"""The lead screw's logs from the command line: the dead time, the extra lag and friction found
together, the residual test that tells a model that misses them, honest σ and the refusals.

Truth (:class:`atbmw_tool.identification.synthetic_actuator.LeadScrew`, its own RK4 at 10 kHz,
checked against python-control in ``test_synthetic_actuator.py``): 40 mm/V/s, poles at 50 and
150 rad/s, a 3 ms input delay, 0.25 V of smooth Coulomb friction at the input
(``v_s = 0.5 mm/s``, the fit's law), 5 µm quantization and 0.02 mm of white noise. The limits
are the acceptance's: the Cramér-Rao σ are far smaller (0.02 % on the gain), so they bound bias.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from atbmw_tool import load
from atbmw_tool.workflows.datasets import generate_lead_screw_datasets

from .conftest import EMPS_DIR, invoke


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    out = tmp_path_factory.mktemp("lead_screw")
    generate_lead_screw_datasets(out, seed=0)
    return out / "lead_screw_prbs.parquet", out / "lead_screw_chirp.parquet"


@pytest.fixture(scope="module")
def logs_past_the_drive(tmp_path_factory):
    """The same actuator with its friction where a screw's acts: past the drive's lag."""
    from atbmw_tool.identification.synthetic_actuator import LeadScrew

    out = tmp_path_factory.mktemp("lead_screw_plant")
    generate_lead_screw_datasets(out, seed=0, truth=LeadScrew(friction_at="plant"))
    return out / "lead_screw_prbs.parquet", out / "lead_screw_chirp.parquet"


def _gain_and_poles(model):
    """The rate gain ``K`` of ``K / (s (s/p1 + 1) (s/p2 + 1))`` and the poles p1 < p2 (rad/s)
    of a model with no zeros: its pole nearest 0 is the integrator (a free fit leaves it a
    hair off 0)."""
    from atbmw_tool.identification.structures import transfer_coefficients

    num, den = transfer_coefficients(model.A, model.B, model.C)
    roots = np.roots(den)
    p1, p2 = np.sort(-np.delete(roots, np.argmin(np.abs(roots))).real)
    return float(num[-1] / (p1 * p2)), p1, p2


@pytest.mark.slow
@pytest.mark.parametrize("structure, where", [
    (["--structure", "lag"], "input"), (["--structure", "free", "--order", "3"], "input"),
    (["--structure", "lag"], "plant")])
def test_delay_lag_and_friction_found_together(logs, logs_past_the_drive, tmp_path, structure,
                                               where):
    prbs, chirp = logs if where == "input" else logs_past_the_drive
    out = tmp_path / "screw.yaml"
    r = invoke("identify", prbs, "--validation", chirp, *structure, "--delay", "auto",
               "--friction", "coulomb", "--plot", tmp_path / "plots", "-o", out)
    assert r.exit_code == 0, r.output
    assert {p.name for p in (tmp_path / "plots").iterdir()} == {"fit.png", "residuals.png"}
    m = load(out)
    gain, slow, fast = _gain_and_poles(m)
    block = yaml.safe_load(out.read_text())["identification"]
    print(f"{structure}: gain {gain:.4f}, poles {slow:.3f} {fast:.3f}, delay "
          f"{m.delay * 1e3:.4f} ms, Coulomb {m.friction.coulomb:.5f}")
    assert gain == pytest.approx(40.0, rel=0.03)
    assert slow == pytest.approx(50.0, rel=0.10)
    assert fast == pytest.approx(150.0, rel=0.30)
    assert abs(m.delay - 0.003) < 1e-3
    assert m.friction.coulomb == pytest.approx(0.25, rel=0.10)
    assert block["residual_tests"]["autocorrelation"]["passed"]
    assert block["residual_tests"]["cross_correlation"]["passed"]
    assert block["std_trusted"] and block["delay"]["estimated"]
    assert block["validation_residual_tests"]["autocorrelation"]["max"] < 1
    assert "residual tests pass" in r.output
    assert m.friction.drive_state == (None if where == "input" else 2)  # the data chose it


def test_order_two_without_the_delay_fails_the_residual_test_and_says_so(logs, tmp_path):
    prbs, _ = logs
    out = tmp_path / "c2.yaml"
    r = invoke("identify", prbs, "--fix", "a21=0", "--fix", "b1=0", "-o", out)
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.output.splitlines() if "residual tests" in ln]
    assert len(lines) == 1 and "residual tests FAIL" in lines[0]
    assert "--delay auto" in lines[0]
    block = yaml.safe_load(out.read_text())["identification"]
    assert block["std_trusted"] is False and "not trustworthy" in block["std_note"]

    # a design that samples its covariance is refused, and says why, in one line
    ctrl = tmp_path / "c.yaml"
    r = invoke("design", out, "--bandwidth", "12", "--robust-to", "identified", "-o", ctrl)
    assert r.exit_code == 1 and not ctrl.exists()
    err = [ln for ln in r.output.splitlines() if ln.startswith("error")]
    assert len(err) == 1 and "residual tests failed" in err[0] and "--force" in err[0]


def test_force_without_robust_to_identified_is_refused(logs, tmp_path):
    model = tmp_path / "m.yaml"
    model.write_text("kind: state_space\nA: [[0, 1], [0, -50]]\nB: [[0], [2000]]\nC: [[1, 0]]\n"
                     "input: {name: u, unit: V}\noutput: {name: y, unit: mm}\n")
    r = invoke("design", model, "--bandwidth", "12", "--force", "-o", tmp_path / "c.yaml")
    assert r.exit_code == 1 and "--force applies to --robust-to identified" in r.output


@pytest.mark.parametrize("delay, match", [
    ("-1", r"delay must be 'auto' or a number of seconds >= 0"),
    ("5", r"longer than a tenth of the record"),
    ("3.9", r"the fit at the held delay of 3.9 s simulates at -?[0-9.]+ % \(below the mean"),
])
def test_bad_delays_are_refused_in_one_line_with_nothing_written(logs, tmp_path, delay, match):
    prbs, _ = logs
    out = tmp_path / "bad.yaml"
    r = invoke("identify", prbs, "--structure", "lag", "--delay", delay, "-o", out)
    assert r.exit_code == 1, r.output
    err = [ln for ln in r.output.splitlines() if ln.startswith("error")]
    assert len(err) == 1, r.output
    import re

    assert re.search(match, err[0]), err[0]
    assert not out.exists()


@pytest.mark.slow
def test_the_reported_intervals_cover_the_truth_under_coloured_noise():
    """20 noise seeds of a correctly structured case (the companion form with friction, the
    fit's own model class) with AR(1) noise, rho = 0.9: the 95 % intervals of the gain and of
    the Coulomb level cover the truth in >= 17 of 20 runs; the white-residual σ do not."""
    import warnings

    import atbmw_tool as at
    from atbmw_tool.friction import Friction
    from atbmw_tool.identification import prbs
    from atbmw_tool.identification.friction_fit import (FrictionFitOptions, identify_friction,
                                                        simulate_record)

    t = np.arange(5000) * 1e-3
    screw = at.StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [2000]], C=[[1, 0]]).replace(
        friction=Friction(coulomb=0.25, smoothing=0.5))
    covered = {"gain": 0, "coulomb": 0, "coulomb (white σ)": 0}
    for seed in range(20):
        noise_seed, input_seed = np.random.SeedSequence(seed).spawn(2)
        u = prbs(t.size, 1e-3, seed=int(input_seed.generate_state(1)[0]))
        y, _ = simulate_record(screw, t, u)
        w = np.random.default_rng(noise_seed).standard_normal(t.size)
        v = np.empty(t.size)
        v[0] = w[0]
        for k in range(1, t.size):  # stationary AR(1) of unit variance
            v[k] = 0.9 * v[k - 1] + np.sqrt(1 - 0.81) * w[k]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = identify_friction(t, u, y + 0.02 * v,
                                  options=FrictionFitOptions(fix={"a21": 0.0, "b1": 0.0}))
        names = list(r.free_names)
        a22, b2 = r.parameters["a22"], r.parameters["b2"]
        grad = np.zeros(len(names))
        grad[names.index("a22")], grad[names.index("b2")] = b2 / a22 ** 2, -1.0 / a22
        gain, s_gain = -b2 / a22, float(np.sqrt(grad @ r.covariance @ grad))
        covered["gain"] += abs(gain - 40.0) <= 1.96 * s_gain
        fc = r.term_value("coulomb")
        covered["coulomb"] += abs(fc - 0.25) <= 1.96 * r.std["coulomb"]
        covered["coulomb (white σ)"] += abs(fc - 0.25) <= 1.96 * r.std_white["coulomb"]
    print("covered of 20:", covered)
    assert covered["gain"] >= 17 and covered["coulomb"] >= 17
    assert covered["coulomb (white σ)"] < covered["coulomb"]


@pytest.mark.slow
@pytest.mark.skipif(not (EMPS_DIR / "DATA_EMPS.mat").exists(),
                    reason=f"EMPS data not found at {EMPS_DIR} (set ATBMW_EMPS)")
def test_emps_with_an_estimated_delay_keeps_its_physical_parameters(tmp_path):
    from .test_friction_identify import LOOP, PUBLISHED

    out = tmp_path / "emps.yaml"
    r = invoke("identify", EMPS_DIR / "DATA_EMPS.mat", "--input", "vir", "--y", "qm",
               "--input-unit", "V", "--output-unit", "m", "--fix", "a21=0", "--fix", "b1=0",
               "--friction", "coulomb,viscous,offset", "--loop", LOOP, "--reference", "qg",
               "--physical", "gtau=35.15", "--delay", "auto", "-o", out)
    assert r.exit_code == 0, r.output
    spec = yaml.safe_load(out.read_text())
    ph = spec["physical"]
    print("EMPS with --delay auto:", spec["identification"]["delay"], ph)
    assert spec["identification"]["delay"]["value"] < 2e-3
    for key in ("Fv", "Fc", "offset"):
        assert abs(ph[key] - PUBLISHED[key]) < 0.10 * abs(PUBLISHED[key]), (key, ph[key])
    assert abs(ph["M"] - PUBLISHED["M"]) < 0.15 * PUBLISHED["M"]


def test_a_held_delay_whose_fit_does_not_converge_is_refused():
    """The workflow's refusal of a fit at a held delay that ended without converging (a
    least-squares status 0), before anything is written; a converged one passes."""
    from dataclasses import replace

    from atbmw_tool.errors import IdentificationError
    from atbmw_tool.identification.synthetic_actuator import LeadScrew, lead_screw_record
    from atbmw_tool.identification.pem import identify
    from atbmw_tool.options import IdentifyOptions
    from atbmw_tool.workflows.identify import check_held_delay

    rec = lead_screw_record(LeadScrew(coulomb=0.0), "prbs", duration=2.0, seed=1)
    res = identify(rec.t, rec.u, rec.y, IdentifyOptions(structure="lag", delay=0.003, n_starts=1))
    assert res.success
    check_held_delay(res, 0.003, "log.parquet")  # converged and above the mean: kept
    stalled = replace(res, success=False, status=0, message="max_nfev reached")
    with pytest.raises(IdentificationError, match=r"held delay of 0.003 s did not converge"):
        check_held_delay(stalled, 0.003, "log.parquet")
    check_held_delay(stalled, "auto", "log.parquet")  # an estimated delay: the usual path
