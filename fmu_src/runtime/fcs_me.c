/* Model-exchange operations; see fcs_me.h. */
#include "fcs_me.h"

#include <math.h>
#include <string.h>

/* 1 if `n` is the number of states and `array` is given; otherwise logs and returns 0. */
static int check_vector(FcsInstance *inst, const char *what, const void *array, size_t n) {
    const int nx = inst->model->nx;
    if (n != (size_t)nx) {
        fcs_log(inst, FCS_ERROR, "logStatusError", "%s: %zu values given, this FMU has %d states",
                what, n, nx);
        return 0;
    }
    if (nx > 0 && !array) {
        fcs_log(inst, FCS_ERROR, "logStatusError", "%s: null array", what);
        return 0;
    }
    return 1;
}

FcsStatus fcs_set_time(FcsInstance *inst, double t) {
    if (!isfinite(t)) {
        fcs_log(inst, FCS_ERROR, "logStatusError", "setTime: time = %g is not finite", t);
        return FCS_ERROR;
    }
    inst->time = t;
    return FCS_OK;
}

FcsStatus fcs_set_states(FcsInstance *inst, const double *x, size_t n) {
    const FcsModel *m = inst->model;
    size_t i;
    if (!check_vector(inst, "setContinuousStates", x, n)) return FCS_ERROR;
    for (i = 0; i < n; i++) {
        if (!isfinite(x[i])) {
            fcs_log(inst, FCS_ERROR, "logStatusError",
                    "setContinuousStates: %s = %g is not a finite number",
                    m->variables[FCS_X_BEGIN(m) + (int)i].name, x[i]);
            return FCS_ERROR;
        }
    }
    if (n > 0) memcpy(inst->x, x, n * sizeof(double));
    inst->outputs_stale = 1;
    return FCS_OK;
}

FcsStatus fcs_get_states(FcsInstance *inst, double *x, size_t n) {
    if (!check_vector(inst, "getContinuousStates", x, n)) return FCS_ERROR;
    if (n > 0) memcpy(x, inst->x, n * sizeof(double));
    return FCS_OK;
}

FcsStatus fcs_get_state_derivatives(FcsInstance *inst, double *xdot, size_t n) {
    FcsStatus status;
    if (!check_vector(inst, "getDerivatives", xdot, n)) return FCS_ERROR;
    status = fcs_derivatives(inst);
    if (status > FCS_WARNING) return status;
    if (n > 0) memcpy(xdot, inst->xdot, n * sizeof(double));
    return status;
}

FcsStatus fcs_get_nominals(FcsInstance *inst, double *nominal, size_t n) {
    size_t i;
    if (!check_vector(inst, "getNominalsOfContinuousStates", nominal, n)) return FCS_ERROR;
    for (i = 0; i < n; i++) nominal[i] = 1.0;
    return FCS_OK;
}

FcsStatus fcs_completed_step(FcsInstance *inst) { return fcs_update_outputs(inst); }
