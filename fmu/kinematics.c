/*
 * TDCR kinematics shared by the plant (model.c) and the controller blocks
 * (blocks.c): the bending functions and their derivatives, one segment's
 * transform and its derivatives, the tip and the task Jacobian (one chain,
 * the plant asks for the tip only) and the tendon map, each a mirror of
 * tdcr_sys/robot.py operation by operation (see model.c for why: same
 * series, same summation order, no FMA).
 *
 * Not a translation unit of its own: model.c and blocks.c include it, so
 * every function stays static (the FMUs export the FMI functions only).
 */
#ifndef TDCR_KINEMATICS_C
#define TDCR_KINEMATICS_C

#include "fp_exact.h"

#include <math.h>

#include "model.h"

#define TDCR_PI 3.14159265358979323846
#define TDCR_SERIES_BELOW 1e-2

/*
 * (1 - cos t)/t, sin t/t, their derivatives in t and 1 - cos t, exact and
 * smooth at t = 0 (robot.bending_functions).  df1, df2 may be NULL: the
 * plant needs no derivatives, and they cost a cos().
 */
static void bending_functions(double t, double *f1, double *f2, double *df1, double *df2,
                              double *vc) {
    if (fabs(t) < TDCR_SERIES_BELOW) {
        double t2 = t * t;
        *f1 = t * (0.5 - t2 * (1.0 / 24.0 - t2 * (1.0 / 720.0 - t2 / 40320.0)));
        *f2 = 1.0 - t2 * (1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 / 5040.0));
        if (df1 != NULL) {
            *df1 = 0.5 - t2 * (0.125 - t2 * (1.0 / 144.0 - t2 / 5760.0));
            *df2 = -t * (1.0 / 3.0 - t2 * (1.0 / 30.0 - t2 / 840.0));
        }
        *vc = t * *f1;
        return;
    }
    double h = sin(0.5 * t);
    *vc = 2.0 * h * h; /* 1 - cos t without cancellation */
    double s = sin(t);
    *f1 = *vc / t;
    *f2 = s / t;
    if (df1 != NULL) {
        *df1 = (s - *f1) / t;
        *df2 = (cos(t) - *f2) / t;
    }
}

/* One segment's rotation and position and, optionally, their psi-derivatives (robot._segment). */
typedef struct {
    double rot[3][3], pos[3];
    double d_rot_t[3][3], d_pos_t[3]; /* d/dtheta */
    double d_rot_p[3][3], d_pos_p[3]; /* d/dphi */
} TdcrSegment;

static void tdcr_segment(double theta, double phi, double len, int derivatives,
                         TdcrSegment *s) {
    double f1, f2, df1 = 0.0, df2 = 0.0, vc;
    bending_functions(theta, &f1, &f2, derivatives ? &df1 : NULL, derivatives ? &df2 : NULL,
                      &vc);
    double cp = cos(phi), sp = sin(phi), st = sin(theta), ct = cos(theta);
    double cc = cp * cp, ss = sp * sp, sc = sp * cp;
    s->rot[0][0] = 1.0 - cc * vc;
    s->rot[0][1] = -sc * vc;
    s->rot[0][2] = cp * st;
    s->rot[1][0] = -sc * vc;
    s->rot[1][1] = 1.0 - ss * vc;
    s->rot[1][2] = sp * st;
    s->rot[2][0] = -cp * st;
    s->rot[2][1] = -sp * st;
    s->rot[2][2] = ct;
    s->pos[0] = len * cp * f1;
    s->pos[1] = len * sp * f1;
    s->pos[2] = len * f2;
    if (!derivatives) return;
    s->d_rot_t[0][0] = -cc * st;
    s->d_rot_t[0][1] = -sc * st;
    s->d_rot_t[0][2] = cp * ct;
    s->d_rot_t[1][0] = -sc * st;
    s->d_rot_t[1][1] = -ss * st;
    s->d_rot_t[1][2] = sp * ct;
    s->d_rot_t[2][0] = -cp * ct;
    s->d_rot_t[2][1] = -sp * ct;
    s->d_rot_t[2][2] = -st;
    s->d_pos_t[0] = len * cp * df1;
    s->d_pos_t[1] = len * sp * df1;
    s->d_pos_t[2] = len * df2;
    double c2 = (cc - ss) * vc;
    s->d_rot_p[0][0] = 2.0 * sc * vc;
    s->d_rot_p[0][1] = -c2;
    s->d_rot_p[0][2] = -sp * st;
    s->d_rot_p[1][0] = -c2;
    s->d_rot_p[1][1] = -2.0 * sc * vc;
    s->d_rot_p[1][2] = cp * st;
    s->d_rot_p[2][0] = sp * st;
    s->d_rot_p[2][1] = -cp * st;
    s->d_rot_p[2][2] = 0.0;
    s->d_pos_p[0] = -len * sp * f1;
    s->d_pos_p[1] = len * cp * f1;
    s->d_pos_p[2] = 0.0;
}

/* a v, with robot._matvec's order of the sums */
static void matvec3(const double a[3][3], const double v[3], double out[3]) {
    double o0 = a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2];
    double o1 = a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2];
    double o2 = a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2];
    out[0] = o0;
    out[1] = o1;
    out[2] = o2;
}

/*
 * Tip position and, if cols is not NULL, the task Jacobian as its columns
 * cols[c] = dP/dpsi_c (robot.Robot._chain).  The rotation product starts
 * from the identity and multiplies it out like robot._matmul, zeros
 * included, so that even the signs of zeros are those of Python.
 */
static void tdcr_chain(const double S[TDCR_NSEG], const double psi[TDCR_NPSI], double tip[3],
                       double cols[TDCR_NPSI][3]) {
    TdcrSegment seg[TDCR_NSEG];
    int jac = cols != NULL;
    for (int k = 0; k < TDCR_NSEG; k++) tdcr_segment(psi[2 * k], psi[2 * k + 1], S[k], jac, &seg[k]);
    /* backward pass: r = tip in the frame at the start of segment k */
    double r[3] = {0.0, 0.0, 0.0};
    double r_after[TDCR_NSEG][3];
    for (int k = TDCR_NSEG - 1; k >= 0; k--) {
        double rk[3];
        for (int i = 0; i < 3; i++) r_after[k][i] = r[i];
        matvec3((const double(*)[3])seg[k].rot, r, rk);
        for (int i = 0; i < 3; i++) r[i] = seg[k].pos[i] + rk[i];
    }
    tip[0] = r[0];
    tip[1] = r[1];
    tip[2] = r[2];
    if (!jac) return;
    double rot[3][3] = {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
    for (int k = 0; k < TDCR_NSEG; k++) {
        for (int c = 0; c < 2; c++) {
            const double(*d_rot)[3] = c == 0 ? (const double(*)[3])seg[k].d_rot_t
                                             : (const double(*)[3])seg[k].d_rot_p;
            const double *d_pos = c == 0 ? seg[k].d_pos_t : seg[k].d_pos_p;
            double v[3], w[3];
            matvec3(d_rot, r_after[k], v);
            for (int i = 0; i < 3; i++) w[i] = d_pos[i] + v[i];
            matvec3((const double(*)[3])rot, w, cols[2 * k + c]);
        }
        double next[3][3];
        const double(*b)[3] = (const double(*)[3])seg[k].rot;
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) {
                next[i][j] = rot[i][0] * b[0][j] + rot[i][1] * b[1][j] + rot[i][2] * b[2][j];
            }
        }
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) rot[i][j] = next[i][j];
        }
    }
}

static void tdcr_tip(const TdcrParams *par, const double psi[TDCR_NPSI], double p[3]) {
    tdcr_chain(par->S, psi, p, NULL);
}

static void tdcr_tendon_lengths(const TdcrParams *par, const double psi[TDCR_NPSI], double q[TDCR_NQ]) {
    double cp[TDCR_NSEG], sp[TDCR_NSEG];
    for (int i = 0; i < TDCR_NSEG; i++) {
        cp[i] = cos(psi[2 * i + 1]);
        sp[i] = sin(psi[2 * i + 1]);
    }
    for (int k = 0; k < TDCR_NSEG; k++) {
        double base = 0.0;
        for (int i = 0; i <= k; i++) base += par->S[i];
        for (int j = 0; j < TDCR_M; j++) {
            double g = par->gamma[TDCR_M * k + j];
            double cg = cos(g), sg = sin(g);
            double acc = base;
            /* cos(g - phi) expanded, as robot.py: exact for huge phi */
            for (int i = 0; i <= k; i++) acc -= psi[2 * i] * par->d * (cg * cp[i] + sg * sp[i]);
            q[TDCR_M * k + j] = acc;
        }
    }
}

#endif /* TDCR_KINEMATICS_C */
