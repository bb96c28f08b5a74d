/* The FMI-version-independent half of the framework: instances, the state machine, checked
 * variable access, event handling, and co-simulation's fixed-step forward Euler with state
 * events located inside the step. Included by fmi2.c / fmi3.c after the model file. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define ALL_STATES (S_INSTANTIATED | S_INITIALIZATION | S_STEP | S_EVENT | S_CONTINUOUS | \
                    S_TERMINATED | S_ERROR)
#define READ_STATES (S_INITIALIZATION | S_STEP | S_EVENT | S_CONTINUOUS | S_TERMINATED)
#define WRITE_STATES (S_INSTANTIATED | S_INITIALIZATION | S_STEP | S_EVENT | S_CONTINUOUS)
#define ME_STATES (S_INITIALIZATION | S_EVENT | S_CONTINUOUS | S_TERMINATED)
#define BIT(type) (1u << (type))

/* Provided by the FMI layer: hand one message to the importer's logger. */
static void layer_log(const Instance *m, int status, const char *message);

static void log_status(const Instance *m, int status, const char *format, ...) {
    char message[512];
    va_list args;
    if (status == STATUS_OK && !m->logging) return;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    layer_log(m, status, message);
}

/* The one error exit: log, enter the Error state, return the status to hand back. */
static int fail(Instance *m, const char *function, const char *format, ...) {
    char message[400];
    va_list args;
    if (m == NULL) return STATUS_ERROR;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    m->state = S_ERROR;
    log_status(m, STATUS_ERROR, "%s: %s", function, message);
    return STATUS_ERROR;
}

/* Whether `function` may run in the instance's state (a set of ModelState bits); logs if not. */
static bool allowed(Instance *m, const char *function, unsigned states) {
    if (m == NULL) return false;
    if (m->state & states) return true;
    fail(m, function, "not allowed in state %d", (int)m->state);
    return false;
}

/* allowed(), and an array argument of the length expected. */
static bool allowed_array(Instance *m, const char *function, unsigned states, size_t given,
                          size_t expected) {
    if (!allowed(m, function, states)) return false;
    if (given == expected) return true;
    fail(m, function, "%zu values for %zu expected", given, expected);
    return false;
}

static const char *type_name(VarType type) {
    static const char *const names[] = {"Float64", "Float32", "Int8", "UInt8", "Int16",
        "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Boolean", "Enumeration", "Binary"};
    return names[type];
}

static Instance *instantiate(const char *name, const char *token, bool model_exchange,
                             void (*logger)(void), void *environment, const void *callbacks,
                             bool logging) {
    Instance *m = calloc(1, sizeof *m);
    if (m == NULL) return NULL;
    m->name = malloc(strlen(name ? name : "") + 1);
    if (m->name == NULL) { free(m); return NULL; }
    strcpy(m->name, name ? name : "");
    m->logger = logger;
    m->environment = environment;
    m->callbacks = callbacks;
    m->logging = logging;
    m->model_exchange = model_exchange;
    if (token == NULL || strcmp(token, INSTANTIATION_TOKEN) != 0) {
        log_status(m, STATUS_ERROR, "instantiate: token %s is not this FMU's %s",
                   token ? token : "(null)", INSTANTIATION_TOKEN);
        free(m->name);
        free(m);
        return NULL;
    }
    set_start_values(m->v);
    m->state = S_INSTANTIATED;
    return m;
}

static void free_instance(Instance *m) {
    if (m == NULL) return;
    free(m->name);
    free(m);
}

static void reset(Instance *m) {
    memset(m->v, 0, sizeof m->v);
    set_start_values(m->v);
    m->time = 0;
    m->state = S_INSTANTIATED;
    m->terminate = false;
}

/* Bring calculated variables up to date with time, states and inputs. */
static void refresh(Instance *m) {
    m->v[0].f64 = m->time; /* value reference 0 is always the independent variable time */
    model_update(m);
}

/* The variable `vr` for reading as one of `types` (bits 1 << VarType), or NULL (logged). */
static Value *readable(Instance *m, const char *function, unsigned vr, unsigned types) {
    if (vr >= N_VARIABLES || VARIABLES[vr].name == NULL) {
        fail(m, function, "no variable has value reference %u", vr);
        return NULL;
    }
    if (!(types & (1u << VARIABLES[vr].type))) {
        fail(m, function, "variable %s (value reference %u) is %s", VARIABLES[vr].name, vr,
             type_name(VARIABLES[vr].type));
        return NULL;
    }
    return &m->v[vr];
}

/* As readable(), for writing: inputs always, variables with a start value only before
 * initialization ends, anything else never. */
static Value *writable(Instance *m, const char *function, unsigned vr, unsigned types) {
    Value *value = readable(m, function, vr, types);
    const VarInfo *info = value ? &VARIABLES[vr] : NULL;
    if (value == NULL || info->causality == C_INPUT) return value;
    if (info->has_start && info->causality != C_INDEPENDENT
        && (m->state & (S_INSTANTIATED | S_INITIALIZATION))) return value;
    fail(m, function, "variable %s (value reference %u) cannot be set now", info->name, vr);
    return NULL;
}

static void enter_initialization(Instance *m, double start_time) {
    m->time = start_time;
    m->state = S_INITIALIZATION;
}

/* One pass of discrete updates at the current time; returns whether states changed. */
static bool event_update(Instance *m) {
    bool states_changed;
    refresh(m);
    states_changed = model_event(m);
    refresh(m);
    return states_changed;
}

/* Initialization ends: model exchange enters Event Mode (the importer iterates events),
 * co-simulation handles the initial event itself and enters Step Mode. */
static void exit_initialization(Instance *m) {
    refresh(m);
    if (m->model_exchange) {
        m->state = S_EVENT;
    } else {
        event_update(m);
        m->state = S_STEP;
    }
}

static void get_states(Instance *m, double x[]) {
    size_t i;
    for (i = 0; i < n_states; i++) x[i] = m->v[STATE_VRS[i]].f64;
}

static void set_states(Instance *m, const double x[]) {
    size_t i;
    for (i = 0; i < n_states; i++) m->v[STATE_VRS[i]].f64 = x[i];
}

static void get_derivatives(Instance *m, double dx[]) {
    size_t i;
    refresh(m);
    for (i = 0; i < n_states; i++) dx[i] = m->v[DERIVATIVE_VRS[i]].f64;
}

static void get_event_indicators(Instance *m, double z[]) {
    size_t i;
    refresh(m);
    for (i = 0; i < n_event_indicators; i++) z[i] = m->v[EVENT_INDICATOR_VRS[i]].f64;
}

/* Forward Euler from m->time to t_end (s). If an event indicator changes sign, the step is
 * cut back to the crossing of the Euler segment (linear interpolation of the indicator, exact
 * for an indicator linear in the states) and true is returned: the caller handles the state event there. */
static bool euler_step(Instance *m, double t_end) {
    double x0[N_STATES + 1], dx[N_STATES + 1], z0[N_EVENT_INDICATORS + 1];
    double z1[N_EVENT_INDICATORS + 1], x[N_STATES + 1];
    double t0 = m->time, dt = t_end - t0, theta = 1.0, nudge;
    bool crossed = false;
    size_t i;
    get_states(m, x0);
    get_derivatives(m, dx);
    get_event_indicators(m, z0);
    for (i = 0; i < n_states; i++) x[i] = x0[i] + dt * dx[i];
    set_states(m, x);
    m->time = t_end;
    get_event_indicators(m, z1);
    for (i = 0; i < n_event_indicators; i++)
        if ((z0[i] > 0) != (z1[i] > 0)) {
            crossed = true;
            theta = fmin(theta, z0[i] / (z0[i] - z1[i]));
        }
    if (!crossed) return false;
    /* Back to the crossing; where rounding leaves the indicator just short of it there,
     * a little later (steps of 1e-14, 1e-13, ... of the step), at worst the full step. */
    for (nudge = 1e-14; theta < 1.0; theta = fmin(1.0, theta + nudge), nudge *= 10) {
        double z[N_EVENT_INDICATORS + 1];
        for (i = 0; i < n_states; i++) x[i] = x0[i] + theta * dt * dx[i];
        set_states(m, x);
        m->time = t0 + theta * dt;
        get_event_indicators(m, z);
        for (i = 0; i < n_event_indicators; i++)
            if ((z0[i] > 0) != (z[i] > 0)) return true;
    }
    for (i = 0; i < n_states; i++) x[i] = x0[i] + dt * dx[i];
    set_states(m, x);
    m->time = t_end;
    return true;
}

/* Co-simulation: advance from t (s, must be where the FMU is) by h (s) with forward Euler
 * steps of at most FIXED_SOLVER_STEP, stopping at time events and located state events.
 * STATUS_DISCARD (the FMU stays at its time) when an event asks to end the simulation. */
static int do_step(Instance *m, const char *function, double t, double h) {
    double t_end = t + h, t_next;
    if (fabs(t - m->time) > 1e-9 * (1.0 + fabs(t)))
        return fail(m, function, "communication point %.17g is not the FMU's time %.17g",
                    t, m->time);
    if (h < 0) return fail(m, function, "negative step %g", h);
    m->time = t;
    for (;;) {
        if (time_reached(m, model_next_event_time(m))) {
            event_update(m);
            if (m->terminate) return STATUS_DISCARD;
            if (time_reached(m, model_next_event_time(m)))
                return fail(m, function, "the time event at %.17g did not advance", m->time);
        }
        if (m->time >= t_end) break;
        t_next = fmin(fmin(t_end, m->time + FIXED_SOLVER_STEP), model_next_event_time(m));
        if (euler_step(m, t_next)) {
            event_update(m);
            if (m->terminate) return STATUS_DISCARD;
        }
    }
    m->time = t_end;
    refresh(m);
    return STATUS_OK;
}
