"""PID controllers (MATLAB parallel PIDF with 2-DOF setpoint weights) and a loop-shaping tuner.

Controller (MATLAB ``pid2``, parallel form, first-order derivative filter ``N = 1/Tf``)::

    u = K_P (b r - y) + (K_I / s) (r - y) + K_D N s / (s + N) (c r - y)

so the feedback controller of the loop is ``C(s) = u / (-y) = K_P + K_I/s + K_D N s/(s + N)``
and the loop broken at the plant input is ``L(s) = C(s) P(s)``.

Forms (the label a controller carries and the structure :func:`tune_pid` searches):

``"pidf"``
    All four parameters; the tuner searches the filter ``N`` and the integral gain.
``"pid"``
    MATLAB's ideal ``pid`` (``Tf = 0``) is improper and cannot be realized, so here
    ``"pid"`` is a PIDF whose filter the tuner fixes high, ``N = 10 wc``
    (:data:`PID_FILTER_FACTOR`), i.e. nearly ideal derivative up to a decade above
    the crossover.
``"pi"``
    ``K_D = 0`` (``N`` is unused; the tuner stores 0).
``"pd"``
    ``K_I = 0``, filtered derivative.

Negative ``K_D`` is allowed (the paper's Tables III and VI have it): the "derivative"
term is then a first-order lag.

The tuner is :func:`atbmw_tool.tuning.pid_tuning.tune_pid`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import DesignError
from ..models import _poles_text, html_repr, short_repr
from ..lti.systems import LTISystem
from ..options import PidForm, check_u_limits

__all__ = ["PidController", "PID_FORMS", "checked_number"]

PID_FORMS = tuple(f.value for f in PidForm)


def checked_number(name: str, value, *, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    if isinstance(value, bool):
        raise DesignError(f"must be a number, got {value!r}", field=name)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise DesignError(f"must be a number, got {value!r}", field=name) from None
    if not np.isfinite(v):
        raise DesignError(f"must be finite, got {v}", field=name)
    return v


# ============================================================== controller

@dataclass(frozen=True)
class PidController:
    """A 2-DOF parallel PIDF ``u = K_P (b r - y) + K_I/s (r - y) + K_D N s/(s+N) (c r - y)``.

    Parameters
    ----------
    K_P : float
        Proportional gain (input per output unit, V/mm for the paper's actuators).
    K_I : float
        Integral gain (input per output unit and second, V/(mm s)).
    K_D : float
        Derivative gain (input seconds per output unit, V s/mm).
    N : float
        Derivative filter bandwidth in rad/s (``N = 1/Tf``); must be positive when
        ``K_D != 0`` and is unused otherwise.
    b : float
        Setpoint weight of the proportional term (1: error feedback, 0: ``K_P`` acts on
        ``-y`` alone).
    c : float
        Setpoint weight of the derivative term (1: error feedback, 0: no derivative kick on
        a reference step).
    form : {"pidf", "pid", "pi", "pd"}
        Structure label; ``"pi"`` requires ``K_D = 0`` and ``"pd"`` ``K_I = 0``.
    aw_gain : float, optional
        Gain (1/s) of the anti-windup back-calculation input ``aw`` into the
        integrator. Default ``1/Tt`` with ``Tt = sqrt(Ti Td)`` (``Ti = K_P/K_I``,
        ``Td = K_D/K_P``) when both are positive, ``Tt = Ti`` otherwise (PI, negative
        ``K_D``); 0 if ``Ti`` is not positive either (no back-calculation).
    dt : float
        Sample time (s) the controller is meant to run at; 0.001 by default.
    u_limits : (lo, hi), optional
        The actuator's saturation in input units, as the spec records it (``tune-pid
        --u-limits``); ``simulate``, ``export``, ``replay`` and ``sweep`` use it unless told
        otherwise. Not used by the tuning itself.

    Examples
    --------
    >>> import atbmw_tool as at
    >>> pi = at.PidController(K_P=2.0, K_I=4.0, K_D=0.0, N=0.0, form="pi")
    >>> k = pi.as_lti(dt=None)
    >>> k.input_names, k.output_names[0]
    (('r', 'y', 'aw'), 'u')
    """

    # metadata: the gains are the spec's gains block
    K_P: float = field(metadata={"block": "gains"})
    K_I: float = field(metadata={"block": "gains"})
    K_D: float = field(metadata={"block": "gains"})
    N: float = field(metadata={"block": "gains",
                               "description": "derivative filter [rad/s], N = 1/Tf"})
    b: float = 1.0
    c: float = 1.0
    form: str = "pidf"
    aw_gain: float | None = None
    dt: float = 0.001
    u_limits: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.dt, (int, float)) and np.isfinite(self.dt) and self.dt > 0):
            raise DesignError(f"the sample time must be a positive number of seconds, got "
                              f"{self.dt!r}", field="dt")
        for name in ("K_P", "K_I", "K_D", "N", "b", "c"):
            object.__setattr__(self, name, checked_number(name, getattr(self, name)))
        object.__setattr__(self, "aw_gain", checked_number("aw_gain", self.aw_gain, allow_none=True))
        if self.form not in PID_FORMS:
            raise DesignError(f"must be one of {', '.join(PID_FORMS)}, got {self.form!r}",
                              field="form")
        if self.N < 0:
            raise DesignError(f"the derivative filter N must be >= 0 rad/s, got {self.N}",
                              field="N")
        if self.K_D != 0 and self.N == 0:
            raise DesignError("a derivative term needs a filter N > 0 (N = 1/Tf)", field="N",
                              hint="an unfiltered derivative is not realizable")
        if self.form == "pi" and self.K_D != 0:
            raise DesignError(f"a PI has K_D = 0, got {self.K_D}", field="K_D")
        if self.form == "pd" and self.K_I != 0:
            raise DesignError(f"a PD has K_I = 0, got {self.K_I}", field="K_I")
        if self.aw_gain is not None and self.aw_gain < 0:
            raise DesignError(f"must be >= 0, got {self.aw_gain}", field="aw_gain")
        object.__setattr__(self, "u_limits", check_u_limits(self.u_limits, DesignError))

    # ---- derived quantities
    @property
    def kind(self) -> str:
        return "pid"

    __repr__ = short_repr
    _repr_html_ = html_repr

    def _summary(self) -> dict:
        d = {"kind": f"{self.form.upper()} controller", "dt": f"{self.dt:g} s",
             "gains": f"K_P {self.K_P:.4g}, K_I {self.K_I:.4g}, K_D {self.K_D:.4g}"
                      + (f", N {self.N:.4g}" if self.has_derivative else "")}
        if (self.b, self.c) != (1.0, 1.0):
            d["setpoint weights"] = f"b {self.b:g}, c {self.c:g}"
        poles = ([0.0] if self.has_integrator else []) + ([-self.N] if self.has_derivative else [])
        d["poles"] = _poles_text(poles)
        d["anti-windup"] = f"{self.anti_windup_gain:.4g} 1/s"
        return d

    @property
    def has_integrator(self) -> bool:
        return self.K_I != 0

    @property
    def has_derivative(self) -> bool:
        return self.K_D != 0

    @property
    def Ti(self) -> float:
        """Integral time ``K_P / K_I`` (s); ``inf`` without integral action."""
        return self.K_P / self.K_I if self.K_I != 0 else float("inf")

    @property
    def Td(self) -> float:
        """Derivative time ``K_D / K_P`` (s); ``nan`` if ``K_P = 0``."""
        return self.K_D / self.K_P if self.K_P != 0 else float("nan")

    @property
    def anti_windup_gain(self) -> float:
        """The gain actually used for the ``aw`` input (see ``aw_gain``)."""
        if self.aw_gain is not None:
            return self.aw_gain
        Ti, Td = self.Ti, self.Td
        if not (np.isfinite(Ti) and Ti > 0):
            return 0.0
        Tt = np.sqrt(Ti * Td) if (self.has_derivative and np.isfinite(Td) and Td > 0) else Ti
        return float(1.0 / Tt)

    # ---- responses
    def transfer(self, s) -> np.ndarray:
        """Feedback controller ``C(s) = u/(-y) = K_P + K_I/s + K_D N s/(s+N)`` at complex ``s``.

        Parameters
        ----------
        s : complex array_like, shape (k,)
            Points of the complex plane, e.g. ``1j * w`` for a frequency response at ``w``
            rad/s.

        Returns
        -------
        (k,) complex array
        """
        return self._eval(np.asarray(s, dtype=complex), 1.0, 1.0)

    def reference_transfer(self, s) -> np.ndarray:
        """Setpoint path ``u/r = b K_P + K_I/s + c K_D N s/(s+N)`` at complex ``s``, shape (k,)."""
        return self._eval(np.asarray(s, dtype=complex), self.b, self.c)

    def _eval(self, s, wb, wd):
        s = np.atleast_1d(s)
        with np.errstate(divide="ignore", invalid="ignore"):
            out = wb * self.K_P + np.zeros_like(s)
            if self.has_integrator:
                out = out + self.K_I / s
            if self.has_derivative:
                out = out + wd * self.K_D * self.N * s / (s + self.N)
        return out

    def as_lti(self, dt: float | None = None) -> LTISystem:
        """The controller as an LTI system with inputs ``(r, y, aw)`` and output ``u``.

        States are ``x_i`` (the integral term, in volts) and ``x_d`` (the
        derivative-filtered error ``N/(s+N) (c r - y)``), each only when its gain is
        nonzero::

            x_i' = K_I (r - y) + aw_gain aw
            x_d' = N (c r - y - x_d)
            u    = x_i + K_D N (c r - y - x_d) + K_P (b r - y)

        ``aw`` is the back-calculation signal ``u_applied - u`` fed by the simulator.

        Parameters
        ----------
        dt : float, optional
            Sample time; the system is then discretized by exact zero-order hold on
            all inputs (as ``c2d(..., 'zoh')``).
        """
        rows_A, rows_B, C, names = [], [], [], []
        kdn = self.K_D * self.N
        if self.has_integrator:
            rows_B.append([self.K_I, -self.K_I, self.anti_windup_gain])
            C.append(1.0)
            names.append("x_i")
        if self.has_derivative:
            rows_B.append([self.N * self.c, -self.N, 0.0])
            C.append(-kdn)
            names.append("x_d")
        n = len(names)
        A = np.zeros((n, n))
        if self.has_derivative:
            A[-1, -1] = -self.N
        B = np.array(rows_B, dtype=float).reshape(n, 3)
        Cm = np.array(C, dtype=float).reshape(1, n)
        D = np.array([[self.K_P * self.b + kdn * self.c, -(self.K_P + kdn), 0.0]])
        sys = LTISystem(A, B, Cm, D, None, ("r", "y", "aw"), ("u",), tuple(names))
        return sys.discretize(dt) if dt is not None else sys

    def to_control(self, dt: float | None = None):
        """The controller as a python-control ``StateSpace``: inputs ``(r, y, aw)``, output ``u``.

        Without ``dt``, the continuous-time PIDF; with ``dt``, the sampled controller that
        runs: the exact zero-order hold of that state space at ``dt``, its derivative filter
        ``N s/(s + N)`` included (``c2d(..., 'zoh')``; the spec's ``discretization: zoh``).

        Examples
        --------
        >>> from atbmw_tool.synthesis.pid import PidController
        >>> pid = PidController(K_P=1.0, K_I=0.5, K_D=0.1, N=100.0, dt=1e-3)
        >>> pid.to_control().isctime(), pid.to_control(1e-3).dt
        (True, 0.001)
        """
        return self.as_lti(dt).to_control()

    def as_dict(self) -> dict:
        """Plain values: the gains as floats, ``form``, and ``aw_gain`` (None = default)."""
        return {"form": self.form, "K_P": float(self.K_P), "K_I": float(self.K_I),
                "K_D": float(self.K_D), "N": float(self.N), "b": float(self.b),
                "c": float(self.c),
                "aw_gain": None if self.aw_gain is None else float(self.aw_gain)}

    @classmethod
    def from_dict(cls, data: dict) -> "PidController":
        """Inverse of [as_dict][atbmw_tool.PidController.as_dict] (``b``, ``c``, ``form``, ``aw_gain`` optional)."""
        if not isinstance(data, dict):
            raise DesignError("PID gains must be a mapping")
        missing = [k for k in ("K_P", "K_I", "K_D", "N") if k not in data]
        if missing:
            raise DesignError("is required", field=missing[0])
        unknown = sorted(set(data) - {"K_P", "K_I", "K_D", "N", "b", "c", "form", "aw_gain"})
        if unknown:
            raise DesignError("unknown PID parameter", field=unknown[0])
        return cls(**data)
