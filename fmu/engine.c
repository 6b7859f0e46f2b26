/*
 * TDCR compiled engine: the whole loop of Fig. 3 (trajectory, controller,
 * IK, tendon map, motor, plant) stepped in C, many steps per call.
 *
 * The one translation unit of the shared library "tdcr_engine" that
 * tdcr_sys/compiled/engine.py loads with ctypes: it includes the plant
 * (model.c) and the controller blocks (blocks.c), whose functions stay
 * static, and exports tdcr_engine_run, tdcr_engine_run_jacobi (the loop
 * as a co-simulation master couples it), tdcr_engine_eval (the continuous
 * loop of the adaptive solver), tdcr_engine_positions(_at) and
 * tdcr_engine_floor only.  Each takes, beside the CC plant's model, an
 * optional plant outside the library (TdcrExtPlant: the Cosserat rod of
 * rod.c, called through a pointer), which then gives p, the tensions and
 * the tip frame while the engine keeps the state and psi.
 *
 * A step is what tdcr_sys.loop.LoopEvaluator.step does on the discrete
 * loop, in its signal-flow order: the trajectory and the plant's outputs
 * (functions of the state) first, then the controller, the IK, the tendon
 * map and the motor; then x[k+1] = x[k] + dt q_dot[k] (blocks.plant_block).
 * The orientation tasks (task "pointing" or "pose": a TdcrTaskParams and a
 * TdcrOrientation given) take the trajectory, controller and IK of
 * orientation.c (tdcr_sys.task_blocks) and the plant's tip rotation, and
 * append e_o, rot and dir_d or rot_d to the outputs; without them (NULL)
 * the loop is the position task's, step for step as before.
 * Time is t_k = k dt, never accumulated (as tdcr_sys.simulate), because the
 * loop is sensitive to 1e-14 s changes of t where a bending angle passes
 * near zero.  Every block output is checked for a non-finite value in the
 * order Python checks them (tdcr_sys.blocks.Block), so that a run stops at
 * the same block, signal and step.
 */
#include "fp_exact.h"

#if defined(__GNUC__)
/* the FMI accessors of model.c are not the engine's: unused here, on purpose */
#pragma GCC diagnostic ignored "-Wunused-function"
#endif

#include "model.c"
#include "blocks.c"
#include "orientation.c"

#include <math.h>
#include <stdio.h>
#include <string.h>

#if defined(_WIN32)
#define TDCR_EXPORT __declspec(dllexport)
#else
#define TDCR_EXPORT __attribute__((visibility("default")))
#endif

/* Loop outputs per step of the position task, in the order of tdcr_sys.loop.LOOP_OUTPUTS. */
#define ENG_NOUT (3 + 3 + 3 + TDCR_NPSI + TDCR_NQ + TDCR_NQ + TDCR_NQ + TDCR_NQ + TDCR_NQ)
/* ... and of the orientation tasks: then e_o, rot, dir_d (3) or rot_d (9) (TASK_OUTPUTS);
 * an outside plant's tensions after them all (PLANT_OUTPUTS). */
#define ENG_NOUT_MAX (ENG_NOUT + 3 + 9 + 9 + TDCR_NQ)

/* Blocks, numbered as closed_loop's syslist (the Python side names them). */
#define ENG_TRAJECTORY 0
#define ENG_CONTROLLER 1
#define ENG_IK 2
#define ENG_TENDON_MAP 3
#define ENG_MOTOR 4
#define ENG_PLANT 5

/* Results of a run. */
#define ENG_OK 0
#define ENG_NONFINITE 1  /* a block output is not finite: block, signal, step, value */
#define ENG_PATH_ENDED 2 /* the waypoint path ended before t_step (end = "error") */
#define ENG_BAD_ARGS 3   /* a NULL pointer, n < 0, dt not > 0 */
#define ENG_PLANT_FAILED 4 /* the outside plant failed at step `step` (its own record says why) */

/*
 * A plant outside this library (the Cosserat rod of rod.c, tdcr_rod_plant_outputs):
 * its tip (mm), tip frame (row-major) and tendon tensions (N) at time t and tendon
 * lengths q, 0 or its failure; ctx is its own.  The engine still owns the state q
 * (q' = q_dot) and psi, the CC configuration of q (the encoders' reading).
 */
typedef int (*TdcrExtPlantFn)(void *ctx, double t, const double *q, double *tip, double *rot,
                              double *tension);
typedef struct {
    TdcrExtPlantFn outputs;
    void *ctx;
} TdcrExtPlant;

/* Where a run stopped and why (mirrored by tdcr_sys.compiled.engine.Status). */
typedef struct {
    int status;  /* ENG_* */
    int block;   /* ENG_TRAJECTORY .. ENG_PLANT */
    int signal;  /* index into that block's outputs */
    long step;   /* k of t_k = k dt */
    double value;
    char msg[256];
} TdcrEngineStatus;

/* Everything a step needs; the caller owns all of it. */
typedef struct {
    const TdcrModel *plant;           /* params, solve, lo/hi of the plant's robot */
    const TdcrGeometry *model;        /* the controller's model (IK, tendon map) */
    const TdcrControllerParams *ctrl;
    const TdcrIkParams *ik;
    const TdcrMotorParams *motor;
    const TdcrTrajectory *traj;
    const TdcrTaskParams *task;      /* NULL (or task position): the position task */
    const TdcrOrientation *orient;   /* the desired orientation of an orientation task */
    const TdcrExtPlant *ext;         /* NULL: the CC plant of model.c; else that plant */
    double dt;
    /*
     * 1 when the model's segment lengths are the plant's: the plant's tip
     * and the IK's Jacobian then come from one pass of the chain (its tip
     * is the same operations with or without the Jacobian, as robot.py's
     * _chain), which saves a third of the trigonometry of a step.
     */
    int one_chain;
    int oriented;  /* 1 for an orientation task */
    int ndesired;  /* its desired orientation's size: dir_d 3, rot_d 9 (0: position) */
    int nout;      /* loop outputs per step */
} Loop;

/* The loop outputs per step of a task (TDCR_TASK_*): 60, then e_o, rot, dir_d or rot_d. */
static int task_outputs(int task) {
    if (task == TDCR_TASK_POINTING) return ENG_NOUT + 3 + 9 + 3;
    if (task == TDCR_TASK_POSE) return ENG_NOUT + 3 + 9 + 9;
    return ENG_NOUT;
}

static Loop make_loop(const TdcrModel *plant, const TdcrGeometry *model,
                      const TdcrControllerParams *ctrl, const TdcrIkParams *ik,
                      const TdcrMotorParams *motor, const TdcrTrajectory *traj,
                      const TdcrTaskParams *task, const TdcrOrientation *orient,
                      const TdcrExtPlant *ext, double dt) {
    Loop L = {plant, model, ctrl, ik, motor, traj, task, orient, ext, dt, 0, 0, 0, ENG_NOUT};
    if (task != NULL && task->task != TDCR_TASK_POSITION) {
        L.oriented = 1;
        L.ndesired = task->task == TDCR_TASK_POSE ? 9 : 3;
        L.nout = task_outputs(task->task);
    } else if (plant != NULL && model != NULL && ext == NULL) {
        /* (an outside plant's tip is not the chain's: the IK takes its own Jacobian) */
        L.one_chain = 1;
        for (int k = 0; k < TDCR_NSEG; k++) L.one_chain &= (plant->par.S[k] == model->S[k]);
    }
    if (ext != NULL) L.nout += TDCR_NQ;
    return L;
}

/* First non-finite of v[0..n-1], or -1. */
static int first_nonfinite(const double *v, int n) {
    for (int i = 0; i < n; i++) {
        if (!isfinite(v[i])) return i;
    }
    return -1;
}

/* Record a non-finite output of `block` at index `i` of its output list. */
static int nonfinite(TdcrEngineStatus *st, int block, int i, long k, double value) {
    st->status = ENG_NONFINITE;
    st->block = block;
    st->signal = i;
    st->step = k;
    st->value = value;
    snprintf(st->msg, sizeof st->msg, "block %d produced a non-finite value on output %d", block,
             i);
    return ENG_NONFINITE;
}

/* The outputs of one step, laid out as the blocks' output lists. */
typedef struct {
    double traj[6 + 9 + 3];       /* p_d, v_d (and dir_d or rot_d, w_d: orientation tasks) */
    double plant[3 + TDCR_NPSI + TDCR_NQ + 9]; /* p, psi, q (and rot) */
    double tension[TDCR_NQ];      /* an outside plant's tensions */
    double ctrl[12];              /* v_cmd, e (and w_cmd, e_o) */
    double psi_dot[TDCR_NPSI];
    double q_dot_cmd[TDCR_NQ];
    double motor[3 * TDCR_NQ];    /* q_dot, omega, hold */
} StepOut;

/* The path ended (or, for an orientation, has no desired orientation) at t_path. */
static int path_ended(TdcrEngineStatus *st, long k, double t_path) {
    st->status = ENG_PATH_ENDED;
    st->block = ENG_TRAJECTORY;
    st->signal = 0;
    st->step = k;
    st->value = t_path;
    snprintf(st->msg, sizeof st->msg, "the path ended before t = %.17g s", t_path);
    return ENG_PATH_ENDED;
}

/*
 * The outside plant's outputs of x at t into o (p, psi, q, tensions and, with
 * rot not NULL, the tip frame), checked in its block's output order (p, psi, q,
 * tension, rot: CosseratPlant.block).  psi is the CC configuration of x; where
 * it is not finite no plant is asked and its outputs are NaN, as the Python
 * plant's.
 */
static int ext_plant(const Loop *L, double t, long k, const double x[TDCR_NQ], StepOut *o,
                     double *rot, TdcrEngineStatus *st, int check) {
    double *p = o->plant, *psi = o->plant + 3, *q = o->plant + 3 + TDCR_NPSI;
    double r[9], sum = 0.0;
    tdcr_config_from_tendons(L->plant, x, psi);
    memcpy(q, x, sizeof(double) * TDCR_NQ);
    for (int i = 0; i < TDCR_NPSI; i++) sum += psi[i];
    if (isfinite(sum)) {
        if (L->ext->outputs(L->ext->ctx, t, x, p, r, o->tension) != 0) {
            st->status = ENG_PLANT_FAILED;
            st->block = ENG_PLANT;
            st->step = k;
            snprintf(st->msg, sizeof st->msg, "the plant failed at step %ld", k);
            return ENG_PLANT_FAILED;
        }
    } else {
        for (int i = 0; i < 3; i++) p[i] = NAN;
        for (int i = 0; i < 9; i++) r[i] = NAN;
        for (int i = 0; i < TDCR_NQ; i++) o->tension[i] = NAN;
    }
    if (rot != NULL) memcpy(rot, r, sizeof r);
    if (!check) return ENG_OK;
    const int nfirst = 3 + TDCR_NPSI + TDCR_NQ;
    int i;
    if ((i = first_nonfinite(o->plant, nfirst)) >= 0)
        return nonfinite(st, ENG_PLANT, i, k, o->plant[i]);
    if ((i = first_nonfinite(o->tension, TDCR_NQ)) >= 0)
        return nonfinite(st, ENG_PLANT, nfirst + i, k, o->tension[i]);
    if (rot != NULL && (i = first_nonfinite(rot, 9)) >= 0)
        return nonfinite(st, ENG_PLANT, nfirst + TDCR_NQ + i, k, rot[i]);
    return ENG_OK;
}

/*
 * The orientation tasks' trajectory, plant rotation, controller and IK
 * (tdcr_sys.task_blocks), with the position task's steps around them as in
 * loop_eval; the same block order and finiteness checks.
 */
static int task_eval(const Loop *L, double t_path, double t, long k, const double x[TDCR_NQ],
                     StepOut *o, TdcrEngineStatus *st, int check) {
    int i;
    const int nd = L->ndesired, ntraj = 6 + nd + 3;
    double *orient_d = o->traj + 6, *w_d = o->traj + 6 + nd;
    if (tdcr_trajectory(L->traj, t_path, o->traj, o->traj + 3) != TDCR_OK ||
        tdcr_desired_orientation(L->traj, L->orient, L->task->task, t_path, orient_d, w_d) !=
            TDCR_OK) {
        return path_ended(st, k, t_path);
    }
    if (check && (i = first_nonfinite(o->traj, ntraj)) >= 0)
        return nonfinite(st, ENG_TRAJECTORY, i, k, o->traj[i]);
    const int nplant = 3 + TDCR_NPSI + TDCR_NQ;
    double *p = o->plant, *psi = o->plant + 3, *q = o->plant + 3 + TDCR_NPSI;
    double *rot = o->plant + nplant, r[3][3];
    if (L->ext != NULL) {
        int rc = ext_plant(L, t, k, x, o, rot, st, check);
        if (rc != ENG_OK) return rc;
    } else {
        tdcr_config_from_tendons(L->plant, x, psi);
        tdcr_chain(L->plant->par.S, psi, p, NULL);
        memcpy(q, x, sizeof(double) * TDCR_NQ);
        tdcr_tip_rotation(L->plant->par.S, psi, r);
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) rot[3 * a + b] = r[a][b];
        }
        if (check && (i = first_nonfinite(o->plant, nplant + 9)) >= 0)
            return nonfinite(st, ENG_PLANT, i, k, o->plant[i]);
    }
    tdcr_task_controller(L->ctrl, L->task, o->traj, o->traj + 3, orient_d, w_d, p, rot, o->ctrl,
                         o->ctrl + 3, o->ctrl + 6, o->ctrl + 9);
    if (check && (i = first_nonfinite(o->ctrl, 12)) >= 0)
        return nonfinite(st, ENG_CONTROLLER, i, k, o->ctrl[i]);
    tdcr_task_ik(L->model, L->ik, L->task, o->ctrl, o->ctrl + 6, psi, o->psi_dot);
    return ENG_OK;
}

/*
 * One step at t_k from state x: the outputs, or a non-finite/path-ended
 * status.  The path is read at t_path (t itself, but for a master's clock),
 * the motor's disturbance at t; the plant's outputs are those of x (the
 * state, or in a Jacobi run the measured one).  check = 0 skips the
 * finiteness checks (the floor of the bench).
 */
static int loop_eval(const Loop *L, double t_path, double t, long k, const double x[TDCR_NQ],
                     StepOut *o, TdcrEngineStatus *st, int check) {
    int i;
    double *psi = o->plant + 3;
    if (L->oriented) {
        int rc = task_eval(L, t_path, t, k, x, o, st, check);
        if (rc != ENG_OK) return rc;
    } else {
        if (tdcr_trajectory(L->traj, t_path, o->traj, o->traj + 3) != TDCR_OK)
            return path_ended(st, k, t_path);
        if (check && (i = first_nonfinite(o->traj, 6)) >= 0)
            return nonfinite(st, ENG_TRAJECTORY, i, k, o->traj[i]);
        /* the plant's outputs depend on its state only: evaluated before the controller */
        double *p = o->plant, *q = o->plant + 3 + TDCR_NPSI;
        double cols[TDCR_NPSI][3];
        if (L->ext != NULL) {
            int rc = ext_plant(L, t, k, x, o, NULL, st, check);
            if (rc != ENG_OK) return rc;
        } else {
            tdcr_config_from_tendons(L->plant, x, psi);
            tdcr_chain(L->plant->par.S, psi, p, L->one_chain ? cols : NULL);
            memcpy(q, x, sizeof(double) * TDCR_NQ);
            if (check && (i = first_nonfinite(o->plant, 3 + TDCR_NPSI + TDCR_NQ)) >= 0)
                return nonfinite(st, ENG_PLANT, i, k, o->plant[i]);
        }
        tdcr_controller(L->ctrl, o->traj, o->traj + 3, p, o->ctrl, o->ctrl + 3);
        if (check && (i = first_nonfinite(o->ctrl, 6)) >= 0)
            return nonfinite(st, ENG_CONTROLLER, i, k, o->ctrl[i]);
        if (L->one_chain)
            tdcr_ik_with_jacobian(L->ik, o->ctrl, psi, (const double(*)[3])cols, o->psi_dot);
        else
            tdcr_ik(L->model, L->ik, o->ctrl, psi, o->psi_dot);
    }
    if (check && (i = first_nonfinite(o->psi_dot, TDCR_NPSI)) >= 0)
        return nonfinite(st, ENG_IK, i, k, o->psi_dot[i]);
    tdcr_tendon_map(L->model, o->psi_dot, psi, o->q_dot_cmd);
    if (check && (i = first_nonfinite(o->q_dot_cmd, TDCR_NQ)) >= 0)
        return nonfinite(st, ENG_TENDON_MAP, i, k, o->q_dot_cmd[i]);
    tdcr_motor(L->motor, t, o->q_dot_cmd, x, o->motor, o->motor + TDCR_NQ,
               o->motor + 2 * TDCR_NQ);
    if (check && (i = first_nonfinite(o->motor, 3 * TDCR_NQ)) >= 0)
        return nonfinite(st, ENG_MOTOR, i, k, o->motor[i]);
    return ENG_OK;
}

/* One step at t_k = k dt (never accumulated): loop_eval at that time. */
static int loop_step(const Loop *L, long k, const double x[TDCR_NQ], StepOut *o,
                     TdcrEngineStatus *st, int check) {
    double t = (double)k * L->dt;
    return loop_eval(L, t, t, k, x, o, st, check);
}

/*
 * The loop outputs of a step into row[r * stride]: the 60 of LOOP_OUTPUTS,
 * then for an orientation task e_o, rot and dir_d or rot_d (TASK_OUTPUTS).
 */
static void loop_outputs(const Loop *L, const StepOut *o, double *row, long stride) {
    const double *src[] = {o->plant, o->traj, o->ctrl + 3, o->plant + 3,
                           o->plant + 3 + TDCR_NPSI, o->q_dot_cmd, o->motor,
                           o->motor + TDCR_NQ, o->motor + 2 * TDCR_NQ,
                           o->ctrl + 9, o->plant + 3 + TDCR_NPSI + TDCR_NQ, o->traj + 6};
    const int len[] = {3, 3, 3, TDCR_NPSI, TDCR_NQ, TDCR_NQ, TDCR_NQ, TDCR_NQ, TDCR_NQ,
                       3, 9, L->ndesired};
    const int nsig = L->oriented ? 12 : 9;
    long r = 0;
    for (int s = 0; s < nsig; s++) {
        for (int i = 0; i < len[s]; i++, r++) row[r * stride] = src[s][i];
    }
    if (L->ext != NULL) {
        for (int i = 0; i < TDCR_NQ; i++, r++) row[r * stride] = o->tension[i];
    }
}

/* Steps gathered before they are copied into the caller's rows. */
#define ENG_BLOCK 16

/* Copy `cols` gathered steps, the first being step b0 of the call, into y and xs. */
static void flush_block(int nout, double *y, long n, long b0, int cols,
                        double blk_y[ENG_NOUT_MAX][ENG_BLOCK], double *xs,
                        double blk_x[TDCR_NQ][ENG_BLOCK]) {
    if (y != NULL) {
        for (int r = 0; r < nout; r++) memcpy(y + r * n + b0, blk_y[r], sizeof(double) * cols);
    }
    if (xs != NULL) {
        for (int i = 0; i < TDCR_NQ; i++) memcpy(xs + i * n + b0, blk_x[i], sizeof(double) * cols);
    }
}

static int check_args(const Loop *L, long n, const double *x, TdcrEngineStatus *st) {
    if (st == NULL) return ENG_BAD_ARGS;
    memset(st, 0, sizeof *st);
    if (L->plant == NULL || L->model == NULL || L->ctrl == NULL || L->ik == NULL ||
        L->motor == NULL || L->traj == NULL || x == NULL || n < 0 || !(L->dt > 0.0) ||
        (L->ext != NULL && L->ext->outputs == NULL) ||
        !isfinite(L->dt) ||
        (L->oriented && (L->orient == NULL || (L->task->task != TDCR_TASK_POINTING &&
                                               L->task->task != TDCR_TASK_POSE)))) {
        st->status = ENG_BAD_ARGS;
        snprintf(st->msg, sizeof st->msg,
                 "bad arguments (NULL pointer, n < 0, dt not > 0, an unknown task or an "
                 "orientation task without its orientation)");
        return ENG_BAD_ARGS;
    }
    return ENG_OK;
}

/*
 * Steps k = k0 .. k0 + n - 1 of tdcr_engine_run and tdcr_engine_run_jacobi:
 * xk is the true state, mk the measured one the blocks see (NULL: xk
 * itself; else it is the state before the previous step, updated here),
 * times the path's times (NULL: k dt), sizes the plant's step sizes
 * (NULL or k >= nsizes: dt).  Outputs and states go to y and xs as
 * tdcr_engine_run documents; on a stop at step k, xk and mk hold step k's.
 */
static int run_steps(const Loop *L, long k0, long n, double xk[TDCR_NQ], double *mk,
                     const double *times, const double *sizes, long nsizes, double *y,
                     double *xs, TdcrEngineStatus *st) {
    StepOut o;
    /*
     * Steps are gathered in blocks of ENG_BLOCK columns and copied out a row
     * at a time: writing one step's 69 values straight into 69 rows n apart
     * touches 69 cache lines per step and cost a fifth of the run.
     */
    double blk_y[ENG_NOUT_MAX][ENG_BLOCK], blk_x[TDCR_NQ][ENG_BLOCK];
    long b0 = 0; /* first step of the block in blk_* */
    int rc = ENG_OK;
    long j = 0;
    for (; j < n; j++) {
        long k = k0 + j;
        double t = (double)k * L->dt;
        rc = loop_eval(L, times != NULL ? times[k] : t, t, k, mk != NULL ? mk : xk, &o, st, 1);
        if (rc != ENG_OK) break;
        int c = (int)(j - b0);
        for (int i = 0; i < TDCR_NQ; i++) blk_x[i][c] = xk[i];
        loop_outputs(L, &o, &blk_y[0][c], ENG_BLOCK);
        double h = (sizes != NULL && k < nsizes) ? sizes[k] : L->dt;
        /* a master reads the plant after the step: what it hands on next is x[k] */
        if (mk != NULL) memcpy(mk, xk, sizeof(double) * TDCR_NQ);
        /* the discrete plant: x + h u, one rounding per operation as numpy */
        for (int i = 0; i < TDCR_NQ; i++) xk[i] = xk[i] + h * o.motor[i];
        if (c == ENG_BLOCK - 1 || j == n - 1) {
            flush_block(L->nout, y, n, b0, c + 1, blk_y, xs, blk_x);
            b0 = j + 1;
        }
    }
    if (rc != ENG_OK && j > b0) flush_block(L->nout, y, n, b0, (int)(j - b0), blk_y, xs, blk_x);
    return rc;
}

/*
 * Run steps k = k0 .. k0 + n - 1 from state x (9, mm), which is updated
 * in place to x[k0 + n].  Per step j (0-based in this call) the loop
 * outputs go to y[r * n + j] for output row r (60 rows in the order of
 * LOOP_OUTPUTS: p, p_d, e, psi, q, q_dot_cmd, q_dot, omega, hold; for an
 * orientation task then e_o, rot, dir_d or rot_d: tdcr_engine_noutputs) and the
 * state before the step to xs[i * n + j], i.e. C-contiguous (60, n) and
 * (9, n) arrays, as tdcr_sys.recording.Recorder.add takes them.  y or xs
 * NULL: not written.  On a stop at step k (status != ENG_OK, details in
 * *st) the steps before k are written and x holds x[k].  With an outside
 * plant (ext not NULL) its outputs stand for the CC plant's and its
 * tensions follow the other rows; ENG_PLANT_FAILED when it fails.
 */
TDCR_EXPORT int tdcr_engine_run(const TdcrModel *plant, const TdcrGeometry *model,
                                const TdcrControllerParams *ctrl, const TdcrIkParams *ik,
                                const TdcrMotorParams *motor, const TdcrTrajectory *traj,
                                const TdcrTaskParams *task, const TdcrOrientation *orient,
                                const TdcrExtPlant *ext,
                                double dt, long k0, long n, double *x, double *y, double *xs,
                                TdcrEngineStatus *st) {
    Loop L = make_loop(plant, model, ctrl, ik, motor, traj, task, orient, ext, dt);
    if (check_args(&L, n, x, st) != ENG_OK) return ENG_BAD_ARGS;
    double xk[TDCR_NQ];
    memcpy(xk, x, sizeof xk);
    int rc = run_steps(&L, k0, n, xk, NULL, NULL, NULL, 0, y, xs, st);
    memcpy(x, xk, sizeof xk);
    return rc;
}

/*
 * The loop as a fixed-step co-simulation master (libcosim, Ecos) couples
 * it: what tdcr_sys.cosim.JacobiPlantBlock and ClockTrajectory make the
 * Python engine do (docs/guide/ssp.md), the same operations in the same
 * order.  Per step k the blocks see the measured state m[k], the state
 * before the previous step (x[k-1]; x[0] itself at k = 0: the master's
 * initial exchange), the path is read at times[k] (times NULL: k dt), the
 * motor's disturbance at k dt, and the plant steps
 * x[k+1] = x[k] + h_k q_dot[k] with h_k = sizes[k] (the master's step
 * sizes; sizes NULL or k >= nsizes: dt).
 *
 * Steps k = k0 .. k0 + n - 1 from the true state x and the measured state
 * xm (9 each, mm), both updated in place to step k0 + n so that chunks
 * follow one another (at k0 = 0, xm is set to x).  y gets the loop outputs
 * as the controller saw them (the plant's of m[k]), xs the true state x[k],
 * laid out as tdcr_engine_run's; times holds at least k0 + n values
 * (ntimes).  Statuses as tdcr_engine_run's; on a stop at step k, x and xm
 * hold x[k] and m[k].
 */
TDCR_EXPORT int tdcr_engine_run_jacobi(const TdcrModel *plant, const TdcrGeometry *model,
                                       const TdcrControllerParams *ctrl, const TdcrIkParams *ik,
                                       const TdcrMotorParams *motor, const TdcrTrajectory *traj,
                                       const TdcrTaskParams *task, const TdcrOrientation *orient,
                                       const TdcrExtPlant *ext,
                                       double dt, const double *times, long ntimes,
                                       const double *sizes, long nsizes, long k0, long n,
                                       double *x, double *xm, double *y, double *xs,
                                       TdcrEngineStatus *st) {
    Loop L = make_loop(plant, model, ctrl, ik, motor, traj, task, orient, ext, dt);
    if (check_args(&L, n, x, st) != ENG_OK) return ENG_BAD_ARGS;
    if (xm == NULL || k0 < 0 || (times != NULL && ntimes < k0 + n) || nsizes < 0) {
        st->status = ENG_BAD_ARGS;
        snprintf(st->msg, sizeof st->msg,
                 "bad arguments (NULL measured state, k0 < 0, fewer times than steps)");
        return ENG_BAD_ARGS;
    }
    double xk[TDCR_NQ], mk[TDCR_NQ];
    memcpy(xk, x, sizeof xk);
    memcpy(mk, k0 == 0 ? x : xm, sizeof mk);
    int rc = run_steps(&L, k0, n, xk, mk, times, sizes, nsizes, y, xs, st);
    memcpy(x, xk, sizeof xk);
    memcpy(xm, mk, sizeof mk);
    return rc;
}

/*
 * The desired positions p_d at times[k], k = k0 .. k0 + n - 1, into
 * out[3 * j + a] (mm): tdcr_engine_positions on a master's clock (the
 * reach check of a Jacobi run).  ENG_PATH_ENDED (st->step = k) where the
 * path has ended.
 */
TDCR_EXPORT int tdcr_engine_positions_at(const TdcrTrajectory *traj, const double *times,
                                         long k0, long n, double *out, TdcrEngineStatus *st) {
    if (st == NULL) return ENG_BAD_ARGS;
    memset(st, 0, sizeof *st);
    if (traj == NULL || times == NULL || out == NULL || n < 0 || k0 < 0) {
        st->status = ENG_BAD_ARGS;
        snprintf(st->msg, sizeof st->msg, "bad arguments (NULL pointer, n < 0 or k0 < 0)");
        return ENG_BAD_ARGS;
    }
    double v[3];
    for (long j = 0; j < n; j++) {
        long k = k0 + j;
        if (tdcr_trajectory(traj, times[k], out + 3 * j, v) != TDCR_OK) {
            st->status = ENG_PATH_ENDED;
            st->step = k;
            st->value = times[k];
            return ENG_PATH_ENDED;
        }
    }
    return ENG_OK;
}

/*
 * The desired positions p_d at t_k = k dt, k = k0 .. k0 + n - 1, into
 * out[3 * j + a] (mm): the reachability check of a run before it starts,
 * from the same trajectory code the run uses.  ENG_PATH_ENDED (st->step)
 * where the path has ended.
 */
TDCR_EXPORT int tdcr_engine_positions(const TdcrTrajectory *traj, double dt, long k0, long n,
                                      double *out, TdcrEngineStatus *st) {
    if (st == NULL) return ENG_BAD_ARGS;
    memset(st, 0, sizeof *st);
    if (traj == NULL || out == NULL || n < 0 || !(dt > 0.0)) {
        st->status = ENG_BAD_ARGS;
        snprintf(st->msg, sizeof st->msg, "bad arguments (NULL pointer, n < 0 or dt not > 0)");
        return ENG_BAD_ARGS;
    }
    double v[3];
    for (long j = 0; j < n; j++) {
        long k = k0 + j;
        double t = (double)k * dt;
        if (tdcr_trajectory(traj, t, out + 3 * j, v) != TDCR_OK) {
            st->status = ENG_PATH_ENDED;
            st->step = k;
            st->value = t;
            return ENG_PATH_ENDED;
        }
    }
    return ENG_OK;
}

/*
 * The floor of the bench: the same steps as tdcr_engine_run, without
 * recording and without the finiteness checks.  x is updated in place;
 * returns ENG_OK or where a path ended.
 */
TDCR_EXPORT int tdcr_engine_floor(const TdcrModel *plant, const TdcrGeometry *model,
                                  const TdcrControllerParams *ctrl, const TdcrIkParams *ik,
                                  const TdcrMotorParams *motor, const TdcrTrajectory *traj,
                                  const TdcrTaskParams *task, const TdcrOrientation *orient,
                                  const TdcrExtPlant *ext,
                                  double dt, long k0, long n, double *x, TdcrEngineStatus *st) {
    Loop L = make_loop(plant, model, ctrl, ik, motor, traj, task, orient, ext, dt);
    if (check_args(&L, n, x, st) != ENG_OK) return ENG_BAD_ARGS;
    double xk[TDCR_NQ];
    memcpy(xk, x, sizeof xk);
    StepOut o;
    for (long j = 0; j < n; j++) {
        int rc = loop_step(&L, k0 + j, xk, &o, st, 0);
        if (rc != ENG_OK) {
            memcpy(x, xk, sizeof xk);
            return rc;
        }
        for (int i = 0; i < TDCR_NQ; i++) xk[i] = xk[i] + dt * o.motor[i];
    }
    memcpy(x, xk, sizeof xk);
    return ENG_OK;
}

/*
 * The continuous loop (the adaptive solver): the same blocks at n given
 * times t[j] (s) and states xs[i * n + j] (mm, a C-contiguous (9, n)
 * array), for the plant integrator q' = q_dot.  Writes the loop outputs
 * to y[r * n + j] (rows as tdcr_engine_run; NULL: not written) and the
 * rate q_dot to dx[i * n + j] (mm/s; NULL: not written).  On a stop at
 * point j (status != ENG_OK, st->step = j) the points before j are written.
 */
TDCR_EXPORT int tdcr_engine_eval(const TdcrModel *plant, const TdcrGeometry *model,
                                 const TdcrControllerParams *ctrl, const TdcrIkParams *ik,
                                 const TdcrMotorParams *motor, const TdcrTrajectory *traj,
                                 const TdcrTaskParams *task, const TdcrOrientation *orient,
                                 const TdcrExtPlant *ext, long n,
                                 const double *t, const double *xs, double *y, double *dx,
                                 TdcrEngineStatus *st) {
    /* no step size in the continuous loop: checked as a 1 s step would be */
    Loop L = make_loop(plant, model, ctrl, ik, motor, traj, task, orient, ext, 1.0);
    if (check_args(&L, n, xs, st) != ENG_OK) return ENG_BAD_ARGS;
    if (t == NULL) {
        st->status = ENG_BAD_ARGS;
        snprintf(st->msg, sizeof st->msg, "bad arguments (NULL times)");
        return ENG_BAD_ARGS;
    }
    StepOut o;
    double x[TDCR_NQ];
    for (long j = 0; j < n; j++) {
        for (int i = 0; i < TDCR_NQ; i++) x[i] = xs[i * n + j];
        int rc = loop_eval(&L, t[j], t[j], j, x, &o, st, 1);
        if (rc != ENG_OK) return rc;
        if (y != NULL) loop_outputs(&L, &o, y + j, n);
        if (dx != NULL) {
            for (int i = 0; i < TDCR_NQ; i++) dx[i * n + j] = o.motor[i];
        }
    }
    return ENG_OK;
}

/*
 * Rows of y per step of a task (TDCR_TASK_*; 60 for the position task), for
 * the Python side to check its layout against; -1 for an unknown task.
 */
TDCR_EXPORT int tdcr_engine_noutputs(int task) {
    if (task != TDCR_TASK_POSITION && task != TDCR_TASK_POINTING && task != TDCR_TASK_POSE)
        return -1;
    return task_outputs(task);
}
