/* fmi_common: what every FMI wrapper of flexfmu does the same way, whatever the FMI version and
 * the model (fmi2/fmi2_api.c and fmi3/fmi3_api.c over the spacecraft instance ffm_instance.c,
 * simple_fmu/sfm_fmi2.c and sfm_fmi3.c over the orbit and controller models):
 *
 * - logging through the host: errors and discards always reach it, other messages when
 *   loggingOn and their category is enabled (fmiXSetDebugLogging; no categories = all);
 * - the names of the FMI states and the "<call> refused: not allowed in state <state> (FMI X.0
 *   <interface> allows it in: ...)" message;
 * - the "; " list of problems, bounded string joins, the instantiation-token check;
 * - the six FMU-state functions over an instance's snapshots (fmic_state_ops).
 *
 * C99, libc only, no FMI types: the statuses are numerically FMI's (0 OK .. 4 Fatal, the same in
 * FMI 2.0 and 3.0), so a wrapper casts the int returned to its fmi2Status / fmi3Status.  The
 * FMI version (2 or 3) selects the words: state and function names. */
#ifndef FMI_COMMON_H
#define FMI_COMMON_H

#include <stddef.h>

#define FMIC_MESSAGE_SIZE 2048

enum { FMIC_OK = 0, FMIC_WARNING = 1, FMIC_DISCARD = 2, FMIC_ERROR = 3, FMIC_FATAL = 4 };

/* the states of an instance, one bit each (a call's allowed states are a mask); the spacecraft
 * FMUs' FFM_ST_* and the small FMUs' SFM_ST_* have these values */
enum {
    FMIC_ST_INSTANTIATED = 1 << 0,
    FMIC_ST_INIT = 1 << 1,
    FMIC_ST_STEP = 1 << 2,          /* FMI 2.0 Step Complete, FMI 3.0 Step Mode */
    FMIC_ST_STEP_FAILED = 1 << 3,   /* FMI 2.0 Step Failed; FMI 3.0 Step Mode after terminateSimulation */
    FMIC_ST_EVENT = 1 << 4,
    FMIC_ST_CONT = 1 << 5,
    FMIC_ST_TERMINATED = 1 << 6,
    FMIC_ST_ERROR = 1 << 7
};

#if defined(__GNUC__)
#define FMIC_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define FMIC_PRINTF(f, a)
#endif

/* ------------------------------------------------------------------ logging */
/* hand one message to the host's logger (the wrapper's: FMI 2.0 and 3.0 loggers differ) */
typedef void (*fmic_emit_fn)(const void *host, int status, const char *category, const char *message);

typedef struct fmic_logger {
    fmic_emit_fn emit;
    const void *host;                   /* the wrapper's instance, passed to emit */
    const char *const *categories;      /* this FMU's log categories, "logAll" last */
    int n_categories;
    int on;                             /* loggingOn */
    unsigned enabled;                   /* bit i: categories[i] is enabled */
} fmic_logger;

void fmic_logger_init(fmic_logger *log, fmic_emit_fn emit, const void *host, const char *const *categories,
                      int n_categories, int on);
/* log a message (ctx: the fmic_logger; force: whatever the settings); an ffm_log_fn */
void fmic_log(void *ctx, int status, int force, const char *category, const char *message);
/* log message in the category of status (logStatusError, ...); returns status */
int fmic_say(const fmic_logger *log, int status, const char *message);
int fmic_sayf(const fmic_logger *log, int status, const char *fmt, ...) FMIC_PRINTF(3, 4);
/* fmiXSetDebugLogging: loggingOn and the categories (n = 0: all); an unknown one changes nothing */
int fmic_set_debug_logging(fmic_logger *log, const char *function, int on, size_t n, const char *const categories[]);

/* ------------------------------------------------------------------ states */
/* the FMI fmi_version name of state (one FMIC_ST_* bit) */
const char *fmic_state_name(int fmi_version, int state);
/* log and return the refusal of function in state phase (mask: the states that allow it; the
 * Error state says why when error_cause is not empty); whose: "FMU" or "instance" */
int fmic_wrong_state(const fmic_logger *log, const char *function, int fmi_version, const char *interface,
                     const char *whose, int phase, const char *error_cause, int mask);

/* ------------------------------------------------------------------ messages */
/* append text to the "; " separated list in buf */
void fmic_add(char *buf, size_t cap, const char *text);
/* "an" or "a", the article of word */
const char *fmic_article(const char *word);
/* dst = a + b, cut to cap bytes (dst may be a: messages may be long; a cut one is still useful) */
void fmic_join(char *dst, size_t cap, const char *a, const char *b);
/* an empty call of a function this FMU does not provide is fmiXOK, any other refused with why */
int fmic_not_provided(const fmic_logger *log, const char *function, size_t n, const char *why);
/* 0 when token is this FMU's guid, else 1 with the refusal of function in msg (what: "GUID" or
 * "instantiationToken") */
int fmic_token_problem(char *msg, size_t cap, const char *function, const char *what, const char *token,
                       const char *guid, const char *model_identifier);

/* ------------------------------------------------------------------ FMU states */
/* an instance's snapshots: an FMU state is size(inst) bytes that problem() accepts */
typedef struct fmic_state_ops {
    size_t (*size)(const void *inst);
    /* why buf (size bytes) is not a state of inst, or NULL */
    const char *(*problem)(void *inst, const void *buf, size_t size);
    void (*save)(const void *inst, void *buf);
    /* restore a state problem() accepted: NULL, or why it failed (the instance is then in Error,
     * its cause: cause, "fmiXSetFMUstate returned fmiXError: ", and why) */
    const char *(*restore)(void *inst, const void *buf, const char *cause);
} fmic_state_ops;

/* fmiXGetFMUstate .. fmiXDeSerializeFMUstate of fmi_version over ops (an earlier state of this
 * instance is overwritten in place; another is not touched) */
int fmic_get_state(const fmic_logger *log, int fmi_version, const fmic_state_ops *ops, void *inst, void **state);
int fmic_set_state(const fmic_logger *log, int fmi_version, const fmic_state_ops *ops, void *inst,
                   const void *state);
int fmic_free_state(const fmic_logger *log, int fmi_version, const fmic_state_ops *ops, void *inst, void **state);
int fmic_state_size(const fmic_logger *log, int fmi_version, const fmic_state_ops *ops, void *inst,
                    const void *state, size_t *size);
int fmic_serialize_state(const fmic_logger *log, int fmi_version, const fmic_state_ops *ops, void *inst,
                         const void *state, void *bytes, size_t size);
int fmic_deserialize_state(const fmic_logger *log, int fmi_version, const fmic_state_ops *ops, void *inst,
                           const void *bytes, size_t size, void **state);

#endif
