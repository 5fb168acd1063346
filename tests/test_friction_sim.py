"""Friction at the input channel: the law, its spec, and the compiled plant against
independent integrators (scipy's DOP853, a closed-form steady creep, the batch kernel).

The pure-Python oracle of the same integrator (NUMBA_DISABLE_JIT=1) runs the 10 s friction
case of ``tests/kernel_cases.py`` (``test_kernel.py`` compares it to 1e-12, stricter than
the 1e-10 asked of it).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool.cli.app import app
from atbmw_tool.errors import DesignError, SpecError
from atbmw_tool.friction import RK4_STEP_LIMIT, Friction, friction_substeps
from atbmw_tool.lti.systems import LTISystem

LINEAR = at.StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [2000]], C=[[1, 0]])  # 40/(s(0.02s+1))
LAW = Friction(coulomb=0.25, viscous=0.001, offset=0.02, smoothing=0.5, static=0.3,
               stribeck_velocity=2.0)

LEAD_SCREW_SPEC = """schema_version: 1
kind: state_space
name: lead_screw
A: [[0.0, 1.0], [0.0, -50.0]]
B: [[0.0], [2000.0]]
C: [[1.0, 0.0]]
input: {name: u, unit: V}
output: {name: y, unit: mm}
"""


class OpenLoop:
    """``u = r``: a controller without states or feedback, so the plant runs open loop."""

    dt = 1e-3

    def as_lti(self, dt):
        return LTISystem(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)),
                         np.array([[1.0, 0.0]]), dt, ("r", "y"), ("u",), ())


def open_loop(plant, u):
    t = np.arange(u.size) * 1e-3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the open loop of an integrator is not asymptotically stable
        return at.simulate(OpenLoop(), plant, t, u)


def test_law_values_and_slope():
    v = np.array([-50.0, -1.0, 0.0, 1.0, 50.0])
    F = LAW.force(v)
    g = 0.25 + 0.05 * np.exp(-(v / 2.0) ** 2)
    np.testing.assert_allclose(F, g * np.tanh(v / 0.5) + 0.001 * v + 0.02, rtol=1e-15)
    # the slope bound holds on a fine grid
    grid = np.linspace(-20, 20, 400001)
    assert np.max(np.abs(np.gradient(LAW.force(grid), grid))) <= LAW.max_slope()


def test_substep_rule_is_the_closed_form_eigenvalue():
    """lambda = -(1 + K F_c / v_s) / tau for K / (s (tau s + 1)) with Coulomb friction alone."""
    K, tau = 40.0, 0.02
    for Fc, vs in ((0.25, 0.5), (0.25, 0.05), (1.0, 0.01)):
        lam = (1 + K * Fc / vs) / tau
        want = max(1, int(np.ceil(1e-3 * lam / RK4_STEP_LIMIT)))
        got = friction_substeps(LINEAR.A, LINEAR.B, LINEAR.C, Friction(coulomb=Fc, smoothing=vs), 1e-3)
        assert got == want, (Fc, vs)


def test_kernel_agrees_with_dop853():
    """3 s of a 50 ms PRBS, open loop, against solve_ivp (DOP853, rtol 1e-10) segment by
    segment: the largest position error is below 1e-6 of the position range.

    The friction's fastest eigenvalue, about (1 + K F_s / v_s) / tau = 1250 1/s, leaves an
    explicit 8th-order method stable at the steps rtol 1e-10 asks for: DOP853 and Radau (with
    the law's Jacobian) agree to 7e-12 of the range here, and DOP853 costs 0.8 CPU-s against
    Radau's 15."""
    from scipy.integrate import solve_ivp

    from atbmw_tool.identification import prbs

    plant = LINEAR.replace(friction=LAW)
    N = 3000
    u = prbs(N, 1e-3, amplitude=1.0, min_hold_s=0.05, seed=3)
    run = open_loop(plant, u)
    A, b, cv = plant.A, plant.B[:, 0], (plant.C @ plant.A)[0]

    t = np.arange(N) * 1e-3
    edges = np.r_[0, np.flatnonzero(np.diff(u)) + 1, N]
    x, ref = np.zeros(2), np.empty(N)
    for a, e in zip(edges[:-1], edges[1:]):
        w = u[a]
        sol = solve_ivp(lambda _, z: A @ z + b * (w - LAW.force(cv @ z)), (t[a], e * 1e-3), x,
                        method="DOP853", rtol=1e-10, atol=1e-12, t_eval=np.r_[t[a:e], e * 1e-3])
        ref[a:e], x = sol.y[0, :-1], sol.y[:, -1]
    err = np.max(np.abs(run.y - ref)) / np.ptp(ref)
    assert err < 1e-6, err
    assert np.ptp(ref) > 5 and np.sum(np.diff(np.sign(run.plant_states[:, 1])) != 0) >= 20
    assert run.info["friction_substeps"] == friction_substeps(A, plant.B, plant.C, LAW, 1e-3)
    assert run.info["path"] == "loop"


def test_steady_creep_below_the_coulomb_level():
    """Pushed by half the Coulomb level, the smooth sign creeps at v with
    -v/tau + (K/tau)(u - F_c tanh(v/v_s)) = 0 (solved by brentq)."""
    from scipy.optimize import brentq

    law = Friction(coulomb=0.25, smoothing=0.5)
    run = open_loop(LINEAR.replace(friction=law), np.full(2000, 0.125))
    v = brentq(lambda v: -v + 40 * (0.125 - 0.25 * np.tanh(v / 0.5)), 0, 10)
    assert run.plant_states[-1, 1] == pytest.approx(v, rel=1e-9)
    assert v < 0.3  # 0.27 mm/s against 5 mm/s without friction


def test_batch_matches_single_runs():
    ctrl = at.design_uie_lqg(LINEAR)
    t = np.arange(1500) * 1e-3
    r = np.where(t > 0.1, 5.0, 0.0) - np.where(t > 0.8, 10.0, 0.0)
    # One sub-step count runs the whole batch (the largest any plant needs): these three need
    # the same, so each run is the single run's, bit for bit up to the sums' rounding.
    plants = [LINEAR.replace(friction=LAW.scaled(coulomb=f)) for f in (0.9, 1.0, 1.1)]
    assert len({friction_substeps(p.A, p.B, p.C, p.friction, 1e-3) for p in plants}) == 1
    plants.append(LINEAR)
    res = at.simulate_batch(ctrl, plants, t, r, u_limits=(-3.0, 3.0))
    for j, p in enumerate(plants):
        single = at.simulate(ctrl, p, t, r, u_limits=(-3.0, 3.0))
        e = single.y - single.r
        tol = 1e-12 if p.friction is not None else 1e-9  # the last one: RK4 against exact ZOH
        assert res.rms_error[j] == pytest.approx(np.sqrt(np.mean(e * e)), rel=tol)
        assert res.max_abs_u[j] == pytest.approx(np.abs(single.u).max(), rel=tol)
    assert len(set(np.round(res.rms_error, 6))) == 4  # the friction level shows


def test_spec_in_force_units_round_trips(tmp_path):
    """EMPS's published friction as forces with gtau = 35.15 N/V: the model holds volts and
    writes the forces back as given."""
    p = tmp_path / "emps.yaml"
    p.write_text(LEAD_SCREW_SPEC + "friction: {coulomb: 20.3935, viscous: 203.5034, "
                 "offset: -3.1648, smoothing: 0.001, unit: N, gain: 35.15}\n")
    m = at.load(p)
    assert m.friction.coulomb == pytest.approx(20.3935 / 35.15, rel=1e-15)
    assert m.friction.offset == pytest.approx(-3.1648 / 35.15, rel=1e-15)
    at.save(m, tmp_path / "again.yaml")
    again = at.load(tmp_path / "again.yaml")
    assert again.friction.as_dict()["coulomb"] == pytest.approx(20.3935, rel=1e-14)
    assert again.friction.unit == "N" and again.friction.gain == 35.15


def test_a_spec_without_friction_is_unchanged(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text(LEAD_SCREW_SPEC)
    m = at.load(p)
    assert m.friction is None and m.linear_part is m
    at.save(m, tmp_path / "out.yaml")
    assert "friction" not in (tmp_path / "out.yaml").read_text()
    run = at.simulate(at.design_uie_lqg(m), m, np.arange(100) * 1e-3, np.ones(100))
    assert run.info["path"] == "linear" and "friction" not in run.info


def test_design_and_margins_use_the_linear_part():
    plant = LINEAR.replace(friction=LAW)
    ctrl = at.design_uie_lqg(plant)
    assert ctrl.nominal_model.friction is None
    assert ctrl.gains.as_dict() == at.design_uie_lqg(LINEAR).gains.as_dict()
    a, b = at.margins(ctrl, plant), at.margins(ctrl, LINEAR)
    assert a.phase_margin == b.phase_margin and a.gain_margin_db == b.gain_margin_db


@pytest.mark.parametrize("law, match", [
    (dict(coulomb=-0.1, smoothing=0.5), r"friction\.coulomb: must be >= 0"),
    (dict(coulomb=0.25, smoothing=0.0), r"friction\.smoothing: must be > 0"),
    (dict(coulomb=0.25, smoothing=-1.0), r"friction\.smoothing: must be > 0"),
    (dict(coulomb=0.25), r"friction\.smoothing: missing"),
    (dict(coulomb=0.25, smoothing=0.5, static=0.3), r"static and stribeck_velocity go together"),
    (dict(viscous=-1.0), r"friction\.viscous: must be >= 0"),
])
def test_bad_laws(law, match):
    with pytest.raises(DesignError, match=match):
        Friction(**law)


def test_bad_spec_is_one_line(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text(LEAD_SCREW_SPEC + "friction: {coulomb: 0.25, smoothing: 0.5, unit: N}\n")
    with pytest.raises(SpecError, match="unit and gain go together"):
        at.load(p)
    p.write_text(LEAD_SCREW_SPEC.replace("A: [[0.0, 1.0], [0.0, -50.0]]", "A: [[-50.0]]")
                 .replace("B: [[0.0], [2000.0]]", "B: [[40.0]]").replace("C: [[1.0, 0.0]]", "C: [[1.0]]")
                 + "friction: {coulomb: 0.25, smoothing: 0.5}\n")
    with pytest.raises(SpecError, match="at least two states"):
        at.load(p)


def test_sweep_perturbs_the_coulomb_level(tmp_path):
    plant, ctrl = tmp_path / "ls.yaml", tmp_path / "c.yaml"
    plant.write_text(LEAD_SCREW_SPEC + "friction: {coulomb: 0.25, smoothing: 0.5}\n")
    runner = CliRunner()
    assert runner.invoke(app, ["design", str(plant), "-o", str(ctrl)]).exit_code == 0
    r = runner.invoke(app, ["sweep", str(ctrl), "--plant", str(plant), "--perturb",
                            "friction.coulomb=±50%", "--n", "16", "--seed", "1", "-r", "step:5",
                            "--duration", "2", "--workers", "1", "-o", str(tmp_path / "sw")])
    assert r.exit_code == 0, r.output
    import pandas as pd

    rows = pd.concat([pd.read_parquet(f) for f in sorted((tmp_path / "sw").rglob("*.parquet"))])
    fc = rows["friction.coulomb"].to_numpy()
    assert fc.min() >= 0.125 and fc.max() <= 0.375 and np.ptp(fc) > 0.1
    # more Coulomb friction, larger tracking error: rank correlation
    from scipy.stats import spearmanr

    assert spearmanr(fc, rows["rms_error"].to_numpy()).correlation > 0.9
