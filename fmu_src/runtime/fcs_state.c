/* FMU state snapshots; see fcs_state.h. */
#include "fcs_state.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    int fmi_state;
    int model_exchange;
    int outputs_stale;
    double time;
    double start_time;
    double data[];  /* values (n_vars), x (nx), limit_active (nlim), solver (see data_count) */
} Snapshot;

/* Serialized: MAGIC, the model token with its NUL, the three ints as int32, then time,
 * start_time and data as doubles, in this machine's byte order.  The token fixes the layout. */
static const char MAGIC[8] = {'F', 'C', 'S', 'S', 'T', 'A', 'T', '1'};

static size_t data_count(const FcsModel *m) {
    return (size_t)m->n_vars + (size_t)m->nx + (size_t)m->nlim + fcs_solver_saved_count(m);
}

FcsStatus fcs_state_get(FcsInstance *inst, void **state) {
    const FcsModel *m = inst->model;
    Snapshot *s;
    int i;
    if (!state) {
        fcs_log(inst, FCS_ERROR, "logStatusError", "getFMUState: null FMUState pointer");
        return FCS_ERROR;
    }
    s = *state ? *state : malloc(sizeof(Snapshot) + data_count(m) * sizeof(double));
    if (!s) {
        fcs_log(inst, FCS_ERROR, "logStatusError", "getFMUState: out of memory");
        return FCS_ERROR;
    }
    s->fmi_state = inst->fmi_state;
    s->model_exchange = inst->model_exchange;
    s->outputs_stale = inst->outputs_stale;
    s->time = inst->time;
    s->start_time = inst->start_time;
    memcpy(s->data, inst->values, (size_t)m->n_vars * sizeof(double));
    memcpy(s->data + m->n_vars, inst->x, (size_t)m->nx * sizeof(double));
    for (i = 0; i < m->nlim; i++) s->data[m->n_vars + m->nx + i] = inst->limit_active[i];
    fcs_solver_save(inst->solver, s->data + m->n_vars + m->nx + m->nlim);
    *state = s;
    return FCS_OK;
}

FcsStatus fcs_state_set(FcsInstance *inst, const void *state) {
    const FcsModel *m = inst->model;
    const Snapshot *s = state;
    int i;
    if (!s) {
        fcs_log(inst, FCS_ERROR, "logStatusError", "setFMUState: null FMUState");
        return FCS_ERROR;
    }
    if (s->model_exchange != inst->model_exchange) {
        fcs_log(inst, FCS_ERROR, "logStatusError",
                "setFMUState: the state was taken from a %s instance, this one is %s",
                s->model_exchange ? "model-exchange" : "co-simulation",
                inst->model_exchange ? "model exchange" : "co-simulation");
        return FCS_ERROR;
    }
    inst->fmi_state = s->fmi_state;
    inst->outputs_stale = s->outputs_stale;
    inst->time = s->time;
    inst->start_time = s->start_time;
    memcpy(inst->values, s->data, (size_t)m->n_vars * sizeof(double));
    memcpy(inst->x, s->data + m->n_vars, (size_t)m->nx * sizeof(double));
    for (i = 0; i < m->nlim; i++) inst->limit_active[i] = s->data[m->n_vars + m->nx + i] != 0;
    fcs_solver_restore(inst->solver, s->data + m->n_vars + m->nx + m->nlim);
    return FCS_OK;
}

void fcs_state_free(void **state) {
    if (!state) return;
    free(*state);
    *state = NULL;
}

size_t fcs_state_size(const FcsInstance *inst) {
    const FcsModel *m = inst->model;
    return sizeof MAGIC + strlen(m->token) + 1 + 3 * sizeof(int32_t) +
           (2 + data_count(m)) * sizeof(double);
}

static unsigned char *put(unsigned char *p, const void *src, size_t n) {
    memcpy(p, src, n);
    return p + n;
}

static const unsigned char *take(const unsigned char *p, void *dst, size_t n) {
    memcpy(dst, p, n);
    return p + n;
}

FcsStatus fcs_state_serialize(FcsInstance *inst, const void *state, unsigned char *bytes,
                              size_t size) {
    const FcsModel *m = inst->model;
    const Snapshot *s = state;
    int32_t ints[3];
    unsigned char *p = bytes;
    if (!s || !bytes || size != fcs_state_size(inst)) {
        fcs_log(inst, FCS_ERROR, "logStatusError",
                "serializeFMUState: needs an FMU state and a buffer of exactly %zu bytes "
                "(got %zu)", fcs_state_size(inst), size);
        return FCS_ERROR;
    }
    ints[0] = s->fmi_state;
    ints[1] = s->model_exchange;
    ints[2] = s->outputs_stale;
    p = put(p, MAGIC, sizeof MAGIC);
    p = put(p, m->token, strlen(m->token) + 1);
    p = put(p, ints, sizeof ints);
    p = put(p, &s->time, sizeof(double));
    p = put(p, &s->start_time, sizeof(double));
    put(p, s->data, data_count(m) * sizeof(double));
    return FCS_OK;
}

FcsStatus fcs_state_deserialize(FcsInstance *inst, const unsigned char *bytes, size_t size,
                                void **state) {
    const FcsModel *m = inst->model;
    const size_t token_size = strlen(m->token) + 1;
    int32_t ints[3];
    const unsigned char *p = bytes;
    Snapshot *s;
    if (!bytes || !state || size != fcs_state_size(inst) ||
        memcmp(bytes, MAGIC, sizeof MAGIC) != 0 ||
        memcmp(bytes + sizeof MAGIC, m->token, token_size) != 0) {
        fcs_log(inst, FCS_ERROR, "logStatusError",
                "deserializeFMUState: %zu bytes are not a state serialized by this FMU (%s)",
                size, m->token);
        return FCS_ERROR;
    }
    p = take(p + sizeof MAGIC + token_size, ints, sizeof ints);
    s = *state ? *state : malloc(sizeof(Snapshot) + data_count(m) * sizeof(double));
    if (!s) {
        fcs_log(inst, FCS_ERROR, "logStatusError", "deserializeFMUState: out of memory");
        return FCS_ERROR;
    }
    s->fmi_state = ints[0];
    s->model_exchange = ints[1];
    s->outputs_stale = ints[2];
    p = take(p, &s->time, sizeof(double));
    p = take(p, &s->start_time, sizeof(double));
    take(p, s->data, data_count(m) * sizeof(double));
    *state = s;
    return FCS_OK;
}
