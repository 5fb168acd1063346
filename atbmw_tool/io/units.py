"""The units the tool knows, and the one check every unit it reads goes through.

A unit comes from a log's column name (``y [mm]``) or metadata, from ``--input-unit``,
``--output-unit`` or ``--time-unit``, or from the ``input_unit=``/``output_unit=`` keywords
of :func:`atbmw_tool.identify`. :func:`check_unit` refuses one outside :data:`UNITS`, naming
the file and the field and suggesting the closest known units: a typo (``mmm``) must not
become the unit of an identified model, where it would surface only much later as "convert
the plant to mmm". Units are compared as written; none is converted here (the time column's
conversion to seconds is :meth:`atbmw_tool.io.logs.Log.time_seconds`).
"""

from __future__ import annotations

import difflib
import warnings

import numpy as np

from ..errors import AtbmwWarning, DataError
from ..models import Signal

__all__ = ["UNITS", "QUANTITIES", "check_unit", "signal_with_unit", "warn_implausible_sampling"]

#: The known units by quantity. Micro is accepted as ``u``, the micro sign (U+00B5) and the
#: Greek mu (U+03BC), which look the same on screen.
QUANTITIES: dict[str, tuple[str, ...]] = {
    "time": ("s", "ms", "us", "\u00b5s", "\u03bcs", "ns", "min"),
    "voltage": ("V", "mV", "kV"),
    "length": ("m", "mm", "um", "\u00b5m", "\u03bcm", "cm", "in", "ft"),
    "angle": ("rad", "deg", "mrad"),
    "force": ("N", "kN", "mN", "lbf"),
    "torque": ("N*m", "N\u00b7m", "Nm"),
    "current": ("A", "mA"),
    "pressure": ("Pa", "kPa", "bar", "psi"),
    "speed": ("mm/s", "m/s"),
    "angular speed": ("rad/s", "deg/s"),
    "dimensionless": ("1", "-", "%"),
    "count": ("counts", "count"),
}
#: Every known unit -> its quantity.
UNITS: dict[str, str] = {unit: quantity for quantity, units in QUANTITIES.items() for unit in units}
#: Time units shorter than a second: a header in one of them on data in seconds shrinks the
#: record by 1000 or more.
SUBSECOND = ("ms", "us", "\u00b5s", "\u03bcs", "ns")
#: An identification record sampled faster than this (s) draws a warning: an actuator's
#: spectrum does not need it, and a ``t [ms]`` header on data in seconds gives dt = 1 µs.
MIN_PLAUSIBLE_DT = 1e-5
#: An identification record shorter than this (s) draws a warning (same likely cause) when it
#: has at least :data:`SPAN_CHECK_SAMPLES` samples; a record of fewer is just short, and the
#: fit says so itself when it cannot work with them.
MIN_PLAUSIBLE_SPAN = 0.1
SPAN_CHECK_SAMPLES = 100


#: Spelled-out names of known units, suggested for them (never accepted: one spelling each).
_SPELLED = {"sec": "s", "secs": "s", "second": "s", "seconds": "s", "msec": "ms", "usec": "us",
            "nsec": "ns", "minute": "min", "minutes": "min", "volt": "V", "volts": "V",
            "meter": "m", "metre": "m", "inch": "in", "feet": "ft", "degree": "deg",
            "degrees": "deg", "radian": "rad", "radians": "rad", "amp": "A", "amps": "A",
            "newton": "N", "deg/sec": "deg/s", "rad/sec": "rad/s", "mm/sec": "mm/s", "m/sec": "m/s"}


def _suggestions(unit: str, known) -> list[str]:
    """Up to three known units closest to ``unit``: its spelled-out name's unit and the same
    letters in another case first."""
    known = list(known)
    same = [k for k in (_SPELLED.get(unit.lower()),) if k in known]
    same += [k for k in known if k.lower() == unit.lower()]
    close = difflib.get_close_matches(unit, known, n=3, cutoff=0.6)
    lowered = {k.lower(): k for k in known}
    close += [lowered[k] for k in difflib.get_close_matches(unit.lower(), lowered, n=3, cutoff=0.6)]
    out: list[str] = []
    for k in same + close:
        if k not in out:
            out.append(k)
    return out[:3]


def check_unit(unit: str, *, source: str | None = None, field: str | None = None,
               quantity: str | None = None, what: str = "unit") -> str:
    """``unit`` itself when the tool knows it; otherwise a one-line :class:`DataError`.

    Parameters
    ----------
    unit : str
        The unit as written (surrounding blanks are ignored).
    source : str, optional
        The file it was read from, named first in the message.
    field : str, optional
        The column or option it belongs to (``y``, ``--input-unit``, ``input_unit``).
    quantity : str, optional
        A key of :data:`QUANTITIES` the unit must measure (``"time"`` for a time column).
    what : str
        How the message names the unit, e.g. ``"time unit"``.

    Returns
    -------
    str
        The unit, stripped.

    Raises
    ------
    DataError
        For a unit outside :data:`UNITS` (with the closest known ones as suggestions), or
        of another quantity than ``quantity``.

    Examples
    --------
    >>> check_unit("mm", source="flap.csv", field="y")
    'mm'
    >>> check_unit("mmm", source="flap.csv", field="y")
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.DataError: flap.csv: y: unknown unit 'mmm' (did you mean 'mm'?)
    """
    text = str(unit).strip()
    known = QUANTITIES[quantity] if quantity else UNITS
    if text in known:
        return text
    if quantity and text in UNITS:
        raise DataError(f"'{text}' is a{'n' if UNITS[text][0] in 'aeiou' else ''} {UNITS[text]} "
                        f"unit, not a {quantity} unit", source=source, field=field,
                        hint=f"use one of {', '.join(known)}")
    near = _suggestions(text, known)
    guess = " or ".join(f"'{k}'" for k in near)
    listing = f"the {quantity} units are {', '.join(known)}" if quantity else None
    hint = "; ".join(p for p in (f"did you mean {guess}?" if near else None, listing) if p)
    raise DataError(f"unknown {what} '{text}'", source=source, field=field,
                    hint=hint or "see atbmw_tool.io.units.UNITS for the known units")


def signal_with_unit(signal: Signal | None, unit: str | None, *, name: str, keyword: str,
                     function: str) -> Signal:
    """The signal of an API call's input or output, its unit given and checked, never guessed.

    Parameters
    ----------
    signal : Signal or None
        ``input=``/``output=``: name and unit.
    unit : str or None
        ``input_unit=``/``output_unit=``: the unit alone (the name is then ``name``).
    name : str
        The signal's name when only ``unit`` is given.
    keyword : str
        ``"input_unit"`` or ``"output_unit"``, named by the messages.
    function : str
        The function called (``"at.identify"``), named first by the messages.

    Returns
    -------
    Signal

    Raises
    ------
    DataError
        When neither gives a unit, when they disagree, or for an unknown unit.

    Examples
    --------
    >>> signal_with_unit(None, "V", name="u", keyword="input_unit", function="at.identify")
    Signal(name='u', unit='V')
    >>> signal_with_unit(None, None, name="u", keyword="input_unit", function="at.identify")
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.DataError: at.identify: input_unit: missing: the unit of the signal 'u' is never guessed (give input_unit='V', say, or input=Signal('u', 'V'))
    """
    side = keyword.split("_")[0]
    if signal is not None and unit is not None and signal.unit != unit:
        raise DataError(f"{side}={signal!r} says unit '{signal.unit}', {keyword}= says '{unit}'",
                        source=function, field=keyword, hint="give the unit once")
    given = unit if unit is not None else (signal.unit if signal is not None else None)
    label = signal.name if signal is not None else name
    if given is None or not str(given).strip():
        example = "V" if side == "input" else "mm"
        raise DataError(f"missing: the unit of the signal '{label}' is never guessed",
                        source=function, field=keyword,
                        hint=f"give {keyword}='{example}', say, or {side}=Signal('{label}', "
                             f"'{example}')")
    checked = check_unit(given, source=function, field=keyword)
    return Signal(label, checked)


def warn_implausible_sampling(t, *, source: str | None, name: str, unit: str | None) -> bool:
    """Warn (one line) when an identification record is implausible for an actuator.

    A record sampled faster than :data:`MIN_PLAUSIBLE_DT`, or shorter than
    :data:`MIN_PLAUSIBLE_SPAN` with :data:`SPAN_CHECK_SAMPLES` samples or more, most likely
    has a time column in another unit than its header says: ``t [ms]`` on data in seconds
    gives dt = 1 µs. Simulations may be either, so only the identification reader asks.

    Parameters
    ----------
    t : (N,) float array
        The time column in seconds.
    source : str or None
        The log, named first.
    name : str
        The time column.
    unit : str or None
        The unit it was read in (None: it records none and was read as seconds).

    Returns
    -------
    bool
        Whether it warned.

    Examples
    --------
    >>> import numpy as np
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     warn_implausible_sampling(np.arange(2000) * 1e-6, source="flap.csv", name="t", unit="ms")
    True
    >>> print(w[0].message)  # doctest: +ELLIPSIS
    flap.csv: time column t [ms]: dt = 1e-06 s over 0.002 s, implausible ... on data in seconds? ...
    """
    t = np.asarray(t, dtype=float)
    finite = t[np.isfinite(t)]
    steps = np.diff(finite[:10_001])
    if not steps.size:
        return False
    dt, span = float(np.median(steps)), float(finite.max() - finite.min())
    fine = 0 < dt < MIN_PLAUSIBLE_DT
    if not (fine or (0 < span < MIN_PLAUSIBLE_SPAN and t.size >= SPAN_CHECK_SAMPLES)):
        return False
    if unit in SUBSECOND:
        cause = f"'{name} [{unit}]' on data in seconds? then name the column '{name} [s]'"
    else:
        cause = f"check the time column's unit, or {'decimate the log' if fine else 'log longer'}"
    column = f"{name} [{unit}]" if unit else f"{name} (no unit, read as s)"
    warnings.warn(f"{source or 'log'}: time column {column}: dt = {dt:.3g} s over {span:.3g} s, "
                  f"implausible for an actuator record (dt under {MIN_PLAUSIBLE_DT * 1e6:g} us or "
                  f"a record under {MIN_PLAUSIBLE_SPAN:g} s; {cause})", AtbmwWarning, stacklevel=4)
    return True
