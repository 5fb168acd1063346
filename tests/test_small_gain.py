"""The small-gain margin (A.16) is the infimum over [0, inf): closed-form limits, refined minima.

Every expectation is computed independently: the w -> 0 limit from python-control's DC gains
(an integrator in H sends the bound to 1), interior minima by brute force on a dense grid of
python-control frequency responses. The mismatch M(s) of an integrating plant behind a lag
and a delay is stable (its poles are the lag's and the Pade's), so (A.16) is a certificate there.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from atbmw_tool.synthesis import design_uie_lqg
from atbmw_tool.analysis import small_gain as SG
from atbmw_tool.analysis.robustness import check_robustness
from atbmw_tool.io.convert import load

from .conftest import PAPER


def _design(act):
    return design_uie_lqg(load(PAPER / "models" / f"{act}_catI.yaml"),
                          load(PAPER / "configs" / f"table_II_{act}.yaml"))


def _systems(controller, plant):
    """``H = -G_uy``, ``P_n`` and ``P`` as python-control systems."""
    k = controller.as_lti()
    H = control.ss(k.A, k.B[:, 1:2], -k.C[0:1], -k.D[0:1, 1:2])
    nom = controller.nominal_model
    return H, control.ss(nom.A, nom.B, nom.C, nom.D), control.ss(plant.A, plant.B, plant.C, plant.D)


def _gap(systems, w):
    H, Pn, P = (np.asarray(s(1j * w)).ravel() for s in systems)
    return np.abs(1 + 1 / (H * Pn)) - np.abs(P / Pn - 1)


@pytest.mark.parametrize("act", ["B", "L", "M", "O"])
def test_the_dc_limit_binds_and_equals_the_closed_form(act):
    ctrl = _design(act)
    plant = load(PAPER / "models" / f"{act}_catII.yaml")
    H, Pn, P = _systems(ctrl, plant)
    assert np.min(np.abs(H.poles())) < 1e-9  # integral action: |1 + 1/(H P_n)| -> 1
    expected = 1.0 - abs(control.dcgain(P) / control.dcgain(Pn) - 1.0)
    r = check_robustness(ctrl, plant)
    assert r.binding == "dc" and r.worst_frequency == 0.0
    assert r.margin == pytest.approx(expected, rel=1e-9)
    assert r.dc_limit == r.margin
    # The gap tends to it from above: every grid value and the exact gap at 1e-9 rad/s.
    assert np.all(r.bound - r.m_magnitude >= r.margin - 1e-12)
    assert _gap((H, Pn, P), np.array([1e-9]))[0] == pytest.approx(expected, rel=1e-6)
    assert r.small_gain_holds == (expected > 0)


def test_b_grid_edge_value_was_above_the_infimum():
    """The old 1e-3 rad/s grid edge (3.37e-4 for B's UIE-LQG) overstated the margin."""
    ctrl = _design("B")
    plant = load(PAPER / "models" / "B_catII.yaml")
    edge = _gap(_systems(ctrl, plant), np.array([1e-3]))[0]
    r = check_robustness(ctrl, plant)
    assert edge == pytest.approx(3.3699e-4, rel=1e-4) and r.margin == pytest.approx(2.8503e-4, rel=1e-4)
    # The near-touch around 15 rad/s is reported too (the figure marks it).
    assert 10 < r.interior_frequency < 25 and r.interior_margin == pytest.approx(0.160, abs=1e-3)


@pytest.mark.parametrize("act, kind, lo, hi", [("N", "uie_lqg", 1.0, 100.0),
                                               ("N", "lqg", 0.01, 10.0),
                                               ("B", "lqg", 1e-5, 1e-2)])
def test_an_interior_minimum_agrees_with_brute_force(act, kind, lo, hi):
    ctrl = _design(act)
    if kind == "lqg":
        ctrl = ctrl.without_uie()
    plant = load(PAPER / "models" / f"{act}_catII.yaml")
    r = check_robustness(ctrl, plant)
    assert r.binding == "interior"
    # A dense grid finds the basin (python-control's frequency response, not the module's),
    # scipy's bounded search refines it between the grid's neighbours.
    from scipy.optimize import minimize_scalar

    systems = _systems(ctrl, plant)
    w = np.geomspace(lo, hi, 40_001)
    g = _gap(systems, w)
    i = int(np.argmin(g))
    assert 0 < i < w.size - 1
    best = minimize_scalar(lambda lw: float(_gap(systems, np.array([10.0 ** lw]))[0]),
                           bounds=(np.log10(w[i - 1]), np.log10(w[i + 1])), method="bounded",
                           options={"xatol": 1e-12})
    assert best.fun <= g[i]
    assert r.margin == pytest.approx(best.fun, abs=1e-9)
    assert r.worst_frequency == pytest.approx(10.0 ** best.x, rel=1e-4)
    assert r.interior_margin == r.margin and r.dc_limit > r.margin


def test_asymptote_sees_cancellations_at_the_origin():
    # 1/s with an unobservable integrator added: still ~ 1/s, not 1/s^2.
    A = np.zeros((2, 2))
    B = np.array([[1.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    D = np.zeros((1, 1))
    assert SG.asymptote(A, B, C, D) == (-1, pytest.approx(1.0))
    # (s + 2) / ((s + 1)(s + 4)) -> 0.5 at s = 0 and ~ 1/s at infinity
    tf = control.ss(control.tf([1, 2], [1, 5, 4]))
    k0, c0 = SG.asymptote(tf.A, tf.B, tf.C, tf.D)
    ki, ci = SG.asymptote(tf.A, tf.B, tf.C, tf.D, at="infinity")
    assert (k0, ki) == (0, -1) and c0 == pytest.approx(0.5) and ci == pytest.approx(1.0)


def test_a_limit_that_cannot_be_confirmed_is_not_used(monkeypatch):
    """A slow pole taken for an integrator gives a wrong limit: the check refuses it."""
    ctrl = _design("B")
    plant = load(PAPER / "models" / "B_catII.yaml")
    monkeypatch.setattr(SG, "ORIGIN_TOL", 1e-4)  # the model's pole at 4e-5 rad/s now "at 0"
    r = check_robustness(ctrl, plant)
    assert np.isnan(r.dc_limit) and r.binding == "grid_edge"
    assert r.worst_frequency == r.frequencies[0]


def test_the_grid_keeps_the_core_points_and_reaches_beyond_the_dynamics():
    w = SG.small_gain_grid(np.array([-4e-5, -15.0, 300.0]))
    core = np.logspace(-3, 4, 4000)
    i = int(np.searchsorted(w, core[0]))
    np.testing.assert_array_equal(w[i:i + core.size], core)
    assert w[0] <= 4e-7 * 1.01 and w[-1] >= 3e4


# ----------------------------------------------------------------- where (A.16) is a certificate

def _integrating(a22=-50.0, b2=2000.0):
    from atbmw_tool.models import StateSpaceModel

    return StateSpaceModel(A=[[0.0, 1.0], [0.0, a22]], B=[[0.0], [b2]], C=[[1.0, 0.0]])


def test_m_of_an_integrating_plant_is_stable_after_cancellation():
    """Plant = model behind a 3 ms lag and a Pade delay: M = lag * Pade - 1 is stable."""
    from atbmw_tool.analysis.robustness import mismatch_poles
    from atbmw_tool.models import StateSpaceModel

    nominal = _integrating()
    lag = control.tf([1.0], [0.003, 1.0]) * control.tf(*control.pade(0.002, 2))
    P = control.ss(control.ss2tf(nominal.to_control()) * lag)
    plant = StateSpaceModel(A=P.A, B=P.B, C=P.C)
    poles = mismatch_poles(nominal, plant)
    expected = np.concatenate([np.roots([0.003, 1.0]), np.roots(control.pade(0.002, 2)[1])])
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(expected), rtol=1e-6)
    assert np.all(poles.real < 0)
