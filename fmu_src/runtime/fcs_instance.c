/* Shared instance operations; see fcs_instance.h. */
#include "fcs_instance.h"
#include "fcs_discrete.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The runtime's messages to the FMI layer's logger: errors and advisories always, debug
 * messages (status OK in another category) only while debug logging is on. */
static void instance_emit(void *ctx, FcsStatus status, const char *category, const char *message) {
    FcsInstance *inst = ctx;
    if (!inst->log) return;
    if (status == FCS_OK && !inst->logging_on && strcmp(category, FCS_CATEGORY_WARNING) != 0)
        return;
    inst->log(inst, status, category, message);
}

static FcsStatus eval_outputs(FcsInstance *inst);

static int strict(const FcsInstance *inst) {
    return inst->values[FCS_P_END(inst->model) + FCS_RUNTIME_STRICT] != 0.0;
}

FcsInstance *fcs_instance_new(const char *name, int fmi_version, FcsLogFn log, void *env,
                              const void *callbacks, int logging_on) {
    const FcsModel *m = &fcs_model;
    FcsInstance *inst = calloc(1, sizeof *inst);
    int plant_ok;
    if (!inst) return NULL;
    inst->model = m;
    inst->log = log;
    inst->logger.emit = instance_emit;
    inst->logger.ctx = inst;
    inst->env = env;
    inst->callbacks = callbacks;
    inst->logging_on = logging_on;
    inst->fmi_version = fmi_version;
    inst->name = malloc(strlen(name ? name : "") + 1);
    inst->values = calloc((size_t)m->n_vars, sizeof(double));
    inst->x = calloc((size_t)m->nx + 1, sizeof(double));
    inst->xdot = calloc((size_t)m->nx + 1, sizeof(double));
    inst->y = calloc((size_t)m->ny + 1, sizeof(double));
    inst->jac = calloc((size_t)(m->nx + m->ny) * (size_t)(m->nx + m->nu) + 1, sizeof(double));
    inst->seed = calloc((size_t)(m->nx + m->nu) + 1, sizeof(double));
    inst->solver = fcs_solver_new(m);
    inst->lim = calloc(3 * (size_t)m->nlim + 1, sizeof(double));
    inst->limit_active = calloc((size_t)m->nlim + 1, 1);
    plant_ok = inst->values && fcs_plant_init(&inst->plant, m, inst->values);
    if (!inst->name || !inst->values || !inst->x || !inst->xdot || !inst->y || !inst->jac ||
        !inst->seed || !inst->solver || !inst->lim || !inst->limit_active || !plant_ok) {
        fcs_instance_free(inst);
        return NULL;
    }
    strcpy(inst->name, name ? name : "");
    fcs_instance_reset(inst);
    return inst;
}

void fcs_instance_free(FcsInstance *inst) {
    if (!inst) return;
    free(inst->name);
    free(inst->values);
    free(inst->x);
    free(inst->xdot);
    free(inst->y);
    free(inst->jac);
    free(inst->seed);
    fcs_solver_free(inst->solver);
    fcs_plant_release(&inst->plant);
    free(inst->lim);
    free(inst->limit_active);
    free(inst);
}

void fcs_instance_reset(FcsInstance *inst) {
    const FcsModel *m = inst->model;
    int i;
    for (i = 0; i < m->n_vars; i++) inst->values[i] = m->variables[i].start;
    memset(inst->x, 0, (size_t)m->nx * sizeof(double));
    memset(inst->limit_active, 0, (size_t)m->nlim + 1);
    fcs_solver_reset(inst->solver);
    inst->outputs_stale = 0;
    inst->time = inst->start_time = 0.0;
}

/* 1 if `value` is allowed for variable `v` (finite, inside its range); otherwise logs why. */
static int check_value(FcsInstance *inst, const FcsVariable *v, double value) {
    if (!isfinite(value)) {
        fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR, "%s = %g is not a finite number", v->name,
                value);
        return 0;
    }
    if (value < v->lower || value > v->upper || (v->integer && value != floor(value))) {
        fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR, "%s = %.15g is out of range: expected %s",
                v->name, value, v->expected);
        return 0;
    }
    return 1;
}

/* 1 if parameter `vr` and its true-plant deviation (either may be `vr`) would add up to a
 * value inside the parameter's range, with `vr` set to `value`; otherwise logs why. */
static int check_true_value(FcsInstance *inst, int vr, double value) {
    const FcsModel *m = inst->model;
    const FcsVariable *v = &m->variables[vr];
    const int base = v->deviation_of ? v->deviation_of : vr;
    const int delta = v->deviation_of ? vr : v->deviation;
    const FcsVariable *b = &m->variables[base];
    double p, dp, total;
    if (!delta) return 1;
    p = base == vr ? value : inst->values[base];
    dp = delta == vr ? value : inst->values[delta];
    total = p + dp;
    if (total >= b->lower && total <= b->upper) return 1;
    fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR,
            "%s + %s = %.15g is out of range: expected %s (%s = %.15g, %s = %.15g)", b->name,
            m->variables[delta].name, total, b->expected, b->name, p, m->variables[delta].name,
            dp);
    return 0;
}

static int settable(const FcsVariable *v, FcsSetPhase phase) {
    switch (v->causality) {
    case FCS_INPUT: return 1;
    case FCS_PARAMETER: return phase != FCS_SET_RUNNING || v->variability == FCS_TUNABLE;
    default: return 0;
    }
}

FcsStatus fcs_set_real(FcsInstance *inst, const unsigned int *vr, size_t n, const double *value,
                       FcsSetPhase phase) {
    const FcsModel *m = inst->model;
    size_t i;
    if (n > 0 && (!vr || !value)) {
        fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR, "set: null value-reference or value array");
        return FCS_ERROR;
    }
    for (i = 0; i < n; i++) {
        const FcsVariable *v;
        if (vr[i] >= (unsigned int)m->n_vars) {
            fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR, "set: unknown value reference %u",
                    vr[i]);
            return FCS_ERROR;
        }
        v = &m->variables[vr[i]];
        if (!settable(v, phase)) {
            fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR, "set: %s (vr %u) cannot be set %s",
                    v->name, vr[i],
                    phase == FCS_SET_RUNNING ? "after initialization" : "by the importer");
            return FCS_ERROR;
        }
        if (!check_value(inst, v, value[i])) return FCS_ERROR;
        /* before the end of initialization the pair is checked by fcs_initialize */
        if (phase == FCS_SET_RUNNING && v->causality == FCS_PARAMETER &&
            !check_true_value(inst, (int)vr[i], value[i]))
            return FCS_ERROR;
        inst->values[vr[i]] = value[i];
        /* before the end of initialization the outputs are not computed yet */
        if (phase == FCS_SET_RUNNING) inst->outputs_stale = 1;
    }
    return FCS_OK;
}

FcsStatus fcs_get_real(FcsInstance *inst, const unsigned int *vr, size_t n, double *value) {
    const FcsModel *m = inst->model;
    int have_xdot = 0;
    size_t i;
    if (n > 0 && (!vr || !value)) {
        fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR, "get: null value-reference or value array");
        return FCS_ERROR;
    }
    for (i = 0; i < n; i++) {
        const unsigned int r = vr[i];
        if (r >= (unsigned int)m->n_vars) {
            fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR, "get: unknown value reference %u", r);
            return FCS_ERROR;
        }
        if (r >= (unsigned int)FCS_OUT_BEGIN(m) && r < (unsigned int)FCS_X_BEGIN(m) &&
            inst->outputs_stale && eval_outputs(inst) > FCS_WARNING)
            return FCS_ERROR;
        if (r >= (unsigned int)FCS_DX_BEGIN(m) && !have_xdot) {
            if (fcs_derivatives(inst) > FCS_WARNING) return FCS_ERROR;
            have_xdot = 1;
        }
        value[i] = r == 0                               ? inst->time
                   : r >= (unsigned int)FCS_DX_BEGIN(m) ? inst->xdot[r - FCS_DX_BEGIN(m)]
                   : r >= (unsigned int)FCS_X_BEGIN(m)  ? inst->x[r - FCS_X_BEGIN(m)]
                                                        : inst->values[r];
    }
    return FCS_OK;
}

/* The outputs at the current x, u, p into the value array; an error naming the first one
 * that is not finite, the outputs then keeping their previous values. */
static FcsStatus eval_outputs(FcsInstance *inst) {
    const FcsModel *m = inst->model;
    int i;
    fcs_plant_eval(&inst->plant, &m->outputs, inst->x, inst->plant.u, inst->plant.p, NULL,
                   inst->y);
    for (i = 0; i < m->ny; i++) {
        if (!isfinite(inst->y[i])) {
            fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR,
                    "output %s = %g at t = %g s: the state or the parameters are outside the "
                    "model's domain", m->variables[FCS_OUT_BEGIN(m) + i].name, inst->y[i],
                    inst->time);
            return FCS_ERROR;
        }
    }
    memcpy(inst->values + FCS_OUT_BEGIN(m), inst->y, (size_t)m->ny * sizeof(double));
    inst->outputs_stale = 0;
    return FCS_OK;
}

FcsStatus fcs_derivatives(FcsInstance *inst) {
    const FcsModel *m = inst->model;
    int i;
    fcs_plant_rhs(&inst->plant, inst->x, inst->xdot);
    for (i = 0; i < m->nx; i++) {
        if (!isfinite(inst->xdot[i])) {
            fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR,
                    "%s = %g at t = %g s: the right-hand side is not finite at this state",
                    m->variables[FCS_DX_BEGIN(m) + i].name, inst->xdot[i], inst->time);
            return FCS_ERROR;
        }
    }
    return FCS_OK;
}

FcsStatus fcs_update_outputs(FcsInstance *inst) {
    const FcsModel *m = inst->model;
    FcsStatus status = FCS_OK;
    int i;
    for (i = 0; i < m->nx; i++) {
        if (!isfinite(inst->x[i])) {
            fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR,
                    "%s became %g at t = %g s: the simulation diverged",
                    m->variables[FCS_X_BEGIN(m) + i].name, inst->x[i], inst->time);
            return FCS_ERROR;
        }
    }
    if (eval_outputs(inst) > FCS_WARNING) return FCS_ERROR;
    if (m->nlim == 0) return FCS_OK;
    fcs_plant_eval(&inst->plant, &m->limits, inst->x, inst->plant.p, NULL, NULL, inst->lim);
    for (i = 0; i < m->nlim; i++) {
        const FcsLimit *L = &m->limit_info[i];
        double v = inst->lim[i], lo = inst->lim[m->nlim + i], hi = inst->lim[2 * m->nlim + i];
        int outside = !(v >= lo && v <= hi);
        if (outside && L->is_error) {
            fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR,
                    "%s = %.9g left its physical range [%.9g, %.9g] at t = %g s (%s)", L->what,
                    v, lo, hi, inst->time, L->explanation);
            return FCS_ERROR;
        }
        if (outside && !inst->limit_active[i])
            status = fcs_worst(status, fcs_advise(&inst->logger, strict(inst),
                                                  "%s = %.9g exceeds its range [%.9g, %.9g] at "
                                                  "t = %g s (%s)", L->what, v, lo, hi,
                                                  inst->time, L->explanation));
        inst->limit_active[i] = (char)outside;
    }
    return status;
}

FcsStatus fcs_initialize(FcsInstance *inst) {
    const FcsModel *m = inst->model;
    int vr;
    for (vr = FCS_P_BEGIN; vr < FCS_OUT_BEGIN(m); vr++)
        if (!check_value(inst, &m->variables[vr], inst->values[vr]) ||
            (m->variables[vr].deviation_of && !check_true_value(inst, vr, inst->values[vr])))
            return FCS_ERROR;
    if (m->discrete && fcs_discrete_check(inst) != FCS_OK) return FCS_ERROR;
    fcs_plant_eval(&inst->plant, &m->x0, inst->plant.p, NULL, NULL, NULL, inst->x);
    fcs_solver_reset(inst->solver);
    inst->time = inst->start_time;
    if (m->discrete) return fcs_discrete_enter_sample(inst);
    return fcs_update_outputs(inst);
}

FcsStatus fcs_do_step(FcsInstance *inst, double t, double h) {
    const FcsModel *m = inst->model;
    const double tol = 1e-9 * (fabs(inst->time) > 1.0 ? fabs(inst->time) : 1.0);
    const double *runtime = inst->values + FCS_P_END(m);
    FcsSolverSettings settings;
    FcsStatus status;
    int vr;
    if (!(h > 0) || !isfinite(h)) {
        fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR,
                "doStep: communicationStepSize = %g must be a finite number > 0", h);
        return FCS_ERROR;
    }
    if (fabs(t - inst->time) > tol) {
        fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR,
                "doStep: currentCommunicationPoint = %.17g s, but the FMU is at %.17g s", t,
                inst->time);
        return FCS_ERROR;
    }
    for (vr = FCS_IN_BEGIN(m); vr < FCS_OUT_BEGIN(m); vr++) {
        if (!isfinite(inst->values[vr])) {
            fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR, "input %s = %g is not finite",
                    m->variables[vr].name, inst->values[vr]);
            return FCS_ERROR;
        }
    }
    if (m->discrete) return fcs_discrete_step(inst, h);
    settings.method = runtime[FCS_RUNTIME_SOLVER_METHOD];
    settings.max_step = runtime[FCS_RUNTIME_SOLVER_STEP];
    settings.tolerance = runtime[FCS_RUNTIME_SOLVER_TOLERANCE];
    settings.strict = strict(inst);
    status = fcs_solver_advance(inst->solver, &inst->plant, &settings, inst->x, inst->time, h,
                                &inst->logger);
    if (status > FCS_WARNING) return status;
    inst->time = t + h;
    return fcs_worst(status, fcs_update_outputs(inst));
}
