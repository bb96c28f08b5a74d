/* The discrete-time kind; see fcs_discrete.h. */
#include "fcs_discrete.h"
#include "fcs_solver.h"

#include <math.h>
#include <string.h>

#define GOLDEN 0x9E3779B97F4A7C15ull
#define TWO_POW_53 9007199254740992.0
#define SAMPLE_RTOL 1e-9 /* h = n Ts to this relative tolerance */

static uint64_t word(uint64_t seed, uint64_t i) {
    uint64_t z = seed + (i + 1u) * GOLDEN;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

double fcs_discrete_normal(uint64_t seed, uint64_t k, uint64_t nw, uint64_t j) {
    const uint64_t i = 2u * (k * nw + j);
    const double u1 = ((double)(word(seed, i) >> 11) + 1.0) / TWO_POW_53;
    const double u2 = (double)(word(seed, i + 1u) >> 11) / TWO_POW_53;
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

static double sample_period(const FcsInstance *inst) {
    return inst->values[inst->model->discrete->ts_vr];
}

/* The sample index of the instance's time. */
static uint64_t sample_index(const FcsInstance *inst) {
    return (uint64_t)llround((inst->time - inst->start_time) / sample_period(inst));
}

void fcs_discrete_sample(FcsInstance *inst) {
    const FcsModel *m = inst->model;
    const FcsDiscrete *d = m->discrete;
    double *aux = inst->values + FCS_IN_BEGIN(m) + d->n_in;
    const uint64_t k = sample_index(inst);
    int j;
    aux[0] = inst->time;
    if (d->nw == 0) return;
    for (j = 0; j < d->nw; j++)
        aux[1 + j] = fcs_discrete_normal((uint64_t)inst->values[d->seed_vr], k,
                                         (uint64_t)d->nw, (uint64_t)j);
}

FcsStatus fcs_discrete_enter_sample(FcsInstance *inst) {
    const FcsModel *m = inst->model;
    int i;
    fcs_discrete_sample(inst);
    for (i = 0; i < m->nx; i++) {
        if (!isfinite(inst->x[i])) {
            fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR,
                    "%s became %g at t = %g s: the state update is not finite",
                    m->variables[FCS_X_BEGIN(m) + i].name, inst->x[i], inst->time);
            return FCS_ERROR;
        }
    }
    inst->outputs_stale = 1;
    return FCS_OK;
}

FcsStatus fcs_discrete_check(FcsInstance *inst) {
    const FcsDiscrete *d = inst->model->discrete;
    const double seed = d->nw ? inst->values[d->seed_vr] : 0.0;
    if (!(sample_period(inst) > 0)) {
        fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR, "Ts = %g s must be > 0",
                sample_period(inst));
        return FCS_ERROR;
    }
    if (seed != floor(seed) || seed < 0 || seed > TWO_POW_53) {
        fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR,
                "seed = %.17g must be a whole number in [0, 2^53]", seed);
        return FCS_ERROR;
    }
    return FCS_OK;
}

FcsStatus fcs_discrete_step(FcsInstance *inst, double h) {
    const FcsModel *m = inst->model;
    const double ts = sample_period(inst);
    const double n = floor(h / ts + 0.5);
    uint64_t k, i;
    if (n < 1 || fabs(h - n * ts) > SAMPLE_RTOL * h) {
        fcs_log(inst, FCS_ERROR, FCS_CATEGORY_ERROR,
                "doStep: communicationStepSize = %.17g s is not a whole multiple of the sample "
                "period Ts = %.17g s", h, ts);
        return FCS_ERROR;
    }
    k = sample_index(inst);
    for (i = 0; i < (uint64_t)n; i++) {
        inst->time = inst->start_time + (double)(k + i) * ts;
        fcs_discrete_sample(inst);
        fcs_plant_rhs(&inst->plant, inst->x, inst->xdot); /* xdot: the next state x_{k+i+1} */
        memcpy(inst->x, inst->xdot, (size_t)m->nx * sizeof(double));
    }
    inst->time = inst->start_time + (double)(k + (uint64_t)n) * ts;
    return fcs_discrete_enter_sample(inst);
}
