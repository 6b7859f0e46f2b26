/*
 * The paths to an equilibrium of tdcr_sys/rod/continuation.py: the exact
 * unloaded start (unloaded_start, _arc_strains, _lcp_tensions), the cold
 * path from it (_cold), the warm start from the last solutions (predict,
 * _warm, refine) and the choice between them (solve, _on_edge).
 *
 * The one difference of method: _lcp_tensions hands SciPy's nnls the
 * Cholesky factor of the complementarity problem's matrix; here the same
 * strictly convex problem is solved by the Lawson-Hanson active set on its
 * normal equations (the matrix itself).  Its solution is unique, so both
 * give it to round-off.
 *
 * Included by rod.c (static functions), not a translation unit of its own.
 */
#ifndef TDCR_ROD_SOLVE_C
#define TDCR_ROD_SOLVE_C

#include "fp_exact.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rod_newton.c"

/* Solve H_PP s_P = g_P for the set P (n_p of them), s zero elsewhere; -1 if singular. */
static int rod_subsolve(const double *H, const double *g, int n, const int *set, int n_p,
                        double *s) {
    double A[TDCR_ROD_MAX_T * TDCR_ROD_MAX_T], b[TDCR_ROD_MAX_T], *row[TDCR_ROD_MAX_T + 1];
    int first[TDCR_ROD_MAX_T + 1], piv[TDCR_ROD_MAX_T + 1], start[TDCR_ROD_MAX_T + 1];
    int lstart[TDCR_ROD_MAX_T + 1], cols[TDCR_ROD_MAX_T * (TDCR_ROD_MAX_T + 1) / 2 + 1];
    int lcols[TDCR_ROD_MAX_T * (TDCR_ROD_MAX_T + 1) / 2 + 1];
    RodLu w = {row, first, piv, start, cols, lstart, lcols};
    for (int a = 0; a < n_p; a++) {
        for (int c = 0; c < n_p; c++) A[a * n_p + c] = H[set[a] * n + set[c]];
        b[a] = g[set[a]];
    }
    if (rod_lu_solve(A, n_p, b, &w) != 0) return -1;
    for (int i = 0; i < n; i++) s[i] = 0.0;
    for (int a = 0; a < n_p; a++) s[set[a]] = b[a];
    return 0;
}

/*
 * min t.H.t/2 - g.t over t >= 0 (H symmetric positive definite, n x n) by the
 * Lawson-Hanson active set, as nnls of H's Cholesky factor; -1 when it runs out of its
 * 50 n steps (nnls's RuntimeError).
 */
static int rod_nnls(const double *H, const double *g, int n, double *t) {
    int in_p[TDCR_ROD_MAX_T] = {0}, set[TDCR_ROD_MAX_T], n_p = 0, iteration = 0;
    double w[TDCR_ROD_MAX_T], s[TDCR_ROD_MAX_T];
    const int maxiter = 50 * n;
    for (int i = 0; i < n; i++) t[i] = 0.0;
    for (;;) {
        for (int i = 0; i < n; i++) {
            double hx = 0.0;
            for (int j = 0; j < n; j++) hx += H[i * n + j] * t[j];
            w[i] = in_p[i] ? 0.0 : g[i] - hx;
        }
        /* the next variable: largest dual, whose unconstrained value on the set is > 0 */
        int found = 0;
        while (!found) {
            int k = -1;
            double wmax = 0.0;
            for (int i = 0; i < n; i++) {
                if (!in_p[i] && w[i] > wmax) {
                    wmax = w[i];
                    k = i;
                }
            }
            if (k < 0) return 0;
            set[n_p] = k;
            if (rod_subsolve(H, g, n, set, n_p + 1, s) == 0 && s[k] > 0.0) {
                in_p[k] = 1;
                n_p++;
                found = 1;
            } else {
                w[k] = 0.0;
            }
        }
        for (;;) {
            if (++iteration >= maxiter) return -1;
            double alpha = 2.0;
            int leaving = -1;
            for (int a = 0; a < n_p; a++) {
                int i = set[a];
                if (s[i] <= 0.0) {
                    double step = -t[i] / (s[i] - t[i]);
                    if (alpha > step) {
                        alpha = step;
                        leaving = i;
                    }
                }
            }
            if (alpha == 2.0) break;
            for (int a = 0; a < n_p; a++) {
                int i = set[a];
                t[i] = t[i] + alpha * (s[i] - t[i]);
            }
            /* the variable that limited the step leaves exactly, and any that round-off
             * left at or below zero with it */
            int kept = 0;
            for (int a = 0; a < n_p; a++) {
                int i = set[a];
                if (i == leaving || t[i] <= 0.0) {
                    t[i] = 0.0;
                    in_p[i] = 0;
                } else {
                    set[kept++] = i;
                }
            }
            n_p = kept;
            if (rod_subsolve(H, g, n, set, n_p, s) != 0) return -1;
        }
        for (int i = 0; i < n; i++) t[i] = s[i];
    }
}

/* Tensions (N) of the tendon-only equilibrium with the free lengths of L (_lcp_tensions). */
static int rod_lcp_tensions(const RodSystem *s, const RodLoads *L, double *tau) {
    const int T = s->T;
    const RodTables *tab = &s->tab;
    double H[TDCR_ROD_MAX_T * TDCR_ROD_MAX_T], g[TDCR_ROD_MAX_T], cum[TDCR_ROD_MAX_SEG];
    double acc = 0.0, big = -INFINITY;
    for (int k = 0; k < s->n_seg; k++) {
        acc += s->segment_lengths[k];
        cum[k] = acc;
    }
    const double scale = s->tau_ref / s->len_ref;
    for (int i = 0; i < T; i++) {
        for (int j = 0; j < T; j++) {
            int both = s->tendon_segment[i] < s->tendon_segment[j] ? s->tendon_segment[i]
                                                                    : s->tendon_segment[j];
            const double *a = tab->holes[i], *b = tab->holes[j];
            double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            double per_pair = 1.0 / tab->kse[2] + dot / tab->kbt[0];
            double v = cum[both] * per_pair;
            if (i == j) v += L->act[i] / s->stiffness;
            H[i * T + j] = v * scale;
        }
        if (H[i * T + i] > big) big = H[i * T + i];
        g[i] = -(L->act[i] - s->lstraight[i]) / s->len_ref;
    }
    /* the ridge of _lcp_tensions (more than three holes per segment: semidefinite) */
    for (int i = 0; i < T; i++) H[i * T + i] += 1e-12 * big;
    if (rod_nnls(H, g, T, tau) != 0) return -1;
    for (int i = 0; i < T; i++) tau[i] = tau[i] * s->tau_ref;
    return 0;
}

/* Scaled unknowns of the equilibrium of L's actuation alone (unloaded_start). */
static int rod_unloaded_start(const RodSystem *s, const RodLoads *L, double *x) {
    const int T = s->T;
    double tau[TDCR_ROD_MAX_T];
    if (s->n_tau) {
        if (rod_lcp_tensions(s, L, tau) != 0) return -1;
    } else {
        memcpy(tau, L->act, sizeof(double) * T);
    }
    memset(x, 0, sizeof(double) * s->n_x);
    for (int j = 0; j < s->M; j++) {
        double sum = 0.0, m[3] = {0.0, 0.0, 0.0}, xi[6];
        for (int i = 0; i < T; i++) {
            double p = s->mask[j * T + i] * tau[i];
            const double *r = s->tab.holes[i];
            sum += p;
            m[0] += p * r[1];
            m[1] += p * -r[0];
        }
        xi[0] = xi[1] = 0.0;
        xi[2] = 1.0 - sum / s->tab.kse[2];
        for (int k = 0; k < 3; k++) xi[3 + k] = -m[k] / s->tab.kbt[k];
        xi[2] -= 1.0;
        for (int k = 0; k < 6; k++) x[6 * j + k] = xi[k] * s->kdiag6[k] / s->wscale[k];
    }
    for (int i = 0; i < s->n_tau; i++) x[s->i_tau + i] = tau[i] / s->tau_ref;
    return 0;
}

/* From the exact equilibrium of the actuation alone, continue to L (_cold). */
static int rod_cold(RodSystem *s, const RodLoads *L, double tol, int max_iter, double min_step,
                    int *total, RodState **out, RodFail *fail) {
    RodLoads base = *L;
    for (int k = 0; k < 3; k++) {
        base.force[k] = 0.0 * L->force[k];
        base.moment[k] = 0.0 * L->moment[k];
        base.gravity[k] = 0.0 * L->gravity[k];
    }
    double *x0 = malloc(sizeof(double) * s->n_x);
    if (x0 == NULL) return TDCR_ROD_NO_MEMORY;
    if (rod_unloaded_start(s, L, x0) != 0) {
        free(x0);
        fail->status = TDCR_ROD_NNLS_ITER;
        fail->iterations = *total;
        return TDCR_ROD_NNLS_ITER;
    }
    int it;
    RodState *start = rod_newton(s, x0, &base, tol, max_iter, NULL, 1, &it);
    free(x0);
    if (start == NULL) return TDCR_ROD_NO_MEMORY;
    *total += it;
    if (!start->converged) {
        fail->status = TDCR_ROD_NO_START;
        fail->residual = start->residual;
        fail->iterations = *total;
        fail->fraction = 0.0;
        rod_state_free(start);
        return TDCR_ROD_NO_START;
    }
    int rc = rod_continuation(s, start, L, tol, max_iter, min_step, out, total, fail);
    if (rc == TDCR_ROD_STALLED) fail->iterations = *total;
    rod_state_free(start);
    return rc;
}

/* Whether a tendon of st is both unloaded and exactly at its length (_on_edge). */
static int rod_on_edge(const RodSystem *s, const RodState *st, double tol) {
    for (int i = 0; i < s->n_tau; i++) {
        double a = st->x[s->i_tau + i];
        double b = rod_gap(s, st->ev, st->x, &st->loads, i) / s->len_ref;
        if (fabs(a) <= tol && fabs(b) <= tol) return 1;
    }
    return 0;
}

/* Largest difference of two loads in the residual's scaled units (_load_distance). */
static double rod_load_distance(const RodSystem *s, const RodLoads *a, const RodLoads *b) {
    double big = 0.0, v[9 + TDCR_ROD_MAX_T];
    int n = 0;
    for (int k = 0; k < 3; k++) v[n++] = (a->force[k] - b->force[k]) / s->f_ref;
    for (int k = 0; k < 3; k++) v[n++] = (a->moment[k] - b->moment[k]) / s->m_ref;
    for (int k = 0; k < 3; k++) v[n++] = (a->gravity[k] - b->gravity[k]) / ROD_G_REF;
    double ref = s->n_tau ? s->len_ref : s->tau_ref;
    for (int i = 0; i < s->T; i++) v[n++] = (a->act[i] - b->act[i]) / ref;
    for (int i = 0; i < n; i++) {
        if (isnan(v[i])) return NAN;
        if (fabs(v[i]) > big) big = fabs(v[i]);
    }
    return big;
}

static const double ROD_EXTRAPOLATIONS[3][3] = {{1.0}, {-1.0, 2.0}, {1.0, -3.0, 3.0}};

/* The history extrapolated to the point nearest L: unknowns x_c, loads *loads_c (predict). */
static void rod_predict(const RodSystem *s, RodState *const *hist, int n_hist, const RodLoads *L,
                        double *x_c, RodLoads *loads_c) {
    RodLoads cand[3];
    double dist[3], nearest = INFINITY;
    for (int o = 0; o < n_hist; o++) {
        const int n_c = o + 1;
        RodLoads *c = &cand[o];
        memset(c, 0, sizeof *c);
        for (int q = 0; q < n_c; q++) {
            const double co = ROD_EXTRAPOLATIONS[o][q];
            const RodLoads *u = &hist[n_hist - n_c + q]->loads;
            for (int i = 0; i < s->T; i++) c->act[i] += co * u->act[i];
            for (int k = 0; k < 3; k++) {
                c->force[k] += co * u->force[k];
                c->moment[k] += co * u->moment[k];
                c->gravity[k] += co * u->gravity[k];
            }
        }
        dist[o] = rod_load_distance(s, c, L);
        if (o == 0 || dist[o] < nearest) nearest = dist[o];
    }
    int best = 0;
    for (int o = 0; o < n_hist; o++) {
        if (dist[o] <= nearest + ROD_TIE) best = o;
    }
    const int n_c = best + 1;
    memset(x_c, 0, sizeof(double) * s->n_x);
    for (int q = 0; q < n_c; q++) {
        const RodState *u = hist[n_hist - n_c + q];
        const double *xq = u->has_refined ? u->x_refined : u->x;
        const double co = ROD_EXTRAPOLATIONS[best][q];
        for (int i = 0; i < s->n_x; i++) x_c[i] += co * xq[i];
    }
    *loads_c = cand[best];
}

/* Whether two loads integrate alike: same gravity and given tensions (_same_integration). */
static int rod_same_integration(const RodSystem *s, const RodLoads *a, const RodLoads *b) {
    for (int k = 0; k < 3; k++) {
        if (a->gravity[k] != b->gravity[k]) return 0;
    }
    if (s->n_tau) return 1;
    for (int i = 0; i < s->T; i++) {
        if (a->act[i] != b->act[i]) return 0;
    }
    return 1;
}

/* One chord step from a solved state, without integrating (refine). */
static void rod_refine(RodSystem *s, RodState *st) {
    const int nx = s->n_x;
    double *r = s->vec;
    rod_residual(s, st->ev, &st->loads, r);
    if (rod_newton_solve(s, st->jac, st->ev, &st->loads, r) != 0) {
        memcpy(st->x_refined, st->x, sizeof(double) * nx);
    } else {
        for (int i = 0; i < nx; i++) st->x_refined[i] = st->x[i] - r[i];
    }
    st->has_refined = 1;
}

/* Newton (chord) steps from the history's prediction (_warm): a new state, its steps. */
static RodState *rod_warm(RodSystem *s, const RodLoads *L, double tol, int max_iter,
                          RodState *const *hist, int n_hist, int *iters) {
    const int nx = s->n_x;
    RodState *last = hist[n_hist - 1], *st;
    RodLoads loads_c;
    double *x_c = malloc(sizeof(double) * 3 * (size_t)nx), *r1 = x_c + nx, *r2 = r1 + nx;
    if (x_c == NULL) return NULL;
    rod_predict(s, hist, n_hist, L, x_c, &loads_c);
    if (!rod_same_integration(s, &last->loads, L)) {
        rod_gravity_predictor(s, x_c, last->ev, L->gravity, x_c);
        st = rod_newton(s, x_c, L, tol, max_iter, last->jac, 0, iters);
        free(x_c);
        if (st != NULL && st->converged &&
            !rod_on_branch(s, st->ev->tip, st->start_tip, last->ev->tip)) {
            st->converged = 0;
        }
        return st;
    }
    /* the integration at the last solution serves any tip load and commanded lengths:
     * one linearised step corrects the prediction for the loads' departure */
    rod_residual(s, last->ev, L, r1);
    rod_residual(s, last->ev, &loads_c, r2);
    for (int i = 0; i < nx; i++) r1[i] = -(r1[i] - r2[i]);
    if (rod_newton_solve(s, last->jac, last->ev, L, r1) != 0) memset(r1, 0, sizeof(double) * nx);
    for (int i = 0; i < nx; i++) x_c[i] = x_c[i] + r1[i];
    st = rod_newton(s, x_c, L, tol, max_iter, last->jac, 0, iters);
    free(x_c);
    if (st == NULL) return NULL;
    if (st->converged && !rod_on_branch(s, st->ev->tip, st->start_tip, last->ev->tip)) {
        st->converged = 0; /* it left the branch: continue from the last solution */
    }
    if (st->converged) rod_refine(s, st);
    *iters += 1;
    return st;
}

/* The equilibrium of L from the history or the unloaded robot (solve). */
static int rod_solve_path(RodSystem *s, const RodLoads *L, double tol, int max_iter,
                          double min_step, RodState *const *hist, int n_hist, RodState **out,
                          int *total, RodFail *fail) {
    *total = 0;
    if (n_hist && rod_on_edge(s, hist[n_hist - 1], tol)) n_hist = 0;
    if (n_hist) {
        int it;
        RodState *st = rod_warm(s, L, tol, max_iter, hist, n_hist, &it);
        if (st == NULL) return TDCR_ROD_NO_MEMORY;
        *total = it;
        if (st->converged) {
            *out = st;
            return TDCR_ROD_OK;
        }
        rod_state_free(st);
        double floor = min_step > ROD_WARM_MIN_STEP ? min_step : ROD_WARM_MIN_STEP;
        int rc = rod_continuation(s, hist[n_hist - 1], L, tol, max_iter, floor, out, total, fail);
        if (rc != TDCR_ROD_STALLED) return rc;
    }
    return rod_cold(s, L, tol, max_iter, min_step, total, out, fail);
}

#endif /* TDCR_ROD_SOLVE_C */
