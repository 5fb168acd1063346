"""The C of a co-simulation FMU around the C export: ``NAME_fmu.c``.

``NAME_fmu.c`` is one translation unit that includes the exported ``NAME.c`` (unchanged,
so the FMU and the C export share one code path) and implements the FMI 2.0 or 3.0
co-simulation API over it. The FMI headers are the importer's (they are not part of the
FMU). Semantics, for a controller (inputs r, y; outputs u and, for a UIE-LQG, d_e_hat):

* **Fixed step.** A ``DoStep`` must be of the controller's ``dt`` (relative 1e-6); any
  other step is refused with an error (``canHandleVariableCommunicationStepSize=false``).
* **Direct feedthrough.** After inputs are set at a communication point, ``GetReal`` of u
  runs ``NAME_step`` on a copy of the state: u for the current (r, y), state unchanged.
  ``DoStep`` commits that copy (or computes it): the state advances once per step, only
  there. Before any input is set at a new communication point, the outputs are those of
  the step just taken (the value held over it, its left limit at the point).
* **Parameters.** ``u_min`` and ``u_max`` (fixed; set before initialization ends) are the
  saturation ``NAME_step`` applies: the limit macros read them from the instance.
* **Start.** ``ExitInitializationMode`` calls ``NAME_init_at(&s, y, NAME_hold_input(y))``
  with the input y's value: the C export's bumpless start, or its zero state when the
  controller has no unique steady state (:mod:`atbmw_tool.deploy.c`).

A plant (input u, output y) keeps its ZOH state at the operating point at the start, gives
``y = NAME_output(&s, u)`` for the current u and runs ``NAME_update`` once per ``DoStep``.
Numerics only: returns text, writes nothing.
"""

from __future__ import annotations

from .c_body import lit
from .fmu_core import ERRORS, c_stub, fill

__all__ = ["fmi2_api", "fmu_source"]


_FMI2_API = """\
#define MODE_INSTANTIATED 0
#define MODE_INIT 1
#define MODE_STEP 2
#define MODE_TERMINATED 3

typedef struct {
    core_t m;
    int mode;
    double t0;
    unsigned long steps;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    fmi2Boolean logging;
    char name[80];
} inst_t;

static const char *const ERRORS[] = {@ERRORS@};

static fmi2Status fail(inst_t *c, const char *fn, const char *what)
{
    char msg[400];
    if (c == NULL) {
        return fmi2Error;
    }
    snprintf(msg, sizeof msg, "%s: %s", fn, what);
    if (c->logger != NULL) {
        c->logger(c->env, c->name, fmi2Error, "logStatusError", "%s", msg);
    }
    return fmi2Error;
}

static fmi2Status fail_vr(inst_t *c, const char *fn, unsigned int vr, int code)
{
    char what[200];
    snprintf(what, sizeof what, "value reference %u: %s", vr, ERRORS[code]);
    return fail(c, fn, what);
}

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

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    (void)nCategories;
    (void)categories;
    if (c == NULL) {
        return fmi2Error;
    }
    ((inst_t *)c)->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    inst_t *c;
    const char *why = NULL;
    (void)fmuResourceLocation;
    (void)visible;
    if (fmuType != fmi2CoSimulation) {
        why = "fmi2Instantiate: this FMU is for co-simulation only";
    } else if (fmuGUID == NULL || strcmp(fmuGUID, "@GUID@") != 0) {
        why = "fmi2Instantiate: the GUID is not this binary's (@GUID@)";
    }
    if (why != NULL) {
        if (functions != NULL && functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "%s", why);
        }
        return NULL;
    }
    c = (inst_t *)calloc(1, sizeof *c);
    if (c == NULL) {
        return NULL;
    }
    if (functions != NULL) {
        c->logger = functions->logger;
        c->env = functions->componentEnvironment;
    }
    strncpy(c->name, instanceName != NULL ? instanceName : "@N@", sizeof c->name - 1);
    c->logging = loggingOn;
    reset(c);
    return c;
}

void fmi2FreeInstance(fmi2Component c)
{
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    inst_t *i = (inst_t *)c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (i == NULL) {
        return fmi2Error;
    }
    if (i->mode != MODE_INSTANTIATED) {
        return fail(i, "fmi2SetupExperiment", "only after fmi2Instantiate or fmi2Reset");
    }
    i->t0 = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    inst_t *i = (inst_t *)c;
    if (i == NULL) {
        return fmi2Error;
    }
    if (i->mode != MODE_INSTANTIATED) {
        return fail(i, "fmi2EnterInitializationMode", "only after fmi2Instantiate or fmi2Reset");
    }
    i->mode = MODE_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    inst_t *i = (inst_t *)c;
    const char *bad;
    if (i == NULL) {
        return fmi2Error;
    }
    if (i->mode != MODE_INIT) {
        return fail(i, "fmi2ExitInitializationMode", "not in initialization mode");
    }
    bad = core_check(&i->m);
    if (bad != NULL) {
        return fail(i, "fmi2ExitInitializationMode", bad);
    }
    core_start(&i->m);
    i->mode = MODE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    if (c == NULL) {
        return fmi2Error;
    }
    ((inst_t *)c)->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    if (c == NULL) {
        return fmi2Error;
    }
    reset((inst_t *)c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    inst_t *i = (inst_t *)c;
    size_t k;
    if (i == NULL) {
        return fmi2Error;
    }
    for (k = 0; k < nvr; ++k) {
        const int e = core_get(&i->m, vr[k], &value[k], phase(i));
        if (e != 0) {
            return fail_vr(i, "fmi2GetReal", vr[k], e);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    inst_t *i = (inst_t *)c;
    size_t k;
    if (i == NULL) {
        return fmi2Error;
    }
    if (i->mode == MODE_TERMINATED) {
        return fail(i, "fmi2SetReal", "the instance is terminated");
    }
    for (k = 0; k < nvr; ++k) {
        const int e = core_set(&i->m, vr[k], value[k], phase(i));
        if (e != 0) {
            return fail_vr(i, "fmi2SetReal", vr[k], e);
        }
    }
    return fmi2OK;
}

@NO_VARS@
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint)
{
    inst_t *i = (inst_t *)c;
    double off = communicationStepSize - @DT@;
    char what[240];
    (void)currentCommunicationPoint;
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    if (i == NULL) {
        return fmi2Error;
    }
    if (i->mode != MODE_STEP) {
        return fail(i, "fmi2DoStep", "not in step mode (fmi2ExitInitializationMode first)");
    }
    if (!((off < 0 ? -off : off) <= 1e-6 * @DT@)) {
        snprintf(what, sizeof what, "the communication step %.17g s is not this FMU's fixed "
                 "step dt = %.17g s (step the master at dt, or export the FMU at the master's "
                 "step with --dt)", communicationStepSize, @DT@);
        return fail(i, "fmi2DoStep", what);
    }
    core_advance(&i->m);
    i->steps += 1;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    inst_t *i = (inst_t *)c;
    if (i == NULL) {
        return fmi2Error;
    }
    if (s != fmi2LastSuccessfulTime) {
        return fail(i, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is provided");
    }
    *value = i->t0 + (double)i->steps * @DT@;
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    inst_t *i = (inst_t *)c;
    if (i == NULL) {
        return fmi2Error;
    }
    if (s != fmi2Terminated) {
        return fail(i, "fmi2GetBooleanStatus", "only fmi2Terminated is provided");
    }
    *value = fmi2False;
    return fmi2OK;
}
@STUBS@"""

#: FMI 2 functions with no variables behind them: (name, parameters).
_FMI2_TYPED = [("GetInteger", "fmi2Integer value[]"), ("GetBoolean", "fmi2Boolean value[]"),
               ("GetString", "fmi2String value[]"), ("SetInteger", "const fmi2Integer value[]"),
               ("SetBoolean", "const fmi2Boolean value[]"),
               ("SetString", "const fmi2String value[]")]
#: FMI 2 functions this FMU does not support (canGetAndSetFMUstate=false, no derivatives,
#: no asynchronous steps).
_FMI2_UNSUPPORTED = [
    ("GetFMUstate", "fmi2FMUstate *FMUstate"), ("SetFMUstate", "fmi2FMUstate FMUstate"),
    ("FreeFMUstate", "fmi2FMUstate *FMUstate"),
    ("SerializedFMUstateSize", "fmi2FMUstate FMUstate, size_t *size"),
    ("SerializeFMUstate", "fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size"),
    ("DeSerializeFMUstate", "const fmi2Byte serializedState[], size_t size, "
                            "fmi2FMUstate *FMUstate"),
    ("GetDirectionalDerivative", "const fmi2ValueReference vUnknown_ref[], size_t nUnknown, "
                                 "const fmi2ValueReference vKnown_ref[], size_t nKnown, "
                                 "const fmi2Real dvKnown[], fmi2Real dvUnknown[]"),
    ("SetRealInputDerivatives", "const fmi2ValueReference vr[], size_t nvr, "
                                "const fmi2Integer order[], const fmi2Real value[]"),
    ("GetRealOutputDerivatives", "const fmi2ValueReference vr[], size_t nvr, "
                                 "const fmi2Integer order[], fmi2Real value[]"),
    ("CancelStep", ""), ("GetStatus", "const fmi2StatusKind s, fmi2Status *value"),
    ("GetIntegerStatus", "const fmi2StatusKind s, fmi2Integer *value"),
    ("GetStringStatus", "const fmi2StatusKind s, fmi2String *value")]


def _fmi2_stubs() -> str:
    out = []
    for fn, arr in _FMI2_TYPED:
        body = ("    if (nvr == 0) {\n        return fmi2OK;\n    }\n"
                f"    return fail((inst_t *)c, \"fmi2{fn}\", \"this FMU has no such variables\");\n")
        out.append(c_stub("fmi2Status", f"fmi2{fn}", "fmi2Component c",
                          f"const fmi2ValueReference vr[], size_t nvr, {arr}", body)
                   .replace("    (void)nvr;\n", ""))
    for fn, params in _FMI2_UNSUPPORTED:
        body = f"    return fail((inst_t *)c, \"fmi2{fn}\", \"not supported by this FMU\");\n"
        out.append(c_stub("fmi2Status", f"fmi2{fn}", "fmi2Component c", params, body))
    return "".join(out)


def fmi2_api(name: str, guid: str, dt: float) -> str:
    """The FMI 2.0 co-simulation functions over the core (every one FMPy's FMU2Slave loads)."""
    errors = ", ".join(f'"{e}"' for e in ERRORS)
    return fill(_FMI2_API, N=name, GUID=guid, DT=f"({lit(dt, 'double')})", ERRORS=errors,
                 NO_VARS="", STUBS=_fmi2_stubs())


def fmu_source(core: str, name: str, guid: str, dt: float, fmi: int, comment: str) -> str:
    """``NAME_fmu.c``: the comment, the includes, the core and the FMI ``fmi`` API.

    Parameters
    ----------
    core : str
        :func:`controller_core` or :func:`plant_core`.
    name, guid : str
        Model identifier and GUID (FMI 3: instantiation token).
    dt : float
        The fixed communication step in s.
    fmi : {2, 3}
    comment : str
        Text of the leading comment (already safe for a C comment).

    Returns
    -------
    str
    """
    if fmi == 2:
        api, header = fmi2_api(name, guid, dt), "fmi2Functions.h"
    else:
        from .fmu3_c import fmi3_api

        api, header = fmi3_api(name, guid, dt, ERRORS), "fmi3Functions.h"
    includes = ("#include <float.h>\n#include <stdio.h>\n#include <stdlib.h>\n#include <string.h>\n"
                f'#include "{header}"\n#include "{name}.h"\n')
    return comment + "\n" + includes + "\n" + core + "\n" + api
