/*
 * The multiple-shooting system of tdcr_sys/rod/shooting.py: its layout of
 * unknowns and intervals, the evaluation of every interval at a point
 * (and, for the forward-difference Jacobian, at its perturbations: the
 * intervals a column does not touch are reused, as there), the residual,
 * the Jacobian pieces and the Newton matrix, with shooting.py's scaling
 * (forces by EI/L^2, moments by EI/L, tensions by EI/(L d), gravity by
 * 9.81 m/s^2, lengths by d).  The continuous tendon model.
 *
 * Included by rod.c (static functions), not a translation unit of its own.
 */
#ifndef TDCR_ROD_SHOOTING_C
#define TDCR_ROD_SHOOTING_C

#include "fp_exact.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rod.h"
#include "rod_lu.c"
#include "rod_ode.c"

#define ROD_G_REF 9.81   /* m/s^2, scale of the gravity unknowns */
#define ROD_FD_STEP 1e-7 /* forward-difference step, relative to max(1, |x|) */
#define ROD_FD_STRAIN 1e-8 /* ... but at least this strain for the force unknowns */

/* The actuation (tensions, N, or free lengths, mm: by the mode) and external loads. */
typedef struct {
    double act[TDCR_ROD_MAX_T];
    double force[3], moment[3], gravity[3];
} RodLoads;

/*
 * The Newton matrix [[A11, A12], [A21, A22]] split after its first n1 = n_x - n_tau
 * rows and columns: A11 (the continuity and tip rows against the strain and gravity
 * unknowns) depends on the Jacobian pieces and the tip load only, A21 and A22 (the
 * tension rows) also on the point.  A11's factorization and X = A11^-1 A12 are kept
 * while the Jacobian and the tip load stay (a warm-started loop: tens of steps).
 */
typedef struct {
    int valid;
    long jac_id;
    double force[3], moment[3];
    double *a11;   /* n1 x n1, its LU (in lu's row order) */
    RodLu lu;
    double *x12;   /* n_tau x n1: column t of X, A11^-1 A12 e_t, as row t */
    double *row2;  /* n_tau x n_x: the tension rows of the point */
    double *s22;   /* n_tau x n_tau: the Schur complement A22 - A21 X */
    double *b0;    /* n_x: the right-hand side, for the full solve if the split fails */
    RodLu lu22;
} RodSchur;

/* The threads an evaluation's intervals are integrated on (rod_pool.c). */
typedef struct RodPool RodPool;

/* The equations of one mode with or without gravity unknowns (shooting.System). */
typedef struct {
    int mode, gravity, T, M, steps;
    int n_grav, n_tau, i_grav, i_tau, n_x, n_cont;
    int rucker_webster;
    RodTables tab;
    double kdiag6[6], wscale[6];
    double f_ref, m_ref, tau_ref, len_ref, stiffness, total_length;
    double lstraight[TDCR_ROD_MAX_T];
    int tendon_segment[TDCR_ROD_MAX_T];
    int last[TDCR_ROD_MAX_T]; /* the last interval a tendon runs through */
    double segment_lengths[TDCR_ROD_MAX_SEG];
    int n_seg;
    /* per interval */
    double *h, *mu, *mask, *ending; /* M, M, M x T, M x T */
    unsigned char *w_boundary;      /* M - 1: rod plus tendons continuous there */
    double *fd_floor;               /* n_x */
    /* work space of an evaluation */
    RodRow *base, *col;             /* M each */
    double *pref, *lsum;            /* prefix rotation products (M x 9), path sums (M x T) */
    double *xc, *fd;                /* n_x */
    double *mat, *vec, *ctmp;       /* n_x x n_x, n_x, n_x */
    RodLu lu;                       /* the Newton solves' work space */
    RodSchur schur;                 /* the Newton matrix's factored block (rod_newton_solve) */
    long jac_ids;                   /* evaluations that wrote a Jacobian so far */
    RodPool *pool;                  /* the solver's threads (NULL: one), borrowed */
} RodSystem;

/* One evaluated point: what a residual, a Newton matrix and the pose need (Evaluation). */
typedef struct {
    double *x, *cont, *lengths; /* n_x, n_cont, T */
    double *rot, *pos;          /* each interval's end pose in its start frame: M x 9, M x 3 */
    double w_tip[6], rot_tip[9], tip[3];
} RodEval;

/* The Jacobian pieces of System.jacobian, shared by the states that use them. */
typedef struct {
    int refs;
    long id;                                  /* which evaluation wrote it (RodSchur's key) */
    double *cont, *w_tip, *rot_tip, *lengths; /* n_cont x n_x, 6 x n_x, n_x x 9, T x n_x */
} RodJac;

static double np_maximum(double a, double b) {
    if (isnan(a) || isnan(b)) return NAN;
    return a > b ? a : b;
}

static void rod_system_free(RodSystem *s) {
    if (s == NULL) return;
    free(s->h);
    free(s->mu);
    free(s->mask);
    free(s->ending);
    free(s->w_boundary);
    free(s->fd_floor);
    free(s->base);
    free(s->col);
    free(s->pref);
    free(s->lsum);
    free(s->xc);
    free(s->fd);
    free(s->mat);
    free(s->vec);
    free(s->ctmp);
    rod_lu_free(&s->lu);
    free(s->schur.a11);
    rod_lu_free(&s->schur.lu);
    free(s->schur.x12);
    free(s->schur.row2);
    free(s->schur.s22);
    free(s->schur.b0);
    rod_lu_free(&s->schur.lu22);
    free(s);
}

static int rod_schur_new(RodSchur *c, int nx, int nt) {
    const int n1 = nx - nt;
    c->valid = 0;
    c->a11 = malloc(sizeof(double) * (size_t)n1 * n1 + 1);
    c->x12 = malloc(sizeof(double) * (size_t)nt * n1 + 1);
    c->row2 = malloc(sizeof(double) * (size_t)nt * nx + 1);
    c->s22 = malloc(sizeof(double) * (size_t)nt * nt + 1);
    c->b0 = malloc(sizeof(double) * (size_t)nx);
    if (!c->a11 || !c->x12 || !c->row2 || !c->s22 || !c->b0) return -1;
    if (rod_lu_new(&c->lu, n1) != 0 || rod_lu_new(&c->lu22, nt) != 0) return -1;
    return 0;
}

static RodSystem *rod_system_new(const TdcrRodModel *m, int mode, int gravity) {
    RodSystem *s = calloc(1, sizeof *s);
    if (s == NULL) return NULL;
    const int per = m->intervals, n = m->n_segments, T = m->n_tendons;
    const int M = n * per;
    s->mode = mode;
    s->gravity = gravity;
    s->T = T;
    s->M = M;
    s->n_seg = n;
    s->steps = m->steps;
    s->rucker_webster = m->joints == TDCR_ROD_RUCKER_WEBSTER;
    rod_tables(&s->tab, m);
    for (int k = 0; k < 6; k++) s->kdiag6[k] = s->tab.kdiag[k];
    double total = 0.0, cum[TDCR_ROD_MAX_SEG];
    for (int k = 0; k < n; k++) {
        s->segment_lengths[k] = m->segment_lengths[k];
        total += m->segment_lengths[k];
        cum[k] = total;
    }
    s->total_length = total;
    double ei = m->kbt[0];
    s->f_ref = ei / pow(total, 2.0);
    s->m_ref = ei / total;
    s->tau_ref = s->m_ref / m->d;
    s->len_ref = m->d;
    s->stiffness = m->tendon_stiffness;
    for (int k = 0; k < 6; k++) s->wscale[k] = k < 3 ? s->f_ref : s->m_ref;
    s->n_grav = gravity ? 3 * (M - 1) : 0;
    s->n_tau = mode == TDCR_ROD_DISPLACEMENT ? T : 0;
    s->i_grav = 6 * M;
    s->i_tau = 6 * M + s->n_grav;
    s->n_x = s->i_tau + s->n_tau;
    s->n_cont = 6 * (M - 1) + s->n_grav;
    const int nx = s->n_x;
    s->h = malloc(sizeof(double) * M);
    s->mu = malloc(sizeof(double) * M);
    s->mask = calloc((size_t)M * T, sizeof(double));
    s->ending = calloc((size_t)M * T, sizeof(double));
    s->w_boundary = calloc(M, 1);
    s->fd_floor = calloc(nx, sizeof(double));
    s->base = malloc(sizeof(RodRow) * M);
    s->col = malloc(sizeof(RodRow) * M);
    s->pref = malloc(sizeof(double) * 9 * M);
    s->lsum = malloc(sizeof(double) * (size_t)M * T);
    s->xc = malloc(sizeof(double) * nx);
    s->fd = malloc(sizeof(double) * nx);
    s->mat = malloc(sizeof(double) * (size_t)nx * nx);
    s->vec = malloc(sizeof(double) * nx);
    s->ctmp = malloc(sizeof(double) * nx);
    if (!s->h || !s->mu || !s->mask || !s->ending || !s->w_boundary || !s->fd_floor ||
        !s->base || !s->col || !s->pref || !s->lsum || !s->xc || !s->fd || !s->mat || !s->vec ||
        !s->ctmp || rod_lu_new(&s->lu, nx) != 0 || rod_schur_new(&s->schur, nx, s->n_tau) != 0) {
        rod_system_free(s);
        return NULL;
    }
    for (int j = 0; j < M; j++) {
        int seg = j / per;
        s->h[j] = m->segment_lengths[seg] / (double)(per * m->steps);
        s->mu[j] = m->mu[seg];
        int seg_end = j == M - 1 || (j + 1) / per != seg;
        if (j < M - 1) s->w_boundary[j] = (unsigned char)seg_end;
        for (int i = 0; i < T; i++) {
            s->mask[j * T + i] = m->tendon_segment[i] >= seg ? 1.0 : 0.0;
            s->ending[j * T + i] = (m->tendon_segment[i] == seg && seg_end) ? 1.0 : 0.0;
        }
    }
    for (int i = 0; i < T; i++) {
        s->tendon_segment[i] = m->tendon_segment[i];
        s->lstraight[i] = cum[m->tendon_segment[i]];
        s->last[i] = (m->tendon_segment[i] + 1) * per - 1;
    }
    for (int j = 0; j < M; j++) {
        for (int k = 0; k < 3; k++) {
            s->fd_floor[6 * j + k] = ROD_FD_STRAIN * s->tab.kse[k] / s->f_ref;
        }
    }
    return s;
}

static RodEval *rod_eval_new(const RodSystem *s) {
    size_t nd = (size_t)s->n_x + s->n_cont + s->T + 12 * (size_t)s->M;
    RodEval *ev = malloc(sizeof(RodEval) + sizeof(double) * nd);
    if (ev == NULL) return NULL;
    double *p = (double *)(ev + 1);
    ev->x = p;
    ev->cont = p + s->n_x;
    ev->lengths = ev->cont + s->n_cont;
    ev->rot = ev->lengths + s->T;
    ev->pos = ev->rot + 9 * s->M;
    return ev;
}

static void rod_eval_copy(const RodSystem *s, RodEval *dst, const RodEval *src) {
    size_t nd = (size_t)s->n_x + s->n_cont + s->T + 12 * (size_t)s->M;
    memcpy(dst->x, src->x, sizeof(double) * nd);
    memcpy(dst->w_tip, src->w_tip, sizeof src->w_tip);
    memcpy(dst->rot_tip, src->rot_tip, sizeof src->rot_tip);
    memcpy(dst->tip, src->tip, sizeof src->tip);
}

static RodJac *rod_jac_new(const RodSystem *s) {
    size_t nx = s->n_x, nd = (s->n_cont + 6 + 9 + (size_t)s->T) * nx;
    RodJac *j = malloc(sizeof(RodJac) + sizeof(double) * nd);
    if (j == NULL) return NULL;
    j->refs = 1;
    j->id = 0;
    j->cont = (double *)(j + 1);
    j->w_tip = j->cont + s->n_cont * nx;
    j->rot_tip = j->w_tip + 6 * nx;
    j->lengths = j->rot_tip + 9 * nx;
    return j;
}

static RodJac *rod_jac_retain(RodJac *j) {
    if (j != NULL) j->refs++;
    return j;
}

static void rod_jac_release(RodJac *j) {
    if (j != NULL && --j->refs == 0) free(j);
}

/* Tension of tendon i at x: unknown (displacement mode) or given. */
static double rod_tension(const RodSystem *s, const double *x, const RodLoads *L, int i) {
    return s->n_tau ? x[s->i_tau + i] * s->tau_ref : L->act[i];
}

/* Start state of interval j at x, integrated, with its wrenches (evaluate, _wrenches). */
static int rod_row(const RodSystem *s, const double *x, const RodLoads *L, int j, RodRow *row) {
    const int T = s->T;
    const double *mask = s->mask + (size_t)j * T;
    double tau[TDCR_ROD_MAX_T];
    memset(row->y0, 0, sizeof(double) * (9 + T));
    for (int k = 0; k < 6; k++) row->y0[k] = x[6 * j + k] * s->wscale[k] / s->kdiag6[k];
    row->y0[2] += 1.0;
    for (int k = 0; k < 3; k++) {
        if (j == 0) {
            row->y0[6 + k] = L->gravity[k];
        } else if (s->gravity) {
            row->y0[6 + k] = x[s->i_grav + 3 * (j - 1) + k] * ROD_G_REF;
        }
    }
    for (int i = 0; i < T; i++) tau[i] = rod_tension(s, x, L, i) * mask[i];
    if (rod_integrate(&s->tab, row, tau, s->mu[j], mask, s->h[j], s->steps)) return -1;
    if (!s->rucker_webster) {
        rod_tendon_wrench(&s->tab, row->y0, tau, row->w0);
        rod_tendon_wrench(&s->tab, row->y, tau, row->w1);
        return 0;
    }
    /* the jump of the rod's own wrench: the ending tendons' pull */
    double rod_end[6], tw[6], tau_end[TDCR_ROD_MAX_T];
    for (int k = 0; k < 6; k++) {
        double un = k == 2 ? 1.0 : 0.0;
        rod_end[k] = s->kdiag6[k] * (row->y[k] - un);
        row->w0[k] = s->kdiag6[k] * (row->y0[k] - un);
    }
    for (int i = 0; i < T; i++) tau_end[i] = tau[i] * s->ending[(size_t)j * T + i];
    rod_tendon_wrench(&s->tab, row->y, tau_end, tw);
    for (int k = 0; k < 6; k++) row->w1[k] = rod_end[k] + (tw[k] - rod_end[k]);
    return 0;
}

#include "rod_pool.c"

/* The continuity residual at boundary b (between intervals b and b + 1), scaled. */
static void rod_boundary(const RodSystem *s, const RodRow *a, const RodRow *b, int k_b,
                         double *cont) {
    for (int k = 0; k < 6; k++) {
        double v = s->w_boundary[k_b] ? b->w0[k] - a->w1[k] : s->kdiag6[k] * (b->y0[k] - a->y[k]);
        cont[6 * k_b + k] = v / s->wscale[k];
    }
    if (s->gravity) {
        for (int k = 0; k < 3; k++) {
            cont[6 * (s->M - 1) + 3 * k_b + k] = (b->y0[6 + k] - a->y[6 + k]) / ROD_G_REF;
        }
    }
}

/* The tip position from the interval poses (continuation.pose_chain). */
static void rod_tip(const RodSystem *s, RodEval *ev) {
    double rot[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}, pos[3] = {0.0, 0.0, 0.0};
    for (int j = 0; j < s->M; j++) {
        double rp[3];
        mat3_vec(rot, ev->pos + 3 * j, rp);
        for (int k = 0; k < 3; k++) pos[k] = pos[k] + rp[k];
        mat3_mul(rot, ev->rot + 9 * j, rot);
    }
    memcpy(ev->tip, pos, sizeof pos);
}

/* The base rows of s->base assembled into ev (System._columns, column 0), with prefixes. */
static void rod_assemble(RodSystem *s, const double *x, RodEval *ev) {
    const int M = s->M, T = s->T;
    const RodRow *r = s->base;
    memcpy(ev->x, x, sizeof(double) * s->n_x);
    for (int b = 0; b < M - 1; b++) rod_boundary(s, &r[b], &r[b + 1], b, ev->cont);
    memcpy(ev->w_tip, r[M - 1].w1, sizeof ev->w_tip);
    memcpy(s->pref, r[0].rot, sizeof(double) * 9);
    for (int j = 1; j < M; j++) mat3_mul(s->pref + 9 * (j - 1), r[j].rot, s->pref + 9 * j);
    memcpy(ev->rot_tip, s->pref + 9 * (M - 1), sizeof ev->rot_tip);
    for (int i = 0; i < T; i++) s->lsum[i] = r[0].y[9 + i];
    for (int j = 1; j < M; j++) {
        for (int i = 0; i < T; i++) s->lsum[j * T + i] = s->lsum[(j - 1) * T + i] + r[j].y[9 + i];
    }
    memcpy(ev->lengths, s->lsum + (M - 1) * T, sizeof(double) * T);
    for (int j = 0; j < M; j++) {
        memcpy(ev->rot + 9 * j, r[j].rot, sizeof(double) * 9);
        memcpy(ev->pos + 3 * j, r[j].pos, sizeof(double) * 3);
    }
    rod_tip(s, ev);
}

/* Intervals [lo, hi] whose integration unknown c changes (System._touched). */
static void rod_touched(const RodSystem *s, int c, int *lo, int *hi) {
    if (c < s->i_grav) {
        *lo = *hi = c / 6;
    } else if (c < s->i_tau) {
        *lo = *hi = 1 + (c - s->i_grav) / 3;
    } else {
        *lo = 0;
        *hi = s->last[c - s->i_tau];
    }
}

/* Column c of the Jacobian from the rows s->col[lo..hi] at x + fd[c] e_c (System.jacobian). */
static void rod_jac_column(RodSystem *s, const RodEval *ev, int c, int lo, int hi, RodJac *jac) {
    const int M = s->M, T = s->T, nx = s->n_x;
    const double step = s->fd[c];
    double cont[12];
    for (int r = 0; r < s->n_cont; r++) jac->cont[(size_t)r * nx + c] = 0.0;
    int b0 = lo > 0 ? lo - 1 : 0, b1 = hi < M - 1 ? hi : M - 2;
    for (int b = b0; b <= b1; b++) {
        const RodRow *a = (b >= lo && b <= hi) ? &s->col[b] : &s->base[b];
        const RodRow *nb = (b + 1 >= lo && b + 1 <= hi) ? &s->col[b + 1] : &s->base[b + 1];
        /* rod_boundary writes at the layout's offsets: into scratch */
        double *tmp = s->ctmp;
        rod_boundary(s, a, nb, b, tmp);
        for (int k = 0; k < 6; k++) cont[k] = tmp[6 * b + k];
        for (int k = 0; k < 6; k++) {
            jac->cont[(size_t)(6 * b + k) * nx + c] = (cont[k] - ev->cont[6 * b + k]) / step;
        }
        if (s->gravity) {
            int g0 = 6 * (M - 1) + 3 * b;
            for (int k = 0; k < 3; k++) {
                jac->cont[(size_t)(g0 + k) * nx + c] = (tmp[g0 + k] - ev->cont[g0 + k]) / step;
            }
        }
    }
    const RodRow *tip = hi == M - 1 ? &s->col[M - 1] : &s->base[M - 1];
    for (int k = 0; k < 6; k++) jac->w_tip[(size_t)k * nx + c] = (tip->w1[k] - ev->w_tip[k]) / step;
    double rot[9], len[TDCR_ROD_MAX_T];
    if (lo == 0) {
        memcpy(rot, s->col[0].rot, sizeof rot);
        for (int i = 0; i < T; i++) len[i] = s->col[0].y[9 + i];
    } else {
        mat3_mul(s->pref + 9 * (lo - 1), s->col[lo].rot, rot);
        for (int i = 0; i < T; i++) len[i] = s->lsum[(lo - 1) * T + i] + s->col[lo].y[9 + i];
    }
    for (int j = lo + 1; j < M; j++) {
        const RodRow *rj = j <= hi ? &s->col[j] : &s->base[j];
        mat3_mul(rot, rj->rot, rot);
        for (int i = 0; i < T; i++) len[i] = len[i] + rj->y[9 + i];
    }
    for (int k = 0; k < 9; k++) jac->rot_tip[(size_t)c * 9 + k] = (rot[k] - ev->rot_tip[k]) / step;
    for (int i = 0; i < T; i++) {
        jac->lengths[(size_t)i * nx + c] = (len[i] - ev->lengths[i]) / step;
    }
}

/*
 * Evaluate every interval at x (System.evaluate) into ev; with jac also every
 * forward-difference column into it.  -1 when any interval's matrix is singular (a
 * LinAlgError of the whole batch in shooting.py).
 */
static int rod_evaluate(RodSystem *s, const double *x, const RodLoads *L, RodEval *ev,
                        RodJac *jac) {
    const int M = s->M, nx = s->n_x;
    if (s->pool != NULL) {
        if (rod_pool_rows(s->pool, s, x, L, s->base)) return -1;
    } else {
        for (int j = 0; j < M; j++) {
            if (rod_row(s, x, L, j, &s->base[j])) return -1;
        }
    }
    rod_assemble(s, x, ev);
    if (jac == NULL) return 0;
    jac->id = ++s->jac_ids;
    for (int c = 0; c < nx; c++) {
        s->fd[c] = np_maximum(ROD_FD_STEP * np_maximum(1.0, fabs(x[c])), s->fd_floor[c]);
    }
    memcpy(s->xc, x, sizeof(double) * nx);
    for (int c = 0; c < nx; c++) {
        int lo, hi;
        rod_touched(s, c, &lo, &hi);
        s->xc[c] = x[c] + s->fd[c];
        for (int j = lo; j <= hi; j++) {
            if (rod_row(s, s->xc, L, j, &s->col[j])) return -1;
        }
        s->xc[c] = x[c];
        rod_jac_column(s, ev, c, lo, hi, jac);
    }
    return 0;
}

/* Slack of tendon i: l_cmd (1 + T/(E_t A_t)) - L_path, mm (System.gaps). */
static double rod_gap(const RodSystem *s, const RodEval *ev, const double *x, const RodLoads *L,
                      int i) {
    double tau = rod_tension(s, x, L, i);
    return L->act[i] * (1.0 + tau / s->stiffness) - ev->lengths[i];
}

/* The scaled residual at ev under L (System.residual); r has n_x entries. */
static void rod_residual(const RodSystem *s, const RodEval *ev, const RodLoads *L, double *r) {
    double ext[6];
    const double *R = ev->rot_tip;
    for (int i = 0; i < 3; i++) {
        ext[i] = R[i] * L->force[0] + R[3 + i] * L->force[1] + R[6 + i] * L->force[2];
        ext[3 + i] = R[i] * L->moment[0] + R[3 + i] * L->moment[1] + R[6 + i] * L->moment[2];
    }
    memcpy(r, ev->cont, sizeof(double) * s->n_cont);
    for (int k = 0; k < 6; k++) r[s->n_cont + k] = (ev->w_tip[k] - ext[k]) / s->wscale[k];
    for (int i = 0; i < s->n_tau; i++) {
        double a = ev->x[s->i_tau + i];
        double b = rod_gap(s, ev, ev->x, L, i) / s->len_ref;
        r[s->n_cont + 6 + i] = a + b - sqrt(a * a + b * b);
    }
}

/* The Newton matrix's continuity and tip rows (n_x - n_tau of n_x): of jac and the tip load. */
static void rod_newton_top(const RodSystem *s, const RodJac *jac, const RodLoads *L, double *A) {
    const int nx = s->n_x, nc = s->n_cont;
    memcpy(A, jac->cont, sizeof(double) * (size_t)nc * nx);
    for (int k = 0; k < 6; k++) {
        const double *f = k < 3 ? L->force : L->moment;
        const int i = k % 3;
        double *row = A + (size_t)(nc + k) * nx;
        for (int c = 0; c < nx; c++) {
            const double *rj = jac->rot_tip + (size_t)c * 9;
            double d_ext = rj[i] * f[0] + rj[3 + i] * f[1] + rj[6 + i] * f[2];
            row[c] = (jac->w_tip[(size_t)k * nx + c] - d_ext) / s->wscale[k];
        }
    }
}

/* The tension rows of the Newton matrix (n_tau rows of n_x): also the point's. */
static void rod_newton_tension(const RodSystem *s, const RodJac *jac, const RodEval *ev,
                               const RodLoads *L, double *A) {
    const int nx = s->n_x;
    const double sq = sqrt(0.5);
    for (int t = 0; t < s->n_tau; t++) {
        double a = ev->x[s->i_tau + t];
        double b = rod_gap(s, ev, ev->x, L, t) / s->len_ref;
        double rho = sqrt(a * a + b * b);
        double da = rho > 0.0 ? 1.0 - a / rho : 1.0 - sq;
        double db = rho > 0.0 ? 1.0 - b / rho : 1.0 - sq;
        double stretch = L->act[t] * s->tau_ref / s->stiffness / s->len_ref;
        double *row = A + (size_t)t * nx;
        for (int c = 0; c < nx; c++) {
            double dgap = -jac->lengths[(size_t)t * nx + c] / s->len_ref;
            if (c == s->i_tau + t) dgap += stretch;
            row[c] = db * dgap;
        }
        row[s->i_tau + t] += da;
    }
}

/* The Jacobian of rod_residual at ev from the pieces jac, row-major (System.newton_matrix). */
static void rod_newton_matrix(const RodSystem *s, const RodJac *jac, const RodEval *ev,
                              const RodLoads *L, double *A) {
    rod_newton_top(s, jac, L, A);
    rod_newton_tension(s, jac, ev, L, A + (size_t)(s->n_x - s->n_tau) * s->n_x);
}

/* Factor A11 of jac and L's tip load and make X = A11^-1 A12 (RodSchur); -1 if singular. */
static int rod_schur_factor(RodSystem *s, const RodJac *jac, const RodLoads *L) {
    RodSchur *c = &s->schur;
    const int nx = s->n_x, nt = s->n_tau, n1 = nx - nt;
    rod_newton_top(s, jac, L, s->mat);
    for (int i = 0; i < n1; i++) {
        const double *r = s->mat + (size_t)i * nx;
        memcpy(c->a11 + (size_t)i * n1, r, sizeof(double) * n1);
        for (int t = 0; t < nt; t++) c->x12[(size_t)t * n1 + i] = r[n1 + t];
    }
    if (rod_lu_factor(c->a11, n1, &c->lu) != 0) return -1;
    for (int t = 0; t < nt; t++) rod_lu_apply(&c->lu, n1, c->x12 + (size_t)t * n1);
    c->jac_id = jac->id;
    memcpy(c->force, L->force, sizeof c->force);
    memcpy(c->moment, L->moment, sizeof c->moment);
    return 0;
}

/*
 * Solve newton_matrix(jac, ev, L) x = b in place (b becomes x); -1 when singular.
 *
 * Block elimination on RodSchur's split: x1 = A11^-1 (b1 - A12 x2) with x2
 * from the Schur complement (A22 - A21 X) x2 = b2 - A21 A11^-1 b1, A11's
 * factorization reused while the Jacobian and the tip load stay.  A chord step
 * of a warm-started loop then costs the tension rows and a 9 x 9 solve
 * instead of a full factorization: the same solution to round-off (another
 * order of elimination).  Where A11 or the complement is singular, the full
 * matrix's LU decides.
 */
static int rod_newton_solve(RodSystem *s, const RodJac *jac, const RodEval *ev,
                            const RodLoads *L, double *b) {
    RodSchur *c = &s->schur;
    const int nx = s->n_x, nt = s->n_tau, n1 = nx - nt;
    if (!c->valid || c->jac_id != jac->id || memcmp(c->force, L->force, sizeof c->force) != 0 ||
        memcmp(c->moment, L->moment, sizeof c->moment) != 0) {
        c->valid = jac->id != 0 && rod_schur_factor(s, jac, L) == 0;
    }
    if (c->valid) {
        double z[TDCR_ROD_MAX_T];
        memcpy(c->b0, b, sizeof(double) * nx);
        rod_newton_tension(s, jac, ev, L, c->row2);
        rod_lu_apply(&c->lu, n1, b);
        for (int t = 0; t < nt; t++) {
            const double *r = c->row2 + (size_t)t * nx;
            double acc = b[n1 + t];
            for (int j = 0; j < n1; j++) acc -= r[j] * b[j];
            z[t] = acc;
            for (int u = 0; u < nt; u++) {
                const double *xu = c->x12 + (size_t)u * n1;
                double v = r[n1 + u];
                for (int j = 0; j < n1; j++) v -= r[j] * xu[j];
                c->s22[t * nt + u] = v;
            }
        }
        if (rod_lu_solve(c->s22, nt, z, &c->lu22) == 0) {
            for (int u = 0; u < nt; u++) {
                const double *xu = c->x12 + (size_t)u * n1;
                for (int j = 0; j < n1; j++) b[j] -= xu[j] * z[u];
                b[n1 + u] = z[u];
            }
            return 0;
        }
        memcpy(b, c->b0, sizeof(double) * nx);
    }
    rod_newton_matrix(s, jac, ev, L, s->mat);
    return rod_lu_solve(s->mat, nx, b, &s->lu);
}

#endif /* TDCR_ROD_SHOOTING_C */
