import numpy as np
import pytest
import scipy.linalg as sla

from atbmw_tool.errors import DesignError, DesignFailure
from atbmw_tool.linalg import (as_matrix, controllability, is_hurwitz, observability, solve_care,
                               transmission_zeros, weight_matrix)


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
