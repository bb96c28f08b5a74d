/* The FMI 3.0 layer (model exchange and co-simulation) over core.c. */
#include "fmi3Functions.h"

static void layer_log(const Instance *m, int status, const char *message) {
    fmi3LogMessageCallback log = (fmi3LogMessageCallback)m->logger;
    if (log != NULL)
        log(m->environment, (fmi3Status)status,
            status == STATUS_OK ? "logEvents" : "logStatusError", message);
}

static fmi3Status unsupported(fmi3Instance instance, const char *function) {
    return (fmi3Status)fail(instance, function, "not supported by this FMU");
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                               size_t nCategories, const fmi3String categories[]) {
    (void)nCategories; (void)categories;
    if (!allowed(instance, "fmi3SetDebugLogging", ALL_STATES & ~S_ERROR)) return fmi3Error;
    ((Instance *)instance)->logging = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath; (void)visible;
    return instantiate(instanceName, instantiationToken, true, (void (*)(void))logMessage,
                       instanceEnvironment, NULL, loggingOn);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance *m;
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    m = instantiate(instanceName, instantiationToken, false, (void (*)(void))logMessage,
                    instanceEnvironment, NULL, loggingOn);
    if (m != NULL && eventModeUsed) { /* hasEventMode="false" in the model description */
        fail(m, "fmi3InstantiateCoSimulation", "event mode is not supported");
        free_instance(m);
        return NULL;
    }
    return m;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName,
        fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
        fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
        fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
        fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: not supported by this FMU");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { free_instance(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!allowed(instance, "fmi3EnterInitializationMode", S_INSTANTIATED)) return fmi3Error;
    enter_initialization(instance, startTime);
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    if (!allowed(instance, "fmi3ExitInitializationMode", S_INITIALIZATION)) return fmi3Error;
    exit_initialization(instance);
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    if (!allowed(instance, "fmi3EnterEventMode", S_EVENT | S_CONTINUOUS)) return fmi3Error;
    ((Instance *)instance)->state = S_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    if (!allowed(instance, "fmi3Terminate", S_STEP | S_EVENT | S_CONTINUOUS)) return fmi3Error;
    ((Instance *)instance)->state = S_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    if (!allowed(instance, "fmi3Reset", ALL_STATES)) return fmi3Error;
    reset(instance);
    return fmi3OK;
}

/* Numeric and Boolean get/set, one definition per FMI 3 type (Enumeration goes by Int64). */
#define ACCESSORS(Name, CType, member, types)                                                 \
fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,  \
                         CType values[], size_t nValues) {                                   \
    size_t i;                                                                                \
    if (!allowed_array(instance, "fmi3Get" #Name, READ_STATES, nValues, nvr))                \
        return fmi3Error;                                                                    \
    refresh(instance);                                                                       \
    for (i = 0; i < nvr; i++) {                                                              \
        const Value *v = readable(instance, "fmi3Get" #Name, vr[i], types);                  \
        if (v == NULL) return fmi3Error;                                                     \
        values[i] = v->member;                                                               \
    }                                                                                        \
    return fmi3OK;                                                                           \
}                                                                                            \
fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,  \
                         const CType values[], size_t nValues) {                             \
    size_t i;                                                                                \
    if (!allowed_array(instance, "fmi3Set" #Name, WRITE_STATES, nValues, nvr))               \
        return fmi3Error;                                                                    \
    for (i = 0; i < nvr; i++) {                                                              \
        Value *v = writable(instance, "fmi3Set" #Name, vr[i], types);                        \
        if (v == NULL) return fmi3Error;                                                     \
        v->member = values[i];                                                               \
    }                                                                                        \
    return fmi3OK;                                                                           \
}

ACCESSORS(Float32, fmi3Float32, f32, BIT(T_FLOAT32))
ACCESSORS(Float64, fmi3Float64, f64, BIT(T_FLOAT64))
ACCESSORS(Int8, fmi3Int8, i8, BIT(T_INT8))
ACCESSORS(UInt8, fmi3UInt8, u8, BIT(T_UINT8))
ACCESSORS(Int16, fmi3Int16, i16, BIT(T_INT16))
ACCESSORS(UInt16, fmi3UInt16, u16, BIT(T_UINT16))
ACCESSORS(Int32, fmi3Int32, i32, BIT(T_INT32))
ACCESSORS(UInt32, fmi3UInt32, u32, BIT(T_UINT32))
ACCESSORS(Int64, fmi3Int64, i64, BIT(T_INT64) | BIT(T_ENUMERATION))
ACCESSORS(UInt64, fmi3UInt64, u64, BIT(T_UINT64))
ACCESSORS(Boolean, fmi3Boolean, b, BIT(T_BOOLEAN))

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    (void)vr; (void)values; (void)nValues;
    if (!allowed(instance, "fmi3GetString", READ_STATES)) return fmi3Error;
    return nvr == 0 ? fmi3OK : (fmi3Status)fail(instance, "fmi3GetString", "this FMU has no String variables");
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    (void)vr; (void)values; (void)nValues;
    if (!allowed(instance, "fmi3SetString", WRITE_STATES)) return fmi3Error;
    return nvr == 0 ? fmi3OK : (fmi3Status)fail(instance, "fmi3SetString", "this FMU has no String variables");
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    size_t i;
    if (!allowed_array(instance, "fmi3GetBinary", READ_STATES, nValues, nvr)) return fmi3Error;
    refresh(instance);
    for (i = 0; i < nvr; i++) {
        const Value *v = readable(instance, "fmi3GetBinary", vr[i], BIT(T_BINARY));
        if (v == NULL) return fmi3Error;
        valueSizes[i] = v->bin.size;
        values[i] = v->bin.bytes;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    size_t i;
    if (!allowed_array(instance, "fmi3SetBinary", WRITE_STATES, nValues, nvr)) return fmi3Error;
    for (i = 0; i < nvr; i++) {
        Value *v = writable(instance, "fmi3SetBinary", vr[i], BIT(T_BINARY));
        if (v == NULL) return fmi3Error;
        if (valueSizes[i] > BINARY_CAPACITY)
            return (fmi3Status)fail(instance, "fmi3SetBinary", "%zu bytes for %s, at most %d",
                                    valueSizes[i], VARIABLES[vr[i]].name, BINARY_CAPACITY);
        v->bin.size = valueSizes[i];
        memcpy(v->bin.bytes, values[i], valueSizes[i]);
    }
    return fmi3OK;
}

/* Clocks, dependencies, FMU state, derivatives of outputs: none (declared so in the XML). */
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    (void)vr; (void)nvr; (void)values; return unsupported(instance, "fmi3GetClock");
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    (void)vr; (void)nvr; (void)values; return unsupported(instance, "fmi3SetClock");
}
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr,
                                               size_t *nDependencies) {
    (void)vr; (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
        size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
        size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
        size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies");
}
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) {
    (void)state; return unsupported(instance, "fmi3GetFMUState");
}
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
    (void)state; return unsupported(instance, "fmi3SetFMUState");
}
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) {
    (void)state; return unsupported(instance, "fmi3FreeFMUState");
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
    (void)state; (void)size; return unsupported(instance, "fmi3SerializedFMUStateSize");
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state,
                                 fmi3Byte serializedState[], size_t size) {
    (void)state; (void)serializedState; (void)size;
    return unsupported(instance, "fmi3SerializeFMUState");
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *state) {
    (void)serializedState; (void)size; (void)state;
    return unsupported(instance, "fmi3DeserializeFMUState");
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return unsupported(instance, "fmi3GetDirectionalDerivative");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return unsupported(instance, "fmi3GetAdjointDerivative");
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterConfigurationMode");
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3ExitConfigurationMode");
}
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
        size_t nvr, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)nvr; (void)intervals; (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
        size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
        fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions; (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                               size_t nvr, fmi3Float64 shifts[]) {
    (void)vr; (void)nvr; (void)shifts; return unsupported(instance, "fmi3GetShiftDecimal");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[],
        size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, const fmi3Float64 intervals[]) {
    (void)vr; (void)nvr; (void)intervals; return unsupported(instance, "fmi3SetIntervalDecimal");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
        size_t nvr, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                               size_t nvr, const fmi3Float64 shifts[]) {
    (void)vr; (void)nvr; (void)shifts; return unsupported(instance, "fmi3SetShiftDecimal");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[],
        size_t nvr, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction");
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return unsupported(instance, "fmi3EvaluateDiscreteStates");
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[],
        size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    return unsupported(instance, "fmi3GetOutputDerivatives");
}
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterStepMode"); /* only after event mode: not used */
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition");
}

/* Model exchange. */
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
        fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
        fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
        fmi3Float64 *nextEventTime) {
    double next;
    if (!allowed(instance, "fmi3UpdateDiscreteStates", S_EVENT)) return fmi3Error;
    *valuesOfContinuousStatesChanged = event_update(instance);
    next = model_next_event_time(instance);
    *discreteStatesNeedUpdate = false;
    *terminateSimulation = ((Instance *)instance)->terminate;
    *nominalsOfContinuousStatesChanged = false;
    *nextEventTimeDefined = isfinite(next);
    *nextEventTime = isfinite(next) ? next : 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    if (!allowed(instance, "fmi3EnterContinuousTimeMode", S_EVENT)) return fmi3Error;
    ((Instance *)instance)->state = S_CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(instance, "fmi3CompletedIntegratorStep", S_CONTINUOUS)) return fmi3Error;
    *enterEventMode = false; /* no step events */
    *terminateSimulation = false;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    if (!allowed(instance, "fmi3SetTime", S_EVENT | S_CONTINUOUS)) return fmi3Error;
    ((Instance *)instance)->time = time;
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t nx) {
    if (!allowed_array(instance, "fmi3SetContinuousStates", S_CONTINUOUS, nx, N_STATES)) return fmi3Error;
    set_states(instance, x);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 dx[], size_t nx) {
    if (!allowed_array(instance, "fmi3GetContinuousStateDerivatives", ME_STATES, nx, N_STATES)) return fmi3Error;
    get_derivatives(instance, dx);
    return fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t nz) {
    if (!allowed_array(instance, "fmi3GetEventIndicators", ME_STATES, nz, N_EVENT_INDICATORS)) return fmi3Error;
    get_event_indicators(instance, z);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
    if (!allowed_array(instance, "fmi3GetContinuousStates", ME_STATES, nx, N_STATES)) return fmi3Error;
    get_states(instance, x);
    return fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nx) {
    size_t i;
    if (!allowed_array(instance, "fmi3GetNominalsOfContinuousStates", ALL_STATES & ~S_ERROR, nx,
                       N_STATES)) return fmi3Error;
    for (i = 0; i < nx; i++) nominals[i] = 1.0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    if (!allowed(instance, "fmi3GetNumberOfEventIndicators", ALL_STATES & ~S_ERROR)) return fmi3Error;
    *nEventIndicators = N_EVENT_INDICATORS;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    if (!allowed(instance, "fmi3GetNumberOfContinuousStates", ALL_STATES & ~S_ERROR)) return fmi3Error;
    *nContinuousStates = N_STATES;
    return fmi3OK;
}

/* Co-simulation. */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi3Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(instance, "fmi3DoStep", S_STEP)) return fmi3Error;
    status = (fmi3Status)do_step(instance, "fmi3DoStep", currentCommunicationPoint,
                                 communicationStepSize);
    *eventHandlingNeeded = false;
    *terminateSimulation = ((Instance *)instance)->terminate;
    *earlyReturn = false;
    *lastSuccessfulTime = ((Instance *)instance)->time;
    return *terminateSimulation && status == fmi3Discard ? fmi3OK : status;
}
