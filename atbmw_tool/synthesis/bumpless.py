"""A bumpless start: the controller state that holds an actuator at rest where it is.

A controller switched on with a zero state outputs whatever its zero state implies: a
UIE-LQG started at rest at y = r = 10 mm has an observer at 0 mm, sees a 10 mm
estimation error and drives the actuator away. :func:`bumpless_state` gives instead the
controller's steady state for ``r = y = y0`` held constant whose output is ``u0``, the input
that holds the actuator at ``y0`` (measured, or the nominal model's equilibrium from
:func:`hold_input`). Started there, the controller keeps ``u = u0`` while ``r = y = y0``.

The state solves the controller's own steady-state equations (continuous time, inputs
``r = y = y0``, ``aw = 0``): every state derivative is zero except that of an integrator of
``r - y`` (the LQI's ``x_w``, a PID's ``x_i``; it is zero anyway), and the output is ``u0``.
That is as many equations as states, so the state is unique:

* UIE-LQG: the observer at the nominal model's equilibrium for ``y0``
  (``A x_hat + B u_c = 0``, ``C x_hat = y0``), the UIE estimate ``d_e_hat = u_c - u0`` (the
  load that ``u0`` holds against) and ``x_w`` what makes ``u_c`` the equilibrium input;
* LQG: the observer's steady state with input ``u0`` and output ``y0``, and ``x_w`` what
  makes the output ``u0``;
* PID: the derivative filter at rest and the integrator at ``u0`` minus the proportional
  term (``K_P (b - 1) y0``).

The ZOH-discretized controller has the same steady state (its blocks are ``Gamma`` times
the continuous ones), so one state serves ``simulate``, ``replay`` and the exported C.

Numerics only: no file or terminal I/O.
"""

from __future__ import annotations

import numpy as np

from ..errors import DesignError

__all__ = ["hold_input", "rest_state", "bumpless_state", "bumpless_coefficients"]


def _equilibrium(model, y: float) -> tuple[np.ndarray, float]:
    """``(x, u)`` in deviation coordinates with ``A x + B u = 0``, ``C x = y - y0``."""
    A, B, C = model.A, model.B, model.C
    n = A.shape[0]
    M = np.block([[A, B], [C, np.zeros((1, 1))]])
    rhs = np.zeros(n + 1)
    rhs[n] = float(y) - float(model.y0)
    # Equilibrate rows and columns first: a plant's fast poles (Pade delays, drive lags)
    # make M badly scaled without making it singular.
    row = np.abs(M).max(axis=1)
    col = np.abs(M / row[:, None]).max(axis=0)
    Ms = M / row[:, None] / col
    if not (np.all(row > 0) and np.all(col > 0)) or np.linalg.cond(Ms) > 1e12:
        raise DesignError("the model has no unique rest state for a given output (a zero at "
                          "s = 0)", field="y0", hint="give the holding input u0 explicitly")
    z = np.linalg.solve(Ms, rhs / row) / col
    return z[:n], float(z[n])


def _finite(name: str, v) -> float:
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise DesignError(f"must be a number, got {v!r}", field=name) from None
    if not np.isfinite(v):
        raise DesignError(f"must be finite, got {v}", field=name,
                          hint="give the actuator's position (output units)")
    return v


def hold_input(model, y0: float) -> float:
    """The constant input that holds ``model`` at rest at output ``y0``.

    Parameters
    ----------
    model : StateSpaceModel
        Continuous-time SISO model (its operating point included).
    y0 : float
        Output (output units).

    Returns
    -------
    float
        Input (input units).

    Examples
    --------
    Actuator B, Category I (a pole just right of the origin: holding needs a small input):

    >>> from atbmw_tool.models import StateSpaceModel
    >>> m = StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    >>> round(hold_input(m, 10.0), 8)
    -0.00046801
    """
    return rest_state(model, y0)[1]


def rest_state(model, y0: float) -> tuple[np.ndarray, float]:
    """The rest state of ``model`` at output ``y0`` and the input that holds it there.

    Parameters
    ----------
    model : StateSpaceModel
    y0 : float

    Returns
    -------
    x : (n,) array
        State (deviation coordinates, as the simulator's plant state).
    u : float
        Holding input (absolute, input units).

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> x, u = rest_state(StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [2000]], C=[[1, 0]]), 10.0)
    >>> x.tolist(), u
    ([10.0, 0.0], 0.0)
    """
    y0 = _finite("y0", y0)
    x, u = _equilibrium(model, y0)
    return x + 0.0, u + float(model.u0)  # + 0.0: no negative zeros


def _steady_rows(k):
    """Rows of the steady-state equations: drop the pure integrators of ``r - y``."""
    A, B = k.A, k.B
    keep = [i for i in range(A.shape[0])
            if not (not np.any(A[i]) and B[i, 0] != 0 and B[i, 0] == -B[i, 1])]
    return keep


def bumpless_coefficients(controller) -> tuple[np.ndarray, np.ndarray]:
    """``(P_y, P_u)``: the bumpless state is ``P_y (y0 - y_c0) + P_u (u0 - u_c0)``.

    ``y_c0, u_c0`` are the operating point of the controller's nominal model (zeros for a
    PID); the state is in the order of ``controller.as_lti()``.

    Parameters
    ----------
    controller : UieLqgController or PidController

    Returns
    -------
    P_y, P_u : (n_k,) arrays

    Examples
    --------
    A PI (``b = 1``): the integrator holds ``u0``, independent of ``y0``.

    >>> from atbmw_tool.synthesis.pid import PidController
    >>> P_y, P_u = bumpless_coefficients(PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0))
    >>> P_y.tolist(), P_u.tolist()
    ([0.0], [1.0])
    """
    k = controller.as_lti()
    n = k.A.shape[0]
    if n == 0:
        return np.zeros(0), np.zeros(0)
    keep = _steady_rows(k)
    M = np.vstack([k.A[keep], k.C[0:1]])
    # rhs for yd = 1 (r = y = yd) and for ud = 1
    b_y = np.concatenate([-(k.B[keep, 0] + k.B[keep, 1]), [-(k.D[0, 0] + k.D[0, 1])]])
    b_u = np.zeros(M.shape[0])
    b_u[-1] = 1.0
    if M.shape[0] != n or np.linalg.matrix_rank(M) < n:
        raise DesignError("this controller has no unique steady state for a bumpless start",
                          field="kind", hint="start it with init (zero state) instead")
    P = np.linalg.solve(M, np.column_stack([b_y, b_u]))
    return P[:, 0] + 0.0, P[:, 1] + 0.0  # + 0.0: no negative zeros


def bumpless_state(controller, y0: float, u0: float | None = None) -> np.ndarray:
    """The controller state that keeps ``u = u0`` while ``r = y = y0`` (module docstring).

    Parameters
    ----------
    controller : UieLqgController or PidController
        The controller to start: its state is returned.
    y0 : float
        The actuator's position (output units).
    u0 : float, optional
        The input that holds it there (input units): measured, or by default the nominal
        model's [hold_input][atbmw_tool.hold_input] (0 for a PID, which has no model).

    Returns
    -------
    (n_k,) array
        In the state order of ``controller.as_lti(dt)`` (any ``dt``).

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.synthesis import design_uie_lqg
    >>> from atbmw_tool.models import StateSpaceModel
    >>> ctrl = design_uie_lqg(StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [2000]], C=[[1, 0]]))
    >>> x = bumpless_state(ctrl, 10.0)
    >>> k = ctrl.as_lti(1e-3)
    >>> u = k.C[0] @ x + k.D[0, 0] * 10.0 + k.D[0, 1] * 10.0
    >>> bool(abs(u) < 1e-12), bool(np.allclose(k.A @ x + k.B[:, 0] * 10 + k.B[:, 1] * 10, x))
    (True, True)
    """
    y0 = _finite("y0", y0)
    nominal = getattr(controller, "nominal_model", None)
    if u0 is None:
        u0 = hold_input(nominal, y0) if nominal is not None else 0.0
    u0 = _finite("u0", u0)
    yc0, uc0 = (float(nominal.y0), float(nominal.u0)) if nominal is not None else (0.0, 0.0)
    P_y, P_u = bumpless_coefficients(controller)
    return P_y * (y0 - yc0) + P_u * (u0 - uc0)
