/* Fixed-step solvers of the embedded plant: x(t) -> x(t + h) with inputs held constant.
 *
 * Each doStep takes ceil(h / solver.step) equal sub-steps of the method chosen by the runtime
 * parameter solver.method (codes FCS_SOLVER_*, named in fmu_src/export/codegen.SOLVER_METHODS):
 *   FCS_SOLVER_RK4        classical explicit Runge-Kutta, order 4, 4 rhs evaluations per sub-step;
 *   FCS_SOLVER_RADAU_IIA  implicit Radau IIA, 3 stages, order 5, L-stable and stiffly accurate:
 *                         simplified Newton on the 3 nx stage equations with a dense LU
 *                         (fcs_linalg.h) of I - h (A (x) J), J the generated Jacobian at the
 *                         start of the doStep, refreshed at a sub-step where it fails.
 * Before the sub-steps, the step-resolution check (fcs_resolution.h) tests the sub-step against
 * the current dynamics and logs an advisory when it does not resolve them.
 * A Newton iteration that diverges or does not converge is FCS_ERROR with a message naming the
 * sub-step; the state is then left at the start of the doStep.  Nothing the trajectory depends
 * on is carried from one doStep to the next: the solver's work memory is scratch, except the
 * resolution check's warm start (kept in FMU states so that its reports repeat too).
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

/* Advance x (nx) from time t over h seconds in ceil(h / max_step) equal sub-steps; x is left
 * unchanged on FCS_ERROR.  FCS_WARNING only for a strict advisory. */
FcsStatus fcs_solver_advance(FcsSolver *solver, const FcsPlant *plant,
                             const FcsSolverSettings *settings, double *x, double t, double h,
                             const FcsLogger *log);

/* What an FMU state must keep of the solver: count of doubles, save, restore. */
size_t fcs_solver_saved_count(const FcsModel *m);
void fcs_solver_save(const FcsSolver *solver, double *out);
void fcs_solver_restore(FcsSolver *solver, const double *in);

#endif
