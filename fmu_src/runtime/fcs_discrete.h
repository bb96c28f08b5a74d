/* The discrete-time kind of FMU: controllers, references, sensors and actuators written with
 * controllers/symbolic.py (FcsModel.discrete set, see fcs_model.h).
 *
 * At sample k, t_k = t_0 + k Ts (t_0 the start time, k counted, never accumulated):
 *   y_k = G(x_k, u_k, p, t_k, w_k)       on get, from the inputs set last (direct feedthrough:
 *                                        setting an input marks the outputs stale);
 *   x_{k+1} = F(x_k, u_k, p, t_k, w_k)   a doStep of h = n Ts (n >= 1 whole) applies F n times
 *                                        with the inputs held; y at k + n follows on get.
 * w_k are nw independent N(0, 1) draws of sample k: draw j is Box-Muller (cosine branch) on the
 * uniforms of words 2 (k nw + j) and 2 (k nw + j) + 1 of splitmix64 started at the seed
 * parameter (word i = mix(seed + (i + 1) 0x9E3779B97F4A7C15), u1 = (word >> 11 + 1) 2^-53 in
 * (0, 1], u2 = (word >> 11) 2^-53 in [0, 1)).  A draw is a function of (seed, k, j) alone, so
 * the FMU state (time, values with t_k and w_k, x) is all a get/set of FMU state needs. */
#ifndef FCS_DISCRETE_H
#define FCS_DISCRETE_H

#include "fcs_instance.h"

#include <stdint.h>

/* t_k and w_k into the auxiliary inputs, for the sample at the instance's time. */
void fcs_discrete_sample(FcsInstance *inst);

/* At a new sample (after initialization or a step): the auxiliaries, a check that the state
 * is finite, and the outputs marked for evaluation on the next get (their inputs are set
 * after this, for a feedthrough system). */
FcsStatus fcs_discrete_enter_sample(FcsInstance *inst);

/* Check Ts and the seed (at initialization); FCS_ERROR with a logged reason. */
FcsStatus fcs_discrete_check(FcsInstance *inst);

/* Apply F h / Ts times from the current sample, then the outputs at the new sample. */
FcsStatus fcs_discrete_step(FcsInstance *inst, double h);

/* Draw j of sample k of the generator seeded `seed` (see above). */
double fcs_discrete_normal(uint64_t seed, uint64_t k, uint64_t nw, uint64_t j);

#endif
