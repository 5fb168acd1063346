"""The C text of the controller's state struct and function bodies (see :mod:`.c`).

One struct layout serves double and float: the controller's own states by name
(``x_hat[n], x_w, x_f[n_f]`` for a UIE-LQG/LQG, ``x_i, x_d`` for a PID), the compensation
terms ``c[N]`` of the float code's sums (kept, and zero, in double), then the last step's
outputs ``u``, ``u_c`` and, for a UIE-LQG only, ``d_e_hat``.

Numerics only: returns text, writes nothing.
"""

from __future__ import annotations

import numpy as np

from .realization import DiscreteController

__all__ = ["lit", "linear_sum", "state_lvalues", "struct_fields", "has_uie", "init_bodies",
           "matrix_step", "float_observer_step", "kahan_helper"]


def lit(value: float, precision: str) -> str:
    """A C literal that round-trips: ``%.17g`` (double) or ``%.9g`` with ``f`` (float).

    Examples
    --------
    >>> lit(0.1, "float"), lit(2.0, "double")
    ('0.100000001f', '2.0')
    """
    v = float(value)
    if precision == "float":
        v = float(np.float32(v))
        text = f"{v:.9g}"
    else:
        text = f"{v:.17g}"
    if not any(ch in text for ch in ".en"):
        text += ".0"
    return text + ("f" if precision == "float" else "")


def linear_sum(terms: list[tuple[float, str]], precision: str) -> str:
    """``c1*v1 + c2*v2 + ...`` left to right, exact zeros dropped; ``0.0`` if nothing is left.

    Examples
    --------
    >>> linear_sum([(2.0, "a"), (0.0, "b"), (-1.5, "c")], "double")
    '2.0 * a - 1.5 * c'
    """
    parts = []
    for coef, var in terms:
        if coef == 0:
            continue
        text = lit(abs(coef), precision)
        if not parts:
            parts.append(f"{'-' if coef < 0 else ''}{text} * {var}")
        else:
            parts.append(f"{'-' if coef < 0 else '+'} {text} * {var}")
    return " ".join(parts) if parts else lit(0.0, precision)


def has_uie(k: DiscreteController) -> bool:
    """The struct carries ``d_e_hat`` (a UIE-LQG)."""
    return k.kind == "uie_lqg"


def _sizes(k: DiscreteController) -> tuple[int, int]:
    return k.observer.Ad.shape[0], k.observer.Phi_f.shape[0]


def state_lvalues(k: DiscreteController) -> list[str]:
    """``s->...`` of each state, in the order of ``k.state_names``.

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> from atbmw_tool.deploy.realization import discrete_controller
    >>> state_lvalues(discrete_controller(PidController(K_P=1.0, K_I=1.0, K_D=0.1, N=50.0)))
    ['s->x_i', 's->x_d']
    """
    if k.observer is not None:
        n, nf = _sizes(k)
        return ([f"s->x_hat[{j}]" for j in range(n)] + ["s->x_w"]
                + [f"s->x_f[{j}]" for j in range(nf)])
    return [f"s->{name}" for name in k.state_names]


def struct_fields(k: DiscreteController, T: str) -> list[str]:
    """The field declarations of ``NAME_state`` (the same for double and float)."""
    u_unit, y_unit = k.units if k.units else ("input units", "output units")
    fields = []
    if k.observer is not None:
        n, nf = _sizes(k)
        fields += [f"{T} x_hat[{n}];   /* observer states (nominal model's coordinates, deviation "
                   "from its operating point) */",
                   f"{T} x_w;   /* integral of r - y [{y_unit} s] */"]
        fields += [f"{T} x_f[{nf}];   /* UIE filter states [{u_unit}] */"] if nf else []
    else:
        what = {"x_i": f"integral term [{u_unit}]",
                "x_d": f"derivative filter state, N/(s+N) (c r - y) [{y_unit}]"}
        fields += [f"{T} {s};   /* {what.get(s, 'state')} */" for s in k.state_names]
    if k.n_states:
        fields.append(f"{T} c[{k.n_states}];   /* float: compensation terms of the state sums "
                      "(Kahan), in state order; double: unused, kept zero */")
    fields += [f"{T} u;   /* applied input after saturation, last step [{u_unit}] */",
               f"{T} u_c;   /* {'LQG effort' if k.observer is not None else 'output before saturation'}"
               f", last step [{u_unit}] */"]
    if has_uie(k):
        fields.append(f"{T} d_e_hat;   /* UIE estimate of the equivalent input disturbance, "
                      f"last step [{u_unit}] */")
    return fields


def _output_coefficients(k: DiscreteController, row: int) -> tuple[float, float]:
    """Output ``row`` at the bumpless state: ``a (y0 - y_c0) + b (u0 - u_c0)``."""
    P_y, P_u = k.bumpless
    return (float(k.C[row] @ P_y + k.D[row, 0] + k.D[row, 1]), float(k.C[row] @ P_u))


def init_bodies(k: DiscreteController, name: str, T: str) -> list[str]:
    """``NAME_init``, ``NAME_init_at``, ``NAME_reset`` and ``NAME_hold_input``."""
    zero = lit(0.0, T)
    xs = state_lvalues(k)
    outputs = ["u", "u_c"] + (["d_e_hat"] if has_uie(k) else [])
    lines = [f"void {name}_init({name}_state *s)", "{"]
    lines += [f"    {v} = {zero};" for v in xs] + [f"    s->c[{j}] = {zero};" for j in range(len(xs))]
    lines += [f"    s->{v} = {zero};" for v in outputs]
    lines += ["}", "", f"void {name}_init_at({name}_state *s, {T} y0, {T} u0)", "{"]
    if k.bumpless is None or not xs:
        lines += [f"    {name}_init(s);", "    (void)y0;", "    s->u = u0;", "    s->u_c = u0;",
                  "}", ""]
    else:
        P_y, P_u = k.bumpless
        lines += [f"    const {T} yd = y0{f' - {lit(k.y0, T)}' if k.y0 else ''};",
                  f"    const {T} ud = u0{f' - {lit(k.u0, T)}' if k.u0 else ''};",
                  "    (void)yd;", "    (void)ud;"]
        lines += [f"    {v} = {linear_sum([(a, 'yd'), (b, 'ud')], T)};"
                  for v, a, b in zip(xs, P_y, P_u)]
        lines += [f"    s->c[{j}] = {zero};" for j in range(len(xs))] + ["    s->u = u0;"]
        for v, row in (("u_c", 1), ("d_e_hat", 2))[: len(outputs) - 1]:
            a, b = _output_coefficients(k, row)
            off = f" + {lit(k.u0, T)}" if (v == "u_c" and k.u0) else ""
            lines.append(f"    s->{v} = ({linear_sum([(a, 'yd'), (b, 'ud')], T)}){off};")
        lines += ["}", ""]
    lines += [f"void {name}_reset({name}_state *s, {T} y, {T} u)", "{",
              f"    {name}_init_at(s, y, u);", "}", "", f"{T} {name}_hold_input({T} y0)", "{"]
    if k.hold is None:
        lines += ["    (void)y0;", f"    return {zero};", "}"]
    else:
        y_ref, u_ref, gain = k.hold
        dy = f"(y0 - {lit(y_ref, T)})" if y_ref else "y0"
        expr = " + ".join(([lit(u_ref, T)] if u_ref else []) + ([f"{lit(gain, T)} * {dy}"] if gain else []))
        lines += ([] if gain else ["    (void)y0;"]) + [f"    return {expr or lit(0.0, T)};", "}"]
    return lines


# ------------------------------------------------------------------ step bodies

def _clamp(name: str) -> list[str]:
    return [f"    us = u < {name}_U_MIN ? {name}_U_MIN : (u > {name}_U_MAX ? {name}_U_MAX : u);"]


def _offsets(k: DiscreteController, T: str) -> list[str]:
    if k.y0:
        return [f"    const {T} rd = r - {lit(k.y0, T)};", f"    const {T} yd = y - {lit(k.y0, T)};"]
    return [f"    const {T} rd = r;", f"    const {T} yd = y;"]


def _plus_u0(k, T):
    return f" + {lit(k.u0, T)}" if k.u0 else ""


def _store_outputs(k: DiscreteController, uc: str, de: str) -> list[str]:
    return ["    s->u = us;", f"    s->u_c = {uc};"] + ([f"    s->d_e_hat = {de};"] if has_uie(k) else [])


def matrix_step(k: DiscreteController, name: str, T: str) -> list[str]:
    """``NAME_step`` on the state-space matrices: in double in simulate's order of operations,
    in float (a PID) in delta form with compensated sums."""
    n = k.n_states
    xs = state_lvalues(k)
    lines = [f"{T} {name}_step({name}_state *s, {T} r, {T} y)", "{"] + _offsets(k, T)
    states = "xn" if T == "double" else "inc"
    lines += [f"    {T} o[3], u, us, aw{f', {states}[{n}]' if n else ''};"]
    for i in range(3):  # double: o = (C x + D_r rd) + D_y yd, as simulate
        terms = list(zip(k.C[i], xs))
        if T == "double":
            extra = linear_sum([(k.D[i, 0], "rd")], T), linear_sum([(k.D[i, 1], "yd")], T)
            expr = f"({linear_sum(terms, T)})" + "".join(
                f" + ({e})" for e, c in zip(extra, k.D[i, :2]) if c != 0)
        else:
            expr = linear_sum(terms + [(k.D[i, 0], "rd"), (k.D[i, 1], "yd")], T)
        lines.append(f"    o[{i}] = {expr};")
    lines += [f"    u = o[0]{_plus_u0(k, T)};"] + _clamp(name) + ["    aw = us - u;"]
    if not k.has_aw:
        lines.append("    (void)aw;")
    delta = k.A - np.eye(n)
    for j in range(n):
        if T == "double":  # (A x) + (B_r rd + B_y yd) + B_aw aw, grouped as simulate's kernel;
            expr = linear_sum(list(zip(k.A[j], xs)), T)  # aw is 0 unless saturated: no change
            inputs = linear_sum(list(zip(k.B[j, :2], ("rd", "yd"))), T)
            tail = f" + ({inputs})" if np.any(k.B[j, :2]) else ""
            tail += f" + ({linear_sum([(k.B[j, 2], 'aw')], T)})" if k.B[j, 2] else ""
            lines.append(f"    xn[{j}] = ({expr}){tail};")
        else:
            terms = list(zip(delta[j], xs)) + list(zip(k.B[j], ("rd", "yd", "aw")))
            lines.append(f"    inc[{j}] = {linear_sum(terms, T)};")
    if T == "double":
        lines += [f"    {v} = xn[{j}];" for j, v in enumerate(xs)]
    else:
        lines += [f"    {name}_acc(&{v}, &s->c[{j}], inc[{j}]);" for j, v in enumerate(xs)]
    lines += _store_outputs(k, f"o[1]{_plus_u0(k, T)}", "o[2]") + ["    return us;", "}"]
    return lines


def kahan_helper(name: str) -> list[str]:
    """The compensated update ``x += inc`` of the float code."""
    return ["/* Compensated (Kahan) update x += inc: keeps the low-order bits a float sum loses. */",
            f"static void {name}_acc(float *x, float *c, float inc)", "{",
            "    const float y = inc - *c;", "    const float t = *x + y;",
            "    *c = (t - *x) - y;", "    *x = t;", "}", ""]


def float_observer_step(k: DiscreteController, name: str, deltas) -> list[str]:
    """``NAME_step`` in float for a UIE-LQG/LQG: observer form, delta updates, Kahan sums.

    The observer is fed ``u_c + aw`` and the integrator ``(r - y) + K_aw aw`` with
    ``aw = us - u``, which is 0 (and changes nothing) unless the input saturates.
    """
    T, ob = "float", k.observer
    n, nf = _sizes(k)
    AdI, Mf = deltas
    xh = [f"s->x_hat[{j}]" for j in range(n)]
    xf = [f"s->x_f[{j}]" for j in range(nf)]
    lines = [f"{T} {name}_step({name}_state *s, {T} r, {T} y)", "{"] + _offsets(k, T)
    lines += [f"    {T} e_y, d_e_hat, u_c, u, us, aw, u_p;", f"    {T} inc_hat[{n}];"]
    if nf:
        lines.append(f"    {T} inc_f[{nf}];")
    lines.append(f"    e_y = yd - ({linear_sum(list(zip(ob.C, xh)), T)});")
    if nf:
        lines.append(f"    d_e_hat = {linear_sum(list(zip(ob.C_f, xf)) + [(ob.K_d, 'e_y')], T)};")
    else:
        lines.append(f"    d_e_hat = {lit(0.0, T)};")
    uc_terms = [(ob.K_r, "rd")] + [(-v, x) for v, x in zip(ob.K_x, xh)] + [(-ob.K_w, "s->x_w")]
    lines += [f"    u_c = {linear_sum(uc_terms, T)};", f"    u = (u_c - d_e_hat){_plus_u0(k, T)};"]
    lines += _clamp(name) + ["    aw = us - u;"]
    aw_in = k.has_aw  # the observer sees what reached the plant
    lines.append(f"    u_p = {'u_c + aw' if aw_in else 'u_c'};" + ("" if aw_in else " (void)aw;"))
    for j in range(n):
        terms = list(zip(AdI[j], xh)) + [(ob.Bd[j], "u_p"), (ob.Ld[j], "e_y")]
        lines.append(f"    inc_hat[{j}] = {linear_sum(terms, T)};")
    for j in range(nf):
        terms = list(zip(Mf[j], xf)) + [(ob.G_f[j] * ob.K_d, "e_y")]
        lines.append(f"    inc_f[{j}] = {linear_sum(terms, T)};")
    lines += [f"    {name}_acc(&{v}, &s->c[{j}], inc_hat[{j}]);" for j, v in enumerate(xh)]
    w_in = "(r - y)" + (f" + {lit(k.aw_gain, T)} * aw" if k.aw_gain else "")
    lines.append(f"    {name}_acc(&s->x_w, &s->c[{n}], {lit(k.dt, T)} * ({w_in}));")
    lines += [f"    {name}_acc(&{v}, &s->c[{n + 1 + j}], inc_f[{j}]);" for j, v in enumerate(xf)]
    lines += _store_outputs(k, f"u_c{_plus_u0(k, T)}", "d_e_hat") + ["    return us;", "}"]
    return lines
