"""Continuous-time structured state-space prediction-error method (like MATLAB ``ssest``/``pem``).

Model (innovations form, continuous time)::

    x' = A(p) x + B(p) u + K e,    y = C x + e

sampled exactly at the log's sample time ``dt`` with ``u`` and ``e`` held over each
sample (zero-order hold of ``[B K]`` jointly)::

    Ad = exp(A dt),  Gamma = int_0^dt exp(A s) ds,  Bd = Gamma B,  Kd = Gamma K

One-step-ahead predictor, residuals and loss::

    xh[k+1] = (Ad - Kd C) xh[k] + Bd u[k] + Kd y[k],   xh[0] = x0
    e[k]    = y[k] - C xh[k],      V = mean(e^2)

``focus="prediction"`` estimates ``K``; ``focus="simulation"`` fixes ``K = 0`` (output
error; the simulation may then be unstable, as Category I/II actuators are). The
structure parameters, ``K`` and ``x0`` are estimated together by
:func:`scipy.optimize.least_squares`.

Jacobian. Forward sensitivities of the predictor: differentiating the recursion gives,
for each parameter ``th``, again an LTI recursion with the same ``F = Ad - Kd C``::

    dxh[k+1] = F dxh[k] + (dAd - dKd C) xh[k] + dBd u[k] + dKd y[k],   dxh[0] = dx0/dth

with ``dAd``, ``dGamma`` the Frechet derivatives of the block exponential. All
recursions run through :func:`scipy.signal.lfilter` (see :mod:`.structures`), so a
residual plus Jacobian costs a few vectorised filter passes, not a Python loop over the
samples.

Three implementation choices make a 60,000-sample fit take well under a second:

* the optimiser sees an exactly equivalent (d + 1)-row system built from ``J^T J``,
  ``J^T e`` and ``e^T e`` (:meth:`_Predictor.compressed`), so its per-iteration SVD is
  on a 9 x 8 matrix, not 60,000 x 8;
* the gain is parametrised through the reflection coefficients of the predictor
  polynomial, so every trial point is a stable predictor and no step is wasted on the
  stability boundary (see :class:`_Predictor`);
* products over the long signals avoid multithreaded BLAS (see :mod:`.structures`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import least_squares

from .. import options as O
from ..errors import DataError, IdentificationFailure
from ..options import check_choice, check_order
from ..models import Signal, StateSpaceModel
from . import diagnostics as dg
from .init import candidates
from .structures import (Structure, discretize, discretize_with_derivatives, dot,
                         gram, lstsq_tall, make_structure, mix, output_filter, state_filter)

__all__ = ["IdentResult", "identify"]

#: A predicted output larger than this multiple of the data's scale counts as a blow-up.
BLOWUP_FACTOR = 1e6


@dataclass(frozen=True, eq=False)
class IdentResult:
    """Result of :func:`identify`.

    Attributes
    ----------
    model : StateSpaceModel
        Identified continuous-time model (with the input/output signals and units).
    parameters : dict
        Structure parameter name -> value (fixed ones included).
    std : dict
        Standard deviation of every parameter: the structure parameters (0 for fixed
        ones), ``K1..Kn`` and ``x0_1..x0_n`` when estimated. From the Gauss-Newton
        covariance ``sigma^2 (J^T J)^-1`` with ``sigma^2 = sum e^2 / (N - d)``.
    covariance : (d, d) array
        Covariance of the free parameters, in the order of ``free_names``.
    free_names : tuple of str
    K : (n,) array
        Continuous-time innovations gain (zeros for ``focus="simulation"``).
    x0 : (n,) array
        Initial state in the structure's coordinates.
    dt : float
    n_samples : int
    loss : float
        MATLAB's loss: ``det(E^T E / N)``, the mean squared residual for SISO.
    mse : float
        Mean squared prediction error (= ``loss`` for SISO).
    fpe, aic, bic : float
        See :func:`atbmw_tool.identification.diagnostics.information_criteria`.
    fit : dict
        ``{"estimation": {"simulation": %, "one-step": %}, "validation": {...}}``, NRMSE
        fits (see :func:`~atbmw_tool.identification.diagnostics.nrmse_fit`).
    residual_tests : ResidualTests
        Of the focus predictor's residuals on the estimation data.
    success : bool
    status : int
        ``least_squares`` status (0: max_nfev reached, -1: failure, >0: converged);
        -2 for a non-finite or blown-up fit.
    message : str
    nfev : int
        Residual evaluations over all starts.
    structure : str
    focus : str
    init : str
        The initial estimate the best start came from, e.g. ``"subspace/4"``.
    starts : tuple of (str, float)
        Label and final loss of every start.

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.identification import prbs, synthetic_record
    >>> true = at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [20]], C=[[1, 0]])
    >>> t = np.arange(0, 2, 1e-3); u = prbs(t.size, 1e-3, seed=3, max_integral_s=0.2)
    >>> res = at.identify(t, u, synthetic_record(true, t, u, snr_db=40, seed=4)[0])
    >>> isinstance(res, at.IdentResult), res.free_names[:4]
    (True, ('a21', 'a22', 'b1', 'b2'))
    """

    model: StateSpaceModel
    parameters: dict
    std: dict
    covariance: np.ndarray
    free_names: tuple
    K: np.ndarray
    x0: np.ndarray
    dt: float
    n_samples: int
    loss: float
    mse: float
    fpe: float
    aic: float
    bic: float
    fit: dict
    residual_tests: dg.ResidualTests
    success: bool
    status: int
    message: str
    nfev: int
    structure: str = "companion"
    focus: str = "prediction"
    init: str = ""
    starts: tuple = field(default_factory=tuple)


# ----------------------------------------------------------------------------------------------
# Input validation

#: Largest accepted signal magnitude: 1e7 squares of 1e100 stay far below the float64 limit.
MAX_SIGNAL_MAGNITUDE = 1e100


def _signal(name: str, x, where: str | None = None) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"{name} must be a numeric array", field=name, source=where) from None
    if a.ndim != 1:
        raise DataError(f"{name} must be a 1-D array, got shape {a.shape}", field=name,
                        source=where)
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise DataError(f"{name} contains NaN or Inf (first at index {int(bad[0])})", field=name,
                        source=where, hint="drop or interpolate the bad samples")
    big = float(np.max(np.abs(a), initial=0.0))
    if big > MAX_SIGNAL_MAGNITUDE:
        raise DataError(f"{name} reaches {big:.3g}, beyond {MAX_SIGNAL_MAGNITUDE:g} where sums of "
                        "squares overflow", field=name, source=where,
                        hint="check the log's scale and unit")
    return a


def _check_record(t, u, y, where: str | None = None):
    t = _signal("t", t, where)
    u = _signal("u", u, where)
    y = _signal("y", y, where)
    if not (t.size == u.size == y.size):
        raise DataError(f"t, u and y lengths differ ({t.size}, {u.size}, {y.size})", source=where)
    if t.size < 3:
        raise DataError(f"fewer samples than parameters: only {t.size} samples", source=where)
    try:
        dt = dg.uniform_dt(t)
    except DataError as exc:
        raise exc.with_context(source=where)
    if np.ptp(u) == 0:
        raise DataError("input u is constant: not persistently exciting", field="u", source=where,
                        hint="excite the actuator with a PRBS or a chirp")
    return t, u, y, dt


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


class _Predictor:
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
    """

    def __init__(self, st: Structure, p_full: np.ndarray, free: np.ndarray, dt: float,
                 u: np.ndarray, y: np.ndarray, estimate_K: bool, estimate_x0: bool,
                 fd: bool = False):
        self.st, self.dt, self.u, self.y = st, dt, u, y
        self.p_full = np.array(p_full, dtype=float)
        self.free = free                      # indices of the free structure parameters
        self.n = st.order
        self.nK = self.n if estimate_K else 0
        self.nx = self.n if estimate_x0 else 0
        self.dA = st.dA[free]
        self.dB = st.dB[free]
        self.size = free.size + self.nK + self.nx
        self.fd = fd
        self._key = self._jkey = self._ckey = self._mkey = None
        self.names = (tuple(st.param_names[i] for i in free)
                      + tuple(f"K{i + 1}" for i in range(self.nK))
                      + tuple(f"x0_{i + 1}" for i in range(self.nx)))

    # ---- parametrisation
    def _p(self, theta):
        p = self.p_full.copy()
        p[self.free] = theta[:self.free.size]
        return p

    def _gain(self, p, r) -> np.ndarray:
        """``K`` (n, 1) giving the predictor polynomial with reflection coefficients tanh(r)."""
        return _place_gain(self.st, p, self.dt, np.roots(_reflection_to_poly(np.tanh(r))))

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
        nat = self.natural(theta)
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
        nf = self.free.size
        p = self._p(nat)
        K = nat[nf:nf + self.nK].reshape(-1, 1) if self.nK else np.zeros((self.n, 1))
        x0 = nat[nf + self.nK:] if self.nx else np.zeros(self.n)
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
                F = Ad - Kd @ C
                if self.nK and not np.max(np.abs(np.linalg.eigvals(F))) < 1.0:
                    # only reachable through rounding at the boundary: not a valid predictor
                    return np.full(u.size, np.inf), None
                V = np.empty((n, u.size))
                V[:, 0] = x0
                V[:, 1:] = Bd * u[None, :-1] + Kd * y[None, :-1]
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
        W = np.zeros((n, self.size, N))
        with np.errstate(all="ignore"):
            for i in range(nf):
                dF = dAd[i] - dKd[i] @ C
                W[:, i, 1:] = mix(dF, X[:, :-1]) + dBd[i] * u[None, :-1] + dKd[i] * y[None, :-1]
            for j in range(self.nK):
                # dKd/dK_j = Gamma e_j and dF = -Gamma e_j C: the input is Gamma e_j e[k]
                W[:, nf + j, 1:] = G[:, j:j + 1] * e[None, :-1]
            for j in range(self.nx):
                W[j, nf + self.nK + j, 0] = 1.0
            return output_filter(F, C, W)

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


def _x0_least_squares(st: Structure, p, K, dt, u, y) -> np.ndarray:
    """Initial state minimising the one-step errors for fixed ``p`` and ``K`` (affine in x0)."""
    A, B, C = st.matrices(p)
    n = st.order
    with np.errstate(all="ignore"):
        Ad, Bd, Kd, _ = discretize(A, B, K, dt)
        F = Ad - Kd @ C
        V = np.zeros((n, n + 1, u.size))
        V[:, 0, 1:] = Bd * u[None, :-1] + Kd * y[None, :-1]
        for j in range(n):
            V[j, j + 1, 0] = 1.0
        out = output_filter(F, C, V)
    base, Phi = out[0], out[1:].T
    if not (np.all(np.isfinite(base)) and np.all(np.isfinite(Phi))):
        return np.zeros(n)
    return lstsq_tall(Phi, y - base)


def _perturb(p: np.ndarray, free: np.ndarray, rng: np.random.Generator, scale: float) -> np.ndarray:
    """Multiplicative log-normal perturbation of the free parameters, plus a small additive
    part so that parameters near zero (a21 of a near integrator) can change sign."""
    q = p.copy()
    ref = np.max(np.abs(p[free])) if free.size else 1.0
    z1 = rng.standard_normal(free.size)
    z2 = rng.standard_normal(free.size)
    q[free] = p[free] * np.exp(scale * z1) + 0.01 * scale * ref * z2
    return q


# ----------------------------------------------------------------------------------------------

def identify(t, u, y, *, structure: str = "companion", order: int = 2, fix: dict | None = None,
             focus: str = "prediction", initial_state: str = "estimate", init: str = "auto",
             method: str = "trf", jacobian: str = "sensitivity", n_starts: int = 3,
             max_nfev: int = 200, progress: Callable[[int, float], None] | None = None,
             input: Signal = Signal("u", "V"), output: Signal = Signal("y", "mm"),
             validation: tuple | None = None) -> IdentResult:
    """Estimate a continuous-time structured state-space model from one sampled record.

    Parameters
    ----------
    t, u, y : (N,) arrays
        Uniformly sampled time (s), input and output.
    structure : {"companion", "free"}
        ``companion``: the paper's Table I form (order 2, parameters a21, a22, b1, b2).
        ``free``: observable canonical form of ``order`` (a1..an, b1..bn).
    order : int
        Number of states of the ``free`` structure (``companion`` is always 2).
    fix : dict, optional
        Structure parameters held at given values, e.g. ``{"b1": 0.0, "a21": 0.0}``.
    focus : {"prediction", "simulation"}
        Minimise one-step prediction errors with the innovations gain ``K`` estimated,
        or simulation errors (output error, ``K = 0``).
    initial_state : {"estimate", "zero"}
        Estimate ``x0`` with the other parameters, or assume it is zero.
    init : {"auto", "subspace", "arx"}
        Initial estimate: PO-MOESP subspace or ARX least squares (on the full-rate and
        block-averaged data), converted to continuous time; ``auto`` keeps the one with
        the lowest output error.
    method : {"trf", "lm"}
        ``least_squares`` algorithm.
    jacobian : {"sensitivity", "fd"}
        Analytic forward sensitivities, or finite differences (slower; for checks).
    n_starts : int
        Number of starts (a guard against local minima): the best initial estimate, the
        best one of the other initialisation method, then random log-normal (30 %)
        perturbations of the best. Each runs to convergence; the lowest loss wins.
    max_nfev : int
        Maximum residual evaluations per start.
    progress : callable(int, float), optional
        Called after every residual evaluation with the running evaluation count (over
        all starts) and the cost ``0.5 sum e^2`` of the evaluated point (inf for a
        rejected one).
    input, output : Signal
        Names and units attached to the identified model.
    validation : tuple of (t, u, y), optional
        A second record; its simulation and one-step fits go to ``fit["validation"]``
        (with the initial state re-estimated on that record).

    Returns
    -------
    IdentResult
        A fit that does not converge returns ``success=False`` with a message; only
        invalid input raises.

    Raises
    ------
    DataError
        Invalid signals (lengths, NaN/Inf, non-monotonic or non-uniform time, constant
        input, too few samples) or options (unknown names, unknown fixed parameters).

    Examples
    --------
    A round trip: simulate a known integrating actuator, identify it back.

    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.identification import prbs, synthetic_record
    >>> true = at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [20]], C=[[1, 0]])
    >>> t = np.arange(0, 5, 1e-3)
    >>> u = prbs(t.size, 1e-3, seed=1, max_integral_s=0.2)
    >>> y, _ = synthetic_record(true, t, u, snr_db=40, seed=2)
    >>> res = at.identify(t, u, y, fix={"a21": 0.0, "b1": 0.0})
    >>> res.success, round(res.parameters["a22"], 1), round(res.parameters["b2"], 1)
    (True, -10.0, 20.0)
    >>> abs(res.parameters["b2"] - 20) < 3 * res.std["b2"]
    True
    """
    # ---- options (checked first: the parameter count depends on them)
    structure = check_choice("structure", structure, O.Structure, DataError)
    focus = check_choice("focus", focus, O.Focus, DataError)
    init = check_choice("init", init, O.Init, DataError)
    method = check_choice("method", method, O.Method, DataError)
    jacobian = check_choice("jacobian", jacobian, O.Jacobian, DataError)
    initial_state = check_choice("initial_state", initial_state, O.InitialState, DataError)
    order = check_order(structure, order, DataError)
    if not (isinstance(n_starts, (int, np.integer)) and n_starts >= 1):
        raise DataError(f"n_starts must be a positive integer, got {n_starts!r}", field="n_starts")
    if not (isinstance(max_nfev, (int, np.integer)) and max_nfev >= 1):
        raise DataError(f"max_nfev must be a positive integer, got {max_nfev!r}", field="max_nfev")
    st = make_structure(structure, order)
    fix = dict(fix or {})
    unknown = [k for k in fix if k not in st.param_names]
    if unknown:
        raise DataError(f"fix has unknown parameter {unknown[0]!r}; {structure} parameters are "
                        f"{', '.join(st.param_names)}", field="fix")
    for k, v in fix.items():
        try:
            ok = np.isfinite(float(v))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise DataError(f"fixed value of {k} must be a finite number, got {v!r}",
                            field=f"fix.{k}")
    free = np.array([i for i, nme in enumerate(st.param_names) if nme not in fix], dtype=int)
    estimate_K = focus == "prediction"
    estimate_x0 = initial_state == "estimate"
    d = free.size + (st.order if estimate_K else 0) + (st.order if estimate_x0 else 0)

    # ---- signals
    t, u, y, dt = _check_record(t, u, y)
    N = t.size
    if N < 2 * d:
        raise DataError(f"fewer samples than parameters: {N} samples for {d} free parameters "
                        f"(need at least {2 * d})", hint="use a longer record")
    if validation is not None:
        try:
            tv, uv, yv = validation
        except (TypeError, ValueError):
            raise DataError("validation must be a (t, u, y) tuple", field="validation") from None
        tv, uv, yv, _ = _check_record(tv, uv, yv, where="validation")

    # overflow in a wild trial point is handled by the finiteness checks: no warnings
    try:
        with np.errstate(all="ignore"):
            return _identify(st, fix, free, t, u, y, dt, N, focus, estimate_K, estimate_x0, init,
                             method, jacobian, n_starts, max_nfev, progress, input, output,
                             (tv, uv, yv) if validation is not None else None, structure)
    except np.linalg.LinAlgError as exc:  # a start so wild that a matrix became non-finite
        raise IdentificationFailure(f"identification diverged: {exc}",
                                  hint="check the signals' scale, or try another --init or "
                                  "--structure") from None


def _identify(st, fix, free, t, u, y, dt, N, focus, estimate_K, estimate_x0, init, method,
              jacobian, n_starts, max_nfev, progress, input, output, val, structure):
    # ---- initial estimate
    fixed_vals = np.zeros(st.n_params)
    for k, v in fix.items():
        fixed_vals[st.param_names.index(k)] = float(v)

    def with_fixed(p):
        q = np.array(p, dtype=float)
        for k in fix:
            q[st.param_names.index(k)] = fixed_vals[st.param_names.index(k)]
        return q

    zeroK = np.zeros((st.order, 1))
    scored = []
    for label, p in candidates(st, dt, u, y, method=init):
        p = with_fixed(p)
        scored.append((_output_error(st, p, dt, u, y, estimate_x0), label, p))
    scored = [s for s in scored if np.isfinite(s[0])]
    if not scored:
        # every fit failed or blows up: a generic slow stable guess scaled to the data
        scored.append((np.inf, "fallback", with_fixed(_fallback(st, u, y, dt))))
    scored.sort(key=lambda s: s[0])
    _, init_label, p_init = scored[0]

    # ---- optimisation from several starts: the best initial estimate, the runner-up
    # from the other method (if any), then random perturbations of the best
    rng = np.random.default_rng(12345)
    starts = [(init_label, p_init)]
    other = [s for s in scored[1:] if s[1].split("/")[0] != init_label.split("/")[0]]
    if n_starts > 1 and other:
        starts.append((other[0][1], other[0][2]))
    while len(starts) < n_starts:
        starts.append((f"{init_label}+perturbed{len(starts)}", _perturb(p_init, free, rng, 0.3)))

    counter = {"nfev": 0}
    best = None
    runs = []
    for label, p0 in starts:
        pred = _Predictor(st, p0, free, dt, u, y, estimate_K, estimate_x0, fd=jacobian == "fd")
        K0 = _initial_gain(st, p0, dt, N) if estimate_K else zeroK
        x0 = _x0_least_squares(st, p0, K0, dt, u, y) if estimate_x0 else None
        try:
            theta0 = pred.pack(p0, K0, x0)
        except ValueError:              # no stabilising start gain for this start
            runs.append((label, None))
            continue
        res = _optimize(pred, theta0, method, max_nfev, progress, counter)
        runs.append((label, res))
        if res is not None and np.isfinite(res.cost) and (best is None or res.cost < best[1].cost):
            best = (label, res, pred)

    start_losses = tuple((lab, (2 * r.cost / N) if r is not None else float("inf"))
                         for lab, r in runs)
    if best is None:
        return _failed_result(st, fix, free, p_init, dt, N, input, output, counter["nfev"],
                              structure, focus, init_label, start_losses,
                              "no start gave finite residuals (the initial model blows up)")
    label, res, pred = best
    return _finish(st, fix, pred, res, t, u, y, dt, val, input, output, counter["nfev"],
                   max_nfev, structure, focus, label, start_losses, estimate_K)


def _place_gain(st: Structure, p, dt: float, roots: np.ndarray) -> np.ndarray:
    """``K`` (n, 1) such that ``Ad - Gamma K C`` has the eigenvalues ``roots`` (Ackermann).

    ``Kd = phi(Ad) O^-1 e_n`` with the observability matrix ``O``; ``phi(Ad)`` is formed
    as the product ``prod (Ad - z_i I)``, which stays accurate when ``Ad ~ I`` and the
    roots are near 1 (fast sampling), unlike the sum of powers.
    """
    A, B, C = st.matrices(p)
    n = st.order
    Ad, _, _, G = discretize(A, B, None, dt)
    phi = np.eye(n, dtype=complex)
    for z in roots:
        phi = phi @ (Ad - z * np.eye(n))
    O = np.vstack([C @ np.linalg.matrix_power(Ad, k) for k in range(n)])
    en = np.zeros((n, 1))
    en[-1, 0] = 1.0
    return np.linalg.solve(G, phi.real @ np.linalg.solve(O, en))


def _initial_gain(st: Structure, p, dt: float, N: int) -> np.ndarray:
    """A starting innovations gain ``K`` (n, 1) that makes the predictor stable.

    The predictor poles are placed at the model's poles with unstable ones mirrored
    into the left half plane and every real part at most ``-10 / T`` (T the record
    length): close to the simulation predictor, so the start stays near the
    output-error fit, but stable, which the prediction-error criterion requires.
    """
    A, _, _ = st.matrices(p)
    with np.errstate(all="ignore"):
        s = np.linalg.eigvals(A)
        s = np.minimum(-np.abs(s.real), -10.0 / (N * dt)) + 1j * s.imag
        try:
            K = _place_gain(st, p, dt, np.exp(s * dt))
        except np.linalg.LinAlgError:
            return np.zeros((st.order, 1))
    return K if np.all(np.isfinite(K)) else np.zeros((st.order, 1))


def _output_error(st: Structure, p, dt, u, y, estimate_x0: bool) -> float:
    """Mean squared simulation error of the structure at ``p`` (x0 by least squares), or inf."""
    zeroK = np.zeros((st.order, 1))
    x0 = _x0_least_squares(st, p, zeroK, dt, u, y) if estimate_x0 else np.zeros(st.order)
    with np.errstate(all="ignore"):
        A, B, C = st.matrices(p)
        Ad, Bd, _, _ = discretize(A, B, None, dt)
        e = y - dg.predict(Ad, Bd, zeroK, C, 0.0, u, y, x0, None)
        V = float(np.mean(e * e))
    return V if np.isfinite(V) else np.inf


def _optimize(pred: _Predictor, theta0, method, max_nfev, progress, counter):
    """One ``least_squares`` run on the compressed system; None if theta0 is not finite."""
    if not np.all(np.isfinite(pred.residuals(theta0))):
        return None
    big = None

    def fun(theta):
        c, _ = pred.compressed(theta)
        counter["nfev"] += 1
        if progress is not None:
            finite = np.all(np.isfinite(c))
            progress(counter["nfev"], 0.5 * float(c @ c) if finite else float("inf"))
        if method == "lm" and not np.all(np.isfinite(c)):
            return big          # MINPACK needs finite values: a huge cost rejects the step
        return c

    def jac(theta, *_):
        return pred.compressed(theta)[1]

    c0, _ = pred.compressed(theta0)
    big = np.full(c0.size, 1e100)
    try:
        return least_squares(fun, theta0, jac=jac, method=method, x_scale="jac", max_nfev=max_nfev)
    except (ValueError, np.linalg.LinAlgError):    # pragma: no cover - defensive
        return None


def _fallback(st: Structure, u, y, dt) -> np.ndarray:
    """A slow stable second-order guess scaled to the data (used only if every fit failed)."""
    T = dt * u.size
    w = 10.0 / T
    gain = np.std(y) / (np.std(u) or 1.0) * w
    den = np.poly(-w * np.ones(st.order))
    num = np.zeros(st.order)
    num[-1] = gain * den[-1] / w
    return st.from_transfer(num, den)


def _params_dict(st: Structure, p) -> dict:
    return {nme: float(v) for nme, v in zip(st.param_names, p)}


def _failed_result(st, fix, free, p, dt, N, input, output, nfev, structure, focus, init_label,
                   starts, message):
    A, B, C = st.matrices(p)
    n = st.order
    model = StateSpaceModel(A, B, C, dt=None, input=input, output=output)
    names = tuple(st.param_names[i] for i in free)
    nan = float("nan")
    std = {nme: (0.0 if nme in fix else nan) for nme in st.param_names}
    rt = dg.ResidualTests.unavailable()
    return IdentResult(model, _params_dict(st, p), std, np.full((len(names),) * 2, nan), names,
                       np.zeros(n), np.zeros(n), dt, N, nan, nan, nan, nan, nan,
                       {"estimation": {"simulation": nan, "one-step": nan}}, rt, False, -2, message,
                       nfev, structure, focus, init_label, starts)


def _covariance(JTJ: np.ndarray, sigma2: float) -> np.ndarray:
    """``sigma2 (J^T J)^-1`` with diagonal scaling (a pseudo-inverse if rank deficient)."""
    s = np.sqrt(np.diag(JTJ))
    s[s == 0] = 1.0
    Ginv = np.linalg.pinv(JTJ / np.outer(s, s), rcond=1e-13, hermitian=True)
    return sigma2 * Ginv / np.outer(s, s)


def _finish(st, fix, pred, res, t, u, y, dt, validation, input, output, nfev, max_nfev,
            structure, focus, label, starts, estimate_K) -> IdentResult:
    N = t.size
    theta = res.x
    p, K, x0 = pred.split(theta)
    A, B, C = st.matrices(p)
    model = StateSpaceModel(A, B, C, dt=None, input=input, output=output)
    e = pred.residuals(theta)
    d = pred.size
    success = bool(res.status > 0)
    status = int(res.status)
    message = str(res.message)
    if res.status == 0:
        message = f"not converged: maximum number of evaluations reached (max_nfev={max_nfev})"
    elif res.status < 0:
        message = f"optimizer failed: {res.message}"
    finite = np.all(np.isfinite(e))
    scale = np.max(np.abs(y)) + np.std(y) + 1e-300
    if not finite or np.max(np.abs(y - e)) > BLOWUP_FACTOR * scale:
        success, status = False, -2
        message = "fit blew up: the predicted output is not finite or diverges"

    V = float(np.mean(e * e)) if finite else float("inf")
    if finite and N > d:
        cov = _covariance(pred.gram(theta), dot(e, e) / (N - d))
    else:
        cov = np.full((d, d), np.nan)
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    std = {nme: 0.0 for nme in st.param_names if nme in fix}
    std.update({nme: float(s) for nme, s in zip(pred.names, sd)})
    std = {nme: std[nme] for nme in (*st.param_names, *pred.names[len(pred.free):])}
    crit = dg.information_criteria(V, N, d)

    # fits: simulation (K = 0, estimated x0) and the one-step predictor
    Ad, Bd, Kd, _ = discretize(A, B, K, dt)
    with np.errstate(all="ignore"):
        ysim = dg.predict(Ad, Bd, np.zeros_like(Kd), C, 0.0, u, y, x0, None)
        y1 = y - e
    fit = {"estimation": {"simulation": dg.nrmse_fit(y, ysim), "one-step": dg.nrmse_fit(y, y1)}}
    if validation:
        tv, uv, yv = validation
        Kv = K.ravel() if estimate_K else None
        fit["validation"] = {
            "simulation": dg.compare(model, tv, uv, yv, "simulation")[1],
            "one-step": dg.compare(model, tv, uv, yv, 1, K=Kv)[1],
        }
    rt = dg.residual_tests(e, u) if finite else dg.ResidualTests.unavailable()
    return IdentResult(model=model, parameters=_params_dict(st, p), std=std, covariance=cov,
                       free_names=pred.names, K=K.ravel().copy(), x0=np.asarray(x0, float).copy(),
                       dt=dt, n_samples=N, loss=V, mse=V, fpe=crit["fpe"], aic=crit["aic"],
                       bic=crit["bic"], fit=fit, residual_tests=rt, success=success, status=status,
                       message=message, nfev=nfev, structure=structure, focus=focus, init=label,
                       starts=starts)
