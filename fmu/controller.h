/*
 * TDCR controller FMU: the five controller-side blocks of Fig. 3
 * (trajectory -> controller -> IK -> tendon map -> motor, blocks.c) as one
 * discrete controller.  Inputs are the plant's outputs p, psi, q; the
 * outputs are the motors' tendon rates q_dot (what the plant FMU takes)
 * and the loop signals p_d, e, q_dot_cmd, omega, hold of
 * tdcr_sys.loop.LOOP_OUTPUTS.  No state: at a communication point t the
 * outputs are the blocks' outputs at time t for the inputs set now (direct
 * feedthrough).
 *
 * The types and value references here; the model hooks of the shared FMI
 * glue (fmi2.c, fmi3.c) in controller.c.  No FMI type in this file.
 *
 * A controller FMU of an orientation task (task "pointing" or "pose":
 * tdcr_config.h defines TDCR_CTRL_TASK, 1 or 2, and TDCR_CTRL_NDESIRED, 3
 * or 9) has the variables of controller_task.c after the position task's:
 * the measured tip rotation rot in, the orientation error e_o and the
 * desired orientation dir_d or rot_d out, the orientation parameters.
 */
#ifndef TDCR_CONTROLLER_H
#define TDCR_CONTROLLER_H

#include "blocks.h"
#include "tdcr_config.h"

#ifndef TDCR_CTRL_TASK
#define TDCR_CTRL_TASK 0 /* the position task (TDCR_TASK_POSITION of orientation.h) */
#endif
#if TDCR_CTRL_TASK
#include "orientation.h"
#endif

/* Waypoints as parameter arrays (waypoint_t/x/y/z[0..31]) and in the resource file. */
#define TDCR_MAX_WAYPOINTS 32
#define TDCR_MAX_FILE_WAYPOINTS 4096
#define TDCR_WAYPOINT_FILE "waypoints.csv" /* in the FMU's resources/ */

/* Values of the Integer parameter "trajectory" (the kinds of blocks.h plus the file). */
#define TDCR_PATH_CIRCLE 0
#define TDCR_PATH_SPIRAL 1
#define TDCR_PATH_POINT 2
#define TDCR_PATH_WAYPOINTS 3      /* the waypoint_* parameter arrays */
#define TDCR_PATH_WAYPOINT_FILE 4  /* resources/waypoints.csv */

/* Values of "trajectory_end" (tdcr_sys.scenarios.TRAJECTORY_ENDS). */
#define TDCR_END_ERROR 0
#define TDCR_END_HOLD 1

/*
 * Value references, contiguous from 0, Real variables first, then the
 * Integer and the Boolean parameters.  tdcr_sys/fmi/description.py makes
 * modelDescription.xml from the same layout and refuses to build when the
 * two disagree (CVR_* macros), so edit both together.
 */
#define CVR_P 0                /* p[0..2]            input, mm             */
#define CVR_PSI 3              /* psi[0..5]          input, rad            */
#define CVR_Q 9                /* q[0..8]            input, mm             */
#define CVR_Q_DOT 18           /* q_dot[0..8]        output, mm/s          */
#define CVR_P_D 27             /* p_d[0..2]          output, mm            */
#define CVR_E 30               /* e[0..2]            output, mm            */
#define CVR_Q_DOT_CMD 33       /* q_dot_cmd[0..8]    output, mm/s          */
#define CVR_OMEGA 42           /* omega[0..8]        output, rad/s         */
#define CVR_HOLD 51            /* hold[0..8]         output, 1 = held      */
#define CVR_KP 60              /* kp                 parameter, 1/s        */
#define CVR_KP_MATRIX 61       /* kp_matrix[0..8]    parameter, 1/s        */
#define CVR_K0 70              /* k0                 parameter, 1/s        */
#define CVR_PSI0 71            /* psi0[0..5]         parameter, rad        */
#define CVR_DAMPING 77         /* damping            parameter, mm         */
#define CVR_OMEGA_MAX 78       /* omega_max          parameter, rad/s      */
#define CVR_PULLEY_RADIUS 79   /* pulley_radius      parameter, mm         */
#define CVR_DIST_AMPLITUDE 80  /* dist_amplitude[0..2] parameter, mm/s     */
#define CVR_DIST_WEIGHTS 83    /* dist_weights[0..8] parameter             */
#define CVR_DIST_FREQUENCY 92  /* dist_frequency     parameter, rad/s      */
#define CVR_DIST_PHASE 93      /* dist_phase         parameter, rad        */
#define CVR_COMPENSATION 94    /* compensation       parameter, 0..1       */
#define CVR_S 95               /* S[0..2]            parameter, mm         */
#define CVR_D 98               /* d                  parameter, mm         */
#define CVR_GAMMA 99           /* gamma[0..8]        parameter, rad        */
#define CVR_THETA_MAX 108      /* theta_max          parameter, rad        */
#define CVR_RADIUS 109         /* radius             parameter, mm         */
#define CVR_PERIOD 110         /* period             parameter, s          */
#define CVR_Z 111              /* z (spiral: z0)     parameter, mm         */
#define CVR_DROP 112           /* drop               parameter, mm/rad     */
#define CVR_POINT 113          /* point[0..2]        parameter, mm         */
#define CVR_WAYPOINT_T 116     /* waypoint_t[0..31]  parameter, s          */
#define CVR_WAYPOINT_X 148     /* waypoint_x[0..31]  parameter, mm         */
#define CVR_WAYPOINT_Y 180     /* waypoint_y[0..31]  parameter, mm         */
#define CVR_WAYPOINT_Z 212     /* waypoint_z[0..31]  parameter, mm         */
#define CVR_TRAJECTORY 244     /* trajectory         Integer parameter     */
#define CVR_TRAJECTORY_END 245 /* trajectory_end     Integer parameter     */
#define CVR_N_WAYPOINTS 246    /* n_waypoints        Integer parameter     */
#define CVR_OBJECTIVE 247      /* objective          Integer parameter     */
#define CVR_SATURATION 248     /* saturation         Integer parameter     */
#define CVR_HOLD_AT_LIMITS 249 /* hold_at_limits     Boolean parameter     */
#define CVR_USE_KP_MATRIX 250  /* use_kp_matrix      Boolean parameter     */
#define CVR_COUNT 251

#define CVR_FIRST_INTEGER CVR_TRAJECTORY
#define CVR_FIRST_BOOLEAN CVR_HOLD_AT_LIMITS

/*
 * The orientation tasks' variables, after the position task's (task FMUs
 * only): Real, then Integer, Boolean, and last the desired orientation's
 * output, whose size is the task's (dir_d 3, rot_d 9).
 */
#define CVR_ROT 251                /* rot[0..8]          input, row-major      */
#define CVR_E_O 260                /* e_o[0..2]          output, rad           */
#define CVR_KO 263                 /* ko                 parameter, 1/s        */
#define CVR_KO_MATRIX 264          /* ko_matrix[0..8]    parameter, 1/s        */
#define CVR_ORIENTATION_WEIGHT 273 /* orientation_weight parameter, mm/rad     */
#define CVR_ADAPTIVE_DAMPING 274   /* adaptive_damping   parameter, mm         */
#define CVR_POINTING_TARGET 275    /* pointing_target[0..2] parameter, mm      */
#define CVR_ROTATION0 278          /* rotation0[0..8]    parameter, row-major  */
#define CVR_RATE 287               /* rate               parameter, rad/s      */
#define CVR_TASK 288               /* task               Integer parameter     */
#define CVR_ORIENTATION 289        /* orientation        Integer parameter     */
#define CVR_USE_KO_MATRIX 290      /* use_ko_matrix      Boolean parameter     */
#define CVR_DESIRED 291            /* dir_d[0..2] or rot_d[0..8] output        */
#ifdef TDCR_CTRL_NDESIRED
#define CVR_TASK_END (CVR_DESIRED + TDCR_CTRL_NDESIRED)
#endif

/* Values of the Integer parameter "orientation" (tdcr_sys.orientation_paths). */
#define TDCR_CTRL_POINT_AT 0 /* PointAt: pointing_target          */
#define TDCR_CTRL_TURNING 1  /* TurningPose: rotation0, rate      */

/* The parameters as the FMI variables hold them (set before initialization). */
typedef struct {
    double kp;
    double kp_matrix[9];
    double k0;
    double psi0[TDCR_NPSI];
    double damping;
    double omega_max;
    double pulley_radius;
    double dist_amplitude[TDCR_NSEG];
    double dist_weights[TDCR_NQ];
    double dist_frequency;
    double dist_phase;
    double compensation;
    double S[TDCR_NSEG];
    double d;
    double gamma[TDCR_NQ];
    double theta_max;
    double radius;
    double period;
    double z;
    double drop;
    double point[3];
    double waypoint_t[TDCR_MAX_WAYPOINTS];
    double waypoint_x[TDCR_MAX_WAYPOINTS];
    double waypoint_y[TDCR_MAX_WAYPOINTS];
    double waypoint_z[TDCR_MAX_WAYPOINTS];
    int trajectory;
    int trajectory_end;
    int n_waypoints;
    int objective;
    int saturation;
    int hold_at_limits;
    int use_kp_matrix;
    /* the orientation tasks' (unused by the position task's FMU) */
    double ko;
    double ko_matrix[9];
    double orientation_weight;
    double adaptive_damping;
    double pointing_target[3];
    double rotation0[9];
    double rate;
    int task;
    int orientation;
    int use_ko_matrix;
} TdcrCtrlParams;

typedef struct {
    TdcrCtrlParams par;
    /* the blocks' parameters, made from par by the checks of controller.c */
    TdcrTrajectory traj;
    TdcrControllerParams ctrl;
    TdcrIkParams ik;
    TdcrGeometry geom;
    TdcrMotorParams motor;
    /* the waypoint spline (PPoly, blocks.h) */
    int n_knots;
    double knots[TDCR_MAX_FILE_WAYPOINTS];
    double coefs[4 * (TDCR_MAX_FILE_WAYPOINTS - 1) * 3];
    /* inputs */
    double p[3];
    double psi[TDCR_NPSI];
    double q[TDCR_NQ];
    /* outputs, at time out_time for the inputs of then */
    double q_dot[TDCR_NQ];
    double p_d[3];
    double e[3];
    double q_dot_cmd[TDCR_NQ];
    double omega[TDCR_NQ];
    double hold[TDCR_NQ];
    int outputs_valid; /* 0: an input or the time changed since the outputs were made */
    double out_time;   /* s */
#if TDCR_CTRL_TASK
    /* the orientation task's blocks' parameters, input and outputs */
    TdcrTaskParams task;
    TdcrOrientation orient;
    double rot[9];
    double e_o[3];
    double desired[9]; /* dir_d (3) or rot_d (9) */
#endif
} TdcrController;

#endif /* TDCR_CONTROLLER_H */
