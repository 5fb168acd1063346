"""The frequency response of a state-space system, or of a stack of them, on a grid of complex
points: ``C (sI - A)^-1 B + D`` at ``s = jw`` or ``z = exp(jw dt)``, in one batched solve.

Every response in the package (margins, the sampled loop, Nyquist, small gain, robustness,
design by targets, sweeps, the models' ``frequency_response``) is computed here.
"""

from __future__ import annotations

import numpy as np

__all__ = ["evaluation_points", "frequency_response", "modal_frequency_response",
           "siso_response"]

#: Complex points per stacked solve (bounds the memory of one call: points x systems x n^2).
_BLOCK = 2048
#: Largest condition number of the eigenvector matrix for which the modal evaluation is
#: used (its relative error is about this times the machine epsilon: 2e-8 at 1e8).
MODAL_COND_LIMIT = 1e8


def evaluation_points(w, dt: float | None = None) -> np.ndarray:
    """The complex points of the angular frequencies ``w`` (rad/s): ``jw``, or ``exp(jw dt)``.

    Parameters
    ----------
    w : (k,) array_like
        Angular frequencies in rad/s.
    dt : float or None
        ``None`` (or 0) for continuous time, the sample time in seconds for discrete time.

    Returns
    -------
    (k,) complex array

    Examples
    --------
    >>> evaluation_points([0.0, np.pi], dt=1.0).round(12)
    array([ 1.+0.j, -1.+0.j])
    """
    w = np.asarray(w, dtype=float).ravel()
    return np.exp(1j * w * dt) if dt else 1j * w


def frequency_response(A, B, C, D, s) -> np.ndarray:
    """``C (sI - A)^-1 B + D`` at each complex point of ``s``, for one system or a stack.

    Parameters
    ----------
    A : (..., n, n) array_like
    B : (..., n, m) array_like
    C : (..., p, n) array_like
    D : (..., p, m) array_like
        A state-space system, or a stack of them over the leading axes (which broadcast
        against each other).
    s : (k,) array_like
        Complex points (``jw`` or ``exp(jw dt)``, :func:`evaluation_points`).

    Returns
    -------
    (..., k, p, m) complex array
        The response; ``inf`` at a point where ``sI - A`` is singular (a pole on the grid).

    Notes
    -----
    The points are solved in stacked LAPACK calls (``numpy.linalg.solve`` over the leading
    axes), one factorization per point and system, in blocks of 2048 points. A block in
    which some point is singular is redone point by point.

    Examples
    --------
    ``1 / (s + 1)`` at ``s = 0`` and ``s = j``, and a stack of two gains:

    >>> frequency_response([[-1.0]], [[1.0]], [[1.0]], [[0.0]], [0, 1j])[:, 0, 0]
    array([1. +0.j , 0.5-0.5j])
    >>> C = np.array([[[2.0]], [[3.0]]])
    >>> frequency_response(np.full((2, 1, 1), -1.0), [[1.0]], C, [[0.0]], [0.0])[:, 0, 0, 0].real
    array([2., 3.])
    """
    A, B, C, D = (np.asarray(x) for x in (A, B, C, D))
    s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
    n, m, p = A.shape[-1], B.shape[-1], C.shape[-2]
    lead = np.broadcast_shapes(A.shape[:-2], B.shape[:-2], C.shape[:-2], D.shape[:-2])
    out = np.empty(lead + (s.size, p, m), dtype=complex)
    if n == 0:
        out[...] = np.asarray(D, dtype=complex)[..., None, :, :]
        return out
    A_, B_, C_ = A[..., None, :, :], B[..., None, :, :], C[..., None, :, :]
    D_ = np.asarray(D)[..., None, :, :]
    eye = np.eye(n)
    for k0 in range(0, s.size, _BLOCK):
        sk = s[k0:k0 + _BLOCK]
        M = sk[:, None, None] * eye - A_
        rhs = np.broadcast_to(B_, M.shape[:-1] + (m,)).astype(complex)
        try:
            out[..., k0:k0 + sk.size, :, :] = C_ @ np.linalg.solve(M, rhs) + D_
        except np.linalg.LinAlgError:
            out[..., k0:k0 + sk.size, :, :] = _pointwise(M, rhs, C_, D_)
    return out


def _pointwise(M, rhs, C, D) -> np.ndarray:
    """The response of each (system, point) pair on its own, ``inf`` where ``M`` is singular."""
    X = np.empty(rhs.shape, dtype=complex)
    for idx in np.ndindex(M.shape[:-2]):
        try:
            X[idx] = np.linalg.solve(M[idx], rhs[idx])
        except np.linalg.LinAlgError:
            X[idx] = np.inf
    with np.errstate(invalid="ignore"):
        out = C @ X + D
    return np.where(np.isnan(out), np.inf, out)


def siso_response(A, B, C, D, s) -> np.ndarray:
    """The response of a SISO system (or a stack of them) at the points ``s``, ``(..., k)``.

    :func:`frequency_response` without its two channel axes.

    Examples
    --------
    >>> siso_response([[0.0]], [[1.0]], [[1.0]], [[0.0]], [1j, 2j]).round(12)
    array([0.-1.j , 0.-0.5j])
    """
    return frequency_response(A, B, C, D, s)[..., 0, 0]


def modal_frequency_response(A, B, C, D, s, *, cond_limit: float = MODAL_COND_LIMIT) -> np.ndarray:
    """:func:`frequency_response` by the modal expansion, for a stack over many points.

    ``C V diag(1 / (s - lambda)) V^-1 B + D`` costs ``O(n)`` per point and system (after one
    eigendecomposition of each), against ``O(n^3)`` for a solve. A system whose eigenvector
    matrix ``V`` has a condition number over ``cond_limit`` (a defective or nearly defective
    ``A``, where the expansion loses accuracy) is evaluated by :func:`frequency_response`.

    Parameters
    ----------
    A, B, C, D : array_like
        As for :func:`frequency_response` (stacks over leading axes).
    s : (k,) array_like
        Complex points.
    cond_limit : float
        See above; the relative error of the expansion is about ``cond(V) eps``.

    Returns
    -------
    (..., k, p, m) complex array; ``inf`` at a pole.

    Examples
    --------
    >>> A = np.stack([np.diag([-1.0, -2.0]), [[0.0, 1.0], [-4.0, -0.4]]])
    >>> B, C, D = np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1))
    >>> s = 1j * np.logspace(-1, 2, 5)
    >>> bool(np.allclose(modal_frequency_response(A, B, C, D, s), frequency_response(A, B, C, D, s),
    ...                  rtol=1e-12))
    True
    """
    A, B, C, D = (np.asarray(x, dtype=float) for x in (A, B, C, D))
    s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
    lead = np.broadcast_shapes(A.shape[:-2], B.shape[:-2], C.shape[:-2], D.shape[:-2])
    n, m, p = A.shape[-1], B.shape[-1], C.shape[-2]
    if n == 0:
        return frequency_response(A, B, C, D, s)
    if not lead:
        return modal_frequency_response(A[None], B, C, D, s, cond_limit=cond_limit)[0]
    A, B, C, D = (np.broadcast_to(x, lead + x.shape[-2:]) for x in (A, B, C, D))
    lam, V = np.linalg.eig(A)
    good = np.linalg.cond(V) <= cond_limit
    out = np.empty(lead + (s.size, p, m), dtype=complex)
    if np.any(good):
        Vg = V[good]
        left = C[good] @ Vg  # (g, p, n)
        right = np.linalg.solve(Vg, B[good].astype(complex))  # (g, n, m)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / (s[None, :, None] - lam[good][:, None, :])  # (g, k, n)
            resp = np.einsum("gpi,gki,gim->gkpm", left, inv, right) + D[good][:, None]
        out[good] = np.where(np.isfinite(resp), resp, np.inf)
    for idx in zip(*np.nonzero(~good)):
        out[idx] = frequency_response(A[idx], B[idx], C[idx], D[idx], s)
    return out
