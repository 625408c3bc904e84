/* A thruster: thrust T u along d_B at a point (flexfmu/loads/thruster.py eq. T1).  One facet: the
 * direction in the normal slot, the thrust T [N] in the area slot.  inputs: the throttle u.  With delta_v
 * the row has 3 states, dv_N: d(dv_N)/dt = C_NB F_B / M (eq. T2). */
#include "fl_loads.h"

void fl_thruster_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc) {
    const double *f = env->dv + r->off_facets;
    if (r->n_facets < 1) return;
    const double k = f[6] * u[0];
    const double F[3] = {k * f[3], k * f[4], k * f[5]};
    if (r->n_aux == 3 && c->aux_dot) {              /* C_NB = C_BN^T: dv_N[j] = sum_i C_BN[i][j] F[i] / M */
        double *dv = c->aux_dot + r->off_aux;
        for (int j = 0; j < 3; j++)
            dv[j] = (c->C_BN[j] * F[0] + c->C_BN[3 + j] * F[1] + c->C_BN[6 + j] * F[2]) / c->M;
    }
    double rho[3];
    fl_facet_position(c, r, f, rho);
    fl_facet_force(c, f, rho, F, acc);
}
