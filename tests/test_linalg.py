import numpy as np
import pytest
import scipy.linalg as sla

from atbmw_tool.errors import DesignError, DesignFailure
from atbmw_tool.linalg import as_matrix, is_hurwitz, solve_care, weight_matrix
from atbmw_tool.lti.zeros import controllability, observability, transmission_zeros


def test_as_matrix_names_matrix_and_shape():
    with pytest.raises(DesignError, match=r"B: must have shape \(2, 'n'\), got \(3, 1\)"):
        as_matrix("B", [[1], [2], [3]], (2, None))
    with pytest.raises(DesignError, match="Q: contains NaN or Inf"):
        as_matrix("Q", [[1, np.nan]])
    with pytest.raises(DesignError, match="must be a numeric matrix"):
        as_matrix("A", [[1, 2], [3]])
    assert as_matrix("B", [1, 2], (2, 1)).shape == (2, 1)
    assert as_matrix("K", [1, 2]).shape == (1, 2)


def test_weight_matrix_forms():
    np.testing.assert_array_equal(weight_matrix("q", 3.0, 2), 3 * np.eye(2))
    np.testing.assert_array_equal(weight_matrix("q", [1, 2], 2), np.diag([1, 2]))
    full = [[2, 1], [1, 2]]
    np.testing.assert_array_equal(weight_matrix("q", full, 2), full)
    with pytest.raises(DesignError, match="symmetric"):
        weight_matrix("q", [[1, 2], [0, 1]], 2)
    with pytest.raises(DesignError, match="positive semi-definite"):
        weight_matrix("q", [1, -1], 2)
    with pytest.raises(DesignError, match="needs 3 entries"):
        weight_matrix("q", [1, 2], 3)


def test_controllability_and_observability():
    A = np.array([[0.0, 1.0], [0.0, -1.0]])
    assert controllability(A, np.array([[0.0], [1.0]]))[0]
    # B along an eigenvector of A: only one mode reachable.
    ok, cond = controllability(np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]))
    assert not ok and cond > 1e12
    assert observability(A, np.array([[1.0, 0.0]]))[0]
    assert not observability(np.diag([-1.0, -2.0]), np.array([[0.0, 1.0]]))[0]


def test_transmission_zeros_closed_form():
    # companion model: zero at a22 - b2/b1
    a21, a22, b1, b2 = 0.0006, -14.75, 0.099, 11.36
    A = np.array([[0, 1], [a21, a22]])
    z = transmission_zeros(A, np.array([[b1], [b2]]), np.array([[1.0, 0]]), np.zeros((1, 1)))
    assert z.size == 1
    assert z[0].real == pytest.approx(a22 - b2 / b1, rel=1e-10)
    # b1 = 0: no finite zero
    z = transmission_zeros(A, np.array([[0.0], [b2]]), np.array([[1.0, 0]]), np.zeros((1, 1)))
    assert z.size == 0


def test_solve_care_matches_scipy_and_checks(rng):
    for _ in range(10):
        n = 3
        A = rng.normal(size=(n, n))
        B = rng.normal(size=(n, 1))
        Q = np.diag(rng.uniform(0.1, 10, n))
        R = np.eye(1)
        sol = solve_care(A, B, Q, R)
        X = sla.solve_continuous_are(A, B, Q, R)
        np.testing.assert_allclose(sol.X, X, rtol=1e-8, atol=1e-10)
        assert sol.relative_residual < 1e-12
        assert is_hurwitz(A - B @ sol.K)


def test_solve_care_stiff_weights_have_small_residual():
    # The dual UIE problem of Table V, actuator L: qd = 3.16e10.
    A = np.array([[-223.63, 1.0], [3.34 - 4.26, -56.18]])
    C = np.array([[1.0, 0.0]])
    sol = solve_care(A.T, C.T, 3.16e10 * np.eye(2), np.eye(1), name="UIE")
    assert sol.relative_residual < 1e-12
    assert np.all(sol.closed_loop_poles.real < 0)


def test_solve_care_rejects_unstabilizable():
    A = np.diag([1.0, -1.0])
    B = np.array([[0.0], [1.0]])  # unstable mode unreachable
    with pytest.raises(DesignFailure, match="LQI"):
        solve_care(A, B, np.eye(2), np.eye(1), name="LQI")
    with pytest.raises(DesignError, match="R must be positive definite"):
        solve_care(A, B, np.eye(2), np.zeros((1, 1)))


def _qz_zeros(A, B, C, D):
    """Finite zeros from scipy's QZ on the Rosenbrock pencil (the independent oracle)."""
    n = A.shape[0]
    M = np.block([[A, B], [C, D]])
    N = np.zeros((n + 1, n + 1))
    N[:n, :n] = np.eye(n)
    alpha, beta = sla.eigvals(M, N, homogeneous_eigvals=True)
    finite = np.abs(beta) > 1e-10 * np.maximum(np.abs(alpha), 1.0)
    return alpha[finite] / beta[finite]


def _matched_error(z, truth):
    """Largest relative distance of each true zero to its nearest computed one (each used once)."""
    z, worst = list(z), 0.0
    for t in truth:
        k = int(np.argmin(np.abs(np.array(z) - t)))
        worst = max(worst, abs(z.pop(k) - t) / max(abs(t), 1.0))
    return worst


@pytest.mark.parametrize("rel_degree", [0, 1, 2, 3])
def test_siso_zeros_match_the_numerator_roots_as_closely_as_qz(rel_degree):
    """Random SISO systems in rotated and scaled coordinates, relative degree 0-3: the zeros
    below 1e4 are the numerator's roots (known by construction), to the accuracy of scipy's QZ
    on the same pencil or better, and the same number of them."""
    rng = np.random.default_rng(7 + rel_degree)
    ours, qz = [], []
    for _ in range(60):
        n = int(rng.integers(max(rel_degree, 1), 8))
        roots = rng.normal(size=n - rel_degree) * 10
        num = np.atleast_1d(np.poly(roots)) * rng.uniform(0.1, 10)
        den = np.poly(rng.normal(size=n) * 10)
        # controllable canonical form, then a random orthogonal-times-diagonal change of basis
        A = np.zeros((n, n))
        A[0] = -den[1:]
        A[1:, :-1] = np.eye(n - 1)
        b = np.zeros((n, 1))
        b[0, 0] = 1.0
        full = np.concatenate([np.zeros(n + 1 - num.size), num])
        d = full[0]
        c = (full[1:] - d * den[1:])[None, :]
        Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        T = Q @ np.diag(rng.uniform(0.5, 2.0, n))
        At, bt, ct = np.linalg.solve(T, A @ T), np.linalg.solve(T, b), c @ T
        z = transmission_zeros(At, bt, ct, np.array([[d]]))
        zq = _qz_zeros(At, bt, ct, np.array([[d]]))
        z, zq = z[np.abs(z) < 1e4], zq[np.abs(zq) < 1e4]
        assert z.size == roots.size == zq.size
        ours.append(_matched_error(z, roots))
        qz.append(_matched_error(zq, roots))
    assert np.median(ours) < 1e-10
    assert np.median(ours) <= 2 * np.median(qz) + 1e-13
    assert max(ours) <= 10 * max(qz) + 1e-10


def test_mimo_zeros_still_use_the_pencil():
    """A square 2x2 system: diag(1/(s+1), (s+3)/(s+2)) has its zero at -3."""
    A = np.diag([-1.0, -2.0])
    B, C, D = np.eye(2), np.diag([1.0, 1.0]), np.diag([0.0, 1.0])
    np.testing.assert_allclose(transmission_zeros(A, B, C, D), [-3.0], rtol=1e-12)


def test_expm_matches_scipy_on_stiff_and_stacked_matrices():
    """The matrix exponential is scipy's, also through the stack and the checks: random
    matrices of norm up to ~100, stable ones of norm up to ~1e5 (many squarings), a stiff
    block like the UIE designs' discretizations, a defective (Jordan) block, and a stack whose
    members need different scalings, each member as if alone."""
    from atbmw_tool.lti.discretize import expm

    rng = np.random.default_rng(3)
    cases = [rng.normal(size=(n, n)) * s for n in (1, 3, 6, 10) for s in (1e-3, 0.7, 10.0)]
    for n in (2, 5, 8):
        G = rng.normal(size=(n, n))
        cases += [-(G @ G.T + np.eye(n)) * s + rng.normal(size=(n, n)) for s in (1e2, 1e4)]
    cases.append(np.array([[-1e4, 1e3, 0.0], [0.0, -5.0, 1.0], [0.0, 0.0, -1e-3]]) * 1e-3)
    cases.append(np.array([[-2.0, 1.0, 0.0], [0.0, -2.0, 1.0], [0.0, 0.0, -2.0]]))
    for M in cases:
        ref = sla.expm(M)
        scale = max(np.abs(ref).max(), 1e-300)
        growth = max(1.0, np.abs(M).sum(0).max()) ** 0.5
        assert np.abs(expm(M) - ref).max() <= 1e-12 * scale * growth
    stack = np.stack([rng.normal(size=(4, 4)) * s for s in (0.1, 5.0, 200.0)])
    for M, E in zip(stack, expm(stack)):
        ref = sla.expm(M)
        np.testing.assert_allclose(E, ref, rtol=1e-11, atol=1e-13 * np.abs(ref).max())
    with pytest.raises(ValueError, match="square"):
        expm(np.zeros((2, 3)))


def test_siso_zeros_with_a_tiny_feedthrough_are_the_pencils():
    """(s+3)/((s+1)(s+2)) + d: a feedthrough of 1e-20..1e-12 would drown A - b c / d in
    b c / d; the compressed pencil keeps the zero at -3 (d = 1: the zeros of s^2 + 4 s + 5)."""
    A = np.array([[-3.0, -2.0], [1.0, 0.0]])
    B, C = np.array([[1.0], [0.0]]), np.array([[1.0, 3.0]])
    for d in (1e-20, 1e-14, 1e-12):
        z = transmission_zeros(A, B, C, np.array([[d]]))
        np.testing.assert_allclose(z[np.abs(z) < 1e4], [-3.0], rtol=1e-9)
    # d = 1: the zeros of s^2 + 4 s + 5, i.e. -2 +- 1j
    np.testing.assert_allclose(transmission_zeros(A, B, C, np.array([[1.0]])),
                               [-2 - 1j, -2 + 1j], rtol=1e-12)


def test_expm_refuses_a_norm_it_cannot_scale():
    from atbmw_tool.lti.discretize import expm

    with pytest.raises(DesignError, match="not representable"):
        expm(np.array([[-1e308, 0.0], [0.0, -100.0]]))


# scipy's own CARE benchmark cases (scipy/linalg/tests/test_solvers.py, TestSolveContinuousAre:
# Benner, Laub and Mehrmann's CAREX collection with default parameters), the ones that need no
# data file and that scipy passes, with scipy's per-case accuracy (decimals of the residual
# XA + A'X - XB R^-1 B'X + Q): solve_care wraps solve_continuous_are and may only polish it.
_CAREX = [
    (0, np.diag([1.], 1), np.array([[0], [1]]), np.diag([1., 2.]), 1, 14),
    (1, np.array([[4, 3], [-4.5, -3.5]]), np.array([[1], [-1]]), np.array([[9, 6], [6, 4.]]), 1,
     12),
    (2, np.array([[0, 1, 0, 0], [0, -1.89, 0.39, -5.53], [0, -0.034, -2.98, 2.43],
                  [0.034, -0.0011, -0.99, -0.21]]),
     np.array([[0, 0], [0.36, -1.6], [-0.95, -0.032], [0.03, 0]]),
     np.array([[2.313, 2.727, 0.688, 0.023], [2.727, 4.271, 1.148, 0.323],
               [0.688, 1.148, 0.313, 0.102], [0.023, 0.323, 0.102, 0.083]]), np.eye(2), 13),
    (3, np.array([[-0.991, 0.529, 0, 0, 0, 0, 0, 0], [0.522, -1.051, 0.596, 0, 0, 0, 0, 0],
                  [0, 0.522, -1.118, 0.596, 0, 0, 0, 0], [0, 0, 0.522, -1.548, 0.718, 0, 0, 0],
                  [0, 0, 0, 0.922, -1.64, 0.799, 0, 0], [0, 0, 0, 0, 0.922, -1.721, 0.901, 0],
                  [0, 0, 0, 0, 0, 0.922, -1.823, 1.021], [0, 0, 0, 0, 0, 0, 0.922, -1.943]]),
     np.array([[3.84, 4.00, 37.60, 3.08, 2.36, 2.88, 3.08, 3.00],
               [-2.88, -3.04, -2.80, -2.32, -3.32, -3.82, -4.12, -3.96]]).T * 0.001,
     np.array([[1.0, 0, 0, 0, 0.5, 0, 0, 0.1], [0, 1.0, 0, 0, 0.1, 0, 0, 0],
               [0, 0, 1.0, 0, 0, 0.5, 0, 0], [0, 0, 0, 1.0, 0, 0, 0, 0],
               [0.5, 0.1, 0, 0, 0.1, 0, 0, 0], [0, 0, 0.5, 0, 0, 0.1, 0, 0],
               [0, 0, 0, 0, 0, 0, 0.1, 0], [0.1, 0, 0, 0, 0, 0, 0, 0.1]]), np.eye(2), 14),
    (4, np.array([[-4.019, 5.120, 0., 0., -2.082, 0., 0., 0., 0.870],
                  [-0.346, 0.986, 0., 0., -2.340, 0., 0., 0., 0.970],
                  [-7.909, 15.407, -4.069, 0., -6.450, 0., 0., 0., 2.680],
                  [-21.816, 35.606, -0.339, -3.870, -17.800, 0., 0., 0., 7.390],
                  [-60.196, 98.188, -7.907, 0.340, -53.008, 0., 0., 0., 20.400],
                  [0, 0, 0, 0, 94.000, -147.200, 0., 53.200, 0.],
                  [0, 0, 0, 0, 0, 94.000, -147.200, 0, 0],
                  [0, 0, 0, 0, 0, 12.800, 0.000, -31.600, 0],
                  [0, 0, 0, 0, 12.800, 0.000, 0.000, 18.800, -31.600]]),
     np.array([[0.010, -0.011, -0.151], [0.003, -0.021, 0.000], [0.009, -0.059, 0.000],
               [0.024, -0.162, 0.000], [0.068, -0.445, 0.000], [0.000, 0.000, 0.000],
               [0.000, 0.000, 0.000], [0.000, 0.000, 0.000], [0.000, 0.000, 0.000]]),
     np.eye(9), np.eye(3), 11),
    (7, np.diag([-0.1, -0.02]), np.array([[0.100, 0.000], [0.001, 0.010]]),
     np.array([[100, 1000], [1000, 10000]]), np.ones((2, 2)) + np.diag([1e-6, 0]), 5),
    (8, np.array([[0, 1e6], [0, 0]]), np.array([[0], [1.]]), np.eye(2), 1., 7),
    (9, np.array([[1.0000001, 1], [1., 1.0000001]]), np.eye(2), np.eye(2), np.eye(2), 14),
    (12, np.array([[0, 0.4, 0, 0], [0, 0, 0.345, 0], [0, -0.524e6, -0.465e6, 0.262e6],
                   [0, 0, 0, -1e6]]), np.array([[0, 0, 0, 1e6]]).T, np.diag([1., 0, 1, 0]), 1.,
     9),
    (13, np.array([[-1e-6, 1, 0, 0], [-1, -1e-6, 0, 0], [0, 0, 1e-6, 1], [0, 0, -1, 1e-6]]),
     np.ones((4, 1)), np.ones((4, 4)), 1., 14),
    (15, np.eye(64, k=-1) - 2.0 * np.eye(64) + np.eye(64, k=1)
     + np.rot90(np.diag(np.r_[1.0, np.zeros(62), 1.0])), np.eye(64), np.eye(64), np.eye(64), 14),
]


@pytest.mark.parametrize("case", _CAREX, ids=[f"carex{c[0] + 1}" for c in _CAREX])
def test_solve_care_on_scipys_carex_cases(case):
    _, A, B, Q, R, decimals = case
    A, B, Q = (np.asarray(M, dtype=float) for M in (A, B, Q))
    R = np.atleast_2d(np.asarray(R, dtype=float))
    sol = solve_care(A, B, Q, R)
    X = sol.X
    res = X @ A + A.T @ X + Q - (X @ B) @ np.linalg.solve(R, (X @ B).T)
    np.testing.assert_array_almost_equal(res, np.zeros_like(res), decimal=decimals)
    assert np.all(sol.closed_loop_poles.real < 0)
