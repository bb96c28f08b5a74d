/* Model exchange: the importer integrates x' = rhs(x, u, p) with its own solver. */
#ifndef FCS_ME_H
#define FCS_ME_H

#include "fcs_instance.h"

FcsStatus fcs_set_time(FcsInstance *inst, double t);
/* x = `x` (nx values, each finite). */
FcsStatus fcs_set_states(FcsInstance *inst, const double *x, size_t n);
FcsStatus fcs_get_states(FcsInstance *inst, double *x, size_t n);
/* xdot = rhs(x, u, p) at the current time, state and inputs. */
FcsStatus fcs_get_state_derivatives(FcsInstance *inst, double *xdot, size_t n);
FcsStatus fcs_get_nominals(FcsInstance *inst, double *nominal, size_t n);
/* After an accepted integrator step: outputs, diverged states, physical ranges. */
FcsStatus fcs_completed_step(FcsInstance *inst);

#endif
