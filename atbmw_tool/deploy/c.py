"""C99 code for a sampled controller: ``NAME.h`` and ``NAME.c``.

Interface (``T`` is ``double`` or ``float``; r and y in the nominal model's output unit, u in
its input unit, both stated in the header)::

    typedef struct {...} NAME_state;            the controller's states by name, c[], u, u_c[, d_e_hat]
    void NAME_init(NAME_state *s);              zero state (rest at the nominal operating point)
    void NAME_init_at(NAME_state *s, T y0, T u0);   bumpless start at rest at y0, holding input u0
    void NAME_reset(NAME_state *s, T y, T u);   the same, at run time (take over from y, u)
    T    NAME_hold_input(T y0);                 the nominal model's holding input at y0
    T    NAME_step(NAME_state *s, T r, T y);    one sample: returns the saturated u

``NAME_init_at`` puts the controller at its steady state for ``r = y = y0`` with output
``u0`` (:mod:`atbmw_tool.synthesis.bumpless`): with ``r = y = y0`` held, ``u`` stays ``u0``.
``NAME_DT``, ``NAME_U_MIN``, ``NAME_U_MAX``, ``NAME_N_STATES`` and ``NAME_HAS_UIE`` are
constants. One struct layout serves both precisions (:mod:`.c_body`). The code has no
malloc, no global mutable state (coefficients are literals) and calls no libm function.

Anti-windup: ``aw = us - u`` (zero unless the input saturates) feeds the observer
(``u_c + aw``) and the integral state (``K_aw aw``) of a UIE-LQG/LQG, the integrator of a
PID (``aw / Tt``), exactly as ``atbmw simulate`` runs it.

Realizations:

* double: the state-space matrices ``simulate`` uses (:func:`discrete_controller`), the
  same operations in the same order, so the C output matches ``simulate`` to rounding.
* float: a realization that suits single precision. A UIE-LQG/LQG runs in observer form
  (``e_y = y - C x_hat`` first, then ``d_e_hat``, ``u_c``); every state is updated as
  ``x += increment`` with the increment computed from ``Ad - I = Gamma A`` (a delta form),
  and the sum is compensated (Kahan), so the two integrators (``x_w`` and the filter's
  ``A_f + B_f C_f = 0``) accumulate without drift. A PID uses the same delta form on its
  state-space matrices.

Numerics only: returns text, writes nothing.
"""

from __future__ import annotations

import keyword
import re

import numpy as np

from ..errors import DataError
from ..lti.discretize import zoh
from .c_body import (float_observer_step, has_uie, init_bodies, kahan_helper, lit, matrix_step,
                     struct_fields)
from .realization import DiscreteController

__all__ = ["c_identifier", "check_c_name", "c_sources", "observer_deltas", "C_KEYWORDS",
           "MAX_NAME_LENGTH"]

#: C99 keywords (and a few macros of its headers) that cannot be a NAME.
C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary bool true false NULL".split())
#: C99 guarantees 31 significant characters of an external name; NAME_hold_input must fit.
MAX_NAME_LENGTH = 20

_IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def check_c_name(name: str) -> str:
    """Return ``name`` if it is a usable C identifier prefix, else raise DataError.

    Parameters
    ----------
    name : str

    Returns
    -------
    str

    Examples
    --------
    >>> check_c_name("act_B")
    'act_B'
    """
    if not isinstance(name, str) or not _IDENT.match(name):
        raise DataError(f"invalid name {name!r}: a C identifier starts with a letter and has only "
                        "letters, digits and underscores", field="--name", hint="e.g. --name act_B")
    if name in C_KEYWORDS:
        raise DataError(f"invalid name {name!r}: it is a C keyword", field="--name",
                        hint="choose another name, e.g. ctrl_" + name)
    if len(name) > MAX_NAME_LENGTH:
        raise DataError(f"invalid name {name!r}: longer than {MAX_NAME_LENGTH} characters (C99 "
                        "guarantees 31 significant characters of NAME_hold_input)", field="--name")
    return name


def c_identifier(stem: str) -> str:
    """A C identifier from a file stem: other characters become ``_``, a leading digit gets ``c_``.

    Parameters
    ----------
    stem : str

    Returns
    -------
    str
        At most :data:`MAX_NAME_LENGTH` characters.

    Examples
    --------
    >>> c_identifier("B-uie lqg.v2")
    'B_uie_lqg_v2'
    >>> c_identifier("2024_act")
    'c_2024_act'
    """
    text = re.sub(r"[^A-Za-z0-9_]", "_", stem.encode("ascii", "replace").decode()).strip("_")
    if not text or not text[0].isalpha():
        text = "c_" + text
    if text in C_KEYWORDS or keyword.iskeyword(text):
        text = "c_" + text
    return text[:MAX_NAME_LENGTH].rstrip("_") or "controller"


# ------------------------------------------------------------------ header

def _comment_safe(text: str) -> str:
    text = str(text).encode("ascii", "replace").decode()
    return text.replace("*/", "* /").replace("/*", "/ *").replace("\\", "/")


def _anti_windup(k: DiscreteController) -> str:
    if k.observer is not None:
        if not k.has_aw:
            return "none (built without: u_s is not fed back)"
        return ("observer fed u_c + aw, integral x_w += dt ((r - y) + K_aw aw), aw = u_s - u "
                f"(0 unless saturated), K_aw = 1/K_r = {k.aw_gain:.17g} (conditioning, Hanus 1987)")
    if not k.has_aw:
        return "none"
    return f"back-calculation x_i += dt (K_I (r - y) + aw / Tt), 1/Tt = {k.aw_gain:.17g} 1/s"


def _header_comment(k: DiscreteController, name: str, precision: str, info: dict, what: str) -> str:
    disc = ("exact zero-order hold, block by block as atbmw simulate: the observer uses the ZOH "
            "plant model (x_hat+ = Ad x_hat + Bd (u_c + aw) + Gamma L e_y), the integrator "
            "x_w+ = x_w + dt ((r - y) + K_aw aw), the UIE filter its own ZOH"
            if k.observer is not None else "exact zero-order hold of (r, y, aw) as atbmw simulate")
    real = ("state-space matrices of atbmw simulate, same operation order" if precision == "double"
            else ("observer form, delta updates (Ad - I = Gamma A), compensated (Kahan) sums"
                  if k.observer is not None else "delta form x += (Ad - I) x + Bd w, compensated "
                                                  "(Kahan) sums"))
    u_unit, y_unit = k.units if k.units else ("?", "?")
    lim = ("none" if k.u_limits is None
           else f"[{k.u_limits[0]:.17g}, {k.u_limits[1]:.17g}] {u_unit}")
    hold = (f"{name}_hold_input(y0) = u at rest at y0 on the nominal model" if k.hold is not None
            else f"{name}_hold_input returns 0 (no nominal model recorded)")
    lines = [f"{name}.{what}: {k.kind} controller exported by atbmw {info.get('tool_version', '?')}"
             " -- generated, do not edit.",
             f"spec: {info.get('spec', '?')}",
             f"spec sha256: {info.get('spec_sha256', '?')}",
             f"units: r and y in {y_unit}, u in {u_unit}; sample time dt = {k.dt:.17g} s "
             f"({name}_DT)",
             f"precision: {precision}; u limits: {lim}",
             f"operating point: u0 = {k.u0:.17g}, y0 = {k.y0:.17g} (deviation coordinates)",
             f"anti-windup: {_anti_windup(k)}",
             f"discretization: {disc}",
             f"realization: {real}",
             f"states: {', '.join(k.state_names)}",
             f"command: {info.get('command') or '?'}",
             f"Use: {name}_init_at(&s, y, u) once with the measured position y and the input u that "
             f"holds it ({hold}; {name}_init(&s) starts at the nominal operating point), then "
             f"u = {name}_step(&s, r, y) every {name}_DT seconds; {name}_reset(&s, y, u) takes "
             "over bumplessly at run time."]
    return "/*\n" + "".join(f" * {_comment_safe(line)}\n" for line in lines) + " */\n"


def _header(k: DiscreteController, name: str, precision: str, info: dict) -> str:
    T = precision
    guard = f"{name.upper()}_H"
    big = "DBL_MAX" if T == "double" else "FLT_MAX"
    lo = f"({lit(k.u_limits[0], T)})" if k.u_limits else f"(-{big})"
    hi = f"({lit(k.u_limits[1], T)})" if k.u_limits else f"({big})"
    body = "\n".join(f"    {f}" for f in struct_fields(k, precision))
    u_unit, y_unit = k.units if k.units else ("input units", "output units")
    return (_header_comment(k, name, precision, info, "h")
            + f"#ifndef {guard}\n#define {guard}\n\n"
            + ("#include <float.h>\n\n" if not k.u_limits else "")
            + f"/* Sample time [s]. */\n#define {name}_DT ({lit(k.dt, T)})\n"
            + f"/* Saturation of u [{u_unit}]{'' if k.u_limits else ': none'}. */\n"
            + f"#define {name}_U_MIN {lo}\n#define {name}_U_MAX {hi}\n"
            + f"#define {name}_HAS_U_LIMITS {1 if k.u_limits else 0}\n"
            + f"/* Controller states (entries of c[]); 1 when the state carries d_e_hat. */\n"
            + f"#define {name}_N_STATES {k.n_states}\n#define {name}_HAS_UIE {int(has_uie(k))}\n\n"
            + f"typedef struct {{\n{body}\n}} {name}_state;\n\n"
            + f"/* Zero every state: at rest at the nominal operating point. */\n"
            + f"void {name}_init({name}_state *s);\n"
            + f"/* Bumpless start at rest at y0 [{y_unit}] with the holding input u0 [{u_unit}]: "
              f"with r = y = y0 held, u stays u0. */\n"
            + f"void {name}_init_at({name}_state *s, {T} y0, {T} u0);\n"
            + f"/* The same at run time: take over from the measured y and the applied u. */\n"
            + f"void {name}_reset({name}_state *s, {T} y, {T} u);\n"
            + f"/* The input [{u_unit}] that holds the nominal model at rest at y0 [{y_unit}]. */\n"
            + f"{T} {name}_hold_input({T} y0);\n"
            + f"/* One sample: reference r and measured output y in [{y_unit}], saturated input "
              f"u [{u_unit}] out. */\n"
            + f"{T} {name}_step({name}_state *s, {T} r, {T} y);\n\n"
            + f"#endif /* {guard} */\n")


# ------------------------------------------------------------------ sources

def observer_deltas(k: DiscreteController, controller) -> tuple[np.ndarray, np.ndarray]:
    """``Ad - I`` and ``Phi_f - I + G_f C_f`` of an observer-form controller, without cancellation.

    Parameters
    ----------
    k : DiscreteController
        With ``observer`` set.
    controller : UieLqgController
        The controller ``k`` was made from (its continuous-time matrices).

    Returns
    -------
    AdI : (n, n) array
        ``Gamma A`` with ``Gamma = int_0^dt exp(A s) ds``.
    Mf : (n_f, n_f) array
        ``Gamma_f (A_f + B_f C_f)``: exactly zero for a filter with an integrator.

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.synthesis import design_uie_lqg
    >>> from atbmw_tool.deploy.realization import discrete_controller
    >>> from atbmw_tool.models import StateSpaceModel
    >>> ctrl = design_uie_lqg(StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [10]], C=[[1, 0]]))
    >>> AdI, Mf = observer_deltas(discrete_controller(ctrl), ctrl)
    >>> bool(np.allclose(AdI + np.eye(2), discrete_controller(ctrl).observer.Ad)), Mf.tolist()
    (True, [[0.0]])
    """
    m = controller.nominal_model
    n = m.n_states
    _, Gamma = zoh(m.A, np.eye(n), k.dt)
    AdI = Gamma @ m.A
    nf = k.observer.Phi_f.shape[0]
    if nf:
        f = controller.filter
        _, Gamma_f = zoh(f.A_f, np.eye(nf), k.dt)
        Mf = Gamma_f @ (f.A_f + f.B_f @ f.C_f)
    else:
        Mf = np.zeros((0, 0))
    return AdI, Mf


def c_sources(k: DiscreteController, name: str, precision: str = "double", *,
              info: dict | None = None, controller=None) -> tuple[str, str]:
    """The header and source text of ``k`` as C99.

    Parameters
    ----------
    k : DiscreteController
    name : str
        Prefix of every symbol (checked by :func:`check_c_name`).
    precision : {"double", "float"}
    info : dict, optional
        ``spec``, ``spec_sha256``, ``tool_version`` and ``command`` for the header comment.
    controller : UieLqgController, optional
        Needed for a float observer-form controller (its continuous-time matrices give
        ``Ad - I`` without cancellation).

    Returns
    -------
    header, source : str

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> from atbmw_tool.deploy.realization import discrete_controller
    >>> h, c = c_sources(discrete_controller(PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0)), "pi")
    >>> "double pi_step(pi_state *s, double r, double y);" in h
    True
    """
    check_c_name(name)
    if precision not in ("double", "float"):
        raise DataError(f"unknown precision {precision!r}", field="--precision",
                        hint="double or float")
    info = info or {}
    header = _header(k, name, precision, info)
    lines = [f'#include "{name}.h"', ""]
    if precision == "float" and (k.n_states or k.observer is not None):
        lines += kahan_helper(name)
    lines += init_bodies(k, name, precision) + [""]
    if precision == "float" and k.observer is not None:
        if controller is None:
            raise DataError("the float observer form needs the controller", field="controller")
        lines += float_observer_step(k, name, observer_deltas(k, controller))
    else:
        lines += matrix_step(k, name, precision)
    return header, _header_comment(k, name, precision, info, "c") + "\n".join(lines) + "\n"
