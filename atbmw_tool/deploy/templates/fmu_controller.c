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

@VR_ENUM@

typedef struct {
    @N@_fmu_ctrl now;    /* the state at the current communication point */
    @N@_fmu_ctrl next;   /* one sample on from now with the current r, y (if have_next) */
    double r, y, u_min, u_max;
    int have_next;
    int held;            /* no input set since the last step: outputs are that step's */
} core_t;

static @T@ to_T(double v)
{
#if @FLOAT@
    /* out of the float range the conversion is undefined: clamp */
    return v > (double)FLT_MAX ? FLT_MAX : (v < -(double)FLT_MAX ? -FLT_MAX : (float)v);
#else
    return v;
#endif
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

/* Start: @START@. */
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
    case VR_U:
#if @N@_HAS_UIE
    case VR_D_E_HAT:
#endif
        if (phase == 0) {
            return E_NO_VALUE_YET;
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
#if @N@_HAS_UIE
        *v = (double)(vr == VR_U ? o->u : o->d_e_hat);
#else
        *v = (double)o->u;
#endif
        return 0;
    default:
        return E_NO_VR;
    }
}

static int core_set(core_t *m, unsigned int vr, double v, int phase)
{
    switch (vr) {
    case VR_R:
    case VR_Y:
        if (!(v - v == 0.0)) {
            return E_NOT_FINITE;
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
            return E_FIXED;
        }
        if (v != v) {
            return E_NOT_FINITE;
        }
        if (vr == VR_U_MIN) {
            m->u_min = v;
        } else {
            m->u_max = v;
        }
        return 0;
    case VR_U:
#if @N@_HAS_UIE
    case VR_D_E_HAT:
#endif
        return E_NOT_SETTABLE;
    default:
        return E_NO_VR;
    }
}
