/* The co-simulation core of the small native flexfmu FMUs (sfm.h), the same under FMI 2.0
 * (sfm_fmi2.c) and FMI 3.0 (sfm_fmi3.c): the instance, the state checks, value access with the
 * variables' names in every refusal (a set with one bad entry sets none), the FMU states and
 * doStep.  The layer of the FMI version (sfm_layer) gives the words and the value types; FMI 3.0
 * has one variable more, the independent variable time at value reference n_vars. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sfm.h"

/* ------------------------------------------------------------------ the model's helpers */
void sfm_logf(const sfm_inst *s, int status, const char *category, const char *fmt, ...) {
    char buf[SFM_MESSAGE_SIZE];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    fmic_log((void *)&s->log, status, 0, category, buf);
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

/* ------------------------------------------------------------------ the instance */
void sfm_reset(sfm_inst *s) {
    for (int k = 0; k < s->d->n_vars; k++) s->v[k] = s->d->vars[k].start;
    for (int k = 0; k < s->d->n_aux; k++) s->aux[k] = 0.0;
    s->t0 = s->t = 0.0;
    s->failed = 0;
    s->noted = 0;
    s->error_cause[0] = '\0';
    s->msg[0] = '\0';
    s->phase = SFM_ST_INSTANTIATED;
}

void sfm_release(sfm_inst *s) {
    free(s->v);
    free(s->name);
    s->v = NULL;
    s->name = NULL;
}

int sfm_init(sfm_inst *s, const sfm_layer *L, const char *name, char *err, size_t cap) {
    const sfm_desc *d = &sfm_model;
    if (d->version != SFM_DESC_VERSION) {
        snprintf(err, cap, "the FMU's description has another version");
        return SFM_ERROR;
    }
    s->d = d;
    s->L = L;
    s->name = (char *)malloc(strlen(name) + 1);
    s->v = (double *)calloc((size_t)d->n_vars + (size_t)d->n_aux + 1, sizeof(double));
    if (!s->name || !s->v) {
        sfm_release(s);
        snprintf(err, cap, "out of memory");
        return SFM_ERROR;
    }
    strcpy(s->name, name);
    s->aux = s->v + d->n_vars;
    sfm_reset(s);
    if (sfm_setup(s) != SFM_OK) {
        snprintf(err, cap, "the FMU is broken: %s", s->msg);
        sfm_release(s);
        return SFM_ERROR;
    }
    return SFM_OK;
}

int sfm_wrong_state(const sfm_inst *s, const char *function, int mask) {
    return fmic_wrong_state(&s->log, function, s->L->fmi_version, "co-simulation", "FMU", s->phase, s->error_cause,
                            mask);
}

int sfm_set_start(sfm_inst *s, const char *function, double start) {
    if (!isfinite(start))
        return fmic_sayf(&s->log, FMIC_ERROR, "%s refused: startTime = %g s is not finite", function, start);
    s->t0 = s->t = start;
    return FMIC_OK;
}

int sfm_exit_initialization(sfm_inst *s, const char *function) {
    s->failed = 0;
    if (sfm_initialize(s) != SFM_OK) {
        char msg[SFM_MESSAGE_SIZE + 64];
        /* the precisions keep both within their buffers (a cut message is still useful) */
        snprintf(msg, sizeof msg, "%.200s: initialization failed at t = %.9g s: %.1800s", s->name, s->t0, s->msg);
        snprintf(s->error_cause, sizeof s->error_cause, "%.40s returned fmi%dError: %.1900s", function,
                 s->L->fmi_version, msg);
        s->phase = SFM_ST_ERROR;
        return fmic_say(&s->log, FMIC_ERROR, msg);
    }
    s->phase = SFM_ST_STEP_COMPLETE;
    return FMIC_OK;
}

/* ------------------------------------------------------------------ variables */
static int is_time(const sfm_inst *s, uint32_t vr) { return s->L->has_time && vr == (uint32_t)s->d->n_vars; }

/* 0 when vr is a variable of type (called type_name; SFM_INTEGER + 1: a type without variables),
 * else -1 with the reason in why */
static int lookup(const sfm_inst *s, const char *function, uint32_t vr, int type, const char *type_name, char *why,
                  size_t cap) {
    const char *name, *t;
    int vtype;
    if (is_time(s, vr)) {
        name = "time";
        vtype = SFM_REAL;
    } else if (vr >= (uint32_t)s->d->n_vars) {
        snprintf(why, cap, "%s: no variable has value reference %u", function, (unsigned)vr);
        return -1;
    } else {
        name = s->d->vars[vr].name;
        vtype = s->d->vars[vr].type;
    }
    if (vtype == type) return 0;
    t = s->L->type_names[vtype];
    snprintf(why, cap, "%s: %s (value reference %u) is %s %s variable, not %s", function, name, (unsigned)vr,
             fmic_article(t), t, type_name);
    return -1;
}

/* why vr (of the right type) cannot be set to value now, or NULL */
static const char *set_problem(const sfm_inst *s, const char *function, uint32_t vr, double value, char *why,
                               size_t cap) {
    const int early = s->phase & (SFM_ST_INSTANTIATED | SFM_ST_INIT);
    const sfm_var *v;
    if (is_time(s, vr)) {
        snprintf(why, cap, "%s: time is the independent variable: it cannot be set", function);
        return why;
    }
    v = s->d->vars + vr;
    if (v->causality == SFM_OUTPUT) {
        snprintf(why, cap, "%s: %s is an output: it cannot be set", function, v->name);
        return why;
    }
    if (v->causality == SFM_PARAMETER && !early && !v->tunable) {
        snprintf(why, cap, "%s: parameter %s is fixed: it cannot be set after initialization (FMI %d.0 allows only "
                 "inputs and tunable parameters then); %.17g not applied", function, v->name, s->L->fmi_version,
                 value);
        return why;
    }
    return NULL;
}

/* the NULL pointers of a value access, or FMIC_OK */
static int null_args(const sfm_inst *s, const char *function, const void *vr, const void *values) {
    const char *what = !vr ? s->L->vr_arg : !values ? s->L->values_arg : NULL;
    return what ? fmic_sayf(&s->log, FMIC_ERROR, "%s refused: %s is a NULL pointer", function, what) : FMIC_OK;
}

int sfm_set(sfm_inst *s, const char *function, const uint32_t vr[], size_t nvr, const void *values, int type) {
    char problems[SFM_MESSAGE_SIZE] = "", why[512];
    if (nvr == 0) return FMIC_OK;
    if (null_args(s, function, vr, values) != FMIC_OK) return FMIC_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        if (lookup(s, function, vr[i], type, s->L->type_names[type], why, sizeof why) == 0) {
            const char *p = set_problem(s, function, vr[i], s->L->at(values, type, i), why, sizeof why);
            if (p) fmic_add(problems, sizeof problems, p);
        } else {
            fmic_add(problems, sizeof problems, why);
        }
    }
    if (problems[0]) return fmic_sayf(&s->log, FMIC_ERROR, "%s: %s; nothing set", s->name, problems);
    for (size_t i = 0; i < nvr; i++) s->v[vr[i]] = s->L->at(values, type, i);
    return FMIC_OK;
}

/* the outputs of the current values (before initialization ends: a preview of the parameters) */
static void prepare_get(sfm_inst *s, const uint32_t vr[], size_t nvr) {
    int outputs = 0;
    for (size_t i = 0; i < nvr && !outputs; i++)
        outputs = vr[i] < (uint32_t)s->d->n_vars && s->d->vars[vr[i]].causality == SFM_OUTPUT;
    if (!outputs) return;
    if (s->phase == SFM_ST_INIT) {
        sfm_preview(s);
    } else if (s->phase == SFM_ST_STEP_COMPLETE && !s->failed && sfm_update(s) != SFM_OK) {
        s->failed = 1;                          /* logged once; the outputs hold; the next doStep is refused */
        fmic_say(&s->log, FMIC_ERROR, s->msg);
    }
}

int sfm_get(sfm_inst *s, const char *function, const uint32_t vr[], size_t nvr, void *values, int type) {
    char why[512], problems[SFM_MESSAGE_SIZE] = "";
    if (nvr == 0) return FMIC_OK;
    if (null_args(s, function, vr, values) != FMIC_OK) return FMIC_ERROR;
    prepare_get(s, vr, nvr);
    for (size_t i = 0; i < nvr; i++) {
        const int ok = lookup(s, function, vr[i], type, s->L->type_names[type], why, sizeof why) == 0;
        if (!ok) fmic_add(problems, sizeof problems, why);
        s->L->put(values, type, i, !ok ? NAN : is_time(s, vr[i]) ? s->t : s->v[vr[i]]);
    }
    return problems[0] ? fmic_sayf(&s->log, FMIC_ERROR, "%s: %s", s->name, problems) : FMIC_OK;
}

int sfm_refuse_all(sfm_inst *s, const char *function, const uint32_t vr[], size_t nvr, const char *type_name,
                   const char *tail) {
    char why[512], problems[SFM_MESSAGE_SIZE] = "";
    if (nvr == 0) return FMIC_OK;
    if (null_args(s, function, vr, "") != FMIC_OK) return FMIC_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        lookup(s, function, vr[i], SFM_INTEGER + 1, type_name, why, sizeof why);     /* always a reason */
        fmic_add(problems, sizeof problems, why);
    }
    return fmic_sayf(&s->log, FMIC_ERROR, "%s: %s%s", s->name, problems, tail);
}

/* ------------------------------------------------------------------ doStep */
int sfm_do_step(sfm_inst *s, double t, double dt) {
    if (!s->failed && sfm_update(s) != SFM_OK) {       /* the sample due at t, if any */
        s->failed = 1;
        fmic_say(&s->log, FMIC_ERROR, s->msg);
    }
    if (s->failed)
        return fmic_sayf(&s->log, FMIC_ERROR, "%s: doStep at t = %.17g s refused: the model failed before (see the "
                         "previous error)", s->name, t);
    if (!(isfinite(t) && isfinite(dt) && dt > 0.0))
        return fmic_sayf(&s->log, FMIC_ERROR, "%s: doStep at t = %.17g s refused: invalid communication step %.17g s "
                         "(must be finite and > 0)", s->name, t, dt);
    if (fabs(t - s->t) > 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0))
        return fmic_sayf(&s->log, FMIC_ERROR, "%s: doStep at t = %.17g s refused: the FMU is at t = %.17g s", s->name,
                         t, s->t);
    if (sfm_step(s, dt) != SFM_OK)
        return fmic_sayf(&s->log, FMIC_ERROR, "%s: doStep at t = %.17g s failed: %s", s->name, t, s->msg);
    s->t = t + dt;
    return FMIC_OK;
}

/* ------------------------------------------------------------------ FMU states */
#define STATE_VERSION 1u

typedef struct state_head {
    uint64_t magic, fingerprint;
    uint32_t version, n_doubles;
    int32_t phase, failed, noted, reserved;
} state_head;

static size_t n_doubles(const sfm_desc *d) { return 2 + (size_t)d->n_vars + (size_t)d->n_aux; }

static size_t state_size(const void *inst) {
    return sizeof(state_head) + sizeof(double) * n_doubles(((const sfm_inst *)inst)->d) + sizeof(uint64_t);
}

static uint64_t checksum(const unsigned char *p, size_t len) {     /* FNV-1a, 64 bits */
    uint64_t h = 0xcbf29ce484222325ULL;
    for (size_t i = 0; i < len; i++) {
        h ^= p[i];
        h *= 0x100000001b3ULL;
    }
    return h;
}

static void snapshot(const void *inst, void *buf) {
    const sfm_inst *s = (const sfm_inst *)inst;
    unsigned char *b = (unsigned char *)buf;
    state_head head;
    double *v = (double *)(void *)(b + sizeof head);
    uint64_t sum;
    memset(&head, 0, sizeof head);
    head.magic = s->L->state_magic;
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
    sum = checksum(b, state_size(s) - sizeof sum);
    memcpy(b + state_size(s) - sizeof sum, &sum, sizeof sum);
}

static const char *state_problem(void *inst, const void *buf, size_t size) {
    sfm_inst *s = (sfm_inst *)inst;
    state_head head;
    uint64_t sum;
    if (!buf) return "the FMU state is NULL";
    if (size < sizeof head) {
        snprintf(s->msg, sizeof s->msg, "the bytes are not a state of a %s (too short)", s->L->state_kind);
        return s->msg;
    }
    memcpy(&head, buf, sizeof head);
    if (head.magic != s->L->state_magic) {
        snprintf(s->msg, sizeof s->msg, "the bytes are not a state of a %s (no %s header)", s->L->state_kind,
                 s->L->state_tag);
        return s->msg;
    }
    if (head.fingerprint != s->d->fingerprint) {
        snprintf(s->msg, sizeof s->msg, "the FMU state was made by another FMU (model fingerprint %016llx; this FMU, "
                 "%s, has %016llx)", (unsigned long long)head.fingerprint, s->d->model_identifier,
                 (unsigned long long)s->d->fingerprint);
        return s->msg;
    }
    if (head.version != STATE_VERSION || head.n_doubles != n_doubles(s->d) || size != state_size(s)) {
        snprintf(s->msg, sizeof s->msg, "the FMU state has %zu bytes; this FMU's states have %zu: truncated, padded "
                 "or of another version", size, state_size(s));
        return s->msg;
    }
    memcpy(&sum, (const unsigned char *)buf + size - sizeof sum, sizeof sum);
    if (sum != checksum((const unsigned char *)buf, size - sizeof sum))
        return "the FMU state is corrupted (checksum mismatch)";
    return NULL;
}

static const char *restore(void *inst, const void *buf, const char *cause) {
    sfm_inst *s = (sfm_inst *)inst;
    const unsigned char *b = (const unsigned char *)buf;
    state_head head;
    const double *v = (const double *)(const void *)(b + sizeof head);
    (void)cause;                        /* a checked state always restores */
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
    return NULL;
}

const fmic_state_ops sfm_state_ops = {state_size, state_problem, snapshot, restore};
