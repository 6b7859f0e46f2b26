/*
 * TDCR FK plant: the types and value references of the 3-segment
 * tendon-driven continuum robot's equations in model.c, free of any FMI type.
 *
 * The plant is an integrator: state q (9 tendon lengths, mm), input q_dot
 * (9, mm/s), dq/dt = q_dot.  Outputs are the tip p (3, mm), the
 * configuration psi (6, rad) from the exact inverse tendon map, and q.
 *
 * model.c is not a translation unit of its own: fmi2.c and fmi3.c each
 * include it, so that every function of the model is static and the
 * library exports the FMI functions only, whatever the build flags.
 */
#ifndef TDCR_MODEL_H
#define TDCR_MODEL_H

#include <stddef.h>

#define TDCR_NSEG 3 /* segments */
#define TDCR_M 3    /* tendons per segment */
#define TDCR_NQ 9   /* tendons = continuous states */
#define TDCR_NPSI 6 /* configuration [theta_1, phi_1, ..., phi_3] */

/*
 * Value references, contiguous from 0.  tdcr_sys/fmi/description.py
 * generates modelDescription.xml from the same layout and refuses to build
 * when the two disagree, so edit both together.
 */
#define VR_Q_DOT 0      /* q_dot[0..8]     input, mm/s          */
#define VR_P 9          /* p[0..2]         output, mm           */
#define VR_PSI 12       /* psi[0..5]       output, rad          */
#define VR_Q 18         /* q[0..8]         output + state, mm   */
#define VR_DER_Q 27     /* der(q[0..8])    local, mm/s          */
#define VR_S 36         /* S[0..2]         parameter, mm        */
#define VR_D 39         /* d               parameter, mm        */
#define VR_GAMMA 40     /* gamma[0..8]     parameter, rad       */
#define VR_THETA_MAX 49 /* theta_max       parameter, rad       */
#define VR_PSI_S 50     /* psi_s[0..5]     parameter, rad       */
#define VR_COUNT 56

/* Results of the model's checks: the FMI glue maps them to OK, Warning, Error. */
#define TDCR_OK 0
#define TDCR_WARNING 1
#define TDCR_ERROR (-1)

/* Robot constants; all are FMI parameters (variability fixed). */
typedef struct {
    double S[TDCR_NSEG];     /* segment arc lengths, mm (> 0) */
    double d;                /* tendon hole circle radius, mm (> 0) */
    double gamma[TDCR_NQ];   /* hole angle of tendon j of segment k at [3k+j], rad */
    double theta_max;        /* bending limit, rad, in (0, pi] */
    double psi_s[TDCR_NPSI]; /* initial configuration, rad */
} TdcrParams;

typedef struct {
    TdcrParams par;
    /* rows u and v of the inverse of segment k's 3x3 map [c, u, v] -> tendons */
    double solve[TDCR_NSEG][2][TDCR_M];
    double lo[TDCR_NQ], hi[TDCR_NQ]; /* tendon length limits (eq. 16), mm */
    double q[TDCR_NQ];     /* state, mm */
    double q_dot[TDCR_NQ]; /* input, mm/s */
    double p[3];           /* output at q, mm */
    double psi[TDCR_NPSI]; /* output at q, rad */
    int past_limit;        /* q is bent past theta_max (warned once per excursion) */
} TdcrModel;

#endif /* TDCR_MODEL_H */
