"""Closed-loop analysis of a UIE-LQG on an actual plant: poles and the small-gain test (A.14)-(A.16)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ..errors import DesignError
from ..models import LTISystem, StateSpaceModel, evaluate_transfer

__all__ = ["closed_loop", "check_robustness", "RobustnessResult", "check_units"]


def check_units(nominal: StateSpaceModel, plant: StateSpaceModel) -> None:
    """Raise when the plant's input/output units differ from the nominal model's."""
    for what, a, b in (("input", nominal.input, plant.input), ("output", nominal.output, plant.output)):
        if a.unit != b.unit:
            raise DesignError(
                f"plant {what} unit '{b.unit}' differs from the controller's nominal model "
                f"'{a.unit}'", field=f"{what}.unit", hint="convert the plant model to the same units")


def closed_loop(controller, plant: StateSpaceModel) -> LTISystem:
    """Controller and plant in feedback; input ``r``, outputs ``(y, u, u_c, d_e_hat)``.

    States are ``[x_plant; x_controller]``. ``controller`` is anything with
    ``as_lti()`` returning inputs ``(r, y)`` and ``u`` as output 0.
    """
    k = controller.as_lti()
    if plant.dt is not None:
        raise DesignError("closed_loop needs a continuous-time plant", field="domain")
    Ap, Bp, Cp, Dp = plant.A, plant.B, plant.C, plant.D
    np_, nk = Ap.shape[0], k.A.shape[0]
    # u = Ck xk + Dkr r + Dky y,  y = Cp xp + Dp u  ->  solve the algebraic loop once.
    dky = k.D[0, 1]
    gain = 1.0 - dky * Dp[0, 0]
    if abs(gain) < 1e-12:
        raise DesignError("the loop has an algebraic loop with unit gain (ill-posed)")
    # u = (Ck xk + Dkr r + dky Cp xp) / gain
    Ux = np.hstack([dky * Cp, k.C[0:1]]) / gain
    Ur = k.D[0:1, 0:1] / gain
    Yx = np.hstack([Cp, np.zeros((1, nk))]) + Dp @ Ux
    Yr = Dp @ Ur
    A = np.zeros((np_ + nk, np_ + nk))
    Bm = np.zeros((np_ + nk, 1))
    A[:np_] = np.hstack([Ap, np.zeros((np_, nk))]) + Bp @ Ux
    Bm[:np_] = Bp @ Ur
    A[np_:] = np.hstack([np.zeros((nk, np_)), k.A]) + k.B[:, 1:2] @ Yx
    Bm[np_:] = k.B[:, 0:1] + k.B[:, 1:2] @ Yr
    # other controller outputs
    rows_x = [Yx, Ux]
    rows_r = [Yr, Ur]
    for j in range(1, k.C.shape[0]):
        rows_x.append(np.hstack([np.zeros((1, np_)), k.C[j:j + 1]]) + k.D[j, 1] * Yx)
        rows_r.append(k.D[j:j + 1, 0:1] + k.D[j, 1] * Yr)
    Cm = np.vstack(rows_x)
    Dm = np.vstack(rows_r)
    states = tuple(f"x_{i + 1}" for i in range(np_)) + k.state_names
    outputs = ("y",) + k.output_names
    return LTISystem(A, Bm, Cm, Dm, None, ("r",), outputs, states)


@dataclass(frozen=True, eq=False)
class RobustnessResult:
    """A controller checked against an actual plant.

    Attributes
    ----------
    stable : bool
        All closed-loop poles on the actual plant in the open left half-plane.
    closed_loop_poles : complex array
    small_gain_holds : bool
        ``|M(jw)| < |1 + 1/(H P_n)|`` on the whole grid (A.16).
    margin : float
        ``min_w (|1 + 1/(H(jw) P_n(jw))| - |M(jw)|)``; positive when (A.16) holds.
    worst_frequency : float
        Frequency (rad/s) of that minimum, refined between grid points.
    m_stable : bool
        Whether ``M(s) = P/P_n - 1`` is stable. The small-gain theorem assumes it; when it
        is not, the pole check is the authoritative answer.
    frequencies, m_magnitude, bound : arrays
        The grid and the two curves of (A.16), for plotting.
    """

    stable: bool
    closed_loop_poles: np.ndarray
    small_gain_holds: bool
    margin: float
    worst_frequency: float
    m_stable: bool
    frequencies: np.ndarray
    m_magnitude: np.ndarray
    bound: np.ndarray

    @property
    def success(self) -> bool:
        """The check holds: stable on the actual plant and (A.16) satisfied."""
        return self.stable and self.small_gain_holds

    @property
    def status(self) -> int:
        """0 holds; 1 stable but (A.16) violated; 2 unstable."""
        return 0 if self.success else (1 if self.stable else 2)

    @property
    def message(self) -> str:
        most = self.closed_loop_poles.real.max()
        parts = [f"closed loop {'stable' if self.stable else 'UNSTABLE'} on the plant "
                 f"(max Re pole {most:.4g})",
                 f"small-gain (A.16) {'holds' if self.small_gain_holds else 'VIOLATED'}: "
                 f"margin {self.margin:.4g} at {self.worst_frequency:.4g} rad/s"]
        if not self.m_stable:
            parts.append("M(s) is unstable, so (A.16) is indicative only")
        return "; ".join(parts)


def _curves(controller, plant, w):
    k = controller.as_lti()
    s = 1j * np.asarray(w, dtype=float)
    G_uy = evaluate_transfer(k.A, k.B[:, 1:2], k.C[0:1], k.D[0:1, 1:2], s)[:, 0, 0]
    H = -G_uy
    nom = controller.nominal_model
    Pn = evaluate_transfer(nom.A, nom.B, nom.C, nom.D, s)[:, 0, 0]
    P = evaluate_transfer(plant.A, plant.B, plant.C, plant.D, s)[:, 0, 0]
    M = P / Pn - 1.0
    bound = np.abs(1.0 + 1.0 / (H * Pn))
    return np.abs(M), bound


def check_robustness(controller, plant: StateSpaceModel, *, w_min: float = 1e-3,
                     w_max: float = 1e4, n_points: int = 4000) -> RobustnessResult:
    """Closed-loop stability on ``plant`` and the small-gain condition (A.14)-(A.16).

    Parameters
    ----------
    controller : UieLqgController
    plant : StateSpaceModel
        The actual plant, continuous time, same units as the nominal model.
    w_min, w_max : float
        Frequency range in rad/s of the log-spaced grid.
    n_points : int
        Grid size; the minimum of the margin is then refined by a bounded scalar search.
    """
    if not (0 < w_min < w_max) or n_points < 10:
        raise DesignError("frequency grid needs 0 < w_min < w_max and n_points >= 10")
    nom = controller.nominal_model
    check_units(nom, plant)
    if plant.n_inputs != 1 or plant.n_outputs != 1:
        raise DesignError("the plant must be SISO like the nominal model", field="B")
    cl = closed_loop(controller, plant)
    poles = np.sort_complex(np.linalg.eigvals(cl.A))
    stable = bool(np.all(poles.real < 0))

    w = np.logspace(np.log10(w_min), np.log10(w_max), n_points)
    m_mag, bound = _curves(controller, plant, w)
    gap = bound - m_mag
    i = int(np.nanargmin(gap))
    lo = np.log10(w[max(i - 1, 0)])
    hi = np.log10(w[min(i + 1, w.size - 1)])
    worst_w, margin = w[i], float(gap[i])
    if hi > lo:
        res = minimize_scalar(lambda lw: float(np.subtract(*_curves(controller, plant, [10 ** lw])[::-1])[0]),
                              bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        if res.success and res.fun < margin:
            worst_w, margin = 10 ** res.x, float(res.fun)
    # M = (P - Pn)/Pn: its poles are the poles of P and the zeros of Pn.
    from ..linalg import transmission_zeros

    zeros_pn = transmission_zeros(nom.A, nom.B, nom.C, nom.D)
    m_poles = np.concatenate([np.linalg.eigvals(plant.A), zeros_pn])
    return RobustnessResult(stable=stable, closed_loop_poles=poles,
                            small_gain_holds=bool(margin > 0), margin=margin,
                            worst_frequency=float(worst_w), m_stable=bool(np.all(m_poles.real < 0)),
                            frequencies=w, m_magnitude=m_mag, bound=bound)
