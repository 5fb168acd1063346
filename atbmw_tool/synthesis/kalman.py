"""Steady-state Kalman gain of the observer shared by the LQG and the UIE."""

from __future__ import annotations

import numpy as np

from ..linalg import RiccatiSolution, solve_care

__all__ = ["kalman_gain"]


def kalman_gain(A, C, Qn, Rn, G=None) -> tuple[np.ndarray, RiccatiSolution]:
    """Steady-state Kalman gain ``L = P C' Rn^-1`` for ``x' = A x + G w``, ``y = C x + v``.

    Parameters
    ----------
    A : (n, n) array
    C : (p, n) array
    Qn : (g, g) array
        Process-noise intensity.
    Rn : (p, p) array
        Measurement-noise intensity.
    G : (n, g) array, optional
        Noise input matrix; identity by default (noise on every state, the paper's
        form). ``G = B`` (noise entering with the input) makes ``L`` independent of the
        state coordinates: under ``x = T z``, ``L -> T^-1 L`` (the invariant default of
        :mod:`atbmw_tool.synthesis.config`).

    Returns
    -------
    L : (n, p) array
    solution : RiccatiSolution
        The checked filter Riccati solution (``X`` is the error covariance P;
        its ``closed_loop_poles`` are the eigenvalues of ``A - L C``).

    Examples
    --------
    >>> A, C = np.array([[0.0, 1.0], [0.0, -10.0]]), np.array([[1.0, 0.0]])
    >>> L, sol = kalman_gain(A, C, np.diag([5e4, 5e4]), np.eye(1))
    >>> round(float(L[0, 0]), 1)
    223.7
    """
    n = A.shape[0]
    G = np.eye(n) if G is None else G
    sol = solve_care(A.T, C.T, G @ Qn @ G.T, Rn, name="Kalman")
    return sol.K.T, sol
