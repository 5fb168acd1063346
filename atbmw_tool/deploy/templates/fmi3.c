/* FMI 3.0 co-simulation (the standard's other functions are stubs, below): the importer's
 * logMessage callback takes the errors. */
typedef struct {
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
} sink_t;

static void sink_error(const sink_t *sink, const char *msg)
{
    if (sink->logger != NULL) {
        sink->logger(sink->env, fmi3Error, "logStatusError", msg);
    }
}

static const char SCALARS[] = "every variable is a scalar: nValues = nValueReferences";

@INSTANCE@
/* The body of an instantiation this FMU does not provide. */
static fmi3Instance co_simulation_only(fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                       const char *fn)
{
    sink_t sink;
    sink.logger = log;
    sink.env = env;
    say(&sink, fn, "this FMU is for co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    const char *why = eventModeUsed ? "this FMU has no event mode (hasEventMode=false)"
                      : nRequiredIntermediateVariables > 0
                      ? "this FMU provides no intermediate update" : NULL;
    sink_t sink;
    (void)instanceName;
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    sink.logger = logMessage;
    sink.env = instanceEnvironment;
    return instantiate(&sink, "fmi3InstantiateCoSimulation", instantiationToken, why, loggingOn);
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    if (nValues != nValueReferences) {
        return fail(instance, "fmi3GetFloat64", SCALARS);
    }
    return get_reals(instance, "fmi3GetFloat64", valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    if (nValues != nValueReferences) {
        return fail(instance, "fmi3SetFloat64", SCALARS);
    }
    return set_reals(instance, "fmi3SetFloat64", valueReferences, nValueReferences, values);
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    const fmi3Status status = do_step(instance, "fmi3DoStep", communicationStepSize);
    fmi3Boolean *const no[3] = {eventHandlingNeeded, terminateSimulation, earlyReturn};
    int k;
    (void)currentCommunicationPoint;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (status != fmi3OK) {
        return status;
    }
    for (k = 0; k < 3; ++k) {
        if (no[k] != NULL) {
            *no[k] = fmi3False;
        }
    }
    if (lastSuccessfulTime != NULL) {
        *lastSuccessfulTime = now((inst_t *)instance);
    }
    return fmi3OK;
}

NO_VARIABLES(Float32) NO_VARIABLES(Int8) NO_VARIABLES(UInt8) NO_VARIABLES(Int16)
NO_VARIABLES(UInt16) NO_VARIABLES(Int32) NO_VARIABLES(UInt32) NO_VARIABLES(Int64)
NO_VARIABLES(UInt64) NO_VARIABLES(Boolean) NO_VARIABLES(String)
