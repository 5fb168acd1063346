"""The frequency response of a state-space system, or of a stack of them, on a grid of complex
points: ``C (sI - A)^-1 B + D`` at ``s = jw`` or ``z = exp(jw dt)``, in one batched solve.

Every response in the package (margins, the sampled loop, Nyquist, small gain, robustness,
design by targets, sweeps, the models' ``frequency_response``) is computed here.
"""

from __future__ import annotations

import numpy as np

__all__ = ["evaluation_points", "frequency_response", "siso_response"]

#: Complex points per stacked solve (bounds the memory of one call: points x systems x n^2).
_BLOCK = 2048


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
