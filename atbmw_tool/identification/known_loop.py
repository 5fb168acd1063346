"""The pieces around a friction fit: a known loop, the friction terms, motion, physics.

* :class:`KnownLoop` is the controller a closed-loop record was taken with, given by the
  user (``--loop pd:kp=160.18,kv=243.45,u_limits=-10:10``): the EMPS benchmark's discrete
  PD position loop, ``u[k] = sat(kp kv (r[k] - y[k]) - kv (y[k] - y[k-2]) / (2 dt))`` (the
  derivative of the drive's 2-tap mean filter). It behaves as a controller of the
  simulator (``as_lti(dt)`` with inputs ``(r, y)`` and output ``u``), so the fit simulates
  ``r -> y`` through the loop, the route of the benchmark's own closed-loop check.
* :func:`parse_friction_terms` reads ``--friction coulomb[,viscous][,offset][,stribeck=V_ST]``.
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

__all__ = ["KnownLoop", "parse_loop", "parse_friction_terms", "motion", "default_smoothing",
           "physical_parameters", "SMOOTHING_FRACTION", "parse_physical"]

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
    >>> loop = parse_loop("pd:kp=160.18,kv=243.45,u_limits=-10:10", 1e-3)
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


def _number(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not math.isfinite(v):
        raise DataError(f"{what} must be a finite number, got {text!r}", field="--loop")
    return v


def parse_loop(text: str, dt: float) -> KnownLoop:
    """``pd:kp=K,kv=K[,u_limits=LO:HI]`` as a :class:`KnownLoop` at the record's ``dt``.

    Parameters
    ----------
    text : str
    dt : float
        The record's sample time [s].

    Returns
    -------
    KnownLoop
    """
    hint = "e.g. --loop pd:kp=160.18,kv=243.45,u_limits=-10:10"
    kind, sep, rest = str(text).partition(":")
    if kind.strip() != "pd" or not sep:
        raise DataError(f"--loop expects pd:kp=...,kv=...[,u_limits=LO:HI], got {text!r}",
                        field="--loop", hint=hint)
    vals: dict = {}
    for item in rest.split(","):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or key not in ("kp", "kv", "u_limits") or key in vals:
            raise DataError(f"--loop: unknown or repeated item {item.strip()!r} (kp, kv, u_limits)",
                            field="--loop", hint=hint)
        if key == "u_limits":
            lo, colon, hi = value.partition(":")
            if not colon:
                raise DataError(f"--loop: u_limits expects LO:HI, got {value!r}", field="--loop")
            lim = (_number(lo, "u_limits LO"), _number(hi, "u_limits HI"))
            if not lim[0] < lim[1]:
                raise DataError(f"--loop: u_limits needs LO < HI, got {value!r}", field="--loop")
            vals[key] = lim
        else:
            vals[key] = _number(value, key)
    if "kp" not in vals or "kv" not in vals:
        raise DataError("--loop pd needs kp and kv", field="--loop", hint=hint)
    return KnownLoop(kp=vals["kp"], kv=vals["kv"], u_limits=vals.get("u_limits"), dt=float(dt))


def parse_friction_terms(text: str) -> tuple[tuple[str, ...], float | None]:
    """``"coulomb,viscous,offset,stribeck=V_ST"`` -> ``(terms, v_st or None)``.

    Examples
    --------
    >>> parse_friction_terms("coulomb,offset")
    (('coulomb', 'offset'), None)
    >>> parse_friction_terms("coulomb,stribeck=2.5")
    (('coulomb', 'stribeck'), 2.5)
    """
    terms, v_st = [], None
    for item in str(text).split(","):
        name, eq, value = item.strip().partition("=")
        if name not in FRICTION_TERMS or name in terms:
            raise DataError(f"--friction: unknown or repeated term {item.strip()!r}",
                            field="--friction", hint=f"a list of {', '.join(FRICTION_TERMS)}")
        if name == "stribeck":
            if not eq:
                raise DataError("--friction stribeck needs its velocity: stribeck=V_ST (output "
                                "units per second; the static level F_s is estimated)",
                                field="--friction", hint="e.g. --friction coulomb,stribeck=2.5")
            v_st = _number(value, "the Stribeck velocity")
            if not v_st > 0:
                raise DataError(f"--friction: the Stribeck velocity must be > 0, got {value}",
                                field="--friction")
        elif eq:
            raise DataError(f"--friction: {name} takes no value", field="--friction")
        terms.append(name)
    if "stribeck" in terms and "coulomb" not in terms:
        raise DataError("--friction stribeck decays to the Coulomb level: give coulomb too",
                        field="--friction")
    return tuple(terms), v_st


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


def parse_physical(text: str) -> float:
    """``gtau=G`` -> ``G`` (force per input unit, > 0)."""
    key, eq, value = str(text).partition("=")
    if key.strip() != "gtau" or not eq:
        raise DataError(f"--physical expects gtau=G (force per input unit), got {text!r}",
                        field="--physical", hint="e.g. --physical gtau=35.15")
    g = _number(value, "gtau")
    if not g > 0:
        raise DataError(f"--physical: gtau must be > 0, got {value}", field="--physical")
    return g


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

    base = phys(values)
    J = np.zeros((4, len(names)))
    for j, name in enumerate(names):
        if name not in values:
            continue
        h = 1e-7 * max(abs(values[name]), 1e-12)
        hi, lo = dict(values), dict(values)
        hi[name] += h
        lo[name] -= h
        J[:, j] = (phys(hi) - phys(lo)) / (2 * h)
    sd = np.sqrt(np.clip(np.diag(J @ cov @ J.T), 0.0, None)) if cov.size else np.full(4, np.nan)
    keys = ("M", "Fv", "Fc", "offset")
    out = {k: float(v) for k, v in zip(keys, base)}
    out["std"] = {k: float(s) for k, s in zip(keys, sd)}
    return out
