/*
 * The C twin of tdcr_sys.rod.statics.RodSolver (see rod.h): the solver
 * object with its systems and history, and the API.  The one translation
 * unit of the shared library "tdcr_rod" that tdcr_sys/compiled/rod.py
 * loads with ctypes; it includes the equations (rod_ode.c), the linear
 * solves (rod_lu.c), the shooting system (rod_shooting.c), Newton and
 * continuation (rod_newton.c) and the paths to a solution (rod_solve.c),
 * whose functions stay static.  Built with -fvisibility=hidden: the API
 * says what it exports (also the plant hook tdcr_rod_plant_outputs, which
 * the engine's library calls through a pointer).
 */
#include "fp_exact.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rod.h"
#include "rod_solve.c"

struct TdcrRodSolver {
    TdcrRodModel model;
    RodSystem *systems[2][2]; /* [mode][gravity], made on first use */
    int has_key, key_mode, key_gravity;
    RodState *hist[ROD_HISTORY]; /* the last converged states of the key, oldest first */
    int n_hist;
    RodPool *pool; /* the threads of the systems' evaluations (NULL: the caller's alone) */
};

TDCR_ROD_API int tdcr_rod_api_version(void) { return TDCR_ROD_API_VERSION; }

static int rod_model_ok(const TdcrRodModel *m) {
    if (m->n_segments < 1 || m->n_segments > TDCR_ROD_MAX_SEG) return 0;
    if (m->n_tendons < 1 || m->n_tendons > TDCR_ROD_MAX_T) return 0;
    if (m->intervals < 1 || m->steps < 1 || m->max_iter < 1) return 0;
    if (!(m->tol > 0.0) || !(m->min_step > 0.0) || !(m->d > 0.0)) return 0;
    if (!(m->tendon_stiffness > 0.0)) return 0;
    if (m->joints != TDCR_ROD_RUCKER_WEBSTER && m->joints != TDCR_ROD_CONSISTENT) return 0;
    for (int k = 0; k < 3; k++) {
        if (!(m->kse[k] > 0.0) || !(m->kbt[k] > 0.0)) return 0;
    }
    for (int k = 0; k < m->n_segments; k++) {
        if (!(m->segment_lengths[k] > 0.0) || !(m->mu[k] >= 0.0)) return 0;
    }
    for (int i = 0; i < m->n_tendons; i++) {
        if (m->tendon_segment[i] < 0 || m->tendon_segment[i] >= m->n_segments) return 0;
    }
    return 1;
}

TDCR_ROD_API TdcrRodSolver *tdcr_rod_new(const TdcrRodModel *model) {
    if (model == NULL || !rod_model_ok(model)) return NULL;
    TdcrRodSolver *s = calloc(1, sizeof *s);
    if (s == NULL) return NULL;
    s->model = *model;
    return s;
}

TDCR_ROD_API void tdcr_rod_reset(TdcrRodSolver *s) {
    if (s == NULL) return;
    for (int k = 0; k < s->n_hist; k++) rod_state_free(s->hist[k]);
    s->n_hist = 0;
    s->has_key = 0;
}

TDCR_ROD_API void tdcr_rod_free(TdcrRodSolver *s) {
    if (s == NULL) return;
    tdcr_rod_reset(s);
    for (int a = 0; a < 2; a++) {
        for (int b = 0; b < 2; b++) rod_system_free(s->systems[a][b]);
    }
    rod_pool_free(s->pool);
    free(s);
}

TDCR_ROD_API int tdcr_rod_set_threads(TdcrRodSolver *s, int n) {
    if (s == NULL || n < 1 || n > ROD_MAX_THREADS) return TDCR_ROD_BAD_ARGS;
    RodPool *pool = NULL;
    if (n > 1) {
        pool = rod_pool_new(n);
        if (pool == NULL) return TDCR_ROD_NO_THREADS;
    }
    rod_pool_free(s->pool);
    s->pool = pool;
    for (int a = 0; a < 2; a++) {
        for (int b = 0; b < 2; b++) {
            if (s->systems[a][b] != NULL) s->systems[a][b]->pool = pool;
        }
    }
    return TDCR_ROD_OK;
}

static RodSystem *rod_system_of(TdcrRodSolver *s, int mode, int gravity) {
    if (s->systems[mode][gravity] == NULL) {
        s->systems[mode][gravity] = rod_system_new(&s->model, mode, gravity);
        if (s->systems[mode][gravity] != NULL) s->systems[mode][gravity]->pool = s->pool;
    }
    return s->systems[mode][gravity];
}

TDCR_ROD_API int tdcr_rod_unknowns(const TdcrRodSolver *s, int mode, int gravity) {
    if (s == NULL) return -1;
    const int M = s->model.n_segments * s->model.intervals;
    const int n_tau = mode == TDCR_ROD_DISPLACEMENT ? s->model.n_tendons : 0;
    return 6 * M + (gravity ? 3 * (M - 1) : 0) + n_tau;
}

static int rod_refuse(TdcrRodResult *res, int status, const char *msg) {
    res->status = status;
    snprintf(res->msg, sizeof res->msg, "%s", msg);
    return status;
}

/* The error's message as continuation.py words it. */
static void rod_fail_message(const RodFail *f, TdcrRodResult *res) {
    res->status = f->status;
    res->iterations = f->iterations;
    res->residual = f->residual;
    res->trial_residual = f->trial_residual;
    res->fraction = f->fraction;
    if (f->status == TDCR_ROD_STALLED) {
        snprintf(res->msg, sizeof res->msg,
                 "the rod statics did not converge: the load continuation stalled at %.4g %% of "
                 "the way to the loads (the equilibrium branch may end there: the robot would "
                 "snap through, or the loads are too large); largest scaled residual %.3g",
                 100.0 * f->fraction, f->trial_residual);
    } else if (f->status == TDCR_ROD_NO_START) {
        snprintf(res->msg, sizeof res->msg,
                 "the rod statics did not converge for the actuation alone (largest scaled "
                 "residual %.3g)",
                 f->residual);
    } else if (f->status == TDCR_ROD_NNLS_ITER) {
        snprintf(res->msg, sizeof res->msg, "Maximum number of iterations reached.");
    } else {
        snprintf(res->msg, sizeof res->msg, "out of memory in the rod solver");
    }
}

/* StaticsResult's numbers of a converged state. */
static void rod_result(const RodSystem *sys, const RodState *st, int iterations, double *tensions,
                       double *path_lengths, double *x, TdcrRodResult *res) {
    res->status = TDCR_ROD_OK;
    res->iterations = iterations;
    res->converged = st->converged;
    res->residual = st->residual;
    memcpy(res->tip, st->ev->tip, sizeof res->tip);
    memcpy(res->rot, st->ev->rot_tip, sizeof res->rot);
    /* a slack tendon's tension is zero to within tol * T_ref: shown as zero */
    const double zero = 10.0 * st->residual * sys->tau_ref;
    for (int i = 0; i < sys->T; i++) {
        double tau = rod_tension(sys, st->x, &st->loads, i);
        if (tensions != NULL) tensions[i] = fabs(tau) <= zero ? 0.0 : tau;
        if (path_lengths != NULL) path_lengths[i] = st->ev->lengths[i];
    }
    if (x != NULL) memcpy(x, st->x, sizeof(double) * sys->n_x);
}

TDCR_ROD_API int tdcr_rod_solve(TdcrRodSolver *s, int mode, const double *act,
                                const double force[3], const double moment[3],
                                const double gravity[3], double *tensions, double *path_lengths,
                                double *x, TdcrRodResult *res) {
    if (res == NULL) return TDCR_ROD_BAD_ARGS;
    memset(res, 0, sizeof *res);
    if (s == NULL || act == NULL || force == NULL || moment == NULL || gravity == NULL ||
        (mode != TDCR_ROD_TENSION && mode != TDCR_ROD_DISPLACEMENT)) {
        return rod_refuse(res, TDCR_ROD_BAD_ARGS, "bad arguments to tdcr_rod_solve");
    }
    int grav = 0;
    RodLoads L;
    memset(&L, 0, sizeof L);
    for (int k = 0; k < 3; k++) {
        if (!isfinite(force[k]) || !isfinite(moment[k]) || !isfinite(gravity[k])) {
            return rod_refuse(res, TDCR_ROD_BAD_ARGS, "the loads must be finite");
        }
        L.force[k] = force[k];
        L.moment[k] = moment[k];
        L.gravity[k] = gravity[k];
        grav |= gravity[k] != 0.0;
    }
    RodSystem *sys = rod_system_of(s, mode, grav);
    if (sys == NULL) return rod_refuse(res, TDCR_ROD_NO_MEMORY, "out of memory in the rod solver");
    for (int i = 0; i < sys->T; i++) {
        if (!isfinite(act[i])) {
            return rod_refuse(res, TDCR_ROD_BAD_ARGS, "the actuation must be finite");
        }
        if (mode == TDCR_ROD_TENSION) {
            if (act[i] < 0.0) {
                return rod_refuse(res, TDCR_ROD_BAD_ARGS,
                                  "tensions must be >= 0 N (a tendon cannot push)");
            }
            L.act[i] = act[i];
        } else {
            L.act[i] = sys->lstraight[i] - act[i];
            if (L.act[i] <= 0.0) {
                return rod_refuse(res, TDCR_ROD_BAD_ARGS,
                                  "displacements must leave every tendon a positive length");
            }
        }
    }
    if (!s->has_key || s->key_mode != mode || s->key_gravity != grav) {
        tdcr_rod_reset(s);
        s->has_key = 1;
        s->key_mode = mode;
        s->key_gravity = grav;
    }
    RodState *st = NULL;
    RodFail fail = {0};
    int total = 0;
    int rc = rod_solve_path(sys, &L, s->model.tol, s->model.max_iter, s->model.min_step, s->hist,
                            s->n_hist, &st, &total, &fail);
    if (rc != TDCR_ROD_OK) {
        if (rc == TDCR_ROD_NO_MEMORY) fail.status = rc;
        rod_fail_message(&fail, res);
        return rc;
    }
    if (s->n_hist == ROD_HISTORY) {
        rod_state_free(s->hist[0]);
        memmove(s->hist, s->hist + 1, sizeof(RodState *) * (ROD_HISTORY - 1));
        s->n_hist--;
    }
    s->hist[s->n_hist++] = st;
    rod_result(sys, st, total, tensions, path_lengths, x, res);
    return TDCR_ROD_OK;
}

TDCR_ROD_API int tdcr_rod_plant_outputs(void *plant, double t, const double *q, double *tip,
                                        double *rot, double *tension) {
    TdcrRodPlant *p = plant;
    if (p == NULL || p->solver == NULL || q == NULL || tip == NULL || rot == NULL ||
        tension == NULL) {
        return TDCR_ROD_BAD_ARGS;
    }
    const int T = p->solver->model.n_tendons;
    if (!(p->has_last && memcmp(&p->last_t, &t, sizeof t) == 0 &&
          memcmp(p->last_q, q, sizeof(double) * T) == 0)) {
        const int on = t >= p->start;
        double disp[TDCR_ROD_MAX_T], force[3], moment[3], len[TDCR_ROD_MAX_T];
        for (int i = 0; i < T; i++) disp[i] = p->straight[i] - q[i];
        for (int k = 0; k < 3; k++) {
            force[k] = on ? p->force[k] : 0.0;
            moment[k] = on ? p->moment[k] : 0.0;
        }
        int rc = tdcr_rod_solve(p->solver, TDCR_ROD_DISPLACEMENT, disp, force, moment,
                                p->gravity, p->last_tension, len, NULL, &p->res);
        if (rc != TDCR_ROD_OK) {
            p->has_last = 0;
            return rc;
        }
        p->solves++;
        p->iterations += p->res.iterations;
        if (!p->res.converged) {
            p->has_last = 0;
            p->res.status = TDCR_ROD_NOT_CONVERGED;
            return TDCR_ROD_NOT_CONVERGED;
        }
        memcpy(p->last_tip, p->res.tip, sizeof p->last_tip);
        memcpy(p->last_rot, p->res.rot, sizeof p->last_rot);
        memcpy(&p->last_t, &t, sizeof t);
        memcpy(p->last_q, q, sizeof(double) * T);
        p->has_last = 1;
    }
    memcpy(tip, p->last_tip, sizeof p->last_tip);
    memcpy(rot, p->last_rot, sizeof p->last_rot);
    memcpy(tension, p->last_tension, sizeof(double) * T);
    return TDCR_ROD_OK;
}
