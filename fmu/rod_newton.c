/*
 * Solving the shooting system as tdcr_sys/rod/continuation.py does: damped
 * Newton with the forward-difference Jacobian, fresh at every point or
 * reused (chord steps) and refreshed when a step does not shrink the
 * residual enough; load continuation in steps that halve on failure and
 * double on success, kept on the branch of the start; the exact unloaded
 * start (arcs of constant strain, the tensions of given displacements by
 * the linear complementarity problem); the warm start from the last
 * solutions (extrapolation, one linearised correction, refinement).  The
 * constants and every decision are continuation.py's.
 *
 * Included by rod.c (static functions), not a translation unit of its own.
 */
#ifndef TDCR_ROD_NEWTON_C
#define TDCR_ROD_NEWTON_C

#include "fp_exact.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rod_shooting.c"

#define ROD_ARMIJO 1e-4
#define ROD_BACKTRACKS 8
#define ROD_SLOW 0.25      /* a chord step leaving more of the residual refreshes */
#define ROD_BRANCH 2.5     /* on_branch: lengths of the predicted tip motion ... */
#define ROD_BRANCH_ABS 0.01 /* ... or this fraction of the robot's length */
#define ROD_MAX_TIP_STEP 0.05
#define ROD_STEP_ITER 12   /* Newton steps a load step may take */
#define ROD_WARM_MIN_STEP 0.015625 /* 2^-6 */
#define ROD_TIE 1e-9       /* load distances closer than this are equal (predict) */
#define ROD_HISTORY 3

/* A point of the shooting system with what was computed there (continuation.State). */
typedef struct {
    double *x;
    RodEval *ev;
    int has_ev;           /* 0: the start could not be evaluated */
    RodLoads loads;
    RodJac *jac;          /* a reference (may be NULL) */
    double residual;
    int converged;
    double *x_refined;
    int has_refined;
    double start_tip[3], first_tip[3]; /* tips at Newton's start and after its first step */
} RodState;

/* Why a solve failed: ConvergenceError's fields. */
typedef struct {
    int status;
    double residual, trial_residual, fraction;
    int iterations;
} RodFail;

static void rod_state_free(RodState *st) {
    if (st == NULL) return;
    rod_jac_release(st->jac);
    free(st->ev);
    free(st);
}

static RodState *rod_state_new(const RodSystem *s) {
    RodState *st = calloc(1, sizeof(RodState) + sizeof(double) * 2 * (size_t)s->n_x);
    if (st == NULL) return NULL;
    st->x = (double *)(st + 1);
    st->x_refined = st->x + s->n_x;
    st->ev = rod_eval_new(s);
    if (st->ev == NULL) {
        free(st);
        return NULL;
    }
    return st;
}

static double rod_norm(const double *r, int n) {
    double big = 0.0;
    for (int i = 0; i < n; i++) {
        if (!isfinite(r[i])) return INFINITY;
        if (fabs(r[i]) > big) big = fabs(r[i]);
    }
    return big;
}

static double rod_merit(const double *r, int n) {
    double s = 0.0;
    for (int i = 0; i < n; i++) s += r[i] * r[i];
    return s;
}

static double norm3(const double a[3], const double b[3]) {
    double d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2];
    return sqrt(d0 * d0 + d1 * d1 + d2 * d2);
}

/* Whether a solve from start_tip via pred_tip to end_tip kept its branch (on_branch). */
static int rod_on_branch(const RodSystem *s, const double *end, const double *pred,
                         const double *start) {
    double length = s->total_length;
    double miss = norm3(end, pred);
    double a = ROD_BRANCH * norm3(pred, start), b = ROD_BRANCH_ABS * length;
    double allowed = b > a ? b : a;
    double moved = norm3(end, start);
    return miss <= allowed && moved <= ROD_MAX_TIP_STEP * length;
}

/* out = x with its gravity unknowns R_j^T g of the shape of ev (gravity_predictor). */
static void rod_gravity_predictor(const RodSystem *s, const double *x, const RodEval *ev,
                                  const double g[3], double *out) {
    if (out != x) memcpy(out, x, sizeof(double) * s->n_x);
    if (!s->gravity) return;
    double rot[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
    for (int j = 1; j < s->M; j++) {
        mat3_mul(rot, ev->rot + 9 * (j - 1), rot);
        for (int k = 0; k < 3; k++) {
            double v = rot[k] * g[0] + rot[3 + k] * g[1] + rot[6 + k] * g[2];
            out[s->i_grav + 3 * (j - 1) + k] = v / ROD_G_REF;
        }
    }
}

/* Newton work space: swapped between the current point and the trial. */
typedef struct {
    RodEval *ev, *ev_t;
    double *r, *r_t, *dx, *xt;
} RodWork;

/* One full evaluation at x into w->ev with a new Jacobian (NULL: singular or no memory). */
static RodJac *rod_full(RodSystem *s, const double *x, const RodLoads *L, RodEval *ev) {
    RodJac *jac = rod_jac_new(s);
    if (jac != NULL && rod_evaluate(s, x, L, ev, jac) != 0) {
        rod_jac_release(jac);
        return NULL;
    }
    return jac;
}

/* The Newton step solve(newton_matrix, -r) into dx; 0 if solved and finite. */
static int rod_step(RodSystem *s, const RodJac *jac, const RodEval *ev, const RodLoads *L,
                    const double *r, double *dx) {
    for (int i = 0; i < s->n_x; i++) dx[i] = -r[i];
    if (rod_newton_solve(s, jac, ev, L, dx) != 0) return -1;
    for (int i = 0; i < s->n_x; i++) {
        if (!isfinite(dx[i])) return -1;
    }
    return 0;
}

/*
 * Damped Newton from x0 under L (continuation.newton, without a given evaluation):
 * a new state (NULL: no memory) and its steps in *iters.  jac_in is borrowed.
 */
static RodState *rod_newton(RodSystem *s, const double *x0, const RodLoads *L, double tol,
                            int max_iter, RodJac *jac_in, int fresh, int *iters) {
    const int nx = s->n_x;
    RodState *st = rod_state_new(s);
    RodWork w = {0};
    w.ev_t = rod_eval_new(s);
    double *buf = malloc(sizeof(double) * 4 * (size_t)nx);
    *iters = 0;
    if (st == NULL || w.ev_t == NULL || buf == NULL) {
        rod_state_free(st);
        free(w.ev_t);
        free(buf);
        return NULL;
    }
    w.ev = st->ev;
    w.r = buf;
    w.r_t = buf + nx;
    w.dx = buf + 2 * nx;
    w.xt = buf + 3 * nx;
    double *x = st->x;
    memcpy(x, x0, sizeof(double) * nx);
    st->loads = *L;
    int need_jac = fresh || jac_in == NULL;
    RodJac *jac = rod_jac_retain(jac_in), *jac_t = NULL;
    int bad;
    if (need_jac) {
        RodJac *fresh_jac = rod_full(s, x, L, w.ev);
        bad = fresh_jac == NULL;
        if (!bad) {
            rod_jac_release(jac);
            jac = fresh_jac;
        }
    } else {
        bad = rod_evaluate(s, x, L, w.ev, NULL) != 0;
    }
    if (bad) {
        st->jac = jac;
        st->residual = INFINITY;
        free(w.ev_t);
        free(buf);
        return st;
    }
    rod_residual(s, w.ev, L, w.r);
    double norm = rod_norm(w.r, nx), norm_t = INFINITY;
    int current = need_jac, it = 0;
    st->has_ev = 1;
    memcpy(st->start_tip, w.ev->tip, sizeof st->start_tip);
    memcpy(st->first_tip, w.ev->tip, sizeof st->first_tip);
    while (norm > tol && it < max_iter && isfinite(norm)) {
        int accepted = 0;
        double alpha = 1.0;
        if (rod_step(s, jac, w.ev, L, w.r, w.dx) == 0) {
            double merit = rod_merit(w.r, nx);
            for (int b = 0; b < ROD_BACKTRACKS; b++) {
                for (int i = 0; i < nx; i++) w.xt[i] = x[i] + alpha * w.dx[i];
                if (fresh) {
                    if (jac_t == NULL) jac_t = rod_jac_new(s);
                    bad = jac_t == NULL || rod_evaluate(s, w.xt, L, w.ev_t, jac_t) != 0;
                } else {
                    bad = rod_evaluate(s, w.xt, L, w.ev_t, NULL) != 0;
                }
                norm_t = INFINITY;
                if (!bad) {
                    rod_residual(s, w.ev_t, L, w.r_t);
                    norm_t = rod_norm(w.r_t, nx);
                }
                if (isfinite(norm_t) &&
                    rod_merit(w.r_t, nx) <= (1.0 - 2.0 * ROD_ARMIJO * alpha) * merit) {
                    accepted = 1;
                    break;
                }
                alpha *= 0.5;
            }
        }
        if (!accepted) {
            if (current) break;
            /* (shooting.py would fail on a singular full evaluation here: we stop) */
            RodJac *full = rod_full(s, x, L, w.ev);
            if (full == NULL) break;
            rod_jac_release(jac);
            jac = full;
            current = 1;
            rod_residual(s, w.ev, L, w.r);
            norm = rod_norm(w.r, nx);
            continue;
        }
        it++;
        int slow = norm_t > ROD_SLOW * norm || alpha < 1.0;
        memcpy(x, w.xt, sizeof(double) * nx);
        RodEval *te = w.ev;
        w.ev = w.ev_t;
        w.ev_t = te;
        double *tr = w.r;
        w.r = w.r_t;
        w.r_t = tr;
        norm = norm_t;
        if (it == 1) memcpy(st->first_tip, w.ev->tip, sizeof st->first_tip);
        if (fresh) {
            rod_jac_release(jac);
            jac = jac_t;
            jac_t = NULL;
            current = 1;
        } else if (slow && norm > tol) {
            RodJac *full = rod_full(s, x, L, w.ev);
            if (full == NULL) break;
            rod_jac_release(jac);
            jac = full;
            current = 1;
            rod_residual(s, w.ev, L, w.r);
            norm = rod_norm(w.r, nx);
        } else {
            current = 0;
        }
    }
    rod_jac_release(jac_t);
    if (w.ev != st->ev) {
        /* the state keeps its own buffer: the current evaluation goes there */
        rod_eval_copy(s, st->ev, w.ev);
        w.ev_t = w.ev;
    }
    free(w.ev_t);
    free(buf);
    st->jac = jac;
    st->residual = norm;
    st->converged = norm <= tol;
    *iters = it;
    return st;
}

static void rod_blend(const RodLoads *a, const RodLoads *b, double lam, int T, RodLoads *out) {
    for (int i = 0; i < T; i++) out->act[i] = a->act[i] + lam * (b->act[i] - a->act[i]);
    for (int k = 0; k < 3; k++) {
        out->force[k] = a->force[k] + lam * (b->force[k] - a->force[k]);
        out->moment[k] = a->moment[k] + lam * (b->moment[k] - a->moment[k]);
        out->gravity[k] = a->gravity[k] + lam * (b->gravity[k] - a->gravity[k]);
    }
}

/*
 * Move the loads from start->loads to target in adaptive steps (continuation.continuation):
 * 0 with the converged state in *out (new) and the steps added to *total, else a
 * TDCR_ROD_* status with fail filled (ConvergenceError's fields).
 */
static int rod_continuation(RodSystem *s, RodState *start, const RodLoads *target, double tol,
                            int max_iter, double min_step, RodState **out, int *total,
                            RodFail *fail) {
    const int nx = s->n_x;
    double lam = 0.0, step = 1.0, lam_before = 0.0;
    int have_before = 0, count = 0;
    RodState *state = start;
    double *xb = malloc(sizeof(double) * 2 * (size_t)nx), *x0 = xb + nx;
    if (xb == NULL) return TDCR_ROD_NO_MEMORY;
    while (lam < 1.0) {
        double nxt = lam + step < 1.0 ? lam + step : 1.0;
        RodLoads loads;
        rod_blend(&start->loads, target, nxt, s->T, &loads);
        if (!have_before) {
            rod_gravity_predictor(s, state->x, state->ev, loads.gravity, x0);
        } else {
            double f = (nxt - lam) / (lam - lam_before);
            for (int i = 0; i < nx; i++) x0[i] = state->x[i] + f * (state->x[i] - xb[i]);
        }
        RodState *trial = NULL;
        int accept = 0;
        double trial_residual = INFINITY;
        for (int fresh = 0; fresh < 2; fresh++) {
            int it;
            rod_state_free(trial);
            int iters = max_iter < ROD_STEP_ITER ? max_iter : ROD_STEP_ITER;
            trial = rod_newton(s, x0, &loads, tol, iters, state->jac, fresh, &it);
            if (trial == NULL) {
                free(xb);
                if (state != start) rod_state_free(state);
                return TDCR_ROD_NO_MEMORY;
            }
            count += it;
            trial_residual = trial->residual;
            const double *pred = have_before ? trial->start_tip : trial->first_tip;
            accept = trial->converged &&
                     rod_on_branch(s, trial->ev->tip, pred, state->ev->tip);
            if (accept) break;
        }
        if (accept) {
            memcpy(xb, state->x, sizeof(double) * nx);
            lam_before = lam;
            have_before = 1;
            lam = nxt;
            if (state != start) rod_state_free(state);
            state = trial;
            step = 2.0 * step < 1.0 ? 2.0 * step : 1.0;
            continue;
        }
        rod_state_free(trial);
        step *= 0.5;
        if (step < min_step) {
            fail->status = TDCR_ROD_STALLED;
            fail->trial_residual = trial_residual;
            fail->residual = lam > 0 ? state->residual : trial_residual;
            fail->iterations = count;
            fail->fraction = lam;
            if (state != start) rod_state_free(state);
            free(xb);
            *total += count;
            return TDCR_ROD_STALLED;
        }
    }
    free(xb);
    *out = state;
    *total += count;
    return TDCR_ROD_OK;
}

#endif /* TDCR_ROD_NEWTON_C */
