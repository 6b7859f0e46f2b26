/*
 * The shared library "tdcr_blocks": the controller-side blocks of blocks.c
 * (and the kinematics they use) callable from Python through ctypes
 * (tdcr_sys/compiled/blocks.py), for the tests that hold them equal to the
 * Python blocks and for anyone who wants one block in C.
 *
 * The one translation unit of the library: it includes kinematics.c and
 * blocks.c, whose functions are static, and exports thin wrappers only
 * (built with -fvisibility=hidden, so each export says so).  Every wrapper
 * takes N inputs per call, contiguous row after row: thousands of random
 * cases then cost one ctypes call, not thousands.  The layout probes at the
 * end give the sizes and offsets the compiler chose for every struct of
 * blocks.h and model.h, so that tdcr_sys/compiled/structs.py is checked
 * against C, not against itself.
 */
#include <stddef.h>

#include "kinematics.c"
#include "blocks.c"
#include "orientation.c"

#if defined(__GNUC__)
#define TDCR_API __attribute__((visibility("default")))
#else
#define TDCR_API
#endif

/* Bumped when a signature below changes, so a stale library is noticed. */
#define TDCR_BLOCKS_API_VERSION 2

TDCR_API int tdcr_blocks_api_version(void) { return TDCR_BLOCKS_API_VERSION; }

/* bending_functions: out[5 i ..] = f1, f2, df1, df2, vc of t[i]. */
TDCR_API void tdcr_bending_batch(int n, const double *t, double *out) {
    for (int i = 0; i < n; i++) {
        double *o = &out[5 * i];
        bending_functions(t[i], &o[0], &o[1], &o[2], &o[3], &o[4]);
    }
}

/* Robot._chain(psi, True): tip (3) and the task Jacobian J (3 x 6, row-major) per psi. */
TDCR_API void tdcr_chain_batch(const double *S, int n, const double *psi, double *tip,
                               double *jac) {
    for (int i = 0; i < n; i++) {
        double cols[TDCR_NPSI][3];
        tdcr_chain(S, &psi[TDCR_NPSI * i], &tip[3 * i], jac != NULL ? cols : NULL);
        if (jac == NULL) continue;
        for (int r = 0; r < 3; r++) {
            for (int c = 0; c < TDCR_NPSI; c++) jac[(3 * i + r) * TDCR_NPSI + c] = cols[c][r];
        }
    }
}

/* The plant's tip and tendon map (model.c's TdcrParams) per psi. */
TDCR_API void tdcr_tip_batch(const TdcrParams *par, int n, const double *psi, double *p) {
    for (int i = 0; i < n; i++) tdcr_tip(par, &psi[TDCR_NPSI * i], &p[3 * i]);
}

TDCR_API void tdcr_tendon_lengths_batch(const TdcrParams *par, int n, const double *psi,
                                        double *q) {
    for (int i = 0; i < n; i++) tdcr_tendon_lengths(par, &psi[TDCR_NPSI * i], &q[TDCR_NQ * i]);
}

/* blocks.pseudo_inverse_apply per (J (3 x 6 row-major), w (3)). */
TDCR_API void tdcr_pseudo_inverse_batch(int n, const double *jac, const double *w,
                                        double damping, double *out) {
    for (int i = 0; i < n; i++) {
        pseudo_inverse_apply((const double(*)[TDCR_NPSI]) & jac[3 * TDCR_NPSI * i], &w[3 * i],
                             damping, &out[TDCR_NPSI * i]);
    }
}

/* The Jacobi-SVD pseudo-inverse alone (the fallback at rank loss), per (J, w). */
TDCR_API void tdcr_pinv_svd_batch(int n, const double *jac, const double *w, double *out) {
    for (int i = 0; i < n; i++) {
        pinv_apply_svd((const double(*)[TDCR_NPSI]) & jac[3 * TDCR_NPSI * i], &w[3 * i],
                       &out[TDCR_NPSI * i]);
    }
}

/* tdcr_trajectory per t; status[i] TDCR_OK or TDCR_ERROR (then p_d, v_d are NaN). */
TDCR_API void tdcr_trajectory_batch(const TdcrTrajectory *tr, int n, const double *t,
                                    double *p_d, double *v_d, int *status) {
    for (int i = 0; i < n; i++) {
        status[i] = tdcr_trajectory(tr, t[i], &p_d[3 * i], &v_d[3 * i]);
        if (status[i] != TDCR_OK) {
            for (int a = 0; a < 3; a++) p_d[3 * i + a] = v_d[3 * i + a] = NAN;
        }
    }
}

TDCR_API void tdcr_controller_batch(const TdcrControllerParams *c, int n, const double *p_d,
                                    const double *v_d, const double *p, double *v_cmd,
                                    double *e) {
    for (int i = 0; i < n; i++) {
        tdcr_controller(c, &p_d[3 * i], &v_d[3 * i], &p[3 * i], &v_cmd[3 * i], &e[3 * i]);
    }
}

TDCR_API void tdcr_ik_batch(const TdcrGeometry *g, const TdcrIkParams *ik, int n,
                            const double *v_cmd, const double *psi, double *psi_dot) {
    for (int i = 0; i < n; i++) {
        tdcr_ik(g, ik, &v_cmd[3 * i], &psi[TDCR_NPSI * i], &psi_dot[TDCR_NPSI * i]);
    }
}

TDCR_API void tdcr_tendon_map_batch(const TdcrGeometry *g, int n, const double *psi_dot,
                                    const double *psi, double *q_dot_cmd) {
    for (int i = 0; i < n; i++) {
        tdcr_tendon_map(g, &psi_dot[TDCR_NPSI * i], &psi[TDCR_NPSI * i], &q_dot_cmd[TDCR_NQ * i]);
    }
}

TDCR_API void tdcr_disturbance_batch(const TdcrMotorParams *mp, int n, const double *t,
                                     double *delta) {
    for (int i = 0; i < n; i++) tdcr_disturbance(mp, t[i], &delta[TDCR_NQ * i]);
}

TDCR_API void tdcr_motor_batch(const TdcrMotorParams *mp, int n, const double *t,
                               const double *q_dot_cmd, const double *q, double *q_dot,
                               double *omega, double *hold) {
    for (int i = 0; i < n; i++) {
        tdcr_motor(mp, t[i], &q_dot_cmd[TDCR_NQ * i], &q[TDCR_NQ * i], &q_dot[TDCR_NQ * i],
                   &omega[TDCR_NQ * i], &hold[TDCR_NQ * i]);
    }
}

/* ------------------------------------------------- orientation (orientation.c) */

/* tdcr_rotation_log per 3x3 rotation (row-major). */
TDCR_API void tdcr_rotation_log_batch(int n, const double *rot, double *out) {
    for (int i = 0; i < n; i++) {
        tdcr_rotation_log((const double(*)[3]) & rot[9 * i], &out[3 * i]);
    }
}

/* tdcr_pose_chain per psi: rotation (9), tip (3), J (3 x 6) and J_w (3 x 6), row-major. */
TDCR_API void tdcr_pose_chain_batch(const double *S, int n, const double *psi, double *rot,
                                    double *tip, double *jac, double *ang) {
    for (int i = 0; i < n; i++) {
        double r[3][3], cols[TDCR_NPSI][3], wcols[TDCR_NPSI][3];
        tdcr_pose_chain(S, &psi[TDCR_NPSI * i], r, &tip[3 * i], cols, wcols);
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) rot[9 * i + 3 * a + b] = r[a][b];
            for (int c = 0; c < TDCR_NPSI; c++) {
                jac[(3 * i + a) * TDCR_NPSI + c] = cols[c][a];
                ang[(3 * i + a) * TDCR_NPSI + c] = wcols[c][a];
            }
        }
    }
}

/* tdcr_tip_rotation per psi (the plant's rot output), row-major. */
TDCR_API void tdcr_tip_rotation_batch(const double *S, int n, const double *psi, double *rot) {
    for (int i = 0; i < n; i++) tdcr_tip_rotation(S, &psi[TDCR_NPSI * i], (double(*)[3]) & rot[9 * i]);
}

/* Case i of a batch of k x 6 matrices (row-major) and k-vectors, copied out. */
static void batch_case(int k, int i, const double *jac, const double *w,
                       double rows[TDCR_MAXROWS][TDCR_NPSI], double wi[6]) {
    for (int r = 0; r < k; r++) {
        for (int c = 0; c < TDCR_NPSI; c++) rows[r][c] = jac[(k * i + r) * TDCR_NPSI + c];
        wi[r] = w[k * i + r];
    }
}

/* task_inverse_apply per (J (k x 6 row-major), w (k)), k <= 6. */
TDCR_API void tdcr_task_inverse_batch(int n, int k, const double *jac, const double *w,
                                      double damping, double adaptive, double *out) {
    if (k < 1 || k > TDCR_MAXROWS) return;
    for (int i = 0; i < n; i++) {
        double rows[TDCR_MAXROWS][TDCR_NPSI], wi[6];
        batch_case(k, i, jac, w, rows, wi);
        task_inverse_apply(k, (const double(*)[TDCR_NPSI])rows, wi, damping, adaptive,
                           &out[TDCR_NPSI * i]);
    }
}

/* The Jacobi-SVD pseudo-inverse of k rows alone, per (J, w). */
TDCR_API void tdcr_pinv_svd_k_batch(int n, int k, const double *jac, const double *w,
                                    double *out) {
    if (k < 1 || k > TDCR_MAXROWS) return;
    for (int i = 0; i < n; i++) {
        double rows[TDCR_MAXROWS][TDCR_NPSI], wi[6];
        batch_case(k, i, jac, w, rows, wi);
        pinv_apply_svd_k(k, (const double(*)[TDCR_NPSI])rows, wi, &out[TDCR_NPSI * i]);
    }
}

/*
 * tdcr_desired_orientation per t: orient (3 for pointing, 9 for pose) and w_d;
 * status[i] TDCR_OK or TDCR_ERROR (then both are NaN).
 */
TDCR_API void tdcr_orientation_batch(const TdcrTrajectory *tr, const TdcrOrientation *o, int task,
                                     int n, const double *t, double *orient, double *w_d,
                                     int *status) {
    const int size = task == TDCR_TASK_POSE ? 9 : 3;
    for (int i = 0; i < n; i++) {
        status[i] = tdcr_desired_orientation(tr, o, task, t[i], &orient[size * i], &w_d[3 * i]);
        if (status[i] != TDCR_OK) {
            for (int a = 0; a < size; a++) orient[size * i + a] = NAN;
            for (int a = 0; a < 3; a++) w_d[3 * i + a] = NAN;
        }
    }
}

TDCR_API void tdcr_task_controller_batch(const TdcrControllerParams *c, const TdcrTaskParams *tp,
                                         int n, const double *p_d, const double *v_d,
                                         const double *orient_d, const double *w_d,
                                         const double *p, const double *rot, double *v_cmd,
                                         double *e, double *w_cmd, double *e_o) {
    const int size = tp->task == TDCR_TASK_POSE ? 9 : 3;
    for (int i = 0; i < n; i++) {
        tdcr_task_controller(c, tp, &p_d[3 * i], &v_d[3 * i], &orient_d[size * i], &w_d[3 * i],
                             &p[3 * i], &rot[9 * i], &v_cmd[3 * i], &e[3 * i], &w_cmd[3 * i],
                             &e_o[3 * i]);
    }
}

TDCR_API void tdcr_task_ik_batch(const TdcrGeometry *g, const TdcrIkParams *ik,
                                 const TdcrTaskParams *tp, int n, const double *v_cmd,
                                 const double *w_cmd, const double *psi, double *psi_dot) {
    for (int i = 0; i < n; i++) {
        tdcr_task_ik(g, ik, tp, &v_cmd[3 * i], &w_cmd[3 * i], &psi[TDCR_NPSI * i],
                     &psi_dot[TDCR_NPSI * i]);
    }
}

/* ---------------------------------------------------------- layout probes */

typedef struct {
    const char *type;
    const char *field; /* "" for the size of the type itself */
    size_t value;
} TdcrLayout;

#define TDCR_SIZE(T) {#T, "", sizeof(T)}
#define TDCR_FIELD(T, f) {#T, #f, offsetof(T, f)}

static const TdcrLayout tdcr_layout[] = {
    TDCR_SIZE(TdcrTrajectory),
    TDCR_FIELD(TdcrTrajectory, kind),
    TDCR_FIELD(TdcrTrajectory, radius),
    TDCR_FIELD(TdcrTrajectory, period),
    TDCR_FIELD(TdcrTrajectory, z),
    TDCR_FIELD(TdcrTrajectory, drop),
    TDCR_FIELD(TdcrTrajectory, point),
    TDCR_FIELD(TdcrTrajectory, n_knots),
    TDCR_FIELD(TdcrTrajectory, knots),
    TDCR_FIELD(TdcrTrajectory, coefs),
    TDCR_FIELD(TdcrTrajectory, first),
    TDCR_FIELD(TdcrTrajectory, last),
    TDCR_FIELD(TdcrTrajectory, hold_end),
    TDCR_SIZE(TdcrGeometry),
    TDCR_FIELD(TdcrGeometry, S),
    TDCR_FIELD(TdcrGeometry, d),
    TDCR_FIELD(TdcrGeometry, hole_cos),
    TDCR_FIELD(TdcrGeometry, hole_sin),
    TDCR_SIZE(TdcrControllerParams),
    TDCR_FIELD(TdcrControllerParams, kp_scalar),
    TDCR_FIELD(TdcrControllerParams, kp),
    TDCR_SIZE(TdcrIkParams),
    TDCR_FIELD(TdcrIkParams, k0),
    TDCR_FIELD(TdcrIkParams, psi0),
    TDCR_FIELD(TdcrIkParams, damping),
    TDCR_FIELD(TdcrIkParams, objective),
    TDCR_SIZE(TdcrMotorParams),
    TDCR_FIELD(TdcrMotorParams, omega_max),
    TDCR_FIELD(TdcrMotorParams, pulley_radius),
    TDCR_FIELD(TdcrMotorParams, has_disturbance),
    TDCR_FIELD(TdcrMotorParams, dist_amplitude),
    TDCR_FIELD(TdcrMotorParams, dist_weights),
    TDCR_FIELD(TdcrMotorParams, dist_frequency),
    TDCR_FIELD(TdcrMotorParams, dist_phase),
    TDCR_FIELD(TdcrMotorParams, compensation),
    TDCR_FIELD(TdcrMotorParams, hold),
    TDCR_FIELD(TdcrMotorParams, saturation),
    TDCR_FIELD(TdcrMotorParams, lo),
    TDCR_FIELD(TdcrMotorParams, hi),
    TDCR_SIZE(TdcrParams),
    TDCR_FIELD(TdcrParams, S),
    TDCR_FIELD(TdcrParams, d),
    TDCR_FIELD(TdcrParams, gamma),
    TDCR_FIELD(TdcrParams, theta_max),
    TDCR_FIELD(TdcrParams, psi_s),
    TDCR_SIZE(TdcrModel),
    TDCR_FIELD(TdcrModel, par),
    TDCR_FIELD(TdcrModel, solve),
    TDCR_FIELD(TdcrModel, lo),
    TDCR_FIELD(TdcrModel, hi),
    TDCR_FIELD(TdcrModel, q),
    TDCR_FIELD(TdcrModel, q_dot),
    TDCR_FIELD(TdcrModel, p),
    TDCR_FIELD(TdcrModel, psi),
    TDCR_FIELD(TdcrModel, past_limit),
    TDCR_SIZE(TdcrOrientation),
    TDCR_FIELD(TdcrOrientation, kind),
    TDCR_FIELD(TdcrOrientation, target),
    TDCR_FIELD(TdcrOrientation, rotation0),
    TDCR_FIELD(TdcrOrientation, rate),
    TDCR_FIELD(TdcrOrientation, directions),
    TDCR_SIZE(TdcrTaskParams),
    TDCR_FIELD(TdcrTaskParams, task),
    TDCR_FIELD(TdcrTaskParams, ko_scalar),
    TDCR_FIELD(TdcrTaskParams, ko),
    TDCR_FIELD(TdcrTaskParams, orientation_weight),
    TDCR_FIELD(TdcrTaskParams, adaptive_damping),
};

/*
 * Entry i of the layout table: 1 and its type, field ("" for the type's
 * size) and value; 0 past the end.
 */
TDCR_API int tdcr_blocks_layout(int i, const char **type, const char **field, size_t *value) {
    if (i < 0 || (size_t)i >= sizeof tdcr_layout / sizeof tdcr_layout[0]) return 0;
    *type = tdcr_layout[i].type;
    *field = tdcr_layout[i].field;
    *value = tdcr_layout[i].value;
    return 1;
}
