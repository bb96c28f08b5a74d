/* The master's loop (cosim/core/master.py) in C, for systems whose every unit is an FMU
 * instance in this process (plant FMUs, symbolic units): one call runs a block of steps.
 *
 * The semantics are the Python loops', call for call (same FMI calls, same order, same
 * arguments), so the results are bit-identical:
 *   step k, t = k·dt (from the integer k):
 *   1. outputs: units in the system's order (non-feedthrough first, then feedthrough ones in
 *      topological order); a feedthrough unit gathers its inputs from the bus, sets them and
 *      gets its outputs; a held unit (period p > 1, sampled at k % p == 0) copies its private
 *      outputs into the bus at its samples. Master "jacobi": only at k = 0.
 *   2. the bus row goes to the sink's block (rows, or none);
 *   3. the inputs of the non-feedthrough units are gathered ("jacobi": of every unit), then
 *      every sampled unit sets its inputs (non-feedthrough ones), steps over p·dt and gets its
 *      outputs (non-feedthrough ones). "jacobi": feedthrough units set their inputs and get
 *      their outputs before the step (their output at t) and again after it (at t + dt).
 * Gathering is copy, then (where a connection has a gain or offset) multiply, then add, each
 * rounded once (built with -ffp-contract=off), as numpy does it.
 *
 * A block ends after the step that filled the sink's rows, after max_steps steps, after the
 * step at which the sink asked for its rows (*flush) or a signal came (SIGINT, SIGTERM: the
 * handler installed by fcs_loop_signals records it and calls the previous one; one the master
 * received before the loop is passed in by fcs_loop_pending), at the last
 * step, at a failed FMI call (status above fmi2Warning: the unit, the call and the step of the
 * time in the message are returned), and before a step at which a symbolic unit is not at its
 * own time (its Python side restarts it or reports the error). Realtime pacing: step k + 1
 * starts no earlier than pace_t0 + (k + 1)·pace_period [s] of CLOCK_MONOTONIC (pace_t0: step
 * 0's end, fixed at the first wait), as the Python master's pacer.
 */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <signal.h>
#include <stddef.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

typedef void (*AnyFunction)(void);

enum { CLOCK_NONE = 0, CLOCK_STATE = 1, CLOCK_STATELESS = 2 };
enum { EVENT_BLOCK = 0, EVENT_END = 1, EVENT_SIGNAL = 2, EVENT_FAILED = 3, EVENT_CLOCK = 4 };
enum { CALL_SET = 0, CALL_STEP = 1, CALL_GET = 2 };

typedef struct {
    int fmi;                         /* 2 or 3 */
    int feedthrough;
    long long period;                /* steps */
    void *instance;
    AnyFunction set, step, get;      /* fmi2SetReal/DoStep/GetReal or the FMI 3 ones */
    const unsigned int *in_vr;
    size_t n_in;
    double *in;                      /* the input buffer the bus is gathered into */
    const unsigned int *out_vr;
    size_t n_out;
    double *out;                     /* where get writes: the bus, or a held unit's buffer */
    double *bus_out;                 /* the unit's slice of the bus */
    size_t n_copies;                 /* in[copy_to[i]] = bus[copy_from[i]] */
    const long long *copy_to;
    const long long *copy_from;
    const double *gain, *offset;     /* NULL, or n_in each: in = in·gain + offset */
    int clock;                       /* a symbolic unit's own time t0 + samples·ts */
    double t0, ts;
    long long samples;
} LoopUnit;

typedef struct {
    double dt;
    long long k;                     /* the next step; advanced by the call */
    long long last;                  /* the last step (its row ends the run) */
    int jacobi;
    double *bus;
    size_t n_bus;
    double *rows;                    /* NULL: rows are not kept */
    long long room;                  /* rows (steps) the block may make, >= 1 */
    const volatile int *flush;       /* != 0: end the block */
    double pace_period;              /* > 0: pace (s per step) */
    double pace_t0;                  /* NaN until the first wait */
    /* results */
    long long rows_written;
    int event, unit, call;
    long long call_k;                /* the step whose time the failed call's message names */
    int signal;
    int status;                      /* the failed call's status */
    int terminate;                   /* doStep asked to end the simulation (FMI 3 flag) */
} Loop;

static volatile sig_atomic_t received;
static struct sigaction previous[2];

static void on_signal(int sig, siginfo_t *info, void *context) {
    const struct sigaction *p = &previous[sig == SIGTERM];
    if (!received) received = sig;
    if (p->sa_flags & SA_SIGINFO) {
        if (p->sa_sigaction) p->sa_sigaction(sig, info, context);
    } else if (p->sa_handler != SIG_DFL && p->sa_handler != SIG_IGN) {
        p->sa_handler(sig);
    }
}

/* install != 0: SIGINT and SIGTERM go through on_signal (then to their handlers of now);
 * 0: those handlers come back. Either forgets a signal received before. Returns 0, or -1 if
 * sigaction failed. */
int fcs_loop_signals(int install) {
    static const int signals[2] = {SIGINT, SIGTERM};
    int i;
    received = 0;
    if (!install) {
        for (i = 0; i < 2; i++)
            if (sigaction(signals[i], &previous[i], NULL) != 0) return -1;
        return 0;
    }
    for (i = 0; i < 2; i++) {
        struct sigaction action;
        if (sigaction(signals[i], NULL, &previous[i]) != 0) return -1;
        action = previous[i];
        action.sa_sigaction = on_signal;
        action.sa_flags |= SA_SIGINFO;
        if (sigaction(signals[i], &action, NULL) != 0) return -1;
    }
    return 0;
}

/* A signal the master received before the loop started (its own handler took it): the loop
 * ends after the row of its first step, as the Python loops do. */
void fcs_loop_pending(int sig) {
    if (!received) received = sig;
}

static int set_inputs(const LoopUnit *u) {
    if (u->fmi == 2)
        return ((fmi2SetRealTYPE *)u->set)(u->instance, u->in_vr, u->n_in, u->in);
    return ((fmi3SetFloat64TYPE *)u->set)(u->instance, u->in_vr, u->n_in, u->in, u->n_in);
}

static int get_outputs(const LoopUnit *u) {
    if (u->fmi == 2)
        return ((fmi2GetRealTYPE *)u->get)(u->instance, u->out_vr, u->n_out, u->out);
    return ((fmi3GetFloat64TYPE *)u->get)(u->instance, u->out_vr, u->n_out, u->out, u->n_out);
}

/* doStep's status; *terminate: FMI 3's terminateSimulation (FMI 2 says it by fmi2Discard). */
static int do_step(const LoopUnit *u, double t, double h, fmi3Boolean *terminate) {
    *terminate = fmi3False;
    if (u->fmi == 2) return ((fmi2DoStepTYPE *)u->step)(u->instance, t, h, fmi2True);
    {
        fmi3Boolean event, early;
        fmi3Float64 last;
        return ((fmi3DoStepTYPE *)u->step)(u->instance, t, h, fmi3True, &event, terminate,
                                           &early, &last);
    }
}

static void gather(const LoopUnit *u, const double *bus) {
    size_t i;
    for (i = 0; i < u->n_copies; i++) u->in[u->copy_to[i]] = bus[u->copy_from[i]];
    if (u->gain) {
        for (i = 0; i < u->n_in; i++) u->in[i] *= u->gain[i];
        for (i = 0; i < u->n_in; i++) u->in[i] += u->offset[i];
    }
}

static double monotonic(void) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

/* Waits until step k's wall time; a signal cuts the wait short. */
static void pace(Loop *L, long long k) {
    const double now = monotonic();
    double ahead;
    if (isnan(L->pace_t0)) L->pace_t0 = now;
    ahead = L->pace_t0 + (double)k * L->pace_period - now;
    if (ahead > 1e-3) {
        struct timespec wait;
        wait.tv_sec = (time_t)ahead;
        wait.tv_nsec = (long)((ahead - (double)wait.tv_sec) * 1e9);
        nanosleep(&wait, NULL);
    }
}

static int failed_with(Loop *L, int unit, int call, long long k, int status, int terminate) {
    L->event = EVENT_FAILED;
    L->unit = unit;
    L->call = call;
    L->call_k = k;
    L->status = status;
    L->terminate = terminate;
    return EVENT_FAILED;
}

static int failed(Loop *L, int unit, int call, long long k) {
    return failed_with(L, unit, call, k, fmi2Error, 0);
}

/* Feedthrough units of a Jacobi step: inputs set and outputs got at step k's time. */
static int jacobi_outputs(Loop *L, LoopUnit *units, int n, long long k) {
    int i;
    for (i = 0; i < n; i++) {
        const LoopUnit *u = &units[i];
        if (!u->feedthrough) continue;
        if (set_inputs(u) > fmi2Warning) return failed(L, i, CALL_SET, k);
        if (get_outputs(u) > fmi2Warning) return failed(L, i, CALL_GET, k);
    }
    return EVENT_BLOCK;
}

/* Runs steps from L->k; returns (and stores in L->event) why the block ended. */
int fcs_loop_run(Loop *L, LoopUnit *units, int n) {
    double *const bus = L->bus;
    const size_t row_bytes = L->n_bus * sizeof(double);
    int i;
    L->rows_written = 0;
    L->signal = 0;
    for (;;) {
        const long long k = L->k;
        const double t = (double)k * L->dt;
        for (i = 0; i < n; i++) {
            const LoopUnit *u = &units[i];
            double own;
            if (u->clock == CLOCK_NONE || k % u->period) continue;
            own = u->t0 + (double)u->samples * u->ts;
            if (t != own && (u->clock == CLOCK_STATELESS
                             || fabs(t - own) > 1e-9 * fmax(1.0, fabs(t)))) {
                L->event = EVENT_CLOCK;
                L->unit = i;
                return EVENT_CLOCK;
            }
        }
        if (!L->jacobi || k == 0) {
            for (i = 0; i < n; i++) {
                const LoopUnit *u = &units[i];
                if (k % u->period) continue;
                if (u->feedthrough) {
                    gather(u, bus);
                    if (u->n_in && set_inputs(u) > fmi2Warning) return failed(L, i, CALL_SET, k);
                    if (get_outputs(u) > fmi2Warning) return failed(L, i, CALL_GET, k);
                }
                if (u->out != u->bus_out) memcpy(u->bus_out, u->out, u->n_out * sizeof(double));
            }
        }
        if (L->rows) memcpy(L->rows + L->rows_written * (long long)L->n_bus, bus, row_bytes);
        L->rows_written++;
        if (k == L->last || received) {
            L->k = k + 1;
            L->signal = received;
            L->event = k == L->last ? EVENT_END : EVENT_SIGNAL;
            return L->event;
        }
        if (L->pace_period > 0) pace(L, k + 1);
        for (i = 0; i < n; i++) {
            const LoopUnit *u = &units[i];
            if (k % u->period == 0 && (L->jacobi || !u->feedthrough)) gather(u, bus);
        }
        if (L->jacobi && jacobi_outputs(L, units, n, k) != EVENT_BLOCK) return EVENT_FAILED;
        for (i = 0; i < n; i++) {
            LoopUnit *u = &units[i];
            const double h = (double)u->period * L->dt;
            if (k % u->period) continue;
            if (!u->feedthrough && u->n_in && set_inputs(u) > fmi2Warning)
                return failed(L, i, CALL_SET, k);
            {
                fmi3Boolean terminate;
                const int status = do_step(u, t, h, &terminate);
                if (status > fmi2Warning || terminate)
                    return failed_with(L, i, CALL_STEP, k, status, terminate);
            }
            if (!u->feedthrough && get_outputs(u) > fmi2Warning)
                return failed(L, i, CALL_GET, k);
            if (u->clock != CLOCK_NONE) u->samples += h == u->ts ? 1 : llround(h / u->ts);
        }
        if (L->jacobi && jacobi_outputs(L, units, n, k + 1) != EVENT_BLOCK) return EVENT_FAILED;
        L->k = k + 1;
        if (L->rows_written >= L->room || *L->flush) {
            L->event = EVENT_BLOCK;
            return EVENT_BLOCK;
        }
    }
}
