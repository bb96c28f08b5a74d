/* Classical fourth-order Runge–Kutta with equal sub-steps no longer than solver.step. */
#include "fcs_solver.h"

#include <math.h>

FcsStatus fcs_integrate(FcsInstance *inst, double h) {
    const FcsModel *m = inst->model;
    const int nx = m->nx;
    const double max_step = inst->values[FCS_P_END(m) + FCS_RUNTIME_SOLVER_STEP];
    double *x = inst->x;
    double *k1 = inst->stage, *k2 = k1 + nx, *k3 = k2 + nx, *k4 = k3 + nx, *xt = k4 + nx;
    long n = (long)ceil(h / max_step * (1.0 - 1e-12));
    double dt;
    long s;
    int i;
    if (n < 1) n = 1;
    dt = h / (double)n;
    for (s = 0; s < n; s++) {
        fcs_rhs(inst, x, k1);
        for (i = 0; i < nx; i++) xt[i] = x[i] + 0.5 * dt * k1[i];
        fcs_rhs(inst, xt, k2);
        for (i = 0; i < nx; i++) xt[i] = x[i] + 0.5 * dt * k2[i];
        fcs_rhs(inst, xt, k3);
        for (i = 0; i < nx; i++) xt[i] = x[i] + dt * k3[i];
        fcs_rhs(inst, xt, k4);
        for (i = 0; i < nx; i++) x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    return FCS_OK;
}
