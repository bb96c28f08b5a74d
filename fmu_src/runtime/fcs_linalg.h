/* Dense linear algebra of the runtime's implicit solver: LU with partial pivoting, real and
 * complex (the two blocks of the transformed Radau IIA system, fcs_radau.h).
 * Matrices are column-major, entry (i, j) of an n x n matrix at a[i + j*n].  No allocation:
 * the caller owns every array. */
#ifndef FCS_LINALG_H
#define FCS_LINALG_H

/* Factor a (n x n) in place as P a = L U: on return the strict lower triangle holds L (unit
 * diagonal implied), the upper triangle U; piv[k] is the row exchanged with row k at step k.
 * Returns 0, or k + 1 when column k has no nonzero pivot left (a is singular). */
int fcs_lu_factor(double *a, int n, int *piv);

/* Overwrite b (n) with the solution of a x = b, from the factors of fcs_lu_factor. */
void fcs_lu_solve(const double *lu, int n, const int *piv, double *b);

/* The same for a complex matrix held as its real and imaginary parts re, im (n x n each,
 * column-major, factored in place); pivoting on |re| + |im|. */
int fcs_lu_factor_complex(double *re, double *im, int n, int *piv);

/* Overwrite b = br + i bi (n) with the solution of a x = b, from fcs_lu_factor_complex. */
void fcs_lu_solve_complex(const double *re, const double *im, int n, const int *piv,
                          double *br, double *bi);

#endif
