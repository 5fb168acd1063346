"""Tracking metrics of the paper, eq. (17)-(18), and the usual error norms.

All take 1-D arrays sampled on the same time grid.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..errors import DataError
from ..models import html_repr, short_repr

__all__ = ["rms", "alpha_I", "alpha_II", "nrte", "rtd", "TrackingMetrics", "tracking_metrics",
           "NrteResult"]


def _same(*arrays) -> list[np.ndarray]:
    out = [np.asarray(a, dtype=float).ravel() for a in arrays]
    n = out[0].size
    if any(a.size != n for a in out):
        raise DataError(f"signals must have the same length, got {[a.size for a in out]}")
    if n == 0:
        raise DataError("signals are empty")
    return out


def rms(x) -> float:
    """Root mean square of a 1-D array.

    Parameters
    ----------
    x : (N,) array
        The samples, e.g. a tracking error.

    Returns
    -------
    float

    Examples
    --------
    >>> import atbmw_tool as at
    >>> at.rms([3.0, -3.0, 3.0, -3.0])
    3.0
    """
    (x,) = _same(x)
    return float(np.sqrt(np.mean(x * x)))


def alpha_I(y_I, r) -> float:
    """``alpha_I = RMS(y_I - r)``: Group 1 tracking deviation from the reference (17)."""
    y_I, r = _same(y_I, r)
    return rms(y_I - r)


def alpha_II(y_II, y_I) -> float:
    """``alpha_II = RMS(y_II - y_I)``: Group 2 deviation from the Group 1 trajectory (17)."""
    y_II, y_I = _same(y_II, y_I)
    return rms(y_II - y_I)


def nrte(y_I, y_II, r) -> float:
    """Normalized relative tracking error ``Delta = alpha_II / alpha_I * 100`` in percent (18)."""
    a1 = alpha_I(y_I, r)
    if a1 == 0:
        raise DataError("alpha_I is zero (Group 1 tracks perfectly); NRTE is undefined")
    return 100.0 * alpha_II(y_II, y_I) / a1


def rtd(y_with, y_without) -> np.ndarray:
    """Relative tracking deviation ``RTD(t) = y_with - y_without`` un-modelled dynamics (Fig. 6)."""
    a, b = _same(y_with, y_without)
    return a - b


@dataclass(frozen=True)
class TrackingMetrics:
    """Error norms of one run: ``e = y - r``.

    Attributes
    ----------
    rms_error, max_error : float
        In the output unit.
    iae : float
        Integral of ``|e|`` dt (rectangle rule), output unit times seconds.
    """

    rms_error: float
    max_error: float
    iae: float

    def __post_init__(self):
        for k in ("rms_error", "max_error", "iae"):
            object.__setattr__(self, k, float(getattr(self, k)))

    def _summary(self) -> dict:
        return {"kind": "tracking", "RMS error": f"{self.rms_error:.4g}",
                "max |error|": f"{self.max_error:.4g}", "IAE": f"{self.iae:.4g}"}

    def as_dict(self) -> dict:
        """The metrics as plain floats, keyed by field name."""
        return asdict(self)

    __repr__ = short_repr
    _repr_html_ = html_repr


@dataclass(frozen=True)
class NrteResult:
    """The NRTE of eq. (17)-(18) between two runs, with both runs' error norms.

    Attributes
    ----------
    alpha_I : float
        RMS tracking error of the Group 1 run (output unit).
    alpha_II : float
        RMS difference of the Group 2 run from the Group 1 run (output unit).
    nrte_percent : float
        ``100 alpha_II / alpha_I`` [%].
    run_I, run_II : TrackingMetrics
    unit : str
        The runs' output unit (``"?"`` when neither records one).

    Examples
    --------
    >>> m = NrteResult(alpha_I=0.5, alpha_II=0.01, nrte_percent=2.0, unit="mm",
    ...                run_I=TrackingMetrics(0.5, 1.0, 0.2), run_II=TrackingMetrics(0.5, 1.0, 0.2))
    >>> m
    <NRTE: NRTE 2 %, alpha_I 0.5 mm, alpha_II 0.01 mm>
    """

    alpha_I: float
    alpha_II: float
    nrte_percent: float
    run_I: TrackingMetrics
    run_II: TrackingMetrics
    unit: str

    def __post_init__(self):
        for k in ("alpha_I", "alpha_II", "nrte_percent"):
            object.__setattr__(self, k, float(getattr(self, k)))

    def _summary(self) -> dict:
        return {"kind": "NRTE", "NRTE": f"{self.nrte_percent:.4g} %",
                "alpha_I": f"{self.alpha_I:.4g} {self.unit}",
                "alpha_II": f"{self.alpha_II:.4g} {self.unit}"}

    def as_dict(self) -> dict:
        """Plain numbers (the ``--json`` object's fields)."""
        return asdict(self)

    __repr__ = short_repr
    _repr_html_ = html_repr


def tracking_metrics(t, y, r) -> TrackingMetrics:
    t, y, r = _same(t, y, r)
    e = y - r
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    return TrackingMetrics(rms_error=rms(e), max_error=float(np.max(np.abs(e))),
                           iae=float(np.sum(np.abs(e)) * dt))
