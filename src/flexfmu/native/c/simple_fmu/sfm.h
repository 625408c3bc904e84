/* sfm: small native FMI 2.0 / 3.0 co-simulation FMUs (the orbit and controller FMUs of flexfmu).
 *
 * C99, libc + libm only.  One FMU = the generic co-simulation core (sfm_common.c: the state
 * checks, value access, FMU states, doStep; over ../fmi_common/fmi_common.c) + the thin layer of
 * one FMI version (sfm_fmi2.c or sfm_fmi3.c: the FMI functions, their types and words) + one model (orbit_fmu/orbit_model.c or
 * controller_fmu/controller_model.c: the functions declared at the end) + the generated
 * sources/sfm_data.c (flexfmu.fmi.native_small) that defines `sfm_model`: the variable table
 * (the same names, value references, causalities and start values as the pythonfmu twin) and
 * the model's constants (the controller's LQR gain, computed at build time).
 *
 * Every variable value is one double of the instance (Integers hold integral values); the
 * model may keep n_aux more doubles of state (the controller's held torque and sample
 * counter).  Both are saved whole by the FMU states.
 */
#ifndef SFM_H
#define SFM_H

#include <stddef.h>
#include <stdint.h>

#include "fmi_common.h"

#define SFM_DESC_VERSION 1
#define SFM_MESSAGE_SIZE 2048

enum { SFM_REAL = 0, SFM_INTEGER = 1 };
enum { SFM_PARAMETER = 0, SFM_INPUT = 1, SFM_OUTPUT = 2 };
enum { SFM_OK = 0, SFM_WARNING = 1, SFM_DISCARD = 2, SFM_ERROR = 3 };

/* the co-simulation states, one bit each (fmi_common.h's; FMI 3.0 calls Step Complete Step Mode) */
enum {
    SFM_ST_INSTANTIATED = FMIC_ST_INSTANTIATED,
    SFM_ST_INIT = FMIC_ST_INIT,
    SFM_ST_STEP_COMPLETE = FMIC_ST_STEP,
    SFM_ST_TERMINATED = FMIC_ST_TERMINATED,
    SFM_ST_ERROR = FMIC_ST_ERROR
};
#define SFM_ST_ALL (SFM_ST_INSTANTIATED | SFM_ST_INIT | SFM_ST_STEP_COMPLETE | SFM_ST_TERMINATED | SFM_ST_ERROR)
#define SFM_ST_GET (SFM_ST_INIT | SFM_ST_STEP_COMPLETE | SFM_ST_TERMINATED | SFM_ST_ERROR)
#define SFM_ST_SET (SFM_ST_INSTANTIATED | SFM_ST_INIT | SFM_ST_STEP_COMPLETE)

typedef struct sfm_var {
    const char *name;
    int32_t type;           /* SFM_REAL, SFM_INTEGER */
    int32_t causality;      /* SFM_PARAMETER, SFM_INPUT, SFM_OUTPUT */
    int32_t tunable;        /* parameters: 1 settable after initialization */
    double start;           /* NAN for outputs (calculated) */
} sfm_var;

typedef struct sfm_desc {
    int32_t version;        /* SFM_DESC_VERSION */
    const char *guid;
    const char *model_identifier;
    uint64_t fingerprint;   /* identifies the FMU's model in FMU states */
    int32_t n_vars;         /* value references 0 .. n_vars - 1 */
    const sfm_var *vars;
    int32_t n_aux;          /* model state doubles */
    const int32_t *idata;   /* model constants (meaning: the model's file) */
    int64_t n_idata;
    const double *data;
    int64_t n_data;
    const char *note;       /* a message logged (warning) when the model first needs it, or "" */
} sfm_desc;

extern const sfm_desc sfm_model;

/* what an FMI version's layer (sfm_fmi2.c, sfm_fmi3.c) tells the core: its words and value types */
typedef struct sfm_layer {
    int fmi_version;                    /* 2 or 3 */
    const char *type_names[2];          /* of SFM_REAL and SFM_INTEGER variables ("Real" / "Float64", ...) */
    int has_time;                       /* value reference n_vars is the independent variable time (FMI 3.0) */
    const char *vr_arg, *values_arg;    /* the names of the value-access arguments, for NULL pointers */
    uint64_t state_magic;               /* the first 8 bytes of an FMU state */
    const char *state_kind;             /* "a native flexfmu FMU" in "the bytes are not a state of ..." */
    const char *state_tag;              /* the magic as text */
    double (*at)(const void *values, int type, size_t i);          /* value i of a host array of type */
    void (*put)(void *values, int type, size_t i, double x);        /* store value i (NaN: not a variable) */
} sfm_layer;

typedef struct sfm_inst {
    const sfm_desc *d;
    const sfm_layer *L;
    char *name;                         /* the instance name */
    int phase;
    double t0, t;
    double *v;              /* n_vars values */
    double *aux;            /* n_aux model doubles */
    int32_t idx[64];        /* the model's variable indices (sfm_setup) */
    int failed;             /* the model failed (a message was logged): the next doStep is refused */
    int noted;              /* the desc's note was logged */
    fmic_logger log;
    char error_cause[SFM_MESSAGE_SIZE];
    char msg[SFM_MESSAGE_SIZE];
} sfm_inst;

/* ---- the model (one per FMU) ---- */
/* After the start values: find the variables the model uses (SFM_ERROR + msg: a broken FMU). */
int sfm_setup(sfm_inst *s);
/* fmi2ExitInitializationMode: check the parameters, evaluate the outputs at t0 (SFM_ERROR + msg). */
int sfm_initialize(sfm_inst *s);
/* The outputs before initialization ends, from the current parameters (NaN when invalid). */
void sfm_preview(sfm_inst *s);
/* Before a get of the outputs and at the start of a doStep (the controller's feed-through and
 * samples): SFM_OK, or SFM_ERROR with msg (s->failed is then set by the caller). */
int sfm_update(sfm_inst *s);
/* One communication step from s->t of dt > 0 (checked by the caller); the outputs at t + dt. */
int sfm_step(sfm_inst *s, double dt);

/* log through the host (printf-style) */
void sfm_logf(const sfm_inst *s, int status, const char *category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
/* s->msg = the formatted message; returns status */
int sfm_fail(sfm_inst *s, int status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* the value reference of the variable called name, or -1 */
int sfm_find(const sfm_desc *d, const char *name);

/* ---- the core (sfm_common.c), for the FMI layers; the int statuses are FMI's ---- */
/* set up s (calloc'ed, log initialized) as an instance name of sfm_model: SFM_OK, or SFM_ERROR
 * with why in err; sfm_release frees what it allocated */
int sfm_init(sfm_inst *s, const sfm_layer *L, const char *name, char *err, size_t cap);
void sfm_release(sfm_inst *s);
/* the refusal of function in the current state (mask: the states that allow it) */
int sfm_wrong_state(const sfm_inst *s, const char *function, int mask);
/* back to Instantiated with the start values */
void sfm_reset(sfm_inst *s);
/* the experiment's start time (fmi2SetupExperiment, fmi3EnterInitializationMode) */
int sfm_set_start(sfm_inst *s, const char *function, double start);
int sfm_exit_initialization(sfm_inst *s, const char *function);
/* set / get nvr values of type (SFM_REAL, SFM_INTEGER) through the layer's at / put; a set with
 * one bad entry sets none */
int sfm_set(sfm_inst *s, const char *function, const uint32_t vr[], size_t nvr, const void *values, int type);
int sfm_get(sfm_inst *s, const char *function, const uint32_t vr[], size_t nvr, void *values, int type);
/* a set or get of a type without variables (called type_name): every value reference refused */
int sfm_refuse_all(sfm_inst *s, const char *function, const uint32_t vr[], size_t nvr, const char *type_name,
                   const char *tail);
int sfm_do_step(sfm_inst *s, double t, double dt);
/* the FMU states of the small FMUs (for fmic_get_state ...) */
extern const fmic_state_ops sfm_state_ops;

#endif
