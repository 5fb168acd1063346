#include "@N@.c"

@VR_ENUM@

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
            return E_NO_VALUE_YET;
        }
        *v = @N@_output(&m->s, m->u);
        return 0;
    default:
        return E_NO_VR;
    }
}

static int core_set(core_t *m, unsigned int vr, double v, int phase)
{
    (void)phase;
    switch (vr) {
    case VR_U:
        if (!(v - v == 0.0)) {
            return E_NOT_FINITE;
        }
        m->u = v;
        return 0;
    case VR_Y:
        return E_NOT_SETTABLE;
    default:
        return E_NO_VR;
    }
}
