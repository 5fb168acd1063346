"""The FMI 3.0 co-simulation layer of ``NAME_fmu.c`` (see :mod:`.fmu_c` for the semantics).

FMI 3 requires every function of the standard to be exported; those this FMU has no use
for (Model Exchange, Scheduled Execution, clocks, FMU states, derivatives, event mode)
log an error and return ``fmi3Error``. The function definitions are checked against the
declarations of ``fmi3Functions.h`` by the compiler. Numerics only: returns text.
"""

from __future__ import annotations

from .c_body import lit
from .fmu_core import c_stub, fill

__all__ = ["fmi3_api"]

_FMI3_API = """\
#define MODE_INSTANTIATED 0
#define MODE_INIT 1
#define MODE_STEP 2
#define MODE_TERMINATED 3

typedef struct {
    core_t m;
    int mode;
    double t0;
    unsigned long steps;
    fmi3LogMessageCallback log;
    fmi3InstanceEnvironment env;
    fmi3Boolean logging;
} inst_t;

static const char *const ERRORS[] = {@ERRORS@};

static void say(fmi3LogMessageCallback log, fmi3InstanceEnvironment env, const char *fn,
                const char *what)
{
    char msg[400];
    snprintf(msg, sizeof msg, "%s: %s", fn, what);
    if (log != NULL) {
        log(env, fmi3Error, "logStatusError", msg);
    }
}

static fmi3Status fail(fmi3Instance instance, const char *fn, const char *what)
{
    inst_t *c = (inst_t *)instance;
    if (c != NULL) {
        say(c->log, c->env, fn, what);
    }
    return fmi3Error;
}

static fmi3Status fail_vr(inst_t *c, const char *fn, unsigned int vr, int code)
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

static double now(const inst_t *c)
{
    return c->t0 + (double)c->steps * @DT@;
}

const char *fmi3GetVersion(void)
{
    return fmi3Version;
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                               size_t nCategories, const fmi3String categories[])
{
    (void)nCategories;
    (void)categories;
    if (instance == NULL) {
        return fmi3Error;
    }
    ((inst_t *)instance)->logging = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    inst_t *c;
    const char *why = NULL;
    (void)instanceName;
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    if (instantiationToken == NULL || strcmp(instantiationToken, "@GUID@") != 0) {
        why = "the instantiation token is not this binary's (@GUID@)";
    } else if (eventModeUsed) {
        why = "this FMU has no event mode (hasEventMode=false)";
    } else if (nRequiredIntermediateVariables > 0) {
        why = "this FMU provides no intermediate update";
    }
    if (why != NULL) {
        say(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation", why);
        return NULL;
    }
    c = (inst_t *)calloc(1, sizeof *c);
    if (c == NULL) {
        return NULL;
    }
    c->log = logMessage;
    c->env = instanceEnvironment;
    c->logging = loggingOn;
    reset(c);
    return c;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    free(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    inst_t *c = (inst_t *)instance;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (c == NULL) {
        return fmi3Error;
    }
    if (c->mode != MODE_INSTANTIATED) {
        return fail(c, "fmi3EnterInitializationMode", "only after instantiation or fmi3Reset");
    }
    c->t0 = startTime;
    c->mode = MODE_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    inst_t *c = (inst_t *)instance;
    const char *bad;
    if (c == NULL) {
        return fmi3Error;
    }
    if (c->mode != MODE_INIT) {
        return fail(c, "fmi3ExitInitializationMode", "not in initialization mode");
    }
    bad = core_check(&c->m);
    if (bad != NULL) {
        return fail(c, "fmi3ExitInitializationMode", bad);
    }
    core_start(&c->m);
    c->mode = MODE_STEP;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    if (instance == NULL) {
        return fmi3Error;
    }
    ((inst_t *)instance)->mode = MODE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    if (instance == NULL) {
        return fmi3Error;
    }
    reset((inst_t *)instance);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    inst_t *c = (inst_t *)instance;
    size_t k;
    if (c == NULL) {
        return fmi3Error;
    }
    if (nValues != nValueReferences) {
        return fail(c, "fmi3GetFloat64", "every variable is a scalar: nValues = nValueReferences");
    }
    for (k = 0; k < nValueReferences; ++k) {
        int e = 0;
        if (valueReferences[k] == 0) {
            values[k] = now(c);
        } else {
            e = core_get(&c->m, valueReferences[k], &values[k], phase(c));
        }
        if (e != 0) {
            return fail_vr(c, "fmi3GetFloat64", valueReferences[k], e);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    inst_t *c = (inst_t *)instance;
    size_t k;
    if (c == NULL) {
        return fmi3Error;
    }
    if (nValues != nValueReferences) {
        return fail(c, "fmi3SetFloat64", "every variable is a scalar: nValues = nValueReferences");
    }
    if (c->mode == MODE_TERMINATED) {
        return fail(c, "fmi3SetFloat64", "the instance is terminated");
    }
    for (k = 0; k < nValueReferences; ++k) {
        const int e = valueReferences[k] == 0 ? 5 : core_set(&c->m, valueReferences[k],
                                                            values[k], phase(c));
        if (e != 0) {
            return fail_vr(c, "fmi3SetFloat64", valueReferences[k], e);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    inst_t *c = (inst_t *)instance;
    double off = communicationStepSize - @DT@;
    char what[240];
    (void)currentCommunicationPoint;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL) {
        return fmi3Error;
    }
    if (c->mode != MODE_STEP) {
        return fail(c, "fmi3DoStep", "not in step mode (fmi3ExitInitializationMode first)");
    }
    if (!((off < 0 ? -off : off) <= 1e-6 * @DT@)) {
        snprintf(what, sizeof what, "the communication step %.17g s is not this FMU's fixed "
                 "step dt = %.17g s (step the master at dt, or export the FMU at the master's "
                 "step with --dt)", communicationStepSize, @DT@);
        return fail(c, "fmi3DoStep", what);
    }
    core_advance(&c->m);
    c->steps += 1;
    if (eventHandlingNeeded != NULL) {
        *eventHandlingNeeded = fmi3False;
    }
    if (terminateSimulation != NULL) {
        *terminateSimulation = fmi3False;
    }
    if (earlyReturn != NULL) {
        *earlyReturn = fmi3False;
    }
    if (lastSuccessfulTime != NULL) {
        *lastSuccessfulTime = now(c);
    }
    return fmi3OK;
}
"""

_VRS = "const fmi3ValueReference valueReferences[], size_t nValueReferences"
#: Typed getters and setters of types this FMU has no variables of.
_TYPED = ["Float32", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
          "Boolean", "String"]
#: (name, parameters after the instance) of every FMI 3 function this FMU does not support.
_UNSUPPORTED = [
    ("GetBinary", f"{_VRS}, size_t valueSizes[], fmi3Binary values[], size_t nValues"),
    ("SetBinary", f"{_VRS}, const size_t valueSizes[], const fmi3Binary values[], "
                  "size_t nValues"),
    ("GetClock", f"{_VRS}, fmi3Clock values[]"), ("SetClock", f"{_VRS}, const fmi3Clock values[]"),
    ("EnterEventMode", ""),
    ("GetNumberOfVariableDependencies", "fmi3ValueReference valueReference, "
                                        "size_t *nDependencies"),
    ("GetVariableDependencies", "fmi3ValueReference dependent, size_t elementIndicesOfDependent[], "
                                "fmi3ValueReference independents[], "
                                "size_t elementIndicesOfIndependents[], "
                                "fmi3DependencyKind dependencyKinds[], size_t nDependencies"),
    ("GetFMUState", "fmi3FMUState *FMUState"), ("SetFMUState", "fmi3FMUState FMUState"),
    ("FreeFMUState", "fmi3FMUState *FMUState"),
    ("SerializedFMUStateSize", "fmi3FMUState FMUState, size_t *size"),
    ("SerializeFMUState", "fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size"),
    ("DeserializeFMUState", "const fmi3Byte serializedState[], size_t size, "
                            "fmi3FMUState *FMUState"),
    ("GetDirectionalDerivative", "const fmi3ValueReference unknowns[], size_t nUnknowns, "
                                 "const fmi3ValueReference knowns[], size_t nKnowns, "
                                 "const fmi3Float64 seed[], size_t nSeed, "
                                 "fmi3Float64 sensitivity[], size_t nSensitivity"),
    ("GetAdjointDerivative", "const fmi3ValueReference unknowns[], size_t nUnknowns, "
                             "const fmi3ValueReference knowns[], size_t nKnowns, "
                             "const fmi3Float64 seed[], size_t nSeed, "
                             "fmi3Float64 sensitivity[], size_t nSensitivity"),
    ("EnterConfigurationMode", ""), ("ExitConfigurationMode", ""),
    ("GetIntervalDecimal", f"{_VRS}, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]"),
    ("GetIntervalFraction", f"{_VRS}, fmi3UInt64 counters[], fmi3UInt64 resolutions[], "
                            "fmi3IntervalQualifier qualifiers[]"),
    ("GetShiftDecimal", f"{_VRS}, fmi3Float64 shifts[]"),
    ("GetShiftFraction", f"{_VRS}, fmi3UInt64 counters[], fmi3UInt64 resolutions[]"),
    ("SetIntervalDecimal", f"{_VRS}, const fmi3Float64 intervals[]"),
    ("SetIntervalFraction", f"{_VRS}, const fmi3UInt64 counters[], "
                            "const fmi3UInt64 resolutions[]"),
    ("SetShiftDecimal", f"{_VRS}, const fmi3Float64 shifts[]"),
    ("SetShiftFraction", f"{_VRS}, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]"),
    ("EvaluateDiscreteStates", ""),
    ("UpdateDiscreteStates", "fmi3Boolean *discreteStatesNeedUpdate, "
                             "fmi3Boolean *terminateSimulation, "
                             "fmi3Boolean *nominalsOfContinuousStatesChanged, "
                             "fmi3Boolean *valuesOfContinuousStatesChanged, "
                             "fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime"),
    ("EnterContinuousTimeMode", ""),
    ("CompletedIntegratorStep", "fmi3Boolean noSetFMUStatePriorToCurrentPoint, "
                                "fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation"),
    ("SetTime", "fmi3Float64 time"),
    ("SetContinuousStates", "const fmi3Float64 continuousStates[], size_t nContinuousStates"),
    ("GetContinuousStateDerivatives", "fmi3Float64 derivatives[], size_t nContinuousStates"),
    ("GetEventIndicators", "fmi3Float64 eventIndicators[], size_t nEventIndicators"),
    ("GetContinuousStates", "fmi3Float64 continuousStates[], size_t nContinuousStates"),
    ("GetNominalsOfContinuousStates", "fmi3Float64 nominals[], size_t nContinuousStates"),
    ("GetNumberOfEventIndicators", "size_t *nEventIndicators"),
    ("GetNumberOfContinuousStates", "size_t *nContinuousStates"),
    ("EnterStepMode", ""),
    ("GetOutputDerivatives", f"{_VRS}, const fmi3Int32 orders[], fmi3Float64 values[], "
                             "size_t nValues"),
    ("ActivateModelPartition", "fmi3ValueReference clockReference, fmi3Float64 activationTime")]

_OTHER_INSTANTIATE = [
    ("ModelExchange", "fmi3String instanceName, fmi3String instantiationToken, "
                      "fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, "
                      "fmi3InstanceEnvironment instanceEnvironment, "
                      "fmi3LogMessageCallback logMessage"),
    ("ScheduledExecution", "fmi3String instanceName, fmi3String instantiationToken, "
                           "fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, "
                           "fmi3InstanceEnvironment instanceEnvironment, "
                           "fmi3LogMessageCallback logMessage, "
                           "fmi3ClockUpdateCallback clockUpdate, "
                           "fmi3LockPreemptionCallback lockPreemption, "
                           "fmi3UnlockPreemptionCallback unlockPreemption")]


def _stubs() -> str:
    out = []
    for t in _TYPED:
        for verb, const in (("Get", ""), ("Set", "const ")):
            fn = f"fmi3{verb}{t}"
            body = ("    if (nValueReferences == 0) {\n        return fmi3OK;\n    }\n"
                    f"    return fail(instance, \"{fn}\", \"this FMU has no such variables\");\n")
            out.append(c_stub("fmi3Status", fn, "fmi3Instance instance",
                              f"{_VRS}, {const}fmi3{t} values[], size_t nValues", body)
                       .replace("    (void)nValueReferences;\n", ""))
    for fn, params in _UNSUPPORTED:
        body = f"    return fail(instance, \"fmi3{fn}\", \"not supported by this FMU\");\n"
        out.append(c_stub("fmi3Status", f"fmi3{fn}", "fmi3Instance instance", params, body))
    for kind, params in _OTHER_INSTANTIATE:
        first, rest = params.split(", ", 1)
        body = ("    (void)instanceName;\n"
                f"    say(logMessage, instanceEnvironment, \"fmi3Instantiate{kind}\", "
                "\"this FMU is for co-simulation only\");\n    return NULL;\n")
        text = c_stub("fmi3Instance", f"fmi3Instantiate{kind}", first, rest, body)
        out.append(text.replace("    (void)logMessage;\n", "")
                   .replace("    (void)instanceEnvironment;\n", ""))
    return "".join(out)


def fmi3_api(name: str, guid: str, dt: float, errors: tuple[str, ...]) -> str:
    """The FMI 3.0 functions over the core: co-simulation, and every other one as a stub.

    Examples
    --------
    >>> text = fmi3_api("pi", "{0}", 0.001, ("",))
    >>> "fmi3Status fmi3GetClock(fmi3Instance instance," in text
    True
    """
    return fill(_FMI3_API, N=name, GUID=guid, DT=f"({lit(dt, 'double')})",
                 ERRORS=", ".join(f'"{e}"' for e in errors)) + _stubs()
