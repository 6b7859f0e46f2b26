/*
 * TDCR controller side of Fig. 3 in C: the trajectory, the P controller,
 * the null-space IK, the tendon map and the motor (saturation, hold,
 * disturbance).  The types here; the functions in blocks.c, each a mirror
 * of its block in tdcr_sys/blocks.py (and the kinematics of robot.py)
 * operation by operation, so that the outputs are equal bit for bit where
 * the operations are the same.  Python stays the readable reference.
 *
 * Like model.c, blocks.c is not a translation unit of its own: the
 * controller FMU's glue and the compiled engine (engine.c) include it, so
 * that its functions stay static.  Sizes are the paper's robot: 3 segments
 * of 3 tendons (model.h).
 */
#ifndef TDCR_BLOCKS_H
#define TDCR_BLOCKS_H

#include "model.h"

/* Trajectory kinds (tdcr_sys.scenarios). */
#define TDCR_TRAJ_CIRCLE 0 /* Circle: radius, period, z          */
#define TDCR_TRAJ_SPIRAL 1 /* Spiral: radius, period, z (= z0), drop */
#define TDCR_TRAJ_POINT 2  /* StaticPoint: point                  */
#define TDCR_TRAJ_SPLINE 3 /* WaypointTrajectory: a cubic spline  */

/* IK null-space objectives (tdcr_sys.parameters.IK_OBJECTIVES). */
#define TDCR_OBJ_PAPER 0
#define TDCR_OBJ_MIN_BENDING 1

/* Motor saturations (tdcr_sys.parameters.SATURATIONS). */
#define TDCR_SAT_CLIP 0
#define TDCR_SAT_SCALE 1

/*
 * A desired path.  The spline is scipy's CubicSpline of the waypoints as a
 * piecewise polynomial (PPoly): knots x[0..n-1] (s, strictly increasing)
 * and coefficients c[k][i][a] of (t - x[i])^(3-k) on [x[i], x[i+1]) for
 * axis a, stored C-contiguous as coefs[(k * (n - 1) + i) * 3 + a].
 * Before x[0] the first waypoint is held with zero velocity; after x[n-1]
 * the last one (hold_end = 1) or the path has ended (hold_end = 0: asking
 * for such a t is an error, as WaypointTrajectory(end="error")).
 */
typedef struct {
    int kind;              /* TDCR_TRAJ_* */
    double radius;         /* circle, spiral: R, mm */
    double period;         /* circle, spiral: T, s */
    double z;              /* circle: height; spiral: start height z0, mm */
    double drop;           /* spiral: factor of the height term, mm/rad */
    double point[3];       /* point: the target, mm */
    int n_knots;           /* spline: number of waypoints n (>= 2) */
    const double *knots;   /* spline: (n,) s */
    const double *coefs;   /* spline: (4, n - 1, 3), see above */
    double first[3];       /* spline: first waypoint, mm */
    double last[3];        /* spline: last waypoint, mm */
    int hold_end;          /* spline: 1 hold the last point, 0 end there */
} TdcrTrajectory;

/*
 * The controller's kinematic model (tdcr_sys.loop.closed_loop's
 * model_robot; the plant's robot when the model is perfect).
 */
typedef struct {
    double S[TDCR_NSEG];      /* segment arc lengths, mm */
    double d;                 /* tendon hole circle radius, mm */
    double hole_cos[TDCR_NQ]; /* cos(gamma_kj) at [3k+j], as Robot._hole_cs */
    double hole_sin[TDCR_NQ]; /* sin(gamma_kj) at [3k+j] */
} TdcrGeometry;

/* Controller (eqs. 11-12): v_cmd = v_d + Kp (p_d - p). */
typedef struct {
    int kp_scalar;  /* 1: Kp = kp[0] I (a float kp), 0: the 3x3 matrix */
    double kp[9];   /* Kp row-major, 1/s */
} TdcrControllerParams;

/* Smallest positive damping, mm (tdcr_sys.parameters.MIN_DAMPING): below it
 * lambda^2 underflows and the damped solve divides by zero at the straight pose. */
#define TDCR_MIN_DAMPING 1e-100

/* IK (eq. 11): psi_dot = k0 z + J# (v_cmd - k0 J z). */
typedef struct {
    double k0;               /* null-space gain, 1/s (>= 0) */
    double psi0[TDCR_NPSI];  /* null-space target, rad (zeros for Python's None) */
    double damping;          /* damped-least-squares lambda, mm (0 = Moore-Penrose) */
    int objective;           /* TDCR_OBJ_* */
} TdcrIkParams;

/* Motor (eq. 15) with the disturbance delta_kj = a_k w_kj sin(f t + phase). */
typedef struct {
    double omega_max;              /* rad/s (> 0) */
    double pulley_radius;          /* r, mm (> 0) */
    int has_disturbance;           /* 0: Python's dist_amplitude None (delta = 0) */
    double dist_amplitude[TDCR_NSEG]; /* a_k, mm/s */
    double dist_weights[TDCR_NQ];  /* w_kj at [3k+j] (all 1 for Python's None) */
    double dist_frequency;         /* rad/s */
    double dist_phase;             /* rad */
    double compensation;           /* 0..1: delta_hat = compensation * delta */
    int hold;                      /* 1: hold a tendon at its length limit */
    int saturation;                /* TDCR_SAT_* */
    double lo[TDCR_NQ], hi[TDCR_NQ]; /* the plant's tendon length limits (eq. 16), mm */
} TdcrMotorParams;

/*
 * The functions of blocks.c (static; outputs are arrays the caller owns):
 *
 * int  tdcr_trajectory(const TdcrTrajectory *tr, double t,
 *                      double p_d[3], double v_d[3]);
 *        TDCR_OK, or TDCR_ERROR when the path has ended before t.
 *        (Also TDCR_ERROR for t = NaN, an unknown kind or a spline without
 *        knots; p_d and v_d are then not written.)
 * void tdcr_controller(const TdcrControllerParams *c, const double p_d[3],
 *                      const double v_d[3], const double p[3],
 *                      double v_cmd[3], double e[3]);
 * void tdcr_ik(const TdcrGeometry *g, const TdcrIkParams *ik,
 *              const double v_cmd[3], const double psi[TDCR_NPSI],
 *              double psi_dot[TDCR_NPSI]);
 * void tdcr_ik_with_jacobian(const TdcrIkParams *ik, const double v_cmd[3],
 *                            const double psi[TDCR_NPSI],
 *                            const double cols[TDCR_NPSI][3], double psi_dot[TDCR_NPSI]);
 *        tdcr_ik on the Jacobian of tdcr_chain(g->S, psi, tip, cols): the same
 *        bits, one chain for the tip and the Jacobian when the controller's
 *        model is the plant's robot.
 * void tdcr_tendon_map(const TdcrGeometry *g, const double psi_dot[TDCR_NPSI],
 *                      const double psi[TDCR_NPSI], double q_dot_cmd[TDCR_NQ]);
 * void tdcr_disturbance(const TdcrMotorParams *mp, double t, double delta[TDCR_NQ]);
 * void tdcr_motor(const TdcrMotorParams *mp, double t,
 *                 const double q_dot_cmd[TDCR_NQ], const double q[TDCR_NQ],
 *                 double q_dot[TDCR_NQ], double omega[TDCR_NQ], double hold[TDCR_NQ]);
 *
 * blocks.c includes kinematics.c (the plant's too), which has, as robot.py:
 *
 * void bending_functions(double t, double *f1, double *f2, double *df1,
 *                        double *df2, double *vc);   df1, df2 may be NULL
 * void tdcr_chain(const double S[TDCR_NSEG], const double psi[TDCR_NPSI],
 *                 double tip[3], double cols[TDCR_NPSI][3]);
 *        Robot._chain: the tip and, unless cols is NULL, the task Jacobian
 *        by columns (cols[c][r] = J[r][c]).
 * void tdcr_tip(const TdcrParams *par, const double psi[TDCR_NPSI], double p[3]);
 * void tdcr_tendon_lengths(const TdcrParams *par, const double psi[TDCR_NPSI],
 *                          double q[TDCR_NQ]);
 *
 * fmu/blocks_api.c is the shared library "tdcr_blocks" of these functions
 * for ctypes (tdcr_sys/compiled/blocks.py).
 */

#endif /* TDCR_BLOCKS_H */
