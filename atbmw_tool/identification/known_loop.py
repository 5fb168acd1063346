"""The pieces around a friction fit: a known loop, the friction terms, motion, physics.

* :class:`KnownLoop` is the controller a closed-loop record was taken with, given by the
  user (``--loop pd:kp=160.18,kv=243.45,u_limits=-10:10``): the EMPS benchmark's discrete
  PD position loop, ``u[k] = sat(kp kv (r[k] - y[k]) - kv (y[k] - y[k-2]) / (2 dt))`` (the
  derivative of the drive's 2-tap mean filter). It behaves as a controller of the
  simulator (``as_lti(dt)`` with inputs ``(r, y)`` and output ``u``), so the fit simulates
  ``r -> y`` through the loop, the route of the benchmark's own closed-loop check.
* ``--friction coulomb[,viscous][,offset][,stribeck=V_ST]`` is read by
  :func:`atbmw_tool.io.option_text.parse_friction_terms`.
* :func:`motion` measures how much a record moves, to choose the smooth sign's ``v_s``
  (:data:`SMOOTHING_FRACTION` of the typical speed) and to refuse a record without motion.
* :func:`physical_parameters` maps the fit of ``M q'' = gtau u - Fv q' - Fc sign(q') -
  offset`` (the companion form with ``a21 = b1 = 0``) to ``M, Fv, Fc, offset`` with their
  standard deviations (delta method on the fit's covariance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import DataError
from ..friction import FRICTION_TERMS
from .covariance import delta_std

__all__ = ["KnownLoop", "motion", "default_smoothing", "physical_parameters",
           "SMOOTHING_FRACTION"]

#: The smooth sign's ``v_s`` as a fraction of the record's typical speed (its 90th
#: percentile of |dy/dt|): below ``v_s`` the Coulomb force fades, which a speed 100 times
#: larger hardly sees, while the plant's fast eigenvalue stays within a few RK4 sub-steps.
SMOOTHING_FRACTION = 0.01
#: Moving-average window (samples) of the speed estimate.
_SPEED_WINDOW = 20


@dataclass(frozen=True)
class KnownLoop:
    """A known discrete PD position loop around the plant (module docstring).

    Parameters
    ----------
    kp : float
        Position gain [1/s].
    kv : float
        Velocity gain [input unit per (output unit / s)].
    u_limits : (lo, hi), optional
        The drive's saturation.
    dt : float
        The sample time it runs at [s].

    Examples
    --------
    >>> loop = KnownLoop(kp=160.18, kv=243.45, u_limits=(-10.0, 10.0), dt=1e-3)
    >>> k = loop.as_lti(1e-3)
    >>> k.input_names, k.output_names, round(float(k.D[0, 0]), 2)
    (('r', 'y'), ('u',), 38995.82)
    """

    kp: float
    kv: float
    u_limits: tuple[float, float] | None = None
    dt: float = 1e-3
    kind: str = "pd"

    def as_lti(self, dt):
        """The loop as a discrete LTI system at its own ``dt`` (states ``y[k-1], y[k-2]``)."""
        from ..errors import SimulationError
        from ..lti.systems import LTISystem

        if dt is not None and abs(dt - self.dt) > 1e-12 * self.dt:
            raise SimulationError(f"the known loop runs at {self.dt:g} s, not {dt:g} s", field="dt")
        g, c = self.kp * self.kv, self.kv / (2.0 * self.dt)
        return LTISystem(A=[[0.0, 0.0], [1.0, 0.0]], B=[[0.0, 1.0], [0.0, 0.0]], C=[[0.0, c]],
                         D=[[g, -g - c]], dt=self.dt, input_names=("r", "y"), output_names=("u",),
                         state_names=("y_1", "y_2"))

    def as_dict(self) -> dict:
        out = {"kind": self.kind, "kp": self.kp, "kv": self.kv, "dt": self.dt}
        if self.u_limits is not None:
            out["u_limits"] = list(self.u_limits)
        return out


def motion(t, y) -> dict:
    """How much ``y`` moves: ``{speed, travel, noise}`` (output units, /s).

    ``speed`` is the 90th percentile of ``|dy/dt|`` after a moving average of
    ``_SPEED_WINDOW`` samples, ``travel`` the path length of that smoothed output and
    ``noise`` the white-noise level of ``y`` (from the median absolute first difference),
    ``span`` the range of the smoothed output.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    dt = float(t[1] - t[0])
    w = min(_SPEED_WINDOW, max(1, y.size // 4))
    ys = np.convolve(y, np.ones(w) / w, mode="valid")
    v = np.diff(ys) / dt
    noise = float(np.median(np.abs(np.diff(y)))) / (0.6745 * math.sqrt(2.0))
    speed = float(np.percentile(np.abs(v), 90)) if v.size else 0.0
    return {"speed": speed, "travel": float(np.sum(np.abs(v)) * dt), "noise": noise,
            "span": float(np.ptp(ys)) if ys.size else 0.0}


def default_smoothing(t, y, source: str | None = None) -> float:
    """``v_s`` = :data:`SMOOTHING_FRACTION` of the typical speed, rounded to 1 significant
    digit; a record that does not move (the smoothed output's range within 20 noise levels)
    is refused."""
    m = motion(t, y)
    if not m["speed"] > 0 or m["span"] <= 20.0 * m["noise"]:
        raise DataError(f"the output does not move (range {m['span']:.3g}, noise {m['noise']:.3g} "
                        "output units): friction needs velocity to be estimated", source=source,
                        field="--friction", hint="identify friction from a record with motion")
    v = SMOOTHING_FRACTION * m["speed"]
    return float(f"{v:.1g}")


def physical_parameters(gtau: float, values: dict, names: tuple, cov: np.ndarray) -> dict:
    """``{M, Fv, Fc, offset, std: {...}}`` of ``M q'' = gtau u - Fv q' - Fc sign(q') - offset``.

    ``values`` holds ``a22``, ``b2`` and the friction terms (input units); ``names`` orders
    the free parameters of ``cov``. ``M = gtau / b2``, ``Fv = gtau F_v - a22 M``,
    ``Fc = gtau F_c``, ``offset = gtau F_0``; the standard deviations are the delta method's.
    """
    def phys(v):
        M = gtau / v["b2"]
        return np.array([M, gtau * v.get("viscous", 0.0) - v["a22"] * M,
                         gtau * v.get("coulomb", 0.0), gtau * v.get("offset", 0.0)])

    base, sd = delta_std(phys, values, names, cov, 1e-7, 1e-12)
    keys = ("M", "Fv", "Fc", "offset")
    out = {k: float(v) for k, v in zip(keys, base)}
    out["std"] = {k: float(s) for k, s in zip(keys, sd)}
    return out
