"""Excitation signals and synthetic (simulated, noisy) records for identification tests.

Why a drift-bounded PRBS: the Table I actuators are near integrators (Category I) or
have a slow right-half-plane pole (Category II). A classical random binary signal has a
running integral that wanders like a random walk, so the position of such a plant
drifts by ``~ sqrt(T)`` over a long record and, with a fixed SNR, the drift dominates
the output variance and drowns the fast dynamics. :func:`prbs` therefore corrects its
running mean: it stays binary and random, but whenever the integral of the signal
leaves a band it forces the next level towards zero mean. The sequence depends only on
the random seed, never on measurements, so the record stays open loop (no feedback,
the input is independent of the noise, so the prediction-error estimate stays
consistent).
"""

from __future__ import annotations

import numpy as np

from ..errors import DataError
from ..models import StateSpaceModel
from .structures import discretize, simulate_discrete

__all__ = ["prbs", "chirp", "synthetic_record"]


def prbs(n_samples: int, dt: float, *, amplitude: float = 1.0, min_hold_s: float = 0.05,
         seed: int | None = None, max_integral_s: float | None = None,
         drift_rate: float = 0.0) -> np.ndarray:
    """A drift-bounded pseudo-random binary sequence of levels ``+-amplitude``.

    The level can switch every ``min_hold_s`` with probability 1/2 (hold times are
    geometric, mean ``2 min_hold_s``), except that while the running integral
    ``I(t) = int_0^t exp(r (t - s)) u(s) ds / amplitude`` is outside
    ``+-max_integral_s`` the next level is forced to the sign that brings it back.

    With ``r = drift_rate = 0`` (default) ``I`` is the plain integral, so
    ``|int_0^t u dt| <= amplitude (max_integral_s + min_hold_s)`` for every t: an
    integrator driven by it stays bounded over any record length. For a plant with a
    slow right-half-plane pole at ``s = r`` (Category II actuators), ``I`` is the
    response of that unstable mode, which the correction then keeps bounded too
    (possible while ``r max_integral_s < 1``). Only a rough prior value of the slow pole
    is needed (e.g. from a first fit); the sequence is still fixed in advance.

    Parameters
    ----------
    n_samples : int
        N.
    dt : float
        Sample time, s.
    amplitude : float
    min_hold_s : float
        Shortest hold, s (rounded to whole samples, at least one).
    seed : int, optional
    max_integral_s : float, optional
        Band on the running integral in seconds of full amplitude; default
        ``4 min_hold_s``. ``inf`` gives the classical (unbounded) random binary signal.
    drift_rate : float
        ``r`` in 1/s (>= 0): the slow unstable pole whose mode is kept bounded.

    Returns
    -------
    (N,) array
    """
    if n_samples < 1 or not dt > 0:
        raise DataError("n_samples must be >= 1 and dt > 0")
    rng = np.random.default_rng(seed)
    m = max(1, int(round(min_hold_s / dt)))
    bound = 4.0 * m * dt if max_integral_s is None else float(max_integral_s)
    if not drift_rate >= 0:
        raise DataError(f"drift_rate must be >= 0, got {drift_rate}", field="drift_rate")
    h = m * dt
    decay = np.exp(drift_rate * h)
    gain = h if drift_rate == 0 else np.expm1(drift_rate * h) / drift_rate
    n_slots = -(-n_samples // m)
    flips = rng.random(n_slots) < 0.5
    levels = np.empty(n_slots)
    s = 1.0 if rng.random() < 0.5 else -1.0
    integral = 0.0
    for i in range(n_slots):
        if i and flips[i]:
            s = -s
        if integral > bound:
            s = -1.0
        elif integral < -bound:
            s = 1.0
        levels[i] = s
        integral = decay * integral + s * gain     # exact for a level held over the slot
    return amplitude * np.repeat(levels, m)[:n_samples]


def chirp(n_samples: int, dt: float, *, amplitude: float = 1.0, f0_hz: float = 0.1,
          f1_hz: float = 20.0, method: str = "logarithmic") -> np.ndarray:
    """A swept sine from ``f0_hz`` to ``f1_hz`` over the record, starting at zero.

    Parameters
    ----------
    n_samples : int
    dt : float
    amplitude : float
    f0_hz, f1_hz : float
    method : {"logarithmic", "linear", "quadratic", "hyperbolic"}
        As :func:`scipy.signal.chirp`.

    Returns
    -------
    (N,) array
    """
    from scipy.signal import chirp as _chirp

    if n_samples < 2 or not dt > 0:
        raise DataError("n_samples must be >= 2 and dt > 0")
    t = np.arange(n_samples) * dt
    return amplitude * _chirp(t, f0=f0_hz, t1=t[-1], f1=f1_hz, method=method, phi=-90.0)


def synthetic_record(model: StateSpaceModel, t, u, *, snr_db: float, seed: int | None = None,
                     x0=None) -> tuple[np.ndarray, np.ndarray]:
    """Exact (ZOH) simulation of a continuous SISO model plus white Gaussian output noise.

    Parameters
    ----------
    model : StateSpaceModel
        Continuous-time SISO model.
    t, u : (N,) arrays
        Uniform time grid and input held over each sample.
    snr_db : float
        ``10 log10(var(y_clean) / var(noise))``.
    seed : int, optional
    x0 : (n,) array, optional
        Initial state (zero by default).

    Returns
    -------
    y_noisy : (N,) array
    y_clean : (N,) array
    """
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float).ravel()
    if t.size != u.size or t.size < 2:
        raise DataError("t and u must have the same length (>= 2)")
    if model.dt is not None or not model.is_siso:
        raise DataError("synthetic_record expects a continuous-time SISO model", field="model")
    dt = (t[-1] - t[0]) / (t.size - 1)
    Ad, Bd, _, _ = discretize(model.A, model.B, None, dt)
    y = simulate_discrete(Ad, Bd, model.C, u, x0) + float(model.D[0, 0]) * u
    sigma = np.sqrt(np.var(y) / 10.0 ** (snr_db / 10.0))
    rng = np.random.default_rng(seed)
    return y + sigma * rng.standard_normal(y.size), y
