"""The innovations-form predictor of the prediction-error method and its forward sensitivities.

See :mod:`atbmw_tool.identification.pem` for the predictor, the sensitivities and the
reflection-coefficient parametrization of the gain that keeps every trial point stable.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..lti.discretize import delay_split
from ..models import StateSpaceModel
from .delayed_input import delayed_gains, delayed_gains_with_derivatives, lagged_inputs
from .diagnostics import innovations
from .structures import (Structure, discretize, discretize_with_derivatives, dot, gram,
                         lstsq_tall, mix, output_filter, state_filter)


__all__ = ["Predictor", "Unknowns", "x0_least_squares", "perturb", "place_gain"]


# ----------------------------------------------------------------------------------------------
# Predictor and its sensitivities

def _reflection_to_poly(k: np.ndarray) -> np.ndarray:
    """Monic polynomial (n + 1,) from reflection coefficients (n,) (Levinson step-up).

    Its roots are inside the unit circle exactly when every ``|k_m| < 1`` (Schur-Cohn).
    """
    a = np.ones(1)
    for km in k:
        a = np.concatenate([a, [0.0]]) + km * np.concatenate([[0.0], a[::-1]])
    return a


def _poly_to_reflection(a: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_reflection_to_poly` (step-down); ValueError if not stable."""
    a = np.asarray(a, dtype=float) / a[0]
    n = a.size - 1
    k = np.empty(n)
    for m in range(n, 0, -1):
        km = a[m]
        if not abs(km) < 1.0:
            raise ValueError("polynomial is not stable")
        k[m - 1] = km
        a = (a[:m] - km * a[m:0:-1]) / (1.0 - km * km)
    return k


class Unknowns(NamedTuple):
    """What a fit estimates: the layout of the natural parameters ``[p_free, K, x0]``.

    Attributes
    ----------
    free : (d_p,) int array
        Indices of the free structure parameters (the others keep their values).
    K : bool
        Whether the innovations gain ``K`` (n,) is estimated (else it is zero).
    x0 : bool
        Whether the initial state ``x0`` (n,) is estimated (else it is zero).

    Examples
    --------
    >>> import numpy as np
    >>> Unknowns(np.array([1, 3]), K=True, x0=False).K
    True
    """

    free: np.ndarray
    K: bool
    x0: bool


class Predictor:
    """Residuals and Jacobian of the one-step predictor for the parameter vector theta.

    Natural parameters are ``[p_free, K (n, if estimated), x0 (n, if estimated)]``;
    those are what the result reports. The optimiser works on ``theta`` where ``K`` is
    replaced by ``r`` (n,): the predictor polynomial ``det(zI - Ad + Kd C)`` has the
    reflection coefficients ``tanh(r)``, and ``K`` follows by pole placement
    (Ackermann). Every ``theta`` is then a stable predictor, which the prediction-error
    criterion requires; with ``K`` itself as the variable the optimum of a
    near-integrator sits on the stability boundary and half the trial steps were
    rejected. Sensitivities are computed for the natural parameters by the forward
    recursions and mapped to ``theta`` with the Jacobian of the small map
    ``(p, r) -> K`` (central differences on n-dimensional quantities).

    Parameters
    ----------
    st : Structure
    p_full : (n_params,) array
        Structure parameters; the fixed ones keep these values.
    unknowns : Unknowns
        The free structure parameters and whether ``K`` and ``x0`` are estimated.
    dt : float
        Sample time, s.
    u, y : (N,) arrays
        Input and output record.
    fd : bool
        Finite-difference Jacobian instead of the forward sensitivities.
    delay : float
        Input dead time (s), held fixed: the input enters through its lagged copies
        (:func:`~.structures.lagged_inputs`) and the exact gains of the modified z-transform.
    """

    def __init__(self, st: Structure, p_full: np.ndarray, unknowns: Unknowns, dt: float,
                 u: np.ndarray, y: np.ndarray, *, fd: bool = False, delay: float = 0.0):
        free = unknowns.free
        self.st, self.dt, self.u, self.y = st, dt, u, y
        self.delay = float(delay)
        self.lag, self.frac = delay_split(self.delay, dt)
        self.U = lagged_inputs(u, self.lag, self.frac > 0) if self.delay > 0 else None
        self.p_full = np.array(p_full, dtype=float)
        self.free = free                      # indices of the free structure parameters
        self.n = st.order
        self.nK = self.n if unknowns.K else 0
        self.nx = self.n if unknowns.x0 else 0
        self.dA = st.dA[free]
        self.dB = st.dB[free]
        self.size = free.size + self.nK + self.nx
        self.fd = fd
        self._key = self._jkey = self._ckey = self._mkey = None
        self._gain_cache: dict = {}
        self._W = None  # the sensitivity recursions' input buffer, allocated on first use
        self.names = (tuple(st.param_names[i] for i in free)
                      + tuple(f"K{i + 1}" for i in range(self.nK))
                      + tuple(f"x0_{i + 1}" for i in range(self.nx)))

    # ---- parametrisation
    def _p(self, theta):
        p = self.p_full.copy()
        p[self.free] = theta[:self.free.size]
        return p

    def _gain(self, p, r) -> np.ndarray:
        """``K`` (n, 1) giving the predictor polynomial with reflection coefficients tanh(r).

        The central differences of :meth:`_map_jacobian` move either ``p`` or ``r``, so the
        part that depends on ``p`` (a discretisation) and the roots of ``r`` are kept per
        value: the same numbers, computed once.
        """
        kp, kr = np.asarray(p, dtype=float).tobytes(), np.asarray(r, dtype=float).tobytes()
        cache = self._gain_cache
        if len(cache) > 256:
            cache.clear()
        if ("p", kp) not in cache:
            cache["p", kp] = _gain_basis(self.st, p, self.dt)
        if ("r", kr) not in cache:
            cache["r", kr] = np.roots(_reflection_to_poly(np.tanh(r)))
        return _placed_gain(cache["p", kp], cache["r", kr])

    def natural(self, theta) -> np.ndarray:
        """``[p_free, K, x0]`` from ``theta``."""
        theta = np.asarray(theta, dtype=float)
        if not self.nK:
            return theta
        nf = self.free.size
        K = self._gain(self._p(theta), theta[nf:nf + self.nK])
        return np.concatenate([theta[:nf], K.ravel(), theta[nf + self.nK:]])

    def split(self, theta):
        """Full structure parameters (n_params,), ``K`` (n, 1) and ``x0`` (n,) at ``theta``."""
        return self._parts(self.natural(theta))

    def _parts(self, nat):
        """Full structure parameters, ``K`` (n, 1) and ``x0`` (n,) of natural parameters."""
        nf = self.free.size
        p = self._p(nat)
        K = nat[nf:nf + self.nK].reshape(-1, 1) if self.nK else np.zeros((self.n, 1))
        x0 = nat[nf + self.nK:] if self.nx else np.zeros(self.n)
        return p, K, x0

    def pack(self, p, K=None, x0=None):
        """``theta`` from the full structure parameters, a stabilising ``K`` and ``x0``."""
        parts = [np.asarray(p, dtype=float)[self.free]]
        if self.nK:
            A, B, C = self.st.matrices(p)
            Kc = np.zeros((self.n, 1)) if K is None else np.reshape(K, (self.n, 1))
            Ad, _, Kd, _ = discretize(A, B, Kc, self.dt)
            k = _poly_to_reflection(np.real(np.poly(Ad - Kd @ C)))
            parts.append(np.arctanh(np.clip(k, -1 + 1e-15, 1 - 1e-15)))
        if self.nx:
            parts.append(np.zeros(self.n) if x0 is None else np.ravel(x0))
        return np.concatenate(parts)

    def _map_jacobian(self, theta) -> np.ndarray:
        """``d natural / d theta`` (d, d): identity except the K rows."""
        key = np.asarray(theta, dtype=float).tobytes()
        if key == self._mkey:
            return self._M
        d, nf, nK = self.size, self.free.size, self.nK
        M = np.eye(d)
        if nK:
            theta = np.asarray(theta, dtype=float)
            rows = slice(nf, nf + nK)
            M[rows, rows] = 0.0
            for i in range(nf + nK):
                if i < nf and not np.any(self.dA[i]):
                    continue                      # parameters of B only do not move K
                h = 1e-6 * max(1.0, abs(theta[i]))
                a, b = theta.copy(), theta.copy()
                a[i] += h
                b[i] -= h
                Ka = self._gain(self._p(a), a[nf:nf + nK]).ravel()
                Kb = self._gain(self._p(b), b[nf:nf + nK]).ravel()
                M[rows, i] = (Ka - Kb) / (2 * h)
        self._mkey, self._M = key, M
        return M

    # ---- predictor
    def _run(self, nat, derivatives: bool):
        p, K, x0 = self._parts(nat)
        A, B, C = self.st.matrices(p)
        n, u, y = self.n, self.u, self.y
        with np.errstate(all="ignore"):
            try:
                if derivatives:
                    Ad, Bd, Kd, G, dAd, dBd, dKd = discretize_with_derivatives(
                        A, B, K, self.dt, self.dA, self.dB)
                else:
                    Ad, Bd, Kd, G = discretize(A, B, K, self.dt)
                    dAd = dBd = dKd = None
                if self.U is not None and self.frac > 0:  # a whole-sample delay keeps Gamma B
                    if derivatives:
                        Bd, dBd = delayed_gains_with_derivatives(A, B, self.dt, self.frac,
                                                                 self.dA, self.dB)
                    else:
                        Bd = delayed_gains(A, B, self.dt, self.frac)
                F = Ad - Kd @ C
                if self.nK and not np.max(np.abs(np.linalg.eigvals(F))) < 1.0:
                    # only reachable through rounding at the boundary: not a valid predictor
                    return np.full(u.size, np.inf), None
                V = np.empty((n, u.size))
                V[:, 0] = x0
                V[:, 1:] = self._input_term(Bd) + Kd * y[None, :-1]
                X = state_filter(F, V)
                e = y - mix(C, X)[0]
            except (ValueError, np.linalg.LinAlgError, OverflowError):
                return np.full(u.size, np.inf), None
        return e, (F, X, C, G, dAd, dBd, dKd)

    def residuals(self, theta) -> np.ndarray:
        """One-step prediction errors ``e = y - yhat``, shape (N,)."""
        key = np.asarray(theta, dtype=float).tobytes()
        if key != self._key:
            try:
                nat = self.natural(theta)
                e, state = self._run(nat, derivatives=not self.fd)
            except (ValueError, np.linalg.LinAlgError):
                e, state = np.full(self.u.size, np.inf), None
            self._key, self._state = key, (e, state)
        return self._state[0]

    def _sens(self, theta):
        """``(S, natural)``: ``d yhat / d theta`` (fd) or ``d yhat / d natural`` (sensitivity)."""
        key = np.asarray(theta, dtype=float).tobytes()
        if key == self._jkey:
            return self._S
        e = self.residuals(theta)
        N = self.u.size
        if not np.all(np.isfinite(e)):
            out = (np.zeros((self.size, N)), False)
        elif self.fd:
            out = (self._fd(theta, e), False)
        else:
            out = (self._forward_sensitivities(e, *self._state[1]), True)
        if not np.all(np.isfinite(out[0])):
            out = (np.nan_to_num(out[0], nan=0.0, posinf=0.0, neginf=0.0), out[1])
        self._jkey, self._S = key, out
        return out

    def sensitivities(self, theta) -> np.ndarray:
        """``S = d yhat / d theta``, shape (d, N) (the Jacobian of e is ``-S.T``)."""
        S, natural = self._sens(theta)
        if natural and self.nK:
            return mix(self._map_jacobian(theta).T, S)
        return S

    def jacobian(self, theta) -> np.ndarray:
        """``d yhat / d natural`` (N, d) at ``theta``: the predictions' Jacobian in the
        natural parameters ``[p_free, K, x0]`` (the covariance's coordinates)."""
        S, natural = self._sens(theta)
        if not natural and self.nK:
            S = np.linalg.pinv(self._map_jacobian(theta).T) @ S
        return S.T

    def _grams(self, theta):
        """``J^T J`` and ``-J^T e`` in theta, and ``J^T J`` in the natural parameters.

        Only these d x d products are needed, so the map to theta is applied to them
        (``M^T G M``) rather than to the (d, N) sensitivities.
        """
        S, natural = self._sens(theta)
        e = self.residuals(theta)
        G = gram(S)
        g = np.einsum("ik,k->i", S, e)
        if not self.nK:
            return G, g, G
        M = self._map_jacobian(theta)
        if natural:
            return M.T @ G @ M, M.T @ g, G
        P = np.linalg.pinv(M.T)
        return G, g, P @ G @ P.T

    def _forward_sensitivities(self, e, F, X, C, G, dAd, dBd, dKd):
        n, u, y = self.n, self.u, self.y
        N = u.size
        nf = self.free.size
        W = self._sensitivity_inputs()
        with np.errstate(all="ignore"):
            for i in range(nf):
                dF = dAd[i] - dKd[i] @ C
                if np.any(dF) or np.any(dKd[i]):
                    W[:, i, 1:] = (mix(dF, X[:, :-1]) + self._input_term(dBd[i])
                                   + dKd[i] * y[None, :-1])
                elif self.U is None:   # a parameter of B only: dF and dKd are exactly zero
                    np.multiply(dBd[i], u[None, :-1], out=W[:, i, 1:])
                else:
                    W[:, i, 1:] = self._input_term(dBd[i])
            for j in range(self.nK):
                # dKd/dK_j = Gamma e_j and dF = -Gamma e_j C: the input is Gamma e_j e[k]
                W[:, nf + j, 1:] = G[:, j:j + 1] * e[None, :-1]
            for j in range(self.nx):
                W[j, nf + self.nK + j, 0] = 1.0
            return output_filter(F, C, W)

    def _input_term(self, gains: np.ndarray) -> np.ndarray:
        """``gains u[k]`` for samples ``0..N-2``, (n, N - 1): ``gains`` (n, 1) without a delay,
        (n, p) on the lagged copies of ``u`` with one."""
        if self.U is None:
            return gains * self.u[None, :-1]
        return mix(gains, self.U[:, :-1])

    def _sensitivity_inputs(self) -> np.ndarray:
        """The (n, d, N) input buffer of the sensitivity recursions, allocated once.

        Every evaluation overwrites the samples ``1..N-1`` of the structure and gain rows
        and writes the same unit entries of the initial-state rows; sample 0 of the others
        stays zero.
        """
        if self._W is None:
            self._W = np.zeros((self.n, self.size, self.u.size))
        return self._W

    def _fd(self, theta, e):
        theta = np.asarray(theta, dtype=float)
        S = np.empty((self.size, e.size))
        for i in range(self.size):
            h = np.sqrt(np.finfo(float).eps) * max(1.0, abs(theta[i]))
            th = theta.copy()
            th[i] += h
            try:
                ei, _ = self._run(self.natural(th), derivatives=False)
            except (ValueError, np.linalg.LinAlgError):
                ei = np.full(e.size, np.nan)
            S[i] = (e - ei) / h
        return S

    def compressed(self, theta):
        """An equivalent (d + 1)-row least-squares system at ``theta``.

        With ``[J e] = Q [[R, q], [0, rho]]`` (thin QR of the (N, d + 1) matrix), the
        Gauss-Newton model ``0.5 ||e + J s||^2 = 0.5 ||q + R s||^2 + 0.5 rho^2``, the
        gradient ``J^T e = R^T q`` and the cost ``0.5 (||q||^2 + rho^2)`` are exactly
        those of the full problem. Handing ``least_squares`` the residual ``[q, rho]``
        and Jacobian ``[[R], [0]]`` therefore changes none of its steps, but its
        per-iteration SVD/QR is done on a (d + 1, d) matrix instead of (N, d). The
        factor comes from a Cholesky factorisation of the scaled Gram matrix.

        Returns
        -------
        c : (d + 1,) array
        Jc : (d + 1, d) array
        """
        key = np.asarray(theta, dtype=float).tobytes()
        if key == self._ckey:
            return self._compressed
        self._ckey = key
        self._compressed = out = self._compress(theta)
        return out

    def _compress(self, theta):
        e = self.residuals(theta)
        d = self.size
        if not np.all(np.isfinite(e)):
            return np.full(d + 1, np.inf), np.zeros((d + 1, d))
        G, g, _ = self._grams(theta)
        ee = dot(e, e)
        Gm = np.empty((d + 1, d + 1))
        Gm[:d, :d] = G
        Gm[:d, d] = Gm[d, :d] = -g
        Gm[d, d] = ee
        sc = np.sqrt(np.diag(Gm))
        sc[sc == 0] = 1.0
        Gs = Gm / np.outer(sc, sc)
        for jitter in (0.0, 1e-14, 1e-12, 1e-10, 1e-8, 1e-6):
            try:
                L = np.linalg.cholesky(Gs + jitter * np.eye(d + 1))
                break
            except np.linalg.LinAlgError:
                continue
        else:   # pragma: no cover - a NaN-free Gram matrix plus 1e-6 I is positive definite
            return np.concatenate([np.zeros(d), [np.sqrt(ee)]]), np.zeros((d + 1, d))
        R = L.T * sc[None, :]
        c = R[:, d].copy()
        c[d] = np.sqrt(max(ee - float(c[:d] @ c[:d]), 0.0))   # keep the cost exact
        return c, R[:, :d]

    def gram(self, theta) -> np.ndarray:
        """``J^T J`` (d, d) at ``theta``, in the natural parameters ``[p_free, K, x0]``."""
        return self._grams(theta)[2]


def x0_least_squares(st: Structure, p, K, dt, u, y, delay: float = 0.0) -> np.ndarray:
    """Initial state minimising the one-step errors for fixed ``p`` and ``K`` (affine in x0),
    behind an input dead time ``delay`` (s)."""
    n = st.order
    with np.errstate(all="ignore"):
        sampled = innovations(StateSpaceModel(*st.matrices(p), delay=delay), dt, K)
        V = np.zeros((n, n + 1, u.size))
        V[:, 0, 1:] = sampled.input_term(u) + sampled.Kd * y[None, :-1]
        for j in range(n):
            V[j, j + 1, 0] = 1.0
        out = output_filter(sampled.Ad - sampled.Kd @ sampled.C, sampled.C, V)
    base, Phi = out[0], out[1:].T
    if not (np.all(np.isfinite(base)) and np.all(np.isfinite(Phi))):
        return np.zeros(n)
    return lstsq_tall(Phi, y - base)


def perturb(p: np.ndarray, free: np.ndarray, rng: np.random.Generator, scale: float) -> np.ndarray:
    """Multiplicative log-normal perturbation of the free parameters, plus a small additive
    part so that parameters near zero (a21 of a near integrator) can change sign."""
    q = p.copy()
    ref = np.max(np.abs(p[free])) if free.size else 1.0
    z1 = rng.standard_normal(free.size)
    z2 = rng.standard_normal(free.size)
    q[free] = p[free] * np.exp(scale * z1) + 0.01 * scale * ref * z2
    return q




def place_gain(st: Structure, p, dt: float, roots: np.ndarray) -> np.ndarray:
    """``K`` (n, 1) such that ``Ad - Gamma K C`` has the eigenvalues ``roots`` (Ackermann).

    ``Kd = phi(Ad) O^-1 e_n`` with the observability matrix ``O``; ``phi(Ad)`` is formed
    as the product ``prod (Ad - z_i I)``, which stays accurate when ``Ad ~ I`` and the
    roots are near 1 (fast sampling), unlike the sum of powers.
    """
    return _placed_gain(_gain_basis(st, p, dt), roots)


def _gain_basis(st: Structure, p, dt: float):
    """The parts of :func:`place_gain` that depend on ``p`` only: ``Ad``, ``Gamma``,
    ``O^-1 e_n``."""
    A, B, C = st.matrices(p)
    n = st.order
    Ad, _, _, G = discretize(A, B, None, dt)
    O = np.vstack([C @ np.linalg.matrix_power(Ad, k) for k in range(n)])
    en = np.zeros((n, 1))
    en[-1, 0] = 1.0
    return Ad, G, np.linalg.solve(O, en)


def _placed_gain(basis, roots: np.ndarray) -> np.ndarray:
    Ad, G, w = basis
    n = Ad.shape[0]
    phi = np.eye(n, dtype=complex)
    for z in roots:
        phi = phi @ (Ad - z * np.eye(n))
    return np.linalg.solve(G, phi.real @ w)
