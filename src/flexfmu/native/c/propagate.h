/* propagate: one chunk [t, t_end] of a flexfmu simulation integrated entirely in C.
 *
 * C99, libc + libm only (no Python.h): the same code serves `flexfmu simulate` (through
 * ctypes, flexfmu.propagate) and native FMUs (one call per doStep).
 *
 * One call of fp_advance integrates the equations of flexcore.h (fc_rhs) with the DOP853 of
 * dop853.h from (t, x) to t_end:
 *   - the inputs (torque on B_c, generalized forces Q, wheel motor torques) are held constant
 *     over the call;
 *   - the orbital rate theta_dot and n^2 = mu / R^3 are held (FMU inputs, FP_ORBIT_HELD) or
 *     evaluated at every time from a Keplerian orbit (FP_ORBIT_KEPLER, flexfmu/orbit.py
 *     KeplerOrbit.state_scalar transcribed operation for operation, so equal to round-off);
 *   - steps end exactly on the deployment breakpoints (fc_breakpoints); where a
 *     constant-velocity profile starts or stops, the momentum-conserving velocity jump
 *     (fc_velocity_jump) is applied and the integrator restarts (a new initial step, as
 *     simulate.py restarts scipy's solver).  Two conventions: FP_BREAKPOINTS_EXACT (the default)
 *     takes l(tb) with the one-sided rates for the jump (momenta conserved to round-off), the right
 *     limit of the profiles for the step leaving a breakpoint and the left limit for the step
 *     ending on one (simulate.py's default "exact" does the same); FP_BREAKPOINTS_SIMULATE, the
 *     earlier convention kept to reproduce earlier results, takes the lengths of the jump at
 *     tb -+ 1e-9 max(1, |tb|) and the profile at t in every right-hand side (the momenta are then
 *     conserved to l_dot eps / l, ~1e-10);
 *   - the tumble limit is a terminal event: max(|pitch|, |roll| [, |yaw|]) of the attitude
 *     (dynamics/attitude.py dcm_to_euler) rising through the limit, located on the dense
 *     output (Brent); the call returns FP_TUMBLED at the crossing;
 *   - the outputs of fc_outputs (and, optionally, the states) are sampled at requested times
 *     from the dense output into caller-provided arrays; a sample at a breakpoint is the state
 *     after its jump, its outputs with the profiles' right limit there (both conventions);
 *   - the step size carries over to the next call (FMU doStep continuity); fp_set_step resets it.
 *
 * Conventions: x at t is the state after every event at t (a jump at t is not applied again),
 * the returned state is the state after every event at t_out (a jump at t_end is applied,
 * unless FP_NO_END_JUMP).  A breakpoint within 1e-9 max(1, |tb|) of t or t_end is taken to be
 * at t or t_end (communication times accumulate round-off).  Units: SI, time in s.
 *
 * No allocation after fp_create: every buffer is part of the work struct created there.
 * A propagator is not thread-safe; use one per thread.
 */
#ifndef FC_PROPAGATE_H
#define FC_PROPAGATE_H

#include <stdint.h>

#include "dop853.h"
#include "fl_loads.h"
#include "flexcore.h"

#ifdef __cplusplus
extern "C" {
#endif

/* statuses of a call (fp_advance.status) */
enum {
    FP_OK = 0,          /* reached t_end */
    FP_TUMBLED = 1,     /* the tumble limit was crossed; t_out is the crossing */
    FP_FAILED = -1,     /* the integration failed (message); t_out, x: last accepted step */
    FP_BAD_INPUT = -2   /* invalid argument (message names it); nothing was integrated */
};
enum { FP_ORBIT_HELD = 0, FP_ORBIT_KEPLER = 1 };
enum { FP_AXIS_PITCH = 1, FP_AXIS_ROLL = 2, FP_AXIS_YAW = 4 };
/* breakpoint conventions (fp_set_convention) */
enum {
    FP_BREAKPOINTS_SIMULATE = 0,  /* the earlier convention: the jump's lengths at tb -+ eps, the profile at t in every
                                     right-hand side */
    FP_BREAKPOINTS_EXACT = 1      /* (default) the jump at l(tb) with one-sided l_dot, l_ddot; the integration from a
                                     breakpoint (its first right-hand side) sees the profile's right limit, one ending
                                     on it the left limit */
};
/* call flags */
enum { FP_NO_END_JUMP = 1 };      /* a velocity jump at t_end is left out (the state is the one before it) */

#define FP_MESSAGE_SIZE 512

/* Constants of a KeplerOrbit (flexfmu/orbit.py), as that class caches them. */
typedef struct fp_orbit {
    double M0;          /* mean anomaly at t = 0 [rad] */
    double n;           /* mean motion [rad/s] */
    double e;           /* eccentricity */
    double p;           /* semi-latus rectum [m] */
    double h;           /* specific angular momentum [m^2/s] */
    double mu;          /* gravitational parameter [m^3/s^2] */
    double beta, omb;   /* beta = e / (1 + sqrt(1 - e^2)) and 1 - beta */
    double circular;    /* 1: e == 0, theta_dot and n2 below are used */
    double circ_theta_dot, circ_n2;
} fp_orbit;

/* One call: inputs, then results (the record is passed by one pointer). */
typedef struct fp_advance {
    /* in */
    double t, t_end;            /* [s], t_end >= t */
    double *x;                  /* in: state at t; out: state at t_out */
    const double *torque;       /* 3 [N m] */
    const double *Q;            /* n (NULL: zeros) */
    const double *wheel;        /* n_wheels (NULL: zeros) */
    double theta_dot, n2;       /* held values (FP_ORBIT_HELD) [rad/s], [1/s^2] */
    int32_t orbit;              /* FP_ORBIT_* */
    int32_t flags;              /* FP_NO_END_JUMP */
    const double *sample_t;     /* n_samples times in [t, t_end], non-decreasing */
    int64_t n_samples;
    double *sample_y;           /* n_samples x n_outputs (row-major), or NULL */
    double *sample_x;           /* n_samples x state size, or NULL */
    /* out */
    int32_t status;             /* FP_* */
    int32_t integrator_status;  /* fc_dop853_status of the last integrator call */
    double t_out;               /* time reached [s] */
    int64_t samples_done;       /* samples written (all of them unless tumbled or failed) */
    int64_t nfev;               /* right-hand sides of the integrator (steps, dense output, restarts) */
    int64_t steps, rejected;
    int64_t output_evals;       /* fc_outputs evaluations (one right-hand side each) */
    int64_t rhs_failures;       /* right-hand sides with a singular mass matrix (NaN, step rejected) */
    int64_t jumps;              /* velocity jumps applied */
    double h_next;              /* step size carried to the next call [s] (0: to be selected) */
    char message[FP_MESSAGE_SIZE];
} fp_advance;

typedef struct fp_prop fp_prop;

/* A propagator of model m (which must outlive it) with relative tolerance rtol and absolute
 * tolerances atol (n_atol = 1 or the state size).  NULL on failure, with the reason in err. */
FC_API fp_prop *fp_create(const fc_model *m, double rtol, const double *atol, int64_t n_atol, char *err,
                          int err_len);
FC_API void fp_free(fp_prop *p);

/* Integrate one chunk; returns a->status (FP_*). */
FC_API int fp_advance_call(fp_prop *p, fp_advance *a);

/* The Keplerian orbit of FP_ORBIT_KEPLER calls (FP_BAD_INPUT if its constants are invalid). */
FC_API int fp_set_orbit(fp_prop *p, const fp_orbit *o);
/* (theta [rad], theta_dot [rad/s], R [m], mu / R^3 [1/s^2]) of orbit o at t: KeplerOrbit.state_scalar */
FC_API void fp_orbit_state(const fp_orbit *o, double t, double out[4]);
/* Environment and actuator loads (loads/fl_loads.h, initialized by fl_init; NULL: none) in every right-hand
 * side and output; FP_ORBIT_KEPLER calls set env->theta and R at each time, and its orbit constants (call
 * after fp_set_orbit); FP_ORBIT_HELD calls too when an orbit is set (an FMU: theta_dot and n2 are its inputs,
 * the loads' CM follows the orbit), else env->theta and R stay the caller's.  env stays owned by the caller.  FP_BAD_INPUT if it is not for this model. */
FC_API int fp_set_loads(fp_prop *p, fl_env *env);
/* The breakpoint convention (FP_BREAKPOINTS_*; FP_BREAKPOINTS_EXACT after fp_create). */
FC_API int fp_set_convention(fp_prop *p, int convention);
/* Inputs varying linearly over the next calls (piecewise-linear loads, cut at their corners):
 * the inputs at t are the call's held torque and Q plus torque_rate (3, N m/s) and Q_rate
 * (n, N/s or N m/s) times (t - t0) [s], in the right-hand side and in the outputs.  Both NULL:
 * inputs held again (the default).  Wheel torques stay held.  FP_BAD_INPUT if not finite. */
FC_API int fp_set_input_rates(fp_prop *p, double t0, const double *torque_rate, const double *Q_rate);
/* Tumble limit [rad] on the axes (FP_AXIS_* mask); limit <= 0 or axes = 0: no limit. */
FC_API int fp_set_tumble(fp_prop *p, double limit, int axes);
/* Step size to try next [s] (0: select as scipy does) and its current value. */
FC_API int fp_set_step(fp_prop *p, double h);
FC_API double fp_get_step(const fp_prop *p);
/* Integrator limits: largest step [s] (inf: none), smallest [s], step attempts per call (0: none). */
FC_API int fp_set_limits(fp_prop *p, double h_max, double h_min, long max_steps);
/* The breakpoints in use: count (<= cap written), times [s] and jump flags. */
FC_API int fp_breakpoints(const fp_prop *p, double *times, int32_t *jumps, int cap);
/* The state after the velocity jump at t (y = x when t is no jump breakpoint); FP_OK or FP_FAILED. */
FC_API int fp_jump(fp_prop *p, double t, const double *x, double *y);
/* The message of the last fp_set_* failure. */
FC_API const char *fp_message(const fp_prop *p);
FC_API int fp_sizeof_advance(void);

#ifdef __cplusplus
}
#endif
#endif
