/* SPDX-License-Identifier: MIT */
/* Common includes for the cmocka test binaries. */
#ifndef EC_TEST_H
#define EC_TEST_H

#define _POSIX_C_SOURCE 200809L
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "endocast.h"
#include "internal.h"

#endif
