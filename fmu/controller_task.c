/*
 * The controller FMU of an orientation task (task "pointing" or "pose",
 * TDCR_CTRL_TASK of tdcr_config.h): the variables after the position
 * task's (controller.h, CVR_ROT ..), their checks, and the blocks of
 * orientation.c in the order of Fig. 3 (tdcr_sys.task_blocks):
 *
 *   trajectory(t) and desired orientation(t) -> task controller(p, rot)
 *     -> task IK(psi) -> tendon_map(psi) -> motor(t, q)
 *
 * Not a translation unit of its own: controller.c includes it at its end
 * (its hooks are declared there), so every function stays static.  The
 * checks are those of tdcr_sys.parameters.validate_task_params and of the
 * desired orientations of tdcr_sys.orientation_paths.
 */
#ifndef TDCR_CONTROLLER_TASK_C
#define TDCR_CONTROLLER_TASK_C

#include "orientation.c"

static int task_type(unsigned int vr) {
    if (vr >= CVR_ROT && vr < CVR_TASK) return FMU_REAL;
    if (vr == CVR_TASK || vr == CVR_ORIENTATION) return FMU_INTEGER;
    if (vr == CVR_USE_KO_MATRIX) return FMU_BOOLEAN;
    if (vr >= CVR_DESIRED && vr < CVR_TASK_END) return FMU_REAL;
    return FMU_NONE;
}

static int task_causality(unsigned int vr) {
    if (vr >= CVR_ROT && vr < CVR_E_O) return FMU_INPUT;
    if (vr >= CVR_E_O && vr < CVR_KO) return FMU_OUTPUT;
    if (vr >= CVR_KO && vr < CVR_DESIRED) return FMU_PARAMETER;
    if (vr >= CVR_DESIRED && vr < CVR_TASK_END) return FMU_OUTPUT;
    return FMU_NONE;
}

static double *task_real(FmuModel *m, unsigned int vr) {
    TdcrCtrlParams *par = &m->par;
    /* (first value reference, address of element 0), in vr order */
    struct {
        unsigned int vr;
        double *base;
    } const map[] = {
        {CVR_ROT, m->rot},
        {CVR_E_O, m->e_o},
        {CVR_KO, &par->ko},
        {CVR_KO_MATRIX, par->ko_matrix},
        {CVR_ORIENTATION_WEIGHT, &par->orientation_weight},
        {CVR_ADAPTIVE_DAMPING, &par->adaptive_damping},
        {CVR_POINTING_TARGET, par->pointing_target},
        {CVR_ROTATION0, par->rotation0},
        {CVR_RATE, &par->rate},
        {CVR_TASK, NULL},
    };
    if (vr >= CVR_DESIRED && vr < CVR_TASK_END) return m->desired + (vr - CVR_DESIRED);
    if (vr < CVR_ROT || vr >= CVR_TASK) return NULL;
    size_t i = 0;
    while (map[i + 1].vr <= vr) i++;
    return map[i].base + (vr - map[i].vr);
}

#define TASK_FAIL(...)                         \
    do {                                       \
        snprintf(msg, msg_len, __VA_ARGS__);   \
        return TDCR_ERROR;                     \
    } while (0)

static const char *task_name(int task) {
    return task == TDCR_TASK_POINTING ? "pointing" : (task == TDCR_TASK_POSE ? "pose" : "?");
}

/* tdcr_sys.parameters.validate_task_params: Ko >= 0 (or positive semidefinite), L > 0, ... */
static int check_task_gains(const TdcrCtrlParams *par, char *msg, size_t msg_len) {
    if (par->task != TDCR_CTRL_TASK) {
        TASK_FAIL("task is %d, but this FMU is built for task %d (%s): its variables are that "
                  "task's",
                  par->task, TDCR_CTRL_TASK, task_name(TDCR_CTRL_TASK));
    }
    if (par->use_ko_matrix != 0 && par->use_ko_matrix != 1) {
        TASK_FAIL("use_ko_matrix must be a Boolean, got %d", par->use_ko_matrix);
    }
    if (!(par->ko >= 0.0) || !isfinite(par->ko)) {
        TASK_FAIL("ko must be >= 0 (1/s), got %.17g", par->ko);
    }
    if (par->use_ko_matrix) {
        double sym[3][3], big = 0.0;
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) {
                if (!isfinite(par->ko_matrix[3 * i + j])) {
                    TASK_FAIL("ko_matrix[%d] is not finite", 3 * i + j);
                }
                sym[i][j] = 0.5 * (par->ko_matrix[3 * i + j] + par->ko_matrix[3 * j + i]);
                big = fmax(big, fabs(sym[i][j]));
            }
        }
        double lowest = min_eigenvalue_sym3(sym);
        if (lowest < -1e-12 * fmax(1.0, big)) {
            TASK_FAIL("ko_matrix must be positive semidefinite (its symmetric part's eigenvalues "
                      ">= 0, 1/s); the smallest is %.6g",
                      lowest);
        }
    }
    if (!(par->orientation_weight > 0.0) || !isfinite(par->orientation_weight)) {
        TASK_FAIL("orientation_weight must be > 0 (mm/rad), got %.17g", par->orientation_weight);
    }
    if (!(par->adaptive_damping >= 0.0) || !isfinite(par->adaptive_damping)) {
        TASK_FAIL("adaptive_damping must be >= 0 (mm), got %.17g", par->adaptive_damping);
    }
    return TDCR_OK;
}

/* The desired orientation: PointAt's target, or TurningPose's rotation0 (a rotation) and rate. */
static int check_orientation(const TdcrCtrlParams *par, char *msg, size_t msg_len) {
    if (par->orientation == TDCR_CTRL_POINT_AT) {
        if (TDCR_CTRL_TASK == TDCR_TASK_POSE) {
            TASK_FAIL("orientation = 0 (point at pointing_target) gives a direction; task pose "
                      "needs a frame: orientation = 1 (rotation0, rate)");
        }
        for (int i = 0; i < 3; i++) {
            if (!isfinite(par->pointing_target[i])) {
                TASK_FAIL("pointing_target[%d] is not finite", i);
            }
        }
        return TDCR_OK;
    }
    if (par->orientation != TDCR_CTRL_TURNING) {
        TASK_FAIL("orientation must be 0 (point at pointing_target) or 1 (rotation0 turning at "
                  "rate), got %d",
                  par->orientation);
    }
    if (!isfinite(par->rate)) TASK_FAIL("rate must be finite (rad/s), got %.17g", par->rate);
    const double *r = par->rotation0;
    double worst = 0.0;
    for (int i = 0; i < 9; i++) {
        if (!isfinite(r[i])) TASK_FAIL("rotation0[%d] is not finite", i);
    }
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            double d = r[3 * i] * r[3 * j] + r[3 * i + 1] * r[3 * j + 1] + r[3 * i + 2] * r[3 * j + 2];
            worst = fmax(worst, fabs(d - (i == j ? 1.0 : 0.0)));
        }
    }
    double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                 r[2] * (r[3] * r[7] - r[4] * r[6]);
    if (worst > 1e-6 || det < 0.0) {
        TASK_FAIL("rotation0 must be a rotation matrix (orthonormal, determinant +1; row-major)");
    }
    return TDCR_OK;
}

/* Check the task's parameters and make its blocks' parameters from them. */
static int prepare_task(FmuModel *m, char *msg, size_t msg_len) {
    const TdcrCtrlParams *par = &m->par;
    /* the plant's rotation of orientation.c comes along; the controller takes rot as input */
    (void)tdcr_tip_rotation;
    if (check_task_gains(par, msg, msg_len) != TDCR_OK) return TDCR_ERROR;
    if (check_orientation(par, msg, msg_len) != TDCR_OK) return TDCR_ERROR;
    TdcrTaskParams *tp = &m->task;
    memset(tp, 0, sizeof *tp);
    tp->task = TDCR_CTRL_TASK;
    tp->ko_scalar = !par->use_ko_matrix;
    if (par->use_ko_matrix) {
        memcpy(tp->ko, par->ko_matrix, sizeof tp->ko);
    } else {
        tp->ko[0] = par->ko;
    }
    tp->orientation_weight = par->orientation_weight;
    tp->adaptive_damping = par->adaptive_damping;
    TdcrOrientation *o = &m->orient;
    memset(o, 0, sizeof *o);
    if (par->orientation == TDCR_CTRL_POINT_AT) {
        o->kind = TDCR_ORIENT_POINT_AT;
        memcpy(o->target, par->pointing_target, sizeof o->target);
    } else {
        o->kind = TDCR_ORIENT_TURNING;
        memcpy(o->rotation0, par->rotation0, sizeof o->rotation0);
        o->rate = par->rate;
    }
    return TDCR_OK;
}

/* The blocks' outputs at time t for the current inputs (fmu_update of an orientation task). */
static int task_update(FmuModel *m, double t, char *msg, size_t msg_len) {
    double p_d[3], v_d[3], desired[9], w_d[3], v_cmd[3], e[3], w_cmd[3], e_o[3];
    double psi_dot[TDCR_NPSI], q_dot_cmd[TDCR_NQ], q_dot[TDCR_NQ], omega[TDCR_NQ], hold[TDCR_NQ];
    if (tdcr_trajectory(&m->traj, t, p_d, v_d) != TDCR_OK) {
        TASK_FAIL("the path ends at t = %.17g s (trajectory_end = 0, error); asked for t = %.17g "
                  "s: shorten the run or set trajectory_end = 1 (hold)",
                  m->traj.knots[m->traj.n_knots - 1], t);
    }
    if (tdcr_desired_orientation(&m->traj, &m->orient, TDCR_CTRL_TASK, t, desired, w_d) !=
        TDCR_OK) {
        TASK_FAIL("no desired orientation at t = %.17g s: the path reaches its pointing target "
                  "(%.17g, %.17g, %.17g) mm",
                  t, m->orient.target[0], m->orient.target[1], m->orient.target[2]);
    }
    tdcr_task_controller(&m->ctrl, &m->task, p_d, v_d, desired, w_d, m->p, m->rot, v_cmd, e,
                         w_cmd, e_o);
    tdcr_task_ik(&m->geom, &m->ik, &m->task, v_cmd, w_cmd, m->psi, psi_dot);
    tdcr_tendon_map(&m->geom, psi_dot, m->psi, q_dot_cmd);
    tdcr_motor(&m->motor, t, q_dot_cmd, m->q, q_dot, omega, hold);
    struct {
        const char *name;
        const double *v;
        int n;
    } const out[] = {
        {"p_d", p_d, 3},
        {"v_d", v_d, 3},
        {TDCR_CTRL_NDESIRED == 3 ? "dir_d" : "rot_d", desired, TDCR_CTRL_NDESIRED},
        {"w_d", w_d, 3},
        {"e", e, 3},
        {"v_cmd", v_cmd, 3},
        {"w_cmd", w_cmd, 3},
        {"e_o", e_o, 3},
        {"psi_dot", psi_dot, TDCR_NPSI},
        {"q_dot_cmd", q_dot_cmd, TDCR_NQ},
        {"q_dot", q_dot, TDCR_NQ},
        {"omega", omega, TDCR_NQ},
    };
    for (size_t k = 0; k < sizeof out / sizeof out[0]; k++) {
        int i = first_bad(out[k].v, out[k].n);
        if (i >= 0) {
            TASK_FAIL("signal %s[%d] is not finite (%g) at t = %.17g s", out[k].name, i,
                      out[k].v[i], t);
        }
    }
    memcpy(m->p_d, p_d, sizeof p_d);
    memcpy(m->e, e, sizeof e);
    memcpy(m->q_dot_cmd, q_dot_cmd, sizeof q_dot_cmd);
    memcpy(m->q_dot, q_dot, sizeof q_dot);
    memcpy(m->omega, omega, sizeof omega);
    memcpy(m->hold, hold, sizeof hold);
    memcpy(m->e_o, e_o, sizeof e_o);
    memcpy(m->desired, desired, sizeof(double) * TDCR_CTRL_NDESIRED);
    m->outputs_valid = 1;
    m->out_time = t;
    return TDCR_OK;
}

#undef TASK_FAIL

#endif /* TDCR_CONTROLLER_TASK_C */
