/* The FMI state machine shared by the FMI 2 and FMI 3 layers (fmi2.c, fmi3.c): the states an
 * instance can be in, one table of the states in which each API function may be called
 * (fcs_machine.c; a function of one version only has no entry for the other), and the check
 * every API function makes first. */
#ifndef FCS_MACHINE_H
#define FCS_MACHINE_H

#include "fcs_instance.h"

enum {
    FCS_ST_INSTANTIATED = 1 << 0,
    FCS_ST_INIT = 1 << 1,       /* initialization mode */
    FCS_ST_EVENT = 1 << 2,      /* model exchange: event mode */
    FCS_ST_CONTINUOUS = 1 << 3, /* model exchange: continuous-time mode */
    FCS_ST_STEP = 1 << 4,       /* co-simulation: step complete (FMI 2), step mode (FMI 3) */
    FCS_ST_TERMINATED = 1 << 5,
    FCS_ST_ERROR = 1 << 6,      /* after an error: only get, reset and free */
    FCS_ST_ANY = (1 << 7) - 1
};

/* The API functions, one per row of the table; FMI 2 and FMI 3 names in the comments. */
typedef enum {
    FCS_FN_SET_DEBUG_LOGGING,          /* SetDebugLogging */
    FCS_FN_SETUP_EXPERIMENT,           /* fmi2SetupExperiment */
    FCS_FN_ENTER_INITIALIZATION_MODE,  /* EnterInitializationMode */
    FCS_FN_EXIT_INITIALIZATION_MODE,   /* ExitInitializationMode */
    FCS_FN_TERMINATE,                  /* Terminate */
    FCS_FN_RESET,                      /* Reset */
    FCS_FN_GET_REAL,                   /* fmi2GetReal, fmi3GetFloat64 */
    FCS_FN_SET_REAL,                   /* fmi2SetReal, fmi3SetFloat64 */
    FCS_FN_OTHER_TYPES,                /* get/set of the types this FMU has no variables of */
    FCS_FN_GET_FMU_STATE,              /* GetFMUstate, GetFMUState */
    FCS_FN_SET_FMU_STATE,
    FCS_FN_FREE_FMU_STATE,
    FCS_FN_SERIALIZED_SIZE,            /* SerializedFMUstateSize */
    FCS_FN_SERIALIZE,
    FCS_FN_DESERIALIZE,
    FCS_FN_DIRECTIONAL_DERIVATIVE,
    FCS_FN_ADJOINT_DERIVATIVE,         /* fmi3GetAdjointDerivative */
    FCS_FN_ENTER_EVENT_MODE,
    FCS_FN_UPDATE_DISCRETE_STATES,     /* fmi2NewDiscreteStates, fmi3UpdateDiscreteStates */
    FCS_FN_ENTER_CONTINUOUS_TIME_MODE,
    FCS_FN_COMPLETED_INTEGRATOR_STEP,
    FCS_FN_SET_TIME,
    FCS_FN_SET_CONTINUOUS_STATES,
    FCS_FN_GET_DERIVATIVES,            /* fmi2GetDerivatives, fmi3GetContinuousStateDerivatives */
    FCS_FN_GET_EVENT_INDICATORS,
    FCS_FN_GET_CONTINUOUS_STATES,
    FCS_FN_GET_NOMINALS,               /* GetNominalsOfContinuousStates */
    FCS_FN_GET_NUMBER_OF_EVENT_INDICATORS,   /* fmi3 */
    FCS_FN_GET_NUMBER_OF_CONTINUOUS_STATES,  /* fmi3 */
    FCS_FN_DO_STEP,
    FCS_FN_GET_REAL_STATUS,            /* fmi2GetRealStatus */
    FCS_FN_COUNT
} FcsFunctionId;

/* The instance if function `fn` of the instance's FMI version may be called in its current
 * state (and interface); otherwise logs, moves the instance to the error state and returns
 * NULL (also for a NULL instance). */
FcsInstance *fcs_enter(void *instance, FcsFunctionId fn);

/* The API name of `fn` in FMI version 2 or 3, e.g. "fmi2DoStep". */
const char *fcs_function_name(FcsFunctionId fn, int fmi_version);

/* `status`, after moving the instance to the error state if it is an error. */
FcsStatus fcs_leave(FcsInstance *inst, FcsStatus status);

/* Logs that `fn` is not supported by this FMU; FCS_ERROR. */
FcsStatus fcs_unsupported(void *instance, const char *fn);

/* Logs that `fn` got a null `argument`; FCS_ERROR. */
FcsStatus fcs_null_argument(FcsInstance *inst, const char *fn, const char *argument);

/* What fcs_set_real may set in the instance's current state. */
FcsSetPhase fcs_set_phase(const FcsInstance *inst);

#endif
