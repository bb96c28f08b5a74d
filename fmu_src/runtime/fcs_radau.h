/* One step of the 3-stage Radau IIA method (order 5, L-stable, stiffly accurate), solved as
 * Hairer & Wanner's RADAU5 does (Solving ODEs II, IV.8): the stage equations
 *     Z = dt (A (x) I) F(x + Z),   F = [f(x + Z_1); f(x + Z_2); f(x + Z_3)]
 * are transformed with the eigenvectors T of A^-1, W = (T^-1 (x) I) Z, so that the simplified
 * Newton matrix splits into one real block (u1 / dt) I - J and one complex block
 * ((alpha + i beta) / dt) I - J, both nx x nx (instead of the dense 3nx system), J the
 * caller's Jacobian d rhs / d x.  The factors are kept (fcs_radau_factor) and serve every step
 * of the same dt and J.  The embedded error estimate is RADAU5's:
 *     err = ((u1 / dt) I - J)^-1 (f(x) + (e_1 Z_1 + e_2 Z_2 + e_3 Z_3) / dt),
 * of order 3, with the estimate refined once through f(x + err) for stiff components
 * (fcs_radau_error).  No allocation after fcs_radau_new. */
#ifndef FCS_RADAU_H
#define FCS_RADAU_H

#include "fcs_plant.h"

/* Why a Newton solve failed: a phrase and the value it refers to. */
typedef struct {
    const char *what;
    double value;
} FcsNewtonFailure;

typedef struct FcsRadau FcsRadau;

FcsRadau *fcs_radau_new(int nx);
void fcs_radau_free(FcsRadau *r);

/* Factor both blocks for step dt with jac (nx x nx, column-major, or the first nx columns of
 * jac_rhs); 1 on success. */
int fcs_radau_factor(FcsRadau *r, const double *jac, double dt, FcsNewtonFailure *f);

/* The step the factors are for (0 before the first fcs_radau_factor). */
double fcs_radau_step_size(const FcsRadau *r);

/* Solve the stage equations from x (f0 = rhs(x)) with the factors of step dt, jac the
 * Jacobian they were made of; x_new = x + Z_3.  1 on success; *iterations Newton iterations. */
int fcs_radau_solve(FcsRadau *r, const FcsPlant *plant, const double *x, const double *f0,
                    const double *jac, double *x_new, int *iterations, FcsNewtonFailure *f);

/* The scaled RMS norm, sqrt(mean((err_i / scale_i)^2)), of the error estimate of the last
 * fcs_radau_solve from x (f0 = rhs(x)); refine: when it is >= 1, estimate again through
 * f(x + err) (for the first step and after a rejection, as RADAU5). */
double fcs_radau_error(FcsRadau *r, const FcsPlant *plant, const double *x, const double *f0,
                       const double *scale, int refine);

#endif
