/* propagate: the integration loop of one chunk in C (see propagate.h). */
#include "propagate.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

/* math.pi and orbit.py's constants, computed as there */
#define FP_PI 3.141592653589793
#define FP_TWO_PI (2.0 * FP_PI)

struct fp_prop {
    const fc_model *m;
    int n, nw, size, n_out, n_dep;
    fc_work w;                      /* scratch of fc_rhs / fc_outputs */
    fc_dop853 s;
    double *torque, *Q, *wheel;     /* the inputs held over a call (owned copies) */
    fc_inputs u;
    int orbit_mode;                 /* of the current call */
    double theta_dot, n2;           /* held values of the current call */
    fp_orbit orbit;
    int have_orbit;
    double tumble_limit;
    int tumble_axes;
    int n_bp;
    double *bp_t;
    int32_t *bp_jump;
    double *lens;                   /* 2 * 3 n_dep: lengths before and after a breakpoint */
    int convention;                 /* FP_BREAKPOINTS_* */
    /* the breakpoints the current piece of integration starts from and ends on, and the profiles'
     * one-sided limits there: (l(tb), l_dot and l_ddot at tb -+ eps); the right-hand side uses them
     * in FP_BREAKPOINTS_EXACT, the samples in both conventions */
    double start_t, end_t;          /* NaN: none */
    double *lens_start;             /* 3 n_dep: right limit at start_t */
    double *lens_end_left;          /* 3 n_dep: left limit at end_t */
    double *lens_end_right;         /* 3 n_dep: right limit at end_t */
    double *lens_tmp;               /* 3 n_dep: scratch of one_sided */
    double *xj;                     /* state after a jump */
    fp_advance *call;               /* the call in progress (callbacks) */
    int64_t rhs_failures, output_evals;
    double t_failure;
    char message[FP_MESSAGE_SIZE];
    /* fp_set_input_rates: inputs affine in t over a call, held + rate (t - rate_t0) */
    int have_rates;
    double rate_t0;
    double *torque_rate, *Q_rate;   /* 3, n [N m/s, N/s or N m/s] */
    double *torque_now, *Q_now;     /* 3, n: the inputs at the current t */
    fc_inputs u_now;
    fl_env *env;                    /* fp_set_loads: environment and actuator loads (NULL: none) */
};

/* ------------------------------------------------------------------ Kepler orbit (orbit.py) */
/* _solve_kepler_scalar: Markley's starter, his fifth-order correction, Newton polish */
static double solve_kepler(double M, double e) {
    const double pi2 = pow(FP_PI, 2.0);
    const double mk_a = 3.0 * pi2 / (pi2 - 6.0), mk_b = 1.6 * FP_PI / (pi2 - 6.0);
    const double kepler_tol = 2.0 * DBL_EPSILON;
    const double k = nearbyint(M / FP_TWO_PI);          /* Python round(): half to even */
    const double xs = M - k * FP_TWO_PI;
    const double x = xs < 0.0 ? -xs : xs;
    const double alpha = mk_a + mk_b * (FP_PI - x) / (1.0 + e);
    const double d = 3.0 * (1.0 - e) + alpha * e;
    const double q = 2.0 * alpha * d * (1.0 - e) - x * x;
    const double r = 3.0 * alpha * d * (d - 1.0 + e) * x + pow(x, 3.0);
    const double disc = pow(q, 3.0) + r * r;
    const double w = pow(fabs(r) + sqrt(0.0 > disc ? 0.0 : disc), 2.0 / 3.0);   /* Python max(disc, 0.0) */
    double E = (2.0 * r * w / (w * w + w * q + q * q) + x) / d;
    const double f2 = e * sin(E), f3 = e * cos(E);
    const double f0 = E - f2 - x, f1 = 1.0 - f3;
    const double d3 = -f0 / (f1 - 0.5 * f0 * f2 / f1);
    const double d4 = -f0 / (f1 + 0.5 * d3 * f2 + d3 * d3 * f3 / 6.0);
    const double d5 = -f0 / (f1 + 0.5 * d4 * f2 + d4 * d4 * f3 / 6.0 - pow(d4, 3.0) * f2 / 24.0);
    E = E + d5;
    const double tol = kepler_tol * (1.0 + x);
    for (int i = 0; i < 8; i++) {
        const double f = E - e * sin(E) - x;
        if (fabs(f) <= tol) break;
        E -= f / (1.0 - e * cos(E));
    }
    return copysign(E, xs) + k * FP_TWO_PI;
}

void fp_orbit_state(const fp_orbit *o, double t, double out[4]) {
    const double M = o->M0 + o->n * t;
    if (o->circular != 0.0) {
        out[0] = M;
        out[1] = o->circ_theta_dot;
        out[2] = o->p;
        out[3] = o->circ_n2;
        return;
    }
    const double e = o->e, E = solve_kepler(M, e);
    const double sh = sin(0.5 * E);
    const double theta = E + 2.0 * atan2(o->beta * sin(E), o->omb + 2.0 * o->beta * sh * sh);
    const double R = o->p / (1.0 + e * cos(theta));
    out[0] = theta;
    out[1] = o->h / (R * R);
    out[2] = R;
    out[3] = o->mu / pow(R, 3.0);
}

/* (theta_dot, n2) of the current call at t */
static void orbit_at(const fp_prop *p, double t, double *theta_dot, double *n2) {
    if (p->orbit_mode == FP_ORBIT_KEPLER) {
        double st[4];
        fp_orbit_state(&p->orbit, t, st);
        *theta_dot = st[1];
        *n2 = st[3];
        if (p->env) {                       /* the loads see the CM where it is at t */
            p->env->theta = st[0];
            p->env->R = st[2];
        }
    } else {
        *theta_dot = p->theta_dot;
        *n2 = p->n2;
        if (p->env && p->have_orbit) {      /* held rates (an FMU's inputs): the loads' CM still moves on the orbit */
            double st[4];
            fp_orbit_state(&p->orbit, t, st);
            p->env->theta = st[0];
            p->env->R = st[2];
        }
    }
}

/* ------------------------------------------------------------------ callbacks of the integrator */
/* The inputs at t: the held ones, plus their rates times (t - rate_t0) when rates are set
   (lengths as set on p->u by the caller). */
static const fc_inputs *inputs_at(fp_prop *p, double t) {
    if (!p->have_rates) return &p->u;
    const double dt = t - p->rate_t0;
    for (int i = 0; i < 3; i++) p->torque_now[i] = p->torque[i] + p->torque_rate[i] * dt;
    for (int i = 0; i < p->n; i++) p->Q_now[i] = p->Q[i] + p->Q_rate[i] * dt;
    p->u_now = p->u;
    p->u_now.torque = p->torque_now;
    p->u_now.Q = p->Q_now;
    return &p->u_now;
}

static int rhs_cb(void *ctx, double t, const double *x, double *xdot) {
    fp_prop *p = (fp_prop *)ctx;
    double thd, n2;
    for (int i = 0; i < p->size; i++) {
        if (!isfinite(x[i])) {      /* an oversized trial stage: NaN rejects the step, which shrinks */
            for (int j = 0; j < p->size; j++) xdot[j] = NAN;
            return 0;
        }
    }
    orbit_at(p, t, &thd, &n2);
    /* exact convention: a step leaving a breakpoint sees the profiles' right limit there, a step
       ending on one their left limit (NaN compares unequal: no breakpoint); the simulate
       convention integrates with the profile at t everywhere, as simulate.py's "simulate" */
    p->u.lengths = p->convention != FP_BREAKPOINTS_EXACT ? NULL
                   : t == p->start_t ? p->lens_start : t == p->end_t ? p->lens_end_left : NULL;
    const int rc = fc_rhs(p->m, t, x, inputs_at(p, t), thd, n2, xdot, &p->w);
    p->u.lengths = NULL;
    if (rc == FC_ERR_SINGULAR) {    /* x_dot is NaN: the step is rejected, as scipy does */
        p->rhs_failures++;
        p->t_failure = t;
        return 0;
    }
    return rc;
}

/* Libration angles of the normalized quaternion (fc_outputs, attitude.dcm_to_euler). */
static void angles(const double *x, double out[3]) {
    const double qn = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]);
    const double q0 = x[0] / qn, q1 = x[1] / qn, q2 = x[2] / qn, q3 = x[3] / qn;
    const double sq = 2.0 / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3);
    const double C00 = 1.0 - sq * (q2 * q2 + q3 * q3), C01 = sq * (q1 * q2 - q0 * q3), C02 = sq * (q1 * q3 + q0 * q2);
    const double C11 = 1.0 - sq * (q1 * q1 + q3 * q3), C21 = sq * (q2 * q3 + q0 * q1);
    const double s_roll = -C01;
    out[0] = atan2(C21, C11);
    out[1] = asin(s_roll < -1.0 ? -1.0 : (s_roll > 1.0 ? 1.0 : s_roll));
    out[2] = atan2(C02, C00);
}

/* the largest |angle| over the watched axes, and which axis */
static double tumble_angle(const fp_prop *p, const double *x, int *axis) {
    double a[3], best = -1.0;
    angles(x, a);
    *axis = 0;
    for (int i = 0; i < 3; i++)
        if ((p->tumble_axes & (1 << i)) && fabs(a[i]) > best) {
            best = fabs(a[i]);
            *axis = i;
        }
    return best;
}

static int event_cb(void *ctx, double t, const double *x, double *g) {
    const fp_prop *p = (const fp_prop *)ctx;
    int axis;
    (void)t;
    *g = tumble_angle(p, x, &axis) - p->tumble_limit;
    return 0;
}

static int sample_cb(void *ctx, size_t k, double t, const double *x) {
    fp_prop *p = (fp_prop *)ctx;
    const fp_advance *a = p->call;
    if (a->sample_y) {
        double thd, n2;
        orbit_at(p, t, &thd, &n2);
        /* a sample at a breakpoint is after it, lengths included (the profiles' right limit, or
           the left one at a t_end whose jump is left out), in both conventions: the state there
           is the one after the jump, whose rates carry the moving material */
        p->u.lengths = t == p->start_t ? p->lens_start : t == p->end_t ? p->lens_end_right : NULL;
        /* a singular mass matrix leaves NaN in the dynamic outputs: data, not an abort */
        fc_outputs(p->m, t, x, inputs_at(p, t), thd, n2, 1, a->sample_y + (int64_t)k * p->n_out, &p->w);
        p->u.lengths = NULL;
        p->output_evals++;
    }
    return 0;
}

/* ------------------------------------------------------------------ setup */
static void set_message(char *buf, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, FP_MESSAGE_SIZE, fmt, ap);
    va_end(ap);
}

int fp_sizeof_advance(void) { return (int)sizeof(fp_advance); }
const char *fp_message(const fp_prop *p) { return p->message; }

fp_prop *fp_create(const fc_model *m, double rtol, const double *atol, int64_t n_atol, char *err, int err_len) {
    char msg[FP_MESSAGE_SIZE];
    fp_prop *p;
    if (err && err_len > 0) err[0] = '\0';
    if (!m || !m->h) {
        if (err && err_len > 0) snprintf(err, (size_t)err_len, "fp_create: no model");
        return NULL;
    }
    p = (fp_prop *)calloc(1, sizeof *p);
    if (!p) {
        if (err && err_len > 0) snprintf(err, (size_t)err_len, "fp_create: out of memory");
        return NULL;
    }
    p->m = m;
    p->n = m->n;
    p->nw = m->n_wheels;
    p->n_dep = m->n_dep;
    p->size = 7 + 2 * m->n + m->n_wheels + m->n_aux;     /* the loads' auxiliary states last */
    p->n_out = m->h->n_outputs;
    {
        const int64_t nw_doubles = fc_work_doubles(m);
        /* inputs, breakpoints, 2 + 4 length tables of 3 n_dep, a state */
        const int64_t extra = 3 + p->n + p->nw + 4 * (int64_t)p->n_dep + 18 * (int64_t)p->n_dep + p->size
                              + 2 * (3 + (int64_t)p->n);          /* input rates and current inputs */
        double *buf = (double *)calloc((size_t)(nw_doubles + extra + 1), sizeof(double));
        p->bp_jump = (int32_t *)calloc((size_t)(4 * p->n_dep + 1), sizeof(int32_t));
        if (!buf || !p->bp_jump) {
            free(buf);
            fp_free(p);
            if (err && err_len > 0) snprintf(err, (size_t)err_len, "fp_create: out of memory");
            return NULL;
        }
        p->w.buf = buf;
        p->w.size = nw_doubles;
        buf += nw_doubles;
        p->torque = buf; buf += 3;
        p->Q = buf; buf += p->n;
        p->wheel = buf; buf += p->nw;
        p->bp_t = buf; buf += 4 * p->n_dep;
        p->lens = buf; buf += 6 * p->n_dep;
        p->lens_start = buf; buf += 3 * p->n_dep;
        p->lens_end_left = buf; buf += 3 * p->n_dep;
        p->lens_end_right = buf; buf += 3 * p->n_dep;
        p->lens_tmp = buf; buf += 3 * p->n_dep;
        p->torque_rate = buf; buf += 3;
        p->Q_rate = buf; buf += p->n;
        p->torque_now = buf; buf += 3;
        p->Q_now = buf; buf += p->n;
        p->xj = buf;
    }
    p->u.torque = p->torque;
    p->u.Q = p->Q;
    p->u.wheel = p->wheel;
    p->u.lengths = NULL;
    p->n_bp = fc_breakpoints(m, p->bp_t, p->bp_jump, 4 * p->n_dep);
    {
        /* a placeholder state: the integrator checks it; every call resets (t, x) */
        double *x0 = p->xj;
        memset(x0, 0, sizeof(double) * (size_t)p->size);
        x0[0] = 1.0;
        const int rc = fc_dop853_init(&p->s, (size_t)p->size, rhs_cb, p, rtol, atol, (size_t)n_atol, 0.0, x0);
        if (rc != FC_DOP853_OK) {
            snprintf(msg, sizeof msg, "%s", fc_dop853_message(&p->s));
            fp_free(p);
            if (err && err_len > 0) snprintf(err, (size_t)err_len, "%s", msg);
            return NULL;
        }
    }
    fc_dop853_set_keep_unclipped_h(&p->s, 1);     /* a call's clipped last step does not shrink the next call's */
    p->tumble_limit = 0.0;
    p->tumble_axes = 0;
    p->convention = FP_BREAKPOINTS_EXACT;
    p->start_t = p->end_t = NAN;
    return p;
}

void fp_free(fp_prop *p) {
    if (!p) return;
    fc_dop853_free(&p->s);
    free(p->w.buf);
    free(p->bp_jump);
    free(p);
}

int fp_set_orbit(fp_prop *p, const fp_orbit *o) {
    const double v[] = {o->M0, o->n, o->e, o->p, o->h, o->mu, o->beta, o->omb, o->circ_theta_dot, o->circ_n2};
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        if (!isfinite(v[i])) {
            set_message(p->message, "fp_set_orbit: orbit constant %d = %g is not finite", (int)i, v[i]);
            return FP_BAD_INPUT;
        }
    /* free flight (flexfmu.orbit.FreeFlight): a circular "orbit" with no field and no rate */
    const int free_flight = o->circular != 0.0 && o->n == 0.0 && o->mu == 0.0 && o->h == 0.0 && o->e == 0.0 &&
                            o->circ_theta_dot == 0.0 && o->circ_n2 == 0.0 && o->p > 0.0;
    if (!free_flight && (!(o->e >= 0.0 && o->e < 1.0) || !(o->n > 0.0) || !(o->p > 0.0) || !(o->mu > 0.0))) {
        set_message(p->message, "fp_set_orbit: need 0 <= e < 1, n > 0, p > 0, mu > 0; got e = %g, n = %g, p = %g, "
                    "mu = %g", o->e, o->n, o->p, o->mu);
        return FP_BAD_INPUT;
    }
    p->orbit = *o;
    p->have_orbit = 1;
    return FP_OK;
}

int fp_set_loads(fp_prop *p, fl_env *env) {
    if (env && (!env->h || env->h->n != p->n)) {
        set_message(p->message, "fp_set_loads: the loads were not initialized (fl_init) for this model's %d "
                    "coordinates", p->n);
        return FP_BAD_INPUT;
    }
    if (env && env->h->n_aux != p->m->n_aux) {
        set_message(p->message, "fp_set_loads: the loads have %d auxiliary states, the model's state %d",
                    (int)env->h->n_aux, (int)p->m->n_aux);
        return FP_BAD_INPUT;
    }
    if (env && p->have_orbit) {
        env->mu_over_h = p->orbit.h > 0.0 ? p->orbit.mu / p->orbit.h : 0.0;     /* free flight: at rest */
        env->e = p->orbit.e;
    }
    p->env = env;
    p->u.env = env;
    return FP_OK;
}

int fp_set_input_rates(fp_prop *p, double t0, const double *torque_rate, const double *Q_rate) {
    if (!torque_rate && !Q_rate) {
        p->have_rates = 0;
        return FP_OK;
    }
    if (!isfinite(t0)) {
        set_message(p->message, "fp_set_input_rates: t0 = %g is not finite", t0);
        return FP_BAD_INPUT;
    }
    for (int i = 0; torque_rate && i < 3; i++)
        if (!isfinite(torque_rate[i])) {
            set_message(p->message, "fp_set_input_rates: torque_rate[%d] = %g is not finite", i, torque_rate[i]);
            return FP_BAD_INPUT;
        }
    for (int i = 0; Q_rate && i < p->n; i++)
        if (!isfinite(Q_rate[i])) {
            set_message(p->message, "fp_set_input_rates: Q_rate[%d] = %g is not finite", i, Q_rate[i]);
            return FP_BAD_INPUT;
        }
    for (int i = 0; i < 3; i++) p->torque_rate[i] = torque_rate ? torque_rate[i] : 0.0;
    for (int i = 0; i < p->n; i++) p->Q_rate[i] = Q_rate ? Q_rate[i] : 0.0;
    p->rate_t0 = t0;
    p->have_rates = 1;
    return FP_OK;
}

int fp_set_tumble(fp_prop *p, double limit, int axes) {
    if (!(limit == limit) || axes < 0 || axes > 7) {
        set_message(p->message, "fp_set_tumble: limit = %g must be a number, axes = %d a mask of 1 pitch, 2 roll, "
                    "4 yaw", limit, axes);
        return FP_BAD_INPUT;
    }
    p->tumble_limit = limit;
    p->tumble_axes = limit > 0.0 ? axes : 0;
    return FP_OK;
}

int fp_set_step(fp_prop *p, double h) {
    if (fc_dop853_set_step(&p->s, h) != FC_DOP853_OK) {
        set_message(p->message, "%s", fc_dop853_message(&p->s));
        return FP_BAD_INPUT;
    }
    return FP_OK;
}

double fp_get_step(const fp_prop *p) { return p->s.h; }

int fp_set_limits(fp_prop *p, double h_max, double h_min, long max_steps) {
    if (fc_dop853_set_limits(&p->s, h_max, h_min, max_steps) != FC_DOP853_OK) {
        set_message(p->message, "%s", fc_dop853_message(&p->s));
        return FP_BAD_INPUT;
    }
    return FP_OK;
}

int fp_breakpoints(const fp_prop *p, double *times, int32_t *jumps, int cap) {
    for (int i = 0; i < p->n_bp && i < cap; i++) {
        times[i] = p->bp_t[i];
        jumps[i] = p->bp_jump[i];
    }
    return p->n_bp;
}

/* ------------------------------------------------------------------ breakpoints and jumps */
static double bp_eps(double t) { return 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0); }

static int near(double a, double b) { return fabs(a - b) <= bp_eps(b); }

/* (l(tb), l_dot, l_ddot at tb + side eps): a one-sided limit of the profiles at breakpoint tb */
static void one_sided(const fp_prop *p, double tb, double side, double *out) {
    fc_lengths(p->m, tb + side * bp_eps(tb), out);
    fc_lengths(p->m, tb, p->lens_tmp);
    for (int d = 0; d < p->n_dep; d++) out[d] = p->lens_tmp[d];
}

/* the integration ends on breakpoint tb (at time t, tb within eps of it): the one-sided limits
   there (the exact convention's right-hand side, and the samples of both conventions) */
static void end_on(fp_prop *p, double tb, double t) {
    one_sided(p, tb, -1.0, p->lens_end_left);
    one_sided(p, tb, 1.0, p->lens_end_right);
    p->end_t = t;
}

/* the integration starts from breakpoint tb (at time t): its right limit (as end_on) */
static void start_from(fp_prop *p, double tb, double t) {
    one_sided(p, tb, 1.0, p->lens_start);
    p->start_t = t;
}

/* y = x after the jump at breakpoint tb.  The lengths just before and after it: at tb -+ eps
 * (FP_BREAKPOINTS_SIMULATE, as simulate.py's "simulate" convention takes them: l then differs by
 * l_dot eps on the two sides, and the generalized momenta are conserved only to ~ l_dot eps / l,
 * 1e-10), or l(tb) on both sides with the one-sided l_dot, l_ddot (FP_BREAKPOINTS_EXACT: conserved
 * to round-off). */
static int apply_jump(fp_prop *p, double tb, const double *x, double *y) {
    const int nd = p->n_dep;
    double *lb = p->lens, *la = p->lens + 3 * nd;
    const double eps = bp_eps(tb);
    fc_lengths(p->m, tb - eps, lb);
    fc_lengths(p->m, tb + eps, la);
    if (p->convention == FP_BREAKPOINTS_EXACT) {
        one_sided(p, tb, -1.0, lb);
        one_sided(p, tb, 1.0, la);
    }
    return fc_velocity_jump(p->m, tb, x, lb, la, y, &p->w);
}

int fp_set_convention(fp_prop *p, int convention) {
    if (convention != FP_BREAKPOINTS_SIMULATE && convention != FP_BREAKPOINTS_EXACT) {
        set_message(p->message, "fp_set_convention: %d is neither FP_BREAKPOINTS_SIMULATE (0) nor "
                    "FP_BREAKPOINTS_EXACT (1)", convention);
        return FP_BAD_INPUT;
    }
    p->convention = convention;
    p->start_t = p->end_t = NAN;
    return FP_OK;
}

int fp_jump(fp_prop *p, double t, const double *x, double *y) {
    for (int i = 0; i < p->n_bp; i++)
        if (p->bp_jump[i] && near(t, p->bp_t[i])) {
            if (apply_jump(p, p->bp_t[i], x, y) != FC_OK) {
                set_message(p->message, "the velocity jump at t = %.9g s failed: the mass matrix is singular",
                            p->bp_t[i]);
                return FP_FAILED;
            }
            return FP_OK;
        }
    if (y != x) memcpy(y, x, sizeof(double) * (size_t)p->size);
    return FP_OK;
}

/* ------------------------------------------------------------------ one call */
static int bad_input(fp_advance *a, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(a->message, FP_MESSAGE_SIZE, fmt, ap);
    va_end(ap);
    a->status = FP_BAD_INPUT;
    return FP_BAD_INPUT;
}

/* v with the fewest digits (15 to 17) that read back as v, like Python's repr: into buf[32] */
static const char *num(double v, char *buf) {
    for (int digits = 15; digits <= 17; digits++) {
        snprintf(buf, 32, "%.*g", digits, v);
        if (strtod(buf, NULL) == v) break;
    }
    return buf;
}

static int check_call(const fp_prop *p, fp_advance *a) {
    char b1[32], b2[32], b3[32], b4[32];
    if (!isfinite(a->t) || !isfinite(a->t_end))
        return bad_input(a, "t = %g s and t_end = %g s must be finite", a->t, a->t_end);
    if (a->t_end < a->t) return bad_input(a, "t_end = %s s is before t = %s s", num(a->t_end, b1), num(a->t, b2));
    if (!a->x) return bad_input(a, "x is NULL");
    for (int i = 0; i < p->size; i++)
        if (!isfinite(a->x[i])) return bad_input(a, "x[%d] = %g is not finite", i, a->x[i]);
    if (!a->torque) return bad_input(a, "torque is NULL");
    for (int i = 0; i < 3; i++)
        if (!isfinite(a->torque[i])) return bad_input(a, "torque[%d] = %g is not finite", i, a->torque[i]);
    for (int i = 0; a->Q && i < p->n; i++)
        if (!isfinite(a->Q[i])) return bad_input(a, "Q[%d] = %g is not finite", i, a->Q[i]);
    for (int i = 0; a->wheel && i < p->nw; i++)
        if (!isfinite(a->wheel[i])) return bad_input(a, "wheel[%d] = %g is not finite", i, a->wheel[i]);
    if (a->orbit == FP_ORBIT_HELD) {
        if (!isfinite(a->theta_dot) || !isfinite(a->n2))
            return bad_input(a, "theta_dot = %g rad/s and n2 = %g 1/s^2 must be finite", a->theta_dot, a->n2);
    } else if (a->orbit == FP_ORBIT_KEPLER) {
        if (!p->have_orbit) return bad_input(a, "orbit = FP_ORBIT_KEPLER but no orbit was set (fp_set_orbit)");
    } else {
        return bad_input(a, "orbit = %d is neither FP_ORBIT_HELD (0) nor FP_ORBIT_KEPLER (1)", a->orbit);
    }
    if (a->n_samples < 0) return bad_input(a, "n_samples = %lld is negative", (long long)a->n_samples);
    if (a->n_samples > 0 && !a->sample_t) return bad_input(a, "sample_t is NULL with n_samples = %lld",
                                                           (long long)a->n_samples);
    for (int64_t k = 0; k < a->n_samples; k++) {
        const double ts = a->sample_t[k];
        if (!(ts >= a->t && ts <= a->t_end))
            return bad_input(a, "sample_t[%lld] = %s s is outside [t, t_end] = [%s, %s] s", (long long)k, num(ts, b1),
                             num(a->t, b2), num(a->t_end, b3));
        if (k > 0 && ts < a->sample_t[k - 1])
            return bad_input(a, "sample_t[%lld] = %s s is before sample_t[%lld] = %s s: the times must be "
                             "non-decreasing", (long long)k, num(ts, b1), (long long)(k - 1), num(a->sample_t[k - 1], b4));
    }
    return FP_OK;
}

/* index of the first sample at or after tb, from sm->next */
static size_t samples_before(const fc_dop853_samples *sm, size_t total, double tb) {
    size_t k = sm->next;
    while (k < total && sm->times[k] < tb) k++;
    return k;
}

static void finish_call(fp_prop *p, fp_advance *a, int status, const long before[3], int64_t rhs_fail0,
                        int64_t out0, const fc_dop853_samples *sm) {
    long after[3];
    fc_dop853_get_counters(&p->s, after);
    a->status = status;
    a->t_out = p->s.t;
    memcpy(a->x, p->s.x, sizeof(double) * (size_t)p->size);
    a->samples_done = (int64_t)sm->next;
    a->nfev = after[0] - before[0];
    a->steps = after[1] - before[1];
    a->rejected = after[2] - before[2];
    a->rhs_failures = p->rhs_failures - rhs_fail0;
    a->output_evals = p->output_evals - out0;
    a->h_next = p->s.h;
    p->call = NULL;
}

int fp_advance_call(fp_prop *p, fp_advance *a) {
    static const char *axis_names[3] = {"pitch", "roll", "yaw"};
    fc_dop853_samples sm;
    long before[3];
    const int64_t rhs_fail0 = p->rhs_failures, out0 = p->output_evals;
    const size_t total = (size_t)(a->n_samples > 0 ? a->n_samples : 0);
    int rc, axis;

    a->message[0] = '\0';
    a->status = FP_OK;
    a->integrator_status = FC_DOP853_OK;
    a->samples_done = 0;
    a->nfev = a->steps = a->rejected = a->output_evals = a->rhs_failures = a->jumps = 0;
    a->t_out = a->t;
    if (check_call(p, a) != FP_OK) return a->status;

    /* the call's inputs, held over it */
    memcpy(p->torque, a->torque, 3 * sizeof(double));
    for (int i = 0; i < p->n; i++) p->Q[i] = a->Q ? a->Q[i] : 0.0;
    for (int i = 0; i < p->nw; i++) p->wheel[i] = a->wheel ? a->wheel[i] : 0.0;
    p->orbit_mode = a->orbit;
    p->theta_dot = a->theta_dot;
    p->n2 = a->n2;
    p->call = a;
    fc_dop853_get_counters(&p->s, before);

    sm.times = a->sample_t;
    sm.count = total;
    sm.next = 0;
    sm.x_out = a->sample_x;
    sm.fn = sample_cb;
    sm.ctx = p;

    /* (t, x) as given, the step size carried over; f is recomputed (the inputs may have changed) */
    p->start_t = p->end_t = NAN;
    for (int i = 0; i < p->n_bp; i++)
        if (near(p->bp_t[i], a->t)) start_from(p, p->bp_t[i], a->t);     /* x is after this breakpoint */
    fc_dop853_reset(&p->s, a->t, a->x, 1);
    fc_dop853_set_event(&p->s, p->tumble_axes ? event_cb : NULL, p, 1);

    if (p->tumble_axes) {
        const double g = tumble_angle(p, a->x, &axis);
        if (g >= p->tumble_limit) {             /* already beyond: no crossing to find */
            rc = fc_dop853_advance(&p->s, a->t, &sm);   /* the samples at t only */
            set_message(a->message, "tumbling: |%s| = %.6g rad exceeds tumble_limit = %.6g rad at t = %.9g s",
                        axis_names[axis], g, p->tumble_limit, a->t);
            finish_call(p, a, rc < 0 ? FP_FAILED : FP_TUMBLED, before, rhs_fail0, out0, &sm);
            return a->status;
        }
    }

    for (;;) {
        /* the next breakpoint after s.t (one within eps of s.t counts as passed) */
        double t_stop = a->t_end;
        int bi = -1, jump = 0;
        for (int i = 0; i < p->n_bp; i++) {
            const double tb = p->bp_t[i];
            if (tb <= p->s.t || near(tb, p->s.t)) continue;
            if (tb < a->t_end || near(tb, a->t_end)) {
                bi = i;
                t_stop = tb < a->t_end && !near(tb, a->t_end) ? tb : a->t_end;
                jump = p->bp_jump[i] && !(t_stop == a->t_end && (a->flags & FP_NO_END_JUMP));
            }
            break;
        }
        p->end_t = NAN;
        if (bi >= 0) {
            end_on(p, p->bp_t[bi], t_stop);
            if (p->bp_jump[bi] && !jump)    /* a jump left out: the samples at t_end are before it */
                memcpy(p->lens_end_right, p->lens_end_left, sizeof(double) * 3 * (size_t)p->n_dep);
        }
        /* samples at a jump are the state after it: keep them for after the jump */
        sm.count = jump ? samples_before(&sm, total, t_stop) : total;
        rc = fc_dop853_advance(&p->s, t_stop, &sm);
        sm.count = total;
        a->integrator_status = rc;
        if (rc == FC_DOP853_EVENT) {
            const double g = tumble_angle(p, p->s.x, &axis);
            set_message(a->message, "tumbling: |%s| = %.6g rad exceeds tumble_limit = %.6g rad at t = %.9g s",
                        axis_names[axis], g, p->tumble_limit, p->s.t);
            finish_call(p, a, FP_TUMBLED, before, rhs_fail0, out0, &sm);
            return a->status;
        }
        if (rc != FC_DOP853_OK) {
            const int64_t nf = p->rhs_failures - rhs_fail0;
            char why[200] = "";
            if (nf > 0)
                snprintf(why, sizeof why, "; the mass matrix was singular in %lld right-hand sides, last at t = %.6g s",
                         (long long)nf, p->t_failure);
            set_message(a->message, "integration failed at t = %.6g s: %s%s", p->s.t, fc_dop853_message(&p->s), why);
            finish_call(p, a, rc == FC_DOP853_ERR_BAD_INPUT ? FP_BAD_INPUT : FP_FAILED, before, rhs_fail0, out0, &sm);
            return a->status;
        }
        if (bi >= 0) {
            /* the rhs is discontinuous here: restart with a new initial step (as simulate.py) */
            const double *xs = p->xj;
            if (!jump) {
                memcpy(p->xj, p->s.x, sizeof(double) * (size_t)p->size);    /* reset copies from it */
            } else {
                const double tb = p->bp_t[bi];
                if (apply_jump(p, tb, p->s.x, p->xj) != FC_OK) {
                    set_message(a->message, "the velocity jump at t = %.9g s failed: the mass matrix is singular", tb);
                    finish_call(p, a, FP_FAILED, before, rhs_fail0, out0, &sm);
                    return a->status;
                }
                a->jumps++;
            }
            fc_dop853_reset(&p->s, t_stop, xs, 0);
            p->start_t = p->end_t = NAN;
            if (!(p->bp_jump[bi] && !jump)) start_from(p, p->bp_t[bi], t_stop);   /* not before a jump left out */
            if (t_stop == a->t_end) {
                if (sm.next < total) {              /* the samples at t_end, after the jump */
                    rc = fc_dop853_advance(&p->s, t_stop, &sm);
                    if (rc != FC_DOP853_OK) {
                        set_message(a->message, "integration failed at t = %.6g s: %s", p->s.t,
                                    fc_dop853_message(&p->s));
                        finish_call(p, a, FP_FAILED, before, rhs_fail0, out0, &sm);
                        return a->status;
                    }
                }
                break;
            }
            continue;
        }
        break;
    }
    finish_call(p, a, FP_OK, before, rhs_fail0, out0, &sm);
    return a->status;
}
