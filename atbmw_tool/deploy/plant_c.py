"""C99 code for an LTI plant sampled by an exact zero-order hold: ``NAME.h`` and ``NAME.c``.

The plant FMU (:mod:`.fmu_c`) is built on it. Interface (double; u in the model's input
unit, y in its output unit, both stated in the header)::

    typedef struct { double x[n]; } NAME_state;      the ZOH states (deviation coordinates)
    void   NAME_init(NAME_state *s);                 at rest at the operating point
    double NAME_output(const NAME_state *s, double u);   y = y0 + C x + D (u - u0)
    void   NAME_update(NAME_state *s, double u);     x <- Ad x + Bd (u - u0), one sample

``Ad, Bd`` are the exact ZOH of ``(A, B)`` at ``dt`` (:func:`~atbmw_tool.lti.discretize.zoh`, one
block matrix exponential), as ``atbmw simulate`` samples a plant; a discrete-time model is
used as it is. Numerics only: returns text, writes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..models import StateSpaceModel
from ..lti.discretize import zoh
from .c import _comment_safe, check_c_name
from .c_body import linear_sum, lit

__all__ = ["DiscretePlant", "discrete_plant", "plant_c_sources"]


@dataclass(frozen=True, eq=False)
class DiscretePlant:
    """A SISO LTI plant sampled at ``dt``: ``x+ = A x + B (u - u0)``, ``y = y0 + C x + D (u - u0)``.

    Attributes
    ----------
    A : (n, n) array
    B : (n,) array
    C : (n,) array
    D : float
    dt : float
        Sample time in s.
    u0, y0 : float
        Operating point.
    units : (input unit, output unit)
    discretization : str
        ``"zoh"`` (sampled here) or ``"discrete"`` (the model was discrete already).
    kind : str
        ``"plant"``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    dt: float
    u0: float
    y0: float
    units: tuple[str, str]
    discretization: str
    kind: str = "plant"

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def feedthrough(self) -> bool:
        """True when y depends on the current u (``D != 0``)."""
        return self.D != 0


def discrete_plant(model: StateSpaceModel, dt: float | None) -> DiscretePlant:
    """The plant sampled at ``dt`` by an exact ZOH (a discrete model keeps its own ``dt``).

    Parameters
    ----------
    model : StateSpaceModel
        SISO, continuous or discrete time.
    dt : float or None
        Sample time in s; required for a continuous model, and equal to a discrete
        model's own when given.

    Returns
    -------
    DiscretePlant

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> p = discrete_plant(StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[2.0]]), 0.1)
    >>> round(float(p.A[0, 0]), 6), round(float(p.B[0]), 6), p.n_states
    (0.904837, 0.095163, 1)
    """
    if not model.is_siso:
        raise DesignError(f"the plant FMU is SISO; this model has {model.B.shape[1]} inputs and "
                          f"{model.C.shape[0]} outputs", field="B")
    if model.dt is not None:
        if dt is not None and abs(dt - model.dt) > 1e-9 * model.dt:
            raise DesignError(f"--dt {dt:g} s differs from the discrete model's dt {model.dt:g} s",
                              field="--dt", hint="omit --dt, or export a continuous-time model")
        Ad, Bd, dt, how = np.array(model.A), np.array(model.B), float(model.dt), "discrete"
    else:
        if dt is None:
            raise DesignError("a continuous-time plant needs the sample time of its FMU",
                              field="--dt", hint="give --dt, e.g. --dt 0.001")
        if not (np.isfinite(dt) and dt > 0):
            raise DesignError(f"must be a positive sample time in s, got {dt}", field="--dt")
        Ad, Bd = zoh(model.A, model.B, float(dt))
        how = "zoh"
    if not (np.all(np.isfinite(Ad)) and np.all(np.isfinite(Bd))):
        raise DesignError(f"the ZOH of the plant at dt = {dt:g} s overflows", field="A")
    return DiscretePlant(A=Ad, B=Bd[:, 0], C=np.array(model.C[0]), D=float(model.D[0, 0]),
                         dt=float(dt), u0=float(model.u0), y0=float(model.y0),
                         units=(model.input.unit, model.output.unit), discretization=how)


def _comment(p: DiscretePlant, name: str, info: dict, what: str) -> str:
    u_unit, y_unit = p.units
    disc = ("exact zero-order hold of (A, B) at dt (one block matrix exponential), as atbmw "
            "simulate samples the plant" if p.discretization == "zoh"
            else "the model is discrete-time: its own matrices")
    lines = [f"{name}.{what}: LTI plant exported by atbmw {info.get('tool_version', '?')} -- "
             "generated, do not edit.",
             f"spec: {info.get('spec', '?')}",
             f"spec sha256: {info.get('spec_sha256', '?')}",
             f"units: u in {u_unit}, y in {y_unit}; sample time dt = {p.dt:.17g} s ({name}_DT)",
             f"operating point: u0 = {p.u0:.17g}, y0 = {p.y0:.17g} (x in deviation coordinates)",
             f"discretization: {disc}",
             f"states: {p.n_states}; direct feedthrough: {'yes (D != 0)' if p.feedthrough else 'no'}",
             f"Use: {name}_init(&s) once, then every {name}_DT seconds y = {name}_output(&s, u) "
             f"and {name}_update(&s, u) with the u held over the sample."]
    return "/*\n" + "".join(f" * {_comment_safe(line)}\n" for line in lines) + " */\n"


def plant_c_sources(p: DiscretePlant, name: str, *, info: dict | None = None) -> tuple[str, str]:
    """The header and source text of the sampled plant ``p`` (double precision).

    Parameters
    ----------
    p : DiscretePlant
    name : str
        Prefix of every symbol (checked by :func:`~.c.check_c_name`).
    info : dict, optional
        ``spec``, ``spec_sha256`` and ``tool_version`` for the header comment.

    Returns
    -------
    header, source : str

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> h, c = plant_c_sources(discrete_plant(StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[2.0]]), 0.1), "lag")
    >>> "double lag_output(const lag_state *s, double u);" in h, "s->x[0] = xn[0];" in c
    (True, True)
    """
    check_c_name(name)
    info = info or {}
    T, n = "double", p.n_states
    u_unit, y_unit = p.units
    guard = f"{name.upper()}_H"
    header = (_comment(p, name, info, "h") + f"#ifndef {guard}\n#define {guard}\n\n"
              + f"/* Sample time [s]. */\n#define {name}_DT ({lit(p.dt, T)})\n"
              + f"#define {name}_N_STATES {n}\n\n"
              + f"typedef struct {{\n    double x[{n}];   /* ZOH states, deviation from the "
                "operating point */\n" + f"}} {name}_state;\n\n"
              + f"/* At rest at the operating point (y = {p.y0:.17g} {y_unit}). */\n"
              + f"void {name}_init({name}_state *s);\n"
              + f"/* The output y [{y_unit}] for the input u [{u_unit}] applied now. */\n"
              + f"double {name}_output(const {name}_state *s, double u);\n"
              + f"/* One sample with u [{u_unit}] held over it. */\n"
              + f"void {name}_update({name}_state *s, double u);\n\n"
              + f"#endif /* {guard} */\n")
    xs = [f"s->x[{j}]" for j in range(n)]
    ud = f"u - {lit(p.u0, T)}" if p.u0 else "u"
    y_terms = linear_sum(list(zip(p.C, xs)), T)
    y_expr = f"({y_terms})" + (f" + {lit(p.D, T)} * ud" if p.D else "") + (
        f" + {lit(p.y0, T)}" if p.y0 else "")
    lines = [f'#include "{name}.h"', "", f"void {name}_init({name}_state *s)", "{"]
    lines += [f"    {x} = 0.0;" for x in xs] + ["}", ""]
    lines += [f"double {name}_output(const {name}_state *s, double u)", "{",
              f"    const double ud = {ud};", "    (void)ud;", f"    return {y_expr};", "}", ""]
    lines += [f"void {name}_update({name}_state *s, double u)", "{",
              f"    const double ud = {ud};", f"    double xn[{n}];"]
    lines += [f"    xn[{j}] = ({linear_sum(list(zip(p.A[j], xs)), T)}) + "
              f"({linear_sum([(p.B[j], 'ud')], T)});" for j in range(n)]
    lines += [f"    {x} = xn[{j}];" for j, x in enumerate(xs)] + ["}"]
    return header, _comment(p, name, info, "c") + "\n".join(lines) + "\n"
