"""Initial estimates for the prediction-error fit: ARX and subspace (PO-MOESP), then d2c.

Both methods fit a discrete-time model, which is converted to continuous time
(:func:`d2c`) and mapped to the structure through its transfer function (the canonical
forms are unique, so this is the similarity transform to the companion/observable form).

Logs sampled at 1 kHz are heavily oversampled for actuator dynamics of tens of rad/s:
all discrete poles crowd near ``z = 1`` and both ARX and subspace fits become badly
conditioned. The fits are therefore also run on block-averaged data (``u`` and ``y``
pass the same moving-average filter, which leaves their LTI relation unchanged, and are
then subsampled); every candidate is scored by the output error on the full-rate data.
"""

from __future__ import annotations

import numpy as np
from .structures import Structure, gram, lstsq_tall, transfer_coefficients

__all__ = ["arx", "subspace", "d2c", "decimate", "candidates", "fallback_start"]


def decimate(u: np.ndarray, y: np.ndarray, factor: int) -> tuple[np.ndarray, np.ndarray]:
    """Block means of ``u`` and ``y`` over ``factor`` samples, shapes ``(N // factor,)``."""
    if factor <= 1:
        return u, y
    m = (u.size // factor) * factor
    return (u[:m].reshape(-1, factor).mean(axis=1), y[:m].reshape(-1, factor).mean(axis=1))


def arx(u: np.ndarray, y: np.ndarray, order: int):
    """Least-squares ARX fit ``y[k] + a1 y[k-1] + ... = b1 u[k-1] + ... + bn u[k-n]``.

    Parameters
    ----------
    u, y : (N,) arrays
    order : int
        n (same number of a and b coefficients, one sample of delay).

    Returns
    -------
    Ad : (n, n) array
    Bd : (n, 1) array
    C : (1, n) array
        Discrete observable canonical realisation.
    """
    n = order
    N = y.size
    cols = [-y[n - i:N - i] for i in range(1, n + 1)] + [u[n - i:N - i] for i in range(1, n + 1)]
    Phi = np.column_stack(cols)
    theta = lstsq_tall(Phi, y[n:])
    a, b = theta[:n], theta[n:]
    return _observable_discrete(a, b)


def _observable_discrete(a: np.ndarray, b: np.ndarray):
    n = a.size
    Ad = np.zeros((n, n))
    Ad[:, 0] = -a
    Ad[np.arange(n - 1), np.arange(1, n)] = 1.0
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    return Ad, b.reshape(n, 1), C


def _hankel(x: np.ndarray, start: int, rows: int, cols: int) -> np.ndarray:
    idx = start + np.arange(rows)[:, None] + np.arange(cols)[None, :]
    return x[idx]


def subspace(u: np.ndarray, y: np.ndarray, order: int, horizon: int | None = None):
    """PO-MOESP subspace fit of an n-th order discrete SISO model (no direct feedthrough).

    The past inputs and outputs are the instruments; the extended observability matrix
    comes from the SVD of the corresponding block of the LQ factorisation of the block
    Hankel matrices, ``A`` from its shift invariance, and ``B`` (with the initial state)
    from a linear least-squares fit of the output.

    Parameters
    ----------
    u, y : (N,) arrays
    order : int
    horizon : int, optional
        Number of block rows i (default ``max(2 n + 2, 10)``).

    Returns
    -------
    Ad : (n, n) array
    Bd : (n, 1) array
    C : (1, n) array
    """
    n = order
    i = horizon or max(2 * n + 2, 10)
    N = y.size
    j = N - 2 * i + 1
    if j < 4 * i:
        raise ValueError("too few samples for the subspace horizon")
    Uf = _hankel(u, i, i, j)
    Wp = np.vstack([_hankel(u, 0, i, j), _hankel(y, 0, i, j)])
    Yf = _hankel(y, i, i, j)
    # scale u and y rows alike so the LQ factorisation is balanced
    su = np.std(u) or 1.0
    sy = np.std(y) or 1.0
    H = np.vstack([Uf / su, np.vstack([Wp[:i] / su, Wp[i:] / sy]), Yf / sy])
    # the L of the LQ factorisation H = L Q is the Cholesky factor of H H^T; a small
    # ridge keeps it defined when held (PRBS) inputs make Hankel rows nearly dependent
    G = gram(H)
    L = np.linalg.cholesky(G + 1e-12 * np.trace(G) / G.shape[0] * np.eye(G.shape[0]))
    L32 = L[3 * i:4 * i, i:3 * i]
    U, s, _ = np.linalg.svd(L32)
    Gam = U[:, :n] * np.sqrt(s[:n])
    A = np.linalg.lstsq(Gam[:-1], Gam[1:], rcond=None)[0]
    C = Gam[:1] * sy
    # B and x0 by least squares: y = C A^k x0 + sum C A^(k-1-m) B u[m]
    B, _ = _fit_b_x0(A, C, u, y)
    # the realisation is arbitrary up to similarity; convert to canonical for robustness
    num, den = transfer_coefficients(A, B, C)
    return _observable_discrete(den[1:], num)


def _fit_b_x0(A: np.ndarray, C: np.ndarray, u: np.ndarray, y: np.ndarray):
    from .structures import output_filter

    n = A.shape[0]
    N = u.size
    V = np.zeros((n, 2 * n, N))
    for l in range(n):
        V[l, l, 1:] = u[:-1]          # input through column l of B
        V[l, n + l, 0] = 1.0          # unit initial state
    Phi = output_filter(A, C, V).T    # (N, 2n)
    theta = lstsq_tall(Phi, y)
    return theta[:n].reshape(n, 1), theta[n:]


def d2c(Ad: np.ndarray, Bd: np.ndarray, dt: float, *, repair: bool = True):
    """Continuous ``(A, B)`` whose zero-order-hold discretisation at ``dt`` is ``(Ad, Bd)``.

    Uses the matrix logarithm of ``[[Ad, Bd], [0, 1]]``. A real discrete pole on the
    negative real axis has no real logarithm (it corresponds to no continuous ZOH
    model); with ``repair`` it is mirrored to ``|z|`` (same magnitude, hence the same
    time constant), otherwise ``ValueError`` is raised, as it is for a pole at 0.

    Returns
    -------
    A : (n, n) array
    B : (n, 1) array
    """
    n = Ad.shape[0]
    lam, V = np.linalg.eig(Ad)
    if np.any(np.abs(lam) < 1e-12):
        raise ValueError("a discrete pole at z = 0 has no continuous-time equivalent")
    neg = (np.abs(lam.imag) < 1e-9 * np.maximum(1.0, np.abs(lam))) & (lam.real < 0)
    if np.any(neg):
        if not repair:
            raise ValueError("a discrete pole on the negative real axis has no "
                             "continuous-time equivalent")
        lam = np.where(neg, np.abs(lam), lam)
        if np.linalg.cond(V) > 1e8:
            raise ValueError("cannot repair a defective discrete model")
        Ad = np.real(V @ np.diag(lam) @ np.linalg.inv(V))
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = Ad
    M[:n, n:] = Bd
    M[n, n] = 1.0
    Lg = _real_logm(M) / dt
    return Lg[:n, :n], Lg[:n, n:]


def _real_logm(M: np.ndarray) -> np.ndarray:
    """The principal logarithm of a real matrix, real, by :func:`scipy.linalg.logm`.

    scipy returns a complex array when the imaginary part it computed is not negligible in
    absolute terms (2e-10); here it is dropped when it is rounding relative to the result
    (an eigenvalue on the negative real axis, the only source of a non-real principal
    logarithm of a real matrix, is mirrored or refused by :func:`d2c` before). logm's
    warnings (its own error estimate is large, the matrix is nearly singular: a discrete
    pole near 0, a very fast continuous one) are left to the caller's check: every
    candidate is scored on the data, and a badly converted one scores badly.
    """
    import warnings

    from scipy.linalg import logm

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="logm result may be inaccurate",
                                category=RuntimeWarning)
        warnings.filterwarnings("ignore", message="The logm input matrix")
        L = logm(M)
    if not np.all(np.isfinite(L)):
        raise ValueError("the matrix logarithm is not finite")
    if np.iscomplexobj(L):
        if np.abs(L.imag).max() > 1e-8 * max(1.0, float(np.abs(L.real).max())):
            raise ValueError("the discrete model's matrix logarithm is not real: it has no "
                             "real continuous-time equivalent")
        L = L.real
    return L


def candidates(structure: Structure, dt: float, u: np.ndarray, y: np.ndarray,
               method: str = "auto", min_samples: int = 400,
               max_subspace_samples: int = 20000) -> list[tuple[str, np.ndarray]]:
    """Initial structure-parameter vectors from ARX and/or subspace fits at a few sample rates.

    Parameters
    ----------
    structure : Structure
    dt : float
        Sample time of ``u``, ``y`` in seconds.
    u, y : (N,) arrays
    method : {"auto", "subspace", "arx"}
    min_samples : int
        Decimation factors that leave fewer samples are skipped.
    max_subspace_samples : int
        The subspace fit is skipped at rates that leave more samples (its QR factorisation
        dominates the cost, and at high rates it is the least accurate anyway).

    Returns
    -------
    list of (label, (n_params,) array)
        Label such as ``"subspace/5"`` (method / decimation factor). Candidates whose
        d2c conversion fails are left out.
    """
    methods = {"auto": ("subspace", "arx"), "subspace": ("subspace",), "arx": ("arx",)}[method]
    n = structure.order
    out: list[tuple[str, np.ndarray]] = []
    factors = [r for r in (1, 4, 16, 64) if u.size // r >= min_samples] or [1]
    for r in factors:
        ud, yd = decimate(u, y, r)
        for m in methods:
            if m == "subspace" and ud.size > max_subspace_samples and r != factors[-1]:
                continue          # costly and badly conditioned when oversampled
            try:
                with np.errstate(all="ignore"):
                    Ad, Bd, C = subspace(ud, yd, n) if m == "subspace" else arx(ud, yd, n)
                    A, B = d2c(Ad, Bd, dt * r)
                    num, den = transfer_coefficients(A, B, C)
                    p = structure.from_transfer(num, den)
            except (ValueError, np.linalg.LinAlgError):
                continue
            if np.all(np.isfinite(p)):
                out.append((f"{m}/{r}", p))
    return out


def fallback_start(st: Structure, u, y, dt) -> np.ndarray:
    """A slow stable second-order guess scaled to the data (used only if every fit failed)."""
    T = dt * u.size
    w = 10.0 / T
    gain = np.std(y) / (np.std(u) or 1.0) * w
    den = np.poly(-w * np.ones(st.order))
    num = np.zeros(st.order)
    num[-1] = gain * den[-1] / w
    return st.from_transfer(num, den)
