"""Discretization: the zero-order hold, exact input delays (modified z-transform) and the
matrix exponential under both (scipy's, :func:`scipy.linalg.expm`).
"""

from __future__ import annotations

import numpy as np

from ..errors import DesignError

__all__ = ["delay_split", "delayed_zoh", "expm", "zoh"]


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


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretization ``(exp(A dt), int_0^dt exp(A s) ds B)`` by one block expm.

    ``A`` (..., n, n) and ``B`` (..., n, m): a stack of systems is discretized at once.
    """
    if not (np.isfinite(dt) and dt > 0):
        raise DesignError(f"dt must be a positive sample time in seconds, got {dt}", field="dt")
    n, m = B.shape[-2:]
    M = np.zeros(A.shape[:-2] + (n + m, n + m))
    M[..., :n, :n] = A
    M[..., :n, n:] = B
    E = expm(M * dt)
    return E[..., :n, :n], E[..., :n, n:]


def _expm_pair(A, B, t):
    """``(e^{A t}, int_0^t e^{A s} ds B)`` by one block matrix exponential."""
    if t == 0.0:
        return np.eye(A.shape[0]), np.zeros(B.shape)
    return zoh(A, B, t)


def delay_split(delay: float, dt: float) -> tuple[int, float]:
    """Whole samples ``m`` and the fraction ``f`` (s, ``0 <= f < dt``) of ``delay = m dt + f``.

    A fraction within 1e-9 dt of a whole sample counts as that sample.

    Examples
    --------
    >>> delay_split(3e-3, 1e-3), delay_split(2.5e-3, 1e-3)[0]
    ((3, 0.0), 2)
    """
    m = int(np.floor(delay / dt + 1e-9))
    f = delay - m * dt
    return m, (0.0 if f < 1e-9 * dt else float(f))


def delayed_zoh(A, B, C, D, dt: float, delay: float = 0.0):
    """Exact ZOH discretization of a SISO plant behind an input delay (modified z-transform).

    Parameters
    ----------
    A, B, C, D : arrays
        Continuous SISO plant, ``(n, n), (n, 1), (1, n), (1, 1)``.
    dt : float
        Sample time (s).
    delay : float
        Input delay (s), ``>= 0``.

    Returns
    -------
    Ad, Bd, Cd, Dd : arrays
        The discrete plant ``u[k] -> y[k]``; states ``[x; u[k-1], ..., u[k-q]]`` with
        ``q = m`` delay states when the delay is ``m`` whole samples, ``m + 1`` otherwise.

    Examples
    --------
    One and a half samples of delay in front of an integrator: the output steps by
    ``dt/2`` after one sample and by ``dt`` from the second on.

    >>> Ad, Bd, Cd, Dd = delayed_zoh(np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)),
    ...                              np.zeros((1, 1)), 1.0, 1.5)
    >>> x = np.zeros(Ad.shape[0]); out = []
    >>> for k in range(4):
    ...     out.append(float((Cd @ x)[0])); x = Ad @ x + Bd[:, 0] * 1.0
    >>> out
    [0.0, 0.0, 0.5, 1.5]
    """
    if not (np.isfinite(dt) and dt > 0):
        raise DesignError(f"dt must be a positive sample time in seconds, got {dt}", field="dt")
    if not (np.isfinite(delay) and delay >= 0):
        raise DesignError(f"the input delay must be a finite number >= 0 s, got {delay}",
                          field="delay")
    A, B, C, D = (np.asarray(M, dtype=float) for M in (A, B, C, D))
    n = A.shape[0]
    m, f = delay_split(delay, dt)
    E1, G0 = _expm_pair(A, B, dt - f)
    Ef, Gf = _expm_pair(A, B, f)
    Ad = E1 @ Ef
    G1 = E1 @ Gf
    q = m + (1 if f > 0 else 0)
    if q == 0:
        return Ad, G0, C, D
    N = n + q
    Aa = np.zeros((N, N))
    Ba = np.zeros((N, 1))
    Aa[:n, :n] = Ad
    # delay line z_1 = u[k-1], ..., z_q = u[k-q]
    Ba[n, 0] = 1.0
    for i in range(1, q):
        Aa[n + i, n + i - 1] = 1.0
    if m == 0:
        Ba[:n] = G0
    else:
        Aa[:n, n + m - 1] += G0[:, 0]
    if f > 0:
        Aa[:n, n + m] += G1[:, 0]
    Ca = np.zeros((1, N))
    Ca[0, :n] = C[0]
    # y[k] = C x[k] + D u(k dt - delay) = C x[k] + D u[k-q] (q >= 1 here)
    Ca[0, n + q - 1] += D[0, 0]
    return Aa, Ba, Ca, np.zeros((1, 1))
