"""Validated matrices and the linear-algebra checks the designs rest on.

Conventions: every matrix is a 2-D ``float64`` array. Signals elsewhere in the
package are 1-D arrays over time, and state trajectories are ``(n_samples, n_states)``
(time along axis 0).

The numerics are scipy's: the matrix exponential (:func:`scipy.linalg.expm`), the QZ of
the zeros' pencil (:func:`scipy.linalg.eigvals`) and the CARE's Schur solver
(:func:`scipy.linalg.solve_continuous_are`), which :func:`solve_care` checks by its residual;
every continuous algebraic Riccati equation of the designs goes through :func:`solve_care`.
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
    """Matrix exponential of a square matrix or of a stack ``(..., n, n)`` of them.

    :func:`scipy.linalg.expm`: Al-Mohy and Higham's scaling and squaring of Pade
    approximants (2009), which picks the degree and the scaling from norms of powers of
    each matrix (so one matrix of a stack does not change another's result) and recomputes
    the diagonal and first off-diagonal of a triangular matrix exactly at every squaring.

    Parameters
    ----------
    M : (..., n, n) array_like
        Real or complex. A real (or integer) input gives a float64 result, a complex one a
        complex128 result.

    Returns
    -------
    ndarray of the shape of ``M``

    Raises
    ------
    ValueError
        ``M`` is not a square matrix or a stack of them, or contains NaN or Inf.
    DesignError
        A matrix's 1-norm is above ``1e100``. In this package ``M`` is ``A dt``, so such a
        norm means a wrong sample time or wrong units; and the scaling would take more than
        330 squarings, each compounding the rounding of the one before.

    Examples
    --------
    Laub's example, ``exp`` of a matrix with eigenvalues -1 and -39 (the closed form is
    Burkardt's test 3):

    >>> A = np.array([[0.0, 1.0], [-39.0, -40.0]])
    >>> exact = np.array([[39 * np.exp(-1) - np.exp(-39), np.exp(-1) - np.exp(-39)],
    ...                   [39 * (np.exp(-39) - np.exp(-1)), 39 * np.exp(-39) - np.exp(-1)]]) / 38
    >>> bool(np.allclose(expm(A), exact, rtol=1e-13, atol=0))
    True

    A rotation generator: a complex input keeps its imaginary part.

    >>> E = expm(np.array([[0.0, 1j * np.pi / 2], [1j * np.pi / 2, 0.0]]))
    >>> np.round(E, 12) + 0.0
    array([[0.+0.j, 0.+1.j],
           [0.+1.j, 0.+0.j]])
    >>> expm(np.zeros((3, 2, 2))).shape
    (3, 2, 2)
    """
    M = np.asarray(M)
    M = M.astype(complex if np.iscomplexobj(M) else float, copy=False)
    if M.ndim < 2 or M.shape[-1] != M.shape[-2]:
        raise ValueError(f"expm needs square matrices, got shape {M.shape}")
    if M.size == 0:
        return np.zeros_like(M)
    norm = np.abs(M).sum(axis=-2).max(axis=-1)
    if not np.all(np.isfinite(norm)):
        raise ValueError("expm: the matrix contains NaN or Inf")
    if np.any(norm > _EXPM_NORM_LIMIT):
        raise DesignError(f"the matrix exponential of a matrix of norm {norm.max():.3g} (over "
                          f"{_EXPM_NORM_LIMIT:.0e}) is not representable",
                          hint="check the sample time and the model's units")
    import scipy.linalg as sla

    return sla.expm(M)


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
    """Finite invariant zeros of a square system (A, B, C, D).

    The zeros are the finite generalized eigenvalues of the Rosenbrock pencil
    ``[[A, B], [C, D]] - s [[I, 0], [0, 0]]``. A QZ of that pencil alone cannot tell its
    infinite eigenvalues from finite ones: a SISO relative degree ``r`` is an infinite
    eigenvalue with a Jordan block of order ``r + 1``, whose computed values scatter to
    about ``||A|| eps^(-1/(r+1))`` (``r = 8``: some 60 times ``||A||``), where genuine zeros
    also lie. So the pencil is first balanced (a diagonal similarity of ``[[A, B], [C, D]]``
    by powers of two, exact, which leaves ``[[I, 0], [0, 0]]`` unchanged) and compressed to
    a system with the same finite zeros and an invertible feedthrough by Emami-Naeini and
    Van Dooren's reduction (1982), as SLICOT ``AB08ND`` does: orthogonal transformations
    whose rank decisions count the singular values above ``10 (n+p)(n+m) eps`` times the
    balanced system matrix's Frobenius norm (:data:`_RANK_TOL`). The QZ of the
    compressed pencil has only finite eigenvalues: they are the zeros, and they say which
    eigenvalues of the QZ of the whole balanced pencil (homogeneous, ``alpha / beta``) are
    finite. Those are returned, as they keep digits the compression's rounding loses
    (:func:`_matching_eigenvalues`; the QZ of the pencil as given is also searched, which
    is the more accurate of the two on some ill-conditioned zeros).

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    C : (m, n) array_like
    D : (m, m) array_like

    Returns
    -------
    (k,) complex ndarray
        The zeros, sorted (:func:`numpy.sort_complex`), ``k <= n``; for a SISO system
        ``k`` is ``n`` minus the relative degree (when ``(A, B, C)`` is minimal).

    Raises
    ------
    DesignError
        The system is not square (``p != m``).
    DesignFailure
        The reduction's rank decisions disagree (a system within rounding of one whose
        transfer matrix is singular for every ``s``).

    Examples
    --------
    ``(s + 3) / ((s + 1) (s + 2))`` has its zero at -3; the same plus 1 has the zeros of
    ``s^2 + 4 s + 5``; ``1 / (s + 1)^3`` has none.

    >>> A = np.array([[-3.0, -2.0], [1.0, 0.0]]); B = np.array([[1.0], [0.0]])
    >>> C = np.array([[1.0, 3.0]])
    >>> transmission_zeros(A, B, C, np.zeros((1, 1))).round(12) + 0.0
    array([-3.+0.j])
    >>> transmission_zeros(A, B, C, np.ones((1, 1))).round(12) + 0.0
    array([-2.-1.j, -2.+1.j])
    >>> A3 = -np.eye(3) + np.eye(3, k=-1)
    >>> transmission_zeros(A3, np.eye(3, 1), np.eye(3)[-1:], np.zeros((1, 1)))
    array([], dtype=complex128)
    """
    A, B, C, D = (np.atleast_2d(np.asarray(X, dtype=float)) for X in (A, B, C, D))
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if p != m:
        raise DesignError("transmission zeros are computed for square systems only")
    if n == 0:
        return np.zeros(0, complex)
    import scipy.linalg as sla

    M = np.block([[A, B], [C, D]])
    S, _ = sla.matrix_balance(M, permute=False)
    size = np.linalg.norm(S)
    rel = _RANK_TOL * (n + p) * (n + m) * np.finfo(float).eps
    estimates = _compressed_pencil_zeros(S, n, rel, size)
    if estimates.size == 0:
        return estimates
    N = np.zeros_like(S)
    N[:n, :n] = np.eye(n)
    pencils = (S,) if np.array_equal(S, M) else (S, M)
    eigs = [sla.eigvals(X, N, homogeneous_eigvals=True, check_finite=False) for X in pencils]
    alpha, beta = (np.concatenate(v) for v in zip(*eigs))
    return np.sort_complex(_matching_eigenvalues(estimates, alpha, beta, size))


#: Rank decisions of the zeros' compression count singular values above this times
#: ``(n+p)(n+m) eps ||S||_F``: ``(n+p)(n+m) eps ||S||`` bounds the rounding that up to ``n``
#: orthogonal reduction steps accumulate, and the factor covers the rounding already in the
#: data (a realization in rotated coordinates carries up to ``11 (n+1) eps ||S||`` in Markov
#: parameters that are zero, measured on 2400 random systems of the tests' kind; SLICOT
#: AB08ND's default, ``sqrt((n+p)(n+m)) eps``, took 9 % of them for a lower relative degree,
#: this 0.2 %). A zero beyond ``||S||`` over this relative tolerance counts as infinite.
_RANK_TOL = 10.0
#: An eigenvalue of the whole pencil this close (relative) to a compressed pencil's zero is
#: that zero: the two differ by the compression's rounding (1e-10 to 2e-8 relative measured
#: on the tests' actuator chains, up to 5e-5 on ill-conditioned random ones), the infinite
#: eigenvalues scatter orders of magnitude away.
_ZERO_MATCH = 1e-4


def _compressed_pencil_zeros(S, n, rel, size):
    """The finite zeros of the balanced system matrix ``S`` from its compressed pencil."""
    import scipy.linalg as sla

    A, B, C, D = S[:n, :n], S[:n, n:], S[n:, :n], S[n:, n:]
    A, B, C, D = _reduce_to_full_row_rank_feedthrough(A, B, C, D, rel * size)
    At, Ct, Bt, Dt = _reduce_to_full_row_rank_feedthrough(A.T, C.T, B.T, D.T, rel * size)
    A, B, C, D = At.T, Bt.T, Ct.T, Dt.T
    nf = A.shape[0]
    if nf == 0:
        return np.zeros(0, complex)
    if D.shape[0] != D.shape[1]:
        # D has full row and full column rank after the two reductions, so it is square
        # unless a rank decision went the other way in the second one.
        raise DesignFailure("the zeros' pencil reduction left a non-square feedthrough "
                            f"{D.shape}: the system is too close to a singular one")
    # [C D] W = [0 Df] with W orthogonal and Df invertible: the zeros are the eigenvalues of
    # the leading nf x nf blocks of [A B] W and [I 0] W. With no outputs left (a transfer
    # matrix that is zero for every s) W = I: the zeros are the eigenvalues of what is left,
    # the modes neither reachable nor observable that the pencil's rank loses.
    W = _column_compression(np.hstack([C, D]), 0.0)[0] if D.size else np.eye(nf)
    alpha, beta = sla.eigvals((np.hstack([A, B]) @ W)[:, :nf], W[:nf, :nf],
                              homogeneous_eigvals=True, check_finite=False)
    # An invertible Df leaves no infinite eigenvalue; |beta| down at the rank tolerance
    # means a Df just above it: a zero beyond ||S|| / rel, counted as infinite.
    finite = np.abs(beta) * size > rel * np.abs(alpha)
    return (alpha[finite] / beta[finite]).astype(complex)


def _matching_eigenvalues(estimates, alpha, beta, size):
    """For each estimate, the nearest finite ``alpha / beta`` within :data:`_ZERO_MATCH`.

    The compression rounds the system it reduces (its last feedthrough can be as small as a
    high Markov parameter relative to ``||S||``), and the zeros it gives lose digits to it;
    the QZ of the whole pencil keeps them (the tests' actuator chain with a Pade(4) delay:
    5e-15 relative against 1.5e-9). ``alpha, beta`` hold the eigenvalues of the balanced
    pencil and of the pencil as given: balancing makes the first accurate on badly scaled
    systems (the Pade(5) chain: 4e-14 against 1), and where the two disagree (ill-conditioned
    zeros) the one nearer the independent estimate is taken. The closest pairs (relative to
    the tolerance) are taken first, each eigenvalue once; an estimate without an eigenvalue
    that close is kept as it is.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        cand = np.where(beta != 0, alpha / np.where(beta != 0, beta, 1.0), np.inf)
    out = estimates.copy()
    tol = _ZERO_MATCH * np.maximum(np.abs(estimates), _ZERO_MATCH * size)
    with np.errstate(invalid="ignore"):
        ratio = np.abs(estimates[:, None] - cand[None, :]) / tol[:, None]
    ratio[~np.isfinite(ratio)] = np.inf
    for _ in range(estimates.size):
        i, j = np.unravel_index(np.argmin(ratio), ratio.shape)
        if not ratio[i, j] <= 1.0:
            break
        out[i] = cand[j]
        ratio[i, :] = np.inf
        ratio[:, j] = np.inf
    return out


def _reduce_to_full_row_rank_feedthrough(A, B, C, D, tol):
    """A system with the zeros of (A, B, C, D) whose feedthrough has full row rank.

    Emami-Naeini and Van Dooren's REDUCE. Rotate the outputs so that ``D = [Dbar; 0]`` with
    ``Dbar`` of full row rank; the outputs ``Ctilde x`` without feedthrough then pin the
    part ``x2 = V2' x`` of the state that ``Ctilde`` sees (``Ctilde V = [0, S]``, ``S`` of
    full column rank): in the pencil, the rows ``[0, S, 0]`` eliminate the columns of
    ``x2``, which leaves the system of ``x1 = V1' x`` whose outputs are ``x2' = A21 x1 +
    B2 u`` and ``Dbar``'s. Repeat until the feedthrough has full row rank. Every rank is the
    number of singular values above ``tol``; outputs that are zero to ``tol`` are dropped.
    """
    while True:
        n, p = A.shape[0], C.shape[0]
        if D.size:
            U, sigma = _row_compression(D, tol)
            C, D = U.T @ C, U.T @ D
        else:
            sigma = 0
        if sigma == p:
            return A, B, C, D
        C_bar, D_bar, C_tilde = C[:sigma], D[:sigma], C[sigma:]
        if n == 0:
            return A, B, C_bar, D_bar
        V, rho = _column_compression(C_tilde, tol)   # C_tilde V = [0, S]: x2 is the last rho
        if rho == 0:
            return A, B, C_bar, D_bar
        nu = n - rho
        A, B, C_bar = V.T @ A @ V, V.T @ B, C_bar @ V
        C = np.vstack([A[nu:, :nu], C_bar[:, :nu]])
        D = np.vstack([B[nu:], D_bar])
        A, B = A[:nu, :nu], B[:nu]


def _row_compression(D, tol):
    """``(U, r)``: ``U' D = [Dbar; 0]``, ``U`` orthogonal, ``Dbar`` the first ``r`` rows, of full
    row rank (``r`` singular values above ``tol``). A single column by a Householder
    reflection (its norm is its singular value), otherwise by the SVD."""
    if D.shape[1] == 1:
        H, norm = _householder(D[:, 0], last=False)
        return H, int(norm > tol)
    U, sv, _ = np.linalg.svd(D)
    return U, int(np.sum(sv > tol))


def _column_compression(C, tol):
    """``(V, r)``: ``C V = [0, S]``, ``V`` orthogonal, ``S`` the last ``r`` columns, of full column
    rank (``r`` singular values above ``tol``); a single row by a Householder reflection."""
    if C.shape[0] == 1:
        H, norm = _householder(C[0], last=True)
        return H, int(norm > tol)
    _, sv, Vt = np.linalg.svd(C)
    return Vt.T[:, ::-1], int(np.sum(sv > tol))


def _householder(x, *, last: bool):
    """The symmetric orthogonal ``H`` with ``H x = -+||x|| e`` (``e`` the last or the first unit
    vector; the sign that avoids cancellation), and ``||x||``."""
    H = np.eye(x.size)
    norm = float(np.linalg.norm(x))
    if norm == 0.0:
        return H, norm
    j = x.size - 1 if last else 0
    v = np.array(x, dtype=float)
    v[j] += np.copysign(norm, v[j])
    H -= (2.0 / (v @ v)) * np.outer(v, v)
    return H, norm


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
