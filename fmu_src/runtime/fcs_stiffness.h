/* The advisory of adaptive RK4, driven by its error estimate: stiffness detection.
 *
 * With adaptive steps (solver.tolerance > 0) the error estimate keeps every accepted step's
 * local error within the tolerance, so what it can still say about reliability is why the steps
 * are small.  After each accepted RK4 step of size dt, the stages of the estimate give
 *     rho = ||k5 - k4|| / ||x_new - x4||      (x4 = x + dt k3 the point of k4, k5 = rhs(x_new))
 * (velocities weighed by 1 / rho) the magnitude of J = d rhs / d x along the direction of the
 * local error, k5 - k4 ~ J (x_new - x4): the dominant mode that limits the step (the test of
 * Hairer's DOPRI5, Hairer, Norsett & Wanner I, II.10).  When
 * dt rho >= FCS_STIFF_FRACTION * 2.785 (RK4's stability limit on the negative real axis) in
 * FCS_STIFF_STEPS accepted steps, that step among them, the step is held at RK4's stability
 * limit rather than by accuracy: an advisory (fcs_log.h) names |lambda| ~ rho, the states whose
 * error dominates, the step, and solver.method = 1 (radau_iia), which stability does not
 * limit.  It is logged once per excursion (fcs_resolution_excursion: again when the step halves
 * during it); the excursion and the count end after FCS_CALM_STEPS accepted steps in a row
 * where solver.step itself would be within the limit (solver.step rho below it). */
#ifndef FCS_STIFFNESS_H
#define FCS_STIFFNESS_H

#include "fcs_log.h"
#include "fcs_resolution.h"

#define FCS_STIFF_FRACTION 0.9
#define FCS_STIFF_STEPS 15
#define FCS_CALM_STEPS 6
#define FCS_RK4_REAL_LIMIT 2.785

/* What fcs_stiffness_check carries over doSteps (FMU state): FCS_STIFF_CARRIED doubles (the
 * stiff steps, the calm steps in a row, the last rho), zero after initialization. */
#define FCS_STIFF_CARRIED 3
typedef struct {
    double *counters;
    double t, dt, max_step;  /* the step's start [s], its size [s], solver.step [s] */
} FcsStiffStep;

/* After an accepted RK4 step (nx states): x4, k4, x_new, k5 as above, scale the error
 * estimate's scale (nx).  FCS_OK, or the advisory's status when an excursion starts. */
FcsStatus fcs_stiffness_check(FcsResolution *r, const FcsModel *m, const FcsStiffStep *step,
                              const double *x4, const double *k4, const double *x_new,
                              const double *k5, const double *scale, int strict,
                              const FcsLogger *log);

#endif
