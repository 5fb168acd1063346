"""System norms: the H2 norm of sampled systems, one or a stack of them.

The H2 norm of a stable discrete system ``x[k+1] = A x[k] + B w[k]``, ``z[k] = C x[k] +
D w[k]`` driven by unit white noise (variance 1 per sample, per input) is the rms of its
output: ``||G||_2^2 = trace(C X C' + D D')`` with ``X = A X A' + B B'`` the
controllability Gramian, a discrete Lyapunov equation (scipy's
:func:`scipy.linalg.solve_discrete_lyapunov`). A white noise of standard deviation
``sigma`` therefore gives an output rms of ``sigma ||G||_2``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["discrete_h2_norm"]

#: A loop this close to the unit circle has no finite noise figure worth reporting.
_RADIUS_LIMIT = 1.0 - 1e-9
#: Up to this order the Lyapunov equations of a stack are solved at once, by the method
#: scipy's ``solve_discrete_lyapunov`` uses below order 10 (its ``"direct"``); above, one
#: by one with scipy's default.
_BATCHED_ORDER = 12


def discrete_h2_norm(A, B, C, D) -> np.ndarray:
    """H2 norm (output rms per unit white noise) of stable discrete systems; inf if unstable.

    Parameters
    ----------
    A : (..., n, n) array
    B : (..., n, m) array
    C : (..., p, n) array
    D : (..., p, m) array
        One system, or a stack over the leading axes.

    Returns
    -------
    float array of shape ``A.shape[:-2]``
        ``sqrt(trace(C X C' + D D'))`` with ``X = A X A' + B B'``; ``inf`` where the
        spectral radius of ``A`` reaches 1.

    Examples
    --------
    ``x[k+1] = 0.5 x[k] + w[k]``, ``z = x``: the variance is ``1 / (1 - 0.25)``.

    >>> float(discrete_h2_norm([[0.5]], [[1.0]], [[1.0]], [[0.0]])) ** 2
    1.3333333333333333

    A pure gain passes the noise as it is, and an unstable system has no finite figure:

    >>> discrete_h2_norm(np.zeros((2, 0, 0)), np.zeros((2, 0, 1)), np.zeros((2, 1, 0)),
    ...                  [[[3.0]], [[4.0]]]).tolist()
    [3.0, 4.0]
    >>> float(discrete_h2_norm([[1.5]], [[1.0]], [[1.0]], [[0.0]]))
    inf
    """
    from scipy.linalg import solve_discrete_lyapunov

    A, B, C, D = (np.asarray(M, dtype=float) for M in (A, B, C, D))
    lead = np.broadcast_shapes(A.shape[:-2], B.shape[:-2], C.shape[:-2], D.shape[:-2])
    count = int(np.prod(lead, dtype=int))
    n = A.shape[-1]
    A, B, C, D = (np.broadcast_to(M, lead + M.shape[-2:]).reshape((count,) + M.shape[-2:])
                  for M in (A, B, C, D))
    out = np.sqrt(np.sum(D ** 2, axis=(1, 2)))
    if n == 0:
        return out.reshape(lead)
    stable = np.abs(np.linalg.eigvals(A)).max(axis=1) < _RADIUS_LIMIT
    out[~stable] = np.inf
    idx = np.flatnonzero(stable)
    if n <= _BATCHED_ORDER:  # scipy's direct method, vec X = (I - A kron A)^-1 vec(B B'), batched
        a = A[idx]
        lhs = np.eye(n * n) - (a[:, :, None, :, None] * a[:, None, :, None, :]).reshape(
            -1, n * n, n * n)
        q = B[idx] @ np.swapaxes(B[idx], 1, 2)
        X = np.linalg.solve(lhs, q.reshape(-1, n * n, 1)).reshape(-1, n, n)
        out[idx] = _norm(C[idx], X, out[idx])
    else:
        for i in idx:
            X = solve_discrete_lyapunov(A[i], B[i] @ B[i].T)
            out[i] = _norm(C[i][None], X[None], out[i:i + 1])[0]
    return out.reshape(lead)


def _norm(C, X, direct):
    """``sqrt(trace(C X C') + direct^2)`` per system of a stack."""
    quad = np.einsum("kpi,kij,kpj->k", C, X, C)
    return np.sqrt(np.maximum(quad + direct ** 2, 0.0))
