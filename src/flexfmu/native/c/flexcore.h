/* flexcore: the compiled right-hand side and outputs of flexfmu's equations of motion.
 *
 * C99, libc + libm only (no Python.h), so the same source compiles into the
 * Python package (loaded through ctypes) and into native FMUs.
 *
 * The physics is exactly that of flexfmu.dynamics.eom.evaluate (Kane's
 * equations over the quadrature points of a tree of flexible members, with
 * deployment mass flow, hinges, sliders, wheels and gravity gradient) and the
 * outputs those of flexfmu.dynamics.outputs.evaluate_outputs; these Python
 * functions stay the readable reference and the test oracle
 * (tests/native/test_native_rhs.py, test_native_outputs.py).
 *
 * ------------------------------------------------------------------ data block
 * Python (flexfmu.native.block) packs a SystemModel into two flat arrays:
 *
 *   int32_t iv[n_ints]      starts with an fc_header; then the group rows
 *                           (fc_group), the deploying-member rows (fc_dep),
 *                           local coordinate lists, the wheel modes and the
 *                           index tables of the outputs;
 *   double  dv[n_doubles]   every numeric table, at the offsets the header
 *                           and the rows give (offsets count elements, not bytes).
 *
 * Every field of the three row types is an int32_t, so a row is read by
 * casting the int array; FC_LAYOUT_FIELDS spells the field order and Python
 * checks its own packing order against it when it loads the library.
 * fc_model_init checks the magic, the version and that every table lies
 * inside the block before anything is computed.
 *
 * Points are grouped by the coordinates their shapes involve ("local"
 * coordinates, loc[k] indices into p), so every inner loop runs over k (a
 * member's own and its ancestors' coordinates), not over n:
 *
 *   FC_GROUP_GRAM    fixed-geometry points with a second-order field
 *                    rho = r0 + A p + 1/2 H[p, p] (H symmetric in its last two
 *                    indices).  Per point, every component rho_a, v_a, b_a and
 *                    Psi_ac is a dot product of the point's feature vector
 *                    F = [r0_a, nonzero A_ac, nonzero H_acd (c <= d)] with a
 *                    coefficient vector that depends only on (p, p_dot); so
 *                    every sum over the points is a bilinear form of the
 *                    group's Gram matrix sum m F F^T, precomputed, and the
 *                    cost does not depend on the number of points.
 *   FC_GROUP_POINTS  the same points, per-point loop (any H; the packer's
 *                    fallback when H is not symmetric).
 *   FC_GROUP_DGRAM   the points of a deploying member, the same way: their
 *                    extrusion kinematics (docs/model.md eqs. 9-12) are dot
 *                    products of per-point features (r0, Phi, (1 - xi) Phi',
 *                    (1 - xi)^2 Phi'', xi, G, ...) with coefficients that depend
 *                    on (l, l_dot, l_ddot, p, p_dot) only.
 *   FC_GROUP_LINEAR  fixed-geometry points with a linear field rho = r0 + A p:
 *                    every sum over the points is a polynomial in (p, p_dot)
 *                    whose coefficients (the group's moments) are precomputed,
 *                    so the cost does not depend on the number of points.
 *   FC_GROUP_DEPLOY  points of a deploying member at fixed length fractions xi,
 *                    per-point loop (the packer's fallback).
 *
 * Points rigid in B (the central body, ...) enter only through their first
 * and second moments (header off_S_rigid, off_P_rigid).
 *
 * Units: SI throughout, vectors in the body frame B.
 */
#ifndef FLEXCORE_H
#define FLEXCORE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32)
#define FC_API __declspec(dllexport)
#else
#define FC_API __attribute__((visibility("default")))
#endif

#define FC_MAGIC 0x43584C46      /* "FLXC" read as a little-endian int32 */
#define FC_VERSION 4

enum { FC_GROUP_POINTS = 0, FC_GROUP_LINEAR = 1, FC_GROUP_DEPLOY = 2, FC_GROUP_GRAM = 3, FC_GROUP_DGRAM = 4 };

/* Feature kinds of GRAM and DGRAM groups (fc_group.off_feat_i).  Own features of component a:
 * R0 r0_a, A A_ac, H H_acd (GRAM), DA (1 - xi) dA_ac, DDA (1 - xi)^2 ddA_ac (DGRAM); shared
 * features (DGRAM, block 3, entering component a times e1_a): ONE, XI, G, DG (1 - xi) dG,
 * DDG (1 - xi)^2 ddG.  Pair features (H, G, DG, DDG) have c <= d and hold X_cd + X_dc for c < d. */
enum {
    FC_FEAT_R0 = 0, FC_FEAT_A = 1, FC_FEAT_H = 2, FC_FEAT_DA = 3, FC_FEAT_DDA = 4,
    FC_FEAT_ONE = 5, FC_FEAT_XI = 6, FC_FEAT_G = 7, FC_FEAT_DG = 8, FC_FEAT_DDG = 9
};

/* return codes */
enum {
    FC_OK = 0,
    FC_ERR_BLOCK = 1,      /* the data block is malformed (message from fc_model_init) */
    FC_ERR_SINGULAR = 2,   /* the mass matrix is singular: x_dot is NaN */
    FC_ERR_WORK = 3        /* the work buffer is too small */
};

/* Layout header, at iv[0].  Offsets *_i index the int array, the others the double array. */
typedef struct fc_header {
    int32_t magic;          /* FC_MAGIC */
    int32_t version;        /* FC_VERSION */
    int32_t header_ints;    /* sizeof(fc_header) / 4 */
    int32_t n_ints;         /* length of the int array */
    int32_t n_doubles;      /* length of the double array */
    int32_t n;              /* generalized coordinates p */
    int32_t n_wheels;
    int32_t n_points;       /* quadrature points represented (information only) */
    int32_t n_groups;
    int32_t n_dep;          /* deploying members */
    int32_t gravity;        /* 1: gravity-gradient torque and forces */
    int32_t k_max;          /* largest local coordinate count of a group or member */
    int32_t off_groups_i;   /* n_groups fc_group rows */
    int32_t off_deps_i;     /* n_dep fc_dep rows */
    int32_t off_wheel_mode_i; /* n_wheels ints: 1 torque mode, 0 speed mode */
    int32_t off_mass;       /* 1: total mass M [kg] */
    int32_t off_Ic;         /* 9: rigid central-body inertia about its CM [kg m^2], row-major */
    int32_t off_K;          /* n*n: stiffness of fixed-length members and joints */
    int32_t off_D;          /* n*n: damping */
    int32_t off_S_rigid;    /* 3: first moment of the points rigid in B [kg m] */
    int32_t off_P_rigid;    /* 9: their second moment sum m rho rho^T [kg m^2] */
    int32_t off_wheel_axes; /* 3*n_wheels: unit spin axes in B */
    int32_t off_wheel_J;    /* n_wheels: spin inertias [kg m^2] */
    /* outputs (fc_outputs) */
    int32_t n_outputs;      /* outputs in flexfmu.dynamics.outputs.output_names order */
    int32_t n_tips;         /* tip deflections tip = v . p */
    int32_t off_tips;       /* n_tips*n: the selection vectors v */
    int32_t n_lens;         /* member-length outputs */
    int32_t off_lens_i;     /* n_lens: deploying-member index, or -1 (fixed length) */
    int32_t off_lens;       /* n_lens: fixed lengths [m] */
    int32_t n_probes;       /* points whose specific force is an output */
    int32_t probes_H;       /* 1: probes carry a second-order field */
    int32_t off_probes_i;   /* per probe (k, off_loc_i, off_data): its k local coordinates (ints at
                               off_loc_i) and doubles rho0[3], Phi[3][k], then H[3][k][k] when probes_H */
    /* hinges (version 2): the fixed-geometry groups and the probes are tables over the field
       coordinates u (n_u = n + n_joint of them): u = p except, for the j-th hinge coordinate
       k = iv[off_joint_i + j], u[k] = sin p_k and u[n + j] = 1 - cos p_k, so that a hinge is an
       exact rotation (docs/model.md "Joints").  Deploying groups and K, D stay over p. */
    int32_t n_u;
    int32_t n_joint;
    int32_t off_joint_i;    /* n_joint ints: the hinge coordinates, indices into p */
    /* auxiliary states of the loads (version 4): the last n_aux components of the state, after the wheels
       (flexfmu/dynamics/layout.py aux); their derivatives come from the loads (fc_inputs.env; held without),
       their values are the last n_aux outputs */
    int32_t n_aux;
} fc_header;

/* One point group.  Per-point tables are point-major and contiguous:
 * r0[N][3], A[N][3][k], H[N][3][k][k].  Unused offsets are -1. */
typedef struct fc_group {
    int32_t kind;           /* FC_GROUP_* */
    int32_t k;              /* local coordinates */
    int32_t N;              /* points */
    int32_t member;         /* FC_GROUP_DEPLOY, DGRAM: deploying-member index, else -1 */
    int32_t off_loc_i;      /* k ints: global coordinate index of each local one */
    int32_t off_m;          /* N: mass [kg]; DEPLOY: mu w [kg/m] (mass = mu w l(t)) */
    int32_t off_r0;         /* N*3: undeformed position; DEPLOY: root + lateral offset */
    int32_t off_A;          /* N*3*k: first-order shapes Phi; DEPLOY: Phi(xi) */
    int32_t off_H;          /* POINTS: N*3*k*k second-order shapes */
    int32_t off_xi;         /* DEPLOY: N length fractions */
    int32_t off_dA;         /* DEPLOY: N*3*k dPhi/dxi */
    int32_t off_ddA;        /* DEPLOY: N*3*k d2Phi/dxi2 */
    int32_t off_G;          /* DEPLOY: N*k*k foreshortening integrals G(xi), or -1 (no stiffening) */
    int32_t off_dG;         /* DEPLOY: N*k*k dG/dxi */
    int32_t off_ddG;        /* DEPLOY: N*k*k d2G/dxi2 */
    int32_t off_mom;        /* LINEAR: moments Sm[3] Pm0[3][3] SA[3][k] R[3][3][k] MAA[3k][3k] MApp[k][k]
                               (Sm = sum m r0, Pm0 = sum m r0 r0^T, SA = sum m A,
                               R[a][b][c] = sum m r0_a A_bc, MAA[a k + c][b k + d] = sum m A_ac A_bd,
                               MApp = sum m A^T A);
                               GRAM, DGRAM: f1[nf] = sum w F, Gram[nf][nf] = sum w F F^T (weights w:
                               the masses; DGRAM mu w_quadrature, the mass being l times that),
                               beta_scale[n_beta] */
    int32_t nf;             /* GRAM, DGRAM (so below): features */
    int32_t n_psi;          /* entries (a, c) where Psi can be nonzero */
    int32_t n_beta;         /* terms of all Psi entries */
    int32_t n_pairs;        /* terms of M_pp: products of two Psi terms of entries (a, c), (a, d), c <= d */
    int32_t off_feat_i;     /* block starts b[5] (the features of component a are b[a] .. b[a+1]-1, the
                               shared ones b[3] .. b[4]-1), then per feature (a, kind, c, d), a = 3 for
                               shared features, kind FC_FEAT_* */
    int32_t off_psi_i;      /* per Psi entry (a, c, first term, terms), then per term (feature, d, inv_l):
                               Psi_ac = sum of beta_scale (d < 0 ? 1 : p_d) (inv_l ? 1 / l : 1) F[feature] */
    int32_t off_pairs_i;    /* per M_pp term (term1, term2, f1 nf + f2, c k + d):
                               M_pp[c][d] += coef1 coef2 Gram[f1][f2] */
} fc_group;

/* One deploying member (uniform, on the rigid central body). */
typedef struct fc_dep {
    int32_t k;              /* its own coordinates */
    int32_t off_loc_i;      /* k ints */
    int32_t has_profile;    /* 0: fixed length */
    int32_t has_accel;      /* 1: trapezoidal velocity profile, 0: constant velocity */
    int32_t off_par;        /* FC_DEP_NPAR doubles, see FC_DEP_* below */
    int32_t off_Khat;       /* k*k: K = K_hat / l^3 */
    int32_t off_Dhat;       /* k*k: D = D_hat / l */
} fc_dep;

/* parameters of a deploying member, at dv[off_par + FC_DEP_*] */
enum {
    FC_DEP_MU = 0,          /* mass per length [kg/m] */
    FC_DEP_L = 1,           /* full material length [m] */
    FC_DEP_FIXED = 2,       /* length without profile [m] */
    FC_DEP_FROM = 3, FC_DEP_TO = 4, FC_DEP_START = 5, FC_DEP_DURATION = 6, FC_DEP_ACCEL = 7,
    FC_DEP_ROOT = 8,        /* 3: root position in B [m] */
    FC_DEP_E1 = 11,         /* 3: axis in B */
    FC_DEP_STOW_C = 14,     /* 3: sum_o w_o (s + off_o): stowed first moment per kg, s the stowage point */
    FC_DEP_STOW_P = 17,     /* 9: sum_o w_o (s + off_o)(s + off_o)^T per kg */
    FC_DEP_CHAN_LEN = 26,   /* channel length d = |root - s| [m]: the stack holds mu (L - d - l) */
    FC_DEP_CHAN_U = 27,     /* 3: (root - s) / d, the channel material's direction of motion (0 if d = 0) */
    FC_DEP_CHAN_C = 30,     /* 3: the channel material's first moment per kg (its centroid) */
    FC_DEP_CHAN_P = 33,     /* 9: its second moment per kg */
    FC_DEP_NPAR = 42
};

/* The field order of the rows above, checked by the Python packer. */
#define FC_LAYOUT_FIELDS \
    "header:magic,version,header_ints,n_ints,n_doubles,n,n_wheels,n_points,n_groups,n_dep,gravity,k_max," \
    "off_groups_i,off_deps_i,off_wheel_mode_i,off_mass,off_Ic,off_K,off_D,off_S_rigid,off_P_rigid," \
    "off_wheel_axes,off_wheel_J,n_outputs,n_tips,off_tips,n_lens,off_lens_i,off_lens,n_probes,probes_H,off_probes_i," \
    "n_u,n_joint,off_joint_i,n_aux;" \
    "group:kind,k,N,member,off_loc_i,off_m,off_r0,off_A,off_H,off_xi,off_dA,off_ddA,off_G,off_dG,off_ddG,off_mom," \
    "nf,n_psi,n_beta,n_pairs,off_feat_i,off_psi_i,off_pairs_i;" \
    "dep:k,off_loc_i,has_profile,has_accel,off_par,off_Khat,off_Dhat;" \
    "dep_par:mu,L,fixed,from,to,start,duration,accel,root,e1,stow_c,stow_P,chan_len,chan_u,chan_c,chan_P;npar=42"

/* A checked view of a data block (the arrays stay owned by the caller). */
typedef struct fc_model {
    const int32_t *iv;
    const double *dv;
    const fc_header *h;
    const fc_group *groups;
    const fc_dep *deps;
    int32_t n, n_wheels, n_groups, n_dep, k_max, gravity;
    int32_t nf_max, beta_max;   /* largest GRAM group: scratch sizes */
    double M;
    int32_t n_aux;              /* the loads' auxiliary states: x has 7 + 2 n + n_wheels + n_aux components */
} fc_model;

/* Inputs of one evaluation (fc_rhs needs one; fc_outputs without dynamics accepts NULL). */
struct fl_env;
typedef struct fc_inputs {
    const double *torque;   /* 3: torque on B_c [N m] in B (external + control) */
    const double *Q;        /* n: generalized forces on p [N or N m] */
    const double *wheel;    /* n_wheels: motor torques [N m] (used in torque mode) */
    const double *lengths;  /* NULL (lengths from the profiles at t) or 3*n_dep: l, l_dot, l_ddot */
    const struct fl_env *env; /* NULL, or the environment and actuator loads (loads/fl_loads.h) */
} fc_inputs;

/* The loads' hook (loads/fl_loads.c, declared again in loads/fl_loads.h): fc_rhs adds their torque about
 * the CM and their generalized forces once the CM rc and the modal first moments Sp are known; lens the
 * deploying members' l, l_dot, l_ddot at t (3 n_dep, NULL without), for loads on a deploying member. */
struct fl_env;
void fl_apply(const struct fl_env *env, int n, double t, const double *x, const double *rc, const double *Sp,
              double M, double *A1, double *Kp, int n_aux, const double *aux, double *aux_dot, const double *lens,
              int n_dep);

/* Scratch memory of fc_rhs, carved from one caller-owned buffer (no allocation in the hot path). */
typedef struct fc_work {
    double *buf;
    int64_t size;           /* doubles in buf */
} fc_work;

/* Field order of the rows, for the packer's check. */
FC_API const char *fc_layout_fields(void);
/* FC_VERSION of this build. */
FC_API int fc_version(void);
/* Hash of the sources this library was compiled from (set by the build). */
FC_API const char *fc_source_hash(void);
FC_API int fc_sizeof_model(void);

/* Check a block and fill *m.  Returns FC_OK or FC_ERR_BLOCK with a message in err. */
FC_API int fc_model_init(fc_model *m, const int32_t *iv, int64_t n_ints, const double *dv, int64_t n_doubles,
                         char *err, int err_len);

/* Doubles of work buffer fc_rhs needs for this model. */
FC_API int64_t fc_work_doubles(const fc_model *m);

/* (l, l_dot, l_ddot) [m, m/s, m/s^2] of every deploying member at t [s]: 3*n_dep doubles. */
FC_API void fc_lengths(const fc_model *m, double t, double *lengths);

/* dx/dt of x = [q_OB (4) | omega_BN_B (3) | p (n) | p_dot (n) | wheel speeds (n_w) | aux (n_aux)] at time t [s],
 * theta_dot [rad/s] the orbital rate, n2 = mu / R^3 [1/s^2] (ignored without gravity).
 * x_dot[4:7] is omega_dot [rad/s^2].  Returns FC_OK, FC_ERR_SINGULAR or FC_ERR_WORK. */
FC_API int fc_rhs(const fc_model *m, double t, const double *x, const fc_inputs *u, double theta_dot, double n2,
                  double *xdot, fc_work *w);

/* Every output of flexfmu.dynamics.outputs.evaluate_outputs, in output_names order (h->n_outputs
 * values): libration angles and rates, quaternion, rates, angular accelerations, coordinates,
 * tips, lengths, point specific forces [ug], wheel speeds, angular momentum and energies.
 * dynamics = 0: only the outputs the state alone gives (the others NaN, no x_dot evaluated).
 * Returns FC_OK, FC_ERR_SINGULAR or FC_ERR_WORK. */
FC_API int fc_outputs(const fc_model *m, double t, const double *x, const fc_inputs *u, double theta_dot, double n2,
                      int dynamics, double *y, fc_work *w);

/* Generalized momenta at t (dynamics/invariants.py generalized_momentum): pi[3 + n] =
 * [angular momentum about the CM without the wheels (B) [N m s] | momenta conjugate to p_dot],
 * and, if M is not NULL, the mass matrix M[(3 + n)^2] (row-major, J without the torque-mode
 * wheel terms).  lengths: NULL (profiles at t) or 3*n_dep (l, l_dot, l_ddot).
 * Returns FC_OK or FC_ERR_WORK. */
FC_API int fc_momentum(const fc_model *m, double t, const double *x, const double *lengths, double *pi, double *M,
                       fc_work *w);

/* The state just after a jump of the deploying velocities from `before` to `after` (3*n_dep each:
 * l, l_dot, l_ddot), dynamics/invariants.py velocity_jump: the generalized momenta of omega and
 * p_dot are continuous, M(before) (u+ - u-) = pi(before) - pi(after); q, p and the wheel speeds are
 * unchanged.  y may be x.  Returns FC_OK, FC_ERR_SINGULAR or FC_ERR_WORK. */
FC_API int fc_velocity_jump(const fc_model *m, double t, const double *x, const double *before, const double *after,
                            double *y, fc_work *w);

/* Times [s] where a deployment profile's velocity or acceleration is discontinuous
 * (dynamics/deployment.py breakpoints, merged over the members, ascending, any sign), and per time
 * jumps = 1 where a constant-velocity profile starts or stops (l_dot jumps).  Returns the count,
 * or -1 if there are more than cap (4 n_dep always suffice). */
FC_API int fc_breakpoints(const fc_model *m, double *times, int32_t *jumps, int cap);

/* Arguments of fc_rhs in one record, so that a foreign-function caller passes one pointer. */
typedef struct fc_call {
    const fc_model *m;
    fc_work *w;
    const fc_inputs *u;
    const double *x;
    double *xdot;
    double t, theta_dot, n2;
} fc_call;

FC_API int fc_rhs_call(const fc_call *c);
/* fc_outputs with the arguments of a call record (dynamics = 1) and y */
FC_API int fc_outputs_call(const fc_call *c, int dynamics, double *y);
/* fc_rhs_call repeated count times (benchmarks); returns the last status */
FC_API int fc_rhs_repeat(const fc_call *c, int64_t count);
/* fc_outputs_call (dynamics = 1) repeated count times into y (benchmarks); returns the last status */
FC_API int fc_outputs_repeat(const fc_call *c, double *y, int64_t count);

#ifdef __cplusplus
}
#endif
#endif
