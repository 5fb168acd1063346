"""The unknown-input estimator: gain K_d by the dual LQR (eq. 15-16) and the filter G_f."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import DesignError
from ..linalg import RiccatiSolution, as_matrix, solve_care
from ..lti.systems import frozen_array

__all__ = ["uie_gain", "LowPassFilter"]


def uie_gain(A, B, C, L, Qd, Rd, W=None) -> tuple[np.ndarray, RiccatiSolution]:
    """UIE gain ``K_d`` fitted to ``K_v'``, with ``K_v = lqr((A - L C)', C', Q_d, R_d)``.

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array
    C : (p, n) array
    L : (n, p) array
        Observer gain.
    Qd : (n, n) array
    Rd : (p, p) array
    W : (n, n) array, optional
        Symmetric positive-definite metric on the state space. None: the paper's
        ``K_d = pinv(B) K_v'``, which depends on the state coordinates (pinv
        minimises the Euclidean norm of the states' numbers). Given: the weighted
        least-squares fit ``K_d = (B' W B)^-1 B' W K_v'``, invariant under
        ``x = T z`` when ``W`` transforms as ``T' W T`` (e.g. the inverse of a
        covariance such as the Kalman ``P``).

    Returns
    -------
    K_d : (m, p) array
    solution : RiccatiSolution
        The checked dual Riccati solution.

    Notes
    -----
    The dual LQR places ``A - L C - K_v' C``; ``K_d`` is the least-squares fit of
    ``B K_d`` to ``K_v'``, so ``A - L C - B K_d C`` must be checked separately.

    Examples
    --------
    >>> import numpy as np
    >>> A, B, C = np.array([[0.0, 1.0], [0.0, -10.0]]), np.array([[0.0], [10.0]]), np.eye(1, 2)
    >>> L = np.array([[20.0], [100.0]])
    >>> K_pinv, _ = uie_gain(A, B, C, L, 1e4 * np.eye(2), np.eye(1))
    >>> K_w, _ = uie_gain(A, B, C, L, 1e4 * np.eye(2), np.eye(1), W=np.eye(2))
    >>> bool(np.allclose(K_pinv, K_w))
    True
    """
    sol = solve_care((A - L @ C).T, C.T, Qd, Rd, name="UIE")
    K_v = sol.K  # (p, n)
    if W is None:
        return np.linalg.pinv(B) @ K_v.T, sol
    BtW = B.T @ W
    try:
        return np.linalg.solve(BtW @ B, BtW @ K_v.T), sol
    except np.linalg.LinAlgError:
        raise DesignError("B' W B is singular: the UIE metric W must be positive definite",
                          field="uie.projection") from None


@dataclass(frozen=True, eq=False)
class LowPassFilter:
    """The UIE filter ``G_f`` as ``x_f' = A_f x_f + B_f u_f``, ``y_f = C_f x_f``.

    Parameters
    ----------
    A_f : (n_f, n_f) array
        The filter's state matrix.
    B_f : (n_f, 1) array
        Its input matrix.
    C_f : (1, n_f) array
        Its output matrix.
    tau : float or None
        Set when the filter is the first-order ``1/(tau s + 1)``.
    """

    # metadata: a spec gives either tau or the three matrices
    A_f: np.ndarray = field(metadata={"spec": "matrix", "unless": ("tau",)})
    B_f: np.ndarray = field(metadata={"spec": "matrix", "unless": ("tau",)})
    C_f: np.ndarray = field(metadata={"spec": "matrix", "unless": ("tau",)})
    tau: float | None = field(default=None, metadata={"spec": "positive"})

    def __post_init__(self) -> None:
        A_f = as_matrix("A_f", self.A_f)
        nf = A_f.shape[0]
        if A_f.shape != (nf, nf):
            raise DesignError(f"A_f must be square, got {A_f.shape}", field="filter.A_f")
        B_f = as_matrix("B_f", self.B_f, (nf, 1))
        C_f = as_matrix("C_f", self.C_f, (1, nf))
        if not np.all(np.linalg.eigvals(A_f).real < 0):
            raise DesignError("the UIE filter must be stable (A_f Hurwitz)", field="filter.A_f")
        for key, val in (("A_f", A_f), ("B_f", B_f), ("C_f", C_f)):
            object.__setattr__(self, key, frozen_array(val))

    @classmethod
    def first_order(cls, tau: float) -> "LowPassFilter":
        """``G_f(s) = 1/(tau s + 1)``; then ``A_f + B_f C_f = 0``."""
        if not (np.isfinite(tau) and tau > 0):
            raise DesignError(f"tau must be a positive time constant in seconds, got {tau}",
                              field="uie.tau", hint="e.g. tau: 0.01")
        return cls(A_f=[[-1.0 / tau]], B_f=[[1.0 / tau]], C_f=[[1.0]], tau=float(tau))

    @classmethod
    def of(cls, A_f=None, B_f=None, C_f=None, tau: float | None = None) -> "LowPassFilter":
        """:meth:`first_order` of ``tau`` when it is given, else the general filter."""
        return cls.first_order(tau) if tau is not None else cls(A_f=A_f, B_f=B_f, C_f=C_f)

    @property
    def order(self) -> int:
        return self.A_f.shape[0]

    def dcgain(self) -> float:
        """``G_f(0)``; condition (a) of Theorem 1 wants it close to (and not above) 1."""
        return float((-self.C_f @ np.linalg.solve(self.A_f, self.B_f))[0, 0])
