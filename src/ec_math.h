/* SPDX-License-Identifier: MIT */
/*
 * The library's own elementary functions (ec_math.c): the same bits with
 * every C library. Accurate to a few ulps of a double.
 */
#ifndef EC_MATH_H
#define EC_MATH_H

#include "internal.h"

/* |x| <= 2^19 (NaN beyond; the library calls them in [0, pi/2]) */
double ec__tan(double x);
double ec__sin(double x);
double ec__atan(double x);
/* x^y for x >= 0 (NaN for x < 0) */
double ec__pow(double x, double y);

#endif /* EC_MATH_H */
