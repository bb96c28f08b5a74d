/* Evaluating the generated plant functions (FcsModel) with one instance's CasADi work memory,
 * at that instance's parameters and inputs.  The solvers and the instance both evaluate
 * through this; it knows nothing of either. */
#ifndef FCS_PLANT_H
#define FCS_PLANT_H

#include "fcs_model.h"

typedef struct {
    const FcsModel *model;
    const double *p;      /* np plant parameters: the instance's values + FCS_P_BEGIN */
    const double *u;      /* nu inputs: the instance's values + FCS_IN_BEGIN */
    const double **arg;   /* CasADi work arrays, sized for the largest generated function */
    double **res;
    fcs_int *iw;
    double *w;
    double *xdot;         /* nx: the rhs where the Jacobian is taken */
    double *mass;         /* nq x nq: M(q), then its LU factors */
    int *piv;             /* nq: the LU's row exchanges */
} FcsPlant;

/* Allocates the work memory for model m, evaluating at the value array `values` (indexed
 * by value reference); 0 when out of memory (then fcs_plant_release is still safe). */
int fcs_plant_init(FcsPlant *plant, const FcsModel *m, const double *values);
void fcs_plant_release(FcsPlant *plant);

/* r0 = fn(a0, a1, a2, a3); unused arguments may be NULL. */
void fcs_plant_eval(const FcsPlant *plant, const FcsFunction *fn, const double *a0,
                    const double *a1, const double *a2, const double *a3, double *r0);

/* xdot (nx) at (x, u, p): the generated phi0 (fcs_model.h) with its q'' rows solved by an LU
 * of M(q) (NaN where M(q) is singular). */
void fcs_plant_rhs(const FcsPlant *plant, const double *x, double *xdot);

/* jac (nx x (nx + nu), dense, column-major) = d rhs / d [x; u] at (x, u, p), from the implicit
 * form (fcs_model.h's jac_implicit): the q'' rows solved with the LU of M(q).  Returns 0, or
 * k + 1 when M(q) is singular at column k (then jac is not finite). */
int fcs_plant_jac_rhs(const FcsPlant *plant, const double *x, double *jac);

#endif
