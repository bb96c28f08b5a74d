/* Stiffness detection of adaptive RK4; see fcs_stiffness.h. */
#include "fcs_stiffness.h"

#include <math.h>

/* Fixed-point rounds of the balancing: velocities (states nq .. 2 nq - 1) weighed by 1 / rho,
 * so that a mode's position and velocity parts count alike (as in fcs_resolution.c): for an
 * oscillation q'' = -omega^2 q the ratio is then omega whatever its phase. */
#define BALANCING_ROUNDS 8

FcsStatus fcs_stiffness_check(FcsResolution *r, const FcsModel *m, const FcsStiffStep *step,
                              const double *x4, const double *k4, const double *x_new,
                              const double *k5, const double *scale, int strict,
                              const FcsLogger *log) {
    const int nx = m->nx, nq = m->nq, count = nx - nq < 64 ? nx - nq : 64;
    const double limit = FCS_STIFF_FRACTION * FCS_RK4_REAL_LIMIT;
    double *stiff = step->counters, *calm = step->counters + 1, *sigma = step->counters + 2;
    double rho = *sigma > 0.0 ? *sigma : 1.0, score[64];
    char states[256];
    int i, round, at_limit;
    for (round = 0; round < BALANCING_ROUNDS; round++) {  /* rho = ||J e|| / ||e||, balanced */
        double num = 0.0, den = 0.0;
        for (i = 0; i < nx; i++) {
            const double w = i >= nq && i < 2 * nq ? 1.0 / rho : 1.0;
            num += w * w * (k5[i] - k4[i]) * (k5[i] - k4[i]);
            den += w * w * (x_new[i] - x4[i]) * (x_new[i] - x4[i]);
        }
        if (!(den > 0.0 && num > 0.0 && isfinite(num / den))) return FCS_OK;
        rho = sqrt(num / den);
    }
    *sigma = rho;
    at_limit = step->dt * rho >= limit;
    if (at_limit) *stiff += 1.0;
    *calm = step->max_step * rho < limit ? *calm + 1.0 : 0.0;
    if (*calm >= FCS_CALM_STEPS) *stiff = 0.0;
    if (!fcs_resolution_excursion(r, at_limit && *stiff >= FCS_STIFF_STEPS,
                                  *calm >= FCS_CALM_STEPS, step->dt))
        return FCS_OK;
    for (i = 0; i < count; i++) {  /* each coordinate's (position, velocity) error, scaled */
        const int j = i < nq ? i : nq + i, k = i < nq ? nq + i : j;
        score[i] = fmax(fabs(x_new[j] - x4[j]) / scale[j], fabs(x_new[k] - x4[k]) / scale[k]);
    }
    fcs_resolution_name_states(m, nq, score, count, states, sizeof states);
    return fcs_advise(
        log, strict,
        "solver.method = 0 (rk4): the error estimate holds the step at RK4's stability limit "
        "at t = %.9g s: steps of %g s (solver.step = %g s) have h*|lambda| = %.3g, |lambda| = "
        "%.4g 1/s (states %s); the dynamics are stiff: solver.method = 1 (radau_iia) is not "
        "limited by stability", step->t, step->dt, step->max_step, step->dt * rho, rho, states);
}

#undef BALANCING_ROUNDS
