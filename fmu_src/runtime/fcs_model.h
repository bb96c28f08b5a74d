/* The interface between the shared FMU runtime and the generated, plant-specific part.
 *
 * Every FMU variable is one double in the instance's value array, indexed by its value
 * reference (vr).  The layout is fixed by the generator:
 *   vr 0                         time
 *   [1, 1+np)                    plant parameters p (the CasADi functions' p argument)
 *   [p_end, p_end+nr)            runtime parameters (solver settings), see FCS_RUNTIME_*
 *   [in_begin, in_begin+nu)      inputs: controls then disturbances (the u argument)
 *   [out_begin, out_begin+ny)    outputs y = h(x, u, p)
 *   [x_begin, x_begin+nx)        continuous states x (local), named state.<name>
 *   [dx_begin, dx_begin+nx)      their derivatives xdot (fcs_plant_rhs), named der(state.<name>)
 * Nothing in this header or in the generated tables is mutable: all instance data lives in
 * the instance (see fcs_instance.h). */
#ifndef FCS_MODEL_H
#define FCS_MODEL_H

#include <stddef.h>

typedef long long int fcs_int;  /* CasADi's casadi_int */

/* A generated CasADi function: f(arg, res, iw, w, mem) and its work-size query. */
typedef int (*fcs_eval_fn)(const double **arg, double **res, fcs_int *iw, double *w, int mem);
typedef int (*fcs_work_fn)(fcs_int *sz_arg, fcs_int *sz_res, fcs_int *sz_iw, fcs_int *sz_w);

typedef struct {
    fcs_eval_fn eval;
    fcs_work_fn work;
} FcsFunction;

typedef enum { FCS_INDEPENDENT, FCS_PARAMETER, FCS_INPUT, FCS_OUTPUT, FCS_LOCAL } FcsCausality;
typedef enum { FCS_FIXED, FCS_TUNABLE, FCS_CONTINUOUS, FCS_DISCRETE } FcsVariability;

/* A parameter's physical range is [lower, upper] (inclusive, as modelDescription.xml's min and
 * max: an open bound "> 0" is lower = DBL_MIN), whole numbers only if `integer`; `expected`
 * says it in words for messages ("K > 0 [N.m/rad]").  A true-plant deviation delta.P has
 * deviation_of = vr of P and P has deviation = vr of delta.P (0: none): P + delta.P must be in
 * P's range. */
typedef struct {
    const char *name;
    FcsCausality causality;
    FcsVariability variability;
    double start;
    double lower;        /* inclusive bound; -HUGE_VAL when none */
    double upper;        /* inclusive bound; +HUGE_VAL when none */
    int integer;
    const char *expected;
    int deviation_of;
    int deviation;
} FcsVariable;

/* A physical range lo <= value <= hi, evaluated by FcsModel.limits as rows (value, lo, hi). */
typedef struct {
    const char *what;
    int is_error;        /* 1: leaving the range fails the step; 0: logged warning */
    const char *explanation;
} FcsLimit;

/* What a discrete-time system adds (fcs_discrete.h): a model with `discrete` set has the update
 * x_{k+1} = F in `rhs` and G in `outputs`; their u argument is the importer's n_in inputs
 * followed by the runtime's auxiliaries t_k and the nw N(0, 1) draws w_k (local variables). */
typedef struct {
    int n_in;       /* inputs set by the importer; nu = n_in + 1 + nw */
    int nw;         /* N(0, 1) draws per sample */
    int ts_vr;      /* value reference of the sample period parameter Ts [s] */
    int seed_vr;    /* value reference of the generator's seed parameter; 0 when nw = 0 */
} FcsDiscrete;

/* Runtime parameters, in this order after the plant parameters. */
enum {
    FCS_RUNTIME_SOLVER_STEP = 0,
    FCS_RUNTIME_SOLVER_METHOD = 1,
    FCS_RUNTIME_STRICT = 2,  /* 1: advisories return a warning status (fcs_log.h) */
    FCS_RUNTIME_SOLVER_TOLERANCE = 3,  /* 0: fixed sub-steps; > 0: adaptive (fcs_solver.h) */
    FCS_RUNTIME_COUNT = 4
};

typedef struct {
    const char *identifier;
    const char *token;
    int nx, nq, np, nu, ny, nlim;  /* nq: coordinates, x = [q (nq); q' (nq); z] */
    int mass_form;                 /* 1: rhs gives phi0 and M(q); 0: xdot itself */
    int n_vars;
    const FcsVariable *variables;       /* n_vars entries, indexed by vr */
    const FcsLimit *limit_info;         /* nlim entries */
    FcsFunction rhs;                    /* (x, u, p) -> (r, M): mass_form: r = phi0 of
                                           E(q) xdot = phi0, E = diag(I, M(q), I), i.e.
                                           [q'; Q - c - G - D; z'], and M = M(q) (nq x nq,
                                           column-major); else r = xdot, M empty (nq = 0: r is
                                           xdot or the discrete update); see fcs_plant_rhs */
    FcsFunction outputs;                /* (x, u, p) -> y */
    FcsFunction x0;                     /* (p) -> x(0) */
    FcsFunction limits;                 /* (x, p) -> [value; lo; hi] rows, 3*nlim */
    FcsFunction mass;                   /* (x, u, p) -> M(q), nq x nq, dense, column-major */
    FcsFunction jac_implicit;           /* (x, u, p, xdot) -> d phi / d [x; u], nx x (nx+nu),
                                           dense, column-major: phi = [q'; Q - c - G - D -
                                           M(q) a; z'] with a = xdot[nq:2nq] held; the Jacobian
                                           of the rhs is diag(I, M, I)^-1 of it (fcs_plant.h) */
    FcsFunction fwd_outputs;            /* (x, u, p, v) -> (d y / d [x; u]) v, ny; v (nx+nu) */
    const FcsDiscrete *discrete;        /* NULL: a continuous-time plant */
} FcsModel;

/* Defined by the generated model.c */
extern const FcsModel fcs_model;

#define FCS_P_BEGIN 1
#define FCS_P_END(m) (1 + (m)->np)
#define FCS_IN_BEGIN(m) (FCS_P_END(m) + FCS_RUNTIME_COUNT)
#define FCS_OUT_BEGIN(m) (FCS_IN_BEGIN(m) + (m)->nu)
#define FCS_X_BEGIN(m) (FCS_OUT_BEGIN(m) + (m)->ny)
#define FCS_DX_BEGIN(m) (FCS_X_BEGIN(m) + (m)->nx)

#endif
