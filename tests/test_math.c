/* SPDX-License-Identifier: MIT */
/*
 * The library's own elementary functions (src/ec_math.c): within a few
 * ulps of the C library's on the ranges the renderer uses and beyond,
 * the special values, and tan(fov/2) and the opacity correction rounded
 * to float as the C library's give them (make musl-gate checks that they
 * are the same bits on glibc and musl).
 */
#include "ec_test.h"
#include "ec_math.h"
#include <float.h>

/* distance in ulps between two finite doubles of one sign */
static double ulps(double a, double b)
{
    double d = fabs(a - b), m = fabs(b);
    int e;
    if (a == b) return 0.0;
    if (m < DBL_MIN) m = DBL_MIN;
    frexp(m, &e);
    return d / ldexp(1.0, e - 53);
}

static uint64_t rng = 0x9e3779b97f4a7c15u;
static double u01(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) * (1.0 / 9007199254740992.0);
}

static void test_tan_sin(void **state)
{
    double worst_t = 0.0, worst_s = 0.0;
    int32_t i;
    (void)state;
    for (i = 0; i < 400000; i++) {
        /* the camera's range (0, pi/2) densely, then |x| up to 1000 */
        double x = i < 300000 ? u01() * 1.5707963267948966
                              : (u01() - 0.5) * 2000.0;
        double t = ulps(ec__tan(x), tan(x)), s = ulps(ec__sin(x), sin(x));
        if (t > worst_t) worst_t = t;
        if (s > worst_s && fabs(sin(x)) > 1e-3) worst_s = s;
    }
    assert_true(worst_t <= 4.0);
    assert_true(worst_s <= 4.0);
    /* every float fov of whole and tenth degrees: the same float
     * tan(fov/2) as the C library's */
    for (i = 1; i < 1800; i++) {
        float fov = (float)i / 10.0f;
        double x = (double)fov * 3.14159265358979323846 / 360.0;
        assert_true((float)ec__tan(x) == (float)tan(x));
    }
    assert_true(ec__tan(0.0) == 0.0 && ec__sin(0.0) == 0.0);
    assert_true(ec__tan(1e-300) == 1e-300);
    assert_true(ec__sin(-1e-20) == -1e-20);
    assert_true(isnan(ec__tan(NAN)) && isnan(ec__sin(INFINITY)));
    assert_true(isnan(ec__sin(1e30))); /* outside the domain */
    assert_true(ec__tan(1.5707963267948966) > 1e15);
}

static void test_atan(void **state)
{
    double worst = 0.0;
    int32_t i;
    (void)state;
    for (i = 0; i < 400000; i++) {
        double x = i < 200000 ? u01() * 3.0 : ldexp(u01() + 0.5, (int)(u01() * 200) - 100);
        double e;
        if (i & 1) x = -x;
        e = ulps(ec__atan(x), atan(x));
        if (e > worst) worst = e;
    }
    assert_true(worst <= 4.0);
    assert_true(ec__atan(0.0) == 0.0);
    assert_true(ec__atan(1e-200) == 1e-200);
    assert_true(ec__atan(INFINITY) == atan(INFINITY));
    assert_true(ec__atan(-1e300) == -atan(1e300));
    assert_true(isnan(ec__atan(NAN)));
    assert_true(ulps(ec__atan(1.0), 0.78539816339744831) <= 1.0);
}

static void test_pow(void **state)
{
    double worst = 0.0;
    int32_t i, same = 0, n = 0;
    (void)state;
    for (i = 0; i < 400000; i++) {
        double x = u01(), y = u01() * 64.0, e;
        if (i % 4 == 3) x = ldexp(u01() + 0.5, -(int)(u01() * 1000));
        if (i % 5 == 4) y = u01() * 0.01;
        e = ulps(ec__pow(x, y), pow(x, y));
        if (pow(x, y) >= DBL_MIN && e > worst) worst = e;
    }
    assert_true(worst <= 4.0);
    /* large |y log x|: y log x is kept in two doubles */
    for (i = 0; i < 100000; i++) {
        double x = ldexp(u01() + 0.5, -(int)(u01() * 60)), y = u01() * 700.0 / 42.0;
        double e = ulps(ec__pow(x, y), pow(x, y));
        if (pow(x, y) >= DBL_MIN) assert_true(e <= 4.0);
        x = 1.0 + u01() * 0.001;
        y = u01() * 600000.0;
        assert_true(ulps(ec__pow(x, y), pow(x, y)) <= 4.0);
    }
    /* the opacity correction of src/tf.c on float opacities: the same
     * float as the C library's pow gives, but for a rare rounding */
    for (i = 0; i < 200000; i++) {
        float a = (float)u01();
        double e = 0.05 + u01() * 4.0;
        float c0 = (float)(1.0 - ec__pow(1.0 - a, e));
        float c1 = (float)(1.0 - pow(1.0 - a, e));
        n++;
        same += c0 == c1;
        assert_true(fabsf(c0 - c1) <= 4.0f * FLT_EPSILON * fabsf(c1) + FLT_MIN);
    }
    assert_true(same >= n - n / 1000);
    assert_true(ec__pow(0.3, 1.0) == 0.3);
    assert_true(ec__pow(0.3, 0.0) == 1.0 && ec__pow(0.0, 0.0) == 1.0);
    assert_true(ec__pow(0.0, 2.5) == 0.0);
    assert_true(ec__pow(1.0, 1e300) == 1.0);
    assert_true(ec__pow(0.5, 2000.0) == 0.0);
    assert_true(ec__pow(0.5, 1074.0) == ldexp(1.0, -1074));
    assert_true(ulps(ec__pow(0.5, 1060.5), pow(0.5, 1060.5)) <= 8.0);
    assert_true(ulps(ec__pow(0.9, 7.5), pow(0.9, 7.5)) <= 4.0);
    assert_true(ulps(ec__pow(2.0, 10.0), 1024.0) <= 2.0);
    assert_true(isinf(ec__pow(2.0, 1e4)));
    assert_true(isnan(ec__pow(-0.5, 2.0)) && isnan(ec__pow(NAN, 2.0)));
    assert_true(ulps(ec__pow(0.25, 0.5), 0.5) <= 2.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tan_sin),
        cmocka_unit_test(test_atan),
        cmocka_unit_test(test_pow),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
