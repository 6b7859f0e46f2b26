/*
 * The rod equations of tdcr_sys/rod/ode.py for one shooting interval: the
 * strain ODE with distributed tendon loads (tendon_rhs), the cross-section
 * wrench of rod plus tendons (tendon_wrench), and the fixed-step RK4 with
 * its fourth-order Magnus pose step and the exact SE(3) exponential
 * (integrate, se3_exp, bracket).  ode.py integrates many intervals at once
 * as rows of numpy arrays; this is its loop over one row, operation by
 * operation (same formulas, same order of the elementwise steps).
 *
 * Included by rod.c (static functions), not a translation unit of its own.
 */
#ifndef TDCR_ROD_ODE_C
#define TDCR_ROD_ODE_C

#include "fp_exact.h"

#include <math.h>
#include <string.h>

#include "rod.h"

/* below this rotation angle squared the SE(3) exponential uses its series (ode.py) */
#define ROD_SERIES_THETA2 1e-2

/* The model's constant arrays (ode.Tables). */
typedef struct {
    int T;
    double holes[TDCR_ROD_MAX_T][3];
    double kse[3], kbt[3];
    double q[TDCR_ROD_MAX_T][36]; /* J_i^T J_i, J_i = [I, -hat(r_i)], row-major */
    /* where q[i]'s upper triangle (a <= b, packed as ROD_UT) is not zero (10 of 21
     * for a hole in the disc plane): adding w * 0 to a sum that starts at +0 leaves
     * it as it is, so only these are summed */
    unsigned char q_nz[TDCR_ROD_MAX_T][21], q_at[TDCR_ROD_MAX_T][21];
    int q_n[TDCR_ROD_MAX_T];
    double kdiag[6];
} RodTables;

static void rod_tables(RodTables *tab, const TdcrRodModel *m) {
    tab->T = m->n_tendons;
    for (int k = 0; k < 3; k++) {
        tab->kse[k] = m->kse[k];
        tab->kbt[k] = m->kbt[k];
        tab->kdiag[k] = m->kse[k];
        tab->kdiag[3 + k] = m->kbt[k];
    }
    for (int i = 0; i < tab->T; i++) {
        const double *r = m->holes[i];
        double jac[3][6], rh[3][3] = {{0.0, -r[2], r[1]}, {r[2], 0.0, -r[0]}, {-r[1], r[0], 0.0}};
        for (int a = 0; a < 3; a++) {
            tab->holes[i][a] = r[a];
            for (int b = 0; b < 3; b++) {
                jac[a][b] = a == b ? 1.0 : 0.0;
                jac[a][3 + b] = -rh[a][b];
            }
        }
        for (int a = 0; a < 6; a++) {
            for (int b = 0; b < 6; b++) {
                double s = 0.0;
                for (int c = 0; c < 3; c++) s += jac[c][a] * jac[c][b];
                tab->q[i][6 * a + b] = s;
            }
        }
        tab->q_n[i] = 0;
        for (int a = 0, p = 0; a < 6; a++) {
            for (int b = a; b < 6; b++, p++) {
                if (tab->q[i][6 * a + b] == 0.0) continue;
                tab->q_nz[i][tab->q_n[i]] = (unsigned char)p;
                tab->q_at[i][tab->q_n[i]++] = (unsigned char)(6 * a + b);
            }
        }
    }
}

static void cross3(const double a[3], const double b[3], double out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* Solve the 6x6 system a x = b in place (b becomes x) by LU with partial pivoting, as
 * LAPACK's dgesv; -1 on an exactly zero pivot (numpy's LinAlgError), else 0. */
static int rod_solve6(double a[6][6], double b[6]) {
    for (int k = 0; k < 6; k++) {
        int p = k;
        double big = fabs(a[k][k]);
        for (int i = k + 1; i < 6; i++) {
            if (fabs(a[i][k]) > big) {
                big = fabs(a[i][k]);
                p = i;
            }
        }
        if (a[p][k] == 0.0) return -1;
        if (p != k) {
            for (int j = 0; j < 6; j++) {
                double t = a[k][j];
                a[k][j] = a[p][j];
                a[p][j] = t;
            }
            double t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
        for (int i = k + 1; i < 6; i++) {
            double l = a[i][k] / a[k][k];
            a[i][k] = l;
            for (int j = k + 1; j < 6; j++) a[i][j] -= l * a[k][j];
            b[i] -= l * b[k];
        }
    }
    for (int i = 5; i >= 0; i--) {
        double s = b[i];
        for (int j = i + 1; j < 6; j++) s -= a[i][j] * b[j];
        b[i] = s / a[i][i];
    }
    return 0;
}

/*
 * Solve the symmetric 6x6 system a x = b in place by LDL^T: the rod's matrix
 * K + sum_i T_i/|e_i| J_i^T (I - e_i e_i^T / |e_i|^2) J_i is positive definite
 * (a stiffness plus projections), so no pivoting is needed and the solve is a
 * third of the LU's work; the solution is the LU's to round-off.  A pivot that
 * is not positive and finite hands the matrix to the LU (rod_solve6).
 */
static int rod_solve6_spd(double a[6][6], double b[6]) {
    double l[6][6], d[6], inv[6];
    for (int j = 0; j < 6; j++) {
        double dj = a[j][j];
        for (int k = 0; k < j; k++) dj -= l[j][k] * l[j][k] * d[k];
        if (!(dj > 0.0) || !isfinite(dj)) return rod_solve6(a, b);
        d[j] = dj;
        inv[j] = 1.0 / dj;
        for (int i = j + 1; i < 6; i++) {
            double v = a[i][j];
            for (int k = 0; k < j; k++) v -= l[i][k] * l[j][k] * d[k];
            l[i][j] = v * inv[j];
        }
    }
    for (int i = 0; i < 6; i++) {
        double v = b[i];
        for (int k = 0; k < i; k++) v -= l[i][k] * b[k];
        b[i] = v;
    }
    for (int i = 5; i >= 0; i--) {
        double v = b[i] * inv[i];
        for (int k = i + 1; k < 6; k++) v -= l[k][i] * b[k];
        b[i] = v;
    }
    return 0;
}

/* Tendon tangent e_i = v + u x r_i and its length. */
static inline double rod_tangent(const RodTables *tab, const double *xi, int i, double e[3]) {
    double uxr[3];
    cross3(xi + 3, tab->holes[i], uxr);
    for (int c = 0; c < 3; c++) e[c] = xi[c] + uxr[c];
    return sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
}

/*
 * d/ds of y = [v, u, gamma, path lengths] (ode.tendon_rhs): tau are the
 * tensions (0 for the tendons not in the interval), mask 1 for the tendons
 * in it.  Tendons of zero tension add exact zeros in ode.py: skipped.
 * -1 when the 6x6 matrix is singular.
 */
static int rod_tendon_rhs(const RodTables *tab, const double *y, const double *tau, double mu,
                          const double *mask, double *dy) {
    const int T = tab->T;
    const double *v = y, *u = y + 3, *gam = y + 6;
    double mat[6][6], swe[3] = {0.0, 0.0, 0.0}, srx[3] = {0.0, 0.0, 0.0};
    double sry[3] = {0.0, 0.0, 0.0};
    /* the matrix is symmetric: its upper triangle, packed row by row */
    double wq[21], ggt[21];
    memset(wq, 0, sizeof wq);
    memset(ggt, 0, sizeof ggt);
    /* the tangents, lengths and weights first, apart from the sums: their square
     * roots and divisions then overlap instead of waiting for one another */
    double es[TDCR_ROD_MAX_T][3], ws[TDCR_ROD_MAX_T], cs[TDCR_ROD_MAX_T];
    for (int i = 0; i < T; i++) {
        if (mask[i] == 0.0) {
            dy[9 + i] = 0.0;
            continue;
        }
        double len = rod_tangent(tab, y, i, es[i]);
        dy[9 + i] = len * mask[i];
        ws[i] = tau[i] / len;
        cs[i] = ws[i] / (len * len);
    }
    for (int i = 0; i < T; i++) {
        if (mask[i] == 0.0 || tau[i] == 0.0) continue;
        double g[6];
        const double *e = es[i];
        const double w = ws[i], c = cs[i];
        const double *r = tab->holes[i];
        g[0] = e[0];
        g[1] = e[1];
        g[2] = e[2];
        cross3(r, e, g + 3);
        const double *qi = tab->q[i];
        for (int n = 0; n < tab->q_n[i]; n++) wq[tab->q_nz[i][n]] += w * qi[tab->q_at[i][n]];
        for (int a = 0, p = 0; a < 6; a++) {
            double ga = g[a] * c;
            for (int b = a; b < 6; b++, p++) ggt[p] += ga * g[b];
        }
        for (int k = 0; k < 3; k++) {
            double we = e[k] * w;
            swe[k] += we;
            srx[k] += we * r[0];
            sry[k] += we * r[1];
        }
    }
    for (int a = 0, p = 0; a < 6; a++) {
        for (int b = a; b < 6; b++, p++) {
            mat[a][b] = mat[b][a] = (wq[p] + (a == b ? tab->kdiag[a] : 0.0)) - ggt[p];
        }
    }
    double nl[3], ml[3], col[3], c0[3], c1[3], c2[3], vxn[3], rhs[6];
    for (int k = 0; k < 3; k++) {
        nl[k] = tab->kse[k] * (v[k] - (k == 2 ? 1.0 : 0.0));
        ml[k] = tab->kbt[k] * u[k];
        col[k] = nl[k] + swe[k];
    }
    cross3(u, col, c0);
    cross3(u, ml, c1);
    cross3(u, gam, c2);
    double rdote = srx[0] + sry[1];
    cross3(v, nl, vxn);
    for (int k = 0; k < 3; k++) {
        double bvec = u[k] * rdote - (u[0] * srx[k] + u[1] * sry[k]);
        rhs[k] = -c0[k] - mu * gam[k];
        rhs[3 + k] = (-c1[k] - vxn[k]) - bvec;
    }
    if (rod_solve6_spd(mat, rhs) != 0) return -1;
    for (int k = 0; k < 6; k++) dy[k] = rhs[k];
    for (int k = 0; k < 3; k++) dy[6 + k] = -c2[k];
    return 0;
}

/* Wrench of rod plus the tendons of tensions tau at strains xi (ode.tendon_wrench). */
static void rod_tendon_wrench(const RodTables *tab, const double *xi, const double *tau,
                              double out[6]) {
    double sum[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    for (int i = 0; i < tab->T; i++) {
        if (tau[i] == 0.0) continue;
        double e[3], g[6];
        double w = tau[i] / rod_tangent(tab, xi, i, e);
        g[0] = e[0];
        g[1] = e[1];
        g[2] = e[2];
        cross3(tab->holes[i], e, g + 3);
        for (int k = 0; k < 6; k++) sum[k] += g[k] * w;
    }
    for (int k = 0; k < 3; k++) {
        out[k] = tab->kse[k] * (xi[k] - (k == 2 ? 1.0 : 0.0)) + sum[k];
        out[3 + k] = tab->kbt[k] * xi[3 + k] + sum[3 + k];
    }
}

/* Lie bracket of twists (v, w) of se(3) (ode.bracket). */
static void rod_bracket(const double *a, const double *b, double out[6]) {
    double t1[3], t2[3];
    cross3(a + 3, b, t1);
    cross3(b + 3, a, t2);
    for (int k = 0; k < 3; k++) out[k] = t1[k] - t2[k];
    cross3(a + 3, b + 3, out + 3);
}

static void mat3_mul(const double a[9], const double b[9], double out[9]) {
    double r[9];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            r[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
        }
    }
    memcpy(out, r, sizeof r);
}

static void mat3_vec(const double a[9], const double x[3], double out[3]) {
    double r[3];
    for (int i = 0; i < 3; i++) r[i] = a[3 * i] * x[0] + a[3 * i + 1] * x[1] + a[3 * i + 2] * x[2];
    memcpy(out, r, sizeof r);
}

/* Exponential of the twist (rho, phi): rotation (row-major) and translation (ode.se3_exp). */
static void rod_se3_exp(const double om[6], double rot[9], double pos[3]) {
    const double *rho = om, *phi = om + 3;
    double t2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2];
    double ca, cb, cc;
    if (t2 < ROD_SERIES_THETA2) {
        ca = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0));
        cb = 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0));
        cc = 1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0));
    } else {
        double t = sqrt(t2), s = sin(t), half = sin(0.5 * t);
        ca = s / t;
        cb = 2.0 * half * half / t2;
        cc = (t - s) / (t * t2);
    }
    double w[9] = {0.0, -phi[2], phi[1], phi[2], 0.0, -phi[0], -phi[1], phi[0], 0.0}, w2[9];
    double vmat[9];
    mat3_mul(w, w, w2);
    for (int k = 0; k < 9; k++) {
        double eye = (k % 4 == 0) ? 1.0 : 0.0;
        rot[k] = eye + ca * w[k] + cb * w2[k];
        vmat[k] = eye + cb * w[k] + cc * w2[k];
    }
    mat3_vec(vmat, rho, pos);
}

/* The start and end state of one interval, and the end's pose in the start frame. */
typedef struct {
    double y0[9 + TDCR_ROD_MAX_T];
    double y[9 + TDCR_ROD_MAX_T];
    double rot[9];
    double pos[3];
    double w0[6], w1[6]; /* wrenches across the start and end (shooting._wrenches) */
} RodRow;

/*
 * Integrate one interval over `steps` RK4 steps of length h from row->y0 and compose its
 * pose (ode.integrate for one row); -1 if a step's matrix is singular.
 */
static int rod_integrate(const RodTables *tab, RodRow *row, const double *tau, double mu,
                         const double *mask, double h, int steps) {
    const int S = 9 + tab->T;
    double y[9 + TDCR_ROD_MAX_T], y2[9 + TDCR_ROD_MAX_T], y3[9 + TDCR_ROD_MAX_T];
    double y4[9 + TDCR_ROD_MAX_T], k1[9 + TDCR_ROD_MAX_T], k2[9 + TDCR_ROD_MAX_T];
    double k3[9 + TDCR_ROD_MAX_T], k4[9 + TDCR_ROD_MAX_T];
    const double half = 0.5 * h, sixth = h / 6.0, h2 = h * h / 12.0;
    double rot[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}, pos[3] = {0.0, 0.0, 0.0};
    memcpy(y, row->y0, sizeof(double) * S);
    for (int n = 0; n < steps; n++) {
        if (rod_tendon_rhs(tab, y, tau, mu, mask, k1)) return -1;
        for (int k = 0; k < S; k++) y2[k] = y[k] + half * k1[k];
        if (rod_tendon_rhs(tab, y2, tau, mu, mask, k2)) return -1;
        for (int k = 0; k < S; k++) y3[k] = y[k] + half * k2[k];
        if (rod_tendon_rhs(tab, y3, tau, mu, mask, k3)) return -1;
        for (int k = 0; k < S; k++) y4[k] = y[k] + h * k3[k];
        if (rod_tendon_rhs(tab, y4, tau, mu, mask, k4)) return -1;
        double br[6], om[6], r[9], p[3], rp[3];
        rod_bracket(y, y4, br);
        for (int k = 0; k < 6; k++) {
            double mean = (y[k] + 2.0 * (y2[k] + y3[k]) + y4[k]) / 6.0;
            om[k] = h * mean + h2 * br[k];
        }
        for (int k = 0; k < S; k++) y[k] = y[k] + sixth * (k1[k] + 2.0 * (k2[k] + k3[k]) + k4[k]);
        rod_se3_exp(om, r, p);
        mat3_vec(rot, p, rp);
        for (int k = 0; k < 3; k++) pos[k] = pos[k] + rp[k];
        mat3_mul(rot, r, rot);
    }
    memcpy(row->y, y, sizeof(double) * S);
    memcpy(row->rot, rot, sizeof rot);
    memcpy(row->pos, pos, sizeof pos);
    return 0;
}

#endif /* TDCR_ROD_ODE_C */
