"""The wing's truss condensed onto its struts, against closed forms and a second assembly.

The second assembly is written here independently of ``atbmw_tool.wing.truss``: element
stiffness matrices from the members' direction cosines on every node's two displacements
(fixed ones included), the fixed rows and columns deleted afterwards, and the condensation by
the null-space method instead of the KKT system: with ``x = x_p + N z`` (``A' x_p = delta``,
``N`` a basis of the null space of ``A'`` from ``scipy.linalg.null_space``), the energy's
minimum over ``z`` gives ``K_c = Q' (K_p - K_p N (N' K_p N)^-1 N' K_p) Q`` with ``Q`` the
pseudo-inverse of ``A'``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import null_space

from atbmw_tool.errors import WingError
from atbmw_tool.wing.truss import Member, Truss, compatibility, condense, direct_stiffness


def independent(nodes: dict, fixed, members):
    """``(K_c, X)`` by a second assembly and the null-space condensation (module docstring)."""
    names = list(nodes)
    ndof = 2 * len(names)
    K = np.zeros((ndof, ndof))
    A = []
    for name, (i, j), k in members:
        (xi, yi), (xj, yj) = nodes[i], nodes[j]
        L = math.hypot(xj - xi, yj - yi)
        c, s = (xj - xi) / L, (yj - yi) / L
        idx = [2 * names.index(i), 2 * names.index(i) + 1, 2 * names.index(j),
               2 * names.index(j) + 1]
        row = np.array([-c, -s, c, s])
        if k is None:
            a = np.zeros(ndof)
            a[idx] = row
            A.append(a)
        else:
            K[np.ix_(idx, idx)] += k * np.outer(row, row)
    keep = [d for d in range(ndof) if names[d // 2] not in fixed]
    Kp = K[np.ix_(keep, keep)]
    At = np.array(A)[:, keep]                       # delta = At x
    Q = np.linalg.pinv(At)                          # x_p = Q delta
    N = null_space(At)
    if N.size:
        P = Kp - Kp @ N @ np.linalg.solve(N.T @ Kp @ N, N.T @ Kp)
        X = Q - N @ np.linalg.solve(N.T @ Kp @ N, N.T @ Kp @ Q)
    else:
        P, X = Kp, Q
    return Q.T @ P @ Q, X


def _truss(nodes, fixed, members):
    return Truss(nodes, fixed=fixed, members=[Member(n, ij, k) for n, ij, k in members])


def test_three_members_by_hand():
    """Node c held by a vertical (k1) and a horizontal (k3) member and pushed along the
    diagonal by the strut from b: ``K_c = 2 k1 k3 / (k1 + k3)``, and the node moves so that
    both members share the load: ``dx / dy = -k1 / k3``."""
    k1, k3 = 50.0, 30.0
    nodes = {"a": (0, 0), "b": (100, 0), "c": (0, 100), "d": (100, 100)}
    t = _truss(nodes, ["a", "b", "d"], [("ac", ("a", "c"), k1), ("cd", ("c", "d"), k3),
                                        ("B", ("b", "c"), None)])
    c = condense(t)
    assert c.stiffness[0, 0] == pytest.approx(2 * k1 * k3 / (k1 + k3), rel=1e-12)
    dx, dy = c.profile[:, 0]
    # least energy 1/2 (k3 dx^2 + k1 dy^2) on the line (-dx + dy)/sqrt 2 = delta:
    # k3 dx = -mu/sqrt 2, k1 dy = mu/sqrt 2
    assert k3 * dx == pytest.approx(-k1 * dy, rel=1e-12)
    assert (-dx + dy) / math.sqrt(2) == pytest.approx(1.0, rel=1e-12)


def _warren(n_bays=4, h=60.0, w=80.0, skin=40.0):
    """A cantilevered X-braced truss: bottom and top chords, verticals, in each bay one
    active diagonal and a passive counter-diagonal, a skin spring row over the top nodes; the
    left two nodes fixed. (Without the counter-diagonals the panels shear freely and the
    struts meet no resistance: K_c = 0.)"""
    nodes = {}
    for i in range(n_bays + 1):
        nodes[f"b{i}"] = (i * w, 0.0)
        nodes[f"t{i}"] = (i * w + 0.3 * w, h)
    members = []
    for i in range(n_bays):
        members += [(f"bot{i}", (f"b{i}", f"b{i + 1}"), 200.0 + 10 * i),
                    (f"top{i}", (f"t{i}", f"t{i + 1}"), 150.0 + 7 * i),
                    (f"D{i}", (f"b{i}", f"t{i + 1}"), None),
                    (f"v{i + 1}", (f"b{i + 1}", f"t{i + 1}"), 90.0 + 5 * i),
                    (f"x{i}", (f"t{i}", f"b{i + 1}"), 60.0 + 3 * i)]
    members += [(f"skin{i}", (f"t{i}", f"t{i + 1}"), skin) for i in range(n_bays)]
    return nodes, ["b0", "t0"], members


def test_condensation_equals_a_second_assembly_on_a_warren_truss():
    nodes, fixed, members = _warren()
    c = condense(_truss(nodes, fixed, members))
    Kc, X = independent(nodes, fixed, members)
    scale = np.abs(Kc).max()
    assert np.abs(c.stiffness - Kc).max() <= 1e-9 * scale
    assert np.abs(c.profile - X).max() <= 1e-9 * np.abs(X).max()
    # symmetric, positive definite here (every strut braced), and coupled: off-diagonal terms
    assert np.allclose(c.stiffness, c.stiffness.T, rtol=0, atol=1e-12 * scale)
    assert np.linalg.eigvalsh(c.stiffness).min() > 0
    assert np.abs(c.stiffness - np.diag(np.diag(c.stiffness))).max() > 1e-3 * scale
    assert c.struts == ("D0", "D1", "D2", "D3")


def test_the_energy_of_the_condensed_truss_is_the_trusses():
    """``1/2 delta' K_c delta`` equals ``1/2 x' K_p x`` at ``x = X delta``, and ``A' x = delta``."""
    nodes, fixed, members = _warren(n_bays=3)
    t = _truss(nodes, fixed, members)
    c = condense(t)
    rng = np.random.default_rng(3)
    for _ in range(5):
        delta = rng.standard_normal(len(c.struts))
        x = c.profile @ delta
        assert x @ direct_stiffness(t) @ x == pytest.approx(delta @ c.stiffness @ delta, rel=1e-10)
        np.testing.assert_allclose(compatibility(t).T @ x, delta, rtol=0, atol=1e-12)


def test_a_node_held_by_struts_only_is_not_a_mechanism():
    """K_p is singular on node c (only struts reach it), the KKT system is not: the struts
    move c, and the member c-d resists through it."""
    nodes = {"a": (0, 0), "b": (100, 0), "c": (50, 80), "d": (150, 80)}
    members = [("A1", ("a", "c"), None), ("A2", ("b", "c"), None), ("cd", ("c", "d"), 40.0)]
    t = _truss(nodes, ["a", "b", "d"], members)
    assert np.linalg.matrix_rank(direct_stiffness(t)) == 1
    c = condense(t)
    Kc, _ = independent(nodes, ["a", "b", "d"], members)
    np.testing.assert_allclose(c.stiffness, Kc, rtol=1e-9, atol=1e-12)
    assert np.linalg.eigvalsh(c.stiffness).min() >= -1e-12


def test_coupling_factor_scales_and_zero_is_no_coupling():
    nodes, fixed, members = _warren(n_bays=2)
    c = condense(_truss(nodes, fixed, members))
    np.testing.assert_allclose(c.at(0.25), 0.25 * c.stiffness, rtol=1e-15)
    assert not c.at(0.0).any()
    # the profile does not depend on a common factor of the passive stiffnesses
    scaled = [(n, ij, None if k is None else 0.25 * k) for n, ij, k in members]
    np.testing.assert_allclose(condense(_truss(nodes, fixed, scaled)).profile, c.profile,
                               rtol=1e-10, atol=1e-13)
    with pytest.raises(WingError, match="--coupling: must be a finite number >= 0"):
        c.at(-1.0)


def test_a_mechanism_is_refused_naming_the_nodes_that_move():
    nodes = {"a": (0, 0), "b": (100, 0), "c": (0, 100), "e": (0, 200)}
    members = [("ac", ("a", "c"), 50.0), ("cd", ("c", "b"), 30.0), ("B", ("b", "c"), None),
               ("ce", ("c", "e"), 20.0)]   # e hangs on one member: free to swing sideways
    with pytest.raises(WingError, match=r"members: the truss is a mechanism: nodes e can move"):
        condense(_truss(nodes, ["a", "b"], members))


def test_dependent_struts_are_refused():
    nodes = {"a": (0, 0), "c": (0, 100), "d": (100, 100)}
    members = [("B1", ("a", "c"), None), ("B2", ("a", "c"), None), ("cd", ("c", "d"), 30.0)]
    with pytest.raises(WingError, match="the struts B1, B2 are not independent"):
        condense(_truss(nodes, ["a", "d"], members))


@pytest.mark.parametrize("members,match", [
    ([("ax", ("a", "x"), 1.0)], r"members\.ax\.nodes: member 'ax' names an unknown node 'x'"),
    ([("aa", ("a", "a"), 1.0)], "member 'aa' has zero length"),
    ([("ab", ("a", "b"), -2.0)], r"members\.ab\.stiffness: member 'ab': stiffness must be > 0"),
])
def test_bad_members_name_the_member_and_the_field(members, match):
    with pytest.raises(WingError, match=match):
        _truss({"a": (0, 0), "b": (1, 0)}, ["a"], members)


# ----------------------------------------------------------------- the coupled plant

def _actuators(names, seed=0):
    """Lead-screw-like actuators 40/(s (tau s + 1)) mm/V, each its own tau and gain."""
    from atbmw_tool.models import Signal, StateSpaceModel

    rng = np.random.default_rng(seed)
    out = {}
    for n in names:
        K, tau = rng.uniform(20, 60), rng.uniform(0.01, 0.05)
        out[n] = StateSpaceModel(A=[[0.0, 1.0], [0.0, -1 / tau]], B=[[0.0], [K / tau]],
                                 C=[[1.0, 0.0]], input=Signal("voltage", "V"),
                                 output=Signal("stroke", "mm"))
    return out


def test_coupled_plant_equals_python_controls_feedback_through_the_truss():
    """python-control: the actuators ``append``ed, in negative feedback through the static
    ``G^-1 alpha K_c``; the profile ``X delta``. Same frequency response to 1e-12."""
    import control as ct

    from atbmw_tool.wing.plant import coupled_plant

    nodes, fixed, members = _warren()
    c = condense(_truss(nodes, fixed, members))
    acts = _actuators(c.struts)
    gains = {n: 80.0 + 10 * i for i, n in enumerate(c.struts)}
    alpha = 0.7
    P = coupled_plant(c, acts, gains, coupling=alpha)
    stacked = ct.append(*[ct.ss(m.A, m.B, m.C, m.D) for m in acts.values()])
    load = np.diag([1 / gains[n] for n in c.struts]) @ (alpha * Kc_of(nodes, fixed, members))
    ref = ct.feedback(stacked, ct.ss([], [], [], load), sign=-1)
    w = np.logspace(-1, 3, 7)
    ours = ct.ss(P.A, P.B, P.C, P.D)
    m = len(c.struts)
    for wk in w:
        got, want = ours(1j * wk), ref(1j * wk)
        assert np.abs(got[:m] - want).max() <= 1e-12 * np.abs(want).max()
        assert np.abs(got[m:] - c.profile @ want).max() <= 1e-12 * np.abs(want).max()
    assert P.output_names[:m] == c.struts and P.input_names[0] == "u.D0"


def Kc_of(nodes, fixed, members):
    return independent(nodes, fixed, members)[0]


def test_zero_coupling_is_the_actuators_side_by_side_exactly():
    from atbmw_tool.wing.plant import coupled_plant

    nodes, fixed, members = _warren(n_bays=2)
    c = condense(_truss(nodes, fixed, members))
    acts = _actuators(c.struts, seed=4)
    P = coupled_plant(c, acts, {n: 100.0 for n in c.struts}, coupling=0.0)
    m = acts[c.struts[0]]
    np.testing.assert_array_equal(P.A[:2, :2], m.A)
    assert not P.A[:2, 2:].any() and not P.A[2:, :2].any()
    np.testing.assert_array_equal(P.B[:2, :1], m.B)


@pytest.mark.parametrize("change,match", [
    ("unit", r"members\.D0\.actuator: strut 'D0': its actuator's output is in m, the truss in mm"),
    ("gain", r"members\.D0\.force_gain: strut 'D0': force_gain must be > 0"),
    ("missing", "strut 'D0' has no actuator model or force_gain"),
])
def test_bad_actuators_are_refused_naming_the_strut(change, match):
    from atbmw_tool.models import Signal
    from atbmw_tool.wing.plant import coupled_plant

    nodes, fixed, members = _warren(n_bays=1)
    c = condense(_truss(nodes, fixed, members))
    acts, gains = _actuators(c.struts), {n: 100.0 for n in c.struts}
    if change == "unit":
        acts["D0"] = acts["D0"].replace(output=Signal("stroke", "m"))
    elif change == "gain":
        gains["D0"] = 0.0
    else:
        del gains["D0"]
    with pytest.raises(WingError, match=match):
        coupled_plant(c, acts, gains)
