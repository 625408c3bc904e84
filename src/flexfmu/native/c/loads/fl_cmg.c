/* A control moment gyro on the central body (flexfmu/loads/cmg.py eqs. G1-G4).
 * par: J Omega [N m s], the gimbal axis g[3] and the spin axis a0[3] at delta = 0 (B).
 * Prescribed (a row without states): inputs gimbal angle delta_e [rad] at epoch t_e, gimbal rate [rad/s],
 * t_e [s]: delta(t) = delta_e + rate (t - t_e).  Gimbal state (a row with 1 state, delta; fl_loads.c
 * FL_KINDS n_inputs_aux): input the rate u [rad/s], d delta/dt = u (eq. G4).
 * Couple: -rate g x h - omega x h, h = J Omega a(delta). */
#include <math.h>

#include "fl_loads.h"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

/* the couple of eq. G3 at gimbal angle delta and rate */
static void cmg_couple(const fl_ctx *c, const double *par, double delta, double rate, fl_acc *acc) {
    const double *g = par + 1, *a0 = par + 4;
    if (!isfinite(delta)) return;
    const double cd = cos(delta), sd = sin(delta);
    const double ga[3] = {g[1] * a0[2] - g[2] * a0[1], g[2] * a0[0] - g[0] * a0[2], g[0] * a0[1] - g[1] * a0[0]};
    const double h[3] = {par[0] * (cd * a0[0] + sd * ga[0]), par[0] * (cd * a0[1] + sd * ga[1]),
                         par[0] * (cd * a0[2] + sd * ga[2])};
    const double gh[3] = {g[1] * h[2] - g[2] * h[1], g[2] * h[0] - g[0] * h[2], g[0] * h[1] - g[1] * h[0]};
    const double *w = c->w;
    const double wh[3] = {w[1] * h[2] - w[2] * h[1], w[2] * h[0] - w[0] * h[2], w[0] * h[1] - w[1] * h[0]};
    for (int a = 0; a < 3; a++) acc->couple[a] += -rate * gh[a] - wh[a];
}

void fl_cmg_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc) {
    const double *par = env->dv + r->off_par;
    if (r->n_aux == 1) {                             /* the gimbal angle is the state, u[0] its rate */
        if (!c->aux) return;                         /* loads of another model: aux_dot is NaN */
        c->aux_dot[r->off_aux] = u[0];
        cmg_couple(c, par, c->aux[r->off_aux], u[0], acc);
        return;
    }
    cmg_couple(c, par, u[0] + u[1] * (c->t - u[2]), u[1], acc);
}
