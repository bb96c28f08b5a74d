/* Drives an FMU binary (FMI 2 or 3) through dlopen, for the memory and concurrency tests.
 *
 *   fmu_harness LIB VERSION TOKEN NX IN_VRS OUT_VRS KNOWN_VR UNKNOWN_VR cycles N
 *       N instantiate/initialize/use/free cycles, alternating co-simulation and model
 *       exchange; each uses every feature once (steps, FMU state and its serialization,
 *       directional derivatives, a rejected NaN input); prints a checksum.
 *   fmu_harness LIB VERSION TOKEN NX IN_VRS OUT_VRS KNOWN_VR UNKNOWN_VR threads N STEPS
 *       N co-simulation instances, each with its own inputs, stepped STEPS times: first one
 *       after the other, then concurrently from N threads; exit 0 when every output of every
 *       step is bitwise the same both ways.
 *
 * IN_VRS and OUT_VRS are comma-separated value references ("-" for none). */
#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_VRS 256
#define DT 0.002

static int version;
static const char *token;
static size_t nx, n_in, n_out;
static unsigned int in_vr[MAX_VRS], out_vr[MAX_VRS], known_vr, unknown_vr;

/* The FMI functions used, looked up by name. */
static struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set;
    fmi2GetRealTYPE *get;
    fmi2DoStepTYPE *step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2GetDirectionalDerivativeTYPE *directional;
    fmi2NewDiscreteStatesTYPE *new_discrete_states;
    fmi2EnterContinuousTimeModeTYPE *enter_ct;
    fmi2SetTimeTYPE *set_time;
    fmi2GetContinuousStatesTYPE *get_x;
    fmi2SetContinuousStatesTYPE *set_x;
    fmi2GetDerivativesTYPE *get_dx;
    fmi2CompletedIntegratorStepTYPE *completed;
    fmi2TerminateTYPE *terminate;
} f2;

static struct {
    fmi3InstantiateCoSimulationTYPE *instantiate_cs;
    fmi3InstantiateModelExchangeTYPE *instantiate_me;
    fmi3FreeInstanceTYPE *free_instance;
    fmi3EnterInitializationModeTYPE *enter_init;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3SetFloat64TYPE *set;
    fmi3GetFloat64TYPE *get;
    fmi3DoStepTYPE *step;
    fmi3GetFMUStateTYPE *get_state;
    fmi3SetFMUStateTYPE *set_state;
    fmi3FreeFMUStateTYPE *free_state;
    fmi3SerializedFMUStateSizeTYPE *state_size;
    fmi3SerializeFMUStateTYPE *serialize;
    fmi3DeserializeFMUStateTYPE *deserialize;
    fmi3GetDirectionalDerivativeTYPE *directional;
    fmi3UpdateDiscreteStatesTYPE *update_discrete_states;
    fmi3EnterContinuousTimeModeTYPE *enter_ct;
    fmi3SetTimeTYPE *set_time;
    fmi3GetContinuousStatesTYPE *get_x;
    fmi3SetContinuousStatesTYPE *set_x;
    fmi3GetContinuousStateDerivativesTYPE *get_dx;
    fmi3CompletedIntegratorStepTYPE *completed;
    fmi3TerminateTYPE *terminate;
} f3;

static void fail(const char *what) {
    fprintf(stderr, "fmu_harness: %s\n", what);
    exit(2);
}

static void *symbol(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (!p) fail(name);
    return p;
}

/* ISO C does not convert void * to function pointers: copy the address. */
#define LOAD(field, name)                                                                      \
    do {                                                                                       \
        void *p_ = symbol(lib, name);                                                          \
        memcpy(&(field), &p_, sizeof p_);                                                      \
    } while (0)

static void load(void *lib) {
    if (version == 2) {
        LOAD(f2.instantiate, "fmi2Instantiate");
        LOAD(f2.free_instance, "fmi2FreeInstance");
        LOAD(f2.setup, "fmi2SetupExperiment");
        LOAD(f2.enter_init, "fmi2EnterInitializationMode");
        LOAD(f2.exit_init, "fmi2ExitInitializationMode");
        LOAD(f2.set, "fmi2SetReal");
        LOAD(f2.get, "fmi2GetReal");
        LOAD(f2.step, "fmi2DoStep");
        LOAD(f2.get_state, "fmi2GetFMUstate");
        LOAD(f2.set_state, "fmi2SetFMUstate");
        LOAD(f2.free_state, "fmi2FreeFMUstate");
        LOAD(f2.state_size, "fmi2SerializedFMUstateSize");
        LOAD(f2.serialize, "fmi2SerializeFMUstate");
        LOAD(f2.deserialize, "fmi2DeSerializeFMUstate");
        LOAD(f2.directional, "fmi2GetDirectionalDerivative");
        LOAD(f2.new_discrete_states, "fmi2NewDiscreteStates");
        LOAD(f2.enter_ct, "fmi2EnterContinuousTimeMode");
        LOAD(f2.set_time, "fmi2SetTime");
        LOAD(f2.get_x, "fmi2GetContinuousStates");
        LOAD(f2.set_x, "fmi2SetContinuousStates");
        LOAD(f2.get_dx, "fmi2GetDerivatives");
        LOAD(f2.completed, "fmi2CompletedIntegratorStep");
        LOAD(f2.terminate, "fmi2Terminate");
    } else {
        LOAD(f3.instantiate_cs, "fmi3InstantiateCoSimulation");
        LOAD(f3.instantiate_me, "fmi3InstantiateModelExchange");
        LOAD(f3.free_instance, "fmi3FreeInstance");
        LOAD(f3.enter_init, "fmi3EnterInitializationMode");
        LOAD(f3.exit_init, "fmi3ExitInitializationMode");
        LOAD(f3.set, "fmi3SetFloat64");
        LOAD(f3.get, "fmi3GetFloat64");
        LOAD(f3.step, "fmi3DoStep");
        LOAD(f3.get_state, "fmi3GetFMUState");
        LOAD(f3.set_state, "fmi3SetFMUState");
        LOAD(f3.free_state, "fmi3FreeFMUState");
        LOAD(f3.state_size, "fmi3SerializedFMUStateSize");
        LOAD(f3.serialize, "fmi3SerializeFMUState");
        LOAD(f3.deserialize, "fmi3DeserializeFMUState");
        LOAD(f3.directional, "fmi3GetDirectionalDerivative");
        LOAD(f3.update_discrete_states, "fmi3UpdateDiscreteStates");
        LOAD(f3.enter_ct, "fmi3EnterContinuousTimeMode");
        LOAD(f3.set_time, "fmi3SetTime");
        LOAD(f3.get_x, "fmi3GetContinuousStates");
        LOAD(f3.set_x, "fmi3SetContinuousStates");
        LOAD(f3.get_dx, "fmi3GetContinuousStateDerivatives");
        LOAD(f3.completed, "fmi3CompletedIntegratorStep");
        LOAD(f3.terminate, "fmi3Terminate");
    }
}

/* Loggers: format the message (as an importer would) and drop it. */
static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                 fmi2String category, fmi2String message, ...) {
    char text[2048];
    va_list ap;
    (void)env;
    (void)name;
    (void)status;
    (void)category;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap);
    va_end(ap);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                 fmi3String message) {
    (void)env;
    (void)status;
    (void)category;
    (void)message;
}

static const fmi2CallbackFunctions callbacks2 = {logger2, calloc, free, NULL, NULL};

#define CHECK(call)                                                                            \
    do {                                                                                       \
        if ((call) > 1) fail(#call);                                                           \
    } while (0)

/* --- one instance, either version, either interface --------------------------------------- */

typedef struct {
    void *c;
    int me;
} Fmu;

static Fmu instantiate(const char *name, int me) {
    Fmu fmu = {NULL, me};
    if (version == 2)
        fmu.c = f2.instantiate(name, me ? fmi2ModelExchange : fmi2CoSimulation, token, "",
                               &callbacks2, fmi2False, fmi2False);
    else if (me)
        fmu.c = f3.instantiate_me(name, token, "", false, false, NULL, logger3);
    else
        fmu.c = f3.instantiate_cs(name, token, "", false, false, false, false, NULL, 0, NULL,
                                  logger3, NULL);
    if (!fmu.c) fail("instantiate");
    return fmu;
}

static void initialize(Fmu *fmu) {
    if (version == 2) {
        CHECK(f2.setup(fmu->c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        CHECK(f2.enter_init(fmu->c));
        CHECK(f2.exit_init(fmu->c));
    } else {
        CHECK(f3.enter_init(fmu->c, false, 0.0, 0.0, false, 0.0));
        CHECK(f3.exit_init(fmu->c));
    }
    if (!fmu->me) return;
    if (version == 2) {
        fmi2EventInfo info;
        CHECK(f2.new_discrete_states(fmu->c, &info));
        CHECK(f2.enter_ct(fmu->c));
    } else {
        fmi3Boolean a, b, c, d, e;
        fmi3Float64 next;
        CHECK(f3.update_discrete_states(fmu->c, &a, &b, &c, &d, &e, &next));
        CHECK(f3.enter_ct(fmu->c));
    }
}

static int set(Fmu *fmu, const unsigned int *vr, size_t n, const double *v) {
    return version == 2 ? (int)f2.set(fmu->c, vr, n, v) : (int)f3.set(fmu->c, vr, n, v, n);
}

static void get(Fmu *fmu, const unsigned int *vr, size_t n, double *v) {
    CHECK(version == 2 ? (int)f2.get(fmu->c, vr, n, v) : (int)f3.get(fmu->c, vr, n, v, n));
}

static void step(Fmu *fmu, double t, double h) {
    if (version == 2) {
        CHECK(f2.step(fmu->c, t, h, fmi2True));
    } else {
        fmi3Boolean event, terminate, early;
        fmi3Float64 last;
        CHECK(f3.step(fmu->c, t, h, true, &event, &terminate, &early, &last));
    }
}

static void free_instance(Fmu *fmu) {
    if (version == 2)
        f2.free_instance(fmu->c);
    else
        f3.free_instance(fmu->c);
}

static void inputs(int id, long k, double *u) {
    size_t i;
    for (i = 0; i < n_in; i++) u[i] = 0.1 * sin(0.01 * (double)k + (double)(id + (int)i));
}

/* --- cycles ------------------------------------------------------------------------------- */

/* Snapshot, serialize, deserialize, restore, free both. */
static void round_trip_state(Fmu *fmu) {
    void *state = NULL, *copy = NULL;
    unsigned char *bytes;
    size_t size = 0;
    if (version == 2) {
        CHECK(f2.get_state(fmu->c, &state));
        CHECK(f2.state_size(fmu->c, state, &size));
        bytes = malloc(size);
        CHECK(f2.serialize(fmu->c, state, (fmi2Byte *)bytes, size));
        CHECK(f2.deserialize(fmu->c, (const fmi2Byte *)bytes, size, &copy));
        CHECK(f2.set_state(fmu->c, copy));
        CHECK(f2.free_state(fmu->c, &copy));
        CHECK(f2.free_state(fmu->c, &state));
    } else {
        CHECK(f3.get_state(fmu->c, &state));
        CHECK(f3.state_size(fmu->c, state, &size));
        bytes = malloc(size);
        CHECK(f3.serialize(fmu->c, state, bytes, size));
        CHECK(f3.deserialize(fmu->c, bytes, size, &copy));
        CHECK(f3.set_state(fmu->c, copy));
        CHECK(f3.free_state(fmu->c, &copy));
        CHECK(f3.free_state(fmu->c, &state));
    }
    free(bytes);
}

static double directional(Fmu *fmu) {
    const double seed = 1.0;
    double sensitivity = 0.0;
    if (version == 2)
        CHECK(f2.directional(fmu->c, &unknown_vr, 1, &known_vr, 1, &seed, &sensitivity));
    else
        CHECK(f3.directional(fmu->c, &unknown_vr, 1, &known_vr, 1, &seed, 1, &sensitivity, 1));
    return sensitivity;
}

/* Model exchange: a few explicit Euler steps of the importer's own. */
static void model_exchange_steps(Fmu *fmu, double *x, double *dx) {
    int k;
    size_t i;
    for (k = 0; k < 10; k++) {
        if (version == 2) {
            fmi2Boolean event, terminate;
            CHECK(f2.set_time(fmu->c, k * DT));
            CHECK(f2.get_x(fmu->c, x, nx));
            CHECK(f2.get_dx(fmu->c, dx, nx));
            for (i = 0; i < nx; i++) x[i] += DT * dx[i];
            CHECK(f2.set_x(fmu->c, x, nx));
            CHECK(f2.completed(fmu->c, fmi2True, &event, &terminate));
        } else {
            fmi3Boolean event, terminate;
            CHECK(f3.set_time(fmu->c, k * DT));
            CHECK(f3.get_x(fmu->c, x, nx));
            CHECK(f3.get_dx(fmu->c, dx, nx));
            for (i = 0; i < nx; i++) x[i] += DT * dx[i];
            CHECK(f3.set_x(fmu->c, x, nx));
            CHECK(f3.completed(fmu->c, true, &event, &terminate));
        }
    }
}

static int cycles(long n) {
    double *u = calloc(n_in + 1, sizeof(double)), *y = calloc(n_out + 1, sizeof(double));
    double *x = calloc(nx + 1, sizeof(double)), *dx = calloc(nx + 1, sizeof(double));
    const double nan = NAN;
    double checksum = 0.0;
    long c;
    int k;
    size_t i;
    for (c = 0; c < n; c++) {
        Fmu fmu = instantiate("cycle", (int)(c % 2));
        initialize(&fmu);
        if (fmu.me) {
            model_exchange_steps(&fmu, x, dx);
        } else {
            for (k = 0; k < 10; k++) {
                inputs(0, k, u);
                if (n_in) CHECK(set(&fmu, in_vr, n_in, u));
                step(&fmu, k * DT, DT);
            }
        }
        round_trip_state(&fmu);
        checksum += directional(&fmu);
        get(&fmu, out_vr, n_out, y);
        for (i = 0; i < n_out; i++) checksum += y[i];
        if (n_in && set(&fmu, in_vr, 1, &nan) != 3) fail("a NaN input was accepted");
        free_instance(&fmu);
    }
    printf("cycles: %ld, checksum %.17g\n", n, checksum);
    free(u);
    free(y);
    free(x);
    free(dx);
    return 0;
}

/* --- threads ------------------------------------------------------------------------------ */

typedef struct {
    int id;
    long steps;
    double *trajectory; /* steps * n_out */
} Job;

static void *run_job(void *arg) {
    Job *job = arg;
    double u[MAX_VRS];
    char name[32];
    long k;
    Fmu fmu;
    snprintf(name, sizeof name, "thread%d", job->id);
    fmu = instantiate(name, 0);
    initialize(&fmu);
    for (k = 0; k < job->steps; k++) {
        inputs(job->id, k, u);
        if (n_in) CHECK(set(&fmu, in_vr, n_in, u));
        step(&fmu, k * DT, DT);
        get(&fmu, out_vr, n_out, job->trajectory + k * (long)n_out);
    }
    free_instance(&fmu);
    return NULL;
}

static int threads(int n, long steps) {
    Job *seq = calloc((size_t)n, sizeof(Job)), *par = calloc((size_t)n, sizeof(Job));
    pthread_t *tid = calloc((size_t)n, sizeof(pthread_t));
    int i, same = 1;
    for (i = 0; i < n; i++) {
        Job job = {i, steps, calloc((size_t)steps * n_out + 1, sizeof(double))};
        seq[i] = par[i] = job;
        par[i].trajectory = calloc((size_t)steps * n_out + 1, sizeof(double));
        run_job(&seq[i]);
    }
    for (i = 0; i < n; i++)
        if (pthread_create(&tid[i], NULL, run_job, &par[i]) != 0) fail("pthread_create");
    for (i = 0; i < n; i++) pthread_join(tid[i], NULL);
    for (i = 0; i < n; i++) {
        if (memcmp(seq[i].trajectory, par[i].trajectory, (size_t)steps * n_out * sizeof(double))) {
            printf("threads: instance %d differs from its sequential run\n", i);
            same = 0;
        }
        free(seq[i].trajectory);
        free(par[i].trajectory);
    }
    if (same) printf("threads: %d instances x %ld steps, concurrent == sequential\n", n, steps);
    free(seq);
    free(par);
    free(tid);
    return same ? 0 : 1;
}

static size_t parse_vrs(const char *text, unsigned int *vr) {
    size_t n = 0;
    char *end;
    if (strcmp(text, "-") == 0) return 0;
    while (*text && n < MAX_VRS) {
        vr[n++] = (unsigned int)strtoul(text, &end, 10);
        text = *end == ',' ? end + 1 : end;
    }
    return n;
}

int main(int argc, char **argv) {
    void *lib;
    int status;
    if (argc < 11) fail("usage: see fmu_harness.c");
    version = atoi(argv[2]);
    token = argv[3];
    nx = (size_t)atol(argv[4]);
    n_in = parse_vrs(argv[5], in_vr);
    n_out = parse_vrs(argv[6], out_vr);
    known_vr = (unsigned int)atol(argv[7]);
    unknown_vr = (unsigned int)atol(argv[8]);
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) fail(dlerror());
    load(lib);
    if (strcmp(argv[9], "cycles") == 0)
        status = cycles(atol(argv[10]));
    else if (strcmp(argv[9], "threads") == 0 && argc > 11)
        status = threads(atoi(argv[10]), atol(argv[11]));
    else
        fail("mode must be cycles N or threads N STEPS");
    dlclose(lib);
    return status;
}
