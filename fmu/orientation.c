/*
 * TDCR orientation tasks (see orientation.h): the tip rotation and its
 * angular Jacobian, the logarithm of SO(3), the desired orientations, the
 * orientation controller and the task IK.  Each function mirrors its
 * Python twin operation by operation (the same products and sums in the
 * same order, no fused multiply-add), so that the outputs are equal bit for
 * bit; where Python calls numpy (the Moore-Penrose fallback at rank loss)
 * the result agrees to round-off only.
 *
 * Not a translation unit of its own: blocks_api.c includes it after
 * kinematics.c and blocks.c, so every function stays static.
 */
#ifndef TDCR_ORIENTATION_C
#define TDCR_ORIENTATION_C

#include "fp_exact.h"

#include <math.h>

#include "blocks.c"
#include "kinematics.c"
#include "orientation.h"

/* so3._cross: a x b. */
static void cross3(const double a[3], const double b[3], double out[3]) {
    double o0 = a[1] * b[2] - a[2] * b[1];
    double o1 = a[2] * b[0] - a[0] * b[2];
    double o2 = a[0] * b[1] - a[1] * b[0];
    out[0] = o0;
    out[1] = o1;
    out[2] = o2;
}

/* so3._log: the rotation vector of r, angle in [0, pi]. */
static void tdcr_rotation_log(const double r[3][3], double out[3]) {
    double a0 = r[2][1] - r[1][2];
    double a1 = r[0][2] - r[2][0];
    double a2 = r[1][0] - r[0][1];
    double s2 = sqrt(a0 * a0 + a1 * a1 + a2 * a2);
    double c2 = r[0][0] + r[1][1] + r[2][2] - 1.0;
    double angle = atan2(s2, c2);
    if (c2 > -1.0) {
        double f = s2 == 0.0 ? 0.5 : angle / s2;
        out[0] = f * a0;
        out[1] = f * a1;
        out[2] = f * a2;
        return;
    }
    /* near pi: the axis from the symmetric part */
    double c = 0.5 * c2;
    double omc = 1.0 - c;
    double d[3] = {r[0][0] - c, r[1][1] - c, r[2][2] - c};
    int i = 0;
    double top = d[0];
    if (d[1] > top) {
        i = 1;
        top = d[1];
    }
    if (d[2] > top) i = 2;
    double b[3];
    for (int j = 0; j < 3; j++) b[j] = j == i ? d[i] : 0.5 * (r[i][j] + r[j][i]);
    double n = sqrt(b[i] * omc);
    double u[3] = {b[0] / n, b[1] / n, b[2] / n};
    if (u[0] * a0 + u[1] * a1 + u[2] * a2 < 0.0) {
        for (int j = 0; j < 3; j++) u[j] = -u[j];
    }
    for (int j = 0; j < 3; j++) out[j] = angle * u[j];
}

/*
 * The chain's rotation R_0^k segment after segment and, unless wcols is
 * NULL, the angular Jacobian's columns R_0^(k-1) w_theta, R_0^(k-1) w_phi
 * (orientation.pose_chain).
 */
static void rotation_chain(const double S[TDCR_NSEG], const double psi[TDCR_NPSI],
                           double rot[3][3], double wcols[TDCR_NPSI][3]) {
    double r[3][3] = {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
    for (int k = 0; k < TDCR_NSEG; k++) {
        double theta = psi[2 * k], phi = psi[2 * k + 1];
        TdcrSegment s;
        tdcr_segment(theta, phi, S[k], 0, &s);
        if (wcols != NULL) {
            double f1, f2, vc;
            bending_functions(theta, &f1, &f2, NULL, NULL, &vc);
            double wt[3] = {-sin(phi), cos(phi), 0.0};
            double wp[3] = {-s.rot[0][2], -s.rot[1][2], vc};
            matvec3((const double(*)[3])r, wt, wcols[2 * k]);
            matvec3((const double(*)[3])r, wp, wcols[2 * k + 1]);
        }
        double next[3][3];
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) {
                next[i][j] = r[i][0] * s.rot[0][j] + r[i][1] * s.rot[1][j] + r[i][2] * s.rot[2][j];
            }
        }
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) r[i][j] = next[i][j];
        }
    }
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) rot[i][j] = r[i][j];
    }
}

/* The tip rotation (the plant's rot output: Robot._chain's rotation). */
static void tdcr_tip_rotation(const double S[TDCR_NSEG], const double psi[TDCR_NPSI],
                              double rot[3][3]) {
    rotation_chain(S, psi, rot, NULL);
}

/* orientation.pose_chain: rotation, tip, task Jacobian and angular Jacobian (by columns). */
static void tdcr_pose_chain(const double S[TDCR_NSEG], const double psi[TDCR_NPSI],
                            double rot[3][3], double tip[3], double cols[TDCR_NPSI][3],
                            double wcols[TDCR_NPSI][3]) {
    tdcr_chain(S, psi, tip, cols);
    rotation_chain(S, psi, rot, wcols);
}

/* ------------------------------------------------------ desired orientation */

static int tdcr_desired_orientation(const TdcrTrajectory *tr, const TdcrOrientation *o, int task,
                                    double t, double *orient, double w_d[3]) {
    if (isnan(t)) return TDCR_ERROR;
    switch (o->kind) {
    case TDCR_ORIENT_POINT_AT: {
        if (task == TDCR_TASK_POSE) return TDCR_ERROR;
        double p[3], v[3];
        if (tdcr_trajectory(tr, t, p, v) != TDCR_OK) return TDCR_ERROR;
        const double *c = o->target;
        double u0 = c[0] - p[0], u1 = c[1] - p[1], u2 = c[2] - p[2];
        double n = sqrt(u0 * u0 + u1 * u1 + u2 * u2);
        double big = 1.0; /* max(1.0, |c0|, |c1|, |c2|) */
        for (int i = 0; i < 3; i++) {
            if (fabs(c[i]) > big) big = fabs(c[i]);
        }
        if (!(n > 1e-9 * big)) return TDCR_ERROR; /* the path reaches the target */
        double d[3] = {u0 / n, u1 / n, u2 / n}, w[3];
        cross3(v, d, w);
        for (int i = 0; i < 3; i++) {
            orient[i] = d[i];
            w_d[i] = w[i] / n;
        }
        return TDCR_OK;
    }
    case TDCR_ORIENT_TURNING: {
        double a = o->rate * t;
        double cz = cos(a), sz = sin(a);
        const double *r0 = &o->rotation0[0], *r1 = &o->rotation0[3], *r2 = &o->rotation0[6];
        double m[3][3], r[3][3];
        for (int j = 0; j < 3; j++) {
            m[0][j] = cz * r0[j] - sz * r1[j];
            m[1][j] = sz * r0[j] + cz * r1[j];
            m[2][j] = r2[j];
        }
        for (int i = 0; i < 3; i++) {
            r[i][0] = cz * m[i][0] - sz * m[i][1];
            r[i][1] = sz * m[i][0] + cz * m[i][1];
            r[i][2] = m[i][2];
        }
        for (int i = 0; i < 3; i++) {
            if (task == TDCR_TASK_POSE) {
                for (int j = 0; j < 3; j++) orient[3 * i + j] = r[i][j];
            } else {
                orient[i] = r[i][2];
            }
        }
        double w = o->rate;
        w_d[0] = -w * r[0][2];
        w_d[1] = -w * r[1][2];
        w_d[2] = w * (1.0 - r[2][2]);
        return TDCR_OK;
    }
    case TDCR_ORIENT_DIRECTIONS: {
        if (task == TDCR_TASK_POSE) return TDCR_ERROR;
        double s[3], sd[3];
        if (tdcr_trajectory(&o->directions, t, s, sd) != TDCR_OK) return TDCR_ERROR;
        double n = sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
        double d[3] = {s[0] / n, s[1] / n, s[2] / n}, w[3];
        cross3(d, sd, w);
        for (int i = 0; i < 3; i++) {
            orient[i] = d[i];
            w_d[i] = w[i] / n;
        }
        return TDCR_OK;
    }
    default:
        return TDCR_ERROR;
    }
}

/* ------------------------------------------------------------- controller */

/* task_blocks.controller_block: v_cmd, e as the position task; w_cmd = w_d + Ko e_o. */
static void tdcr_task_controller(const TdcrControllerParams *c, const TdcrTaskParams *tp,
                                 const double p_d[3], const double v_d[3], const double *orient_d,
                                 const double w_d[3], const double p[3], const double rot[9],
                                 double v_cmd[3], double e[3], double w_cmd[3], double e_o[3]) {
    tdcr_controller(c, p_d, v_d, p, v_cmd, e);
    double eo[3];
    if (tp->task == TDCR_TASK_POINTING) {
        double d[3] = {rot[2], rot[5], rot[8]};
        cross3(d, orient_d, eo);
    } else {
        double m[3][3];
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) {
                m[i][j] = orient_d[3 * i] * rot[3 * j] + orient_d[3 * i + 1] * rot[3 * j + 1] +
                          orient_d[3 * i + 2] * rot[3 * j + 2];
            }
        }
        tdcr_rotation_log((const double(*)[3])m, eo);
    }
    for (int i = 0; i < 3; i++) {
        if (tp->ko_scalar) {
            w_cmd[i] = w_d[i] + tp->ko[0] * eo[i];
        } else {
            const double *g = &tp->ko[3 * i];
            w_cmd[i] = w_d[i] + g[0] * eo[0] + g[1] * eo[1] + g[2] * eo[2];
        }
    }
    for (int i = 0; i < 3; i++) e_o[i] = eo[i];
}

/* -------------------------------------------------------------------- IK */

#define TDCR_MAXROWS 6

/* task_blocks._cholesky: 1 and the lower factor, or 0 if a pivot is not > floor. */
static int cholesky_k(int k, const double a[TDCR_MAXROWS][TDCR_MAXROWS], double floor,
                      double low[TDCR_MAXROWS][TDCR_MAXROWS]) {
    for (int i = 0; i < k; i++) {
        for (int j = 0; j < k; j++) low[i][j] = 0.0;
    }
    for (int j = 0; j < k; j++) {
        double s = a[j][j];
        for (int m = 0; m < j; m++) s = s - low[j][m] * low[j][m];
        if (!(s > floor)) return 0;
        double d = sqrt(s);
        low[j][j] = d;
        for (int i = j + 1; i < k; i++) {
            double t = a[i][j];
            for (int m = 0; m < j; m++) t = t - low[i][m] * low[j][m];
            low[i][j] = t / d;
        }
    }
    return 1;
}

/* task_blocks._smallest_singular_squared: 1 / |L^-1|_F^2. */
static double smallest_singular_squared(int k, const double low[TDCR_MAXROWS][TDCR_MAXROWS]) {
    double total = 0.0;
    for (int j = 0; j < k; j++) {
        double x[TDCR_MAXROWS] = {0.0};
        x[j] = 1.0 / low[j][j];
        total = total + x[j] * x[j];
        for (int i = j + 1; i < k; i++) {
            double s = 0.0;
            for (int m = j; m < i; m++) s = s + low[i][m] * x[m];
            x[i] = -s / low[i][i];
            total = total + x[i] * x[i];
        }
    }
    return 1.0 / total;
}

/* task_blocks._least_norm_rows: Gram-Schmidt on J^T; 0 at rank loss. */
static int least_norm_k(int k, const double rows[TDCR_MAXROWS][TDCR_NPSI], const double w[6],
                        double out[TDCR_NPSI]) {
    const int n = TDCR_NPSI;
    double tol = 0.0;
    for (int i = 0; i < k; i++) {
        double r = sqrt(dot_n(rows[i], rows[i], n));
        if (i == 0 || r > tol) tol = r;
    }
    tol = 1e-10 * tol;
    double q[TDCR_MAXROWS][TDCR_NPSI], y[TDCR_MAXROWS];
    for (int i = 0; i < k; i++) {
        double t[TDCR_NPSI], coef[TDCR_MAXROWS];
        for (int m = 0; m < n; m++) t[m] = rows[i][m];
        for (int j = 0; j < i; j++) {
            double c = dot_n(q[j], t, n);
            for (int m = 0; m < n; m++) t[m] = t[m] - c * q[j][m];
            coef[j] = c;
        }
        double norm = sqrt(dot_n(t, t, n));
        if (!(norm > tol)) return 0;
        for (int m = 0; m < n; m++) q[i][m] = t[m] / norm;
        double acc = w[i];
        for (int j = 0; j < i; j++) acc = acc - coef[j] * y[j];
        y[i] = acc / norm;
    }
    for (int m = 0; m < n; m++) {
        double acc = q[0][m] * y[0];
        for (int i = 1; i < k; i++) acc = acc + q[i][m] * y[i];
        out[m] = acc;
    }
    return 1;
}

/*
 * numpy's pinv(J, rcond=1e-10) @ w for a k x 6 J, by the one-sided Jacobi
 * SVD of blocks.c's pinv_apply_svd on k rows: the same result to
 * round-off, not the same operations.
 */
static void pinv_apply_svd_k(int k, const double jac[TDCR_MAXROWS][TDCR_NPSI], const double w[6],
                             double out[TDCR_NPSI]) {
    double a[TDCR_MAXROWS][TDCR_NPSI];
    double v[TDCR_MAXROWS][TDCR_MAXROWS];
    for (int c = 0; c < k; c++) {
        for (int i = 0; i < TDCR_NPSI; i++) a[c][i] = jac[c][i];
        for (int i = 0; i < k; i++) v[c][i] = c == i ? 1.0 : 0.0;
    }
    for (int sweep = 0; sweep < 60; sweep++) {
        int rotated = 0;
        for (int p = 0; p < k - 1; p++) {
            for (int q = p + 1; q < k; q++) {
                double alpha = dot_n(a[p], a[p], TDCR_NPSI);
                double beta = dot_n(a[q], a[q], TDCR_NPSI);
                double gamma = dot_n(a[p], a[q], TDCR_NPSI);
                if (gamma == 0.0 || fabs(gamma) <= 1e-15 * sqrt(alpha * beta)) continue;
                rotated = 1;
                double zeta = (beta - alpha) / (2.0 * gamma);
                double t = (zeta >= 0.0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                double cs = 1.0 / sqrt(1.0 + t * t), sn = cs * t;
                for (int i = 0; i < TDCR_NPSI; i++) {
                    double ap = a[p][i], aq = a[q][i];
                    a[p][i] = cs * ap - sn * aq;
                    a[q][i] = sn * ap + cs * aq;
                }
                for (int i = 0; i < k; i++) {
                    double vp = v[p][i], vq = v[q][i];
                    v[p][i] = cs * vp - sn * vq;
                    v[q][i] = sn * vp + cs * vq;
                }
            }
        }
        if (!rotated) break;
    }
    double sigma[TDCR_MAXROWS], smax = 0.0;
    for (int c = 0; c < k; c++) {
        sigma[c] = sqrt(dot_n(a[c], a[c], TDCR_NPSI));
        if (sigma[c] > smax) smax = sigma[c];
    }
    for (int i = 0; i < TDCR_NPSI; i++) out[i] = 0.0;
    for (int c = 0; c < k; c++) {
        if (!(sigma[c] > 1e-10 * smax)) continue;
        double coef = 0.0;
        for (int i = 0; i < k; i++) coef += v[c][i] * w[i];
        coef = coef / sigma[c];
        for (int i = 0; i < TDCR_NPSI; i++) out[i] += a[c][i] / sigma[c] * coef;
    }
}

/* task_blocks.task_inverse_apply: J# w, damped near singularities, else least norm. */
static void task_inverse_apply(int k, const double rows[TDCR_MAXROWS][TDCR_NPSI], const double w[6],
                               double damping, double adaptive, double out[TDCR_NPSI]) {
    double a[TDCR_MAXROWS][TDCR_MAXROWS] = {{0.0}}, low[TDCR_MAXROWS][TDCR_MAXROWS];
    for (int i = 0; i < k; i++) {
        for (int j = 0; j < k; j++) a[i][j] = dot_n(rows[i], rows[j], TDCR_NPSI);
    }
    double top = a[0][0];
    for (int i = 1; i < k; i++) {
        if (a[i][i] > top) top = a[i][i];
    }
    double lam2 = damping * damping;
    if (adaptive > 0.0) {
        double s2 = 0.0;
        if (cholesky_k(k, (const double(*)[TDCR_MAXROWS])a, 1e-30 * top, low)) {
            s2 = smallest_singular_squared(k, (const double(*)[TDCR_MAXROWS])low);
        }
        double floor = adaptive * adaptive;
        if (s2 < floor) lam2 = lam2 + (floor - s2);
    }
    if (lam2 > 1e-6 * 1e-6 * top) {
        double damped[TDCR_MAXROWS][TDCR_MAXROWS];
        for (int i = 0; i < k; i++) {
            for (int j = 0; j < k; j++) damped[i][j] = i == j ? a[i][j] + lam2 : a[i][j];
        }
        if (cholesky_k(k, (const double(*)[TDCR_MAXROWS])damped, 0.0, low)) {
            double y[TDCR_MAXROWS], z[TDCR_MAXROWS];
            for (int i = 0; i < k; i++) {
                double acc = w[i];
                for (int m = 0; m < i; m++) acc = acc - low[i][m] * y[m];
                y[i] = acc / low[i][i];
            }
            for (int i = k - 1; i >= 0; i--) {
                double acc = y[i];
                for (int m = i + 1; m < k; m++) acc = acc - low[m][i] * z[m];
                z[i] = acc / low[i][i];
            }
            for (int m = 0; m < TDCR_NPSI; m++) {
                double acc = rows[0][m] * z[0];
                for (int i = 1; i < k; i++) acc = acc + rows[i][m] * z[i];
                out[m] = acc;
            }
            return;
        }
    }
    if (least_norm_k(k, rows, w, out)) return;
    pinv_apply_svd_k(k, rows, w, out);
}

/* task_blocks.ik_block's output function. */
static void tdcr_task_ik(const TdcrGeometry *g, const TdcrIkParams *ik, const TdcrTaskParams *tp,
                         const double v_cmd[3], const double w_cmd[3], const double psi[TDCR_NPSI],
                         double psi_dot[TDCR_NPSI]) {
    double rot[3][3], tip[3], cols[TDCR_NPSI][3], wcols[TDCR_NPSI][3];
    tdcr_pose_chain(g->S, psi, rot, tip, cols, wcols);
    const double weight = tp->orientation_weight;
    const int pointing = tp->task == TDCR_TASK_POINTING;
    const int k = pointing ? 5 : 6;
    double rows[TDCR_MAXROWS][TDCR_NPSI], tv[6];
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < TDCR_NPSI; c++) rows[r][c] = cols[c][r];
        tv[r] = v_cmd[r];
    }
    for (int a = 0; a < k - 3; a++) {
        double b[3];
        for (int i = 0; i < 3; i++) b[i] = pointing ? rot[i][a] : (i == a ? 1.0 : 0.0);
        for (int c = 0; c < TDCR_NPSI; c++) {
            rows[3 + a][c] = weight * (b[0] * wcols[c][0] + b[1] * wcols[c][1] + b[2] * wcols[c][2]);
        }
        tv[3 + a] = weight * (b[0] * w_cmd[0] + b[1] * w_cmd[1] + b[2] * w_cmd[2]);
    }
    const double k0 = pointing ? ik->k0 : 0.0;
    double z[TDCR_NPSI];
    if (k0 != 0.0) {
        const int paper = ik->objective == TDCR_OBJ_PAPER;
        for (int i = 0; i < TDCR_NPSI; i += 2) {
            z[i] = ik->psi0[i] - psi[i];
            z[i + 1] = paper ? wrap_scalar(ik->psi0[i + 1] - psi[i + 1]) : 0.0;
        }
        for (int r = 0; r < k; r++) tv[r] = tv[r] - k0 * dot_n(rows[r], z, TDCR_NPSI);
    }
    task_inverse_apply(k, (const double(*)[TDCR_NPSI])rows, tv, ik->damping, tp->adaptive_damping,
                       psi_dot);
    if (k0 != 0.0) {
        for (int i = 0; i < TDCR_NPSI; i++) psi_dot[i] = psi_dot[i] + k0 * z[i];
    }
}

#endif /* TDCR_ORIENTATION_C */
