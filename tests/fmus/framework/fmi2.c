/* The FMI 2.0 layer (model exchange and co-simulation) over core.c. */
#include "fmi2Functions.h"

static void layer_log(const Instance *m, int status, const char *message) {
    const fmi2CallbackFunctions *functions = m->callbacks;
    if (functions != NULL && functions->logger != NULL)
        functions->logger(functions->componentEnvironment, m->name, (fmi2Status)status,
                          status == STATUS_OK ? "logAll" : "logStatusError", "%s", message);
}

static fmi2Status unsupported(fmi2Component c, const char *function) {
    return (fmi2Status)fail(c, function, "not supported by this FMU");
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories; (void)categories;
    if (!allowed(c, "fmi2SetDebugLogging", ALL_STATES & ~S_ERROR)) return fmi2Error;
    ((Instance *)c)->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)fmuResourceLocation; (void)visible;
    return instantiate(instanceName, fmuGUID, fmuType == fmi2ModelExchange, NULL, NULL,
                       functions, loggingOn);
}

void fmi2FreeInstance(fmi2Component c) { free_instance(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!allowed(c, "fmi2SetupExperiment", S_INSTANTIATED)) return fmi2Error;
    ((Instance *)c)->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    if (!allowed(c, "fmi2EnterInitializationMode", S_INSTANTIATED)) return fmi2Error;
    enter_initialization(c, ((Instance *)c)->time);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    if (!allowed(c, "fmi2ExitInitializationMode", S_INITIALIZATION)) return fmi2Error;
    exit_initialization(c);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    if (!allowed(c, "fmi2Terminate", S_STEP | S_EVENT | S_CONTINUOUS)) return fmi2Error;
    ((Instance *)c)->state = S_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    if (!allowed(c, "fmi2Reset", ALL_STATES)) return fmi2Error;
    reset(c);
    return fmi2OK;
}

/* Get and set, one definition per FMI 2 type: Integer carries Integer and Enumeration
 * (stored as i64), Boolean is an int. READ(v, vr) and WRITE(v, vr, value) convert. */
#define ACCESSORS(Name, CType, types, READ, WRITE)                                            \
fmi2Status fmi2Get##Name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,        \
                         CType value[]) {                                                    \
    size_t i;                                                                                \
    if (!allowed(c, "fmi2Get" #Name, READ_STATES)) return fmi2Error;                         \
    refresh(c);                                                                              \
    for (i = 0; i < nvr; i++) {                                                              \
        const Value *v = readable(c, "fmi2Get" #Name, vr[i], types);                         \
        if (v == NULL) return fmi2Error;                                                     \
        value[i] = READ(v, vr[i]);                                                           \
    }                                                                                        \
    return fmi2OK;                                                                           \
}                                                                                            \
fmi2Status fmi2Set##Name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,        \
                         const CType value[]) {                                              \
    size_t i;                                                                                \
    if (!allowed(c, "fmi2Set" #Name, WRITE_STATES)) return fmi2Error;                        \
    for (i = 0; i < nvr; i++) {                                                              \
        Value *v = writable(c, "fmi2Set" #Name, vr[i], types);                               \
        if (v == NULL) return fmi2Error;                                                     \
        WRITE(v, vr[i], value[i]);                                                           \
    }                                                                                        \
    return fmi2OK;                                                                           \
}

#define READ_REAL(v, vr) ((v)->f64)
#define WRITE_REAL(v, vr, x) ((v)->f64 = (x))
#define IS_INT32(vr) (VARIABLES[vr].type == T_INT32)
#define READ_INTEGER(v, vr) (IS_INT32(vr) ? (v)->i32 : (fmi2Integer)(v)->i64)
#define WRITE_INTEGER(v, vr, x) (IS_INT32(vr) ? ((v)->i32 = (x)) : ((v)->i64 = (x)))
#define READ_BOOLEAN(v, vr) ((v)->b ? fmi2True : fmi2False)
#define WRITE_BOOLEAN(v, vr, x) ((v)->b = (x) != fmi2False)

ACCESSORS(Real, fmi2Real, BIT(T_FLOAT64), READ_REAL, WRITE_REAL)
ACCESSORS(Integer, fmi2Integer, BIT(T_INT32) | BIT(T_ENUMERATION), READ_INTEGER, WRITE_INTEGER)
ACCESSORS(Boolean, fmi2Boolean, BIT(T_BOOLEAN), READ_BOOLEAN, WRITE_BOOLEAN)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr; (void)value;
    if (!allowed(c, "fmi2GetString", READ_STATES)) return fmi2Error;
    return nvr == 0 ? fmi2OK : (fmi2Status)fail(c, "fmi2GetString", "this FMU has no String variables");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr; (void)value;
    if (!allowed(c, "fmi2SetString", WRITE_STATES)) return fmi2Error;
    return nvr == 0 ? fmi2OK : (fmi2Status)fail(c, "fmi2SetString", "this FMU has no String variables");
}

/* FMU state, serialization and directional derivatives: declared false in the XML. */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s; return unsupported(c, "fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s; return unsupported(c, "fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s; return unsupported(c, "fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)s; (void)size; return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s; (void)b; (void)n; return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)b; (void)n; (void)s; return unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dz[], fmi2Real du[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dz; (void)du;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* Model exchange. */
fmi2Status fmi2EnterEventMode(fmi2Component c) {
    if (!allowed(c, "fmi2EnterEventMode", S_EVENT | S_CONTINUOUS)) return fmi2Error;
    ((Instance *)c)->state = S_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Instance *m = c;
    double next;
    if (!allowed(c, "fmi2NewDiscreteStates", S_EVENT)) return fmi2Error;
    info->valuesOfContinuousStatesChanged = event_update(m) ? fmi2True : fmi2False;
    next = model_next_event_time(m);
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = m->terminate ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = isfinite(next) ? fmi2True : fmi2False;
    info->nextEventTime = isfinite(next) ? next : 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    if (!allowed(c, "fmi2EnterContinuousTimeMode", S_EVENT)) return fmi2Error;
    ((Instance *)c)->state = S_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(c, "fmi2CompletedIntegratorStep", S_CONTINUOUS)) return fmi2Error;
    *enterEventMode = fmi2False; /* no step events */
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    if (!allowed(c, "fmi2SetTime", S_EVENT | S_CONTINUOUS)) return fmi2Error;
    ((Instance *)c)->time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    if (!allowed_array(c, "fmi2SetContinuousStates", S_CONTINUOUS, nx, N_STATES)) return fmi2Error;
    set_states(c, x);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    if (!allowed_array(c, "fmi2GetDerivatives", ME_STATES, nx, N_STATES)) return fmi2Error;
    get_derivatives(c, dx);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    if (!allowed_array(c, "fmi2GetEventIndicators", ME_STATES, nz, N_EVENT_INDICATORS)) return fmi2Error;
    get_event_indicators(c, z);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    if (!allowed_array(c, "fmi2GetContinuousStates", ME_STATES, nx, N_STATES)) return fmi2Error;
    get_states(c, x);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    size_t i;
    if (!allowed(c, "fmi2GetNominalsOfContinuousStates", ALL_STATES & ~S_ERROR)) return fmi2Error;
    for (i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return fmi2OK;
}

/* Co-simulation. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(c, "fmi2DoStep", S_STEP)) return fmi2Error;
    return (fmi2Status)do_step(c, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value; return unsupported(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (s != fmi2LastSuccessfulTime) return unsupported(c, "fmi2GetRealStatus");
    *value = ((Instance *)c)->time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value; return unsupported(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (s != fmi2Terminated) return unsupported(c, "fmi2GetBooleanStatus");
    *value = ((Instance *)c)->terminate ? fmi2True : fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value; return unsupported(c, "fmi2GetStringStatus");
}
