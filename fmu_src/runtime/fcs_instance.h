/* One FMU instance: its value array, state vector, work memory and the shared operations
 * (set/get by value reference, initialization, one communication step).  Used by the FMI 2
 * and FMI 3 entry points alike; it knows nothing of either API's types. */
#ifndef FCS_INSTANCE_H
#define FCS_INSTANCE_H

#include "fcs_model.h"

/* Status codes, numerically equal to fmi2Status and fmi3Status. */
typedef enum { FCS_OK = 0, FCS_WARNING = 1, FCS_DISCARD = 2, FCS_ERROR = 3, FCS_FATAL = 4 } FcsStatus;

struct FcsInstance;
/* The embedded solvers' work memory, defined in fcs_solver.c. */
typedef struct FcsSolverWork FcsSolverWork;
/* Forwards one formatted message to the importer's logger. */
typedef void (*FcsLogFn)(struct FcsInstance *inst, FcsStatus status, const char *category,
                         const char *message);

/* What may be set now: decided by the FMI layer from its state machine. */
typedef enum { FCS_SET_BEFORE_INIT, FCS_SET_DURING_INIT, FCS_SET_RUNNING } FcsSetPhase;

typedef struct FcsInstance {
    const FcsModel *model;
    char *name;
    void *env;            /* importer's environment pointer, passed back to its logger */
    const void *callbacks;/* the FMI layer's callback struct (FMI 2) */
    FcsLogFn log;
    int logging_on;
    int fmi_state;        /* owned by the FMI layer */
    int model_exchange;   /* owned by the FMI layer: 1 for a model-exchange instance */
    double time;
    double start_time;
    double *values;       /* n_vars, indexed by value reference */
    double *x;            /* nx: the continuous state */
    double *xdot;         /* nx: its derivative, for der(state.*) and model exchange */
    double *y;            /* ny: outputs being evaluated, copied to values when all finite */
    double *jac;          /* (nx+ny)*(nx+nu): d[xdot; y]/d[x; u] for directional derivatives */
    int outputs_stale;    /* 1 while x, u or p changed since the outputs were computed */
    double *stage;        /* 5*nx: RK4 stages k1..k4 and the trial state */
    FcsSolverWork *solver;/* implicit solver's work memory (fcs_solver.h) */
    double *lim;          /* 3*nlim: limit rows (value, lo, hi) */
    char *limit_active;   /* nlim: 1 while a warning limit is exceeded */
    const double **arg;
    double **res;
    fcs_int *iw;
    double *w;
} FcsInstance;

FcsInstance *fcs_instance_new(const char *name, FcsLogFn log, void *env, const void *callbacks,
                              int logging_on);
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

void fcs_log(FcsInstance *inst, FcsStatus status, const char *category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

#endif
