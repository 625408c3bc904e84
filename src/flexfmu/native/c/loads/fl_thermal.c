/* Quasi-static thermal bending (flexfmu/loads/thermal.py eqs. H2, H3).
 * par: kappa0 [1/m], eclipse (1/0), shadow radius [m], e1[3] (member axis in B), count, then per own
 * bending coordinate (index k, d_k[3], g_k [N m]).  inputs: the Sun direction in N. */
#include <math.h>

#include "fl_loads.h"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

void fl_thermal_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc) {
    const double *par = env->dv + r->off_par;
    const double norm = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    if (!(isfinite(norm) && norm > 0.0)) return;
    const double sN[3] = {u[0] / norm, u[1] / norm, u[2] / norm};
    if (par[1] != 0.0 && fl_eclipsed(c->r_N, sN, par[2])) return;
    double sB[3];
    fl_to_B(c, sN, sB);
    const double *e1 = par + 3;
    const double se = sB[0] * e1[0] + sB[1] * e1[1] + sB[2] * e1[2];
    const double kap[3] = {-par[0] * (sB[0] - se * e1[0]), -par[0] * (sB[1] - se * e1[1]),
                           -par[0] * (sB[2] - se * e1[2])};
    const int count = (int)par[6];
    for (int i = 0; i < count; i++) {
        const double *row = par + 7 + 5 * i;
        const int k = (int)row[0];
        if (k < 0 || k >= c->n || 12 + 5 * i > r->n_par) continue;     /* checked by the packer; never past the data */
        acc->Qneg[k] -= (kap[0] * row[1] + kap[1] * row[2] + kap[2] * row[3]) * row[4];
    }
}
