"""The sampled controller that ``simulate`` runs, as plain arrays for code generation and replay.

:func:`discrete_controller` takes the controller's exact ZOH discretization ``as_lti(dt)``
(the same call the simulator makes: inputs ``(r, y[, aw])``, outputs ``(u, u_c, d_e_hat)``)
and its operating point, and checks the sample time against the Nyquist limit of the
controller's fastest continuous-time pole. Per sample ``k`` (deviation coordinates)::

    o   = C x + D_r (r - y0) + D_y (y - y0)            o = (u, u_c, d_e_hat)
    u   = o_0 + u0,   u_sat = min(max(u, u_min), u_max)
    x  <- A x + B_r (r - y0) + B_y (y - y0) + B_aw (u_sat - u)

For UIE-LQG and LQG controllers the observer-form blocks (``Ad, Bd, Ld, C``, gains and
the filter's ZOH) are kept too: the float code runs the controller in that form.

Numerics only: no file or terminal I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..lti.discretize import zoh

__all__ = ["DiscreteController", "ObserverForm", "discrete_controller", "nyquist_dt"]


@dataclass(frozen=True, eq=False)
class ObserverForm:
    """The blocks of a sampled UIE-LQG/LQG controller (n plant states, n_f filter states).

    Attributes
    ----------
    Ad : (n, n) array
    Bd : (n,) array
    Ld : (n,) array
        ``Gamma L`` with ``Gamma = int_0^dt exp(A s) ds``.
    C : (n,) array
    K_x : (n,) array
    K_w, K_r, K_d : float
    Phi_f : (n_f, n_f) array
        Filter ZOH transition ``exp(A_f dt)``.
    G_f : (n_f,) array
        Filter ZOH input ``int_0^dt exp(A_f s) ds B_f``.
    C_f : (n_f,) array
    """

    Ad: np.ndarray
    Bd: np.ndarray
    Ld: np.ndarray
    C: np.ndarray
    K_x: np.ndarray
    K_w: float
    K_r: float
    K_d: float
    Phi_f: np.ndarray
    G_f: np.ndarray
    C_f: np.ndarray


@dataclass(frozen=True, eq=False)
class DiscreteController:
    """A sampled controller as ``simulate`` runs it.

    Attributes
    ----------
    kind : str
        ``"uie_lqg"``, ``"lqg"`` or ``"pid"``.
    A : (n, n) array
    B : (n, 3) array
        Columns ``r``, ``y``, ``aw`` (the last zero without anti-windup input).
    C : (3, n) array
        Rows ``u``, ``u_c``, ``d_e_hat`` (``u_c = u`` and ``d_e_hat = 0`` for a PID).
    D : (3, 3) array
    dt : float
        Sample time in s.
    u0, y0 : float
        Operating point of the nominal model (the controller works on ``y - y0`` and
        adds ``u0`` to its output).
    u_limits : (lo, hi) or None
        Saturation applied to ``u``.
    state_names : tuple of str
    n_outputs : int
        Outputs of ``as_lti`` (1 for a PID: ``u``; 3 otherwise); the replay multiplies the
        first ``n_outputs`` rows of ``C`` as the simulator does.
    observer : ObserverForm or None
        Set for UIE-LQG and LQG controllers.
    units : (input unit, output unit) or None
        Of the nominal model: u, and r and y.
    bumpless : (P_y (n,), P_u (n,)) or None
        The bumpless start: state ``P_y (y0 - y_c0) + P_u (u0 - u_c0)``
        (:func:`~atbmw_tool.synthesis.bumpless.bumpless_coefficients`); None when the controller
        has none (no unique steady state).
    hold : (y_ref, u_ref, gain) or None
        The nominal model's holding input, ``u = u_ref + gain (y - y_ref)``
        (:func:`~atbmw_tool.synthesis.bumpless.hold_input`; ``y_ref, u_ref`` its operating
        point); None without a nominal model.
    aw_gain : float
        Gain of ``aw`` into the integral state (UIE-LQG/LQG ``K_aw``, PID ``1/Tt``), in
        continuous time.
    """

    kind: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    u0: float
    y0: float
    u_limits: tuple[float, float] | None
    state_names: tuple[str, ...]
    n_outputs: int = 3
    observer: ObserverForm | None = None
    units: tuple[str, str] | None = None
    bumpless: tuple[np.ndarray, np.ndarray] | None = None
    hold: tuple[float, float, float] | None = None
    aw_gain: float = 0.0

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def has_aw(self) -> bool:
        """True when the saturation feeds back into the states (anti-windup input ``aw``)."""
        return bool(np.any(self.B[:, 2]))


def nyquist_dt(controller) -> float:
    """The largest admissible sample time: ``pi / |p|`` of the fastest controller pole.

    Parameters
    ----------
    controller : UieLqgController or PidController

    Returns
    -------
    float
        In s; ``inf`` when every pole is at the origin.

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> round(nyquist_dt(PidController(K_P=1.0, K_I=0.5, K_D=0.1, N=100.0)), 6)
    0.031416
    """
    poles = np.linalg.eigvals(controller.as_lti().A)
    fastest = float(np.max(np.abs(poles))) if poles.size else 0.0
    return float(np.pi / fastest) if fastest > 0 else float("inf")


def _check_dt(controller, dt: float) -> float:
    if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
        raise DesignError(f"must be a positive sample time in s, got {dt}", field="dt")
    limit = nyquist_dt(controller)
    if dt >= limit:
        raise DesignError(f"dt = {dt:g} s is at or above the Nyquist limit {limit:.4g} s of the "
                          f"controller's fastest pole ({np.pi / limit:.4g} rad/s)", field="dt",
                          hint=f"use dt < {limit:.4g} s; a tenth of it or less is usual")
    return float(dt)


def _start(controller, nominal):
    """``(bumpless, hold_gain)`` of a controller and its nominal model (either may be None)."""
    from .. import errors
    from ..synthesis.bumpless import bumpless_coefficients, hold_input

    try:
        bumpless = bumpless_coefficients(controller)
    except errors.DesignError:
        bumpless = None
    hold = None
    if nominal is not None:
        y_ref, u_ref = float(nominal.y0), float(nominal.u0)
        try:
            hold = (y_ref, u_ref, hold_input(nominal, y_ref + 1.0) - u_ref)
        except errors.DesignError:
            hold = None
    return bumpless, hold


def _observer_form(controller, dt: float) -> ObserverForm:
    m, g, f = controller.nominal_model, controller.gains, controller.filter
    n = m.n_states
    Ad, Bd = zoh(m.A, m.B, dt)
    _, Gamma = zoh(m.A, np.eye(n), dt)
    if np.any(g.K_d):
        Phi_f, G_f = zoh(f.A_f, f.B_f, dt)
        C_f = f.C_f[0]
    else:
        Phi_f, G_f, C_f = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros(0)
    return ObserverForm(Ad=Ad, Bd=Bd[:, 0], Ld=(Gamma @ g.L)[:, 0], C=m.C[0], K_x=g.K_x[0],
                        K_w=float(g.K_w[0, 0]), K_r=float(g.K_r[0, 0]), K_d=float(g.K_d[0, 0]),
                        Phi_f=Phi_f, G_f=G_f[:, 0], C_f=C_f)


def discrete_controller(controller, dt: float | None = None,
                        u_limits: tuple[float, float] | None = None, *,
                        nominal=None) -> DiscreteController:
    """The sampled controller ``simulate(controller, ..., dt=dt, u_limits=u_limits)`` runs.

    Parameters
    ----------
    controller : UieLqgController or PidController
    dt : float, optional
        Sample time in s; the controller's own ``dt`` by default. Refused at or
        above ``nyquist_dt(controller)``.
    u_limits : (lo, hi), optional
        Saturation of the applied input, in input units.
    nominal : StateSpaceModel, optional
        The model a PID was tuned on (its spec's ``nominal_model``), for the units and the
        holding input; a UIE-LQG/LQG carries its own.

    Returns
    -------
    DiscreteController

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> k = discrete_controller(PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0), u_limits=(-1, 1))
    >>> k.A.tolist(), k.B[0].tolist(), k.D[0].tolist()
    ([[1.0]], [0.001, -0.001, 0.0005], [2.0, -2.0, 0.0])
    """
    from ..options import check_u_limits
    from ..simulation.loop_inputs import _controller_arrays

    dt = _check_dt(controller, float(controller.dt) if dt is None else dt)
    u_limits = check_u_limits(u_limits, DesignError)
    k = controller.as_lti(dt)
    if k.input_names[:2] != ("r", "y") or k.output_names[0] != "u":
        raise DesignError("a controller must take inputs (r, y) and give u first", field="kind")
    B = _controller_arrays(k)[0].B  # the columns r, y, aw as the simulator's kernel takes them
    C, D = np.zeros((3, k.A.shape[0])), np.zeros((3, 3))
    for row, name in enumerate(("u", "u_c", "d_e_hat")):
        if name in k.output_names:
            j = k.output_names.index(name)
            C[row], D[row, :2] = k.C[j], k.D[j, :2]
        elif name == "u_c":  # a PID's u_c is its output before saturation
            C[row], D[row, :2] = k.C[0], k.D[0, :2]
    own = getattr(controller, "nominal_model", None)
    u0, y0 = (float(own.u0), float(own.y0)) if own is not None else (0.0, 0.0)
    nominal = own if own is not None else nominal
    kind = getattr(controller, "kind", "pid")
    observer = _observer_form(controller, dt) if kind in ("uie_lqg", "lqg") else None
    bumpless, hold = _start(controller, nominal)
    units = (nominal.input.unit, nominal.output.unit) if nominal is not None else None
    return DiscreteController(kind=kind, A=np.array(k.A), B=B, C=C, D=D, dt=dt, u0=u0, y0=y0,
                              u_limits=u_limits, state_names=tuple(k.state_names),
                              n_outputs=len(k.output_names), observer=observer, units=units,
                              bumpless=bumpless, hold=hold,
                              aw_gain=float(getattr(controller, "anti_windup_gain", 0.0)))
