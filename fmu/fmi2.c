/*
 * FMI 2.0 glue (ModelExchange and CoSimulation) shared by the TDCR FMUs, the
 * one translation unit of an FMI 2.0 FMU: it includes the FMU's model file
 * (plant.c, the plant of model.c; or controller.c, the controller blocks of
 * blocks.c, when the FMU's tdcr_config.h defines TDCR_FMU_CONTROLLER),
 * whose functions are all static, so the library exports the fmi2*
 * functions only, with or without -fvisibility=hidden.  fmi2Functions.h and
 * the other standard headers come from the importer (they are not part of
 * the FMU); FMI_API marks the definitions visible so the export does not
 * depend on the header's variant.
 *
 * Bad use is answered with fmi2Error and a logger message, never a crash:
 * every setter validates all of its values before it writes any, so a
 * rejected call leaves the instance exactly as it was and the instance stays
 * usable.  No output is ever NaN or infinite: a state whose outputs would be
 * is refused.  Bending past theta_max (model.c's bending limit) is no error:
 * the step that goes past it (CoSimulation), or in ModelExchange the
 * accepted state (fmi2CompletedIntegratorStep, not the integrator's trial
 * states), returns fmi2Warning and logs which tendon or segment, once per
 * excursion.
 *
 * Time: with stopTimeDefined, fmi2DoStep past stopTime is an error (the
 * standard).  fmi2SetTime past it (Model Exchange) returns fmi2Warning and
 * logs it once: variable-step solvers (CVODE in FMPy) evaluate the model
 * past the end and interpolate back, and an error would stop them.  fmi2DoStep must start where the last step ended
 * (at startTime first): the FMU cannot go back (canGetAndSetFMUstate =
 * false) and does not skip time, so any other currentCommunicationPoint is
 * an error.  Both comparisons allow round-off (1e-9 relative).
 *
 * The model file defines the type FmuModel, the macros FMU_GUID, FMU_WHAT
 * (a name for messages), FMU_NX (continuous states), FMU_VR_END (one past
 * the last value reference), FMU_HAS_INTEGERS, the enums of variable types
 * (FMU_REAL, FMU_INTEGER, FMU_BOOLEAN) and causalities (FMU_INPUT,
 * FMU_OUTPUT, FMU_PARAMETER, FMU_STATE, FMU_LOCAL), and these hooks, each
 * returning TDCR_OK, TDCR_WARNING or TDCR_ERROR with a message where it
 * can fail:
 *   fmu_type(vr), fmu_causality(vr), fmu_real(m, vr), fmu_int(m, vr)
 *   fmu_start_values(m)                  every variable at its start value
 *   fmu_prepare(m, resources, msg, n)    check the parameters (resources:
 *                                        the FMU's resources folder or NULL)
 *   fmu_update(m, t, msg, n)             make the outputs those of time t
 *   fmu_inputs_changed(m)                an input was set
 *   fmu_step(m, t, h, msg, n)            advance from t to t + h
 *   fmu_state_index(vr), fmu_get_states(m, x), fmu_set_states(m, x, msg, n),
 *   fmu_get_derivatives(m, dx)           the continuous states (FMU_NX)
 *   fmu_past_limit(m)                    the state is past the bending limit
 */
#include "tdcr_config.h"
#if defined(TDCR_FMU_CONTROLLER)
#include "controller.c"
#else
#include "plant.c"
#endif

#include <stdarg.h>
#include <stdlib.h>

#include "fmi2Functions.h"

#if defined(__GNUC__)
#define FMI_API __attribute__((visibility("default")))
#else
#define FMI_API
#endif

/* Instance modes of the FMI 2.0 state machine, as bit flags for masks. */
enum {
    M_INSTANTIATED = 1 << 0,
    M_INIT = 1 << 1,
    M_EVENT = 1 << 2,      /* ME */
    M_CONTINUOUS = 1 << 3, /* ME */
    M_STEP = 1 << 4,       /* CS: stepComplete */
    M_TERMINATED = 1 << 5,
    M_ERROR = 1 << 6
};

#define M_ANY_AFTER_INST (M_INIT | M_EVENT | M_CONTINUOUS | M_STEP | M_TERMINATED | M_ERROR)
#define M_ALL (M_INSTANTIATED | M_ANY_AFTER_INST)

/* room for the continuous states, also for a model without any */
#define NX_ALLOC (FMU_NX > 0 ? FMU_NX : 1)
#define MSG_LEN 512

typedef struct {
    FmuModel model;
    fmi2Type type;
    int mode;
    double time;
    char *name;
    fmi2CallbackFunctions cb; /* copied: the caller's struct may not outlive us */
    fmi2Boolean logging_on;
    int prepared; /* solve matrices and initial state match the parameters */
    int stop_time_defined;
    double stop_time;     /* s */
    int warned_stop_time; /* fmi2SetTime past stopTime was logged */
    char *resources;      /* the resources folder as a path, or NULL */
    int limit_reported;   /* the accepted state's bending past theta_max was logged */
    char limit_msg[512];  /* why the last state set is past the limit */
    unsigned alive;       /* INSTANCE_ALIVE until freed */
    void *next_dead;      /* the next freed instance kept for reuse */
} Instance;
/*
 * A freed instance is not given back to malloc but kept, marked dead, for
 * the next instantiation: a call with a freed instance (undefined by the
 * standard) then finds a dead instance and returns an error instead of
 * reading memory that may be unmapped, and a second free is a no-op.  The
 * memory kept is that of the most instances alive at once.
 */
#define INSTANCE_ALIVE 0x74646372u /* "tdcr" */
static Instance *dead_instances; /* linked through next_dead */
static int dead_lock;

static void lock_dead(void) {
    while (__atomic_test_and_set(&dead_lock, __ATOMIC_ACQUIRE)) {
    }
}

static void unlock_dead(void) { __atomic_clear(&dead_lock, __ATOMIC_RELEASE); }

static Instance *new_instance(void) {
    lock_dead();
    Instance *inst = dead_instances;
    if (inst != NULL) dead_instances = (Instance *)inst->next_dead;
    unlock_dead();
    if (inst != NULL) {
        memset(inst, 0, sizeof *inst);
    } else {
        inst = (Instance *)calloc(1, sizeof(Instance));
        if (inst == NULL) return NULL;
    }
    inst->alive = INSTANCE_ALIVE;
    return inst;
}

static void drop_instance(Instance *inst) {
    inst->alive = 0;
    lock_dead();
    inst->next_dead = dead_instances;
    dead_instances = inst;
    unlock_dead();
}

/* The instance behind a handle, or NULL for NULL and for a freed instance. */
static Instance *live(void *handle) {
    Instance *inst = (Instance *)handle;
    return inst != NULL && inst->alive == INSTANCE_ALIVE ? inst : NULL;
}


static void log_msg(Instance *inst, fmi2Status status, const char *category, const char *fmt, ...) {
    if (inst == NULL || inst->cb.logger == NULL) return;
    /* warnings and errors are always reported; anything else only with debug logging */
    if (status < fmi2Warning && !inst->logging_on) return;
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* "%s" so that no character of our message is taken as a format */
    inst->cb.logger(inst->cb.componentEnvironment, inst->name, status, category, "%s", buf);
}

#define LOG_ERROR(inst, ...) log_msg((inst), fmi2Error, "logStatusError", __VA_ARGS__)

/* The status of a model result (TDCR_OK, TDCR_WARNING, TDCR_ERROR), its message logged. */
static fmi2Status model_status(Instance *inst, int rc, const char *fn, const char *msg) {
    if (rc == TDCR_OK) return fmi2OK;
    if (rc == TDCR_WARNING) {
        log_msg(inst, fmi2Warning, "logStatusWarning", "%s: %s", fn, msg);
        return fmi2Warning;
    }
    LOG_ERROR(inst, "%s: %s", fn, msg);
    return fmi2Error;
}

/* a time t (s) within round-off of the reference time ref (s) */
static int same_time(double t, double ref) {
    return fabs(t - ref) <= 1e-9 * fmax(1.0, fabs(ref));
}

static int past_stop_time(const Instance *inst, double t) {
    return inst->stop_time_defined && t > inst->stop_time && !same_time(t, inst->stop_time);
}

static const char *mode_name(int mode) {
    switch (mode) {
        case M_INSTANTIATED: return "Instantiated";
        case M_INIT: return "InitializationMode";
        case M_EVENT: return "EventMode";
        case M_CONTINUOUS: return "ContinuousTimeMode";
        case M_STEP: return "StepComplete";
        case M_TERMINATED: return "Terminated";
        default: return "Error";
    }
}

/* The instance pointer, or NULL (and a log line) if the call is not allowed now. */
static Instance *allowed(fmi2Component c, int mask, const char *fn) {
    Instance *inst = live(c);
    if (inst == NULL) return NULL;
    if (!(inst->mode & mask)) {
        LOG_ERROR(inst, "%s: not allowed in state %s", fn, mode_name(inst->mode));
        return NULL;
    }
    return inst;
}

/* Make the solve matrices, the initial state and the outputs current. */
static fmi2Status prepare(Instance *inst, const char *fn) {
    if (inst->prepared) return fmi2OK;
    char msg[MSG_LEN];
    if (fmu_prepare(&inst->model, inst->resources, msg, sizeof msg) != TDCR_OK) {
        LOG_ERROR(inst, "%s: invalid parameters: %s", fn, msg);
        return fmi2Error;
    }
    inst->prepared = 1;
    return fmi2OK;
}

static void set_start_values(Instance *inst) {
    fmu_start_values(&inst->model);
    inst->prepared = 0;
    inst->time = 0.0;
    inst->stop_time_defined = 0;
    inst->stop_time = 0.0;
    inst->warned_stop_time = 0;
    inst->limit_reported = 0;
}

/* Address of the double behind a value reference, or NULL. */
static double *real_ptr(Instance *inst, fmi2ValueReference vr) {
    return fmu_real(&inst->model, vr);
}

static int is_input(fmi2ValueReference vr) { return fmu_causality(vr) == FMU_INPUT; }
static int is_parameter(fmi2ValueReference vr) { return fmu_causality(vr) == FMU_PARAMETER; }
static int is_state(fmi2ValueReference vr) { return fmu_causality(vr) == FMU_STATE; }

/* Make the outputs those of the current time and inputs (the controller's feedthrough). */
static fmi2Status update(Instance *inst, const char *fn) {
    char msg[MSG_LEN];
    if (fmu_update(&inst->model, inst->time, msg, sizeof msg) != TDCR_OK) {
        LOG_ERROR(inst, "%s: %s", fn, msg);
        return fmi2Error;
    }
    return fmi2OK;
}

static int hex_digit(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/*
 * The resources folder of an fmuResourceLocation URI (file:///path,
 * file://localhost/path or file:/path, percent-encoded), as a new string,
 * or NULL if there is none or it is no file URI.
 */
static char *resource_path(const char *uri) {
    if (uri == NULL) return NULL;
    const char *p;
    if (strncmp(uri, "file://localhost/", 17) == 0) {
        p = uri + 16;
    } else if (strncmp(uri, "file:///", 8) == 0) {
        p = uri + 7;
    } else if (strncmp(uri, "file:/", 6) == 0) {
        p = uri + 5;
    } else {
        return NULL;
    }
    size_t n = strlen(p);
    char *out = (char *)malloc(n + 1);
    if (out == NULL) return NULL;
    size_t j = 0;
    for (size_t i = 0; i < n; i++) {
        int hi = i + 2 < n ? hex_digit(p[i + 1]) : -1, lo = i + 2 < n ? hex_digit(p[i + 2]) : -1;
        if (p[i] == '%' && hi >= 0 && lo >= 0) {
            out[j++] = (char)(hi * 16 + lo);
            i += 2;
        } else {
            out[j++] = p[i];
        }
    }
    out[j] = '\0';
    return out;
}

/* ---------------------------------------------------------------- common */

FMI_API const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI_API const char *fmi2GetVersion(void) { return fmi2Version; }

FMI_API fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                      fmi2String fmuResourceLocation,
                                      const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                      fmi2Boolean loggingOn) {
    (void)visible;
    if (functions == NULL || functions->logger == NULL) return NULL;
    if (instanceName == NULL || instanceName[0] == '\0') {
        functions->logger(functions->componentEnvironment, "?", fmi2Error, "logStatusError",
                          "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "fmi2Instantiate: unknown fmuType %d", (int)fmuType);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, FMU_GUID) != 0) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError",
                          "fmi2Instantiate: GUID %s does not match this binary's %s "
                          "(modelDescription.xml and binary come from different builds)",
                          fmuGUID ? fmuGUID : "(null)", FMU_GUID);
        return NULL;
    }
    Instance *inst = new_instance();
    if (inst == NULL) return NULL;
    size_t n = strlen(instanceName) + 1;
    inst->name = (char *)malloc(n);
    if (inst->name == NULL) {
        drop_instance(inst);
        return NULL;
    }
    memcpy(inst->name, instanceName, n);
    inst->resources = resource_path(fmuResourceLocation);
    inst->cb = *functions;
    inst->type = fmuType;
    inst->logging_on = loggingOn;
    inst->mode = M_INSTANTIATED;
    set_start_values(inst);
    log_msg(inst, fmi2OK, "logCalls", "fmi2Instantiate: %s instance",
            fmuType == fmi2CoSimulation ? "CoSimulation" : "ModelExchange");
    return inst;
}

FMI_API void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = live(c);
    if (inst == NULL) return; /* NULL, or freed before */
    free(inst->name);
    free(inst->resources);
    drop_instance(inst);
}

FMI_API fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                       const fmi2String categories[]) {
    Instance *inst = allowed(c, M_ALL, "fmi2SetDebugLogging");
    if (inst == NULL) return fmi2Error;
    for (size_t i = 0; i < nCategories; i++) {
        const char *cat = categories ? categories[i] : NULL;
        if (cat == NULL || (strcmp(cat, "logStatusError") != 0 &&
                            strcmp(cat, "logStatusWarning") != 0 && strcmp(cat, "logCalls") != 0)) {
            LOG_ERROR(inst, "fmi2SetDebugLogging: unknown log category %s", cat ? cat : "(null)");
            return fmi2Error;
        }
    }
    inst->logging_on = loggingOn;
    return fmi2OK;
}

FMI_API fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                       fmi2Real tolerance, fmi2Real startTime,
                                       fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; /* an integrator: the FMU has no solver tolerance */
    (void)tolerance;
    Instance *inst = allowed(c, M_INSTANTIATED, "fmi2SetupExperiment");
    if (inst == NULL) return fmi2Error;
    if (!isfinite(startTime) ||
        (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime))) {
        LOG_ERROR(inst, "fmi2SetupExperiment: need a finite startTime <= stopTime, got %g, %g",
                  startTime, stopTime);
        return fmi2Error;
    }
    inst->time = startTime;
    inst->stop_time_defined = stopTimeDefined ? 1 : 0;
    inst->stop_time = stopTime;
    return fmi2OK;
}

FMI_API fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = allowed(c, M_INSTANTIATED, "fmi2EnterInitializationMode");
    if (inst == NULL) return fmi2Error;
    inst->mode = M_INIT;
    return fmi2OK;
}

FMI_API fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = allowed(c, M_INIT, "fmi2ExitInitializationMode");
    if (inst == NULL) return fmi2Error;
    /* stay in initialization mode on bad parameters, so they can be fixed */
    if (prepare(inst, "fmi2ExitInitializationMode") != fmi2OK) return fmi2Error;
    inst->mode = (inst->type == fmi2CoSimulation) ? M_STEP : M_EVENT;
    return fmi2OK;
}

FMI_API fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = allowed(c, M_EVENT | M_CONTINUOUS | M_STEP, "fmi2Terminate");
    if (inst == NULL) return fmi2Error;
    inst->mode = M_TERMINATED;
    return fmi2OK;
}

FMI_API fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = allowed(c, M_ALL, "fmi2Reset");
    if (inst == NULL) return fmi2Error;
    set_start_values(inst);
    inst->mode = M_INSTANTIATED;
    return fmi2OK;
}

/* ------------------------------------------------------- getters/setters */

FMI_API fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                               fmi2Real value[]) {
    Instance *inst = allowed(c, M_ANY_AFTER_INST, "fmi2GetReal");
    if (inst == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL || value == NULL) {
        LOG_ERROR(inst, "fmi2GetReal: NULL vr[] or value[]");
        return fmi2Error;
    }
    int outputs = 0;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= FMU_VR_END || fmu_type(vr[i]) != FMU_REAL) {
            LOG_ERROR(inst, "fmi2GetReal: unknown value reference %u", (unsigned)vr[i]);
            return fmi2Error;
        }
        outputs = outputs || fmu_causality(vr[i]) == FMU_OUTPUT;
    }
    if (prepare(inst, "fmi2GetReal") != fmi2OK) return fmi2Error;
    if (outputs && update(inst, "fmi2GetReal") != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) value[i] = *real_ptr(inst, vr[i]);
    return fmi2OK;
}

/* Whether fmi2SetReal may set value reference vr now; if not, why (logged) and 0. */
static int settable(Instance *inst, fmi2ValueReference vr) {
    if (is_input(vr)) return 1;
    if (is_parameter(vr)) {
        if (inst->mode & (M_INSTANTIATED | M_INIT)) return 1;
        LOG_ERROR(inst,
                  "fmi2SetReal: value reference %u is a fixed parameter; it can only be set before "
                  "fmi2ExitInitializationMode",
                  (unsigned)vr);
        return 0;
    }
    if (is_state(vr)) {
        /* FMI 2.0.5, the Model Exchange state table: continuous-time states in CT Mode */
        if (inst->type == fmi2ModelExchange && inst->mode == M_CONTINUOUS) return 1;
        LOG_ERROR(inst,
                  "fmi2SetReal: value reference %u is a continuous-time state and cannot be set "
                  "in state %s (only in Model Exchange's ContinuousTimeMode; or with "
                  "fmi2SetContinuousStates)",
                  (unsigned)vr, mode_name(inst->mode));
        return 0;
    }
    LOG_ERROR(inst,
              "fmi2SetReal: value reference %u is an output or a calculated variable and cannot be "
              "set (states: fmi2SetContinuousStates)",
              (unsigned)vr);
    return 0;
}

FMI_API fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                               const fmi2Real value[]) {
    Instance *inst = allowed(c, M_INSTANTIATED | M_INIT | M_EVENT | M_CONTINUOUS | M_STEP,
                             "fmi2SetReal");
    if (inst == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL || value == NULL) {
        LOG_ERROR(inst, "fmi2SetReal: NULL vr[] or value[]");
        return fmi2Error;
    }
    int sets_state = 0;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= FMU_VR_END || fmu_type(vr[i]) != FMU_REAL) {
            LOG_ERROR(inst, "fmi2SetReal: unknown value reference %u", (unsigned)vr[i]);
            return fmi2Error;
        }
        if (!isfinite(value[i])) {
            LOG_ERROR(inst, "fmi2SetReal: value reference %u: non-finite value %g", (unsigned)vr[i],
                      value[i]);
            return fmi2Error;
        }
        if (!settable(inst, vr[i])) return fmi2Error;
        sets_state = sets_state || is_state(vr[i]);
    }
    fmi2Status status = fmi2OK;
    if (sets_state) {
        double q[NX_ALLOC];
        char msg[MSG_LEN];
        fmu_get_states(&inst->model, q);
        for (size_t i = 0; i < nvr; i++) {
            if (is_state(vr[i])) q[fmu_state_index(vr[i])] = value[i];
        }
        status = model_status(inst, fmu_set_states(&inst->model, q, msg, sizeof msg),
                              "fmi2SetReal", msg);
        if (status == fmi2Error) return fmi2Error;
    }
    for (size_t i = 0; i < nvr; i++) {
        if (is_state(vr[i])) continue;
        *real_ptr(inst, vr[i]) = value[i];
        if (is_parameter(vr[i])) inst->prepared = 0;
        if (is_input(vr[i])) fmu_inputs_changed(&inst->model);
    }
    return status;
}

/* An error for a variable the FMU does not have (String variables: none has any). */
static fmi2Status no_such_vr(fmi2Component c, int mask, const char *fn, size_t nvr,
                             const fmi2ValueReference vr[]) {
    Instance *inst = allowed(c, mask, fn);
    if (inst == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (FMU_HAS_INTEGERS) {
        LOG_ERROR(inst, "%s: unknown value reference %u (%s has no variable of this type)", fn,
                  vr ? (unsigned)vr[0] : 0u, FMU_WHAT);
    } else {
        LOG_ERROR(inst, "%s: unknown value reference %u (%s has only Real variables)", fn,
                  vr ? (unsigned)vr[0] : 0u, FMU_WHAT);
    }
    return fmi2Error;
}

#define M_SET_OTHER (M_INSTANTIATED | M_INIT | M_EVENT | M_STEP)

/*
 * Get (set = 0) or set (set = 1) Integer or Boolean (type) variables; all
 * of them are fixed parameters.  A set validates every value reference
 * before it writes any.
 */
static fmi2Status int_values(fmi2Component c, int mask, const char *fn, int type,
                             const fmi2ValueReference vr[], size_t nvr, int *get,
                             const int *set) {
    if (!FMU_HAS_INTEGERS) return no_such_vr(c, mask, fn, nvr, vr);
    Instance *inst = allowed(c, mask, fn);
    if (inst == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL || (get == NULL && set == NULL)) {
        LOG_ERROR(inst, "%s: NULL vr[] or value[]", fn);
        return fmi2Error;
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= FMU_VR_END || fmu_type(vr[i]) != type) {
            LOG_ERROR(inst, "%s: unknown value reference %u (no %s variable)", fn,
                      (unsigned)vr[i], type == FMU_INTEGER ? "Integer" : "Boolean");
            return fmi2Error;
        }
        if (set != NULL && !(inst->mode & (M_INSTANTIATED | M_INIT))) {
            LOG_ERROR(inst,
                      "%s: value reference %u is a fixed parameter; it can only be set before "
                      "fmi2ExitInitializationMode",
                      fn, (unsigned)vr[i]);
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < nvr; i++) {
        int *p = fmu_int(&inst->model, vr[i]);
        if (set != NULL) {
            /* a Boolean is fmi2True (1) or fmi2False (0) */
            *p = type == FMU_BOOLEAN ? (set[i] != 0) : set[i];
            inst->prepared = 0;
        } else {
            get[i] = *p;
        }
    }
    return fmi2OK;
}

FMI_API fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                  fmi2Integer value[]) {
    return int_values(c, M_ANY_AFTER_INST, "fmi2GetInteger", FMU_INTEGER, vr, nvr, value, NULL);
}

FMI_API fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                  fmi2Boolean value[]) {
    return int_values(c, M_ANY_AFTER_INST, "fmi2GetBoolean", FMU_BOOLEAN, vr, nvr, value, NULL);
}

FMI_API fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                 fmi2String value[]) {
    (void)value;
    return no_such_vr(c, M_ANY_AFTER_INST, "fmi2GetString", nvr, vr);
}

FMI_API fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                  const fmi2Integer value[]) {
    return int_values(c, M_SET_OTHER, "fmi2SetInteger", FMU_INTEGER, vr, nvr, NULL, value);
}

FMI_API fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                  const fmi2Boolean value[]) {
    return int_values(c, M_SET_OTHER, "fmi2SetBoolean", FMU_BOOLEAN, vr, nvr, NULL, value);
}

FMI_API fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                 const fmi2String value[]) {
    (void)value;
    return no_such_vr(c, M_SET_OTHER, "fmi2SetString", nvr, vr);
}

/* ------------------------------- capabilities declared false: stubs */

static fmi2Status unsupported(fmi2Component c, const char *fn, const char *why) {
    Instance *inst = live(c);
    LOG_ERROR(inst, "%s: not supported (%s)", fn, why);
    return fmi2Error;
}

FMI_API fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2GetFMUstate", "canGetAndSetFMUstate=false");
}

FMI_API fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2SetFMUstate", "canGetAndSetFMUstate=false");
}

FMI_API fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2FreeFMUstate", "canGetAndSetFMUstate=false");
}

FMI_API fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize", "canSerializeFMUstate=false");
}

FMI_API fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                         fmi2Byte serializedState[], size_t size) {
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return unsupported(c, "fmi2SerializeFMUstate", "canSerializeFMUstate=false");
}

FMI_API fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                           size_t size, fmi2FMUstate *FMUstate) {
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate", "canSerializeFMUstate=false");
}

FMI_API fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                const fmi2ValueReference vUnknown_ref[],
                                                size_t nUnknown,
                                                const fmi2ValueReference vKnown_ref[],
                                                size_t nKnown, const fmi2Real dvKnown[],
                                                fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative=false");
}

/* --------------------------------------------------------- ModelExchange */

FMI_API fmi2Status fmi2EnterEventMode(fmi2Component c) {
    Instance *inst = allowed(c, M_EVENT | M_CONTINUOUS, "fmi2EnterEventMode");
    if (inst == NULL) return fmi2Error;
    inst->mode = M_EVENT;
    return fmi2OK;
}

/*
 * The states an integrator sets (fmi2SetContinuousStates) are its trials, and a
 * stiff one (CVODE) tries states past theta_max and steps back: no warning
 * for them (CVODE takes a warning there for a failed right-hand side and
 * stops).  The state the integrator accepts (fmi2CompletedIntegratorStep, an
 * event update) is warned of, once per excursion past the limit.
 */
static fmi2Status set_trial_states(Instance *inst, const double x[], const char *fn) {
    char msg[MSG_LEN];
    int rc = fmu_set_states(&inst->model, x, msg, sizeof msg);
    if (rc == TDCR_ERROR) return model_status(inst, rc, fn, msg);
    if (fmu_past_limit(&inst->model)) {
        snprintf(inst->limit_msg, sizeof inst->limit_msg, "%s", msg);
    }
    return fmi2OK;
}

static fmi2Status accepted_state(Instance *inst, const char *fn) {
    if (!fmu_past_limit(&inst->model)) {
        inst->limit_reported = 0;
        return fmi2OK;
    }
    if (inst->limit_reported) return fmi2OK;
    inst->limit_reported = 1;
    log_msg(inst, fmi2Warning, "logStatusWarning", "%s: %s", fn, inst->limit_msg);
    return fmi2Warning;
}

FMI_API fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    Instance *inst = allowed(c, M_EVENT, "fmi2NewDiscreteStates");
    if (inst == NULL) return fmi2Error;
    if (eventInfo == NULL) {
        LOG_ERROR(inst, "fmi2NewDiscreteStates: NULL eventInfo");
        return fmi2Error;
    }
    /* no discrete states, no events: one iteration settles everything */
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return accepted_state(inst, "fmi2NewDiscreteStates");
}

FMI_API fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    Instance *inst = allowed(c, M_EVENT, "fmi2EnterContinuousTimeMode");
    if (inst == NULL) return fmi2Error;
    inst->mode = M_CONTINUOUS;
    return fmi2OK;
}

FMI_API fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                               fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                               fmi2Boolean *enterEventMode,
                                               fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *inst = allowed(c, M_CONTINUOUS, "fmi2CompletedIntegratorStep");
    if (inst == NULL) return fmi2Error;
    if (enterEventMode == NULL || terminateSimulation == NULL) {
        LOG_ERROR(inst, "fmi2CompletedIntegratorStep: NULL argument");
        return fmi2Error;
    }
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return accepted_state(inst, "fmi2CompletedIntegratorStep");
}

FMI_API fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    Instance *inst = allowed(c, M_EVENT | M_CONTINUOUS, "fmi2SetTime");
    if (inst == NULL) return fmi2Error;
    if (!isfinite(time)) {
        LOG_ERROR(inst, "fmi2SetTime: non-finite time %g", time);
        return fmi2Error;
    }
    inst->time = time;
    if (past_stop_time(inst, time)) {
        if (!inst->warned_stop_time) {
            log_msg(inst, fmi2Warning, "logStatusWarning",
                    "fmi2SetTime: time %.17g s is past stopTime %.17g s (the outputs there are "
                    "the model's, for a solver that steps over the end; not logged again)",
                    time, inst->stop_time);
        }
        inst->warned_stop_time = 1;
        return fmi2Warning;
    }
    return fmi2OK;
}

FMI_API fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance *inst = allowed(c, M_CONTINUOUS, "fmi2SetContinuousStates");
    if (inst == NULL) return fmi2Error;
    if (x == NULL && !(nx == 0 && FMU_NX == 0)) {
        LOG_ERROR(inst, "fmi2SetContinuousStates: NULL x[]");
        return fmi2Error;
    }
    if (nx != FMU_NX) {
        LOG_ERROR(inst, "fmi2SetContinuousStates: expected %d states, got %u", FMU_NX, (unsigned)nx);
        return fmi2Error;
    }
    return set_trial_states(inst, x, "fmi2SetContinuousStates");
}

FMI_API fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    Instance *inst = allowed(c, M_INIT | M_EVENT | M_CONTINUOUS | M_TERMINATED | M_ERROR,
                             "fmi2GetDerivatives");
    if (inst == NULL) return fmi2Error;
    if (derivatives == NULL && !(nx == 0 && FMU_NX == 0)) {
        LOG_ERROR(inst, "fmi2GetDerivatives: NULL derivatives[]");
        return fmi2Error;
    }
    if (nx != FMU_NX) {
        LOG_ERROR(inst, "fmi2GetDerivatives: expected %d states, got %u", FMU_NX, (unsigned)nx);
        return fmi2Error;
    }
    fmu_get_derivatives(&inst->model, derivatives);
    return fmi2OK;
}

FMI_API fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators;
    Instance *inst = allowed(c, M_INIT | M_EVENT | M_CONTINUOUS | M_TERMINATED | M_ERROR,
                             "fmi2GetEventIndicators");
    if (inst == NULL) return fmi2Error;
    if (ni != 0) {
        LOG_ERROR(inst, "fmi2GetEventIndicators: %s has no event indicators, asked for %u",
                  FMU_WHAT, (unsigned)ni);
        return fmi2Error;
    }
    return fmi2OK;
}

FMI_API fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Instance *inst = allowed(c, M_INIT | M_EVENT | M_CONTINUOUS | M_TERMINATED | M_ERROR,
                             "fmi2GetContinuousStates");
    if (inst == NULL) return fmi2Error;
    if (x == NULL && !(nx == 0 && FMU_NX == 0)) {
        LOG_ERROR(inst, "fmi2GetContinuousStates: NULL x[]");
        return fmi2Error;
    }
    if (nx != FMU_NX) {
        LOG_ERROR(inst, "fmi2GetContinuousStates: expected %d states, got %u", FMU_NX, (unsigned)nx);
        return fmi2Error;
    }
    if (prepare(inst, "fmi2GetContinuousStates") != fmi2OK) return fmi2Error;
    fmu_get_states(&inst->model, x);
    return fmi2OK;
}

FMI_API fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[],
                                                     size_t nx) {
    Instance *inst = allowed(c, M_ALL, "fmi2GetNominalsOfContinuousStates");
    if (inst == NULL) return fmi2Error;
    if (x_nominal == NULL && !(nx == 0 && FMU_NX == 0)) {
        LOG_ERROR(inst, "fmi2GetNominalsOfContinuousStates: NULL x_nominal[]");
        return fmi2Error;
    }
    if (nx != FMU_NX) {
        LOG_ERROR(inst, "fmi2GetNominalsOfContinuousStates: expected %d states, got %u", FMU_NX, (unsigned)nx);
        return fmi2Error;
    }
    for (size_t i = 0; i < nx; i++) x_nominal[i] = 1.0; /* no nominal attribute: default 1 */
    return fmi2OK;
}

/* ---------------------------------------------------------- CoSimulation */

FMI_API fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                               size_t nvr, const fmi2Integer order[],
                                               const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs=false");
}

FMI_API fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                size_t nvr, const fmi2Integer order[],
                                                fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=0");
}

FMI_API fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                              fmi2Real communicationStepSize,
                              fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint) {
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    Instance *inst = allowed(c, M_STEP, "fmi2DoStep");
    if (inst == NULL) return fmi2Error;
    if (!isfinite(currentCommunicationPoint)) {
        LOG_ERROR(inst, "fmi2DoStep: non-finite currentCommunicationPoint %g",
                  currentCommunicationPoint);
        return fmi2Error;
    }
    if (!(communicationStepSize > 0.0) || !isfinite(communicationStepSize)) {
        LOG_ERROR(inst, "fmi2DoStep: communicationStepSize must be finite and > 0 s, got %g",
                  communicationStepSize);
        return fmi2Error;
    }
    const double t = currentCommunicationPoint, h = communicationStepSize;
    if (!same_time(t, inst->time)) {
        LOG_ERROR(inst,
                  "fmi2DoStep: currentCommunicationPoint %.17g s is not where the last step ended "
                  "(%.17g s; startTime before the first step): the FMU cannot go back in time "
                  "(canGetAndSetFMUstate = false) nor skip time; fmi2Reset to start over",
                  t, inst->time);
        return fmi2Error;
    }
    if (past_stop_time(inst, t + h)) {
        LOG_ERROR(inst, "fmi2DoStep: step to %.17g s passes stopTime %.17g s", t + h,
                  inst->stop_time);
        return fmi2Error;
    }
    char msg[MSG_LEN];
    fmi2Status status =
        model_status(inst, fmu_step(&inst->model, t, h, msg, sizeof msg), "fmi2DoStep", msg);
    if (status == fmi2Error) return fmi2Error;
    /* the master's time base: libcosim and others round it */
    inst->time = t + h;
    return status;
}

FMI_API fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep", "canRunAsynchronuously=false: no step is ever pending");
}

FMI_API fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStatus", "fmi2DoStep never returns fmi2Pending");
}

FMI_API fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = allowed(c, M_STEP | M_TERMINATED, "fmi2GetRealStatus");
    if (inst == NULL) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || value == NULL) {
        LOG_ERROR(inst, "fmi2GetRealStatus: only fmi2LastSuccessfulTime is available");
        return fmi2Error;
    }
    *value = inst->time;
    return fmi2OK;
}

FMI_API fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s,
                                        fmi2Integer *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetIntegerStatus", "no integer status is defined in FMI 2.0");
}

FMI_API fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s,
                                        fmi2Boolean *value) {
    Instance *inst = allowed(c, M_STEP | M_TERMINATED, "fmi2GetBooleanStatus");
    if (inst == NULL) return fmi2Error;
    if (s != fmi2Terminated || value == NULL) {
        LOG_ERROR(inst, "fmi2GetBooleanStatus: only fmi2Terminated is available");
        return fmi2Error;
    }
    *value = fmi2False; /* the FMUs never ask to stop */
    return fmi2OK;
}

FMI_API fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStringStatus", "fmi2DoStep never returns fmi2Pending");
}
