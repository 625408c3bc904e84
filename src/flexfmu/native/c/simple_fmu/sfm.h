/* sfm: small native FMI 2.0 co-simulation FMUs (the orbit and controller FMUs of flexfmu).
 *
 * C99, libc + libm only.  One FMU = this generic FMI 2.0 co-simulation layer (sfm_fmi2.c: the
 * state machine, value access, FMU states, logging) + one model (orbit_fmu/orbit_model.c or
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

#define SFM_DESC_VERSION 1
#define SFM_MESSAGE_SIZE 2048

enum { SFM_REAL = 0, SFM_INTEGER = 1 };
enum { SFM_PARAMETER = 0, SFM_INPUT = 1, SFM_OUTPUT = 2 };
enum { SFM_OK = 0, SFM_WARNING = 1, SFM_DISCARD = 2, SFM_ERROR = 3 };

/* FMI 2.0 co-simulation states, one bit each */
enum {
    SFM_ST_INSTANTIATED = 1 << 0,
    SFM_ST_INIT = 1 << 1,
    SFM_ST_STEP_COMPLETE = 1 << 2,
    SFM_ST_TERMINATED = 1 << 3,
    SFM_ST_ERROR = 1 << 4
};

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

typedef void (*sfm_log_fn)(void *ctx, int status, const char *category, const char *message);

typedef struct sfm_inst {
    const sfm_desc *d;
    int phase;
    double t0, t;
    double *v;              /* n_vars values */
    double *aux;            /* n_aux model doubles */
    int32_t idx[64];        /* the model's variable indices (sfm_setup) */
    int failed;             /* the model failed (a message was logged): the next doStep is refused */
    int noted;              /* the desc's note was logged */
    sfm_log_fn log;
    void *log_ctx;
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

#endif
