"""Saturation: which limits a run uses, how much of it saturates, and whether it winds up.

The actuator's limits belong to the controller: ``design --u-limits`` and ``tune-pid
--u-limits`` record them in the spec, and ``simulate``, ``export``, ``replay`` and ``sweep``
use them unless told otherwise (:func:`resolve_u_limits`; an override that differs from the
spec is used with a one-line warning).

A run *winds up* (:func:`saturation_summary`) when it saturated and either

* it ends saturated: ``u`` is at a limit at least half of the last 10 % of the run, or
* its tracking error at the end, the largest ``|y - r|`` of the last 10 % of the run, is
  larger than at the first saturated sample (and larger than 2 % of the run's largest
  ``|y - r|``, so that noise around a settled output does not count as growth).

A loop that recovers from saturation ends with a smaller error than the one that drove it
into the limit; one that winds up ends at the limit or drifts away. The batch kernel keeps
the same quantities as running sums (:func:`wound_up_from_sums`), so a sweep's rows carry
the same flag as single runs.

Numerics only: no file or terminal I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..options import check_u_limits

__all__ = ["ULimitsChoice", "resolve_u_limits", "SaturationSummary", "saturation_summary",
           "tail_samples", "wound_up_from_sums", "TAIL_FRACTION", "ENDS_SATURATED", "GROWTH_FLOOR"]

#: The end of a run: its last 10 %.
TAIL_FRACTION = 0.1
#: A run "ends saturated" when u is at a limit at least this fraction of its end.
ENDS_SATURATED = 0.5
#: The error at the end counts as grown only above this fraction of the run's largest |e|.
GROWTH_FLOOR = 0.02


@dataclass(frozen=True)
class ULimitsChoice:
    """The limits a command runs with.

    Attributes
    ----------
    limits : (lo, hi) or None
    source : str
        ``"--u-limits"``, ``"spec"`` or ``"none"`` (or what the caller named, e.g.
        ``"log metadata"``).
    warning : str or None
        One line when an override differs from the limits the spec records.
    """

    limits: tuple[float, float] | None
    source: str
    warning: str | None = None


def _fmt(limits) -> str:
    return f"[{limits[0]:g}, {limits[1]:g}]"


def resolve_u_limits(recorded, override=None, *, fallback=None,
                     fallback_source: str = "log metadata") -> ULimitsChoice:
    """The override if given, else ``fallback`` (e.g. a log's), else the spec's limits.

    Parameters
    ----------
    recorded : (lo, hi) or None
        The limits the controller spec records.
    override : (lo, hi) or None
        ``--u-limits`` as given (checked here).
    fallback : (lo, hi) or None
        Limits that take precedence over the spec's when there is no override (replay: the
        ones the simulation log records).
    fallback_source : str
        How to name ``fallback`` in the result and the warning.

    Returns
    -------
    ULimitsChoice
        ``warning`` is set when the limits used differ from the spec's.

    Examples
    --------
    >>> resolve_u_limits((-12.0, 12.0)).source
    'spec'
    >>> resolve_u_limits((-12.0, 12.0), (-5, 5)).warning
    '--u-limits [-5, 5] differs from the limits the spec records, [-12, 12]; using [-5, 5]'
    """
    override = check_u_limits(override, field="--u-limits")
    recorded = check_u_limits(recorded)
    if override is not None:
        limits, source = override, "--u-limits"
    elif fallback is not None:
        limits, source = check_u_limits(fallback, field=fallback_source), fallback_source
    elif recorded is not None:
        return ULimitsChoice(limits=recorded, source="spec")
    else:
        return ULimitsChoice(limits=None, source="none")
    warning = None
    if recorded is not None and limits != recorded:
        warning = (f"{source} {_fmt(limits)} differs from the limits the spec records, "
                   f"{_fmt(recorded)}; using {_fmt(limits)}")
    return ULimitsChoice(limits=limits, source=source, warning=warning)


def tail_samples(n: int) -> int:
    """Samples in the end of a run of ``n`` samples (its last :data:`TAIL_FRACTION`, at least 1).

    Examples
    --------
    >>> tail_samples(10001)
    1000
    """
    return max(1, int(n * TAIL_FRACTION))


@dataclass(frozen=True)
class SaturationSummary:
    """How much of a run saturated, and whether it wound up.

    Attributes
    ----------
    fraction : float
        Of all samples, the fraction with ``u`` at a limit.
    tail_fraction : float
        The same over the last 10 % of the run.
    tail_seconds : float
        The length of that end, in s.
    error_at_first_saturation : float or None
        ``|y - r|`` at the first saturated sample (None when the run never saturates).
    error_at_end : float
        The largest ``|y - r|`` over the end.
    max_error : float
        The largest ``|y - r|`` of the run.
    wound_up : bool
    limits : (lo, hi) or None
    """

    fraction: float
    tail_fraction: float
    tail_seconds: float
    error_at_first_saturation: float | None
    error_at_end: float
    max_error: float
    wound_up: bool
    limits: tuple[float, float] | None

    def line(self, unit: str = "") -> str:
        """The one line ``simulate`` prints about saturation.

        Examples
        --------
        >>> s = saturation_summary(np.arange(4.0), np.zeros(4), np.zeros(4), (-1.0, 1.0))
        >>> s.line("mm")
        'u limits [-1, 1]: saturated 0 % of the run, 0 % of the last 1 s'
        """
        if self.limits is None:
            return "u limits: none (the run cannot saturate)"
        return (f"u limits {_fmt(self.limits)}: saturated {_pct(self.fraction)} % of the run, "
                f"{_pct(self.tail_fraction)} % of the last {self.tail_seconds:.3g} s")

    def warning(self, unit: str = "") -> str | None:
        """The one-line wind-up warning, or None when the run did not wind up."""
        if not self.wound_up:
            return None
        u = f" {unit}" if unit else ""
        return (f"u saturated {_pct(self.tail_fraction)} % of the last {self.tail_seconds:.3g} s "
                f"and |e| grew from {self.error_at_first_saturation:.4g} to "
                f"{self.error_at_end:.4g}{u}: the loop winds up")


def _pct(x: float) -> str:
    return f"{100 * x:.3g}"


def saturation_summary(t, e, u, limits) -> SaturationSummary:
    """Saturated fractions of a run and the wind-up verdict (module docstring).

    Parameters
    ----------
    t : (N,) array
        Time [s], uniformly sampled.
    e : (N,) array
        Tracking error ``y - r``.
    u : (N,) array
        Applied input (after saturation); a sample is saturated when ``u`` is at a limit.
    limits : (lo, hi) or None

    Returns
    -------
    SaturationSummary

    Examples
    --------
    A loop that stays at its limit while the error grows:

    >>> t = np.arange(100) * 0.01
    >>> s = saturation_summary(t, 5 + t * 100, np.full(100, 12.0), (-12.0, 12.0))
    >>> s.wound_up, s.warning("mm")
    (True, 'u saturated 100 % of the last 0.1 s and |e| grew from 5 to 104 mm: the loop winds up')
    """
    t, e, u = (np.asarray(a, dtype=float).ravel() for a in (t, e, u))
    n = t.size
    k = tail_samples(n)
    dt = float(t[1] - t[0]) if n > 1 else 0.0
    ae = np.abs(e)
    if limits is None:
        sat = np.zeros(n, dtype=bool)
    else:
        sat = (u <= limits[0]) | (u >= limits[1])
    first = np.flatnonzero(sat)
    e_first = float(ae[first[0]]) if first.size else None
    tail_count = int(np.sum(sat[-k:]))
    end, max_error = float(ae[-k:].max()), float(ae.max())
    wound = wound_up_from_sums(-1.0 if e_first is None else e_first, end, max_error, tail_count, k)
    return SaturationSummary(fraction=float(np.mean(sat)), tail_fraction=tail_count / k,
                             tail_seconds=k * dt, error_at_first_saturation=e_first,
                             error_at_end=end, max_error=max_error, wound_up=bool(wound),
                             limits=None if limits is None else tuple(limits))


def wound_up_from_sums(first, end, max_error, tail_count, n_tail: int) -> np.ndarray:
    """The wind-up verdict of many runs from the batch kernel's running sums.

    Parameters
    ----------
    first : (b,) array
        ``|e|`` at the first saturated sample, negative when a run never saturated.
    end : (b,) array
        Largest ``|e|`` over the last :func:`tail_samples` samples.
    max_error : (b,) array
        Largest ``|e|`` of each run.
    tail_count : (b,) array
        Saturated samples among the last ``n_tail``.
    n_tail : int

    Returns
    -------
    (b,) bool array

    Examples
    --------
    >>> wound_up_from_sums(np.array([5.0, 5.0, -1.0]), np.array([900.0, 0.1, 0.0]),
    ...                    np.array([900.0, 5.0, 0.0]), np.array([10.0, 0.0, 0.0]), 10).tolist()
    [True, False, False]
    """
    first, end, max_error, tail_count = (np.asarray(a, dtype=float) for a in
                                         (first, end, max_error, tail_count))
    saturated = first >= 0
    frac = tail_count / n_tail
    grew = (end > first) & (end > GROWTH_FLOOR * max_error)
    return saturated & ((frac >= ENDS_SATURATED) | grew)
