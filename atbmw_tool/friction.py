"""Friction at a model's input channel: Coulomb (smooth sign), viscous, offset, Stribeck.

Convention (every coefficient in the model's *input* units, e.g. V)::

    x' = A x + B (u - u0 + d - F(v)),      v = C A x
    F(v) = (F_c + (F_s - F_c) exp(-(v / v_st)^2)) tanh(v / v_s) + F_v v + offset

* ``v = C A x`` is the output's rate of change without the input's direct term: exactly
  ``dy/dt`` whenever ``C B = 0`` (the physical structure ``M q'' = ...``: ``b1 = 0`` of the
  companion form). It is in output units per second (mm/s for an actuator in mm).
* ``tanh(v / v_s)`` is the smooth sign; ``v_s`` (``smoothing``) is stated in output units
  per second and must be small against the speeds of interest (below ``v_s`` the Coulomb
  force fades to 0, so a stuck actuator creeps; with ``v_s`` 1 % of the typical speed the
  force is within 2 % of ``F_c`` sign(v) outside ``|v| < 2.3 v_s``).
* Stribeck (optional): a static level ``F_s`` decaying to ``F_c`` over ``v_st``.
* Coefficients given as a force (``unit: N`` in a spec) are divided by the stated ``gain``
  (force per input unit, e.g. EMPS's 35.15 N/V); the model keeps them in input units.

Stiffness. The smooth sign makes the plant stiff: near ``v = 0`` its Jacobian is
``A - k B C A`` with ``k`` up to :meth:`Friction.max_slope` (``F_c / v_s``), so for
``K / (s (tau s + 1))`` the fast eigenvalue is ``-(1 + K F_c / v_s) / tau``. Fixed-step RK4
is stable for ``h |lambda| < 2.785`` on the negative real axis; :func:`friction_substeps`
takes ``ceil(dt rho / RK4_STEP_LIMIT)`` sub-steps per sample (``RK4_STEP_LIMIT = 0.3``, for
accuracy through the velocity reversals), ``rho`` the largest eigenvalue modulus of that
Jacobian over ``k in {0, max_slope}``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .errors import DesignError

__all__ = ["Friction", "friction_substeps", "velocity_row", "RK4_STEP_LIMIT", "FRICTION_TERMS"]

#: ``h rho`` per RK4 sub-step. Stability alone needs ``h rho < 2.785`` (the real-axis limit);
#: accuracy needs more, because a velocity reversal crosses the smooth sign's ``|v| < v_s``
#: in about ``1 / rho``. Measured on the lead-screw plant (0.25 V over 0.5 mm/s, a 50 ms PRBS,
#: against Radau at rtol 1e-10), the largest position error relative to the range is
#: 3.5e-5 at ``h rho <= 1``, 1.4e-6 at 0.5, 2.3e-8 at 0.25: 0.3 keeps it below 1e-6.
RK4_STEP_LIMIT = 0.3
#: The friction terms ``atbmw identify --friction`` can estimate.
FRICTION_TERMS = ("coulomb", "viscous", "offset", "stribeck")
#: Largest derivative of ``z exp(-z^2)`` (at ``z = 1/sqrt(2)``), for the Stribeck slope bound.
_STRIBECK_SLOPE = math.sqrt(2.0 / math.e)


def _bad(name: str, msg: str, hint: str | None = None):
    raise DesignError(msg, field=f"friction.{name}", hint=hint)


@dataclass(frozen=True)
class Friction:
    """Friction at the input channel, in input units (see the module docstring).

    Parameters
    ----------
    coulomb : float
        ``F_c >= 0``: the Coulomb level (input units, e.g. V).
    viscous : float
        ``F_v >= 0``: input units per (output unit / s).
    offset : float
        A constant input-side force (either sign), e.g. a measurement offset or gravity.
    smoothing : float, optional
        ``v_s > 0`` [output unit / s] of ``tanh(v / v_s)``; needed with a Coulomb or
        Stribeck level.
    static, stribeck_velocity : float, optional
        Stribeck: static level ``F_s >= 0`` and ``v_st > 0`` [output unit / s], together.
    unit, gain : optional
        Where the spec gave forces: their unit (e.g. ``"N"``) and the gain (force per input
        unit) they were divided by; kept so the spec is written back as it was read.
    drive_state : int, optional
        Where the friction acts. None: at the input, ``x' = A x + B (u - F(v))``. A state
        index ``j``: on the output of state ``j`` (a drive's lag) where it drives the other
        states, ``x' = A x + B u - a_j F(v)`` with ``a_j`` the column ``A[:, j]`` without its
        own entry ``A[j, j]`` (:meth:`column`): the screw's friction past the drive, in the
        lag structure (:func:`atbmw_tool.identification.structures.lag`, ``j = 2``).

    Examples
    --------
    The lead-screw actuator's 0.25 V of Coulomb friction, smoothed over 0.5 mm/s:

    >>> f = Friction(coulomb=0.25, smoothing=0.5)
    >>> round(f.force(10.0), 6), round(f.force(-10.0), 6), f.max_slope()
    (0.25, -0.25, 0.5)
    >>> Friction(coulomb=-0.1, smoothing=0.5)
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.DesignError: friction.coulomb: must be >= 0, got -0.1 (Coulomb friction opposes the motion: give its magnitude, and a one-sided force as offset)
    """

    coulomb: float = 0.0
    viscous: float = 0.0
    offset: float = 0.0
    smoothing: float | None = None
    static: float | None = None
    stribeck_velocity: float | None = None
    unit: str | None = None
    gain: float | None = None
    drive_state: int | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            val = getattr(self, f.name)
            if f.name in ("unit", "drive_state") or val is None:
                continue
            if isinstance(val, bool) or not isinstance(val, (int, float, np.floating, np.integer)):
                _bad(f.name, f"must be a number, got {val!r}")
            if not math.isfinite(val):
                _bad(f.name, f"must be finite, got {val}")
            object.__setattr__(self, f.name, float(val))
        if self.coulomb < 0:
            _bad("coulomb", f"must be >= 0, got {self.coulomb:g}",
                 "Coulomb friction opposes the motion: give its magnitude, and a one-sided force "
                 "as offset")
        if self.viscous < 0:
            _bad("viscous", f"must be >= 0, got {self.viscous:g}", "viscous friction dissipates")
        if (self.static is None) != (self.stribeck_velocity is None):
            _bad("static", "static and stribeck_velocity go together (the Stribeck curve needs "
                 "its static level and its velocity)")
        if self.static is not None and self.static < 0:
            _bad("static", f"must be >= 0, got {self.static:g}")
        if self.stribeck_velocity is not None and not self.stribeck_velocity > 0:
            _bad("stribeck_velocity", f"must be > 0, got {self.stribeck_velocity:g}")
        if self.smoothing is not None and not self.smoothing > 0:
            _bad("smoothing", f"must be > 0 (the velocity v_s of tanh(v / v_s)), got "
                 f"{self.smoothing:g}", "e.g. 1 % of the typical speed, in output units per second")
        if self.smoothing is None and (self.coulomb > 0 or self.static):
            _bad("smoothing", "missing: a Coulomb level needs v_s, the velocity of its smooth "
                 "sign tanh(v / v_s)", "e.g. smoothing: 0.5 (output units per second)")
        if self.gain is not None and not self.gain > 0:
            _bad("gain", f"must be > 0 (force per input unit), got {self.gain:g}")
        if self.drive_state is not None:
            ok = isinstance(self.drive_state, (int, np.integer)) and not isinstance(
                self.drive_state, bool) and self.drive_state >= 0
            if not ok:
                _bad("drive_state", f"must be a state index >= 0, got {self.drive_state!r}")
            object.__setattr__(self, "drive_state", int(self.drive_state))

    def column(self, A, B) -> np.ndarray:
        """The column (n,) the friction enters through: ``B[:, 0]`` at the input, else
        ``A[:, drive_state]`` without ``A[drive_state, drive_state]``.

        Examples
        --------
        >>> A = [[0, 1, 0], [0, -50, 2000], [0, 0, -150]]
        >>> Friction(coulomb=0.25, smoothing=0.5, drive_state=2).column(A, [[0], [0], [150]])
        array([   0., 2000.,    0.])
        """
        if self.drive_state is None:
            return np.asarray(B, dtype=float)[:, 0].copy()
        A = np.asarray(A, dtype=float)
        if not self.drive_state < A.shape[0]:
            _bad("drive_state", f"must be a state of the {A.shape[0]}-state model, got "
                 f"{self.drive_state}")
        col = A[:, self.drive_state].copy()
        col[self.drive_state] = 0.0
        return col

    @property
    def has_stribeck(self) -> bool:
        return self.static is not None

    def force(self, v):
        """``F(v)`` in input units, for a velocity (or an array of them) in output units/s."""
        v = np.asarray(v, dtype=float)
        g = self.coulomb
        if self.has_stribeck:
            g = g + (self.static - self.coulomb) * np.exp(-(v / self.stribeck_velocity) ** 2)
        out = self.viscous * v + self.offset
        if self.smoothing is not None:
            out = out + g * np.tanh(v / self.smoothing)
        return out if out.ndim else float(out)

    def max_slope(self) -> float:
        """An upper bound of ``|dF/dv|`` (input units per output unit/s), reached near 0."""
        if self.smoothing is None:
            return abs(self.viscous)
        level = max(self.coulomb, self.static or 0.0)
        slope = abs(self.viscous) + level / self.smoothing
        if self.has_stribeck:
            slope += abs(self.static - self.coulomb) * _STRIBECK_SLOPE / self.stribeck_velocity
        return slope

    def kernel_parameters(self) -> np.ndarray:
        """``(8,)``: ``F_c, F_v, offset, v_s, F_s - F_c, v_st``, 1 when the friction acts past
        the input (``drive_state``; its column is the kernel plant's ``G[:, 0]``) and an unused
        slot.

        ``v_s = 1`` and ``v_st = 1`` stand in for absent values (their terms are 0 then).
        """
        P = np.zeros(8)
        P[6] = 0.0 if self.drive_state is None else 1.0
        P[0], P[1], P[2] = self.coulomb, self.viscous, self.offset
        P[3] = self.smoothing if self.smoothing is not None else 1.0
        if self.has_stribeck:
            P[4], P[5] = self.static - self.coulomb, self.stribeck_velocity
        else:
            P[5] = 1.0
        return P

    def scaled(self, **factors) -> "Friction":
        """A copy with coefficients multiplied, e.g. ``scaled(coulomb=1.1)``."""
        from dataclasses import replace

        return replace(self, **{k: getattr(self, k) * float(f) for k, f in factors.items()})

    def as_dict(self) -> dict:
        """The coefficients as given (forces times ``gain`` when they were given as forces)."""
        g = self.gain if self.unit is not None and self.gain is not None else 1.0
        out = {}
        for key in ("coulomb", "viscous", "offset", "static"):
            val = getattr(self, key)
            if val is not None:
                out[key] = val * g
        for key in ("smoothing", "stribeck_velocity"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        if self.unit is not None:
            out.update(unit=self.unit, gain=self.gain)
        if self.drive_state is not None:
            out["drive_state"] = self.drive_state
        return out

    def describe(self, input_unit: str = "", output_unit: str = "") -> str:
        """One line, e.g. ``Coulomb 0.25 V (tanh, v_s 0.5 mm/s), viscous 0 V/(mm/s), ...``."""
        iu, vu = input_unit, f"{output_unit}/s" if output_unit else "/s"
        parts = [f"Coulomb {self.coulomb:.4g} {iu}".rstrip()
                 + (f" (tanh, v_s {self.smoothing:g} {vu})" if self.smoothing else "")]
        if self.viscous:
            parts.append(f"viscous {self.viscous:.4g} {iu}/({vu})")
        if self.offset:
            parts.append(f"offset {self.offset:.4g} {iu}".rstrip())
        if self.has_stribeck:
            parts.append(f"Stribeck F_s {self.static:.4g} {iu} over {self.stribeck_velocity:g} {vu}")
        return ", ".join(parts)


def velocity_row(A, C) -> np.ndarray:
    """``C A`` as a 1-D row: the velocity ``v = C A x`` the friction acts on."""
    return (np.asarray(C, dtype=float) @ np.asarray(A, dtype=float))[0].copy()


def friction_substeps(A, B, C, friction: Friction, h: float) -> int:
    """RK4 sub-steps per step ``h`` that keep the friction plant stable (module docstring).

    Parameters
    ----------
    A, B, C : arrays
        The linear part, ``(n, n)``, ``(n, 1)``, ``(1, n)``.
    friction : Friction
    h : float
        The step the input is held over [s].

    Returns
    -------
    int
        ``max(1, ceil(h rho / RK4_STEP_LIMIT))``.

    Examples
    --------
    ``40 / (s (0.02 s + 1))`` with 0.25 V over ``v_s = 0.5 mm/s``: the fast eigenvalue is
    ``-(1 + 40 * 0.25 / 0.5) / 0.02 = -1050`` 1/s, so ``ceil(1.05 / 0.3) = 4`` sub-steps of
    a 1 ms sample.

    >>> A, B, C = [[0, 1], [0, -50]], [[0], [2000]], [[1, 0]]
    >>> friction_substeps(A, B, C, Friction(coulomb=0.25, smoothing=0.5), 1e-3)
    4
    """
    A = np.asarray(A, dtype=float)
    b = friction.column(A, B)
    cv = velocity_row(A, C)
    rho = 0.0
    for k in (0.0, friction.max_slope()):
        J = A - k * np.outer(b, cv)
        if np.all(np.isfinite(J)):
            rho = max(rho, float(np.max(np.abs(np.linalg.eigvals(J)))))
    return max(1, int(math.ceil(h * rho / RK4_STEP_LIMIT - 1e-12)))
