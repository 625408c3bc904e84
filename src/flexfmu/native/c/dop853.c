/*
 * dop853.c - Dormand-Prince 8(5,3) with dense output; see dop853.h for the reference,
 * the tableau source and the interface. C99, libc + libm only.
 *
 * The step, the error norm, the controller and the initial step are a transcription of
 * scipy.integrate._ivp (rk.py RungeKutta._step_impl / DOP853, common.py
 * select_initial_step), operation for operation where the round-off matters (e.g.
 * scipy's norm squares a square root, its stage times are t + c h with h = t_new - t).
 */
#include "dop853.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The round-off must be that of plain IEEE double operations, one by one: contracting
 * a*b + c into an FMA or reassociating sums changes the steps relative to scipy. GCC
 * contracts only in GNU modes (build with -std=c99 or -ffp-contract=off); clang obeys: */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif
#ifdef __FAST_MATH__
#error "dop853.c must not be compiled with -ffast-math (NaN checks, agreement with scipy)"
#endif

/* Controller constants of scipy's RungeKutta. */
#define SAFETY 0.9
#define MIN_FACTOR 0.2
#define MAX_FACTOR 10.0
#define ERROR_EXPONENT (-1.0 / 8.0) /* -1 / (error_estimator_order + 1), order 7 */
#define N_INTERP 7                  /* rows of the interpolant (INTERPOLATOR_POWER) */

/* ---- Tableau (scipy dop853_coefficients.py, digit for digit). Row s of A gives the
 * argument of stage s; row 12 is B; rows 13-15 are the extra dense-output stages. */
static const double C1 = 0.526001519587677318785587544488e-01;
static const double C2 = 0.789002279381515978178381316732e-01;
static const double C3 = 0.118350341907227396726757197510;
static const double C4 = 0.281649658092772603273242802490;
static const double C5 = 0.333333333333333333333333333333;
static const double C6 = 0.25;
static const double C7 = 0.307692307692307692307692307692;
static const double C8 = 0.651282051282051282051282051282;
static const double C9 = 0.6;
static const double C10 = 0.857142857142857142857142857142;
static const double C11 = 1.0;
/* C12 = 1: scipy evaluates the last stage at t + h, not at t + C12 h */
static const double C13 = 0.1;
static const double C14 = 0.2;
static const double C15 = 0.777777777777777777777777777778;
static const double A1_0 = 5.26001519587677318785587544488e-2;
static const double A2_0 = 1.97250569845378994544595329183e-2;
static const double A2_1 = 5.91751709536136983633785987549e-2;
static const double A3_0 = 2.95875854768068491816892993775e-2;
static const double A3_2 = 8.87627564304205475450678981324e-2;
static const double A4_0 = 2.41365134159266685502369798665e-1;
static const double A4_2 = -8.84549479328286085344864962717e-1;
static const double A4_3 = 9.24834003261792003115737966543e-1;
static const double A5_0 = 3.7037037037037037037037037037e-2;
static const double A5_3 = 1.70828608729473871279604482173e-1;
static const double A5_4 = 1.25467687566822425016691814123e-1;
static const double A6_0 = 3.7109375e-2;
static const double A6_3 = 1.70252211019544039314978060272e-1;
static const double A6_4 = 6.02165389804559606850219397283e-2;
static const double A6_5 = -1.7578125e-2;
static const double A7_0 = 3.70920001185047927108779319836e-2;
static const double A7_3 = 1.70383925712239993810214054705e-1;
static const double A7_4 = 1.07262030446373284651809199168e-1;
static const double A7_5 = -1.53194377486244017527936158236e-2;
static const double A7_6 = 8.27378916381402288758473766002e-3;
static const double A8_0 = 6.24110958716075717114429577812e-1;
static const double A8_3 = -3.36089262944694129406857109825;
static const double A8_4 = -8.68219346841726006818189891453e-1;
static const double A8_5 = 2.75920996994467083049415600797e1;
static const double A8_6 = 2.01540675504778934086186788979e1;
static const double A8_7 = -4.34898841810699588477366255144e1;
static const double A9_0 = 4.77662536438264365890433908527e-1;
static const double A9_3 = -2.48811461997166764192642586468;
static const double A9_4 = -5.90290826836842996371446475743e-1;
static const double A9_5 = 2.12300514481811942347288949897e1;
static const double A9_6 = 1.52792336328824235832596922938e1;
static const double A9_7 = -3.32882109689848629194453265587e1;
static const double A9_8 = -2.03312017085086261358222928593e-2;
static const double A10_0 = -9.3714243008598732571704021658e-1;
static const double A10_3 = 5.18637242884406370830023853209;
static const double A10_4 = 1.09143734899672957818500254654;
static const double A10_5 = -8.14978701074692612513997267357;
static const double A10_6 = -1.85200656599969598641566180701e1;
static const double A10_7 = 2.27394870993505042818970056734e1;
static const double A10_8 = 2.49360555267965238987089396762;
static const double A10_9 = -3.0467644718982195003823669022;
static const double A11_0 = 2.27331014751653820792359768449;
static const double A11_3 = -1.05344954667372501984066689879e1;
static const double A11_4 = -2.00087205822486249909675718444;
static const double A11_5 = -1.79589318631187989172765950534e1;
static const double A11_6 = 2.79488845294199600508499808837e1;
static const double A11_7 = -2.85899827713502369474065508674;
static const double A11_8 = -8.87285693353062954433549289258;
static const double A11_9 = 1.23605671757943030647266201528e1;
static const double A11_10 = 6.43392746015763530355970484046e-1;
static const double A12_0 = 5.42937341165687622380535766363e-2;
static const double A12_5 = 4.45031289275240888144113950566;
static const double A12_6 = 1.89151789931450038304281599044;
static const double A12_7 = -5.8012039600105847814672114227;
static const double A12_8 = 3.1116436695781989440891606237e-1;
static const double A12_9 = -1.52160949662516078556178806805e-1;
static const double A12_10 = 2.01365400804030348374776537501e-1;
static const double A12_11 = 4.47106157277725905176885569043e-2;
static const double A13_0 = 5.61675022830479523392909219681e-2;
static const double A13_6 = 2.53500210216624811088794765333e-1;
static const double A13_7 = -2.46239037470802489917441475441e-1;
static const double A13_8 = -1.24191423263816360469010140626e-1;
static const double A13_9 = 1.5329179827876569731206322685e-1;
static const double A13_10 = 8.20105229563468988491666602057e-3;
static const double A13_11 = 7.56789766054569976138603589584e-3;
static const double A13_12 = -8.298e-3;
static const double A14_0 = 3.18346481635021405060768473261e-2;
static const double A14_5 = 2.83009096723667755288322961402e-2;
static const double A14_6 = 5.35419883074385676223797384372e-2;
static const double A14_7 = -5.49237485713909884646569340306e-2;
static const double A14_10 = -1.08347328697249322858509316994e-4;
static const double A14_11 = 3.82571090835658412954920192323e-4;
static const double A14_12 = -3.40465008687404560802977114492e-4;
static const double A14_13 = 1.41312443674632500278074618366e-1;
static const double A15_0 = -4.28896301583791923408573538692e-1;
static const double A15_5 = -4.69762141536116384314449447206;
static const double A15_6 = 7.68342119606259904184240953878;
static const double A15_7 = 4.06898981839711007970213554331;
static const double A15_8 = 3.56727187455281109270669543021e-1;
static const double A15_12 = -1.39902416515901462129418009734e-3;
static const double A15_13 = 2.9475147891527723389556272149;
static const double A15_14 = -9.15095847217987001081870187138;
static const double BHH0 = 0.244094488188976377952755905512;
static const double BHH8 = 0.733846688281611857341361741547;
static const double BHH11 = 0.220588235294117647058823529412e-1;
static const double E5_0 = 0.1312004499419488073250102996e-1;
static const double E5_5 = -0.1225156446376204440720569753e+1;
static const double E5_6 = -0.4957589496572501915214079952;
static const double E5_7 = 0.1664377182454986536961530415e+1;
static const double E5_8 = -0.3503288487499736816886487290;
static const double E5_9 = 0.3341791187130174790297318841;
static const double E5_10 = 0.8192320648511571246570742613e-1;
static const double E5_11 = -0.2235530786388629525884427845e-1;
static const double D0_0 = -0.84289382761090128651353491142e+1;
static const double D0_5 = 0.56671495351937776962531783590;
static const double D0_6 = -0.30689499459498916912797304727e+1;
static const double D0_7 = 0.23846676565120698287728149680e+1;
static const double D0_8 = 0.21170345824450282767155149946e+1;
static const double D0_9 = -0.87139158377797299206789907490;
static const double D0_10 = 0.22404374302607882758541771650e+1;
static const double D0_11 = 0.63157877876946881815570249290;
static const double D0_12 = -0.88990336451333310820698117400e-1;
static const double D0_13 = 0.18148505520854727256656404962e+2;
static const double D0_14 = -0.91946323924783554000451984436e+1;
static const double D0_15 = -0.44360363875948939664310572000e+1;
static const double D1_0 = 0.10427508642579134603413151009e+2;
static const double D1_5 = 0.24228349177525818288430175319e+3;
static const double D1_6 = 0.16520045171727028198505394887e+3;
static const double D1_7 = -0.37454675472269020279518312152e+3;
static const double D1_8 = -0.22113666853125306036270938578e+2;
static const double D1_9 = 0.77334326684722638389603898808e+1;
static const double D1_10 = -0.30674084731089398182061213626e+2;
static const double D1_11 = -0.93321305264302278729567221706e+1;
static const double D1_12 = 0.15697238121770843886131091075e+2;
static const double D1_13 = -0.31139403219565177677282850411e+2;
static const double D1_14 = -0.93529243588444783865713862664e+1;
static const double D1_15 = 0.35816841486394083752465898540e+2;
static const double D2_0 = 0.19985053242002433820987653617e+2;
static const double D2_5 = -0.38703730874935176555105901742e+3;
static const double D2_6 = -0.18917813819516756882830838328e+3;
static const double D2_7 = 0.52780815920542364900561016686e+3;
static const double D2_8 = -0.11573902539959630126141871134e+2;
static const double D2_9 = 0.68812326946963000169666922661e+1;
static const double D2_10 = -0.10006050966910838403183860980e+1;
static const double D2_11 = 0.77771377980534432092869265740;
static const double D2_12 = -0.27782057523535084065932004339e+1;
static const double D2_13 = -0.60196695231264120758267380846e+2;
static const double D2_14 = 0.84320405506677161018159903784e+2;
static const double D2_15 = 0.11992291136182789328035130030e+2;
static const double D3_0 = -0.25693933462703749003312586129e+2;
static const double D3_5 = -0.15418974869023643374053993627e+3;
static const double D3_6 = -0.23152937917604549567536039109e+3;
static const double D3_7 = 0.35763911791061412378285349910e+3;
static const double D3_8 = 0.93405324183624310003907691704e+2;
static const double D3_9 = -0.37458323136451633156875139351e+2;
static const double D3_10 = 0.10409964950896230045147246184e+3;
static const double D3_11 = 0.29840293426660503123344363579e+2;
static const double D3_12 = -0.43533456590011143754432175058e+2;
static const double D3_13 = 0.96324553959188282948394950600e+2;
static const double D3_14 = -0.39177261675615439165231486172e+2;
static const double D3_15 = -0.14972683625798562581422125276e+3;

/* E3 = B - BHH: the same double subtraction as scipy's E3[j] -= BHH_j. */
#define E3_0 (A12_0 - BHH0)
#define E3_5 A12_5
#define E3_6 A12_6
#define E3_7 A12_7
#define E3_8 (A12_8 - BHH8)
#define E3_9 A12_9
#define E3_10 A12_10
#define E3_11 (A12_11 - BHH11)

/* ------------------------------------------------------------------ messages */

static void set_msg(fc_dop853 *s, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(s->message, sizeof s->message, fmt, ap);
    va_end(ap);
}

static int finish(fc_dop853 *s, int status)
{
    s->status = status;
    if (status == FC_DOP853_OK) s->message[0] = '\0';
    return status;
}

const char *fc_dop853_status_string(int status)
{
    switch (status) {
    case FC_DOP853_OK: return "The solver successfully reached the end of the integration interval.";
    case FC_DOP853_EVENT: return "A termination event occurred.";
    case FC_DOP853_STOPPED: return "A sample or step callback stopped the integration.";
    case FC_DOP853_ERR_RHS: return "The right-hand side returned an error.";
    case FC_DOP853_ERR_EVENT_FN: return "The event function returned an error.";
    case FC_DOP853_ERR_STEP_TOO_SMALL: return "Required step size is less than spacing between numbers.";
    case FC_DOP853_ERR_MAX_STEPS: return "The maximum number of steps was reached before the end time.";
    case FC_DOP853_ERR_BAD_INPUT: return "Invalid input.";
    case FC_DOP853_ERR_NO_MEMORY: return "Out of memory.";
    default: return "Unknown status.";
    }
}

const char *fc_dop853_message(const fc_dop853 *s)
{
    return s->message[0] ? s->message : fc_dop853_status_string(s->status);
}

/* ------------------------------------------------------------------ setup */

size_t fc_dop853_sizeof(void) { return sizeof(fc_dop853); }

size_t fc_dop853_snapshot_size(size_t n) { return 5 + 2 * n; }

static int bad(fc_dop853 *s, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(s->message, sizeof s->message, fmt, ap);
    va_end(ap);
    s->status = FC_DOP853_ERR_BAD_INPUT;
    return FC_DOP853_ERR_BAD_INPUT;
}

static int check_state(fc_dop853 *s, const char *where, double t, const double *x)
{
    size_t i;
    if (!isfinite(t)) return bad(s, "%s: t = %g is not finite", where, t);
    if (x == NULL) return bad(s, "%s: x is NULL", where);
    for (i = 0; i < s->n; ++i)
        if (!isfinite(x[i])) return bad(s, "%s: x[%lu] = %g is not finite", where, (unsigned long)i, x[i]);
    return FC_DOP853_OK;
}

int fc_dop853_init(fc_dop853 *s, size_t n, fc_dop853_rhs_fn rhs, void *rhs_ctx,
                   double rtol, const double *atol, size_t n_atol,
                   double t0, const double *x0)
{
    size_t i, j;
    double *p;
    int rc;
    if (s == NULL) return FC_DOP853_ERR_BAD_INPUT;
    memset(s, 0, sizeof *s);
    s->n = n;
    s->h_max = HUGE_VAL;
    if (n == 0) return bad(s, "fc_dop853_init: n = 0 states");
    if (rhs == NULL) return bad(s, "fc_dop853_init: rhs is NULL");
    /* scipy clamps rtol < 100 eps with a warning; here it is an error, never silent */
    if (!(isfinite(rtol) && rtol >= 100 * DBL_EPSILON))
        return bad(s, "fc_dop853_init: rtol = %g must be finite and >= 100 eps = %g", rtol, 100 * DBL_EPSILON);
    if (atol == NULL || (n_atol != 1 && n_atol != n))
        return bad(s, "fc_dop853_init: atol must have 1 or n = %lu entries, got %lu",
                   (unsigned long)n, (unsigned long)n_atol);
    for (i = 0; i < n_atol; ++i)
        if (!(isfinite(atol[i]) && atol[i] >= 0))
            return bad(s, "fc_dop853_init: atol[%lu] = %g must be finite and >= 0", (unsigned long)i, atol[i]);
    if ((rc = check_state(s, "fc_dop853_init", t0, x0)) != FC_DOP853_OK) return rc;

    /* one block: atol, x, x_old, x_new, xs, 16 stage rows, 7 interpolant rows */
    s->block = (double *)malloc(sizeof(double) * n * (5 + FC_DOP853_N_STAGES_EXTENDED + N_INTERP));
    if (s->block == NULL) {
        s->status = FC_DOP853_ERR_NO_MEMORY;
        set_msg(s, "fc_dop853_init: cannot allocate the work arrays for n = %lu", (unsigned long)n);
        return FC_DOP853_ERR_NO_MEMORY;
    }
    p = s->block;
    s->atol = p; p += n;
    s->x = p; p += n;
    s->x_old = p; p += n;
    s->x_new = p; p += n;
    s->xs = p; p += n;
    for (j = 0; j < FC_DOP853_N_STAGES_EXTENDED; ++j) { s->k[j] = p; p += n; }
    s->F = p;
    for (i = 0; i < n; ++i) s->atol[i] = atol[n_atol == 1 ? 0 : i];
    memcpy(s->x, x0, n * sizeof(double));
    s->rhs = rhs;
    s->rhs_ctx = rhs_ctx;
    s->rtol = rtol;
    s->t = t0;
    s->fcur = s->k[0];
    return finish(s, FC_DOP853_OK);
}

void fc_dop853_free(fc_dop853 *s)
{
    if (s == NULL) return;
    free(s->block);
    s->block = NULL;
    s->atol = s->x = s->x_old = s->x_new = s->xs = s->F = s->fcur = NULL;
    memset(s->k, 0, sizeof s->k);
}

int fc_dop853_reset(fc_dop853 *s, double t, const double *x, int keep_h)
{
    int rc = check_state(s, "fc_dop853_reset", t, x);
    if (rc != FC_DOP853_OK) return rc;
    s->t = t;
    memcpy(s->x, x, s->n * sizeof(double));
    s->have_f = s->have_g = s->have_step = s->have_dense = 0;
    if (!keep_h) s->h = 0.0;
    s->h_unclipped = 0.0;
    return finish(s, FC_DOP853_OK);
}

int fc_dop853_set_step(fc_dop853 *s, double h)
{
    if (!(isfinite(h) && h >= 0)) return bad(s, "fc_dop853_set_step: h = %g must be finite and >= 0", h);
    s->h = h;
    s->h_unclipped = 0.0;
    return FC_DOP853_OK;
}

int fc_dop853_set_limits(fc_dop853 *s, double h_max, double h_min, long max_steps)
{
    if (!(h_max > 0)) return bad(s, "fc_dop853_set_limits: h_max = %g must be > 0", h_max);
    if (!(isfinite(h_min) && h_min >= 0 && h_min <= h_max))
        return bad(s, "fc_dop853_set_limits: h_min = %g must be finite, >= 0 and <= h_max = %g", h_min, h_max);
    if (max_steps < 0) return bad(s, "fc_dop853_set_limits: max_steps = %ld must be >= 0", max_steps);
    s->h_max = h_max;
    s->h_min = h_min;
    s->max_steps = max_steps;
    return FC_DOP853_OK;
}

int fc_dop853_set_fixed_step(fc_dop853 *s, double fixed_h)
{
    if (!(isfinite(fixed_h) && fixed_h >= 0))
        return bad(s, "fc_dop853_set_fixed_step: fixed_h = %g must be finite and >= 0", fixed_h);
    s->fixed_h = fixed_h;
    return FC_DOP853_OK;
}

void fc_dop853_set_keep_unclipped_h(fc_dop853 *s, int on) { s->keep_unclipped_h = on != 0; }

int fc_dop853_set_event(fc_dop853 *s, fc_dop853_event_fn g, void *ctx, int direction)
{
    if (direction < -1 || direction > 1)
        return bad(s, "fc_dop853_set_event: direction = %d must be -1, 0 or +1", direction);
    s->event = g;
    s->event_ctx = ctx;
    s->event_direction = direction;
    s->have_g = 0;
    return FC_DOP853_OK;
}

void fc_dop853_set_on_step(fc_dop853 *s, fc_dop853_step_fn fn, void *ctx)
{
    s->on_step = fn;
    s->step_ctx = ctx;
}

double fc_dop853_get_t(const fc_dop853 *s) { return s->t; }
double fc_dop853_get_h(const fc_dop853 *s) { return s->h; }
double fc_dop853_get_event_t(const fc_dop853 *s) { return s->event_t; }
void fc_dop853_get_x(const fc_dop853 *s, double *out) { memcpy(out, s->x, s->n * sizeof(double)); }
void fc_dop853_get_counters(const fc_dop853 *s, long out[3])
{
    out[0] = s->nfev;
    out[1] = s->steps;
    out[2] = s->rejected;
}

/* ------------------------------------------------------------------ kernels */

/* f(t, x) must be in row k[0] when a step starts; after an accepted step it is in k[12]
 * (first-same-as-last), which the dense output of that step still needs, so the rows are
 * swapped only when the next step starts. That drops the dense output of the last step. */
static void own_stages(fc_dop853 *s)
{
    size_t j;
    if (s->fcur != s->k[0]) {
        for (j = 1; j < FC_DOP853_N_STAGES_EXTENDED; ++j)
            if (s->k[j] == s->fcur) {
                s->k[j] = s->k[0];
                s->k[0] = s->fcur;
                break;
            }
    }
    s->have_step = s->have_dense = 0;
}

static int call_rhs(fc_dop853 *s, double t, const double *x, double *xdot)
{
    int rc;
    s->nfev++;
    rc = s->rhs(s->rhs_ctx, t, x, xdot);
    if (rc != 0) {
        s->user_code = rc;
        set_msg(s, "the right-hand side returned %d at t = %.17g", rc, t);
        return FC_DOP853_ERR_RHS;
    }
    return FC_DOP853_OK;
}

#define RHS(tt, xx, out) do { int rc_ = call_rhs(s, (tt), (xx), (out)); if (rc_) return rc_; } while (0)

/* One Runge-Kutta step of size h from (t, x) with f(t, x) in k[0]: xn = solution at t+h,
 * k[12] = f(t + h, xn) (scipy evaluates at t + h, not at t_new). */
static int rk_step(fc_dop853 *s, double t, double h, const double *restrict x, double *restrict xn)
{
    const size_t n = s->n;
    double *restrict xs = s->xs;
    double *restrict k0 = s->k[0], *restrict k1 = s->k[1], *restrict k2 = s->k[2],
           *restrict k3 = s->k[3], *restrict k4 = s->k[4], *restrict k5 = s->k[5],
           *restrict k6 = s->k[6], *restrict k7 = s->k[7], *restrict k8 = s->k[8],
           *restrict k9 = s->k[9], *restrict k10 = s->k[10], *restrict k11 = s->k[11];
    size_t i;

    for (i = 0; i < n; ++i) xs[i] = x[i] + (A1_0 * k0[i]) * h;
    RHS(t + C1 * h, xs, k1);
    for (i = 0; i < n; ++i) xs[i] = x[i] + (A2_0 * k0[i] + A2_1 * k1[i]) * h;
    RHS(t + C2 * h, xs, k2);
    for (i = 0; i < n; ++i) xs[i] = x[i] + (A3_0 * k0[i] + A3_2 * k2[i]) * h;
    RHS(t + C3 * h, xs, k3);
    for (i = 0; i < n; ++i) xs[i] = x[i] + (A4_0 * k0[i] + A4_2 * k2[i] + A4_3 * k3[i]) * h;
    RHS(t + C4 * h, xs, k4);
    for (i = 0; i < n; ++i) xs[i] = x[i] + (A5_0 * k0[i] + A5_3 * k3[i] + A5_4 * k4[i]) * h;
    RHS(t + C5 * h, xs, k5);
    for (i = 0; i < n; ++i)
        xs[i] = x[i] + (A6_0 * k0[i] + A6_3 * k3[i] + A6_4 * k4[i] + A6_5 * k5[i]) * h;
    RHS(t + C6 * h, xs, k6);
    for (i = 0; i < n; ++i)
        xs[i] = x[i] + (A7_0 * k0[i] + A7_3 * k3[i] + A7_4 * k4[i] + A7_5 * k5[i] + A7_6 * k6[i]) * h;
    RHS(t + C7 * h, xs, k7);
    for (i = 0; i < n; ++i)
        xs[i] = x[i] + (A8_0 * k0[i] + A8_3 * k3[i] + A8_4 * k4[i] + A8_5 * k5[i] + A8_6 * k6[i]
                        + A8_7 * k7[i]) * h;
    RHS(t + C8 * h, xs, k8);
    for (i = 0; i < n; ++i)
        xs[i] = x[i] + (A9_0 * k0[i] + A9_3 * k3[i] + A9_4 * k4[i] + A9_5 * k5[i] + A9_6 * k6[i]
                        + A9_7 * k7[i] + A9_8 * k8[i]) * h;
    RHS(t + C9 * h, xs, k9);
    for (i = 0; i < n; ++i)
        xs[i] = x[i] + (A10_0 * k0[i] + A10_3 * k3[i] + A10_4 * k4[i] + A10_5 * k5[i] + A10_6 * k6[i]
                        + A10_7 * k7[i] + A10_8 * k8[i] + A10_9 * k9[i]) * h;
    RHS(t + C10 * h, xs, k10);
    for (i = 0; i < n; ++i)
        xs[i] = x[i] + (A11_0 * k0[i] + A11_3 * k3[i] + A11_4 * k4[i] + A11_5 * k5[i] + A11_6 * k6[i]
                        + A11_7 * k7[i] + A11_8 * k8[i] + A11_9 * k9[i] + A11_10 * k10[i]) * h;
    RHS(t + C11 * h, xs, k11);
    for (i = 0; i < n; ++i)
        xn[i] = x[i] + h * (A12_0 * k0[i] + A12_5 * k5[i] + A12_6 * k6[i] + A12_7 * k7[i]
                            + A12_8 * k8[i] + A12_9 * k9[i] + A12_10 * k10[i] + A12_11 * k11[i]);
    RHS(t + h, xn, s->k[12]);
    return FC_DOP853_OK;
}

/* Larger of two magnitudes, NaN-propagating like numpy.maximum. */
static double nan_max(double a, double b)
{
    if (a != a) return a;
    if (b != b) return b;
    return a >= b ? a : b;
}

/* scipy DOP853._estimate_error_norm: |h| e5^2 / sqrt((e5^2 + 0.01 e3^2) n), where e5 and
 * e3 are the 2-norms of the scaled 5th- and 3rd-order estimates. */
static double error_norm(const fc_dop853 *s, double h, const double *restrict x, const double *restrict xn)
{
    const size_t n = s->n;
    const double rtol = s->rtol;
    const double *restrict atol = s->atol;
    const double *restrict k0 = s->k[0], *restrict k5 = s->k[5], *restrict k6 = s->k[6],
                 *restrict k7 = s->k[7], *restrict k8 = s->k[8], *restrict k9 = s->k[9],
                 *restrict k10 = s->k[10], *restrict k11 = s->k[11];
    double ss5 = 0.0, ss3 = 0.0, n5, n3, e5sq, e3sq;
    size_t i;
    for (i = 0; i < n; ++i) {
        const double scale = atol[i] + nan_max(fabs(x[i]), fabs(xn[i])) * rtol;
        const double e5 = (E5_0 * k0[i] + E5_5 * k5[i] + E5_6 * k6[i] + E5_7 * k7[i] + E5_8 * k8[i]
                           + E5_9 * k9[i] + E5_10 * k10[i] + E5_11 * k11[i]) / scale;
        const double e3 = (E3_0 * k0[i] + E3_5 * k5[i] + E3_6 * k6[i] + E3_7 * k7[i] + E3_8 * k8[i]
                           + E3_9 * k9[i] + E3_10 * k10[i] + E3_11 * k11[i]) / scale;
        ss5 += e5 * e5;
        ss3 += e3 * e3;
    }
    /* scipy squares np.linalg.norm (a square root) with numpy's scalar power, i.e. pow():
     * keep both roundings */
    n5 = sqrt(ss5);
    n3 = sqrt(ss3);
    e5sq = pow(n5, 2.0);
    e3sq = pow(n3, 2.0);
    if (e5sq == 0.0 && e3sq == 0.0) return 0.0;
    return fabs(h) * e5sq / sqrt((e5sq + 0.01 * e3sq) * (double)n);
}

/* RMS norm of v / scale (scipy common.norm): sqrt(sum) / n ** 0.5. */
static double rms_scaled(size_t n, const double *v, const double *w, const double *scale)
{
    double ss = 0.0;
    size_t i;
    for (i = 0; i < n; ++i) {
        const double q = (w ? v[i] - w[i] : v[i]) / scale[i];
        ss += q * q;
    }
    return sqrt(ss) / pow((double)n, 0.5);
}

/* scipy common.select_initial_step for error_estimator_order 7 (Hairer II.4). Uses
 * k[1] for f1, k[2] for the scale and xs for y1; f(t, x) is in k[0]. */
static int select_initial_step(fc_dop853 *s, double t_end, double dir, double *h_out)
{
    const size_t n = s->n;
    const double interval = fabs(t_end - s->t);
    double *scale = s->k[2], *y1 = s->xs, *f1 = s->k[1];
    const double *f0 = s->k[0], *y0 = s->x;
    double d0, d1, d2, h0, h1, hmin;
    size_t i;
    if (interval == 0.0) { *h_out = 0.0; return FC_DOP853_OK; }
    for (i = 0; i < n; ++i) scale[i] = s->atol[i] + fabs(y0[i]) * s->rtol;
    d0 = rms_scaled(n, y0, NULL, scale);
    d1 = rms_scaled(n, f0, NULL, scale);
    if (d0 < 1e-5 || d1 < 1e-5) h0 = 1e-6;
    else h0 = 0.01 * d0 / d1;
    if (interval < h0) h0 = interval;
    for (i = 0; i < n; ++i) y1[i] = y0[i] + h0 * dir * f0[i];
    RHS(s->t + h0 * dir, y1, f1);
    d2 = rms_scaled(n, f1, f0, scale) / h0;
    if (d1 <= 1e-15 && d2 <= 1e-15) h1 = (h0 * 1e-3 > 1e-6) ? h0 * 1e-3 : 1e-6;
    else h1 = pow(0.01 / (d2 > d1 ? d2 : d1), 1.0 / 8.0);
    /* Python min(a, b, ...) keeps the first of equal values; all finite here */
    hmin = 100 * h0;
    if (h1 < hmin) hmin = h1;
    if (interval < hmin) hmin = interval;
    if (s->h_max < hmin) hmin = s->h_max;
    *h_out = hmin;
    return FC_DOP853_OK;
}

/* The 3 extra stages and the 7 interpolant rows of the last accepted step
 * (scipy DOP853._dense_output_impl). */
static int prepare_dense(fc_dop853 *s)
{
    const size_t n = s->n;
    const double h = s->h_step, t0 = s->t_old;
    const double *restrict xo = s->x_old, *restrict xn = s->x;
    double *restrict xs = s->xs;
    double *restrict k0 = s->k[0], *restrict k5 = s->k[5], *restrict k6 = s->k[6],
           *restrict k7 = s->k[7], *restrict k8 = s->k[8], *restrict k9 = s->k[9],
           *restrict k10 = s->k[10], *restrict k11 = s->k[11], *restrict k12 = s->k[12],
           *restrict k13 = s->k[13], *restrict k14 = s->k[14], *restrict k15 = s->k[15];
    double *restrict F = s->F;
    size_t i;
    if (!s->have_step) return bad(s, "fc_dop853_dense: no accepted step to interpolate");
    if (s->have_dense) return FC_DOP853_OK;
    for (i = 0; i < n; ++i)
        xs[i] = xo[i] + (A13_0 * k0[i] + A13_6 * k6[i] + A13_7 * k7[i] + A13_8 * k8[i] + A13_9 * k9[i]
                         + A13_10 * k10[i] + A13_11 * k11[i] + A13_12 * k12[i]) * h;
    RHS(t0 + C13 * h, xs, k13);
    for (i = 0; i < n; ++i)
        xs[i] = xo[i] + (A14_0 * k0[i] + A14_5 * k5[i] + A14_6 * k6[i] + A14_7 * k7[i]
                         + A14_10 * k10[i] + A14_11 * k11[i] + A14_12 * k12[i] + A14_13 * k13[i]) * h;
    RHS(t0 + C14 * h, xs, k14);
    for (i = 0; i < n; ++i)
        xs[i] = xo[i] + (A15_0 * k0[i] + A15_5 * k5[i] + A15_6 * k6[i] + A15_7 * k7[i] + A15_8 * k8[i]
                         + A15_12 * k12[i] + A15_13 * k13[i] + A15_14 * k14[i]) * h;
    RHS(t0 + C15 * h, xs, k15);
    for (i = 0; i < n; ++i) {
        const double dy = xn[i] - xo[i];
        double *restrict Fi = F + N_INTERP * i;   /* the 7 rows of one component together */
        Fi[0] = dy;
        Fi[1] = h * k0[i] - dy;
        Fi[2] = 2 * dy - h * (k12[i] + k0[i]);
        Fi[3] = h * (D0_0 * k0[i] + D0_5 * k5[i] + D0_6 * k6[i] + D0_7 * k7[i] + D0_8 * k8[i]
                     + D0_9 * k9[i] + D0_10 * k10[i] + D0_11 * k11[i] + D0_12 * k12[i]
                     + D0_13 * k13[i] + D0_14 * k14[i] + D0_15 * k15[i]);
        Fi[4] = h * (D1_0 * k0[i] + D1_5 * k5[i] + D1_6 * k6[i] + D1_7 * k7[i] + D1_8 * k8[i]
                     + D1_9 * k9[i] + D1_10 * k10[i] + D1_11 * k11[i] + D1_12 * k12[i]
                     + D1_13 * k13[i] + D1_14 * k14[i] + D1_15 * k15[i]);
        Fi[5] = h * (D2_0 * k0[i] + D2_5 * k5[i] + D2_6 * k6[i] + D2_7 * k7[i] + D2_8 * k8[i]
                     + D2_9 * k9[i] + D2_10 * k10[i] + D2_11 * k11[i] + D2_12 * k12[i]
                     + D2_13 * k13[i] + D2_14 * k14[i] + D2_15 * k15[i]);
        Fi[6] = h * (D3_0 * k0[i] + D3_5 * k5[i] + D3_6 * k6[i] + D3_7 * k7[i] + D3_8 * k8[i]
                     + D3_9 * k9[i] + D3_10 * k10[i] + D3_11 * k11[i] + D3_12 * k12[i]
                     + D3_13 * k13[i] + D3_14 * k14[i] + D3_15 * k15[i]);
    }
    s->have_dense = 1;
    return FC_DOP853_OK;
}

/* Evaluate the prepared interpolant at t (scipy Dop853DenseOutput._call_impl). */
static void eval_dense(const fc_dop853 *s, double t, double *restrict out)
{
    const size_t n = s->n;
    const double x = (t - s->t_old) / s->h_step, x1 = 1 - x;
    const double *restrict F = s->F, *restrict xo = s->x_old;
    size_t i;
    for (i = 0; i < n; ++i) {
        const double *Fi = F + N_INTERP * i;
        double y = Fi[6] * x;
        y = (y + Fi[5]) * x1;
        y = (y + Fi[4]) * x;
        y = (y + Fi[3]) * x1;
        y = (y + Fi[2]) * x;
        y = (y + Fi[1]) * x1;
        y = (y + Fi[0]) * x;
        out[i] = y + xo[i];
    }
}

int fc_dop853_dense(fc_dop853 *s, double t, double *out)
{
    int rc;
    if (!s->have_step) return bad(s, "fc_dop853_dense: no accepted step to interpolate");
    if (!isfinite(t)) return bad(s, "fc_dop853_dense: t = %g is not finite", t);
    if ((rc = prepare_dense(s)) != FC_DOP853_OK) return rc;
    eval_dense(s, t, out);
    return FC_DOP853_OK;
}

/* ------------------------------------------------------------------ events */

static int call_event(fc_dop853 *s, double t, const double *x, double *g)
{
    int rc = s->event(s->event_ctx, t, x, g);
    if (rc != 0) {
        s->user_code = rc;
        set_msg(s, "the event function returned %d at t = %.17g", rc, t);
        return FC_DOP853_ERR_EVENT_FN;
    }
    if (*g != *g) {
        set_msg(s, "the event function returned g = nan at t = %.17g", t);
        return FC_DOP853_ERR_EVENT_FN;
    }
    return FC_DOP853_OK;
}

/* A crossing in the requested direction. A start value of exactly 0 does not count (it is
 * where the integration resumed after an event), unlike scipy, which would fire again. */
static int crossed(int direction, double g0, double g1)
{
    const int up = g0 < 0 && g1 >= 0, down = g0 > 0 && g1 <= 0;
    return direction > 0 ? up : direction < 0 ? down : (up || down);
}

static int g_dense(fc_dop853 *s, double t, double *g)
{
    eval_dense(s, t, s->xs);
    return call_event(s, t, s->xs, g);
}

/* Root of g(t, dense(t)) in the last step, bracketed by (ta, ga) before and (tb, gb) after
 * the crossing: Brent's method as scipy's brentq (xtol = rtol = 4 eps, what solve_ivp
 * uses), returning the end of the final bracket on the far side of the crossing so that
 * g there already has its new sign and a resumed integration does not find it again. */
static int locate_root(fc_dop853 *s, double ta, double ga, double tb, double gb, double *root)
{
    const double xtol = 4 * DBL_EPSILON, rtol = 4 * DBL_EPSILON;
    double xpre = ta, xcur = tb, fpre = ga, fcur = gb, xblk = 0, fblk = 0, spre = 0, scur = 0;
    const int after_sign = signbit(gb);
    int it, rc;
    if (gb == 0) { *root = tb; return FC_DOP853_OK; }
    for (it = 0; it < 200; ++it) {
        double delta, sbis, stry;
        if (fpre != 0 && fcur != 0 && signbit(fpre) != signbit(fcur)) {
            xblk = xpre;
            fblk = fpre;
            spre = scur = xcur - xpre;
        }
        if (fabs(fblk) < fabs(fcur)) {
            xpre = xcur; xcur = xblk; xblk = xpre;
            fpre = fcur; fcur = fblk; fblk = fpre;
        }
        delta = (xtol + rtol * fabs(xcur)) / 2;
        sbis = (xblk - xcur) / 2;
        if (fcur == 0 || fabs(sbis) < delta) break;
        if (fabs(spre) > delta && fabs(fcur) < fabs(fpre)) {
            if (xpre == xblk) {
                stry = -fcur * (xcur - xpre) / (fcur - fpre);
            } else {
                const double dpre = (fpre - fcur) / (xpre - xcur);
                const double dblk = (fblk - fcur) / (xblk - xcur);
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre));
            }
            if (2 * fabs(stry) < fmin(fabs(spre), 3 * fabs(sbis) - delta)) {
                spre = scur;
                scur = stry;
            } else {
                spre = sbis;
                scur = sbis;
            }
        } else {
            spre = sbis;
            scur = sbis;
        }
        xpre = xcur;
        fpre = fcur;
        xcur += fabs(scur) > delta ? scur : (sbis > 0 ? delta : -delta);
        if ((rc = g_dense(s, xcur, &fcur)) != FC_DOP853_OK) return rc;
    }
    /* xcur and xblk bracket the crossing; take the one with the sign of gb */
    *root = (fcur == 0 || signbit(fcur) == after_sign) ? xcur : xblk;
    return FC_DOP853_OK;
}

/* ------------------------------------------------------------------ samples */

/* Produce the samples up to t_stop (inclusive) of the step [t_old, t_stop]; a sample at
 * t_at exactly is x_at (no interpolation). *stop is set if a callback asks to stop. */
static int produce_samples(fc_dop853 *s, fc_dop853_samples *sm, double dir, double t_from,
                           double t_stop, double t_at, const double *x_at, int *stop)
{
    const size_t n = s->n;
    int rc;
    while (sm->next < sm->count) {
        const size_t k = sm->next;
        const double ts = sm->times[k];
        double *dst;
        if (!(dir * (ts - t_stop) <= 0)) {
            if (ts != ts) return bad(s, "samples.times[%lu] is nan", (unsigned long)k);
            break;
        }
        if (dir * (ts - t_from) < 0)
            return bad(s, "samples.times[%lu] = %.17g is behind t = %.17g: sample times must be "
                          "monotone in the direction of integration", (unsigned long)k, ts, t_from);
        dst = sm->x_out ? sm->x_out + k * n : s->xs;
        if (ts == t_at) {
            memcpy(dst, x_at, n * sizeof(double));
        } else {
            if ((rc = prepare_dense(s)) != FC_DOP853_OK) return rc;
            eval_dense(s, ts, dst);
        }
        sm->next = k + 1;
        if (sm->fn && (rc = sm->fn(sm->ctx, k, ts, dst)) != 0) {
            s->user_code = rc;
            set_msg(s, "the sample callback returned %d at t = %.17g (sample %lu)", rc, ts, (unsigned long)k);
            *stop = 1;
            return FC_DOP853_OK;
        }
    }
    return FC_DOP853_OK;
}

/* ------------------------------------------------------------------ advance */

/* After an accepted step: x_old <- x, x <- x_new (pointer rotation, no copy). */
static void accept(fc_dop853 *s, double t_old, double h)
{
    double *tmp = s->x_old;
    s->x_old = s->x;
    s->x = s->x_new;
    s->x_new = tmp;
    s->t_old = t_old;
    s->h_step = h;
    s->t = t_old + h;   /* placeholder, set exactly by the caller */
    s->fcur = s->k[12];
    s->have_f = 1;
    s->have_step = 1;
    s->have_dense = 0;
    s->steps++;
}

/* One accepted step towards t_end (scipy RungeKutta._step_impl), or a failure status. */
static int adaptive_step(fc_dop853 *s, double t_end, double dir, long *attempts)
{
    const double t = s->t;
    double min_step = 10 * fabs(nextafter(t, dir * HUGE_VAL) - t);
    double h_abs = s->h, h, t_new, err, h_try;
    int rejected = 0, rc, clipped;
    if (s->h_min > min_step) min_step = s->h_min;
    if (h_abs > s->h_max) h_abs = s->h_max;
    else if (h_abs < min_step) h_abs = min_step;
    for (;;) {
        if (h_abs < min_step) {
            s->h = h_abs;
            set_msg(s, "Required step size is less than spacing between numbers. (t = %.17g, step %.3g "
                       "below the minimum %.3g)", t, h_abs, min_step);
            return FC_DOP853_ERR_STEP_TOO_SMALL;
        }
        if (s->max_steps > 0 && *attempts >= s->max_steps) {
            s->h = h_abs;
            set_msg(s, "max_steps = %ld step attempts reached at t = %.17g before t_end = %.17g",
                    s->max_steps, t, t_end);
            return FC_DOP853_ERR_MAX_STEPS;
        }
        ++*attempts;
        h_try = h_abs;
        h = h_abs * dir;
        t_new = t + h;
        clipped = dir * (t_new - t_end) > 0;
        if (clipped) t_new = t_end;
        h = t_new - t;
        h_abs = fabs(h);
        if ((rc = rk_step(s, t, h, s->x, s->x_new)) != FC_DOP853_OK) return rc;
        err = error_norm(s, h, s->x, s->x_new);
        if (err < 1) {
            double factor;
            if (err == 0) {
                factor = MAX_FACTOR;
            } else {
                const double v = SAFETY * pow(err, ERROR_EXPONENT);
                factor = v < MAX_FACTOR ? v : MAX_FACTOR;
            }
            if (rejected && !(factor < 1)) factor = 1;
            h_abs *= factor;
            break;
        } else {
            /* NaN lands here too and shrinks by MIN_FACTOR, as in scipy */
            const double v = SAFETY * pow(err, ERROR_EXPONENT);
            h_abs *= v > MIN_FACTOR ? v : MIN_FACTOR;
            rejected = 1;
            s->rejected++;
        }
    }
    accept(s, t, h);
    s->t = t_new;
    s->h_unclipped = clipped ? h_try : 0.0;
    s->h = (clipped && s->keep_unclipped_h && h_try > h_abs) ? h_try : h_abs;
    return FC_DOP853_OK;
}

/* One step of exactly fixed_h (the last one clipped at t_end), no error control. */
static int fixed_step(fc_dop853 *s, double t_end, double dir, long *attempts)
{
    const double t = s->t;
    const double min_step = 10 * fabs(nextafter(t, dir * HUGE_VAL) - t);
    double h, t_new;
    int rc;
    if (s->max_steps > 0 && *attempts >= s->max_steps) {
        set_msg(s, "max_steps = %ld steps reached at t = %.17g before t_end = %.17g", s->max_steps, t, t_end);
        return FC_DOP853_ERR_MAX_STEPS;
    }
    if (s->fixed_h < min_step) {
        set_msg(s, "Required step size is less than spacing between numbers. (t = %.17g, fixed step %.3g)",
                t, s->fixed_h);
        return FC_DOP853_ERR_STEP_TOO_SMALL;
    }
    ++*attempts;
    t_new = t + s->fixed_h * dir;
    /* a remainder below 1e-6 of the step is round-off of the accumulated times (t_end =
     * t0 + N h): absorb it instead of taking a spurious tiny step */
    if (dir * (t_new - t_end) > 0 || fabs(t_end - t_new) < 1e-6 * s->fixed_h) t_new = t_end;
    h = t_new - t;
    if ((rc = rk_step(s, t, h, s->x, s->x_new)) != FC_DOP853_OK) return rc;
    accept(s, t, h);
    s->t = t_new;
    return FC_DOP853_OK;
}

/* Move the state to the event time t_ev inside the last step (the dense output of the
 * step stays available; f and g are recomputed when the integration resumes). */
static void stop_at_event(fc_dop853 *s, double t_ev)
{
    /* called with the interpolant prepared: it refers to x_old and F only, so x may move */
    double *tmp;
    if (t_ev != s->t) {
        eval_dense(s, t_ev, s->x_new);
        tmp = s->x;
        s->x = s->x_new;
        s->x_new = tmp;
        s->t = t_ev;
        s->have_f = 0;
    }
    s->have_g = 0;
    s->event_t = t_ev;
}

int fc_dop853_advance(fc_dop853 *s, double t_end, fc_dop853_samples *sm)
{
    double dir;
    long attempts = 0;
    int rc, stop = 0;
    if (s == NULL || s->block == NULL) return FC_DOP853_ERR_BAD_INPUT;
    s->message[0] = '\0';
    if (!isfinite(t_end)) return bad(s, "fc_dop853_advance: t_end = %g is not finite", t_end);
    if (sm != NULL && sm->count > 0 && sm->times == NULL)
        return bad(s, "fc_dop853_advance: samples.times is NULL with count = %lu", (unsigned long)sm->count);
    dir = t_end >= s->t ? 1.0 : -1.0;

    if (!s->have_f) {
        own_stages(s);
        s->fcur = s->k[0];
        if ((rc = call_rhs(s, s->t, s->x, s->fcur)) != FC_DOP853_OK) return finish(s, rc);
        s->have_f = 1;
    }
    if (s->event && !s->have_g) {
        if ((rc = call_event(s, s->t, s->x, &s->g_cur)) != FC_DOP853_OK) return finish(s, rc);
        s->have_g = 1;
    }
    if (sm != NULL) {
        if ((rc = produce_samples(s, sm, dir, s->t, s->t, s->t, s->x, &stop)) != FC_DOP853_OK)
            return finish(s, rc);
        if (stop) return finish(s, FC_DOP853_STOPPED);
    }

    while (s->t != t_end) {
        const double t_from = s->t;
        if (s->h == 0.0 && s->fixed_h == 0.0) {
            own_stages(s);
            if ((rc = select_initial_step(s, t_end, dir, &s->h)) != FC_DOP853_OK) return finish(s, rc);
        }
        own_stages(s);
        rc = s->fixed_h > 0 ? fixed_step(s, t_end, dir, &attempts) : adaptive_step(s, t_end, dir, &attempts);
        if (rc != FC_DOP853_OK) return finish(s, rc);

        if (s->event) {
            double g_new, t_ev;
            if ((rc = call_event(s, s->t, s->x, &g_new)) != FC_DOP853_OK) return finish(s, rc);
            if (crossed(s->event_direction, s->g_cur, g_new)) {
                if ((rc = prepare_dense(s)) != FC_DOP853_OK) return finish(s, rc);
                if ((rc = locate_root(s, t_from, s->g_cur, s->t, g_new, &t_ev)) != FC_DOP853_OK)
                    return finish(s, rc);
                if (sm != NULL) {
                    rc = produce_samples(s, sm, dir, t_from, t_ev, s->t, s->x, &stop);
                    if (rc != FC_DOP853_OK) return finish(s, rc);
                }
                stop_at_event(s, t_ev);
                if (!stop && s->on_step && (rc = s->on_step(s->step_ctx, s->t, s->x)) != 0) {
                    s->user_code = rc;
                    set_msg(s, "the step callback returned %d at t = %.17g", rc, s->t);
                    return finish(s, FC_DOP853_STOPPED);
                }
                if (stop) return finish(s, FC_DOP853_STOPPED);
                set_msg(s, "A termination event occurred at t = %.17g.", t_ev);
                return finish(s, FC_DOP853_EVENT);
            }
            s->g_cur = g_new;
        }
        if (sm != NULL) {
            if ((rc = produce_samples(s, sm, dir, t_from, s->t, s->t, s->x, &stop)) != FC_DOP853_OK)
                return finish(s, rc);
            if (stop) return finish(s, FC_DOP853_STOPPED);
        }
        if (s->on_step && (rc = s->on_step(s->step_ctx, s->t, s->x)) != 0) {
            s->user_code = rc;
            set_msg(s, "the step callback returned %d at t = %.17g", rc, s->t);
            return finish(s, FC_DOP853_STOPPED);
        }
    }
    return finish(s, FC_DOP853_OK);
}

/* ------------------------------------------------------------------ snapshot */

void fc_dop853_snapshot(const fc_dop853 *s, double *buf)
{
    const size_t n = s->n;
    buf[0] = s->t;
    buf[1] = s->h;
    buf[2] = s->h_unclipped;
    buf[3] = s->have_f ? 1.0 : 0.0;
    buf[4] = (double)n;
    memcpy(buf + 5, s->x, n * sizeof(double));
    if (s->have_f) memcpy(buf + 5 + n, s->fcur, n * sizeof(double));
    else memset(buf + 5 + n, 0, n * sizeof(double));
}

int fc_dop853_restore(fc_dop853 *s, const double *buf)
{
    const size_t n = s->n;
    int rc;
    if (buf[4] != (double)n)
        return bad(s, "fc_dop853_restore: snapshot of n = %g states, integrator has n = %lu",
                   buf[4], (unsigned long)n);
    if ((rc = check_state(s, "fc_dop853_restore", buf[0], buf + 5)) != FC_DOP853_OK) return rc;
    if (!(isfinite(buf[1]) && buf[1] >= 0))
        return bad(s, "fc_dop853_restore: step h = %g must be finite and >= 0", buf[1]);
    own_stages(s);
    s->fcur = s->k[0];
    s->t = buf[0];
    s->h = buf[1];
    s->h_unclipped = buf[2];
    s->have_f = buf[3] != 0.0;
    memcpy(s->x, buf + 5, n * sizeof(double));
    if (s->have_f) memcpy(s->fcur, buf + 5 + n, n * sizeof(double));
    s->have_g = 0;
    return finish(s, FC_DOP853_OK);
}
