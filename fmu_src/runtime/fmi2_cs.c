/* FMI 2.0 co-simulation entry points over the shared instance (fcs_instance.h).
 * Every function checks its instance and the FMI state machine first. */
#include "fmi2Functions.h"
#include "fcs_instance.h"

#include <string.h>

enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_STEP_COMPLETE = 1 << 2,
    ST_STEP_FAILED = 1 << 3,
    ST_TERMINATED = 1 << 4,
    ST_ERROR = 1 << 5,
    ST_ANY = 0x3f
};

static void fmi2_log(FcsInstance *inst, FcsStatus status, const char *category,
                     const char *message) {
    const fmi2CallbackFunctions *cb = inst->callbacks;
    if (cb && cb->logger)
        cb->logger(cb->componentEnvironment, inst->name, (fmi2Status)status, category, "%s",
                   message);
}

/* Returns the instance if `c` may call `fn` in its current state, else NULL (logged). */
static FcsInstance *enter(fmi2Component c, const char *fn, int allowed) {
    FcsInstance *inst = c;
    if (!inst) return NULL;
    if (!(inst->fmi_state & allowed)) {
        fcs_log(inst, FCS_ERROR, "logStatusError", "%s must not be called in the current state",
                fn);
        inst->fmi_state = ST_ERROR;
        return NULL;
    }
    return inst;
}

/* An error status moves the instance to the error state. */
static fmi2Status leave(FcsInstance *inst, FcsStatus status) {
    if (status >= FCS_ERROR) inst->fmi_state = ST_ERROR;
    return (fmi2Status)status;
}

static fmi2Status unsupported(fmi2Component c, const char *fn) {
    FcsInstance *inst = c;
    if (!inst) return fmi2Error;
    fcs_log(inst, FCS_ERROR, "logStatusError", "%s is not supported by this FMU", fn);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    FcsInstance *inst;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    if (!instanceName || !instanceName[0]) {
        functions->logger(functions->componentEnvironment, "", fmi2Error, "logStatusError",
                          "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError",
                          "fmi2Instantiate: this FMU supports co-simulation only");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, fcs_model.token) != 0) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "fmi2Instantiate: GUID %s does not match %s",
                          fmuGUID ? fmuGUID : "(null)", fcs_model.token);
        return NULL;
    }
    inst = fcs_instance_new(instanceName, fmi2_log, functions->componentEnvironment, functions,
                            loggingOn);
    if (!inst) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "fmi2Instantiate: out of memory");
        return NULL;
    }
    inst->fmi_state = ST_INSTANTIATED;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) { fcs_instance_free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    FcsInstance *inst = enter(c, "fmi2SetDebugLogging", ST_ANY);
    (void)nCategories;
    (void)categories;
    if (!inst) return fmi2Error;
    inst->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    FcsInstance *inst = enter(c, "fmi2SetupExperiment", ST_INSTANTIATED);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!inst) return fmi2Error;
    inst->start_time = inst->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    FcsInstance *inst = enter(c, "fmi2EnterInitializationMode", ST_INSTANTIATED);
    if (!inst) return fmi2Error;
    inst->fmi_state = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    FcsInstance *inst = enter(c, "fmi2ExitInitializationMode", ST_INIT);
    FcsStatus status;
    if (!inst) return fmi2Error;
    status = fcs_initialize(inst);
    if (status <= FCS_WARNING) inst->fmi_state = ST_STEP_COMPLETE;
    return leave(inst, status);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    FcsInstance *inst = enter(c, "fmi2Terminate", ST_STEP_COMPLETE | ST_STEP_FAILED);
    if (!inst) return fmi2Error;
    inst->fmi_state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    FcsInstance *inst = enter(c, "fmi2Reset", ST_ANY);
    if (!inst) return fmi2Error;
    fcs_instance_reset(inst);
    inst->fmi_state = ST_INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    FcsInstance *inst = enter(c, "fmi2GetReal",
                              ST_INIT | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED |
                                  ST_ERROR);
    if (!inst) return fmi2Error;
    return (fmi2Status)fcs_get_real(inst, vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    FcsInstance *inst = enter(c, "fmi2SetReal", ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE);
    FcsSetPhase phase;
    if (!inst) return fmi2Error;
    phase = inst->fmi_state == ST_INSTANTIATED ? FCS_SET_BEFORE_INIT
            : inst->fmi_state == ST_INIT       ? FCS_SET_DURING_INIT
                                               : FCS_SET_RUNNING;
    return leave(inst, fcs_set_real(inst, vr, nvr, value, phase));
}

/* This FMU has Real variables only: any other type's value reference is unknown. */
static fmi2Status no_such_variables(fmi2Component c, const char *fn, size_t nvr) {
    FcsInstance *inst = enter(c, fn, ST_ANY);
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
    (void)FMUstate;
    return unsupported(c, "fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte state[],
                                 size_t size) {
    (void)FMUstate;
    (void)state;
    (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                        size_t nUnknown, const fmi2ValueReference vKnown[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown;
    (void)nUnknown;
    (void)vKnown;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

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
    FcsInstance *inst = enter(c, "fmi2DoStep", ST_STEP_COMPLETE);
    FcsStatus status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!inst) return fmi2Error;
    status = fcs_do_step(inst, currentCommunicationPoint, communicationStepSize);
    return leave(inst, status);
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    FcsInstance *inst = enter(c, "fmi2GetRealStatus", ST_ANY);
    if (!inst || !value) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return unsupported(c, "fmi2GetRealStatus(kind)");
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
