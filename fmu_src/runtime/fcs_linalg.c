/* Dense LU with partial pivoting; see fcs_linalg.h. */
#include "fcs_linalg.h"

#include <math.h>

int fcs_lu_factor(double *a, int n, int *piv) {
    int i, j, k;
    for (k = 0; k < n; k++) {
        double *col_k = a + (long)k * n, big = 0.0, pivot;
        int p = k;
        for (i = k; i < n; i++) {
            if (fabs(col_k[i]) > big) {
                big = fabs(col_k[i]);
                p = i;
            }
        }
        piv[k] = p;
        if (big == 0.0) return k + 1;
        if (p != k) {
            for (j = 0; j < n; j++) {
                double *col = a + (long)j * n, t = col[k];
                col[k] = col[p];
                col[p] = t;
            }
        }
        pivot = col_k[k];
        for (i = k + 1; i < n; i++) col_k[i] /= pivot;
        for (j = k + 1; j < n; j++) {
            double *col = a + (long)j * n, akj = col[k];
            if (akj == 0.0) continue;
            for (i = k + 1; i < n; i++) col[i] -= col_k[i] * akj;
        }
    }
    return 0;
}

void fcs_lu_solve(const double *lu, int n, const int *piv, double *b) {
    int i, j;
    for (i = 0; i < n; i++) {
        if (piv[i] != i) {
            double t = b[i];
            b[i] = b[piv[i]];
            b[piv[i]] = t;
        }
    }
    for (j = 0; j < n; j++) {  /* L y = P b, column by column */
        const double *col = lu + (long)j * n;
        for (i = j + 1; i < n; i++) b[i] -= col[i] * b[j];
    }
    for (j = n - 1; j >= 0; j--) {  /* U x = y */
        const double *col = lu + (long)j * n;
        b[j] /= col[j];
        for (i = 0; i < j; i++) b[i] -= col[i] * b[j];
    }
}

int fcs_lu_factor_complex(double *re, double *im, int n, int *piv) {
    int i, j, k;
    for (k = 0; k < n; k++) {
        double *kr = re + (long)k * n, *ki = im + (long)k * n, big = 0.0, pr, pi, d;
        int p = k;
        for (i = k; i < n; i++) {
            const double size = fabs(kr[i]) + fabs(ki[i]);
            if (size > big) {
                big = size;
                p = i;
            }
        }
        piv[k] = p;
        if (big == 0.0) return k + 1;
        if (p != k) {
            for (j = 0; j < n; j++) {
                double *cr = re + (long)j * n, *ci = im + (long)j * n, t;
                t = cr[k], cr[k] = cr[p], cr[p] = t;
                t = ci[k], ci[k] = ci[p], ci[p] = t;
            }
        }
        d = kr[k] * kr[k] + ki[k] * ki[k];  /* 1 / pivot = conj(pivot) / |pivot|^2 */
        pr = kr[k] / d;
        pi = -ki[k] / d;
        for (i = k + 1; i < n; i++) {
            const double a = kr[i], b = ki[i];
            kr[i] = a * pr - b * pi;
            ki[i] = a * pi + b * pr;
        }
        for (j = k + 1; j < n; j++) {
            double *cr = re + (long)j * n, *ci = im + (long)j * n;
            const double ar = cr[k], ai = ci[k];
            if (ar == 0.0 && ai == 0.0) continue;
            for (i = k + 1; i < n; i++) {
                cr[i] -= kr[i] * ar - ki[i] * ai;
                ci[i] -= kr[i] * ai + ki[i] * ar;
            }
        }
    }
    return 0;
}

void fcs_lu_solve_complex(const double *re, const double *im, int n, const int *piv,
                          double *br, double *bi) {
    int i, j;
    for (i = 0; i < n; i++) {
        if (piv[i] != i) {
            double t = br[i];
            br[i] = br[piv[i]], br[piv[i]] = t;
            t = bi[i], bi[i] = bi[piv[i]], bi[piv[i]] = t;
        }
    }
    for (j = 0; j < n; j++) {  /* L y = P b */
        const double *cr = re + (long)j * n, *ci = im + (long)j * n;
        for (i = j + 1; i < n; i++) {
            br[i] -= cr[i] * br[j] - ci[i] * bi[j];
            bi[i] -= cr[i] * bi[j] + ci[i] * br[j];
        }
    }
    for (j = n - 1; j >= 0; j--) {  /* U x = y */
        const double *cr = re + (long)j * n, *ci = im + (long)j * n;
        const double d = cr[j] * cr[j] + ci[j] * ci[j];
        const double xr = (br[j] * cr[j] + bi[j] * ci[j]) / d;
        const double xi = (bi[j] * cr[j] - br[j] * ci[j]) / d;
        br[j] = xr;
        bi[j] = xi;
        for (i = 0; i < j; i++) {
            br[i] -= cr[i] * xr - ci[i] * xi;
            bi[i] -= cr[i] * xi + ci[i] * xr;
        }
    }
}
