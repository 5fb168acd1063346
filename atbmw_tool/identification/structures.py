"""Model structures of the identification and the discrete-time machinery they share.

A structure maps a parameter vector ``p`` (length ``n_params``) to continuous-time
matrices ``A(p)`` (n, n), ``B(p)`` (n, 1), ``C`` (1, n) with ``D = 0``. Both structures
offered here are affine in ``p``, so ``dA/dp_i`` and ``dB/dp_i`` are constant matrices.

The second half of the module runs linear recursions ``x[k+1] = F x[k] + v[k]`` without
a Python loop over the samples: the recursion is split into the ``n x n`` scalar transfer
functions of ``z (zI - F)^-1``, which share the denominator ``det(zI - F)``; the numerators
are short FIR sums and the common all-pole part is one banded triangular solve (LAPACK
``dtbtrs``, the same arithmetic as :func:`scipy.signal.lfilter` with ``b = [1]``, sample
for sample, without importing ``scipy.signal``, which costs more than a whole fit). For the
low orders used here (n <= ~6) the polynomial form is accurate, and it also covers
defective ``F`` (a double integrator has a Jordan block, so diagonalisation would fail).

The discretisation and its parameter derivatives are :func:`scipy.linalg.expm` and
:func:`scipy.linalg.expm_frechet` of the block matrix ``[[A dt, I dt], [0, 0]]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Structure", "companion", "free", "lag", "lag_physical", "make_structure", "STRUCTURES",
           "block_exponential_with_derivatives",
           "transfer_coefficients", "discretize", "discretize_with_derivatives",
           "all_pole", "state_filter", "output_filter", "simulate_discrete", "mix", "gram", "dot",
           "lstsq_tall"]


# ----------------------------------------------------------------------------------------------
# Products over long signals without BLAS.
#
# Why: BLAS (OpenBLAS) multithreads products with a long dimension. On a busy 2-core
# machine its worker threads oversubscribe the CPU and a fit that takes 0.6 s becomes
# 7 s (measured). These products are memory-bound anyway, so einsum's single-threaded
# loops are as fast.

def mix(M: np.ndarray, X: np.ndarray) -> np.ndarray:
    """``M @ X`` for a small matrix ``M`` (r, n) and signals ``X`` (n, ..., N)."""
    return np.einsum("ij,j...->i...", M, X)


def gram(S: np.ndarray) -> np.ndarray:
    """``S @ S.T`` for ``S`` (d, N)."""
    return np.einsum("ik,jk->ij", S, S)


def dot(a: np.ndarray, b: np.ndarray) -> float:
    """``a . b`` of two 1-D signals."""
    return float(np.einsum("i,i->", a, b))


def lstsq_tall(Phi: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least squares for a tall regressor ``Phi`` (N, d) via scaled normal equations.

    Column scaling keeps the normal equations well conditioned for the low-order fits
    used here; a pseudo-inverse handles exact rank deficiency.
    """
    P = Phi.T
    G = gram(P)
    s = np.sqrt(np.diag(G))
    s[s == 0] = 1.0
    b = np.einsum("ik,k->i", P, y) / s
    theta = np.linalg.pinv(G / np.outer(s, s), rcond=1e-13, hermitian=True) @ b
    return theta / s


@dataclass(frozen=True, eq=False)
class Structure:
    """An affine SISO parametrisation ``A = A0 + sum p_i A_i``, ``B = B0 + sum p_i B_i``.

    Attributes
    ----------
    name : str
        ``"companion"`` or ``"free"``.
    order : int
        Number of states n.
    param_names : tuple of str
        Names of the n_params structure parameters, in vector order.
    A0 : (n, n) array
    dA : (n_params, n, n) array
        ``dA/dp_i``.
    B0 : (n, 1) array
    dB : (n_params, n, 1) array
        ``dB/dp_i``.
    C : (1, n) array
    """

    name: str
    order: int
    param_names: tuple[str, ...]
    A0: np.ndarray
    dA: np.ndarray
    B0: np.ndarray
    dB: np.ndarray
    C: np.ndarray

    @property
    def n_params(self) -> int:
        return len(self.param_names)

    def matrices(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C)`` at the parameter vector ``p`` (n_params,)."""
        p = np.asarray(p, dtype=float)
        A = self.A0 + np.tensordot(p, self.dA, axes=1)
        B = self.B0 + np.tensordot(p, self.dB, axes=1)
        return A, B, self.C.copy()

    def from_transfer(self, num: np.ndarray, den: np.ndarray) -> np.ndarray:
        """Parameters realising ``num(s)/den(s)``.

        Parameters
        ----------
        num : (n,) array
            Numerator coefficients, highest power first, of a strictly proper transfer
            function (degree <= n - 1).
        den : (n + 1,) array
            Monic denominator, highest power first.

        Returns
        -------
        (n_params,) array
            Because both structures are canonical forms of a SISO system, this is the
            same as the similarity transform ``T = O_struct^-1 O`` of a minimal
            realisation into the structure.
        """
        num = np.asarray(num, dtype=float)
        den = np.asarray(den, dtype=float)
        den = den / den[0]
        n = self.order
        num = np.concatenate([np.zeros(n - num.size), num])[-n:]
        if self.name == "companion":
            # P(s) = (b1 s + b2 - a22 b1) / (s^2 - a22 s - a21)
            a22, a21 = -den[1], -den[2]
            b1 = num[0]
            b2 = num[1] + a22 * b1
            return np.array([a21, a22, b1, b2])
        if self.name == "lag":
            return _lag_from_transfer(num, den)
        # observable canonical: (b1 s^(n-1) + ... + bn) / (s^n + a1 s^(n-1) + ... + an)
        return np.concatenate([den[1:], num])

    def similarity_to(self, p: np.ndarray, A: np.ndarray, C: np.ndarray) -> np.ndarray:
        """``T`` with ``x_struct = T x`` from an observable ``(A, C)`` to the structure at ``p``.

        Returns
        -------
        (n, n) array
            ``T = O_s^-1 O`` where ``O = [C; CA; ...; CA^(n-1)]``.
        """
        As, _, Cs = self.matrices(p)
        return np.linalg.solve(_obsv(As, Cs), _obsv(A, C))


def _obsv(A: np.ndarray, C: np.ndarray) -> np.ndarray:
    rows = [C]
    for _ in range(A.shape[0] - 1):
        rows.append(rows[-1] @ A)
    return np.vstack(rows)


def companion() -> Structure:
    """The paper's Table I form (n = 2).

    ``A = [[0, 1], [a21, a22]]``, ``B = [[b1], [b2]]``, ``C = [1, 0]``, ``D = 0``;
    parameters ``(a21, a22, b1, b2)``. Its transfer function is
    ``(b1 s + b2 - a22 b1) / (s^2 - a22 s - a21)``, so the four parameters are
    identifiable from the input-output behaviour (the map to the four transfer
    function coefficients is invertible).
    """
    n = 2
    dA = np.zeros((4, n, n))
    dA[0, 1, 0] = 1.0
    dA[1, 1, 1] = 1.0
    dB = np.zeros((4, n, 1))
    dB[2, 0, 0] = 1.0
    dB[3, 1, 0] = 1.0
    A0 = np.array([[0.0, 1.0], [0.0, 0.0]])
    return Structure("companion", n, ("a21", "a22", "b1", "b2"), A0, dA,
                     np.zeros((n, 1)), dB, np.array([[1.0, 0.0]]))


def free(order: int) -> Structure:
    """A free SISO model of any order n in observable canonical form.

    ``A = [[-a1, 1, 0, ...], [-a2, 0, 1, ...], ..., [-an, 0, ..., 0]]``,
    ``B = [[b1], ..., [bn]]``, ``C = [1, 0, ..., 0]``, ``D = 0``; parameters
    ``(a1, ..., an, b1, ..., bn)``. The transfer function is
    ``(b1 s^(n-1) + ... + bn) / (s^n + a1 s^(n-1) + ... + an)``: every strictly proper
    n-th order SISO system has exactly one such realisation, so the 2n parameters are
    identifiable (a fully parametrised A, B, C would not be: any similarity transform
    leaves the data unchanged).
    """
    n = int(order)
    if n < 1:
        raise ValueError("order must be >= 1")
    A0 = np.zeros((n, n))
    A0[np.arange(n - 1), np.arange(1, n)] = 1.0
    dA = np.zeros((2 * n, n, n))
    dB = np.zeros((2 * n, n, 1))
    for i in range(n):
        dA[i, i, 0] = -1.0
        dB[n + i, i, 0] = 1.0
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    names = tuple(f"a{i + 1}" for i in range(n)) + tuple(f"b{i + 1}" for i in range(n))
    return Structure("free", n, names, A0, dA, np.zeros((n, 1)), dB, C)


def lag() -> Structure:
    """An integrator, a mechanical pole and a drive lag: ``K / (s (tau1 s + 1) (tau2 s + 1))``.

    States: the output ``x1``, its rate ``x2`` and the drive's output ``x3`` (input units)::

        x1' = x2,   x2' = a22 x2 + k2 x3,   x3' = a33 (x3 - u)

    so ``A = [[0, 1, 0], [0, a22, k2], [0, 0, a33]]``, ``B = [0, 0, -a33]``, ``C = [1, 0, 0]``;
    parameters ``(a22, k2, a33)``, affine. The physical parameters are
    ``tau1 = -1/a22`` (the mechanical time constant), ``K = -k2/a22`` (the rate gain) and
    ``tau2 = -1/a33`` (the drive's); :func:`lag_physical` maps them with their σ. The
    transfer function is symmetric in the two lags, so a fit may return them either way
    round; :func:`lag_physical` reports the slower as ``tau1``. Friction of a friction fit
    acts at the input, like every structure's (``u - F(x2)``, before the drive lag).

    Examples
    --------
    >>> st = lag()
    >>> A, B, C = st.matrices(np.array([-50.0, 2000.0, -150.0]))
    >>> num, den = transfer_coefficients(A, B, C)
    >>> round(float(num[-1] / den[-2]), 9), sorted(np.roots(den).real.round(6).tolist())
    (40.0, [-150.0, -50.0, 0.0])
    """
    n = 3
    dA = np.zeros((3, n, n))
    dA[0, 1, 1] = 1.0
    dA[1, 1, 2] = 1.0
    dA[2, 2, 2] = 1.0
    dB = np.zeros((3, n, 1))
    dB[2, 2, 0] = -1.0
    A0 = np.zeros((n, n))
    A0[0, 1] = 1.0
    return Structure("lag", n, ("a22", "k2", "a33"), A0, dA, np.zeros((n, 1)), dB,
                     np.array([[1.0, 0.0, 0.0]]))


def _lag_from_transfer(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """The :func:`lag` parameters nearest a third-order ``num/den``: its root nearest 0 is taken
    as the integrator, the slower of the others as the mechanical pole and the faster as the
    drive's (a complex pair is split into two real poles of the same product), and ``k2`` keeps
    the high-frequency gain ``num[-1]``, the only numerator term the structure has."""
    roots = np.roots(den)
    rest = np.delete(roots, np.argmin(np.abs(roots)))
    if np.any(np.abs(rest.imag) > 1e-9 * np.abs(rest)):
        r = float(np.abs(rest[0]))
        a22, a33 = -0.5 * r, -2.0 * r
    else:
        slow, fast = sorted(-np.abs(rest.real), key=abs)
        a22, a33 = float(slow), float(fast)
    return np.array([a22, float(num[-1]) / -a33, a33])


def lag_physical(values: dict, covariance: np.ndarray | None = None,
                 names: tuple = ()) -> dict:
    """``K``, ``tau1``, ``tau2`` of the :func:`lag` structure, with σ by the delta method.

    Parameters
    ----------
    values : dict
        ``a22``, ``k2``, ``a33``.
    covariance : (d, d) array, optional
        Covariance of the free parameters ``names`` (those of the three not in ``names``
        count as fixed).
    names : tuple of str

    Returns
    -------
    dict
        ``{"K": value, "tau1": ..., "tau2": ..., "std": {...}}``.

    Examples
    --------
    >>> lag_physical({"a22": -50.0, "k2": 2000.0, "a33": -150.0})["K"]
    40.0
    """
    a22, k2, a33 = (float(values[k]) for k in ("a22", "k2", "a33"))
    # the transfer function is symmetric in the two lags: tau1 is the slower one
    slow, fast = ("a22", "a33") if abs(a22) <= abs(a33) else ("a33", "a22")
    vals = {"a22": a22, "a33": a33}
    out = {"K": -k2 / a22, "tau1": -1.0 / vals[slow], "tau2": -1.0 / vals[fast]}
    grads = {"K": {"a22": k2 / a22 ** 2, "k2": -1.0 / a22},
             "tau1": {slow: 1.0 / vals[slow] ** 2}, "tau2": {fast: 1.0 / vals[fast] ** 2}}
    std = {}
    for key, g in grads.items():
        if covariance is None:
            std[key] = float("nan")
            continue
        vec = np.array([g.get(nm, 0.0) for nm in names])
        std[key] = float(np.sqrt(max(vec @ covariance @ vec, 0.0)))
    out["std"] = std
    return out


STRUCTURES = ("companion", "free", "lag")


def make_structure(name: str, order: int = 2) -> Structure:
    """The structure called ``name`` (``"companion"`` is always of order 2, ``"lag"`` of 3)."""
    if name == "companion":
        return companion()
    if name == "free":
        return free(order)
    if name == "lag":
        return lag()
    raise ValueError(f"unknown structure {name!r}")


def transfer_coefficients(A: np.ndarray, B: np.ndarray,
                          C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Numerator ``(n,)`` and monic denominator ``(n + 1,)`` of ``C (sI - A)^-1 B`` (D = 0)."""
    den = _charpoly(A)
    num = _charpoly(A - B @ C) - den
    return num[1:], den


def _charpoly(M: np.ndarray) -> np.ndarray:
    """Monic characteristic polynomial ``det(zI - M)``, highest power first, real."""
    c = np.poly(M)
    return np.real(c) if np.iscomplexobj(c) else c


# ----------------------------------------------------------------------------------------------
# Discretisation: scipy's matrix exponential and its Frechet derivative (Al-Mohy and Higham's
# scaling and squaring of Pade approximants, 2009), imported at the first call.


def _block_exponential(A: np.ndarray, h: float):
    """``M = [[A h, I h], [0, 0]]`` and the blocks ``exp(A h)``, ``Gamma(h)`` of ``expm(M)``."""
    from scipy.linalg import expm

    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = A * h
    M[:n, n:] = np.eye(n) * h
    E = expm(M)
    return M, E[:n, :n], E[:n, n:]


def block_exponential_with_derivatives(A: np.ndarray, h: float, dA: np.ndarray):
    """``exp(A h)``, ``Gamma(h)`` and their derivatives (P, n, n) along ``dA`` (P, n, n).

    ``d/dp expm(M)`` is the Frechet derivative of the block exponential in the direction
    ``dM = [[dA h, 0], [0, 0]]`` (:func:`scipy.linalg.expm_frechet`); directions with
    ``dA = 0`` (parameters of ``B`` only) have zero derivatives.
    """
    from scipy.linalg import expm_frechet

    n, P = A.shape[0], dA.shape[0]
    M, E, G = _block_exponential(A, h)
    dE, dG = np.zeros((P, n, n)), np.zeros((P, n, n))
    for i in range(P):
        if np.any(dA[i]):
            dM = np.zeros((2 * n, 2 * n))
            dM[:n, :n] = dA[i] * h
            D = expm_frechet(M, dM, compute_expm=False)
            dE[i], dG[i] = D[:n, :n], D[:n, n:]
    return E, G, dE, dG


def discretize(A: np.ndarray, B: np.ndarray, K: np.ndarray | None, dt: float):
    """Exact discretisation of ``x' = A x + B u + K e`` with u and e held over each sample.

    Returns
    -------
    Ad : (n, n) array
        ``exp(A dt)``.
    Bd : (n, 1) array
        ``Gamma B`` with ``Gamma = int_0^dt exp(A s) ds``.
    Kd : (n, 1) array
        ``Gamma K`` (zeros if ``K`` is None): the innovation is treated like a second,
        zero-order-held input, i.e. ``[B K]`` is discretised jointly.
    Gamma : (n, n) array
    """
    n = A.shape[0]
    M, Ad, G = _block_exponential(A, dt)
    Kd = np.zeros((n, 1)) if K is None else G @ np.reshape(K, (n, 1))
    return Ad, G @ B, Kd, G


def discretize_with_derivatives(A, B, K, dt, dA, dB):
    """:func:`discretize` plus the derivatives of ``Ad``, ``Bd``, ``Kd`` w.r.t. each parameter.

    Parameters
    ----------
    A : (n, n) array
    B : (n, 1) array
    K : (n, 1) array
    dt : float
    dA : (P, n, n) array
        ``dA/dp_i``.
    dB : (P, n, 1) array
        ``dB/dp_i``.

    Returns
    -------
    Ad, Bd, Kd, Gamma
        As :func:`discretize`.
    dAd : (P, n, n) array
    dBd : (P, n, 1) array
    dKd : (P, n, 1) array
    """
    Ad, G, dAd, dG = block_exponential_with_derivatives(A, dt, dA)
    Bd, Kd = G @ B, G @ K
    dBd = dG @ B + G @ dB
    dKd = dG @ K
    return Ad, Bd, Kd, G, dAd, dBd, dKd


# ----------------------------------------------------------------------------------------------
# Linear recursions: FIR numerators and one all-pole pass

def all_pole(den: np.ndarray, U: np.ndarray) -> np.ndarray:
    """``y[k] = (u[k] - den[1] y[k-1] - ... - den[n] y[k-n]) / den[0]`` along the last axis.

    For a monic ``den`` (``np.poly`` gives one; every caller's is) the same as
    ``scipy.signal.lfilter([1.0], den, U, axis=-1)`` from rest, to the bit (lfilter divides
    every coefficient by ``den[0]`` first, so another ``den[0]`` agrees to rounding);
    computed as the banded triangular system ``T y = u`` (``T`` lower triangular Toeplitz with the
    coefficients ``den`` on its diagonals) by LAPACK ``dtbtrs`` in its transposed,
    dot-product form: each output is its input minus the dot product of the coefficients
    with the previous outputs, divided by ``den[0]``, in lfilter's order of operations.

    Parameters
    ----------
    den : (n + 1,) array
        Denominator coefficients, ``den[0] != 0``.
    U : (..., N) array

    Returns
    -------
    (..., N) array, C-contiguous

    Examples
    --------
    >>> import numpy as np
    >>> all_pole(np.array([1.0, -0.5]), np.array([1.0, 0.0, 0.0, 2.0]))
    array([1.   , 0.5  , 0.25 , 2.125])
    """
    from scipy.linalg.lapack import dtbtrs

    den = np.asarray(den, dtype=float)
    U = np.asarray(U, dtype=float)
    shape = U.shape
    N = shape[-1]
    if N == 0 or U.size == 0:
        return np.zeros(shape)
    # upper band storage of T^T: row n - i holds den[i] (ab[kd + i - j, j] = T^T[i, j])
    ab = np.empty((den.size, N), order="F")
    ab[:] = den[::-1, None]
    rhs = np.array(U.reshape(-1, N).T, order="F")   # (N, R), Fortran order: a fresh copy
    x, info = dtbtrs(ab, rhs, uplo="U", trans="T", diag="N", overwrite_b=1)
    if info != 0:
        raise ValueError(f"all-pole filter: dtbtrs returned info={info} (den[0] = {den[0]})")
    return np.ascontiguousarray(x.T).reshape(shape)


def _recursion_filters(F: np.ndarray, rows: np.ndarray):
    """Numerators and denominator of ``r z (zI - F)^-1 e_l`` for every row r of ``rows``, every l.

    Returns
    -------
    num : (R, n, n) array
        ``num[r, l]`` are the coefficients in powers of ``z^-1`` (lfilter convention).
    den : (n + 1,) array
    """
    n = F.shape[0]
    den = _charpoly(F)
    R = rows.shape[0]
    num = np.empty((R, n, n))
    for r in range(R):
        for l in range(n):
            e = np.zeros((n, 1))
            e[l, 0] = 1.0
            # ss2tf identity: numerator of c (zI-F)^-1 b is det(zI - F + b c) - det(zI - F)
            strict = _charpoly(F - e @ rows[r:r + 1]) - den
            num[r, l] = strict[1:]          # times z: drop the leading zero
    return num, den


def _fir(num: np.ndarray, V: np.ndarray) -> np.ndarray:
    """``sum_l sum_m num[l, m] V[l, ..., k - m]`` (the numerators as FIR filters), (..., N)."""
    n = num.shape[0]
    out = np.zeros(V.shape[1:], dtype=float)
    tmp = np.empty_like(out)       # one product buffer: no (..., N) temporary per term
    for l in range(n):
        for m in range(num.shape[1]):
            c = num[l, m]
            if c == 0.0:
                continue
            if m == 0:
                np.multiply(V[l], c, out=tmp)
                out += tmp
            else:
                t = tmp[..., m:]
                np.multiply(V[l, ..., :-m], c, out=t)
                out[..., m:] += t
    return out


def state_filter(F: np.ndarray, V: np.ndarray) -> np.ndarray:
    """States of ``x[k+1] = F x[k] + v[k]`` with the initial state folded into ``V``.

    Parameters
    ----------
    F : (n, n) array
    V : (n, ..., N) array
        ``V[:, ..., 0]`` is the initial state ``x[0]`` and ``V[:, ..., k]`` is ``v[k-1]``.

    Returns
    -------
    (n, ..., N) array
        ``X[:, ..., k] = x[k] = sum_m F^m V[:, ..., k-m]``.

    Notes
    -----
    Each state is ``sum_l num_jl(z) / den(z) v_l``: the numerators are applied as short
    FIR sums of shifted arrays and the common all-pole part in one :func:`all_pole` pass.
    """
    n = F.shape[0]
    num, den = _recursion_filters(F, np.eye(n))
    U = np.stack([_fir(num[j], V) for j in range(n)])
    return all_pole(den, U)


def output_filter(F: np.ndarray, C: np.ndarray, V: np.ndarray) -> np.ndarray:
    """``C x[k]`` of the recursion of :func:`state_filter` without forming the states.

    Parameters
    ----------
    F : (n, n) array
    C : (1, n) array
    V : (n, ..., N) array

    Returns
    -------
    (..., N) array
    """
    num, den = _recursion_filters(F, np.atleast_2d(C))
    return all_pole(den, _fir(num[0], V))


def simulate_discrete(Ad, Bd, C, u, x0=None, *, states: bool = False):
    """Simulate ``x[k+1] = Ad x[k] + Bd u[k]``, ``y = C x`` from ``x[0] = x0``.

    Parameters
    ----------
    Ad : (n, n) array
    Bd : (n, 1) array
    C : (1, n) array
    u : (N,) array
    x0 : (n,) array, optional
    states : bool
        Also return the states ``(n, N)``.

    Returns
    -------
    y : (N,) array
    X : (n, N) array, only if ``states``
    """
    n = Ad.shape[0]
    u = np.asarray(u, dtype=float)
    V = np.empty((n, u.size))
    V[:, 0] = 0.0 if x0 is None else np.ravel(x0)
    V[:, 1:] = Bd * u[None, :-1]
    if states:
        X = state_filter(Ad, V)
        return mix(C, X)[0], X
    return output_filter(Ad, C, V)
