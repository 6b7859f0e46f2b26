/*
 * TDCR kinematics shared by the plant (model.c) and the controller blocks
 * (blocks.c): the bending functions, the forward kinematics of the tip and
 * the tendon map, each a mirror of tdcr_sys/robot.py operation by operation
 * (see model.c for why: same series, same summation order, no FMA).
 *
 * Not a translation unit of its own: model.c and blocks.c include it, so
 * every function stays static (the FMUs export the FMI functions only).
 */
#ifndef TDCR_KINEMATICS_C
#define TDCR_KINEMATICS_C

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#elif defined(_MSC_VER)
#pragma fp_contract(off)
#else
#pragma STDC FP_CONTRACT OFF
#endif

#include <math.h>

#include "model.h"

#define TDCR_PI 3.14159265358979323846
#define TDCR_SERIES_BELOW 1e-2

/* (1 - cos t)/t, sin t/t and 1 - cos t, exact and smooth at t = 0. */
static void bending(double t, double *f1, double *f2, double *vc) {
    if (fabs(t) < TDCR_SERIES_BELOW) {
        double t2 = t * t;
        *f1 = t * (0.5 - t2 * (1.0 / 24.0 - t2 * (1.0 / 720.0 - t2 / 40320.0)));
        *f2 = 1.0 - t2 * (1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 / 5040.0));
        *vc = t * *f1;
        return;
    }
    double h = sin(0.5 * t);
    *vc = 2.0 * h * h; /* 1 - cos t without cancellation */
    *f1 = *vc / t;
    *f2 = sin(t) / t;
}

static void tdcr_tip(const TdcrParams *par, const double psi[TDCR_NPSI], double p[3]) {
    /* backward pass: r = tip in the frame at the start of segment k */
    double r[3] = {0.0, 0.0, 0.0};
    for (int k = TDCR_NSEG - 1; k >= 0; k--) {
        double theta = psi[2 * k], phi = psi[2 * k + 1], len = par->S[k];
        double f1, f2, vc;
        bending(theta, &f1, &f2, &vc);
        double cp = cos(phi), sp = sin(phi), st = sin(theta), ct = cos(theta);
        double cc = cp * cp, ss = sp * sp, sc = sp * cp;
        double rot[3][3] = {
            {1.0 - cc * vc, -sc * vc, cp * st},
            {-sc * vc, 1.0 - ss * vc, sp * st},
            {-cp * st, -sp * st, ct},
        };
        double pos[3] = {len * cp * f1, len * sp * f1, len * f2};
        double rk[3];
        for (int i = 0; i < 3; i++) rk[i] = rot[i][0] * r[0] + rot[i][1] * r[1] + rot[i][2] * r[2];
        for (int i = 0; i < 3; i++) r[i] = pos[i] + rk[i];
    }
    p[0] = r[0];
    p[1] = r[1];
    p[2] = r[2];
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
