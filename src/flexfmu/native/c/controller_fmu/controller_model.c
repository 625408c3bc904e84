/* The sampled PD / LQR attitude controller of the native controller FMU (sfm.h): the pythonfmu
 * controller's variables and semantics (src/flexfmu/fmi/controller_slave.py) without Python.
 *
 * Inputs: the spacecraft's Euler-form state x (pitch, roll, yaw, each generalized coordinate,
 * their rates, wheel speeds: flexfmu.dynamics.linear.state_names) and the set points
 * pitch_ref, roll_ref, yaw_ref [rad].  Outputs torque_x/y/z [N.m].  law 0 off, 1 PD per axis
 * (kp_*, kd_*), 2 LQR: u = u_op - K (x - x_op - x_ref).  The LQR gain K, x_op and u_op are
 * computed at build time (flexfmu.fmi.native_small, the same Riccati design as the slave) and
 * compiled in: the weights q_angle, q_rate, q_modal, q_modal_rate and r_torque accept only the
 * values the gain was computed with (another value is refused at initialization, with the way
 * to rebuild).  torque_max > 0 saturates each axis; sample_period > 0 samples the inputs at the
 * first communication point at or after t0 + k Ts and holds the torque, 0 at every get.
 *
 * Constants: idata = [nx, n, fallback, vr of x[0] .. x[nx - 1]]; data = [K (3 x nx, row-major),
 * x_op (nx), u_op (3), the five built weights].  aux[0]: the sample counter k. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "sfm.h"

static const char *const NAMES[] = {"law", "kp_x", "kp_y", "kp_z", "kd_x", "kd_y", "kd_z", "q_angle", "q_rate",
                                    "q_modal", "q_modal_rate", "r_torque", "torque_max", "sample_period",
                                    "pitch_ref", "roll_ref", "yaw_ref", "torque_x", "torque_y", "torque_z"};
enum {
    LAW, KP_X, KP_Y, KP_Z, KD_X, KD_Y, KD_Z, Q_ANGLE, Q_RATE, Q_MODAL, Q_MODAL_RATE, R_TORQUE, TORQUE_MAX,
    SAMPLE_PERIOD, PITCH_REF, ROLL_REF, YAW_REF, TORQUE_X, N_NAMES = TORQUE_X + 3
};
#define N_WEIGHTS 5

static int nx_of(const sfm_desc *d) { return (int)d->idata[0]; }

int sfm_setup(sfm_inst *s) {
    const sfm_desc *d = s->d;
    if (d->n_idata < 3 || d->n_idata != 3 + d->idata[0] || d->n_aux < 1 ||
        d->n_data != 3 * (int64_t)d->idata[0] + d->idata[0] + 3 + N_WEIGHTS)
        return sfm_fail(s, SFM_ERROR, "the controller's tables have inconsistent sizes");
    for (int k = 0; k < N_NAMES; k++)
        if ((s->idx[k] = sfm_find(d, NAMES[k])) < 0) return sfm_fail(s, SFM_ERROR, "no variable %s", NAMES[k]);
    for (int i = 0; i < nx_of(d); i++)
        if (d->idata[3 + i] < 0 || d->idata[3 + i] >= d->n_vars || d->vars[d->idata[3 + i]].causality != SFM_INPUT)
            return sfm_fail(s, SFM_ERROR, "state input %d is not an input", i);
    return SFM_OK;
}

static double val(const sfm_inst *s, int k) { return s->v[s->idx[k]]; }

static void note_fallback(sfm_inst *s) {
    if (s->noted || !s->d->note[0]) return;
    s->noted = 1;
    sfm_logf(s, SFM_WARNING, "logStatusWarning", "%s", s->d->note);
}

/* the torque of the current inputs into u[3]; SFM_ERROR + msg (the slave's words) */
static int law(sfm_inst *s, double u[3]) {
    const sfm_desc *d = s->d;
    const int nx = nx_of(d), n = (int)d->idata[1];
    const double ref[3] = {val(s, PITCH_REF), val(s, ROLL_REF), val(s, YAW_REF)};
    const double lawv = val(s, LAW), lim = val(s, TORQUE_MAX);
    double x[512];
    char bad[SFM_MESSAGE_SIZE] = "";
    if (nx > 512) return sfm_fail(s, SFM_ERROR, "%d state inputs: at most 512", nx);
    for (int i = 0; i < nx; i++) x[i] = s->v[d->idata[3 + i]];
    for (int k = 0; k < d->n_vars; k++) {              /* every non-finite input, in value-reference order */
        size_t len = strlen(bad);
        if (d->vars[k].causality == SFM_INPUT && !isfinite(s->v[k]))
            snprintf(bad + len, sizeof bad - len, "%s%s", len ? ", " : "", d->vars[k].name);
    }
    if (bad[0]) return sfm_fail(s, SFM_ERROR, "non-finite input %s", bad);
    if (lawv == 0.0) {
        u[0] = u[1] = u[2] = 0.0;
    } else if (lawv == 1.0) {
        /* pitch about body x, roll about z, yaw about y: (pitch, roll, yaw) -> (x, z, y) */
        const double kp[3] = {val(s, KP_X), val(s, KP_Z), val(s, KP_Y)};
        const double kd[3] = {val(s, KD_X), val(s, KD_Z), val(s, KD_Y)};
        double tau[3];
        for (int a = 0; a < 3; a++) tau[a] = -kp[a] * (x[a] - ref[a]) - kd[a] * x[3 + n + a];
        u[0] = tau[0];
        u[1] = tau[2];
        u[2] = tau[1];
    } else if (lawv == 2.0) {
        const double *K = d->data, *x_op = d->data + 3 * nx, *u_op = x_op + nx;
        note_fallback(s);
        for (int r = 0; r < 3; r++) {
            double acc = 0.0;
            for (int i = 0; i < nx; i++) acc += K[r * nx + i] * (x[i] - x_op[i] - (i < 3 ? ref[i] : 0.0));
            u[r] = u_op[r] - acc;
        }
    } else {
        return sfm_fail(s, SFM_ERROR, "law = %.17g: must be 0, 1 or 2", lawv);
    }
    if (lim > 0.0)
        for (int a = 0; a < 3; a++) u[a] = u[a] < -lim ? -lim : (u[a] > lim ? lim : u[a]);
    return SFM_OK;
}

static int sample(sfm_inst *s) {
    double u[3];
    if (law(s, u) != SFM_OK) {
        char why[SFM_MESSAGE_SIZE];
        memcpy(why, s->msg, sizeof why);
        return sfm_fail(s, SFM_ERROR, "control law failed at t = %.9g s: %s", s->t, why);
    }
    for (int a = 0; a < 3; a++) s->v[s->idx[TORQUE_X + a]] = u[a];
    return SFM_OK;
}

int sfm_update(sfm_inst *s) {
    const double ts = val(s, SAMPLE_PERIOD);
    const double eps = 1e-9 * (fabs(s->t) > 1.0 ? fabs(s->t) : 1.0);
    if (ts <= 0.0) return sample(s);
    if (s->t >= s->t0 + s->aux[0] * ts - eps) {
        if (sample(s) != SFM_OK) return SFM_ERROR;
        s->aux[0] = floor((s->t - s->t0) / ts + 1e-9) + 1.0;
    }
    return SFM_OK;
}

int sfm_initialize(sfm_inst *s) {
    const double *built = s->d->data + 3 * nx_of(s->d) + nx_of(s->d) + 3;
    for (int k = LAW; k <= SAMPLE_PERIOD; k++)
        if (!isfinite(val(s, k))) return sfm_fail(s, SFM_ERROR, "parameter %s = %.17g must be finite", NAMES[k],
                                                  val(s, k));
    if (val(s, LAW) != 0.0 && val(s, LAW) != 1.0 && val(s, LAW) != 2.0)
        return sfm_fail(s, SFM_ERROR, "parameter law = %.17g: must be 0 (off), 1 (PD) or 2 (LQR)", val(s, LAW));
    if (val(s, SAMPLE_PERIOD) < 0.0)
        return sfm_fail(s, SFM_ERROR, "parameter sample_period = %.17g must be >= 0", val(s, SAMPLE_PERIOD));
    if (val(s, R_TORQUE) <= 0.0)
        return sfm_fail(s, SFM_ERROR, "parameter r_torque = %.17g must be > 0", val(s, R_TORQUE));
    for (int w = 0; w < N_WEIGHTS; w++)
        if (val(s, Q_ANGLE + w) != built[w])
            return sfm_fail(s, SFM_ERROR, "parameter %s = %.17g differs from the value the LQR gain of this native FMU "
                            "was computed with at build time (%.17g): rebuild the FMU with that weight "
                            "(flexfmu.fmi.native_small.build_native_controller_fmu(..., weights={\"%s\": %.17g})) or "
                            "use the pythonfmu controller FMU", NAMES[Q_ANGLE + w], val(s, Q_ANGLE + w), built[w],
                            NAMES[Q_ANGLE + w], val(s, Q_ANGLE + w));
    s->aux[0] = 0.0;
    s->t = s->t0;
    return sfm_update(s);
}

void sfm_preview(sfm_inst *s) {
    for (int a = 0; a < 3; a++) s->v[s->idx[TORQUE_X + a]] = 0.0;   /* the slave's held torque before any sample */
}

int sfm_step(sfm_inst *s, double dt) {
    (void)s;
    (void)dt;
    return SFM_OK;              /* the torque is sampled at the communication points (sfm_update) */
}
