/* ffm_instance: parameters, configuration, start state, stepping, events, evaluations,
 * directional derivatives and FMU states of a native flexfmu spacecraft FMU (see
 * ffm_instance.h).  The semantics follow the pythonfmu slave (src/flexfmu/fmi/spacecraft_slave.py)
 * and docs/fmu-status.md: the same variables and parameters, the same messages where a host
 * or the flexfmu master reads them ("tumbling: |pitch| = ... rad exceeds tumble_limit = ..."). */
#include "ffm_instance.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FFM_STATE_MAGIC 0x3154534e4c584c46ULL   /* "FLXLNST1" read as a little-endian uint64 */
#define FFM_STATE_VERSION 1u

/* ffm_desc.loads_orbit holds an fp_orbit as 11 doubles */
typedef char ffm_loads_orbit_is_an_fp_orbit[sizeof(fp_orbit) == 11 * sizeof(double) ? 1 : -1];

/* a communication point or breakpoint within this of t counts as t (the slave's _eps) */
static double near_eps(double t) { return 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0); }

/* ------------------------------------------------------------------ messages */
static void vlog(const ffm_inst *s, int status, int force, const char *category, const char *fmt, va_list ap) {
    char buf[FFM_MESSAGE_SIZE];
    if (!s->log) return;
    vsnprintf(buf, sizeof buf, fmt, ap);
    s->log(s->log_ctx, status, force, category, buf);
}

void ffm_logf(const ffm_inst *s, int status, const char *category, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(s, status, status >= FFM_DISCARD, category, fmt, ap);
    va_end(ap);
}

/* a message the host gets whatever its logging settings (why a simulation ends) */
static void log_forced(const ffm_inst *s, int status, const char *category, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(s, status, 1, category, fmt, ap);
    va_end(ap);
}

static int fail(ffm_inst *s, int status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(s->msg, sizeof s->msg, fmt, ap);
    va_end(ap);
    return status;
}

/* append "; <problem>" (or the first problem) to s->msg */
static void problem(ffm_inst *s, const char *fmt, ...) {
    size_t len = strlen(s->msg);
    va_list ap;
    if (len + 3 >= sizeof s->msg) return;
    if (len) {
        memcpy(s->msg + len, "; ", 3);
        len += 2;
    }
    va_start(ap, fmt);
    vsnprintf(s->msg + len, sizeof s->msg - len, fmt, ap);
    va_end(ap);
}

/* ------------------------------------------------------------------ parameter lookup */
static int find_param(const ffm_desc *d, int role, int index) {
    for (int k = 0; k < d->n_params; k++)
        if (d->params[k].role == role && d->params[k].index == index) return k;
    return -1;
}

static double par_of(const ffm_inst *s, int role, int index, double fallback) {
    const int k = find_param(s->d, role, index);
    return k >= 0 ? s->par[k] : fallback;
}

static const char *par_name(const ffm_inst *s, int role, int index) {
    const int k = find_param(s->d, role, index);
    return k >= 0 ? s->d->params[k].name : "?";
}

/* parameters whose change rebuilds the configuration (block, model, integrator) */
static int configures(int role) {
    return (role >= FFM_PAR_DEPLOY_START && role <= FFM_PAR_DAMPING) || role == FFM_PAR_RTOL;
}

/* ------------------------------------------------------------------ life cycle */
ffm_inst *ffm_new(const ffm_desc *d, int is_me, ffm_log_fn log, void *log_ctx, char *err, size_t err_len) {
    ffm_inst *s;
    char why[512];
    const int size = d->size, nin = d->n_inputs, npar = d->n_params, nout = d->n_outputs;
    const int n = d->n, nw = d->n_wheels, nd = d->n_dep;
    size_t nd_total;
    double *p;
    if (d->version != FFM_DESC_VERSION) {
        snprintf(err, err_len, "the FMU's description has version %d, this code reads version %d", (int)d->version,
                 FFM_DESC_VERSION);
        return NULL;
    }
    s = (ffm_inst *)calloc(1, sizeof *s);
    if (!s) {
        snprintf(err, err_len, "out of memory");
        return NULL;
    }
    s->d = d;
    s->is_me = is_me;
    s->log = log;
    s->log_ctx = log_ctx;
    s->phase = FFM_ST_INSTANTIATED;
    nd_total = (size_t)(2 * npar + 2 * nin + d->n_dv + 3 * size + nout + 9 + n + nw + 3 * nd + 4 * nd + size + nin +
                        2 * (2 * size + nout) + d->n_fl_dv + d->n_fl_inputs + 2 + 3 + n);
    s->iv = (int32_t *)calloc((size_t)d->n_iv + 1, sizeof(int32_t));
    s->bp_jump = (int32_t *)calloc((size_t)(4 * nd + 1), sizeof(int32_t));
    p = (double *)calloc(nd_total, sizeof(double));
    if (!s->iv || !s->bp_jump || !p) {
        free(p);
        ffm_free(s);
        snprintf(err, err_len, "out of memory");
        return NULL;
    }
    /* one allocation for every double: carve it */
    s->par = p; p += npar;
    s->par_cfg = p; p += npar;
    s->u = p; p += nin;
    s->u_out = p; p += nin;
    s->dv = p; p += d->n_dv;
    s->x = p; p += size;
    s->xdot = p; p += size;
    s->xw = p; p += size;
    s->y = p; p += nout;
    s->torque = p; p += 3;
    s->torque_dist = p; p += 3;
    s->torque_ctrl = p; p += 3;
    s->Q = p; p += n;
    s->wheel = p; p += nw;
    s->lens = p; p += 3 * nd;
    s->bp_t = p; p += 4 * nd;
    s->fd_x = p; p += size;
    s->fd_u = p; p += nin;
    s->fd_plus = p; p += 2 * size + nout;
    s->fd_minus = p; p += 2 * size + nout;
    s->fl_dv = p; p += d->n_fl_dv + 1;
    s->fl_u = p; p += d->n_fl_inputs + 1;
    s->torque_rate = p; p += 3;
    s->Q_rate = p;
    /* the pristine block must be valid: the work buffer is sized from it */
    memcpy(s->iv, d->iv, sizeof(int32_t) * (size_t)d->n_iv);
    memcpy(s->dv, d->dv, sizeof(double) * (size_t)d->n_dv);
    if (fc_model_init(&s->m, s->iv, d->n_iv, s->dv, d->n_dv, why, (int)sizeof why) != FC_OK) {
        snprintf(err, err_len, "the FMU's data block is invalid: %s", why);
        ffm_free(s);
        return NULL;
    }
    if (s->m.n != n || s->m.n_wheels != nw || s->m.n_dep != nd || s->m.h->n_outputs != nout ||
        s->m.n_aux != d->n_aux || size != 7 + 2 * n + nw + d->n_aux) {
        snprintf(err, err_len, "the FMU's data block (n = %d, %d wheels, %d deploying, %d outputs, %d auxiliary states) "
                 "disagrees with its variables (n = %d, %d wheels, %d deploying, %d outputs, %d auxiliary states, a "
                 "state of %d)", (int)s->m.n, (int)s->m.n_wheels, (int)s->m.n_dep, (int)s->m.h->n_outputs,
                 (int)s->m.n_aux, n, nw, nd, nout, (int)d->n_aux, size);
        ffm_free(s);
        return NULL;
    }
    if (d->n_fl_iv > 0) {                   /* the loads: checked once, their record kept by the instance */
        memcpy(s->fl_dv, d->fl_dv, sizeof(double) * (size_t)d->n_fl_dv);
        if (fl_init(&s->env, d->fl_iv, d->n_fl_iv, s->fl_dv, d->n_fl_dv, s->fl_u, why, (int)sizeof why) != 0) {
            snprintf(err, err_len, "the FMU's loads data is invalid: %s", why);
            ffm_free(s);
            return NULL;
        }
        if (s->env.h->n_inputs != d->n_fl_inputs || s->env.h->n != n) {
            snprintf(err, err_len, "the FMU's loads data (%d inputs, n = %d) disagrees with its variables (%d load "
                     "inputs, n = %d)", (int)s->env.h->n_inputs, (int)s->env.h->n, (int)d->n_fl_inputs, n);
            ffm_free(s);
            return NULL;
        }
        memcpy(&s->lorbit, d->loads_orbit, sizeof s->lorbit);
        s->have_loads = 1;
    }
    s->w.size = fc_work_doubles(&s->m);
    s->w.buf = (double *)calloc((size_t)s->w.size + 1, sizeof(double));
    if (!s->w.buf) {
        ffm_free(s);
        snprintf(err, err_len, "out of memory");
        return NULL;
    }
    ffm_reset(s);
    if (ffm_configure(s) != FFM_OK) {      /* the built values: a failure is a broken FMU */
        snprintf(err, err_len, "the FMU's built configuration does not load: %s", s->msg);
        ffm_free(s);
        return NULL;
    }
    return s;
}

void ffm_free(ffm_inst *s) {
    if (!s) return;
    fp_free(s->prop);
    free(s->w.buf);
    free(s->par);               /* the head of the doubles' allocation */
    free(s->iv);
    free(s->bp_jump);
    free(s);
}

void ffm_invalidate(ffm_inst *s) {
    s->xdot_ok = 0;
    s->y_level = 0;
}

void ffm_reset(ffm_inst *s) {
    const ffm_desc *d = s->d;
    for (int k = 0; k < d->n_params; k++) s->par[k] = d->params[k].start;
    for (int i = 0; i < d->n_inputs; i++) s->u[i] = s->u_out[i] = d->inputs[i].start;
    s->t0 = s->t = 0.0;
    s->tol_defined = 0;
    s->tol = 0.0;
    s->bp_next = 0;
    s->tab_next = 0;
    s->orbit_warned = 0;
    s->preview_ok = 0;
    s->n_steps = 0;
    s->error_cause[0] = '\0';
    s->msg[0] = '\0';
    memset(s->x, 0, sizeof(double) * (size_t)d->size);
    s->x[0] = 1.0;
    ffm_invalidate(s);
}

/* ------------------------------------------------------------------ parameters */
static void check_positive(ffm_inst *s, const char *name, double v, int allow_zero, const char *unit) {
    if (allow_zero ? !(v >= 0.0) : !(v > 0.0))
        problem(s, "parameter %s = %.17g %s: must be %s", name, v, unit, allow_zero ? ">= 0" : "> 0");
}

static void check_deploy(ffm_inst *s, int dep) {
    const ffm_deploy *dm = s->d->deploys + dep;
    const double start = par_of(s, FFM_PAR_DEPLOY_START, dep, 0.0);
    const double duration = par_of(s, FFM_PAR_DEPLOY_DURATION, dep, 1.0);
    const double from = par_of(s, FFM_PAR_DEPLOY_FROM, dep, 1.0);
    const double to = par_of(s, FFM_PAR_DEPLOY_TO, dep, 1.0);
    const double accel = par_of(s, FFM_PAR_DEPLOY_ACCEL, dep, 0.0);
    const double ends[2] = {from, to};
    const int roles[2] = {FFM_PAR_DEPLOY_FROM, FFM_PAR_DEPLOY_TO};
    check_positive(s, par_name(s, FFM_PAR_DEPLOY_FROM, dep), from, 0, "m");
    check_positive(s, par_name(s, FFM_PAR_DEPLOY_TO, dep), to, 0, "m");
    check_positive(s, par_name(s, FFM_PAR_DEPLOY_DURATION, dep), duration, 0, "s");
    check_positive(s, par_name(s, FFM_PAR_DEPLOY_START, dep), start, 1, "s");
    check_positive(s, par_name(s, FFM_PAR_DEPLOY_ACCEL, dep), accel, 1, "m/s2");
    /* a trapezoid is feasible iff the change fits with a triangle profile (config Profile) */
    if (accel > 0.0 && duration > 0.0 && accel * duration * duration < 4.0 * fabs(to - from))
        problem(s, "parameter %s = %g m/s2 cannot change the length of %s by %.6g m in %g s (needs >= %.4g)",
                par_name(s, FFM_PAR_DEPLOY_ACCEL, dep), accel, dm->name, fabs(to - from), duration,
                4.0 * fabs(to - from) / (duration * duration));
    for (int e = 0; e < 2; e++) {
        if (ends[e] > dm->L * (1.0 + 1e-12))
            problem(s, "parameter %s = %.17g m exceeds the full length %.17g m of %s", par_name(s, roles[e], dep),
                    ends[e], dm->L, dm->name);
        if (dm->flexible && ends[e] < dm->rigid_below)
            problem(s, "parameter %s = %.17g m is below the rigid minimum rigid_below = %.17g m of %s (the flexible "
                    "model is not valid there)", par_name(s, roles[e], dep), ends[e], dm->rigid_below, dm->name);
    }
}

/* a load parameter's value against its check (FFM_CHECK_*), as flexfmu.loads.registry.Environment.parameter_problems */
static void check_load_value(ffm_inst *s, const ffm_param *pp, double v) {
    if (!isfinite(v))
        problem(s, "parameter %s = %g: must be finite", pp->name, v);
    else if ((pp->check == FFM_CHECK_NONNEG || pp->check == FFM_CHECK_UNIT) && v < 0.0)
        problem(s, "parameter %s = %.15g: must be >= 0", pp->name, v);      /* %.15g: as the slave's repr, mostly */
    else if (pp->check == FFM_CHECK_UNIT && v > 1.0)
        problem(s, "parameter %s = %.15g: must be <= 1", pp->name, v);
}

/* the value of loads double off: its parameter's, else the built one */
static double load_double(const ffm_inst *s, int off) {
    const int k = find_param(s->d, FFM_PAR_LOAD, off);
    return k >= 0 ? s->par[k] : s->d->fl_dv[off];
}

/* the checks that span parameters: an srp load's specular + diffuse <= 1 (srp.py PAR: pressure, rho_s, rho_d) */
static void check_load_rows(ffm_inst *s) {
    const int srp = fl_kind_index("srp");
    if (!s->have_loads) return;
    for (int i = 0; i < s->env.h->n_loads; i++) {
        const fl_row *r = s->env.rows + i;
        double sum;
        if (r->kind != srp || r->n_par < 3) continue;
        sum = load_double(s, r->off_par + 1) + load_double(s, r->off_par + 2);
        if (sum > 1.0)
            problem(s, "parameters %s + %s = %.15g: must be <= 1 (the rest is absorbed)",
                    par_name(s, FFM_PAR_LOAD, r->off_par + 1), par_name(s, FFM_PAR_LOAD, r->off_par + 2), sum);
    }
}

/* write the load parameters into the loads data the evaluations read */
static void apply_load_params(ffm_inst *s) {
    for (int k = 0; k < s->d->n_params; k++)
        if (s->d->params[k].role == FFM_PAR_LOAD) s->fl_dv[s->d->params[k].index] = s->par[k];
}

static void check_tip(ffm_inst *s, int k) {
    const ffm_param *pp = s->d->params + k;
    const ffm_tip *tp = s->d->tips + pp->index;
    const double tip = s->par[k];
    double length, bound;
    if (tip == 0.0) return;
    if (!tp->has_shape) {
        problem(s, "parameter %s = %.17g m: the member has initial_modes or no modes along this direction (the "
                "value would be ignored)", pp->name, tip);
        return;
    }
    length = tp->deploy >= 0 ? par_of(s, FFM_PAR_DEPLOY_FROM, tp->deploy, tp->bound_length) : tp->bound_length;
    bound = s->d->max_tip_fraction * length;
    if (fabs(tip) > bound)
        problem(s, "parameter %s = %g m exceeds the small-deflection bound |tip| <= %g x %s = %g m (%s %g m)", pp->name,
                tip, s->d->max_tip_fraction, tp->bound_what, bound, tp->bound_what, length);
}

int ffm_check_parameters(ffm_inst *s) {
    const ffm_desc *d = s->d;
    s->msg[0] = '\0';
    for (int k = 0; k < d->n_params; k++)
        if (d->params[k].type == FFM_REAL && !isfinite(s->par[k]))
            problem(s, "non-finite parameter %s = %g", d->params[k].name, s->par[k]);
    if (s->msg[0]) return FFM_ERROR;      /* the range checks below assume finite values */
    for (int k = 0; k < d->n_params; k++) {
        const ffm_param *pp = d->params + k;
        const double v = s->par[k];
        switch (pp->role) {
        case FFM_PAR_RTOL:
            if (!(v > 0.0 && v < 1.0)) problem(s, "parameter %s = %.17g: must be in (0, 1)", pp->name, v);
            break;
        case FFM_PAR_TUMBLE:
            if (!(v > 0.0)) problem(s, "parameter %s = %.17g: must be > 0", pp->name, v);
            break;
        case FFM_PAR_DAMPING:
            if (!(v >= 0.0 && v < 1.0)) problem(s, "parameter %s = %.17g: must be in [0, 1)", pp->name, v);
            break;
        case FFM_PAR_LINEAR:
            if (v != 0.0)
                problem(s, "parameter %s = true is not supported by the native FMU (its linear equations are "
                        "computed in Python): use the pythonfmu FMU (flexfmu build --python)", pp->name);
            break;
        case FFM_PAR_STIFFENING:
            if ((v != 0.0) != (pp->start != 0.0))
                problem(s, "parameter %s = %s differs from the value this native FMU was built with (%s): it changes "
                        "the structure of the model (the second-degree displacement field); rebuild the FMU with "
                        "--set options.stiffening=%s", pp->name, v != 0.0 ? "true" : "false",
                        pp->start != 0.0 ? "true" : "false", v != 0.0 ? "true" : "false");
            break;
        case FFM_PAR_TIP:
            check_tip(s, k);
            break;
        case FFM_PAR_LOAD:
            check_load_value(s, pp, v);
            break;
        default:
            break;
        }
    }
    check_load_rows(s);
    for (int dep = 0; dep < d->n_dep; dep++) check_deploy(s, dep);
    return s->msg[0] ? FFM_ERROR : FFM_OK;
}

/* the block with the deployment schedule and damping parameters applied */
static void patch_block(ffm_inst *s) {
    const ffm_desc *d = s->d;
    const fc_header *h;
    memcpy(s->iv, d->iv, sizeof(int32_t) * (size_t)d->n_iv);
    memcpy(s->dv, d->dv, sizeof(double) * (size_t)d->n_dv);
    h = (const fc_header *)(const void *)s->iv;
    for (int dep = 0; dep < d->n_dep; dep++) {
        fc_dep *row = (fc_dep *)(void *)(s->iv + h->off_deps_i) + dep;
        double *pr = s->dv + row->off_par;
        const int enabled = par_of(s, FFM_PAR_DEPLOY_ENABLED, dep, 1.0) != 0.0;
        const double accel = par_of(s, FFM_PAR_DEPLOY_ACCEL, dep, 0.0);
        pr[FC_DEP_FROM] = par_of(s, FFM_PAR_DEPLOY_FROM, dep, pr[FC_DEP_FROM]);
        pr[FC_DEP_TO] = par_of(s, FFM_PAR_DEPLOY_TO, dep, pr[FC_DEP_TO]);
        pr[FC_DEP_START] = par_of(s, FFM_PAR_DEPLOY_START, dep, pr[FC_DEP_START]);
        pr[FC_DEP_DURATION] = par_of(s, FFM_PAR_DEPLOY_DURATION, dep, pr[FC_DEP_DURATION]);
        pr[FC_DEP_ACCEL] = accel > 0.0 ? accel : 0.0;        /* 0: constant velocity (the slave's None) */
        pr[FC_DEP_FIXED] = pr[FC_DEP_FROM];                  /* a disabled member keeps deploy_from */
        row->has_profile = enabled;
        row->has_accel = enabled && accel > 0.0;
    }
    for (int g = 0; g < d->n_damp; g++) {
        const int k = find_param(d, FFM_PAR_DAMPING, g);
        const double delta = k >= 0 ? s->par[k] - d->params[k].start : 0.0;
        if (delta == 0.0) continue;              /* the built matrices, bit for bit */
        for (int e = d->damp_first[g]; e < d->damp_first[g + 1]; e++)
            s->dv[d->damp_patch[e].off] += delta * d->damp_patch[e].unit;
    }
}

int ffm_configure(ffm_inst *s) {
    const ffm_desc *d = s->d;
    char why[FP_MESSAGE_SIZE];
    double rtol;
    int changed = !s->have_cfg || !s->prop;
    for (int k = 0; k < d->n_params && !changed; k++)
        if (configures(d->params[k].role) && s->par[k] != s->par_cfg[k]) changed = 1;
    if (!changed) return FFM_OK;
    s->have_cfg = 0;
    fp_free(s->prop);
    s->prop = NULL;
    patch_block(s);
    if (fc_model_init(&s->m, s->iv, d->n_iv, s->dv, d->n_dv, why, (int)sizeof why) != FC_OK)
        return fail(s, FFM_ERROR, "the data block with the parameters applied is invalid: %s", why);
    if (fc_work_doubles(&s->m) > s->w.size)
        return fail(s, FFM_ERROR, "the data block with the parameters applied needs a larger work buffer");
    rtol = par_of(s, FFM_PAR_RTOL, 0, 1e-9);
    if (rtol < 100.0 * DBL_EPSILON) {           /* scipy's solve_ivp clamps it too (with a warning) */
        ffm_logf(s, FFM_WARNING, "logStatusWarning", "parameter rtol = %g is below 100 eps: the integration uses "
                 "rtol = %g", rtol, 100.0 * DBL_EPSILON);
        rtol = 100.0 * DBL_EPSILON;
    }
    s->prop = fp_create(&s->m, rtol, d->atol, d->size, why, (int)sizeof why);
    if (!s->prop) return fail(s, FFM_ERROR, "the integrator cannot be created: %s", why);
    /* the jumps at l(tb) with one-sided rates (momenta conserved to round-off), as flexfmu simulate */
    if (fp_set_convention(s->prop, FP_BREAKPOINTS_EXACT) != FP_OK)
        return fail(s, FFM_ERROR, "the integrator's breakpoint convention: %s", fp_message(s->prop));
    /* the loads: their centre of mass on the orbit at every time of a step (theta_dot, n2 stay the held inputs) */
    if (s->have_loads && (fp_set_orbit(s->prop, &s->lorbit) != FP_OK || fp_set_loads(s->prop, &s->env) != FP_OK))
        return fail(s, FFM_ERROR, "the loads cannot be set on the integrator: %s", fp_message(s->prop));
    s->n_bp = fp_breakpoints(s->prop, s->bp_t, s->bp_jump, 4 * d->n_dep);
    if (s->n_bp < 0 || s->n_bp > 4 * d->n_dep) return fail(s, FFM_ERROR, "too many deployment breakpoints");
    memcpy(s->par_cfg, s->par, sizeof(double) * (size_t)d->n_params);
    s->have_cfg = 1;
    ffm_invalidate(s);
    return FFM_OK;
}

int ffm_set_tunable(ffm_inst *s, int k, double value) {
    const ffm_param *pp = s->d->params + k;
    double h;
    if (pp->role == FFM_PAR_RTOL && !(value > 0.0 && value < 1.0))
        return fail(s, FFM_ERROR, "parameter %s = %.17g: must be in (0, 1); not applied", pp->name, value);
    if (pp->role == FFM_PAR_TUMBLE && !(value > 0.0))
        return fail(s, FFM_ERROR, "parameter %s = %.17g: must be > 0; not applied", pp->name, value);
    if (pp->role == FFM_PAR_LOAD) {             /* checked with the others' current values; refused: the old stays */
        const double old = s->par[k];
        s->msg[0] = '\0';
        s->par[k] = value;
        check_load_value(s, pp, value);
        check_load_rows(s);
        if (s->msg[0]) {
            const size_t len = strlen(s->msg);
            s->par[k] = old;
            snprintf(s->msg + len, sizeof s->msg - len, "; not applied");
            return FFM_ERROR;
        }
        return FFM_OK;                          /* written into the loads data at the next evaluation */
    }
    if (s->par[k] == value) return FFM_OK;
    s->par[k] = value;
    if (!configures(pp->role) || !s->prop) return FFM_OK;
    h = fp_get_step(s->prop);                   /* the step size carries over to the new integrator */
    if (ffm_configure(s) != FFM_OK) return FFM_ERROR;
    fp_set_step(s->prop, h);
    return FFM_OK;
}

/* ------------------------------------------------------------------ inputs */
/* the inputs the evaluations use: co-simulation after initialization those of the last step
 * (its outputs refer to them, as the slave's), otherwise the current ones */
static const double *eval_inputs(const ffm_inst *s) {
    const int stepped = FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED | FFM_ST_TERMINATED | FFM_ST_ERROR;
    return (!s->is_me && (s->phase & stepped)) ? s->u_out : s->u;
}

/* ------------------------------------------------------------------ time-table loads */
/* value and slope of table tb on the piece that holds ref (right-continuous), as flexfmu.loads.table.Load
 * value_at / slope_on, operation for operation */
static void table_piece(const ffm_desc *d, const ffm_table *tb, double ref, double *v, double *slope) {
    const double *ts = d->table_data + tb->off, *vs = ts + tb->n;
    const int n = tb->n;
    int i = 0;
    *slope = 0.0;
    if (ref < ts[0]) {
        *v = 0.0;
        return;
    }
    if (ref >= ts[n - 1]) {
        *v = vs[n - 1];
        return;
    }
    while (i + 1 < n && ts[i + 1] <= ref) i++;
    if (!tb->linear) {
        *v = vs[i];
        return;
    }
    *v = vs[i] + (ref - ts[i]) / (ts[i + 1] - ts[i]) * (vs[i + 1] - vs[i]);
    *slope = (vs[i + 1] - vs[i]) / (ts[i + 1] - ts[i]);
}

/* model exchange between two handled time events: a time inside the piece in force, so that an
 * integrator overshooting the next break (or looking before the last) continues that piece; otherwise t */
static double table_ref(const ffm_inst *s, double t) {
    const ffm_desc *d = s->d;
    double lo, hi;
    if (!s->is_me || !d->n_table_bp || !(s->phase & (FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED))) return t;
    lo = s->tab_next > 0 ? d->table_bp[s->tab_next - 1] : -INFINITY;
    hi = s->tab_next < d->n_table_bp ? d->table_bp[s->tab_next] : INFINITY;
    if (t >= lo && t < hi) return t;
    if (isfinite(lo) && isfinite(hi)) return 0.5 * (lo + hi);
    return isfinite(hi) ? hi - 1.0 : lo + 1.0;
}

/* add the time tables at t to s->torque and s->Q; their slopes into s->torque_rate, s->Q_rate */
static void add_tables(ffm_inst *s, double t) {
    const ffm_desc *d = s->d;
    const double ref = table_ref(s, t);
    memset(s->torque_rate, 0, 3 * sizeof(double));
    if (d->n) memset(s->Q_rate, 0, sizeof(double) * (size_t)d->n);
    for (int k = 0; k < d->n_tables; k++) {
        const ffm_table *tb = d->tables + k;
        double v, slope;
        table_piece(d, tb, ref, &v, &slope);
        v += slope * (t - ref);
        if (tb->coord >= 0) {
            s->Q[tb->coord] += v;
            s->Q_rate[tb->coord] += slope;
        } else {
            for (int a = 0; a < 3; a++) {
                s->torque[a] += v * tb->dir[a];
                s->torque_rate[a] += slope * tb->dir[a];
            }
        }
    }
}

/* the loads see their centre of mass on the configuration's orbit: say once when the theta_dot input (a
 * master's orbit) is not that orbit's rate at t, since the loads then do not follow the master's orbit */
static void check_loads_orbit(ffm_inst *s, double t, double theta_dot) {
    double st[4];
    if (!s->have_loads || s->orbit_warned) return;
    fp_orbit_state(&s->lorbit, t, st);
    if (!(fabs(theta_dot - st[1]) <= 1e-6 * fabs(st[1]) + 1e-12)) {
        s->orbit_warned = 1;
        ffm_logf(s, FFM_WARNING, "logStatusWarning", "the input theta_dot = %.9g rad/s at t = %.9g s is not the rate "
                 "%.9g rad/s of the orbit the environment and actuator loads see (the configuration's [orbit]): their "
                 "centre of mass does not follow the master's orbit", theta_dot, t, st[1]);
    }
}

/* fc_inputs, theta_dot and mu / R^3 of the input values u at time t (the time tables, the loads' orbit) */
static void load_inputs(ffm_inst *s, const double *u, double t, fc_inputs *fi, double *theta_dot, double *n2) {
    const ffm_desc *d = s->d;
    memset(s->torque_dist, 0, 3 * sizeof(double));
    memset(s->torque_ctrl, 0, 3 * sizeof(double));
    if (d->n) memset(s->Q, 0, sizeof(double) * (size_t)d->n);
    if (d->n_wheels) memset(s->wheel, 0, sizeof(double) * (size_t)d->n_wheels);
    *theta_dot = *n2 = 0.0;
    for (int i = 0; i < d->n_inputs; i++) {
        const ffm_input *in = d->inputs + i;
        switch (in->role) {
        case FFM_IN_TORQUE_DIST: s->torque_dist[in->index] = u[i]; break;
        case FFM_IN_TORQUE_CTRL: s->torque_ctrl[in->index] = u[i]; break;
        case FFM_IN_THETA_DOT: *theta_dot = u[i]; break;
        case FFM_IN_N2: *n2 = u[i]; break;
        case FFM_IN_Q: s->Q[in->index] = u[i]; break;
        case FFM_IN_WHEEL: s->wheel[in->index] = u[i]; break;
        default: break;
        }
    }
    for (int a = 0; a < 3; a++) s->torque[a] = s->torque_dist[a] + s->torque_ctrl[a];
    if (d->n_tables) add_tables(s, t);
    fi->torque = s->torque;
    fi->Q = s->Q;
    fi->wheel = s->wheel;
    fi->lengths = NULL;
    fi->env = NULL;
    if (s->have_loads) {        /* the loads' inputs and parameters, their centre of mass on the orbit at s->t */
        double st[4];
        for (int i = 0; i < d->n_inputs; i++)
            if (d->inputs[i].role == FFM_IN_LOAD) s->fl_u[d->inputs[i].index] = u[i];
        apply_load_params(s);
        fp_orbit_state(&s->lorbit, t, st);
        s->env.theta = st[0];
        s->env.R = st[2];
        fi->env = &s->env;
    }
}

/* model exchange: the lengths of the deployment mode in force (NULL: the profiles at t); co-simulation:
 * the right limit at a breakpoint (below).
 * Between two handled events the profile is smooth; beyond the next pending breakpoint (an
 * integrator overshooting a time event) or before the last handled one, the mode's own
 * polynomial segment is continued, so that the right-hand side only changes at the event. */
static const double *me_lengths(ffm_inst *s, double t) {
    const int nd = s->d->n_dep;
    double lo, hi, ref, dt;
    if (!nd) return NULL;
    if (!s->is_me) {
        /* co-simulation: the state at a communication point on a breakpoint is the one after its jump
           (doStep and the initialization apply it), so its outputs take the profiles' right limit there,
           as propagate.c's samples (the rates at tb + eps, l continued back to tb) */
        int on = -1;
        for (int i = 0; i < s->n_bp && on < 0; i++)
            if (fabs(t - s->bp_t[i]) <= near_eps(s->bp_t[i])) on = i;
        if (on < 0) return NULL;
        ref = s->bp_t[on] + near_eps(s->bp_t[on]);
    } else {
        if (!(s->phase & (FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED))) return NULL;
        lo = s->bp_next > 0 ? s->bp_t[s->bp_next - 1] : -INFINITY;
        hi = s->bp_next < s->n_bp ? s->bp_t[s->bp_next] : INFINITY;
        if (t >= hi)
            ref = hi - near_eps(hi);
        else if (t <= lo)
            ref = lo + near_eps(lo);
        else
            return NULL;
    }
    fc_lengths(&s->m, ref, s->lens);
    dt = t - ref;
    for (int k = 0; k < nd; k++) {
        double *l = s->lens + k, *ld = s->lens + nd + k;
        const double ldd = s->lens[2 * nd + k];
        *l += *ld * dt + 0.5 * ldd * dt * dt;
        *ld += ldd * dt;
    }
    return s->lens;
}

/* ------------------------------------------------------------------ attitude */
void ffm_angles(const double *x, double out[3]) {
    const double qn = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]);
    const double q0 = x[0] / qn, q1 = x[1] / qn, q2 = x[2] / qn, q3 = x[3] / qn;
    const double sq = 2.0 / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3);
    const double C00 = 1.0 - sq * (q2 * q2 + q3 * q3), C01 = sq * (q1 * q2 - q0 * q3), C02 = sq * (q1 * q3 + q0 * q2);
    const double C11 = 1.0 - sq * (q1 * q1 + q3 * q3), C21 = sq * (q2 * q3 + q0 * q1);
    const double s_roll = -C01;
    out[0] = atan2(C21, C11);
    out[1] = asin(s_roll < -1.0 ? -1.0 : (s_roll > 1.0 ? 1.0 : s_roll));
    out[2] = atan2(C02, C00);
}

static void matmul3(const double A[3][3], const double B[3][3], double C[3][3]) {
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) C[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
}

/* C_OB = R_x(pitch) R_z(roll) R_y(yaw) (attitude.euler_to_dcm) */
static void euler_to_dcm(double pitch, double roll, double yaw, double C[3][3]) {
    const double cp = cos(pitch), sp = sin(pitch), cr = cos(roll), sr = sin(roll), cy = cos(yaw), sy = sin(yaw);
    const double Rx[3][3] = {{1.0, 0.0, 0.0}, {0.0, cp, -sp}, {0.0, sp, cp}};
    const double Rz[3][3] = {{cr, -sr, 0.0}, {sr, cr, 0.0}, {0.0, 0.0, 1.0}};
    const double Ry[3][3] = {{cy, 0.0, sy}, {0.0, 1.0, 0.0}, {-sy, 0.0, cy}};
    double T[3][3];
    matmul3(Rx, Rz, T);
    matmul3((const double (*)[3])T, Ry, C);       /* the cast: ISO C99 does not add const to arrays of arrays */
}

/* unit quaternion (scalar first, q0 >= 0) of C, Shepperd's method (attitude.dcm_to_quat) */
static void dcm_to_quat(const double C[3][3], double q[4]) {
    const double tr = C[0][0] + C[1][1] + C[2][2];
    const double cand[4] = {tr, C[0][0], C[1][1], C[2][2]};
    int i = 0;
    for (int k = 1; k < 4; k++)
        if (cand[k] > cand[i]) i = k;           /* numpy's argmax: the first maximum */
    if (i == 0) {
        const double q0 = 0.5 * sqrt(1 + tr);
        q[0] = q0; q[1] = (C[2][1] - C[1][2]) / (4 * q0); q[2] = (C[0][2] - C[2][0]) / (4 * q0);
        q[3] = (C[1][0] - C[0][1]) / (4 * q0);
    } else if (i == 1) {
        const double q1 = 0.5 * sqrt(1 + 2 * C[0][0] - tr);
        q[0] = (C[2][1] - C[1][2]) / (4 * q1); q[1] = q1; q[2] = (C[0][1] + C[1][0]) / (4 * q1);
        q[3] = (C[0][2] + C[2][0]) / (4 * q1);
    } else if (i == 2) {
        const double q2 = 0.5 * sqrt(1 + 2 * C[1][1] - tr);
        q[0] = (C[0][2] - C[2][0]) / (4 * q2); q[1] = (C[0][1] + C[1][0]) / (4 * q2); q[2] = q2;
        q[3] = (C[1][2] + C[2][1]) / (4 * q2);
    } else {
        const double q3 = 0.5 * sqrt(1 + 2 * C[2][2] - tr);
        q[0] = (C[1][0] - C[0][1]) / (4 * q3); q[1] = (C[0][2] + C[2][0]) / (4 * q3);
        q[2] = (C[1][2] + C[2][1]) / (4 * q3); q[3] = q3;
    }
    if (q[0] < 0)
        for (int k = 0; k < 4; k++) q[k] = -q[k];
}

/* ------------------------------------------------------------------ start state */
static double input_of(const ffm_inst *s, int role) {
    for (int i = 0; i < s->d->n_inputs; i++)
        if (s->d->inputs[i].role == role) return s->u[i];
    return 0.0;
}

/* the derivatives of the loads' auxiliary states at (t0, x) with the current inputs into out (the
 * state's last n_aux of fc_rhs; scratch: s->fd_plus) */
static int aux_derivative(ffm_inst *s, const double *x, double *out) {
    const ffm_desc *d = s->d;
    fc_inputs fi;
    double thd, n2;
    int rc;
    load_inputs(s, s->u, s->t0, &fi, &thd, &n2);
    rc = fc_rhs(&s->m, s->t0, x, &fi, thd, n2, s->fd_plus, &s->w);
    if (rc != FC_OK)
        return fail(s, FFM_ERROR, "the loads' auxiliary states cannot be started at t = %.9g s: the equations cannot "
                    "be evaluated (%s)", s->t0, rc == FC_ERR_SINGULAR ? "singular mass matrix" : "work buffer");
    memcpy(out, s->fd_plus + d->size - d->n_aux, sizeof(double) * (size_t)d->n_aux);
    return FFM_OK;
}

#define AUX_NEWTON_MAX 8

/* the loads' auxiliary states at t0 into the last n_aux of x (flexfmu.loads aux_initial, as
 * propagate.initial_state: from x before any velocity jump): the constants, then the states at rest
 * (FFM_AUX_REST: their derivative vanishes) by Newton's method on the compiled derivative, the slope
 * of each from a step of its nominal size.  A state at rest relaxes towards a value that does not
 * depend on it (a thermal lag, H4: x_dot = (kappa_qs - x) / tau): one step solves it, the next ones
 * confirm it to rounding; anything else is reported, not returned half-solved. */
static int aux_start(ffm_inst *s, double *x) {
    const ffm_desc *d = s->d;
    const int first = d->size - d->n_aux;
    double *a = x + first, *f0 = s->fd_minus, *f1 = s->fd_minus + d->n_aux;
    int n_rest = 0;
    for (int k = 0; k < d->n_aux; k++) {
        a[k] = d->aux_starts[k].mode == FFM_AUX_VALUE ? d->aux_starts[k].value : 0.0;
        n_rest += d->aux_starts[k].mode == FFM_AUX_REST;
    }
    if (!n_rest) return FFM_OK;
    for (int it = 0; it < AUX_NEWTON_MAX; it++) {
        int done = 1;
        memcpy(s->fd_x, x, sizeof(double) * (size_t)d->size);
        for (int k = 0; k < d->n_aux; k++)
            if (d->aux_starts[k].mode == FFM_AUX_REST) s->fd_x[first + k] += d->nominal[first + k];
        if (aux_derivative(s, x, f0) != FFM_OK || aux_derivative(s, s->fd_x, f1) != FFM_OK) return FFM_ERROR;
        for (int k = 0; k < d->n_aux; k++) {
            double slope, step;
            if (d->aux_starts[k].mode != FFM_AUX_REST) continue;
            slope = (f1[k] - f0[k]) / d->nominal[first + k];
            step = f0[k] / slope;
            if (!(isfinite(step) && slope != 0.0))
                return fail(s, FFM_ERROR, "the load state %s cannot be started at rest at t = %.9g s: its derivative "
                            "%g does not change with it (slope %g)", d->state_names[first + k], s->t0, f0[k], slope);
            a[k] -= step;
            if (fabs(step) > 8.0 * DBL_EPSILON * fabs(a[k])) done = 0;
        }
        if (done) return FFM_OK;
    }
    return fail(s, FFM_ERROR, "the loads' auxiliary states do not come to rest at t = %.9g s in %d Newton steps (the "
                "derivatives of states started at rest must not depend on each other)", s->t0, AUX_NEWTON_MAX);
}

/* x at t0 from the parameters and the theta_dot input (simulate.initial_state), the loads'
 * auxiliary states, after the velocity jump of a deployment that starts or stops at t0 */
static int start_state(ffm_inst *s, double *x) {
    const ffm_desc *d = s->d;
    const int n = d->n;
    const double pitch = par_of(s, FFM_PAR_INITIAL, 0, 0.0), roll = par_of(s, FFM_PAR_INITIAL, 1, 0.0);
    const double yaw = par_of(s, FFM_PAR_INITIAL, 2, 0.0);
    const double rates[3] = {par_of(s, FFM_PAR_INITIAL, 3, 0.0), par_of(s, FFM_PAR_INITIAL, 4, 0.0),
                             par_of(s, FFM_PAR_INITIAL, 5, 0.0)};
    const double theta_dot = input_of(s, FFM_IN_THETA_DOT);
    const double cr = cos(roll), sr = sin(roll), cy = cos(yaw), sy = sin(yaw);
    /* E = [pitch column, roll column, yaw column] (attitude.euler_rate_matrix) */
    const double E[3][3] = {{cy * cr, -sy, 0.0}, {-sr, 0.0, 1.0}, {sy * cr, cy, 0.0}};
    double C[3][3];
    euler_to_dcm(pitch, roll, yaw, C);
    dcm_to_quat((const double (*)[3])C, x);
    for (int a = 0; a < 3; a++) {
        const double w_BO = E[a][0] * rates[0] + E[a][1] * rates[1] + E[a][2] * rates[2];
        x[4 + a] = w_BO + theta_dot * C[0][a];
    }
    memcpy(x + 7, d->p0, sizeof(double) * (size_t)n);
    for (int k = 0; k < d->n_params; k++) {
        const ffm_param *pp = d->params + k;
        const double delta = s->par[k] - pp->start;
        if (pp->role != FFM_PAR_TIP || delta == 0.0) continue;   /* the built p0, bit for bit */
        for (int c = 0; c < n; c++) x[7 + c] += delta * d->tip_shape[(size_t)pp->index * (size_t)n + (size_t)c];
    }
    memcpy(x + 7 + n, d->pdot0, sizeof(double) * (size_t)n);
    memcpy(x + 7 + 2 * n, d->wheel0, sizeof(double) * (size_t)d->n_wheels);
    if (d->n_aux && aux_start(s, x) != FFM_OK) return FFM_ERROR;
    if (fp_jump(s->prop, s->t0, x, x) != FP_OK)
        return fail(s, FFM_ERROR, "%s", fp_message(s->prop));
    return FFM_OK;
}

/* "<where>non-finite input a = nan, b = inf" (the slave's words), or FFM_OK */
static int check_inputs(ffm_inst *s, const double *u, const char *where) {
    size_t len;
    int bad = 0;
    snprintf(s->msg, sizeof s->msg, "%snon-finite input ", where);
    for (int i = 0; i < s->d->n_inputs; i++)
        if (!isfinite(u[i])) {
            len = strlen(s->msg);
            snprintf(s->msg + len, sizeof s->msg - len, "%s%s = %g", bad ? ", " : "", s->d->inputs[i].name, u[i]);
            bad = 1;
        }
    if (!bad) s->msg[0] = '\0';
    return bad ? FFM_ERROR : FFM_OK;
}

int ffm_initialize(ffm_inst *s) {
    const ffm_desc *d = s->d;
    if (ffm_check_parameters(s) != FFM_OK) return FFM_ERROR;
    if (check_inputs(s, s->u, "") != FFM_OK) return FFM_ERROR;
    if (ffm_configure(s) != FFM_OK) return FFM_ERROR;
    fp_set_step(s->prop, 0.0);                  /* the first step is selected as scipy does */
    if (start_state(s, s->x) != FFM_OK) return FFM_ERROR;
    s->t = s->t0;
    memcpy(s->u_out, s->u, sizeof(double) * (size_t)d->n_inputs);
    /* the events at t0 are handled: the next one is after t0 */
    s->bp_next = 0;
    while (s->bp_next < s->n_bp && s->bp_t[s->bp_next] <= s->t0 + near_eps(s->bp_t[s->bp_next])) s->bp_next++;
    s->tab_next = 0;
    while (s->tab_next < d->n_table_bp && d->table_bp[s->tab_next] <= s->t0 + near_eps(d->table_bp[s->tab_next]))
        s->tab_next++;
    s->n_steps = 0;
    s->preview_ok = 0;
    ffm_invalidate(s);
    if (s->tol_defined && s->tol != par_of(s, FFM_PAR_RTOL, 0, s->tol))   /* not silently: the host asked */
        ffm_logf(s, FFM_WARNING, "logStatusWarning", "the tolerance %.17g the host set (fmi2SetupExperiment or "
                 "fmi3EnterInitializationMode) is not used: the parameter rtol = %.17g sets the integration tolerance",
                 s->tol, par_of(s, FFM_PAR_RTOL, 0, 0.0));
    return FFM_OK;
}

int ffm_preview(ffm_inst *s) {
    int ok;
    if (s->preview_ok) return FFM_OK;
    ok = ffm_check_parameters(s) == FFM_OK && ffm_configure(s) == FFM_OK && start_state(s, s->x) == FFM_OK;
    s->t = s->t0;
    ffm_invalidate(s);
    if (!ok) {                                  /* reported by fmi2ExitInitializationMode */
        for (int i = 0; i < s->d->size; i++) s->x[i] = NAN;
        for (int i = 0; i < s->d->n_outputs; i++) s->y[i] = NAN;
        for (int i = 0; i < s->d->size; i++) s->xdot[i] = NAN;
        s->y_level = 2;
        s->xdot_ok = 1;
    }
    s->preview_ok = 1;
    return FFM_OK;
}

/* ------------------------------------------------------------------ co-simulation */
static const char *const AXIS[3] = {"pitch", "roll", "yaw"};

int ffm_do_step(ffm_inst *s, double t, double dt) {
    const ffm_desc *d = s->d;
    fp_advance *a = &s->adv;
    fc_inputs fi;
    double thd, n2, h_before, ang[3], lim, seg_a;
    const double t_end = t + dt;
    char where[96];
    int rc, k = 0;
    if (!(isfinite(t) && isfinite(dt) && dt > 0.0))
        return fail(s, FFM_ERROR, "doStep at t = %.17g s: invalid communication step %.17g s (must be finite and > 0)",
                    t, dt);
    if (fabs(t - s->t) > near_eps(t))
        return fail(s, FFM_ERROR, "doStep at t = %.17g s but the FMU is at t = %.17g s", t, s->t);
    snprintf(where, sizeof where, "doStep at t = %.9g s: ", t);
    if (check_inputs(s, s->u, where) != FFM_OK) return FFM_ERROR;
    memcpy(s->xw, s->x, sizeof(double) * (size_t)d->size);
    h_before = fp_get_step(s->prop);
    /* one call per segment between the break times of the time tables (the inputs affine on each) */
    seg_a = t;
    while (k < d->n_table_bp && d->table_bp[k] <= t + near_eps(t)) k++;
    for (;;) {
        const double seg_b = k < d->n_table_bp && d->table_bp[k] < t_end - near_eps(t_end) ? d->table_bp[k] : t_end;
        load_inputs(s, s->u, seg_a, &fi, &thd, &n2);
        check_loads_orbit(s, seg_a, thd);
        if (d->n_tables && fp_set_input_rates(s->prop, seg_a, s->torque_rate, s->Q_rate) != FP_OK) {
            fp_set_input_rates(s->prop, 0.0, NULL, NULL);
            return fail(s, FFM_ERROR, "doStep at t = %.9g s refused: %s", t, fp_message(s->prop));
        }
        memset(a, 0, sizeof *a);
        a->t = seg_a;
        a->t_end = seg_b;
        a->x = s->xw;
        a->torque = s->torque;
        a->Q = s->Q;
        a->wheel = s->wheel;
        a->theta_dot = thd;
        a->n2 = n2;
        a->orbit = FP_ORBIT_HELD;
        rc = fp_advance_call(s->prop, a);
        if (rc != FP_OK || seg_b >= t_end) break;
        seg_a = seg_b;
        k++;
    }
    if (d->n_tables) fp_set_input_rates(s->prop, 0.0, NULL, NULL);
    if (rc == FP_BAD_INPUT) {
        fp_set_step(s->prop, h_before);
        return fail(s, FFM_ERROR, "doStep at t = %.9g s refused: %s", t, a->message);
    }
    if (rc != FP_OK) {                          /* the state stays at the step's start */
        static const char head[] = "integration failed at t = ";
        const char *why = a->message;
        if (strncmp(why, head, sizeof head - 1) == 0 && strstr(why, ": ")) why = strstr(why, ": ") + 2;
        fp_set_step(s->prop, h_before);         /* the slave's words: the time reached, the step, the reason */
        return fail(s, FFM_DISCARD, "integration failed at t = %.9g s (step from %.9g s, size %.6g s): %s", a->t_out, t,
                    dt, why);
    }
    for (int i = 0; i < d->size; i++)
        if (!isfinite(s->xw[i])) {
            fp_set_step(s->prop, h_before);
            return fail(s, FFM_DISCARD, "integration failed at t = %.9g s (step from %.9g s, size %.6g s): %s = %g "
                        "is not finite", t_end, t, dt, d->state_names[i], s->xw[i]);
        }
    ffm_angles(s->xw, ang);
    if (!(isfinite(ang[0]) && isfinite(ang[1]) && isfinite(ang[2]))) {
        fp_set_step(s->prop, h_before);
        return fail(s, FFM_DISCARD, "non-finite libration angles at t = %.9g s", t_end);
    }
    memcpy(s->x, s->xw, sizeof(double) * (size_t)d->size);
    s->t = t_end;
    memcpy(s->u_out, s->u, sizeof(double) * (size_t)d->n_inputs);
    ffm_invalidate(s);
    s->n_steps++;
    /* the tumble limit, at the communication point (the slave's check: the outputs show it) */
    lim = par_of(s, FFM_PAR_TUMBLE, 0, INFINITY);
    for (int k = 0; k < 3; k++)
        if (fabs(ang[k]) > lim)
            return fail(s, FFM_DISCARD, "tumbling: |%s| = %.6g rad exceeds tumble_limit = %.6g rad at t = %.9g s",
                        AXIS[k], fabs(ang[k]), lim, t_end);
    return FFM_OK;
}

/* ------------------------------------------------------------------ evaluations */
int ffm_derivatives(ffm_inst *s) {
    fc_inputs fi;
    double thd, n2;
    int rc;
    if (s->xdot_ok) return FFM_OK;
    load_inputs(s, eval_inputs(s), s->t, &fi, &thd, &n2);
    check_loads_orbit(s, s->t, thd);
    fi.lengths = me_lengths(s, s->t);
    rc = fc_rhs(&s->m, s->t, s->x, &fi, thd, n2, s->xdot, &s->w);
    if (rc == FC_ERR_SINGULAR)
        return fail(s, FFM_DISCARD, "the mass matrix is singular at t = %.9g s: no derivatives", s->t);
    if (rc != FC_OK) return fail(s, FFM_ERROR, "fc_rhs failed (%d) at t = %.9g s", rc, s->t);
    s->xdot_ok = 1;
    return FFM_OK;
}

int ffm_outputs(ffm_inst *s, int full) {
    fc_inputs fi;
    double thd, n2;
    const int want = full ? 2 : 1;
    int rc;
    if (s->y_level >= want) return FFM_OK;
    load_inputs(s, eval_inputs(s), s->t, &fi, &thd, &n2);
    fi.lengths = me_lengths(s, s->t);
    rc = fc_outputs(&s->m, s->t, s->x, &fi, thd, n2, full, s->y, &s->w);
    s->y_level = want;
    if (rc == FC_ERR_SINGULAR) {                /* data, as the slave's: NaN in the dynamic outputs */
        ffm_logf(s, FFM_WARNING, "logStatusWarning", "the mass matrix is singular at t = %.9g s: the outputs that "
                 "need the accelerations are NaN", s->t);
        return FFM_OK;
    }
    if (rc != FC_OK) return fail(s, FFM_ERROR, "fc_outputs failed (%d) at t = %.9g s", rc, s->t);
    return FFM_OK;
}

double ffm_event_indicator(const ffm_inst *s) {
    double ang[3], worst;
    ffm_angles(s->x, ang);
    worst = fabs(ang[0]);
    if (fabs(ang[1]) > worst) worst = fabs(ang[1]);
    if (fabs(ang[2]) > worst) worst = fabs(ang[2]);
    return par_of(s, FFM_PAR_TUMBLE, 0, INFINITY) - worst;
}

int ffm_next_event(const ffm_inst *s, double *next_time) {
    const int dep = s->bp_next < s->n_bp, tab = s->tab_next < s->d->n_table_bp;
    if (!dep && !tab) return 0;
    if (dep && tab)
        *next_time = fmin(s->bp_t[s->bp_next], s->d->table_bp[s->tab_next]);
    else
        *next_time = dep ? s->bp_t[s->bp_next] : s->d->table_bp[s->tab_next];
    return 1;
}

int ffm_event_update(ffm_inst *s, int *values_changed, int *terminate, int *next_defined, double *next_time) {
    double last_jump = -INFINITY, ang[3], lim;
    *values_changed = *terminate = 0;
    while (s->bp_next < s->n_bp && s->bp_t[s->bp_next] <= s->t + near_eps(s->bp_t[s->bp_next])) {
        const double tb = s->bp_t[s->bp_next];
        /* one jump covers breakpoints within near_eps: it takes the lengths at tb -+ eps */
        if (s->bp_jump[s->bp_next] && fabs(tb - last_jump) > near_eps(tb)) {
            if (fp_jump(s->prop, tb, s->x, s->x) != FP_OK)
                return fail(s, FFM_ERROR, "time event at t = %.9g s: %s", s->t, fp_message(s->prop));
            *values_changed = 1;
            last_jump = tb;
            ffm_invalidate(s);
            ffm_logf(s, FFM_OK, "logEvents", "time event at t = %.9g s: deployment breakpoint %.9g s, the velocity "
                     "jump is applied", s->t, tb);
        } else {
            ffm_logf(s, FFM_OK, "logEvents", "time event at t = %.9g s: deployment breakpoint %.9g s", s->t, tb);
        }
        if (s->t > tb + near_eps(tb))
            ffm_logf(s, FFM_WARNING, "logStatusWarning", "the time event at t = %.9g s is handled late, at t = %.9g s "
                     "(the host did not stop at nextEventTime)", tb, s->t);
        s->bp_next++;
    }
    while (s->tab_next < s->d->n_table_bp &&
           s->d->table_bp[s->tab_next] <= s->t + near_eps(s->d->table_bp[s->tab_next])) {
        const double tb = s->d->table_bp[s->tab_next];
        ffm_logf(s, FFM_OK, "logEvents", "time event at t = %.9g s: break of a time-table load at %.9g s", s->t, tb);
        if (s->t > tb + near_eps(tb))
            ffm_logf(s, FFM_WARNING, "logStatusWarning", "the time event at t = %.9g s is handled late, at t = %.9g s "
                     "(the host did not stop at nextEventTime)", tb, s->t);
        s->tab_next++;
        ffm_invalidate(s);                      /* the right-hand side changes here */
    }
    ffm_angles(s->x, ang);
    lim = par_of(s, FFM_PAR_TUMBLE, 0, INFINITY);
    for (int k = 0; k < 3; k++)
        if (fabs(ang[k]) >= lim) {
            *terminate = 1;
            log_forced(s, FFM_WARNING, "logStatusWarning", "tumbling: |%s| = %.6g rad exceeds tumble_limit = %.6g "
                       "rad at t = %.9g s: terminateSimulation", AXIS[k], fabs(ang[k]), lim, s->t);
            break;
        }
    *next_defined = ffm_next_event(s, next_time);
    return FFM_OK;
}

/* ------------------------------------------------------------------ directional derivatives */
/* [x | x_dot | y] at (t, xv) with the inputs uv into out; FFM_ERROR when the model fails */
static int evaluate_all(ffm_inst *s, const double *xv, const double *uv, int need_xdot, int need_y, double *out) {
    const ffm_desc *d = s->d;
    fc_inputs fi;
    double thd, n2;
    int rc;
    load_inputs(s, uv, s->t, &fi, &thd, &n2);
    fi.lengths = me_lengths(s, s->t);
    memcpy(out, xv, sizeof(double) * (size_t)d->size);
    if (need_xdot) {
        rc = fc_rhs(&s->m, s->t, xv, &fi, thd, n2, out + d->size, &s->w);
        if (rc != FC_OK) return fail(s, FFM_ERROR, "the equations cannot be evaluated at t = %.9g s (%s)", s->t,
                                     rc == FC_ERR_SINGULAR ? "singular mass matrix" : "work buffer");
    }
    if (need_y) {
        rc = fc_outputs(&s->m, s->t, xv, &fi, thd, n2, 1, out + 2 * d->size, &s->w);
        if (rc != FC_OK) return fail(s, FFM_ERROR, "the outputs cannot be evaluated at t = %.9g s (%s)", s->t,
                                     rc == FC_ERR_SINGULAR ? "singular mass matrix" : "work buffer");
    }
    return FFM_OK;
}

static size_t slot_of(const ffm_desc *d, const ffm_var *v) {
    return v->kind == FFM_VAR_STATE ? (size_t)v->index
         : v->kind == FFM_VAR_DERIV ? (size_t)d->size + (size_t)v->index
                                    : 2 * (size_t)d->size + (size_t)v->index;
}

int ffm_directional(ffm_inst *s, const ffm_var *unknown, size_t n_unknown, const ffm_var *known, size_t n_known,
                    const double *dv_known, double *dv_unknown) {
    const ffm_desc *d = s->d;
    const double *u0 = eval_inputs(s);
    const double rel = cbrt(DBL_EPSILON);       /* central differences: error ~ h^2 + eps / h */
    int need_xdot = 0, need_y = 0;
    for (size_t i = 0; i < n_unknown; i++) {
        dv_unknown[i] = 0.0;
        if (unknown[i].kind == FFM_VAR_DERIV) need_xdot = 1;
        if (unknown[i].kind == FFM_VAR_OUTPUT) need_y = 1;
    }
    for (size_t j = 0; j < n_known; j++) {
        const ffm_var *kv = known + j;
        double *slot, v0, h, vp, vm;
        if (dv_known[j] == 0.0) continue;
        memcpy(s->fd_x, s->x, sizeof(double) * (size_t)d->size);
        memcpy(s->fd_u, u0, sizeof(double) * (size_t)d->n_inputs);
        slot = kv->kind == FFM_VAR_STATE ? s->fd_x + kv->index : s->fd_u + kv->index;
        v0 = *slot;
        h = rel * fmax(fabs(v0), kv->kind == FFM_VAR_STATE ? d->nominal[kv->index] : d->inputs[kv->index].nominal);
        vp = v0 + h;
        vm = v0 - h;
        *slot = vp;
        if (evaluate_all(s, s->fd_x, s->fd_u, need_xdot, need_y, s->fd_plus) != FFM_OK) return FFM_ERROR;
        *slot = vm;
        if (evaluate_all(s, s->fd_x, s->fd_u, need_xdot, need_y, s->fd_minus) != FFM_OK) return FFM_ERROR;
        for (size_t i = 0; i < n_unknown; i++) {
            const size_t k = slot_of(d, unknown + i);
            dv_unknown[i] += (s->fd_plus[k] - s->fd_minus[k]) / (vp - vm) * dv_known[j];
        }
    }
    return FFM_OK;
}

/* ------------------------------------------------------------------ FMU states */
typedef struct ffm_state_head {
    uint64_t magic, fingerprint;
    uint32_t version, n_doubles;
    int32_t phase, is_me, bp_next, tol_defined, preview_ok, tab_next;    /* tab_next: was reserved (0) */
} ffm_state_head;

static size_t state_doubles(const ffm_desc *d) {
    return 5 + (size_t)d->size + 2 * (size_t)d->n_inputs + (size_t)d->n_params;
}

size_t ffm_snapshot_size(const ffm_inst *s) {
    return sizeof(ffm_state_head) + sizeof(double) * state_doubles(s->d) + sizeof(uint64_t);
}

/* FNV-1a, 64 bits */
static uint64_t checksum(const unsigned char *p, size_t len) {
    uint64_t h = 0xcbf29ce484222325ULL;
    for (size_t i = 0; i < len; i++) {
        h ^= p[i];
        h *= 0x100000001b3ULL;
    }
    return h;
}

void ffm_snapshot(const ffm_inst *s, void *buf) {
    const ffm_desc *d = s->d;
    ffm_state_head head;
    unsigned char *b = (unsigned char *)buf;
    double *v = (double *)(void *)(b + sizeof head);
    size_t k = 0;
    uint64_t sum;
    memset(&head, 0, sizeof head);
    head.magic = FFM_STATE_MAGIC;
    head.fingerprint = d->fingerprint;
    head.version = FFM_STATE_VERSION;
    head.n_doubles = (uint32_t)state_doubles(d);
    head.phase = s->phase;
    head.is_me = s->is_me;
    head.bp_next = s->bp_next;
    head.tab_next = s->tab_next;
    head.tol_defined = s->tol_defined;
    head.preview_ok = 0;
    memcpy(b, &head, sizeof head);
    v[k++] = s->t0;
    v[k++] = s->tol;
    v[k++] = s->t;
    v[k++] = s->prop ? fp_get_step(s->prop) : 0.0;      /* the integrator's next step: part of the state */
    v[k++] = (double)s->n_steps;
    memcpy(v + k, s->x, sizeof(double) * (size_t)d->size); k += (size_t)d->size;
    memcpy(v + k, s->u, sizeof(double) * (size_t)d->n_inputs); k += (size_t)d->n_inputs;
    memcpy(v + k, s->u_out, sizeof(double) * (size_t)d->n_inputs); k += (size_t)d->n_inputs;
    memcpy(v + k, s->par, sizeof(double) * (size_t)d->n_params); k += (size_t)d->n_params;
    sum = checksum(b, sizeof head + sizeof(double) * k);
    memcpy(b + sizeof head + sizeof(double) * k, &sum, sizeof sum);
}

const char *ffm_snapshot_problem(ffm_inst *s, const void *buf, size_t size, int check_sum) {
    static const char *const kinds[2] = {"a co-simulation", "a model-exchange"};
    ffm_state_head head;
    const size_t want = ffm_snapshot_size(s);
    uint64_t sum;
    ffm_inst *w = s;                            /* its message buffer holds the reason */
    if (!buf) return "the FMU state is NULL";
    if (size < sizeof head) {
        snprintf(w->msg, sizeof w->msg, "the %zu bytes are not a state of a native flexfmu FMU (too short)", size);
        return w->msg;
    }
    memcpy(&head, buf, sizeof head);
    if (head.magic != FFM_STATE_MAGIC) return "the bytes are not a state of a native flexfmu FMU (no FLXLNST1 header)";
    if (head.fingerprint != s->d->fingerprint) {
        snprintf(w->msg, sizeof w->msg, "the FMU state was made by another FMU (model fingerprint %016llx; this FMU, "
                 "%s, has %016llx)", (unsigned long long)head.fingerprint, s->d->model_identifier,
                 (unsigned long long)s->d->fingerprint);
        return w->msg;
    }
    if (head.version != FFM_STATE_VERSION || head.n_doubles != state_doubles(s->d) || size != want) {
        snprintf(w->msg, sizeof w->msg, "the FMU state has %zu bytes (version %u, %u values); this FMU's states have "
                 "%zu (version %u, %zu values): truncated, padded or of another version", size, head.version,
                 head.n_doubles, want, FFM_STATE_VERSION, state_doubles(s->d));
        return w->msg;
    }
    if ((head.is_me != 0) != (s->is_me != 0)) {
        snprintf(w->msg, sizeof w->msg, "the FMU state was made by %s instance; this is %s instance",
                 kinds[head.is_me != 0], kinds[s->is_me != 0]);
        return w->msg;
    }
    if (check_sum) {
        memcpy(&sum, (const unsigned char *)buf + want - sizeof sum, sizeof sum);
        if (sum != checksum((const unsigned char *)buf, want - sizeof sum))
            return "the FMU state is corrupted (checksum mismatch)";
    }
    return NULL;
}

int ffm_restore(ffm_inst *s, const void *buf) {
    const ffm_desc *d = s->d;
    const int live = FFM_ST_STEP_COMPLETE | FFM_ST_STEP_FAILED | FFM_ST_EVENT | FFM_ST_CONT | FFM_ST_TERMINATED;
    ffm_state_head head;
    const double *v = (const double *)(const void *)((const unsigned char *)buf + sizeof head);
    double h;
    size_t k = 0;
    memcpy(&head, buf, sizeof head);
    s->t0 = v[k++];
    s->tol = v[k++];
    s->t = v[k++];
    h = v[k++];
    s->n_steps = (long)v[k++];
    memcpy(s->x, v + k, sizeof(double) * (size_t)d->size); k += (size_t)d->size;
    memcpy(s->u, v + k, sizeof(double) * (size_t)d->n_inputs); k += (size_t)d->n_inputs;
    memcpy(s->u_out, v + k, sizeof(double) * (size_t)d->n_inputs); k += (size_t)d->n_inputs;
    memcpy(s->par, v + k, sizeof(double) * (size_t)d->n_params);
    s->phase = head.phase;
    s->bp_next = head.bp_next;
    s->tab_next = head.tab_next;
    s->tol_defined = head.tol_defined;
    s->preview_ok = 0;
    s->error_cause[0] = '\0';
    if (s->phase == FFM_ST_ERROR)
        snprintf(s->error_cause, sizeof s->error_cause, "restored from an FMU state saved in state Error");
    ffm_invalidate(s);
    if (s->phase & live) {                      /* the configuration of the saved parameters, the saved step */
        if (ffm_configure(s) != FFM_OK) return FFM_ERROR;
        fp_set_step(s->prop, h);
        if (s->bp_next < 0 || s->bp_next > s->n_bp)
            return fail(s, FFM_ERROR, "the FMU state's event index %d is outside 0 .. %d", s->bp_next, s->n_bp);
        if (s->tab_next < 0 || s->tab_next > d->n_table_bp)
            return fail(s, FFM_ERROR, "the FMU state's time-table event index %d is outside 0 .. %d", s->tab_next,
                        (int)d->n_table_bp);
    }
    return FFM_OK;
}
