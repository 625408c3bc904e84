/* Magnetic torque of a residual dipole in a dipole field (flexfmu/loads/magnetic.py eqs. M1, M2).
 * par: B0 [T], R0 [m], the dipole's unit axis in N.  inputs: the dipole m [A m^2] in B. */
#include <math.h>

#include "fl_loads.h"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

void fl_magnetic_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc) {
    const double *par = env->dv + r->off_par;
    const double *a = par + 2;
    const double R = sqrt(c->r_N[0] * c->r_N[0] + c->r_N[1] * c->r_N[1] + c->r_N[2] * c->r_N[2]);
    const double rh[3] = {c->r_N[0] / R, c->r_N[1] / R, c->r_N[2] / R};
    const double k = par[0] * pow(par[1] / R, 3.0), ar = a[0] * rh[0] + a[1] * rh[1] + a[2] * rh[2];
    const double BN[3] = {k * (3.0 * ar * rh[0] - a[0]), k * (3.0 * ar * rh[1] - a[1]), k * (3.0 * ar * rh[2] - a[2])};
    double BB[3];
    fl_to_B(c, BN, BB);
    acc->couple[0] += u[1] * BB[2] - u[2] * BB[1];
    acc->couple[1] += u[2] * BB[0] - u[0] * BB[2];
    acc->couple[2] += u[0] * BB[1] - u[1] * BB[0];
}
