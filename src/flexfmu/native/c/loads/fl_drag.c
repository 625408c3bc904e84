/* Aerodynamic drag on flat facets in an exponential atmosphere (flexfmu/loads/drag.py eqs. D1-D3).
 * par: C_D, reference altitude h0 [m], scale height H [m], body radius R0 [m].  inputs: rho0 [kg/m^3].
 * A deploying row's facets move with the deployment flow (fl_facet_velocity); with deploying members the CM
 * velocity relative to O_c includes theirs (fl_ctx.v_flow). */
#include <math.h>

#include "fl_loads.h"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

void fl_drag_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc) {
    const double *par = env->dv + r->off_par;
    const double rho = u[0] * exp(-(c->R - par[3] - par[1]) / par[2]);
    if (rho == 0.0) return;
    const int n = c->n, stride = fl_facet_stride(c, r);
    double v0[3];
    fl_to_B(c, c->v_N, v0);
    for (int a = 0; a < 3; a++) {           /* minus the velocity of the CM relative to O_c, S p' / M */
        double s = 0.0;
        for (int k = 0; k < n; k++) s += c->Sp[a * n + k] * c->pd[k];
        v0[a] -= s / c->M;
    }
    if (c->n_dep > 0)                       /* ... + its deployment flow (v_flow; none without deploying members) */
        for (int a = 0; a < 3; a++) v0[a] -= c->v_flow[a];
    for (int j = 0; j < r->n_facets; j++) {
        const double *f = env->dv + r->off_facets + (int64_t)j * stride;
        double rho_j[3], ve[3];
        fl_facet_position(c, r, f, rho_j);
        fl_facet_velocity(c, r, f, ve);
        const double d[3] = {rho_j[0] - c->rc[0], rho_j[1] - c->rc[1], rho_j[2] - c->rc[2]};
        const double *w = c->w;
        const double wxd[3] = {w[1] * d[2] - w[2] * d[1], w[2] * d[0] - w[0] * d[2], w[0] * d[1] - w[1] * d[0]};
        const double v[3] = {v0[0] + wxd[0] + ve[0], v0[1] + wxd[1] + ve[1], v0[2] + wxd[2] + ve[2]};
        const double speed = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        if (speed == 0.0) continue;
        const double proj = fabs(f[3] * v[0] + f[4] * v[1] + f[5] * v[2]) / speed;
        const double k = -0.5 * rho * par[0] * fl_facet_area(c, r, f) * proj * speed;
        const double F[3] = {k * v[0], k * v[1], k * v[2]};
        fl_facet_force(c, f, rho_j, F, acc);
    }
}
