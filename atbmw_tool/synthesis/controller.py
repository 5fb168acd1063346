"""The UIE-integrated LQG controller (paper Section III, Appendix A).

Controller equations, with ``e_y = y - C x_hat``:

* ``d_e_hat = C_f x_f + K_d e_y``                       (5)
* ``x_f' = A_f x_f + B_f d_e_hat``                      (6)
* ``x_hat' = A x_hat + B u_c + L e_y``                  (8)
* ``x_w' = r - y``                                      (9)
* ``u_c = -K_x x_hat - K_w x_w + K_r r``                (10)
* ``u = u_c - d_e_hat``                                 (4)

With ``K_d = 0`` this is the plain LQG servo (the filter states are then dropped,
since they would only add an uncontrollable pole at the origin).

Anti-windup (input ``aw = u_s - u``, the saturated minus the computed input; zero unless
the actuator saturates). The observer is fed what reached the plant, ``u_c + aw`` (the
observer approach of Astrom and Rundqwist, 1989; Astrom and Wittenmark, *Computer-Controlled
Systems*), so that ``d_e_hat`` is counted once and neither the observer nor the UIE mistakes
the saturation for a disturbance; the integral state is conditioned on the realizable
reference (Hanus, Kinnaert and Henrotte, Automatica 23(6), 1987)::

    x_hat' = A x_hat + B (u_c + aw) + L e_y
    x_w'   = (r - y) + K_aw aw,      K_aw = 1 / K_r

``r + aw / K_r`` is the reference for which the computed input would have been ``u_s``, so
the integrator integrates the error the actuator can act on. It is back-calculation with the
tracking time constant ``Tt = Ti = K_r / (-K_w)``, the LQI's own gain ratio (the integral
time of the equivalent PI on ``r - y``); both gains are invariant under state coordinates.
When ``K_r K_w >= 0`` (no positive integral time) the integral state gets no back-calculation
(``K_aw = 0``); the observer is fed ``u_c + aw`` always. Without saturation ``aw = 0`` and
nothing changes.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import AtbmwWarning, DesignError, DesignFailure
from ..linalg import as_matrix, is_hurwitz
from ..lti.zeros import controllability, observability, transmission_zeros
from ..models import StateSpaceModel, require_siso_continuous
from ..lti.systems import LTISystem, frozen_array
from ..lti.connect import servo_loop
from ..lti.discretize import zoh
from ..models import _poles_text, html_repr, short_repr
from ..options import check_u_limits
from .config import DesignConfig
from .kalman import kalman_gain
from .lqi import feedforward_gain, lqi_gains
from .uie import LowPassFilter, uie_gain

__all__ = ["UieLqgGains", "DesignChecks", "UieLqgController", "design_uie_lqg",
           "IMAG_AXIS_ZERO_TOL"]

#: Zeros with ``|Re z| <= IMAG_AXIS_ZERO_TOL * max(1, |z|)`` count as on the imaginary axis.
IMAG_AXIS_ZERO_TOL = 1e-9
#: Controllability/observability condition numbers above this draw a warning.
NEAR_SINGULAR_COND = 1e8


@dataclass(frozen=True, eq=False)
class UieLqgGains:
    """Gains of the UIE-integrated LQG for a SISO plant with n states.

    Attributes
    ----------
    K_x : (1, n) array
        State feedback of the LQI law ``u_c = -K_x x_hat - K_w x_w + K_r r``.
    K_w : (1, 1) array
        Feedback of the integrator state ``x_w`` (the integral of ``r - y``).
    K_r : (1, 1) array
        Reference feedforward.
    L : (n, 1) array
        Kalman observer gain (``A - L C``).
    K_d : (1, 1) array
        UIE gain: the estimated input-equivalent disturbance ``d_e_hat`` it makes is
        subtracted from ``u`` (0: plain LQG).
    """

    # metadata: the shape a spec writes each gain in (K_x and L as lists, the rest as numbers)
    K_x: np.ndarray = field(metadata={"spec": "row"})
    K_w: np.ndarray = field(metadata={"spec": "scalar"})
    K_r: np.ndarray = field(metadata={"spec": "scalar"})
    L: np.ndarray = field(metadata={"spec": "column"})
    K_d: np.ndarray = field(metadata={"spec": "scalar"})

    def __post_init__(self):
        K_x = as_matrix("gains.K_x", self.K_x, (1, None))
        n = K_x.shape[1]
        object.__setattr__(self, "K_x", frozen_array(K_x))
        object.__setattr__(self, "K_w", frozen_array(as_matrix("gains.K_w", self.K_w, (1, 1))))
        object.__setattr__(self, "K_r", frozen_array(as_matrix("gains.K_r", self.K_r, (1, 1))))
        object.__setattr__(self, "L", frozen_array(as_matrix("gains.L", self.L, (n, 1))))
        object.__setattr__(self, "K_d", frozen_array(as_matrix("gains.K_d", self.K_d, (1, 1))))

    def as_dict(self) -> dict:
        """Plain floats: ``K_x`` and ``L`` as lists, the scalars as floats."""
        return {"K_x": self.K_x.ravel().tolist(), "K_w": float(self.K_w[0, 0]),
                "K_r": float(self.K_r[0, 0]), "L": self.L.ravel().tolist(),
                "K_d": float(self.K_d[0, 0])}


@dataclass(frozen=True, eq=False)
class DesignChecks:
    """What was verified while designing (each a recorded result; violations raise).

    Attributes
    ----------
    controllability_condition : float
        Condition number of the (balanced) controllability matrix.
    observability_condition : float
        Condition number of the (balanced) observability matrix.
    controllable : bool
        Assumption 1: the model is controllable (always true: the design refuses one
        that is not).
    observable : bool
        Assumption 2: the model is observable (always true, as ``controllable``).
    transmission_zeros : (k,) complex array
        The transmission zeros of the nominal model.
    imaginary_axis_zeros : bool
        Assumption 3 violated: a transmission zero on the imaginary axis (always false:
        the design refuses such a model).
    lqi_poles : complex array
        Eigenvalues of the integral-action state-feedback loop, ``det(D_1) = 0`` in (A.12).
    observer_poles : complex array
        Eigenvalues of ``A - L C``.
    estimator_poles : complex array
        Eigenvalues of ``A - L C - B K_d C`` (``det(D_2) = 0``), required Hurwitz.
    estimator_hurwitz : bool
        Every estimator pole has a negative real part.
    closed_loop_poles : complex array
        Poles of the controller in closed loop with its nominal model (A.12).
    nominal_stable : bool
        Every closed-loop pole has a negative real part.
    riccati_residuals : dict
        Relative residual of each Riccati equation (``lqi``, ``kalman``, ``uie``).
    filter_dcgain : float
        ``G_f(0)`` (condition (a) of Theorem 1 wants it at, and not above, 1).
    """

    # metadata: how a spec writes each field, and the flags it records beside them
    controllability_condition: float = field(
        metadata={"spec": "condition", "flag_before": "controllable"})
    observability_condition: float = field(
        metadata={"spec": "condition", "flag_before": "observable"})
    transmission_zeros: np.ndarray = field(
        metadata={"spec": "complex", "flag_after": "imaginary_axis_zeros"})
    lqi_poles: np.ndarray = field(metadata={"spec": "complex"})
    observer_poles: np.ndarray = field(metadata={"spec": "complex"})
    estimator_poles: np.ndarray = field(
        metadata={"spec": "complex", "flag_after": "estimator_hurwitz"})
    closed_loop_poles: np.ndarray = field(
        metadata={"spec": "complex", "flag_after": "nominal_stable"})
    riccati_residuals: dict = field(default_factory=dict)
    filter_dcgain: float = 1.0

    #: Assumptions 1-3 hold: the design refuses an uncontrollable or unobservable model and
    #: transmission zeros on the imaginary axis.
    controllable, observable, imaginary_axis_zeros = True, True, False

    @property
    def nominal_stable(self) -> bool:
        return bool(np.all(self.closed_loop_poles.real < 0))

    @property
    def estimator_hurwitz(self) -> bool:
        return bool(np.all(self.estimator_poles.real < 0))


@dataclass(frozen=True, eq=False)
class UieLqgController:
    """A UIE-integrated (or, with ``K_d = 0``, plain) LQG servo for a SISO plant.

    Parameters
    ----------
    nominal_model : StateSpaceModel
        The continuous-time model the controller was designed on.
    gains : UieLqgGains
        The gains of the design: the LQI state and integral gains ``K_x``, ``K_w``, the
        reference feedforward ``K_r``, the observer gain ``L`` and the UIE gain ``K_d``.
    filter : LowPassFilter
        The UIE filter ``G_f``.
    config : DesignConfig, optional
        Weights used, if it was designed here.
    checks : DesignChecks, optional
        Assumptions 1-3, estimator and nominal closed-loop poles, Riccati residuals.
    dt : float
        Sample time (s) the controller is meant to run at; 0.001 by default.
    u_limits : (lo, hi), optional
        The actuator's saturation in input units, as the spec records it (``design
        --u-limits``); ``simulate``, ``export``, ``replay`` and ``sweep`` use it unless told
        otherwise. Not used by the design itself.
    anti_windup : bool
        Feed the saturation back (input ``aw``, see the module docstring); True by default.
        False gives the controller as it was before anti-windup, for comparisons.

    Examples
    --------
    >>> import atbmw_tool as at
    >>> ctrl = at.design_uie_lqg(at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [10]], C=[[1, 0]]))
    >>> ctrl.kind, ctrl.as_lti(dt=1e-3).input_names, ctrl.as_lti(dt=1e-3).output_names
    ('uie_lqg', ('r', 'y', 'aw'), ('u', 'u_c', 'd_e_hat'))
    """

    nominal_model: StateSpaceModel
    gains: UieLqgGains
    filter: LowPassFilter
    config: DesignConfig | None = None
    checks: DesignChecks | None = None
    dt: float = 0.001
    u_limits: tuple[float, float] | None = None
    anti_windup: bool = True

    def __post_init__(self):
        if not (isinstance(self.dt, (int, float)) and np.isfinite(self.dt) and self.dt > 0):
            raise DesignError(f"the sample time must be a positive number of seconds, got "
                              f"{self.dt!r}", field="dt")
        n = self.nominal_model.n_states
        if self.gains.K_x.shape[1] != n:
            raise DesignError(f"must have {n} entries for a {n}-state nominal model, "
                              f"got {self.gains.K_x.shape[1]}", field="gains.K_x")
        object.__setattr__(self, "u_limits", check_u_limits(self.u_limits, DesignError))

    @property
    def anti_windup_gain(self) -> float:
        """``K_aw = 1 / K_r`` of the integral state's back-calculation (0 without a positive
        integral time ``K_r / (-K_w)``, or with ``anti_windup=False``).

        Examples
        --------
        >>> import atbmw_tool as at
        >>> ctrl = at.design_uie_lqg(at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [10]],
        ...                                             C=[[1, 0]]))
        >>> bool(ctrl.anti_windup_gain == 1 / ctrl.gains.K_r[0, 0])
        True
        """
        K_r, K_w = float(self.gains.K_r[0, 0]), float(self.gains.K_w[0, 0])
        if not self.anti_windup or not (K_r * K_w < 0):
            return 0.0
        return 1.0 / K_r

    @property
    def kind(self) -> str:
        """``"uie_lqg"``, or ``"lqg"`` when ``K_d = 0``."""
        return "lqg" if not np.any(self.gains.K_d) else "uie_lqg"

    __repr__ = short_repr
    _repr_html_ = html_repr

    def _summary(self) -> dict:
        g, m = self.gains.as_dict(), self.nominal_model
        num = lambda v: "[" + ", ".join(f"{x:.4g}" for x in v) + "]"  # noqa: E731
        d = {"kind": "UIE-LQG controller" if self.kind == "uie_lqg" else "LQG controller",
             "dt": f"{self.dt:g} s",
             "model": (f"'{m.name}' " if m.name else "") + f"{m.n_states} states, "
                      f"{m.input.unit} -> {m.output.unit}",
             "gains": f"K_x {num(g['K_x'])}, K_w {g['K_w']:.4g}, K_r {g['K_r']:.4g}, "
                      f"L {num(g['L'])}" + (f", K_d {g['K_d']:.4g}" if self.kind == "uie_lqg" else "")}
        if self.kind == "uie_lqg":
            d["filter"] = f"tau {self.filter.tau:g} s" if self.filter.tau is not None else \
                f"{self.filter.A_f.shape[0]}-state G_f"
        if self.checks is not None:
            d["closed-loop poles"] = _poles_text(self.checks.closed_loop_poles)
        return d

    def without_uie(self) -> "UieLqgController":
        """The same LQG with the UIE switched off (``K_d = 0``)."""
        return replace(self, gains=replace(self.gains, K_d=np.zeros((1, 1))), checks=None)

    def as_lti(self, dt: float | None = None) -> LTISystem:
        """The controller as one LTI system with inputs ``(r, y, aw)``.

        Outputs are ``(u, u_c, d_e_hat)``; states ``[x_hat; x_w; x_f]`` (no ``x_f``
        when ``K_d = 0``). ``aw = u_s - u`` is the anti-windup input (module docstring);
        with ``anti_windup=False`` the inputs are ``(r, y)`` only.

        Parameters
        ----------
        dt : float, optional
            When given, the controller is discretized block by block, each block exact
            for inputs held over the sample: the observer uses the ZOH model of the plant,
            ``x_hat[k+1] = Ad x_hat + Bd u_c + Gamma L e_y`` (``Ad, Bd`` from
            ``exp([[A, B], [0, 0]] dt)``, ``Gamma = int_0^dt exp(A s) ds``), the integrator
            ``x_w[k+1] = x_w + dt (r - y)``, and the filter its own ZOH with ``d_e_hat``
            held. The observer is then the exact discrete model of the ZOH plant, so a
            loop without mismatch keeps ``e_y = 0`` and ``d_e_hat = 0`` exactly (Fig. 7),
            and the filter's integrator (``A_f + B_f C_f = 0``) stays an exact integrator.
        """
        if dt is None:
            m = self.nominal_model
            f = self.filter
            return self._realization(m.A, m.B, self.gains.L, 0.0, 1.0, f.A_f, f.B_f, None)
        # Kept per sample time: a run asks for it more than once (the loop, its stability
        # check), and the controller is frozen.
        cache = self.__dict__.setdefault("_discrete_lti_at", {})
        dt = float(dt)
        if dt not in cache:
            A, B = self.nominal_model.A, self.nominal_model.B
            Ad, Bd = zoh(A, B, dt)
            _, Gamma = zoh(A, np.eye(A.shape[0]), dt)
            Phi_f, Gf = zoh(self.filter.A_f, self.filter.B_f, dt)
            cache[dt] = self._realization(Ad, Bd, Gamma @ self.gains.L, 1.0, dt, Phi_f, Gf, dt)
        return cache[dt]

    def _realization(self, A, B, L, a_w, b_w, A_f, B_f, dt) -> LTISystem:
        """The controller's blocks, continuous (``dt`` None: derivatives) or sampled (the
        next state): the observer ``A x_hat + B (u_c [+ aw]) + L e_y``, the integrator
        ``a_w x_w + b_w (r - y [+ K_aw aw])`` and the filter ``A_f x_f + B_f d_e_hat``."""
        C, g = self.nominal_model.C, self.gains
        K_x, K_w, K_r, K_d = g.K_x, g.K_w, g.K_r, g.K_d
        n = A.shape[0]
        use_uie = bool(np.any(K_d))
        nf = self.filter.order if use_uie else 0
        C_f = self.filter.C_f
        N = n + 1 + nf
        m = 3 if self.anti_windup else 2
        Ak = np.zeros((N, N))
        Bk = np.zeros((N, m))  # inputs r, y[, aw]
        Ck = np.zeros((3, N))  # outputs u, u_c, d_e_hat
        Dk = np.zeros((3, m))
        ix, iw, iff = slice(0, n), slice(n, n + 1), slice(n + 1, N)
        Ak[ix, ix] = A - B @ K_x - L @ C
        Ak[ix, iw] = -B @ K_w
        Bk[ix, 0:1] = B @ K_r
        Bk[ix, 1:2] = L
        Ak[iw, iw] = a_w
        Bk[iw, 0] = b_w
        Bk[iw, 1] = -b_w
        if self.anti_windup:  # the observer sees u_c + aw; the integrator is conditioned
            Bk[ix, 2] = B[:, 0]
            Bk[iw, 2] = b_w * self.anti_windup_gain
        # u_c
        Ck[1, ix] = -K_x[0]
        Ck[1, iw] = -K_w[0]
        Dk[1, 0] = K_r[0, 0]
        if use_uie:  # d_e_hat = C_f x_f + K_d (y - C x_hat)
            Ak[iff, ix] = -B_f @ K_d @ C
            Ak[iff, iff] = A_f + B_f @ C_f
            Bk[iff, 1:2] = B_f @ K_d
            Ck[2, ix] = -(K_d @ C)[0]
            Ck[2, iff] = C_f[0]
            Dk[2, 1] = K_d[0, 0]
        Ck[0] = Ck[1] - Ck[2]
        Dk[0] = Dk[1] - Dk[2]
        states = tuple(f"x_hat_{i + 1}" for i in range(n)) + ("x_w",) + tuple(
            f"x_f_{i + 1}" for i in range(nf))
        inputs = ("r", "y", "aw")[:m]
        return LTISystem(Ak, Bk, Ck, Dk, dt, inputs, ("u", "u_c", "d_e_hat"), states)

    def to_control(self, dt: float | None = None):
        """The controller as a python-control ``StateSpace``: inputs ``(r, y[, aw])``, outputs
        ``(u, u_c, d_e_hat)``.

        Without ``dt``, the continuous-time controller of the design (what the paper's
        equations state); with ``dt``, the sampled controller that runs,
        [as_lti][atbmw_tool.UieLqgController.as_lti]'s
        block-by-block ZOH at ``dt`` (the spec's ``discretization: zoh``).

        Examples
        --------
        >>> import atbmw_tool as at
        >>> c = at.design_uie_lqg(at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [10]],
        ...                                          C=[[1, 0]]))
        >>> c.to_control().isctime(), c.to_control(1e-3).dt
        (True, 0.001)
        """
        return self.as_lti(dt).to_control()


def design_uie_lqg(model: StateSpaceModel, config: DesignConfig | None = None, *,
                   uie: bool = True) -> UieLqgController:
    """Design the UIE-integrated LQG servo for ``model`` (with ``uie=False``: the plain LQG).

    Steps: integral-action LQR (``K_x``, ``K_w``), feed-forward ``K_r``, steady-state
    Kalman gain ``L``, UIE gain ``K_d`` by the dual LQR (15)-(16), filter ``G_f``.
    Assumptions 1-3 of the paper, the Hurwitz property of ``A - L C - B K_d C``
    and nominal closed-loop stability are verified; a violation raises
    :class:`~atbmw_tool.errors.DesignError`.

    Parameters
    ----------
    model : StateSpaceModel
        Continuous-time, SISO, strictly proper nominal model.
    config : DesignConfig, optional
        Weights; the documented defaults otherwise.
    uie : bool
        Design the UIE (``K_d``); False gives the plain LQG (``K_d = 0``, kind ``lqg``) with
        the same checks but the UIE's: its closed loop has no UIE filter state.

    Returns
    -------
    UieLqgController

    Examples
    --------
    Actuator B of the paper (Table I, Category I) with the weights that regenerate its
    Table II row (``datasets/paper/configs/table_II_B.yaml``):

    >>> import atbmw_tool as at
    >>> model = at.StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    >>> from atbmw_tool.synthesis import KalmanWeights, LqiWeights, UieWeights
    >>> paper_B = at.DesignConfig(lqi=LqiWeights(q=[350, 0, 9e-4]), kalman=KalmanWeights(qn=[5e4, 5e4]),
    ...                           uie=UieWeights(qd=2e8, tau=0.01))
    >>> ctrl = at.design_uie_lqg(model, paper_B)
    >>> g = ctrl.gains.as_dict()
    >>> round(g["K_r"], 2), round(g["K_d"], 1), bool(ctrl.checks.nominal_stable)  # printed: 18.71, 52.12
    (18.71, 52.2, True)
    """
    model = require_siso_continuous(model, "the design", strictly_proper=True)
    config = config or DesignConfig()
    A, B, C = model.A, model.B, model.C
    n = model.n_states
    w = config.resolve(A, B, C)

    ok, c_cond = controllability(A, B)
    if not ok:
        raise DesignError("(A, B) is not controllable (Assumption 1)", field="B",
                          hint=f"controllability matrix condition number {c_cond:.3g}")
    ok, o_cond = observability(A, C)
    if not ok:
        raise DesignError("(C, A) is not observable (Assumption 2)", field="C",
                          hint=f"observability matrix condition number {o_cond:.3g}")
    for what, cond in (("controllable", c_cond), ("observable", o_cond)):
        if cond > NEAR_SINGULAR_COND:
            import warnings

            label = f"the model '{model.name}'" if model.name else "the model"
            warnings.warn(f"{label} is nearly un{what}: condition number {cond:.3g} (above "
                          f"{NEAR_SINGULAR_COND:.0e}); the gains may be large and fragile",
                          AtbmwWarning, stacklevel=2)
    zeros = transmission_zeros(A, B, C, model.D)
    on_axis = zeros[np.abs(zeros.real) <= IMAG_AXIS_ZERO_TOL * np.maximum(1.0, np.abs(zeros))]
    if on_axis.size:
        raise DesignError(
            f"the model has a transmission zero on the imaginary axis at {on_axis[0]:.4g} "
            "(Assumption 3); integral action cannot track through it", field="B")

    K_x, K_w, lqi_sol = lqi_gains(A, B, C, w.Q, w.R)
    K_r = feedforward_gain(A, B, C, K_x)
    L, kal_sol = kalman_gain(A, C, w.Qn, w.Rn, G=w.G)
    # The invariant projection measures the misfit of B K_d to K_v' in the metric P^-1.
    metric = None if w.projection == "pinv" else np.linalg.inv(kal_sol.X)
    K_d, uie_sol = uie_gain(A, B, C, L, w.Qd, w.Rd, W=metric) if uie else (np.zeros((1, 1)), None)

    est = A - L @ C - B @ K_d @ C
    est_poles = np.linalg.eigvals(est)
    if not is_hurwitz(est):
        raise DesignFailure(
            f"A - L C - B K_d C is not Hurwitz (pole at {est_poles[np.argmax(est_poles.real)]:.4g})",
            field="uie.qd", hint="B cannot realise the dual-LQR gain; change uie.qd")

    gains = UieLqgGains(K_x=K_x, K_w=K_w, K_r=K_r, L=L, K_d=K_d)
    ctrl = UieLqgController(nominal_model=model, gains=gains, filter=w.filter, config=config)
    cl_poles = np.linalg.eigvals(servo_loop(ctrl.as_lti(), model)[0])
    if not np.all(cl_poles.real < 0):
        raise DesignFailure("the nominal closed loop is unstable "
                          f"(pole at {cl_poles[np.argmax(cl_poles.real)]:.4g})",
                          field="uie", hint="check the UIE filter (condition (a)) and uie.qd")
    checks = DesignChecks(
        controllability_condition=c_cond,
        observability_condition=o_cond,
        transmission_zeros=zeros,
        lqi_poles=np.sort_complex(lqi_sol.closed_loop_poles),
        observer_poles=np.sort_complex(kal_sol.closed_loop_poles),
        estimator_poles=np.sort_complex(est_poles),
        closed_loop_poles=np.sort_complex(cl_poles),
        riccati_residuals={"lqi": lqi_sol.relative_residual, "kalman": kal_sol.relative_residual,
                           **({"uie": uie_sol.relative_residual} if uie else {})},
        filter_dcgain=w.filter.dcgain(),
    )
    return replace(ctrl, checks=checks)
