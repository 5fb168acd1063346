"""Step-response metrics of a run, for every step of its reference (MATLAB ``stepinfo``).

A *step* is a jump of the reference within one sample larger than
:data:`STEP_JUMP_FRACTION` of the reference's range; consecutive jump samples of the
same sign merge into one step. Each step's response runs from the first sample after
the jump (time 0) to the next step (or the end of the run). On that segment, with
``y_init`` the output before the jump and ``y_final`` its last value:

* rise time: from ``rise_limits[0]`` to ``rise_limits[1]`` of ``y_final - y_init``;
* settling time: after which ``|y - y_final| <= threshold |y_final - y_init|``;
* overshoot / undershoot in % of ``|y_final - y_init|``; peak ``max |y - y_init|``
  (reported as the output value) and the time it first occurs;
* steady-state error: ``r_after - y_final``.

A reference that starts at a non-zero constant (a recorded step response: r = 1 from the
first sample) is a step at ``t[0]`` from ``y_init = y[0]``, or from the ``y_init`` given, when
that jump from ``y_init`` to ``r[0]`` counts as a step (1 % as above; an output that starts on
the reference has nothing to measure):
MATLAB's ``stepinfo(y, t, y(end), y(1))``. MATLAB's own default, ``stepinfo(y, t)``, takes
``y_init = 0``, which reads an output that starts away from 0 as part of the step; give
``y_init=0`` (``--y-init 0``) for that reading. Its ``r_before`` is reported as ``y_init``.

The metrics are those of python-control's :func:`control.step_info` on the segment
shifted to start at 0 (which is MATLAB's definition), computed here with numpy (the tests
keep ``control.step_info`` as the oracle; importing python-control costs seconds), with
the crossing and settling instants refined by linear interpolation between samples, so
they do not depend on the sample grid to first order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import DataError
from ..models import html_repr, short_repr

__all__ = ["StepMetrics", "stepinfo", "find_steps", "STEP_JUMP_FRACTION"]

#: A jump of r within one sample larger than this fraction of r's range is a step.
STEP_JUMP_FRACTION = 0.01


@dataclass(frozen=True)
class StepMetrics:
    """The response to one step of the reference (times in s from the step instant).

    Attributes
    ----------
    step_time : float
        Time of the first sample after the jump (s, in the run's clock); the output
        before the jump is ``y_init``.
    r_before, r_after : float
        Reference before and after the step.
    rise_time, settling_time : float
        ``nan`` when the response never reaches the level.
    settling_min, settling_max : float
        Extremes of ``y`` after the rise.
    overshoot, undershoot : float
        In percent of ``|y_final - y_init|``.
    peak : float
        The output value of largest deviation from ``y_init``.
    peak_time : float
    steady_state_value : float
        ``y_final``, the last output value of the segment.
    steady_state_error : float
        ``r_after - y_final``.
    """

    step_time: float
    r_before: float
    r_after: float
    rise_time: float
    settling_time: float
    settling_min: float
    settling_max: float
    overshoot: float
    undershoot: float
    peak: float
    peak_time: float
    steady_state_value: float
    steady_state_error: float

    def __post_init__(self):
        for k, v in self.__dict__.items():  # plain floats, never np.float64 in a repr
            object.__setattr__(self, k, float(v))

    def as_dict(self) -> dict:
        """The metrics as plain floats, keyed by field name."""
        return dict(self.__dict__)

    def _summary(self) -> dict:
        def s(x):
            return "not reached" if not math.isfinite(x) else f"{x:.4g} s"

        return {"kind": "step", "at": f"{self.step_time:.4g} s",
                "r": f"{self.r_before:.4g} -> {self.r_after:.4g}", "rise": s(self.rise_time),
                "settling": s(self.settling_time), "overshoot": f"{self.overshoot:.3g} %",
                "steady-state error": f"{self.steady_state_error:.3g}"}

    __repr__ = short_repr
    _repr_html_ = html_repr


def find_steps(r, fraction: float = STEP_JUMP_FRACTION) -> np.ndarray:
    """Indices ``k`` such that the reference jumps between samples ``k`` and ``k + 1``.

    Parameters
    ----------
    r : (N,) array
        Reference samples.
    fraction : float
        A jump larger than ``fraction * (max r - min r)`` counts.

    Returns
    -------
    (k,) int array
        The sample before each step (runs of same-sign jumps merged: the first one).

    Examples
    --------
    >>> find_steps([0, 0, 1, 1, 1, 3, 3]).tolist()
    [1, 4]
    >>> find_steps(np.linspace(0, 1, 1000)).tolist()
    []
    """
    r = np.asarray(r, dtype=float).ravel()
    if r.size < 2:
        return np.zeros(0, dtype=int)
    span = float(r.max() - r.min())
    if span == 0:
        return np.zeros(0, dtype=int)
    d = np.diff(r)
    jump = np.abs(d) > fraction * span
    sign = np.sign(d)
    first = jump & ~np.concatenate([[False], jump[:-1] & (sign[1:] == sign[:-1])])
    return np.flatnonzero(first)


def _crossing(t, x, level) -> float:
    """First time (interpolated) at which ``x`` reaches ``level`` (x starts below it)."""
    idx = np.flatnonzero(x >= level)
    if idx.size == 0:
        return float("nan")
    k = int(idx[0])
    if k == 0:
        return float(t[0])
    x0, x1 = x[k - 1], x[k]
    return float(t[k - 1] + (level - x0) / (x1 - x0) * (t[k] - t[k - 1]))


def _settling(t, e, band) -> float:
    """Time after which ``|e| <= band`` for good (interpolated at the last exit)."""
    out = np.flatnonzero(np.abs(e) > band)
    if out.size == 0:
        return float(t[0])
    k = int(out[-1])
    if k == len(t) - 1:
        return float("nan")
    a, b = abs(e[k]), abs(e[k + 1])
    frac = (a - band) / (a - b) if a != b else 1.0
    return float(t[k] + frac * (t[k + 1] - t[k]))


def _grid_metrics(t, dy, final, rise_upper):
    """python-control's ``step_info`` of ``dy`` (yfinal = ``final``, nonzero and finite):
    SettlingMin, SettlingMax, Overshoot, Undershoot, Peak and PeakTime on the sample grid.

    The same expressions in the same order as ``control.step_info`` (0.10), so the values
    agree to the last bit; the tests compare them.
    """
    s = np.sign(final)
    upper = int(np.flatnonzero(s * (dy - rise_upper * final) >= 0)[0])
    tail = dy[upper:]
    y_os = (s * dy).max()
    d_os = np.abs(y_os) - np.abs(final)
    y_us = dy[(s * dy).argmin()]
    peak = np.abs(dy).argmax()
    return dict(settling_min=float(min(tail.min(), final)), settling_max=float(max(tail.max(), final)),
                overshoot=float(np.abs(100.0 * d_os / final)) if d_os > 0 else 0.0,
                undershoot=float(-100.0 * y_us / final) if s * y_us < 0 else 0.0,
                peak=float(np.abs(dy[peak])), peak_time=float(t[peak]))


def _segment_metrics(t, y, y_init, *, threshold, rise_limits):
    dy = y - y_init
    final = float(dy[-1])
    if final == 0 or not np.isfinite(final):
        nan = float("nan")
        return dict(rise_time=nan, settling_time=nan, settling_min=nan, settling_max=nan,
                    overshoot=nan, undershoot=nan, peak=float(y_init), peak_time=nan)
    info = _grid_metrics(t, dy, final, rise_limits[1])
    s = np.sign(final)
    x = s * dy  # rises towards |final|
    rise = _crossing(t, x, rise_limits[1] * abs(final)) - _crossing(t, x, rise_limits[0] * abs(final))
    settle = _settling(t, dy - final, threshold * abs(final))
    return dict(rise_time=rise, settling_time=settle,
                settling_min=info["settling_min"] + y_init,
                settling_max=info["settling_max"] + y_init,
                overshoot=info["overshoot"], undershoot=info["undershoot"],
                peak=y_init + s * info["peak"], peak_time=info["peak_time"])


def _initial_step(r, steps, y0: float) -> bool:
    """Whether the run starts with a step at t[0]: r constant up to its first jump, and the
    jump from ``y0`` to it larger than :data:`STEP_JUMP_FRACTION` of r's scale (as any step)."""
    first = int(steps[0]) if steps.size else r.size - 1
    if first < 2:
        return False
    if not np.all(np.abs(r[:first + 1] - r[0]) <= 1e-9 * max(1.0, abs(r[0]))):
        return False
    scale = max(float(r.max() - r.min()), abs(float(r[0])))
    return abs(float(r[0]) - y0) > STEP_JUMP_FRACTION * scale


def stepinfo(t, y, r, *, settling_threshold: float = 0.02,
             rise_limits: tuple[float, float] = (0.1, 0.9), y_init: float | None = None,
             source: str | None = None) -> list[StepMetrics]:
    """Step metrics for each step of the reference ``r`` in a run.

    Parameters
    ----------
    t : (N,) array
        Strictly increasing time (s).
    y : (N,) array
        Output.
    r : (N,) array
        Reference.
    settling_threshold : float
        Settling band as a fraction of the step in ``y`` (MATLAB's 2 % by default).
    rise_limits : (2,) tuple of float
        Rise-time levels as fractions of the step (10 % to 90 %).
    y_init : float, optional
        Initial output of the step at ``t[0]`` that a reference starting at a non-zero
        constant makes (default ``y[0]``; MATLAB's default is 0, see the module notes).
    source : str, optional
        File the run came from, for the error message.

    Returns
    -------
    list of StepMetrics
        One per step, in time order.

    Raises
    ------
    DataError
        When ``r`` has no step (e.g. the smooth high-lift trajectory), or the inputs
        are not matching finite 1-D arrays.

    Examples
    --------
    >>> t = np.arange(0, 5, 1e-3)
    >>> r = np.where(t >= 1, 2.0, 0.0)
    >>> y = np.where(t >= 1, 2.0 * (1 - np.exp(-(t - 1) / 0.1)), 0.0)
    >>> m = stepinfo(t, y, r)[0]
    >>> round(m.rise_time, 3), round(m.settling_time, 3), m.overshoot
    (0.22, 0.391, 0.0)

    A recorded step response, r = 2 from the first sample, is a step at t[0] from y[0]:

    >>> y0 = 2.0 * (1 - np.exp(-t / 0.1))
    >>> m = stepinfo(t, y0, np.full(t.size, 2.0))[0]
    >>> m.step_time, round(m.rise_time, 3), m.r_before
    (0.0, 0.22, 0.0)
    """
    t, y, r = (np.asarray(a, dtype=float).ravel() for a in (t, y, r))
    if not (t.shape == y.shape == r.shape) or t.size < 3:
        raise DataError(f"t, y and r must be 1-D of one length >= 3, got {t.size}, {y.size}, "
                        f"{r.size}", source=source)
    for name, a in (("t", t), ("y", y), ("r", r)):
        if not np.all(np.isfinite(a)):
            raise DataError("contains NaN or Inf", source=source, field=name)
    if np.any(np.diff(t) <= 0):
        raise DataError("t is not strictly increasing", source=source, field="t")
    if not (0 < settling_threshold < 1) or not (0 <= rise_limits[0] < rise_limits[1] <= 1):
        raise DataError("settling threshold must be in (0, 1) and rise limits 0 <= lo < hi <= 1",
                        source=source, field="settling_threshold")
    if y_init is not None and not (isinstance(y_init, (int, float)) and np.isfinite(y_init)):
        raise DataError(f"y_init must be a finite number, got {y_init!r}", source=source,
                        field="y_init")
    steps = find_steps(r)
    initial = _initial_step(r, steps, float(y[0]) if y_init is None else float(y_init))
    if steps.size == 0 and not initial:
        raise DataError(f"the reference has no step (no jump within one sample larger than "
                        f"{100 * STEP_JUMP_FRACTION:g} % of its range, and it does not start at "
                        "a non-zero constant)", source=source, field="r",
                        hint="stepinfo needs a step reference; use tracking metrics (NRTE, RMS) "
                             "for smooth ones such as high-lift")
    if y_init is not None and not initial:
        raise DataError(f"y_init = {y_init:g} makes no step at t[0]: the reference does not start "
                        "at a constant, or starts at y_init", source=source, field="y_init",
                        hint="drop y_init: each later step starts from the output before it")
    # (first response sample, y_init, r before, r after); each response ends at the next step
    starts = [(int(k) + 1, float(y[k]), float(r[k]), float(r[k + 1])) for k in steps]
    if initial:
        y0 = float(y[0]) if y_init is None else float(y_init)
        starts.insert(0, (0, y0, y0, float(r[0])))
    ends = [a for a, *_ in starts[1:]] + [t.size]
    out = []
    for (a, y0, r_before, r_after), end in zip(starts, ends):
        if end - a < 2:
            continue  # a step on the last samples has no response to measure
        seg = slice(a, end)
        m = _segment_metrics(t[seg] - t[a], y[seg], y0, threshold=settling_threshold,
                             rise_limits=rise_limits)
        y_final = float(y[end - 1])
        out.append(StepMetrics(step_time=float(t[a]), r_before=r_before, r_after=r_after,
                               steady_state_value=y_final,
                               steady_state_error=float(r[end - 1]) - y_final, **m))
    return out
