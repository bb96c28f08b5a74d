/* The embedded fixed-step solvers; see fcs_solver.h. */
#include "fcs_solver.h"
#include "fcs_linalg.h"
#include "fcs_resolution.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Newton iteration of the Radau IIA stage equations.  Converged when every increment is at
 * most NEWTON_TOL times its scale |x_i| + |Z_i| + dt sum_j |J_ij| |x_j|: the state, the stage
 * increment and the size of the terms that make up dt x_i' (round-off of the stage equation is
 * relative to these, so a rate near zero made of large cancelling terms still converges);
 * diverged when the scaled increment does not shrink. */
#define NEWTON_TOL 1e-10
#define NEWTON_MAX_ITER 10
#define FCS_STR(v) #v
#define FCS_XSTR(v) FCS_STR(v)

struct FcsSolver {
    int nx, nu;
    double *f0;       /* nx: rhs at the start of the doStep (the first RK4 stage too) */
    double *stage;    /* 5nx: RK4 stages k1..k4 and the trial state */
    double *x_start;  /* nx: the state at the start of the doStep, restored on failure */
    double *jac;      /* nx*(nx+nu): d rhs / d [x; u] at the start of the sub-step */
    double *newton;   /* (3nx)^2: I - dt (A (x) J), then its LU factors */
    int *piv;         /* 3nx: LU row exchanges */
    double *z;        /* 3nx: stage increments Z_a = X_a - x, a = 0, 1, 2 */
    double *r;        /* 3nx: residual, then the Newton increment */
    double *fz;       /* 3nx: rhs at the stages */
    double *xs;       /* nx: one stage state x + Z_a */
    double *terms;    /* nx: dt sum_j |J_ij| |x_j|, part of the increments' scale */
    FcsResolution *resolution;
};

FcsSolver *fcs_solver_new(const FcsModel *m) {
    const size_t nx = (size_t)m->nx, n = 3 * nx;
    FcsSolver *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    w->nx = m->nx;
    w->nu = m->nu;
    w->f0 = calloc(nx + 1, sizeof(double));
    w->stage = calloc(5 * nx + 1, sizeof(double));
    w->x_start = calloc(nx + 1, sizeof(double));
    w->jac = calloc(nx * (nx + (size_t)m->nu) + 1, sizeof(double));
    w->newton = calloc(n * n + 1, sizeof(double));
    w->piv = calloc(n + 1, sizeof(int));
    w->z = calloc(n + 1, sizeof(double));
    w->r = calloc(n + 1, sizeof(double));
    w->fz = calloc(n + 1, sizeof(double));
    w->xs = calloc(nx + 1, sizeof(double));
    w->terms = calloc(nx + 1, sizeof(double));
    w->resolution = fcs_resolution_new(m->nx, m->nq);
    if (!w->f0 || !w->stage || !w->x_start || !w->jac || !w->newton || !w->piv || !w->z ||
        !w->r || !w->fz || !w->xs || !w->terms || !w->resolution) {
        fcs_solver_free(w);
        return NULL;
    }
    return w;
}

void fcs_solver_free(FcsSolver *w) {
    if (!w) return;
    free(w->f0);
    free(w->stage);
    free(w->x_start);
    free(w->jac);
    free(w->newton);
    free(w->piv);
    free(w->z);
    free(w->r);
    free(w->fz);
    free(w->xs);
    free(w->terms);
    fcs_resolution_free(w->resolution);
    free(w);
}

void fcs_solver_reset(FcsSolver *w) { fcs_resolution_reset(w->resolution); }

/* R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24: RK4 applied to y' = lambda y, z = dt lambda. */
static void rk4_amplification(double re, double im, double *r_re, double *r_im) {
    static const double c[5] = {1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0};
    double a = c[0], b = 0.0, t;
    int k;
    for (k = 1; k < 5; k++) {  /* Horner: (a + i b) <- (a + i b) z + c[k] */
        t = a * re - b * im + c[k];
        b = a * im + b * re;
        a = t;
    }
    *r_re = a;
    *r_im = b;
}

/* R(z) = (1 + 2z/5 + z^2/20) / (1 - 3z/5 + 3z^2/20 - z^3/60): 3-stage Radau IIA, the (2, 3)
 * Pade approximant of e^z (Hairer & Wanner II, IV.5). */
static void radau_amplification(double re, double im, double *r_re, double *r_im) {
    const double z2re = re * re - im * im, z2im = 2.0 * re * im;
    const double z3re = z2re * re - z2im * im, z3im = z2re * im + z2im * re;
    const double pre = 1.0 + 0.4 * re + z2re / 20.0, pim = 0.4 * im + z2im / 20.0;
    const double qre = 1.0 - 0.6 * re + 0.15 * z2re - z3re / 60.0;
    const double qim = -0.6 * im + 0.15 * z2im - z3im / 60.0;
    const double q2 = qre * qre + qim * qim;
    *r_re = (pre * qre + pim * qim) / q2;
    *r_im = (pim * qre - pre * qim) / q2;
}

/* resolved_radius: max |R(z) - e^z| on |z| = 0.6 is 7.2e-4 for RK4, on |z| = 1 it is 4.7e-4 for
 * Radau IIA (tests/test_step_resolution.py) */
static const FcsMethod solver_methods[2] = {
    {"rk4", FCS_SOLVER_RK4, rk4_amplification, 0.6},
    {"radau_iia", FCS_SOLVER_RADAU_IIA, radau_amplification, 1.0},
};

/* One RK4 sub-step; k1 = rhs(x) is already in w->stage. */
static void rk4_step(FcsSolver *w, const FcsPlant *plant, double *x, double dt) {
    const int nx = w->nx;
    double *k1 = w->stage, *k2 = k1 + nx, *k3 = k2 + nx, *k4 = k3 + nx, *xt = k4 + nx;
    int i;
    for (i = 0; i < nx; i++) xt[i] = x[i] + 0.5 * dt * k1[i];
    fcs_plant_rhs(plant, xt, k2);
    for (i = 0; i < nx; i++) xt[i] = x[i] + 0.5 * dt * k2[i];
    fcs_plant_rhs(plant, xt, k3);
    for (i = 0; i < nx; i++) xt[i] = x[i] + dt * k3[i];
    fcs_plant_rhs(plant, xt, k4);
    for (i = 0; i < nx; i++) x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

/* Radau IIA Butcher matrix A[3 a + b], 3 stages; nodes c = ((4 - sqrt 6)/10, (4 + sqrt 6)/10, 1). */
static void radau_matrix(double A[9]) {
    const double s6 = sqrt(6.0);
    A[0] = (88.0 - 7.0 * s6) / 360.0;
    A[1] = (296.0 - 169.0 * s6) / 1800.0;
    A[2] = (-2.0 + 3.0 * s6) / 225.0;
    A[3] = (296.0 + 169.0 * s6) / 1800.0;
    A[4] = (88.0 + 7.0 * s6) / 360.0;
    A[5] = (-2.0 - 3.0 * s6) / 225.0;
    A[6] = (16.0 - s6) / 36.0;
    A[7] = (16.0 + s6) / 36.0;
    A[8] = 1.0 / 9.0;
}

/* Why a Newton solve failed: a phrase and the value it refers to. */
typedef struct {
    const char *what;
    double value;
} NewtonFailure;

static int failed(NewtonFailure *f, const char *what, double value) {
    f->what = what;
    f->value = value;
    return 0;
}

/* Factor I - dt (A (x) J) with J = d rhs / d x at x into w->newton; 1 on success. */
static int newton_matrix(FcsSolver *w, const FcsPlant *plant, const double *x,
                         const double A[9], double dt, NewtonFailure *f) {
    const int nx = w->nx, n = 3 * nx;
    int a, b, i, j;
    fcs_plant_jac_rhs(plant, x, w->jac);
    for (i = 0; i < nx * nx; i++)
        if (!isfinite(w->jac[i]))
            return failed(f, "the Jacobian d rhs / d x has a non-finite entry", w->jac[i]);
    for (b = 0; b < 3; b++) {
        for (j = 0; j < nx; j++) {
            double *col = w->newton + (long)(b * nx + j) * n;
            const double *jcol = w->jac + (long)j * nx;
            for (a = 0; a < 3; a++)
                for (i = 0; i < nx; i++) col[a * nx + i] = -dt * A[3 * a + b] * jcol[i];
            col[b * nx + j] += 1.0;
        }
    }
    if ((i = fcs_lu_factor(w->newton, n, w->piv)) != 0)
        return failed(f, "the Newton matrix I - h (A x J) is singular at column", (double)i);
    return 1;
}

/* Solve Z = dt (A (x) I) F(x + Z) for the stage increments by simplified Newton with the
 * factors in w->newton, then x <- x + Z_2 (the last stage is the end point); 1 on success,
 * leaving x unchanged on failure. */
static int newton(FcsSolver *w, const FcsPlant *plant, double *x, const double A[9], double dt,
                  NewtonFailure *f) {
    const int nx = w->nx, n = 3 * nx;
    double previous = HUGE_VAL;
    int a, i, j, it;
    for (i = 0; i < nx; i++) w->terms[i] = 0.0;
    for (j = 0; j < nx; j++)
        for (i = 0; i < nx; i++) w->terms[i] += dt * fabs(w->jac[i + (long)j * nx] * x[j]);
    memset(w->z, 0, (size_t)n * sizeof(double));
    for (it = 1; it <= NEWTON_MAX_ITER; it++) {
        double norm = 0.0;
        if (it == 1) {  /* Z = 0: the three stages are at x */
            fcs_plant_rhs(plant, x, w->fz);
            memcpy(w->fz + nx, w->fz, (size_t)nx * sizeof(double));
            memcpy(w->fz + 2 * nx, w->fz, (size_t)nx * sizeof(double));
        } else {
            for (a = 0; a < 3; a++) {
                for (i = 0; i < nx; i++) w->xs[i] = x[i] + w->z[a * nx + i];
                fcs_plant_rhs(plant, w->xs, w->fz + a * nx);
            }
        }
        for (a = 0; a < 3; a++) {
            for (i = 0; i < nx; i++) {
                double *r = w->r + a * nx + i;
                *r = -w->z[a * nx + i] + dt * (A[3 * a] * w->fz[i] + A[3 * a + 1] * w->fz[nx + i]
                                               + A[3 * a + 2] * w->fz[2 * nx + i]);
                if (!isfinite(*r))
                    return failed(f, "the right-hand side is not finite at a stage, stage "
                                  "equation residual", *r);
            }
        }
        fcs_lu_solve(w->newton, n, w->piv, w->r);
        for (i = 0; i < n; i++) w->z[i] += w->r[i];
        for (a = 0; a < 3; a++) {
            for (i = 0; i < nx; i++) {
                const double scale = fabs(x[i]) + fabs(w->z[a * nx + i]) + w->terms[i] + DBL_MIN;
                const double e = fabs(w->r[a * nx + i]) / scale;
                if (!(e <= norm)) norm = e;  /* also propagates NaN */
            }
        }
        if (norm <= NEWTON_TOL) {
            for (i = 0; i < nx; i++) x[i] += w->z[2 * nx + i];
            return 1;
        }
        if (!(norm < previous))
            return failed(f, it == 1 ? "the first increment is not finite"
                                     : "the iteration diverges: scaled increment", norm);
        previous = norm;
    }
    return failed(f, "no convergence in " FCS_XSTR(NEWTON_MAX_ITER) " iterations, last scaled "
                  "increment", previous);
}

/* One Radau IIA sub-step.  *factored is 1 when w->newton holds the factors of an earlier
 * sub-step of this doStep: Newton tries that (stale) Jacobian first, and on failure again with
 * the Jacobian at this sub-step's start; only a failure with a fresh Jacobian is an error. */
static FcsStatus radau_step(FcsSolver *w, const FcsPlant *plant, double *x, const double A[9],
                            double t, double dt, long sub, long n_sub, int *factored,
                            const FcsLogger *log) {
    NewtonFailure f = {"", 0.0};
    if (*factored && newton(w, plant, x, A, dt, &f)) return FCS_OK;
    *factored = newton_matrix(w, plant, x, A, dt, &f);
    if (*factored && newton(w, plant, x, A, dt, &f)) return FCS_OK;
    fcs_logf(log, FCS_ERROR, FCS_CATEGORY_ERROR,
             "solver.method = 1 (radau_iia): Newton iteration failed in sub-step %ld of %ld of "
             "the doStep from t = %.17g s (sub-step %g s): %s (%g); reduce solver.step",
             sub + 1, n_sub, t, dt, f.what, f.value);
    return FCS_ERROR;
}

FcsStatus fcs_solver_advance(FcsSolver *w, const FcsPlant *plant,
                             const FcsSolverSettings *settings, double *x, double t, double h,
                             const FcsLogger *log) {
    const int radau = settings->method == FCS_SOLVER_RADAU_IIA;
    long n = (long)ceil(h / settings->max_step * (1.0 - 1e-12)), s;
    int factored = 0;
    double A[9], dt;
    FcsStatus advice;
    if (n < 1) n = 1;
    dt = h / (double)n;
    fcs_plant_rhs(plant, x, w->f0);
    advice = fcs_resolution_check(w->resolution, plant, x, w->f0, t, dt, settings->max_step,
                                  &solver_methods[radau], settings->strict, log);
    if (!radau) {
        for (s = 0; s < n; s++) {
            if (s == 0) memcpy(w->stage, w->f0, (size_t)w->nx * sizeof(double));
            else fcs_plant_rhs(plant, x, w->stage);
            rk4_step(w, plant, x, dt);
        }
        return advice;
    }
    radau_matrix(A);
    memcpy(w->x_start, x, (size_t)w->nx * sizeof(double));
    for (s = 0; s < n; s++) {
        if (radau_step(w, plant, x, A, t, dt, s, n, &factored, log) != FCS_OK) {
            memcpy(x, w->x_start, (size_t)w->nx * sizeof(double));
            return FCS_ERROR;
        }
    }
    return advice;
}

size_t fcs_solver_saved_count(const FcsModel *m) { return fcs_resolution_saved_count(m->nx); }

void fcs_solver_save(const FcsSolver *w, double *out) { fcs_resolution_save(w->resolution, out); }

void fcs_solver_restore(FcsSolver *w, const double *in) {
    fcs_resolution_restore(w->resolution, in);
}
