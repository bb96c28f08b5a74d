/* FMI 2.0 entry points, co-simulation and model exchange, over the shared instance
 * (fcs_instance.h).  Every function checks its instance and the state machine first
 * (fcs_enter); an error moves the instance to the error state (fcs_leave). */
#include "fmi2Functions.h"
#include "fcs_machine.h"
#include "fcs_me.h"
#include "fcs_partials.h"
#include "fcs_state.h"

#include <string.h>

static void fmi2_log(FcsInstance *inst, FcsStatus status, const char *category,
                     const char *message) {
    const fmi2CallbackFunctions *cb = inst->callbacks;
    if (cb && cb->logger)
        cb->logger(cb->componentEnvironment, inst->name, (fmi2Status)status, category, "%s",
                   message);
}

static fmi2Status done(FcsInstance *inst, FcsStatus status) {
    return (fmi2Status)fcs_leave(inst, status);
}

static fmi2Status unsupported(fmi2Component c, const char *fn) {
    return (fmi2Status)fcs_unsupported(c, fn);
}

/* --- common functions ----------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    FcsInstance *inst;
    const char *error = NULL;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    if (!instanceName || !instanceName[0])
        error = "fmi2Instantiate: instanceName must be a non-empty string";
    else if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange)
        error = "fmi2Instantiate: fmuType must be fmi2ModelExchange or fmi2CoSimulation";
    else if (!fmuGUID || strcmp(fmuGUID, fcs_model.token) != 0)
        error = "fmi2Instantiate: the GUID does not match this FMU's";
    if (error) {
        functions->logger(functions->componentEnvironment, instanceName ? instanceName : "",
                          fmi2Error, "logStatusError", "%s (GUID %s, expected %s)", error,
                          fmuGUID ? fmuGUID : "(null)", fcs_model.token);
        return NULL;
    }
    inst = fcs_instance_new(instanceName, 2, fmi2_log, functions->componentEnvironment,
                            functions, loggingOn);
    if (!inst) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "fmi2Instantiate: out of memory");
        return NULL;
    }
    inst->model_exchange = fmuType == fmi2ModelExchange;
    inst->fmi_state = FCS_ST_INSTANTIATED;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) { fcs_instance_free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_SET_DEBUG_LOGGING);
    (void)nCategories;
    (void)categories;
    if (!inst) return fmi2Error;
    inst->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_SETUP_EXPERIMENT);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!inst) return fmi2Error;
    inst->start_time = inst->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_ENTER_INITIALIZATION_MODE);
    if (!inst) return fmi2Error;
    inst->fmi_state = FCS_ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_EXIT_INITIALIZATION_MODE);
    FcsStatus status;
    if (!inst) return fmi2Error;
    status = fcs_initialize(inst);
    if (status <= FCS_WARNING) inst->fmi_state = inst->model_exchange ? FCS_ST_EVENT : FCS_ST_STEP;
    return done(inst, status);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_TERMINATE);
    if (!inst) return fmi2Error;
    inst->fmi_state = FCS_ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_RESET);
    if (!inst) return fmi2Error;
    fcs_instance_reset(inst);
    inst->fmi_state = FCS_ST_INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_GET_REAL);
    if (!inst) return fmi2Error;
    return (fmi2Status)fcs_get_real(inst, vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_SET_REAL);
    if (!inst) return fmi2Error;
    return done(inst, fcs_set_real(inst, vr, nvr, value, fcs_set_phase(inst)));
}

/* This FMU has Real variables only: any other type's value reference is unknown. */
static fmi2Status no_such_variables(fmi2Component c, const char *fn, size_t nvr) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_OTHER_TYPES);
    if (!inst) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    fcs_log(inst, FCS_ERROR, "logStatusError", "%s: this FMU has no variables of that type", fn);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return no_such_variables(c, "fmi2GetInteger", nvr);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return no_such_variables(c, "fmi2GetBoolean", nvr);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr;
    (void)value;
    return no_such_variables(c, "fmi2GetString", nvr);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return no_such_variables(c, "fmi2SetInteger", nvr);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return no_such_variables(c, "fmi2SetBoolean", nvr);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr;
    (void)value;
    return no_such_variables(c, "fmi2SetString", nvr);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_GET_FMU_STATE);
    if (!inst) return fmi2Error;
    return done(inst, fcs_state_get(inst, FMUstate));
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_SET_FMU_STATE);
    if (!inst) return fmi2Error;
    return done(inst, fcs_state_set(inst, FMUstate));
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_FREE_FMU_STATE);
    if (!inst) return fmi2Error;
    fcs_state_free(FMUstate);
    return fmi2OK;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_SERIALIZED_SIZE);
    if (!inst) return fmi2Error;
    if (!FMUstate || !size)
        return done(inst, fcs_null_argument(inst, "fmi2SerializedFMUstateSize", "FMUstate/size"));
    *size = fcs_state_size(inst);
    return fmi2OK;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte state[],
                                 size_t size) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_SERIALIZE);
    if (!inst) return fmi2Error;
    return done(inst, fcs_state_serialize(inst, FMUstate, (unsigned char *)state, size));
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_DESERIALIZE);
    if (!inst) return fmi2Error;
    return done(inst, fcs_state_deserialize(inst, (const unsigned char *)serializedState, size,
                                            FMUstate));
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                        size_t nUnknown, const fmi2ValueReference vKnown[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_DIRECTIONAL_DERIVATIVE);
    if (!inst) return fmi2Error;
    return done(inst, fcs_directional_derivative(inst, vUnknown, nUnknown, vKnown, nKnown,
                                                 dvKnown, dvUnknown));
}

/* --- model exchange ------------------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_ENTER_EVENT_MODE);
    if (!inst) return fmi2Error;
    inst->fmi_state = FCS_ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_UPDATE_DISCRETE_STATES);
    if (!inst) return fmi2Error;
    if (!eventInfo)
        return done(inst, fcs_null_argument(inst, "fmi2NewDiscreteStates", "eventInfo"));
    /* no events: no discrete states, no time events, nothing changes */
    memset(eventInfo, 0, sizeof *eventInfo);
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_ENTER_CONTINUOUS_TIME_MODE);
    if (!inst) return fmi2Error;
    inst->fmi_state = FCS_ST_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_COMPLETED_INTEGRATOR_STEP);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!inst) return fmi2Error;
    if (!enterEventMode || !terminateSimulation)
        return done(inst, fcs_null_argument(inst, "fmi2CompletedIntegratorStep",
                                            "enterEventMode/terminateSimulation"));
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return done(inst, fcs_completed_step(inst));
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_SET_TIME);
    if (!inst) return fmi2Error;
    return done(inst, fcs_set_time(inst, time));
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_SET_CONTINUOUS_STATES);
    if (!inst) return fmi2Error;
    return done(inst, fcs_set_states(inst, x, nx));
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_GET_DERIVATIVES);
    if (!inst) return fmi2Error;
    return done(inst, fcs_get_state_derivatives(inst, derivatives, nx));
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_GET_EVENT_INDICATORS);
    (void)eventIndicators;
    if (!inst) return fmi2Error;
    if (ni != 0) {
        fcs_log(inst, FCS_ERROR, "logStatusError",
                "fmi2GetEventIndicators: %zu requested, this FMU has none", ni);
        return done(inst, FCS_ERROR);
    }
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_GET_CONTINUOUS_STATES);
    if (!inst) return fmi2Error;
    return done(inst, fcs_get_states(inst, x, nx));
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[],
                                             size_t nx) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_GET_NOMINALS);
    if (!inst) return fmi2Error;
    return done(inst, fcs_get_nominals(inst, x_nominal, nx));
}

/* --- co-simulation -------------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_DO_STEP);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!inst) return fmi2Error;
    return done(inst, fcs_do_step(inst, currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    FcsInstance *inst = fcs_enter(c, FCS_FN_GET_REAL_STATUS);
    if (!inst) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || !value)
        return unsupported(c, "fmi2GetRealStatus other than fmi2LastSuccessfulTime");
    *value = inst->time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}
