"""Validated matrices and the linear-algebra checks the designs rest on.

Conventions: every matrix is a 2-D ``float64`` array. Signals elsewhere in the
package are 1-D arrays over time, and state trajectories are ``(n_samples, n_states)``
(time along axis 0).

The CARE's Schur solver is scipy's (:func:`scipy.linalg.solve_continuous_are`), which
:func:`solve_care` checks by its residual; every continuous algebraic Riccati equation of the
designs goes through :func:`solve_care` (the matrix exponential is
:func:`atbmw_tool.lti.discretize.expm`, the zeros and the ranks :mod:`atbmw_tool.lti.zeros`).
scipy.linalg is imported by the functions that call it, not with this module: loading a
spec or a log (every command) needs :func:`as_matrix` only.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .errors import DesignError, DesignFailure

__all__ = [
    "single_blas_thread",
    "one_blas_thread",
    "as_matrix",
    "weight_matrix",
    "is_hurwitz",
    "RiccatiSolution",
    "solve_care",
]

#: Relative CARE residual above which a solution is refined, then rejected.
CARE_RESIDUAL_TOL = 1e-8


def as_matrix(name: str, value, shape: tuple[int | None, int | None] | None = None,
              error=DesignError) -> np.ndarray:
    """Return ``value`` as a finite 2-D float array, or raise naming the matrix.

    Parameters
    ----------
    name : str
        Name of the matrix, used in the error message (``"B"``, ``"Q"``).
    value : array_like
        Scalar, 1-D or 2-D data. A scalar becomes ``(1, 1)``; a 1-D array of
        length k becomes a column ``(k, 1)`` only if ``shape`` asks for one column,
        and a row ``(1, k)`` otherwise.
    shape : tuple of (int or None), optional
        Expected ``(rows, cols)``; ``None`` entries are not checked.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise error("must be a numeric matrix", field=name) from None
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1:
        if shape is not None and shape[1] == 1 and shape[0] != 1:
            arr = arr.reshape(-1, 1)
        else:
            arr = arr.reshape(1, -1)
    elif arr.ndim != 2:
        raise error(f"must be 2-D, got {arr.ndim}-D", field=name)
    if shape is not None:
        want = tuple("n" if s is None else s for s in shape)
        for got, exp in zip(arr.shape, shape):
            if exp is not None and got != exp:
                raise error(f"must have shape {want}, got {arr.shape}", field=name)
    if not np.all(np.isfinite(arr)):
        raise error("contains NaN or Inf", field=name)
    return arr


def weight_matrix(name: str, value, size: int, error=DesignError) -> np.ndarray:
    """A symmetric weight: scalar (times I), diagonal list or full matrix of ``size``.

    Raises if it is not symmetric positive semi-definite.
    """
    arr = np.array(value, dtype=float) if value is not None else None
    if arr is None:
        raise error("is required", field=name)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(size)
    elif arr.ndim == 1:
        if arr.size != size:
            raise error(f"as a diagonal needs {size} entries, got {arr.size}", field=name)
        arr = np.diag(arr)
    arr = as_matrix(name, arr, (size, size), error=error)
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=0.0):
        raise error("must be symmetric", field=name)
    eigs = np.linalg.eigvalsh(arr)
    if eigs.min() < -1e-12 * max(1.0, abs(eigs).max()):
        raise error(f"must be positive semi-definite (smallest eigenvalue {eigs.min():.3g})",
                    field=name, hint="weights must be >= 0")
    return arr


def is_hurwitz(M: np.ndarray) -> bool:
    """True when every eigenvalue of ``M`` has a strictly negative real part."""
    return bool(np.all(np.linalg.eigvals(M).real < 0.0))


@dataclass(frozen=True, eq=False)
class RiccatiSolution:
    """A checked solution of the CARE ``A'X + XA - (XB + S) R^-1 (B'X + S') + Q = 0``.

    Attributes
    ----------
    X : (n, n) array
        Stabilizing solution.
    K : (m, n) array
        Gain ``R^-1 B' X``.
    closed_loop_poles : (n,) complex array
        Eigenvalues of ``A - B K``.
    relative_residual : float
        ``||residual||_F / (||Q||_F + ||A'X + XA||_F + ||X B R^-1 B' X||_F)``.
    refinement_steps : int
        Newton (Kleinman) steps applied after the Schur solve.
    """

    X: np.ndarray
    K: np.ndarray
    closed_loop_poles: np.ndarray
    relative_residual: float
    refinement_steps: int


def _care_residual(A, B, Q, R, X) -> float:
    XB = X @ B
    quad = XB @ np.linalg.solve(R, XB.T)
    lin = A.T @ X + X @ A
    res = lin - quad + Q
    scale = np.linalg.norm(Q) + np.linalg.norm(lin) + np.linalg.norm(quad)
    return float(np.linalg.norm(res) / scale) if scale > 0 else float(np.linalg.norm(res))


def solve_care(A, B, Q, R, *, name: str = "Riccati") -> RiccatiSolution:
    """Solve a continuous algebraic Riccati equation and check the answer.

    The Schur-method solution from :func:`scipy.linalg.solve_continuous_are` is
    polished with Newton-Kleinman steps when its relative residual exceeds
    :data:`CARE_RESIDUAL_TOL`, because the UIE weights (1e8 to 1e10) make the
    equation stiff. The solution is rejected if the residual stays too large or
    ``A - B K`` is not Hurwitz.

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array
    Q : (n, n) array, symmetric positive semi-definite
    R : (m, m) array, symmetric positive definite
    name : str
        Which equation this is, for error messages (``"LQI"``, ``"Kalman"``, ``"UIE"``).
    """
    import scipy.linalg as sla

    n = A.shape[0]
    if np.linalg.eigvalsh(R).min() <= 0:
        raise DesignError(f"{name}: R must be positive definite", hint="use a weight r > 0")
    try:
        X = sla.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignFailure(
            f"{name} Riccati equation has no stabilizing solution ({exc})",
            hint="check controllability/detectability and that the weights are positive",
        ) from None
    X = 0.5 * (X + X.T)
    residual = _care_residual(A, B, Q, R, X)
    steps = 0
    while residual > CARE_RESIDUAL_TOL and steps < 20:
        K = np.linalg.solve(R, B.T @ X)
        Acl = A - B @ K
        X_new = sla.solve_continuous_lyapunov(Acl.T, -(Q + K.T @ R @ K))
        X_new = 0.5 * (X_new + X_new.T)
        new_res = _care_residual(A, B, Q, R, X_new)
        steps += 1
        if not np.all(np.isfinite(X_new)) or new_res >= residual:
            break
        X, residual = X_new, new_res
    K = np.linalg.solve(R, B.T @ X)
    poles = np.linalg.eigvals(A - B @ K)
    if residual > 1e-6:
        raise DesignFailure(
            f"{name} Riccati solution is inaccurate (relative residual {residual:.2e})",
            hint="the weights may be too far apart; rescale the model or the weights",
        )
    if not np.all(poles.real < 0):
        raise DesignFailure(
            f"{name} Riccati solution is not stabilizing (pole at {poles[np.argmax(poles.real)]:.4g})",
            hint="check controllability/detectability of the pair",
        )
    return RiccatiSolution(X=X, K=K, closed_loop_poles=poles, relative_residual=residual,
                           refinement_steps=steps)


def single_blas_thread(fn):
    """Run ``fn`` with BLAS limited to one thread (a decorator).

    Identification, set-up and design multiply small matrices (the matrix exponentials of a
    few states); for those, OpenBLAS's thread pool costs far more than it gains (measured
    22 ms per 3x3 ``expm`` on a loaded 2-core machine, against well under 1 ms
    single-threaded).
    """

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with one_blas_thread():
            return fn(*args, **kwargs)

    return wrapper


def one_blas_thread():
    """A context in which BLAS runs on one thread (see :func:`single_blas_thread`)."""
    return _blas_controller().limit(limits=1, user_api="blas")


@functools.cache
def _blas_controller():
    # Inspecting the loaded libraries is the slow part of threadpoolctl; do it once.
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()
