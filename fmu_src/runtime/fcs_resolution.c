/* The step-resolution check; see fcs_resolution.h. */
#include "fcs_resolution.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Subspace-iteration rounds (two products each) at the first check after a reset. */
#define WARM_UP_ROUNDS 8
/* An estimate is trusted when its Ritz vector (a real eigenvalue) or its two-dimensional
 * subspace (a complex pair) is invariant to this fraction: |J y - lambda y| <= FIT_TOL |J y|. */
#define FIT_TOL 1e-2
#define BISECTIONS 60
#define NAMED_STATES 3

struct FcsResolution {
    int nx, nq;
    int active;       /* 1 while an excursion is reported */
    int warm_up;      /* rounds still to do before the estimate is used */
    double sigma;     /* velocity scale of the balanced coordinates, near the last |lambda| */
    double reported;  /* the needed step of the last report of this excursion [s] */
    double *vs;       /* 2nx: an orthonormal basis (balanced) of the iterated subspace, carried
                         from one doStep to the next */
    double *ws;       /* 2nx: J applied to it, balanced */
    double ritz[2];   /* the estimate's Ritz vector in the basis vs (real eigenvalue) */
    int pair;         /* 1: the estimate is a complex pair */
    double *xp;       /* nx: perturbed state */
    double *fp;       /* nx: a direction, then rhs at xp */
};

typedef struct {
    double re, im;
} Complex;

static void seed(FcsResolution *r);

FcsResolution *fcs_resolution_new(int nx, int nq) {
    const size_t n = (size_t)nx + 1;
    FcsResolution *r = calloc(1, sizeof *r);
    if (!r) return NULL;
    r->nx = nx;
    r->nq = nq;
    r->vs = calloc(2 * n, sizeof(double));
    r->ws = calloc(2 * n, sizeof(double));
    r->xp = calloc(n, sizeof(double));
    r->fp = calloc(n, sizeof(double));
    if (!r->vs || !r->ws || !r->xp || !r->fp) {
        fcs_resolution_free(r);
        return NULL;
    }
    fcs_resolution_reset(r);
    return r;
}

void fcs_resolution_free(FcsResolution *r) {
    if (!r) return;
    free(r->vs);
    free(r->ws);
    free(r->xp);
    free(r->fp);
    free(r);
}

static double vec_norm(const double *a, int n) {
    double s = 0.0;
    int i;
    for (i = 0; i < n; i++) s += a[i] * a[i];
    return sqrt(s);
}

static double vec_dot(const double *a, const double *b, int n) {
    double s = 0.0;
    int i;
    for (i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

/* a <- a * s. */
static void vec_scale(double *a, int n, double s) {
    int i;
    for (i = 0; i < n; i++) a[i] *= s;
}

/* a <- a / |a|; 0 when a is zero or not finite (a unchanged). */
static int vec_normalize(double *a, int n) {
    const double s = vec_norm(a, n);
    if (!(s > 0.0) || !isfinite(s)) return 0;
    vec_scale(a, n, 1.0 / s);
    return 1;
}

/* a <- a with its velocity block (states nq .. 2 nq - 1) scaled by f.  Balanced coordinates
 * divide velocities by sigma, so that the position and velocity blocks of the balanced J (a
 * mode of frequency sigma: both of size sigma) match. */
static void scale_velocities(const FcsResolution *r, double *a, double f) {
    vec_scale(a + r->nq, r->nq, f);
}

/* vs <- an orthonormal basis of the span of the two vectors at `w` (Gram-Schmidt); 0 if they
 * have lost a dimension (then a second vector orthogonal to the first is made up). */
static int orthonormalize(FcsResolution *r, const double *w) {
    const int n = r->nx;
    double *a = r->vs, *b = r->vs + n, p;
    int i, k = 0;
    if (w != r->vs) memcpy(r->vs, w, 2 * (size_t)n * sizeof(double));
    if (!vec_normalize(a, n)) return 0;
    p = vec_dot(a, b, n);
    for (i = 0; i < n; i++) b[i] -= p * a[i];
    if (vec_normalize(b, n) && fabs(vec_dot(a, b, n)) < 1e-6) return 1;
    for (i = 1; i < n; i++)  /* dependent: e_k - a_k a, k the smallest component of a */
        if (fabs(a[i]) < fabs(a[k])) k = i;
    for (i = 0; i < n; i++) b[i] = (i == k) - a[k] * a[i];
    return vec_normalize(b, n);
}

/* Starts the iteration afresh: two independent vectors with no symmetry to stick to. */
static void seed(FcsResolution *r) {
    int i;
    for (i = 0; i < r->nx; i++) {
        r->vs[i] = 1.0 / (1.0 + i);
        r->vs[r->nx + i] = i % 2 ? -1.0 : 1.0;
    }
    orthonormalize(r, r->vs);
    r->warm_up = WARM_UP_ROUNDS;
    r->sigma = 1.0;
}

void fcs_resolution_reset(FcsResolution *r) {
    seed(r);
    r->active = 0;
    r->reported = 0.0;
}

/* out = balanced J times the balanced vector `in`, by a forward difference of the rhs at
 * (x, f0), |x| = x_norm (not finite values propagate into out).  The direction in state
 * coordinates is `in` with its velocities times sigma. */
static void jacobian_times(FcsResolution *r, const FcsPlant *plant, const double *x,
                           double x_norm, const double *f0, const double *in, double *out) {
    const int n = r->nx, nq = r->nq;
    const double sigma = r->sigma;
    double eps, size = 0.0;
    int i;
    for (i = 0; i < n; i++) size += in[i] * in[i];
    for (i = nq; i < 2 * nq; i++) size += (sigma * sigma - 1.0) * in[i] * in[i];
    eps = sqrt(DBL_EPSILON) * (1.0 + x_norm) / sqrt(size);
    for (i = 0; i < n; i++) r->xp[i] = x[i] + eps * in[i];
    for (i = nq; i < 2 * nq; i++) r->xp[i] = x[i] + eps * sigma * in[i];
    fcs_plant_rhs(plant, r->xp, r->fp);
    eps = 1.0 / eps;
    for (i = 0; i < n; i++) out[i] = (r->fp[i] - f0[i]) * eps;
    for (i = nq; i < 2 * nq; i++) out[i] /= sigma;
}

/* One round of subspace iteration with two vectors, in balanced coordinates: W = J V,
 * H = V^T W (Rayleigh-Ritz), lambda the eigenvalue of H of largest magnitude, then
 * V <- orth(W) (rebalanced when |lambda| has moved off sigma by more than 2x).  With V
 * orthonormal, the residuals and the new basis come from H and the Gram matrix G = W^T W:
 * |W - V H|^2 = tr G - |H|^2, |W s - mu V s|^2 = s^T G s - 2 mu s^T H s + mu^2 |s|^2.
 * Returns 1 with *lambda when the estimate is trusted (FIT_TOL). */
static int subspace_round(FcsResolution *r, const FcsPlant *plant, const double *x,
                          const double *f0, Complex *lambda) {
    const int n = r->nx;
    double *v1 = r->vs, *v2 = r->vs + n;
    const double *w1 = r->ws, *w2 = r->ws + n;
    double h11 = 0.0, h12 = 0.0, h21 = 0.0, h22 = 0.0, g11 = 0.0, g12 = 0.0, g22 = 0.0;
    double half_trace, disc, magnitude, residual, size, c1, c2, rest;
    int i;
    const double x_norm = vec_norm(x, n);
    jacobian_times(r, plant, x, x_norm, f0, v1, r->ws);
    jacobian_times(r, plant, x, x_norm, f0, v2, r->ws + n);
    for (i = 0; i < n; i++) {
        h11 += v1[i] * w1[i];
        h12 += v1[i] * w2[i];
        h21 += v2[i] * w1[i];
        h22 += v2[i] * w2[i];
        g11 += w1[i] * w1[i];
        g12 += w1[i] * w2[i];
        g22 += w2[i] * w2[i];
    }
    half_trace = 0.5 * (h11 + h22);
    disc = half_trace * half_trace - (h11 * h22 - h12 * h21);
    if (!isfinite(disc) || !isfinite(g11 + g22)) {  /* a product was not finite */
        seed(r);
        return 0;
    }
    r->pair = disc < 0.0;
    if (r->pair) {  /* a complex pair: the whole subspace must be invariant */
        lambda->re = half_trace;
        lambda->im = sqrt(-disc);
        size = g11 + g22;
        residual = size - (h11 * h11 + h12 * h12 + h21 * h21 + h22 * h22);
    } else {        /* two real eigenvalues: the Ritz vector of the larger must be */
        const double mu = half_trace + (half_trace >= 0.0 ? sqrt(disc) : -sqrt(disc));
        double s1 = h12, s2 = mu - h11;
        if (fabs(h21) + fabs(mu - h22) > fabs(s1) + fabs(s2)) {
            s1 = mu - h22;
            s2 = h21;
        }
        lambda->re = mu;
        lambda->im = 0.0;
        size = s1 * s1 * g11 + 2.0 * s1 * s2 * g12 + s2 * s2 * g22;
        residual = size - 2.0 * mu * (s1 * s1 * h11 + s1 * s2 * (h12 + h21) + s2 * s2 * h22)
                   + mu * mu * (s1 * s1 + s2 * s2);
        r->ritz[0] = s1;
        r->ritz[1] = s2;
    }
    /* V <- orth(W): a = w1 / |w1|, b = (w2 - c w1) / |w2 - c w1| */
    rest = g22 - g12 * g12 / g11;
    if (g11 > 0.0 && rest > 1e-12 * g22) {
        c1 = 1.0 / sqrt(g11);
        c2 = 1.0 / sqrt(rest);
        for (i = 0; i < n; i++) {
            v2[i] = (w2[i] - g12 / g11 * w1[i]) * c2;
            v1[i] = w1[i] * c1;
        }
    } else if (!orthonormalize(r, r->ws)) {  /* the subspace collapsed (J V = 0) */
        seed(r);
        return residual <= FIT_TOL * FIT_TOL * size;
    }
    magnitude = sqrt(lambda->re * lambda->re + lambda->im * lambda->im);
    if (magnitude > 0.0 && (magnitude > 2.0 * r->sigma || magnitude < 0.5 * r->sigma)) {
        scale_velocities(r, v1, r->sigma / magnitude);
        scale_velocities(r, v2, r->sigma / magnitude);
        r->sigma = magnitude;
        orthonormalize(r, r->vs);
    }
    return residual <= FIT_TOL * FIT_TOL * size;
}

static Complex complex_exp(Complex z) {
    const double m = exp(z.re);
    Complex e;
    e.re = m * cos(z.im);
    e.im = m * sin(z.im);
    return e;
}

static double complex_abs(Complex z) { return sqrt(z.re * z.re + z.im * z.im); }

/* Amplification error of the mode over one sub-step, and whether z is accepted (see
 * fcs_resolution.h); *growth = |R(z)|. */
static int resolves(const FcsMethod *method, Complex z, double *error, double *growth) {
    Complex R, e;
    double ae;
    method->amplification(z.re, z.im, &R.re, &R.im);
    *growth = sqrt(R.re * R.re + R.im * R.im);
    if (z.re <= log(FCS_RESOLUTION_TOL) && *growth <= 1.0) {  /* stiff, damped by both */
        *error = *growth + exp(z.re);  /* a bound, for the message */
        return 1;
    }
    e = complex_exp(z);
    ae = complex_abs(e);
    *error = hypot(R.re - e.re, R.im - e.im) / (ae > 1.0 ? ae : 1.0);
    if (!isfinite(*error)) return 0;
    return *error <= FCS_RESOLUTION_TOL || (ae <= FCS_RESOLUTION_TOL && *growth <= 1.0);
}

/* The largest sub-step s <= dt (to bisection accuracy) with s lambda accepted, rounded down to
 * two significant digits. */
static double needed_step(const FcsMethod *method, Complex lambda, double dt) {
    double lo = 0.0, hi = dt, error, growth, p;
    int k;
    for (k = 0; k < BISECTIONS; k++) {
        const double mid = 0.5 * (lo + hi);
        Complex z;
        z.re = mid * lambda.re;
        z.im = mid * lambda.im;
        if (resolves(method, z, &error, &growth)) lo = mid;
        else hi = mid;
    }
    if (!(lo > 0.0)) return lo;
    p = pow(10.0, floor(log10(lo)) - 1.0);
    return floor(lo / p) * p;
}

/* "q, theta_p": the coordinates and first-order states whose components dominate the mode
 * (balanced; a coordinate's position and velocity count as one; the first 64 considered). */
static void dominant_states(const FcsResolution *r, const FcsModel *m, char *out, size_t size) {
    const int n = r->nx, nq = r->nq;
    const int count = n - nq < 64 ? n - nq : 64;  /* coordinates, then first-order states */
    const double *v1 = r->ws, *v2 = r->ws + n;  /* J V: spans the mode as V does */
    double score[64];
    int i;
    for (i = 0; i < count; i++) {
        /* its position (or first-order) component j, for a coordinate also its velocity */
        const int j = i < nq ? i : nq + i, k = i < nq ? nq + i : j;
        const double a = r->pair ? hypot(v1[j], v2[j])
                                 : fabs(r->ritz[0] * v1[j] + r->ritz[1] * v2[j]);
        const double b = r->pair ? hypot(v1[k], v2[k])
                                 : fabs(r->ritz[0] * v1[k] + r->ritz[1] * v2[k]);
        score[i] = fmax(a, b);
    }
    fcs_resolution_name_states(m, nq, score, count, out, size);
}

void fcs_resolution_name_states(const FcsModel *m, int nq, double *score, int count, char *out,
                                size_t size) {
    double best = 0.0;
    int named, i;
    for (i = 0; i < count; i++)
        if (score[i] > best) best = score[i];
    out[0] = '\0';
    for (named = 0; named < NAMED_STATES; named++) {
        const char *name;
        size_t used;
        int top = -1;
        for (i = 0; i < count; i++)
            if (score[i] >= 0.3 * best && (top < 0 || score[i] > score[top])) top = i;
        if (top < 0) break;
        score[top] = -1.0;
        name = m->variables[FCS_X_BEGIN(m) + (top < nq ? top : nq + top)].name;
        if (strncmp(name, "state.", 6) == 0) name += 6;
        used = strlen(out);
        snprintf(out + used, size - used, "%s%s", named ? ", " : "", name);
    }
}

int fcs_resolution_excursion(FcsResolution *r, int outside, int well_inside, double needed) {
    if (!outside) {
        if (well_inside) r->active = 0;
        return 0;
    }
    if (r->active && !(needed < 0.5 * r->reported)) return 0;
    r->active = 1;
    r->reported = needed;
    return 1;
}

FcsStatus fcs_resolution_check(FcsResolution *r, const FcsPlant *plant, const double *x,
                               const double *f0, double t, double dt, double max_step,
                               const FcsMethod *method, int strict, const FcsLogger *log) {
    Complex lambda = {0.0, 0.0}, z, twice;
    double error = 0.0, growth = 0.0, margin_error, margin_growth, magnitude, needed = 0.0;
    char states[256], eigenvalue[64];
    int trusted = 0, rounds = r->warm_up > 1 ? r->warm_up : 1, outside, well_inside;
    r->warm_up = 0;  /* a round that has to start over asks for a new warm-up */
    while (rounds-- > 0) trusted = subspace_round(r, plant, x, f0, &lambda);
    if (!trusted) return FCS_OK;  /* not converged yet: nothing is claimed */
    z.re = dt * lambda.re;
    z.im = dt * lambda.im;
    magnitude = complex_abs(z);
    outside = magnitude > method->resolved_radius && !resolves(method, z, &error, &growth);
    /* only an excursion can end: test twice the step then */
    twice.re = 2.0 * z.re;
    twice.im = 2.0 * z.im;
    well_inside = !r->active || 2.0 * magnitude <= method->resolved_radius ||
                  resolves(method, twice, &margin_error, &margin_growth);
    if (outside) needed = needed_step(method, lambda, dt);
    if (!fcs_resolution_excursion(r, outside, well_inside, needed)) return FCS_OK;
    dominant_states(r, plant->model, states, sizeof states);
    if (lambda.im != 0.0)
        snprintf(eigenvalue, sizeof eigenvalue, "%.4g +/- %.4gi", lambda.re, lambda.im);
    else
        snprintf(eigenvalue, sizeof eigenvalue, "%.4g", lambda.re);
    return fcs_advise(
        log, strict,
        "solver.method = %d (%s): the sub-step %g s (solver.step = %g s) does not resolve the "
        "dynamics at t = %.9g s: the fastest mode, eigenvalue %s 1/s (states %s), has "
        "h*|lambda| = %.3g and an amplification error of %.2g per sub-step (limit %g)%s; "
        "solver.step <= %.2g s would resolve it",
        method->code, method->name, dt, max_step, t, eigenvalue, states, magnitude, error,
        FCS_RESOLUTION_TOL,
        growth > 1.0 ? ", outside the method's stability region: the mode grows" : "", needed);
}

size_t fcs_resolution_saved_count(int nx) { return 2 * (size_t)nx + 4; }

void fcs_resolution_save(const FcsResolution *r, double *out) {
    const size_t n = 2 * (size_t)r->nx;
    memcpy(out, r->vs, n * sizeof(double));
    out[n] = r->active;
    out[n + 1] = r->warm_up;
    out[n + 2] = r->sigma;
    out[n + 3] = r->reported;
}

void fcs_resolution_restore(FcsResolution *r, const double *in) {
    const size_t n = 2 * (size_t)r->nx;
    memcpy(r->vs, in, n * sizeof(double));
    r->active = in[n] != 0.0;
    r->warm_up = (int)in[n + 1];
    r->sigma = in[n + 2];
    r->reported = in[n + 3];
}

#undef WARM_UP_ROUNDS
#undef FIT_TOL
#undef BISECTIONS
#undef NAMED_STATES
