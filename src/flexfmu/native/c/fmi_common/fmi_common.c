/* The version-independent pieces of flexfmu's FMI wrappers (fmi_common.h). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi_common.h"

/* ------------------------------------------------------------------ logging */
static unsigned category_bit(const fmic_logger *log, const char *category) {
    for (int i = 0; i < log->n_categories; i++)
        if (strcmp(category, log->categories[i]) == 0) return 1u << i;
    return 0;
}

static unsigned all_categories(const fmic_logger *log) { return (1u << log->n_categories) - 1u; }

void fmic_logger_init(fmic_logger *log, fmic_emit_fn emit, const void *host, const char *const *categories,
                      int n_categories, int on) {
    log->emit = emit;
    log->host = host;
    log->categories = categories;
    log->n_categories = n_categories;
    log->on = on;
    log->enabled = all_categories(log);
}

void fmic_log(void *ctx, int status, int force, const char *category, const char *message) {
    const fmic_logger *log = (const fmic_logger *)ctx;
    const unsigned all = 1u << (log->n_categories - 1);        /* logAll */
    if (!log->emit) return;
    if (force || status >= FMIC_DISCARD || (log->on && (log->enabled & (category_bit(log, category) | all))))
        log->emit(log->host, status, category, message);
}

int fmic_say(const fmic_logger *log, int status, const char *message) {
    const char *category = status >= FMIC_FATAL ? "logStatusFatal" : status >= FMIC_ERROR ? "logStatusError"
                           : status >= FMIC_DISCARD ? "logStatusDiscard" : "logStatusWarning";
    fmic_log((void *)log, status, 0, category, message);
    return status;
}

int fmic_sayf(const fmic_logger *log, int status, const char *fmt, ...) {
    char buf[FMIC_MESSAGE_SIZE + 256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    return fmic_say(log, status, buf);
}

int fmic_set_debug_logging(fmic_logger *log, const char *function, int on, size_t n, const char *const categories[]) {
    unsigned mask = 0;
    if (n > 0 && !categories) return fmic_sayf(log, FMIC_ERROR, "%s refused: categories is a NULL pointer", function);
    for (size_t i = 0; i < n; i++) {
        const unsigned bit = categories[i] ? category_bit(log, categories[i]) : 0;
        if (!bit) {
            char known[512] = "";
            for (int k = 0; k < log->n_categories; k++)
                snprintf(known + strlen(known), sizeof known - strlen(known), "%s%s", k ? ", " : "",
                         log->categories[k]);
            return fmic_sayf(log, FMIC_ERROR, "%s refused: unknown log category '%s' (this FMU's: %s); nothing "
                             "changed", function, categories[i] ? categories[i] : "(NULL)", known);
        }
        mask |= bit;
    }
    log->on = on;
    log->enabled = n ? mask : all_categories(log);
    return FMIC_OK;
}

/* ------------------------------------------------------------------ states */
const char *fmic_state_name(int fmi_version, int state) {
    switch (state) {
    case FMIC_ST_INSTANTIATED: return "Instantiated";
    case FMIC_ST_INIT: return "Initialization Mode";
    case FMIC_ST_STEP: return fmi_version == 3 ? "Step Mode" : "Step Complete";
    case FMIC_ST_STEP_FAILED: return fmi_version == 3 ? "Step Mode (terminateSimulation requested)" : "Step Failed";
    case FMIC_ST_EVENT: return "Event Mode";
    case FMIC_ST_CONT: return "Continuous-Time Mode";
    case FMIC_ST_TERMINATED: return "Terminated";
    case FMIC_ST_ERROR: return "Error";
    default: return "unknown";
    }
}

int fmic_wrong_state(const fmic_logger *log, const char *function, int fmi_version, const char *interface,
                     const char *whose, int phase, const char *error_cause, int mask) {
    char allowed[512] = "";
    const int why = phase == FMIC_ST_ERROR && error_cause[0];      /* the Error state says why */
    for (int bit = FMIC_ST_INSTANTIATED; bit <= FMIC_ST_ERROR; bit <<= 1)
        if (mask & bit)
            snprintf(allowed + strlen(allowed), sizeof allowed - strlen(allowed), "%s%s", allowed[0] ? ", " : "",
                     fmic_state_name(fmi_version, bit));
    if (!allowed[0]) snprintf(allowed, sizeof allowed, "no state of this %s", whose);
    return fmic_sayf(log, FMIC_ERROR, "%s refused: not allowed in state %s%s%s%s (FMI %d.0 %s allows it in: %s)",
                     function, fmic_state_name(fmi_version, phase), why ? " (" : "", why ? error_cause : "",
                     why ? ")" : "", fmi_version, interface, allowed);
}

/* ------------------------------------------------------------------ messages */
void fmic_add(char *buf, size_t cap, const char *text) {
    size_t len = strlen(buf);
    snprintf(buf + len, cap - len, "%s%s", len ? "; " : "", text);
}

const char *fmic_article(const char *word) { return strchr("aeiouAEIOU", word[0]) ? "an" : "a"; }

void fmic_join(char *dst, size_t cap, const char *a, const char *b) {
    size_t la = strlen(a), lb = strlen(b);
    if (cap == 0) return;
    if (la >= cap) la = cap - 1;
    memmove(dst, a, la);
    if (lb > cap - 1 - la) lb = cap - 1 - la;
    memmove(dst + la, b, lb);
    dst[la + lb] = '\0';
}

int fmic_not_provided(const fmic_logger *log, const char *function, size_t n, const char *why) {
    if (n == 0) return FMIC_OK;
    return fmic_sayf(log, FMIC_ERROR, "%s refused: %s", function, why);
}

int fmic_token_problem(char *msg, size_t cap, const char *function, const char *what, const char *token,
                       const char *guid, const char *model_identifier) {
    if (token && strcmp(token, guid) == 0) return 0;
    snprintf(msg, cap, "%s refused: %s %s is not this FMU's %s (%s): the host read the modelDescription.xml of "
             "another FMU", function, what, token ? token : "(NULL)", guid, model_identifier);
    return 1;
}

/* ------------------------------------------------------------------ FMU states */
/* the names of the FMU-state functions and of their state argument in each FMI version */
typedef struct state_words {
    const char *get, *set, *free, *size, *serialize, *deserialize, *pointer;
} state_words;

static const state_words *words(int fmi_version) {
    static const state_words w2 = {"fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
                                   "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
                                   "the FMUstate pointer"};
    static const state_words w3 = {"fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState",
                                   "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState", "fmi3DeserializeFMUState",
                                   "the FMUState pointer"};
    return fmi_version == 3 ? &w3 : &w2;
}

static int null_pointer(const fmic_logger *log, const char *function, const char *what) {
    return fmic_sayf(log, FMIC_ERROR, "%s refused: %s is a NULL pointer", function, what);
}

int fmic_get_state(const fmic_logger *log, int fmi_version, const fmic_state_ops *ops, void *inst, void **state) {
    const state_words *w = words(fmi_version);
    void *buf;
    if (!state) return null_pointer(log, w->get, w->pointer);
    buf = (*state && !ops->problem(inst, *state, ops->size(inst))) ? *state : malloc(ops->size(inst));
    if (!buf) return fmic_sayf(log, FMIC_ERROR, "%s failed: out of memory", w->get);
    ops->save(inst, buf);
    *state = buf;
    return FMIC_OK;
}

int fmic_set_state(const fmic_logger *log, int fmi_version, const fmic_state_ops *ops, void *inst,
                   const void *state) {
    const state_words *w = words(fmi_version);
    const char *why = ops->problem(inst, state, ops->size(inst));
    char cause[96];
    if (why) return fmic_sayf(log, FMIC_ERROR, "%s refused: %s; the instance is unchanged", w->set, why);
    snprintf(cause, sizeof cause, "%s returned fmi%dError: ", w->set, fmi_version);
    why = ops->restore(inst, state, cause);
    return why ? fmic_sayf(log, FMIC_ERROR, "%s failed: %s", w->set, why) : FMIC_OK;
}

int fmic_free_state(const fmic_logger *log, int fmi_version, const fmic_state_ops *ops, void *inst, void **state) {
    const state_words *w = words(fmi_version);
    const char *why;
    if (!state || !*state) return FMIC_OK;
    why = ops->problem(inst, *state, ops->size(inst));
    if (why) return fmic_sayf(log, FMIC_ERROR, "%s refused: %s; not freed", w->free, why);
    free(*state);
    *state = NULL;
    return FMIC_OK;
}

int fmic_state_size(const fmic_logger *log, int fmi_version, const fmic_state_ops *ops, void *inst,
                    const void *state, size_t *size) {
    const state_words *w = words(fmi_version);
    const char *why;
    if (!size) return null_pointer(log, w->size, "size");
    why = ops->problem(inst, state, ops->size(inst));
    if (why) return fmic_sayf(log, FMIC_ERROR, "%s refused: %s", w->size, why);
    *size = ops->size(inst);
    return FMIC_OK;
}

int fmic_serialize_state(const fmic_logger *log, int fmi_version, const fmic_state_ops *ops, void *inst,
                         const void *state, void *bytes, size_t size) {
    const state_words *w = words(fmi_version);
    const char *why;
    if (!bytes) return null_pointer(log, w->serialize, "the buffer");
    why = ops->problem(inst, state, ops->size(inst));
    if (why) return fmic_sayf(log, FMIC_ERROR, "%s refused: %s", w->serialize, why);
    if (size < ops->size(inst))
        return fmic_sayf(log, FMIC_ERROR, "%s refused: the buffer has %zu bytes, the state %zu (%s)", w->serialize,
                         size, ops->size(inst), w->size);
    memcpy(bytes, state, ops->size(inst));
    return FMIC_OK;
}

int fmic_deserialize_state(const fmic_logger *log, int fmi_version, const fmic_state_ops *ops, void *inst,
                           const void *bytes, size_t size, void **state) {
    const state_words *w = words(fmi_version);
    const char *why;
    void *buf;
    if (!state) return null_pointer(log, w->deserialize, w->pointer);
    if (!bytes) return null_pointer(log, w->deserialize, "the serialized state");
    why = ops->problem(inst, bytes, size);
    if (why) return fmic_sayf(log, FMIC_ERROR, "%s refused: %s", w->deserialize, why);
    buf = malloc(size);
    if (!buf) return fmic_sayf(log, FMIC_ERROR, "%s failed: out of memory", w->deserialize);
    memcpy(buf, bytes, size);
    *state = buf;
    return FMIC_OK;
}
