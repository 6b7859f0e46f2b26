/*
 * TDCR controller side of Fig. 3 (see blocks.h): trajectory, P controller,
 * null-space IK, tendon map, motor with disturbance.  Each function mirrors
 * its block in tdcr_sys/blocks.py (outfcn) and tdcr_sys/scenarios.py
 * operation by operation: the same products and sums in the same order, the
 * same starting value of every sum (Python's 0.0 + ...), no fused
 * multiply-add.  Where Python calls numpy (the Moore-Penrose fallback of
 * the IK) the operations cannot be the same, and the result agrees to
 * round-off only.
 *
 * Not a translation unit of its own: the controller FMU's glue, the
 * compiled engine and blocks_api.c include it after kinematics.c, so every
 * function stays static.
 */
#ifndef TDCR_BLOCKS_C
#define TDCR_BLOCKS_C

#include "fp_exact.h"

#include <math.h>

#include "blocks.h"
#include "kinematics.c"

/* ------------------------------------------------------------ trajectory */

/*
 * WaypointTrajectory.covers: t = i dt may pass the last waypoint by a
 * rounding error and still be the last point (1e-9 relative).
 */
static int spline_covers(const TdcrTrajectory *tr, double t) {
    double t_end = tr->knots[tr->n_knots - 1];
    double scale = fabs(t_end) > 1.0 ? fabs(t_end) : 1.0; /* max(1.0, abs(t_end)) */
    return tr->hold_end || t <= t_end + 1e-9 * scale;
}

/* scipy's find_interval: x[i] <= t < x[i+1], the last interval closed. */
static int spline_interval(const double *x, int n, double t) {
    if (t <= x[0]) return 0;
    if (t >= x[n - 1]) return n - 2;
    int lo = 0, hi = n - 2;
    while (lo < hi) {
        int mid = (lo + hi + 1) / 2;
        if (t < x[mid]) {
            hi = mid - 1;
        } else {
            lo = mid;
        }
    }
    return lo;
}

/*
 * scipy's evaluate_poly1 for a cubic (not Horner): the powers of s built
 * up term by term, dx = 0 the value, dx = 1 the derivative (each term times
 * its exponent, the constant term skipped).
 */
static double spline_eval(const TdcrTrajectory *tr, int i, int axis, double s, int dx) {
    const int pieces = tr->n_knots - 1;
    double res = 0.0, z = 1.0;
    for (int kp = 0; kp < 4; kp++) {
        double prefactor = 1.0;
        if (dx == 1) {
            if (kp < 1) continue;
            prefactor *= (double)kp;
        }
        res = res + tr->coefs[((3 - kp) * pieces + i) * 3 + axis] * z * prefactor;
        if (kp < 3 && kp >= dx) z *= s;
    }
    return res;
}

static int tdcr_trajectory(const TdcrTrajectory *tr, double t, double p_d[3], double v_d[3]) {
    if (isnan(t)) return TDCR_ERROR; /* no time, no point: not a NaN output */
    switch (tr->kind) {
    case TDCR_TRAJ_CIRCLE:
    case TDCR_TRAJ_SPIRAL: {
        double w = 2.0 * TDCR_PI / tr->period;
        double c = cos(w * t), s = sin(w * t);
        p_d[0] = tr->radius * c;
        p_d[1] = tr->radius * s;
        v_d[0] = -tr->radius * w * s;
        v_d[1] = tr->radius * w * c;
        if (tr->kind == TDCR_TRAJ_CIRCLE) {
            p_d[2] = tr->z;
            v_d[2] = 0.0;
        } else {
            p_d[2] = tr->z - tr->drop * (4.0 * TDCR_PI / tr->period) * t;
            v_d[2] = -tr->drop * 4.0 * TDCR_PI / tr->period;
        }
        return TDCR_OK;
    }
    case TDCR_TRAJ_POINT:
        for (int a = 0; a < 3; a++) {
            p_d[a] = tr->point[a];
            v_d[a] = 0.0;
        }
        return TDCR_OK;
    case TDCR_TRAJ_SPLINE: {
        if (tr->n_knots < 2 || tr->knots == NULL || tr->coefs == NULL) return TDCR_ERROR;
        if (!spline_covers(tr, t)) return TDCR_ERROR;
        const double *x = tr->knots;
        double t0 = x[0], t_end = x[tr->n_knots - 1];
        /* held points are the waypoints themselves, not the spline's rounding of them */
        int held_end = t >= t_end, held_start = !held_end && t <= t0;
        int i = spline_interval(x, tr->n_knots, t);
        double s = t - x[i];
        for (int a = 0; a < 3; a++) {
            if (held_end) {
                p_d[a] = tr->last[a];
            } else if (held_start) {
                p_d[a] = tr->first[a];
            } else {
                p_d[a] = spline_eval(tr, i, a, s, 0);
            }
            v_d[a] = (t < t0 || t > t_end) ? 0.0 : spline_eval(tr, i, a, s, 1);
        }
        return TDCR_OK;
    }
    default:
        return TDCR_ERROR;
    }
}

/* ------------------------------------------------------------ controller */

static void tdcr_controller(const TdcrControllerParams *c, const double p_d[3],
                            const double v_d[3], const double p[3], double v_cmd[3],
                            double e[3]) {
    double ee[3] = {p_d[0] - p[0], p_d[1] - p[1], p_d[2] - p[2]};
    for (int i = 0; i < 3; i++) {
        if (c->kp_scalar) {
            v_cmd[i] = v_d[i] + c->kp[0] * ee[i];
        } else {
            const double *g = &c->kp[3 * i];
            v_cmd[i] = v_d[i] + g[0] * ee[0] + g[1] * ee[1] + g[2] * ee[2];
        }
    }
    for (int i = 0; i < 3; i++) e[i] = ee[i];
}

/* -------------------------------------------------------------------- IK */

/* blocks._dot: a plain left-to-right sum from 0.0. */
static double dot_n(const double *a, const double *b, int n) {
    double acc = 0.0;
    for (int i = 0; i < n; i++) acc += a[i] * b[i];
    return acc;
}

/* robot.wrap_scalar: to (-pi, pi]; remainder() is math.remainder (both exact). */
static double wrap_scalar(double a) {
    double r = remainder(a, 2.0 * TDCR_PI);
    return r == -TDCR_PI ? TDCR_PI : r;
}

/*
 * The Moore-Penrose pseudo-inverse of J (3 x 6) applied to w, as numpy's
 * pinv(J, rcond=1e-10) @ w: singular values below 1e-10 sigma_max are
 * dropped.  numpy takes LAPACK's SVD; here a one-sided Jacobi SVD
 * (Hestenes) of A = J^T: rotations from the right make the three columns of
 * A orthogonal, A V = U S, so J = V S U^T and J# w = U S^-1 V^T w.  Same
 * result to round-off, not the same operations.
 */
static void pinv_apply_svd(const double jac[3][TDCR_NPSI], const double w[3],
                           double out[TDCR_NPSI]) {
    double a[3][TDCR_NPSI]; /* the columns of A = the rows of J */
    double v[3][3] = {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}}; /* v[col][row] */
    for (int c = 0; c < 3; c++) {
        for (int i = 0; i < TDCR_NPSI; i++) a[c][i] = jac[c][i];
    }
    for (int sweep = 0; sweep < 60; sweep++) {
        int rotated = 0;
        for (int p = 0; p < 2; p++) {
            for (int q = p + 1; q < 3; q++) {
                double alpha = dot_n(a[p], a[p], TDCR_NPSI);
                double beta = dot_n(a[q], a[q], TDCR_NPSI);
                double gamma = dot_n(a[p], a[q], TDCR_NPSI);
                /* columns orthogonal to working precision: no rotation */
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
                for (int i = 0; i < 3; i++) {
                    double vp = v[p][i], vq = v[q][i];
                    v[p][i] = cs * vp - sn * vq;
                    v[q][i] = sn * vp + cs * vq;
                }
            }
        }
        if (!rotated) break;
    }
    double sigma[3], smax = 0.0;
    for (int c = 0; c < 3; c++) {
        sigma[c] = sqrt(dot_n(a[c], a[c], TDCR_NPSI));
        if (sigma[c] > smax) smax = sigma[c];
    }
    for (int i = 0; i < TDCR_NPSI; i++) out[i] = 0.0;
    for (int c = 0; c < 3; c++) {
        if (!(sigma[c] > 1e-10 * smax)) continue;
        /* U_c = a_c / sigma_c; coefficient (V_c . w) / sigma_c */
        double coef = (v[c][0] * w[0] + v[c][1] * w[1] + v[c][2] * w[2]) / sigma[c];
        for (int i = 0; i < TDCR_NPSI; i++) out[i] += a[c][i] / sigma[c] * coef;
    }
}

/* blocks.pseudo_inverse_apply: the (damped) pseudo-inverse of J applied to w. */
static void pseudo_inverse_apply(const double jac[3][TDCR_NPSI], const double w[3],
                                 double damping, double out[TDCR_NPSI]) {
    const int n = TDCR_NPSI;
    const double *r0 = jac[0], *r1 = jac[1], *r2 = jac[2];
    if (damping > 0.0) {
        double l2 = damping * damping;
        double a00 = dot_n(r0, r0, n) + l2;
        double a11 = dot_n(r1, r1, n) + l2;
        double a22 = dot_n(r2, r2, n) + l2;
        double a01 = dot_n(r0, r1, n);
        double a02 = dot_n(r0, r2, n);
        double a12 = dot_n(r1, r2, n);
        /* Cholesky of the SPD 3x3 J J^T + lambda^2 I */
        double l00 = sqrt(a00);
        double l10 = a01 / l00;
        double l20 = a02 / l00;
        double l11 = sqrt(a11 - l10 * l10);
        double l21 = (a12 - l20 * l10) / l11;
        double l22 = sqrt(a22 - l20 * l20 - l21 * l21);
        double y0 = w[0] / l00;
        double y1 = (w[1] - l10 * y0) / l11;
        double y2 = (w[2] - l20 * y0 - l21 * y1) / l22;
        double z2 = y2 / l22;
        double z1 = (y1 - l21 * z2) / l11;
        double z0 = (y0 - l10 * z1 - l20 * z2) / l00;
        for (int i = 0; i < n; i++) out[i] = r0[i] * z0 + r1[i] * z1 + r2[i] * z2;
        return;
    }
    double n0 = sqrt(dot_n(r0, r0, n));
    /* rank tolerance relative to the largest row (~ sigma_max), as blocks.py */
    double big = n0, m1 = sqrt(dot_n(r1, r1, n)), m2 = sqrt(dot_n(r2, r2, n));
    if (m1 > big) big = m1;
    if (m2 > big) big = m2;
    double tol = 1e-10 * big;
    if (n0 > tol) {
        double q0[TDCR_NPSI], q1[TDCR_NPSI], q2[TDCR_NPSI], t1[TDCR_NPSI], t2[TDCR_NPSI];
        for (int i = 0; i < n; i++) q0[i] = r0[i] / n0;
        double c01 = dot_n(q0, r1, n);
        for (int i = 0; i < n; i++) t1[i] = r1[i] - c01 * q0[i];
        double n1 = sqrt(dot_n(t1, t1, n));
        if (n1 > tol) {
            for (int i = 0; i < n; i++) q1[i] = t1[i] / n1;
            double c02 = dot_n(q0, r2, n);
            for (int i = 0; i < n; i++) t2[i] = r2[i] - c02 * q0[i];
            double c12 = dot_n(q1, t2, n);
            for (int i = 0; i < n; i++) t2[i] = t2[i] - c12 * q1[i];
            double n2 = sqrt(dot_n(t2, t2, n));
            if (n2 > tol) {
                for (int i = 0; i < n; i++) q2[i] = t2[i] / n2;
                /* J = L Q^T with L lower-triangular: solve L y = w */
                double y0 = w[0] / n0;
                double y1 = (w[1] - c01 * y0) / n1;
                double y2 = (w[2] - c02 * y0 - c12 * y1) / n2;
                for (int i = 0; i < n; i++) out[i] = q0[i] * y0 + q1[i] * y1 + q2[i] * y2;
                return;
            }
        }
    }
    pinv_apply_svd(jac, w, out);
}

/*
 * The IK on a task Jacobian already at hand (cols[c][r] = J[r][c] of
 * tdcr_chain at psi): a loop whose controller model is the plant's robot
 * gets the tip and the Jacobian from one chain.
 */
static void tdcr_ik_with_jacobian(const TdcrIkParams *ik, const double v_cmd[3],
                                  const double psi[TDCR_NPSI], const double cols[TDCR_NPSI][3],
                                  double psi_dot[TDCR_NPSI]) {
    const double k0 = ik->k0;
    const int paper = ik->objective == TDCR_OBJ_PAPER;
    double z[TDCR_NPSI];
    for (int i = 0; i < TDCR_NPSI; i += 2) {
        z[i] = ik->psi0[i] - psi[i];
        /* wrapped so the pull takes the short way round */
        z[i + 1] = paper ? wrap_scalar(ik->psi0[i + 1] - psi[i + 1]) : 0.0;
    }
    double jac[3][TDCR_NPSI];
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < TDCR_NPSI; c++) jac[r][c] = cols[c][r];
    }
    double w[3];
    for (int r = 0; r < 3; r++) {
        w[r] = k0 != 0.0 ? v_cmd[r] - k0 * dot_n(jac[r], z, TDCR_NPSI) : v_cmd[r];
    }
    pseudo_inverse_apply((const double(*)[TDCR_NPSI])jac, w, ik->damping, psi_dot);
    if (k0 != 0.0) {
        for (int i = 0; i < TDCR_NPSI; i++) psi_dot[i] = psi_dot[i] + k0 * z[i];
    }
}

static void tdcr_ik(const TdcrGeometry *g, const TdcrIkParams *ik, const double v_cmd[3],
                    const double psi[TDCR_NPSI], double psi_dot[TDCR_NPSI]) {
    double cols[TDCR_NPSI][3], tip[3];
    tdcr_chain(g->S, psi, tip, cols);
    tdcr_ik_with_jacobian(ik, v_cmd, psi, (const double(*)[3])cols, psi_dot);
}

/* ------------------------------------------------------------ tendon map */

/* Robot.tendon_rates: J_q,psi(psi) psi_dot without forming the matrix. */
static void tdcr_tendon_map(const TdcrGeometry *g, const double psi_dot[TDCR_NPSI],
                            const double psi[TDCR_NPSI], double q_dot_cmd[TDCR_NQ]) {
    const double d = g->d;
    double cp[TDCR_NSEG], sp[TDCR_NSEG];
    for (int i = 0; i < TDCR_NSEG; i++) {
        cp[i] = cos(psi[2 * i + 1]);
        sp[i] = sin(psi[2 * i + 1]);
    }
    for (int k = 0; k < TDCR_NSEG; k++) {
        for (int j = 0; j < TDCR_M; j++) {
            double cg = g->hole_cos[TDCR_M * k + j], sg = g->hole_sin[TDCR_M * k + j];
            double acc = 0.0;
            for (int i = 0; i <= k; i++) {
                acc -= d * ((cg * cp[i] + sg * sp[i]) * psi_dot[2 * i] +
                            psi[2 * i] * (sg * cp[i] - cg * sp[i]) * psi_dot[2 * i + 1]);
            }
            q_dot_cmd[TDCR_M * k + j] = acc;
        }
    }
}

/* ------------------------------------------------------------------ motor */

/* blocks.disturbance_vector: delta_kj = (a_k sin(f t + phase)) w_kj. */
static void tdcr_disturbance(const TdcrMotorParams *mp, double t, double delta[TDCR_NQ]) {
    if (!mp->has_disturbance) {
        for (int i = 0; i < TDCR_NQ; i++) delta[i] = 0.0;
        return;
    }
    double prof = sin(mp->dist_frequency * t + mp->dist_phase);
    for (int k = 0; k < TDCR_NSEG; k++) {
        double a = mp->dist_amplitude[k] * prof;
        for (int j = 0; j < TDCR_M; j++) delta[TDCR_M * k + j] = a * mp->dist_weights[TDCR_M * k + j];
    }
}

static void tdcr_motor(const TdcrMotorParams *mp, double t, const double q_dot_cmd[TDCR_NQ],
                       const double q[TDCR_NQ], double q_dot[TDCR_NQ], double omega[TDCR_NQ],
                       double hold[TDCR_NQ]) {
    const double radius = mp->pulley_radius;
    const double vmax = radius * mp->omega_max;
    const double comp = mp->compensation;
    double delta[TDCR_NQ], cmd[TDCR_NQ];
    tdcr_disturbance(mp, t, delta);
    for (int i = 0; i < TDCR_NQ; i++) cmd[i] = q_dot_cmd[i] + comp * delta[i];
    double scale = 1.0;
    if (mp->saturation == TDCR_SAT_SCALE) {
        /* Python's max(): the first of equal values, a later one only if larger */
        double peak = fabs(cmd[0]);
        for (int i = 1; i < TDCR_NQ; i++) {
            if (fabs(cmd[i]) > peak) peak = fabs(cmd[i]);
        }
        if (peak > vmax) scale = vmax / peak;
    }
    for (int i = 0; i < TDCR_NQ; i++) {
        double c = cmd[i] * scale;
        double rw = c > vmax ? vmax : (c < -vmax ? -vmax : c);
        double qd = rw - delta[i];
        if (mp->hold && ((q[i] >= mp->hi[i] && qd > 0.0) || (q[i] <= mp->lo[i] && qd < 0.0))) {
            q_dot[i] = 0.0;
            omega[i] = 0.0;
            hold[i] = 1.0;
            continue;
        }
        q_dot[i] = qd;
        omega[i] = rw / radius;
        hold[i] = 0.0;
    }
}

#endif /* TDCR_BLOCKS_C */
