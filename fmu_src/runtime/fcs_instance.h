/* One FMU instance: its value array, state vector, work memory and the shared operations
 * (set/get by value reference, initialization, one communication step).  Used by the FMI 2
 * and FMI 3 entry points alike; it knows nothing of either API's types.
 *
 * Layers, each header including only those below it:
 *   fcs_model.h (generated tables)  fcs_log.h (status, logger)  fcs_linalg.h
 *   fcs_plant.h (evaluating the generated functions)
 *   fcs_resolution.h, fcs_solver.h (the embedded solvers; they see FcsPlant, not the instance)
 *   fcs_instance.h
 *   fcs_machine.h, fcs_me.h, fcs_state.h, fcs_partials.h
 *   fmi2.c | fmi3.c */
#ifndef FCS_INSTANCE_H
#define FCS_INSTANCE_H

#include "fcs_log.h"
#include "fcs_model.h"
#include "fcs_plant.h"
#include "fcs_solver.h"

struct FcsInstance;
/* Forwards one formatted message to the importer's logger (the FMI layer's callback). */
typedef void (*FcsLogFn)(struct FcsInstance *inst, FcsStatus status, const char *category,
                         const char *message);

/* What may be set now: decided by the FMI layer from its state machine. */
typedef enum { FCS_SET_BEFORE_INIT, FCS_SET_DURING_INIT, FCS_SET_RUNNING } FcsSetPhase;

typedef struct FcsInstance {
    const FcsModel *model;
    char *name;
    void *env;            /* importer's environment pointer, passed back to its logger */
    const void *callbacks;/* the FMI layer's callback struct */
    FcsLogFn log;
    FcsLogger logger;     /* the runtime's logger: debug messages only while logging_on */
    int logging_on;
    int fmi_version;      /* 2 or 3: the FMI layer's */
    int fmi_state;        /* owned by the FMI layer */
    int model_exchange;   /* owned by the FMI layer: 1 for a model-exchange instance */
    double time;
    double start_time;
    double *values;       /* n_vars, indexed by value reference */
    double *x;            /* nx: the continuous state */
    double *xdot;         /* nx: its derivative, for der(state.*) and model exchange */
    double *y;            /* ny: outputs being evaluated, copied to values when all finite */
    double *jac;          /* (nx+ny)*(nx+nu): d[xdot; y]/d[x; u] for directional derivatives */
    double *seed;         /* nx+nu: zero but for the one column being derived (fcs_partials) */
    int outputs_stale;    /* 1 while x, u or p changed since the outputs were computed */
    FcsPlant plant;       /* the generated functions at this instance's values */
    FcsSolver *solver;    /* the embedded solvers' work memory */
    double *lim;          /* 3*nlim: limit rows (value, lo, hi) */
    char *limit_active;   /* nlim: 1 while a warning limit is exceeded */
} FcsInstance;

FcsInstance *fcs_instance_new(const char *name, int fmi_version, FcsLogFn log, void *env,
                              const void *callbacks, int logging_on);
void fcs_instance_free(FcsInstance *inst);
void fcs_instance_reset(FcsInstance *inst);

FcsStatus fcs_set_real(FcsInstance *inst, const unsigned int *vr, size_t n, const double *value,
                       FcsSetPhase phase);
FcsStatus fcs_get_real(FcsInstance *inst, const unsigned int *vr, size_t n, double *value);
/* Check parameters, compute x(0) from them, compute the outputs. */
FcsStatus fcs_initialize(FcsInstance *inst);
/* Integrate from `t` to `t + h` with inputs held; recompute outputs; check ranges. */
FcsStatus fcs_do_step(FcsInstance *inst, double t, double h);
/* inst->xdot = rhs(x, u, p); an error naming the derivative if it is not finite. */
FcsStatus fcs_derivatives(FcsInstance *inst);
/* Outputs from the current x, u, p, then the state and physical-range checks. */
FcsStatus fcs_update_outputs(FcsInstance *inst);

/* fcs_logf through the instance's logger. */
#define fcs_log(inst, ...) fcs_logf(&(inst)->logger, __VA_ARGS__)

#endif
