"""Checks of sampled time vectors, shared by the simulator, identification and the log readers."""

from __future__ import annotations

import numpy as np

from .errors import DataError

__all__ = ["JITTER_TOL", "MAX_SIMULATION_SAMPLES", "STEP_MATCH_TOL", "check_run_length", "uniform_dt",
           "grid_step_mismatch", "resampled_onto"]

#: Relative sample-interval jitter above which a time vector counts as non-uniform. 1e-3 of
#: dt admits the rounding of stored time stamps (float32 time at 1 kHz is off by ~1e-4 dt at
#: 60 s; the EMPS benchmark's stamps jitter by 2e-5 dt) but not a dropped or doubled sample.
JITTER_TOL = 1e-3

#: Longest simulation, in samples: 50 million is 13.9 h at 1 kHz and about 10 GB of signals
#: and log columns, inside the 24 GB a CI machine has.
MAX_SIMULATION_SAMPLES = 50_000_000

#: Largest relative difference between a time grid's step and the sample time it must have
#: (a 1 ms grid built by ``np.arange`` or read from float32 stamps is well inside it).
STEP_MATCH_TOL = 1e-6


def check_run_length(duration: float, dt: float, *, field: str = "duration") -> int:
    """Number of samples of a ``duration``-second run at ``dt``; refuses one that is too long."""
    n = duration / dt + 1
    if not n <= MAX_SIMULATION_SAMPLES:
        raise DataError(f"duration {duration:g} s at dt = {dt:g} s is {n:.3g} samples, more than the "
                        f"{MAX_SIMULATION_SAMPLES:.3g} a simulation holds", field=field,
                        hint=f"simulate at most {(MAX_SIMULATION_SAMPLES - 1) * dt:.6g} s, or in pieces")
    return int(round(n))


def uniform_dt(t, *, name: str = "t", source: str | None = None, rel_tol: float = JITTER_TOL) -> float:
    """Sample time of a finite, strictly increasing, uniformly sampled time vector.

    Parameters
    ----------
    t : (N,) array
    name : str
        Field name for errors (the time column).
    source : str, optional
        File the vector comes from, for errors.
    rel_tol : float
        Largest accepted ``|dt_k - dt| / dt``.

    Returns
    -------
    dt : float
        ``(t[-1] - t[0]) / (N - 1)``.
    """
    t = np.asarray(t, dtype=float).ravel()
    if t.size < 2:
        raise DataError("needs at least two samples", source=source, field=name)
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise DataError(f"time has NaN or Inf (first at row {bad[0]})", source=source, field=name)
    dts = np.diff(t)
    if np.any(dts == 0):
        k = int(np.flatnonzero(dts == 0)[0])
        raise DataError(f"duplicate timestamp at row {k + 1} (t = {t[k + 1]:.9g} s)", source=source,
                        field=name, hint="drop repeated time stamps")
    if np.any(dts < 0):
        k = int(np.flatnonzero(dts < 0)[0])
        raise DataError(f"time is not increasing at row {k + 1} (t = {t[k + 1]:.9g} s after "
                        f"{t[k]:.9g} s)", source=source, field=name, hint="sort the log first")
    dt = float((t[-1] - t[0]) / (t.size - 1))
    dev = np.abs(dts - dt)
    if dev.max() > rel_tol * dt:
        k = int(np.argmax(dev))
        raise DataError(f"sampling is not uniform: step {dts[k]:.6g} s at row {k + 1} against a mean "
                        f"of {dt:.6g} s ({dev[k] / dt:.2g} relative, tolerance {rel_tol:g})",
                        source=source, field=name, hint="resample the log onto a uniform time grid")
    return dt


def grid_step_mismatch(t, dt: float, *, rel_tol: float = STEP_MATCH_TOL) -> str | None:
    """Why ``t`` is not a uniform grid of step ``dt``, or None when it is.

    Parameters
    ----------
    t : (N,) array
        Finite, strictly increasing time (s).
    dt : float
        The sample time the grid must have (s).
    rel_tol : float
        Largest accepted ``|step - dt| / dt`` (the step's jitter is held to :data:`JITTER_TOL`).

    Returns
    -------
    str or None
        ``"t steps by 0.001 s"`` or ``"t is not uniformly sampled (...)"``; None for a match.

    Examples
    --------
    >>> import numpy as np
    >>> grid_step_mismatch(np.arange(0, 1, 2e-3), 2e-3) is None
    True
    >>> grid_step_mismatch(np.arange(0, 1, 1e-3), 2e-3)
    't steps by 0.001 s'
    """
    t = np.asarray(t, dtype=float).ravel()
    try:
        step = uniform_dt(t)
    except DataError as exc:
        return f"t is not uniformly sampled ({exc.message})"
    if abs(step - dt) > rel_tol * dt:
        return f"t steps by {step:.6g} s"
    return None


def resampled_onto(t, values, dt: float):
    """``(grid, values on it)``: linear interpolation onto ``t[0] + k dt`` up to ``t[-1]``.

    Parameters
    ----------
    t : (N,) array
        Finite, strictly increasing time (s).
    values : (N,) array
    dt : float
        Step of the new grid (s).

    Returns
    -------
    grid, resampled : (M,) arrays

    Examples
    --------
    >>> import numpy as np
    >>> g, v = resampled_onto([0.0, 1.0], [0.0, 2.0], 0.25)
    >>> g.tolist(), v.tolist()
    ([0.0, 0.25, 0.5, 0.75, 1.0], [0.0, 0.5, 1.0, 1.5, 2.0])
    """
    t = np.asarray(t, dtype=float).ravel()
    values = np.asarray(values, dtype=float).ravel()
    check_run_length(float(t[-1] - t[0]), dt, field="t")
    n = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    grid = t[0] + np.arange(n) * dt
    return grid, np.interp(grid, t, values)
