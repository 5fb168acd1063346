"""The wing with masses against an independent, frequency-domain solution of its equations.

The oracle solves, at each s, the whole linear system in the physical unknowns: the actuators'
states, every free displacement and the struts' loads (Lagrange multipliers),

    s x_a = A_a x_a + B_a (u - G^-1 f),    (1e-3 M s^2 + beta K_p s + K_p) x - A f = 0,
    A' x = C_a x_a,

with ``beta = 2 zeta / omega_1`` from the finite eigenvalues of the KKT pencil
``([[K_p, A], [A', 0]], [[M, 0], [0, 0]])`` (scipy's QZ) -- no null space, no modal
coordinates, no algebraic-loop algebra of :mod:`atbmw_tool.wing.dynamics`.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import eig

from atbmw_tool.errors import WingError
from atbmw_tool.lti.freqresp import frequency_response
from atbmw_tool.models import StateSpaceModel
from atbmw_tool.wing.section import Wing
from atbmw_tool.wing.truss import Member, Truss, compatibility, direct_stiffness

NODES = {"a": (0, 0), "b": (0, 60), "c": (80, 0), "d": (80, 60), "e": (160, 0), "f": (160, 60)}
MEMBERS = [Member("ac", ("a", "c"), 300.0), Member("bd", ("b", "d"), 300.0),
           Member("cd", ("c", "d"), 40.0), Member("ad", ("a", "d"), 25.0),
           Member("ce", ("c", "e"), 300.0), Member("df", ("d", "f"), 300.0),
           Member("ef", ("e", "f"), 40.0), Member("cf", ("c", "f"), 25.0),
           Member("P", ("b", "c")), Member("Q", ("d", "e"))]


def _screw(b, a):  # b / (s (s + a)) mm/V: relative degree 2
    return StateSpaceModel(A=[[0, 1], [0, -a]], B=[[0], [b]], C=[[1, 0]],
                           input={"name": "voltage", "unit": "V"},
                           output={"name": "stroke", "unit": "mm"})


def _wing(masses, damping=0.03):
    truss = Truss(NODES, ["a", "b"], MEMBERS)
    return Wing(truss, {"P": _screw(900.0, 30.0), "Q": _screw(700.0, 20.0)},
                {"P": 40.0, "Q": 25.0}, masses=masses, damping=damping)


def _oracle(wing, alpha, s_points):
    truss = wing.truss
    Kp, A = alpha * direct_stiffness(truss), compatibility(truss)
    dofs = truss.free_dofs
    M = np.diag([1e-3 * wing.masses.get(n, 0.0) for n, _ in dofs])
    n, m = A.shape  # the modes with every strut held: the finite eigenvalues of the KKT pencil
    lam = eig(np.block([[Kp, A], [A.T, np.zeros((m, m))]]),
              np.block([[M, np.zeros((n, m))], [np.zeros((m, n + m))]]), right=False)
    omega_1 = np.sqrt(lam[np.isfinite(lam)].real.min())
    beta = 2 * wing.damping / omega_1
    acts = [wing.actuators[n] for n in wing.struts]
    n_a, n_x, m = sum(a.n_states for a in acts), len(dofs), len(acts)
    Aa, Ba, Ca = np.zeros((n_a, n_a)), np.zeros((n_a, m)), np.zeros((m, n_a))
    i = 0
    for j, a in enumerate(acts):
        Aa[i:i + 2, i:i + 2], Ba[i:i + 2, j], Ca[j, i:i + 2] = a.A, a.B[:, 0], a.C[0]
        i += 2
    Gi = np.diag([1 / wing.force_gains[n] for n in wing.struts])
    out = []
    for s in s_points:
        N = n_a + n_x + m
        L = np.zeros((N, N), complex)
        R = np.zeros((N, m), complex)
        L[:n_a, :n_a] = s * np.eye(n_a) - Aa
        L[:n_a, n_a + n_x:] = Ba @ Gi
        R[:n_a] = Ba
        L[n_a:n_a + n_x, n_a:n_a + n_x] = M * s * s + beta * Kp * s + Kp
        L[n_a:n_a + n_x, n_a + n_x:] = -A
        L[n_a + n_x:, n_a:n_a + n_x] = A.T
        L[n_a + n_x:, :n_a] = -Ca
        sol = np.linalg.solve(L, R)
        out.append(Ca @ sol[:n_a])
    return np.array(out), omega_1


@pytest.mark.parametrize("alpha", [0.5, 1.0, 3.0])
def test_the_massed_plant_equals_the_equations_solved_at_each_frequency(alpha):
    wing = _wing({"c": 0.4, "d": 0.3, "e": 0.2, "f": 0.25})
    P = wing.plant(alpha)
    w = np.logspace(-1, 4, 60)
    mine = frequency_response(P.A, P.B, P.C[:2], P.D[:2], 1j * w)
    ref, omega_1 = _oracle(wing, alpha, 1j * w)
    scale = np.abs(ref).max(axis=0, keepdims=True)
    assert np.abs(mine - ref).max() <= 1e-9 * scale.max()
    assert np.max(np.linalg.eigvals(P.A).real) < 0
    assert wing.modes.frequencies[0] * np.sqrt(alpha) == pytest.approx(omega_1, rel=1e-6)


def test_no_masses_is_the_quasi_static_wing_and_massless_nodes_stay_static():
    quasi = _wing({})
    light = _wing({"f": 1e-9})
    w = np.logspace(-1, 2, 30)
    a = frequency_response(*(getattr(quasi.plant(1.0), k) for k in "ABCD"), 1j * w)
    b = frequency_response(*(getattr(light.plant(1.0), k) for k in "ABCD"), 1j * w)
    assert np.abs(a[:, :2] - b[:, :2]).max() <= 1e-6 * np.abs(a[:, :2]).max()


def test_zero_coupling_with_masses_is_the_actuators_alone():
    wing = _wing({"c": 0.4})
    P = wing.plant(0.0)
    assert P.A.shape == (4, 4)
    np.testing.assert_array_equal(P.A[:2, :2], wing.actuators["P"].A)


def test_a_massed_strut_of_relative_degree_one_and_bad_masses_are_refused():
    truss = Truss(NODES, ["a", "b"], MEMBERS)
    fast = StateSpaceModel(A=[[0, 1], [0, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    wing = Wing(truss, {"P": fast, "Q": _screw(700.0, 20.0)}, {"P": 40.0, "Q": 25.0},
                masses={"c": 0.4})
    with pytest.raises(WingError, match=r"strut 'P' carries mass.*relative degree 1"):
        wing.plant(1.0)
    with pytest.raises(WingError, match=r"node 'a' is fixed"):
        _wing({"a": 1.0}).plant(1.0)
    with pytest.raises(WingError, match=r"unknown node 'z'"):
        _wing({"z": 1.0}).plant(1.0)


def test_a_massed_wings_run_logs_the_profile_of_its_modes_as_a_numpy_loop_does():
    from scipy.signal import cont2discrete

    from atbmw_tool.simulation.mimo import simulate_mimo
    from atbmw_tool.synthesis.pid import PidController

    wing = _wing({"c": 0.4, "d": 0.3, "e": 0.2, "f": 0.25})
    P = wing.plant(1.0)
    pids = [PidController(K_P=0.3, K_I=0.2, K_D=0.01, N=100.0, dt=1e-3) for _ in wing.struts]
    t = np.arange(3001) * 1e-3
    R = np.column_stack([np.where(t > 0.1, 1.0, 0.0), np.where(t > 0.5, -0.5, 0.0)])
    run = simulate_mimo(pids, P, t, R)
    Ad, Bd, *_ = cont2discrete((P.A, P.B, P.C, P.D), 1e-3, method="zoh")
    ks = [p.to_control(1e-3) for p in pids]
    x, xi = np.zeros(P.A.shape[0]), [np.zeros(k.nstates) for k in ks]
    prof = np.zeros((t.size, P.C.shape[0] - 2))
    for i in range(t.size):
        y = P.C @ x
        prof[i] = y[2:]
        u = np.array([(k.C[0] @ xi[j] + k.D[0, 0] * R[i, j] + k.D[0, 1] * y[j]) for j, k in enumerate(ks)])
        xi = [k.A @ xi[j] + k.B[:, 0] * R[i, j] + k.B[:, 1] * y[j] for j, k in enumerate(ks)]
        x = Ad @ x + Bd @ u
    assert run.output_names[0] == "profile.c.dx"
    assert np.abs(run.outputs - prof).max() <= 1e-9 * np.abs(prof).max()
    assert np.abs(prof - run.y @ wing.condensed.profile.T).max() > 1e-6 * np.abs(prof).max()  # the modes show
