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
