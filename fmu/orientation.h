/*
 * TDCR orientation tasks in C: the types here, the functions in
 * orientation.c, each a mirror of tdcr_sys/orientation.py, so3.py,
 * orientation_paths.py and task_blocks.py operation by operation (as
 * blocks.c mirrors blocks.py).
 *
 * Not shipped in an FMU yet: tdcr_blocks (blocks_api.c) includes
 * orientation.c after kinematics.c and blocks.c, so that the tests hold it
 * equal to Python.  Sizes are the paper's robot (model.h).
 */
#ifndef TDCR_ORIENTATION_H
#define TDCR_ORIENTATION_H

#include "blocks.h"

/* Tasks (tdcr_sys.parameters.TASKS). */
#define TDCR_TASK_POSITION 0
#define TDCR_TASK_POINTING 1
#define TDCR_TASK_POSE 2

/* Desired orientations (tdcr_sys.orientation_paths). */
#define TDCR_ORIENT_NONE 0
#define TDCR_ORIENT_POINT_AT 1   /* PointAt: target                               */
#define TDCR_ORIENT_TURNING 2    /* TurningPose: rotation0, rate                  */
#define TDCR_ORIENT_DIRECTIONS 3 /* OrientedWaypoints: a spline of unit directions */

/*
 * The desired orientation along a path; its positions are the path's own
 * TdcrTrajectory.  For TDCR_ORIENT_DIRECTIONS, `directions` is the cubic
 * spline of the waypoints' unit directions (a TDCR_TRAJ_SPLINE whose
 * "points" are directions), evaluated as positions are.
 */
typedef struct {
    int kind;                  /* TDCR_ORIENT_* */
    double target[3];          /* point at: the target, mm */
    double rotation0[9];       /* turning: R0 row-major */
    double rate;               /* turning: rad/s */
    TdcrTrajectory directions; /* directions: the spline */
} TdcrOrientation;

/* The orientation tasks' parameters (tdcr_sys.parameters.TASK_PARAMS). */
typedef struct {
    int task;                  /* TDCR_TASK_* */
    int ko_scalar;             /* 1: Ko = ko[0] I, 0: the 3x3 matrix */
    double ko[9];              /* Ko row-major, 1/s */
    double orientation_weight; /* L, mm/rad (the model's total length for Python's None) */
    double adaptive_damping;   /* largest adaptive damping, mm */
} TdcrTaskParams;

/*
 * The functions of orientation.c (static):
 *
 * void tdcr_rotation_log(const double r[3][3], double out[3]);       so3._log
 * void tdcr_tip_rotation(const double S[TDCR_NSEG], const double psi[TDCR_NPSI],
 *                        double rot[3][3]);                          the chain's rotation
 * void tdcr_pose_chain(const double S[TDCR_NSEG], const double psi[TDCR_NPSI],
 *                      double rot[3][3], double tip[3], double cols[TDCR_NPSI][3],
 *                      double wcols[TDCR_NPSI][3]);                  orientation.pose_chain
 * int  tdcr_desired_orientation(const TdcrTrajectory *tr, const TdcrOrientation *o,
 *                               int task, double t, double *orient, double w_d[3]);
 *        the trajectory block's dir_d (3, pointing) or rot_d (9, pose) and w_d;
 *        TDCR_OK or TDCR_ERROR (path ended, target reached, no rotation).
 * void tdcr_task_controller(const TdcrControllerParams *c, const TdcrTaskParams *tp,
 *                           const double p_d[3], const double v_d[3], const double *orient_d,
 *                           const double w_d[3], const double p[3], const double rot[9],
 *                           double v_cmd[3], double e[3], double w_cmd[3], double e_o[3]);
 * void task_inverse_apply(int k, const double rows[6][TDCR_NPSI], const double w[6],
 *                         double damping, double adaptive, double out[TDCR_NPSI]);
 * void tdcr_task_ik(const TdcrGeometry *g, const TdcrIkParams *ik, const TdcrTaskParams *tp,
 *                   const double v_cmd[3], const double w_cmd[3], const double psi[TDCR_NPSI],
 *                   double psi_dot[TDCR_NPSI]);
 */

#endif /* TDCR_ORIENTATION_H */
