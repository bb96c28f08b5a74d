/* FMU state snapshots (FMI get/set/free/serialize FMU state).  A snapshot holds everything the
 * instance's future depends on: FMI state, time, every variable value, the continuous state,
 * the range-warning flags and the resolution check's warm start, so restoring it reproduces
 * the same trajectory and the same advisories bit for bit. */
#ifndef FCS_STATE_H
#define FCS_STATE_H

#include "fcs_instance.h"

/* Stores the instance into *state, allocating it if *state is NULL. */
FcsStatus fcs_state_get(FcsInstance *inst, void **state);
FcsStatus fcs_state_set(FcsInstance *inst, const void *state);
/* Frees *state (NULL is fine) and sets it to NULL. */
void fcs_state_free(void **state);
size_t fcs_state_size(const FcsInstance *inst);
FcsStatus fcs_state_serialize(FcsInstance *inst, const void *state, unsigned char *bytes,
                              size_t size);
/* Checks that `bytes` were serialized by this FMU, then stores them into *state as
 * fcs_state_get does. */
FcsStatus fcs_state_deserialize(FcsInstance *inst, const unsigned char *bytes, size_t size,
                                void **state);

#endif
