/* Partial derivatives of the state derivatives and outputs with respect to the states and
 * inputs at the current point: of the state derivatives from the implicit form
 * (fcs_plant_jac_rhs), of the outputs by forward-mode products (FcsModel.fwd_outputs), one per
 * known variable. */
#ifndef FCS_PARTIALS_H
#define FCS_PARTIALS_H

#include "fcs_instance.h"

/* sensitivity[i] = sum_j d unknown[i] / d known[j] * seed[j]  (J v).
 * Unknowns: outputs and der(state.*); knowns: states and inputs. */
FcsStatus fcs_directional_derivative(FcsInstance *inst, const unsigned int *unknown,
                                     size_t n_unknown, const unsigned int *known,
                                     size_t n_known, const double *seed, double *sensitivity);

/* sensitivity[j] = sum_i seed[i] * d unknown[i] / d known[j]  (v^T J). */
FcsStatus fcs_adjoint_derivative(FcsInstance *inst, const unsigned int *unknown,
                                 size_t n_unknown, const unsigned int *known, size_t n_known,
                                 const double *seed, double *sensitivity);

#endif
