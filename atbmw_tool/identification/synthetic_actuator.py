"""Logs of a lead-screw actuator with a known truth, for trying identification on.

The truth (:class:`LeadScrew`), in millimetres, volts and seconds::

    u_d(t) = u(t - delay)                       the input, zero-order held at dt, delayed
    d'     = drive_pole (u_d - d)               the drive (a first-order lag)
    v'     = pole (gain (d - F(v)) - v)         the stroke velocity [mm/s]
    x'     = v                                  the stroke [mm]
    F(v)   = coulomb tanh(v / smoothing)        Coulomb friction at the plant input [V]

so that without friction ``x/u = gain drive_pole e^{-delay s} / (s (s/pole + 1) (s + drive_pole))``
(40 mm/V/s, 50 rad/s, 150 rad/s and 3 ms by default). The measured stroke is
``y = Q(x + e)``: ``e`` is Gaussian measurement noise of marginal standard deviation
``noise_std``, white or AR(1) (``e_k = a e_{k-1} + sqrt(1 - a^2) noise_std w_k``,
``a = noise_ar``), added before the quantization ``Q(z) = q rint(z / q)`` (``q = 0``: none).

The truth is integrated by fixed-step RK4, ``substeps`` steps per sample (10 kHz at the
default 1 kHz), independently of :mod:`atbmw_tool.simulation`. The delay must be a whole
number of sub-steps (3 ms = 30 at 10 kHz), so the delayed held input is constant over every
sub-step and RK4 keeps its fourth order: the samples agree with the exact ZOH response of
the frictionless plant to about 1e-9 of their range. The record starts at rest at ``x = 0``
with zero input before ``t = 0``; ``y_clean[k] = x(k dt)``.

Excitations (:data:`EXCITATIONS`), open loop: ``"prbs"``, a random binary signal of
``+-1.5 V`` that switches sign after holds drawn uniformly from 20 to 100 ms (in whole
samples); ``"chirp"``, a logarithmic sweep of 1.5 V amplitude from 0.2 to 40 Hz over the
record (:func:`~atbmw_tool.identification.excitation.chirp`; at 40 Hz the stroke amplitude,
about 0.024 mm, is that of the noise, as on a real bench). The seed is split by
``numpy.random.SeedSequence(seed).spawn(2)`` into an excitation stream and a noise stream,
so the input of a seed does not depend on the noise settings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from ..errors import DataError
from .excitation import chirp

__all__ = ["LeadScrew", "LeadScrewRecord", "EXCITATIONS", "EXCITATION_PARAMETERS", "TRUTH_UNITS", "lead_screw_input",
           "lead_screw_response", "lead_screw_record"]

#: The excitations of :func:`lead_screw_record`.
EXCITATIONS = ("prbs", "chirp")

#: Amplitude [V] and hold range [s] of the PRBS; amplitude [V] and band [Hz] of the chirp.
PRBS_AMPLITUDE, PRBS_HOLD_S = 1.5, (0.02, 0.1)
CHIRP_AMPLITUDE, CHIRP_BAND_HZ = 1.5, (0.2, 40.0)
#: The same, as recorded in a log's metadata.
EXCITATION_PARAMETERS = {"prbs": {"amplitude_V": PRBS_AMPLITUDE, "hold_s": list(PRBS_HOLD_S)},
                         "chirp": {"amplitude_V": CHIRP_AMPLITUDE, "band_Hz": list(CHIRP_BAND_HZ),
                                   "method": "logarithmic"}}

#: Units of the fields of :class:`LeadScrew`.
TRUTH_UNITS = {"gain": "mm/V/s", "pole": "rad/s", "drive_pole": "rad/s", "delay": "s",
               "coulomb": "V", "smoothing": "mm/s", "quantization": "mm", "noise_std": "mm",
               "noise_ar": "1"}


@dataclass(frozen=True)
class LeadScrew:
    """The truth of the lead-screw actuator (units in :data:`TRUTH_UNITS`).

    Attributes
    ----------
    gain : float
        Velocity per volt at the plant input, mm/V/s (> 0).
    pole : float
        Mechanical pole, rad/s (> 0): ``gain / (s (s / pole + 1))``.
    drive_pole : float
        Pole of the drive between the voltage and the plant, rad/s (> 0).
    delay : float
        Input dead time, s (>= 0, a whole number of integration sub-steps).
    coulomb : float
        Coulomb friction at the plant input, V (>= 0; 0 switches it off).
    smoothing : float
        Velocity of the smooth sign ``tanh(v / smoothing)``, mm/s (> 0).
    quantization : float
        Step of the measured stroke, mm (>= 0; 0 switches it off).
    noise_std : float
        Marginal standard deviation of the measurement noise, mm (>= 0).
    noise_ar : float
        AR(1) coefficient of the noise, in (-1, 1); 0 is white noise.
    friction_at : {"input", "plant"}
        Where the friction acts: ``"input"`` subtracts it from the voltage before the drive
        (the identification's friction model, friction at the input of the linear part);
        ``"plant"`` between the drive and the mechanics, where a real screw's friction acts.

    Examples
    --------
    >>> from atbmw_tool.identification.synthetic_actuator import LeadScrew
    >>> LeadScrew().gain, LeadScrew(noise_ar=0.8).noise_ar
    (40.0, 0.8)
    """

    gain: float = 40.0
    pole: float = 50.0
    drive_pole: float = 150.0
    delay: float = 3e-3
    coulomb: float = 0.25
    smoothing: float = 0.5
    quantization: float = 5e-3
    noise_std: float = 0.02
    noise_ar: float = 0.0
    friction_at: str = "input"

    def __post_init__(self):
        for name in ("gain", "pole", "drive_pole", "smoothing"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise DataError(f"must be a positive number, got {getattr(self, name)!r}", field=name)
        for name in ("delay", "coulomb", "quantization", "noise_std"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise DataError(f"must be >= 0, got {getattr(self, name)!r}", field=name)
        if self.friction_at not in ("input", "plant"):
            raise DataError(f"must be 'input' or 'plant', got {self.friction_at!r}",
                            field="friction_at")
        if not -1.0 < self.noise_ar < 1.0:
            raise DataError(f"must be in (-1, 1), got {self.noise_ar!r}", field="noise_ar",
                            hint="0 gives white noise")


@dataclass(frozen=True)
class LeadScrewRecord:
    """One synthetic log (read-only arrays of N samples).

    Attributes
    ----------
    t : (N,) array
        Time, s (``k dt``).
    u : (N,) array
        Input voltage held over each sample, V.
    y : (N,) array
        Measured stroke (noisy, quantized), mm.
    y_clean : (N,) array
        True stroke, mm.
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    y_clean: np.ndarray


class LeadScrewKernel(NamedTuple):
    """The truth as the compiled integrator reads it (sub-step ``h`` in s)."""

    gain: float
    pole: float
    drive_pole: float
    coulomb: float
    smoothing: float
    h: float
    at_input: bool


@njit(cache=True, inline="always")
def _derivatives(p, drive, vel, w):
    """``(d', v')`` of the drive and the stroke velocity under the held input ``w``."""
    friction = p.coulomb * math.tanh(vel / p.smoothing)
    if p.at_input:
        return p.drive_pole * (w - friction - drive), p.pole * (p.gain * drive - vel)
    return p.drive_pole * (w - drive), p.pole * (p.gain * (drive - friction) - vel)


@njit(cache=True)
def lead_screw_states(p, w, substeps, pos):
    """RK4 from rest: ``w`` (n_sub,) the input of each sub-step, ``pos`` (N,) the stroke at
    every ``substeps``-th sub-step (``pos[0] = 0``), filled in place."""
    h = p.h
    drive, vel, x = 0.0, 0.0, 0.0
    pos[0] = 0.0
    for k in range(1, pos.size):
        for j in range((k - 1) * substeps, k * substeps):
            wj = w[j]
            k1d, k1v = _derivatives(p, drive, vel, wj)
            k2d, k2v = _derivatives(p, drive + 0.5 * h * k1d, vel + 0.5 * h * k1v, wj)
            k3d, k3v = _derivatives(p, drive + 0.5 * h * k2d, vel + 0.5 * h * k2v, wj)
            k4d, k4v = _derivatives(p, drive + h * k3d, vel + h * k3v, wj)
            x += h / 6.0 * (vel + 2.0 * (vel + 0.5 * h * k1v) + 2.0 * (vel + 0.5 * h * k2v)
                            + (vel + h * k3v))
            drive += h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d)
            vel += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        pos[k] = x


def lead_screw_response(truth: LeadScrew, u, *, dt: float = 1e-3, substeps: int = 10) -> np.ndarray:
    """The true stroke ``x(k dt)`` [mm] of ``truth`` driven by ``u`` [V] held over each sample.

    Parameters
    ----------
    truth : LeadScrew
    u : (N,) array_like
        Input voltage, zero-order held; zero before ``t = 0``.
    dt : float
        Sample time, s.
    substeps : int
        RK4 steps per sample (the delay must be a whole number of ``dt / substeps``).

    Returns
    -------
    (N,) array
        The stroke at the sample instants, from rest at 0.

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.identification.synthetic_actuator import LeadScrew, lead_screw_response
    >>> x = lead_screw_response(LeadScrew(coulomb=0.0), np.ones(1001))
    >>> round(float(x[-1]), 1)  # 40 mm/s for 1 s, less the lags (3 + 20 + 6.7 ms)
    38.8
    """
    u = np.ascontiguousarray(u, dtype=float).ravel()
    if u.size < 1 or not np.all(np.isfinite(u)):
        raise DataError("the input must be a non-empty array of finite numbers", field="u")
    if not (math.isfinite(dt) and dt > 0) or int(substeps) != substeps or substeps < 1:
        raise DataError(f"dt must be > 0 and substeps a positive integer, got {dt!r}, {substeps!r}")
    h = dt / substeps
    lag = int(round(truth.delay / h))
    if abs(lag * h - truth.delay) > 1e-9 * max(dt, truth.delay):
        raise DataError(f"the delay {truth.delay!r} s is not a whole number of sub-steps of {h:g} s",
                        field="delay", hint="choose dt and substeps so that it is")
    held = np.concatenate([np.zeros(lag), np.repeat(u, int(substeps))])[:(u.size - 1) * int(substeps)]
    kernel = LeadScrewKernel(gain=float(truth.gain), pole=float(truth.pole),
                             drive_pole=float(truth.drive_pole), coulomb=float(truth.coulomb),
                             smoothing=float(truth.smoothing), h=float(h),
                             at_input=truth.friction_at == "input")
    pos = np.empty(u.size)
    lead_screw_states(kernel, np.ascontiguousarray(held), int(substeps), pos)
    return pos


def lead_screw_input(excitation: str, n_samples: int, dt: float, rng: np.random.Generator) -> np.ndarray:
    """The input [V] of one of :data:`EXCITATIONS` (``rng`` draws the PRBS's holds and sign).

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.identification.synthetic_actuator import lead_screw_input
    >>> u = lead_screw_input("prbs", 1000, 1e-3, np.random.default_rng(0))
    >>> np.unique(np.abs(u)).tolist()
    [1.5]
    """
    if excitation == "chirp":
        return chirp(n_samples, dt, amplitude=CHIRP_AMPLITUDE, f0_hz=CHIRP_BAND_HZ[0],
                     f1_hz=CHIRP_BAND_HZ[1], method="logarithmic")
    if excitation != "prbs":
        raise DataError(f"unknown excitation {excitation!r}", field="excitation",
                        hint=f"use one of {', '.join(EXCITATIONS)}")
    lo, hi = (max(1, int(round(s / dt))) for s in PRBS_HOLD_S)
    holds = rng.integers(lo, hi + 1, size=n_samples // lo + 1)  # enough holds to cover the record
    levels = np.where(np.arange(holds.size) % 2 == 0, 1.0, -1.0) * (1.0 if rng.random() < 0.5 else -1.0)
    return PRBS_AMPLITUDE * np.repeat(levels, holds)[:n_samples]


def _measurement_noise(n: int, std: float, ar: float, rng: np.random.Generator) -> np.ndarray:
    """Stationary AR(1) Gaussian noise of marginal standard deviation ``std`` (white for 0)."""
    from scipy.signal import lfilter

    w = rng.standard_normal(n)
    if ar == 0.0:
        return std * w
    drive = std * math.sqrt(1.0 - ar * ar) * w
    drive[0] = std * w[0]  # start in the stationary distribution
    return lfilter([1.0], [1.0, -ar], drive)


def lead_screw_record(truth: LeadScrew, excitation, *, duration: float = 40.0, dt: float = 1e-3,
                      seed: int = 0, substeps: int = 10) -> LeadScrewRecord:
    """A synthetic log of the lead-screw actuator: ``round(duration / dt) + 1`` samples.

    Parameters
    ----------
    truth : LeadScrew
    excitation : {"prbs", "chirp"} or (N,) array_like
        One of :data:`EXCITATIONS`, or the input voltages themselves (N samples, as above).
    duration : float
        Length of the record, s.
    dt : float
        Sample time, s.
    seed : int
        Non-negative; split into the excitation's and the noise's streams.
    substeps : int
        RK4 steps per sample.

    Returns
    -------
    LeadScrewRecord

    Examples
    --------
    >>> from atbmw_tool.identification.synthetic_actuator import LeadScrew, lead_screw_record
    >>> rec = lead_screw_record(LeadScrew(), "prbs", duration=1.0, seed=1)
    >>> rec.t.size, bool(abs(rec.y / 0.005 - (rec.y / 0.005).round()).max() < 1e-6)
    (1001, True)
    """
    if not (math.isfinite(duration) and math.isfinite(dt) and duration > 0 and dt > 0):
        raise DataError(f"duration and dt must be positive, got {duration!r}, {dt!r}", field="duration")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise DataError(f"must be a non-negative integer, got {seed!r}", field="seed")
    n = int(round(duration / dt)) + 1
    excitation_seed, noise_seed = np.random.SeedSequence(int(seed)).spawn(2)
    if isinstance(excitation, str):
        u = lead_screw_input(excitation, n, dt, np.random.default_rng(excitation_seed))
    else:
        u = np.array(excitation, dtype=float).ravel()
        if u.size != n:
            raise DataError(f"the input has {u.size} samples, the record {n}", field="excitation",
                            hint="give round(duration / dt) + 1 samples")
    y_clean = lead_screw_response(truth, u, dt=dt, substeps=substeps)
    y = y_clean + _measurement_noise(n, truth.noise_std, truth.noise_ar,
                                     np.random.default_rng(noise_seed))
    if truth.quantization > 0:
        y = truth.quantization * np.rint(y / truth.quantization)
    columns = {"t": np.arange(n) * dt, "u": u, "y": y, "y_clean": y_clean}
    for a in columns.values():
        a.setflags(write=False)
    return LeadScrewRecord(**columns)
