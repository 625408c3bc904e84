/* ffm_instance: one instance of a native flexfmu spacecraft FMU, independent of the FMI
 * version (fmi2_api.c maps the FMI 2.0 calls onto it, ../fmi3/fmi3_api.c the FMI 3.0 ones).
 *
 * The instance owns every piece of mutable state (no globals): the values of the inputs and
 * parameters, its copy of the data block with the parameters applied, the compiled model
 * (flexcore.h), the propagator (propagate.h, co-simulation and the events of model
 * exchange), the continuous state, caches of x_dot and the outputs, and every scratch buffer.
 * Memory is allocated at ffm_new and when a parameter that changes the block or the
 * integrator is applied (ffm_configure); stepping, derivatives, outputs and directional
 * derivatives allocate nothing.
 *
 * Statuses are those of FMI (FFM_OK .. FFM_ERROR, numerically fmi2Status); every failure
 * leaves a message in s->msg that names what and where.
 */
#ifndef FFM_INSTANCE_H
#define FFM_INSTANCE_H

#include <stddef.h>
#include <stdint.h>

#include "flexcore.h"
#include "propagate.h"
#include "ffm.h"

enum { FFM_OK = 0, FFM_WARNING = 1, FFM_DISCARD = 2, FFM_ERROR = 3 };

/* the FMI 2.0 states (one bit each, so that a call's allowed states are a mask) */
enum {
    FFM_ST_INSTANTIATED = 1 << 0,
    FFM_ST_INIT = 1 << 1,
    FFM_ST_STEP_COMPLETE = 1 << 2,
    FFM_ST_STEP_FAILED = 1 << 3,
    FFM_ST_EVENT = 1 << 4,
    FFM_ST_CONT = 1 << 5,
    FFM_ST_TERMINATED = 1 << 6,
    FFM_ST_ERROR = 1 << 7
};

#define FFM_MESSAGE_SIZE 2048

/* a message to the host: status FFM_*, force (1: whatever the host's logging settings),
 * category (logEvents, logStatusError, ...) */
typedef void (*ffm_log_fn)(void *ctx, int status, int force, const char *category, const char *message);

typedef struct ffm_inst {
    const ffm_desc *d;
    int is_me;                  /* 1: model exchange, 0: co-simulation */
    int phase;                  /* FFM_ST_* */
    ffm_log_fn log;
    void *log_ctx;
    char error_cause[FFM_MESSAGE_SIZE];     /* why the instance is in state Error */

    /* values of the variables */
    double *par;                /* n_params (Booleans 0 / 1) */
    double *u;                  /* n_inputs: as set by the host */
    double *u_out;              /* co-simulation: the inputs of the last step (the outputs refer to them) */

    /* fmi2SetupExperiment */
    double t0;
    int tol_defined;
    double tol;

    /* the configuration: block with the parameters applied, model, propagator */
    int32_t *iv;
    double *dv;
    fc_model m;
    fp_prop *prop;
    double *par_cfg;            /* the parameter values the configuration was made with */
    int have_cfg;
    fc_work w;
    int n_bp;
    double *bp_t;
    int32_t *bp_jump;

    /* environment and actuator loads (have_loads: d->n_fl_iv > 0): their record, data with the
     * parameters written in, inputs, and the orbit of their centre of mass */
    int have_loads;
    int orbit_warned;           /* the theta_dot input left the loads' orbit: said once */
    fl_env env;
    double *fl_dv, *fl_u;
    fp_orbit lorbit;

    /* time-table loads: the first break not yet handled (model exchange), their rates on a step's segment */
    int tab_next;
    double *torque_rate, *Q_rate;

    /* the continuous state */
    double t;
    double *x;
    int bp_next;                /* model exchange: the first breakpoint not yet handled */
    int preview_ok;             /* initialization mode: x, y are those of the current parameters */

    /* caches (valid for the current t, x and evaluation inputs) */
    double *xdot;
    int xdot_ok;
    double *y;
    int y_level;                /* 0 none, 1 the state-only outputs, 2 all */

    /* scratch */
    double *xw;                 /* size: the state of a step in progress */
    double *torque, *torque_dist, *torque_ctrl, *Q, *wheel, *lens;
    double *fd_x, *fd_u, *fd_plus, *fd_minus;   /* directional derivatives */
    fp_advance adv;

    long n_steps;
    char msg[FFM_MESSAGE_SIZE];
} ffm_inst;

/* A new instance with the start values (NULL, and the reason in err, on failure). */
ffm_inst *ffm_new(const ffm_desc *d, int is_me, ffm_log_fn log, void *log_ctx, char *err, size_t err_len);
void ffm_free(ffm_inst *s);
/* Back to the start values (fmi2Reset); the phase is the caller's. */
void ffm_reset(ffm_inst *s);

/* Log through the host (printf-style). */
void ffm_logf(const ffm_inst *s, int status, const char *category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* The parameters: validation (FFM_OK or FFM_ERROR, every problem in s->msg) and the
 * configuration they make (block, model, propagator; rebuilt only when a parameter it
 * depends on changed). */
int ffm_check_parameters(ffm_inst *s);
int ffm_configure(ffm_inst *s);
/* Check and apply a tunable parameter after initialization (FFM_ERROR: not applied). */
int ffm_set_tunable(ffm_inst *s, int k, double value);

/* fmi2ExitInitializationMode: parameters, inputs, the start state at t0 (with the velocity
 * jump of a deployment starting at t0).  FFM_ERROR with the reason in s->msg. */
int ffm_initialize(ffm_inst *s);
/* Initialization mode: make x and the outputs those of the current parameters and inputs
 * (NaN when they are invalid).  FFM_OK. */
int ffm_preview(ffm_inst *s);
/* Something the evaluations depend on changed (time, state, inputs, parameters). */
void ffm_invalidate(ffm_inst *s);

/* co-simulation: one communication step from t (the FMU's time) of dt > 0 */
int ffm_do_step(ffm_inst *s, double t, double dt);

/* evaluations at (t, x) with the evaluation inputs (model exchange and initialization: the
 * current ones; co-simulation: those of the last step) */
int ffm_outputs(ffm_inst *s, int full);         /* y; full: also the outputs that need x_dot */
int ffm_derivatives(ffm_inst *s);               /* xdot */
double ffm_event_indicator(const ffm_inst *s);  /* tumble_limit - max(|pitch|, |roll|, |yaw|) [rad] */
/* model exchange, Event Mode: handle the time events due at t (deployment breakpoints: the
 * velocity jump) and the tumble limit. */
int ffm_event_update(ffm_inst *s, int *values_changed, int *terminate, int *next_defined, double *next_time);
/* next deployment breakpoint after t (model exchange), or 0 */
int ffm_next_event(const ffm_inst *s, double *next_time);

/* d unknowns / d knowns . dv by central differences (kinds/indices as ffm_var); FFM_ERROR
 * when the model cannot be evaluated. */
int ffm_directional(ffm_inst *s, const ffm_var *unknown, size_t n_unknown, const ffm_var *known, size_t n_known,
                    const double *dv_known, double *dv_unknown);

/* Libration angles (pitch, roll, yaw) [rad] of the state x. */
void ffm_angles(const double *x, double out[3]);

/* FMU states: a snapshot is one block of bytes (the same in memory and serialized). */
size_t ffm_snapshot_size(const ffm_inst *s);
void ffm_snapshot(const ffm_inst *s, void *buf);
/* Why buf (size bytes) is not a state of this instance's FMU and type, or NULL. */
const char *ffm_snapshot_problem(ffm_inst *s, const void *buf, size_t size, int check_sum);
/* Restore a snapshot checked by ffm_snapshot_problem; FFM_ERROR (message) if it cannot be. */
int ffm_restore(ffm_inst *s, const void *buf);

#endif
