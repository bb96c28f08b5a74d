/* Fixed-step solvers of the embedded plant: x(t) -> x(t + h) with inputs held constant. */
#ifndef FCS_SOLVER_H
#define FCS_SOLVER_H

#include "fcs_instance.h"

/* x' = rhs(x, u, p) with the instance's inputs and parameters; xdot has nx entries. */
void fcs_rhs(FcsInstance *inst, const double *x, double *xdot);

/* Advance inst->x over h seconds in ceil(h / solver.step) equal sub-steps. */
FcsStatus fcs_integrate(FcsInstance *inst, double h);

#endif
