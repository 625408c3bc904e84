/* Thermal bending (flexfmu/loads/thermal.py eqs. H2, H3, H4).
 * par: kappa0 [1/m], eclipse (1/0), shadow radius [m], e1[3] (member axis in B), count, then per own
 * bending coordinate (index k, d_k[3], g_k [N m]), then the lag tau [s] (0: quasi-static).  inputs: the Sun
 * direction in N.  With a lag the row has 3 states, the curvature kappa_vec in B: d kappa / dt =
 * (kappa_qs - kappa) / tau (H4), and (H3) uses kappa.  A deploying row (dep >= 0): g_k / l(t). */
#include <math.h>

#include "fl_loads.h"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

/* the quasi-static curvature kappa_qs (H2) into kap[3]: 0 without a Sun direction or in eclipse */
static void quasi_static(const fl_ctx *c, const double *par, const double *u, double *kap) {
    kap[0] = kap[1] = kap[2] = 0.0;
    const double norm = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    if (!(isfinite(norm) && norm > 0.0)) return;
    const double sN[3] = {u[0] / norm, u[1] / norm, u[2] / norm};
    if (par[1] != 0.0 && fl_eclipsed(c->r_N, sN, par[2])) return;
    double sB[3];
    fl_to_B(c, sN, sB);
    const double *e1 = par + 3;
    const double se = sB[0] * e1[0] + sB[1] * e1[1] + sB[2] * e1[2];
    for (int a = 0; a < 3; a++) kap[a] = -par[0] * (sB[a] - se * e1[a]);
}

void fl_thermal_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc) {
    const double *par = env->dv + r->off_par;
    const int count = (int)par[6];
    if (7 + 5 * count + 1 > r->n_par) return;        /* checked by the packer; never past the data */
    double kap[3];
    quasi_static(c, par, u, kap);
    if (r->n_aux == 3) {                             /* lagged (H4): the states are the curvature */
        const double tau = par[7 + 5 * count];
        if (!c->aux) return;                         /* loads of another model: aux_dot is NaN */
        const double *k = c->aux + r->off_aux;
        double *kd = c->aux_dot + r->off_aux;
        for (int a = 0; a < 3; a++) {
            kd[a] = tau > 0.0 ? (kap[a] - k[a]) / tau : NAN;     /* the packer gives tau > 0 with states */
            kap[a] = k[a];
        }
    }
    if (kap[0] == 0.0 && kap[1] == 0.0 && kap[2] == 0.0) return;
    /* (H3) over the current length of a deploying member: g_k is int EI f'' dxi, divided by l(t) */
    const double il = r->dep >= 0 ? 1.0 / c->lens[r->dep] : 1.0;
    for (int i = 0; i < count; i++) {
        const double *row = par + 7 + 5 * i;
        const int k = (int)row[0];
        if (k < 0 || k >= c->n) continue;
        const double g = r->dep >= 0 ? row[4] * il : row[4];
        acc->Qneg[k] -= (kap[0] * row[1] + kap[1] * row[2] + kap[2] * row[3]) * g;
    }
}
