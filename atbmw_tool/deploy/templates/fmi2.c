/* FMI 2.0 co-simulation: the importer's logger, named by the instance, takes the errors. */
typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char name[80];
} sink_t;

static void sink_error(const sink_t *sink, const char *msg)
{
    if (sink->logger != NULL) {
        sink->logger(sink->env, sink->name, fmi2Error, "logStatusError", "%s", msg);
    }
}

@INSTANCE@
const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    sink_t sink = {NULL, NULL, ""};
    (void)fmuResourceLocation;
    (void)visible;
    if (functions != NULL) {
        sink.logger = functions->logger;
        sink.env = functions->componentEnvironment;
    }
    strncpy(sink.name, instanceName != NULL ? instanceName : "@N@", sizeof sink.name - 1);
    return instantiate(&sink, "fmi2Instantiate", fmuGUID,
                       fmuType != fmi2CoSimulation ? "this FMU is for co-simulation only" : NULL,
                       loggingOn);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return change_mode(c, "fmi2EnterInitializationMode", MODE_INSTANTIATED, MODE_INIT,
                       "only after instantiation or fmi2Reset");
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    return get_reals(c, "fmi2GetReal", vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    return set_reals(c, "fmi2SetReal", vr, nvr, value);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint)
{
    (void)currentCommunicationPoint;
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    return do_step(c, "fmi2DoStep", communicationStepSize);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    if (c != NULL && s == fmi2LastSuccessfulTime) {
        *value = now((inst_t *)c);
        return fmi2OK;
    }
    return fail(c, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is provided");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (c != NULL && s == fmi2Terminated) {
        *value = fmi2False;
        return fmi2OK;
    }
    return fail(c, "fmi2GetBooleanStatus", "only fmi2Terminated is provided");
}

NO_VARIABLES(Integer) NO_VARIABLES(Boolean) NO_VARIABLES(String)
