/*
 * TDCR FK plant equations (see model.h).  No FMI types here: fmi2.c and
 * fmi3.c include this file and are the only ones that know the FMI interface.
 *
 * Every formula mirrors tdcr_sys/robot.py operation by operation (same
 * series below |theta| < 1e-2, same 2 sin^2(theta/2), same summation
 * order), so the FMU reproduces the Python model to round-off.  That needs
 * each product and sum rounded on its own: no fused multiply-add, whatever
 * the compiler flags (gcc ignores the standard pragma, hence its own).  The
 * sources need IEEE arithmetic, so no -ffast-math.
 */
#include "fp_exact.h"

#include "model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "tdcr_config.h"
#include "kinematics.c"

static void tdcr_default_params(TdcrParams *par) {
    static const double s[TDCR_NSEG] = TDCR_DEFAULT_S;
    static const double gamma[TDCR_NQ] = TDCR_DEFAULT_GAMMA;
    static const double psi_s[TDCR_NPSI] = TDCR_DEFAULT_PSI_S;
    memcpy(par->S, s, sizeof s);
    par->d = TDCR_DEFAULT_D;
    memcpy(par->gamma, gamma, sizeof gamma);
    par->theta_max = TDCR_DEFAULT_THETA_MAX;
    memcpy(par->psi_s, psi_s, sizeof psi_s);
}

/* Floor-modulo into [0, 2 pi), like numpy.mod. */
static double wrap_2pi(double a) {
    double w = a - 2.0 * TDCR_PI * floor(a / (2.0 * TDCR_PI));
    return (w >= 2.0 * TDCR_PI) ? 0.0 : w;
}

/*
 * Inverse of segment k's map [c, u, v] -> its three tendons,
 * rows [1, -d cos g_j, -d sin g_j].  The c column absorbs the common mode,
 * so a uniform change of the three tendons does not bend the segment.
 */
static int segment_solve(double d, const double g[TDCR_M], double out[2][TDCR_M]) {
    double a[3][3];
    for (int j = 0; j < 3; j++) {
        a[j][0] = 1.0;
        a[j][1] = -d * cos(g[j]);
        a[j][2] = -d * sin(g[j]);
    }
    double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                 a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                 a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    /* three distinct points of a circle are never collinear; guard anyway */
    if (!(fabs(det) > 1e-12 * d * d)) return -1;
    out[0][0] = (a[1][2] * a[2][0] - a[1][0] * a[2][2]) / det;
    out[0][1] = (a[0][0] * a[2][2] - a[0][2] * a[2][0]) / det;
    out[0][2] = (a[0][2] * a[1][0] - a[0][0] * a[1][2]) / det;
    out[1][0] = (a[1][0] * a[2][1] - a[1][1] * a[2][0]) / det;
    out[1][1] = (a[0][1] * a[2][0] - a[0][0] * a[2][1]) / det;
    out[1][2] = (a[0][0] * a[1][1] - a[0][1] * a[1][0]) / det;
    return 0;
}

/* Check the parameters and compute the per-segment solve matrices; 0 or -1 and msg. */
static int prepare_geometry(TdcrModel *m, char *msg, size_t msg_len) {
    const TdcrParams *par = &m->par;
    for (int k = 0; k < TDCR_NSEG; k++) {
        if (!(par->S[k] > 0.0)) {
            snprintf(msg, msg_len, "S[%d] must be > 0 mm, got %.17g", k, par->S[k]);
            return -1;
        }
    }
    if (!(par->d > 0.0)) {
        snprintf(msg, msg_len, "d must be > 0 mm, got %.17g", par->d);
        return -1;
    }
    if (!(par->theta_max > 0.0 && par->theta_max <= TDCR_PI)) {
        snprintf(msg, msg_len, "theta_max must be in (0, pi] rad, got %.17g", par->theta_max);
        return -1;
    }
    /* same rule as Robot(): two tendons cannot share a hole */
    double w[TDCR_NQ];
    for (int i = 0; i < TDCR_NQ; i++) w[i] = wrap_2pi(par->gamma[i]);
    for (int i = 0; i < TDCR_NQ; i++) {
        for (int j = i + 1; j < TDCR_NQ; j++) {
            double gap = fabs(w[i] - w[j]);
            if (2.0 * TDCR_PI - gap < gap) gap = 2.0 * TDCR_PI - gap;
            if (gap < 1e-9) {
                snprintf(msg, msg_len,
                         "hole angles gamma[%d] and gamma[%d] coincide modulo 2*pi (%.17g, %.17g rad)",
                         i, j, par->gamma[i], par->gamma[j]);
                return -1;
            }
        }
    }
#if TDCR_HAVE_DEFAULT_SOLVE
    /*
     * For the geometry the FMU was built for, use the coefficients that
     * Robot() computed (numpy pinv): they differ from the adjugate below
     * only by round-off, but using the very same numbers makes psi agree
     * with robot.py bit for bit, which matters near theta = 0 where phi is
     * decided by round-off alone.
     */
    static const double default_gamma[TDCR_NQ] = TDCR_DEFAULT_GAMMA;
    static const double default_solve[TDCR_NSEG][2][TDCR_M] = TDCR_DEFAULT_SOLVE;
#endif
    for (int k = 0; k < TDCR_NSEG; k++) {
        const double *g = &par->gamma[TDCR_M * k];
#if TDCR_HAVE_DEFAULT_SOLVE
        int same = (par->d == TDCR_DEFAULT_D);
        for (int j = 0; j < TDCR_M; j++) same = same && (g[j] == default_gamma[TDCR_M * k + j]);
        if (same) {
            memcpy(m->solve[k], default_solve[k], sizeof m->solve[k]);
            continue;
        }
#endif
        if (segment_solve(par->d, g, m->solve[k]) != 0) {
            snprintf(msg, msg_len, "the hole angles of segment %d give a singular tendon map", k);
            return -1;
        }
    }
    return 0;
}

static void tdcr_config_from_tendons(const TdcrModel *m, const double q[TDCR_NQ], double psi[TDCR_NPSI]) {
    const double d = m->par.d;
    double uu[TDCR_NSEG], vv[TDCR_NSEG];
    for (int k = 0; k < TDCR_NSEG; k++) {
        double resid[TDCR_M];
        for (int j = 0; j < TDCR_M; j++) {
            double g = m->par.gamma[TDCR_M * k + j];
            double cg = cos(g), sg = sin(g);
            double acc = q[TDCR_M * k + j];
            /* add back what the proximal segments' bending took from this tendon */
            for (int i = 0; i < k; i++) acc += d * (uu[i] * cg + vv[i] * sg);
            resid[j] = acc;
        }
        /*
         * Remove the common mode first (as robot.py): the solve rows are
         * orthogonal to it only up to round-off, which would bend a straight
         * segment by 1e-15 with an arbitrary phi.
         */
        double mean = 0.0;
        for (int j = 0; j < TDCR_M; j++) mean += resid[j];
        mean /= (double)TDCR_M;
        for (int j = 0; j < TDCR_M; j++) resid[j] -= mean;
        /* start from +0.0 like Python's sum(): same sign of zero, same atan2 */
        double u = 0.0, v = 0.0;
        for (int j = 0; j < TDCR_M; j++) u += m->solve[k][0][j] * resid[j];
        for (int j = 0; j < TDCR_M; j++) v += m->solve[k][1][j] * resid[j];
        uu[k] = u;
        vv[k] = v;
        psi[2 * k] = sqrt(u * u + v * v); /* not hypot(): robot.py uses the same */
        /* phi is undefined at theta = 0: report 0 there, not atan2(0, -0) = pi */
        psi[2 * k + 1] = (u != 0.0 || v != 0.0) ? atan2(v, u) : 0.0;
    }
}

/* Outputs psi and p of state q; TDCR_ERROR (and msg) if one is not finite. */
static int outputs_of(const TdcrModel *m, const double q[TDCR_NQ], double psi[TDCR_NPSI],
                      double p[3], char *msg, size_t msg_len) {
    tdcr_config_from_tendons(m, q, psi);
    tdcr_tip(&m->par, psi, p);
    for (int i = 0; i < TDCR_NPSI; i++) {
        if (!isfinite(psi[i])) {
            snprintf(msg, msg_len, "the outputs are not finite (psi[%d] = %g): lengths too large",
                     i, psi[i]);
            return TDCR_ERROR;
        }
    }
    for (int i = 0; i < 3; i++) {
        if (!isfinite(p[i])) {
            snprintf(msg, msg_len, "the outputs are not finite (p[%d] = %g): lengths too large", i,
                     p[i]);
            return TDCR_ERROR;
        }
    }
    return TDCR_OK;
}

/*
 * The bending limit, the rule of tdcr_sys: every tendon within its length
 * limits of eq. 16 (Robot.tendon_limits) and every segment's theta at most
 * theta_max.  1 (and what is past it in msg) if q or psi is past it.
 */
static int past_bending_limit(const TdcrModel *m, const double q[TDCR_NQ],
                              const double psi[TDCR_NPSI], char *msg, size_t msg_len) {
    for (int j = 0; j < TDCR_NQ; j++) {
        if (q[j] < m->lo[j] || q[j] > m->hi[j]) {
            snprintf(msg, msg_len,
                     "tendon q[%d] = %.17g mm is outside its length limits [%.17g, %.17g] mm "
                     "(|theta| > theta_max = %.17g rad)",
                     j, q[j], m->lo[j], m->hi[j], m->par.theta_max);
            return 1;
        }
    }
    for (int k = 0; k < TDCR_NSEG; k++) {
        if (psi[2 * k] > m->par.theta_max) {
            snprintf(msg, msg_len, "segment %d bends by theta = %.17g rad > theta_max = %.17g rad",
                     k, psi[2 * k], m->par.theta_max);
            return 1;
        }
    }
    return 0;
}

/*
 * Check the parameters, compute the solve matrices and the tendon limits,
 * and set the state to the tendon map of psi_s (its outputs included).
 * TDCR_OK, or TDCR_ERROR with a one-line reason in msg: bad parameters,
 * non-finite outputs, or psi_s past the bending limit (as the Python runs).
 */
static int tdcr_prepare(TdcrModel *m, char *msg, size_t msg_len) {
    if (prepare_geometry(m, msg, msg_len) != 0) return TDCR_ERROR;
    const TdcrParams *par = &m->par;
    double cum = 0.0;
    for (int k = 0; k < TDCR_NSEG; k++) {
        cum += par->S[k];
        double reach = (double)(k + 1) * par->d * par->theta_max; /* as robot.py */
        for (int j = 0; j < TDCR_M; j++) {
            m->lo[TDCR_M * k + j] = cum - reach;
            m->hi[TDCR_M * k + j] = cum + reach;
        }
    }
    double q[TDCR_NQ], psi[TDCR_NPSI], p[3];
    tdcr_tendon_lengths(par, par->psi_s, q);
    for (int j = 0; j < TDCR_NQ; j++) {
        if (!isfinite(q[j]) || !isfinite(m->lo[j]) || !isfinite(m->hi[j])) {
            snprintf(msg, msg_len, "the start state is not finite (q[%d] = %g mm): lengths too large",
                     j, q[j]);
            return TDCR_ERROR;
        }
    }
    if (outputs_of(m, q, psi, p, msg, msg_len) != TDCR_OK) return TDCR_ERROR;
    static const char prefix[] = "psi_s is past the bending limit: ";
    if (msg_len < sizeof prefix) return TDCR_ERROR; /* no room for the reason */
    memcpy(msg, prefix, sizeof prefix);
    if (past_bending_limit(m, q, psi, msg + sizeof prefix - 1, msg_len - sizeof prefix + 1)) {
        return TDCR_ERROR;
    }
    msg[0] = '\0';
    memcpy(m->q, q, sizeof q);
    memcpy(m->psi, psi, sizeof psi);
    memcpy(m->p, p, sizeof p);
    m->past_limit = 0;
    return TDCR_OK;
}

/*
 * Make q the state: TDCR_ERROR (msg; nothing changed) if q or its outputs
 * are not finite; TDCR_WARNING (msg) when q goes past the bending limit
 * from within it (once per excursion: the run goes on); else TDCR_OK.
 */
static int tdcr_set_state(TdcrModel *m, const double q[TDCR_NQ], char *msg, size_t msg_len) {
    for (int j = 0; j < TDCR_NQ; j++) {
        if (!isfinite(q[j])) {
            snprintf(msg, msg_len, "non-finite state q[%d] = %g", j, q[j]);
            return TDCR_ERROR;
        }
    }
    double psi[TDCR_NPSI], p[3];
    if (outputs_of(m, q, psi, p, msg, msg_len) != TDCR_OK) return TDCR_ERROR;
    int was_past = m->past_limit;
    m->past_limit = past_bending_limit(m, q, psi, msg, msg_len);
    memcpy(m->q, q, sizeof m->q);
    memcpy(m->psi, psi, sizeof psi);
    memcpy(m->p, p, sizeof p);
    return (m->past_limit && !was_past) ? TDCR_WARNING : TDCR_OK;
}

/* One step of h s with q_dot held: q + h q_dot, exact for the integrator. */
static int tdcr_step(TdcrModel *m, double h, char *msg, size_t msg_len) {
    double q_new[TDCR_NQ];
    for (int i = 0; i < TDCR_NQ; i++) {
        q_new[i] = m->q[i] + h * m->q_dot[i];
        if (!isfinite(q_new[i])) {
            snprintf(msg, msg_len, "q[%d] would overflow (q_dot = %g mm/s, h = %g s)", i,
                     m->q_dot[i], h);
            return TDCR_ERROR;
        }
    }
    return tdcr_set_state(m, q_new, msg, msg_len);
}

static double *tdcr_real_ptr(TdcrModel *m, unsigned int vr) {
    if (vr < VR_P) return &m->q_dot[vr - VR_Q_DOT];
    if (vr < VR_PSI) return &m->p[vr - VR_P];
    if (vr < VR_Q) return &m->psi[vr - VR_PSI];
    if (vr < VR_DER_Q) return &m->q[vr - VR_Q];
    if (vr < VR_S) return &m->q_dot[vr - VR_DER_Q]; /* der(q) = q_dot */
    if (vr < VR_D) return &m->par.S[vr - VR_S];
    if (vr < VR_GAMMA) return &m->par.d;
    if (vr < VR_THETA_MAX) return &m->par.gamma[vr - VR_GAMMA];
    if (vr < VR_PSI_S) return &m->par.theta_max;
    if (vr < VR_COUNT) return &m->par.psi_s[vr - VR_PSI_S];
    return NULL;
}

static int tdcr_is_input(unsigned int vr) { return vr < VR_P; }

static int tdcr_is_parameter(unsigned int vr) { return vr >= VR_S && vr < VR_COUNT; }

static int tdcr_is_state(unsigned int vr) { return vr >= VR_Q && vr < VR_DER_Q; }
