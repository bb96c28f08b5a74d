/* Radau IIA in RADAU5's transformed form; see fcs_radau.h. */
#include "fcs_radau.h"
#include "fcs_linalg.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Newton iteration of the stage equations.  Converged when every stage increment is at most
 * NEWTON_TOL times its scale |x_i| + |Z_i| + dt sum_j |J_ij| |x_j|: the state, the stage
 * increment and the size of the terms that make up dt x_i' (round-off of the stage equation is
 * relative to these, so a rate near zero made of large cancelling terms still converges);
 * diverged when the scaled increment does not shrink. */
#define NEWTON_TOL 1e-10
#define NEWTON_MAX_ITER 10
#define FCS_STR(v) #v
#define FCS_XSTR(v) FCS_STR(v)

/* T, T^-1: T^-1 A^-1 T = [u1 0 0; 0 alpha -beta; 0 beta alpha] (RADAU5's constants);
 * E: the error estimate's weights e_a (dt-free), from RADAU5's DD1..DD3. */
static const double T[3][3] = {
    {9.1232394870892942792e-02, -0.14125529502095420843, -3.0029194105147424492e-02},
    {0.24171793270710701896, 0.20412935229379993199, 0.38294211275726193779},
    {0.96604818261509293619, 1.0, 0.0}};
static const double TI[3][3] = {
    {4.3255798900631553510, 0.33919925181580986954, 0.54177053993587487119},
    {-4.1787185915519047273, -0.32768282076106238708, 0.47662355450055045196},
    {-0.50287263494578687595, 2.5719269498556054292, -0.59603920482822492497}};
#define RADAU_U1 3.6378342527444957322     /* real eigenvalue of A^-1 */
#define RADAU_ALPHA 2.6810828736277521339  /* complex pair alpha +- i beta */
#define RADAU_BETA 3.0504301992474105694

struct FcsRadau {
    int nx;
    double dt;        /* the step the factors are for */
    double *e1;       /* nx^2: LU of (u1 / dt) I - J */
    double *e2r, *e2i;/* nx^2 each: LU of ((alpha + i beta) / dt) I - J */
    int *p1, *p2;     /* nx each: row exchanges */
    double *z, *w;    /* 3nx each: stage increments Z and their transform W */
    double *fz;       /* 3nx: rhs at the stages */
    double *r;        /* 3nx: the transformed residual, then the increment of W */
    double *xs;       /* nx: one stage state */
    double *terms;    /* nx: dt sum_j |J_ij| |x_j|, part of the increments' scale */
    double *err, *f2; /* nx each: the error estimate and its (sum e_a Z_a) / dt part */
};

FcsRadau *fcs_radau_new(int nx) {
    const size_t n = (size_t)nx, n2 = n * n + 1;
    FcsRadau *r = calloc(1, sizeof *r);
    if (!r) return NULL;
    r->nx = nx;
    r->e1 = calloc(n2, sizeof(double));
    r->e2r = calloc(n2, sizeof(double));
    r->e2i = calloc(n2, sizeof(double));
    r->p1 = calloc(n + 1, sizeof(int));
    r->p2 = calloc(n + 1, sizeof(int));
    r->z = calloc(3 * n + 1, sizeof(double));
    r->w = calloc(3 * n + 1, sizeof(double));
    r->fz = calloc(3 * n + 1, sizeof(double));
    r->r = calloc(3 * n + 1, sizeof(double));
    r->xs = calloc(n + 1, sizeof(double));
    r->terms = calloc(n + 1, sizeof(double));
    r->err = calloc(n + 1, sizeof(double));
    r->f2 = calloc(n + 1, sizeof(double));
    if (!r->e1 || !r->e2r || !r->e2i || !r->p1 || !r->p2 || !r->z || !r->w || !r->fz || !r->r ||
        !r->xs || !r->terms || !r->err || !r->f2) {
        fcs_radau_free(r);
        return NULL;
    }
    return r;
}

void fcs_radau_free(FcsRadau *r) {
    if (!r) return;
    free(r->e1);
    free(r->e2r);
    free(r->e2i);
    free(r->p1);
    free(r->p2);
    free(r->z);
    free(r->w);
    free(r->fz);
    free(r->r);
    free(r->xs);
    free(r->terms);
    free(r->err);
    free(r->f2);
    free(r);
}

static int failed(FcsNewtonFailure *f, const char *what, double value) {
    f->what = what;
    f->value = value;
    return 0;
}

int fcs_radau_factor(FcsRadau *r, const double *jac, double dt, FcsNewtonFailure *f) {
    const int nx = r->nx;
    int i, k;
    for (i = 0; i < nx * nx; i++) {
        if (!isfinite(jac[i]))
            return failed(f, "the Jacobian d rhs / d x has a non-finite entry", jac[i]);
        r->e1[i] = -jac[i];
        r->e2r[i] = -jac[i];
        r->e2i[i] = 0.0;
    }
    for (i = 0; i < nx; i++) {
        r->e1[i + (long)i * nx] += RADAU_U1 / dt;
        r->e2r[i + (long)i * nx] += RADAU_ALPHA / dt;
        r->e2i[i + (long)i * nx] = RADAU_BETA / dt;
    }
    r->dt = 0.0;
    if ((k = fcs_lu_factor(r->e1, nx, r->p1)) != 0 ||
        (k = fcs_lu_factor_complex(r->e2r, r->e2i, nx, r->p2)) != 0)
        return failed(f, "the Newton matrix I - h (A x J) is singular at column", (double)k);
    r->dt = dt;
    return 1;
}

double fcs_radau_step_size(const FcsRadau *r) { return r->dt; }

int fcs_radau_solve(FcsRadau *r, const FcsPlant *plant, const double *x, const double *f0,
                    const double *jac, double *x_new, int *iterations, FcsNewtonFailure *f) {
    const int nx = r->nx;
    const double dt = r->dt, a1 = RADAU_U1 / dt, ar = RADAU_ALPHA / dt, ai = RADAU_BETA / dt;
    double previous = HUGE_VAL;
    double *w1 = r->w, *w2 = w1 + nx, *w3 = w2 + nx, *d1 = r->r, *d2 = d1 + nx, *d3 = d2 + nx;
    int a, i, j, it;
    for (i = 0; i < nx; i++) r->terms[i] = 0.0;
    for (j = 0; j < nx; j++)
        for (i = 0; i < nx; i++) r->terms[i] += dt * fabs(jac[i + (long)j * nx] * x[j]);
    memset(r->z, 0, 3 * (size_t)nx * sizeof(double));
    memset(r->w, 0, 3 * (size_t)nx * sizeof(double));
    for (it = 1; it <= NEWTON_MAX_ITER; it++) {
        double norm = 0.0;
        *iterations = it;
        if (it == 1) {  /* Z = 0: the three stages are at x */
            for (a = 0; a < 3; a++) memcpy(r->fz + a * nx, f0, (size_t)nx * sizeof(double));
        } else {
            for (a = 0; a < 3; a++) {
                for (i = 0; i < nx; i++) r->xs[i] = x[i] + r->z[a * nx + i];
                fcs_plant_rhs(plant, r->xs, r->fz + a * nx);
            }
        }
        for (i = 0; i < nx; i++) {  /* residual of Lambda W / dt = T^-1 F, transformed */
            const double g1 = r->fz[i], g2 = r->fz[nx + i], g3 = r->fz[2 * nx + i];
            d1[i] = TI[0][0] * g1 + TI[0][1] * g2 + TI[0][2] * g3 - a1 * w1[i];
            d2[i] = TI[1][0] * g1 + TI[1][1] * g2 + TI[1][2] * g3 - ar * w2[i] + ai * w3[i];
            d3[i] = TI[2][0] * g1 + TI[2][1] * g2 + TI[2][2] * g3 - ar * w3[i] - ai * w2[i];
            if (!isfinite(d1[i]) || !isfinite(d2[i]) || !isfinite(d3[i]))
                return failed(f, "the right-hand side is not finite at a stage, stage "
                              "equation residual", isfinite(d1[i]) ? d2[i] + d3[i] : d1[i]);
        }
        fcs_lu_solve(r->e1, nx, r->p1, d1);
        fcs_lu_solve_complex(r->e2r, r->e2i, nx, r->p2, d2, d3);
        for (i = 0; i < nx; i++) {
            w1[i] += d1[i];
            w2[i] += d2[i];
            w3[i] += d3[i];
            for (a = 0; a < 3; a++) {  /* Delta Z = T Delta W, Z = T W */
                const double dz = T[a][0] * d1[i] + T[a][1] * d2[i] + T[a][2] * d3[i];
                double *z = r->z + a * nx + i, scale, e;
                *z = T[a][0] * w1[i] + T[a][1] * w2[i] + T[a][2] * w3[i];
                scale = fabs(x[i]) + fabs(*z) + r->terms[i] + DBL_MIN;
                e = fabs(dz) / scale;
                if (!(e <= norm)) norm = e;  /* also propagates NaN */
            }
        }
        if (norm <= NEWTON_TOL) {
            for (i = 0; i < nx; i++) x_new[i] = x[i] + r->z[2 * nx + i];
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

static double scaled_norm(const double *v, const double *scale, int n) {
    double sum = 0.0;
    int i;
    for (i = 0; i < n; i++) sum += (v[i] / scale[i]) * (v[i] / scale[i]);
    return sqrt(sum / (double)n);
}

double fcs_radau_error(FcsRadau *r, const FcsPlant *plant, const double *x, const double *f0,
                       const double *scale, int refine) {
    const int nx = r->nx;
    const double s6 = sqrt(6.0);
    const double e1 = -(13.0 + 7.0 * s6) / 3.0 / r->dt, e2 = (-13.0 + 7.0 * s6) / 3.0 / r->dt,
                 e3 = -1.0 / 3.0 / r->dt;
    double err;
    int i;
    for (i = 0; i < nx; i++) {
        r->f2[i] = e1 * r->z[i] + e2 * r->z[nx + i] + e3 * r->z[2 * nx + i];
        r->err[i] = r->f2[i] + f0[i];
    }
    fcs_lu_solve(r->e1, nx, r->p1, r->err);
    err = scaled_norm(r->err, scale, nx);
    if (!(err < 1.0) && refine) {
        for (i = 0; i < nx; i++) r->xs[i] = x[i] + r->err[i];
        fcs_plant_rhs(plant, r->xs, r->err);
        for (i = 0; i < nx; i++) r->err[i] += r->f2[i];
        fcs_lu_solve(r->e1, nx, r->p1, r->err);
        err = scaled_norm(r->err, scale, nx);
    }
    return isfinite(err) ? err : HUGE_VAL;
}
