/* SPDX-License-Identifier: MIT */
/*
 * The elementary functions the image depends on whose results differ
 * between C libraries (glibc and musl give different bits for tan, pow,
 * atan and sin on some inputs): computed here with + - * / only, so that
 * they give the same bits with every C library, on every IEEE 754 target
 * that evaluates double in double (FLT_EVAL_METHOD 0) and compiles this
 * file without contracting a * b + c into fused multiply-adds (the
 * Makefile's -ffp-contract=off; the pragma below for compilers that read
 * it): Dekker's exact product below depends on it.
 *
 * They are accurate to a few units in the last place of a double
 * (tests/test_math.c bounds the error against the C library's), which is
 * far below what the renderer keeps: tan(fov/2) and the opacity
 * correction are rounded to float, and atan and sin only set the
 * progressive_paper method's radii. None is in a per-sample loop except
 * ec__pow in the double-precision path's specular term.
 *
 * Methods: Cody-Waite reduction by pi/2 (three pieces of 33, 33 and 53
 * bits) and Taylor polynomials on [-pi/4, pi/4]; log through
 * s = f / (2 + f) and the odd series of 2 atanh(s), kept as a sum of two
 * doubles (Dekker's exact product and sum) so that y log x loses nothing
 * in pow; exp by reduction to |r| <= ln(2)/2 and its Taylor polynomial;
 * atan by reduction to |u| <= tan(pi/8) and its Taylor series.
 */
#include "ec_math.h"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

/* pi/2 in three pieces: the first two have 33 significant bits, so that
 * n * piece is exact for |n| < 2^20 */
#define PIO2_1 0x1.921fb54400000p+0
#define PIO2_2 0x1.0b4611a600000p-34
#define PIO2_3 0x1.3198a2e037073p-69
#define INV_PIO2 0x1.45f306dc9c883p-1
/* pi/2 and pi/4 as a double and its remainder */
#define PIO2_HI 0x1.921fb54442d18p+0
#define PIO2_LO 0x1.1a62633145c07p-54
#define PIO4_HI 0x1.921fb54442d18p-1
#define PIO4_LO 0x1.1a62633145c07p-55
/* ln 2 with 42 significant bits (n * LN2_HI exact for |n| < 2^11) and
 * the remainder */
#define LN2_HI 0x1.62e42fefa3800p-1
#define LN2_LO 0x1.ef35793c76730p-45
#define INV_LN2 0x1.71547652b82fep+0
#define SQRT2 0x1.6a09e667f3bcdp+0
#define TAN_PI8 0x1.a827999fcef32p-2      /* sqrt(2) - 1 */
#define TAN_3PI8 0x1.3504f333f9de6p+1     /* sqrt(2) + 1 */
/* the domain of ec__sin and ec__tan: |x| <= REDUCE_MAX (NaN beyond),
 * where the three pieces reduce accurately */
#define REDUCE_MAX 0x1p19

static double bits_to_double(uint64_t b)
{
    double d;
    ec_memcpy(&d, &b, sizeof d);
    return d;
}

static uint64_t double_to_bits(double d)
{
    uint64_t b;
    ec_memcpy(&b, &d, sizeof b);
    return b;
}

/* 2^k, -1022 <= k <= 1023 */
static double pow2i(int32_t k)
{
    return bits_to_double((uint64_t)(k + 1023) << 52);
}

/* Nearest integer of x (halves away from 0), |x| < 2^30. */
static int32_t round_i(double x)
{
    return (int32_t)(x < 0.0 ? x - 0.5 : x + 0.5);
}

/* x - n pi/2 for the n nearest x / (pi/2): the remainder in
 * [-pi/4, pi/4] (about), n in *n. */
static double reduce_pio2(double x, int32_t *n)
{
    int32_t k = round_i(x * INV_PIO2);
    double dk = (double)k;
    *n = k;
    return ((x - dk * PIO2_1) - dk * PIO2_2) - dk * PIO2_3;
}

/* sin(r), |r| <= pi/4 + a little: Taylor to r^17 (the next term is below
 * 2^-60 of the result). */
static double sin_k(double r)
{
    double z = r * r;
    double p = -1.0 / 1307674368000.0 + z * (1.0 / 355687428096000.0);
    p = 1.0 / 6227020800.0 + z * p;
    p = -1.0 / 39916800.0 + z * p;
    p = 1.0 / 362880.0 + z * p;
    p = -1.0 / 5040.0 + z * p;
    p = 1.0 / 120.0 + z * p;
    p = -1.0 / 6.0 + z * p;
    return r + r * (z * p);
}

/* cos(r), |r| <= pi/4 + a little: Taylor to r^18. */
static double cos_k(double r)
{
    double z = r * r, hz = 0.5 * z;
    double q = 1.0 / 20922789888000.0 + z * (-1.0 / 6402373705728000.0);
    q = -1.0 / 87178291200.0 + z * q;
    q = 1.0 / 479001600.0 + z * q;
    q = -1.0 / 3628800.0 + z * q;
    q = 1.0 / 40320.0 + z * q;
    q = -1.0 / 720.0 + z * q;
    q = 1.0 / 24.0 + z * q;
    return 1.0 - (hz - (z * z) * q);
}

double ec__sin(double x)
{
    int32_t n;
    double r;
    if (x != x || x - x != 0.0) return x - x; /* NaN, inf */
    if (ec_fabs(x) < 0x1p-27) return x;
    if (ec_fabs(x) > REDUCE_MAX) return (double)NAN; /* outside the domain */
    r = reduce_pio2(x, &n);
    switch (n & 3) {
    case 0: return sin_k(r);
    case 1: return cos_k(r);
    case 2: return -sin_k(r);
    default: return -cos_k(r);
    }
}

double ec__tan(double x)
{
    int32_t n;
    double r, s, c;
    if (x != x || x - x != 0.0) return x - x;
    if (ec_fabs(x) < 0x1p-27) return x;
    if (ec_fabs(x) > REDUCE_MAX) return (double)NAN; /* outside the domain */
    r = reduce_pio2(x, &n);
    s = sin_k(r);
    c = cos_k(r);
    return (n & 1) ? -c / s : s / c;
}

/* atan(u), |u| <= tan(pi/8): the Taylor series to u^41 (the next term is
 * below 2^-55 of the result). */
static double atan_k(double u)
{
    double z = u * u, p = 0.0;
    int32_t k;
    for (k = 20; k >= 1; k--) p = 1.0 / (double)(2 * k + 1) - z * p;
    return u - u * (z * p);
}

double ec__atan(double x)
{
    double a = ec_fabs(x), y;
    if (x != x) return x;
    if (a <= TAN_PI8) {
        y = a < 0x1p-27 ? a : atan_k(a);
    } else if (a <= TAN_3PI8) {
        y = PIO4_HI + (PIO4_LO + atan_k((a - 1.0) / (a + 1.0)));
    } else if (a < 0x1p60) {
        y = PIO2_HI + (PIO2_LO + atan_k(-1.0 / a));
    } else {
        y = PIO2_HI; /* also inf */
    }
    return x < 0.0 ? -y : y;
}

/* a + b = *s + *e exactly (|a|, |b| any order) */
static void two_sum(double a, double b, double *s, double *e)
{
    double t = a + b, bb = t - a;
    *s = t;
    *e = (a - (t - bb)) + (b - bb);
}

/* a * b = *p + *e exactly (Dekker's product: no FMA; |a|, |b| < 2^995) */
static void two_prod(double a, double b, double *p, double *e)
{
    const double sp = 134217729.0; /* 2^27 + 1 */
    double ca = sp * a, cb = sp * b;
    double ah = ca - (ca - a), al = a - ah;
    double bh = cb - (cb - b), bl = b - bh;
    double t = a * b;
    *p = t;
    *e = ((ah * bh - t) + ah * bl + al * bh) + al * bl;
}

/* log(x) = *hi + *lo to about 2^-60 relative, x > 0 finite. */
static void log_pos(double x, double *hi, double *lo)
{
    uint64_t b = double_to_bits(x);
    int32_t k = 0;
    double m, f, uh, ul, sh, sl, p, pe, z, R, t, h, e;
    if ((b >> 52) == 0) { /* subnormal */
        x *= 0x1p54;
        b = double_to_bits(x);
        k = -54;
    }
    k += (int32_t)(b >> 52) - 1023;
    m = bits_to_double((b & 0x000fffffffffffffu) | 0x3ff0000000000000u);
    if (m > SQRT2) {
        m *= 0.5;
        k++;
    }
    f = m - 1.0; /* exact: m in (sqrt(2)/2, sqrt(2)] */
    /* s = f / (2 + f) = sh + sl */
    two_sum(2.0, f, &uh, &ul);
    sh = f / uh;
    two_prod(sh, uh, &p, &pe);
    sl = (((f - p) - pe) - sh * ul) / uh;
    /* log(1 + f) = 2 atanh(s) = 2s + s R, R = sum 2 z^i / (2i + 1):
     * |s| < 0.172, s R is below 1 % of the result */
    z = sh * sh;
    R = 2.0 / 21.0;
    R = 2.0 / 19.0 + z * R;
    R = 2.0 / 17.0 + z * R;
    R = 2.0 / 15.0 + z * R;
    R = 2.0 / 13.0 + z * R;
    R = 2.0 / 11.0 + z * R;
    R = 2.0 / 9.0 + z * R;
    R = 2.0 / 7.0 + z * R;
    R = 2.0 / 5.0 + z * R;
    R = 2.0 / 3.0 + z * R;
    t = sh * (z * R);
    /* + k ln 2; k * LN2_HI is exact */
    two_sum((double)k * LN2_HI, 2.0 * sh, &h, &e);
    e += 2.0 * sl + t + (double)k * LN2_LO;
    two_sum(h, e, hi, lo);
}

/* exp(y + yl), y finite, |yl| <= 2^-52 |y| (about). */
static double exp_fin(double y, double yl)
{
    int32_t n;
    double r, p, e;
    if (y > 709.782712893384) return (double)INFINITY;
    if (y < -745.2) return 0.0;
    n = round_i(y * INV_LN2);
    /* y - n LN2_HI is exact: both are multiples of the ulp of y or of
     * 2^-42, and the difference is below ln(2)/2 + a little */
    r = (y - (double)n * LN2_HI) + (yl - (double)n * LN2_LO);
    /* exp(r) - 1 - r, |r| <= 0.347 + a little: Taylor to r^13 */
    p = 1.0 / 6227020800.0;
    p = 1.0 / 479001600.0 + r * p;
    p = 1.0 / 39916800.0 + r * p;
    p = 1.0 / 3628800.0 + r * p;
    p = 1.0 / 362880.0 + r * p;
    p = 1.0 / 40320.0 + r * p;
    p = 1.0 / 5040.0 + r * p;
    p = 1.0 / 720.0 + r * p;
    p = 1.0 / 120.0 + r * p;
    p = 1.0 / 24.0 + r * p;
    p = 1.0 / 6.0 + r * p;
    p = 0.5 + r * p;
    e = 1.0 + (r + (r * r) * p);
    if (n > 1023) return e * 2.0 * pow2i(n - 1);
    if (n < -1021) return (e * pow2i(n + 1000)) * 0x1p-1000;
    return e * pow2i(n);
}

double ec__pow(double x, double y)
{
    if (y == 0.0 || x == 1.0) return 1.0;
    if (y == 1.0) return x;
    if (x != x || y != y) return x + y;
    if (x < 0.0) return (double)NAN;
    if (x == 0.0) return y > 0.0 ? 0.0 : (double)INFINITY;
    if (x - x != 0.0) return y > 0.0 ? x : 0.0; /* +inf */
    if (y - y != 0.0) /* y = +-inf */
        return (x < 1.0) == (y > 0.0) ? 0.0 : (double)INFINITY;
    {
        double lh, ll, ph, pl;
        log_pos(x, &lh, &ll);
        if (ec_fabs(y) > 0x1p990) /* beyond two_prod's range: y log x is */
            return (x < 1.0) == (y > 0.0) ? 0.0 : (double)INFINITY; /* huge */
        two_prod(y, lh, &ph, &pl);
        return exp_fin(ph, pl + y * ll);
    }
}
