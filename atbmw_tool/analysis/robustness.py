"""Closed-loop analysis of a UIE-LQG on an actual plant: poles and the small-gain test (A.14)-(A.16)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..models import StateSpaceModel
from ..lti.systems import LTISystem
from ..models import as_model as _as_model
from ..models import check_units as _check_units
from ..lti.connect import servo_loop
from ..lti.freqresp import siso_response
from .margins import refuse_delay
from .small_gain import _poles_zeros, asymptote, small_gain_grid, small_gain_infimum
from ..models import html_repr, short_repr

__all__ = ["closed_loop", "check_robustness", "RobustnessResult", "check_units", "mismatch_poles",
           "CANCEL_TOLERANCE"]

#: A pole of ``M = P/P_n - 1`` and a zero within this distance (relative to ``max(1, |p|)``)
#: cancel: the minimal realization of M keeps neither.
CANCEL_TOLERANCE = 1e-6


def check_units(nominal: StateSpaceModel, plant: StateSpaceModel, *, plant_name: str | None = None,
                nominal_name: str = "the controller's nominal model") -> None:
    """Raise when the plant's input/output units differ from the nominal model's.

    :func:`atbmw_tool.models.check_units` (the one unit check) on two models.
    """
    _check_units(nominal, (plant.input.unit, plant.output.unit), error=DesignError,
                 nominal_name=nominal_name, plant_name=plant_name)


def closed_loop(controller, plant: StateSpaceModel) -> LTISystem:
    """Controller and plant in feedback; input ``r``, outputs ``(y, u, u_c, d_e_hat)``.

    States are ``[x_plant; x_controller]``. ``controller`` is anything with
    ``as_lti()`` returning inputs ``(r, y)`` and ``u`` as output 0.
    """
    k = controller.as_lti()
    if plant.dt is not None:
        raise DesignError("closed_loop needs a continuous-time plant", field="domain")
    A, B, C, D = servo_loop(k, plant)
    states = tuple(f"x_{i + 1}" for i in range(plant.A.shape[0])) + k.state_names
    return LTISystem(A, B[:, 0:1], C, D[:, 0:1], None, ("r",), ("y",) + k.output_names, states)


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
        ``inf_w (|1 + 1/(H(jw) P_n(jw))| - |M(jw)|)`` over ``w`` in ``[0, inf)``; positive
        when (A.16) holds.
    worst_frequency : float
        Where it binds (rad/s): ``0.0`` when the ``w -> 0`` limit binds, ``inf`` for
        ``w -> inf``, else the refined interior minimum.
    m_stable : bool
        Whether ``M(s) = P/P_n - 1`` is stable, judged on its minimal realization (poles
        that plant and model share cancel; see :func:`mismatch_poles`). The small-gain
        theorem assumes it; when it is not, the pole check is the authoritative answer.
    frequencies, m_magnitude, bound : arrays
        The grid and the two curves of (A.16), for plotting.
    binding : {"dc", "interior", "high_frequency", "grid_edge"}
        What gives the margin: the closed-form ``w -> 0`` or ``w -> inf`` limit, an interior
        minimum, or (when a closed-form limit could not be confirmed) the grid's end.
    dc_limit : float
        The gap as ``w -> 0``, in closed form (``nan`` when not determined).
    interior_margin, interior_frequency : float
        The lowest interior local minimum of the gap and its frequency (``nan`` if none),
        the near-touch a figure marks even when a limit binds.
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
    binding: str = "interior"
    dc_limit: float = float("nan")
    interior_margin: float = float("nan")
    interior_frequency: float = float("nan")

    @property
    def success(self) -> bool:
        """The check holds: stable on the actual plant and (A.16) satisfied."""
        return self.stable and self.small_gain_holds

    @property
    def status(self) -> int:
        """0 holds; 1 stable but (A.16) violated; 2 unstable."""
        return 0 if self.success else (1 if self.stable else 2)

    @property
    def where(self) -> str:
        """Where the margin binds, in words: ``"as w -> 0 (closed form)"``, ``"at 16.3 rad/s"``."""
        if self.binding == "dc":
            return "as w -> 0 (closed form)"
        if self.binding == "high_frequency":
            return "as w -> inf (closed form)"
        return f"at {self.worst_frequency:.4g} rad/s"

    @property
    def message(self) -> str:
        most = self.closed_loop_poles.real.max()
        parts = [f"closed loop {'stable' if self.stable else 'UNSTABLE'} on the plant "
                 f"(max Re pole {most:.4g})",
                 f"small-gain (A.16) {'holds' if self.small_gain_holds else 'VIOLATED'}: "
                 f"margin {self.margin:.4g} {self.where}"]
        if not self.m_stable:
            parts.append("M(s) is unstable, so (A.16) is indicative only")
        return "; ".join(parts)

    def _summary(self) -> dict:
        return {"kind": "robustness (A.16)", "stable": str(self.stable),
                "small gain holds": str(self.small_gain_holds),
                "margin": f"{self.margin:.4g} at {self.worst_frequency:.4g} rad/s",
                "M(s) stable": str(self.m_stable)}

    __repr__ = short_repr
    _repr_html_ = html_repr


def _loop_terms(controller, plant):
    """``(H, P_n, P)`` as SISO ``(A, B, C, D)`` tuples, ``H = -G_uy`` the controller's y -> u."""
    k = controller.as_lti()
    H = (k.A, k.B[:, 1:2], -k.C[0:1], -k.D[0:1, 1:2])
    models = (controller.nominal_model, plant)
    return (H,) + tuple((m.A, m.B, m.C, m.D if m.D is not None else np.zeros((1, 1)))
                        for m in models)


def _curves(terms, w):
    """``|M(jw)|`` and ``|1 + 1/(H P_n)|`` on ``w``, from :func:`_loop_terms`."""
    s = 1j * np.asarray(w, dtype=float)
    with np.errstate(all="ignore"):
        H, Pn, P = (siso_response(*t, s) for t in terms)
        M = P / Pn - 1.0
        bound = np.abs(1.0 + 1.0 / (H * Pn))
    return np.abs(M), bound


def _tf(model: StateSpaceModel) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of a SISO model, as :func:`scipy.signal.ss2tf` forms them
    (``den = poly(A)``, ``num = poly(A - B C) + (D - 1) den``) without importing
    scipy.signal (0.5 s); the tests compare the two."""
    A = np.atleast_2d(np.asarray(model.A, dtype=float))
    D = float(np.asarray(model.D).ravel()[0]) if model.D is not None else 0.0
    if A.size == 0:
        return np.array([D]), np.zeros(0)
    B = np.asarray(model.B, dtype=float)[:, :1]
    C = np.atleast_2d(np.asarray(model.C, dtype=float))[:1]
    den = np.poly(A)
    num = np.poly(A - B @ C) + (D - 1.0) * den
    num = np.trim_zeros(np.atleast_1d(num), "f")
    return (num if num.size else np.zeros(1)), np.atleast_1d(den)


def _cancel(poles: np.ndarray, zeros: np.ndarray, tol: float) -> np.ndarray:
    """``poles`` without those matched one to one by a zero within ``tol * max(1, |p|)``."""
    left = list(zeros)
    kept = []
    for p in poles:
        if left:
            d = np.abs(np.asarray(left) - p)
            j = int(np.argmin(d))
            if d[j] <= tol * max(1.0, abs(p)):
                left.pop(j)
                continue
        kept.append(p)
    return np.array(kept, dtype=complex)


def mismatch_poles(nominal: StateSpaceModel, plant: StateSpaceModel, *,
                   tol: float = CANCEL_TOLERANCE) -> np.ndarray:
    """Poles of the minimal realization of ``M(s) = P(s)/P_n(s) - 1``.

    With ``P = n_P/d_P`` and ``P_n = n_N/d_N``, ``M = (n_P d_N - n_N d_P) / (d_P n_N)``; a
    pole shared by plant and model (an integrator in both) is a root of the numerator too
    and cancels, and so does every common factor (:data:`CANCEL_TOLERANCE`).

    Parameters
    ----------
    nominal, plant : StateSpaceModel
        SISO, continuous time.
    tol : float
        Relative distance under which a pole and a zero cancel.

    Returns
    -------
    (k,) complex array

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> nominal = StateSpaceModel(A=[[0.0, 1.0], [0.0, -50.0]], B=[[0.0], [2000.0]], C=[[1.0, 0.0]])
    >>> # the same integrating actuator behind a 1/(0.003 s + 1) lag: M = lag - 1, stable
    >>> plant = StateSpaceModel(A=[[0.0, 1.0, 0.0], [0.0, -50.0, 2000.0], [0.0, 0.0, -1 / 0.003]],
    ...                         B=[[0.0], [0.0], [1 / 0.003]], C=[[1.0, 0.0, 0.0]])
    >>> mismatch_poles(nominal, plant).real.round(2).tolist()
    [-333.33]
    """
    nP, dP = _tf(plant)
    nN, dN = _tf(nominal)
    num = np.polysub(np.polymul(nP, dN), np.polymul(nN, dP))
    den = np.polymul(dP, nN)
    num = np.trim_zeros(num, "f")
    zeros = np.roots(num) if num.size > 1 else np.zeros(0, complex)
    poles = np.roots(den) if den.size > 1 else np.zeros(0, complex)
    return _cancel(poles, zeros, tol)


def check_robustness(controller, plant: StateSpaceModel, *, w_min: float = 1e-3,
                     w_max: float = 1e4, n_points: int = 4000) -> RobustnessResult:
    """Closed-loop stability on ``plant`` and the small-gain condition (A.14)-(A.16).

    The margin is the infimum of the gap over ``w`` in ``[0, inf)``
    (:mod:`atbmw_tool.analysis.small_gain`): the ``w -> 0`` or ``w -> inf`` limit in closed
    form where that binds, else the lowest interior minimum on the grid, refined.

    Parameters
    ----------
    controller : UieLqgController
    plant : StateSpaceModel
        The actual plant, continuous time (a discrete one is refused in one line), same
        units as the nominal model.
    w_min, w_max : float
        Frequency range in rad/s that the log-spaced grid covers at least; it reaches two
        decades beyond every pole and zero of ``H``, ``P_n`` and ``P``
        (:func:`~atbmw_tool.analysis.small_gain.small_gain_grid`).
    n_points : int
        Grid points over ``[w_min, w_max]`` (the extension keeps the density).
    """
    if not (0 < w_min < w_max) or n_points < 10:
        raise DesignError("frequency grid needs 0 < w_min < w_max and n_points >= 10")
    nom = controller.nominal_model
    plant = _as_model(plant, field="plant")
    refuse_delay(plant, "the small-gain test (A.16, on the continuous loop)")
    if plant.dt is not None:
        raise DesignError(f"the small-gain test (A.16) needs a continuous-time plant; this one is "
                          f"discrete (dt = {plant.dt:g} s)", field="dt",
                          hint="give the continuous plant (the sampled loop's margins take the "
                               "discrete one: atbmw check, at.margins)")
    check_units(nom, plant)
    if plant.n_inputs != 1 or plant.n_outputs != 1:
        raise DesignError("the plant must be SISO like the nominal model", field="B")
    cl = closed_loop(controller, plant)
    poles = np.sort_complex(np.linalg.eigvals(cl.A))
    stable = bool(np.all(poles.real < 0))

    terms = _loop_terms(controller, plant)
    characteristic = np.concatenate([np.concatenate(_poles_zeros(*t)) for t in terms])
    w = small_gain_grid(characteristic, w_min=w_min, w_max=w_max, n_points=n_points)
    m_mag, bound = _curves(terms, w)

    def gap_fun(x):
        mm, bb = _curves(terms, x)
        return bb - mm

    with np.errstate(all="ignore"):
        inf = small_gain_infimum(gap_fun, w, bound - m_mag,
                                 tuple(asymptote(*t, at="zero") for t in terms),
                                 tuple(asymptote(*t, at="infinity") for t in terms), characteristic)
    m_poles = mismatch_poles(nom, plant)
    return RobustnessResult(stable=stable, closed_loop_poles=poles,
                            small_gain_holds=bool(inf.margin > 0), margin=inf.margin,
                            worst_frequency=inf.frequency, m_stable=bool(np.all(m_poles.real < 0)),
                            frequencies=w, m_magnitude=m_mag, bound=bound, binding=inf.binding,
                            dc_limit=inf.dc_limit, interior_margin=inf.interior_margin,
                            interior_frequency=inf.interior_frequency)
