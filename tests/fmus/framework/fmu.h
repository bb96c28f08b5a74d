/* The test-FMU framework: what a model file sees.
 *
 * A model is one C file implementing three functions over an Instance whose variables live in
 * `v[]`, indexed by value reference. The value references, variable table, start values, state
 * and event-indicator lists come from the generated "variables.h" (written by
 * tests/fmus/build.py from the model's Python declaration), so the C code and
 * modelDescription.xml cannot disagree. Included after "variables.h", before the model file.
 */
#ifndef FMU_H
#define FMU_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Status codes shared by FMI 2 and FMI 3 (same numbers in both standards). */
enum { STATUS_OK = 0, STATUS_WARNING = 1, STATUS_DISCARD = 2, STATUS_ERROR = 3 };

typedef enum {
    T_FLOAT64, T_FLOAT32, T_INT8, T_UINT8, T_INT16, T_UINT16, T_INT32, T_UINT32,
    T_INT64, T_UINT64, T_BOOLEAN, T_ENUMERATION, T_BINARY
} VarType;

typedef enum { C_INDEPENDENT, C_PARAMETER, C_INPUT, C_OUTPUT, C_LOCAL } Causality;

#define BINARY_CAPACITY 64 /* bytes a Binary variable holds */

typedef struct { size_t size; uint8_t bytes[BINARY_CAPACITY]; } BinaryValue;

/* One variable's value; Enumerations are stored as i64 (FMI 2 reads them as Integer). */
typedef union {
    double f64; float f32; int8_t i8; uint8_t u8; int16_t i16; uint16_t u16;
    int32_t i32; uint32_t u32; int64_t i64; uint64_t u64; bool b; BinaryValue bin;
} Value;

/* name is NULL for a value reference this FMI version does not declare. has_start: the
 * variable has a start value, so it may be set before initialization ends. */
typedef struct { const char *name; VarType type; Causality causality; bool has_start; } VarInfo;

/* Model states of the FMI state machines, as bits so that a function lists where it may run. */
typedef enum {
    S_INSTANTIATED = 1, S_INITIALIZATION = 2, S_STEP = 4, S_EVENT = 8, S_CONTINUOUS = 16,
    S_TERMINATED = 32, S_ERROR = 64
} ModelState;

typedef struct {
    Value v[N_VARIABLES];
    double time;            /* s */
    ModelState state;
    bool model_exchange;
    char *name;
    void (*logger)(void);   /* the FMI layer's callback, cast back there */
    void *environment;
    const void *callbacks;  /* FMI 2: the importer's fmi2CallbackFunctions */
    bool logging;
    bool terminate;         /* the model asks to end the simulation (set by model_event) */
} Instance;

/* --- implemented by each model file ------------------------------------------------------ */
/* Calculated variables (outputs, derivatives, event indicators) from time, states, inputs,
 * parameters. Called before every read. */
static void model_update(Instance *m);
/* The discrete update at an event (time event reached or event indicator crossed); returns
 * whether continuous states changed. */
static bool model_event(Instance *m);
/* The next time event after m->time (s), or INFINITY. */
static double model_next_event_time(const Instance *m);

/* A time event at t is due: the instance is at t (to rounding). */
static bool time_reached(const Instance *m, double t) {
    return m->time >= t - 1e-12 * (1.0 + fabs(t));
}

#endif
