/* textout.c: see textout.h.  Grisu2 after Loitsch (2010), in the layout of Milo Yip's
 * public-domain-style implementation (RapidJSON's dtoa), rewritten in C99. */
#include "textout.h"

#include <string.h>

typedef struct { uint64_t f; int e; } diyfp;      /* f 2^e */

#define DP_SIGNIFICAND_MASK UINT64_C(0x000FFFFFFFFFFFFF)
#define DP_EXPONENT_MASK UINT64_C(0x7FF0000000000000)
#define DP_HIDDEN_BIT UINT64_C(0x0010000000000000)
#define DP_EXPONENT_BIAS (0x3FF + 52)

/* 10^(-348 + 8 i) ~= POW10_F[i] 2^POW10_E[i], rounded to nearest; generated with exact
 * integer arithmetic (tests/native/test_textout.py recomputes it). */
static const uint64_t POW10_F[87] = {
    UINT64_C(0xfa8fd5a0081c0288), UINT64_C(0xbaaee17fa23ebf76), UINT64_C(0x8b16fb203055ac76),
    UINT64_C(0xcf42894a5dce35ea), UINT64_C(0x9a6bb0aa55653b2d), UINT64_C(0xe61acf033d1a45df),
    UINT64_C(0xab70fe17c79ac6ca), UINT64_C(0xff77b1fcbebcdc4f), UINT64_C(0xbe5691ef416bd60c),
    UINT64_C(0x8dd01fad907ffc3c), UINT64_C(0xd3515c2831559a83), UINT64_C(0x9d71ac8fada6c9b5),
    UINT64_C(0xea9c227723ee8bcb), UINT64_C(0xaecc49914078536d), UINT64_C(0x823c12795db6ce57),
    UINT64_C(0xc21094364dfb5637), UINT64_C(0x9096ea6f3848984f), UINT64_C(0xd77485cb25823ac7),
    UINT64_C(0xa086cfcd97bf97f4), UINT64_C(0xef340a98172aace5), UINT64_C(0xb23867fb2a35b28e),
    UINT64_C(0x84c8d4dfd2c63f3b), UINT64_C(0xc5dd44271ad3cdba), UINT64_C(0x936b9fcebb25c996),
    UINT64_C(0xdbac6c247d62a584), UINT64_C(0xa3ab66580d5fdaf6), UINT64_C(0xf3e2f893dec3f126),
    UINT64_C(0xb5b5ada8aaff80b8), UINT64_C(0x87625f056c7c4a8b), UINT64_C(0xc9bcff6034c13053),
    UINT64_C(0x964e858c91ba2655), UINT64_C(0xdff9772470297ebd), UINT64_C(0xa6dfbd9fb8e5b88f),
    UINT64_C(0xf8a95fcf88747d94), UINT64_C(0xb94470938fa89bcf), UINT64_C(0x8a08f0f8bf0f156b),
    UINT64_C(0xcdb02555653131b6), UINT64_C(0x993fe2c6d07b7fac), UINT64_C(0xe45c10c42a2b3b06),
    UINT64_C(0xaa242499697392d3), UINT64_C(0xfd87b5f28300ca0e), UINT64_C(0xbce5086492111aeb),
    UINT64_C(0x8cbccc096f5088cc), UINT64_C(0xd1b71758e219652c), UINT64_C(0x9c40000000000000),
    UINT64_C(0xe8d4a51000000000), UINT64_C(0xad78ebc5ac620000), UINT64_C(0x813f3978f8940984),
    UINT64_C(0xc097ce7bc90715b3), UINT64_C(0x8f7e32ce7bea5c70), UINT64_C(0xd5d238a4abe98068),
    UINT64_C(0x9f4f2726179a2245), UINT64_C(0xed63a231d4c4fb27), UINT64_C(0xb0de65388cc8ada8),
    UINT64_C(0x83c7088e1aab65db), UINT64_C(0xc45d1df942711d9a), UINT64_C(0x924d692ca61be758),
    UINT64_C(0xda01ee641a708dea), UINT64_C(0xa26da3999aef774a), UINT64_C(0xf209787bb47d6b85),
    UINT64_C(0xb454e4a179dd1877), UINT64_C(0x865b86925b9bc5c2), UINT64_C(0xc83553c5c8965d3d),
    UINT64_C(0x952ab45cfa97a0b3), UINT64_C(0xde469fbd99a05fe3), UINT64_C(0xa59bc234db398c25),
    UINT64_C(0xf6c69a72a3989f5c), UINT64_C(0xb7dcbf5354e9bece), UINT64_C(0x88fcf317f22241e2),
    UINT64_C(0xcc20ce9bd35c78a5), UINT64_C(0x98165af37b2153df), UINT64_C(0xe2a0b5dc971f303a),
    UINT64_C(0xa8d9d1535ce3b396), UINT64_C(0xfb9b7cd9a4a7443c), UINT64_C(0xbb764c4ca7a44410),
    UINT64_C(0x8bab8eefb6409c1a), UINT64_C(0xd01fef10a657842c), UINT64_C(0x9b10a4e5e9913129),
    UINT64_C(0xe7109bfba19c0c9d), UINT64_C(0xac2820d9623bf429), UINT64_C(0x80444b5e7aa7cf85),
    UINT64_C(0xbf21e44003acdd2d), UINT64_C(0x8e679c2f5e44ff8f), UINT64_C(0xd433179d9c8cb841),
    UINT64_C(0x9e19db92b4e31ba9), UINT64_C(0xeb96bf6ebadf77d9), UINT64_C(0xaf87023b9bf0ee6b),
};
static const int16_t POW10_E[87] = {
    -1220, -1193, -1166, -1140, -1113, -1087, -1060, -1034, -1007, -980, -954, -927,
    -901, -874, -847, -821, -794, -768, -741, -715, -688, -661, -635, -608,
    -582, -555, -529, -502, -475, -449, -422, -396, -369, -343, -316, -289,
    -263, -236, -210, -183, -157, -130, -103, -77, -50, -24, 3, 30,
    56, 83, 109, 136, 162, 189, 216, 242, 269, 295, 322, 348,
    375, 402, 428, 455, 481, 508, 534, 561, 588, 614, 641, 667,
    694, 720, 747, 774, 800, 827, 853, 880, 907, 933, 960, 986,
    1013, 1039, 1066,
};

int ft_cached_power(int i, uint64_t *f, int *e)
{
    if (i < 0 || i >= 87) return -1;
    *f = POW10_F[i];
    *e = POW10_E[i];
    return 0;
}

static diyfp diy_of_double(uint64_t u)
{
    diyfp r;
    int biased = (int)((u & DP_EXPONENT_MASK) >> 52);
    uint64_t sig = u & DP_SIGNIFICAND_MASK;
    if (biased != 0) { r.f = sig + DP_HIDDEN_BIT; r.e = biased - DP_EXPONENT_BIAS; }
    else { r.f = sig; r.e = 1 - DP_EXPONENT_BIAS; }
    return r;
}

/* the upper 64 bits of the 128-bit product, rounded (portable: no __int128 in C99) */
static diyfp diy_mul(diyfp a, diyfp b)
{
    const uint64_t M32 = 0xFFFFFFFFu;
    uint64_t ah = a.f >> 32, al = a.f & M32, bh = b.f >> 32, bl = b.f & M32;
    uint64_t hh = ah * bh, lh = al * bh, hl = ah * bl, ll = al * bl;
    uint64_t mid = (ll >> 32) + (hl & M32) + (lh & M32);
    diyfp r;
    mid += UINT64_C(1) << 31;
    r.f = hh + (hl >> 32) + (lh >> 32) + (mid >> 32);
    r.e = a.e + b.e + 64;
    return r;
}

static diyfp diy_normalize(diyfp a)
{
    while (!(a.f & (UINT64_C(1) << 63))) { a.f <<= 1; a.e--; }
    return a;
}

/* the boundaries m- and m+ halfway to the neighbouring doubles, on m+'s exponent */
static void boundaries(diyfp v, diyfp *minus, diyfp *plus)
{
    diyfp pl, mi;
    pl.f = (v.f << 1) + 1;
    pl.e = v.e - 1;
    while (!(pl.f & (DP_HIDDEN_BIT << 1))) { pl.f <<= 1; pl.e--; }
    pl.f <<= 64 - 52 - 2;
    pl.e -= 64 - 52 - 2;
    if (v.f == DP_HIDDEN_BIT) { mi.f = (v.f << 2) - 1; mi.e = v.e - 2; }   /* closer below */
    else { mi.f = (v.f << 1) - 1; mi.e = v.e - 1; }
    mi.f <<= mi.e - pl.e;
    mi.e = pl.e;
    *plus = pl;
    *minus = mi;
}

/* c_-k = 10^-k with the product's binary exponent in [-60, -32] */
static diyfp cached_power(int e, int *K)
{
    double dk = (-61 - e) * 0.30102999566398114 + 347;
    int k = (int)dk;
    unsigned index;
    diyfp r;
    if (dk - k > 0.0) k++;
    index = (unsigned)((k >> 3) + 1);
    *K = -(-348 + (int)(index << 3));
    r.f = POW10_F[index];
    r.e = POW10_E[index];
    return r;
}

static void grisu_round(char *buf, int len, uint64_t delta, uint64_t rest, uint64_t ten_kappa, uint64_t wp_w)
{
    while (rest < wp_w && delta - rest >= ten_kappa &&
           (rest + ten_kappa < wp_w || wp_w - rest > rest + ten_kappa - wp_w)) {
        buf[len - 1]--;
        rest += ten_kappa;
    }
}

static int count_digits32(uint32_t n)
{
    int d = 1;
    while (n >= 10) { n /= 10; d++; }
    return d;
}

static const uint64_t POW10_U64[20] = {
    UINT64_C(1), UINT64_C(10), UINT64_C(100), UINT64_C(1000), UINT64_C(10000), UINT64_C(100000),
    UINT64_C(1000000), UINT64_C(10000000), UINT64_C(100000000), UINT64_C(1000000000),
    UINT64_C(10000000000), UINT64_C(100000000000), UINT64_C(1000000000000),
    UINT64_C(10000000000000), UINT64_C(100000000000000), UINT64_C(1000000000000000),
    UINT64_C(10000000000000000), UINT64_C(100000000000000000), UINT64_C(1000000000000000000),
    UINT64_C(10000000000000000000)};

static void digit_gen(diyfp W, diyfp Mp, uint64_t delta, char *buf, int *len, int *K)
{
    diyfp one, wp_w;
    uint32_t p1;
    uint64_t p2;
    int kappa;
    one.f = UINT64_C(1) << -Mp.e;
    one.e = Mp.e;
    wp_w.f = Mp.f - W.f;
    wp_w.e = Mp.e;
    p1 = (uint32_t)(Mp.f >> -one.e);
    p2 = Mp.f & (one.f - 1);
    kappa = count_digits32(p1);
    *len = 0;
    while (kappa > 0) {
        uint32_t div = (uint32_t)POW10_U64[kappa - 1];
        uint32_t d = p1 / div;
        uint64_t tmp;
        p1 %= div;
        if (d || *len) buf[(*len)++] = (char)('0' + d);
        kappa--;
        tmp = ((uint64_t)p1 << -one.e) + p2;
        if (tmp <= delta) {
            *K += kappa;
            grisu_round(buf, *len, delta, tmp, POW10_U64[kappa] << -one.e, wp_w.f);
            return;
        }
    }
    for (;;) {
        char d;
        p2 *= 10;
        delta *= 10;
        d = (char)(p2 >> -one.e);
        if (d || *len) buf[(*len)++] = (char)('0' + d);
        p2 &= one.f - 1;
        kappa--;
        if (p2 < delta) {
            int index = -kappa;
            *K += kappa;
            grisu_round(buf, *len, delta, p2, one.f, wp_w.f * (index < 20 ? POW10_U64[index] : 0));
            return;
        }
    }
}

/* digits of v > 0 (finite) into buf; v = digits 10^K */
static int grisu2(uint64_t bits, char *buf, int *K)
{
    diyfp v = diy_of_double(bits), w_m, w_p, c_mk, W, Wp, Wm;
    int len;
    boundaries(v, &w_m, &w_p);
    c_mk = cached_power(w_p.e, K);
    W = diy_mul(diy_normalize(v), c_mk);
    Wp = diy_mul(w_p, c_mk);
    Wm = diy_mul(w_m, c_mk);
    Wm.f++;
    Wp.f--;
    digit_gen(W, Wp, Wp.f - Wm.f, buf, &len, K);
    return len;
}

static int write_exponent(int e, char *out)
{
    int n = 0;
    out[n++] = 'e';
    out[n++] = e < 0 ? '-' : '+';
    if (e < 0) e = -e;
    if (e >= 100) { out[n++] = (char)('0' + e / 100); e %= 100; out[n++] = (char)('0' + e / 10); }
    else { out[n++] = (char)('0' + e / 10); }
    out[n++] = (char)('0' + e % 10);
    return n;
}

/* repr's layout of digits[0..len) 10^K */
static int layout(const char *digits, int len, int K, char *out)
{
    int kk = len + K;             /* the decimal point after digit kk */
    int exp10 = kk - 1, n = 0, i;
    if (exp10 >= -4 && exp10 < 16) {
        if (kk >= len) {                         /* an integer: 123.0 */
            memcpy(out, digits, (size_t)len);
            n = len;
            for (i = len; i < kk; i++) out[n++] = '0';
            out[n++] = '.';
            out[n++] = '0';
        } else if (kk > 0) {                     /* 12.375 */
            memcpy(out, digits, (size_t)kk);
            n = kk;
            out[n++] = '.';
            memcpy(out + n, digits + kk, (size_t)(len - kk));
            n += len - kk;
        } else {                                 /* 0.00012 */
            out[n++] = '0';
            out[n++] = '.';
            for (i = 0; i < -kk; i++) out[n++] = '0';
            memcpy(out + n, digits, (size_t)len);
            n += len;
        }
        return n;
    }
    out[n++] = digits[0];                        /* 1.5e-05, 1e+16 */
    if (len > 1) {
        out[n++] = '.';
        memcpy(out + n, digits + 1, (size_t)(len - 1));
        n += len - 1;
    }
    return n + write_exponent(exp10, out + n);
}

int ft_format_double(double v, char *out)
{
    uint64_t bits;
    char digits[24];
    int n = 0, K = 0, len;
    memcpy(&bits, &v, sizeof bits);
    if ((bits & DP_EXPONENT_MASK) == DP_EXPONENT_MASK) {
        if (bits & DP_SIGNIFICAND_MASK) { memcpy(out, "nan", 3); return 3; }
        if (bits >> 63) { memcpy(out, "-inf", 4); return 4; }
        memcpy(out, "inf", 3);
        return 3;
    }
    if (bits >> 63) { out[n++] = '-'; bits &= ~(UINT64_C(1) << 63); }
    if (bits == 0) { memcpy(out + n, "0.0", 3); return n + 3; }
    len = grisu2(bits, digits, &K);
    return n + layout(digits, len, K, out + n);
}

int64_t ft_csv_capacity(int64_t rows, int64_t cols)
{
    return rows * (cols * (FT_DOUBLE_MAX_CHARS + 1) + 2);
}

int64_t ft_csv_rows(const double *a, int64_t rows, int64_t cols, char *out, int64_t cap)
{
    int64_t r, c, n = 0;
    if (rows < 0 || cols < 0 || cap < ft_csv_capacity(rows, cols)) return -1;
    for (r = 0; r < rows; r++) {
        const double *row = a + r * cols;
        for (c = 0; c < cols; c++) {
            if (c) out[n++] = ',';
            n += ft_format_double(row[c], out + n);
        }
        out[n++] = '\r';
        out[n++] = '\n';
    }
    return n;
}
