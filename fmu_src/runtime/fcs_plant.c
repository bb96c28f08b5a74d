/* Plant function evaluation; see fcs_plant.h. */
#include "fcs_plant.h"

#include "fcs_linalg.h"

#include <math.h>
#include <stdlib.h>

/* Largest work sizes over all generated functions. */
static void work_sizes(const FcsModel *m, fcs_int *sz_arg, fcs_int *sz_res, fcs_int *sz_iw,
                       fcs_int *sz_w) {
    const FcsFunction *fns[] = {&m->rhs, &m->outputs, &m->x0, &m->limits, &m->mass,
                                &m->jac_implicit, &m->fwd_outputs};
    size_t i;
    *sz_arg = *sz_res = *sz_iw = *sz_w = 0;
    for (i = 0; i < sizeof fns / sizeof fns[0]; i++) {
        fcs_int a = 0, r = 0, iw = 0, w = 0;
        fns[i]->work(&a, &r, &iw, &w);
        if (a > *sz_arg) *sz_arg = a;
        if (r > *sz_res) *sz_res = r;
        if (iw > *sz_iw) *sz_iw = iw;
        if (w > *sz_w) *sz_w = w;
    }
}

int fcs_plant_init(FcsPlant *plant, const FcsModel *m, const double *values) {
    fcs_int sz_arg, sz_res, sz_iw, sz_w;
    work_sizes(m, &sz_arg, &sz_res, &sz_iw, &sz_w);
    plant->model = m;
    plant->p = values + FCS_P_BEGIN;
    plant->u = values + FCS_IN_BEGIN(m);
    plant->arg = calloc((size_t)sz_arg + 1, sizeof(double *));
    plant->res = calloc((size_t)sz_res + 1, sizeof(double *));
    plant->iw = calloc((size_t)sz_iw + 1, sizeof(fcs_int));
    plant->w = calloc((size_t)sz_w + 1, sizeof(double));
    plant->xdot = calloc((size_t)m->nx + 1, sizeof(double));
    plant->mass = calloc((size_t)m->nq * (size_t)m->nq + 1, sizeof(double));
    plant->piv = calloc((size_t)m->nq + 1, sizeof(int));
    return plant->arg && plant->res && plant->iw && plant->w && plant->xdot && plant->mass &&
           plant->piv;
}

void fcs_plant_release(FcsPlant *plant) {
    free(plant->arg);
    free(plant->res);
    free(plant->iw);
    free(plant->w);
    free(plant->xdot);
    free(plant->mass);
    free(plant->piv);
    plant->xdot = plant->mass = NULL;
    plant->piv = NULL;
    plant->arg = NULL;
    plant->res = NULL;
    plant->iw = NULL;
    plant->w = NULL;
}

void fcs_plant_eval(const FcsPlant *plant, const FcsFunction *fn, const double *a0,
                    const double *a1, const double *a2, const double *a3, double *r0) {
    plant->arg[0] = a0;
    plant->arg[1] = a1;
    plant->arg[2] = a2;
    plant->arg[3] = a3;
    plant->res[0] = r0;
    fn->eval(plant->arg, plant->res, plant->iw, plant->w, 0);
}

/* The q'' rows of v (nx) solved with the LU of M(q) in plant->mass (NaN where singular). */
static void solve_accelerations(const FcsPlant *plant, int singular, double *v) {
    int i;
    if (singular)
        for (i = 0; i < plant->model->nq; i++) v[plant->model->nq + i] = NAN;
    else
        fcs_lu_solve(plant->mass, plant->model->nq, plant->piv, v + plant->model->nq);
}

/* M(q) at x into plant->mass, factored there; returns fcs_lu_factor's code. */
static int factor_mass(const FcsPlant *plant, const double *x) {
    fcs_plant_eval(plant, &plant->model->mass, x, plant->u, plant->p, NULL, plant->mass);
    return fcs_lu_factor(plant->mass, plant->model->nq, plant->piv);
}

/* xdot at x (mass form: E^-1 phi0, plant->mass then keeps the LU of M(q)); returns
 * fcs_lu_factor's code (0 when the rhs is explicit). */
static int rhs(const FcsPlant *plant, const double *x, double *xdot) {
    const FcsModel *m = plant->model;
    int singular;
    plant->arg[0] = x;
    plant->arg[1] = plant->u;
    plant->arg[2] = plant->p;
    plant->res[0] = xdot;
    plant->res[1] = plant->mass;
    m->rhs.eval(plant->arg, plant->res, plant->iw, plant->w, 0);
    if (!m->mass_form) return 0;
    singular = fcs_lu_factor(plant->mass, m->nq, plant->piv);
    solve_accelerations(plant, singular, xdot);
    return singular;
}

void fcs_plant_rhs(const FcsPlant *plant, const double *x, double *xdot) {
    rhs(plant, x, xdot);
}

int fcs_plant_jac_rhs(const FcsPlant *plant, const double *x, double *jac) {
    const FcsModel *m = plant->model;
    const int cols = m->nx + m->nu;
    int j, singular = rhs(plant, x, plant->xdot);
    fcs_plant_eval(plant, &m->jac_implicit, x, plant->u, plant->p, plant->xdot, jac);
    if (!m->nq) return 0;
    if (!m->mass_form) singular = factor_mass(plant, x);
    for (j = 0; j < cols; j++)  /* the q'' rows: M^-1 d phi / d [x; u], column by column */
        solve_accelerations(plant, singular, jac + (size_t)j * (size_t)m->nx);
    return singular;
}
