"""The centralized MIMO LQG servo of a wing: the reference bound for per-strut controllers.

One LQI with a Kalman filter designed on the full coupled model (the plant's first N
outputs, the strut strokes), in the paper's sign convention, per channel ``i``::

    x_hat' = A x_hat + B (u + aw) + L (y - C x_hat)
    x_w'   = (r - y) + K_aw aw
    u      = -K_x x_hat - K_w x_w + K_r r

``aw = u_s - u`` (saturated minus computed input, per channel) is the anti-windup input of
the SISO controller (:mod:`atbmw_tool.synthesis.controller`) made MIMO: the observer is fed
what reached the plant, and ``r + K_r^-1 aw`` is the reference for which the computed input
would have been ``u_s``, so ``K_aw = K_r^-1`` -- or 0 when ``K_r^-1 K_w`` is not Hurwitz
(the SISO condition ``K_r K_w < 0``, no positive integral time).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..lti.discretize import zoh
from ..lti.freqresp import frequency_response
from ..lti.systems import LTISystem, frozen_array
from ..synthesis.config import (DEFAULT_INTEGRAL_RATIO, DEFAULT_NOISE_RATIO,
                                DEFAULT_OUTPUT_WEIGHT)
from ..synthesis.kalman import kalman_gain
from ..synthesis.lqi import feedforward_gain, lqi_gains

__all__ = ["CentralizedLqg", "design_centralized"]


@dataclass(frozen=True, eq=False)
class CentralizedLqg:
    """A MIMO LQG servo with integral action on every channel (module docstring).

    Parameters
    ----------
    A, B, C : arrays (n, n), (n, N), (N, n)
        The design model: the plant's strokes only.
    K_x, K_w, K_r, L : arrays (N, n), (N, N), (N, N), (n, N)
        State-feedback, integral (negative for a positive-gain plant), feed-forward and
        Kalman gains.
    dt : float
        Sample time (s) of the controller that runs.
    channel_names : tuple of str
        The plant's stroke outputs, in channel order.
    u_limits : tuple of N (lo, hi) or None, optional
        Each channel's saturation, for the simulator.
    kind : str
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    K_x: np.ndarray
    K_w: np.ndarray
    K_r: np.ndarray
    L: np.ndarray
    dt: float
    channel_names: tuple[str, ...]
    u_limits: tuple | None = None
    kind: str = "mimo_lqg"

    def __post_init__(self):
        for key in ("A", "B", "C", "K_x", "K_w", "K_r", "L"):
            object.__setattr__(self, key, frozen_array(getattr(self, key)))

    @property
    def anti_windup_gain(self) -> np.ndarray:
        """``K_aw = K_r^-1``, or zeros when ``K_r^-1 K_w`` is not Hurwitz (module docstring)."""
        K_aw = np.linalg.inv(self.K_r)
        if np.all(np.linalg.eigvals(K_aw @ self.K_w).real < 0):
            return K_aw
        return np.zeros_like(K_aw)

    def as_lti(self, dt: float | None = None) -> LTISystem:
        """The controller with inputs ``r.1..r.N, y.1..y.N, aw.1..aw.N``, outputs ``u.1..u.N``.

        States are ``[x_hat; x_w]``. Continuous when ``dt`` is None. With ``dt``, each block
        is exact for inputs held over the sample, as the SISO LQG's: the observer runs on the
        ZOH plant, ``x_hat[k+1] = Ad x_hat + Bd (u + aw) + Gamma L e_y`` (``Gamma =
        int_0^dt exp(A s) ds``), the integrator ``x_w[k+1] = x_w + dt (r - y + K_aw aw)``.

        Examples
        --------
        >>> ctrl = design_centralized(_example_plant(), dt=1e-3)
        >>> k = ctrl.as_lti(1e-3)
        >>> k.input_names, k.output_names, k.dt
        (('r.1', 'r.2', 'y.1', 'y.2', 'aw.1', 'aw.2'), ('u.1', 'u.2'), 0.001)
        """
        A, B, C = self.A, self.B, self.C
        n, N = B.shape
        if dt is None:  # x' = Phi x + ..., with Phi, Bu, Lg the continuous A, B, L
            Phi, Bu, Lg, Iw, step = A, B, self.L, np.zeros((N, N)), 1.0
        else:
            dt = float(dt)
            Phi, Bu = zoh(A, B, dt)
            Lg = zoh(A, np.eye(n), dt)[1] @ self.L
            Iw, step = np.eye(N), dt
        I = np.eye(N)
        Ak = np.block([[Phi - Bu @ self.K_x - Lg @ C, -Bu @ self.K_w],
                       [np.zeros((N, n)), Iw]])
        Bk = np.block([[Bu @ self.K_r, Lg, Bu],
                       [step * I, -step * I, step * self.anti_windup_gain]])
        Ck = np.hstack([-self.K_x, -self.K_w])
        Dk = np.hstack([self.K_r, np.zeros((N, 2 * N))])
        ch = [str(i) for i in range(1, N + 1)]
        inputs = tuple(f"{s}.{c}" for s in ("r", "y", "aw") for c in ch)
        states = tuple(f"x_hat_{i + 1}" for i in range(n)) + tuple(f"x_w.{c}" for c in ch)
        return LTISystem(Ak, Bk, Ck, Dk, dt, inputs, tuple(f"u.{c}" for c in ch), states)


def _example_plant() -> LTISystem:
    """Two ``2000/(s (s + 50))`` actuators coupled through a stiffness, for the examples."""
    Kc = np.array([[1.0, -0.5], [-0.5, 1.0]])
    A = np.zeros((4, 4))
    for i in range(2):
        A[2 * i, 2 * i + 1], A[2 * i + 1, 2 * i + 1] = 1.0, -50.0
    B = np.zeros((4, 2))
    B[1, 0] = B[3, 1] = 2000.0
    C = np.zeros((2, 4))
    C[0, 0] = C[1, 2] = 1.0
    A = A - B @ (0.2 * Kc) @ C
    return LTISystem(A, B, C, np.zeros((2, 2)), None, ("u.a", "u.b"), ("a", "b"),
                     ("a.x1", "a.x2", "b.x1", "b.x2"))


def _matrix(plant, key: str) -> np.ndarray:
    try:
        M = np.array(getattr(plant, key), dtype=float, ndmin=2)
    except (AttributeError, TypeError, ValueError):
        raise DesignError(f"plant.{key} is missing or not a numeric matrix",
                          field=f"plant.{key}") from None
    if M.ndim != 2 or not np.all(np.isfinite(M)):
        raise DesignError(f"plant.{key} must be a finite 2-D matrix", field=f"plant.{key}")
    return M


def _design_model(plant, dt) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C_N)``, the plant's strokes, after every check of the inputs."""
    if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
        raise DesignError(f"dt must be a positive number of seconds, got {dt!r}", field="dt")
    if getattr(plant, "dt", None) is not None:
        raise DesignError(f"plant must be continuous (dt None), got dt={plant.dt!r}",
                          field="plant.dt")
    A, B, C, D = (_matrix(plant, key) for key in ("A", "B", "C", "D"))
    n, N = B.shape
    if A.shape != (n, n) or n == 0:
        raise DesignError(f"plant.A must be square with one row per row of plant.B ({n}), "
                          f"got {A.shape}", field="plant.A")
    if C.shape[1] != n or C.shape[0] < N:
        raise DesignError(f"plant.C must have n = {n} columns and at least N = {N} rows "
                          f"(the strokes first), got {C.shape}", field="plant.C")
    if D.shape != (C.shape[0], N) or np.any(D[:N]):
        raise DesignError(f"plant.D must be {C.shape[0]}x{N} and zero on the strokes "
                          "(a strictly proper plant)", field="plant.D")
    return A, B, C[:N]


def _channel_gains(A, B, C, frequency) -> tuple[float, np.ndarray]:
    """``w0`` and each channel's gain ``g_i = |G_ii(j w0)|`` (Bryson scales)."""
    if frequency is None:
        mag = np.abs(np.linalg.eigvals(A))
        frequency = float(mag.max()) if mag.max() > 1e-9 else 1.0
    elif not (isinstance(frequency, (int, float)) and np.isfinite(frequency) and frequency > 0):
        raise DesignError(f"frequency must be a positive number (rad/s), got {frequency!r}",
                          field="frequency")
    w0 = float(frequency)
    for w in (w0, 1.1 * w0, 0.9 * w0):
        g = np.abs(np.diag(frequency_response(A, B, C, np.zeros((C.shape[0], B.shape[1])),
                                              [1j * w])[0]))
        if np.all(np.isfinite(g)) and np.all(g > 0):
            return w0, g
    raise DesignError(f"a channel's gain at the reference frequency {w0:.4g} rad/s is 0 or "
                      "infinite; give frequency explicitly", field="frequency")


def _u_limits(u_limits, N: int):
    if u_limits is None:
        return None
    lims = np.array(u_limits, dtype=float) if np.ndim(u_limits) in (1, 2) else None
    if lims is not None and lims.shape == (2,):
        lims = np.tile(lims, (N, 1))
    if lims is None or lims.shape != (N, 2) or not np.all(np.isfinite(lims)) \
            or np.any(lims[:, 0] >= lims[:, 1]):
        raise DesignError(f"u_limits must be one (lo, hi) or {N} of them, finite with lo < hi, "
                          f"got {u_limits!r:.80}", field="u_limits")
    return tuple((float(lo), float(hi)) for lo, hi in lims)


def design_centralized(plant, *, dt: float, q_output=DEFAULT_OUTPUT_WEIGHT,
                       integral_ratio: float = DEFAULT_INTEGRAL_RATIO,
                       noise_ratio: float = DEFAULT_NOISE_RATIO, frequency: float | None = None,
                       u_limits=None) -> CentralizedLqg:
    """The centralized LQI + Kalman servo on the full coupled model (first N outputs).

    The weights are the SISO invariant defaults (:mod:`atbmw_tool.synthesis.config`) per
    channel: with ``w0`` the largest pole magnitude of ``A`` (1 rad/s if all are ~0) and
    ``g_i = |G_ii(j w0)|`` channel ``i``'s own gain there (Bryson's rule, ``y_i`` weighed
    against ``g_i`` per unit input, which makes the design independent of the output unit
    and of the state coordinates), ``S = diag(q_output / g_i^2)``,

    * LQI: ``Q = blkdiag(C' S C, (integral_ratio w0)^2 S)`` over ``[x; x_w]``, ``R = I``;
    * Kalman: process noise through ``B`` of intensity ``noise_ratio diag(1 / g_i^2)``,
      measurement noise ``I`` (only this ratio matters for ``L``).

    At zero coupling each channel's gains are its SISO LQG's at the same ``w0``.

    Parameters
    ----------
    plant : LTISystem
        Continuous; N inputs; outputs the N strokes first, then any extra outputs
        (ignored). Its stroke outputs must have no feed-through.
    dt : float
        Sample time (s) of the controller.
    q_output : float or (N,) array_like
        The output weight (the SISO's ``lqi.output_weight``), one for all or per channel.
    integral_ratio, noise_ratio : float
        The SISO knobs ``lqi.integral_ratio`` and ``kalman.noise_ratio``.
    frequency : float, optional
        ``w0`` (rad/s) itself.
    u_limits : (lo, hi) or N of them, optional
        Saturation per channel, kept for the simulator.

    Returns
    -------
    CentralizedLqg

    Raises
    ------
    DesignError
        Bad input (the message names the matrix or field).
    DesignFailure
        No stabilizing Riccati solution.

    Examples
    --------
    >>> ctrl = design_centralized(_example_plant(), dt=1e-3)
    >>> ctrl.K_w.shape, ctrl.L.shape, ctrl.channel_names
    ((2, 2), (4, 2), ('a', 'b'))
    >>> bool(np.all(np.diag(ctrl.K_w) < 0))
    True
    """
    A, B, C = _design_model(plant, dt)
    n, N = B.shape
    q = np.broadcast_to(np.asarray(q_output, dtype=float), (N,)) if np.ndim(q_output) in (0, 1) \
        and np.size(q_output) in (1, N) else None
    if q is None or not np.all(np.isfinite(q) & (q > 0)):
        raise DesignError(f"q_output must be a positive number or {N} of them, got "
                          f"{q_output!r:.80}", field="q_output")
    for name, value in (("integral_ratio", integral_ratio), ("noise_ratio", noise_ratio)):
        if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
            raise DesignError(f"{name} must be a positive number, got {value!r}", field=name)
    limits = _u_limits(u_limits, N)
    w0, g = _channel_gains(A, B, C, frequency)
    S = np.diag(q / g ** 2)
    Q = np.block([[C.T @ S @ C, np.zeros((n, N))],
                  [np.zeros((N, n)), (integral_ratio * w0) ** 2 * S]])
    K_x, K_w, _ = lqi_gains(A, B, C, Q, np.eye(N))
    K_r = feedforward_gain(A, B, C, K_x)
    L, _ = kalman_gain(A, C, noise_ratio * np.diag(1.0 / g ** 2), np.eye(N), G=B)
    names = tuple(getattr(plant, "output_names", ()))[:N]
    names = names if len(names) == N else tuple(str(i) for i in range(1, N + 1))
    return CentralizedLqg(A, B, C, K_x, K_w, K_r, L, float(dt), names, limits)
