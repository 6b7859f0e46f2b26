/*
 * FMI 3.0 glue (ModelExchange and CoSimulation) shared by the TDCR FMUs, the
 * FMI 3 sibling of fmi2.c: the same model files and hooks (see fmi2.c), the
 * same value references (model.h, controller.h) plus the independent
 * variable "time".
 *
 * This is the one translation unit of an FMI 3.0 FMU: it includes the
 * FMU's model file (plant.c or controller.c, chosen by tdcr_config.h),
 * whose functions are all static, so the library exports the fmi3*
 * functions only, with or without -fvisibility=hidden.  fmi3Functions.h and
 * the other standard headers come from the importer (FMI 3.0.2, 2.5.1.5:
 * they are not part of the FMU); FMI_API marks the definitions visible so
 * the export does not depend on the header's variant.  Every function of
 * the FMI 3.0 API exists; the capabilities modelDescription.xml declares
 * false (Scheduled Execution, Event Mode in CoSimulation, clocks, FMU state,
 * directional and adjoint derivatives, per-element dependencies,
 * configuration mode, output derivatives) answer fmi3Error.
 *
 * Bad use is answered with fmi3Error and a log message, never a crash:
 * every setter validates all of its values before it writes any, so a
 * rejected call changes no value.  As the standard prescribes (section 2.3,
 * super state "FMU State Setable"), an instance that returned fmi3Error is
 * in state Terminated afterwards: its values stay readable, and fmi3Reset
 * (or fmi3FreeInstance) starts over.  No output is ever NaN or infinite: a
 * state whose outputs would be is refused.  Bending past theta_max
 * (model.c's bending limit) is no error: the call that goes past it returns
 * fmi3Warning and logs which tendon or segment, once per excursion (in
 * ModelExchange the accepted state: see fmi2.c).
 *
 * The state machine of FMI 3.0.2 is followed: no getter in Instantiated
 * (the start values are in modelDescription.xml); continuous-time states
 * can be set with fmi3SetFloat64 in Event and Continuous-Time Mode (Model
 * Exchange).  Time: with stopTimeDefined, fmi3DoStep past stopTime is an
 * error; fmi3SetTime past it returns fmi3Warning and logs it once (a
 * variable-step solver evaluates past the end and interpolates back; see
 * fmi2.c).  fmi3DoStep must start where the last step ended
 * (at startTime first): the FMU cannot go back (canGetAndSetFMUState =
 * false) and does not skip time.  Both comparisons allow round-off (1e-9
 * relative).
 *
 * Logging follows the standard too: with loggingOn = false the FMU calls
 * logMessage only to say why an instantiation failed; loggingOn = true
 * enables the errors and warnings.
 */
#include "tdcr_config.h"
#if defined(TDCR_FMU_CONTROLLER)
#include "controller.c"
#else
#include "plant.c"
#endif

#include <stdarg.h>
#include <stdlib.h>

#include "fmi3Functions.h"

#if defined(__GNUC__)
#define FMI_API __attribute__((visibility("default")))
#else
#define FMI_API
#endif

/* The independent variable "time" (s) follows the model's variables. */
#define VR_TIME FMU_VR_END
#define VR_END (FMU_VR_END + 1)
/* room for the continuous states, also for a model without any */
#define NX_ALLOC (FMU_NX > 0 ? FMU_NX : 1)
#define MSG_LEN 512

/* Instance modes of the FMI 3.0 state machine, as bit flags for masks. */
enum {
    M_INSTANTIATED = 1 << 0,
    M_INIT = 1 << 1,
    M_EVENT = 1 << 2,      /* ME only: CoSimulation has hasEventMode = false */
    M_CONTINUOUS = 1 << 3, /* ME */
    M_STEP = 1 << 4,       /* CS */
    M_TERMINATED = 1 << 5
};

#define M_ALL (M_INSTANTIATED | M_INIT | M_EVENT | M_CONTINUOUS | M_STEP | M_TERMINATED)
#define M_MODEL_EVAL (M_INIT | M_EVENT | M_CONTINUOUS | M_TERMINATED)

/* Log categories of modelDescription.xml, as bit flags. */
enum { LOG_ERRORS = 1 << 0, LOG_CALLS = 1 << 1, LOG_WARNINGS = 1 << 2 };
#define LOG_ALL (LOG_ERRORS | LOG_CALLS | LOG_WARNINGS)
#define LOG_ON (LOG_ERRORS | LOG_WARNINGS) /* the set that loggingOn = true enables */

typedef struct {
    FmuModel model;
    int cosim; /* 1: CoSimulation, 0: ModelExchange */
    int mode;
    double time;
    int stop_time_defined;
    double stop_time;     /* s */
    int warned_stop_time; /* fmi3SetTime past stopTime was logged */
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    unsigned log_mask; /* enabled categories; 0 = logging off */
    int prepared;      /* solve matrices and initial state match the parameters */
    char *resources;   /* the resourcePath given at instantiation, or NULL */
    int limit_reported;  /* the accepted state's bending past theta_max was logged */
    char limit_msg[512]; /* why the last state set is past the limit */
    unsigned alive;      /* INSTANCE_ALIVE until freed */
    void *next_dead;     /* the next freed instance kept for reuse */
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


/* Format, escape '#' (FMI 3 marks value references as #vr#) and send. */
static void emit(fmi3LogMessageCallback log, fmi3InstanceEnvironment env, fmi3Status status,
                 const char *category, const char *fmt, va_list ap) {
    char buf[1024], out[2048];
    vsnprintf(buf, sizeof buf, fmt, ap);
    size_t j = 0;
    for (size_t i = 0; buf[i] != '\0' && j + 2 < sizeof out; i++) {
        if (buf[i] == '#') out[j++] = '#';
        out[j++] = buf[i];
    }
    out[j] = '\0';
    log(env, status, category, out);
}

static void log_msg(Instance *inst, fmi3Status status, unsigned category, const char *fmt, ...) {
    if (inst == NULL || inst->log == NULL || !(inst->log_mask & category)) return;
    va_list ap;
    va_start(ap, fmt);
    const char *name = category == LOG_ERRORS     ? "logStatusError"
                       : category == LOG_WARNINGS ? "logStatusWarning"
                                                  : "logCalls";
    emit(inst->log, inst->env, status, name, fmt, ap);
    va_end(ap);
}

/* Why an instantiation failed: always told, there is no instance to ask later. */
static void log_instantiate(fmi3LogMessageCallback log, fmi3InstanceEnvironment env,
                            const char *fmt, ...) {
    if (log == NULL) return;
    va_list ap;
    va_start(ap, fmt);
    emit(log, env, fmi3Error, "logStatusError", fmt, ap);
    va_end(ap);
}

/* Log an error and move to Terminated, as the standard requires after fmi3Error. */
static fmi3Status fail(Instance *inst, const char *fmt, ...) {
    if (inst == NULL) return fmi3Error;
    if (inst->log != NULL && (inst->log_mask & LOG_ERRORS)) {
        va_list ap;
        va_start(ap, fmt);
        emit(inst->log, inst->env, fmi3Error, "logStatusError", fmt, ap);
        va_end(ap);
    }
    inst->mode = M_TERMINATED;
    return fmi3Error;
}

/* The status of a model result (TDCR_OK, TDCR_WARNING, TDCR_ERROR), its message logged. */
static fmi3Status model_status(Instance *inst, int rc, const char *fn, const char *msg) {
    if (rc == TDCR_OK) return fmi3OK;
    if (rc == TDCR_WARNING) {
        log_msg(inst, fmi3Warning, LOG_WARNINGS, "%s: %s", fn, msg);
        return fmi3Warning;
    }
    return fail(inst, "%s: %s", fn, msg);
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
        case M_STEP: return "StepMode";
        default: return "Terminated";
    }
}

/* The instance, or NULL (after fail()) if the call is not allowed now. */
static Instance *allowed(fmi3Instance instance, int mask, const char *fn) {
    Instance *inst = live(instance);
    if (inst == NULL) return NULL;
    if (!(inst->mode & mask)) {
        fail(inst, "%s: not allowed in state %s", fn, mode_name(inst->mode));
        return NULL;
    }
    return inst;
}

/* As allowed(), for the functions the standard reserves to Model Exchange. */
static Instance *allowed_me(fmi3Instance instance, int mask, const char *fn) {
    Instance *inst = live(instance);
    if (inst != NULL && inst->cosim) {
        fail(inst, "%s: can only be called in Model Exchange (this is a CoSimulation instance)",
             fn);
        return NULL;
    }
    return allowed(instance, mask, fn);
}

/* Make the solve matrices, the initial state and the outputs current. */
static fmi3Status prepare(Instance *inst, const char *fn) {
    if (inst->prepared) return fmi3OK;
    char msg[MSG_LEN];
    if (fmu_prepare(&inst->model, inst->resources, msg, sizeof msg) != TDCR_OK) {
        return fail(inst, "%s: invalid parameters: %s", fn, msg);
    }
    inst->prepared = 1;
    return fmi3OK;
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
static double *real_ptr(Instance *inst, fmi3ValueReference vr) {
    if (vr == VR_TIME) return &inst->time;
    return fmu_real(&inst->model, vr);
}

static int is_input(fmi3ValueReference vr) { return fmu_causality(vr) == FMU_INPUT; }
static int is_parameter(fmi3ValueReference vr) { return fmu_causality(vr) == FMU_PARAMETER; }
static int is_state(fmi3ValueReference vr) { return fmu_causality(vr) == FMU_STATE; }
/* the Float64 variables: the model's Real ones and time */
static int is_float64(fmi3ValueReference vr) { return vr == VR_TIME || fmu_type(vr) == FMU_REAL; }

/* Make the outputs those of the current time and inputs (the controller's feedthrough). */
static fmi3Status update(Instance *inst, const char *fn) {
    char msg[MSG_LEN];
    if (fmu_update(&inst->model, inst->time, msg, sizeof msg) != TDCR_OK) {
        return fail(inst, "%s: %s", fn, msg);
    }
    return fmi3OK;
}

/* Scalar variables only: one value per value reference. */
static fmi3Status check_vector(Instance *inst, const char *fn, const fmi3ValueReference vr[],
                               size_t nvr, const void *values, size_t nValues) {
    if (nValues != nvr) {
        return fail(inst, "%s: %u value references but nValues = %u (all variables are scalars)",
                    fn, (unsigned)nvr, (unsigned)nValues);
    }
    if (nvr > 0 && (vr == NULL || values == NULL)) {
        return fail(inst, "%s: NULL valueReferences[] or values[]", fn);
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= VR_END) return fail(inst, "%s: unknown value reference %u", fn, (unsigned)vr[i]);
    }
    return fmi3OK;
}

/* ---------------------------------------------------------------- common */

FMI_API const char *fmi3GetVersion(void) { return fmi3Version; }

FMI_API fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                                       size_t nCategories, const fmi3String categories[]) {
    Instance *inst = allowed(instance, M_ALL, "fmi3SetDebugLogging");
    if (inst == NULL) return fmi3Error;
    unsigned mask = 0;
    if (nCategories > 0 && categories == NULL) {
        return fail(inst, "fmi3SetDebugLogging: NULL categories[] for %u categories",
                    (unsigned)nCategories);
    }
    for (size_t i = 0; i < nCategories; i++) {
        const char *cat = categories[i];
        if (cat != NULL && strcmp(cat, "logStatusError") == 0) {
            mask |= LOG_ERRORS;
        } else if (cat != NULL && strcmp(cat, "logStatusWarning") == 0) {
            mask |= LOG_WARNINGS;
        } else if (cat != NULL && strcmp(cat, "logCalls") == 0) {
            mask |= LOG_CALLS;
        } else {
            return fail(inst, "fmi3SetDebugLogging: unknown log category %s",
                        cat ? cat : "(null)");
        }
    }
    /* loggingOn with no categories: all of them (FMI 3.0, fmi3SetDebugLogging) */
    inst->log_mask = loggingOn ? (nCategories == 0 ? LOG_ALL : mask) : 0u;
    return fmi3OK;
}

static Instance *instantiate(fmi3String instanceName, fmi3String instantiationToken,
                             fmi3String resourcePath, fmi3Boolean loggingOn,
                             fmi3InstanceEnvironment env,
                             fmi3LogMessageCallback logMessage, int cosim, const char *fn) {
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_instantiate(logMessage, env, "%s: missing instance name", fn);
        return NULL;
    }
    if (instantiationToken == NULL || strcmp(instantiationToken, FMU_GUID) != 0) {
        log_instantiate(logMessage, env,
                        "%s: instantiationToken %s does not match this binary's %s "
                        "(modelDescription.xml and binary come from different builds)",
                        fn, instantiationToken ? instantiationToken : "(null)", FMU_GUID);
        return NULL;
    }
    Instance *inst = new_instance();
    if (inst == NULL) {
        log_instantiate(logMessage, env, "%s: out of memory", fn);
        return NULL;
    }
    if (resourcePath != NULL) {
        size_t n = strlen(resourcePath) + 1;
        inst->resources = (char *)malloc(n);
        if (inst->resources == NULL) {
            drop_instance(inst);
            log_instantiate(logMessage, env, "%s: out of memory", fn);
            return NULL;
        }
        memcpy(inst->resources, resourcePath, n);
    }
    inst->cosim = cosim;
    inst->env = env;
    inst->log = logMessage;
    /* the vendor-defined set for loggingOn: the errors and warnings */
    inst->log_mask = loggingOn ? LOG_ON : 0u;
    inst->mode = M_INSTANTIATED;
    set_start_values(inst);
    log_msg(inst, fmi3OK, LOG_CALLS, "%s: instance %s", fn, instanceName);
    return inst;
}

FMI_API fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName,
                                                  fmi3String instantiationToken,
                                                  fmi3String resourcePath, fmi3Boolean visible,
                                                  fmi3Boolean loggingOn,
                                                  fmi3InstanceEnvironment instanceEnvironment,
                                                  fmi3LogMessageCallback logMessage) {
    (void)visible;
    return instantiate(instanceName, instantiationToken, resourcePath, loggingOn,
                       instanceEnvironment, logMessage, 0, "fmi3InstantiateModelExchange");
}

FMI_API fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)visible;
    (void)earlyReturnAllowed; /* fmi3DoStep never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate; /* providesIntermediateUpdate = false: never called */
    const char *fn = "fmi3InstantiateCoSimulation";
    if (eventModeUsed) {
        log_instantiate(logMessage, instanceEnvironment,
                        "%s: eventModeUsed = true, but the FMU has hasEventMode = false", fn);
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        log_instantiate(logMessage, instanceEnvironment,
                        "%s: %u required intermediate variables, but no variable has "
                        "intermediateUpdate = true",
                        fn, (unsigned)nRequiredIntermediateVariables);
        return NULL;
    }
    return instantiate(instanceName, instantiationToken, resourcePath, loggingOn,
                       instanceEnvironment, logMessage, 1, fn);
}

FMI_API fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    log_instantiate(logMessage, instanceEnvironment,
                    "fmi3InstantiateScheduledExecution: not supported (the FMU has no "
                    "<ScheduledExecution> interface)");
    return NULL;
}

FMI_API void fmi3FreeInstance(fmi3Instance instance) {
    Instance *inst = live(instance);
    if (inst == NULL) return; /* NULL: a no-op, as the standard asks; or freed before */
    free(inst->resources);
    drop_instance(inst);
}

FMI_API fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                               fmi3Float64 tolerance, fmi3Float64 startTime,
                                               fmi3Boolean stopTimeDefined,
                                               fmi3Float64 stopTime) {
    (void)toleranceDefined; /* an integrator: the FMU has no solver tolerance */
    (void)tolerance;
    Instance *inst = allowed(instance, M_INSTANTIATED, "fmi3EnterInitializationMode");
    if (inst == NULL) return fmi3Error;
    if (!isfinite(startTime) || (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime))) {
        return fail(inst,
                    "fmi3EnterInitializationMode: need a finite startTime <= stopTime, got %g, %g",
                    startTime, stopTime);
    }
    inst->time = startTime;
    inst->stop_time_defined = stopTimeDefined ? 1 : 0;
    inst->stop_time = stopTime;
    inst->mode = M_INIT;
    return fmi3OK;
}

FMI_API fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance *inst = allowed(instance, M_INIT, "fmi3ExitInitializationMode");
    if (inst == NULL) return fmi3Error;
    if (prepare(inst, "fmi3ExitInitializationMode") != fmi3OK) return fmi3Error;
    inst->mode = inst->cosim ? M_STEP : M_EVENT;
    return fmi3OK;
}

FMI_API fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    Instance *inst = live(instance);
    if (inst != NULL && inst->cosim) {
        return fail(inst, "fmi3EnterEventMode: not supported in CoSimulation (hasEventMode = false)");
    }
    inst = allowed(instance, M_CONTINUOUS, "fmi3EnterEventMode");
    if (inst == NULL) return fmi3Error;
    inst->mode = M_EVENT;
    return fmi3OK;
}

FMI_API fmi3Status fmi3Terminate(fmi3Instance instance) {
    Instance *inst = allowed(instance, M_EVENT | M_CONTINUOUS | M_STEP, "fmi3Terminate");
    if (inst == NULL) return fmi3Error;
    inst->mode = M_TERMINATED;
    return fmi3OK;
}

FMI_API fmi3Status fmi3Reset(fmi3Instance instance) {
    Instance *inst = allowed(instance, M_ALL, "fmi3Reset");
    if (inst == NULL) return fmi3Error;
    set_start_values(inst);
    inst->mode = M_INSTANTIATED;
    return fmi3OK;
}

/* ------------------------------------------------------- getters/setters */

/* FMI 3.0.2, 2.3: no getter in Instantiated (the start values are in modelDescription.xml) */
#define M_GET (M_INIT | M_EVENT | M_CONTINUOUS | M_STEP | M_TERMINATED)
#define M_SET (M_INSTANTIATED | M_INIT | M_EVENT | M_CONTINUOUS | M_STEP)

FMI_API fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    const char *fn = "fmi3GetFloat64";
    Instance *inst = allowed(instance, M_GET, fn);
    if (inst == NULL) return fmi3Error;
    const fmi3ValueReference *vr = valueReferences;
    if (check_vector(inst, fn, vr, nValueReferences, values, nValues) != fmi3OK) return fmi3Error;
    if (nValueReferences == 0) return fmi3OK;
    int outputs = 0;
    for (size_t i = 0; i < nValueReferences; i++) {
        if (!is_float64(vr[i])) {
            return fail(inst, "%s: value reference %u is no Float64 variable", fn,
                        (unsigned)vr[i]);
        }
        outputs = outputs || fmu_causality(vr[i]) == FMU_OUTPUT;
    }
    if (prepare(inst, fn) != fmi3OK) return fmi3Error;
    if (outputs && update(inst, fn) != fmi3OK) return fmi3Error;
    for (size_t i = 0; i < nValueReferences; i++) values[i] = *real_ptr(inst, vr[i]);
    return fmi3OK;
}

/* fmi3OK if fmi3SetFloat64 may set value reference vr now; else fail() says why. */
static fmi3Status settable(Instance *inst, fmi3ValueReference vr) {
    const char *fn = "fmi3SetFloat64";
    if (is_input(vr)) return fmi3OK;
    if (is_parameter(vr)) {
        if (inst->mode & (M_INSTANTIATED | M_INIT)) return fmi3OK;
        return fail(inst,
                    "%s: value reference %u is a fixed parameter; it can only be set before "
                    "fmi3ExitInitializationMode",
                    fn, (unsigned)vr);
    }
    if (is_state(vr)) {
        /* FMI 3.0.2: continuous-time states in Event and Continuous-Time Mode (ME) */
        if (!inst->cosim && (inst->mode & (M_EVENT | M_CONTINUOUS))) return fmi3OK;
        return fail(inst,
                    "%s: value reference %u is a continuous-time state and cannot be set in state "
                    "%s (only in Model Exchange's EventMode and ContinuousTimeMode; or with "
                    "fmi3SetContinuousStates)",
                    fn, (unsigned)vr, mode_name(inst->mode));
    }
    if (vr == VR_TIME) {
        return fail(inst,
                    "%s: value reference %u is the independent variable time; it is set by "
                    "fmi3EnterInitializationMode, fmi3SetTime and fmi3DoStep",
                    fn, (unsigned)vr);
    }
    return fail(inst,
                "%s: value reference %u is an output or a calculated variable and cannot be set "
                "(states: fmi3SetContinuousStates)",
                fn, (unsigned)vr);
}

FMI_API fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 values[],
                                  size_t nValues) {
    const char *fn = "fmi3SetFloat64";
    Instance *inst = allowed(instance, M_SET, fn);
    if (inst == NULL) return fmi3Error;
    const fmi3ValueReference *vr = valueReferences;
    if (check_vector(inst, fn, vr, nValueReferences, values, nValues) != fmi3OK) return fmi3Error;
    int sets_state = 0;
    for (size_t i = 0; i < nValueReferences; i++) {
        if (!is_float64(vr[i])) {
            return fail(inst, "%s: value reference %u is no Float64 variable", fn,
                        (unsigned)vr[i]);
        }
        if (!isfinite(values[i])) {
            return fail(inst, "%s: value reference %u: non-finite value %g", fn, (unsigned)vr[i],
                        values[i]);
        }
        if (settable(inst, vr[i]) != fmi3OK) return fmi3Error;
        sets_state = sets_state || is_state(vr[i]);
    }
    fmi3Status status = fmi3OK;
    if (sets_state) {
        double q[NX_ALLOC];
        char msg[MSG_LEN];
        fmu_get_states(&inst->model, q);
        for (size_t i = 0; i < nValueReferences; i++) {
            if (is_state(vr[i])) q[fmu_state_index(vr[i])] = values[i];
        }
        status = model_status(inst, fmu_set_states(&inst->model, q, msg, sizeof msg), fn, msg);
        if (status == fmi3Error) return fmi3Error;
    }
    for (size_t i = 0; i < nValueReferences; i++) {
        if (is_state(vr[i])) continue;
        *real_ptr(inst, vr[i]) = values[i];
        if (is_parameter(vr[i])) inst->prepared = 0;
        if (is_input(vr[i])) fmu_inputs_changed(&inst->model);
    }
    return status;
}

/* An error for a variable type the FMU does not have. */
static fmi3Status no_such_vr(fmi3Instance instance, int mask, const char *fn,
                             const fmi3ValueReference vr[], size_t nvr) {
    Instance *inst = allowed(instance, mask, fn);
    if (inst == NULL) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    if (FMU_HAS_INTEGERS) {
        return fail(inst, "%s: unknown value reference %u (%s has only Float64, Int32 and "
                    "Boolean variables)", fn, vr ? (unsigned)vr[0] : 0u, FMU_WHAT);
    }
    return fail(inst, "%s: unknown value reference %u (%s has only Float64 variables)", fn,
                vr ? (unsigned)vr[0] : 0u, FMU_WHAT);
}

/*
 * The Int32 (type FMU_INTEGER) and Boolean (FMU_BOOLEAN) variables, all of
 * them fixed parameters: check every value reference, then copy between
 * the model's int and the caller's array (get or set, one of them NULL).
 */
static fmi3Status int_values(fmi3Instance instance, int mask, const char *fn, int type,
                             const fmi3ValueReference vr[], size_t nvr, size_t nValues,
                             fmi3Int32 *get_i, const fmi3Int32 *set_i, fmi3Boolean *get_b,
                             const fmi3Boolean *set_b) {
    if (!FMU_HAS_INTEGERS) return no_such_vr(instance, mask, fn, vr, nvr);
    Instance *inst = allowed(instance, mask, fn);
    if (inst == NULL) return fmi3Error;
    const void *values = get_i ? (const void *)get_i
                         : set_i ? (const void *)set_i
                         : get_b ? (const void *)get_b
                                 : (const void *)set_b;
    if (nValues != nvr) {
        return fail(inst, "%s: %u value references but nValues = %u (all variables are scalars)",
                    fn, (unsigned)nvr, (unsigned)nValues);
    }
    if (nvr == 0) return fmi3OK;
    if (vr == NULL || values == NULL) return fail(inst, "%s: NULL valueReferences[] or values[]", fn);
    int setting = set_i != NULL || set_b != NULL;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= FMU_VR_END || fmu_type(vr[i]) != type) {
            return fail(inst, "%s: unknown value reference %u (no %s variable)", fn,
                        (unsigned)vr[i], type == FMU_INTEGER ? "Int32" : "Boolean");
        }
        if (setting && !(inst->mode & (M_INSTANTIATED | M_INIT))) {
            return fail(inst,
                        "%s: value reference %u is a fixed parameter; it can only be set before "
                        "fmi3ExitInitializationMode",
                        fn, (unsigned)vr[i]);
        }
    }
    for (size_t i = 0; i < nvr; i++) {
        int *p = fmu_int(&inst->model, vr[i]);
        if (set_i != NULL) *p = (int)set_i[i];
        if (set_b != NULL) *p = set_b[i] ? 1 : 0;
        if (get_i != NULL) get_i[i] = (fmi3Int32)*p;
        if (get_b != NULL) get_b[i] = *p ? fmi3True : fmi3False;
        if (setting) inst->prepared = 0;
    }
    return fmi3OK;
}

FMI_API fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                fmi3Int32 values[], size_t nValues) {
    return int_values(instance, M_GET, "fmi3GetInt32", FMU_INTEGER, vr, nvr, nValues, values,
                      NULL, NULL, NULL);
}

FMI_API fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3Int32 values[], size_t nValues) {
    return int_values(instance, M_SET, "fmi3SetInt32", FMU_INTEGER, vr, nvr, nValues, NULL,
                      values, NULL, NULL);
}

FMI_API fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Boolean values[], size_t nValues) {
    return int_values(instance, M_GET, "fmi3GetBoolean", FMU_BOOLEAN, vr, nvr, nValues, NULL,
                      NULL, values, NULL);
}

FMI_API fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Boolean values[], size_t nValues) {
    return int_values(instance, M_SET, "fmi3SetBoolean", FMU_BOOLEAN, vr, nvr, nValues, NULL,
                      NULL, NULL, values);
}

#define NO_GETTER(NAME, TYPE)                                                              \
    FMI_API fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                            TYPE values[], size_t nValues) {                               \
        (void)values;                                                                      \
        (void)nValues;                                                                     \
        return no_such_vr(instance, M_GET, #NAME, vr, nvr);                                \
    }

#define NO_SETTER(NAME, TYPE)                                                              \
    FMI_API fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                            const TYPE values[], size_t nValues) {                         \
        (void)values;                                                                      \
        (void)nValues;                                                                     \
        return no_such_vr(instance, M_SET, #NAME, vr, nvr);                                \
    }

NO_GETTER(fmi3GetFloat32, fmi3Float32)
NO_GETTER(fmi3GetInt8, fmi3Int8)
NO_GETTER(fmi3GetUInt8, fmi3UInt8)
NO_GETTER(fmi3GetInt16, fmi3Int16)
NO_GETTER(fmi3GetUInt16, fmi3UInt16)
NO_GETTER(fmi3GetUInt32, fmi3UInt32)
NO_GETTER(fmi3GetInt64, fmi3Int64)
NO_GETTER(fmi3GetUInt64, fmi3UInt64)
NO_GETTER(fmi3GetString, fmi3String)

NO_SETTER(fmi3SetFloat32, fmi3Float32)
NO_SETTER(fmi3SetInt8, fmi3Int8)
NO_SETTER(fmi3SetUInt8, fmi3UInt8)
NO_SETTER(fmi3SetInt16, fmi3Int16)
NO_SETTER(fmi3SetUInt16, fmi3UInt16)
NO_SETTER(fmi3SetUInt32, fmi3UInt32)
NO_SETTER(fmi3SetInt64, fmi3Int64)
NO_SETTER(fmi3SetUInt64, fmi3UInt64)
NO_SETTER(fmi3SetString, fmi3String)

FMI_API fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                 size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_such_vr(instance, M_GET, "fmi3GetBinary", vr, nvr);
}

FMI_API fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                 const size_t valueSizes[], const fmi3Binary values[],
                                 size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_such_vr(instance, M_SET, "fmi3SetBinary", vr, nvr);
}

/* ------------------------------- capabilities declared false: stubs */

static fmi3Status unsupported(fmi3Instance instance, const char *fn, const char *why) {
    return fail(live(instance), "%s: not supported (%s)", fn, why);
}

#define NO_CLOCKS FMU_WHAT " has no clocks"

FMI_API fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                fmi3Clock values[]) {
    (void)vr;
    (void)nvr;
    (void)values;
    return unsupported(instance, "fmi3GetClock", NO_CLOCKS);
}

FMI_API fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3Clock values[]) {
    (void)vr;
    (void)nvr;
    (void)values;
    return unsupported(instance, "fmi3SetClock", NO_CLOCKS);
}

FMI_API fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                                       fmi3ValueReference valueReference,
                                                       size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies",
                       "providesPerElementDependencies = false; see <ModelStructure>");
}

FMI_API fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                               size_t elementIndicesOfDependent[],
                                               fmi3ValueReference independents[],
                                               size_t elementIndicesOfIndependents[],
                                               fmi3DependencyKind dependencyKinds[],
                                               size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies",
                       "providesPerElementDependencies = false; see <ModelStructure>");
}

FMI_API fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    (void)FMUState;
    return unsupported(instance, "fmi3GetFMUState", "canGetAndSetFMUState = false");
}

FMI_API fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    (void)FMUState;
    return unsupported(instance, "fmi3SetFMUState", "canGetAndSetFMUState = false");
}

FMI_API fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    (void)FMUState;
    return unsupported(instance, "fmi3FreeFMUState", "canGetAndSetFMUState = false");
}

FMI_API fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                              size_t *size) {
    (void)FMUState;
    (void)size;
    return unsupported(instance, "fmi3SerializedFMUStateSize", "canSerializeFMUState = false");
}

FMI_API fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                         fmi3Byte serializedState[], size_t size) {
    (void)FMUState;
    (void)serializedState;
    (void)size;
    return unsupported(instance, "fmi3SerializeFMUState", "canSerializeFMUState = false");
}

FMI_API fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                           size_t size, fmi3FMUState *FMUState) {
    (void)serializedState;
    (void)size;
    (void)FMUState;
    return unsupported(instance, "fmi3DeserializeFMUState", "canSerializeFMUState = false");
}

FMI_API fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance,
                                                const fmi3ValueReference unknowns[],
                                                size_t nUnknowns, const fmi3ValueReference knowns[],
                                                size_t nKnowns, const fmi3Float64 seed[],
                                                size_t nSeed, fmi3Float64 sensitivity[],
                                                size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetDirectionalDerivative",
                       "providesDirectionalDerivatives = false");
}

FMI_API fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance,
                                            const fmi3ValueReference unknowns[], size_t nUnknowns,
                                            const fmi3ValueReference knowns[], size_t nKnowns,
                                            const fmi3Float64 seed[], size_t nSeed,
                                            fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetAdjointDerivative", "providesAdjointDerivatives = false");
}

FMI_API fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterConfigurationMode", FMU_WHAT " has no structural parameters");
}

FMI_API fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3ExitConfigurationMode", FMU_WHAT " has no structural parameters");
}

FMI_API fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                          size_t nvr, fmi3Float64 intervals[],
                                          fmi3IntervalQualifier qualifiers[]) {
    (void)vr;
    (void)nvr;
    (void)intervals;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

FMI_API fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                           size_t nvr, fmi3UInt64 counters[],
                                           fmi3UInt64 resolutions[],
                                           fmi3IntervalQualifier qualifiers[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

FMI_API fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                       size_t nvr, fmi3Float64 shifts[]) {
    (void)vr;
    (void)nvr;
    (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

FMI_API fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                        size_t nvr, fmi3UInt64 counters[],
                                        fmi3UInt64 resolutions[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

FMI_API fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                          size_t nvr, const fmi3Float64 intervals[]) {
    (void)vr;
    (void)nvr;
    (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

FMI_API fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                           size_t nvr, const fmi3UInt64 counters[],
                                           const fmi3UInt64 resolutions[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

FMI_API fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                       size_t nvr, const fmi3Float64 shifts[]) {
    (void)vr;
    (void)nvr;
    (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

FMI_API fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                        size_t nvr, const fmi3UInt64 counters[],
                                        const fmi3UInt64 resolutions[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

FMI_API fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return unsupported(instance, "fmi3EvaluateDiscreteStates",
                       "providesEvaluateDiscreteStates = false");
}

/*
 * The states an integrator sets (fmi3SetContinuousStates) are its trials, and a
 * stiff one (CVODE) tries states past theta_max and steps back: no warning
 * for them (CVODE takes a warning there for a failed right-hand side and
 * stops).  The state the integrator accepts (fmi3CompletedIntegratorStep, an
 * event update) is warned of, once per excursion past the limit.
 */
static fmi3Status set_trial_states(Instance *inst, const double x[], const char *fn) {
    char msg[MSG_LEN];
    int rc = fmu_set_states(&inst->model, x, msg, sizeof msg);
    if (rc == TDCR_ERROR) return model_status(inst, rc, fn, msg);
    if (fmu_past_limit(&inst->model)) {
        snprintf(inst->limit_msg, sizeof inst->limit_msg, "%s", msg);
    }
    return fmi3OK;
}

static fmi3Status accepted_state(Instance *inst, const char *fn) {
    if (!fmu_past_limit(&inst->model)) {
        inst->limit_reported = 0;
        return fmi3OK;
    }
    if (inst->limit_reported) return fmi3OK;
    inst->limit_reported = 1;
    log_msg(inst, fmi3Warning, LOG_WARNINGS, "%s: %s", fn, inst->limit_msg);
    return fmi3Warning;
}

FMI_API fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance,
                                            fmi3Boolean *discreteStatesNeedUpdate,
                                            fmi3Boolean *terminateSimulation,
                                            fmi3Boolean *nominalsOfContinuousStatesChanged,
                                            fmi3Boolean *valuesOfContinuousStatesChanged,
                                            fmi3Boolean *nextEventTimeDefined,
                                            fmi3Float64 *nextEventTime) {
    Instance *inst = allowed(instance, M_EVENT, "fmi3UpdateDiscreteStates");
    if (inst == NULL) return fmi3Error;
    if (discreteStatesNeedUpdate == NULL || terminateSimulation == NULL ||
        nominalsOfContinuousStatesChanged == NULL || valuesOfContinuousStatesChanged == NULL ||
        nextEventTimeDefined == NULL || nextEventTime == NULL) {
        return fail(inst, "fmi3UpdateDiscreteStates: NULL argument");
    }
    /* no discrete states, no events: one iteration settles everything */
    *discreteStatesNeedUpdate = fmi3False;
    *terminateSimulation = fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = fmi3False;
    *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    return accepted_state(inst, "fmi3UpdateDiscreteStates");
}

/* --------------------------------------------------------- ModelExchange */

FMI_API fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    Instance *inst = allowed_me(instance, M_EVENT, "fmi3EnterContinuousTimeMode");
    if (inst == NULL) return fmi3Error;
    inst->mode = M_CONTINUOUS;
    return fmi3OK;
}

FMI_API fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                               fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                               fmi3Boolean *enterEventMode,
                                               fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *inst = allowed_me(instance, M_CONTINUOUS, "fmi3CompletedIntegratorStep");
    if (inst == NULL) return fmi3Error;
    if (enterEventMode == NULL || terminateSimulation == NULL) {
        return fail(inst, "fmi3CompletedIntegratorStep: NULL argument");
    }
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return accepted_state(inst, "fmi3CompletedIntegratorStep");
}

FMI_API fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    Instance *inst = allowed_me(instance, M_EVENT | M_CONTINUOUS, "fmi3SetTime");
    if (inst == NULL) return fmi3Error;
    if (!isfinite(time)) return fail(inst, "fmi3SetTime: non-finite time %g", time);
    inst->time = time;
    if (past_stop_time(inst, time)) {
        if (!inst->warned_stop_time) {
            log_msg(inst, fmi3Warning, LOG_WARNINGS,
                    "fmi3SetTime: time %.17g s is past stopTime %.17g s (the outputs there are "
                    "the model's, for a solver that steps over the end; not logged again)",
                    time, inst->stop_time);
        }
        inst->warned_stop_time = 1;
        return fmi3Warning;
    }
    return fmi3OK;
}

static fmi3Status check_states(Instance *inst, const char *fn, const void *x, size_t nx) {
    if (nx == 0 && FMU_NX == 0) return fmi3OK; /* nothing to copy: NULL is fine */
    if (x == NULL) return fail(inst, "%s: NULL array", fn);
    if (nx != FMU_NX) {
        return fail(inst, "%s: expected %d states, got %u", fn, FMU_NX, (unsigned)nx);
    }
    return fmi3OK;
}

FMI_API fmi3Status fmi3SetContinuousStates(fmi3Instance instance,
                                           const fmi3Float64 continuousStates[],
                                           size_t nContinuousStates) {
    const char *fn = "fmi3SetContinuousStates";
    Instance *inst = allowed_me(instance, M_CONTINUOUS, fn);
    if (inst == NULL) return fmi3Error;
    const fmi3Float64 *x = continuousStates;
    if (check_states(inst, fn, x, nContinuousStates) != fmi3OK) return fmi3Error;
    return set_trial_states(inst, x, fn);
}

FMI_API fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance,
                                                     fmi3Float64 derivatives[],
                                                     size_t nContinuousStates) {
    const char *fn = "fmi3GetContinuousStateDerivatives";
    Instance *inst = allowed_me(instance, M_MODEL_EVAL, fn);
    if (inst == NULL) return fmi3Error;
    if (check_states(inst, fn, derivatives, nContinuousStates) != fmi3OK) return fmi3Error;
    fmu_get_derivatives(&inst->model, derivatives);
    return fmi3OK;
}

FMI_API fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                          size_t nEventIndicators) {
    (void)eventIndicators;
    Instance *inst = allowed_me(instance, M_MODEL_EVAL, "fmi3GetEventIndicators");
    if (inst == NULL) return fmi3Error;
    if (nEventIndicators != 0) {
        return fail(inst, "fmi3GetEventIndicators: %s has no event indicators, asked for %u",
                    FMU_WHAT, (unsigned)nEventIndicators);
    }
    return fmi3OK;
}

FMI_API fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                           size_t nContinuousStates) {
    const char *fn = "fmi3GetContinuousStates";
    Instance *inst = allowed_me(instance, M_MODEL_EVAL, fn);
    if (inst == NULL) return fmi3Error;
    if (check_states(inst, fn, continuousStates, nContinuousStates) != fmi3OK) return fmi3Error;
    if (prepare(inst, fn) != fmi3OK) return fmi3Error;
    fmu_get_states(&inst->model, continuousStates);
    return fmi3OK;
}

FMI_API fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                                     size_t nContinuousStates) {
    const char *fn = "fmi3GetNominalsOfContinuousStates";
    Instance *inst = allowed_me(instance, M_MODEL_EVAL, fn);
    if (inst == NULL) return fmi3Error;
    if (check_states(inst, fn, nominals, nContinuousStates) != fmi3OK) return fmi3Error;
    for (size_t i = 0; i < nContinuousStates; i++) nominals[i] = 1.0; /* no nominal attribute */
    return fmi3OK;
}

FMI_API fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    Instance *inst = allowed_me(instance, M_ALL, "fmi3GetNumberOfEventIndicators");
    if (inst == NULL) return fmi3Error;
    if (nEventIndicators == NULL) return fail(inst, "fmi3GetNumberOfEventIndicators: NULL argument");
    *nEventIndicators = 0;
    return fmi3OK;
}

FMI_API fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance,
                                                   size_t *nContinuousStates) {
    Instance *inst = allowed_me(instance, M_ALL, "fmi3GetNumberOfContinuousStates");
    if (inst == NULL) return fmi3Error;
    if (nContinuousStates == NULL) {
        return fail(inst, "fmi3GetNumberOfContinuousStates: NULL argument");
    }
    *nContinuousStates = FMU_NX;
    return fmi3OK;
}

/* ---------------------------------------------------------- CoSimulation */

FMI_API fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterStepMode",
                       "hasEventMode = false: CoSimulation goes from fmi3ExitInitializationMode "
                       "straight to Step Mode");
}

FMI_API fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                            const fmi3ValueReference valueReferences[],
                                            size_t nValueReferences, const fmi3Int32 orders[],
                                            fmi3Float64 values[], size_t nValues) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return unsupported(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder = 0");
}

FMI_API fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                              fmi3Float64 communicationStepSize,
                              fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                              fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                              fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *inst = allowed(instance, M_STEP, "fmi3DoStep");
    if (inst == NULL) return fmi3Error;
    const double t = currentCommunicationPoint, h = communicationStepSize;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL ||
        lastSuccessfulTime == NULL) {
        return fail(inst, "fmi3DoStep: NULL output argument");
    }
    if (!isfinite(t)) return fail(inst, "fmi3DoStep: non-finite currentCommunicationPoint %g", t);
    if (!(h > 0.0) || !isfinite(h)) {
        return fail(inst, "fmi3DoStep: communicationStepSize must be finite and > 0 s, got %g", h);
    }
    if (!same_time(t, inst->time)) {
        return fail(inst,
                    "fmi3DoStep: currentCommunicationPoint %.17g s is not where the last step "
                    "ended (%.17g s; startTime before the first step): the FMU cannot go back in "
                    "time (canGetAndSetFMUState = false) nor skip time; fmi3Reset to start over",
                    t, inst->time);
    }
    /* the standard: computing past stopTime is an error (round-off allowed) */
    if (past_stop_time(inst, t + h)) {
        return fail(inst, "fmi3DoStep: step to %.17g s passes stopTime %.17g s", t + h,
                    inst->stop_time);
    }
    char msg[MSG_LEN];
    fmi3Status status =
        model_status(inst, fmu_step(&inst->model, t, h, msg, sizeof msg), "fmi3DoStep", msg);
    if (status == fmi3Error) return fmi3Error;
    /* the importer's time base, as fmi2.c */
    inst->time = t + h;
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = inst->time;
    return status;
}

FMI_API fmi3Status fmi3ActivateModelPartition(fmi3Instance instance,
                                              fmi3ValueReference clockReference,
                                              fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition",
                       "the FMU has no <ScheduledExecution> interface");
}
