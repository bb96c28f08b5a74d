/* The embedded fixed-step solvers; see fcs_solver.h. */
#include "fcs_solver.h"
#include "fcs_radau.h"
#include "fcs_resolution.h"
#include "fcs_stiffness.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Adaptive steps: the local error of state i is measured against
 * tolerance * (max(|x_i| at the step's ends, peak |x_i| since initialization) + SCALE_FLOOR)
 * (SI units), and the next step is dt (1 / err)^(1/4) (both estimates are of order 3) times a
 * safety factor, within [dt / 5, 8 dt]; a step whose Newton iteration fails is halved. */
#define SCALE_FLOOR 1e-6
#define MIN_STEP_FRACTION 1e-10 /* of h: below it the doStep fails */
/* Adaptive Radau: a step within ROUND_OFF h of the factors' step is taken as that step, so the
 * factors serve it; a step that needs more than SLOW_NEWTON iterations has the Jacobian
 * refreshed at the next step's start (it is otherwise kept across steps and doSteps). */
#define ROUND_OFF 1e-12
#define SLOW_NEWTON 3
/* carried: the next step, what fcs_stiffness.h carries, the peaks (nx) */
#define CARRIED(nx) ((size_t)(nx) + 1 + FCS_STIFF_CARRIED)

struct FcsSolver {
    int nx, nu;
    double *f0;       /* nx: rhs at the start of the doStep (the first RK4 stage too) */
    double *stage;    /* 6nx: RK4 stages k1..k4, the trial state and k5 = rhs(x_new) */
    double *x_start;  /* nx: the state at the start of the doStep, restored on failure */
    double *x_new;    /* nx: the end of a step */
    double *scale;    /* nx: the error estimate's scale */
    double *jac;      /* nx*(nx+nu): d rhs / d [x; u] */
    FcsRadau *radau;
    int jac_kept;     /* adaptive Radau: w->jac (from an earlier step) serves as Newton matrix */
    int factored;     /* ... and the Radau factors are of it, for fcs_radau_step_size */
    FcsResolution *resolution;
    /* carried from one doStep to the next (FMU state): the next adaptive step, 0 after
     * initialization, RK4's stiffness detection (fcs_stiffness.h) and the peak |x_i| (nx) */
    double *carried;
};

FcsSolver *fcs_solver_new(const FcsModel *m) {
    const size_t nx = (size_t)m->nx;
    FcsSolver *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    w->nx = m->nx;
    w->nu = m->nu;
    w->f0 = calloc(nx + 1, sizeof(double));
    w->stage = calloc(6 * nx + 1, sizeof(double));
    w->x_start = calloc(nx + 1, sizeof(double));
    w->x_new = calloc(nx + 1, sizeof(double));
    w->scale = calloc(nx + 1, sizeof(double));
    w->jac = calloc(nx * (nx + (size_t)m->nu) + 1, sizeof(double));
    w->carried = calloc(CARRIED(nx), sizeof(double));
    w->radau = fcs_radau_new(m->nx);
    w->resolution = fcs_resolution_new(m->nx, m->nq);
    if (!w->f0 || !w->stage || !w->x_start || !w->x_new || !w->scale || !w->jac ||
        !w->carried || !w->radau || !w->resolution) {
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
    free(w->x_new);
    free(w->scale);
    free(w->jac);
    free(w->carried);
    fcs_radau_free(w->radau);
    fcs_resolution_free(w->resolution);
    free(w);
}

void fcs_solver_reset(FcsSolver *w) {
    fcs_resolution_reset(w->resolution);
    w->jac_kept = w->factored = 0;
    memset(w->carried, 0, CARRIED(w->nx) * sizeof(double));
}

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

/* One RK4 step from x (k1 = rhs(x) already in w->stage) into w->x_new. */
static void rk4_step(FcsSolver *w, const FcsPlant *plant, const double *x, double dt) {
    const int nx = w->nx;
    double *k1 = w->stage, *k2 = k1 + nx, *k3 = k2 + nx, *k4 = k3 + nx, *xt = k4 + nx;
    int i;
    for (i = 0; i < nx; i++) xt[i] = x[i] + 0.5 * dt * k1[i];
    fcs_plant_rhs(plant, xt, k2);
    for (i = 0; i < nx; i++) xt[i] = x[i] + 0.5 * dt * k2[i];
    fcs_plant_rhs(plant, xt, k3);
    for (i = 0; i < nx; i++) xt[i] = x[i] + dt * k3[i];
    fcs_plant_rhs(plant, xt, k4);
    for (i = 0; i < nx; i++)
        w->x_new[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

/* Scaled RMS norm of RK4's embedded order-3 estimate dt/6 (k4 - k5), k5 = rhs(x_new) (which
 * then starts the next step: the pair is first-same-as-last). */
static double rk4_error(FcsSolver *w, const FcsPlant *plant, double dt) {
    const int nx = w->nx;
    const double *k4 = w->stage + 3 * nx;
    double *k5 = w->stage + 5 * nx, sum = 0.0;
    int i;
    fcs_plant_rhs(plant, w->x_new, k5);
    for (i = 0; i < nx; i++) {
        const double e = dt / 6.0 * (k4[i] - k5[i]) / w->scale[i];
        sum += e * e;
    }
    sum = sqrt(sum / (double)nx);
    return isfinite(sum) ? sum : HUGE_VAL;
}

/* J = d rhs / d x at x, into w->jac. */
static void jacobian(FcsSolver *w, const FcsPlant *plant, const double *x) {
    fcs_plant_jac_rhs(plant, x, w->jac);
}

/* One Radau IIA step from x (f0 = rhs(x)) into w->x_new.  *jac_at_x is 1 when w->jac is the
 * Jacobian at x, *factored when the Radau factors belong to w->jac and dt: a failure with a
 * stale Jacobian is retried once with the Jacobian at x. */
static int radau_step(FcsSolver *w, const FcsPlant *plant, const double *x, const double *f0,
                      double dt, int *jac_at_x, int *factored, int *iterations,
                      FcsNewtonFailure *f) {
    for (;;) {
        if (!*factored) *factored = fcs_radau_factor(w->radau, w->jac, dt, f);
        if (*factored &&
            fcs_radau_solve(w->radau, plant, x, f0, w->jac, w->x_new, iterations, f))
            return 1;
        if (*jac_at_x) return 0;
        jacobian(w, plant, x);
        *jac_at_x = 1;
        *factored = 0;
    }
}

/* Fixed steps: n = ceil(h / max_step) equal sub-steps, checked by fcs_resolution. */
static FcsStatus advance_fixed(FcsSolver *w, const FcsPlant *plant,
                               const FcsSolverSettings *settings, double *x, double t,
                               double h, const FcsLogger *log) {
    const int radau = settings->method == FCS_SOLVER_RADAU_IIA;
    const size_t bytes = (size_t)w->nx * sizeof(double);
    long n = (long)ceil(h / settings->max_step * (1.0 - 1e-12)), s;
    int jac_at_x = 0, factored = 0, iterations;
    FcsNewtonFailure f = {"", 0.0};
    FcsStatus advice;
    double dt;
    if (n < 1) n = 1;
    dt = h / (double)n;
    fcs_plant_rhs(plant, x, w->f0);
    advice = fcs_resolution_check(w->resolution, plant, x, w->f0, t, dt, settings->max_step,
                                  &solver_methods[radau], settings->strict, log);
    memcpy(w->x_start, x, bytes);
    if (radau) {  /* the Jacobian at the doStep's start serves its sub-steps */
        jacobian(w, plant, x);
        jac_at_x = 1;
    }
    for (s = 0; s < n; s++) {
        if (s == 0) memcpy(w->stage, w->f0, bytes);
        else fcs_plant_rhs(plant, x, w->stage);
        if (!radau) {
            rk4_step(w, plant, x, dt);
        } else if (!radau_step(w, plant, x, w->stage, dt, &jac_at_x, &factored, &iterations,
                               &f)) {
            memcpy(x, w->x_start, bytes);
            fcs_logf(log, FCS_ERROR, FCS_CATEGORY_ERROR,
                     "solver.method = 1 (radau_iia): Newton iteration failed in sub-step %ld of "
                     "%ld of the doStep from t = %.17g s (sub-step %g s): %s (%g); reduce "
                     "solver.step", s + 1, n, t, dt, f.what, f.value);
            return FCS_ERROR;
        }
        memcpy(x, w->x_new, bytes);
        jac_at_x = 0;
    }
    return advice;
}

/* Adaptive steps of at most max_step, chosen by the embedded error estimate. */
static FcsStatus advance_adaptive(FcsSolver *w, const FcsPlant *plant,
                                  const FcsSolverSettings *settings, double *x, double t,
                                  double h, const FcsLogger *log) {
    const int radau = settings->method == FCS_SOLVER_RADAU_IIA, nx = w->nx;
    const size_t bytes = (size_t)nx * sizeof(double);
    double *next = w->carried, *peak = w->carried + 1 + FCS_STIFF_CARRIED;
    double done = 0.0, dt = *next > 0.0 ? *next : settings->max_step;
    int jac_at_x = 0, factored = w->factored, have_jac = w->jac_kept, fresh = *next == 0.0;
    int rejected = 0, i;
    long steps = 0;
    FcsNewtonFailure f = {"", 0.0};
    FcsStatus advice = FCS_OK;
    memcpy(w->x_start, x, bytes);
    fcs_plant_rhs(plant, x, w->f0);
    while (done < h) {
        const double remaining = h - done, planned = dt < settings->max_step ? dt
                                                                             : settings->max_step;
        /* the rest of the doStep in equal steps of at most the plan */
        const double n_left = ceil(remaining / planned * (1.0 - 1e-12));
        const int last = n_left <= 1.0;
        double step = last ? remaining : remaining / n_left;
        double err, quot, fac = 0.9;
        int iterations = 0;
        if (step < MIN_STEP_FRACTION * h) {
            memcpy(x, w->x_start, bytes);
            w->jac_kept = w->factored = 0;
            fcs_logf(log, FCS_ERROR, FCS_CATEGORY_ERROR,
                     "solver.method = %d (%s): the step size fell to %g s at t = %.17g s in the "
                     "doStep from t = %.17g s (step %ld): the error estimate does not meet "
                     "solver.tolerance = %g%s%s", radau, solver_methods[radau].name, step,
                     t + done, t, steps + 1, settings->tolerance,
                     *f.what ? "; last Newton failure: " : "", f.what);
            return FCS_ERROR;
        }
        if (radau) {
            if (!have_jac) {
                jacobian(w, plant, x);
                have_jac = jac_at_x = 1;
                factored = 0;
            }
            if (fabs(step - fcs_radau_step_size(w->radau)) <= ROUND_OFF * h)
                step = fcs_radau_step_size(w->radau);  /* the same step but for round-off */
            else
                factored = 0;
            if (!radau_step(w, plant, x, w->f0, step, &jac_at_x, &factored, &iterations, &f)) {
                dt = 0.5 * step;
                rejected = 1;
                factored = 0;
                continue;
            }
            fac = 0.9 * (2 * 10 + 1) / (double)(iterations + 2 * 10);
            if (iterations > SLOW_NEWTON && !jac_at_x) have_jac = 0;
        } else {
            memcpy(w->stage, w->f0, bytes);
            rk4_step(w, plant, x, step);
        }
        for (i = 0; i < nx; i++) {
            double size = fabs(x[i]) > fabs(w->x_new[i]) ? fabs(x[i]) : fabs(w->x_new[i]);
            if (peak[i] > size) size = peak[i];
            w->scale[i] = settings->tolerance * (size + SCALE_FLOOR);
        }
        err = radau ? fcs_radau_error(w->radau, plant, x, w->f0, w->scale, fresh || rejected)
                    : rk4_error(w, plant, step);
        quot = pow(err, 0.25) / fac;
        if (quot < 0.125) quot = 0.125;
        if (quot > 5.0) quot = 5.0;
        steps++;
        if (err <= 1.0) {
            const double proposal = step / quot;
            if (!radau) {
                const FcsStiffStep at = {w->carried + 1, t + done, step, settings->max_step};
                advice = fcs_worst(advice, fcs_stiffness_check(
                    w->resolution, plant->model, &at, w->stage + 4 * nx, w->stage + 3 * nx,
                    w->x_new, w->stage + 5 * nx, w->scale, settings->strict, log));
            }
            memcpy(x, w->x_new, bytes);
            for (i = 0; i < nx; i++)
                if (fabs(x[i]) > peak[i]) peak[i] = fabs(x[i]);
            if (radau) fcs_plant_rhs(plant, x, w->f0);
            else memcpy(w->f0, w->stage + 5 * nx, bytes);
            done = last ? h : done + step;
            jac_at_x = 0;
            fresh = 0;
            if (last && step < planned) {
                dt = planned;  /* the step was cut to end the doStep: keep the plan */
            } else if (rejected && proposal > step) {
                dt = step;  /* no increase right after a rejection (RADAU5) */
            } else if (radau && proposal >= step && proposal <= 1.2 * step) {
                dt = step;  /* keep the factors */
            } else {
                dt = proposal;
            }
            rejected = 0;
        } else {
            dt = step / quot;
            rejected = 1;
            if (radau && !jac_at_x) {  /* reject: a Jacobian at this point (RADAU5) */
                jacobian(w, plant, x);
                jac_at_x = 1;
                factored = 0;
            }
        }
    }
    *next = dt;
    w->jac_kept = have_jac;
    w->factored = factored;
    return advice;
}

FcsStatus fcs_solver_advance(FcsSolver *w, const FcsPlant *plant,
                             const FcsSolverSettings *settings, double *x, double t, double h,
                             const FcsLogger *log) {
    if (settings->tolerance > 0.0) return advance_adaptive(w, plant, settings, x, t, h, log);
    return advance_fixed(w, plant, settings, x, t, h, log);
}

/* An FMU state: the resolution check's, then carried, then the kept Newton matrix (adaptive
 * Radau: jac_kept, factored, the factors' step, J (nx x nx)); restoring refactors J at that
 * step, so the factors are bit for bit those the saved run had. */
#define KEPT(nx) (3 + (size_t)(nx) * (size_t)(nx))

size_t fcs_solver_saved_count(const FcsModel *m) {
    return fcs_resolution_saved_count(m->nx) + CARRIED(m->nx) + KEPT(m->nx);
}

void fcs_solver_save(const FcsSolver *w, double *out) {
    double *kept = out + fcs_resolution_saved_count(w->nx) + CARRIED(w->nx);
    fcs_resolution_save(w->resolution, out);
    memcpy(out + fcs_resolution_saved_count(w->nx), w->carried,
           CARRIED(w->nx) * sizeof(double));
    kept[0] = w->jac_kept;
    kept[1] = w->factored;
    kept[2] = fcs_radau_step_size(w->radau);
    memcpy(kept + 3, w->jac, (size_t)w->nx * (size_t)w->nx * sizeof(double));
}

void fcs_solver_restore(FcsSolver *w, const double *in) {
    const double *kept = in + fcs_resolution_saved_count(w->nx) + CARRIED(w->nx);
    FcsNewtonFailure f = {"", 0.0};
    fcs_resolution_restore(w->resolution, in);
    memcpy(w->carried, in + fcs_resolution_saved_count(w->nx),
           CARRIED(w->nx) * sizeof(double));
    memcpy(w->jac, kept + 3, (size_t)w->nx * (size_t)w->nx * sizeof(double));
    w->jac_kept = kept[0] != 0.0;
    w->factored = kept[1] != 0.0 && fcs_radau_factor(w->radau, w->jac, kept[2], &f);
}
