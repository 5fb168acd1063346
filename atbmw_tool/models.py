"""Frozen dataclasses shared by the numerics: models, gains and results.

Arrays held by these objects are made read-only so a frozen object stays frozen.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import DesignError
from .linalg import as_matrix
from .lti.freqresp import evaluation_points, frequency_response
from .lti.systems import LTISystem, frozen_array

__all__ = ["Signal", "StateSpaceModel", "UNITLESS", "as_model", "is_control_system", "check_units"]

#: The unit of a channel whose unit nobody gave (a python-control model without
#: ``input_unit=``/``output_unit=``): SI's symbol for "dimensionless", so it can be saved.
#: The unit checks skip such a channel, and say so once.
UNITLESS = "1"


@dataclass(frozen=True)
class Signal:
    """Name and unit of one input or output channel."""

    name: str
    unit: str


@dataclass(frozen=True, eq=False)
class StateSpaceModel:
    """A linear time-invariant model ``x' = A x + B u``, ``y = C x + D u``.

    Parameters
    ----------
    A : (n, n) array_like
        State matrix, square with at least one state; ``n`` is the number of states.
    B : (n, m) array_like
        Input matrix: how the ``m`` inputs drive the states.
    C : (p, n) array_like
        Output matrix: how the ``p`` outputs read the states.
    D : (p, m) array_like, optional
        Feedthrough matrix from the inputs to the outputs; zeros by default.
    dt : float or None
        ``None`` for continuous time, the sample time in seconds for discrete time.
    name : str, optional
        A label for the model (e.g. the actuator it describes): shown in its repr and
        given to python-control by ``to_control``; none by default.
    input : Signal
        Name and unit of the input (default ``u`` in ``V``).
    output : Signal
        Name and unit of the output (default ``y`` in ``mm``).
    u0 : float
        Input of the operating point of a linearization, in input units: the model maps
        ``u - u0`` to ``y - y0``; 0 (the default) for a model identified around zero.
    y0 : float
        Output of the operating point, in output units: the model's ``y`` is the
        deviation ``y - y0``; 0 by default.
    friction : Friction, optional
        Friction at the input channel (`atbmw_tool.friction`): the simulation runs
        ``x' = A x + B (u - u0 - F(C A x))``; design, margins and checks use the linear
        part ([linear_part][atbmw_tool.StateSpaceModel.linear_part]).
    delay : float
        An exact input dead time in seconds (``>= 0``): the model is ``G(s) e^{-s delay}``.
        The matrices are those of ``G``;
        [frequency_response][atbmw_tool.StateSpaceModel.frequency_response] includes the
        factor ``e^{-j w delay}``, and the sampled loop (margins, checks, simulation)
        realizes the delay exactly at the sample time
        (`atbmw_tool.lti.discretize.delayed_zoh`). Continuous-time models only.

    Examples
    --------
    Actuator B of the paper, Category I (Table I): a pole just right of the origin.

    >>> import atbmw_tool as at
    >>> model = at.StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    >>> model.n_states, model.is_siso, bool(model.poles.real.max() > 0)
    (2, True, True)
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray | None = None
    dt: float | None = None
    name: str | None = None
    input: Signal = field(default_factory=lambda: Signal("u", "V"))
    output: Signal = field(default_factory=lambda: Signal("y", "mm"))
    u0: float = 0.0
    y0: float = 0.0
    friction: "Friction | None" = None
    delay: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.u0) and np.isfinite(self.y0)):
            raise DesignError("operating point must be finite", field="operating_point")
        try:
            delay = float("nan") if isinstance(self.delay, bool) else float(self.delay)
        except (TypeError, ValueError):
            delay = float("nan")
        if not (np.isfinite(delay) and delay >= 0):
            raise DesignError(f"the input delay must be a finite number of seconds >= 0, got "
                              f"{self.delay!r}", field="delay")
        object.__setattr__(self, "delay", delay)
        if self.delay and self.dt is not None:
            raise DesignError("an input delay needs a continuous-time model", field="delay",
                              hint="give the delay as delay states of the discrete model")
        A = as_matrix("A", self.A)
        n = A.shape[0]
        if A.shape != (n, n):
            raise DesignError(f"A must be square, got {A.shape}", field="A")
        if n == 0:
            raise DesignError("A must have at least one state", field="A")
        B = as_matrix("B", self.B, (n, None))
        C = as_matrix("C", self.C, (None, n))
        D = (np.zeros((C.shape[0], B.shape[1])) if self.D is None
             else as_matrix("D", self.D, (C.shape[0], B.shape[1])))
        if self.dt is not None and not (np.isfinite(self.dt) and self.dt > 0):
            raise DesignError(f"dt must be a positive number of seconds, got {self.dt}", field="dt")
        for key, val in (("A", A), ("B", B), ("C", C), ("D", D)):
            object.__setattr__(self, key, frozen_array(val))
        if self.friction is not None:
            _check_friction(self)

    @property
    def linear_part(self) -> "StateSpaceModel":
        """The model without its friction (itself when it has none)."""
        return self if self.friction is None else self.replace(friction=None)

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C.shape[0]

    @property
    def is_siso(self) -> bool:
        return self.n_inputs == 1 and self.n_outputs == 1

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of A, sorted."""
        return np.sort_complex(np.linalg.eigvals(self.A))

    def frequency_response(self, w: np.ndarray) -> np.ndarray:
        """Complex response at angular frequencies ``w`` (rad/s), shape ``(len(w), p, m)``.

        Continuous models are evaluated at ``s = jw``; discrete ones at ``z = exp(jw dt)``.
        An input delay multiplies the response by ``exp(-jw delay)``.
        """
        G = frequency_response(self.A, self.B, self.C, self.D, evaluation_points(w, self.dt))
        if self.delay:
            G = G * np.exp(-1j * np.asarray(w, dtype=float) * self.delay)[..., None, None]
        return G

    def dcgain(self) -> np.ndarray:
        """Static gain ``C (-A)^-1 B + D`` (or its discrete analogue), ``(p, m)``."""
        s0 = np.array([1.0 if self.dt else 0.0])
        return frequency_response(self.A, self.B, self.C, self.D, s0)[0].real

    def to_control(self):
        """The model as a python-control ``StateSpace`` (refused with a delay: python-control
        has no exact dead time)."""
        if self.delay:
            raise DesignError(f"python-control has no exact delay; this model has an input delay "
                              f"of {self.delay:g} s", field="delay",
                              hint="use atbmw_tool.lti.discretize.delayed_zoh, the sampled model")
        import control

        return control.ss(self.A, self.B, self.C, self.D, self.dt if self.dt else 0,
                          inputs=[self.input.name], outputs=[self.output.name],
                          name=self.name or None)

    def replace(self, **changes) -> "StateSpaceModel":
        from dataclasses import replace

        return replace(self, **changes)

    def __repr__(self) -> str:
        return short_repr(self)

    def _repr_html_(self) -> str:
        return html_repr(self)


def _check_friction(model: StateSpaceModel) -> None:
    from .friction import Friction

    if not isinstance(model.friction, Friction):
        raise DesignError(f"friction must be a Friction, got {type(model.friction).__name__}",
                          field="friction")
    if model.dt is not None or not model.is_siso or model.n_states < 2 or np.any(model.D):
        raise DesignError("friction needs a continuous-time SISO model with D = 0 and at least two "
                          "states (it acts on the velocity v = C A x)", field="friction")


def require_siso_continuous(model, what: str, *, error=DesignError, strictly_proper: bool = False,
                            field: str | None = None) -> StateSpaceModel:
    """Check ``model`` is a continuous-time SISO :class:`StateSpaceModel` for ``what``.

    ``what`` completes the messages ("the design", "tuning", "loop margins"); ``error`` is
    the exception class to raise. A python-control ``StateSpace`` or ``TransferFunction`` is
    converted (:func:`as_model`, unitless) and returned; a model with friction is returned
    as its linear part (what a design, a tuning and the margins are made from).
    """
    try:
        model = as_model(model, field=field)
    except DesignError as exc:
        raise error(exc.message, field=exc.field, hint=exc.hint) from None
    if not isinstance(model, StateSpaceModel):
        raise error(f"{what} needs a state-space model, got {type(model).__name__}", field=field)
    if model.dt is not None:
        raise error(f"{what} needs a continuous-time model (domain: continuous)", field="domain",
                    hint="convert the model with d2c first")
    if not model.is_siso:
        raise error(f"{what} supports single-input single-output models; this one has "
                    f"{model.n_inputs} inputs and {model.n_outputs} outputs", field="B")
    if strictly_proper and np.any(model.D):
        raise error(f"{what} needs a strictly proper model (D = 0)", field="D")
    return model.linear_part  # design and margins see a friction plant's linear part


# ------------------------------------------------------------------ python-control interop

def is_control_system(obj) -> bool:
    """True for a python-control ``StateSpace`` or ``TransferFunction``, told by its attributes.

    python-control is never imported here (the CLI's import budget): a ``StateSpace`` has
    ``A, B, C, D`` and ``dt``; a ``TransferFunction`` has ``num``, ``den`` and ``dt``.

    Parameters
    ----------
    obj : object

    Returns
    -------
    bool

    Examples
    --------
    >>> is_control_system(StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]]))
    False
    """
    if isinstance(obj, StateSpaceModel) or not hasattr(obj, "dt"):
        return False
    return all(hasattr(obj, a) for a in ("A", "B", "C", "D")) or all(
        hasattr(obj, a) for a in ("num", "den"))


def _label(labels, default: str) -> str:
    """A python-control signal label as a channel name (its ``u[0]``-style defaults: ``u``)."""
    import re

    name = str(labels[0]) if labels else default
    return default if re.fullmatch(r"[uy]\[\d+\]", name) or not name.strip() else name[:100]


def _trimmed(coeffs, what: str) -> np.ndarray:
    c = np.atleast_1d(np.asarray(coeffs, dtype=float)).ravel()
    nz = np.flatnonzero(c)
    if not nz.size:
        raise DesignError(f"the transfer function's {what} is zero", field=what)
    return c[nz[0]:]


def _tf_matrices(num, den):
    """Controllable canonical form of ``num/den`` (the form of ``scipy.signal.tf2ss``)."""
    b, a = _trimmed(num, "numerator"), _trimmed(den, "denominator")
    n = a.size - 1
    if b.size - 1 > n:
        raise DesignError(f"the transfer function is improper (numerator degree {b.size - 1} > "
                          f"denominator degree {n})", field="num")
    if n == 0:
        raise DesignError("the transfer function is a static gain (no state)", field="den")
    b, a = np.concatenate([np.zeros(n + 1 - b.size), b]) / a[0], a / a[0]
    A = np.zeros((n, n))
    A[0] = -a[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = (b[1:] - b[0] * a[1:]).reshape(1, n)
    return A, B, C, np.array([[b[0]]])


def _control_dt(obj) -> float | None:
    dt = obj.dt
    if dt is None or (not isinstance(dt, bool) and dt == 0):
        return None
    if dt is True:
        raise DesignError("the python-control model is discrete with an unspecified sample time "
                          "(dt=True)", field="dt", hint="give it a sample time in seconds")
    return float(dt)


def _siso(obj, field: str) -> tuple:
    num, den = obj.num, obj.den
    if len(num) != 1 or len(num[0]) != 1:
        raise DesignError(f"the transfer function has {len(num)} outputs and {len(num[0])} inputs; "
                          "atbmw models are single-input single-output", field=field)
    return num[0][0], den[0][0]


def as_model(obj, *, input_unit: str | None = None, output_unit: str | None = None,
             field: str | None = None):
    """A :class:`StateSpaceModel` from itself or from a python-control system (duck typed).

    A python-control ``StateSpace`` keeps its matrices, ``dt`` (0 is continuous time) and
    signal names; a SISO ``TransferFunction`` becomes its controllable canonical form. Its
    units are ``input_unit`` and ``output_unit``, or :data:`UNITLESS` (the unit checks then
    skip it, with one warning). Anything else is returned unchanged, for the caller to judge
    (a nonlinear plant, or a wrong type its own check names).

    Parameters
    ----------
    obj : StateSpaceModel, control.StateSpace, control.TransferFunction or other
    input_unit, output_unit : str, optional
        Units of a python-control model's input and output (e.g. ``"V"``, ``"mm"``). For a
        StateSpaceModel they must be the units it records (it is never relabelled).
    field : str, optional
        Field name for errors (e.g. ``"plant"``).

    Returns
    -------
    StateSpaceModel or obj

    Examples
    --------
    >>> import control
    >>> m = as_model(control.tf([11.36], [1, 14.75, 0]), input_unit="V", output_unit="mm")
    >>> m.n_states, m.input.unit, m.output.unit, float(m.dcgain()[0, 0]) > 1e3
    (2, 'V', 'mm', True)
    >>> as_model(control.ss([[-2.0]], [[2.0]], [[1.0]], 0)).output.unit
    '1'
    """
    for what, given in (("input_unit", input_unit), ("output_unit", output_unit)):
        if given is not None and (not isinstance(given, str) or not given.strip() or len(given) > 40):
            raise DesignError(f"{what} must be a unit such as 'V' or 'mm', got {given!r}", field=what)
    if isinstance(obj, StateSpaceModel):
        for what, given, have in (("input", input_unit, obj.input.unit),
                                  ("output", output_unit, obj.output.unit)):
            if given is not None and given != have:
                raise DesignError(f"{what}_unit={given!r}, but the model records {what} unit "
                                  f"'{have}'", field=f"{what}.unit",
                                  hint="convert the model; units are never relabelled")
        return obj
    if not is_control_system(obj):
        return obj
    if all(hasattr(obj, a) for a in ("A", "B", "C", "D")):
        A, B, C, D = (np.asarray(getattr(obj, k), dtype=float) for k in ("A", "B", "C", "D"))
    else:
        A, B, C, D = _tf_matrices(*_siso(obj, field or "model"))
    name = getattr(obj, "name", None)
    name = None if not isinstance(name, str) or name.startswith("sys[") else name[:100]
    return StateSpaceModel(A=A, B=B, C=C, D=D, dt=_control_dt(obj), name=name,
                           input=Signal(_label(getattr(obj, "input_labels", None), "u"),
                                        input_unit or UNITLESS),
                           output=Signal(_label(getattr(obj, "output_labels", None), "y"),
                                         output_unit or UNITLESS))


def check_units(nominal, plant_units: tuple[str, str], *, error=DesignError, nominal_name: str =
                "the controller's nominal model", plant_name: str | None = None,
                controller_name: str | None = None, source: str | None = None) -> None:
    """The one unit check: a plant's (input, output) units against a nominal model's.

    A mismatch raises ``error`` naming the file to convert; a unitless side (:data:`UNITLESS`)
    is not checked, and one warning says so.

    Parameters
    ----------
    nominal : StateSpaceModel or spec, or None
        Anything with ``input.unit`` and ``output.unit``; None checks nothing.
    plant_units : (str, str)
        The plant's input and output units.
    error : exception class
    nominal_name : str
        What the nominal model is, for the message ("the model MODEL.yaml", ...).
    plant_name : str, optional
        The plant's file, named in the hint as the one to convert.
    controller_name : str, optional
        The controller's file, named in the hint as the one to redesign otherwise.
    source : str, optional
        File the error is attributed to.

    Examples
    --------
    >>> m = StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])
    >>> check_units(m, ("V", "mm")) is None
    True
    >>> check_units(m, ("V", "m"))
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.DesignError: output.unit: plant output unit 'm' differs from 'mm', the output unit of the controller's nominal model (convert the plant model to mm, or design the controller from a model in m)
    """
    if nominal is None:
        return
    ours = (nominal.input.unit, nominal.output.unit)
    if UNITLESS in ours or UNITLESS in tuple(plant_units):
        import warnings

        from .errors import AtbmwWarning, user_stacklevel

        side = nominal_name if UNITLESS in ours else (plant_name or "the plant")
        warnings.warn(f"units not checked: {side} is unitless (a python-control model given "
                      "without input_unit= and output_unit=)", AtbmwWarning,
                      stacklevel=user_stacklevel())
        return
    for what, a, b in zip(("input", "output"), ours, plant_units):
        if a != b:
            target = plant_name or "the plant model"
            redo = f"redesign {controller_name}" if controller_name else "design the controller"
            raise error(f"plant {what} unit '{b}' differs from '{a}', the {what} unit of "
                        f"{nominal_name}", source=source, field=f"{what}.unit",
                        hint=f"convert {target} to {a}, or {redo} from a model in {b}")


# ------------------------------------------------------------------ short representations

def _fmt_num(x) -> str:
    x = complex(x)
    if abs(x.imag) <= 1e-12 * max(1.0, abs(x.real)):
        return f"{x.real:.4g}"
    return f"{x.real:.4g}{x.imag:+.4g}j"


def _poles_text(poles, limit: int = 6) -> str:
    p = [_fmt_num(z) for z in np.atleast_1d(poles)]
    return "[" + ", ".join(p[:limit]) + (", ..." if len(p) > limit else "") + "]"


def _unit_text(unit: str) -> str:
    return "unitless" if unit == UNITLESS else unit


def summary_fields(obj) -> dict:
    """The short description of a model, controller or result: ``{label: text}``.

    Objects describe themselves through a ``_summary()`` method; a model is described here.
    """
    if isinstance(obj, StateSpaceModel):
        d = {"kind": "state-space model" + (f" '{obj.name}'" if obj.name else ""),
             "dt": "continuous" if obj.dt is None else f"{obj.dt:g} s",
             "states": str(obj.n_states),
             "input": f"{obj.input.name} [{_unit_text(obj.input.unit)}]",
             "output": f"{obj.output.name} [{_unit_text(obj.output.unit)}]"}
        if np.isfinite(obj.A).all():
            d["poles"] = _poles_text(np.linalg.eigvals(obj.A))
        if obj.u0 or obj.y0:
            d["operating point"] = f"u0 = {obj.u0:g}, y0 = {obj.y0:g}"
        if obj.friction is not None:
            d["friction"] = obj.friction.describe(obj.input.unit, obj.output.unit)
        if obj.delay:
            d["delay"] = f"{obj.delay:g} s"
        return d
    return dict(obj._summary())


def short_repr(obj) -> str:
    """One line: ``<kind: key value, ...>`` (kind, dt, gains, poles, limits)."""
    d = summary_fields(obj)
    kind = d.pop("kind")
    return f"<{kind}: " + ", ".join(f"{k} {v}" for k, v in d.items()) + ">"


def html_repr(obj) -> str:
    """The same fields as a small HTML table (Jupyter's ``_repr_html_``)."""
    from html import escape

    d = summary_fields(obj)
    kind = d.pop("kind")
    rows = "".join(f"<tr><th style='text-align:left'>{escape(k)}</th><td>{escape(v)}</td></tr>"
                   for k, v in d.items())
    return f"<table><caption style='text-align:left'><b>{escape(kind)}</b></caption>{rows}</table>"
