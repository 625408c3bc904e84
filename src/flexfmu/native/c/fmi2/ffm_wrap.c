/* The version-independent part of the spacecraft FMU's FMI wrappers (ffm_wrap.h). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "ffm_wrap.h"

/* the instance's states are fmi_common's (one state-name table for every wrapper) */
#define SAME(a, b) ((int)(a) == (int)(b))
typedef char ffm_states_are_fmic[(SAME(FFM_ST_INSTANTIATED, FMIC_ST_INSTANTIATED) && SAME(FFM_ST_INIT, FMIC_ST_INIT) &&
                                  SAME(FFM_ST_STEP_COMPLETE, FMIC_ST_STEP) &&
                                  SAME(FFM_ST_STEP_FAILED, FMIC_ST_STEP_FAILED) && SAME(FFM_ST_EVENT, FMIC_ST_EVENT) &&
                                  SAME(FFM_ST_CONT, FMIC_ST_CONT) && SAME(FFM_ST_TERMINATED, FMIC_ST_TERMINATED) &&
                                  SAME(FFM_ST_ERROR, FMIC_ST_ERROR)) ? 1 : -1];

int ffm_wrong_state(const fmic_logger *log, const ffm_inst *s, const char *function, int fmi_version, int mask) {
    return fmic_wrong_state(log, function, fmi_version, s->is_me ? "model exchange" : "co-simulation", "instance",
                            s->phase, s->error_cause, mask);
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

int ffm_exit_initialization(const fmic_logger *log, ffm_inst *s, const char *function, int fmi_version) {
    char changed[1024], msg[FFM_MESSAGE_SIZE], cause[96];
    if (ffm_initialize(s) == FFM_OK) {
        s->phase = s->is_me ? FFM_ST_EVENT : FFM_ST_STEP_COMPLETE;
        return FMIC_OK;
    }
    changed_parameters(s, changed, sizeof changed);
    snprintf(msg, sizeof msg, "initialization failed at t = %.9g s: ", s->t0);
    fmic_join(msg, sizeof msg, msg, s->msg);
    if (changed[0]) {
        fmic_join(msg, sizeof msg, msg, "\nparameters set: ");
        fmic_join(msg, sizeof msg, msg, changed);
    }
    snprintf(cause, sizeof cause, "%.60s returned fmi%dError: ", function, fmi_version);
    fmic_join(s->error_cause, sizeof s->error_cause, cause, msg);
    s->phase = FFM_ST_ERROR;
    return fmic_say(log, FMIC_ERROR, msg);
}

/* ------------------------------------------------------------------ variables */
const char *ffm_var_name(const ffm_desc *d, const ffm_var *v) {
    switch (v->kind) {
    case FFM_VAR_INPUT: return d->inputs[v->index].name;
    case FFM_VAR_PARAM: return d->params[v->index].name;
    case FFM_VAR_OUTPUT: return d->outputs[v->index].name;
    case FFM_VAR_STATE: return d->state_names[v->index];
    default: return d->deriv_names[v->index];
    }
}

double ffm_value_of(const ffm_inst *s, const ffm_var *v) {
    switch (v->kind) {
    case FFM_VAR_INPUT: return s->u[v->index];
    case FFM_VAR_PARAM: return s->par[v->index];
    case FFM_VAR_OUTPUT: return s->y[v->index];
    case FFM_VAR_STATE: return s->x[v->index];
    default: return s->xdot[v->index];
    }
}

const char *ffm_set_problem(ffm_inst *s, int fmi_version, const char *function, const ffm_var *v, double value,
                            char *why, size_t cap) {
    const ffm_desc *d = s->d;
    const char *name = ffm_var_name(d, v);
    const int early = s->phase & (FFM_ST_INSTANTIATED | FFM_ST_INIT);
    switch (v->kind) {
    case FFM_VAR_OUTPUT:
        snprintf(why, cap, "%s: %s is an output: it cannot be set", function, name);
        return why;
    case FFM_VAR_STATE:
        snprintf(why, cap, "%s: %s is a local variable (a continuous state): it cannot be set (model exchange: "
                 "fmi%dSetContinuousStates)", function, name, fmi_version);
        return why;
    case FFM_VAR_DERIV:
        snprintf(why, cap, "%s: %s is a local variable (a state derivative): it cannot be set", function, name);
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
            snprintf(why, cap, "%s: parameter %s is fixed: it cannot be set after initialization (FMI %d.0 allows "
                     "only inputs and tunable parameters then); %.17g not applied", function, name, fmi_version, value);
            return why;
        }
        if (s->phase == FFM_ST_CONT) {
            snprintf(why, cap, "%s: parameter %s cannot be set in Continuous-Time Mode (FMI %d.0 allows only "
                     "continuous inputs there; set it in Event Mode)", function, name, fmi_version);
            return why;
        }
        return NULL;
    }
    }
}

int ffm_apply(const fmic_logger *log, ffm_inst *s, const char *function, const ffm_var *v, double x) {
    if (v->kind == FFM_VAR_INPUT)
        s->u[v->index] = x;
    else if (s->phase & (FFM_ST_INSTANTIATED | FFM_ST_INIT))
        s->par[v->index] = x;
    else if (ffm_set_tunable(s, v->index, x) != FFM_OK)
        return fmic_sayf(log, FMIC_ERROR, "%s: %s", function, s->msg);
    return FMIC_OK;
}

void ffm_values_changed(ffm_inst *s) {
    s->preview_ok = 0;
    if (s->is_me) ffm_invalidate(s);            /* co-simulation outputs refer to the last step's inputs */
}

int ffm_prepare_get(const fmic_logger *log, ffm_inst *s, const uint32_t vr[], size_t nvr) {
    int need_y = 0, need_full = 0, need_xdot = 0;
    for (size_t i = 0; i < nvr; i++) {
        const ffm_var *v;
        if (vr[i] >= (uint32_t)s->d->n_vars) continue;
        v = s->d->vars + vr[i];
        if (v->kind == FFM_VAR_OUTPUT) {
            need_y = 1;
            if (s->d->outputs[v->index].dynamic) need_full = 1;
        }
        if (v->kind == FFM_VAR_DERIV) need_xdot = 1;
    }
    if (s->phase == FFM_ST_INIT) ffm_preview(s);       /* the values of the current parameters */
    if (need_y && ffm_outputs(s, need_full) != FFM_OK) return fmic_say(log, FMIC_ERROR, s->msg);
    if (need_xdot && ffm_derivatives(s) != FFM_OK) {
        for (int i = 0; i < s->d->size; i++) s->xdot[i] = NAN;
        return fmic_say(log, FMIC_DISCARD, s->msg);
    }
    return FMIC_OK;
}

/* ------------------------------------------------------------------ FMU states */
static size_t state_size(const void *inst) { return ffm_snapshot_size((const ffm_inst *)inst); }

/* a state this FMU handed out has our header: the only kind it reads or frees */
static const char *state_problem(void *inst, const void *buf, size_t size) {
    return ffm_snapshot_problem((ffm_inst *)inst, buf, size, 1);
}

static void state_save(const void *inst, void *buf) { ffm_snapshot((const ffm_inst *)inst, buf); }

static const char *state_restore(void *inst, const void *buf, const char *cause) {
    ffm_inst *s = (ffm_inst *)inst;
    if (ffm_restore(s, buf) == FFM_OK) return NULL;
    fmic_join(s->error_cause, sizeof s->error_cause, cause, s->msg);
    s->phase = FFM_ST_ERROR;
    return s->msg;
}

const fmic_state_ops ffm_state_ops = {state_size, state_problem, state_save, state_restore};

/* ------------------------------------------------------------------ model exchange */
int ffm_set_time(const fmic_logger *log, ffm_inst *s, const char *function, double time) {
    if (!isfinite(time)) return fmic_sayf(log, FMIC_ERROR, "%s refused: time = %g s is not finite", function, time);
    if (time != s->t) {
        s->t = time;
        ffm_invalidate(s);
    }
    return FMIC_OK;
}

/* the refusal of an array of n elements where want are, or of a NULL one; FMIC_OK */
static int array_problem(const fmic_logger *log, const char *function, const char *what, const void *p, size_t n,
                         size_t want) {
    if (n != want)
        return fmic_sayf(log, FMIC_ERROR, "%s refused: %s has %zu elements, this FMU has %zu", function, what, n, want);
    if (!p) return fmic_sayf(log, FMIC_ERROR, "%s refused: %s is a NULL pointer", function, what);
    return FMIC_OK;
}

int ffm_set_states(const fmic_logger *log, ffm_inst *s, const char *function, const char *what, const double x[],
                   size_t n) {
    if (array_problem(log, function, what, x, n, (size_t)s->d->size) != FMIC_OK) return FMIC_ERROR;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return fmic_sayf(log, FMIC_DISCARD, "%s: %s = %g is not finite at t = %.9g s; not set (try a smaller "
                             "step)", function, s->d->state_names[i], x[i], s->t);
    memcpy(s->x, x, sizeof(double) * n);
    ffm_invalidate(s);
    return FMIC_OK;
}

int ffm_get_derivatives(const fmic_logger *log, ffm_inst *s, const char *function, const char *what, double xdot[],
                        size_t n) {
    if (array_problem(log, function, what, xdot, n, (size_t)s->d->size) != FMIC_OK) return FMIC_ERROR;
    if (s->phase == FFM_ST_INIT) ffm_preview(s);
    if (ffm_derivatives(s) != FFM_OK) {
        for (size_t i = 0; i < n; i++) xdot[i] = NAN;
        return fmic_say(log, FMIC_DISCARD, s->msg);
    }
    memcpy(xdot, s->xdot, sizeof(double) * n);
    return FMIC_OK;
}

int ffm_get_indicators(const fmic_logger *log, ffm_inst *s, const char *function, const char *what, double z[],
                       size_t n) {
    if (array_problem(log, function, what, z, n, 1) != FMIC_OK) return FMIC_ERROR;
    if (s->phase == FFM_ST_INIT) ffm_preview(s);
    z[0] = ffm_event_indicator(s);
    return FMIC_OK;
}

int ffm_get_states(const fmic_logger *log, ffm_inst *s, const char *function, const char *what, double x[], size_t n) {
    if (array_problem(log, function, what, x, n, (size_t)s->d->size) != FMIC_OK) return FMIC_ERROR;
    if (s->phase == FFM_ST_INIT) ffm_preview(s);
    memcpy(x, s->x, sizeof(double) * n);
    return FMIC_OK;
}

int ffm_get_nominals(const fmic_logger *log, ffm_inst *s, const char *function, const char *what, double x[],
                     size_t n) {
    if (array_problem(log, function, what, x, n, (size_t)s->d->size) != FMIC_OK) return FMIC_ERROR;
    memcpy(x, s->d->nominal, sizeof(double) * n);
    return FMIC_OK;
}
