/* The FMI 3.0 co-simulation layer of the small native flexfmu FMUs (sfm.h), the FMI 3.0 twin of
 * sfm_fmi2.c with the same models (orbit_model.c, controller_model.c) and the same words:
 *
 * - value references 0 .. n_vars - 1 are the FMI 2.0 FMU's; one more follows, the independent
 *   variable `time` (FMI 3.0 requires one); Real variables are Float64, Integer ones Int32;
 * - the states are Instantiated, Initialization Mode, Step Mode, Terminated and Error; a call the
 *   state does not allow is refused with fmi3Error and "<call> refused: not allowed in state
 *   <state> (FMI 3.0 co-simulation allows it in: ...)", changing nothing;
 * - co-simulation only, without event mode (hasEventMode = false): model exchange, scheduled
 *   execution and eventModeUsed = true are refused at instantiation; doStep never returns
 *   early, asks for no event handling and never ends the run (these models cannot fail in a
 *   step but by a non-finite input, an fmi3Error naming it);
 * - clocks, structural parameters, directional and adjoint derivatives, output derivatives and
 *   per-element dependencies are not provided: their functions refuse with a message that says
 *   so (an empty call returns fmi3OK). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "sfm.h"

#define STATE_MAGIC 0x3354534d46584c46ULL   /* "FLXFMST3" read as a little-endian uint64 */
#define STATE_VERSION 1u

static const char *const CATEGORY[] = {"logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal",
                                       "logAll"};
#define N_CATEGORIES 5
#define ALL_CATEGORIES ((1u << N_CATEGORIES) - 1u)

typedef struct sfm_comp3 {
    sfm_inst s;
    char *name;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
    int logging_on;
    unsigned categories;
} sfm_comp3;

/* ------------------------------------------------------------------ messages */
static unsigned category_bit(const char *category) {
    for (int i = 0; i < N_CATEGORIES; i++)
        if (strcmp(category, CATEGORY[i]) == 0) return 1u << i;
    return 0;
}

static void host_log(void *ctx, int status, const char *category, const char *message) {
    const sfm_comp3 *c = (const sfm_comp3 *)ctx;
    const unsigned all = 1u << (N_CATEGORIES - 1);
    if (!c->logger) return;
    if (status >= fmi3Discard || (c->logging_on && (c->categories & (category_bit(category) | all))))
        c->logger(c->env, (fmi3Status)status, category, message);
}

static const char *category_of(int status) {
    return status >= fmi3Fatal ? "logStatusFatal" : status >= fmi3Error ? "logStatusError"
           : status >= fmi3Discard ? "logStatusDiscard" : "logStatusWarning";
}

void sfm_logf(const sfm_inst *s, int status, const char *category, const char *fmt, ...) {
    char buf[SFM_MESSAGE_SIZE];
    va_list ap;
    if (!s->log) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    s->log(s->log_ctx, status, category, buf);
}

int sfm_fail(sfm_inst *s, int status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(s->msg, sizeof s->msg, fmt, ap);
    va_end(ap);
    return status;
}

int sfm_find(const sfm_desc *d, const char *name) {
    for (int k = 0; k < d->n_vars; k++)
        if (strcmp(d->vars[k].name, name) == 0) return k;
    return -1;
}

static fmi3Status say(const sfm_comp3 *c, fmi3Status status, const char *message) {
    host_log((void *)c, (int)status, category_of((int)status), message);
    return status;
}

static fmi3Status sayf(const sfm_comp3 *c, fmi3Status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static fmi3Status sayf(const sfm_comp3 *c, fmi3Status status, const char *fmt, ...) {
    char buf[SFM_MESSAGE_SIZE + 256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    return say(c, status, buf);
}

/* ------------------------------------------------------------------ the state machine */
static const char *phase_name(int phase) {
    switch (phase) {
    case SFM_ST_INSTANTIATED: return "Instantiated";
    case SFM_ST_INIT: return "Initialization Mode";
    case SFM_ST_STEP_COMPLETE: return "Step Mode";
    case SFM_ST_TERMINATED: return "Terminated";
    case SFM_ST_ERROR: return "Error";
    default: return "unknown";
    }
}

#define ALL (SFM_ST_INSTANTIATED | SFM_ST_INIT | SFM_ST_STEP_COMPLETE | SFM_ST_TERMINATED | SFM_ST_ERROR)
#define GET (SFM_ST_INIT | SFM_ST_STEP_COMPLETE | SFM_ST_TERMINATED | SFM_ST_ERROR)
#define SET (SFM_ST_INSTANTIATED | SFM_ST_INIT | SFM_ST_STEP_COMPLETE)

static fmi3Status wrong_state(const sfm_comp3 *c, const char *function, int mask) {
    char allowed[256] = "";
    int first = 1;
    const int why = c->s.phase == SFM_ST_ERROR && c->s.error_cause[0];
    for (int bit = SFM_ST_INSTANTIATED; bit <= SFM_ST_ERROR; bit <<= 1) {
        if (!(mask & bit)) continue;
        snprintf(allowed + strlen(allowed), sizeof allowed - strlen(allowed), "%s%s", first ? "" : ", ",
                 phase_name(bit));
        first = 0;
    }
    return sayf(c, fmi3Error, "%s refused: not allowed in state %s%s%s%s (FMI 3.0 co-simulation allows it in: %s)",
                function, phase_name(c->s.phase), why ? " (" : "", why ? c->s.error_cause : "", why ? ")" : "",
                first ? "no state of this FMU" : allowed);
}

#define GUARD(inst, function, mask) \
    sfm_comp3 *c = (sfm_comp3 *)(inst); \
    sfm_inst *s; \
    if (!c) return fmi3Error; \
    s = &c->s; \
    (void)s; \
    if (!(s->phase & (mask))) return wrong_state(c, #function, (mask))

#define NOT_NULL(p, function, what) \
    if (!(p)) return sayf(c, fmi3Error, "%s refused: %s is a NULL pointer", function, what)

#define VR_TIME(d) ((fmi3ValueReference)(d)->n_vars)

/* ------------------------------------------------------------------ instances */
const char *fmi3GetVersion(void) { return fmi3Version; }

static void log_early(fmi3LogMessageCallback logger, fmi3InstanceEnvironment env, const char *message) {
    if (logger) logger(env, fmi3Error, "logStatusError", message);
}

static void reset_values(sfm_inst *s) {
    for (int k = 0; k < s->d->n_vars; k++) s->v[k] = s->d->vars[k].start;
    for (int k = 0; k < s->d->n_aux; k++) s->aux[k] = 0.0;
    s->t0 = s->t = 0.0;
    s->failed = 0;
    s->noted = 0;
    s->error_cause[0] = '\0';
    s->msg[0] = '\0';
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    char msg[SFM_MESSAGE_SIZE + 256];
    sfm_comp3 *c;
    const sfm_desc *d = &sfm_model;
    (void)visible;
    (void)resourcePath;                 /* the model's data is compiled in */
    (void)earlyReturnAllowed;           /* doStep never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;           /* no intermediate updates (providesIntermediateUpdate = false) */
    if (!instanceName) {
        log_early(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation refused: instanceName is NULL");
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, d->guid) != 0) {
        snprintf(msg, sizeof msg, "fmi3InstantiateCoSimulation refused: instantiationToken %s is not this FMU's %s "
                 "(%s): the host read the modelDescription.xml of another FMU",
                 instantiationToken ? instantiationToken : "(NULL)", d->guid, d->model_identifier);
        log_early(logMessage, instanceEnvironment, msg);
        return NULL;
    }
    if (eventModeUsed) {
        log_early(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation refused: eventModeUsed = true, and "
                  "this FMU has no event mode in co-simulation (hasEventMode = false)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        log_early(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation refused: intermediate variables "
                  "were required, and this FMU provides no intermediate updates");
        return NULL;
    }
    if (d->version != SFM_DESC_VERSION) {
        log_early(logMessage, instanceEnvironment,
                  "fmi3InstantiateCoSimulation failed: the FMU's description has another version");
        return NULL;
    }
    c = (sfm_comp3 *)calloc(1, sizeof *c);
    if (c) {
        c->name = (char *)malloc(strlen(instanceName) + 1);
        c->s.v = (double *)calloc((size_t)d->n_vars + (size_t)d->n_aux + 1, sizeof(double));
    }
    if (!c || !c->name || !c->s.v) {
        if (c) {
            free(c->name);
            free(c->s.v);
            free(c);
        }
        log_early(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation failed: out of memory");
        return NULL;
    }
    strcpy(c->name, instanceName);
    c->logger = logMessage;
    c->env = instanceEnvironment;
    c->logging_on = loggingOn != fmi3False;
    c->categories = ALL_CATEGORIES;
    c->s.d = d;
    c->s.aux = c->s.v + d->n_vars;
    c->s.log = host_log;
    c->s.log_ctx = c;
    c->s.phase = SFM_ST_INSTANTIATED;
    reset_values(&c->s);
    if (sfm_setup(&c->s) != SFM_OK) {
        snprintf(msg, sizeof msg, "fmi3InstantiateCoSimulation failed: the FMU is broken: %s", c->s.msg);
        log_early(logMessage, instanceEnvironment, msg);
        free(c->s.v);
        free(c->name);
        free(c);
        return NULL;
    }
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    log_early(logMessage, instanceEnvironment, "fmi3InstantiateModelExchange refused: this FMU is co-simulation "
              "only (it has no continuous states)");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    log_early(logMessage, instanceEnvironment, "fmi3InstantiateScheduledExecution refused: this FMU is "
              "co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    sfm_comp3 *c = (sfm_comp3 *)instance;
    if (!c) return;
    free(c->s.v);
    free(c->name);
    free(c);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    unsigned mask = 0;
    GUARD(instance, fmi3SetDebugLogging, ALL);
    if (nCategories > 0) NOT_NULL(categories, "fmi3SetDebugLogging", "categories");
    for (size_t i = 0; i < nCategories; i++) {
        const unsigned bit = categories[i] ? category_bit(categories[i]) : 0;
        if (!bit)
            return sayf(c, fmi3Error, "fmi3SetDebugLogging refused: unknown log category '%s' (this FMU's: "
                        "logStatusWarning, logStatusDiscard, logStatusError, logStatusFatal, logAll); nothing changed",
                        categories[i] ? categories[i] : "(NULL)");
        mask |= bit;
    }
    c->logging_on = loggingOn != fmi3False;
    c->categories = nCategories ? mask : ALL_CATEGORIES;
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    GUARD(instance, fmi3EnterInitializationMode, SFM_ST_INSTANTIATED);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!isfinite(startTime))
        return sayf(c, fmi3Error, "fmi3EnterInitializationMode refused: startTime = %g s is not finite", startTime);
    s->t0 = s->t = startTime;
    s->phase = SFM_ST_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    GUARD(instance, fmi3ExitInitializationMode, SFM_ST_INIT);
    s->failed = 0;
    if (sfm_initialize(s) != SFM_OK) {
        char msg[SFM_MESSAGE_SIZE + 64];
        /* the precisions keep both within their buffers (a cut message is still useful) */
        snprintf(msg, sizeof msg, "%.200s: initialization failed at t = %.9g s: %.1800s", c->name, s->t0, s->msg);
        snprintf(s->error_cause, sizeof s->error_cause, "fmi3ExitInitializationMode returned fmi3Error: %.1900s", msg);
        s->phase = SFM_ST_ERROR;
        return say(c, fmi3Error, msg);
    }
    s->phase = SFM_ST_STEP_COMPLETE;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    GUARD(instance, fmi3EnterEventMode, 0);
    return fmi3Error;           /* unreachable: no state allows it (no event mode) */
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    GUARD(instance, fmi3Terminate, SFM_ST_STEP_COMPLETE);
    s->phase = SFM_ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    GUARD(instance, fmi3Reset, ALL);
    reset_values(s);
    s->phase = SFM_ST_INSTANTIATED;
    return fmi3OK;
}

/* ------------------------------------------------------------------ variables */
enum { T_FLOAT64 = SFM_REAL, T_INT32 = SFM_INTEGER, T_OTHER = 2 };
static const char *const TYPE_NAME[] = {"Float64", "Int32"};

static const char *article(const char *word) { return strchr("aeiouAEIOU", word[0]) ? "an" : "a"; }

static void add(char *buf, size_t cap, const char *text) {
    size_t len = strlen(buf);
    snprintf(buf + len, cap - len, "%s%s", len ? "; " : "", text);
}

/* 0 when vr is a variable of type typ (named typ_name), else -1 with the reason in why */
static int lookup(const sfm_comp3 *c, const char *function, fmi3ValueReference vr, int typ, const char *typ_name,
                  char *why, size_t cap) {
    const sfm_desc *d = c->s.d;
    const char *t;
    if (vr == VR_TIME(d)) {
        if (typ == T_FLOAT64) return 0;
        snprintf(why, cap, "%s: time (value reference %u) is a Float64 variable, not %s", function, (unsigned)vr,
                 typ_name);
        return -1;
    }
    if (vr > VR_TIME(d)) {
        snprintf(why, cap, "%s: no variable has value reference %u", function, (unsigned)vr);
        return -1;
    }
    if (d->vars[vr].type == typ) return 0;
    t = TYPE_NAME[d->vars[vr].type];
    snprintf(why, cap, "%s: %s (value reference %u) is %s %s variable, not %s", function, d->vars[vr].name,
             (unsigned)vr, article(t), t, typ_name);
    return -1;
}

static fmi3Status check_values(const sfm_comp3 *c, const char *function, size_t nvr, size_t nvalues) {
    if (nvr == nvalues) return fmi3OK;
    return sayf(c, fmi3Error, "%s refused: %zu value references and %zu values (every variable is a scalar)",
                function, nvr, nvalues);
}

static const char *set_problem(const sfm_comp3 *c, const char *function, fmi3ValueReference vr, double value,
                               char *why, size_t cap) {
    const int early = c->s.phase & (SFM_ST_INSTANTIATED | SFM_ST_INIT);
    const sfm_var *v;
    if (vr == VR_TIME(c->s.d)) {
        snprintf(why, cap, "%s: time is the independent variable: it cannot be set", function);
        return why;
    }
    v = c->s.d->vars + vr;
    if (v->causality == SFM_OUTPUT) {
        snprintf(why, cap, "%s: %s is an output: it cannot be set", function, v->name);
        return why;
    }
    if (v->causality == SFM_PARAMETER && !early && !v->tunable) {
        snprintf(why, cap, "%s: parameter %s is fixed: it cannot be set after initialization (FMI 3.0 allows only "
                 "inputs and tunable parameters then); %.17g not applied", function, v->name, value);
        return why;
    }
    return NULL;
}

static fmi3Status set_values(sfm_comp3 *c, const char *function, const fmi3ValueReference vr[], size_t nvr,
                             const void *values, int typ) {
    char problems[SFM_MESSAGE_SIZE] = "", why[512];
    for (size_t i = 0; i < nvr; i++) {
        const double x = typ == T_FLOAT64 ? ((const fmi3Float64 *)values)[i] : (double)((const fmi3Int32 *)values)[i];
        if (lookup(c, function, vr[i], typ, TYPE_NAME[typ], why, sizeof why) == 0) {
            const char *p = set_problem(c, function, vr[i], x, why, sizeof why);
            if (p) add(problems, sizeof problems, p);
        } else {
            add(problems, sizeof problems, why);
        }
    }
    if (problems[0]) return sayf(c, fmi3Error, "%s: %s; nothing set", c->name, problems);
    for (size_t i = 0; i < nvr; i++)
        c->s.v[vr[i]] = typ == T_FLOAT64 ? ((const fmi3Float64 *)values)[i] : (double)((const fmi3Int32 *)values)[i];
    return fmi3OK;
}

#define SET_GUARD(function) \
    GUARD(instance, function, SET); \
    if (nValueReferences > 0) { \
        NOT_NULL(valueReferences, #function, "valueReferences"); \
        NOT_NULL(values, #function, "values"); \
    } \
    if (check_values(c, #function, nValueReferences, nValues) != fmi3OK) return fmi3Error

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    SET_GUARD(fmi3SetFloat64);
    return set_values(c, "fmi3SetFloat64", valueReferences, nValueReferences, values, T_FLOAT64);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    SET_GUARD(fmi3SetInt32);
    return set_values(c, "fmi3SetInt32", valueReferences, nValueReferences, values, T_INT32);
}

/* the outputs of the current values (before initialization ends: a preview of the parameters) */
static void prepare_get(sfm_comp3 *c, const fmi3ValueReference vr[], size_t nvr) {
    sfm_inst *s = &c->s;
    int outputs = 0;
    for (size_t i = 0; i < nvr && !outputs; i++)
        outputs = vr[i] < (fmi3ValueReference)s->d->n_vars && s->d->vars[vr[i]].causality == SFM_OUTPUT;
    if (!outputs) return;
    if (s->phase == SFM_ST_INIT) {
        sfm_preview(s);
    } else if (s->phase == SFM_ST_STEP_COMPLETE && !s->failed && sfm_update(s) != SFM_OK) {
        s->failed = 1;                          /* logged once; the outputs hold; the next doStep is refused */
        say(c, fmi3Error, s->msg);
    }
}

static fmi3Status get_values(sfm_comp3 *c, const char *function, const fmi3ValueReference vr[], size_t nvr,
                             void *values, size_t nvalues, int typ) {
    char why[512], problems[SFM_MESSAGE_SIZE] = "";
    if (check_values(c, function, nvr, nvalues) != fmi3OK) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    NOT_NULL(vr, function, "valueReferences");
    NOT_NULL(values, function, "values");
    prepare_get(c, vr, nvr);
    for (size_t i = 0; i < nvr; i++) {
        const int ok = lookup(c, function, vr[i], typ, TYPE_NAME[typ], why, sizeof why) == 0;
        const double x = !ok ? NAN : vr[i] == VR_TIME(c->s.d) ? c->s.t : c->s.v[vr[i]];
        if (!ok) add(problems, sizeof problems, why);
        if (typ == T_FLOAT64)
            ((fmi3Float64 *)values)[i] = x;
        else
            ((fmi3Int32 *)values)[i] = ok ? (fmi3Int32)x : 0;
    }
    return problems[0] ? sayf(c, fmi3Error, "%s: %s", c->name, problems) : fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    GUARD(instance, fmi3GetFloat64, GET);
    return get_values(c, "fmi3GetFloat64", valueReferences, nValueReferences, values, nValues, T_FLOAT64);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    GUARD(instance, fmi3GetInt32, GET);
    return get_values(c, "fmi3GetInt32", valueReferences, nValueReferences, values, nValues, T_INT32);
}

/* a type this FMU has no variables of: every value reference is a reason */
static fmi3Status refuse_all(sfm_comp3 *c, const char *function, const fmi3ValueReference vr[], size_t nvr,
                             const char *typ_name, const char *tail) {
    char why[512], problems[SFM_MESSAGE_SIZE] = "";
    if (nvr == 0) return fmi3OK;
    if (!vr) return sayf(c, fmi3Error, "%s refused: valueReferences is a NULL pointer", function);
    for (size_t i = 0; i < nvr; i++) {
        lookup(c, function, vr[i], T_OTHER, typ_name, why, sizeof why);
        add(problems, sizeof problems, why);
    }
    return sayf(c, fmi3Error, "%s: %s%s", c->name, problems, tail);
}

#define NO_SET(fn, ctype, tname) \
    fmi3Status fn(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                  const ctype values[], size_t nValues) { \
        GUARD(instance, fn, SET); \
        (void)values; \
        (void)nValues; \
        return refuse_all(c, #fn, valueReferences, nValueReferences, tname, "; nothing set"); \
    }
#define NO_GET(fn, ctype, tname, zero) \
    fmi3Status fn(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                  ctype values[], size_t nValues) { \
        GUARD(instance, fn, GET); \
        for (size_t i = 0; values && i < nValues; i++) values[i] = zero; \
        return refuse_all(c, #fn, valueReferences, nValueReferences, tname, ""); \
    }

NO_SET(fmi3SetFloat32, fmi3Float32, "Float32")
NO_SET(fmi3SetInt8, fmi3Int8, "Int8")
NO_SET(fmi3SetUInt8, fmi3UInt8, "UInt8")
NO_SET(fmi3SetInt16, fmi3Int16, "Int16")
NO_SET(fmi3SetUInt16, fmi3UInt16, "UInt16")
NO_SET(fmi3SetUInt32, fmi3UInt32, "UInt32")
NO_SET(fmi3SetInt64, fmi3Int64, "Int64")
NO_SET(fmi3SetUInt64, fmi3UInt64, "UInt64")
NO_SET(fmi3SetBoolean, fmi3Boolean, "Boolean")
NO_SET(fmi3SetString, fmi3String, "String")
NO_GET(fmi3GetFloat32, fmi3Float32, "Float32", 0.0f)
NO_GET(fmi3GetInt8, fmi3Int8, "Int8", 0)
NO_GET(fmi3GetUInt8, fmi3UInt8, "UInt8", 0)
NO_GET(fmi3GetInt16, fmi3Int16, "Int16", 0)
NO_GET(fmi3GetUInt16, fmi3UInt16, "UInt16", 0)
NO_GET(fmi3GetUInt32, fmi3UInt32, "UInt32", 0)
NO_GET(fmi3GetInt64, fmi3Int64, "Int64", 0)
NO_GET(fmi3GetUInt64, fmi3UInt64, "UInt64", 0)
NO_GET(fmi3GetBoolean, fmi3Boolean, "Boolean", fmi3False)
NO_GET(fmi3GetString, fmi3String, "String", "")

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    GUARD(instance, fmi3SetBinary, SET);
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return refuse_all(c, "fmi3SetBinary", valueReferences, nValueReferences, "Binary", "; nothing set");
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    GUARD(instance, fmi3GetBinary, GET);
    for (size_t i = 0; valueSizes && values && i < nValues; i++) {
        valueSizes[i] = 0;
        values[i] = NULL;
    }
    return refuse_all(c, "fmi3GetBinary", valueReferences, nValueReferences, "Binary", "");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    GUARD(instance, fmi3GetNumberOfVariableDependencies, ALL);
    (void)valueReference;
    if (nDependencies) *nDependencies = 0;
    return say(c, fmi3Error, "fmi3GetNumberOfVariableDependencies refused: this FMU provides no per-element "
               "dependencies (providesPerElementDependencies = false; the modelDescription.xml has them)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    GUARD(instance, fmi3GetVariableDependencies, ALL);
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    if (nDependencies == 0) return fmi3OK;
    return say(c, fmi3Error, "fmi3GetVariableDependencies refused: this FMU provides no per-element dependencies "
               "(providesPerElementDependencies = false)");
}

/* ------------------------------------------------------------------ FMU states */
typedef struct state_head {
    uint64_t magic, fingerprint;
    uint32_t version, n_doubles;
    int32_t phase, failed, noted, reserved;
} state_head;

static size_t n_doubles(const sfm_desc *d) { return 2 + (size_t)d->n_vars + (size_t)d->n_aux; }

static size_t state_size(const sfm_desc *d) {
    return sizeof(state_head) + sizeof(double) * n_doubles(d) + sizeof(uint64_t);
}

static uint64_t checksum(const unsigned char *p, size_t len) {     /* FNV-1a, 64 bits */
    uint64_t h = 0xcbf29ce484222325ULL;
    for (size_t i = 0; i < len; i++) {
        h ^= p[i];
        h *= 0x100000001b3ULL;
    }
    return h;
}

static void snapshot(const sfm_inst *s, unsigned char *b) {
    state_head head;
    double *v = (double *)(void *)(b + sizeof head);
    uint64_t sum;
    memset(&head, 0, sizeof head);
    head.magic = STATE_MAGIC;
    head.fingerprint = s->d->fingerprint;
    head.version = STATE_VERSION;
    head.n_doubles = (uint32_t)n_doubles(s->d);
    head.phase = s->phase;
    head.failed = s->failed;
    head.noted = s->noted;
    memcpy(b, &head, sizeof head);
    v[0] = s->t0;
    v[1] = s->t;
    memcpy(v + 2, s->v, sizeof(double) * ((size_t)s->d->n_vars + (size_t)s->d->n_aux));
    sum = checksum(b, state_size(s->d) - sizeof sum);
    memcpy(b + state_size(s->d) - sizeof sum, &sum, sizeof sum);
}

/* why buf (size bytes) is not a state of this FMU, or NULL */
static const char *state_problem(sfm_inst *s, const void *buf, size_t size) {
    state_head head;
    uint64_t sum;
    if (!buf) return "the FMU state is NULL";
    if (size < sizeof head) return "the bytes are not a state of a native flexfmu FMI 3.0 FMU (too short)";
    memcpy(&head, buf, sizeof head);
    if (head.magic != STATE_MAGIC)
        return "the bytes are not a state of a native flexfmu FMI 3.0 FMU (no FLXFMST3 header)";
    if (head.fingerprint != s->d->fingerprint) {
        snprintf(s->msg, sizeof s->msg, "the FMU state was made by another FMU (model fingerprint %016llx; this FMU, "
                 "%s, has %016llx)", (unsigned long long)head.fingerprint, s->d->model_identifier,
                 (unsigned long long)s->d->fingerprint);
        return s->msg;
    }
    if (head.version != STATE_VERSION || head.n_doubles != n_doubles(s->d) || size != state_size(s->d)) {
        snprintf(s->msg, sizeof s->msg, "the FMU state has %zu bytes; this FMU's states have %zu: truncated, padded "
                 "or of another version", size, state_size(s->d));
        return s->msg;
    }
    memcpy(&sum, (const unsigned char *)buf + size - sizeof sum, sizeof sum);
    if (sum != checksum((const unsigned char *)buf, size - sizeof sum))
        return "the FMU state is corrupted (checksum mismatch)";
    return NULL;
}

static void restore(sfm_inst *s, const unsigned char *b) {
    state_head head;
    const double *v = (const double *)(const void *)(b + sizeof head);
    memcpy(&head, b, sizeof head);
    s->phase = head.phase;
    s->failed = head.failed;
    s->noted = head.noted;
    s->t0 = v[0];
    s->t = v[1];
    memcpy(s->v, v + 2, sizeof(double) * ((size_t)s->d->n_vars + (size_t)s->d->n_aux));
    s->error_cause[0] = '\0';
    if (s->phase == SFM_ST_ERROR)
        snprintf(s->error_cause, sizeof s->error_cause, "restored from an FMU state saved in state Error");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    void *buf;
    GUARD(instance, fmi3GetFMUState, ALL);
    NOT_NULL(FMUState, "fmi3GetFMUState", "the FMUState pointer");
    buf = (*FMUState && !state_problem(s, *FMUState, state_size(s->d))) ? *FMUState : malloc(state_size(s->d));
    if (!buf) return say(c, fmi3Error, "fmi3GetFMUState failed: out of memory");
    snapshot(s, (unsigned char *)buf);
    *FMUState = buf;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    const char *why;
    GUARD(instance, fmi3SetFMUState, ALL);
    why = state_problem(s, FMUState, state_size(s->d));
    if (why) return sayf(c, fmi3Error, "fmi3SetFMUState refused: %s; the instance is unchanged", why);
    restore(s, (const unsigned char *)FMUState);
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    const char *why;
    GUARD(instance, fmi3FreeFMUState, ALL);
    if (!FMUState || !*FMUState) return fmi3OK;
    why = state_problem(s, *FMUState, state_size(s->d));
    if (why) return sayf(c, fmi3Error, "fmi3FreeFMUState refused: %s; not freed", why);
    free(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    const char *why;
    GUARD(instance, fmi3SerializedFMUStateSize, ALL);
    NOT_NULL(size, "fmi3SerializedFMUStateSize", "size");
    why = state_problem(s, FMUState, state_size(s->d));
    if (why) return sayf(c, fmi3Error, "fmi3SerializedFMUStateSize refused: %s", why);
    *size = state_size(s->d);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    const char *why;
    GUARD(instance, fmi3SerializeFMUState, ALL);
    NOT_NULL(serializedState, "fmi3SerializeFMUState", "the buffer");
    why = state_problem(s, FMUState, state_size(s->d));
    if (why) return sayf(c, fmi3Error, "fmi3SerializeFMUState refused: %s", why);
    if (size < state_size(s->d))
        return sayf(c, fmi3Error, "fmi3SerializeFMUState refused: the buffer has %zu bytes, the state %zu", size,
                    state_size(s->d));
    memcpy(serializedState, FMUState, state_size(s->d));
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    const char *why;
    void *buf;
    GUARD(instance, fmi3DeserializeFMUState, ALL);
    NOT_NULL(FMUState, "fmi3DeserializeFMUState", "the FMUState pointer");
    NOT_NULL(serializedState, "fmi3DeserializeFMUState", "the serialized state");
    why = state_problem(s, serializedState, size);
    if (why) return sayf(c, fmi3Error, "fmi3DeserializeFMUState refused: %s", why);
    buf = malloc(size);
    if (!buf) return say(c, fmi3Error, "fmi3DeserializeFMUState failed: out of memory");
    memcpy(buf, serializedState, size);
    *FMUState = buf;
    return fmi3OK;
}

/* ------------------------------------------------------------------ what this FMU does not provide */
static fmi3Status not_provided(const sfm_comp3 *c, const char *function, size_t n, const char *why) {
    if (n == 0) return fmi3OK;
    return sayf(c, fmi3Error, "%s refused: %s", function, why);
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    GUARD(instance, fmi3GetDirectionalDerivative, GET);
    (void)unknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return not_provided(c, "fmi3GetDirectionalDerivative", nUnknowns,
                        "this FMU provides no directional derivatives (providesDirectionalDerivatives = false)");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    GUARD(instance, fmi3GetAdjointDerivative, GET);
    (void)unknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return not_provided(c, "fmi3GetAdjointDerivative", nUnknowns,
                        "this FMU provides no adjoint derivatives (providesAdjointDerivatives = false)");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    GUARD(instance, fmi3EnterConfigurationMode, SFM_ST_INSTANTIATED);
    return say(c, fmi3Error, "fmi3EnterConfigurationMode refused: this FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    GUARD(instance, fmi3ExitConfigurationMode, 0);
    return fmi3Error;           /* unreachable: configuration mode is never entered */
}

#define NO_CLOCKS "this FMU has no clocks"

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    GUARD(instance, fmi3GetClock, ALL);
    (void)valueReferences;
    (void)values;
    return not_provided(c, "fmi3GetClock", nValueReferences, NO_CLOCKS);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    GUARD(instance, fmi3SetClock, ALL);
    (void)valueReferences;
    (void)values;
    return not_provided(c, "fmi3SetClock", nValueReferences, NO_CLOCKS);
}

/* the interval and shift functions of clocks (none): the arguments after the value references */
#define NO_INTERVAL_HEAD(fn) \
    fmi3Status fn(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
#define NO_INTERVAL_BODY(fn) \
        GUARD(instance, fn, ALL); \
        (void)valueReferences; \
        return not_provided(c, #fn, nValueReferences, NO_CLOCKS); \
    }
#define NO_INTERVAL1(fn, t1, a1) NO_INTERVAL_HEAD(fn) t1 a1[]) { (void)a1; NO_INTERVAL_BODY(fn)
#define NO_INTERVAL2(fn, t1, a1, t2, a2) NO_INTERVAL_HEAD(fn) t1 a1[], t2 a2[]) { (void)a1; (void)a2; NO_INTERVAL_BODY(fn)
#define NO_INTERVAL3(fn, t1, a1, t2, a2, t3, a3) \
    NO_INTERVAL_HEAD(fn) t1 a1[], t2 a2[], t3 a3[]) { (void)a1; (void)a2; (void)a3; NO_INTERVAL_BODY(fn)

NO_INTERVAL2(fmi3GetIntervalDecimal, fmi3Float64, intervals, fmi3IntervalQualifier, qualifiers)
NO_INTERVAL3(fmi3GetIntervalFraction, fmi3UInt64, counters, fmi3UInt64, resolutions, fmi3IntervalQualifier,
             qualifiers)
NO_INTERVAL1(fmi3GetShiftDecimal, fmi3Float64, shifts)
NO_INTERVAL2(fmi3GetShiftFraction, fmi3UInt64, counters, fmi3UInt64, resolutions)
NO_INTERVAL1(fmi3SetIntervalDecimal, const fmi3Float64, intervals)
NO_INTERVAL2(fmi3SetIntervalFraction, const fmi3UInt64, counters, const fmi3UInt64, resolutions)
NO_INTERVAL1(fmi3SetShiftDecimal, const fmi3Float64, shifts)
NO_INTERVAL2(fmi3SetShiftFraction, const fmi3UInt64, counters, const fmi3UInt64, resolutions)

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    GUARD(instance, fmi3ActivateModelPartition, 0);
    (void)clockReference;
    (void)activationTime;
    return fmi3Error;           /* unreachable: no state of a co-simulation instance allows it */
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    GUARD(instance, fmi3EvaluateDiscreteStates, 0);
    return fmi3Error;           /* unreachable: providesEvaluateDiscreteStates = false, no event mode */
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    GUARD(instance, fmi3UpdateDiscreteStates, 0);
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    return fmi3Error;           /* unreachable: event mode is never entered */
}

/* model exchange: no state of a co-simulation instance allows these */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    GUARD(instance, fmi3EnterContinuousTimeMode, 0);
    return fmi3Error;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    GUARD(instance, fmi3CompletedIntegratorStep, 0);
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    return fmi3Error;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    GUARD(instance, fmi3SetTime, 0);
    (void)time;
    return fmi3Error;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    GUARD(instance, fmi3SetContinuousStates, 0);
    (void)continuousStates;
    (void)nContinuousStates;
    return fmi3Error;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    GUARD(instance, fmi3GetContinuousStateDerivatives, 0);
    (void)derivatives;
    (void)nContinuousStates;
    return fmi3Error;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    GUARD(instance, fmi3GetEventIndicators, 0);
    (void)eventIndicators;
    (void)nEventIndicators;
    return fmi3Error;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    GUARD(instance, fmi3GetContinuousStates, 0);
    (void)continuousStates;
    (void)nContinuousStates;
    return fmi3Error;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    GUARD(instance, fmi3GetNominalsOfContinuousStates, 0);
    (void)nominals;
    (void)nContinuousStates;
    return fmi3Error;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    GUARD(instance, fmi3GetNumberOfEventIndicators, ALL);
    NOT_NULL(nEventIndicators, "fmi3GetNumberOfEventIndicators", "nEventIndicators");
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    GUARD(instance, fmi3GetNumberOfContinuousStates, ALL);
    NOT_NULL(nContinuousStates, "fmi3GetNumberOfContinuousStates", "nContinuousStates");
    *nContinuousStates = 0;
    return fmi3OK;
}

/* ------------------------------------------------------------------ co-simulation */
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    GUARD(instance, fmi3EnterStepMode, 0);
    return fmi3Error;           /* unreachable: event mode, which it leaves, is never entered */
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    GUARD(instance, fmi3GetOutputDerivatives, SFM_ST_STEP_COMPLETE | SFM_ST_TERMINATED | SFM_ST_ERROR);
    (void)valueReferences;
    (void)orders;
    for (size_t i = 0; values && i < nValues; i++) values[i] = 0.0;
    return not_provided(c, "fmi3GetOutputDerivatives", nValueReferences,
                        "this FMU provides no output derivatives (maxOutputDerivativeOrder = 0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    const double t = currentCommunicationPoint, dt = communicationStepSize;
    GUARD(instance, fmi3DoStep, SFM_ST_STEP_COMPLETE);
    (void)noSetFMUStatePriorToCurrentPoint;
    NOT_NULL(eventHandlingNeeded, "fmi3DoStep", "eventHandlingNeeded");
    NOT_NULL(terminateSimulation, "fmi3DoStep", "terminateSimulation");
    NOT_NULL(earlyReturn, "fmi3DoStep", "earlyReturn");
    NOT_NULL(lastSuccessfulTime, "fmi3DoStep", "lastSuccessfulTime");
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = s->t;
    if (!s->failed && sfm_update(s) != SFM_OK) {       /* the sample due at t, if any */
        s->failed = 1;
        say(c, fmi3Error, s->msg);
    }
    if (s->failed)
        return sayf(c, fmi3Error, "%s: doStep at t = %.17g s refused: the model failed before (see the previous "
                    "error)", c->name, t);
    if (!(isfinite(t) && isfinite(dt) && dt > 0.0))
        return sayf(c, fmi3Error, "%s: doStep at t = %.17g s refused: invalid communication step %.17g s (must be "
                    "finite and > 0)", c->name, t, dt);
    if (fabs(t - s->t) > 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0))
        return sayf(c, fmi3Error, "%s: doStep at t = %.17g s refused: the FMU is at t = %.17g s", c->name, t, s->t);
    if (sfm_step(s, dt) != SFM_OK) return sayf(c, fmi3Error, "%s: doStep at t = %.17g s failed: %s", c->name, t, s->msg);
    s->t = t + dt;
    *lastSuccessfulTime = s->t;
    return fmi3OK;
}
