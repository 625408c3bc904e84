/*
 * Test problems for tests/native/test_dop853.py: right-hand sides, event functions and
 * callbacks in C, so that the integrator is exercised (and timed) without Python in the
 * loop. Each rhs is written with the same operation order as its Python twin in the test
 * module, so that both produce the same bits for the same (t, x).
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stddef.h>
#include <time.h>

#include "dop853.h"

/* Harmonic oscillator x'' = -w^2 x; ctx: double w [rad/s]. */
int tp_oscillator(void *ctx, double t, const double *x, double *xdot)
{
    const double w = *(const double *)ctx;
    (void)t;
    xdot[0] = x[1];
    xdot[1] = -(w * w) * x[0];
    return 0;
}

/* Kepler problem r'' = -mu r / |r|^3 in the plane; ctx: double mu. */
int tp_kepler(void *ctx, double t, const double *x, double *xdot)
{
    const double mu = *(const double *)ctx;
    const double r2 = x[0] * x[0] + x[1] * x[1];
    const double r3 = r2 * sqrt(r2);
    (void)t;
    xdot[0] = x[2];
    xdot[1] = x[3];
    xdot[2] = -mu * x[0] / r3;
    xdot[3] = -mu * x[1] / r3;
    return 0;
}

/* Forced oscillator x'' = -x + sin(2 t): time-dependent, for the round trips. */
int tp_forced(void *ctx, double t, const double *x, double *xdot)
{
    (void)ctx;
    xdot[0] = x[1];
    xdot[1] = -x[0] + sin(2.0 * t);
    return 0;
}

/* Finite-time blow-up x' = x^2 (x(0) = 1: x = 1 / (1 - t)). */
int tp_blowup(void *ctx, double t, const double *x, double *xdot)
{
    (void)ctx;
    (void)t;
    xdot[0] = x[0] * x[0];
    return 0;
}

/* Oscillator (w = 1) that fails with code 7 for t > t_fail; ctx: double t_fail. */
int tp_failing(void *ctx, double t, const double *x, double *xdot)
{
    if (t > *(const double *)ctx) return 7;
    xdot[0] = x[1];
    xdot[1] = -x[0];
    return 0;
}

/* Oscillator (w = 1) whose derivative is NaN for t > t_nan; ctx: double t_nan. */
int tp_nan_after(void *ctx, double t, const double *x, double *xdot)
{
    xdot[0] = x[1];
    xdot[1] = t > *(const double *)ctx ? NAN : -x[0];
    return 0;
}

/* Trivial rhs of any size for the timing: xdot = -x (the count comes from the integrator). */
static size_t tp_decay_n = 0;
int tp_decay(void *ctx, double t, const double *x, double *xdot)
{
    size_t i;
    (void)ctx;
    (void)t;
    for (i = 0; i < tp_decay_n; ++i) xdot[i] = -x[i];
    return 0;
}

/* Event g = x[0] - level; ctx: double level. */
int tp_level(void *ctx, double t, const double *x, double *g)
{
    (void)t;
    *g = x[0] - *(const double *)ctx;
    return 0;
}

/* Event function that fails with code 5. */
int tp_event_fail(void *ctx, double t, const double *x, double *g)
{
    (void)ctx;
    (void)t;
    (void)x;
    *g = 1.0;
    return 5;
}

/* Step recorder: appends t, x[0..n-1] and (if s is set) the running count of rejected
 * steps of each accepted step; asks to stop (returns 1) once cap steps are recorded. */
typedef struct {
    double *t;
    double *x;
    size_t n;
    size_t cap;
    size_t len;
    const fc_dop853 *s;
    long *rejected;
} tp_recorder;

int tp_record_step(void *ctx, double t, const double *x)
{
    tp_recorder *r = (tp_recorder *)ctx;
    size_t i;
    if (r->len >= r->cap) return 1;
    r->t[r->len] = t;
    for (i = 0; i < r->n; ++i) r->x[r->len * r->n + i] = x[i];
    if (r->s != NULL) r->rejected[r->len] = r->s->rejected;
    r->len++;
    return r->len >= r->cap;
}

/* Sample callback that asks to stop at sample index *ctx (returns 3). */
int tp_stop_at_sample(void *ctx, size_t index, double t, const double *x)
{
    (void)t;
    (void)x;
    return index == *(const size_t *)ctx ? 3 : 0;
}

/* Time advance() of xdot = -x, n states, rtol 1e-9, from 0 to t_end; returns ns per
 * accepted step (best of repeats) and the step count in *steps. */
double tp_bench_ns_per_step(size_t n, double t_end, int repeats, long *steps)
{
    double x0[256], atol = 1e-12, best = HUGE_VAL;
    fc_dop853 s;
    size_t i;
    int r;
    if (n > 256) return -1.0;
    tp_decay_n = n;
    for (i = 0; i < n; ++i) x0[i] = 1.0 + 0.01 * (double)i;
    for (r = 0; r < repeats; ++r) {
        struct timespec a, b;
        double ns;
        if (fc_dop853_init(&s, n, tp_decay, NULL, 1e-9, &atol, 1, 0.0, x0) != FC_DOP853_OK) return -1.0;
        clock_gettime(CLOCK_MONOTONIC, &a);
        if (fc_dop853_advance(&s, t_end, NULL) != FC_DOP853_OK) { fc_dop853_free(&s); return -1.0; }
        clock_gettime(CLOCK_MONOTONIC, &b);
        ns = ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec)) / (double)s.steps;
        if (ns < best) best = ns;
        *steps = s.steps;
        fc_dop853_free(&s);
    }
    return best;
}
