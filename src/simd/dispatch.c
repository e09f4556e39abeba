/* SPDX-License-Identifier: MIT */
/*
 * Kernel selection: picks the sampling kernels of an instruction set for
 * a volume. Only calls the kernels' accessors, so it is built without ISA
 * flags and in SIMD=0 builds too (then it always returns the scalar ones).
 */
#include "frame.h"
#include "volume.h"

const ec__kern *ec__kern_select(int32_t isa, const ec_volume *v)
{
#if EC_HAVE_SIMD
    /* the gathers take 32-bit byte offsets (plus one slice and row) */
    double last = (double)(v->n[0] - 1) * (double)v->elem +
                  (double)(v->n[1] - 1) * (double)v->row +
                  (double)(v->n[2] - 1) * (double)v->slice;
    if (last + 8.0 < 2147483647.0) {
#if defined(EC_SIMD_X86)
        if (isa == EC_ISA_AVX2) return ec__kern_avx2(v->type);
        if (isa == EC_ISA_SSE41) return ec__kern_sse41(v->type);
#elif defined(EC_SIMD_NEON)
        if (isa == EC_ISA_NEON) return ec__kern_neon(v->type);
#endif
    }
#else
    (void)isa;
#endif
    return ec__kern_scalar(v->type);
}
