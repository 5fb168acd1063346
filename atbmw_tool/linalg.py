"""Validated matrices and the linear-algebra checks the designs rest on.

Conventions: every matrix is a 2-D ``float64`` array. Signals elsewhere in the
package are 1-D arrays over time, and state trajectories are ``(n_samples, n_states)``
(time along axis 0).

scipy.linalg is imported by the functions that call it, not with this module: loading a
spec or a log (every command) needs :func:`as_matrix` only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import DesignError, DesignFailure

__all__ = [
    "as_matrix",
    "weight_matrix",
    "expm",
    "controllability",
    "observability",
    "transmission_zeros",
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


#: Largest 1-norm of ``M`` :func:`expm` accepts (``M = A dt``: 1e3 s^-1 poles at 1 kHz are 1).
_EXPM_NORM_LIMIT = 1e100


def expm(M) -> np.ndarray:
    """Matrix exponential of one square matrix or of a stack ``(b, n, n)``, numpy only.

    Scaling and squaring of a degree-18 Taylor sum: each matrix is scaled by its own
    ``2^-s`` to a 1-norm <= 1, where the truncation error is below ``1/19! = 8e-18``
    relative, and squared back ``s`` times, so a matrix's result does not depend on the
    others of the stack. It agrees with :func:`scipy.linalg.expm` to rounding (the tests
    compare them) without importing scipy.linalg, whose import costs a command more than
    its ZOH discretizations (about 0.3 s against tens of microseconds); and scipy's stacked
    ``expm`` loops in Python (0.4 ms per 3x3 matrix measured) where this costs a few
    microseconds.

    Parameters
    ----------
    M : (n, n) or (b, n, n) array_like

    Returns
    -------
    array of the shape of ``M``

    Examples
    --------
    >>> from scipy.linalg import expm as scipy_expm
    >>> M = np.array([[0.0, 1.0], [-2.0, -3.0]]) * 0.7
    >>> bool(np.allclose(expm(M), scipy_expm(M), rtol=1e-14, atol=1e-15))
    True
    >>> expm(np.zeros((3, 2, 2))).shape
    (3, 2, 2)
    """
    M = np.asarray(M, dtype=float)
    if M.ndim == 2:
        return expm(M[None])[0]
    if M.ndim != 3 or M.shape[1] != M.shape[2]:
        raise ValueError(f"expm needs square matrices, got shape {M.shape}")
    b, n, _ = M.shape
    if b == 0 or n == 0:
        return np.zeros_like(M)
    norm = np.abs(M).sum(axis=1).max(axis=1)
    if not np.all(np.isfinite(norm)):
        raise ValueError("expm: the matrix contains NaN or Inf")
    if np.any(norm > _EXPM_NORM_LIMIT):
        # 2^-s would flush the matrix's small entries to zero and the squarings return
        # garbage; such a matrix times a sample time means a wrong dt or wrong units.
        raise DesignError(f"the matrix exponential of a matrix of norm {norm.max():.3g} (over "
                          f"{_EXPM_NORM_LIMIT:.0e}) is not representable",
                          hint="check the sample time and the model's units")
    with np.errstate(divide="ignore"):
        s = np.where(norm > 1.0, np.ceil(np.log2(np.where(norm > 1.0, norm, 1.0))), 0.0).astype(int)
    X = np.ldexp(M, -s[:, None, None])  # M / 2^s without overflowing 2^s
    eye = np.broadcast_to(np.eye(n), (b, n, n))
    E = eye + X / 18.0
    for k in range(17, 0, -1):
        E = eye + (X @ E) / k
    for step in range(int(s.max(initial=0))):
        sq = s > step
        E[sq] = E[sq] @ E[sq]
    return E


def _gramian_like_rank(M: np.ndarray, n: int) -> tuple[int, float]:
    """Numerical rank of ``M`` (n rows) and the condition number of its n largest singular values."""
    import scipy.linalg as sla

    sv = sla.svdvals(M)
    tol = max(M.shape) * np.finfo(float).eps * (sv[0] if sv.size else 0.0)
    rank = int(np.sum(sv > tol))
    cond = float(sv[0] / sv[n - 1]) if sv.size >= n and sv[n - 1] > 0 else float("inf")
    return rank, cond


def _balanced(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # Diagonal scaling only makes the condition number meaningful across unit choices.
    import scipy.linalg as sla

    _, (scale, _perm) = sla.matrix_balance(A, permute=False, separate=True)
    T = np.diag(scale)
    Ti = np.diag(1.0 / scale)
    return Ti @ A @ T, Ti @ B


def controllability(A: np.ndarray, B: np.ndarray) -> tuple[bool, float]:
    """Whether (A, B) is controllable, and the condition number of its controllability matrix.

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array

    Returns
    -------
    controllable : bool
    condition : float
        ``sigma_max / sigma_n`` of ``[B, AB, ..., A^(n-1) B]`` after diagonal balancing.
        Values above ~1e12 mean the pair is nearly uncontrollable.
    """
    import scipy.linalg as sla

    n = A.shape[0]
    Ab, Bb = _balanced(A, B)
    cols = [Bb]
    for _ in range(n - 1):
        cols.append(Ab @ cols[-1])
    M = np.hstack(cols)
    rank, cond = _gramian_like_rank(M, n)
    # The PBH test is the robust yes/no; the Krylov matrix gives the condition number.
    pbh_ok = True
    for lam in np.linalg.eigvals(A):
        sv = sla.svdvals(np.hstack([lam * np.eye(n) - A, B]))
        if sv[-1] <= 1e-10 * max(1.0, sv[0]):
            pbh_ok = False
            break
    return bool(rank == n and pbh_ok), cond


def observability(A: np.ndarray, C: np.ndarray) -> tuple[bool, float]:
    """Whether (C, A) is observable, and the condition number (see :func:`controllability`)."""
    return controllability(A.T, C.T)


def transmission_zeros(A, B, C, D) -> np.ndarray:
    """Finite invariant zeros of (A, B, C, D), square systems.

    The finite generalized eigenvalues of the Rosenbrock pencil
    ``[[A, B], [C, D]] - s [[I, 0], [0, 0]]``. A SISO system (every one the designs and
    margins meet) is reduced with numpy alone (:func:`_siso_zeros`); a MIMO one, and a SISO
    one whose feedthrough is tiny but not zero, go to scipy's QZ. Zeros beyond ``1e10`` in
    magnitude count as infinite.
    """
    n = A.shape[0]
    m = B.shape[1]
    p = C.shape[0]
    if n + p != n + m:
        raise DesignError("transmission zeros are computed for square systems only")
    z = None if m != 1 else _siso_zeros(np.asarray(A, float), np.asarray(B, float)[:, 0],
                                        np.asarray(C, float)[0], float(np.asarray(D, float)[0, 0]))
    if z is not None:
        return np.sort_complex(z[np.isfinite(z) & (np.abs(z) < _INFINITE_ZERO)].astype(complex))
    import scipy.linalg as sla

    M = np.block([[A, B], [C, D]])
    N = np.zeros((n + p, n + m))
    N[:n, :n] = np.eye(n)
    alpha, beta = sla.eigvals(M, N, homogeneous_eigvals=True)
    finite = np.abs(beta) > 1e-10 * np.maximum(np.abs(alpha), 1.0)
    return np.sort_complex(alpha[finite] / beta[finite])


#: A zero of larger magnitude is taken as one at infinity (a rounding artefact of a
#: relative degree, or of a feedthrough that is zero to rounding).
_INFINITE_ZERO = 1e10
#: A feedthrough below this times ``||B|| ||C|| / max(||A||, 1)`` goes to QZ: ``A - B C / D``
#: would be dominated by ``B C / D`` and lose the finite zeros to rounding.
_SMALL_FEEDTHROUGH = 1e-8
#: ``|C B| <= this * ||C|| ||B||`` counts as zero when the relative degree is read off: the
#: zero it would give lies beyond ``||A|| / this`` (infinite at ``||A|| ~ 1``); 1e-12 took
#: rounding left by two deflations for a relative degree one (tested against QZ).
_REL_DEGREE_TOL = 1e-10


def _siso_zeros(A: np.ndarray, b: np.ndarray, c: np.ndarray, d: float) -> np.ndarray:
    """Invariant zeros of a SISO system by orthogonal deflation of its relative degree.

    With ``d != 0`` the zeros are the eigenvalues of ``A - b c / d``. Otherwise a
    Householder reflection puts ``b`` on the last state: ``x1' = A11 x1 + a12 x2``,
    ``x2' = a21 x1 + a22 x2 + beta u``, ``y = c1 x1 + c2 x2``. When ``c2 = c b / |b|`` is
    nonzero (relative degree one) the zeros are the eigenvalues of ``A11 - a12 c1 / c2``;
    when it is zero, ``u`` steers ``x2`` freely, so the zeros are those of
    ``(A11, a12, c1, 0)``, one state fewer: the same step again (Emami-Naeini and Van
    Dooren's reduction, 1982, for one input and one output). ``None`` when ``d`` is too small
    for ``A - b c / d`` to keep the finite zeros (the caller uses QZ then).
    """
    while True:
        n = A.shape[0]
        if n == 0:
            return np.zeros(0, complex)
        nb, nc = np.linalg.norm(b), np.linalg.norm(c)
        if d != 0.0:
            if abs(d) < _SMALL_FEEDTHROUGH * nb * nc / max(np.linalg.norm(A, 1), 1.0):
                return None  # A - b c / d would drown the finite zeros: the pencil's QZ
            return np.linalg.eigvals(A - np.outer(b, c) / d)
        if nb == 0.0 or nc == 0.0:
            return np.zeros(0, complex)  # a transfer that is identically zero has no zeros
        v = b.copy()
        v[-1] += np.copysign(nb, b[-1])
        v /= np.linalg.norm(v)
        H = np.eye(n) - 2.0 * np.outer(v, v)
        At, ct = H @ A @ H, c @ H
        if abs(ct[-1]) > _REL_DEGREE_TOL * nc:
            return np.linalg.eigvals(At[:-1, :-1] - np.outer(At[:-1, -1], ct[:-1]) / ct[-1])
        A, b, c, d = At[:-1, :-1], At[:-1, -1], ct[:-1], 0.0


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
