"""LQR with integral action in the paper's (and MATLAB ``lqi``'s) sign convention.

The integrator state obeys ``x_w' = r - y`` and the control law is
``u_c = -K_x x - K_w x_w + K_r r``. python-control's ``lqr(..., integral_action=C)``
integrates ``+C x`` instead, which flips the sign of ``K_w``; this module builds the
augmentation itself.
"""

from __future__ import annotations

import numpy as np

from ..errors import DesignError
from ..linalg import RiccatiSolution, solve_care
from ..lti.freqresp import frequency_response

__all__ = ["augment_integral", "lqi_gains", "feedforward_gain"]


def augment_integral(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The integral-action augmentation ``A_a = [[A, 0], [-C, 0]]``, ``B_a = [[B], [0]]``.

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array
    C : (p, n) array

    Returns
    -------
    A_a : (n + p, n + p) array
    B_a : (n + p, m) array
    """
    n, p, m = A.shape[0], C.shape[0], B.shape[1]
    A_a = np.block([[A, np.zeros((n, p))], [-C, np.zeros((p, p))]])
    B_a = np.vstack([B, np.zeros((p, m))])
    return A_a, B_a


def lqi_gains(A, B, C, Q, R) -> tuple[np.ndarray, np.ndarray, RiccatiSolution]:
    """State-feedback and integral gains minimising ``int z'Qz + u'Ru`` over ``z = [x; x_w]``.

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array
    C : (p, n) array
    Q : (n + p, n + p) array
    R : (m, m) array

    Returns
    -------
    K_x : (m, n) array
    K_w : (m, p) array
        Negative for a positive-gain plant, because ``x_w`` integrates ``r - y``.
    solution : RiccatiSolution
        The checked Riccati solution on the augmented pair.
    """
    A_a, B_a = augment_integral(A, B, C)
    sol = solve_care(A_a, B_a, Q, R, name="LQI")
    n = A.shape[0]
    return sol.K[:, :n], sol.K[:, n:], sol


def feedforward_gain(A, B, C, K_x) -> np.ndarray:
    """Static feed-forward ``K_r = -(C (A - B K_x)^-1 B)^-1``.

    It makes ``r -> y`` unity at steady state without the integrator.

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array
    C : (p, n) array with p == m
    K_x : (m, n) array

    Returns
    -------
    K_r : (m, p) array
    """
    # K_r is the inverse of the DC gain -C (A - B K_x)^-1 B of the state-feedback loop
    dc = frequency_response(A - B @ K_x, B, C, np.zeros((C.shape[0], B.shape[1])), [0.0])[0].real
    if not (np.all(np.isfinite(dc)) and np.linalg.det(dc) != 0):
        raise DesignError(
            "feed-forward gain K_r is undefined: C (A - B K_x)^-1 B is singular",
            hint="the state-feedback loop has a zero at s = 0",
        )
    return np.linalg.inv(dc)
