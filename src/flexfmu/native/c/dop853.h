/*
 * dop853.h - adaptive explicit Runge-Kutta integrator of order 8(5,3) with dense output.
 *
 * What: the Dormand-Prince 8(5,3) method "DOP853" with step-size control and the
 * 7th-order continuous extension (3 extra stages), written in C99 against libc + libm
 * only, for the compiled core of flexfmu (native FMUs, `flexfmu simulate`).
 *
 * Reference:
 *   E. Hairer, S. P. Norsett, G. Wanner, "Solving Ordinary Differential Equations I:
 *   Nonstiff Problems", 2nd ed., Springer 1993, section II.10 (DOP853), with the
 *   step-size control of II.4.
 *   The algorithm reproduces scipy.integrate.solve_ivp(method="DOP853")
 *   (scipy/integrate/_ivp/rk.py, common.py: select_initial_step; checked against
 *   scipy 1.17.1): same tableau, same combined 5th/3rd-order error norm, same step
 *   controller (SAFETY 0.9, MIN_FACTOR 0.2, MAX_FACTOR 10, exponent -1/8, no increase
 *   right after a rejection), same initial step, same minimum step (10 ulp of t), same
 *   dense-output interpolant. With scipy's dot products summed in the order used here,
 *   the steps and states are equal bit for bit; with scipy's own (BLAS) sums, the step
 *   count is the same, the states agree to ~1e-14 and the step times to ~eps / rtol (the
 *   error estimate is a difference of nearly equal stage sums).
 *
 * Tableau source: the coefficients are those of Hairer's dop853.f / dop853.c
 *   (http://www.unige.ch/~hairer/software.html), after J. R. Dormand, P. J. Prince,
 *   "High order embedded Runge-Kutta formulae", J. Comput. Appl. Math. 7 (1981) 67-75,
 *   copied digit for digit from scipy/integrate/_ivp/dop853_coefficients.py.
 *
 * Use:
 *   fc_dop853 s;
 *   fc_dop853_init(&s, n, rhs, ctx, rtol, atol, n_atol, t0, x0);
 *   fc_dop853_advance(&s, t_end, &samples);   // repeat; the step size carries over
 *   fc_dop853_free(&s);
 * Time is in the unit of the right-hand side (seconds in flexfmu). Every function that
 * can fail returns an fc_dop853_status; the detail (time, step, index) is in
 * fc_dop853_message(&s). A failure of the solver is a status, never an abort.
 * advance() does not allocate; there is no global state. Build with -ffp-contract=off
 * (GCC's default under -std=c99) and without -ffast-math: contracting a*b+c into an FMA
 * changes the round-off and hence the bitwise agreement with scipy.
 */
#ifndef FC_DOP853_H
#define FC_DOP853_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Right-hand side xdot = f(t, x). Nonzero return: failure, integration aborts with
 * FC_DOP853_ERR_RHS (the value returned is kept in fc_dop853.user_code). */
typedef int (*fc_dop853_rhs_fn)(void *ctx, double t, const double *x, double *xdot);
/* Scalar event function *g = g(t, x); nonzero return aborts with FC_DOP853_ERR_EVENT_FN. */
typedef int (*fc_dop853_event_fn)(void *ctx, double t, const double *x, double *g);
/* Sample at a requested time (index into the sample array); nonzero return stops the
 * integration with FC_DOP853_STOPPED at the end of the current step. */
typedef int (*fc_dop853_sample_fn)(void *ctx, size_t index, double t, const double *x);
/* Called after each accepted step; nonzero return stops with FC_DOP853_STOPPED. */
typedef int (*fc_dop853_step_fn)(void *ctx, double t, const double *x);

typedef enum {
    FC_DOP853_OK = 0,                  /* reached t_end exactly */
    FC_DOP853_EVENT = 1,               /* terminal event located; t is the event time */
    FC_DOP853_STOPPED = 2,             /* a sample or step callback asked to stop */
    FC_DOP853_ERR_RHS = -1,            /* the right-hand side returned an error */
    FC_DOP853_ERR_EVENT_FN = -2,       /* the event function returned an error */
    FC_DOP853_ERR_STEP_TOO_SMALL = -3, /* step below 10 ulp of t (or below h_min) */
    FC_DOP853_ERR_MAX_STEPS = -4,      /* max_steps step attempts in one advance() */
    FC_DOP853_ERR_BAD_INPUT = -5,      /* invalid argument (message says which) */
    FC_DOP853_ERR_NO_MEMORY = -6       /* allocation failed in init */
} fc_dop853_status;

/* Number of stages of the step (12, FSAL slot 13) and with the dense output (16). */
#define FC_DOP853_N_STAGES 12
#define FC_DOP853_N_STAGES_EXTENDED 16
#define FC_DOP853_MESSAGE_SIZE 256

/* State of one integration. Fields marked "config" may be changed between advance()
 * calls; the others are owned by the integrator (read them, do not write them). */
typedef struct fc_dop853 {
    size_t n;                    /* number of states */
    fc_dop853_rhs_fn rhs;        /* config: right-hand side */
    void *rhs_ctx;               /* config */
    double rtol;                 /* config: relative tolerance, >= 100 eps */
    double *atol;                /* config: absolute tolerance per component [n], >= 0 */
    double h_max;                /* config: largest step magnitude (default +inf) */
    double h_min;                /* config: smallest step magnitude (default 0; 10 ulp of t always applies) */
    long max_steps;              /* config: step attempts per advance() (0: no limit) */
    double fixed_h;              /* config: > 0 selects fixed steps of this size, no error control
                                    (the last one ends at t_end; a remainder < 1e-6 fixed_h is absorbed) */
    int keep_unclipped_h;        /* config: after a step clipped at t_end, carry over the larger
                                    of scipy's proposal and the step proposed before clipping */
    fc_dop853_event_fn event;    /* config: terminal event (NULL: none) */
    void *event_ctx;             /* config */
    int event_direction;         /* config: +1 rising, -1 falling, 0 either */
    fc_dop853_step_fn on_step;   /* config: accepted-step observer (NULL: none) */
    void *step_ctx;              /* config */

    double t;                    /* current time */
    double *x;                   /* current state [n] (the pointer changes at each step) */
    double h;                    /* magnitude of the next step (0: select it as scipy does) */
    double h_unclipped;          /* proposal in force before the last clipping (0: none) */
    double event_t;              /* time of the last located event */
    long nfev;                   /* right-hand side evaluations (with initial step and dense stages) */
    long steps;                  /* accepted steps */
    long rejected;               /* rejected steps */
    int status;                  /* status of the last call */
    int user_code;               /* value returned by a failing callback */

    /* internal: last accepted step, for the dense output */
    double t_old, h_step;        /* start and signed size of the last accepted step */
    int have_step;               /* a step is available for dense output */
    int have_dense;              /* extra stages and interpolant computed for it */
    int have_f;                  /* f(t, x) is in fcur */
    int have_g;                  /* g(t, x) is in g_cur */
    double g_cur;
    double *x_old, *x_new, *xs;  /* [n] each */
    double *fcur;                /* f(t, x): one of the stage rows */
    double *k[FC_DOP853_N_STAGES_EXTENDED]; /* stage rows [n] each */
    double *F;                   /* interpolant coefficients [7 n] */
    double *block;               /* the single allocation */
    char message[FC_DOP853_MESSAGE_SIZE];
} fc_dop853;

/* Requested output times, consumed in order by advance(). times must be monotone in the
 * direction of integration and not behind s->t. A sample at exactly a step end is the
 * state of that step; others are the dense output. x_out (count * n, row-major) and fn
 * are both optional. next is advanced past every sample produced; samples beyond t_end
 * (or beyond an event) stay for the next call. */
typedef struct fc_dop853_samples {
    const double *times;
    size_t count;
    size_t next;
    double *x_out;
    fc_dop853_sample_fn fn;
    void *ctx;
} fc_dop853_samples;

/* Allocate the work arrays (once: 28 n doubles) and set the initial state; f(t0, x0) is
 * evaluated by the first advance(). atol has n_atol = 1 (same for every component) or n
 * entries. s is overwritten (free it first if it holds memory). Returns FC_DOP853_OK,
 * FC_DOP853_ERR_BAD_INPUT or FC_DOP853_ERR_NO_MEMORY; after a failure s holds no memory
 * (free is still safe). */
int fc_dop853_init(fc_dop853 *s, size_t n, fc_dop853_rhs_fn rhs, void *rhs_ctx,
                   double rtol, const double *atol, size_t n_atol,
                   double t0, const double *x0);
void fc_dop853_free(fc_dop853 *s);

/* Integrate from s->t to exactly t_end (the last step is clipped, as scipy clips at
 * t_bound), producing the samples in between (samples may be NULL). Forward or backward.
 * Continues with s->h; if s->h == 0 the initial step is selected as in scipy.
 * On failure (t, x) is the state of the last accepted step.
 * With an event function, g is evaluated at every step end; a sign change in the event
 * direction is located on the dense output (Brent, 4 eps) and the state is moved there
 * (FC_DOP853_EVENT, s->event_t): the reported time is the end of the final bracket on the
 * far side of the crossing, so resuming does not fire at the same crossing again. */
int fc_dop853_advance(fc_dop853 *s, double t_end, fc_dop853_samples *samples);

/* Evaluate the dense output of the last accepted step at t (within that step) into
 * out[n]. Computes the 3 extra stages on first use after a step. */
int fc_dop853_dense(fc_dop853 *s, double t, double *out);

/* New state after a discontinuity (velocity jump at a breakpoint): f and g are
 * recomputed, the dense output is dropped; keep_h = 0 selects a new initial step. */
int fc_dop853_reset(fc_dop853 *s, double t, const double *x, int keep_h);
/* Set the magnitude of the next step (0: select as scipy does). */
int fc_dop853_set_step(fc_dop853 *s, double h);

/* Snapshot of the continuation state (t, h, h_unclipped, x, f) for FMU get/set state:
 * restoring it and advancing reproduces the original continuation bitwise. The counters
 * are statistics and are not part of it; the dense output of the last step is dropped. */
size_t fc_dop853_snapshot_size(size_t n);  /* in doubles: 5 + 2 n */
void fc_dop853_snapshot(const fc_dop853 *s, double *buf);
int fc_dop853_restore(fc_dop853 *s, const double *buf);

/* Static description of a status, and the detail of the last failure of s. */
const char *fc_dop853_status_string(int status);
const char *fc_dop853_message(const fc_dop853 *s);

/* For bindings that do not mirror the struct (ctypes). */
size_t fc_dop853_sizeof(void);
double fc_dop853_get_t(const fc_dop853 *s);
void fc_dop853_get_x(const fc_dop853 *s, double *out);
double fc_dop853_get_h(const fc_dop853 *s);
double fc_dop853_get_event_t(const fc_dop853 *s);
void fc_dop853_get_counters(const fc_dop853 *s, long out[3]); /* nfev, steps, rejected */
/* The setters validate and return FC_DOP853_OK or FC_DOP853_ERR_BAD_INPUT (with a message). */
int fc_dop853_set_limits(fc_dop853 *s, double h_max, double h_min, long max_steps);
int fc_dop853_set_fixed_step(fc_dop853 *s, double fixed_h);
void fc_dop853_set_keep_unclipped_h(fc_dop853 *s, int on);
int fc_dop853_set_event(fc_dop853 *s, fc_dop853_event_fn g, void *ctx, int direction);
void fc_dop853_set_on_step(fc_dop853 *s, fc_dop853_step_fn fn, void *ctx);

#ifdef __cplusplus
}
#endif

#endif /* FC_DOP853_H */
