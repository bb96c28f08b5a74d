/* Solvers of the embedded plant: x(t) -> x(t + h) with inputs held constant.
 *
 * Methods, by the runtime parameter solver.method (codes FCS_SOLVER_*, named in
 * fmu_src/export/codegen.SOLVER_METHODS):
 *   FCS_SOLVER_RK4        classical explicit Runge-Kutta, order 4, 4 rhs evaluations per step,
 *                         with an embedded order-3 pair (first same as last) for adaptive steps;
 *   FCS_SOLVER_RADAU_IIA  implicit Radau IIA, 3 stages, order 5, L-stable and stiffly accurate
 *                         (fcs_radau.h: transformed Newton, Hairer-Wanner error estimate), J the
 *                         generated Jacobian at the start of the doStep, refreshed at a step
 *                         where Newton fails.
 * solver.tolerance = 0: each doStep takes ceil(h / solver.step) equal sub-steps, and the
 * step-resolution check (fcs_resolution.h) tests the sub-step against the current dynamics
 * first, logging an advisory when it does not resolve them; a Newton failure is FCS_ERROR
 * naming the sub-step.  solver.tolerance > 0: steps of at most solver.step chosen by the error
 * estimate (docs/solvers.md), adaptive RK4 logging an advisory when the estimate holds it at
 * its stability limit (fcs_stiffness.h); a step below 1e-10 h is FCS_ERROR.  On FCS_ERROR the
 * state is left at the start of the doStep.  Carried from one doStep to the next, in FMU
 * states: the resolution check's warm start, and the adaptive step size, the stiffness
 * detection's counters and each state's peak |x_i|.
 *
 * The solver sees the plant only through FcsPlant (fcs_plant.h) and reports through an
 * FcsLogger (fcs_log.h): it does not know the FMU instance. */
#ifndef FCS_SOLVER_H
#define FCS_SOLVER_H

#include "fcs_log.h"
#include "fcs_plant.h"

#include <stddef.h>

enum { FCS_SOLVER_RK4 = 0, FCS_SOLVER_RADAU_IIA = 1 };

/* The runtime parameters a step reads (their values in the instance). */
typedef struct {
    double method;     /* solver.method: an FCS_SOLVER_* code (checked at initialization) */
    double max_step;   /* solver.step [s] > 0: the sub-step bound */
    double tolerance;  /* solver.tolerance >= 0: 0 fixed sub-steps, else adaptive steps */
    int strict;        /* 1: advisories are FCS_WARNING */
} FcsSolverSettings;

typedef struct FcsSolver FcsSolver;

/* The solvers' work memory for one instance of model m; NULL when out of memory. */
FcsSolver *fcs_solver_new(const FcsModel *m);
void fcs_solver_free(FcsSolver *solver);
/* Forgets what the resolution check carried over (at initialization). */
void fcs_solver_reset(FcsSolver *solver);

/* Advance x (nx) from time t over h seconds (fixed or adaptive steps, by settings); x is left
 * unchanged on FCS_ERROR.  FCS_WARNING only for a strict advisory. */
FcsStatus fcs_solver_advance(FcsSolver *solver, const FcsPlant *plant,
                             const FcsSolverSettings *settings, double *x, double t, double h,
                             const FcsLogger *log);

/* What an FMU state must keep of the solver: count of doubles, save, restore. */
size_t fcs_solver_saved_count(const FcsModel *m);
void fcs_solver_save(const FcsSolver *solver, double *out);
void fcs_solver_restore(FcsSolver *solver, const double *in);

#endif
