/* The FMI state machine; see fcs_machine.h. */
#include "fcs_machine.h"

/* Added to an allowed-state mask: the function belongs to one interface only. */
#define ONLY_ME (1 << 8)
#define ONLY_CS (1 << 9)

#define RUNNING (FCS_ST_EVENT | FCS_ST_CONTINUOUS | FCS_ST_STEP)
/* Where values are defined: from initialization mode on, the error state included. */
#define READABLE (FCS_ST_INIT | RUNNING | FCS_ST_TERMINATED | FCS_ST_ERROR)
#define NOT_ERROR (FCS_ST_ANY & ~FCS_ST_ERROR)
#define SETfunction_table (FCS_ST_INSTANTIATED | FCS_ST_INIT | RUNNING)
#define ME_STEPPING (ONLY_ME | FCS_ST_EVENT | FCS_ST_CONTINUOUS)

/* Per function: its name and the states it may be called in, for FMI 2 and FMI 3 (no name:
 * not a function of that version). */
static const struct {
    const char *name[2];
    int allowed[2];
} function_table[FCS_FN_COUNT] = {
    [FCS_FN_SET_DEBUG_LOGGING] = {{"fmi2SetDebugLogging", "fmi3SetDebugLogging"},
                                  {FCS_ST_ANY, FCS_ST_ANY}},
    [FCS_FN_SETUP_EXPERIMENT] = {{"fmi2SetupExperiment", NULL}, {FCS_ST_INSTANTIATED, 0}},
    [FCS_FN_ENTER_INITIALIZATION_MODE] = {{"fmi2EnterInitializationMode",
                                           "fmi3EnterInitializationMode"},
                                          {FCS_ST_INSTANTIATED, FCS_ST_INSTANTIATED}},
    [FCS_FN_EXIT_INITIALIZATION_MODE] = {{"fmi2ExitInitializationMode",
                                          "fmi3ExitInitializationMode"},
                                         {FCS_ST_INIT, FCS_ST_INIT}},
    [FCS_FN_TERMINATE] = {{"fmi2Terminate", "fmi3Terminate"}, {RUNNING, RUNNING}},
    [FCS_FN_RESET] = {{"fmi2Reset", "fmi3Reset"}, {FCS_ST_ANY, FCS_ST_ANY}},
    /* FMI 3 may read start values before initialization, FMI 2 may not */
    [FCS_FN_GET_REAL] = {{"fmi2GetReal", "fmi3GetFloat64"},
                         {READABLE, FCS_ST_INSTANTIATED | READABLE}},
    [FCS_FN_SET_REAL] = {{"fmi2SetReal", "fmi3SetFloat64"}, {SETfunction_table, SETfunction_table}},
    [FCS_FN_OTHER_TYPES] = {{"fmi2Get/Set of Integer/Boolean/String",
                             "fmi3Get/Set of types other than Float64"},
                            {FCS_ST_ANY, FCS_ST_ANY}},
    [FCS_FN_GET_FMU_STATE] = {{"fmi2GetFMUstate", "fmi3GetFMUState"}, {NOT_ERROR, NOT_ERROR}},
    [FCS_FN_SET_FMU_STATE] = {{"fmi2SetFMUstate", "fmi3SetFMUState"}, {NOT_ERROR, NOT_ERROR}},
    [FCS_FN_FREE_FMU_STATE] = {{"fmi2FreeFMUstate", "fmi3FreeFMUState"},
                               {FCS_ST_ANY, FCS_ST_ANY}},
    [FCS_FN_SERIALIZED_SIZE] = {{"fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize"},
                                {NOT_ERROR, NOT_ERROR}},
    [FCS_FN_SERIALIZE] = {{"fmi2SerializeFMUstate", "fmi3SerializeFMUState"},
                          {NOT_ERROR, NOT_ERROR}},
    [FCS_FN_DESERIALIZE] = {{"fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"},
                            {NOT_ERROR, NOT_ERROR}},
    [FCS_FN_DIRECTIONAL_DERIVATIVE] = {{"fmi2GetDirectionalDerivative",
                                        "fmi3GetDirectionalDerivative"},
                                       {RUNNING | FCS_ST_TERMINATED,
                                        RUNNING | FCS_ST_TERMINATED}},
    [FCS_FN_ADJOINT_DERIVATIVE] = {{NULL, "fmi3GetAdjointDerivative"},
                                   {0, RUNNING | FCS_ST_TERMINATED}},
    [FCS_FN_ENTER_EVENT_MODE] = {{"fmi2EnterEventMode", "fmi3EnterEventMode"},
                                 {ME_STEPPING, ME_STEPPING}},
    [FCS_FN_UPDATE_DISCRETE_STATES] = {{"fmi2NewDiscreteStates", "fmi3UpdateDiscreteStates"},
                                       {ONLY_ME | FCS_ST_EVENT, ONLY_ME | FCS_ST_EVENT}},
    [FCS_FN_ENTER_CONTINUOUS_TIME_MODE] = {{"fmi2EnterContinuousTimeMode",
                                            "fmi3EnterContinuousTimeMode"},
                                           {ONLY_ME | FCS_ST_EVENT, ONLY_ME | FCS_ST_EVENT}},
    [FCS_FN_COMPLETED_INTEGRATOR_STEP] = {{"fmi2CompletedIntegratorStep",
                                           "fmi3CompletedIntegratorStep"},
                                          {ONLY_ME | FCS_ST_CONTINUOUS,
                                           ONLY_ME | FCS_ST_CONTINUOUS}},
    [FCS_FN_SET_TIME] = {{"fmi2SetTime", "fmi3SetTime"}, {ME_STEPPING, ME_STEPPING}},
    [FCS_FN_SET_CONTINUOUS_STATES] = {{"fmi2SetContinuousStates", "fmi3SetContinuousStates"},
                                      {ME_STEPPING, ME_STEPPING}},
    [FCS_FN_GET_DERIVATIVES] = {{"fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives"},
                                {ME_STEPPING | FCS_ST_TERMINATED,
                                 ME_STEPPING | FCS_ST_TERMINATED}},
    [FCS_FN_GET_EVENT_INDICATORS] = {{"fmi2GetEventIndicators", "fmi3GetEventIndicators"},
                                     {ONLY_ME | READABLE, ONLY_ME | READABLE}},
    [FCS_FN_GET_CONTINUOUS_STATES] = {{"fmi2GetContinuousStates", "fmi3GetContinuousStates"},
                                      {ONLY_ME | READABLE, ONLY_ME | READABLE}},
    [FCS_FN_GET_NOMINALS] = {{"fmi2GetNominalsOfContinuousStates",
                              "fmi3GetNominalsOfContinuousStates"},
                             {ONLY_ME | NOT_ERROR, ONLY_ME | NOT_ERROR}},
    [FCS_FN_GET_NUMBER_OF_EVENT_INDICATORS] = {{NULL, "fmi3GetNumberOfEventIndicators"},
                                               {0, FCS_ST_ANY}},
    [FCS_FN_GET_NUMBER_OF_CONTINUOUS_STATES] = {{NULL, "fmi3GetNumberOfContinuousStates"},
                                                {0, FCS_ST_ANY}},
    [FCS_FN_DO_STEP] = {{"fmi2DoStep", "fmi3DoStep"},
                        {ONLY_CS | FCS_ST_STEP, ONLY_CS | FCS_ST_STEP}},
    [FCS_FN_GET_REAL_STATUS] = {{"fmi2GetRealStatus", NULL}, {ONLY_CS | FCS_ST_ANY, 0}},
};

static int column(int fmi_version) { return fmi_version == 3 ? 1 : 0; }

const char *fcs_function_name(FcsFunctionId fn, int fmi_version) {
    const char *name = function_table[fn].name[column(fmi_version)];
    return name ? name : "(not a function of this FMI version)";
}

FcsInstance *fcs_enter(void *instance, FcsFunctionId fn) {
    FcsInstance *inst = instance;
    int allowed;
    if (!inst) return NULL;
    allowed = function_table[fn].allowed[column(inst->fmi_version)];
    if ((allowed & ONLY_ME && !inst->model_exchange) ||
        (allowed & ONLY_CS && inst->model_exchange)) {
        fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR, "%s is not a function of a %s instance",
                fcs_function_name(fn, inst->fmi_version),
                inst->model_exchange ? "model-exchange" : "co-simulation");
        inst->fmi_state = FCS_ST_ERROR;
        return NULL;
    }
    if (!(inst->fmi_state & allowed)) {
        fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR,
                "%s must not be called in the current state",
                fcs_function_name(fn, inst->fmi_version));
        inst->fmi_state = FCS_ST_ERROR;
        return NULL;
    }
    return inst;
}

FcsStatus fcs_leave(FcsInstance *inst, FcsStatus status) {
    if (status >= FCS_ERROR) inst->fmi_state = FCS_ST_ERROR;
    return status;
}

FcsStatus fcs_unsupported(void *instance, const char *fn) {
    FcsInstance *inst = instance;
    if (inst) fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR, "%s is not supported by this FMU", fn);
    return FCS_ERROR;
}

FcsStatus fcs_null_argument(FcsInstance *inst, const char *fn, const char *argument) {
    fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR, "%s: argument %s must not be NULL", fn,
            argument);
    return FCS_ERROR;
}

FcsSetPhase fcs_set_phase(const FcsInstance *inst) {
    switch (inst->fmi_state) {
    case FCS_ST_INSTANTIATED: return FCS_SET_BEFORE_INIT;
    case FCS_ST_INIT: return FCS_SET_DURING_INIT;
    default: return FCS_SET_RUNNING;
    }
}

#undef ONLY_ME
#undef ONLY_CS
#undef RUNNING
#undef READABLE
#undef NOT_ERROR
#undef SETTABLE
#undef ME_STEPPING
