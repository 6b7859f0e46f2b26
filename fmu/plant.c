/*
 * The plant FMU's model file: the hooks of the shared FMI glue (fmi2.c,
 * fmi3.c; their list is at the top of fmi2.c) over the equations of
 * model.c.  The glue includes this file when the FMU's tdcr_config.h does
 * not define TDCR_FMU_CONTROLLER (controller.c is the other model file).
 *
 * The plant is an integrator with 9 continuous states q; its outputs are
 * functions of q only, so fmu_update has nothing to do.
 */
#include "model.c"

typedef TdcrModel FmuModel;

#define FMU_GUID TDCR_GUID
#define FMU_WHAT "the plant"
#define FMU_NX TDCR_NQ
#define FMU_VR_END VR_COUNT
#define FMU_HAS_INTEGERS 0

/* Variable types and causalities the glue asks about. */
enum { FMU_NONE = 0, FMU_REAL, FMU_INTEGER, FMU_BOOLEAN };
enum { FMU_INPUT = 1, FMU_OUTPUT, FMU_PARAMETER, FMU_STATE, FMU_LOCAL };

static int fmu_type(unsigned int vr) { return vr < VR_COUNT ? FMU_REAL : FMU_NONE; }

static int fmu_causality(unsigned int vr) {
    if (tdcr_is_input(vr)) return FMU_INPUT;
    if (tdcr_is_parameter(vr)) return FMU_PARAMETER;
    if (tdcr_is_state(vr)) return FMU_STATE;
    if (vr < VR_DER_Q) return FMU_OUTPUT;
    return FMU_LOCAL;
}

static double *fmu_real(FmuModel *m, unsigned int vr) { return tdcr_real_ptr(m, vr); }

static int *fmu_int(FmuModel *m, unsigned int vr) {
    (void)m;
    (void)vr;
    return NULL; /* Real variables only */
}

static void fmu_start_values(FmuModel *m) {
    memset(m, 0, sizeof *m);
    tdcr_default_params(&m->par);
}

static int fmu_prepare(FmuModel *m, const char *resources, char *msg, size_t msg_len) {
    (void)resources; /* the plant needs no resources */
    return tdcr_prepare(m, msg, msg_len);
}

/* The outputs are those of the state, made when it was set. */
static int fmu_update(FmuModel *m, double t, char *msg, size_t msg_len) {
    (void)m;
    (void)t;
    (void)msg;
    (void)msg_len;
    return TDCR_OK;
}

static void fmu_inputs_changed(FmuModel *m) { (void)m; }

static int fmu_step(FmuModel *m, double t, double h, char *msg, size_t msg_len) {
    (void)t;
    return tdcr_step(m, h, msg, msg_len);
}

static int fmu_state_index(unsigned int vr) { return tdcr_is_state(vr) ? (int)(vr - VR_Q) : -1; }

static void fmu_get_states(const FmuModel *m, double x[]) { memcpy(x, m->q, sizeof m->q); }

static int fmu_set_states(FmuModel *m, const double x[], char *msg, size_t msg_len) {
    return tdcr_set_state(m, x, msg, msg_len);
}

static void fmu_get_derivatives(const FmuModel *m, double dx[]) {
    memcpy(dx, m->q_dot, sizeof m->q_dot); /* dq/dt = q_dot */
}

/* Whether the state is bent past theta_max (the glue warns of accepted states only). */
static int fmu_past_limit(const FmuModel *m) { return m->past_limit; }
