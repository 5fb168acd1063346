"""Built-in reference trajectories (all in mm, over time in s).

* ``high-lift``: a smooth **reconstruction** of the paper's Fig. 4 (actuator extensions during
  the high-lift morphing of Fig. 3) for actuators B, L, M, N and O over 60 s. The paper draws
  these curves and prints no numbers, so the waypoints below are ours: each actuator rests,
  then moves between plateaus along minimum-jerk (quintic) segments, so position, velocity and
  acceleration are continuous. Ranges follow the paper's hints: B has the largest range (its
  pattern times 7.5 must fit the 150 mm pneumatic stroke), O the smallest (Appendix B: a small
  range gives a larger NRTE for the same positioning precision).
* ``case2``: wind-tunnel Case 2 for actuator B, ``r = 3 (1 + sin(pi t / 15 - pi / 2))`` over
  30 s. The paper writes ``6 sin(pi t/15 - pi/2)`` and says B "extended to 6 mm and then
  retracted back to its original length"; taken literally that formula starts at -6 mm, so we
  read it as the extension 0 -> 6 mm -> 0, which is the formula above.
* ``high-lift-pneumatic``: the pneumatic case of Section IV, actuator B's high-lift pattern with
  its range multiplied by 7.5, starting from half stroke: ``75 + 7.5 r_B(t)`` mm (60 s).
* ``step[:AMP[:T0]]``: a step of AMP mm (default 1) at T0 s (default 1).
* ``chirp[:AMP[:F0[:F1]]]``: ``AMP sin(phi(t))`` with frequency swept linearly from F0 to F1 Hz
  (defaults 1 mm, 0.05 Hz, 2 Hz) over the duration.
"""

from __future__ import annotations

import numpy as np

from ..errors import DataError
from ..timegrid import check_run_length

__all__ = ["HIGH_LIFT_WAYPOINTS", "SCENARIOS", "scenario", "high_lift", "case2", "step", "chirp",
           "min_jerk_profile"]

#: (start s, end s, target mm) segments of the high-lift reconstruction, from 0 mm at t = 0.
HIGH_LIFT_WAYPOINTS: dict[str, tuple[tuple[float, float, float], ...]] = {
    "B": ((5.0, 20.0, 6.0), (28.0, 40.0, 8.0), (46.0, 58.0, 3.0)),
    "L": ((8.0, 22.0, 4.0), (30.0, 44.0, 6.0), (50.0, 58.0, 2.0)),
    "M": ((6.0, 18.0, -3.0), (26.0, 40.0, -5.0), (48.0, 58.0, -1.5)),
    "N": ((10.0, 25.0, 3.0), (33.0, 48.0, 5.0), (52.0, 58.0, 3.5)),
    "O": ((12.0, 26.0, 1.5), (36.0, 52.0, 2.5)),
}

SCENARIOS = ("high-lift", "high-lift-pneumatic", "case2", "step", "chirp")

#: Half stroke of the 150 mm cylinder and the paper's range factor for the pneumatic case.
PNEUMATIC_OFFSET_MM = 75.0
PNEUMATIC_SCALE = 7.5


def min_jerk_profile(t: np.ndarray, segments, start: float = 0.0) -> np.ndarray:
    """Piecewise minimum-jerk trajectory through ``segments`` of (t0, t1, target)."""
    t = np.asarray(t, dtype=float)
    r = np.full_like(t, start)
    level = start
    for t0, t1, target in segments:
        s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
        shape = s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)
        r = np.where(t >= t0, level + (target - level) * shape, r)
        level = target
    return r


def high_lift(t, actuator: str) -> np.ndarray:
    """The high-lift reconstruction for one actuator (B, L, M, N or O), in mm."""
    key = actuator.upper()
    if key not in HIGH_LIFT_WAYPOINTS:
        raise DataError(f"unknown actuator {actuator!r} for the high-lift scenario",
                        field="actuator", hint=f"one of {', '.join(HIGH_LIFT_WAYPOINTS)}")
    return min_jerk_profile(t, HIGH_LIFT_WAYPOINTS[key])


def case2(t) -> np.ndarray:
    """Case 2 extension of actuator B, ``3 (1 + sin(pi t/15 - pi/2))`` mm."""
    t = np.asarray(t, dtype=float)
    return 3.0 * (1.0 + np.sin(np.pi * t / 15.0 - np.pi / 2.0))


def step(t, amplitude: float = 1.0, t0: float = 1.0) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    return np.where(t >= t0, float(amplitude), 0.0)


def chirp(t, amplitude: float = 1.0, f0: float = 0.05, f1: float = 2.0) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    T = max(float(t[-1] - t[0]), 1e-12)
    tau = t - t[0]
    phase = 2 * np.pi * (f0 * tau + 0.5 * (f1 - f0) / T * tau ** 2)
    return amplitude * np.sin(phase)


DEFAULT_DURATION = {"high-lift": 60.0, "high-lift-pneumatic": 60.0, "case2": 30.0, "step": 5.0,
                    "chirp": 20.0}


def scenario(name: str, duration: float | None = None, dt: float = 0.001,
             actuator: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Time grid and reference of a built-in scenario.

    Parameters
    ----------
    name : str
        ``high-lift``, ``high-lift-pneumatic``, ``case2``, ``step[:AMP[:T0]]`` or ``chirp[:AMP[:F0[:F1]]]``.
    duration : float, optional
        Seconds; the scenario's own length by default (60, 30, 5, 20 s).
    dt : float
        Sample time in s.
    actuator : str, optional
        Needed by ``high-lift`` (B, L, M, N or O).

    Returns
    -------
    t, r : (N,) arrays

    Examples
    --------
    >>> import atbmw_tool as at
    >>> t, r = at.scenario("step:2", duration=1.0)
    >>> t.size, float(r[-1])
    (1001, 2.0)
    """
    base, *args = name.split(":")
    if base not in SCENARIOS:
        raise DataError(f"unknown scenario {name!r}", field="reference",
                        hint=f"one of {', '.join(SCENARIOS)}, or a Parquet/CSV file with columns t, r")
    try:
        params = [float(a) for a in args]
    except ValueError:
        raise DataError(f"scenario parameters must be numbers: {name!r}", field="reference") from None
    limits = {"high-lift": 0, "high-lift-pneumatic": 0, "case2": 0, "step": 2, "chirp": 3}
    if len(params) > limits[base]:
        raise DataError(f"scenario {base} takes at most {limits[base]} parameters, got {len(params)}",
                        field="reference")
    if not (np.isfinite(dt) and dt > 0):
        raise DataError(f"dt must be positive, got {dt}", field="dt")
    T = DEFAULT_DURATION[base] if duration is None else float(duration)
    if not (np.isfinite(T) and T > 0):
        raise DataError(f"duration must be positive, got {duration}", field="duration")
    check_run_length(T, dt)
    n = int(round(T / dt)) + 1
    t = np.arange(n) * dt
    if base == "high-lift":
        if actuator is None:
            raise DataError("the high-lift scenario needs an actuator", field="actuator",
                            hint="give --actuator B (or L, M, N, O)")
        return t, high_lift(t, actuator)
    if base == "high-lift-pneumatic":
        return t, PNEUMATIC_OFFSET_MM + PNEUMATIC_SCALE * high_lift(t, "B")
    if base == "case2":
        return t, case2(t)
    if base == "step":
        return t, step(t, *params)
    return t, chirp(t, *params)
