/* Does the embedded solver's sub-step resolve the current dynamics?
 *
 * At each doStep the dominant eigenvalue lambda of J = d rhs / d x at the doStep's start is
 * estimated by one round of subspace iteration with two vectors and Rayleigh-Ritz, on
 * finite-difference products J v (two rhs evaluations per doStep), in coordinates whose
 * velocities are scaled by the last |lambda| (so that a fast oscillation's position and velocity
 * parts weigh alike); the subspace is carried from one doStep to the next.  The sub-step
 * dt is accepted when z = dt lambda lies in the method's accuracy region
 *     |R(z) - e^z| <= FCS_RESOLUTION_TOL * max(1, |e^z|)
 * (R the method's stability function: the per-sub-step amplification error of that mode), or
 * when the mode is stiff and damped by both the exact flow and the method:
 *     |e^z| <= FCS_RESOLUTION_TOL and |R(z)| <= 1
 * (only an L-stable method such as Radau IIA reaches this; RK4 is unstable there).  Leaving
 * that region is an advisory (fcs_log.h) naming the eigenvalue, the states that dominate its
 * mode and the largest solver.step that would be accepted, logged once per excursion (and
 * again if the needed step halves during it).  The estimate is used only when converged: its
 * Ritz vector, or for a complex pair its two-dimensional subspace, invariant to 1 %.
 *
 * The decision is kept apart from the estimate (fcs_resolution_excursion), so that an embedded
 * local error estimate can drive the same once-per-excursion report later (docs/solvers.md). */
#ifndef FCS_RESOLUTION_H
#define FCS_RESOLUTION_H

#include "fcs_log.h"
#include "fcs_plant.h"

#include <stddef.h>

#define FCS_RESOLUTION_TOL 1e-3

/* An embedded method as the check sees it. */
typedef struct {
    const char *name;     /* as in solver.method's documentation, e.g. "rk4" */
    int code;             /* its solver.method code */
    /* R(z), z = re + i im: the amplification of y' = lambda y over one step, z = dt lambda */
    void (*amplification)(double re, double im, double *r_re, double *r_im);
    /* every |z| <= resolved_radius is accepted (|R(z) - e^z| <= FCS_RESOLUTION_TOL on the
     * circle, hence on the disc: R - exp is analytic there), so the check costs nothing more */
    double resolved_radius;
} FcsMethod;

typedef struct FcsResolution FcsResolution;

/* Work memory and warm start for a plant with nx states, the first 2 nq of them positions and
 * velocities (fcs_model.h); NULL when out of memory. */
FcsResolution *fcs_resolution_new(int nx, int nq);
void fcs_resolution_free(FcsResolution *r);
/* Forgets the warm start and the excursion (at initialization). */
void fcs_resolution_reset(FcsResolution *r);

/* Checks the sub-step dt (of solver.step = max_step) of `method` at state x with
 * f0 = rhs(x) at time t; FCS_OK, or the advisory's status when an excursion starts. */
FcsStatus fcs_resolution_check(FcsResolution *r, const FcsPlant *plant, const double *x,
                               const double *f0, double t, double dt, double max_step,
                               const FcsMethod *method, int strict, const FcsLogger *log);

/* Excursion bookkeeping, whatever measures the step: `outside` (the step is not accepted),
 * `well_inside` (twice the step would be) and the largest accepted step `needed`.  Returns 1
 * when the caller is to report: an excursion starts, or the needed step has halved since the
 * last report of this excursion.  An excursion ends only when well inside (hysteresis). */
int fcs_resolution_excursion(FcsResolution *r, int outside, int well_inside, double needed);

/* "q, theta_p" into out: up to three of the coordinates and first-order states by score
 * (count entries: coordinate i < nq, then first-order state nq + i of x; a coordinate's score
 * covers its position and velocity), those at least 0.3 of the largest; score is consumed. */
void fcs_resolution_name_states(const FcsModel *m, int nq, double *score, int count, char *out,
                                size_t size);

/* What a snapshot (get/set FMU state) must keep for an identical future: count and copy. */
size_t fcs_resolution_saved_count(int nx);
void fcs_resolution_save(const FcsResolution *r, double *out);
void fcs_resolution_restore(FcsResolution *r, const double *in);

#endif
