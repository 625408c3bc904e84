/* A thruster: thrust T u along d_B at a point (flexfmu/loads/thruster.py eq. T1).  One facet: the
 * direction in the normal slot, the thrust T [N] in the area slot.  inputs: the throttle u. */
#include "fl_loads.h"

void fl_thruster_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc) {
    const double *f = env->dv + r->off_facets;
    const double k = f[6] * u[0];
    const double F[3] = {k * f[3], k * f[4], k * f[5]};
    if (r->n_facets < 1) return;
    fl_facet_force(c, f, F, acc);
}
