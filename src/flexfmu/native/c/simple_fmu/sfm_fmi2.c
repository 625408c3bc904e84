/* The FMI 2.0 co-simulation layer of the small native flexfmu FMUs (sfm.h): the state machine,
 * value access, FMU states and logging, with the words of the spacecraft FMUs (fmi2/fmi2_api.c,
 * docs/fmu-status.md): a call the state does not allow is refused with fmi2Error and
 * "<call> refused: not allowed in state <state> (FMI 2.0 co-simulation allows it in: ...)";
 * bad value references, types and causalities are refused with the variable's name, and a set
 * with one bad entry sets none.  The physics is the model's (sfm_setup .. sfm_step). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "sfm.h"

#define STATE_MAGIC 0x3154534d46584c46ULL   /* "FLXFMST1" read as a little-endian uint64 */
#define STATE_VERSION 1u

static const char *const CATEGORY[] = {"logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal",
                                       "logAll"};
#define N_CATEGORIES 5
#define ALL_CATEGORIES ((1u << N_CATEGORIES) - 1u)

typedef struct sfm_comp {
    sfm_inst s;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
    unsigned categories;
} sfm_comp;

/* ------------------------------------------------------------------ messages */
static unsigned category_bit(const char *category) {
    for (int i = 0; i < N_CATEGORIES; i++)
        if (strcmp(category, CATEGORY[i]) == 0) return 1u << i;
    return 0;
}

static void host_log(void *ctx, int status, const char *category, const char *message) {
    const sfm_comp *c = (const sfm_comp *)ctx;
    const unsigned all = 1u << (N_CATEGORIES - 1);
    if (!c->logger) return;
    if (status >= fmi2Discard || (c->logging_on && (c->categories & (category_bit(category) | all))))
        c->logger(c->env, c->name, (fmi2Status)status, category, "%s", message);
}

static const char *category_of(int status) {
    return status >= fmi2Fatal ? "logStatusFatal" : status >= fmi2Error ? "logStatusError"
           : status >= fmi2Discard ? "logStatusDiscard" : "logStatusWarning";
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

static fmi2Status say(const sfm_comp *c, fmi2Status status, const char *message) {
    host_log((void *)c, (int)status, category_of((int)status), message);
    return status;
}

static fmi2Status sayf(const sfm_comp *c, fmi2Status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static fmi2Status sayf(const sfm_comp *c, fmi2Status status, const char *fmt, ...) {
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
    case SFM_ST_STEP_COMPLETE: return "Step Complete";
    case SFM_ST_TERMINATED: return "Terminated";
    case SFM_ST_ERROR: return "Error";
    default: return "unknown";
    }
}

#define ALL (SFM_ST_INSTANTIATED | SFM_ST_INIT | SFM_ST_STEP_COMPLETE | SFM_ST_TERMINATED | SFM_ST_ERROR)
#define GET (SFM_ST_INIT | SFM_ST_STEP_COMPLETE | SFM_ST_TERMINATED | SFM_ST_ERROR)
#define SET (SFM_ST_INSTANTIATED | SFM_ST_INIT | SFM_ST_STEP_COMPLETE)

static fmi2Status wrong_state(const sfm_comp *c, const char *function, int mask) {
    char allowed[256] = "";
    int first = 1;
    const int why = c->s.phase == SFM_ST_ERROR && c->s.error_cause[0];
    for (int bit = SFM_ST_INSTANTIATED; bit <= SFM_ST_ERROR; bit <<= 1) {
        if (!(mask & bit)) continue;
        snprintf(allowed + strlen(allowed), sizeof allowed - strlen(allowed), "%s%s", first ? "" : ", ",
                 phase_name(bit));
        first = 0;
    }
    return sayf(c, fmi2Error, "%s refused: not allowed in state %s%s%s%s (FMI 2.0 co-simulation allows it in: %s)",
                function, phase_name(c->s.phase), why ? " (" : "", why ? c->s.error_cause : "", why ? ")" : "",
                first ? "no state of this FMU" : allowed);
}

#define GUARD(comp, function, mask) \
    sfm_comp *c = (sfm_comp *)(comp); \
    sfm_inst *s; \
    if (!c) return fmi2Error; \
    s = &c->s; \
    if (!(s->phase & (mask))) return wrong_state(c, #function, (mask))

#define NOT_NULL(p, function, what) \
    if (!(p)) return sayf(c, fmi2Error, "%s refused: %s is a NULL pointer", function, what)

/* ------------------------------------------------------------------ instances */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

static void log_early(const fmi2CallbackFunctions *f, fmi2String name, const char *message) {
    if (f && f->logger)
        f->logger(f->componentEnvironment, name ? name : "?", fmi2Error, "logStatusError", "%s", message);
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

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    char msg[SFM_MESSAGE_SIZE + 256];
    sfm_comp *c;
    const sfm_desc *d = &sfm_model;
    (void)visible;
    (void)fmuResourceLocation;              /* the model's data is compiled in */
    if (!functions) return NULL;
    if (!instanceName) {
        log_early(functions, instanceName, "fmi2Instantiate refused: instanceName is NULL");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, d->guid) != 0) {
        snprintf(msg, sizeof msg, "fmi2Instantiate refused: GUID %s is not this FMU's %s (%s): the host read the "
                 "modelDescription.xml of another FMU", fmuGUID ? fmuGUID : "(NULL)", d->guid, d->model_identifier);
        log_early(functions, instanceName, msg);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        snprintf(msg, sizeof msg, "fmi2Instantiate refused: fmuType %d is not fmi2CoSimulation (%d): this FMU is "
                 "co-simulation only", (int)fmuType, (int)fmi2CoSimulation);
        log_early(functions, instanceName, msg);
        return NULL;
    }
    if (d->version != SFM_DESC_VERSION) {
        log_early(functions, instanceName, "fmi2Instantiate failed: the FMU's description has another version");
        return NULL;
    }
    c = (sfm_comp *)calloc(1, sizeof *c);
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
        log_early(functions, instanceName, "fmi2Instantiate failed: out of memory");
        return NULL;
    }
    strcpy(c->name, instanceName);
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    c->logging_on = loggingOn != fmi2False;
    c->categories = ALL_CATEGORIES;
    c->s.d = d;
    c->s.aux = c->s.v + d->n_vars;
    c->s.log = host_log;
    c->s.log_ctx = c;
    c->s.phase = SFM_ST_INSTANTIATED;
    reset_values(&c->s);
    if (sfm_setup(&c->s) != SFM_OK) {
        snprintf(msg, sizeof msg, "fmi2Instantiate failed: the FMU is broken: %s", c->s.msg);
        log_early(functions, instanceName, msg);
        free(c->s.v);
        free(c->name);
        free(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    sfm_comp *c = (sfm_comp *)comp;
    if (!c) return;
    free(c->s.v);
    free(c->name);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    unsigned mask = 0;
    GUARD(comp, fmi2SetDebugLogging, ALL);
    (void)s;
    if (nCategories > 0) NOT_NULL(categories, "fmi2SetDebugLogging", "categories");
    for (size_t i = 0; i < nCategories; i++) {
        const unsigned bit = categories[i] ? category_bit(categories[i]) : 0;
        if (!bit)
            return sayf(c, fmi2Error, "fmi2SetDebugLogging refused: unknown log category '%s' (this FMU's: "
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
    GUARD(comp, fmi2SetupExperiment, SFM_ST_INSTANTIATED);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!isfinite(startTime))
        return sayf(c, fmi2Error, "fmi2SetupExperiment refused: startTime = %g s is not finite", startTime);
    s->t0 = s->t = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    GUARD(comp, fmi2EnterInitializationMode, SFM_ST_INSTANTIATED);
    s->phase = SFM_ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    GUARD(comp, fmi2ExitInitializationMode, SFM_ST_INIT);
    s->failed = 0;
    if (sfm_initialize(s) != SFM_OK) {
        char msg[SFM_MESSAGE_SIZE + 64];
        /* the precisions keep both within their buffers (a cut message is still useful) */
        snprintf(msg, sizeof msg, "%.200s: initialization failed at t = %.9g s: %.1800s", c->name, s->t0, s->msg);
        snprintf(s->error_cause, sizeof s->error_cause, "fmi2ExitInitializationMode returned fmi2Error: %.1900s", msg);
        s->phase = SFM_ST_ERROR;
        return say(c, fmi2Error, msg);
    }
    s->phase = SFM_ST_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    GUARD(comp, fmi2Terminate, SFM_ST_STEP_COMPLETE);
    s->phase = SFM_ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    GUARD(comp, fmi2Reset, ALL);
    reset_values(s);
    s->phase = SFM_ST_INSTANTIATED;
    return fmi2OK;
}

/* ------------------------------------------------------------------ variables */
static const char *const TYPE_NAME[] = {"Real", "Integer", "Boolean", "String"};
enum { T_REAL = SFM_REAL, T_INTEGER = SFM_INTEGER, T_BOOLEAN = 2, T_STRING = 3 };

static const char *article(const char *word) { return strchr("aeiouAEIOU", word[0]) ? "an" : "a"; }

static void add(char *buf, size_t cap, const char *text) {
    size_t len = strlen(buf);
    snprintf(buf + len, cap - len, "%s%s", len ? "; " : "", text);
}

/* the variable of vr as type typ, or NULL with the reason in why */
static const sfm_var *lookup(const sfm_comp *c, const char *function, fmi2ValueReference vr, int typ, char *why,
                             size_t cap) {
    const sfm_desc *d = c->s.d;
    const sfm_var *v;
    if (vr >= (fmi2ValueReference)d->n_vars) {
        snprintf(why, cap, "%s: no variable has value reference %u", function, (unsigned)vr);
        return NULL;
    }
    v = d->vars + vr;
    if (v->type != typ) {
        const char *t = TYPE_NAME[v->type];
        snprintf(why, cap, "%s: %s (value reference %u) is %s %s variable, not %s", function, v->name, (unsigned)vr,
                 article(t), t, TYPE_NAME[typ]);
        return NULL;
    }
    return v;
}

static const char *set_problem(const sfm_comp *c, const char *function, const sfm_var *v, double value, char *why,
                               size_t cap) {
    const int early = c->s.phase & (SFM_ST_INSTANTIATED | SFM_ST_INIT);
    if (v->causality == SFM_OUTPUT) {
        snprintf(why, cap, "%s: %s is an output: it cannot be set", function, v->name);
        return why;
    }
    if (v->causality == SFM_PARAMETER && !early && !v->tunable) {
        snprintf(why, cap, "%s: parameter %s is fixed: it cannot be set after initialization (FMI 2.0 allows only "
                 "inputs and tunable parameters then); %.17g not applied", function, v->name, value);
        return why;
    }
    return NULL;
}

static fmi2Status set_values(sfm_comp *c, const char *function, const fmi2ValueReference vr[], size_t nvr,
                             const void *values, int typ) {
    char problems[SFM_MESSAGE_SIZE] = "", why[512];
    for (size_t i = 0; i < nvr; i++) {
        const sfm_var *v = lookup(c, function, vr[i], typ, why, sizeof why);
        const double x = typ == T_REAL ? ((const fmi2Real *)values)[i] : (double)((const fmi2Integer *)values)[i];
        if (v) {
            const char *p = set_problem(c, function, v, x, why, sizeof why);
            if (p) add(problems, sizeof problems, p);
        } else {
            add(problems, sizeof problems, why);
        }
    }
    if (problems[0]) return sayf(c, fmi2Error, "%s: %s; nothing set", c->name, problems);
    for (size_t i = 0; i < nvr; i++)
        c->s.v[vr[i]] = typ == T_REAL ? ((const fmi2Real *)values)[i] : (double)((const fmi2Integer *)values)[i];
    return fmi2OK;
}

#define SET_GUARD(function) \
    GUARD(comp, function, SET); \
    (void)s; \
    if (nvr > 0) { \
        NOT_NULL(vr, #function, "vr"); \
        NOT_NULL(value, #function, "value"); \
    }

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    SET_GUARD(fmi2SetReal);
    return set_values(c, "fmi2SetReal", vr, nvr, value, T_REAL);
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    SET_GUARD(fmi2SetInteger);
    return set_values(c, "fmi2SetInteger", vr, nvr, value, T_INTEGER);
}

static fmi2Status refuse_all(sfm_comp *c, const char *function, const fmi2ValueReference vr[], size_t nvr, int typ,
                             const char *tail) {
    char why[512], problems[SFM_MESSAGE_SIZE] = "";
    if (nvr == 0) return fmi2OK;
    for (size_t i = 0; i < nvr; i++) {
        lookup(c, function, vr[i], typ, why, sizeof why);     /* no Boolean or String variables: always a reason */
        add(problems, sizeof problems, why);
    }
    return sayf(c, fmi2Error, "%s: %s%s", c->name, problems, tail);
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    SET_GUARD(fmi2SetBoolean);
    return refuse_all(c, "fmi2SetBoolean", vr, nvr, T_BOOLEAN, "; nothing set");
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    SET_GUARD(fmi2SetString);
    return refuse_all(c, "fmi2SetString", vr, nvr, T_STRING, "; nothing set");
}

/* the outputs of the current values (before initialization ends: a preview of the parameters) */
static void prepare_get(sfm_comp *c, const fmi2ValueReference vr[], size_t nvr) {
    sfm_inst *s = &c->s;
    int outputs = 0;
    for (size_t i = 0; i < nvr && !outputs; i++)
        outputs = vr[i] < (fmi2ValueReference)s->d->n_vars && s->d->vars[vr[i]].causality == SFM_OUTPUT;
    if (!outputs) return;
    if (s->phase == SFM_ST_INIT) {
        sfm_preview(s);
    } else if (s->phase == SFM_ST_STEP_COMPLETE && !s->failed && sfm_update(s) != SFM_OK) {
        s->failed = 1;                          /* logged once; the outputs hold; the next doStep is refused */
        say(c, fmi2Error, s->msg);
    }
}

static fmi2Status get_values(sfm_comp *c, const char *function, const fmi2ValueReference vr[], size_t nvr,
                             void *values, int typ) {
    char why[512], problems[SFM_MESSAGE_SIZE] = "";
    if (nvr == 0) return fmi2OK;
    NOT_NULL(vr, function, "vr");
    NOT_NULL(values, function, "value");
    prepare_get(c, vr, nvr);
    for (size_t i = 0; i < nvr; i++) {
        const sfm_var *v = lookup(c, function, vr[i], typ, why, sizeof why);
        const double x = v ? c->s.v[vr[i]] : NAN;
        if (!v) add(problems, sizeof problems, why);
        if (typ == T_REAL)
            ((fmi2Real *)values)[i] = x;
        else
            ((fmi2Integer *)values)[i] = v ? (fmi2Integer)x : 0;
    }
    return problems[0] ? sayf(c, fmi2Error, "%s: %s", c->name, problems) : fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    GUARD(comp, fmi2GetReal, GET);
    (void)s;
    return get_values(c, "fmi2GetReal", vr, nvr, value, T_REAL);
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    GUARD(comp, fmi2GetInteger, GET);
    (void)s;
    return get_values(c, "fmi2GetInteger", vr, nvr, value, T_INTEGER);
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    GUARD(comp, fmi2GetBoolean, GET);
    (void)s;
    for (size_t i = 0; value && i < nvr; i++) value[i] = fmi2False;
    return refuse_all(c, "fmi2GetBoolean", vr, nvr, T_BOOLEAN, "");
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    GUARD(comp, fmi2GetString, GET);
    (void)s;
    for (size_t i = 0; value && i < nvr; i++) value[i] = "";
    return refuse_all(c, "fmi2GetString", vr, nvr, T_STRING, "");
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
    if (size < sizeof head) return "the bytes are not a state of a native flexfmu FMU (too short)";
    memcpy(&head, buf, sizeof head);
    if (head.magic != STATE_MAGIC) return "the bytes are not a state of a native flexfmu FMU (no FLXFMST1 header)";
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

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    void *buf;
    GUARD(comp, fmi2GetFMUstate, ALL);
    NOT_NULL(FMUstate, "fmi2GetFMUstate", "the FMUstate pointer");
    buf = (*FMUstate && !state_problem(s, *FMUstate, state_size(s->d))) ? *FMUstate : malloc(state_size(s->d));
    if (!buf) return say(c, fmi2Error, "fmi2GetFMUstate failed: out of memory");
    snapshot(s, (unsigned char *)buf);
    *FMUstate = buf;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    const char *why;
    GUARD(comp, fmi2SetFMUstate, ALL);
    why = state_problem(s, FMUstate, state_size(s->d));
    if (why) return sayf(c, fmi2Error, "fmi2SetFMUstate refused: %s; the instance is unchanged", why);
    restore(s, (const unsigned char *)FMUstate);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    const char *why;
    GUARD(comp, fmi2FreeFMUstate, ALL);
    if (!FMUstate || !*FMUstate) return fmi2OK;
    why = state_problem(s, *FMUstate, state_size(s->d));
    if (why) return sayf(c, fmi2Error, "fmi2FreeFMUstate refused: %s; not freed", why);
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size) {
    const char *why;
    GUARD(comp, fmi2SerializedFMUstateSize, ALL);
    NOT_NULL(size, "fmi2SerializedFMUstateSize", "size");
    why = state_problem(s, FMUstate, state_size(s->d));
    if (why) return sayf(c, fmi2Error, "fmi2SerializedFMUstateSize refused: %s", why);
    *size = state_size(s->d);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    const char *why;
    GUARD(comp, fmi2SerializeFMUstate, ALL);
    NOT_NULL(serializedState, "fmi2SerializeFMUstate", "the buffer");
    why = state_problem(s, FMUstate, state_size(s->d));
    if (why) return sayf(c, fmi2Error, "fmi2SerializeFMUstate refused: %s", why);
    if (size < state_size(s->d))
        return sayf(c, fmi2Error, "fmi2SerializeFMUstate refused: the buffer has %zu bytes, the state %zu", size,
                    state_size(s->d));
    memcpy(serializedState, FMUstate, state_size(s->d));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    const char *why;
    void *buf;
    GUARD(comp, fmi2DeSerializeFMUstate, ALL);
    NOT_NULL(FMUstate, "fmi2DeSerializeFMUstate", "the FMUstate pointer");
    NOT_NULL(serializedState, "fmi2DeSerializeFMUstate", "the serialized state");
    why = state_problem(s, serializedState, size);
    if (why) return sayf(c, fmi2Error, "fmi2DeSerializeFMUstate refused: %s", why);
    buf = malloc(size);
    if (!buf) return say(c, fmi2Error, "fmi2DeSerializeFMUstate failed: out of memory");
    memcpy(buf, serializedState, size);
    *FMUstate = buf;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    GUARD(comp, fmi2GetDirectionalDerivative, GET);
    (void)s;
    (void)vUnknown_ref;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    if (nUnknown == 0) return fmi2OK;
    return say(c, fmi2Error, "fmi2GetDirectionalDerivative refused: this FMU provides no directional derivatives "
               "(providesDirectionalDerivative = false)");
}

/* ------------------------------------------------------------------ co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    GUARD(comp, fmi2SetRealInputDerivatives, SET);
    (void)s;
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return say(c, fmi2Error, "fmi2SetRealInputDerivatives refused: this FMU holds its inputs constant over a step "
               "(canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    GUARD(comp, fmi2GetRealOutputDerivatives, SFM_ST_STEP_COMPLETE | SFM_ST_TERMINATED | SFM_ST_ERROR);
    (void)s;
    (void)vr;
    (void)order;
    for (size_t i = 0; value && i < nvr; i++) value[i] = 0.0;
    if (nvr == 0) return fmi2OK;
    return say(c, fmi2Error, "fmi2GetRealOutputDerivatives refused: this FMU provides no output derivatives "
               "(maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    const double t = currentCommunicationPoint, dt = communicationStepSize;
    GUARD(comp, fmi2DoStep, SFM_ST_STEP_COMPLETE);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!s->failed && sfm_update(s) != SFM_OK) {       /* the sample due at t, if any */
        s->failed = 1;
        say(c, fmi2Error, s->msg);
    }
    if (s->failed)
        return sayf(c, fmi2Error, "%s: doStep at t = %.17g s refused: the model failed before (see the previous "
                    "error)", c->name, t);
    if (!(isfinite(t) && isfinite(dt) && dt > 0.0))
        return sayf(c, fmi2Error, "%s: doStep at t = %.17g s refused: invalid communication step %.17g s (must be "
                    "finite and > 0)", c->name, t, dt);
    if (fabs(t - s->t) > 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0))
        return sayf(c, fmi2Error, "%s: doStep at t = %.17g s refused: the FMU is at t = %.17g s", c->name, t, s->t);
    if (sfm_step(s, dt) != SFM_OK) return sayf(c, fmi2Error, "%s: doStep at t = %.17g s failed: %s", c->name, t, s->msg);
    s->t = t + dt;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    GUARD(comp, fmi2CancelStep, 0);
    (void)s;
    return fmi2Error;           /* unreachable: no state allows it (doStep is synchronous) */
}

#define STATUS_MASK (SFM_ST_STEP_COMPLETE | SFM_ST_TERMINATED)

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Status *value) {
    GUARD(comp, fmi2GetStatus, STATUS_MASK);
    (void)s;
    (void)value;
    return sayf(c, fmi2Discard, "fmi2GetStatus: status kind %d is not provided (doStep is synchronous)", (int)kind);
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Real *value) {
    GUARD(comp, fmi2GetRealStatus, STATUS_MASK);
    NOT_NULL(value, "fmi2GetRealStatus", "value");
    if (kind == fmi2LastSuccessfulTime) {
        *value = s->t;
        return fmi2OK;
    }
    return sayf(c, fmi2Discard, "fmi2GetRealStatus: status kind %d is not a Real status (fmi2LastSuccessfulTime is)",
                (int)kind);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Integer *value) {
    GUARD(comp, fmi2GetIntegerStatus, STATUS_MASK);
    (void)s;
    (void)value;
    return sayf(c, fmi2Discard, "fmi2GetIntegerStatus: status kind %d is not provided", (int)kind);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Boolean *value) {
    GUARD(comp, fmi2GetBooleanStatus, STATUS_MASK);
    (void)s;
    NOT_NULL(value, "fmi2GetBooleanStatus", "value");
    if (kind == fmi2Terminated) {
        *value = fmi2False;
        return fmi2OK;
    }
    return sayf(c, fmi2Discard, "fmi2GetBooleanStatus: status kind %d is not a Boolean status (fmi2Terminated is)",
                (int)kind);
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2String *value) {
    GUARD(comp, fmi2GetStringStatus, STATUS_MASK);
    (void)s;
    (void)value;
    return sayf(c, fmi2Discard, "fmi2GetStringStatus: status kind %d is not provided", (int)kind);
}
