/* Directional and adjoint derivatives; see fcs_partials.h. */
#include "fcs_partials.h"

#include <math.h>

/* The Jacobian row of unknown `vr` (a state derivative or an output), or -1 (logged). */
static int row_of(FcsInstance *inst, unsigned int vr) {
    const FcsModel *m = inst->model;
    if (vr >= (unsigned int)FCS_DX_BEGIN(m) && vr < (unsigned int)m->n_vars)
        return (int)vr - FCS_DX_BEGIN(m);
    if (vr >= (unsigned int)FCS_OUT_BEGIN(m) && vr < (unsigned int)FCS_X_BEGIN(m))
        return m->nx + (int)vr - FCS_OUT_BEGIN(m);
    fcs_log(inst, FCS_ERROR, "logStatusError",
            "partial derivatives: unknown vr %u (%s) is not an output or a state derivative", vr,
            vr < (unsigned int)m->n_vars ? m->variables[vr].name : "no such variable");
    return -1;
}

/* The Jacobian column of known `vr` (a state or an input), or -1 (logged). */
static int column_of(FcsInstance *inst, unsigned int vr) {
    const FcsModel *m = inst->model;
    if (vr >= (unsigned int)FCS_X_BEGIN(m) && vr < (unsigned int)FCS_DX_BEGIN(m))
        return (int)vr - FCS_X_BEGIN(m);
    if (vr >= (unsigned int)FCS_IN_BEGIN(m) && vr < (unsigned int)FCS_OUT_BEGIN(m))
        return m->nx + (int)vr - FCS_IN_BEGIN(m);
    fcs_log(inst, FCS_ERROR, "logStatusError",
            "partial derivatives: known vr %u (%s) is not a state or an input", vr,
            vr < (unsigned int)m->n_vars ? m->variables[vr].name : "no such variable");
    return -1;
}

/* inst->jac = [d xdot / d [x; u] (nx rows); d y / d [x; u] (ny rows)], each dense and
 * column-major, at the current x, u, p: the first block whole (fcs_plant_jac_rhs), of the
 * second only the columns of `known` (one forward derivative of the outputs each). */
static void jacobians(FcsInstance *inst, const unsigned int *known, size_t n_known) {
    const FcsModel *m = inst->model;
    double *outputs = inst->jac + (size_t)m->nx * (size_t)(m->nx + m->nu);
    size_t j;
    fcs_plant_jac_rhs(&inst->plant, inst->x, inst->jac);
    for (j = 0; j < n_known; j++) {
        const int col = column_of(inst, known[j]);
        inst->seed[col] = 1.0;
        fcs_plant_eval(&inst->plant, &m->fwd_outputs, inst->x, inst->plant.u, inst->plant.p,
                       inst->seed, outputs + (size_t)col * (size_t)m->ny);
        inst->seed[col] = 0.0;
    }
}

static double entry(const FcsInstance *inst, int row, int col) {
    const FcsModel *m = inst->model;
    if (row < m->nx) return inst->jac[(size_t)col * (size_t)m->nx + (size_t)row];
    return inst->jac[(size_t)m->nx * (size_t)(m->nx + m->nu) + (size_t)col * (size_t)m->ny +
                     (size_t)(row - m->nx)];
}

/* Checks the arguments, evaluates the Jacobians, then accumulates J v (adjoint = 0) or
 * v^T J (adjoint = 1) into `sensitivity`. */
static FcsStatus partials(FcsInstance *inst, int adjoint, const unsigned int *unknown,
                          size_t n_unknown, const unsigned int *known, size_t n_known,
                          const double *seed, double *sensitivity) {
    const size_t n_seed = adjoint ? n_unknown : n_known;
    const size_t n_out = adjoint ? n_known : n_unknown;
    size_t i, j;
    if ((n_unknown && !unknown) || (n_known && !known) || (n_seed && !seed) ||
        (n_out && !sensitivity)) {
        fcs_log(inst, FCS_ERROR, "logStatusError", "partial derivatives: null argument");
        return FCS_ERROR;
    }
    for (i = 0; i < n_unknown; i++)
        if (row_of(inst, unknown[i]) < 0) return FCS_ERROR;
    for (j = 0; j < n_known; j++)
        if (column_of(inst, known[j]) < 0) return FCS_ERROR;
    jacobians(inst, known, n_known);
    for (i = 0; i < n_out; i++) sensitivity[i] = 0.0;
    for (i = 0; i < n_unknown; i++) {
        const int row = row_of(inst, unknown[i]);
        for (j = 0; j < n_known; j++) {
            const double d = entry(inst, row, column_of(inst, known[j]));
            if (adjoint)
                sensitivity[j] += seed[i] * d;
            else
                sensitivity[i] += d * seed[j];
        }
    }
    for (i = 0; i < n_out; i++) {
        if (!isfinite(sensitivity[i])) {
            const unsigned int vr = adjoint ? known[i] : unknown[i];
            fcs_log(inst, FCS_ERROR, "logStatusError",
                    "partial derivatives: the sensitivity of %s is %g at t = %g s",
                    inst->model->variables[vr].name, sensitivity[i], inst->time);
            return FCS_ERROR;
        }
    }
    return FCS_OK;
}

FcsStatus fcs_directional_derivative(FcsInstance *inst, const unsigned int *unknown,
                                     size_t n_unknown, const unsigned int *known,
                                     size_t n_known, const double *seed, double *sensitivity) {
    return partials(inst, 0, unknown, n_unknown, known, n_known, seed, sensitivity);
}

FcsStatus fcs_adjoint_derivative(FcsInstance *inst, const unsigned int *unknown,
                                 size_t n_unknown, const unsigned int *known, size_t n_known,
                                 const double *seed, double *sensitivity) {
    return partials(inst, 1, unknown, n_unknown, known, n_known, seed, sensitivity);
}
