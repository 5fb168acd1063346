/* The instance over the core, the same for FMI 2 and FMI 3 (@FMI@ names the version's
 * types and functions; sink_t and sink_error, which the version defines above, are where
 * errors go). */
#define MODE_INSTANTIATED 0
#define MODE_INIT 1
#define MODE_STEP 2
#define MODE_TERMINATED 3

typedef struct {
    core_t m;
    int mode;
    double t0;
    unsigned long steps;
    sink_t sink;
    int logging;
} inst_t;

static void say(const sink_t *sink, const char *fn, const char *what)
{
    char msg[400];
    snprintf(msg, sizeof msg, "%s: %s", fn, what);
    sink_error(sink, msg);
}

/* Log fn's error on the instance (if there is one) and return the error status. */
static @FMI@Status fail(void *instance, const char *fn, const char *what)
{
    if (instance != NULL) {
        say(&((inst_t *)instance)->sink, fn, what);
    }
    return @FMI@Error;
}

static @FMI@Status fail_vr(inst_t *c, const char *fn, unsigned int vr, int code)
{
    char what[200];
    snprintf(what, sizeof what, "value reference %u: %s", vr, ERRORS[code]);
    return fail(c, fn, what);
}

/* What core_get and core_set may do: 0 before, 1 in, 2 after initialization. */
static int phase(const inst_t *c)
{
    return c->mode == MODE_INSTANTIATED ? 0 : (c->mode == MODE_INIT ? 1 : 2);
}

static void reset(inst_t *c)
{
    core_defaults(&c->m);
    c->mode = MODE_INSTANTIATED;
    c->t0 = 0.0;
    c->steps = 0;
}

/* The time of the current communication point. */
static double now(const inst_t *c)
{
    return c->t0 + (double)c->steps * @DT@;
}

/* A new instance, or NULL (logged to sink) when why is set or the token is not this binary's. */
static inst_t *instantiate(const sink_t *sink, const char *fn, const char *token, const char *why,
                           int logging)
{
    inst_t *c;
    if (why == NULL && (token == NULL || strcmp(token, "@GUID@") != 0)) {
        why = "the @TOKEN_NAME@ is not this binary's (@GUID@)";
    }
    if (why != NULL) {
        say(sink, fn, why);
        return NULL;
    }
    c = (inst_t *)calloc(1, sizeof *c);
    if (c == NULL) {
        return NULL;
    }
    c->sink = *sink;
    c->logging = logging;
    reset(c);
    return c;
}

/* Leave mode `from` for mode `to`, or fail with why not. */
static @FMI@Status change_mode(void *instance, const char *fn, int from, int to,
                               const char *why)
{
    inst_t *c = (inst_t *)instance;
    if (c == NULL) {
        return @FMI@Error;
    }
    if (c->mode != from) {
        return fail(c, fn, why);
    }
    c->mode = to;
    return @FMI@OK;
}

/* values[k] = the variable vr[k] (with a time variable: value reference 0 is the time). */
static @FMI@Status get_reals(void *instance, const char *fn, const @FMI@ValueReference vr[],
                             size_t n, double values[])
{
    inst_t *c = (inst_t *)instance;
    size_t k;
    if (c == NULL) {
        return @FMI@Error;
    }
    for (k = 0; k < n; ++k) {
        int e = 0;
        if (@HAS_TIME@ && vr[k] == 0) {
            values[k] = now(c);
        } else {
            e = core_get(&c->m, vr[k], &values[k], phase(c));
        }
        if (e != 0) {
            return fail_vr(c, fn, vr[k], e);
        }
    }
    return @FMI@OK;
}

/* The variable vr[k] = values[k]; all before the first refused one are set. */
static @FMI@Status set_reals(void *instance, const char *fn, const @FMI@ValueReference vr[],
                             size_t n, const double values[])
{
    inst_t *c = (inst_t *)instance;
    size_t k;
    if (c == NULL || c->mode == MODE_TERMINATED) {
        return fail(c, fn, "the instance is terminated");
    }
    for (k = 0; k < n; ++k) {
        const int e = (@HAS_TIME@ && vr[k] == 0) ? E_NOT_SETTABLE
                                                 : core_set(&c->m, vr[k], values[k], phase(c));
        if (e != 0) {
            return fail_vr(c, fn, vr[k], e);
        }
    }
    return @FMI@OK;
}

/* One fixed step of dt: the state advances here, once. */
static @FMI@Status do_step(void *instance, const char *fn, double h)
{
    inst_t *c = (inst_t *)instance;
    double off = h - @DT@;
    char what[240];
    if (c == NULL) {
        return @FMI@Error;
    }
    if (c->mode != MODE_STEP) {
        return fail(c, fn, "not in step mode (@FMI@ExitInitializationMode first)");
    }
    if (!((off < 0 ? -off : off) <= 1e-6 * @DT@)) {
        snprintf(what, sizeof what, "the communication step %.17g s is not this FMU's fixed "
                 "step dt = %.17g s (step the master at dt, or export the FMU at the master's "
                 "step with --dt)", h, @DT@);
        return fail(c, fn, what);
    }
    core_advance(&c->m);
    c->steps += 1;
    return @FMI@OK;
}

/* The body of a function this FMU does not support. */
static @FMI@Status unsupported(void *instance, const char *fn)
{
    return fail(instance, fn, "not supported by this FMU");
}

/* Get and set of a type this FMU has no variables of: nothing to do for none. */
static @FMI@Status no_variables(void *instance, size_t n, const char *fn)
{
    return n == 0 ? @FMI@OK : fail(instance, fn, "this FMU has no such variables");
}

#define NO_VARIABLES(T)                                                                       \
    @FMI@Status @FMI@Get##T(@FMI_INSTANCE@ instance, const @FMI@ValueReference vr[],          \
                            size_t nvr, @FMI@##T values[]@N_VALUES@)                          \
    {                                                                                         \
        (void)vr;                                                                             \
        (void)values;@VOID_N_VALUES@                                                          \
        return no_variables(instance, nvr, "@FMI@Get" #T);                                    \
    }                                                                                         \
    @FMI@Status @FMI@Set##T(@FMI_INSTANCE@ instance, const @FMI@ValueReference vr[],          \
                            size_t nvr, const @FMI@##T values[]@N_VALUES@)                    \
    {                                                                                         \
        (void)vr;                                                                             \
        (void)values;@VOID_N_VALUES@                                                          \
        return no_variables(instance, nvr, "@FMI@Set" #T);                                    \
    }

const char *@FMI@GetVersion(void)
{
    return @FMI@Version;
}

@FMI@Status @FMI@SetDebugLogging(@FMI_INSTANCE@ instance, @FMI@Boolean loggingOn,
                                 size_t nCategories, const @FMI@String categories[])
{
    (void)nCategories;
    (void)categories;
    if (instance == NULL) {
        return @FMI@Error;
    }
    ((inst_t *)instance)->logging = loggingOn;
    return @FMI@OK;
}

void @FMI@FreeInstance(@FMI_INSTANCE@ instance)
{
    free(instance);
}

/* fmi2SetupExperiment; fmi3EnterInitializationMode, which enters initialization mode too. */
@FMI@Status @FMI@@EXPERIMENT@(@FMI_INSTANCE@ instance, @FMI@Boolean toleranceDefined,
                            @REAL@ tolerance, @REAL@ startTime,
                            @FMI@Boolean stopTimeDefined, @REAL@ stopTime)
{
    const @FMI@Status status = change_mode(instance, "@FMI@@EXPERIMENT@", MODE_INSTANTIATED,
                                           @EXPERIMENT_MODE@,
                                           "only after instantiation or @FMI@Reset");
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (status == @FMI@OK) {
        ((inst_t *)instance)->t0 = startTime;
    }
    return status;
}

@FMI@Status @FMI@ExitInitializationMode(@FMI_INSTANCE@ instance)
{
    inst_t *c = (inst_t *)instance;
    const char *bad;
    if (c == NULL) {
        return @FMI@Error;
    }
    if (c->mode != MODE_INIT) {
        return fail(c, "@FMI@ExitInitializationMode", "not in initialization mode");
    }
    bad = core_check(&c->m);
    if (bad != NULL) {
        return fail(c, "@FMI@ExitInitializationMode", bad);
    }
    core_start(&c->m);
    c->mode = MODE_STEP;
    return @FMI@OK;
}

/* Terminate (terminate = 1) or reset the instance to the state just after instantiation. */
static @FMI@Status stop(void *instance, int terminate)
{
    if (instance == NULL) {
        return @FMI@Error;
    }
    if (terminate) {
        ((inst_t *)instance)->mode = MODE_TERMINATED;
    } else {
        reset((inst_t *)instance);
    }
    return @FMI@OK;
}

@FMI@Status @FMI@Terminate(@FMI_INSTANCE@ instance)
{
    return stop(instance, 1);
}

@FMI@Status @FMI@Reset(@FMI_INSTANCE@ instance)
{
    return stop(instance, 0);
}
