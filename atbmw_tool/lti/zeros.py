"""Poles and transmission zeros (QZ on the balanced, compressed Rosenbrock pencil), and the
controllability and observability ranks.
"""

from __future__ import annotations

import numpy as np

from ..errors import DesignError, DesignFailure

__all__ = ["controllability", "observability", "transmission_zeros"]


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
