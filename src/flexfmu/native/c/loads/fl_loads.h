/* fl_loads: environment and actuator loads as generalized forces, inside the compiled right-hand side.
 *
 * C99, libc + libm only.  The readable reference and test oracle of every kind is its Python module
 * in flexfmu/loads/ (srp.py, drag.py, magnetic.py, thermal.py, thruster.py, cmg.py; the assembly in
 * envbase.py); tests/loads/ compare the two to 1e-12.
 *
 * A load acts through forces F_j [N] at facets j (rho_j = rho0_j + Phi_j p in B, area, unit normal),
 * a couple tau [N m], and direct generalized forces.  fl_apply, called by fc_rhs once the centre of
 * mass r_c and the modal first moments S are known, adds (flexfmu/loads/envbase.py eqs. L1, L2)
 *
 *     tau_cm = sum_j (rho_j - r_c) x F_j + tau,     Q_k = sum_j Phi_jk . F_j - S_k . (sum_j F_j) / M + Q_direct,k
 *
 * to the equations: it subtracts tau_cm from the angular sum A1 and Q from the stiffness forces K p,
 * the two terms the right-hand side subtracts.
 *
 * Auxiliary states (a thermal lag's curvature, a thruster's delta-v: flexfmu/dynamics/layout.py, the
 * loads' modules' aux_states): the last n_aux components of the state, x = [q | w | p | p_dot | wheels |
 * aux].  A load row owns n_aux of them from off_aux (within aux); its kind reads them at c->aux + off_aux
 * and writes their derivatives at c->aux_dot + off_aux (aux_dot is never NULL when n_aux > 0).  A row's
 * input count follows from them: its kind's n_inputs without states, n_inputs_aux with (fl_kind; a CMG with
 * its gimbal angle as a state takes only the gimbal rate).
 *
 * ------------------------------------------------------------------ data (flexfmu.loads.registry.Environment.packed)
 *   int32_t iv[n_ints]:   an fl_header, then n_loads fl_row;
 *   double  dv[n_doubles]: per load its facets (FL_FACET_HEAD + 3 n doubles each: rho0[3], normal[3], area,
 *                          Phi[3][n] row-major) and its parameters (layout: the kind's C file and module PAR);
 *                          then the deployment-flow table at off_flow (n_dep rows, below).
 * Its own magic and version: the loads data is separate from the model's data block (flexcore.h).
 *
 * Loads on a deploying member (version 3; flexfmu/loads/envbase.py, docs/model.md "Loads on a deploying
 * member"): a row with dep >= 0 (the member's index among the model's deploying members, fc_model.deps) follows
 * its current length l = lens[dep], l' = lens[n_dep + dep].  Its facets are probes at a fraction of the current
 * length: FL_FACET_HEAD + 3 n + FL_DEP_FACET_EXTRA + 3 n doubles each, rho0 = the root r, area a per metre of
 * deployed length [m^2/m], Phi at xi, then xi, e1[3], dPhi/dxi[3][n]:
 *     rho = r + xi l e1 + Phi p,  A = a l,  v_B = Phi p' + l' e1 + xi' dPhi p,  xi' = l' (1 - xi) / l.
 * A thermal row with dep >= 0 divides its g_k by l (eq. H3 over the current length).  A row with dep = -1 is
 * a fixed-length one (every load before version 3).
 * The deployment-flow table (envbase.flow_table): per deploying member FL_FLOW_HEAD + 3 n doubles mu, r - s[3],
 * e1[3], Phibar[3][n]; fl_apply makes of it the deployment part of the CM velocity relative to O_c,
 *     v_flow = sum_d mu l' (r - s + l e1 + Phibar p) / M       (fl_ctx.v_flow; drag's eq. D2).
 *
 * The environment of an evaluation (fl_env) is caller-owned: the loads data, the inputs u (sun direction,
 * density, throttle, dipole: flexfmu.loads.registry.Environment.input_names), and the orbit state of the
 * centre of mass at the current time (propagate.c fills theta and R at every right-hand side).
 * Units: SI; N is the perifocal inertial frame (flexfmu/orbit.py), vectors in B unless named _N.
 */
#ifndef FL_LOADS_H
#define FL_LOADS_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32)
#define FL_API __declspec(dllexport)
#else
#define FL_API __attribute__((visibility("default")))
#endif

#define FL_MAGIC 0x4C464C46      /* "FLFL" read as a little-endian int32 */
#define FL_VERSION 3
#define FL_FACET_HEAD 7          /* rho0[3], normal[3], area; then Phi[3][n] */
#define FL_DEP_FACET_EXTRA 4     /* a deploying facet's xi, e1[3] after Phi; then dPhi[3][n] */
#define FL_FLOW_HEAD 7           /* a flow row's mu, r - s[3], e1[3]; then Phibar[3][n] */

typedef struct fl_header {
    int32_t magic, version, header_ints, n_ints, n_doubles;
    int32_t n;                   /* generalized coordinates of the model */
    int32_t n_loads;
    int32_t n_inputs;
    int32_t n_aux;               /* auxiliary states of the loads (the model's, fc_model.n_aux) */
    int32_t n_dep;               /* deploying members of the model (fc_model.n_dep; version 3) */
    int32_t off_flow;            /* doubles: the deployment-flow table, n_dep rows */
} fl_header;

typedef struct fl_row {
    int32_t kind;                /* index into the registry FL_KINDS (fl_loads.c) */
    int32_t n_facets;
    int32_t off_facets;          /* doubles */
    int32_t n_par;
    int32_t off_par;             /* doubles */
    int32_t off_input;           /* index of its first input in fl_env.u */
    int32_t n_aux;               /* its auxiliary states */
    int32_t off_aux;             /* index of its first one within the aux block */
    int32_t dep;                 /* the deploying member it acts on (-1: a fixed-length member or Bc; version 3) */
} fl_row;

/* The environment of the evaluations (caller-owned; fl_init fills the first part). */
typedef struct fl_env {
    const int32_t *iv;
    const double *dv;
    const fl_header *h;
    const fl_row *rows;
    double *u;                   /* h->n_inputs inputs, caller-owned (FMU inputs, schedules) */
    double mu_over_h, e;         /* orbit constants: v_N = mu / h (-sin theta, e + cos theta, 0) */
    double theta, R;             /* true anomaly [rad] and radius [m] of the CM at the current time */
} fl_env;

/* One evaluation, as the kinds see it. */
typedef struct fl_ctx {
    double t;
    int n;
    const double *p, *pd, *w;    /* state: coordinates, rates, omega_BN_B */
    double C_BN[9];              /* row-major: v_B = C_BN v_N */
    double r_N[3], v_N[3], R;    /* CM position and velocity in N */
    const double *rc;            /* CM in B [m] */
    const double *Sp;            /* 3 x n (row-major): S = sum m Psi */
    double M;                    /* total mass [kg] */
    const double *aux;           /* the state's aux block (n_aux) */
    double *aux_dot;             /* its derivative, written by the kinds with states */
    int n_dep;                   /* deploying members; lens[3 n_dep]: l, l_dot, l_ddot (NULL when 0) */
    const double *lens;
    double v_flow[3];            /* the deployment part of the CM velocity relative to O_c (0 without) */
} fl_ctx;

/* Sums of the evaluation. */
typedef struct fl_acc {
    double F[3], tau_O[3], couple[3];
    double *Qneg;                /* n: the stiffness forces K p, from which Q is subtracted */
} fl_acc;

/* One kind: add its forces, couples and generalized forces for load row r with inputs u. */
typedef void (*fl_apply_fn)(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc);
typedef struct fl_kind {
    const char *name;            /* the Python module's KIND */
    int n_inputs;                /* the inputs of a row without states */
    int n_aux;                   /* the states of a load of this kind that has them (a row has 0 or n_aux) */
    int n_inputs_aux;            /* the inputs of a row with them (a CMG's gimbal state: its rate only) */
    fl_apply_fn apply;
} fl_kind;

/* Check the data and fill the first part of *env (u is kept).  FL_OK (0) or 1 with a message in err. */
FL_API int fl_init(fl_env *env, const int32_t *iv, int64_t n_ints, const double *dv, int64_t n_doubles,
                   double *u, char *err, int err_len);
/* Registry index of a kind name, or -1. */
FL_API int fl_kind_index(const char *name);
FL_API int fl_sizeof_env(void);
/* Add the loads of env at (t, x) to the angular sum A1[3] and the stiffness forces Kp[n] (see above), and
 * write the derivatives of the n_aux auxiliary states aux into aux_dot (NaN if the loads' n_aux differs).
 * lens: the n_dep deploying members' l[n_dep], l_dot[n_dep], l_ddot[n_dep] at t (NULL when n_dep = 0); loads
 * packed for another number of deploying members make every generalized force and torque NaN (no silent
 * lengths). */
void fl_apply(const fl_env *env, int n, double t, const double *x, const double *rc, const double *Sp, double M,
              double *A1, double *Kp, int n_aux, const double *aux, double *aux_dot, const double *lens, int n_dep);

/* helpers of the kinds (fl_loads.c); r is the facet's row (its dep: fixed or at a fraction of l) */
/* doubles per facet of row r */
int fl_facet_stride(const fl_ctx *c, const fl_row *r);
/* a force F [N] (B) at facet f at the position rho[3] (fl_facet_position) */
void fl_facet_force(const fl_ctx *c, const double *facet, const double *rho, const double *F, fl_acc *acc);
/* the facet's position into rho[3]: rho0 + Phi p, + xi l e1 on a deploying member */
void fl_facet_position(const fl_ctx *c, const fl_row *r, const double *facet, double *rho);
/* the facet's area [m^2]: fixed, or a l on a deploying member */
double fl_facet_area(const fl_ctx *c, const fl_row *r, const double *facet);
/* the facet's velocity relative to B into v[3]: Phi p_dot, + l' e1 + xi' dPhi p on a deploying member */
void fl_facet_velocity(const fl_ctx *c, const fl_row *r, const double *facet, double *v);
/* 1 when r_N is in the cylindrical shadow of radius along the unit Sun direction s_N */
int fl_eclipsed(const double *r_N, const double *s_N, double radius);
/* v_B = C_BN v_N */
void fl_to_B(const fl_ctx *c, const double *v_N, double *v_B);

/* the kinds: one C file each (fl_<kind>.c, an fl_apply_fn), listed in the registry FL_KINDS of fl_loads.c */

#ifdef __cplusplus
}
#endif
#endif
