/*
 * The linear solves of the rod's Newton steps: LU with partial pivoting
 * (LAPACK's dgesv, numpy.linalg.solve of shooting.py) that skips the zeros
 * of a mostly banded matrix, split into the factorization and its use, so
 * that a factorization serves several right-hand sides.
 *
 * Included by rod_shooting.c (static functions), not a translation unit of
 * its own.
 */
#ifndef TDCR_ROD_LU_C
#define TDCR_ROD_LU_C

#include "fp_exact.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* A factorization of an n x n matrix (rod_lu_new) and its work space. */
typedef struct {
    double **row;       /* n: the rows in pivot order (a swap swaps two pointers) */
    int *first;         /* n: no nonzero before this column in the row's remaining part */
    int *piv;           /* n: the row swapped in at step k */
    int *start, *cols;  /* n + 1, n (n + 1) / 2: each U row's nonzeros right of its pivot */
    int *lstart, *lcols; /* n + 1, n (n - 1) / 2: each L row's nonzeros left of its diagonal */
} RodLu;

static void rod_lu_free(RodLu *w) {
    if (w == NULL) return;
    free(w->row);
    free(w->first);
    free(w->piv);
    free(w->start);
    free(w->cols);
    free(w->lstart);
    free(w->lcols);
    memset(w, 0, sizeof *w);
}

static int rod_lu_new(RodLu *w, int n) {
    const size_t tri = (size_t)n * (n + 1) / 2 + 1;
    w->row = malloc(sizeof(double *) * ((size_t)n + 1));
    w->first = malloc(sizeof(int) * ((size_t)n + 1));
    w->piv = malloc(sizeof(int) * ((size_t)n + 1));
    w->start = malloc(sizeof(int) * ((size_t)n + 1));
    w->cols = malloc(sizeof(int) * tri);
    w->lstart = malloc(sizeof(int) * ((size_t)n + 1));
    w->lcols = malloc(sizeof(int) * tri);
    if (!w->row || !w->first || !w->piv || !w->start || !w->cols || !w->lstart || !w->lcols) {
        rod_lu_free(w);
        return -1;
    }
    return 0;
}

/*
 * Factor A (n x n, row-major, overwritten by L and U in w->row's order) by LU
 * with partial pivoting; -1 on an exactly zero pivot (numpy's LinAlgError).
 *
 * The Newton matrix is mostly the band of the continuity rows beside a few
 * dense rows and columns (tip, tensions): a 153-row factorization does some
 * 2e4 multiply-adds where a dense one does 1e6, so the time went to moving
 * and scanning zeros.  Hence: rows are swapped by pointer; a column is
 * searched only in the rows that can have a nonzero there (first[i] <= k:
 * the rest are zero left of first[i] and not touched since); a row is
 * updated only where the pivot row is not zero, and the lists of L's and U's
 * nonzeros are kept for the solves.  x - l * 0 is x for finite l, so the
 * numbers are those of the dense elimination (but for the sign of an exact
 * zero); a non-finite multiplier takes the dense update, which spreads its
 * NaN as the dense one does.
 */
static int rod_lu_factor(double *A, int n, RodLu *w) {
    double **row = w->row;
    int *first = w->first, *start = w->start, *cols = w->cols;
    for (int i = 0; i < n; i++) {
        const double *ri = A + (size_t)i * n;
        int f = 0;
        while (f < n && ri[f] == 0.0) f++;
        row[i] = A + (size_t)i * n;
        first[i] = f;
    }
    start[0] = 0;
    for (int k = 0; k < n; k++) {
        int p = k;
        double big = fabs(row[k][k]);
        for (int i = k + 1; i < n; i++) {
            if (first[i] > k) continue;
            double v = fabs(row[i][k]);
            if (v > big) {
                big = v;
                p = i;
            }
        }
        if (row[p][k] == 0.0) return -1;
        w->piv[k] = p;
        if (p != k) {
            double *tr = row[k];
            row[k] = row[p];
            row[p] = tr;
            int tf = first[k];
            first[k] = first[p];
            first[p] = tf;
        }
        const double *rk = row[k];
        const double piv = rk[k];
        int *nz = cols + start[k], m = 0;
        for (int j = k + 1; j < n; j++) {
            nz[m] = j;
            m += rk[j] != 0.0;
        }
        start[k + 1] = start[k] + m;
        for (int i = k + 1; i < n; i++) {
            if (first[i] > k) continue;
            double *ri = row[i];
            first[i] = k + 1;
            if (ri[k] == 0.0) continue;
            double l = ri[k] / piv;
            ri[k] = l;
            if (isfinite(l)) {
                for (int c = 0; c < m; c++) ri[nz[c]] -= l * rk[nz[c]];
            } else {
                for (int j = k + 1; j < n; j++) ri[j] -= l * rk[j];
            }
        }
    }
    int *lcols = w->lcols, m = 0;
    for (int i = 0; i < n; i++) {
        w->lstart[i] = m;
        const double *ri = row[i];
        for (int k = 0; k < i; k++) {
            lcols[m] = k;
            m += ri[k] != 0.0;
        }
    }
    w->lstart[n] = m;
    return 0;
}

/*
 * Solve with a factorization of rod_lu_factor: b (n) becomes A^-1 b.  The
 * same operations in the same order as the elimination would have done on b
 * (the swaps, then L's multiples in pivot order, then U backwards); where b
 * is not finite the dense loops, as the dense solve.
 */
static void rod_lu_apply(const RodLu *w, int n, double *b) {
    int finite = 1;
    for (int k = 0; k < n; k++) {
        int p = w->piv[k];
        if (p != k) {
            double t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
        finite &= isfinite(b[k]) != 0;
    }
    for (int i = 1; i < n; i++) {
        const double *ri = w->row[i];
        double v = b[i];
        if (finite) {
            for (int c = w->lstart[i]; c < w->lstart[i + 1]; c++) {
                v -= ri[w->lcols[c]] * b[w->lcols[c]];
            }
        } else {
            for (int k = 0; k < i; k++) {
                if (ri[k] != 0.0) v -= ri[k] * b[k];
            }
        }
        b[i] = v;
    }
    finite = 1;
    for (int i = 0; i < n; i++) finite &= isfinite(b[i]) != 0;
    for (int i = n - 1; i >= 0; i--) {
        const double *ri = w->row[i];
        double sum = b[i];
        if (finite) {
            for (int c = w->start[i]; c < w->start[i + 1]; c++) {
                sum -= ri[w->cols[c]] * b[w->cols[c]];
            }
        } else {
            for (int j = i + 1; j < n; j++) sum -= ri[j] * b[j];
        }
        b[i] = sum / ri[i];
    }
}

/* Solve A x = b (A overwritten; b becomes x); -1 on an exactly zero pivot. */
static int rod_lu_solve(double *A, int n, double *b, RodLu *w) {
    if (rod_lu_factor(A, n, w) != 0) return -1;
    rod_lu_apply(w, n, b);
    return 0;
}

#endif /* TDCR_ROD_LU_C */
