"""C99 code for a sampled controller: ``NAME.h`` and ``NAME.c``.

Interface (``T`` is ``double`` or ``float``)::

    typedef struct {...} NAME_state;      every controller state, then u, u_c, d_e_hat
    void NAME_init(NAME_state *s);        zero state
    T    NAME_step(NAME_state *s, T r, T y);   one sample: returns the saturated u

``NAME_DT``, ``NAME_U_MIN`` and ``NAME_U_MAX`` are constants. The code has no malloc, no
global mutable state (coefficients are literals) and calls no libm function.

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
from ..models import zoh
from .realization import DiscreteController

__all__ = ["c_identifier", "check_c_name", "c_sources", "observer_deltas", "C_KEYWORDS",
           "MAX_NAME_LENGTH"]

#: C99 keywords (and a few macros of its headers) that cannot be a NAME.
C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary bool true false NULL".split())
#: C99 guarantees 31 significant characters of an external name; NAME_init must fit.
MAX_NAME_LENGTH = 26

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
                        "guarantees 31 significant characters of NAME_init)", field="--name")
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


# ------------------------------------------------------------------ literals and sums

def _lit(value: float, precision: str) -> str:
    """A C literal that round-trips: ``%.17g`` (double) or ``%.9g`` with ``f`` (float)."""
    v = float(value)
    if precision == "float":
        v = float(np.float32(v))
        text = f"{v:.9g}"
    else:
        text = f"{v:.17g}"
    if not any(ch in text for ch in ".en"):
        text += ".0"
    return text + ("f" if precision == "float" else "")


def _sum(terms: list[tuple[float, str]], precision: str) -> str:
    """``c1*v1 + c2*v2 + ...`` left to right, exact zeros dropped; ``0.0`` if nothing is left."""
    parts = []
    for coef, var in terms:
        if coef == 0:
            continue
        lit = _lit(abs(coef), precision)
        if not parts:
            parts.append(f"{'-' if coef < 0 else ''}{lit} * {var}")
        else:
            parts.append(f"{'-' if coef < 0 else '+'} {lit} * {var}")
    return " ".join(parts) if parts else _lit(0.0, precision)


def _comment_safe(text: str) -> str:
    text = str(text).encode("ascii", "replace").decode()
    return text.replace("*/", "* /").replace("/*", "/ *").replace("\\", "/")


# ------------------------------------------------------------------ header

def _header_comment(k: DiscreteController, name: str, precision: str, info: dict, what: str) -> str:
    disc = ("exact zero-order hold, block by block as atbmw simulate: the observer uses the ZOH "
            "plant model (x_hat+ = Ad x_hat + Bd u_c + Gamma L e_y), the integrator "
            "x_w+ = x_w + dt (r - y), the UIE filter its own ZOH"
            if k.observer is not None else "exact zero-order hold of (r, y, aw) as atbmw simulate")
    real = ("state-space matrices of atbmw simulate, same operation order" if precision == "double"
            else ("observer form, delta updates (Ad - I = Gamma A), compensated (Kahan) sums"
                  if k.observer is not None else "delta form x += (Ad - I) x + Bd w, compensated "
                                                  "(Kahan) sums"))
    lim = ("none" if k.u_limits is None else f"[{k.u_limits[0]:.17g}, {k.u_limits[1]:.17g}]")
    lines = [f"{name}.{what}: {k.kind} controller exported by atbmw {info.get('tool_version', '?')}"
             " -- generated, do not edit.",
             f"spec: {info.get('spec', '?')}",
             f"spec sha256: {info.get('spec_sha256', '?')}",
             f"dt = {k.dt:.17g} s; precision: {precision}; u limits: {lim}",
             f"operating point: u0 = {k.u0:.17g}, y0 = {k.y0:.17g} (deviation coordinates)",
             f"discretization: {disc}",
             f"realization: {real}",
             f"states: {', '.join(k.state_names)}",
             f"command: {info.get('command') or '?'}",
             f"Use: {name}_init(&s) once, then u = {name}_step(&s, r, y) every {name}_DT seconds."]
    return "/*\n" + "".join(f" * {_comment_safe(line)}\n" for line in lines) + " */\n"


def _struct_fields(k: DiscreteController, precision: str) -> list[str]:
    T = precision
    if precision == "float" and k.observer is not None:
        n, nf = k.observer.Ad.shape[0], k.observer.Phi_f.shape[0]
        fields = [f"{T} x_hat[{n}];   /* observer states */", f"{T} x_w;   /* integral of r - y */"]
        fields += [f"{T} x_f[{nf}];   /* UIE filter states */"] if nf else []
        fields += [f"{T} c_hat[{n}];   /* compensation terms of the sums */", f"{T} c_w;"]
        fields += [f"{T} c_f[{nf}];"] if nf else []
    elif k.n_states == 0:  # a P controller: no state
        fields = []
    else:
        fields = [f"{T} x[{k.n_states}];   /* {', '.join(k.state_names)} */"]
        if precision == "float":
            fields.append(f"{T} c[{k.n_states}];   /* compensation terms of the sums */")
    return fields + [f"{T} u;   /* applied input after saturation (last step) */",
                     f"{T} u_c;   /* LQG effort (PID: output before saturation) */",
                     f"{T} d_e_hat;   /* UIE estimate of the equivalent input disturbance */"]


def _zero_fields(k: DiscreteController, precision: str) -> list[str]:
    zero = _lit(0.0, precision)
    names = []
    if precision == "float" and k.observer is not None:
        n, nf = k.observer.Ad.shape[0], k.observer.Phi_f.shape[0]
        names += [f"x_hat[{j}]" for j in range(n)] + [f"c_hat[{j}]" for j in range(n)]
        names += ["x_w", "c_w"] + [f"x_f[{j}]" for j in range(nf)] + [f"c_f[{j}]" for j in range(nf)]
    else:
        names += [f"x[{j}]" for j in range(k.n_states)]
        if precision == "float":
            names += [f"c[{j}]" for j in range(k.n_states)]
    return [f"    s->{v} = {zero};" for v in names + ["u", "u_c", "d_e_hat"]]


def _header(k: DiscreteController, name: str, precision: str, info: dict) -> str:
    T = precision
    guard = f"{name.upper()}_H"
    big = "DBL_MAX" if T == "double" else "FLT_MAX"
    lo = f"({_lit(k.u_limits[0], T)})" if k.u_limits else f"(-{big})"
    hi = f"({_lit(k.u_limits[1], T)})" if k.u_limits else f"({big})"
    body = "\n".join(f"    {f}" for f in _struct_fields(k, precision))
    return (_header_comment(k, name, precision, info, "h")
            + f"#ifndef {guard}\n#define {guard}\n\n"
            + ("#include <float.h>\n\n" if not k.u_limits else "")
            + f"/* Sample time [s]. */\n#define {name}_DT ({_lit(k.dt, T)})\n"
            + f"/* Saturation of u (input units){'' if k.u_limits else ': none'}. */\n"
            + f"#define {name}_U_MIN {lo}\n#define {name}_U_MAX {hi}\n"
            + f"#define {name}_HAS_U_LIMITS {1 if k.u_limits else 0}\n\n"
            + f"typedef struct {{\n{body}\n}} {name}_state;\n\n"
            + f"/* Zero every state; call once before the first {name}_step. */\n"
            + f"void {name}_init({name}_state *s);\n"
            + f"/* One sample: reference r and measured output y in, saturated input u out. */\n"
            + f"{T} {name}_step({name}_state *s, {T} r, {T} y);\n\n"
            + f"#endif /* {guard} */\n")


# ------------------------------------------------------------------ step bodies

def _clamp(name: str, T: str) -> list[str]:
    return [f"    us = u < {name}_U_MIN ? {name}_U_MIN : (u > {name}_U_MAX ? {name}_U_MAX : u);"]


def _offsets(k: DiscreteController, T: str) -> list[str]:
    if k.y0:
        return [f"    const {T} rd = r - {_lit(k.y0, T)};", f"    const {T} yd = y - {_lit(k.y0, T)};"]
    return [f"    const {T} rd = r;", f"    const {T} yd = y;"]


def _plus_u0(k, T):
    return f" + {_lit(k.u0, T)}" if k.u0 else ""


def _double_step(k: DiscreteController, name: str) -> list[str]:
    T, n = "double", k.n_states
    xs = [f"s->x[{j}]" for j in range(n)]
    lines = [f"{T} {name}_step({name}_state *s, {T} r, {T} y)", "{"] + _offsets(k, T)
    lines += [f"    {T} o[3], u, us, aw{f', xn[{n}]' if n else ''};"] + (["    int i;"] if n else [])
    for i in range(3):  # o = (C x + D_r rd) + D_y yd, as simulate
        expr = _sum(list(zip(k.C[i], xs)), T)
        extra = _sum([(k.D[i, 0], "rd")], T), _sum([(k.D[i, 1], "yd")], T)
        tail = "".join(f" + ({e})" for e, c in zip(extra, k.D[i, :2]) if c != 0)
        lines.append(f"    o[{i}] = ({expr}){tail};")
    lines += [f"    u = o[0]{_plus_u0(k, T)};"] + _clamp(name, T) + ["    aw = us - u;"]
    if not k.has_aw:
        lines.append("    (void)aw;")
    for j in range(n):
        expr = _sum(list(zip(k.A[j], xs)), T)
        tail = "".join(f" + ({_sum([(c, v)], T)})" for c, v in zip(k.B[j], ("rd", "yd", "aw"))
                       if c != 0)
        lines.append(f"    xn[{j}] = ({expr}){tail};")
    if n:
        lines += [f"    for (i = 0; i < {n}; ++i) {{", "        s->x[i] = xn[i];", "    }"]
    lines += ["    s->u = us;", f"    s->u_c = o[1]{_plus_u0(k, T)};", "    s->d_e_hat = o[2];",
              "    return us;", "}"]
    return lines


def _acc(name: str) -> list[str]:
    return ["/* Compensated (Kahan) update x += inc: keeps the low-order bits a float sum loses. */",
            f"static void {name}_acc(float *x, float *c, float inc)", "{",
            "    const float y = inc - *c;", "    const float t = *x + y;",
            "    *c = (t - *x) - y;", "    *x = t;", "}", ""]


def _float_generic_step(k: DiscreteController, name: str) -> list[str]:
    T, n = "float", k.n_states
    xs = [f"s->x[{j}]" for j in range(n)]
    delta = k.A - np.eye(n)
    lines = [f"{T} {name}_step({name}_state *s, {T} r, {T} y)", "{"] + _offsets(k, T)
    lines += [f"    {T} o[3], u, us, aw{f', inc[{n}]' if n else ''};"] + (["    int i;"] if n else [])
    for i in range(3):
        terms = list(zip(k.C[i], xs)) + [(k.D[i, 0], "rd"), (k.D[i, 1], "yd")]
        lines.append(f"    o[{i}] = {_sum(terms, T)};")
    lines += [f"    u = o[0]{_plus_u0(k, T)};"] + _clamp(name, T) + ["    aw = us - u;"]
    if not k.has_aw:
        lines.append("    (void)aw;")
    for j in range(n):
        terms = list(zip(delta[j], xs)) + list(zip(k.B[j], ("rd", "yd", "aw")))
        lines.append(f"    inc[{j}] = {_sum(terms, T)};")
    if n:
        lines += [f"    for (i = 0; i < {n}; ++i) {{",
                  f"        {name}_acc(&s->x[i], &s->c[i], inc[i]);", "    }"]
    lines += ["    s->u = us;", f"    s->u_c = o[1]{_plus_u0(k, T)};", "    s->d_e_hat = o[2];",
              "    return us;", "}"]
    return lines


def _float_observer_step(k: DiscreteController, name: str, deltas) -> list[str]:
    T, ob = "float", k.observer
    n, nf = ob.Ad.shape[0], ob.Phi_f.shape[0]
    AdI, Mf = deltas
    xh = [f"s->x_hat[{j}]" for j in range(n)]
    xf = [f"s->x_f[{j}]" for j in range(nf)]
    lines = [f"{T} {name}_step({name}_state *s, {T} r, {T} y)", "{"] + _offsets(k, T)
    lines += [f"    {T} e_y, d_e_hat, u_c, u, us;", f"    {T} inc_hat[{n}];", "    int i;"]
    if nf:
        lines.append(f"    {T} inc_f[{nf}];")
    lines.append(f"    e_y = yd - ({_sum(list(zip(ob.C, xh)), T)});")
    if nf:
        lines.append(f"    d_e_hat = {_sum(list(zip(ob.C_f, xf)) + [(ob.K_d, 'e_y')], T)};")
    else:
        lines.append(f"    d_e_hat = {_lit(0.0, T)};")
    uc_terms = [(ob.K_r, "rd")] + [(-v, x) for v, x in zip(ob.K_x, xh)] + [(-ob.K_w, "s->x_w")]
    lines += [f"    u_c = {_sum(uc_terms, T)};", f"    u = (u_c - d_e_hat){_plus_u0(k, T)};"]
    lines += _clamp(name, T)
    for j in range(n):
        terms = list(zip(AdI[j], xh)) + [(ob.Bd[j], "u_c"), (ob.Ld[j], "e_y")]
        lines.append(f"    inc_hat[{j}] = {_sum(terms, T)};")
    for j in range(nf):
        terms = list(zip(Mf[j], xf)) + [(ob.G_f[j] * ob.K_d, "e_y")]
        lines.append(f"    inc_f[{j}] = {_sum(terms, T)};")
    lines += [f"    for (i = 0; i < {n}; ++i) {{",
              f"        {name}_acc(&s->x_hat[i], &s->c_hat[i], inc_hat[i]);", "    }",
              f"    {name}_acc(&s->x_w, &s->c_w, {_lit(k.dt, T)} * (r - y));"]
    if nf:
        lines += [f"    for (i = 0; i < {nf}; ++i) {{",
                  f"        {name}_acc(&s->x_f[i], &s->c_f[i], inc_f[i]);", "    }"]
    lines += ["    s->u = us;", f"    s->u_c = u_c{_plus_u0(k, T)};", "    s->d_e_hat = d_e_hat;",
              "    return us;", "}"]
    return lines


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
    >>> from atbmw_tool.design import design_uie_lqg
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
    >>> from atbmw_tool.design import PidController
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
        lines += _acc(name)
    init = [f"void {name}_init({name}_state *s)", "{"] + _zero_fields(k, precision) + ["}", ""]
    lines += init
    if precision == "double":
        lines += _double_step(k, name)
    elif k.observer is not None:
        if controller is None:
            raise DataError("the float observer form needs the controller", field="controller")
        lines += _float_observer_step(k, name, observer_deltas(k, controller))
    else:
        lines += _float_generic_step(k, name)
    return header, _header_comment(k, name, precision, info, "c") + "\n".join(lines) + "\n"
