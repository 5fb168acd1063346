"""The model side of ``NAME_fmu.c`` (see :mod:`.fmu_c`): the controller's and the plant's
state, variables and step over the exported C, and helpers shared by the FMI 2 and 3
layers. Numerics only: returns text, writes nothing.
"""

from __future__ import annotations

from .c_body import has_uie, lit
from .realization import DiscreteController

__all__ = ["controller_core", "plant_core", "c_stub", "param_names", "fill", "WRAPPER_FILE",
           "VR", "ERRORS"]

#: The wrapper's file name in ``sources/`` (``{name}`` the model identifier).
WRAPPER_FILE = "{name}_fmu.c"
#: Value references (FMI 3 ``time`` is 0).
VR = {"controller": {"r": 1, "y": 2, "u": 3, "d_e_hat": 4, "u_min": 5, "u_max": 6},
      "plant": {"u": 1, "y": 2}}

#: Errors of core_get/core_set, by code.
ERRORS = ("", "no variable has this value reference",
           "an output has no value before initialization",
           "the value is not finite (NaN or Inf)",
           "a parameter can be set only before initialization ends",
           "an output is not settable")


def fill(text: str, **tokens) -> str:
    """``text`` with every ``@KEY@`` replaced by ``tokens[KEY]``."""
    for key, val in tokens.items():
        text = text.replace(f"@{key}@", str(val))
    return text


_CONTROLLER_CORE = """\
/* The u limits are the FMU's parameters u_min and u_max: @N@_step reads them from the
 * struct that holds its state (the state is its first member, C99 6.7.2.1). */
typedef struct {
    @N@_state s;
    @T@ lim[2];
} @N@_fmu_ctrl;

#undef @N@_U_MIN
#undef @N@_U_MAX
#define @N@_U_MIN (((const @N@_fmu_ctrl *)(const void *)s)->lim[0])
#define @N@_U_MAX (((const @N@_fmu_ctrl *)(const void *)s)->lim[1])
#include "@N@.c"

enum { VR_R = 1, VR_Y = 2, VR_U = 3, VR_D_E_HAT = 4, VR_U_MIN = 5, VR_U_MAX = 6 };

typedef struct {
    @N@_fmu_ctrl now;    /* the state at the current communication point */
    @N@_fmu_ctrl next;   /* one sample on from now with the current r, y (if have_next) */
    double r, y, u_min, u_max;
    int have_next;
    int held;            /* no input set since the last step: outputs are that step's */
} core_t;

static @T@ to_T(double v)
{
@TO_T@
}

static void core_limits(core_t *m)
{
    m->now.lim[0] = to_T(m->u_min);
    m->now.lim[1] = to_T(m->u_max);
}

static void core_defaults(core_t *m)
{
    m->r = @R0@;
    m->y = @R0@;
    m->u_min = @LO@;
    m->u_max = @HI@;
    @N@_init(&m->now.s);
    core_limits(m);
    m->next = m->now;
    m->have_next = 0;
    m->held = 0;
}

static const char *core_check(const core_t *m)
{
    if (!(m->u_min <= m->u_max)) {
        return "u_min must not exceed u_max, and neither may be NaN";
    }
    return NULL;
}

/* @START_DOC@ */
static void core_start(core_t *m)
{
    const @T@ y0 = to_T(m->y);
    @N@_init_at(&m->now.s, y0, @N@_hold_input(y0));
    core_limits(m);
    m->have_next = 0;
    m->held = 0;
}

static void core_eval(core_t *m)
{
    if (!m->have_next) {
        m->next = m->now;
        (void)@N@_step(&m->next.s, to_T(m->r), to_T(m->y));
        m->have_next = 1;
    }
}

static void core_advance(core_t *m)
{
    core_eval(m);
    m->now = m->next;
    m->have_next = 0;
    m->held = 1;
}

static int core_get(core_t *m, unsigned int vr, double *v, int phase)
{
    const @N@_state *o;
    switch (vr) {
    case VR_R: *v = m->r; return 0;
    case VR_Y: *v = m->y; return 0;
    case VR_U_MIN: *v = m->u_min; return 0;
    case VR_U_MAX: *v = m->u_max; return 0;
    case VR_U:@DE_CASE@
        if (phase == 0) {
            return 2;
        }
        if (phase == 1) {
            core_start(m);
        }
        if (m->held) {
            o = &m->now.s;
        } else {
            core_eval(m);
            o = &m->next.s;
        }
        *v = @OUT@;
        return 0;
    default:
        return 1;
    }
}

static int core_set(core_t *m, unsigned int vr, double v, int phase)
{
    switch (vr) {
    case VR_R:
    case VR_Y:
        if (!(v - v == 0.0)) {
            return 3;
        }
        if (vr == VR_R) {
            m->r = v;
        } else {
            m->y = v;
        }
        m->have_next = 0;
        m->held = 0;
        return 0;
    case VR_U_MIN:
    case VR_U_MAX:
        if (phase == 2) {
            return 4;
        }
        if (v != v) {
            return 3;
        }
        if (vr == VR_U_MIN) {
            m->u_min = v;
        } else {
            m->u_max = v;
        }
        return 0;
    case VR_U:@DE_CASE@
        return 5;
    default:
        return 1;
    }
}
"""

_PLANT_CORE = """\
#include "@N@.c"

enum { VR_U = 1, VR_Y = 2 };

typedef struct {
    @N@_state s;
    double u;
} core_t;

static void core_defaults(core_t *m)
{
    m->u = @U0@;
    @N@_init(&m->s);
}

static const char *core_check(const core_t *m)
{
    (void)m;
    return NULL;
}

/* The plant starts at rest at its operating point. */
static void core_start(core_t *m)
{
    @N@_init(&m->s);
}

static void core_advance(core_t *m)
{
    @N@_update(&m->s, m->u);
}

static int core_get(core_t *m, unsigned int vr, double *v, int phase)
{
    switch (vr) {
    case VR_U: *v = m->u; return 0;
    case VR_Y:
        if (phase == 0) {
            return 2;
        }
        *v = @N@_output(&m->s, m->u);
        return 0;
    default:
        return 1;
    }
}

static int core_set(core_t *m, unsigned int vr, double v, int phase)
{
    (void)phase;
    switch (vr) {
    case VR_U:
        if (!(v - v == 0.0)) {
            return 3;
        }
        m->u = v;
        return 0;
    case VR_Y:
        return 5;
    default:
        return 1;
    }
}
"""


def _limit_literal(value: float | None, precision: str, sign: int) -> str:
    if value is not None:
        return lit(value, "double")
    return f"{'-' if sign < 0 else ''}{'DBL_MAX' if precision == 'double' else '(double)FLT_MAX'}"


def controller_core(k: DiscreteController, name: str, precision: str) -> str:
    """The controller's part of ``NAME_fmu.c``: limits, state copies, get/set, step.

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> from atbmw_tool.deploy.realization import discrete_controller
    >>> text = controller_core(discrete_controller(PidController(K_P=2.0, K_I=1.0, K_D=0.0,
    ...                                                          N=0.0)), "pi", "double")
    >>> "(void)pi_step(&m->next.s, to_T(m->r), to_T(m->y));" in text
    True
    """
    lo, hi = k.u_limits if k.u_limits else (None, None)
    to_t = ("    return v;" if precision == "double" else
            "    /* out of the float range the conversion is undefined: clamp */\n"
            "    return v > (double)FLT_MAX ? FLT_MAX : (v < -(double)FLT_MAX ? -FLT_MAX : (float)v);")
    uie = has_uie(k)
    start = ("the bumpless start of the C export at the input y"
             if k.bumpless is not None and k.n_states else
             "the C export's zero state (this controller has no unique steady state)")
    return fill(_CONTROLLER_CORE, N=name, T=precision, TO_T=to_t, R0=lit(k.y0, "double"),
                 LO=_limit_literal(lo, precision, -1), HI=_limit_literal(hi, precision, 1),
                 START_DOC=f"Start: {start}.",
                 DE_CASE="\n    case VR_D_E_HAT:" if uie else "",
                 OUT="(double)(vr == VR_U ? o->u : o->d_e_hat)" if uie else "(double)o->u")


def plant_core(p, name: str) -> str:
    """The plant's part of ``NAME_fmu.c``."""
    return fill(_PLANT_CORE, N=name, U0=lit(p.u0, "double"))


def param_names(params: str) -> list[str]:
    """The parameter names of a C parameter list (``"const int a[], size_t n"`` -> a, n).

    Examples
    --------
    >>> param_names("const fmi2Byte serializedState[], size_t *size")
    ['serializedState', 'size']
    """
    out = []
    for p in filter(None, (x.strip() for x in params.split(","))):
        out.append(p.replace("[]", "").replace("*", " ").split()[-1])
    return out


def c_stub(ret: str, fn: str, first: str, params: str, body: str) -> str:
    """A C function that ignores its parameters and runs ``body``."""
    args = ", ".join([first] + ([params] if params else []))
    voids = "".join(f"    (void){n};\n" for n in param_names(params))
    return f"\n{ret} {fn}({args})\n{{\n{voids}{body}}}\n"
