/* fl_loads: the registry, the data check and the generalized-force assembly (see fl_loads.h). */
#include "fl_loads.h"
#include "flexcore.h"           /* its declaration of fl_apply: the compiler checks the two agree */

#include <math.h>
#include <stdio.h>
#include <string.h>

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

/* The registry: one row per kind (name, inputs, states when it has them: 0 or this, the inputs of a row with
 * states: a CMG's gimbal angle state takes only its rate), in any order (Python asks fl_kind_index by name).
 * Adding a kind
 * adds its C file (loads/fl_<kind>.c, compiled by every build: native/build.py lists every .c file of loads/) and its
 * two lines here. */
void fl_srp_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc);
void fl_drag_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc);
void fl_magnetic_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc);
void fl_thermal_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc);
void fl_thruster_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc);
void fl_cmg_apply(const fl_ctx *c, const fl_env *env, const fl_row *r, const double *u, fl_acc *acc);

static const fl_kind FL_KINDS[] = {
    {"srp", 3, 0, 3, fl_srp_apply},
    {"drag", 1, 0, 1, fl_drag_apply},
    {"magnetic", 3, 0, 3, fl_magnetic_apply},
    {"thermal", 3, 3, 3, fl_thermal_apply},
    {"thruster", 1, 3, 1, fl_thruster_apply},
    {"cmg", 3, 1, 1, fl_cmg_apply},
};
#define FL_N_KINDS ((int)(sizeof FL_KINDS / sizeof FL_KINDS[0]))

int fl_kind_index(const char *name) {
    for (int i = 0; i < FL_N_KINDS; i++)
        if (strcmp(FL_KINDS[i].name, name) == 0) return i;
    return -1;
}

int fl_sizeof_env(void) { return (int)sizeof(fl_env); }

static int range_ok(int64_t off, int64_t count, int64_t total) {
    return off >= 0 && count >= 0 && off + count <= total;
}

int fl_init(fl_env *env, const int32_t *iv, int64_t n_ints, const double *dv, int64_t n_doubles, double *u,
            char *err, int err_len) {
    const int32_t head = (int32_t)(sizeof(fl_header) / sizeof(int32_t)), row = (int32_t)(sizeof(fl_row) / 4);
    const fl_header *h = (const fl_header *)iv;
    if (err && err_len > 0) err[0] = '\0';
#define FL_FAIL(...) do { if (err && err_len > 0) snprintf(err, (size_t)err_len, __VA_ARGS__); return 1; } while (0)
    if (!iv || n_ints < head) FL_FAIL("loads data: %lld ints, the header needs %d", (long long)n_ints, head);
    if (h->magic != FL_MAGIC) FL_FAIL("loads data: bad magic 0x%08x (not a flexfmu loads block)", (unsigned)h->magic);
    if (h->version != FL_VERSION) FL_FAIL("loads data: version %d, this build reads %d", h->version, FL_VERSION);
    if (h->header_ints != head || h->n_ints != n_ints || h->n_doubles != n_doubles)
        FL_FAIL("loads data: header says %d header ints, %d ints, %d doubles; got %d, %lld, %lld", h->header_ints,
                h->n_ints, h->n_doubles, head, (long long)n_ints, (long long)n_doubles);
    if (h->n < 0 || h->n_loads < 0 || h->n_inputs < 0 || h->n_aux < 0 || h->n_dep < 0 ||
        !range_ok(head, (int64_t)h->n_loads * row, n_ints) ||
        !range_ok(h->off_flow, (int64_t)h->n_dep * (FL_FLOW_HEAD + 3 * h->n), n_doubles))
        FL_FAIL("loads data: n = %d, %d loads, %d inputs, %d states, %d deploying members do not fit", h->n,
                h->n_loads, h->n_inputs, h->n_aux, h->n_dep);
    if (h->n_inputs > 0 && !u) FL_FAIL("loads data: %d inputs but no input array", h->n_inputs);
    const fl_row *rows = (const fl_row *)(iv + head);
    for (int i = 0; i < h->n_loads; i++) {
        const fl_row *r = rows + i;
        if (r->kind < 0 || r->kind >= FL_N_KINDS) FL_FAIL("loads data: load %d has kind %d (registry: %d kinds)", i,
                                                           r->kind, FL_N_KINDS);
        if (r->dep < -1 || r->dep >= h->n_dep)
            FL_FAIL("loads data: load %d (%s) follows deploying member %d (the model has %d)", i,
                    FL_KINDS[r->kind].name, r->dep, h->n_dep);
        const int64_t stride = FL_FACET_HEAD + 3 * h->n + (r->dep >= 0 ? FL_DEP_FACET_EXTRA + 3 * h->n : 0);
        const int n_in = r->n_aux ? FL_KINDS[r->kind].n_inputs_aux : FL_KINDS[r->kind].n_inputs;
        if (!range_ok(r->off_facets, (int64_t)r->n_facets * stride, n_doubles) ||
            !range_ok(r->off_par, r->n_par, n_doubles) ||
            !range_ok(r->off_input, n_in, h->n_inputs) ||
            !range_ok(r->off_aux, r->n_aux, h->n_aux))
            FL_FAIL("loads data: load %d (%s) has its facets, parameters, inputs or states outside the data", i,
                    FL_KINDS[r->kind].name);
        if (r->n_aux != 0 && r->n_aux != FL_KINDS[r->kind].n_aux)
            FL_FAIL("loads data: load %d (%s) has %d states, its kind %d or none", i, FL_KINDS[r->kind].name,
                    r->n_aux, FL_KINDS[r->kind].n_aux);
    }
#undef FL_FAIL
    env->iv = iv;
    env->dv = dv;
    env->h = h;
    env->rows = rows;
    env->u = u;
    return 0;
}

/* ------------------------------------------------------------------ helpers */
static void cross3(const double *a, const double *b, double *c) {
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

void fl_to_B(const fl_ctx *c, const double *v_N, double *v_B) {
    for (int a = 0; a < 3; a++)
        v_B[a] = c->C_BN[3 * a] * v_N[0] + c->C_BN[3 * a + 1] * v_N[1] + c->C_BN[3 * a + 2] * v_N[2];
}

int fl_facet_stride(const fl_ctx *c, const fl_row *r) {
    return FL_FACET_HEAD + 3 * c->n + (r->dep >= 0 ? FL_DEP_FACET_EXTRA + 3 * c->n : 0);
}

/* a deploying row's (l, l_dot) (fl_apply checked dep against n_dep) */
static double dep_length(const fl_ctx *c, const fl_row *r) { return c->lens[r->dep]; }
static double dep_rate(const fl_ctx *c, const fl_row *r) { return c->lens[c->n_dep + r->dep]; }

void fl_facet_position(const fl_ctx *c, const fl_row *r, const double *facet, double *rho) {
    const double *Phi = facet + FL_FACET_HEAD;
    for (int a = 0; a < 3; a++) {
        double v = facet[a];
        for (int k = 0; k < c->n; k++) v += Phi[a * c->n + k] * c->p[k];
        rho[a] = v;
    }
    if (r->dep >= 0) {                   /* at the fraction xi of the current length along e1 */
        const double *ext = Phi + 3 * c->n, xl = ext[0] * dep_length(c, r);
        for (int a = 0; a < 3; a++) rho[a] += xl * ext[1 + a];
    }
}

double fl_facet_area(const fl_ctx *c, const fl_row *r, const double *facet) {
    return r->dep >= 0 ? facet[6] * dep_length(c, r) : facet[6];
}

void fl_facet_velocity(const fl_ctx *c, const fl_row *r, const double *facet, double *v) {
    const double *Phi = facet + FL_FACET_HEAD;
    for (int a = 0; a < 3; a++) {
        double s = 0.0;
        for (int k = 0; k < c->n; k++) s += Phi[a * c->n + k] * c->pd[k];
        v[a] = s;
    }
    if (r->dep >= 0) {                   /* the deployment flow: l' e1 + xi' dPhi p (eq. 10, first order) */
        const double *ext = Phi + 3 * c->n, *dPhi = ext + FL_DEP_FACET_EXTRA;
        const double l = dep_length(c, r), ld = dep_rate(c, r), xid = ld * (1.0 - ext[0]) / l;
        for (int a = 0; a < 3; a++) {
            double s = 0.0;
            for (int k = 0; k < c->n; k++) s += dPhi[a * c->n + k] * c->p[k];
            v[a] += ld * ext[1 + a] + xid * s;
        }
    }
}

void fl_facet_force(const fl_ctx *c, const double *facet, const double *rho, const double *F, fl_acc *acc) {
    const double *Phi = facet + FL_FACET_HEAD;
    double m[3];
    cross3(rho, F, m);
    for (int a = 0; a < 3; a++) {
        acc->F[a] += F[a];
        acc->tau_O[a] += m[a];
    }
    for (int k = 0; k < c->n; k++)
        acc->Qneg[k] -= Phi[k] * F[0] + Phi[c->n + k] * F[1] + Phi[2 * c->n + k] * F[2];
}

int fl_eclipsed(const double *r_N, const double *s_N, double radius) {
    const double along = r_N[0] * s_N[0] + r_N[1] * s_N[1] + r_N[2] * s_N[2];
    if (along >= 0.0) return 0;
    const double px = r_N[0] - along * s_N[0], py = r_N[1] - along * s_N[1], pz = r_N[2] - along * s_N[2];
    return px * px + py * py + pz * pz < radius * radius;
}

/* ------------------------------------------------------------------ assembly */
/* the deployment part of the CM velocity relative to O_c into c->v_flow (fl_loads.h, the flow table) */
static void deployment_flow(const fl_env *env, fl_ctx *c) {
    const int n = c->n, nd = c->n_dep;
    c->v_flow[0] = c->v_flow[1] = c->v_flow[2] = 0.0;
    for (int d = 0; d < nd; d++) {
        const double *row = env->dv + env->h->off_flow + (int64_t)d * (FL_FLOW_HEAD + 3 * n);
        const double *Pbar = row + FL_FLOW_HEAD, l = c->lens[d], k = row[0] * c->lens[nd + d];
        for (int a = 0; a < 3; a++) {
            double s = 0.0;
            for (int j = 0; j < n; j++) s += Pbar[a * n + j] * c->p[j];
            c->v_flow[a] += k * (row[1 + a] + l * row[4 + a] + s);
        }
    }
    for (int a = 0; a < 3; a++) c->v_flow[a] /= c->M;
}

void fl_apply(const fl_env *env, int n, double t, const double *x, const double *rc, const double *Sp, double M,
              double *A1, double *Kp, int n_aux, const double *aux, double *aux_dot, const double *lens, int n_dep) {
    fl_ctx c;
    fl_acc acc;
    const double *q = x;
    const double q0 = q[0], q1 = q[1], q2 = q[2], q3 = q[3];
    const double s = 2.0 / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3);
    /* C_OB (B -> O components), as dynamics/attitude.py quat_to_dcm */
    const double C[9] = {1.0 - s * (q2 * q2 + q3 * q3), s * (q1 * q2 - q0 * q3), s * (q1 * q3 + q0 * q2),
                         s * (q1 * q2 + q0 * q3), 1.0 - s * (q1 * q1 + q3 * q3), s * (q2 * q3 - q0 * q1),
                         s * (q1 * q3 - q0 * q2), s * (q2 * q3 + q0 * q1), 1.0 - s * (q1 * q1 + q2 * q2)};
    const double ct = cos(env->theta), st = sin(env->theta);
    /* C_NO (O -> N), columns x_O = (0, 0, 1), y_O = (cos, sin, 0), z_O = (-sin, cos, 0) */
    const double NO[9] = {0.0, ct, -st, 0.0, st, ct, 1.0, 0.0, 0.0};
    c.t = t;
    c.n = n;
    c.p = x + 7;
    c.pd = x + 7 + n;
    c.w = x + 4;
    for (int i = 0; i < 3; i++)          /* C_BN = C_OB^T C_NO^T */
        for (int j = 0; j < 3; j++)
            c.C_BN[3 * i + j] = C[i] * NO[3 * j] + C[3 + i] * NO[3 * j + 1] + C[6 + i] * NO[3 * j + 2];
    c.R = env->R;
    c.r_N[0] = env->R * ct;
    c.r_N[1] = env->R * st;
    c.r_N[2] = 0.0;
    c.v_N[0] = -env->mu_over_h * st;
    c.v_N[1] = env->mu_over_h * (env->e + ct);
    c.v_N[2] = 0.0;
    c.rc = rc;
    c.Sp = Sp;
    c.M = M;
    c.aux = aux;
    c.aux_dot = aux_dot;
    if (env->h->n_aux != n_aux) {       /* loads packed for another model: no silent states (fp_set_loads checks) */
        for (int k = 0; k < n_aux; k++) aux_dot[k] = NAN;
        c.aux = c.aux_dot = 0;
    }
    if (env->h->n_dep != n_dep || (n_dep > 0 && !lens)) {
        /* loads packed for another model: their lengths would be wrong, so nothing silent */
        for (int a = 0; a < 3; a++) A1[a] = NAN;
        for (int k = 0; k < n; k++) Kp[k] = NAN;
        return;
    }
    c.n_dep = n_dep;
    c.lens = lens;
    if (n_dep > 0) deployment_flow(env, &c);
    else c.v_flow[0] = c.v_flow[1] = c.v_flow[2] = 0.0;
    memset(&acc, 0, sizeof acc);
    acc.Qneg = Kp;
    for (int i = 0; i < env->h->n_loads; i++) {
        const fl_row *r = env->rows + i;
        FL_KINDS[r->kind].apply(&c, env, r, env->u + r->off_input, &acc);
    }
    /* eq. L1 into A1 (subtracted by the right-hand side), eq. L2's CM term into K p */
    double rcF[3];
    cross3(rc, acc.F, rcF);
    for (int a = 0; a < 3; a++) A1[a] -= acc.tau_O[a] - rcF[a] + acc.couple[a];
    for (int k = 0; k < n; k++) Kp[k] += (Sp[k] * acc.F[0] + Sp[n + k] * acc.F[1] + Sp[2 * n + k] * acc.F[2]) / M;
}
