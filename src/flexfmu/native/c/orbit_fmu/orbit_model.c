/* The Keplerian orbit of the native orbit FMU (sfm.h): the pythonfmu orbit FMU's variables
 * (src/flexfmu/fmi/orbit_slave.py) computed as flexfmu.orbit.KeplerOrbit does, operation for
 * operation (state_scalar, _solve_kepler_scalar: Markley's starter, his fifth-order correction,
 * a Newton polish; Python's x**3 is pow(x, 3.0)), so that both FMUs agree to round-off.
 *
 * Parameters: period [s] or semi_major_axis [m] (> 0 takes precedence), eccentricity,
 * true_anomaly0 [rad], mu [m3/s2].  Outputs at the communication points: theta (unwrapped)
 * [rad], theta_dot [rad/s], theta_ddot [rad/s2], R [m], mu_over_R3 [1/s2], the perifocal
 * position r_x/y/z [m] and velocity v_x/y/z [m/s].  aux: the derived constants (n, p, h, M0,
 * beta, 1 - beta, mu e / h, a) of the initialized orbit. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "sfm.h"

static const char *const PARAMS[] = {"period", "semi_major_axis", "eccentricity", "true_anomaly0", "mu"};
static const char *const OUTPUTS[] = {"theta", "theta_dot", "theta_ddot", "R", "mu_over_R3", "r_x", "r_y", "r_z",
                                      "v_x", "v_y", "v_z"};
enum { P_PERIOD, P_A, P_E, P_NU0, P_MU, N_PARAMS };
enum { N_OUTPUTS = 11 };
enum { A_N, A_P, A_H, A_M0, A_BETA, A_OMB, A_MUHE, A_A, N_AUX };

#define TWO_PI (2.0 * 3.14159265358979323846)
#define PI 3.14159265358979323846

int sfm_setup(sfm_inst *s) {
    if (s->d->n_aux < N_AUX) return sfm_fail(s, SFM_ERROR, "n_aux = %d < %d", (int)s->d->n_aux, N_AUX);
    for (int k = 0; k < N_PARAMS; k++)
        if ((s->idx[k] = sfm_find(s->d, PARAMS[k])) < 0) return sfm_fail(s, SFM_ERROR, "no variable %s", PARAMS[k]);
    for (int k = 0; k < N_OUTPUTS; k++)
        if ((s->idx[N_PARAMS + k] = sfm_find(s->d, OUTPUTS[k])) < 0)
            return sfm_fail(s, SFM_ERROR, "no variable %s", OUTPUTS[k]);
    return SFM_OK;
}

static double par(const sfm_inst *s, int k) { return s->v[s->idx[k]]; }

/* KeplerOrbit's validation (orbit._element_problems and from_period); SFM_ERROR + msg */
static int elements(sfm_inst *s, double *a_out) {
    const double T = par(s, P_PERIOD), a_set = par(s, P_A), e = par(s, P_E), nu0 = par(s, P_NU0), mu = par(s, P_MU);
    double a;
    size_t len;
    s->msg[0] = '\0';
    if (a_set > 0.0) {
        a = a_set;
    } else {
        if (!(isfinite(T) && T > 0.0)) return sfm_fail(s, SFM_ERROR, "period must be finite and > 0 s, got %.17g", T);
        if (!(isfinite(mu) && mu > 0.0))
            return sfm_fail(s, SFM_ERROR, "gravitational parameter mu must be finite and > 0 m^3/s^2, got %.17g", mu);
        a = pow(mu * (T / TWO_PI) * (T / TWO_PI), 1.0 / 3.0);
    }
#define PROBLEM(...) \
    do { \
        len = strlen(s->msg); \
        snprintf(s->msg + len, sizeof s->msg - len, "%s", len ? "; " : "invalid KeplerOrbit: "); \
        len = strlen(s->msg); \
        snprintf(s->msg + len, sizeof s->msg - len, __VA_ARGS__); \
    } while (0)
    if (!(isfinite(a) && a > 0.0)) PROBLEM("semi-major axis a must be finite and > 0 m, got %.17g", a);
    if (!(e >= 0.0 && e < 1.0)) PROBLEM("eccentricity e must satisfy 0 <= e < 1, got %.17g", e);
    if (!isfinite(nu0)) PROBLEM("true anomaly nu0 must be finite (rad), got %.17g", nu0);
    if (!(isfinite(mu) && mu > 0.0)) PROBLEM("gravitational parameter mu must be finite and > 0 m^3/s^2, got %.17g", mu);
#undef PROBLEM
    *a_out = a;
    return s->msg[0] ? SFM_ERROR : SFM_OK;
}

/* the derived constants of KeplerOrbit.__post_init__ into c[N_AUX] */
static void derive(double a, double e, double nu0, double mu, double *c) {
    const double n = sqrt(mu / pow(a, 3.0)), p = a * ((1.0 - e) * (1.0 + e)), h = sqrt(mu * p);
    const double sq = sqrt((1.0 - e) * (1.0 + e));
    const double beta = e / (1.0 + sq), omb = ((1.0 - e) + sq) / (1.0 + sq);
    /* mean_from_true: E = nu - 2 atan2(beta sin nu, omb + 2 beta cos^2(nu / 2)), M = E - e sin E */
    const double ch = cos(0.5 * nu0);
    const double E0 = nu0 - 2.0 * atan2(beta * sin(nu0), omb + 2.0 * beta * ch * ch);
    c[A_N] = n;
    c[A_P] = p;
    c[A_H] = h;
    c[A_M0] = E0 - e * sin(E0);
    c[A_BETA] = beta;
    c[A_OMB] = omb;
    c[A_MUHE] = mu / h * e;
    c[A_A] = a;
}

/* _solve_kepler_scalar (orbit.py) */
static double solve_kepler(double M, double e) {
    const double mk_a = 3.0 * PI * PI / (PI * PI - 6.0), mk_b = 1.6 * PI / (PI * PI - 6.0);
    const double k = rint(M / TWO_PI);          /* Python's round: ties to even, as rint */
    const double xs = M - k * TWO_PI, x = xs < 0.0 ? -xs : xs;
    const double alpha = mk_a + mk_b * (PI - x) / (1.0 + e);
    const double d = 3.0 * (1.0 - e) + alpha * e;
    const double q = 2.0 * alpha * d * (1.0 - e) - x * x;
    const double r = 3.0 * alpha * d * (d - 1.0 + e) * x + pow(x, 3.0);
    const double w = pow(fabs(r) + sqrt(fmax(pow(q, 3.0) + r * r, 0.0)), 2.0 / 3.0);
    double E = (2.0 * r * w / (w * w + w * q + q * q) + x) / d;
    const double f2 = e * sin(E), f3 = e * cos(E), f0 = E - f2 - x, f1 = 1.0 - f3;
    const double d3 = -f0 / (f1 - 0.5 * f0 * f2 / f1);
    const double d4 = -f0 / (f1 + 0.5 * d3 * f2 + d3 * d3 * f3 / 6.0);
    const double d5 = -f0 / (f1 + 0.5 * d4 * f2 + d4 * d4 * f3 / 6.0 - pow(d4, 3.0) * f2 / 24.0);
    const double tol = 2.0 * DBL_EPSILON * (1.0 + x);
    E = E + d5;
    for (int i = 0; i < 8; i++) {
        const double f = E - e * sin(E) - x;
        if (fabs(f) <= tol) break;
        E -= f / (1.0 - e * cos(E));
    }
    return copysign(E, xs) + k * TWO_PI;
}

/* the outputs at t (KeplerOrbit.state_scalar, OrbitSlave._evaluate) into y[N_OUTPUTS] */
static void evaluate(const double *c, double e, double mu, double t, double *y) {
    const double M = c[A_M0] + c[A_N] * t;
    double theta, thd, thdd, R, n2, cs, sn, vh;
    if (e == 0.0) {
        theta = M;
        thd = c[A_H] / (c[A_P] * c[A_P]);
        thdd = 0.0;
        R = c[A_P];
        n2 = mu / pow(c[A_P], 3.0);
    } else {
        const double E = solve_kepler(M, e), sh = sin(0.5 * E);
        theta = E + 2.0 * atan2(c[A_BETA] * sin(E), c[A_OMB] + 2.0 * c[A_BETA] * sh * sh);
        R = c[A_P] / (1.0 + e * cos(theta));
        thd = c[A_H] / (R * R);
        thdd = -2.0 * (c[A_MUHE] * sin(theta)) * thd / R;
        n2 = mu / pow(R, 3.0);
    }
    cs = cos(theta);
    sn = sin(theta);
    vh = mu / c[A_H];
    y[0] = theta;
    y[1] = thd;
    y[2] = thdd;
    y[3] = R;
    y[4] = n2;
    y[5] = R * cs;
    y[6] = R * sn;
    y[7] = 0.0;
    y[8] = -vh * sn;
    y[9] = vh * (e + cs);
    y[10] = 0.0;
}

static void store(sfm_inst *s, const double *y) {
    for (int k = 0; k < N_OUTPUTS; k++) s->v[s->idx[N_PARAMS + k]] = y[k];
}

int sfm_initialize(sfm_inst *s) {
    double a, y[N_OUTPUTS];
    if (elements(s, &a) != SFM_OK) return SFM_ERROR;
    derive(a, par(s, P_E), par(s, P_NU0), par(s, P_MU), s->aux);
    evaluate(s->aux, par(s, P_E), par(s, P_MU), s->t, y);
    store(s, y);
    return SFM_OK;
}

void sfm_preview(sfm_inst *s) {
    double a, c[N_AUX], y[N_OUTPUTS];
    if (elements(s, &a) != SFM_OK) {
        for (int k = 0; k < N_OUTPUTS; k++) y[k] = NAN;     /* reported by fmi2ExitInitializationMode */
    } else {
        derive(a, par(s, P_E), par(s, P_NU0), par(s, P_MU), c);
        evaluate(c, par(s, P_E), par(s, P_MU), s->t, y);
    }
    store(s, y);
}

int sfm_update(sfm_inst *s) {
    (void)s;
    return SFM_OK;              /* the outputs are those of the last communication point */
}

int sfm_step(sfm_inst *s, double dt) {
    double y[N_OUTPUTS];
    evaluate(s->aux, par(s, P_E), par(s, P_MU), s->t + dt, y);
    store(s, y);
    return SFM_OK;
}
