/*
 * The Cosserat plant FMU's model file: the hooks of the shared FMI glue
 * (fmi2.c, fmi3.c; their list is at the top of fmi2.c) over the rod's
 * statics (rod.c, the C twin of tdcr_sys.rod.statics.RodSolver) and the
 * CC equations of model.c (the start state and psi).  The glue includes
 * "plant.c", so tdcr_sys.fmi.build ships this file as the FMU's
 * sources/plant.c: the glue and the CC plant's files stay as they are.
 *
 * The plant is tdcr_sys.plants.cosserat.CosseratPlant: an integrator of
 * the 9 tendon lengths q (dq/dt = q_dot); its outputs are the rod's tip p
 * (mm) and tendon tensions (N) for the displacements straight - q under
 * the tip load (inputs, base frame: force N, moment N*mm) and gravity
 * (parameters, m/s^2), and the CC configuration psi of q and q itself.
 *
 * A statics solve costs milliseconds, so outputs are solved for when they
 * are asked for (fmu_update) or a step ends (fmu_step, so that fmi2DoStep
 * reports a failed solve), and only when q or the load changed since the
 * last solve: an integrator's trial states (Model Exchange) cost nothing,
 * and the solver's warm-start history is that of the solves the Python
 * plant makes when driven alike.  A solve that fails or does not converge
 * is an error with the solver's reason; the outputs keep their last good
 * values, never NaN.
 *
 * The rod solver allocates (its systems and history) and the glue has no
 * hook for fmi2FreeInstance: the glue never gives an instance's memory
 * back to malloc but reuses it for the next instance, so the solver is
 * kept in a slot keyed by the address of the instance's model, and an
 * instance made in the same memory takes the slot over.  The memory held
 * is that of the most instances alive at once, reachable throughout.
 */
#define TDCR_ROD_API static __attribute__((unused))
/* an FMU's instance starts no threads of its own: the importer schedules it */
#define TDCR_ROD_SERIAL 1

#include "model.c"
#include "rod.c"

/*
 * Value references after the CC plant's (model.h: 0 .. VR_COUNT - 1, the
 * same variables).  tdcr_sys/fmi/cosserat_description.py generates the
 * model description from the same layout and refuses to build when the
 * two disagree, so edit both together.
 */
#define VR_TENSION 56          /* tension[0..8]          output, N         */
#define VR_TIP_FORCE 65        /* tip_force[0..2]        input, N          */
#define VR_TIP_MOMENT 68       /* tip_moment[0..2]       input, N*mm       */
#define VR_YOUNGS_MODULUS 71   /* youngs_modulus         parameter, GPa    */
#define VR_POISSON 72          /* poisson                parameter, 1      */
#define VR_BACKBONE_RADIUS 73  /* backbone_radius        parameter, mm     */
#define VR_BACKBONE_DENSITY 74 /* backbone_density       parameter, kg/m^3 */
#define VR_DISC_MASS 75        /* disc_mass              parameter, g      */
#define VR_GRAVITY 76          /* gravity[0..2]          parameter, m/s^2  */
#define VR_DISCS 79            /* discs_per_segment      Integer parameter */
#define VR_ROD_COUNT 80

typedef struct {
    double youngs_modulus;   /* GPa, > 0 */
    double poisson;          /* in (-1, 0.5] */
    double backbone_radius;  /* mm, in (0, d) */
    double backbone_density; /* kg/m^3, >= 0 */
    double disc_mass;        /* g, >= 0 */
    double gravity[3];       /* m/s^2, base frame */
    int discs;               /* spacer discs per segment, 1 .. 10000 */
} RodParams;

typedef struct {
    TdcrModel cc;            /* q, q_dot, psi and the geometry; its p is the CC tip, unused */
    RodParams rod;
    double tip_force[3];     /* input, N */
    double tip_moment[3];    /* input, N*mm */
    double p[3];             /* output: the rod's tip, mm */
    double tension[TDCR_NQ]; /* output, N */
    double straight[TDCR_NQ];  /* straight tendon lengths, mm */
    TdcrRodSolver *solver;   /* the slot's, made by fmu_prepare */
    int solved;              /* p and tension are those of the key below */
    double key_q[TDCR_NQ], key_force[3], key_moment[3];
} FmuModel;

#define FMU_GUID TDCR_GUID
#define FMU_WHAT "the Cosserat plant"
#define FMU_NX TDCR_NQ
#define FMU_VR_END VR_ROD_COUNT
#define FMU_HAS_INTEGERS 1

enum { FMU_NONE = 0, FMU_REAL, FMU_INTEGER, FMU_BOOLEAN };
enum { FMU_INPUT = 1, FMU_OUTPUT, FMU_PARAMETER, FMU_STATE, FMU_LOCAL };

/* ------------------------------------------------------- solver slots */

typedef struct RodSlot {
    const FmuModel *owner;
    TdcrRodSolver *solver;
    struct RodSlot *next;
} RodSlot;

static RodSlot *rod_slots;
static int rod_slots_lock;

/* The slot of the model at this address, made on first use; NULL if out of memory. */
static RodSlot *rod_slot(const FmuModel *m) {
    while (__atomic_test_and_set(&rod_slots_lock, __ATOMIC_ACQUIRE)) {
    }
    RodSlot *slot = rod_slots;
    while (slot != NULL && slot->owner != m) slot = slot->next;
    if (slot == NULL) {
        slot = (RodSlot *)calloc(1, sizeof *slot);
        if (slot != NULL) {
            slot->owner = m;
            slot->next = rod_slots;
            rod_slots = slot;
        }
    }
    __atomic_clear(&rod_slots_lock, __ATOMIC_RELEASE);
    return slot;
}

/* ----------------------------------------------------------- variables */

static int fmu_type(unsigned int vr) {
    if (vr < VR_DISCS) return FMU_REAL;
    if (vr < VR_ROD_COUNT) return FMU_INTEGER;
    return FMU_NONE;
}

static int fmu_causality(unsigned int vr) {
    if (vr < VR_COUNT) {
        if (tdcr_is_input(vr)) return FMU_INPUT;
        if (tdcr_is_parameter(vr)) return FMU_PARAMETER;
        if (tdcr_is_state(vr)) return FMU_STATE;
        return vr < VR_DER_Q ? FMU_OUTPUT : FMU_LOCAL;
    }
    if (vr < VR_TIP_FORCE) return FMU_OUTPUT;
    if (vr < VR_YOUNGS_MODULUS) return FMU_INPUT;
    if (vr < VR_ROD_COUNT) return FMU_PARAMETER;
    return FMU_NONE;
}

static double *fmu_real(FmuModel *m, unsigned int vr) {
    if (vr >= VR_P && vr < VR_PSI) return &m->p[vr - VR_P];
    if (vr < VR_COUNT) return tdcr_real_ptr(&m->cc, vr);
    if (vr < VR_TIP_FORCE) return &m->tension[vr - VR_TENSION];
    if (vr < VR_TIP_MOMENT) return &m->tip_force[vr - VR_TIP_FORCE];
    if (vr < VR_YOUNGS_MODULUS) return &m->tip_moment[vr - VR_TIP_MOMENT];
    switch (vr) {
        case VR_YOUNGS_MODULUS: return &m->rod.youngs_modulus;
        case VR_POISSON: return &m->rod.poisson;
        case VR_BACKBONE_RADIUS: return &m->rod.backbone_radius;
        case VR_BACKBONE_DENSITY: return &m->rod.backbone_density;
        case VR_DISC_MASS: return &m->rod.disc_mass;
        default: break;
    }
    if (vr >= VR_GRAVITY && vr < VR_DISCS) return &m->rod.gravity[vr - VR_GRAVITY];
    return NULL;
}

static int *fmu_int(FmuModel *m, unsigned int vr) {
    return vr == VR_DISCS ? &m->rod.discs : NULL;
}

static void fmu_start_values(FmuModel *m) {
    static const double gravity[3] = TDCR_ROD_DEFAULT_GRAVITY;
    memset(m, 0, sizeof *m);
    tdcr_default_params(&m->cc.par);
    m->rod.youngs_modulus = TDCR_ROD_DEFAULT_YOUNGS_MODULUS;
    m->rod.poisson = TDCR_ROD_DEFAULT_POISSON;
    m->rod.backbone_radius = TDCR_ROD_DEFAULT_BACKBONE_RADIUS;
    m->rod.backbone_density = TDCR_ROD_DEFAULT_BACKBONE_DENSITY;
    m->rod.disc_mass = TDCR_ROD_DEFAULT_DISC_MASS;
    memcpy(m->rod.gravity, gravity, sizeof gravity);
    m->rod.discs = TDCR_ROD_DEFAULT_DISCS;
}

/* ---------------------------------------------------------- parameters */

/* RodModel's checks, its words; 0 or -1 and msg. */
static int check_rod_params(const FmuModel *m, char *msg, size_t msg_len) {
    const RodParams *r = &m->rod;
    const double d = m->cc.par.d;
    if (!(isfinite(r->youngs_modulus) && r->youngs_modulus > 0.0)) {
        snprintf(msg, msg_len, "youngs_modulus must be finite and > 0 GPa, got %.17g",
                 r->youngs_modulus);
        return -1;
    }
    if (!(r->poisson > -1.0 && r->poisson <= 0.5)) {
        snprintf(msg, msg_len, "poisson must be in (-1, 0.5], got %.17g", r->poisson);
        return -1;
    }
    if (!(r->backbone_radius > 0.0 && r->backbone_radius < d)) {
        snprintf(msg, msg_len,
                 "backbone_radius must be in (0, d) = (0, %.17g) mm (the backbone inside the "
                 "hole circle), got %.17g",
                 d, r->backbone_radius);
        return -1;
    }
    if (!(isfinite(r->backbone_density) && r->backbone_density >= 0.0)) {
        snprintf(msg, msg_len, "backbone_density must be finite and >= 0 kg/m^3, got %.17g",
                 r->backbone_density);
        return -1;
    }
    if (!(isfinite(r->disc_mass) && r->disc_mass >= 0.0)) {
        snprintf(msg, msg_len, "disc_mass must be finite and >= 0 g, got %.17g", r->disc_mass);
        return -1;
    }
    if (r->discs < 1 || r->discs > 10000) {
        snprintf(msg, msg_len, "discs_per_segment must be in 1 .. 10000, got %d", r->discs);
        return -1;
    }
    for (int k = 0; k < 3; k++) {
        if (!isfinite(r->gravity[k])) {
            snprintf(msg, msg_len, "gravity[%d] must be finite, got %g", k, r->gravity[k]);
            return -1;
        }
    }
    return 0;
}

/*
 * The solver's model, as tdcr_sys.compiled.rod.model_struct makes it from
 * a RodModel: RodModel.stiffness() and mass_per_length() operation by
 * operation, so that the FMU solves the very numbers the Python plant does.
 */
static void rod_model_of(const FmuModel *m, TdcrRodModel *out) {
    const TdcrParams *par = &m->cc.par;
    const RodParams *r = &m->rod;
    memset(out, 0, sizeof *out);
    out->n_segments = TDCR_NSEG;
    out->n_tendons = TDCR_NQ;
    out->intervals = TDCR_ROD_INTERVALS;
    out->steps = TDCR_ROD_STEPS;
    out->joints = TDCR_ROD_JOINTS;
    out->max_iter = TDCR_ROD_MAX_ITER;
    out->tol = TDCR_ROD_TOL;
    out->min_step = TDCR_ROD_MIN_STEP;
    out->d = par->d;
    out->tendon_stiffness = TDCR_ROD_TENDON_STIFFNESS;
    const double e = r->youngs_modulus * 1e3; /* GPa -> N/mm^2 */
    const double g = r->youngs_modulus * 1e3 / (2.0 * (1.0 + r->poisson));
    const double rr = r->backbone_radius;
    const double area = TDCR_PI * rr * rr;
    const double inertia = 0.25 * TDCR_PI * pow(rr, 4.0);
    out->kse[0] = g * area;
    out->kse[1] = g * area;
    out->kse[2] = e * area;
    out->kbt[0] = e * inertia;
    out->kbt[1] = e * inertia;
    out->kbt[2] = 2.0 * g * inertia;
    const double rod = r->backbone_density * 1e-9 * (TDCR_PI * pow(rr, 2.0));
    for (int k = 0; k < TDCR_NSEG; k++) {
        out->segment_lengths[k] = par->S[k];
        out->mu[k] = rod + (double)r->discs * r->disc_mass * 1e-3 / par->S[k];
    }
    for (int i = 0; i < TDCR_NQ; i++) {
        out->tendon_segment[i] = i / TDCR_M;
        out->holes[i][0] = par->d * cos(par->gamma[i]);
        out->holes[i][1] = par->d * sin(par->gamma[i]);
        out->holes[i][2] = 0.0;
    }
}

static int fmu_prepare(FmuModel *m, const char *resources, char *msg, size_t msg_len) {
    (void)resources; /* the plant needs no resources */
    if (tdcr_prepare(&m->cc, msg, msg_len) != TDCR_OK) return TDCR_ERROR;
    if (check_rod_params(m, msg, msg_len) != 0) return TDCR_ERROR;
    double cum = 0.0;
    for (int k = 0; k < TDCR_NSEG; k++) {
        cum += m->cc.par.S[k];
        for (int j = 0; j < TDCR_M; j++) m->straight[TDCR_M * k + j] = cum;
    }
    RodSlot *slot = rod_slot(m);
    if (slot == NULL) {
        snprintf(msg, msg_len, "out of memory for the rod solver");
        return TDCR_ERROR;
    }
    /* a new solver for every preparation: the parameters may have changed, and a reset starts cold */
    tdcr_rod_free(slot->solver);
    TdcrRodModel model;
    rod_model_of(m, &model);
    slot->solver = tdcr_rod_new(&model);
    m->solver = slot->solver;
    m->solved = 0;
    if (m->solver == NULL) {
        snprintf(msg, msg_len, "the rod solver refused the parameters (or is out of memory)");
        return TDCR_ERROR;
    }
    return TDCR_OK;
}

/* ------------------------------------------------------------- outputs */

static int same_key(const FmuModel *m) {
    return m->solved && memcmp(m->key_q, m->cc.q, sizeof m->key_q) == 0 &&
           memcmp(m->key_force, m->tip_force, sizeof m->key_force) == 0 &&
           memcmp(m->key_moment, m->tip_moment, sizeof m->key_moment) == 0;
}

/* The rod's statics of the state and the load: p and tension, or TDCR_ERROR and why. */
static int solve_outputs(FmuModel *m, double t, char *msg, size_t msg_len) {
    if (same_key(m)) return TDCR_OK;
    if (m->solver == NULL) {
        snprintf(msg, msg_len, "the rod solver is missing (the parameters were not prepared)");
        return TDCR_ERROR;
    }
    double disp[TDCR_NQ], tension[TDCR_NQ], lengths[TDCR_NQ];
    for (int i = 0; i < TDCR_NQ; i++) disp[i] = m->straight[i] - m->cc.q[i];
    TdcrRodResult res;
    int rc = tdcr_rod_solve(m->solver, TDCR_ROD_DISPLACEMENT, disp, m->tip_force, m->tip_moment,
                            m->rod.gravity, tension, lengths, NULL, &res);
    if (rc == TDCR_ROD_OK && !res.converged) {
        snprintf(res.msg, sizeof res.msg,
                 "the rod's statics did not converge (largest scaled residual %.3g)",
                 res.residual);
        rc = TDCR_ROD_NOT_CONVERGED;
    }
    if (rc != TDCR_ROD_OK) {
        const double *q = m->cc.q, *f = m->tip_force, *mo = m->tip_moment;
        snprintf(msg, msg_len,
                 "the rod plant at t = %.6g s, q = (%.6g, %.6g, %.6g, %.6g, %.6g, %.6g, %.6g, "
                 "%.6g, %.6g) mm, tip force (%.6g, %.6g, %.6g) N, tip moment (%.6g, %.6g, %.6g) "
                 "N*mm: %.150s",
                 t, q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7], q[8], f[0], f[1], f[2], mo[0],
                 mo[1], mo[2], res.msg);
        return TDCR_ERROR;
    }
    memcpy(m->p, res.tip, sizeof m->p);
    memcpy(m->tension, tension, sizeof m->tension);
    memcpy(m->key_q, m->cc.q, sizeof m->key_q);
    memcpy(m->key_force, m->tip_force, sizeof m->key_force);
    memcpy(m->key_moment, m->tip_moment, sizeof m->key_moment);
    m->solved = 1;
    return TDCR_OK;
}

static int fmu_update(FmuModel *m, double t, char *msg, size_t msg_len) {
    return solve_outputs(m, t, msg, msg_len);
}

static void fmu_inputs_changed(FmuModel *m) { (void)m; /* the key of the last solve tells */ }

/* ------------------------------------------------------------- states */

static int fmu_state_index(unsigned int vr) { return tdcr_is_state(vr) ? (int)(vr - VR_Q) : -1; }

static void fmu_get_states(const FmuModel *m, double x[]) { memcpy(x, m->cc.q, sizeof m->cc.q); }

/* Make q the state (psi too); TDCR_ERROR (nothing changed) if q or psi is not finite. */
static int fmu_set_states(FmuModel *m, const double x[], char *msg, size_t msg_len) {
    double psi[TDCR_NPSI];
    for (int j = 0; j < TDCR_NQ; j++) {
        if (!isfinite(x[j])) {
            snprintf(msg, msg_len, "non-finite state q[%d] = %g", j, x[j]);
            return TDCR_ERROR;
        }
    }
    tdcr_config_from_tendons(&m->cc, x, psi);
    for (int i = 0; i < TDCR_NPSI; i++) {
        if (!isfinite(psi[i])) {
            snprintf(msg, msg_len, "the outputs are not finite (psi[%d] = %g): lengths too large",
                     i, psi[i]);
            return TDCR_ERROR;
        }
    }
    memcpy(m->cc.q, x, sizeof m->cc.q);
    memcpy(m->cc.psi, psi, sizeof psi);
    return TDCR_OK;
}

static void fmu_get_derivatives(const FmuModel *m, double dx[]) {
    memcpy(dx, m->cc.q_dot, sizeof m->cc.q_dot); /* dq/dt = q_dot */
}

/* One step of h s with q_dot held, then the statics at its end: a failed solve fails the step. */
static int fmu_step(FmuModel *m, double t, double h, char *msg, size_t msg_len) {
    (void)tdcr_step; /* model.c's step is the CC plant's: it moves p and warns of theta_max */
    double q_new[TDCR_NQ];
    for (int i = 0; i < TDCR_NQ; i++) {
        q_new[i] = m->cc.q[i] + h * m->cc.q_dot[i];
        if (!isfinite(q_new[i])) {
            snprintf(msg, msg_len, "q[%d] would overflow (q_dot = %g mm/s, h = %g s)", i,
                     m->cc.q_dot[i], h);
            return TDCR_ERROR;
        }
    }
    double q_old[TDCR_NQ], psi_old[TDCR_NPSI];
    memcpy(q_old, m->cc.q, sizeof q_old);
    memcpy(psi_old, m->cc.psi, sizeof psi_old);
    if (fmu_set_states(m, q_new, msg, msg_len) != TDCR_OK) return TDCR_ERROR;
    if (solve_outputs(m, t + h, msg, msg_len) != TDCR_OK) {
        /* a failed step leaves the state where it was, as the glue leaves the time */
        memcpy(m->cc.q, q_old, sizeof q_old);
        memcpy(m->cc.psi, psi_old, sizeof psi_old);
        return TDCR_ERROR;
    }
    return TDCR_OK;
}

/* The rod has no CC bending limit: its statics decide what a length does. */
static int fmu_past_limit(const FmuModel *m) {
    (void)m;
    return 0;
}
