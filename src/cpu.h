/* SPDX-License-Identifier: MIT */
/*
 * The rendering threads' FPU mode (cpu.c).
 */
#ifndef EC_CPU_H
#define EC_CPU_H

#include "internal.h"

/* cpu.c: flush-to-zero / denormals-are-zero for the rendering threads. */
uint32_t ec__fpu_enter(void);
void ec__fpu_leave(uint32_t saved);

#endif /* EC_CPU_H */
