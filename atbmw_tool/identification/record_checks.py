"""The checks of an identification record: numeric, finite, 1-D, of one length, uniformly
sampled and exciting; each refusal names the signal (and the record, for a second one)."""

from __future__ import annotations

import numpy as np

from ..errors import DataError
from . import diagnostics as dg

__all__ = ["check_record", "MAX_SIGNAL_MAGNITUDE"]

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


def check_record(t, u, y, where: str | None = None):
    """``(t, u, y, dt)`` as float arrays with the sample time, or a :class:`DataError`.

    Examples
    --------
    >>> import numpy as np
    >>> check_record(np.arange(4) * 1e-3, [0.0, 1.0, 0.0, 1.0], np.zeros(4))[3]
    0.001
    """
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
