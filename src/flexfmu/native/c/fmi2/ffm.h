/* ffm: the static description of one native flexfmu spacecraft FMU.
 *
 * C99, libc + libm only.  flexfmu.fmi.native_build writes one translation unit per FMU,
 * sources/ffm_data.c, that defines `ffm_model` (an ffm_desc): the flexcore data block
 * (flexcore.h) of the built configuration, the variable table (value reference -> what it
 * is), the parameters with the data that lets the wrapper apply them at
 * fmi2ExitInitializationMode without Python (the initial tip shapes, the damping and
 * deployment patches of the block), the tolerances and nominals of the state, and the GUID.
 * Everything here is read-only: an instance copies what it changes (ffm_instance.h).
 *
 * Why the block is compiled in (and not a file in resources/): the binary and its data
 * cannot disagree (the GUID is hashed from both), no file is opened at fmi2Instantiate (hosts
 * pass fmuResourceLocation in many spellings, some none), and sources/ rebuilds the very
 * same FMU on another platform.
 *
 * Units: SI throughout; the state is x = [q_OB (4) | omega_BN_B (3) | p (n) | p_dot (n) |
 * wheel speeds (n_wheels) | the loads' auxiliary states (n_aux)] as flexcore.h's fc_rhs.
 */
#ifndef FFM_H
#define FFM_H

#include <stdint.h>

#define FFM_DESC_VERSION 3      /* 3: the loads' auxiliary states (n_aux, aux_starts) */

/* what a value reference is (ffm_var.kind) */
enum { FFM_VAR_INPUT = 0, FFM_VAR_PARAM = 1, FFM_VAR_OUTPUT = 2, FFM_VAR_STATE = 3, FFM_VAR_DERIV = 4 };
/* FMI types */
enum { FFM_REAL = 0, FFM_BOOLEAN = 1 };

/* input roles (ffm_input.role); index: the body axis, coordinate or wheel */
enum {
    FFM_IN_TORQUE_DIST = 0,     /* disturbance torque on B_c, axis index [N m] */
    FFM_IN_TORQUE_CTRL = 1,     /* control torque on B_c, axis index [N m] */
    FFM_IN_THETA_DOT = 2,       /* orbital rate [rad/s] */
    FFM_IN_N2 = 3,              /* mu / R^3 [1/s^2] */
    FFM_IN_Q = 4,               /* generalized force on coordinate index [N or N m] */
    FFM_IN_WHEEL = 5,           /* motor torque of wheel index [N m] */
    FFM_IN_LOAD = 6             /* input index of the environment and actuator loads (fl_env.u: the Sun
                                   direction, density, dipole, throttle, gimbal motion; flexfmu.loads) */
};

/* parameter roles (ffm_param.role); index: see each */
enum {
    FFM_PAR_INITIAL = 0,        /* index 0..5: pitch, roll, yaw [rad], their rates [rad/s] */
    FFM_PAR_TIP = 1,            /* index: tip shape j (ffm_desc.tip_shape) [m] */
    FFM_PAR_DEPLOY_START = 2,   /* index: deploying member d [s] */
    FFM_PAR_DEPLOY_DURATION = 3,
    FFM_PAR_DEPLOY_FROM = 4,    /* [m] */
    FFM_PAR_DEPLOY_TO = 5,      /* [m] */
    FFM_PAR_DEPLOY_ACCEL = 6,   /* [m/s^2]; 0: constant velocity */
    FFM_PAR_DEPLOY_ENABLED = 7, /* Boolean */
    FFM_PAR_DAMPING = 8,        /* index: damping group g (ffm_desc.damp_first) */
    FFM_PAR_LINEAR = 9,         /* Boolean; only false is supported natively */
    FFM_PAR_STIFFENING = 10,    /* Boolean; structural: only the built value */
    FFM_PAR_RTOL = 11,          /* tunable */
    FFM_PAR_TUMBLE = 12,        /* tunable [rad] */
    FFM_PAR_LOAD = 13           /* index: a double of the loads data (fl_dv: reflectivity, drag coefficient,
                                   thrust, field, ...), written there before every evaluation; tunable */
};
/* the range check of a load parameter (ffm_param.check) */
enum { FFM_CHECK_FINITE = 0, FFM_CHECK_NONNEG = 1, FFM_CHECK_UNIT = 2 };

typedef struct ffm_var {
    int32_t kind;               /* FFM_VAR_* */
    int32_t index;              /* into inputs, params, outputs (fc_outputs order), or the state */
} ffm_var;

typedef struct ffm_input {
    const char *name;
    int32_t role, index;
    double start;
    double nominal;             /* scale of finite-difference steps */
} ffm_input;

typedef struct ffm_param {
    const char *name;
    int32_t type;               /* FFM_REAL or FFM_BOOLEAN (0 / 1 in the value) */
    int32_t tunable;            /* 1: settable after initialization */
    int32_t role, index;
    double start;               /* the built value */
    int32_t check;              /* FFM_CHECK_* (load parameters; 0 for the others) */
} ffm_param;

typedef struct ffm_output {
    const char *name;
    int32_t dynamic;            /* 1: needs the equations of motion (x_dot), 0: the state alone */
} ffm_output;

/* one entry of a damping patch: dv[off] += (zeta - zeta_built) * unit */
typedef struct ffm_patch {
    int32_t off;
    double unit;
} ffm_patch;

/* a tip initial value: p0 += (tip - tip_built) * shape[n] (the member's first eigenmode
 * normalized to a unit tip, structure._initial_shape); all zero when the member has
 * initial_modes (the tip is then not used: a nonzero value is refused, as the configuration
 * refuses it) */
typedef struct ffm_tip {
    int32_t has_shape;
    int32_t deploy;             /* deploying member whose deploy_from bounds the tip, or -1 */
    double bound_length;        /* fixed length the small-deflection bound refers to [m] */
    const char *bound_what;     /* "length", "half-length" or "initial length deploy.from" */
} ffm_tip;

/* how a load's auxiliary state starts (ffm_aux_start.mode; flexfmu.fmi.native_build._aux_starts) */
enum {
    FFM_AUX_VALUE = 0,          /* the constant value (a thruster's delta-v 0, a thermal initial_curvature) */
    FFM_AUX_REST = 1            /* the load's state at rest: its derivative is 0 at t0 (a lag from the quasi-static
                                   value: it depends on the attitude, the inputs and the orbit) */
};

typedef struct ffm_aux_start {
    int32_t mode;               /* FFM_AUX_* */
    double value;               /* FFM_AUX_VALUE: the value (the state's unit) */
} ffm_aux_start;

typedef struct ffm_deploy {
    const char *name;           /* member name */
    double L;                   /* full material length [m] */
    double rigid_below;         /* [m]: deploy_from/to must not be below it (flexible members) */
    int32_t flexible;
} ffm_deploy;

/* a time-table load ([[loads]], flexfmu.loads.table, every shape written as a table): its scalar history
 * has the times table_data[off .. off + n) and the values table_data[off + n .. off + 2 n); 0 before the
 * first time, the last value after the last, straight lines between the rows (linear) or each value held
 * (linear = 0); right-continuous at the times.  coord >= 0: a generalized force on that coordinate [N or
 * N m]; -1: a torque on B_c of the value times dir (B) [N m]. */
typedef struct ffm_table {
    int32_t coord;
    int32_t linear;
    int32_t n;
    int32_t off;
    double dir[3];
} ffm_table;

typedef struct ffm_desc {
    int32_t version;            /* FFM_DESC_VERSION */
    const char *guid;
    const char *model_identifier;
    const char *model_name;
    uint64_t fingerprint;       /* identifies the FMU's model in FMU states */
    /* the flexcore data block of the built configuration */
    const int32_t *iv;
    int64_t n_iv;
    const double *dv;
    int64_t n_dv;
    int32_t n, n_wheels, n_dep, size, n_outputs;
    /* variables, by value reference 0 .. n_vars - 1 */
    int32_t n_vars;
    const ffm_var *vars;
    int32_t n_inputs;
    const ffm_input *inputs;
    int32_t n_params;
    const ffm_param *params;
    const ffm_output *outputs;  /* n_outputs */
    const char *const *state_names;   /* size: "state.q0", ... */
    const char *const *deriv_names;   /* size: "der(state.q0)", ... */
    const double *atol;         /* size: absolute tolerances (simulate.absolute_tolerances) */
    const double *nominal;      /* size: nominal magnitudes of the state */
    /* the built initial elastic and wheel state */
    const double *p0, *pdot0, *wheel0;
    /* tips: n_tips shapes of n each */
    int32_t n_tips;
    const ffm_tip *tips;
    const double *tip_shape;
    /* damping groups: entries damp_first[g] .. damp_first[g + 1] - 1 of damp_patch */
    int32_t n_damp;
    const int32_t *damp_first;
    const ffm_patch *damp_patch;
    /* deploying members (the block's fc_dep rows, in order) */
    const ffm_deploy *deploys;  /* n_dep */
    double max_tip_fraction;    /* config MAX_TIP_FRACTION */
    double stop_time_default;   /* DefaultExperiment stopTime [s] (information) */
    /* environment and actuator loads (loads/fl_loads.h data, flexfmu.loads.registry.Environment.packed;
     * n_fl_iv = 0: none) and the Keplerian orbit their centre of mass moves on (the configuration's [orbit]:
     * an fp_orbit of propagate.h, 11 doubles, flexfmu.native.Orbit) */
    const int32_t *fl_iv;
    int64_t n_fl_iv;
    const double *fl_dv;
    int64_t n_fl_dv;
    int32_t n_fl_inputs;
    double loads_orbit[11];
    /* time-table loads, and every break time of theirs (sorted, distinct: time events, step cuts) */
    int32_t n_tables;
    const ffm_table *tables;
    const double *table_data;
    int32_t n_table_bp;
    const double *table_bp;
    /* the loads' auxiliary states: the last n_aux of the state (after the wheels), how each starts */
    int32_t n_aux;
    const ffm_aux_start *aux_starts;
} ffm_desc;

/* the FMU's description, defined by the generated ffm_data.c */
extern const ffm_desc ffm_model;

#endif
