"""Model validation: NRMSE fit, k-step-ahead comparison, residual tests, criteria, PD loop.

Everything here is numerics on 1-D arrays over time; nothing reads files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import DataError
from ..timegrid import uniform_dt
from ..models import StateSpaceModel
from .known_loop import KnownLoop
from ..lti.discretize import delay_split
from .delayed_input import delayed_gains, lagged_inputs
from .structures import discretize, dot, lstsq_tall, mix, state_filter

__all__ = ["nrmse_fit", "compare", "predict", "Innovations", "innovations", "ResidualTests", "residual_tests",
           "information_criteria", "simulate_pd_loop", "uniform_dt"]


def nrmse_fit(y: np.ndarray, yhat: np.ndarray) -> float:
    """MATLAB's NRMSE fit in percent: ``100 (1 - ||y - yhat|| / ||y - mean(y)||)``.

    Parameters
    ----------
    y, yhat : (N,) arrays

    Returns
    -------
    float
        100 for a perfect fit; -inf if ``yhat`` is not finite.
    """
    y = np.asarray(y, dtype=float)
    yhat = np.asarray(yhat, dtype=float)
    if not np.all(np.isfinite(yhat)):
        return float("-inf")
    r0 = y - np.mean(y)
    r = y - yhat
    den = np.sqrt(dot(r0, r0))
    if den == 0:
        return float("nan")
    return float(100.0 * (1.0 - np.sqrt(dot(r, r)) / den))


def _siso(model: StateSpaceModel):
    if not model.is_siso:
        raise DataError("only single-input single-output models are supported", field="model")
    if model.dt is not None:
        raise DataError("expects a continuous-time model", field="model")


class Innovations(NamedTuple):
    """A discrete SISO innovations model ``x[k+1] = Ad x + Bd u + Kd e``, ``y = C x + D u + e``.

    Attributes
    ----------
    Ad : (n, n) array
    Bd : (n, 1) or (n, 2) array
        Input gain; behind an input dead time of ``lag`` whole samples and a fraction, the
        gains ``[G0, G1]`` of ``u[k-lag]`` and ``u[k-lag-1]``
        (:func:`~.structures.delayed_gains`).
    Kd : (n, 1) array
        Innovations gain (``Kd = 0``: an output-error model).
    C : (1, n) array
    D : float
    lag : int
        Whole samples of the input dead time.

    Examples
    --------
    >>> import numpy as np
    >>> m = Innovations(np.eye(1), np.ones((1, 1)), np.zeros((1, 1)), np.ones((1, 1)), 0.0)
    >>> predict(m, np.ones(3), np.zeros(3), x0=[0.0], horizon=None)
    array([0., 1., 2.])
    """

    Ad: np.ndarray
    Bd: np.ndarray
    Kd: np.ndarray
    C: np.ndarray
    D: float
    lag: int = 0

    def input_term(self, u: np.ndarray) -> np.ndarray:
        """``Bd u[k]`` (n, N - 1) for the samples ``0..N-2`` (the lagged copies behind a delay)."""
        if self.lag == 0 and self.Bd.shape[1] == 1:
            return self.Bd * u[None, :-1]
        return mix(self.Bd, lagged_inputs(u, self.lag, self.Bd.shape[1] == 2)[:, :-1])


def innovations(model: StateSpaceModel, dt: float, K=None) -> Innovations:
    """The exact sampled innovations model of a continuous SISO ``model`` (its delay included).

    Parameters
    ----------
    model : StateSpaceModel
    dt : float
    K : (n,) array, optional
        Continuous-time innovations gain; ``Kd = Gamma K``.
    """
    n = model.n_states
    Kc = None if K is None else np.reshape(np.asarray(K, dtype=float), (n, 1))
    Ad, Bd, Kd, _ = discretize(model.A, model.B, Kc, dt)
    lag = 0
    if model.delay:
        lag, f = delay_split(model.delay, dt)
        Bd = delayed_gains(model.A, model.B, dt, f)
    return Innovations(Ad, Bd, Kd, model.C, float(model.D[0, 0]), lag)


def predict(model: Innovations, u, y, *, x0, horizon) -> np.ndarray:
    """k-step-ahead prediction ``yhat(t | t - k)`` of a discrete innovations model.

    ``x[k+1] = Ad x + Bd u + Kd e``, ``y = C x + D u + e``. The one-step predictor runs
    on the data; from its state at ``t - k + 1`` the model is simulated without
    innovations for ``k - 1`` samples. Samples before ``k - 1`` are pure simulation from
    ``x0``.

    Parameters
    ----------
    model : Innovations
        ``Ad`` (n, n), ``Bd`` and ``Kd`` (n, 1), ``C`` (1, n), ``D``.
    u, y : (N,) arrays
    x0 : (n,) array
    horizon : int or None
        ``None`` (or ``k >= N``) means pure simulation.

    Returns
    -------
    (N,) array
    """
    Ad, Bd, Kd, C, D = model[:5]
    n = Ad.shape[0]
    N = u.size
    x0 = np.ravel(x0).astype(float)
    with np.errstate(all="ignore"):
        # simulation states from zero
        V = np.zeros((n, N))
        V[:, 1:] = model.input_term(u)
        S = state_filter(Ad, V)
        if horizon is None or horizon >= N or not np.any(Kd):
            Vx = np.zeros((n, N))
            Vx[:, 0] = x0
            X = S + state_filter(Ad, Vx)
            return mix(C, X)[0] + D * u
        k = int(horizon)
        F = Ad - Kd @ C
        Vp = np.zeros((n, N))
        Vp[:, 0] = x0
        Vp[:, 1:] = model.input_term(u) + Kd * (y[None, :-1] - D * u[None, :-1])
        P = state_filter(F, Vp)
        if k == 1:
            return mix(C, P)[0] + D * u
        Akm1 = np.linalg.matrix_power(Ad, k - 1)
        X = np.empty((n, N))
        X[:, k - 1:] = mix(Akm1, P[:, :N - k + 1] - S[:, :N - k + 1]) + S[:, k - 1:]
        # the first k-1 samples have no measurement old enough: simulate from x0
        Ap = np.eye(n)
        for t in range(min(k - 1, N)):
            X[:, t] = Ap @ x0 + S[:, t]
            Ap = Ad @ Ap
        return mix(C, X)[0] + D * u


def compare(model: StateSpaceModel, t, u, y, horizon="simulation", K=None, x0=None):
    """Simulated or k-step-ahead predicted output of ``model`` and its NRMSE fit.

    Parameters
    ----------
    model : StateSpaceModel
        Continuous-time SISO model; discretised exactly (ZOH) at the sample time of ``t``.
    t, u, y : (N,) arrays
    horizon : "simulation" or int
        ``"simulation"``: pure simulation (no measurements used). An integer k >= 1:
        ``yhat(t | t - k)`` with the innovations gain ``K`` (1 is the one-step predictor).
        Without ``K`` every horizon is a simulation.
    K : (n,) array, optional
        Continuous-time innovations gain; ``Kd = int_0^dt exp(A s) ds K``.
    x0 : (n,) array, optional
        Initial state. If None it is estimated by least squares for this horizon (the
        prediction is affine in ``x0``), like MATLAB's ``compare`` does by default.

    Returns
    -------
    yhat : (N,) array
    fit : float
        NRMSE fit in percent.
    """
    _siso(model)
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if not (t.size == u.size == y.size):
        raise DataError(f"t, u and y must have the same length, got {t.size}, {u.size}, {y.size}")
    dt = uniform_dt(t)
    if horizon == "simulation":
        k = None
    elif isinstance(horizon, (int, np.integer)) and horizon >= 1:
        k = int(horizon)
    else:
        raise DataError(f"horizon must be 'simulation' or a positive integer, got {horizon!r}",
                        field="horizon")
    m = innovations(model, dt, K)
    if x0 is None:
        x0 = estimate_x0(m, u, y, k)
    yhat = predict(m, u, y, x0=x0, horizon=k)
    return yhat, nrmse_fit(y, yhat)


def estimate_x0(model: Innovations, u, y, horizon) -> np.ndarray:
    """Least-squares initial state ``(n,)`` for :func:`predict` (the prediction is affine in x0)."""
    n = model.Ad.shape[0]
    base = predict(model, u, y, x0=np.zeros(n), horizon=horizon)
    Phi = np.empty((u.size, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        Phi[:, j] = predict(model, u, y, x0=e, horizon=horizon) - base
    if not (np.all(np.isfinite(Phi)) and np.all(np.isfinite(base))):
        return np.zeros(n)
    return lstsq_tall(Phi, y - base)


@dataclass(frozen=True, eq=False)
class ResidualTests:
    """Whiteness and independence tests of the prediction residuals.

    Attributes
    ----------
    lags_auto : (L + 1,) int array
        0..L.
    autocorr : (L + 1,) array
        Normalised residual autocorrelation (1 at lag 0).
    lags_cross : (2 L + 1,) int array
        -L..L; a positive lag pairs ``e[k + lag]`` with ``u[k]`` (input leads).
    crosscorr : (2 L + 1,) array
        Normalised residual-input cross-correlation.
    band : float
        Half-width of the pointwise confidence band, ``z / sqrt(N)`` (z = 2.576 for 99 %), the
        band MATLAB's ``resid`` draws.
    confidence : float
    max_auto : float
        Largest ``|autocorr|`` over lags 1..L.
    max_cross : float
        Largest ``|crosscorr|`` over -L..L.
    auto_passed, cross_passed : bool
        Whether every correlation of the test stays inside its family band.
    family_band_auto, family_band_cross : float
        The bands at which the whole test over its L (2 L + 1) lags has the ``confidence``
        (Šidák: each lag at ``confidence ** (1 / lags)``): a white record fails the test with
        probability 1 - confidence, where the pointwise band would fail it with
        ``1 - 0.99^25 ~ 22 %`` (whiteness) and ``40 %`` (cross-correlation).
    """

    lags_auto: np.ndarray
    autocorr: np.ndarray
    lags_cross: np.ndarray
    crosscorr: np.ndarray
    band: float
    confidence: float
    max_auto: float
    max_cross: float
    auto_passed: bool
    cross_passed: bool
    family_band_auto: float = float("nan")
    family_band_cross: float = float("nan")

    @property
    def passed(self) -> bool:
        return self.auto_passed and self.cross_passed

    def verdict(self, known_loop: bool = False) -> str:
        """One line: whether the tests pass and, when not, what the failure most likely means.

        The cross-correlation's peak tells the causes apart: at a negative lag the input
        depends on past residuals (a closed-loop record); at lag >= 0 part of the input's
        effect is not modelled (a dead time, a lag, friction). Whiteness failing alone means
        unmodelled dynamics or coloured noise. ``known_loop``: the residuals are a known loop's
        simulation error, which the loop's own feedback colours.

        Examples
        --------
        >>> import numpy as np
        >>> rng = np.random.default_rng(0)
        >>> residual_tests(rng.standard_normal(4000), rng.standard_normal(4000)).verdict()[:22]
        'residual tests pass: w'
        """
        figures = (f"whiteness max |r| {self.max_auto:.3g} (band {self.family_band_auto:.3g}), "
                   f"input cross-correlation max {self.max_cross:.3g} (band "
                   f"{self.family_band_cross:.3g}), {self.confidence:.0%} over all lags")
        if self.passed:
            return f"residual tests pass: {figures}"
        if not np.all(np.isfinite(self.crosscorr)):
            return "residual tests unavailable: the fit failed"
        peak = int(self.lags_cross[np.argmax(np.abs(self.crosscorr))])
        if known_loop:
            cause = ("the known loop's simulation error is coloured: dynamics in the loop the "
                     "model lacks (a delay, a lag, the friction law) or a drifting record")
        elif not self.cross_passed and peak < 0:
            cause = ("the input depends on past residuals, as in a closed-loop record: identify "
                     "from an open-loop log, or with --friction and --loop")
        elif not self.cross_passed:
            cause = (f"the input's effect is not all modelled (cross-correlation peak at lag "
                     f"{peak}): an unmodelled dead time or lag (try --delay auto, --structure "
                     "lag or a higher --order) or friction (--friction coulomb)")
        else:
            cause = ("the residuals are coloured: unmodelled dynamics (a delay, a lag, friction) "
                     "or coloured noise")
        return (f"residual tests FAIL ({figures}): {cause}; the σ are not trustworthy, and "
                "--robust-to identified refuses this model without --force")

    @classmethod
    def unavailable(cls, max_lag: int = 25, confidence: float = 0.99) -> "ResidualTests":
        """Placeholder for a failed fit: NaN correlations, both tests failed."""
        L = int(max_lag)
        nan = float("nan")
        return cls(np.arange(L + 1), np.full(L + 1, nan), np.arange(-L, L + 1),
                   np.full(2 * L + 1, nan), nan, confidence, nan, nan, False, False)

    def as_dict(self) -> dict:
        return {"band": self.band, "confidence": self.confidence,
                "autocorrelation": {"max": self.max_auto, "passed": self.auto_passed,
                                    "band": self.family_band_auto},
                "cross_correlation": {"max": self.max_cross, "passed": self.cross_passed,
                                      "band": self.family_band_cross},
                "band_note": "band: pointwise (per lag, as MATLAB resid draws it); each test's "
                             "band holds the confidence over all its lags (Sidak)"}


def residual_tests(e, u, max_lag: int = 25, confidence: float = 0.99) -> ResidualTests:
    """Autocorrelation of ``e`` (lags 1..L) and cross-correlation with ``u`` (lags -L..L).

    Parameters
    ----------
    e, u : (N,) arrays
        Residuals and input.
    max_lag : int
    confidence : float
        Level of the two-sided band ``+-z / sqrt(N)`` under the hypothesis of white,
        input-independent residuals.

    Notes
    -----
    As in MATLAB's ``resid`` the band is pointwise (per lag): even for perfectly white
    residuals the largest of 25 autocorrelations leaves a 99 % band with probability
    ``1 - 0.99^25 ~ 22 %``, so a marginal failure is not by itself evidence of a bad
    model. The input is the full record, so for closed-loop data (input correlated
    with past noise) the negative-lag cross-correlation is expected to fail.
    """
    from scipy.special import ndtri  # scipy.stats.norm.ppf, without importing scipy.stats

    e = np.asarray(e, dtype=float) - np.mean(e)
    u = np.asarray(u, dtype=float) - np.mean(u)
    N = e.size
    L = int(min(max_lag, N - 1))
    ee = dot(e, e)
    uu = dot(u, u)
    auto = np.array([dot(e[:N - k], e[k:]) for k in range(L + 1)]) / (ee if ee > 0 else 1.0)
    norm_c = np.sqrt(ee * uu) if ee > 0 and uu > 0 else 1.0
    lags = np.arange(-L, L + 1)
    cross = np.array([dot(e[k:], u[:N - k]) if k >= 0 else dot(e[:N + k], u[-k:])
                      for k in lags]) / norm_c
    band = float(ndtri(0.5 + confidence / 2) / np.sqrt(N))
    fam_auto, fam_cross = (float(ndtri(0.5 + confidence ** (1.0 / max(m, 1)) / 2) / np.sqrt(N))
                           for m in (L, 2 * L + 1))
    ma = float(np.max(np.abs(auto[1:]))) if L >= 1 else 0.0
    mc = float(np.max(np.abs(cross)))
    return ResidualTests(np.arange(L + 1), auto, lags, cross, band, confidence, ma, mc,
                         ma <= fam_auto, mc <= fam_cross, fam_auto, fam_cross)


def information_criteria(V: float, N: int, d: int) -> dict[str, float]:
    """MATLAB's criteria for a SISO model with loss V (mean squared residual).

    ``FPE = V (1 + d/N) / (1 - d/N)``;
    ``AIC = N log V + 2 d + N (log 2 pi + 1)`` (MATLAB's "raw" AIC: minus twice the
    Gaussian log-likelihood plus 2 d);
    ``BIC = N log V + d log N + N (log 2 pi + 1)`` (same likelihood constant, so AIC and
    BIC differ only by their penalties). ``d`` counts every estimated parameter.
    """
    const = N * (np.log(2 * np.pi) + 1.0)
    with np.errstate(all="ignore"):
        logV = np.log(V) if V > 0 else -np.inf
        fpe = V * (1 + d / N) / (1 - d / N) if d < N else np.inf
    return {"fpe": float(fpe), "aic": float(N * logV + 2 * d + const),
            "bic": float(N * logV + d * np.log(N) + const)}


def simulate_pd_loop(model: StateSpaceModel, t, qg, loop: KnownLoop, gtau: float, *,
                     force=None, x0=None):
    """Simulate ``model`` inside the EMPS position loop, driven by the reference ``qg``.

    The controller is the benchmark's discrete PD law (a :class:`.known_loop.KnownLoop`)
    at the sample time of ``t``, which must be the loop's ``dt``::

        v[k]   = (q[k] - q[k-2]) / (2 dt)          # derivative of the 2-tap mean filter
        vir[k] = sat(kp kv (qg[k] - q[k]) - kv v[k], u_limits)

    ``vir`` is held over the sample (ZOH) and the plant input is
    ``u_eff = vir + force / gtau``: an external force (N) on the load is an input
    disturbance in volts through the drive gain.

    For the EMPS validation set pass ``force = gtau * pulses_N``: the logged ``vir``
    jumps by exactly the pulse value (5.0) at every pulse edge, before the loop can
    react, so the pulses are added to the drive signal in its own unit (volts); read
    as newtons (``force = pulses_N``) they would be 35 times too small.

    Parameters
    ----------
    model : StateSpaceModel
        Continuous SISO plant from volts to position (in the unit of ``qg``).
    t, qg : (N,) arrays
    loop : KnownLoop
        ``kp`` (1/s), ``kv`` (V per position unit / s), the saturation ``u_limits`` (V;
        None: none) and the loop's sample time ``dt`` (s).
    gtau : float
        Drive gain, N/V.
    force : (N,) array, optional
        Disturbance force in N, added at the plant input as ``force / gtau``.
    x0 : (n,) array, optional
        Initial plant state (zero by default).

    Returns
    -------
    y : (N,) array
        Simulated position.
    u : (N,) array
        Saturated controller output ``vir``.

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.identification.known_loop import KnownLoop
    >>> plant = at.StateSpaceModel([[0, 1], [0, -2.14]], [[0], [0.37]], [[1, 0]])
    >>> t = np.arange(3000) * 1e-3
    >>> y, u = simulate_pd_loop(plant, t, np.full(t.size, 0.01), KnownLoop(160.18, 243.45,
    ...                         (-10.0, 10.0)), 35.15)
    >>> round(float(y[-1]), 4), float(np.max(u))
    (0.01, 10.0)
    """
    _siso(model)
    t = np.asarray(t, dtype=float)
    qg = np.asarray(qg, dtype=float).ravel()
    N = t.size
    if qg.size != N:
        raise DataError(f"t and qg must have the same length, got {N} and {qg.size}")
    dt = uniform_dt(t)
    if abs(dt - loop.dt) > 1e-9 * loop.dt:
        raise DataError(f"the known loop runs at {loop.dt:g} s, the record at {dt:g} s",
                        field="dt")
    Ad, Bd, _, _ = discretize(model.A, model.B, None, dt)
    C = model.C[0]
    D = float(model.D[0, 0])
    if D != 0.0:
        raise DataError("the plant must be strictly proper (D = 0) inside the loop", field="model")
    d = np.zeros(N) if force is None else np.asarray(force, dtype=float).ravel() / gtau
    if d.size != N:
        raise DataError(f"force must have {N} samples, got {d.size}", field="force")
    n = model.n_states
    x = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).ravel().copy()
    Bv = Bd[:, 0]
    y = np.empty(N)
    u = np.empty(N)
    q1 = q2 = float(C @ x)
    # a closed loop with saturation is not LTI: a sample-by-sample loop is required here
    Adl, Cl = Ad.tolist(), C.tolist()
    Bl = Bv.tolist()
    xs = x.tolist()
    kv = loop.kv
    g = loop.kp * kv
    lo, hi = loop.u_limits if loop.u_limits is not None else (-math.inf, math.inf)
    for k in range(N):
        q = sum(c * xi for c, xi in zip(Cl, xs))
        v = (q - q2) / (2.0 * dt)
        uk = g * (qg[k] - q) - kv * v
        uk = hi if uk > hi else (lo if uk < lo else uk)
        y[k] = q
        u[k] = uk
        ue = uk + d[k]
        xs = [sum(a * xi for a, xi in zip(row, xs)) + b * ue for row, b in zip(Adl, Bl)]
        q2, q1 = q1, q
    return y, u
