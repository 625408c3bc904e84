/* Solar radiation pressure on flat facets (flexfmu/loads/srp.py eq. S1).
 * par: pressure P [N/m^2], specular rho_s, diffuse rho_d, eclipse (1/0), shadow radius [m].
 * inputs: the Sun direction in N (any length; zero: no pressure).  A deploying row's facets: area a l(t). */
#include <math.h>

#include "fl_loads.h"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

void fl_srp_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc) {
    const double *par = env->dv + r->off_par;
    const double P = par[0], rs = par[1], rd = par[2];
    const double norm = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    if (!(isfinite(norm) && norm > 0.0)) return;
    const double sN[3] = {u[0] / norm, u[1] / norm, u[2] / norm};
    if (par[3] != 0.0 && fl_eclipsed(c->r_N, sN, par[4])) return;
    double sB[3];
    fl_to_B(c, sN, sB);
    const int stride = fl_facet_stride(c, r);
    for (int j = 0; j < r->n_facets; j++) {
        const double *f = env->dv + r->off_facets + (int64_t)j * stride;
        double n[3] = {f[3], f[4], f[5]};
        double ct = n[0] * sB[0] + n[1] * sB[1] + n[2] * sB[2];
        if (ct < 0.0) {                 /* the lit side */
            n[0] = -n[0]; n[1] = -n[1]; n[2] = -n[2];
            ct = -ct;
        }
        const double k = -P * fl_facet_area(c, r, f) * ct, a = 1.0 - rs, b = 2.0 * (rs * ct + rd / 3.0);
        const double F[3] = {k * (a * sB[0] + b * n[0]), k * (a * sB[1] + b * n[1]), k * (a * sB[2] + b * n[2])};
        double rho[3];
        fl_facet_position(c, r, f, rho);
        fl_facet_force(c, f, rho, F, acc);
    }
}
