/* SPDX-License-Identifier: MIT */
/*
 * The libc and libm functions the core uses, in one place, so that a
 * freestanding port replaces this file alone.
 */
#ifndef EC_DEPS_H
#define EC_DEPS_H

#include <string.h>
#include <math.h>
#include <float.h>
#include <stdarg.h>
#include <stdio.h>   /* vsnprintf only: the library never prints */
#include <stdlib.h>

#define ec_memcpy memcpy
#define ec_memset memset
#define ec_sqrtf sqrtf
#define ec_powf powf
#define ec_pow pow
#define ec_tan tan
#define ec_vsnprintf vsnprintf

#endif /* EC_DEPS_H */
