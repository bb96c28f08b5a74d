/* Fixed-step solvers of the embedded plant: x(t) -> x(t + h) with inputs held constant.
 *
 * Each doStep takes ceil(h / solver.step) equal sub-steps of the method chosen by the runtime
 * parameter solver.method (codes FCS_SOLVER_*, named in fmu_src/codegen.SOLVER_METHODS):
 *   FCS_SOLVER_RK4        classical explicit Runge-Kutta, order 4, 4 rhs evaluations per sub-step;
 *   FCS_SOLVER_RADAU_IIA  implicit Radau IIA, 3 stages, order 5, L-stable and stiffly accurate:
 *                         simplified Newton on the 3 nx stage equations with a dense LU
 *                         (fcs_linalg.h) of I - h (A (x) J), J the generated Jacobian at the
 *                         start of the doStep, refreshed at a sub-step where it fails.
 * A Newton iteration that diverges or does not converge is FCS_ERROR with a message naming the
 * sub-step; the state is then left at the start of the doStep.  Nothing is carried from one
 * doStep to the next: the solver's work memory is scratch, the FMU's state is x alone. */
#ifndef FCS_SOLVER_H
#define FCS_SOLVER_H

#include "fcs_instance.h"

enum { FCS_SOLVER_RK4 = 0, FCS_SOLVER_RADAU_IIA = 1 };

/* x' = rhs(x, u, p) with the instance's inputs and parameters; xdot has nx entries. */
void fcs_rhs(FcsInstance *inst, const double *x, double *xdot);

/* d rhs / d [x; u] at x with the instance's inputs and parameters: nx x (nx + nu), dense,
 * column-major (column j < nx is d rhs / d x_j). */
void fcs_jac_rhs(FcsInstance *inst, const double *x, double *jac);

/* The solvers' work memory for one instance of model m; NULL when out of memory. */
FcsSolverWork *fcs_solver_new(const FcsModel *m);
void fcs_solver_free(FcsSolverWork *work);

/* FCS_OK, or FCS_ERROR with a logged reason when solver.method is not an FCS_SOLVER_* code. */
FcsStatus fcs_solver_check(FcsInstance *inst);

/* Advance inst->x over h seconds in ceil(h / solver.step) equal sub-steps of solver.method. */
FcsStatus fcs_integrate(FcsInstance *inst, double h);

#endif
