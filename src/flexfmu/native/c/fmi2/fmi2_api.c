/* The FMI 2.0 interface (Model Exchange and Co-Simulation) of a native flexfmu spacecraft FMU.
 *
 * Every call on an instance checks the FMI 2.0 state machine (FMI 2.0.x sections 3.2.3 and
 * 4.2.4): a call the instance's state does not allow is refused with fmi2Error and a logged
 * "<call> refused: not allowed in state <state> (FMI 2.0 <interface> allows it in: ...)", and
 * changes nothing (the words of the pythonfmu FMUs' status shim, docs/fmu-status.md).  Bad
 * value references, types, causalities and values are refused with the variable's name, and
 * a set with one bad entry sets none.  The physics is ffm_instance.c's; this file maps
 * values, statuses and states.
 *
 * Logging: errors and discards always reach the host's logger; other messages when loggingOn
 * and their category is enabled (fmi2SetDebugLogging; no categories = all).  Messages are
 * passed as "%s" arguments, never as format strings.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "ffm_instance.h"

/* ------------------------------------------------------------------ log categories */
static const char *const CATEGORY[] = {"logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                       "logStatusFatal", "logAll"};
#define N_CATEGORIES 6
#define ALL_CATEGORIES ((1u << N_CATEGORIES) - 1u)

typedef struct fmi2_inst {
    ffm_inst *s;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
    unsigned categories;
} fmi2_inst;

static unsigned category_bit(const char *category) {
    for (int i = 0; i < N_CATEGORIES; i++)
        if (strcmp(category, CATEGORY[i]) == 0) return 1u << i;
    return 0;
}

static void host_log(void *ctx, int status, int force, const char *category, const char *message) {
    const fmi2_inst *c = (const fmi2_inst *)ctx;
    const unsigned all = 1u << (N_CATEGORIES - 1);
    if (!c->logger) return;
    if (force || status >= fmi2Discard ||
        (c->logging_on && (c->categories & (category_bit(category) | all))))
        c->logger(c->env, c->name, (fmi2Status)status, category, "%s", message);
}

static fmi2Status say(const fmi2_inst *c, fmi2Status status, const char *message) {
    const char *category = status >= fmi2Fatal ? "logStatusFatal" : status >= fmi2Error ? "logStatusError"
                           : status >= fmi2Discard ? "logStatusDiscard" : "logStatusWarning";
    host_log((void *)c, (int)status, 0, category, message);
    return status;
}

static fmi2Status sayf(const fmi2_inst *c, fmi2Status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static fmi2Status sayf(const fmi2_inst *c, fmi2Status status, const char *fmt, ...) {
    char buf[FFM_MESSAGE_SIZE + 256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    return say(c, status, buf);
}

/* dst = a + b, cut to cap bytes (messages may be long; a cut one is still useful) */
static void join(char *dst, size_t cap, const char *a, const char *b) {
    size_t la = strlen(a), lb = strlen(b);
    if (cap == 0) return;
    if (la >= cap) la = cap - 1;
    memmove(dst, a, la);
    if (lb > cap - 1 - la) lb = cap - 1 - la;
    memmove(dst + la, b, lb);
    dst[la + lb] = '\0';
}

/* ------------------------------------------------------------------ the state machine */
static const char *phase_name(int phase) {
    switch (phase) {
    case FFM_ST_INSTANTIATED: return "Instantiated";
    case FFM_ST_INIT: return "Initialization Mode";
    case FFM_ST_STEP_COMPLETE: return "Step Complete";
    case FFM_ST_STEP_FAILED: return "Step Failed";
    case FFM_ST_EVENT: return "Event Mode";
    case FFM_ST_CONT: return "Continuous-Time Mode";
    case FFM_ST_TERMINATED: return "Terminated";
    case FFM_ST_ERROR: return "Error";
    default: return "unknown";
    }
}

#define ALL_CS (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED | FFM_ST_TERMINATED | \
                FFM_ST_ERROR)
#define ALL_ME (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED | FFM_ST_ERROR)
#define GET_CS (FFM_ST_INIT | FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED | FFM_ST_TERMINATED | FFM_ST_ERROR)
#define GET_ME (FFM_ST_INIT | FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED | FFM_ST_ERROR)

static fmi2Status wrong_state(const fmi2_inst *c, const char *function, int mask) {
    const ffm_inst *s = c->s;
    char allowed[256] = "";
    int first = 1;
    const int why = s->phase == FFM_ST_ERROR && s->error_cause[0];     /* the Error state says why */
    for (int bit = FFM_ST_INSTANTIATED; bit <= FFM_ST_ERROR; bit <<= 1) {
        if (!(mask & bit)) continue;
        snprintf(allowed + strlen(allowed), sizeof allowed - strlen(allowed), "%s%s", first ? "" : ", ",
                 phase_name(bit));
        first = 0;
    }
    return sayf(c, fmi2Error, "%s refused: not allowed in state %s%s%s%s (FMI 2.0 %s allows it in: %s)", function,
                phase_name(s->phase), why ? " (" : "", why ? s->error_cause : "", why ? ")" : "",
                s->is_me ? "model exchange" : "co-simulation",
                first ? "no state of this instance" : allowed);
}

/* the guard of every call on an instance: NULL, wrong state (masks for CS and ME) */
#define GUARD(comp, function, mask_cs, mask_me) \
    fmi2_inst *c = (fmi2_inst *)(comp); \
    ffm_inst *s; \
    if (!c) return fmi2Error; \
    s = c->s; \
    if (!(s->phase & (s->is_me ? (mask_me) : (mask_cs)))) \
        return wrong_state(c, #function, s->is_me ? (mask_me) : (mask_cs))

#define NOT_NULL(p, function, what) \
    if (!(p)) return sayf(c, fmi2Error, "%s refused: %s is a NULL pointer", function, what)

/* ------------------------------------------------------------------ instances */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

static void log_early(const fmi2CallbackFunctions *f, fmi2String name, const char *message) {
    if (f && f->logger)
        f->logger(f->componentEnvironment, name ? name : "?", fmi2Error, "logStatusError", "%s", message);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    char err[FFM_MESSAGE_SIZE], msg[FFM_MESSAGE_SIZE + 256];
    fmi2_inst *c;
    (void)visible;
    (void)fmuResourceLocation;              /* the model's data is compiled in (ffm.h) */
    if (!functions) return NULL;
    if (!instanceName) {
        log_early(functions, instanceName, "fmi2Instantiate refused: instanceName is NULL");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, ffm_model.guid) != 0) {
        snprintf(msg, sizeof msg, "fmi2Instantiate refused: GUID %s is not this FMU's %s (%s): the host read the "
                 "modelDescription.xml of another FMU", fmuGUID ? fmuGUID : "(NULL)", ffm_model.guid,
                 ffm_model.model_identifier);
        log_early(functions, instanceName, msg);
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        snprintf(msg, sizeof msg, "fmi2Instantiate refused: fmuType %d is neither fmi2ModelExchange (%d) nor "
                 "fmi2CoSimulation (%d)", (int)fmuType, (int)fmi2ModelExchange, (int)fmi2CoSimulation);
        log_early(functions, instanceName, msg);
        return NULL;
    }
    c = (fmi2_inst *)calloc(1, sizeof *c);
    if (c) c->name = (char *)malloc(strlen(instanceName) + 1);
    if (!c || !c->name) {
        if (c) free(c);
        log_early(functions, instanceName, "fmi2Instantiate failed: out of memory");
        return NULL;
    }
    strcpy(c->name, instanceName);
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    c->logging_on = loggingOn != fmi2False;
    c->categories = ALL_CATEGORIES;
    c->s = ffm_new(&ffm_model, fmuType == fmi2ModelExchange, host_log, c, err, sizeof err);
    if (!c->s) {
        snprintf(msg, sizeof msg, "fmi2Instantiate failed: %s", err);
        log_early(functions, instanceName, msg);
        free(c->name);
        free(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    fmi2_inst *c = (fmi2_inst *)comp;
    if (!c) return;
    ffm_free(c->s);
    free(c->name);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    unsigned mask = 0;
    GUARD(comp, fmi2SetDebugLogging, ALL_CS, ALL_ME);
    if (nCategories > 0) NOT_NULL(categories, "fmi2SetDebugLogging", "categories");
    for (size_t i = 0; i < nCategories; i++) {
        const unsigned bit = categories[i] ? category_bit(categories[i]) : 0;
        if (!bit)
            return sayf(c, fmi2Error, "fmi2SetDebugLogging refused: unknown log category '%s' (this FMU's: logEvents, "
                        "logStatusWarning, logStatusDiscard, logStatusError, logStatusFatal, logAll); nothing changed",
                        categories[i] ? categories[i] : "(NULL)");
        mask |= bit;
    }
    c->logging_on = loggingOn != fmi2False;
    c->categories = nCategories ? mask : ALL_CATEGORIES;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    GUARD(comp, fmi2SetupExperiment, FFM_ST_INSTANTIATED, FFM_ST_INSTANTIATED);
    (void)stopTimeDefined;
    (void)stopTime;
    if (!isfinite(startTime))
        return sayf(c, fmi2Error, "fmi2SetupExperiment refused: startTime = %g s is not finite", startTime);
    s->t0 = s->t = startTime;
    s->tol_defined = toleranceDefined != fmi2False;
    s->tol = tolerance;
    s->preview_ok = 0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    GUARD(comp, fmi2EnterInitializationMode, FFM_ST_INSTANTIATED, FFM_ST_INSTANTIATED);
    s->phase = FFM_ST_INIT;
    s->preview_ok = 0;
    return fmi2OK;
}

/* "name = value" of every parameter that differs from its start value (the slave's note) */
static void changed_parameters(const ffm_inst *s, char *buf, size_t cap) {
    size_t len = 0;
    buf[0] = '\0';
    for (int k = 0; k < s->d->n_params; k++) {
        const ffm_param *pp = s->d->params + k;
        if (s->par[k] == pp->start || (isnan(s->par[k]) && isnan(pp->start))) continue;
        if (pp->type == FFM_BOOLEAN)
            snprintf(buf + len, cap - len, "%s%s = %s", len ? ", " : "", pp->name, s->par[k] != 0.0 ? "true" : "false");
        else
            snprintf(buf + len, cap - len, "%s%s = %.17g", len ? ", " : "", pp->name, s->par[k]);
        len = strlen(buf);
    }
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    char changed[1024], msg[FFM_MESSAGE_SIZE];
    GUARD(comp, fmi2ExitInitializationMode, FFM_ST_INIT, FFM_ST_INIT);
    if (ffm_initialize(s) != FFM_OK) {
        changed_parameters(s, changed, sizeof changed);
        snprintf(msg, sizeof msg, "initialization failed at t = %.9g s: ", s->t0);
        join(msg, sizeof msg, msg, s->msg);
        if (changed[0]) {
            join(msg, sizeof msg, msg, "\nparameters set: ");
            join(msg, sizeof msg, msg, changed);
        }
        join(s->error_cause, sizeof s->error_cause, "fmi2ExitInitializationMode returned fmi2Error: ", msg);
        s->phase = FFM_ST_ERROR;
        return say(c, fmi2Error, msg);
    }
    s->phase = s->is_me ? FFM_ST_EVENT : FFM_ST_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    GUARD(comp, fmi2Terminate, FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED, FFM_ST_EVENT | FFM_ST_CONT);
    s->phase = FFM_ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    GUARD(comp, fmi2Reset, ALL_CS, ALL_ME);
    ffm_reset(s);
    s->phase = FFM_ST_INSTANTIATED;
    return fmi2OK;
}

/* ------------------------------------------------------------------ variables */
static const char *const TYPE_NAME[] = {"Real", "Boolean", "Integer", "String"};
enum { T_REAL = 0, T_BOOLEAN = 1, T_INTEGER = 2, T_STRING = 3 };

static const char *var_name(const ffm_desc *d, const ffm_var *v) {
    switch (v->kind) {
    case FFM_VAR_INPUT: return d->inputs[v->index].name;
    case FFM_VAR_PARAM: return d->params[v->index].name;
    case FFM_VAR_OUTPUT: return d->outputs[v->index].name;
    case FFM_VAR_STATE: return d->state_names[v->index];
    default: return d->deriv_names[v->index];
    }
}

static int var_type(const ffm_desc *d, const ffm_var *v) {
    return v->kind == FFM_VAR_PARAM && d->params[v->index].type == FFM_BOOLEAN ? T_BOOLEAN : T_REAL;
}

static const char *article(const char *word) { return strchr("aeiouAEIOU", word[0]) ? "an" : "a"; }

/* the variable of vr as type typ, or NULL with the reason in why */
static const ffm_var *lookup(const fmi2_inst *c, const char *function, fmi2ValueReference vr, int typ, char *why,
                             size_t cap) {
    const ffm_desc *d = c->s->d;
    const ffm_var *v;
    if (vr >= (fmi2ValueReference)d->n_vars) {
        snprintf(why, cap, "%s: no variable has value reference %u", function, (unsigned)vr);
        return NULL;
    }
    v = d->vars + vr;
    if (var_type(d, v) != typ) {
        const char *t = TYPE_NAME[var_type(d, v)];
        snprintf(why, cap, "%s: %s (value reference %u) is %s %s variable, not %s", function, var_name(d, v),
                 (unsigned)vr, article(t), t, TYPE_NAME[typ]);
        return NULL;
    }
    return v;
}

/* append a problem ("; " separated) */
static void add(char *buf, size_t cap, const char *text) {
    size_t len = strlen(buf);
    snprintf(buf + len, cap - len, "%s%s", len ? "; " : "", text);
}

/* why v cannot be set to value now, or NULL */
static const char *set_problem(fmi2_inst *c, const char *function, const ffm_var *v, double value, char *why,
                               size_t cap) {
    ffm_inst *s = c->s;
    const ffm_desc *d = s->d;
    const char *name = var_name(d, v);
    const int early = s->phase & (FFM_ST_INSTANTIATED | FFM_ST_INIT);
    switch (v->kind) {
    case FFM_VAR_OUTPUT:
        snprintf(why, cap, "%s: %s is an output: it cannot be set", function, name);
        return why;
    case FFM_VAR_STATE:
    case FFM_VAR_DERIV:
        snprintf(why, cap, "%s: %s is a local variable (%s): it cannot be set%s", function, name,
                 v->kind == FFM_VAR_STATE ? "a continuous state" : "a state derivative",
                 v->kind == FFM_VAR_STATE ? " (model exchange: fmi2SetContinuousStates)" : "");
        return why;
    case FFM_VAR_INPUT:
        if (s->is_me && !isfinite(value)) {     /* no doStep to refuse it at: refused here */
            snprintf(why, cap, "%s: non-finite input %s = %g", function, name, value);
            return why;
        }
        return NULL;
    default: {
        const ffm_param *pp = d->params + v->index;
        if (early) return NULL;
        if (!pp->tunable) {
            snprintf(why, cap, "%s: parameter %s is fixed: it cannot be set after initialization (FMI 2.0 allows "
                     "only inputs and tunable parameters then); %.17g not applied", function, name, value);
            return why;
        }
        if (s->phase == FFM_ST_CONT) {
            snprintf(why, cap, "%s: parameter %s cannot be set in Continuous-Time Mode (FMI 2.0 allows only "
                     "continuous inputs there; set it in Event Mode)", function, name);
            return why;
        }
        return NULL;
    }
    }
}

/* value i of a host array of fmi2Real (T_REAL) or fmi2Boolean (T_BOOLEAN) */
static double value_at(const void *values, int typ, size_t i) {
    return typ == T_BOOLEAN ? (((const fmi2Boolean *)values)[i] != fmi2False ? 1.0 : 0.0)
                            : ((const fmi2Real *)values)[i];
}

/* set nvr values of type typ; none if one is refused */
static fmi2Status set_values(fmi2_inst *c, const char *function, const fmi2ValueReference vr[], size_t nvr,
                             const void *values, int typ) {
    ffm_inst *s = c->s;
    char problems[FFM_MESSAGE_SIZE] = "", why[512];
    for (size_t i = 0; i < nvr; i++) {
        const ffm_var *v = lookup(c, function, vr[i], typ, why, sizeof why);
        if (v) {
            const char *p = set_problem(c, function, v, value_at(values, typ, i), why, sizeof why);
            if (p) add(problems, sizeof problems, p);
        } else {
            add(problems, sizeof problems, why);
        }
    }
    if (problems[0]) return sayf(c, fmi2Error, "%s; nothing set", problems);
    for (size_t i = 0; i < nvr; i++) {
        const ffm_var *v = s->d->vars + vr[i];
        const double x = value_at(values, typ, i);
        if (v->kind == FFM_VAR_INPUT) {
            s->u[v->index] = x;
        } else if (s->phase & (FFM_ST_INSTANTIATED | FFM_ST_INIT)) {
            s->par[v->index] = x;
        } else if (ffm_set_tunable(s, v->index, x) != FFM_OK) {
            return sayf(c, fmi2Error, "%s: %s", function, s->msg);
        }
    }
    s->preview_ok = 0;
    if (s->is_me) ffm_invalidate(s);            /* co-simulation outputs refer to the last step's inputs */
    return fmi2OK;
}

#define SET_GUARD(function, me_mask) \
    GUARD(comp, function, FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_STEP_COMPLETE, (me_mask)); \
    if (nvr > 0) { \
        NOT_NULL(vr, #function, "vr"); \
        NOT_NULL(value, #function, "value"); \
    }

/* FMI 2.0 model exchange: Real inputs also in Continuous-Time Mode, the other types not */
#define ME_SET_REAL (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_EVENT | FFM_ST_CONT)
#define ME_SET_OTHER (FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_EVENT)

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    SET_GUARD(fmi2SetReal, ME_SET_REAL);
    return set_values(c, "fmi2SetReal", vr, nvr, value, T_REAL);
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    SET_GUARD(fmi2SetBoolean, ME_SET_OTHER);
    return set_values(c, "fmi2SetBoolean", vr, nvr, value, T_BOOLEAN);
}

static fmi2Status refuse_all(fmi2_inst *c, const char *function, const fmi2ValueReference vr[], size_t nvr, int typ,
                             const char *tail) {
    char why[512], problems[FFM_MESSAGE_SIZE] = "";
    for (size_t i = 0; i < nvr; i++) {
        lookup(c, function, vr[i], typ, why, sizeof why);     /* no Integer or String variables: always a reason */
        add(problems, sizeof problems, why);
    }
    return nvr ? sayf(c, fmi2Error, "%s%s", problems, tail) : fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    SET_GUARD(fmi2SetInteger, ME_SET_OTHER);
    return refuse_all(c, "fmi2SetInteger", vr, nvr, T_INTEGER, "; nothing set");
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    SET_GUARD(fmi2SetString, ME_SET_OTHER);
    return refuse_all(c, "fmi2SetString", vr, nvr, T_STRING, "; nothing set");
}

/* the value of v (its evaluation done by prepare_get) */
static double value_of(const ffm_inst *s, const ffm_var *v) {
    switch (v->kind) {
    case FFM_VAR_INPUT: return s->u[v->index];
    case FFM_VAR_PARAM: return s->par[v->index];
    case FFM_VAR_OUTPUT: return s->y[v->index];
    case FFM_VAR_STATE: return s->x[v->index];
    default: return s->xdot[v->index];
    }
}

/* evaluate what the requested variables need (once per call: the caches keep it) */
static fmi2Status prepare_get(fmi2_inst *c, const fmi2ValueReference vr[], size_t nvr) {
    ffm_inst *s = c->s;
    int need_y = 0, need_full = 0, need_xdot = 0;
    for (size_t i = 0; i < nvr; i++) {
        const ffm_var *v;
        if (vr[i] >= (fmi2ValueReference)s->d->n_vars) continue;
        v = s->d->vars + vr[i];
        if (v->kind == FFM_VAR_OUTPUT) {
            need_y = 1;
            if (s->d->outputs[v->index].dynamic) need_full = 1;
        }
        if (v->kind == FFM_VAR_DERIV) need_xdot = 1;
    }
    if (s->phase == FFM_ST_INIT) ffm_preview(s);       /* the values of the current parameters */
    if (need_y && ffm_outputs(s, need_full) != FFM_OK) return say(c, fmi2Error, s->msg);
    if (need_xdot && ffm_derivatives(s) != FFM_OK) {
        for (int i = 0; i < s->d->size; i++) s->xdot[i] = NAN;
        return say(c, fmi2Discard, s->msg);
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    char why[512], problems[FFM_MESSAGE_SIZE] = "";
    fmi2Status st;
    GUARD(comp, fmi2GetReal, GET_CS, GET_ME);
    if (nvr == 0) return fmi2OK;
    NOT_NULL(vr, "fmi2GetReal", "vr");
    NOT_NULL(value, "fmi2GetReal", "value");
    st = prepare_get(c, vr, nvr);
    for (size_t i = 0; i < nvr; i++) {
        const ffm_var *v = lookup(c, "fmi2GetReal", vr[i], T_REAL, why, sizeof why);
        if (v) {
            value[i] = value_of(s, v);
        } else {
            value[i] = NAN;
            add(problems, sizeof problems, why);
        }
    }
    if (problems[0]) return say(c, fmi2Error, problems);
    return st;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    char why[512], problems[FFM_MESSAGE_SIZE] = "";
    GUARD(comp, fmi2GetBoolean, GET_CS, GET_ME);
    if (nvr == 0) return fmi2OK;
    NOT_NULL(vr, "fmi2GetBoolean", "vr");
    NOT_NULL(value, "fmi2GetBoolean", "value");
    for (size_t i = 0; i < nvr; i++) {
        const ffm_var *v = lookup(c, "fmi2GetBoolean", vr[i], T_BOOLEAN, why, sizeof why);
        if (v) {
            value[i] = s->par[v->index] != 0.0 ? fmi2True : fmi2False;
        } else {
            value[i] = fmi2False;
            add(problems, sizeof problems, why);
        }
    }
    return problems[0] ? say(c, fmi2Error, problems) : fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    GUARD(comp, fmi2GetInteger, GET_CS, GET_ME);
    if (nvr) {
        NOT_NULL(value, "fmi2GetInteger", "value");
        NOT_NULL(vr, "fmi2GetInteger", "vr");
    }
    for (size_t i = 0; i < nvr; i++) value[i] = 0;
    return refuse_all(c, "fmi2GetInteger", vr, nvr, T_INTEGER, "");
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    GUARD(comp, fmi2GetString, GET_CS, GET_ME);
    if (nvr) {
        NOT_NULL(value, "fmi2GetString", "value");
        NOT_NULL(vr, "fmi2GetString", "vr");
    }
    for (size_t i = 0; i < nvr; i++) value[i] = "";
    return refuse_all(c, "fmi2GetString", vr, nvr, T_STRING, "");
}

/* ------------------------------------------------------------------ FMU states */
/* a state this FMU handed out has our header: the only kind it reads or frees */
static const char *state_problem(fmi2_inst *c, fmi2FMUstate state) {
    return ffm_snapshot_problem(c->s, state, ffm_snapshot_size(c->s), 1);
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    void *buf;
    GUARD(comp, fmi2GetFMUstate, ALL_CS, ALL_ME);
    NOT_NULL(FMUstate, "fmi2GetFMUstate", "the FMUstate pointer");
    /* an earlier state of this FMU is overwritten in place (FMI 2.0 allows it) */
    buf = (*FMUstate && !state_problem(c, *FMUstate)) ? *FMUstate : malloc(ffm_snapshot_size(s));
    if (!buf) return say(c, fmi2Error, "fmi2GetFMUstate failed: out of memory");
    ffm_snapshot(s, buf);
    *FMUstate = buf;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    const char *why;
    GUARD(comp, fmi2SetFMUstate, ALL_CS, ALL_ME);
    NOT_NULL(FMUstate, "fmi2SetFMUstate", "the FMU state");
    why = state_problem(c, FMUstate);
    if (why) return sayf(c, fmi2Error, "fmi2SetFMUstate refused: %s; the instance is unchanged", why);
    if (ffm_restore(s, FMUstate) != FFM_OK) {
        join(s->error_cause, sizeof s->error_cause, "fmi2SetFMUstate returned fmi2Error: ", s->msg);
        s->phase = FFM_ST_ERROR;
        return sayf(c, fmi2Error, "fmi2SetFMUstate failed: %s", s->msg);
    }
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    const char *why;
    GUARD(comp, fmi2FreeFMUstate, ALL_CS, ALL_ME);
    if (!FMUstate || !*FMUstate) return fmi2OK;
    why = state_problem(c, *FMUstate);
    if (why) return sayf(c, fmi2Error, "fmi2FreeFMUstate refused: %s; not freed", why);
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size) {
    const char *why;
    GUARD(comp, fmi2SerializedFMUstateSize, ALL_CS, ALL_ME);
    NOT_NULL(size, "fmi2SerializedFMUstateSize", "size");
    why = state_problem(c, FMUstate);
    if (why) return sayf(c, fmi2Error, "fmi2SerializedFMUstateSize refused: %s", why);
    *size = ffm_snapshot_size(s);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    const char *why;
    GUARD(comp, fmi2SerializeFMUstate, ALL_CS, ALL_ME);
    NOT_NULL(serializedState, "fmi2SerializeFMUstate", "the buffer");
    why = state_problem(c, FMUstate);
    if (why) return sayf(c, fmi2Error, "fmi2SerializeFMUstate refused: %s", why);
    if (size < ffm_snapshot_size(s))
        return sayf(c, fmi2Error, "fmi2SerializeFMUstate refused: the buffer has %zu bytes, the state %zu "
                    "(fmi2SerializedFMUstateSize)", size, ffm_snapshot_size(s));
    memcpy(serializedState, FMUstate, ffm_snapshot_size(s));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    const char *why;
    void *buf;
    GUARD(comp, fmi2DeSerializeFMUstate, ALL_CS, ALL_ME);
    NOT_NULL(FMUstate, "fmi2DeSerializeFMUstate", "the FMUstate pointer");
    NOT_NULL(serializedState, "fmi2DeSerializeFMUstate", "the serialized state");
    why = ffm_snapshot_problem(s, serializedState, size, 1);
    if (why) return sayf(c, fmi2Error, "fmi2DeSerializeFMUstate refused: %s", why);
    buf = malloc(size);
    if (!buf) return say(c, fmi2Error, "fmi2DeSerializeFMUstate failed: out of memory");
    memcpy(buf, serializedState, size);
    *FMUstate = buf;
    return fmi2OK;
}

/* ------------------------------------------------------------------ directional derivatives */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    ffm_var unknown[512], known[512];
    char why[512];
    GUARD(comp, fmi2GetDirectionalDerivative, GET_CS, GET_ME);
    if (nUnknown == 0) return fmi2OK;
    NOT_NULL(vUnknown_ref, "fmi2GetDirectionalDerivative", "vUnknown_ref");
    NOT_NULL(dvUnknown, "fmi2GetDirectionalDerivative", "dvUnknown");
    if (nKnown) {
        NOT_NULL(vKnown_ref, "fmi2GetDirectionalDerivative", "vKnown_ref");
        NOT_NULL(dvKnown, "fmi2GetDirectionalDerivative", "dvKnown");
    }
    if (nUnknown > 512 || nKnown > 512)
        return sayf(c, fmi2Error, "fmi2GetDirectionalDerivative refused: %zu unknowns and %zu knowns; at most 512 each "
                    "per call", nUnknown, nKnown);
    for (size_t i = 0; i < nUnknown; i++) {
        const ffm_var *v = lookup(c, "fmi2GetDirectionalDerivative", vUnknown_ref[i], T_REAL, why, sizeof why);
        if (!v) return sayf(c, fmi2Error, "%s", why);
        if (v->kind != FFM_VAR_DERIV && v->kind != FFM_VAR_OUTPUT && v->kind != FFM_VAR_STATE)
            return sayf(c, fmi2Error, "fmi2GetDirectionalDerivative refused: unknown %s is %s; the unknowns are "
                        "outputs, state derivatives and states", var_name(s->d, v),
                        v->kind == FFM_VAR_INPUT ? "an input" : "a parameter");
        unknown[i] = *v;
    }
    for (size_t j = 0; j < nKnown; j++) {
        const ffm_var *v = lookup(c, "fmi2GetDirectionalDerivative", vKnown_ref[j], T_REAL, why, sizeof why);
        if (!v) return sayf(c, fmi2Error, "%s", why);
        if (v->kind != FFM_VAR_STATE && v->kind != FFM_VAR_INPUT)
            return sayf(c, fmi2Error, "fmi2GetDirectionalDerivative refused: known %s is not a state or an input (the "
                        "knowns are the continuous states and the inputs)", var_name(s->d, v));
        if (!isfinite(dvKnown[j]))
            return sayf(c, fmi2Error, "fmi2GetDirectionalDerivative refused: dvKnown[%zu] (%s) = %g is not finite", j,
                        var_name(s->d, v), dvKnown[j]);
        known[j] = *v;
    }
    if (s->phase == FFM_ST_INIT) ffm_preview(s);
    if (ffm_directional(s, unknown, nUnknown, known, nKnown, dvKnown, dvUnknown) != FFM_OK)
        return sayf(c, fmi2Error, "fmi2GetDirectionalDerivative failed: %s", s->msg);
    return fmi2OK;
}

/* ------------------------------------------------------------------ co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    GUARD(comp, fmi2SetRealInputDerivatives, FFM_ST_INSTANTIATED | FFM_ST_INIT | FFM_ST_STEP_COMPLETE, 0);
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return say(c, fmi2Error, "fmi2SetRealInputDerivatives refused: this FMU holds its inputs constant over a step "
               "(canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    GUARD(comp, fmi2GetRealOutputDerivatives,
          FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED | FFM_ST_TERMINATED | FFM_ST_ERROR, 0);
    (void)vr;
    (void)order;
    for (size_t i = 0; value && i < nvr; i++) value[i] = 0.0;
    if (nvr == 0) return fmi2OK;
    return say(c, fmi2Error, "fmi2GetRealOutputDerivatives refused: this FMU provides no output derivatives "
               "(maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    int rc;
    GUARD(comp, fmi2DoStep, FFM_ST_STEP_COMPLETE, 0);
    (void)noSetFMUStatePriorToCurrentPoint;
    rc = ffm_do_step(s, currentCommunicationPoint, communicationStepSize);
    if (rc == FFM_OK) return fmi2OK;
    if (rc == FFM_DISCARD) {
        s->phase = FFM_ST_STEP_FAILED;
        return say(c, fmi2Discard, s->msg);
    }
    /* a refused step changed nothing: the instance stays in Step Complete (docs/fmu-status.md) */
    return say(c, fmi2Error, s->msg);
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    GUARD(comp, fmi2CancelStep, 0, 0);
    return fmi2Error;           /* unreachable: no state allows it (doStep is synchronous) */
}

#define STATUS_MASK (FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED | FFM_ST_TERMINATED)

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Status *value) {
    GUARD(comp, fmi2GetStatus, STATUS_MASK, 0);
    (void)value;
    return sayf(c, fmi2Discard, "fmi2GetStatus: status kind %d is not provided (doStep is synchronous: "
                "fmi2DoStepStatus has no pending step)", (int)kind);
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Real *value) {
    GUARD(comp, fmi2GetRealStatus, STATUS_MASK, 0);
    NOT_NULL(value, "fmi2GetRealStatus", "value");
    if (kind == fmi2LastSuccessfulTime) {
        *value = s->t;          /* after a tumble: the step's end (the state the outputs show) */
        return fmi2OK;
    }
    return sayf(c, fmi2Discard, "fmi2GetRealStatus: status kind %d is not a Real status (fmi2LastSuccessfulTime is)",
                (int)kind);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Integer *value) {
    GUARD(comp, fmi2GetIntegerStatus, STATUS_MASK, 0);
    (void)value;
    return sayf(c, fmi2Discard, "fmi2GetIntegerStatus: status kind %d is not provided", (int)kind);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Boolean *value) {
    GUARD(comp, fmi2GetBooleanStatus, STATUS_MASK, 0);
    NOT_NULL(value, "fmi2GetBooleanStatus", "value");
    if (kind == fmi2Terminated) {
        *value = s->phase == FFM_ST_STEP_FAILED ? fmi2True : fmi2False;   /* a discarded step ends the run */
        return fmi2OK;
    }
    return sayf(c, fmi2Discard, "fmi2GetBooleanStatus: status kind %d is not a Boolean status (fmi2Terminated is)",
                (int)kind);
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2String *value) {
    GUARD(comp, fmi2GetStringStatus, STATUS_MASK, 0);
    (void)value;
    return sayf(c, fmi2Discard, "fmi2GetStringStatus: status kind %d is not provided", (int)kind);
}

/* ------------------------------------------------------------------ model exchange */
fmi2Status fmi2EnterEventMode(fmi2Component comp) {
    GUARD(comp, fmi2EnterEventMode, 0, FFM_ST_EVENT | FFM_ST_CONT);
    s->phase = FFM_ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *eventInfo) {
    int changed, terminate, next_defined;
    double next = 0.0;
    GUARD(comp, fmi2NewDiscreteStates, 0, FFM_ST_EVENT);
    NOT_NULL(eventInfo, "fmi2NewDiscreteStates", "eventInfo");
    if (ffm_event_update(s, &changed, &terminate, &next_defined, &next) != FFM_OK) {
        join(s->error_cause, sizeof s->error_cause, "fmi2NewDiscreteStates returned fmi2Error: ", s->msg);
        s->phase = FFM_ST_ERROR;
        return say(c, fmi2Error, s->msg);
    }
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = terminate ? fmi2True : fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    eventInfo->nextEventTimeDefined = next_defined ? fmi2True : fmi2False;
    eventInfo->nextEventTime = next_defined ? next : 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) {
    GUARD(comp, fmi2EnterContinuousTimeMode, 0, FFM_ST_EVENT);
    s->phase = FFM_ST_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    GUARD(comp, fmi2CompletedIntegratorStep, 0, FFM_ST_CONT);
    (void)noSetFMUStatePriorToCurrentPoint;
    NOT_NULL(enterEventMode, "fmi2CompletedIntegratorStep", "enterEventMode");
    NOT_NULL(terminateSimulation, "fmi2CompletedIntegratorStep", "terminateSimulation");
    *enterEventMode = fmi2False;        /* no step events: time events and the tumble indicator only */
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time) {
    GUARD(comp, fmi2SetTime, 0, FFM_ST_EVENT | FFM_ST_CONT);
    if (!isfinite(time)) return sayf(c, fmi2Error, "fmi2SetTime refused: time = %g s is not finite", time);
    if (time != s->t) {
        s->t = time;
        ffm_invalidate(s);
    }
    return fmi2OK;
}

static fmi2Status check_count(const fmi2_inst *c, const char *function, const char *what, size_t got, size_t want) {
    if (got == want) return fmi2OK;
    return sayf(c, fmi2Error, "%s refused: %s has %zu elements, this FMU has %zu", function, what, got, want);
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx) {
    GUARD(comp, fmi2SetContinuousStates, 0, FFM_ST_CONT);
    if (check_count(c, "fmi2SetContinuousStates", "x", nx, (size_t)s->d->size) != fmi2OK) return fmi2Error;
    NOT_NULL(x, "fmi2SetContinuousStates", "x");
    for (size_t i = 0; i < nx; i++)
        if (!isfinite(x[i]))
            return sayf(c, fmi2Discard, "fmi2SetContinuousStates: %s = %g is not finite at t = %.9g s; not set (try a "
                        "smaller step)", s->d->state_names[i], x[i], s->t);
    memcpy(s->x, x, sizeof(double) * nx);
    ffm_invalidate(s);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real derivatives[], size_t nx) {
    GUARD(comp, fmi2GetDerivatives, 0, FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED | FFM_ST_ERROR);
    if (check_count(c, "fmi2GetDerivatives", "derivatives", nx, (size_t)s->d->size) != fmi2OK) return fmi2Error;
    NOT_NULL(derivatives, "fmi2GetDerivatives", "derivatives");
    if (ffm_derivatives(s) != FFM_OK) {
        for (size_t i = 0; i < nx; i++) derivatives[i] = NAN;
        return say(c, fmi2Discard, s->msg);
    }
    memcpy(derivatives, s->xdot, sizeof(double) * nx);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real eventIndicators[], size_t ni) {
    GUARD(comp, fmi2GetEventIndicators, 0, GET_ME);
    if (check_count(c, "fmi2GetEventIndicators", "eventIndicators", ni, 1) != fmi2OK) return fmi2Error;
    NOT_NULL(eventIndicators, "fmi2GetEventIndicators", "eventIndicators");
    if (s->phase == FFM_ST_INIT) ffm_preview(s);
    eventIndicators[0] = ffm_event_indicator(s);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx) {
    GUARD(comp, fmi2GetContinuousStates, 0, GET_ME);
    if (check_count(c, "fmi2GetContinuousStates", "x", nx, (size_t)s->d->size) != fmi2OK) return fmi2Error;
    NOT_NULL(x, "fmi2GetContinuousStates", "x");
    if (s->phase == FFM_ST_INIT) ffm_preview(s);
    memcpy(x, s->x, sizeof(double) * nx);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x_nominal[], size_t nx) {
    GUARD(comp, fmi2GetNominalsOfContinuousStates, 0,
          FFM_ST_INSTANTIATED | FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED | FFM_ST_ERROR);
    if (check_count(c, "fmi2GetNominalsOfContinuousStates", "x_nominal", nx, (size_t)s->d->size) != fmi2OK)
        return fmi2Error;
    NOT_NULL(x_nominal, "fmi2GetNominalsOfContinuousStates", "x_nominal");
    memcpy(x_nominal, s->d->nominal, sizeof(double) * nx);
    return fmi2OK;
}
