"""Zero-pole-gain models (``kind: zpk``) and the exact input delay of every plant.

The realization (:func:`atbmw_tool.lti.zpk.zpk_realization`) is judged against
python-control's ``zpk`` (frequency response, poles, zeros) and against the zpk formula
evaluated by numpy directly; the delay against python-control's ZOH plant times ``z^-m``
(sampled margins, by ``stability_margins``) and a plain numpy loop over a delay buffer
(simulation). The actuator chain is realistic: a lead screw ``1/(s (s/14.75 + 1))`` in
mm/V, a drive pole at 2000 rad/s, a resonance at 300 rad/s with damping 0.02, and (for the
realization) the 4th-order Pade approximant of a 3 ms dead time.
"""

from __future__ import annotations

import json
import warnings

import control as ct
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool.cli.app import app
from atbmw_tool.errors import AtbmwWarning, DesignError, SimulationError, SpecError
from atbmw_tool.lti.zeros import transmission_zeros
from atbmw_tool.lti.zpk import zpk_realization
from atbmw_tool.models import Signal
from atbmw_tool.synthesis.pid import PidController

runner = CliRunner()

DT = 1e-3
WN, ZETA = 300.0, 0.02
RESONANCE = np.roots([1.0, 2 * ZETA * WN, WN ** 2])
#: Lead screw (11.36 mm/V per s at low frequency over 14.75 rad/s), drive pole, resonance.
POLES = [0.0, -14.75, -2000.0, *RESONANCE]
GAIN = 11.36 * 2000.0 * WN ** 2
PD = {"K_P": 40.0, "K_I": 0.0, "K_D": 0.5, "N": 500.0}


def _pade_chain():
    """Zeros, poles and gain of the chain with the 4th-order Pade approximant of 3 ms."""
    num, den = ct.pade(3e-3, 4)
    return list(np.roots(num)), POLES + list(np.roots(den)), GAIN * num[0] / den[0]


def _roots_yaml(roots) -> list:
    return [[float(np.real(r)), float(np.imag(r))] if np.imag(r) else float(np.real(r))
            for r in roots]


def _zpk_text(zeros, poles, gain, delay=0.0) -> str:
    d = {"schema_version": 1, "kind": "zpk", "poles": _roots_yaml(poles),
         "zeros": _roots_yaml(zeros), "gain": float(gain),
         "input": {"name": "voltage", "unit": "V"}, "output": {"name": "position", "unit": "mm"}}
    if delay:
        d["delay"] = delay
    return yaml.safe_dump(d)


def _pd_spec(path):
    path.write_text(yaml.safe_dump({"schema_version": 1, "kind": "pid", "form": "pd", "dt": DT,
                                    "gains": PD}))
    return path


def _pd_discrete():
    """The PD's ``c2d(C, dt, 'zoh')`` from its transfer function (python-control only)."""
    s = ct.tf("s")
    return ct.c2d(ct.ss(PD["K_P"] + PD["K_D"] * PD["N"] * s / (s + PD["N"])), DT, "zoh")


def _python_control_margins(delay_samples: int):
    """GM [dB] and PM [deg] of ``C_d(z) c2d(P, dt, 'zoh') z^-m`` by python-control."""
    P = ct.ss(ct.zpk([], POLES, GAIN))
    Pd = ct.sample_system(P, DT, "zoh") * ct.tf([1.0], [1.0] + [0.0] * delay_samples, DT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, *_ = ct.stability_margins(_pd_discrete() * Pd)
    return 20 * np.log10(gm), pm


# ------------------------------------------------------------------ the realization

def test_zpk_realization_matches_python_control_on_the_actuator_chain():
    """Frequency response to 1e-9 relative, poles and zeros, with entries near the poles'
    magnitudes where the companion form of the same chain has coefficients above 1e15."""
    zeros, poles, k = _pade_chain()
    A, B, C, D = zpk_realization(zeros, poles, k)
    G = ct.zpk(zeros, poles, k)
    w = np.logspace(-2, 5, 600)
    s = 1j * w
    mine = C @ np.linalg.solve(s[:, None, None] * np.eye(A.shape[0]) - A, B) + D
    np.testing.assert_allclose(mine[:, 0, 0], G(s), rtol=1e-9, atol=0)
    scale = np.abs(poles).max()
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A)), np.sort_complex(G.poles()),
                               rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(np.sort_complex(transmission_zeros(A, B, C, D)),
                               np.sort_complex(G.zeros()), rtol=0, atol=1e-9 * scale)
    assert max(np.abs(M).max() for M in (A, B, C)) < 1e5
    companion = ct.ss(ct.tf(G))
    assert np.abs(companion.A).max() > 1e15


def _random_roots(rng, k):
    out = []
    while len(out) < k:
        if k - len(out) >= 2 and rng.random() < 0.5:
            z = complex(rng.normal() * 10, abs(rng.normal()) * 100)
            out += [z, z.conjugate()]
        else:
            out.append(float(rng.normal() * 50))
    return out


def _edge_and_random_cases():
    """Repeated real poles sharing a complex zero pair, a double integrator under one,
    non-minimum-phase zeros, biproper sections; then seeded random proper systems."""
    cases = [([complex(-1, 2), complex(-1, -2)], [-1.0, -1.0], 3.0),
             ([complex(-1, 2), complex(-1, -2)], [0.0, 0.0], 3.0),
             ([2.0], [-3.0], -2.0),
             ([complex(0.5, 20), complex(0.5, -20), -4.0], [-1.0, complex(-3, 10),
                                                             complex(-3, -10)], 1e3),
             ([], [0.0, 0.0, -5.0], 7.0),
             ([-1.0, -2.0, -3.0], [-10.0, -20.0, -30.0], 0.5)]
    rng = np.random.default_rng(20261224)
    for _ in range(30):
        n = int(rng.integers(1, 8))
        cases.append((_random_roots(rng, int(rng.integers(0, n + 1))), _random_roots(rng, n),
                      float(rng.normal() * 1e4)))
    return cases


@pytest.mark.parametrize("zeros,poles,k", _edge_and_random_cases())
def test_zpk_realization_matches_python_control_on_edge_and_random_cases(zeros, poles, k):
    A, B, C, D = zpk_realization(zeros, poles, k)
    s = 1j * np.logspace(-1, 4, 200)
    mine = C @ np.linalg.solve(s[:, None, None] * np.eye(A.shape[0]) - A, B) + D
    np.testing.assert_allclose(mine[:, 0, 0], ct.zpk(zeros, poles, k)(s), rtol=1e-9, atol=0)


def test_loaded_zpk_response_is_the_zpk_formula(tmp_path):
    """``load`` of a zpk spec: its response is ``k prod(jw - z) / prod(jw - p) e^{-jw tau}``,
    evaluated by numpy directly, to 1e-10; save and load keep it and the delay."""
    zeros = [-50.0, complex(-20.0, 400.0), complex(-20.0, -400.0)]
    poles = POLES + [-900.0]
    path = tmp_path / "chain.yaml"
    path.write_text(_zpk_text(zeros, poles, 3.7e9, delay=2.5e-3))
    model = at.load(path)
    assert model.delay == 2.5e-3 and model.n_states == len(poles)
    w = np.logspace(-1, 4.5, 300)
    s = 1j * w
    formula = 3.7e9 * np.prod([s - z for z in zeros], axis=0) / np.prod(
        [s - p for p in poles], axis=0) * np.exp(-s * 2.5e-3)
    np.testing.assert_allclose(model.frequency_response(w)[:, 0, 0], formula, rtol=1e-10, atol=0)
    again = at.load(at.save(model, tmp_path / "again.yaml"))
    assert yaml.safe_load((tmp_path / "again.yaml").read_text())["delay"] == 2.5e-3
    np.testing.assert_allclose(again.frequency_response(w)[:, 0, 0], formula, rtol=1e-10, atol=0)
    assert "delay" not in yaml.safe_load(at.save(model.replace(delay=0.0), tmp_path / "nd.yaml")
                                         .read_text())


@pytest.mark.parametrize("change,field,words", [
    ({"poles": [0.0, [-6.0, 300.0]]}, "poles", "conjugate"),
    ({"zeros": [[1.0, 2.0], [1.0, 2.0]]}, "zeros", "conjugate"),
    ({"zeros": [1.0, 2.0, 3.0], "poles": [-1.0, -2.0]}, "zeros", "improper"),
    ({"gain": 0.0}, "gain", "nonzero"),
    ({"delay": -1e-3}, "delay", "greater than or equal to 0"),
])
def test_bad_zpk_specs_are_refused_naming_the_field(tmp_path, change, field, words):
    d = yaml.safe_load(_zpk_text([], [0.0, -14.75], 11.36))
    d.update(change)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(SpecError) as exc:
        at.load(path)
    assert exc.value.field == field and words in str(exc.value)
    assert "\n" not in str(exc.value)


def test_companion_form_of_the_chain_is_refused_with_the_way_out(tmp_path):
    """``control.ss(control.tf(...))`` of the 7th-order chain (lead screw, Pade, drive) in a
    state_space spec: ``atbmw check`` and ``load`` refuse it in one line, exit 1, naming the
    file and the field and suggesting ``kind: zpk``."""
    num, den = ct.pade(3e-3, 4)
    G = ct.zpk(list(np.roots(num)), [0.0, -14.75, -2000.0] + list(np.roots(den)),
               11.36 * 2000.0 * num[0] / den[0])
    comp = ct.ss(ct.tf(G))
    assert comp.nstates == 7 and np.abs(comp.A).max() > 1e15
    plant = tmp_path / "companion.yaml"
    plant.write_text(yaml.safe_dump({
        "schema_version": 1, "kind": "state_space", "A": comp.A.tolist(), "B": comp.B.tolist(),
        "C": comp.C.tolist(), "D": comp.D.tolist(), "input": {"name": "u", "unit": "V"},
        "output": {"name": "y", "unit": "mm"}}))
    with pytest.raises(SpecError) as exc:
        at.load(plant)
    assert exc.value.field.startswith("A.") and "kind: zpk" in str(exc.value)
    r = runner.invoke(app, ["check", str(_pd_spec(tmp_path / "pd.yaml")), "--plant", str(plant)])
    assert r.exit_code == 1
    assert r.exception is None or isinstance(r.exception, SystemExit)
    lines = r.output.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith(f"error: {plant}: A.") and "kind: zpk" in lines[0]


# ------------------------------------------------------------------ the model's delay

def test_delay_is_validated_kept_and_never_dropped_by_python_control():
    m = at.StateSpaceModel(A=[[0, 1], [0, -14.75]], B=[[0], [11.36]], C=[[1, 0]], delay=3e-3)
    assert m.replace(name="x").delay == 3e-3 and m.linear_part.delay == 3e-3
    assert "delay 0.003 s" in repr(m) and "delay" not in repr(m.replace(delay=0.0))
    for bad in (-1e-3, float("nan"), float("inf"), "3 ms", True):
        with pytest.raises(DesignError) as exc:
            m.replace(delay=bad)
        assert exc.value.field == "delay"
    with pytest.raises(DesignError) as exc:
        m.to_control()
    assert exc.value.field == "delay" and "delayed_zoh" in str(exc.value)


# ------------------------------------------------------------------ sampled margins

def test_check_margins_with_an_exact_delay_are_python_controls(tmp_path):
    """``atbmw check --json`` on a zpk spec with a 3 ms delay (3 samples at 1 ms): the sampled
    loop's GM and PM are those of python-control's ``c2d(P, dt, 'zoh') z^-3`` under the
    PD's own ``c2d``, to 0.01 dB and 0.01 deg."""
    plant = tmp_path / "plant.yaml"
    plant.write_text(_zpk_text([], POLES, GAIN, delay=3e-3))
    r = runner.invoke(app, ["check", str(_pd_spec(tmp_path / "pd.yaml")), "--plant", str(plant),
                            "--json"])
    assert r.exit_code == 0, r.output
    sampled = json.loads(r.output)["loops"]["sampled"]
    gm, pm = _python_control_margins(3)
    assert sampled["gain_margin_db"] == pytest.approx(gm, abs=0.01)
    assert sampled["phase_margin"] == pytest.approx(pm, abs=0.01)
    no_delay = _python_control_margins(0)
    assert abs(no_delay[1] - pm) > 1.0  # the delay is seen: about w_c * 3 ms less phase


def _balanced_model():
    A, B, C, D = zpk_realization([], POLES, GAIN)
    return at.StateSpaceModel(A=A, B=B, C=C, D=D, delay=3e-3, input=Signal("voltage", "V"),
                              output=Signal("position", "mm"))


def test_every_realization_gives_the_same_sampled_margins(tmp_path):
    """The delayed plant as (a) its balanced series realization, (b) and (c) that realization
    under the state similarity T = diag(1 .. 1e6) and diag(1 .. 1e9), each saved as a
    state_space spec, and (d) as a zpk spec: the same sampled GM and PM to 1e-6 relative,
    and python-control's."""
    from atbmw_tool.workflows.design import check_file

    base = _balanced_model()
    paths = {"balanced": at.save(base, tmp_path / "balanced.yaml")}
    for span in (1e6, 1e9):
        T = np.geomspace(1.0, span, base.n_states)
        scaled = base.replace(A=base.A * T[None, :] / T[:, None], B=base.B / T[:, None],
                              C=base.C * T[None, :])
        paths[f"scaled {span:g}"] = at.save(scaled, tmp_path / f"scaled_{span:g}.yaml")
    paths["zpk"] = tmp_path / "zpk.yaml"
    paths["zpk"].write_text(_zpk_text([], POLES, GAIN, delay=3e-3))
    pd = _pd_spec(tmp_path / "pd.yaml")
    got = {k: check_file(pd, p).sampled for k, p in paths.items()}
    gm, pm = _python_control_margins(3)
    for name, m in got.items():
        assert m.gain_margin_db == pytest.approx(got["zpk"].gain_margin_db, rel=1e-6), name
        assert m.phase_margin == pytest.approx(got["zpk"].phase_margin, rel=1e-6), name
        assert m.gain_margin_db == pytest.approx(gm, abs=0.01) and m.phase_margin == pytest.approx(
            pm, abs=0.01), name


# ------------------------------------------------------------------ simulation

def _numpy_loop(a, b, k_p, k_i, n, delay_fine: int, h: float):
    """First-order plant ``x' = a x + b u`` behind a delay of ``delay_fine`` steps of ``h``
    (a python list as the buffer), under a PI at ``2 h`` (y read, u held for two steps)."""
    ad = np.exp(a * h)
    bd = (ad - 1.0) / a * b
    x, xi, u, buf, ys, us = 0.0, 0.0, 0.0, [0.0] * delay_fine, [], []
    for i in range(2 * n):
        if i % 2 == 0:
            y = x
            u = k_p * (1.0 - y) + xi
            xi += k_i * 2 * h * (1.0 - y)
            ys.append(y)
            us.append(u)
        buf.append(u)
        x = ad * x + bd * buf.pop(0)
    return np.array(ys), np.array(us)


def test_step_response_behind_a_fractional_delay_is_exact():
    """A 3.5 ms delay in front of ``20/(s + 20)`` under a PI at 1 ms: the simulated step is
    the plain numpy loop on a 0.5 ms ZOH grid with a 7-step buffer, to 1e-10; the result
    holds the plant's own state only."""
    plant = at.StateSpaceModel(A=[[-20.0]], B=[[20.0]], C=[[1.0]], delay=3.5e-3)
    pid = PidController(K_P=0.8, K_I=15.0, K_D=0.0, N=0.0, form="pi", dt=DT)
    t = np.arange(0.0, 0.6, DT)
    run = at.simulate(pid, plant, t, np.ones_like(t))
    y, u = _numpy_loop(-20.0, 20.0, 0.8, 15.0, t.size, 7, DT / 2)
    np.testing.assert_allclose(run.y, y, rtol=0, atol=1e-10)
    np.testing.assert_allclose(run.u, u, rtol=0, atol=1e-10)
    assert run.plant_states.shape == (t.size, 1)
    assert np.abs(run.y[:4]).max() == 0.0 and run.y[5] > 0  # nothing before 3.5 ms
    undelayed = at.simulate(pid, plant.replace(delay=0.0), t, np.ones_like(t))
    assert np.abs(undelayed.y - run.y).max() > 1e-2


def test_a_start_at_rest_fills_the_delay_line_with_the_holding_input():
    """``y0``: at rest behind a delay, the plant stays put until the reference moves."""
    plant = at.StateSpaceModel(A=[[-20.0]], B=[[20.0]], C=[[1.0]], delay=2e-3)
    pid = PidController(K_P=0.8, K_I=15.0, K_D=0.0, N=0.0, form="pi", dt=DT)
    t = np.arange(0.0, 0.2, DT)
    run = at.simulate(pid, plant, t, np.full(t.size, 3.0), y0=3.0)
    np.testing.assert_allclose(run.y, 3.0, rtol=0, atol=1e-12)


def test_what_cannot_hold_a_delay_exactly_refuses_it():
    from atbmw_tool.friction import Friction

    plant = at.StateSpaceModel(A=[[0, 1], [0, -14.75]], B=[[0], [11.36]], C=[[1, 0]], delay=2e-3)
    pid = PidController(K_P=2.0, K_I=0.0, K_D=0.05, N=300.0, form="pd", dt=DT)
    t = np.arange(0.0, 0.1, DT)
    r = np.ones_like(t)
    fric = plant.replace(friction=Friction(coulomb=0.1, smoothing=1.0))
    for call in (lambda: at.simulate(pid, plant, t, r, mode="continuous"),
                 lambda: at.simulate(pid, fric, t, r, mode="continuous"),
                 lambda: at.simulate_batch(pid, [plant], t, r, reference_output=r)):
        with pytest.raises(SimulationError) as exc:
            call()
        assert exc.value.field == "delay" and "\n" not in str(exc.value)


def test_a_friction_plant_holds_a_whole_sample_delay_as_the_linear_plant_does():
    """Without friction, the friction simulation (RK4 sub-steps, the kernel's delayed input)
    of a plant behind a 2 ms delay is the exact delayed ZOH loop; with friction the delay
    still moves the response by its 2 samples."""
    from atbmw_tool.friction import Friction

    plant = at.StateSpaceModel(A=[[0, 1], [0, -14.75]], B=[[0], [11.36]], C=[[1, 0]], delay=2e-3)
    pid = PidController(K_P=2.0, K_I=0.0, K_D=0.05, N=300.0, form="pd", dt=DT)
    t = np.arange(0.0, 1.0, DT)
    r = np.ones_like(t)
    exact = at.simulate(pid, plant, t, r).y
    rk4 = at.simulate(pid, plant.replace(friction=Friction(coulomb=0.0, smoothing=1.0)), t, r).y
    np.testing.assert_allclose(rk4, exact, atol=1e-7 * np.ptp(exact))
    rough = Friction(coulomb=0.2, smoothing=1e-3)
    late = at.simulate(pid, plant.replace(friction=rough), t, r).u
    now = at.simulate(pid, plant.replace(friction=rough, delay=0.0), t, r).u
    assert not np.allclose(late, now)


def test_margins_of_a_delayed_plant_are_the_sampled_loops_only(tmp_path):
    """``atbmw margins`` on a zpk plant with a 3 ms delay: the sampled column is python-control's
    ``c2d(P) z^-3`` loop, the continuous one says why it is absent; the continuous analyses
    (margins, the Nyquist count, the small-gain test) refuse the delay in one line."""
    plant = tmp_path / "plant.yaml"
    plant.write_text(_zpk_text([], POLES, GAIN, delay=3e-3))
    pd = str(_pd_spec(tmp_path / "pd.yaml"))
    r = runner.invoke(app, ["margins", pd, "--plant", str(plant), "--json"])
    assert r.exit_code == 0, r.output
    loops = json.loads(r.output)["loops"]
    assert set(loops) == {"sampled"}
    gm, pm = _python_control_margins(3)
    assert loops["sampled"]["gain_margin_db"] == pytest.approx(gm, abs=0.01)
    assert loops["sampled"]["phase_margin"] == pytest.approx(pm, abs=0.01)
    text = runner.invoke(app, ["margins", pd, "--plant", str(plant)])
    assert text.exit_code == 0 and "n/a: the plant's input delay is exact only on the sampled" \
        in text.output
    model, ctrl = at.load(plant), at.load(pd)
    assert at.margins(ctrl, model).phase_margin == pytest.approx(pm, abs=0.01)
    from atbmw_tool.analysis.nyquist import nyquist

    for call in (lambda: at.margins(ctrl, model, continuous=True), lambda: nyquist(ctrl, model)):
        with pytest.raises(DesignError, match="cannot represent the plant's input delay") as exc:
            call()
        assert exc.value.field == "delay"


def test_a_delayed_plant_is_refused_as_a_plant_fmu(tmp_path):
    plant = tmp_path / "plant.yaml"
    plant.write_text(_zpk_text([], POLES, GAIN, delay=3e-3))
    r = runner.invoke(app, ["export", str(plant), "--format", "fmu", "-o", str(tmp_path / "p.fmu")])
    assert r.exit_code == 1 and "delay" in r.output and "Traceback" not in r.output
    assert len(r.output.strip().splitlines()) == 1
    assert not (tmp_path / "p.fmu").exists()


def test_check_of_an_observer_controller_on_a_delayed_plant_judges_the_sampled_loop():
    """A UIE-LQG (whose check also runs the small-gain test, a continuous one) on a plant with
    a 2 ms delay: checked on the sampled loop, which equals the delay-free plant's sampled loop
    behind an extra 2 ms; the small-gain test is skipped with one warning line, not refused."""
    from atbmw_tool.analysis.sampled import sampled_margins

    from .conftest import PAPER

    model = at.load(PAPER / "models" / "B_catI.yaml")
    ctrl = at.design_uie_lqg(model)
    with pytest.warns(AtbmwWarning, match="small-gain condition \\(A.16\\) not tested"):
        res = at.check(ctrl, model.replace(delay=2e-3))
    assert res.robustness is None and res.other is None
    ref = sampled_margins(ctrl, model, delay=2e-3)
    assert res.margins.phase_margin == pytest.approx(ref.phase_margin, rel=1e-12)
    assert res.margins.gain_margin_db == pytest.approx(ref.gain_margin_db, rel=1e-12)
