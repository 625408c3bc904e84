/* flexcore: right-hand side and outputs of the equations of motion (see flexcore.h).
 *
 * Same equations as flexfmu.dynamics.eom.evaluate and outputs.evaluate_outputs,
 * arranged for speed:
 *   - sums over points are accumulated group by group over the group's local
 *     coordinates (k of them, not n), then scattered once into the n-sized sums;
 *     fixed-geometry groups use precomputed moments (LINEAR) or Gram matrices
 *     (GRAM), so their cost does not grow with the number of points;
 *   - cross products over points come from first and second moments
 *     (sum m rho x (w x (w x rho)) = (P w) x w), as in dynamics/fast.py;
 *   - the (3 + n) mass matrix is symmetric positive definite: Cholesky, with
 *     LU and partial pivoting as the fallback for degenerate input.
 * No allocation: every scratch array is carved from the caller's fc_work.
 */
#include "flexcore.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#ifndef FC_SOURCE_HASH
#define FC_SOURCE_HASH "unknown"
#endif

const char *fc_layout_fields(void) { return FC_LAYOUT_FIELDS; }
int fc_version(void) { return FC_VERSION; }
const char *fc_source_hash(void) { return FC_SOURCE_HASH; }
int fc_sizeof_model(void) { return (int)sizeof(fc_model); }

/* ------------------------------------------------------------------ block checks */
typedef struct {
    char *err;
    int len;
    int failed;
} fc_check;

static void fail(fc_check *c, const char *msg) {
    if (!c->failed && c->err && c->len > 0) {
        snprintf(c->err, (size_t)c->len, "flexcore data block: %s", msg);
    }
    c->failed = 1;
}

/* [off, off + count) must lie in [0, total); count 0 accepts any off >= -1 */
static int range_ok(int64_t off, int64_t count, int64_t total) {
    if (count == 0) return off >= -1;
    return off >= 0 && count > 0 && off + count <= total;
}

static void check_range(fc_check *c, const char *where, const char *name, int64_t off, int64_t count,
                        int64_t total, const char *array) {
    char msg[256];
    if (c->failed || range_ok(off, count, total)) return;
    snprintf(msg, sizeof msg, "%s: table %s [%lld, %lld) lies outside the %s array of %lld elements", where, name,
             (long long)off, (long long)(off + count), array, (long long)total);
    fail(c, msg);
}

static void check_loc(fc_check *c, const char *where, const int32_t *iv, int64_t n_ints, int32_t off, int32_t k,
                      int32_t n) {
    char msg[256];
    check_range(c, where, "off_loc_i", off, k, n_ints, "int");
    if (c->failed) return;
    for (int32_t i = 0; i < k; i++) {
        if (iv[off + i] < 0 || iv[off + i] >= n) {
            snprintf(msg, sizeof msg, "%s: local coordinate %d is %d, outside [0, n = %d)", where, i, iv[off + i], n);
            fail(c, msg);
            return;
        }
    }
}

/* the index tables of a GRAM group (flexcore.h fc_group) */
static void check_gram(fc_check *c, const char *where, const int32_t *iv, int64_t n_ints, int64_t n_doubles,
                       const fc_group *g) {
    char msg[256];
    const int64_t nf = g->nf, np = g->n_psi, nb = g->n_beta, npair = g->n_pairs, k = g->k;
    if (nf < 0 || np < 0 || nb < 0 || npair < 0) {
        snprintf(msg, sizeof msg, "%s: negative sizes nf %d, n_psi %d, n_beta %d, n_pairs %d", where, g->nf, g->n_psi,
                 g->n_beta, g->n_pairs);
        fail(c, msg);
        return;
    }
    check_range(c, where, "off_feat_i", g->off_feat_i, 5 + 4 * nf, n_ints, "int");
    check_range(c, where, "off_psi_i", g->off_psi_i, 4 * np + 3 * nb, n_ints, "int");
    check_range(c, where, "off_pairs_i", g->off_pairs_i, 4 * npair, n_ints, "int");
    check_range(c, where, "off_mom", g->off_mom, nf + nf * nf + nb, n_doubles, "double");
    if (c->failed) return;
    const int32_t *b = iv + g->off_feat_i, *f = b + 5;
    const int dg = g->kind == FC_GROUP_DGRAM;
    if (!(b[0] == 0 && b[0] <= b[1] && b[1] <= b[2] && b[2] <= b[3] && b[3] <= b[4] && b[4] == nf &&
          (dg || b[3] == nf))) {
        snprintf(msg, sizeof msg, "%s: feature blocks %d %d %d %d %d are not 0 <= ... <= nf = %d", where, b[0], b[1],
                 b[2], b[3], b[4], g->nf);
        fail(c, msg);
        return;
    }
    for (int64_t i = 0; i < nf; i++) {
        const int32_t a = f[4 * i], kind = f[4 * i + 1], fc = f[4 * i + 2], fd = f[4 * i + 3];
        const int own = kind == FC_FEAT_R0 || kind == FC_FEAT_A || (dg ? (kind == FC_FEAT_DA || kind == FC_FEAT_DDA)
                                                                       : kind == FC_FEAT_H);
        const int shared = dg && kind >= FC_FEAT_ONE && kind <= FC_FEAT_DDG;
        const int pair = kind == FC_FEAT_H || kind >= FC_FEAT_G;
        const int single = kind == FC_FEAT_A || kind == FC_FEAT_DA || kind == FC_FEAT_DDA;
        const int ok = a >= 0 && a <= 3 && i >= b[a] && i < b[a + 1] && ((own && a < 3) || (shared && a == 3)) &&
                       (!single || (fc >= 0 && fc < k)) && (!pair || (fc >= 0 && fc <= fd && fd < k));
        if (!ok) {
            snprintf(msg, sizeof msg, "%s: feature %lld (a %d, kind %d, c %d, d %d) is not valid", where,
                     (long long)i, a, kind, fc, fd);
            fail(c, msg);
            return;
        }
    }
    const int32_t *e = iv + g->off_psi_i, *t = e + 4 * np;   /* terms: (feature, d, inv_l) */
    for (int64_t i = 0; i < np; i++) {
        const int32_t a = e[4 * i], ec = e[4 * i + 1], first = e[4 * i + 2], cnt = e[4 * i + 3];
        if (!(a >= 0 && a < 3 && ec >= 0 && ec < k && first >= 0 && cnt >= 0 && (int64_t)first + cnt <= nb)) {
            snprintf(msg, sizeof msg, "%s: Psi entry %lld (a %d, c %d, terms %d + %d) is not valid", where,
                     (long long)i, a, ec, first, cnt);
            fail(c, msg);
            return;
        }
    }
    for (int64_t i = 0; i < nb; i++) {
        if (!(t[3 * i] >= 0 && t[3 * i] < nf && t[3 * i + 1] >= -1 && t[3 * i + 1] < k &&
              (t[3 * i + 2] == 0 || (dg && t[3 * i + 2] == 1)))) {
            snprintf(msg, sizeof msg, "%s: Psi term %lld (feature %d, d %d, inv_l %d) is not valid", where,
                     (long long)i, t[3 * i], t[3 * i + 1], t[3 * i + 2]);
            fail(c, msg);
            return;
        }
    }
    const int32_t *pr = iv + g->off_pairs_i;
    for (int64_t i = 0; i < npair; i++) {
        const int32_t t1 = pr[4 * i], t2 = pr[4 * i + 1], gi = pr[4 * i + 2], tg = pr[4 * i + 3];
        if (!(t1 >= 0 && t1 < nb && t2 >= 0 && t2 < nb && gi >= 0 && gi < nf * nf && tg >= 0 && tg < k * k &&
              tg / k <= tg % k)) {
            snprintf(msg, sizeof msg, "%s: M_pp term %lld (%d, %d, %d, %d) is not valid", where, (long long)i, t1, t2,
                     gi, tg);
            fail(c, msg);
            return;
        }
    }
}

int fc_model_init(fc_model *m, const int32_t *iv, int64_t n_ints, const double *dv, int64_t n_doubles, char *err,
                  int err_len) {
    fc_check c = {err, err_len, 0};
    char msg[256];
    const int64_t hi = (int64_t)(sizeof(fc_header) / sizeof(int32_t));
    if (err && err_len > 0) err[0] = '\0';
    memset(m, 0, sizeof *m);
    if (!iv || !dv) {
        fail(&c, "null array");
        return FC_ERR_BLOCK;
    }
    if (n_ints < hi) {
        snprintf(msg, sizeof msg, "int array of %lld elements is shorter than the header (%lld)", (long long)n_ints,
                 (long long)hi);
        fail(&c, msg);
        return FC_ERR_BLOCK;
    }
    const fc_header *h = (const fc_header *)iv;
    if (h->magic != FC_MAGIC) {
        snprintf(msg, sizeof msg, "magic is 0x%08x, expected 0x%08x (not a flexcore block)", (unsigned)h->magic,
                 (unsigned)FC_MAGIC);
        fail(&c, msg);
        return FC_ERR_BLOCK;
    }
    if (h->version != FC_VERSION) {
        snprintf(msg, sizeof msg, "version %d, this library reads version %d (rebuild the block or the library)",
                 h->version, FC_VERSION);
        fail(&c, msg);
        return FC_ERR_BLOCK;
    }
    if (h->header_ints != hi || h->n_ints != n_ints || h->n_doubles != n_doubles) {
        snprintf(msg, sizeof msg,
                 "sizes disagree: header_ints %d (library %lld), n_ints %d (given %lld), n_doubles %d (given %lld)",
                 h->header_ints, (long long)hi, h->n_ints, (long long)n_ints, h->n_doubles, (long long)n_doubles);
        fail(&c, msg);
        return FC_ERR_BLOCK;
    }
    if (h->n < 0 || h->n_wheels < 0 || h->n_groups < 0 || h->n_dep < 0 || h->n_joint < 0 || h->n_joint > h->n ||
        h->n_u != h->n + h->n_joint || h->k_max < 0 || h->k_max > h->n_u || h->n_aux < 0) {
        snprintf(msg, sizeof msg,
                 "negative or inconsistent counts: n %d, n_wheels %d, n_groups %d, n_dep %d, k_max %d, n_u %d, n_joint %d",
                 h->n, h->n_wheels, h->n_groups, h->n_dep, h->k_max, h->n_u, h->n_joint);
        fail(&c, msg);
        return FC_ERR_BLOCK;
    }
    const int64_t n = h->n, nw = h->n_wheels, ND = n_doubles;
    const int64_t gi = (int64_t)(sizeof(fc_group) / sizeof(int32_t)), di = (int64_t)(sizeof(fc_dep) / sizeof(int32_t));
    check_range(&c, "header", "off_groups_i", h->off_groups_i, h->n_groups * gi, n_ints, "int");
    check_range(&c, "header", "off_deps_i", h->off_deps_i, h->n_dep * di, n_ints, "int");
    check_range(&c, "header", "off_wheel_mode_i", h->off_wheel_mode_i, nw, n_ints, "int");
    check_loc(&c, "header joints", iv, n_ints, h->off_joint_i, h->n_joint, h->n);
    check_range(&c, "header", "off_mass", h->off_mass, 1, ND, "double");
    check_range(&c, "header", "off_Ic", h->off_Ic, 9, ND, "double");
    check_range(&c, "header", "off_K", h->off_K, n * n, ND, "double");
    check_range(&c, "header", "off_D", h->off_D, n * n, ND, "double");
    check_range(&c, "header", "off_S_rigid", h->off_S_rigid, 3, ND, "double");
    check_range(&c, "header", "off_P_rigid", h->off_P_rigid, 9, ND, "double");
    check_range(&c, "header", "off_wheel_axes", h->off_wheel_axes, 3 * nw, ND, "double");
    check_range(&c, "header", "off_wheel_J", h->off_wheel_J, nw, ND, "double");
    check_range(&c, "header", "off_tips", h->off_tips, (int64_t)h->n_tips * n, ND, "double");
    check_range(&c, "header", "off_lens_i", h->off_lens_i, h->n_lens, n_ints, "int");
    check_range(&c, "header", "off_lens", h->off_lens, h->n_lens, ND, "double");
    check_range(&c, "header", "off_probes_i", h->off_probes_i, 3 * (int64_t)h->n_probes, n_ints, "int");
    for (int32_t i = 0; i < h->n_probes && !c.failed; i++) {
        const int32_t *row = iv + h->off_probes_i + 3 * i;
        const int64_t k = row[0];
        char where[64];
        snprintf(where, sizeof where, "probe %d", i);
        if (k < 0 || k > h->n_u) {
            snprintf(msg, sizeof msg, "%s: k = %d outside [0, n_u = %d]", where, row[0], h->n_u);
            fail(&c, msg);
            break;
        }
        check_loc(&c, where, iv, n_ints, row[1], row[0], h->n_u);
        check_range(&c, where, "off_data", row[2], 3 + 3 * k + (h->probes_H ? 3 * k * k : 0), ND, "double");
    }
    if (!c.failed && (h->n_tips < 0 || h->n_lens < 0 || h->n_probes < 0 ||
                      h->n_outputs != 30 + 2 * h->n + h->n_tips + h->n_lens + 4 * h->n_probes + h->n_wheels + h->n_aux)) {
        snprintf(msg, sizeof msg, "n_outputs %d is not 30 + 2 n + n_tips + n_lens + 4 n_probes + n_wheels + n_aux",
                 h->n_outputs);
        fail(&c, msg);
    }
    for (int32_t i = 0; i < h->n_lens && !c.failed; i++) {
        if (iv[h->off_lens_i + i] < -1 || iv[h->off_lens_i + i] >= h->n_dep) {
            snprintf(msg, sizeof msg, "length output %d: deploying member %d does not exist", i, iv[h->off_lens_i + i]);
            fail(&c, msg);
        }
    }
    if (c.failed) return FC_ERR_BLOCK;
    if (!(dv[h->off_mass] > 0.0)) {
        snprintf(msg, sizeof msg, "total mass %g is not positive", dv[h->off_mass]);
        fail(&c, msg);
        return FC_ERR_BLOCK;
    }
    const fc_group *groups = (const fc_group *)(iv + h->off_groups_i);
    const fc_dep *deps = (const fc_dep *)(iv + h->off_deps_i);
    int32_t nf_max = 0, beta_max = 0;
    for (int32_t d = 0; d < h->n_dep && !c.failed; d++) {
        const fc_dep *dp = deps + d;
        char where[64];
        snprintf(where, sizeof where, "deploying member %d", d);
        if (dp->k < 0 || dp->k > h->k_max) {
            snprintf(msg, sizeof msg, "%s: k = %d outside [0, k_max = %d]", where, dp->k, h->k_max);
            fail(&c, msg);
            break;
        }
        check_loc(&c, where, iv, n_ints, dp->off_loc_i, dp->k, h->n);
        check_range(&c, where, "off_par", dp->off_par, FC_DEP_NPAR, ND, "double");
        check_range(&c, where, "off_Khat", dp->off_Khat, (int64_t)dp->k * dp->k, ND, "double");
        check_range(&c, where, "off_Dhat", dp->off_Dhat, (int64_t)dp->k * dp->k, ND, "double");
    }
    for (int32_t g = 0; g < h->n_groups && !c.failed; g++) {
        const fc_group *gr = groups + g;
        char where[64];
        snprintf(where, sizeof where, "group %d (kind %d)", g, gr->kind);
        const int64_t k = gr->k, N = gr->N;
        if (gr->kind < FC_GROUP_POINTS || gr->kind > FC_GROUP_DGRAM || k < 0 || k > h->k_max || N < 0) {
            snprintf(msg, sizeof msg, "%s: unknown kind or bad sizes k = %d (k_max %d), N = %d", where, gr->k,
                     h->k_max, gr->N);
            fail(&c, msg);
            break;
        }
        /* fixed-geometry groups index the field coordinates u, deploying ones p */
        const int32_t n_loc = (gr->kind == FC_GROUP_DGRAM || gr->kind == FC_GROUP_DEPLOY) ? h->n : h->n_u;
        if (gr->kind == FC_GROUP_GRAM || gr->kind == FC_GROUP_DGRAM) {
            check_loc(&c, where, iv, n_ints, gr->off_loc_i, gr->k, n_loc);
            if (gr->kind == FC_GROUP_DGRAM && (gr->member < 0 || gr->member >= h->n_dep)) {
                snprintf(msg, sizeof msg, "%s: member %d is not a deploying member", where, gr->member);
                fail(&c, msg);
                break;
            }
            check_gram(&c, where, iv, n_ints, ND, gr);
            if (gr->nf > nf_max) nf_max = gr->nf;
            if (gr->n_beta > beta_max) beta_max = gr->n_beta;
            continue;
        }
        check_loc(&c, where, iv, n_ints, gr->off_loc_i, gr->k, n_loc);
        if (gr->kind == FC_GROUP_LINEAR) {
            check_range(&c, where, "off_mom", gr->off_mom, 12 + 3 * k + 9 * k + 9 * k * k + k * k, ND, "double");
            continue;
        }
        check_range(&c, where, "off_m", gr->off_m, N, ND, "double");
        check_range(&c, where, "off_r0", gr->off_r0, 3 * N, ND, "double");
        check_range(&c, where, "off_A", gr->off_A, 3 * N * k, ND, "double");
        if (gr->kind == FC_GROUP_POINTS) {
            check_range(&c, where, "off_H", gr->off_H, 3 * N * k * k, ND, "double");
        } else {
            if (gr->member < 0 || gr->member >= h->n_dep || deps[gr->member].k != gr->k) {
                snprintf(msg, sizeof msg, "%s: member %d is not a deploying member with k = %d", where, gr->member,
                         gr->k);
                fail(&c, msg);
                break;
            }
            check_range(&c, where, "off_xi", gr->off_xi, N, ND, "double");
            check_range(&c, where, "off_dA", gr->off_dA, 3 * N * k, ND, "double");
            check_range(&c, where, "off_ddA", gr->off_ddA, 3 * N * k, ND, "double");
            if (gr->off_G >= 0) {
                check_range(&c, where, "off_G", gr->off_G, N * k * k, ND, "double");
                check_range(&c, where, "off_dG", gr->off_dG, N * k * k, ND, "double");
                check_range(&c, where, "off_ddG", gr->off_ddG, N * k * k, ND, "double");
            }
        }
    }
    if (c.failed) return FC_ERR_BLOCK;
    m->iv = iv;
    m->dv = dv;
    m->h = h;
    m->groups = groups;
    m->deps = deps;
    m->n = h->n;
    m->n_wheels = h->n_wheels;
    m->n_aux = h->n_aux;
    m->n_groups = h->n_groups;
    m->n_dep = h->n_dep;
    m->k_max = h->k_max;
    m->gravity = h->gravity;
    m->nf_max = nf_max;
    m->beta_max = beta_max;
    m->M = dv[h->off_mass];
    return FC_OK;
}

/* ------------------------------------------------------------------ work layout */
typedef struct {
    double *Sp, *X, *Mpp, *Rp, *Kp, *Mf, *Ml, *rhs, *len;
    double *pl, *pdl, *Psi, *Spl, *Xl, *Mppl, *Rpl, *Yp, *Yd, *Gp;
    double *Pv, *Pvl;                               /* sum m Psi^T v (n), per group (k): momenta only */
    double *al, *ga, *de, *Yr, *Yv, *Yb, *coef;     /* GRAM groups */
    double *cg, *Yf;                                /* GRAM groups, group_gram_fixed */
    double *xo;                                     /* x_dot inside fc_outputs */
    double *zin;                                    /* zero inputs (fc_momentum) */
    double *jpi, *jM;                               /* fc_velocity_jump: pi before, after; M before */
    /* hinges: field coordinates u, u_dot, c (u_ddot at p_ddot = 0), u_ddot (outputs) and the
       u-space sums (Sp, X, Mpp, Rp, Pv over u) before they are mapped to p */
    double *u, *ud, *uc, *udd, *uSp, *uX, *uMpp, *uRp, *uPv;
} fc_scratch;

static int64_t carve(const fc_model *m, double *buf, fc_scratch *s) {
    const int64_t n = m->n, k = m->k_max > 0 ? m->k_max : 1, nf = 3 + n;
    int64_t o = 0;
#define TAKE(field, count)                    \
    do {                                      \
        if (s) s->field = buf ? buf + o : 0; \
        o += (count);                         \
    } while (0)
    TAKE(Sp, 3 * n);
    TAKE(X, 3 * n);
    TAKE(Mpp, n * n);
    TAKE(Rp, n);
    TAKE(Kp, n);
    TAKE(Mf, nf * nf);
    TAKE(Ml, nf * nf);
    TAKE(rhs, nf);
    TAKE(len, 3 * (int64_t)m->n_dep + 1);
    TAKE(pl, k);
    TAKE(pdl, k);
    TAKE(Psi, 3 * k);
    TAKE(Spl, 3 * k);
    TAKE(Xl, 3 * k);
    TAKE(Mppl, k * k);
    TAKE(Rpl, k);
    TAKE(Yp, 9 * k);
    TAKE(Yd, 9 * k);
    TAKE(Gp, k);
    TAKE(Pv, n);
    TAKE(Pvl, k);
    {
        const int64_t nfe = m->nf_max > 0 ? m->nf_max : 1, nb = m->beta_max > 0 ? m->beta_max : 1;
        TAKE(al, nfe);
        TAKE(ga, nfe);
        TAKE(de, nfe);
        TAKE(Yr, 4 * nfe);      /* rows 0-2: Yr_a; row 3: the shared block's Zr */
        TAKE(Yv, 4 * nfe);
        TAKE(Yb, 4 * nfe);
        TAKE(coef, nb);
        TAKE(cg, 6 * nfe);
        TAKE(Yf, 8 * nfe);
    }
    TAKE(xo, 7 + 2 * n + m->n_wheels + m->n_aux);
    TAKE(zin, 3 + n + m->n_wheels);
    TAKE(jpi, 2 * nf);
    TAKE(jM, nf * nf);
    {
        const int64_t nu = m->h->n_joint ? m->h->n_u : 0;
        TAKE(u, nu);
        TAKE(ud, nu);
        TAKE(uc, nu);
        TAKE(udd, nu);
        TAKE(uSp, 3 * nu);
        TAKE(uX, 3 * nu);
        TAKE(uMpp, nu * nu);
        TAKE(uRp, nu);
        TAKE(uPv, nu);
    }
#undef TAKE
    return o;
}

int64_t fc_work_doubles(const fc_model *m) { return carve(m, 0, 0); }

/* ------------------------------------------------------------------ deployment profiles */
/* cruise speed [m/s] covering |delta| in duration (dynamics/deployment.py cruise_velocity) */
static double cruise_velocity(double delta, double duration, int has_accel, double accel) {
    double d = fabs(delta);
    if (!has_accel) return d / duration;
    double disc = accel * accel * duration * duration - 4.0 * accel * d;
    return 0.5 * (accel * duration - sqrt(disc > 0.0 ? disc : 0.0));
}

/* (l, l_dot, l_ddot) at t (dynamics/deployment.py length_state) */
static void length_state(double t, double l0, double l1, double t0, double duration, int has_accel, double accel,
                         double *out) {
    if (t <= t0) {
        out[0] = l0; out[1] = 0.0; out[2] = 0.0;
        return;
    }
    double t_end = t0 + duration;
    if (t >= t_end) {
        out[0] = l1; out[1] = 0.0; out[2] = 0.0;
        return;
    }
    double sgn = l1 >= l0 ? 1.0 : -1.0;
    double v = cruise_velocity(l1 - l0, duration, has_accel, accel);
    double tau = t - t0;
    if (!has_accel) {
        out[0] = l0 + sgn * v * tau; out[1] = sgn * v; out[2] = 0.0;
        return;
    }
    double ta = v / accel;
    if (tau < ta) {
        out[0] = l0 + sgn * 0.5 * accel * tau * tau; out[1] = sgn * accel * tau; out[2] = sgn * accel;
        return;
    }
    if (tau <= duration - ta) {
        out[0] = l0 + sgn * (0.5 * v * ta + v * (tau - ta)); out[1] = sgn * v; out[2] = 0.0;
        return;
    }
    double rem = duration - tau;
    out[0] = l1 - sgn * 0.5 * accel * rem * rem; out[1] = sgn * accel * rem; out[2] = -sgn * accel;
}

void fc_lengths(const fc_model *m, double t, double *lengths) {
    const int nd = m->n_dep;
    for (int d = 0; d < nd; d++) {
        const fc_dep *dp = m->deps + d;
        const double *par = m->dv + dp->off_par;
        double out[3];
        if (dp->has_profile) {
            length_state(t, par[FC_DEP_FROM], par[FC_DEP_TO], par[FC_DEP_START], par[FC_DEP_DURATION],
                         dp->has_accel, par[FC_DEP_ACCEL], out);
        } else {
            out[0] = par[FC_DEP_FIXED]; out[1] = 0.0; out[2] = 0.0;
        }
        lengths[d] = out[0];
        lengths[nd + d] = out[1];
        lengths[2 * nd + d] = out[2];
    }
}

/* ------------------------------------------------------------------ small vector helpers */
#if defined(__GNUC__)
#define FC_INLINE static inline __attribute__((always_inline))
#else
#define FC_INLINE static inline
#endif
#define FC_RESTRICT restrict

FC_INLINE void cross(const double *a, const double *b, double *c) {
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* Sums over all points (docs/model.md "Implementation"):
 * S = sum m rho, P = sum m rho rho^T (upper triangle while accumulating), Se = sum m e,
 * A1 = sum m rho x e, with e = b + 2 w x v + w x (w x rho) and f = e - G rho;
 * n-sized: Sp = sum m Psi (3 x n), X[:, c] = sum m rho x Psi_c, Mpp = sum m Psi^T Psi,
 * Rp = sum m Psi^T f. */
typedef struct {
    double S[3], P[9], Se[3], A1[3];
    /* for the outputs only (when asked): Sv = sum m v, Uv = sum m rho x v, vv = sum m v.v */
    double Sv[3], Uv[3], vv;
} fc_sums;

/* A group's local accumulators: Spl, Xl [3][k], Mppl [k][k] (upper triangle), Rpl [k]. */
typedef struct {
    double *FC_RESTRICT Spl, *FC_RESTRICT Xl, *FC_RESTRICT Mppl, *FC_RESTRICT Rpl;
    double *FC_RESTRICT Pvl;    /* sum m Psi^T v, accumulated only with extra */
} fc_local;

/* Add one point (mass mj, rho, v, b, Psi [3][k]) to the sums; WG = W - G with W the
 * matrix of w x (w x .), so f = b + 2 w x v + WG rho and e = f + G rho. */
FC_INLINE void accumulate(fc_sums *FC_RESTRICT s, const fc_local *L, double mj, const double *rho,
                          const double *v, const double *b, const double *FC_RESTRICT Psi, int k,
                          const double *w, const double *W, const double *WG, int extra) {
    double wv[3], e[3], f[3], rxe[3], mr[3];
    cross(w, v, wv);
    for (int a = 0; a < 3; a++) {
        const double base = b[a] + 2.0 * wv[a];
        e[a] = base + (W[3 * a] * rho[0] + W[3 * a + 1] * rho[1] + W[3 * a + 2] * rho[2]);
        f[a] = base + (WG[3 * a] * rho[0] + WG[3 * a + 1] * rho[1] + WG[3 * a + 2] * rho[2]);
        mr[a] = mj * rho[a];
    }
    cross(mr, e, rxe);
    for (int a = 0; a < 3; a++) {
        s->S[a] += mr[a];
        s->Se[a] += mj * e[a];
        s->A1[a] += rxe[a];
    }
    s->P[0] += mr[0] * rho[0];
    s->P[1] += mr[0] * rho[1];
    s->P[2] += mr[0] * rho[2];
    s->P[4] += mr[1] * rho[1];
    s->P[5] += mr[1] * rho[2];
    s->P[8] += mr[2] * rho[2];
    if (extra) {
        double rxv[3];
        cross(mr, v, rxv);
        for (int a = 0; a < 3; a++) {
            s->Sv[a] += mj * v[a];
            s->Uv[a] += rxv[a];
        }
        s->vv += mj * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        for (int c = 0; c < k; c++) L->Pvl[c] += mj * (Psi[c] * v[0] + Psi[k + c] * v[1] + Psi[2 * k + c] * v[2]);
    }
    for (int c = 0; c < k; c++) {
        const double p0 = mj * Psi[c], p1 = mj * Psi[k + c], p2 = mj * Psi[2 * k + c];
        L->Spl[c] += p0;
        L->Spl[k + c] += p1;
        L->Spl[2 * k + c] += p2;
        L->Xl[c] += rho[1] * p2 - rho[2] * p1;
        L->Xl[k + c] += rho[2] * p0 - rho[0] * p2;
        L->Xl[2 * k + c] += rho[0] * p1 - rho[1] * p0;
        L->Rpl[c] += p0 * f[0] + p1 * f[1] + p2 * f[2];
        double *row = L->Mppl + c * k;
        for (int d = c; d < k; d++) row[d] += p0 * Psi[d] + p1 * Psi[k + d] + p2 * Psi[2 * k + d];
    }
}

static void add_sums(fc_sums *to, const fc_sums *from) {
    for (int a = 0; a < 3; a++) {
        to->S[a] += from->S[a];
        to->Se[a] += from->Se[a];
        to->A1[a] += from->A1[a];
        to->Sv[a] += from->Sv[a];
        to->Uv[a] += from->Uv[a];
    }
    to->vv += from->vv;
    for (int a = 0; a < 9; a++) to->P[a] += from->P[a];
}

static void zero(double *a, int64_t count) {
    for (int64_t i = 0; i < count; i++) a[i] = 0.0;     /* short arrays: a loop beats a memset call */
}

/* add a group's local sums into the n-sized ones; Mppl holds its upper triangle when sym */
static void scatter(const int32_t *loc, int k, int n, const fc_scratch *s, int sym, int extra) {
    for (int c = 0; c < k; c++) {
        const int gc = loc[c];
        if (extra) s->Pv[gc] += s->Pvl[c];
        for (int a = 0; a < 3; a++) {
            s->Sp[a * n + gc] += s->Spl[a * k + c];
            s->X[a * n + gc] += s->Xl[a * k + c];
        }
        s->Rp[gc] += s->Rpl[c];
        if (sym) {
            s->Mpp[gc * n + gc] += s->Mppl[c * k + c];
            for (int d = c + 1; d < k; d++) {
                const int gd = loc[d];
                const double v = s->Mppl[c * k + d];
                s->Mpp[gc * n + gd] += v;
                s->Mpp[gd * n + gc] += v;
            }
        } else {
            for (int d = 0; d < k; d++) s->Mpp[gc * n + loc[d]] += s->Mppl[c * k + d];
        }
    }
}

static void clear_local(const fc_scratch *s, int k) {
    zero(s->Spl, 3 * k);
    zero(s->Xl, 3 * k);
    zero(s->Mppl, k * k);
    zero(s->Rpl, k);
    zero(s->Pvl, k);
}

static void gather(const int32_t *loc, int k, const double *p, const double *pd, const fc_scratch *s) {
    for (int c = 0; c < k; c++) {
        s->pl[c] = p[loc[c]];
        s->pdl[c] = pd[loc[c]];
    }
}

/* The per-point kernels (the packer's fallbacks) are written once for a run-time k
 * and instantiated for small constant k (FC_INLINE + a switch), so their loops unroll. */
#define FC_KSPEC(call, k)     \
    switch (k) {              \
    case 1: call(1); break;   \
    case 2: call(2); break;   \
    case 3: call(3); break;   \
    default: call(k); break;  \
    }

/* fixed-geometry points with rho = r0 + A p + 1/2 H[p, p], Psi = A + H p, v = Psi p', b = H[p', p'] */
FC_INLINE void points_kernel(const fc_model *m, const fc_group *g, int k, const double *w, const double *W,
                             const double *WG, fc_sums *sm, const fc_scratch *s, int extra) {
    const int N = g->N;
    const double *FC_RESTRICT mass = m->dv + g->off_m, *FC_RESTRICT r0 = m->dv + g->off_r0;
    const double *FC_RESTRICT A = m->dv + g->off_A, *FC_RESTRICT H = m->dv + g->off_H;
    const double *FC_RESTRICT pl = s->pl, *FC_RESTRICT pdl = s->pdl;
    double *FC_RESTRICT Psi = s->Psi;
    const fc_local L = {s->Spl, s->Xl, s->Mppl, s->Rpl, s->Pvl};
    fc_sums acc;
    memset(&acc, 0, sizeof acc);
    for (int j = 0; j < N; j++) {
        const double *Aj = A + (int64_t)j * 3 * k, *Hj = H + (int64_t)j * 3 * k * k;
        double rho[3], v[3], b[3];
        for (int a = 0; a < 3; a++) {
            double ra = r0[3 * j + a], va = 0.0, ba = 0.0;
            for (int c = 0; c < k; c++) {
                const double *Hac = Hj + (a * k + c) * k;
                double hp = 0.0, hpd = 0.0;
                for (int d = 0; d < k; d++) {
                    hp += Hac[d] * pl[d];
                    hpd += Hac[d] * pdl[d];
                }
                const double psi = Aj[a * k + c] + hp;
                Psi[a * k + c] = psi;
                ra += (Aj[a * k + c] + 0.5 * hp) * pl[c];
                va += psi * pdl[c];
                ba += hpd * pdl[c];
            }
            rho[a] = ra;
            v[a] = va;
            b[a] = ba;
        }
        accumulate(&acc, &L, mass[j], rho, v, b, Psi, k, w, W, WG, extra);
    }
    add_sums(sm, &acc);
}

static void group_points(const fc_model *m, const fc_group *g, const double *w, const double *W, const double *WG,
                         fc_sums *sm, const fc_scratch *s, int extra) {
#define FC_CALL(K) points_kernel(m, g, K, w, W, WG, sm, s, extra)
    FC_KSPEC(FC_CALL, g->k)
#undef FC_CALL
}

/* Y[a][j] = sum_d MAA[a k + d][j] x_d  (j over 3k) */
static void contract(const double *FC_RESTRICT MAA, int k, const double *FC_RESTRICT x, double *FC_RESTRICT Y) {
    const int k3 = 3 * k;
    for (int a = 0; a < 3; a++) {
        double *Ya = Y + a * k3;
        for (int j = 0; j < k3; j++) Ya[j] = 0.0;
        for (int d = 0; d < k; d++) {
            const double xd = x[d];
            const double *row = MAA + (int64_t)(a * k + d) * k3;
            for (int j = 0; j < k3; j++) Ya[j] += row[j] * xd;
        }
    }
}

/* fixed-geometry points with a linear field: every sum from the group's moments.
 * T[a][b][c] = sum m rho_a A_bc = R + Yp, V[a][b][c] = sum m v_a A_bc = Yd. */
static void group_linear(const fc_model *m, const fc_group *g, const double *w, const double *WG, fc_sums *sm,
                         const fc_scratch *s, int extra) {
    const int k = g->k;
    const double *Sm = m->dv + g->off_mom, *Pm0 = Sm + 3, *SA = Sm + 12, *R = SA + 3 * k, *MAA = R + 9 * k,
                 *MApp = MAA + 9 * k * k;
    const double *pl = s->pl, *pdl = s->pdl;
    double *Yp = s->Yp, *Yd = s->Yd;
    contract(MAA, k, pl, Yp);
    contract(MAA, k, pdl, Yd);
    double S[3], Sv[3], P[9], U[9];
    for (int a = 0; a < 3; a++) {
        double sa = Sm[a], sv = 0.0;
        for (int c = 0; c < k; c++) {
            sa += SA[a * k + c] * pl[c];
            sv += SA[a * k + c] * pdl[c];
        }
        S[a] = sa;
        Sv[a] = sv;
    }
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 3; b++) {
            const double *Rab = R + (a * 3 + b) * k, *Rba = R + (b * 3 + a) * k, *Yab = Yp + a * 3 * k + b * k;
            double pq = Pm0[3 * a + b], u = 0.0;
            for (int c = 0; c < k; c++) {
                pq += (Rab[c] + Rba[c] + Yab[c]) * pl[c];
                u += (Rab[c] + Yab[c]) * pdl[c];
            }
            P[3 * a + b] = pq;
            U[3 * a + b] = u;
        }
    }
    double wS[3], wwS[3], wSv[3], Pw[3], Pww[3];
    cross(w, S, wS);
    cross(w, wS, wwS);
    cross(w, Sv, wSv);
    for (int a = 0; a < 3; a++) Pw[a] = P[3 * a] * w[0] + P[3 * a + 1] * w[1] + P[3 * a + 2] * w[2];
    cross(Pw, w, Pww);
    const double trU = U[0] + U[4] + U[8];
    if (extra) {            /* sum m v.v = p'^T MApp p' */
        double vv = 0.0;
        for (int c = 0; c < k; c++) {
            double r = 0.0;
            for (int d = 0; d < k; d++) r += MApp[c * k + d] * pdl[d];
            vv += pdl[c] * r;
            s->Pvl[c] = r;          /* sum m A^T (A p') */
        }
        sm->vv += vv;
    }
    sm->Uv[0] += U[5] - U[7];
    sm->Uv[1] += U[6] - U[2];
    sm->Uv[2] += U[1] - U[3];
    for (int a = 0; a < 3; a++) {
        const double Utw = U[a] * w[0] + U[3 + a] * w[1] + U[6 + a] * w[2];
        sm->Sv[a] += Sv[a];
        sm->S[a] += S[a];
        sm->Se[a] += wwS[a] + 2.0 * wSv[a];
        sm->A1[a] += Pww[a] + 2.0 * (w[a] * trU - Utw);
        for (int b = a; b < 3; b++) sm->P[3 * a + b] += P[3 * a + b];
    }
    for (int c = 0; c < k; c++) {
        double T[9], V[9];
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) {
                T[3 * a + b] = R[(a * 3 + b) * k + c] + Yp[a * 3 * k + b * k + c];
                V[3 * a + b] = Yd[a * 3 * k + b * k + c];
            }
        for (int a = 0; a < 3; a++) s->Spl[a * k + c] = SA[a * k + c];
        s->Xl[c] = T[5] - T[7];
        s->Xl[k + c] = T[6] - T[2];
        s->Xl[2 * k + c] = T[1] - T[3];
        double r = 0.0;
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) r += WG[3 * a + b] * T[3 * b + a];
        r += 2.0 * (w[0] * (V[5] - V[7]) + w[1] * (V[6] - V[2]) + w[2] * (V[1] - V[3]));
        s->Rpl[c] = r;
        for (int d = 0; d < k; d++) s->Mppl[c * k + d] = MApp[c * k + d];
    }
}

/* Feature coefficients of a DGRAM group (a deploying member, length l, rates ld, ldd):
 * the per-point kinematics of group_deploy written as dot products.  With X1 = ld / l,
 * D1 = (ldd - 2 ld^2 / l) / l (so xi_dot = X1 (1 - xi), D xi_dot = D1 (1 - xi)) and, per pair
 * c <= d, pi = p_c p_d, sigma = (p_c p'_d + p_d p'_c) / 2 (c < d) or p_c p'_c, tau = p'_c p'_d:
 *   own features of component a: r0_a, A_ac, (1 - xi) dA_ac, (1 - xi)^2 ddA_ac;
 *   shared features (times e1_a in component a): 1, xi, G, (1 - xi) dG, (1 - xi)^2 ddG
 *   (G_cd + G_dc for c < d), from cr = xi l + h / l, cv = ld + Dh / l - h ld / l^2,
 *   cb = ldd + DDh / l - 2 Dh ld / l^2 - h ldd / l^2 + 2 h ld^2 / l^3. */
static void gram_coef_deploy(const int32_t *feat, int nf, const double *pl, const double *pdl, double l, double ld,
                             double ldd, double *al, double *ga, double *de) {
    const double il = 1.0 / l, X1 = ld * il, D1 = (ldd - 2.0 * ld * ld * il) * il;
    for (int f = 0; f < nf; f++) {
        const int kind = feat[4 * f + 1], c = feat[4 * f + 2], d = feat[4 * f + 3];
        double pi = 0.0, sg = 0.0, tau = 0.0;
        if (kind >= FC_FEAT_G) {
            pi = pl[c] * pl[d];
            sg = c < d ? 0.5 * (pl[c] * pdl[d] + pl[d] * pdl[c]) : pl[c] * pdl[c];
            tau = pdl[c] * pdl[d];
        }
        switch (kind) {
        case FC_FEAT_R0: al[f] = 1.0; ga[f] = 0.0; de[f] = 0.0; break;
        case FC_FEAT_A: al[f] = pl[c]; ga[f] = pdl[c]; de[f] = 0.0; break;
        case FC_FEAT_DA: al[f] = 0.0; ga[f] = X1 * pl[c]; de[f] = 2.0 * X1 * pdl[c] + D1 * pl[c]; break;
        case FC_FEAT_DDA: al[f] = 0.0; ga[f] = 0.0; de[f] = X1 * X1 * pl[c]; break;
        case FC_FEAT_ONE: al[f] = 0.0; ga[f] = ld; de[f] = ldd; break;
        case FC_FEAT_XI: al[f] = l; ga[f] = 0.0; de[f] = 0.0; break;
        case FC_FEAT_G:
            al[f] = -0.5 * pi * il;
            ga[f] = -sg * il + 0.5 * X1 * il * pi;
            de[f] = -tau * il + 2.0 * X1 * sg * il + 0.5 * ldd * il * il * pi - ld * ld * il * il * il * pi;
            break;
        case FC_FEAT_DG:
            al[f] = 0.0;
            ga[f] = -0.5 * X1 * il * pi;
            de[f] = -2.0 * X1 * sg * il - 0.5 * D1 * pi * il + X1 * X1 * pi * il;
            break;
        default: /* FC_FEAT_DDG */
            al[f] = 0.0; ga[f] = 0.0; de[f] = -0.5 * X1 * X1 * pi * il;
            break;
        }
    }
}

/* Sums over the points of a GRAM or DGRAM group from its Gram matrix.
 * Per point rho_a = F.al_a, v_a = F.ga_a, b_a = F.de_a and Psi_e = F.beta_e, where the
 * coefficient vector of component a is the own block a of (al, ga, de) plus e1_a times the
 * shared block (deploying members; empty otherwise); mass = mu * (the Gram's weights).
 * With Yr_a = al_a^T Gram (a row over all features), Yv_a = ga_a^T Gram, Yb_a = de_a^T Gram:
 *   sum m rho_a rho_b = Yr_a . al_b,  sum m rho_a v_b = Yr_a . ga_b,  sum m rho_a b_b = Yr_a . de_b,
 *   T_b(e) = sum m rho_b Psi_e = Yr_b . beta_e,  V_b(e) = sum m v_b Psi_e = Yv_b . beta_e,
 *   sum m b_a Psi_e = Yb_a . beta_e (e of component a),  sum m Psi_e1 Psi_e2 = beta_e1^T Gram beta_e2. */
static void group_gram(const fc_model *m, const fc_group *g, const double *e1, double mu, double il,
                       const double *w, const double *WG, fc_sums *sm, const fc_scratch *s) {
    const int nf = g->nf, np = g->n_psi, k = g->k;
    const int32_t *blk = m->iv + g->off_feat_i;
    const int32_t *ent = m->iv + g->off_psi_i, *term = ent + 4 * np, *pairs = m->iv + g->off_pairs_i;
    const double *FC_RESTRICT f1 = m->dv + g->off_mom, *FC_RESTRICT Gram = f1 + nf,
                              *FC_RESTRICT scale = Gram + (int64_t)nf * nf;
    const double *FC_RESTRICT pl = s->pl;
    const double *FC_RESTRICT al = s->al, *FC_RESTRICT ga = s->ga, *FC_RESTRICT de = s->de;
    double *FC_RESTRICT Yr = s->Yr, *FC_RESTRICT Yv = s->Yv, *FC_RESTRICT Yb = s->Yb, *FC_RESTRICT coef = s->coef;
    const int sh0 = blk[3], sh1 = blk[4];
    const double e1v[3] = {e1 ? e1[0] : 0.0, e1 ? e1[1] : 0.0, e1 ? e1[2] : 0.0};
    /* Zr, Zv, Zb: the shared block's rows (Yr_a = own part + e1_a Zr); kept in row 3 of Yr, Yv, Yb */
    double *zr = Yr + 3 * nf, *zv = Yv + 3 * nf, *zb = Yb + 3 * nf;
    double zs[3] = {0.0, 0.0, 0.0};                   /* shared parts of S, Sv, Sb */
    const int has_sh = sh1 > sh0;
    if (has_sh) {
        for (int j = 0; j < nf; j++) {
            zr[j] = 0.0; zv[j] = 0.0; zb[j] = 0.0;
        }
        for (int f = sh0; f < sh1; f++) {
            const double x = al[f], y = ga[f], z = de[f];
            const double *row = Gram + (int64_t)f * nf;
            for (int j = 0; j < nf; j++) {
                zr[j] += x * row[j];
                zv[j] += y * row[j];
                zb[j] += z * row[j];
            }
            zs[0] += x * f1[f]; zs[1] += y * f1[f]; zs[2] += z * f1[f];
        }
    }
    double S[3], Sv[3], Sb[3], P[9], U[9], B[9];
    for (int a = 0; a < 3; a++) {
        double *yr = Yr + a * nf, *yv = Yv + a * nf, *yb = Yb + a * nf;
        const int b0 = blk[a], b1 = blk[a + 1];
        if (has_sh) {
            const double ea = e1v[a];
            for (int j = 0; j < nf; j++) {
                yr[j] = ea * zr[j]; yv[j] = ea * zv[j]; yb[j] = ea * zb[j];
            }
        } else {
            /* Yb_a is only read on block a (b_a pairs with the Psi entries of component a) */
            for (int j = 0; j < nf; j++) {
                yr[j] = 0.0; yv[j] = 0.0;
            }
            for (int j = b0; j < b1; j++) yb[j] = 0.0;
        }
        double sa = has_sh ? e1v[a] * zs[0] : 0.0, sv = has_sh ? e1v[a] * zs[1] : 0.0,
               sb = has_sh ? e1v[a] * zs[2] : 0.0;
        for (int f = b0; f < b1; f++) {
            const double x = al[f], y = ga[f], z = de[f];
            const double *row = Gram + (int64_t)f * nf;
            for (int j = 0; j < nf; j++) {
                yr[j] += x * row[j];
                yv[j] += y * row[j];
            }
            if (has_sh) {
                for (int j = 0; j < nf; j++) yb[j] += z * row[j];
            } else {
                for (int j = b0; j < b1; j++) yb[j] += z * row[j];
            }
            sa += x * f1[f];
            sv += y * f1[f];
            sb += z * f1[f];
        }
        /* the group's mass scale (mu l for a deploying member) */
        if (mu != 1.0) {
            for (int j = 0; j < nf; j++) {
                yr[j] *= mu; yv[j] *= mu; yb[j] *= mu;
            }
        }
        S[a] = mu * sa; Sv[a] = mu * sv; Sb[a] = mu * sb;
    }
    /* dot products with the coefficient vector of component b: own block b + e1_b shared block */
    for (int a = 0; a < 3; a++) {
        const double *yr = Yr + a * nf;
        for (int b = 0; b < 3; b++) {
            double pq = 0.0, u = 0.0, bb = 0.0;
            for (int f = blk[b]; f < blk[b + 1]; f++) {
                pq += yr[f] * al[f];
                u += yr[f] * ga[f];
                bb += yr[f] * de[f];
            }
            if (has_sh) {
                double pqs = 0.0, us = 0.0, bbs = 0.0;
                for (int f = sh0; f < sh1; f++) {
                    pqs += yr[f] * al[f];
                    us += yr[f] * ga[f];
                    bbs += yr[f] * de[f];
                }
                pq += e1v[b] * pqs; u += e1v[b] * us; bb += e1v[b] * bbs;
            }
            P[3 * a + b] = pq; U[3 * a + b] = u; B[3 * a + b] = bb;
        }
    }
    /* Se = sum m (b + 2 w x v + w x (w x rho)); A1 = sum m rho x e */
    double wS[3], wwS[3], wSv[3], Pw[3], Pww[3];
    cross(w, S, wS);
    cross(w, wS, wwS);
    cross(w, Sv, wSv);
    for (int a = 0; a < 3; a++) Pw[a] = P[3 * a] * w[0] + P[3 * a + 1] * w[1] + P[3 * a + 2] * w[2];
    cross(Pw, w, Pww);
    const double trU = U[0] + U[4] + U[8];
    const double rxb[3] = {B[5] - B[7], B[6] - B[2], B[1] - B[3]};
    double vv = 0.0;                /* sum m v.v = sum_a ga_a^T Gram ga_a */
    for (int a = 0; a < 3; a++) {
        const double *yv = Yv + a * nf;
        for (int f = blk[a]; f < blk[a + 1]; f++) vv += yv[f] * ga[f];
        if (has_sh) {
            double t = 0.0;
            for (int f = sh0; f < sh1; f++) t += yv[f] * ga[f];
            vv += e1v[a] * t;
        }
    }
    sm->vv += vv;
    sm->Uv[0] += U[5] - U[7];
    sm->Uv[1] += U[6] - U[2];
    sm->Uv[2] += U[1] - U[3];
    for (int a = 0; a < 3; a++) {
        sm->Sv[a] += Sv[a];
        const double Utw = U[a] * w[0] + U[3 + a] * w[1] + U[6 + a] * w[2];
        sm->S[a] += S[a];
        sm->Se[a] += Sb[a] + 2.0 * wSv[a] + wwS[a];
        sm->A1[a] += rxb[a] + 2.0 * (w[a] * trU - Utw) + Pww[a];
        for (int b = a; b < 3; b++) sm->P[3 * a + b] += P[3 * a + b];
    }
    /* the Psi entries: coefficient of a term = scale (d < 0 ? 1 : p_d) (inv_l ? 1 / l : 1) */
    for (int e = 0; e < np; e++) {
        const int a = ent[4 * e], c = ent[4 * e + 1], first = ent[4 * e + 2], cnt = ent[4 * e + 3];
        double sp = 0.0, T[3] = {0.0, 0.0, 0.0}, V[3] = {0.0, 0.0, 0.0}, bp = 0.0;
        for (int t = first; t < first + cnt; t++) {
            const int f = term[3 * t], d = term[3 * t + 1];
            double cf = d < 0 ? scale[t] : scale[t] * pl[d];
            if (term[3 * t + 2]) cf *= il;
            coef[t] = cf;
            sp += cf * f1[f];
            T[0] += cf * Yr[f]; T[1] += cf * Yr[nf + f]; T[2] += cf * Yr[2 * nf + f];
            V[0] += cf * Yv[f]; V[1] += cf * Yv[nf + f]; V[2] += cf * Yv[2 * nf + f];
            bp += cf * Yb[a * nf + f];
        }
        s->Spl[a * k + c] += mu * sp;
        /* X_c += sum m rho x (Psi_e e_a) */
        if (a == 0) {
            s->Xl[k + c] += T[2]; s->Xl[2 * k + c] -= T[1];
        } else if (a == 1) {
            s->Xl[c] -= T[2]; s->Xl[2 * k + c] += T[0];
        } else {
            s->Xl[c] += T[1]; s->Xl[k + c] -= T[0];
        }
        /* Rp_c += sum m Psi_e (b + 2 w x v + WG rho)_a */
        double wV[3];
        cross(w, V, wV);
        s->Rpl[c] += bp + 2.0 * wV[a] + WG[3 * a] * T[0] + WG[3 * a + 1] * T[1] + WG[3 * a + 2] * T[2];
        s->Pvl[c] += V[a];          /* sum m Psi_e v_a: the momenta's sum m Psi^T v */
    }
    /* M_pp: sum m Psi_e1 Psi_e2 = beta_e1^T Gram beta_e2 over the entries (a, c), (a, d), c <= d,
       one precomputed term (t1, t2, Gram index, target) at a time */
    double *FC_RESTRICT Mppl = s->Mppl;
    for (int q = 0; q < g->n_pairs; q++) {
        const int32_t *pq = pairs + 4 * q;
        Mppl[pq[3]] += coef[pq[0]] * coef[pq[1]] * Gram[pq[2]];
    }
    if (mu != 1.0)
        for (int q = 0; q < k * k; q++) Mppl[q] *= mu;
}

/* Two-lane double arithmetic for the fixed-geometry Gram kernel: SSE2 where the compiler has it
 * (every x86-64), else (or with -DFC_NO_SIMD) plain C with the same lane-wise products and sums, so
 * the results are the same bits either way (separate multiply and add, never fused:
 * -ffp-contract=off). */
#if defined(__SSE2__) && !defined(FC_NO_SIMD)
#include <emmintrin.h>
typedef __m128d fc_v2;
FC_INLINE fc_v2 v2_zero(void) { return _mm_setzero_pd(); }
FC_INLINE fc_v2 v2_set1(double x) { return _mm_set1_pd(x); }
FC_INLINE fc_v2 v2_set2(double lo, double hi) { return _mm_set_pd(hi, lo); }
FC_INLINE fc_v2 v2_load(const double *p) { return _mm_loadu_pd(p); }
FC_INLINE fc_v2 v2_madd(fc_v2 acc, fc_v2 a, fc_v2 b) { return _mm_add_pd(acc, _mm_mul_pd(a, b)); }
FC_INLINE double v2_lo(fc_v2 v) { return _mm_cvtsd_f64(v); }
FC_INLINE double v2_hi(fc_v2 v) { return _mm_cvtsd_f64(_mm_unpackhi_pd(v, v)); }
#else
typedef struct { double lo, hi; } fc_v2;
FC_INLINE fc_v2 v2_zero(void) { fc_v2 r = {0.0, 0.0}; return r; }
FC_INLINE fc_v2 v2_set1(double x) { fc_v2 r = {x, x}; return r; }
FC_INLINE fc_v2 v2_set2(double lo, double hi) { fc_v2 r = {lo, hi}; return r; }
FC_INLINE fc_v2 v2_load(const double *p) { fc_v2 r = {p[0], p[1]}; return r; }
FC_INLINE fc_v2 v2_madd(fc_v2 acc, fc_v2 a, fc_v2 b) {
    fc_v2 r = {acc.lo + a.lo * b.lo, acc.hi + a.hi * b.hi};
    return r;
}
FC_INLINE double v2_lo(fc_v2 v) { return v.lo; }
FC_INLINE double v2_hi(fc_v2 v) { return v.hi; }
#endif

/* One Psi entry (component a, coordinate c, terms first .. first + cnt - 1) of group_gram_fixed:
 * T_b = sum m rho_b Psi_ac, V_b = sum m v_b Psi_ac, bp = sum m b_a Psi_ac, sp = sum m Psi_ac from
 * the feature records Y, then their terms of Spl, Xl, Rpl, Pvl (as group_gram).  Called with a
 * constant a, so that (a, a1, a2) index registers, not memory. */
FC_INLINE void gram_psi_entry(const int a, int c, int first, int cnt, const int32_t *FC_RESTRICT term,
                              const double *FC_RESTRICT scale, const double *FC_RESTRICT pl,
                              const double *FC_RESTRICT Y, double *FC_RESTRICT coef, const double *w,
                              const double *WG, int k, double *FC_RESTRICT Spl, double *FC_RESTRICT Xl,
                              double *FC_RESTRICT Rpl, double *FC_RESTRICT Pvl) {
    const int a1 = a == 2 ? 0 : a + 1, a2 = a == 0 ? 2 : a - 1;      /* (a, a1, a2) cyclic */
    fc_v2 t01 = v2_zero(), t2v0 = v2_zero(), v12 = v2_zero(), bs = v2_zero();
    for (int t = first; t < first + cnt; t++) {
        const int f = term[3 * t], d = term[3 * t + 1];
        const double cf = d < 0 ? scale[t] : scale[t] * pl[d];
        const double *FC_RESTRICT yf = Y + 8 * (int64_t)f;
        const fc_v2 cv = v2_set1(cf);
        coef[t] = cf;
        t01 = v2_madd(t01, cv, v2_load(yf));
        t2v0 = v2_madd(t2v0, cv, v2_load(yf + 2));
        v12 = v2_madd(v12, cv, v2_load(yf + 4));
        bs = v2_madd(bs, cv, v2_load(yf + 6));
    }
    const double T[3] = {v2_lo(t01), v2_hi(t01), v2_lo(t2v0)};
    const double V[3] = {v2_hi(t2v0), v2_lo(v12), v2_hi(v12)};
    Spl[a * k + c] += v2_hi(bs);
    /* X_c += sum m rho x (Psi_e e_a): component a1 gains T_a2, a2 loses T_a1 */
    Xl[a1 * k + c] += T[a2];
    Xl[a2 * k + c] -= T[a1];
    /* Rp_c += sum m Psi_e (b + 2 w x v + WG rho)_a, (w x V)_a = w_a1 V_a2 - w_a2 V_a1 */
    const double wVa = w[a1] * V[a2] - w[a2] * V[a1];
    Rpl[c] += v2_lo(bs) + 2.0 * wVa + WG[3 * a] * T[0] + WG[3 * a + 1] * T[1] + WG[3 * a + 2] * T[2];
    Pvl[c] += V[a];
}

/* Pass 2 of group_gram_fixed for block b (a constant): the block's terms of P_ab, U_ab, B_ab
 * (a != b; the diagonal of B is not used), S_b, Sv_b, Sb_b and vv, from the records Y (whose f1
 * slot it fills). */
FC_INLINE void gram_block_sums(const int b, int j0, int j1, double *FC_RESTRICT Y, const double *FC_RESTRICT cg,
                               const double *FC_RESTRICT f1, double *P, double *U, double *B, double *S, double *Sv,
                               double *Sb, double *vv) {
    fc_v2 pu0 = v2_zero(), pu1 = v2_zero(), pu2 = v2_zero(), ss = v2_zero();
    double bb0 = 0.0, bb1 = 0.0, bb2 = 0.0, sb = 0.0, v = *vv;
    for (int j = j0; j < j1; j++) {
        double *FC_RESTRICT yj = Y + 8 * (int64_t)j;
        const double r0 = yj[0], r1 = yj[1], r2 = yj[2], dj = cg[6 * j + 4], gj = cg[6 * j + 2], fj = f1[j];
        yj[7] = fj;
        const fc_v2 cj = v2_set2(cg[6 * j], gj);
        pu0 = v2_madd(pu0, v2_set1(r0), cj);
        pu1 = v2_madd(pu1, v2_set1(r1), cj);
        pu2 = v2_madd(pu2, v2_set1(r2), cj);
        if (b != 0) bb0 += r0 * dj;
        if (b != 1) bb1 += r1 * dj;
        if (b != 2) bb2 += r2 * dj;
        v += yj[3 + b] * gj;
        ss = v2_madd(ss, cj, v2_set1(fj));
        sb += dj * fj;
    }
    *vv = v;
    P[b] = v2_lo(pu0); P[3 + b] = v2_lo(pu1); P[6 + b] = v2_lo(pu2);
    U[b] = v2_hi(pu0); U[3 + b] = v2_hi(pu1); U[6 + b] = v2_hi(pu2);
    B[b] = bb0; B[3 + b] = bb1; B[6 + b] = bb2;
    S[b] = v2_lo(ss); Sv[b] = v2_hi(ss); Sb[b] = sb;
}

/* The sums of group_gram for a GRAM group (fixed geometry: no shared block, unit mass scale),
 * arranged in few passes with two-lane arithmetic.  With the coefficients broadcast,
 * cg[6 f ..] = (al, al, ga, ga, de, de)[f]:
 *   pass 1, per block a and four (two, one) columns j at a time:
 *     Yr_a[j] = sum_{f in blk a} al[f] Gram[f][j],  Yv_a[j] likewise with ga (every j),
 *     Yb_a[j] likewise with de (j in blk a: b_a pairs with the Psi entries of component a),
 *     the same sums in the same order as group_gram;
 *   pass 2, per feature j of block b: the j terms of P_ab, U_ab (Yr_a[j] (al, ga)[j]),
 *     B_ab = Yr_a[j] de[j], vv (Yv_b[j] ga[j]) and S_b, Sv_b, Sb_b (f1[j] (al, ga, de)[j]).
 * The Psi terms then read one contiguous record per feature,
 * Yf[8 j ..] = (Yr_0, Yr_1, Yr_2, Yv_0, Yv_1, Yv_2, Yb_b, f1)[j]. */
static void group_gram_fixed(const fc_model *m, const fc_group *g, const double *w, const double *WG, fc_sums *sm,
                             const fc_scratch *s) {
    const int nf = g->nf, np = g->n_psi, k = g->k;
    const int32_t *blk = m->iv + g->off_feat_i;
    const int32_t *ent = m->iv + g->off_psi_i, *term = ent + 4 * np, *pairs = m->iv + g->off_pairs_i;
    const double *FC_RESTRICT f1 = m->dv + g->off_mom, *FC_RESTRICT Gram = f1 + nf,
                              *FC_RESTRICT scale = Gram + (int64_t)nf * nf;
    const int32_t *feat = blk + 5;
    const double *FC_RESTRICT pl = s->pl, *FC_RESTRICT pdl = s->pdl;
    double *FC_RESTRICT cg = s->cg, *FC_RESTRICT Y = s->Yf, *FC_RESTRICT coef = s->coef;
    /* the feature coefficients rho_a = F.al, v_a = F.ga, b_a = F.de (kinds 0 r0_a, 1 A_ac, 2 H_acd),
       each stored twice; hs[a]: block a's first H feature (de is zero on the features before it) */
    int hs[3];
    for (int a = 0; a < 3; a++) {
        hs[a] = blk[a + 1];
        for (int f = blk[a]; f < blk[a + 1]; f++) {
            const int kind = feat[4 * f + 1], c = feat[4 * f + 2], d = feat[4 * f + 3];
            double x, y, z;
            if (kind == 0) {
                x = 1.0; y = 0.0; z = 0.0;
            } else if (kind == 1) {
                x = pl[c]; y = pdl[c]; z = 0.0;
            } else {
                if (hs[a] > f) hs[a] = f;
                if (c < d) {
                    x = 0.5 * pl[c] * pl[d];
                    y = 0.5 * (pl[c] * pdl[d] + pl[d] * pdl[c]);
                    z = pdl[c] * pdl[d];
                } else {
                    x = 0.5 * pl[c] * pl[c];
                    y = pl[c] * pdl[c];
                    z = pdl[c] * pdl[c];
                }
            }
            double *FC_RESTRICT cf = cg + 6 * f;
            cf[0] = cf[1] = x;
            cf[2] = cf[3] = y;
            cf[4] = cf[5] = z;
        }
    }
    for (int a = 0; a < 3; a++) {
        const int f0 = blk[a], f9 = blk[a + 1], h0 = hs[a];
        /* a leading r0 feature (al = 1, ga = 0) starts the sums with its Gram row, as 0 + 1 g = g */
        const int lead = f0 < f9 && feat[4 * f0 + 1] == 0, fs = f0 + lead;
        const double *FC_RESTRICT g0 = Gram + (int64_t)f0 * nf;
        int j = 0;
        for (; j + 3 < nf; j += 4) {
            fc_v2 r01 = lead ? v2_load(g0 + j) : v2_zero(), r23 = lead ? v2_load(g0 + j + 2) : v2_zero();
            fc_v2 v01 = v2_zero(), v23 = v2_zero();
            for (int f = fs; f < f9; f++) {
                const double *FC_RESTRICT gr = Gram + (int64_t)f * nf + j;
                const fc_v2 x = v2_load(cg + 6 * f), y = v2_load(cg + 6 * f + 2);
                const fc_v2 g01 = v2_load(gr), g23 = v2_load(gr + 2);
                r01 = v2_madd(r01, g01, x);
                r23 = v2_madd(r23, g23, x);
                v01 = v2_madd(v01, g01, y);
                v23 = v2_madd(v23, g23, y);
            }
            double *FC_RESTRICT yj = Y + 8 * (int64_t)j + a;
            yj[0] = v2_lo(r01); yj[8] = v2_hi(r01); yj[16] = v2_lo(r23); yj[24] = v2_hi(r23);
            yj[3] = v2_lo(v01); yj[11] = v2_hi(v01); yj[19] = v2_lo(v23); yj[27] = v2_hi(v23);
        }
        for (; j + 1 < nf; j += 2) {
            fc_v2 r01 = lead ? v2_load(g0 + j) : v2_zero(), v01 = v2_zero();
            for (int f = fs; f < f9; f++) {
                const fc_v2 g01 = v2_load(Gram + (int64_t)f * nf + j);
                r01 = v2_madd(r01, g01, v2_load(cg + 6 * f));
                v01 = v2_madd(v01, g01, v2_load(cg + 6 * f + 2));
            }
            double *FC_RESTRICT yj = Y + 8 * (int64_t)j + a;
            yj[0] = v2_lo(r01); yj[8] = v2_hi(r01);
            yj[3] = v2_lo(v01); yj[11] = v2_hi(v01);
        }
        if (j < nf) {
            double r = lead ? g0[j] : 0.0, v = 0.0;
            for (int f = fs; f < f9; f++) {
                const double gv = Gram[(int64_t)f * nf + j];
                r += cg[6 * f] * gv;
                v += cg[6 * f + 2] * gv;
            }
            Y[8 * (int64_t)j + a] = r;
            Y[8 * (int64_t)j + 3 + a] = v;
        }
        for (j = f0; j + 1 < f9; j += 2) {
            fc_v2 b01 = v2_zero();
            for (int f = h0; f < f9; f++) b01 = v2_madd(b01, v2_load(Gram + (int64_t)f * nf + j), v2_load(cg + 6 * f + 4));
            Y[8 * (int64_t)j + 6] = v2_lo(b01);
            Y[8 * (int64_t)j + 14] = v2_hi(b01);
        }
        if (j < f9) {
            double bv = 0.0;
            for (int f = h0; f < f9; f++) bv += cg[6 * f + 4] * Gram[(int64_t)f * nf + j];
            Y[8 * (int64_t)j + 6] = bv;
        }
    }
    double P[9], U[9], B[9], S[3], Sv[3], Sb[3], vv = 0.0;
    gram_block_sums(0, blk[0], blk[1], Y, cg, f1, P, U, B, S, Sv, Sb, &vv);
    gram_block_sums(1, blk[1], blk[2], Y, cg, f1, P, U, B, S, Sv, Sb, &vv);
    gram_block_sums(2, blk[2], blk[3], Y, cg, f1, P, U, B, S, Sv, Sb, &vv);
    /* Se = sum m (b + 2 w x v + w x (w x rho)); A1 = sum m rho x e */
    double wS[3], wwS[3], wSv[3], Pw[3], Pww[3];
    cross(w, S, wS);
    cross(w, wS, wwS);
    cross(w, Sv, wSv);
    for (int a = 0; a < 3; a++) Pw[a] = P[3 * a] * w[0] + P[3 * a + 1] * w[1] + P[3 * a + 2] * w[2];
    cross(Pw, w, Pww);
    const double trU = U[0] + U[4] + U[8];
    const double rxb[3] = {B[5] - B[7], B[6] - B[2], B[1] - B[3]};
    sm->vv += vv;
    sm->Uv[0] += U[5] - U[7];
    sm->Uv[1] += U[6] - U[2];
    sm->Uv[2] += U[1] - U[3];
    for (int a = 0; a < 3; a++) {
        sm->Sv[a] += Sv[a];
        const double Utw = U[a] * w[0] + U[3 + a] * w[1] + U[6 + a] * w[2];
        sm->S[a] += S[a];
        sm->Se[a] += Sb[a] + 2.0 * wSv[a] + wwS[a];
        sm->A1[a] += rxb[a] + 2.0 * (w[a] * trU - Utw) + Pww[a];
        for (int b = a; b < 3; b++) sm->P[3 * a + b] += P[3 * a + b];
    }
    /* the Psi entries (terms of a GRAM group have inv_l = 0: fc_model_init checks it), each with its
       component a as a constant (the packer lists them by component: the switch is predictable) */
    double *FC_RESTRICT Spl = s->Spl, *FC_RESTRICT Xl = s->Xl, *FC_RESTRICT Rpl = s->Rpl, *FC_RESTRICT Pvl = s->Pvl;
    for (int e = 0; e < np; e++) {
        const int32_t *en = ent + 4 * e;
#define FC_PSI(A) gram_psi_entry(A, en[1], en[2], en[3], term, scale, pl, Y, coef, w, WG, k, Spl, Xl, Rpl, Pvl)
        switch (en[0]) {
        case 0: FC_PSI(0); break;
        case 1: FC_PSI(1); break;
        default: FC_PSI(2); break;
        }
#undef FC_PSI
    }
    /* M_pp: sum m Psi_e1 Psi_e2 = beta_e1^T Gram beta_e2, one precomputed term at a time (group_gram) */
    double *FC_RESTRICT Mppl = s->Mppl;
    for (int q = 0; q < g->n_pairs; q++) {
        const int32_t *pq = pairs + 4 * q;
        Mppl[pq[3]] += coef[pq[0]] * coef[pq[1]] * Gram[pq[2]];
    }
}

/* points of a deploying member: extrusion kinematics (dynamics/eom.py _deploying_kinematics) */
FC_INLINE void deploy_kernel(const fc_model *m, const fc_group *g, int k, const double *lens, const double *w,
                             const double *W, const double *WG, fc_sums *sm, const fc_scratch *s, int extra) {
    const int N = g->N, nd = m->n_dep, d = g->member;
    const double *par = m->dv + m->deps[d].off_par, *e1 = par + FC_DEP_E1;
    const double lp = lens[d], ldp = lens[nd + d], lddp = lens[2 * nd + d];
    const double inv = 1.0 / lp, inv2 = inv * inv;
    const double *FC_RESTRICT mw = m->dv + g->off_m, *FC_RESTRICT r0 = m->dv + g->off_r0,
                              *FC_RESTRICT xi = m->dv + g->off_xi;
    const double *FC_RESTRICT A = m->dv + g->off_A, *FC_RESTRICT dA = m->dv + g->off_dA,
                              *FC_RESTRICT ddA = m->dv + g->off_ddA;
    const int has_G = g->off_G >= 0;
    const double *FC_RESTRICT Gt = has_G ? m->dv + g->off_G : 0, *FC_RESTRICT dGt = has_G ? m->dv + g->off_dG : 0,
                              *FC_RESTRICT ddGt = has_G ? m->dv + g->off_ddG : 0;
    const double *FC_RESTRICT pl = s->pl, *FC_RESTRICT pdl = s->pdl;
    double *FC_RESTRICT Psi = s->Psi, *FC_RESTRICT Gp = s->Gp;
    const fc_local L = {s->Spl, s->Xl, s->Mppl, s->Rpl, s->Pvl};
    const double ie1[3] = {inv * e1[0], inv * e1[1], inv * e1[2]};
    fc_sums acc;
    memset(&acc, 0, sizeof acc);
    for (int j = 0; j < N; j++) {
        const double om = 1.0 - xi[j];
        const double xid = ldp * om * inv;
        const double Dxid = (lddp - 2.0 * ldp * ldp * inv) * om * inv;
        double cr = xi[j] * lp, cv = ldp, cb = lddp;
        if (has_G) {
            const double *Gj = Gt + (int64_t)j * k * k, *dGj = dGt + (int64_t)j * k * k,
                         *ddGj = ddGt + (int64_t)j * k * k;
            double h = 0.0, pGpd = 0.0, pdGpd = 0.0, hx = 0.0, pdGpdx = 0.0, hxx = 0.0;
            for (int a = 0; a < k; a++) {
                double ga = 0.0, gda = 0.0, dga = 0.0, ddga = 0.0;
                for (int c = 0; c < k; c++) {
                    ga += Gj[a * k + c] * pl[c];
                    gda += Gj[a * k + c] * pdl[c];
                    dga += dGj[a * k + c] * pl[c];
                    ddga += ddGj[a * k + c] * pl[c];
                }
                Gp[a] = ga;
                h += ga * pl[a];
                pGpd += ga * pdl[a];
                pdGpd += gda * pdl[a];
                hx += dga * pl[a];
                pdGpdx += dga * pdl[a];
                hxx += ddga * pl[a];
            }
            h *= -0.5;
            hx *= -0.5;
            hxx *= -0.5;
            const double Dh = xid * hx - pGpd;
            const double DDh = -pdGpd - 2.0 * xid * pdGpdx + Dxid * hx + xid * xid * hxx;
            cr += h * inv;
            cv += Dh * inv - h * ldp * inv2;
            cb += DDh * inv - 2.0 * Dh * ldp * inv2 - h * lddp * inv2 + 2.0 * h * ldp * ldp * inv2 * inv;
        }
        const double *Aj = A + (int64_t)j * 3 * k, *dAj = dA + (int64_t)j * 3 * k, *ddAj = ddA + (int64_t)j * 3 * k;
        double rho[3], v[3], b[3];
        for (int a = 0; a < 3; a++) {
            double Pp = 0.0, Ppd = 0.0, dPp = 0.0, dPpd = 0.0, ddPp = 0.0;
            for (int c = 0; c < k; c++) {
                Pp += Aj[a * k + c] * pl[c];
                Ppd += Aj[a * k + c] * pdl[c];
                dPp += dAj[a * k + c] * pl[c];
                dPpd += dAj[a * k + c] * pdl[c];
                ddPp += ddAj[a * k + c] * pl[c];
                Psi[a * k + c] = has_G ? Aj[a * k + c] - ie1[a] * Gp[c] : Aj[a * k + c];
            }
            rho[a] = r0[3 * j + a] + Pp + cr * e1[a];
            v[a] = Ppd + xid * dPp + cv * e1[a];
            b[a] = 2.0 * xid * dPpd + Dxid * dPp + xid * xid * ddPp + cb * e1[a];
        }
        accumulate(&acc, &L, mw[j] * lp, rho, v, b, Psi, k, w, W, WG, extra);
    }
    add_sums(sm, &acc);
}

static void group_deploy(const fc_model *m, const fc_group *g, const double *lens, const double *w, const double *W,
                         const double *WG, fc_sums *sm, const fc_scratch *s, int extra) {
#define FC_CALL(K) deploy_kernel(m, g, K, lens, w, W, WG, sm, s, extra)
    FC_KSPEC(FC_CALL, g->k)
#undef FC_CALL
}

/* ------------------------------------------------------------------ dense SPD solve */
/* Cholesky of the a (nf x nf, row-major, lower triangle used) in place; 0 if not positive definite */
static int cholesky(double *a, int nf) {
    for (int j = 0; j < nf; j++) {
        double d = a[j * nf + j];
        for (int q = 0; q < j; q++) d -= a[j * nf + q] * a[j * nf + q];
        if (!(d > 0.0)) return 0;
        d = sqrt(d);
        a[j * nf + j] = d;
        const double invd = 1.0 / d;
        for (int i = j + 1; i < nf; i++) {
            double v = a[i * nf + j];
            for (int q = 0; q < j; q++) v -= a[i * nf + q] * a[j * nf + q];
            a[i * nf + j] = v * invd;
        }
    }
    return 1;
}

static void cholesky_solve(const double *L, int nf, double *x) {
    for (int i = 0; i < nf; i++) {
        double v = x[i];
        for (int q = 0; q < i; q++) v -= L[i * nf + q] * x[q];
        x[i] = v / L[i * nf + i];
    }
    for (int i = nf - 1; i >= 0; i--) {
        double v = x[i];
        for (int q = i + 1; q < nf; q++) v -= L[q * nf + i] * x[q];
        x[i] = v / L[i * nf + i];
    }
}

/* Gaussian elimination with partial pivoting (a overwritten); 0 if singular */
static int lu_solve(double *a, int nf, double *x) {
    for (int j = 0; j < nf; j++) {
        int piv = j;
        double best = fabs(a[j * nf + j]);
        for (int i = j + 1; i < nf; i++)
            if (fabs(a[i * nf + j]) > best) {
                best = fabs(a[i * nf + j]);
                piv = i;
            }
        if (!(best > 0.0)) return 0;
        if (piv != j) {
            for (int q = 0; q < nf; q++) {
                double t = a[j * nf + q];
                a[j * nf + q] = a[piv * nf + q];
                a[piv * nf + q] = t;
            }
            double t = x[j];
            x[j] = x[piv];
            x[piv] = t;
        }
        for (int i = j + 1; i < nf; i++) {
            const double f = a[i * nf + j] / a[j * nf + j];
            if (f == 0.0) continue;
            for (int q = j + 1; q < nf; q++) a[i * nf + q] -= f * a[j * nf + q];
            x[i] -= f * x[j];
        }
    }
    for (int i = nf - 1; i >= 0; i--) {
        double v = x[i];
        for (int q = i + 1; q < nf; q++) v -= a[i * nf + q] * x[q];
        x[i] = v / a[i * nf + i];
    }
    return 1;
}

/* ------------------------------------------------------------------ hinges: field coordinates */
/* u = p except u[k] = sin p_k, u[n + j] = 1 - cos p_k for the hinges k = joints[j];
 * u_dot = J p_dot, c = the part of u_ddot at p_ddot = 0 (dynamics/eom.py field_coordinates) */
static void field_coordinates(const fc_model *m, const double *p, const double *pd, const fc_scratch *s) {
    const int n = m->n, nj = m->h->n_joint;
    const int32_t *jt = m->iv + m->h->off_joint_i;
    for (int c = 0; c < n; c++) {
        s->u[c] = p[c];
        s->ud[c] = pd[c];
        s->uc[c] = 0.0;
    }
    for (int j = 0; j < nj; j++) {
        const int k = jt[j];
        const double sn = sin(p[k]), cs = cos(p[k]), w = pd[k];
        s->u[k] = sn;
        s->u[n + j] = 1.0 - cs;
        s->ud[k] = cs * w;
        s->ud[n + j] = sn * w;
        s->uc[k] = -sn * w * w;
        s->uc[n + j] = cs * w * w;
    }
}

/* the u-space sums (scratch uSp, uX, uMpp, uRp, uPv) mapped to p (Psi_p = Psi_u J) into Sp, X,
 * Mpp, Rp, Pv, with the c part of the accelerations first: Se += Sp_u c, A1 += X_u c,
 * Rp_u += Mpp_u c.  J is the identity but for the hinge columns k (cos p_k at row k, sin p_k at
 * row n + j), so each map is, in place: column (row) k := cos column (row) k + sin column (row) n + j. */
static void joints_to_p(const fc_model *m, const double *p, fc_sums *sm, const fc_scratch *s, int extra) {
    const int n = m->n, nj = m->h->n_joint, nu = n + nj;
    const int32_t *jt = m->iv + m->h->off_joint_i;
    double *uSp = s->uSp, *uX = s->uX, *uMpp = s->uMpp, *uRp = s->uRp, *uPv = s->uPv;
    for (int i = 0; i < nu; i++) {
        const double ci = s->uc[i];
        if (ci == 0.0) continue;
        for (int a = 0; a < 3; a++) {
            sm->Se[a] += uSp[a * nu + i] * ci;
            sm->A1[a] += uX[a * nu + i] * ci;
        }
        for (int r = 0; r < nu; r++) uRp[r] += uMpp[r * nu + i] * ci;
    }
    for (int j = 0; j < nj; j++) {
        const int k = jt[j], q = n + j;
        const double cs = cos(p[k]), sn = sin(p[k]);
        for (int a = 0; a < 3; a++) {
            uSp[a * nu + k] = cs * uSp[a * nu + k] + sn * uSp[a * nu + q];
            uX[a * nu + k] = cs * uX[a * nu + k] + sn * uX[a * nu + q];
        }
        uRp[k] = cs * uRp[k] + sn * uRp[q];
        if (extra) uPv[k] = cs * uPv[k] + sn * uPv[q];
        for (int r = 0; r < nu; r++) uMpp[r * nu + k] = cs * uMpp[r * nu + k] + sn * uMpp[r * nu + q];
    }
    for (int j = 0; j < nj; j++) {
        const int k = jt[j], q = n + j;
        const double cs = cos(p[k]), sn = sin(p[k]);
        for (int d = 0; d < n; d++) uMpp[k * nu + d] = cs * uMpp[k * nu + d] + sn * uMpp[q * nu + d];
    }
    for (int c = 0; c < n; c++) {
        for (int a = 0; a < 3; a++) {
            s->Sp[a * n + c] = uSp[a * nu + c];
            s->X[a * n + c] = uX[a * nu + c];
        }
        s->Rp[c] = uRp[c];
        if (extra) s->Pv[c] = uPv[c];
        for (int d = 0; d < n; d++) s->Mpp[c * n + d] = uMpp[c * nu + d];
    }
}

/* The channel of a deploying member (dynamics/eom.py kinematics): mu d of material at fixed
   points rho (first moment c, second moment P per kg) moving at v = l_dot u, b = l_ddot u, no
   elastic coordinates: e = b + 2 w x v + w x (w x rho) summed into S, Se, A1, P (and Sv, Uv, vv). */
static void channel_sums(const double *par, const double *w, double ld, double ldd, int extra, fc_sums *sm) {
    const double mc = par[FC_DEP_MU] * par[FC_DEP_CHAN_LEN];
    const double *u = par + FC_DEP_CHAN_U, *c = par + FC_DEP_CHAN_C, *P = par + FC_DEP_CHAN_P;
    double wu[3], acc[3], cxa[3], wc[3], wwc[3], Pw[3], Pww[3];
    cross(w, u, wu);
    for (int a = 0; a < 3; a++) acc[a] = ldd * u[a] + 2.0 * ld * wu[a];
    cross(c, acc, cxa);
    cross(w, c, wc);
    cross(w, wc, wwc);
    for (int a = 0; a < 3; a++) Pw[a] = P[3 * a] * w[0] + P[3 * a + 1] * w[1] + P[3 * a + 2] * w[2];
    cross(Pw, w, Pww);
    for (int a = 0; a < 3; a++) {
        sm->S[a] += mc * c[a];
        sm->Se[a] += mc * (wwc[a] + acc[a]);
        sm->A1[a] += mc * (Pww[a] + cxa[a]);
        for (int b = a; b < 3; b++) sm->P[3 * a + b] += mc * P[3 * a + b];
    }
    if (extra) {
        double cxu[3];
        cross(c, u, cxu);
        for (int a = 0; a < 3; a++) {
            sm->Sv[a] += mc * ld * u[a];
            sm->Uv[a] += mc * ld * cxu[a];
        }
        sm->vv += mc * ld * ld;
    }
}

/* What fc_outputs needs of an evaluation besides x_dot. */
typedef struct {
    fc_sums sm;
    double rc[3], J[9], oB[3], G[9];
    const double *lens;
} fc_rhs_out;

/* The right-hand side; extra: also the sums of the outputs (sm.Sv, Uv, vv), returned in *out. */
static int rhs_core(const fc_model *m, double t, const double *x, const fc_inputs *u, double theta_dot, double n2,
                    double *xdot, const fc_scratch *scratch, int extra, fc_rhs_out *out) {
    const int n = m->n, nw = m->n_wheels, nd = m->n_dep, nf = 3 + n;
    const fc_header *h = m->h;
    const double *dv = m->dv;
    fc_scratch s = *scratch;
    const double *q = x, *w = x + 4, *p = x + 7, *pd = x + 7 + n, *Om = x + 7 + 2 * n;

    /* attitude: rows 0 (orbit normal x_O) and 1 (local vertical o) of C_OB, in B */
    const double q0 = q[0], q1 = q[1], q2 = q[2], q3 = q[3];
    const double sq = 2.0 / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3);
    const double xO[3] = {1.0 - sq * (q2 * q2 + q3 * q3), sq * (q1 * q2 - q0 * q3), sq * (q1 * q3 + q0 * q2)};
    const double oB[3] = {sq * (q1 * q2 + q0 * q3), 1.0 - sq * (q1 * q1 + q3 * q3), sq * (q2 * q3 - q0 * q1)};
    double Gm[9], W[9], WG[9];
    const double *G = 0;
    if (m->gravity) {
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) Gm[3 * a + b] = n2 * (3.0 * oB[a] * oB[b] - (a == b ? 1.0 : 0.0));
        G = Gm;
    }
    /* W v = w x (w x v); WG = W - G (f = e - G rho) */
    {
        const double ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) {
                W[3 * a + b] = w[a] * w[b] - (a == b ? ww : 0.0);
                WG[3 * a + b] = G ? W[3 * a + b] - G[3 * a + b] : W[3 * a + b];
            }
    }

    const double *lens = 0;
    if (nd) {
        if (u->lengths) {
            lens = u->lengths;
        } else {
            fc_lengths(m, t, s.len);
            lens = s.len;
        }
    }

    /* ---- sums over the points, over the field coordinates u (= p without hinges): with hinges
       into the u-space sums, mapped to p after the groups */
    const int nj = h->n_joint, nu = n + nj;
    const double *up = p, *udp = pd;
    if (nj) {
        field_coordinates(m, p, pd, &s);
        up = s.u;
        udp = s.ud;
        s.Sp = s.uSp; s.X = s.uX; s.Mpp = s.uMpp; s.Rp = s.uRp; s.Pv = s.uPv;
    }
    fc_sums sm;
    memset(&sm, 0, sizeof sm);
    zero(s.Sp, 3 * nu);
    zero(s.X, 3 * nu);
    zero(s.Mpp, (int64_t)nu * nu);
    zero(s.Rp, nu);
    if (extra) zero(s.Pv, nu);
    for (int gi = 0; gi < m->n_groups; gi++) {
        const fc_group *g = m->groups + gi;
        const int32_t *loc = m->iv + g->off_loc_i;
        gather(loc, g->k, up, udp, &s);      /* a deploying member's coordinates are never hinges: u = p */
        clear_local(&s, g->k);
        if (g->kind == FC_GROUP_POINTS) {
            group_points(m, g, w, W, WG, &sm, &s, extra);
            scatter(loc, g->k, nu, &s, 1, extra);
        } else if (g->kind == FC_GROUP_GRAM) {
            group_gram_fixed(m, g, w, WG, &sm, &s);      /* its coefficients included */
            scatter(loc, g->k, nu, &s, 1, extra);
        } else if (g->kind == FC_GROUP_DGRAM) {
            const int d = g->member;
            const double l = lens[d];
            gram_coef_deploy(m->iv + g->off_feat_i + 5, g->nf, s.pl, s.pdl, l, lens[nd + d], lens[2 * nd + d], s.al,
                             s.ga, s.de);
            group_gram(m, g, dv + m->deps[d].off_par + FC_DEP_E1, l, 1.0 / l, w, WG, &sm, &s);
            scatter(loc, g->k, nu, &s, 1, extra);
        } else if (g->kind == FC_GROUP_LINEAR) {
            group_linear(m, g, w, WG, &sm, &s, extra);
            scatter(loc, g->k, nu, &s, 0, extra);
        } else {
            group_deploy(m, g, lens, w, W, WG, &sm, &s, extra);
            scatter(loc, g->k, nu, &s, 1, extra);
        }
    }
    if (nj) {
        s.Sp = scratch->Sp; s.X = scratch->X; s.Mpp = scratch->Mpp; s.Rp = scratch->Rp; s.Pv = scratch->Pv;
        joints_to_p(m, p, &sm, &s, extra);
    }
    /* points rigid in B: sum m rho x (w x (w x rho)) = (P w) x w */
    {
        const double *S0 = dv + h->off_S_rigid, *P0 = dv + h->off_P_rigid;
        double wS[3], wwS[3], Pw[3], Pww[3];
        cross(w, S0, wS);
        cross(w, wS, wwS);
        for (int a = 0; a < 3; a++) Pw[a] = P0[3 * a] * w[0] + P0[3 * a + 1] * w[1] + P0[3 * a + 2] * w[2];
        cross(Pw, w, Pww);
        for (int a = 0; a < 3; a++) {
            sm.S[a] += S0[a];
            sm.Se[a] += wwS[a];
            sm.A1[a] += Pww[a];
            for (int b = a; b < 3; b++) sm.P[3 * a + b] += P0[3 * a + b];
        }
    }
    /* K p + D p_dot of the fixed part */
    {
        const double *K = dv + h->off_K, *D = dv + h->off_D;
        for (int i = 0; i < n; i++) {
            double v = 0.0;
            const double *Ki = K + (int64_t)i * n, *Di = D + (int64_t)i * n;
            for (int j = 0; j < n; j++) v += Ki[j] * p[j] + Di[j] * pd[j];
            s.Kp[i] = v;
        }
    }
    /* deploying members: stowed stack (rigid at the stowage point), the channel from there to
       the root (d > 0), root momentum flux F = mu l_dot^2 e1, and K = K_hat / l^3, D = D_hat / l */
    for (int d = 0; d < nd; d++) {
        const fc_dep *dp = m->deps + d;
        const double *par = dv + dp->off_par;
        const double l = lens[d], ld = lens[nd + d];
        const double dch = par[FC_DEP_CHAN_LEN];
        const double ms = par[FC_DEP_MU] * (par[FC_DEP_L] - dch - l);
        if (dch > 0.0) channel_sums(par, w, ld, lens[2 * nd + d], extra, &sm);
        const double *sc = par + FC_DEP_STOW_C, *sP = par + FC_DEP_STOW_P, *root = par + FC_DEP_ROOT,
                     *e1 = par + FC_DEP_E1;
        double F[3], wS[3], wwS[3], Pw[3], Pww[3], rF[3];
        const double fmag = par[FC_DEP_MU] * ld * ld;
        for (int a = 0; a < 3; a++) F[a] = fmag * e1[a];
        cross(w, sc, wS);
        cross(w, wS, wwS);
        for (int a = 0; a < 3; a++) Pw[a] = sP[3 * a] * w[0] + sP[3 * a + 1] * w[1] + sP[3 * a + 2] * w[2];
        cross(Pw, w, Pww);
        cross(root, F, rF);
        for (int a = 0; a < 3; a++) {
            sm.S[a] += ms * sc[a];
            sm.Se[a] += ms * wwS[a] + F[a];
            sm.A1[a] += ms * Pww[a] + rF[a];
            for (int b = a; b < 3; b++) sm.P[3 * a + b] += ms * sP[3 * a + b];
        }
        const int k = dp->k;
        const int32_t *loc = m->iv + dp->off_loc_i;
        const double *Kh = dv + dp->off_Khat, *Dh = dv + dp->off_Dhat;
        const double il3 = 1.0 / (l * l * l), il = 1.0 / l;
        for (int c = 0; c < k; c++) {
            double kv = 0.0, dvv = 0.0;
            for (int e = 0; e < k; e++) {
                kv += Kh[c * k + e] * p[loc[e]];
                dvv += Dh[c * k + e] * pd[loc[e]];
            }
            s.Kp[loc[c]] += kv * il3 + dvv * il;
        }
    }
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < a; b++) sm.P[3 * a + b] = sm.P[3 * b + a];

    /* ---- mass matrix and right-hand side */
    const double M = m->M;
    const double *Ic = dv + h->off_Ic;
    double rc[3], J[9];
    for (int a = 0; a < 3; a++) rc[a] = sm.S[a] / M;
    double Pc[9];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) Pc[3 * a + b] = sm.P[3 * a + b] - M * rc[a] * rc[b];
    const double trP = Pc[0] + Pc[4] + Pc[8];
    for (int a = 0; a < 9; a++) J[a] = -Pc[a] + Ic[a];
    J[0] += trP;
    J[4] += trP;
    J[8] += trP;
    /* environment and actuator loads (loads/fl_loads.h): their torque about the CM out of A1, their
       generalized forces out of K p (both are subtracted below) */
    {   /* the loads' auxiliary states: held (derivative 0) unless the loads give their derivatives */
        const int na = m->n_aux;
        double *aux_dot = na ? xdot + 7 + 2 * n + nw : 0;
        for (int k = 0; k < na; k++) aux_dot[k] = 0.0;
        if (u && u->env)
            fl_apply(u->env, n, t, x, rc, s.Sp, M, sm.A1, s.Kp, na, x + 7 + 2 * n + nw, aux_dot, lens, nd);
    }

    double rw[3], rcSe[3], Icw[3], wIcw[3];
    cross(rc, sm.Se, rcSe);
    for (int a = 0; a < 3; a++) Icw[a] = Ic[3 * a] * w[0] + Ic[3 * a + 1] * w[1] + Ic[3 * a + 2] * w[2];
    cross(w, Icw, wIcw);
    for (int a = 0; a < 3; a++) rw[a] = u->torque[a] - sm.A1[a] + rcSe[a] - wIcw[a];
    double Grc[3] = {0.0, 0.0, 0.0};
    if (G) {
        double Jo[3], oJo[3];
        for (int a = 0; a < 3; a++) Jo[a] = J[3 * a] * oB[0] + J[3 * a + 1] * oB[1] + J[3 * a + 2] * oB[2];
        cross(oB, Jo, oJo);
        for (int a = 0; a < 3; a++) {
            rw[a] += 3.0 * n2 * oJo[a];
            Grc[a] = G[3 * a] * rc[0] + G[3 * a + 1] * rc[1] + G[3 * a + 2] * rc[2];
        }
    }
    double Jw[9];
    memcpy(Jw, J, sizeof Jw);
    if (nw) {
        const double *ax = dv + h->off_wheel_axes, *wJ = dv + h->off_wheel_J;
        const int32_t *mode = m->iv + h->off_wheel_mode_i;
        double hw[3] = {0.0, 0.0, 0.0}, whw[3];
        for (int i = 0; i < nw; i++)
            for (int a = 0; a < 3; a++) hw[a] += wJ[i] * Om[i] * ax[3 * i + a];
        cross(w, hw, whw);
        for (int a = 0; a < 3; a++) rw[a] -= whw[a];
        for (int i = 0; i < nw; i++) {
            if (!mode[i]) continue;
            for (int a = 0; a < 3; a++) {
                rw[a] -= u->wheel[i] * ax[3 * i + a];
                for (int b = 0; b < 3; b++) Jw[3 * a + b] -= wJ[i] * ax[3 * i + a] * ax[3 * i + b];
            }
        }
    }
    double *Mf = s.Mf, *rhs = s.rhs;
    const double SeM[3] = {sm.Se[0] / M, sm.Se[1] / M, sm.Se[2] / M};
    for (int a = 0; a < 3; a++) {
        rhs[a] = rw[a];
        for (int b = 0; b < 3; b++) Mf[a * nf + b] = Jw[3 * a + b];
    }
    for (int c = 0; c < n; c++) {
        const double sp[3] = {s.Sp[c], s.Sp[n + c], s.Sp[2 * n + c]};
        double rcs[3];
        cross(rc, sp, rcs);
        for (int a = 0; a < 3; a++) {
            const double v = s.X[a * n + c] - rcs[a];
            Mf[a * nf + 3 + c] = v;
            Mf[(3 + c) * nf + a] = v;
        }
        double r = u->Q[c] - s.Kp[c] - s.Rp[c] + sp[0] * SeM[0] + sp[1] * SeM[1] + sp[2] * SeM[2];
        if (G) r -= sp[0] * Grc[0] + sp[1] * Grc[1] + sp[2] * Grc[2];
        rhs[3 + c] = r;
        for (int d = 0; d < n; d++)
            Mf[(3 + c) * nf + 3 + d] =
                s.Mpp[c * n + d] - (sp[0] * s.Sp[d] + sp[1] * s.Sp[n + d] + sp[2] * s.Sp[2 * n + d]) / M;
    }
    memcpy(s.Ml, Mf, sizeof(double) * (size_t)(nf * nf));
    int status = FC_OK;
    if (cholesky(s.Ml, nf)) {
        cholesky_solve(s.Ml, nf, rhs);
    } else {
        memcpy(s.Ml, Mf, sizeof(double) * (size_t)(nf * nf));
        if (!lu_solve(s.Ml, nf, rhs)) {
            for (int i = 0; i < nf; i++) rhs[i] = NAN;
            status = FC_ERR_SINGULAR;
        }
    }

    /* ---- state derivative */
    const double bx = w[0] - theta_dot * xO[0], by = w[1] - theta_dot * xO[1], bz = w[2] - theta_dot * xO[2];
    xdot[0] = 0.5 * (-q1 * bx - q2 * by - q3 * bz);
    xdot[1] = 0.5 * (q0 * bx + q2 * bz - q3 * by);
    xdot[2] = 0.5 * (q0 * by + q3 * bx - q1 * bz);
    xdot[3] = 0.5 * (q0 * bz + q1 * by - q2 * bx);
    xdot[4] = rhs[0];
    xdot[5] = rhs[1];
    xdot[6] = rhs[2];
    for (int c = 0; c < n; c++) {
        xdot[7 + c] = pd[c];
        xdot[7 + n + c] = rhs[3 + c];
    }
    if (nw) {
        const double *ax = dv + h->off_wheel_axes, *wJ = dv + h->off_wheel_J;
        const int32_t *mode = m->iv + h->off_wheel_mode_i;
        for (int i = 0; i < nw; i++)
            xdot[7 + 2 * n + i] = mode[i] ? u->wheel[i] / wJ[i] - (ax[3 * i] * rhs[0] + ax[3 * i + 1] * rhs[1] +
                                                                    ax[3 * i + 2] * rhs[2])
                                          : 0.0;
    }
    if (out) {
        out->sm = sm;
        memcpy(out->rc, rc, sizeof rc);
        memcpy(out->J, J, sizeof J);
        memcpy(out->oB, oB, sizeof oB);
        if (G) memcpy(out->G, G, sizeof out->G);
        else memset(out->G, 0, sizeof out->G);
        out->lens = lens;
    }
    return status;
}

int fc_rhs(const fc_model *m, double t, const double *x, const fc_inputs *u, double theta_dot, double n2,
           double *xdot, fc_work *work) {
    fc_scratch s;
    if (!work || !work->buf || work->size < fc_work_doubles(m)) return FC_ERR_WORK;
    carve(m, work->buf, &s);
    return rhs_core(m, t, x, u, theta_dot, n2, xdot, &s, 0, 0);
}

int fc_rhs_call(const fc_call *c) { return fc_rhs(c->m, c->t, c->x, c->u, c->theta_dot, c->n2, c->xdot, c->w); }

/* count evaluations of the same call (benchmarks: the cost of the C code without the caller's) */
int fc_rhs_repeat(const fc_call *c, int64_t count) {
    int rc = FC_OK;
    for (int64_t i = 0; i < count; i++) rc = fc_rhs_call(c);
    return rc;
}

/* ------------------------------------------------------------------ outputs (dynamics/outputs.py) */
static void put_nan(double *y, int count) {
    for (int i = 0; i < count; i++) y[i] = NAN;
}

int fc_outputs(const fc_model *m, double t, const double *x, const fc_inputs *u, double theta_dot, double n2,
               int dynamics, double *y, fc_work *work) {
    const int n = m->n, nw = m->n_wheels, nd = m->n_dep;
    const fc_header *h = m->h;
    const double *dv = m->dv;
    const double micro_g = 9.80665 * 1e-6;        /* outputs.MICRO_G = G0 * 1e-6 */
    const double *w = x + 4, *p = x + 7, *pd = x + 7 + n, *Om = x + 7 + 2 * n;
    fc_scratch s;
    if (!work || !work->buf || work->size < fc_work_doubles(m)) return FC_ERR_WORK;
    carve(m, work->buf, &s);
    int status = FC_OK;
    fc_rhs_out ro;
    double *xdot = s.xo;
    if (dynamics) status = rhs_core(m, t, x, u, theta_dot, n2, xdot, &s, 1, &ro);

    /* attitude: C_OB of the normalised quaternion, Modi's pitch-roll-yaw */
    const double qn0 = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]);
    const double q0 = x[0] / qn0, q1 = x[1] / qn0, q2 = x[2] / qn0, q3 = x[3] / qn0;
    const double sq = 2.0 / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3);
    const double C00 = 1.0 - sq * (q2 * q2 + q3 * q3), C01 = sq * (q1 * q2 - q0 * q3), C02 = sq * (q1 * q3 + q0 * q2);
    const double C11 = 1.0 - sq * (q1 * q1 + q3 * q3), C21 = sq * (q2 * q3 + q0 * q1);
    const double s_roll = -C01;
    const double roll = asin(s_roll < -1.0 ? -1.0 : (s_roll > 1.0 ? 1.0 : s_roll));
    const double pitch = atan2(C21, C11), yaw = atan2(C02, C00);
    const double wBO[3] = {w[0] - theta_dot * C00, w[1] - theta_dot * C01, w[2] - theta_dot * C02};
    /* Euler rates: E [pitch', roll', yaw'] = w_BO (attitude.euler_rate_matrix), LU as numpy's solve */
    double E[9], rates[3] = {wBO[0], wBO[1], wBO[2]};
    {
        const double cr = cos(roll), sr = sin(roll), cy = cos(yaw), sy = sin(yaw);
        const double e[9] = {cy * cr, -sy, 0.0, -sr, 0.0, 1.0, sy * cr, cy, 0.0};
        memcpy(E, e, sizeof E);
        if (!lu_solve(E, 3, rates)) rates[0] = rates[1] = rates[2] = NAN;
    }
    int i = 0;
    y[i++] = pitch; y[i++] = roll; y[i++] = yaw;
    for (int a = 0; a < 3; a++) y[i++] = rates[a];
    y[i++] = q0; y[i++] = q1; y[i++] = q2; y[i++] = q3;
    for (int a = 0; a < 3; a++) y[i++] = w[a];
    for (int a = 0; a < 3; a++) y[i++] = wBO[a];
    if (dynamics) {
        for (int a = 0; a < 3; a++) y[i++] = xdot[4 + a];
        for (int a = 0; a < 3; a++) y[i++] = xdot[4 + a] / micro_g;
    } else {
        put_nan(y + i, 6);
        i += 6;
    }
    for (int c = 0; c < n; c++) y[i++] = p[c];
    for (int c = 0; c < n; c++) y[i++] = pd[c];
    for (int k = 0; k < h->n_tips; k++) {
        const double *v = dv + h->off_tips + (int64_t)k * n;
        double tip = 0.0;
        for (int c = 0; c < n; c++) tip += v[c] * p[c];
        y[i++] = tip;
    }
    if (h->n_lens) {
        const double *lens = 0;
        if (nd) {
            if (u && u->lengths) {
                lens = u->lengths;
            } else {
                fc_lengths(m, t, s.len);
                lens = s.len;
            }
        }
        for (int k = 0; k < h->n_lens; k++) {
            const int d = m->iv[h->off_lens_i + k];
            y[i++] = d >= 0 ? lens[d] : dv[h->off_lens + k];
        }
    }
    /* point specific forces: a_rel + A_c - G (rho - r_c), A_c = -(S_p p'' + w' x M r_c + sum m e + F) / M */
    const int np = h->n_probes;
    if (dynamics && np) {
        const double M = m->M, *wd = xdot + 4, *pdd = xdot + 7 + n;
        double Ac[3], wdr[3];
        const double Mrc[3] = {M * ro.rc[0], M * ro.rc[1], M * ro.rc[2]};
        cross(wd, Mrc, wdr);
        for (int a = 0; a < 3; a++) {
            double spp = 0.0;
            for (int c = 0; c < n; c++) spp += s.Sp[a * n + c] * pdd[c];
            Ac[a] = -(spp + wdr[a] + ro.sm.Se[a]) / M;
        }
        /* probes are tables over u: u_ddot = J p_ddot + c */
        const double *pu = p, *pdu = pd, *pddu = pdd;
        if (h->n_joint) {
            const int32_t *jt = m->iv + h->off_joint_i;
            for (int c = 0; c < n; c++) s.udd[c] = pdd[c] + s.uc[c];
            for (int j = 0; j < h->n_joint; j++) {
                const int k = jt[j];
                s.udd[k] = cos(p[k]) * pdd[k] + s.uc[k];
                s.udd[n + j] = sin(p[k]) * pdd[k] + s.uc[n + j];
            }
            pu = s.u; pdu = s.ud; pddu = s.udd;
        }
        for (int kp = 0; kp < np; kp++) {
            const int32_t *row = m->iv + h->off_probes_i + 3 * kp, *loc = m->iv + row[1];
            const int k = row[0];
            const double *r0 = dv + row[2], *Phi = r0 + 3, *H = h->probes_H ? Phi + 3 * k : 0;
            double rho[3], v[3], b[3], apsi[3];
            for (int a = 0; a < 3; a++) {
                double ra = r0[a], va = 0.0, ba = 0.0, pa = 0.0;
                for (int c = 0; c < k; c++) {
                    double hp = 0.0, hpd = 0.0;
                    if (H) {
                        const double *Hac = H + ((int64_t)a * k + c) * k;
                        for (int d = 0; d < k; d++) {
                            hp += Hac[d] * pu[loc[d]];
                            hpd += Hac[d] * pdu[loc[d]];
                        }
                    }
                    const int gc = loc[c];
                    const double psi = Phi[a * k + c] + hp;
                    ra += (Phi[a * k + c] + 0.5 * hp) * pu[gc];
                    va += psi * pdu[gc];
                    ba += hpd * pdu[gc];
                    pa += psi * pddu[gc];
                }
                rho[a] = ra; v[a] = va; b[a] = ba; apsi[a] = pa;
            }
            double wdxr[3], wv[3], wr[3], wwr[3], sf[3];
            cross(wd, rho, wdxr);
            cross(w, v, wv);
            cross(w, rho, wr);
            cross(w, wr, wwr);
            const double d[3] = {rho[0] - ro.rc[0], rho[1] - ro.rc[1], rho[2] - ro.rc[2]};
            for (int a = 0; a < 3; a++)
                sf[a] = apsi[a] + wdxr[a] + b[a] + 2.0 * wv[a] + wwr[a] + Ac[a] -
                        (ro.G[3 * a] * d[0] + ro.G[3 * a + 1] * d[1] + ro.G[3 * a + 2] * d[2]);
            for (int a = 0; a < 3; a++) y[i++] = sf[a] / micro_g;
            y[i++] = sqrt(sf[0] * sf[0] + sf[1] * sf[1] + sf[2] * sf[2]) / micro_g;
        }
    } else if (np) {
        put_nan(y + i, 4 * np);
        i += 4 * np;
    }
    for (int k = 0; k < nw; k++) y[i++] = Om[k];
    /* the loads' auxiliary states: the last n_aux outputs (dynamics/outputs.py group "aux") */
    for (int k = 0; k < m->n_aux; k++) y[h->n_outputs - m->n_aux + k] = x[7 + 2 * n + nw + k];
    if (!dynamics) {
        put_nan(y + i, 8);
        return FC_OK;
    }
    /* angular momentum about the CM and energies (dynamics/invariants.py), from the sums:
       sum m rho x V = Uv + tr(P) w - P w, sum m V = Sv + w x S, V = v + w x rho */
    const fc_sums *sm = &ro.sm;
    const double *Ic = dv + h->off_Ic;
    const double trP = sm->P[0] + sm->P[4] + sm->P[8];
    double Pw[3], wS[3], sV[3], rcV[3], Icw[3], H[3];
    for (int a = 0; a < 3; a++) {
        Pw[a] = sm->P[3 * a] * w[0] + sm->P[3 * a + 1] * w[1] + sm->P[3 * a + 2] * w[2];
        Icw[a] = Ic[3 * a] * w[0] + Ic[3 * a + 1] * w[1] + Ic[3 * a + 2] * w[2];
    }
    cross(w, sm->S, wS);
    for (int a = 0; a < 3; a++) sV[a] = sm->Sv[a] + wS[a];
    cross(ro.rc, sV, rcV);
    for (int a = 0; a < 3; a++) H[a] = sm->Uv[a] + trP * w[a] - Pw[a] - rcV[a] + Icw[a];
    const double ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    const double wPw = w[0] * Pw[0] + w[1] * Pw[1] + w[2] * Pw[2];
    const double mVV = sm->vv + 2.0 * (w[0] * sm->Uv[0] + w[1] * sm->Uv[1] + w[2] * sm->Uv[2]) + trP * ww - wPw;
    double T = 0.5 * mVV - 0.5 * (sV[0] * sV[0] + sV[1] * sV[1] + sV[2] * sV[2]) / m->M +
               0.5 * (w[0] * Icw[0] + w[1] * Icw[1] + w[2] * Icw[2]);
    if (nw) {
        const double *ax = dv + h->off_wheel_axes, *wJ = dv + h->off_wheel_J;
        double tw = 0.0;
        for (int k = 0; k < nw; k++) {
            const double aw = ax[3 * k] * w[0] + ax[3 * k + 1] * w[1] + ax[3 * k + 2] * w[2];
            for (int a = 0; a < 3; a++) H[a] += wJ[k] * Om[k] * ax[3 * k + a];
            tw += wJ[k] * ((aw + Om[k]) * (aw + Om[k]) - aw * aw);
        }
        T += 0.5 * tw;
    }
    /* U_el = 1/2 p^T K p, K with the deploying members' K_hat / l^3 */
    double Uel = 0.0;
    {
        const double *K = dv + h->off_K;
        for (int a = 0; a < n; a++) {
            double r = 0.0;
            for (int c = 0; c < n; c++) r += K[(int64_t)a * n + c] * p[c];
            Uel += p[a] * r;
        }
        for (int d = 0; d < nd; d++) {
            const fc_dep *dp = m->deps + d;
            const int32_t *loc = m->iv + dp->off_loc_i;
            const double *Kh = dv + dp->off_Khat, l = ro.lens[d];
            const double il3 = 1.0 / (l * l * l);
            double ud = 0.0;
            for (int a = 0; a < dp->k; a++) {
                double r = 0.0;
                for (int c = 0; c < dp->k; c++) r += Kh[a * dp->k + c] * p[loc[c]];
                ud += p[loc[a]] * r;
            }
            Uel += ud * il3;
        }
        Uel *= 0.5;
    }
    double Ugg = 0.0;
    if (m->gravity && n2 != 0.0) {
        const double *J = ro.J, *o = ro.oB;
        double oJo = 0.0;
        for (int a = 0; a < 3; a++) oJo += o[a] * (J[3 * a] * o[0] + J[3 * a + 1] * o[1] + J[3 * a + 2] * o[2]);
        Ugg = 0.5 * n2 * (3.0 * oJo - (J[0] + J[4] + J[8]));
    }
    for (int a = 0; a < 3; a++) y[i++] = H[a];
    y[i++] = sqrt(H[0] * H[0] + H[1] * H[1] + H[2] * H[2]);
    y[i++] = T;
    y[i++] = Uel;
    y[i++] = Ugg;
    y[i++] = T + Uel + Ugg;
    return status;
}

int fc_outputs_call(const fc_call *c, int dynamics, double *y) {
    return fc_outputs(c->m, c->t, c->x, c->u, c->theta_dot, c->n2, dynamics, y, c->w);
}

/* count output samples of the same call (benchmarks: the cost a sample has in the C loop) */
int fc_outputs_repeat(const fc_call *c, double *y, int64_t count) {
    int rc = FC_OK;
    for (int64_t i = 0; i < count; i++) rc = fc_outputs_call(c, 1, y);
    return rc;
}

/* ------------------------------------------------------------------ momenta and velocity jumps */
/* pi = [H (about the CM, without wheels) | pi_p] and the mass matrix with J (dynamics/invariants.py
 * generalized_momentum), from one evaluation with the output sums:
 *   H = Uv + tr(P) w - P w - r_c x sV + I_c w,   sV = sum m V = Sv + w x S,
 *   pi_p[c] = sum m Psi_c . V - S_p[:, c] . sV / M = Pv[c] + w . X[:, c] - S_p[:, c] . sV / M. */
static int momentum_core(const fc_model *m, double t, const double *x, const double *lengths, double *pi,
                         double *Mout, const fc_scratch *s) {
    const int n = m->n, nw = m->n_wheels, nf = 3 + n;
    const double *w = x + 4;
    fc_rhs_out ro;
    zero(s->zin, 3 + n + nw);
    const fc_inputs u = {s->zin, s->zin + 3, s->zin + 3 + n, lengths, 0};     /* no loads: momenta only */
    const int status = rhs_core(m, t, x, &u, 0.0, 0.0, s->xo, s, 1, &ro);
    const fc_sums *sm = &ro.sm;
    const double *Ic = m->dv + m->h->off_Ic;
    const double trP = sm->P[0] + sm->P[4] + sm->P[8];
    double wS[3], sV[3], rcV[3];
    cross(w, sm->S, wS);
    for (int a = 0; a < 3; a++) sV[a] = sm->Sv[a] + wS[a];
    cross(ro.rc, sV, rcV);
    for (int a = 0; a < 3; a++) {
        const double Pw = sm->P[3 * a] * w[0] + sm->P[3 * a + 1] * w[1] + sm->P[3 * a + 2] * w[2];
        const double Icw = Ic[3 * a] * w[0] + Ic[3 * a + 1] * w[1] + Ic[3 * a + 2] * w[2];
        pi[a] = sm->Uv[a] + trP * w[a] - Pw - rcV[a] + Icw;
    }
    for (int c = 0; c < n; c++) {
        const double sp0 = s->Sp[c], sp1 = s->Sp[n + c], sp2 = s->Sp[2 * n + c];
        pi[3 + c] = s->Pv[c] + w[0] * s->X[c] + w[1] * s->X[n + c] + w[2] * s->X[2 * n + c] -
                    (sp0 * sV[0] + sp1 * sV[1] + sp2 * sV[2]) / m->M;
    }
    if (Mout) {
        memcpy(Mout, s->Mf, sizeof(double) * (size_t)(nf * nf));
        for (int a = 0; a < 3; a++)         /* J, not the torque-mode wheels' J - J_w a a^T */
            for (int b = 0; b < 3; b++) Mout[a * nf + b] = ro.J[3 * a + b];
    }
    return status == FC_ERR_SINGULAR ? FC_OK : status;    /* the solve is not needed here */
}

int fc_momentum(const fc_model *m, double t, const double *x, const double *lengths, double *pi, double *M,
                fc_work *work) {
    fc_scratch s;
    if (!work || !work->buf || work->size < fc_work_doubles(m)) return FC_ERR_WORK;
    carve(m, work->buf, &s);
    return momentum_core(m, t, x, lengths, pi, M, &s);
}

int fc_velocity_jump(const fc_model *m, double t, const double *x, const double *before, const double *after,
                     double *y, fc_work *work) {
    const int n = m->n, nf = 3 + n, size = 7 + 2 * n + m->n_wheels + m->n_aux;     /* aux states: unchanged */
    fc_scratch s;
    int rc;
    if (!work || !work->buf || work->size < fc_work_doubles(m)) return FC_ERR_WORK;
    carve(m, work->buf, &s);
    double *pb = s.jpi, *pa = s.jpi + nf;
    if ((rc = momentum_core(m, t, x, before, pb, s.jM, &s)) != FC_OK) return rc;
    if ((rc = momentum_core(m, t, x, after, pa, 0, &s)) != FC_OK) return rc;
    for (int i = 0; i < nf; i++) pb[i] -= pa[i];          /* M (u+ - u-) = pi(l_dot-) - pi(l_dot+) */
    memcpy(s.Ml, s.jM, sizeof(double) * (size_t)(nf * nf));
    if (cholesky(s.Ml, nf)) {
        cholesky_solve(s.Ml, nf, pb);
    } else {
        memcpy(s.Ml, s.jM, sizeof(double) * (size_t)(nf * nf));
        if (!lu_solve(s.Ml, nf, pb)) return FC_ERR_SINGULAR;
    }
    if (y != x) memcpy(y, x, sizeof(double) * (size_t)size);
    for (int a = 0; a < 3; a++) y[4 + a] += pb[a];
    for (int c = 0; c < n; c++) y[7 + n + c] += pb[3 + c];
    return FC_OK;
}

/* ------------------------------------------------------------------ deployment breakpoints */
int fc_breakpoints(const fc_model *m, double *times, int32_t *jumps, int cap) {
    int count = 0;
    for (int d = 0; d < m->n_dep; d++) {
        const fc_dep *dp = m->deps + d;
        const double *par = m->dv + dp->off_par;
        if (!dp->has_profile) continue;
        const double t0 = par[FC_DEP_START], T = par[FC_DEP_DURATION];
        double b[4];
        int nb;
        if (!dp->has_accel) {
            b[0] = t0; b[1] = t0 + T; nb = 2;
        } else {
            const double a = par[FC_DEP_ACCEL];
            const double ta = cruise_velocity(par[FC_DEP_TO] - par[FC_DEP_FROM], T, 1, a) / a;
            b[0] = t0; b[1] = t0 + ta; b[2] = t0 + T - ta; b[3] = t0 + T; nb = 4;
        }
        for (int i = 0; i < nb; i++) {
            int j = 0;
            while (j < count && times[j] != b[i]) j++;
            if (j == count) {
                if (count == cap) return -1;
                times[count] = b[i];
                jumps[count] = 0;
                count++;
            }
            if (!dp->has_accel) jumps[j] = 1;      /* constant velocity: l_dot jumps at start and end */
        }
    }
    /* ascending (insertion sort: a handful of entries) */
    for (int i = 1; i < count; i++) {
        const double tv = times[i];
        const int32_t jv = jumps[i];
        int j = i - 1;
        while (j >= 0 && times[j] > tv) {
            times[j + 1] = times[j];
            jumps[j + 1] = jumps[j];
            j--;
        }
        times[j + 1] = tv;
        jumps[j + 1] = jv;
    }
    return count;
}
