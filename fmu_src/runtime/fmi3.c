/* FMI 3.0 entry points, co-simulation and model exchange, over the shared instance
 * (fcs_instance.h).  Every function of the standard is exported; those for features this FMU
 * does not have (clocks, scheduled execution, configuration mode, event mode in
 * co-simulation, variables other than Float64) log why and return fmi3Error. */
#include "fmi3Functions.h"
#include "fcs_machine.h"
#include "fcs_me.h"
#include "fcs_partials.h"
#include "fcs_state.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The importer's logger, owned by the instance (FcsInstance.callbacks). */
typedef struct {
    fmi3LogMessageCallback log_message;
} Callbacks;

static void fmi3_log(FcsInstance *inst, FcsStatus status, const char *category,
                     const char *message) {
    const Callbacks *cb = inst->callbacks;
    cb->log_message(inst->env, (fmi3Status)status, category, message);
}

static fmi3Status done(FcsInstance *inst, FcsStatus status) {
    return (fmi3Status)fcs_leave(inst, status);
}

static fmi3Status unsupported(fmi3Instance instance, const char *fn) {
    return (fmi3Status)fcs_unsupported(instance, fn);
}

/* 1 if nValues matches nValueReferences (every variable is a scalar); otherwise logs. */
static int scalar_counts(FcsInstance *inst, const char *fn, size_t nvr, size_t n_values) {
    if (nvr == n_values) return 1;
    fcs_log(inst, FCS_ERROR, "logStatusError",
            "%s: %zu value references but %zu values (all variables are scalars)", fn, nvr,
            n_values);
    return 0;
}

/* --- creation, destruction, modes ----------------------------------------------------- */

static fmi3Instance instantiate(const char *fn, int model_exchange, fmi3String instanceName,
                                fmi3String token, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
                                const char *refusal) {
    char message[512];
    Callbacks *cb;
    FcsInstance *inst;
    if (!logMessage) return NULL;
    if (!instanceName || !instanceName[0]) refusal = "instanceName must be a non-empty string";
    else if (!token || strcmp(token, fcs_model.token) != 0)
        refusal = "the instantiationToken does not match this FMU's";
    if (refusal) {
        snprintf(message, sizeof message, "%s: %s (token %s, this FMU's is %s)", fn, refusal,
                 token ? token : "(null)", fcs_model.token);
        logMessage(env, fmi3Error, "logStatusError", message);
        return NULL;
    }
    cb = malloc(sizeof *cb);
    if (cb) cb->log_message = logMessage;
    inst = cb ? fcs_instance_new(instanceName, 3, fmi3_log, env, cb, loggingOn) : NULL;
    if (!inst) {
        free(cb);
        logMessage(env, fmi3Error, "logStatusError", "out of memory");
        return NULL;
    }
    inst->model_exchange = model_exchange;
    inst->fmi_state = FCS_ST_INSTANTIATED;
    return inst;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_SET_DEBUG_LOGGING);
    (void)nCategories;
    (void)categories;
    if (!inst) return fmi3Error;
    inst->logging_on = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName,
                                          fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath;
    (void)visible;
    return instantiate("fmi3InstantiateModelExchange", 1, instanceName, instantiationToken,
                       loggingOn, instanceEnvironment, logMessage, NULL);
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* a step never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    return instantiate("fmi3InstantiateCoSimulation", 0, instanceName, instantiationToken,
                       loggingOn, instanceEnvironment, logMessage,
                       eventModeUsed ? "event mode is not supported (hasEventMode=false)"
                       : nRequiredIntermediateVariables
                           ? "intermediate updates are not supported"
                           : NULL);
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)resourcePath;
    (void)visible;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    return instantiate("fmi3InstantiateScheduledExecution", 0, instanceName,
                       instantiationToken, loggingOn, instanceEnvironment, logMessage,
                       "scheduled execution is not supported by this FMU");
}

void fmi3FreeInstance(fmi3Instance instance) {
    FcsInstance *inst = instance;
    if (!inst) return;
    free((void *)inst->callbacks);
    fcs_instance_free(inst);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_ENTER_INITIALIZATION_MODE);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!inst) return fmi3Error;
    inst->start_time = inst->time = startTime;
    inst->fmi_state = FCS_ST_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_EXIT_INITIALIZATION_MODE);
    FcsStatus status;
    if (!inst) return fmi3Error;
    status = fcs_initialize(inst);
    if (status <= FCS_WARNING) inst->fmi_state = inst->model_exchange ? FCS_ST_EVENT : FCS_ST_STEP;
    return done(inst, status);
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_ENTER_EVENT_MODE);
    if (!inst) return fmi3Error;
    inst->fmi_state = FCS_ST_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_TERMINATE);
    if (!inst) return fmi3Error;
    inst->fmi_state = FCS_ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_RESET);
    if (!inst) return fmi3Error;
    fcs_instance_reset(inst);
    inst->fmi_state = FCS_ST_INSTANTIATED;
    return fmi3OK;
}

/* --- getting and setting variable values ---------------------------------------------- */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_GET_REAL);
    if (!inst) return fmi3Error;
    if (!scalar_counts(inst, "fmi3GetFloat64", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)fcs_get_real(inst, valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[],
                          size_t nValues) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_SET_REAL);
    if (!inst) return fmi3Error;
    if (!scalar_counts(inst, "fmi3SetFloat64", nValueReferences, nValues))
        return done(inst, FCS_ERROR);
    return done(inst, fcs_set_real(inst, valueReferences, nValueReferences, values,
                                   fcs_set_phase(inst)));
}

/* This FMU has Float64 variables only: any other type's value reference is unknown. */
static fmi3Status no_such_variables(fmi3Instance instance, const char *fn, size_t nvr) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_OTHER_TYPES);
    if (!inst) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    fcs_log(inst, FCS_ERROR, "logStatusError", "%s: this FMU has no variables of that type", fn);
    return fmi3Error;
}

#define NO_VARIABLES_OF_TYPE(T)                                                                 \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],   \
                          size_t nValueReferences, fmi3##T values[], size_t nValues) {         \
        (void)valueReferences;                                                                  \
        (void)values;                                                                           \
        (void)nValues;                                                                          \
        return no_such_variables(instance, "fmi3Get" #T, nValueReferences);                    \
    }                                                                                           \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],   \
                          size_t nValueReferences, const fmi3##T values[], size_t nValues) {   \
        (void)valueReferences;                                                                  \
        (void)values;                                                                           \
        (void)nValues;                                                                          \
        return no_such_variables(instance, "fmi3Set" #T, nValueReferences);                    \
    }

NO_VARIABLES_OF_TYPE(Float32)
NO_VARIABLES_OF_TYPE(Int8)
NO_VARIABLES_OF_TYPE(UInt8)
NO_VARIABLES_OF_TYPE(Int16)
NO_VARIABLES_OF_TYPE(UInt16)
NO_VARIABLES_OF_TYPE(Int32)
NO_VARIABLES_OF_TYPE(UInt32)
NO_VARIABLES_OF_TYPE(Int64)
NO_VARIABLES_OF_TYPE(UInt64)
NO_VARIABLES_OF_TYPE(Boolean)
NO_VARIABLES_OF_TYPE(String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues) {
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_such_variables(instance, "fmi3GetBinary", nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_such_variables(instance, "fmi3SetBinary", nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[]) {
    (void)valueReferences;
    (void)values;
    return no_such_variables(instance, "fmi3GetClock", nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[]) {
    (void)valueReferences;
    (void)values;
    return no_such_variables(instance, "fmi3SetClock", nValueReferences);
}

/* --- variable dependencies (given in modelDescription.xml) ---------------------------- */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies (see ModelStructure)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies (see ModelStructure)");
}

/* --- FMU state ------------------------------------------------------------------------ */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_GET_FMU_STATE);
    if (!inst) return fmi3Error;
    return done(inst, fcs_state_get(inst, FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_SET_FMU_STATE);
    if (!inst) return fmi3Error;
    return done(inst, fcs_state_set(inst, FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_FREE_FMU_STATE);
    if (!inst) return fmi3Error;
    fcs_state_free(FMUState);
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_SERIALIZED_SIZE);
    if (!inst) return fmi3Error;
    if (!FMUState || !size)
        return done(inst, fcs_null_argument(inst, "fmi3SerializedFMUStateSize", "FMUState/size"));
    *size = fcs_state_size(inst);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_SERIALIZE);
    if (!inst) return fmi3Error;
    return done(inst, fcs_state_serialize(inst, FMUState, serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_DESERIALIZE);
    if (!inst) return fmi3Error;
    return done(inst, fcs_state_deserialize(inst, serializedState, size, FMUState));
}

/* --- partial derivatives -------------------------------------------------------------- */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance,
                                        const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_DIRECTIONAL_DERIVATIVE);
    if (!inst) return fmi3Error;
    if (!scalar_counts(inst, "fmi3GetDirectionalDerivative: knowns/seed", nKnowns, nSeed) ||
        !scalar_counts(inst, "fmi3GetDirectionalDerivative: unknowns/sensitivity", nUnknowns,
                       nSensitivity))
        return done(inst, FCS_ERROR);
    return done(inst, fcs_directional_derivative(inst, unknowns, nUnknowns, knowns, nKnowns,
                                                 seed, sensitivity));
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_ADJOINT_DERIVATIVE);
    if (!inst) return fmi3Error;
    if (!scalar_counts(inst, "fmi3GetAdjointDerivative: unknowns/seed", nUnknowns, nSeed) ||
        !scalar_counts(inst, "fmi3GetAdjointDerivative: knowns/sensitivity", nKnowns,
                       nSensitivity))
        return done(inst, FCS_ERROR);
    return done(inst, fcs_adjoint_derivative(inst, unknowns, nUnknowns, knowns, nKnowns, seed,
                                             sensitivity));
}

/* --- configuration mode and clocks: not supported ------------------------------------- */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterConfigurationMode (no structural parameters)");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3ExitConfigurationMode (no structural parameters)");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal (no clocks)");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction (no clocks)");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal (no clocks)");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance,
                                const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction (no clocks)");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal (no clocks)");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction (no clocks)");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal (no clocks)");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance,
                                const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction (no clocks)");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return unsupported(instance, "fmi3EvaluateDiscreteStates (no clocked partitions)");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition (no scheduled execution)");
}

/* --- model exchange ------------------------------------------------------------------- */

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_UPDATE_DISCRETE_STATES);
    if (!inst) return fmi3Error;
    /* no events: no discrete states, no time events, nothing changes */
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = false;
    if (terminateSimulation) *terminateSimulation = false;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = false;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = false;
    if (nextEventTimeDefined) *nextEventTimeDefined = false;
    if (nextEventTime) *nextEventTime = 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_ENTER_CONTINUOUS_TIME_MODE);
    if (!inst) return fmi3Error;
    inst->fmi_state = FCS_ST_CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_COMPLETED_INTEGRATOR_STEP);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!inst) return fmi3Error;
    if (!enterEventMode || !terminateSimulation)
        return done(inst, fcs_null_argument(inst, "fmi3CompletedIntegratorStep",
                                            "enterEventMode/terminateSimulation"));
    *enterEventMode = false;
    *terminateSimulation = false;
    return done(inst, fcs_completed_step(inst));
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_SET_TIME);
    if (!inst) return fmi3Error;
    return done(inst, fcs_set_time(inst, time));
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_SET_CONTINUOUS_STATES);
    if (!inst) return fmi3Error;
    return done(inst, fcs_set_states(inst, continuousStates, nContinuousStates));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_GET_DERIVATIVES);
    if (!inst) return fmi3Error;
    return done(inst, fcs_get_state_derivatives(inst, derivatives, nContinuousStates));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_GET_EVENT_INDICATORS);
    (void)eventIndicators;
    if (!inst) return fmi3Error;
    if (nEventIndicators != 0) {
        fcs_log(inst, FCS_ERROR, "logStatusError",
                "fmi3GetEventIndicators: %zu requested, this FMU has none", nEventIndicators);
        return done(inst, FCS_ERROR);
    }
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_GET_CONTINUOUS_STATES);
    if (!inst) return fmi3Error;
    return done(inst, fcs_get_states(inst, continuousStates, nContinuousStates));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_GET_NOMINALS);
    if (!inst) return fmi3Error;
    return done(inst, fcs_get_nominals(inst, nominals, nContinuousStates));
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_GET_NUMBER_OF_EVENT_INDICATORS);
    if (!inst) return fmi3Error;
    if (!nEventIndicators)
        return done(inst, fcs_null_argument(inst, "fmi3GetNumberOfEventIndicators",
                                            "nEventIndicators"));
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_GET_NUMBER_OF_CONTINUOUS_STATES);
    if (!inst) return fmi3Error;
    if (!nContinuousStates)
        return done(inst, fcs_null_argument(inst, "fmi3GetNumberOfContinuousStates",
                                            "nContinuousStates"));
    *nContinuousStates = (size_t)inst->model->nx;
    return fmi3OK;
}

/* --- co-simulation -------------------------------------------------------------------- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterStepMode (event mode is not supported)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return unsupported(instance, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    FcsInstance *inst = fcs_enter(instance, FCS_FN_DO_STEP);
    FcsStatus status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!inst) return fmi3Error;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return done(inst, fcs_null_argument(inst, "fmi3DoStep", "an output pointer"));
    status = fcs_do_step(inst, currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = false;
    *terminateSimulation = false;
    *earlyReturn = false;
    *lastSuccessfulTime = inst->time;
    return done(inst, status);
}
