/* SPDX-License-Identifier: MIT */
/*
 * The kernel table: the sampling kernels of one instruction set and voxel
 * type that ec__march calls through ec__frame.kern, and the functions
 * that return the tables: the scalar and nearest ones (simd/scalar.c),
 * the SIMD ones (simd/sse41.c, simd/avx2.c, simd/avx2x4.c) and the
 * selection for an ISA and a volume (simd/dispatch.c). Included by
 * frame.h, which defines the frame, the ray and the shading queue the
 * kernels take.
 */
#ifndef EC_SIMD_KERN_H
#define EC_SIMD_KERN_H

#include "internal.h"

struct ec__frame;
struct ec__ray;
struct ec__shadeq;

/* Sampling kernels of one instruction set and scalar type. Each computes,
 * lane by lane, exactly the scalar reference's operations (SPEC 1, 2, 4),
 * so every ISA gives the same bits. */
typedef struct ec__kern {
    /* TF coordinate (ec__tf_x of the interpolated value) and corrected
     * opacity of samples k0 .. k0+n-1 (1 <= n <= EC__BATCH_MAX, all
     * inside the domain): tx[i], alpha[i]; returns the mask of the
     * non-empty ones (bit i: alpha[i] != 0). */
    uint32_t (*sample)(const struct ec__frame *fr, const struct ec__ray *r,
                       int32_t k0, int32_t n, float *tx, float *alpha);
    /* Colour of the q->n queued samples (1 <= n <= EC__BATCH, lanes up
     * to EC__BATCH filled): TF colour at q->x[j], shaded when
     * fr->shade.on with the gradient fr->gradient; rgb[c * EC__BATCH + j]. */
    void (*shade)(const struct ec__frame *fr, const struct ec__shadeq *q,
                  float *rgb);
    /* Of the samples k0 .. k0+n-1 (n >= 1, all inside the domain), the
     * index i (0 <= i < n) of the first whose cell is not transparent
     * (its cell bit is 0), n if every one lies in a transparent cell (all
     * empty, Lemma 1). Needs fr->cls->cell_t. The same result on every
     * ISA. */
    int32_t (*opaque_cells)(const struct ec__frame *fr,
                            const struct ec__ray *r, int32_t k0, int32_t n);
} ec__kern;

/* The kernels for isa (EC_ISA_SCALAR/SSE41/AVX2/NEON) and a volume
 * (simd/dispatch.c); the scalar
 * ones when the ISA is not built in or the volume's byte offsets exceed
 * the 32-bit range of the gathers. */
const ec__kern *ec__kern_select(int32_t isa, const ec_volume *v);
/* The scalar kernels of a voxel type (simd/scalar.c). */
const ec__kern *ec__kern_scalar(int32_t type);
/* Scalar kernels of nearest interpolation (EC_INTERP_NEAREST). */
const ec__kern *ec__kern_nearest(int32_t type);
/* opaque_cells of every kernel table: scalar, from the classification's
 * per-axis tables (any leaf size); the SIMD kernels call it for leaf
 * sizes that are not powers of two. */
int32_t ec__opaque_cells_scalar(const struct ec__frame *fr,
                                const struct ec__ray *r, int32_t k0,
                                int32_t n);
/* The SIMD kernels (simd/sse41.c, simd/avx2.c, simd/avx2x4.c on x86;
 * simd/neon.c on AArch64). */
#if EC_HAVE_SIMD && defined(EC_SIMD_X86)
const ec__kern *ec__kern_sse41(int32_t type);
const ec__kern *ec__kern_avx2(int32_t type);
const ec__kern *ec__kern_avx2x4(int32_t type);
#endif
#if EC_HAVE_SIMD && defined(EC_SIMD_NEON)
const ec__kern *ec__kern_neon(int32_t type);
#endif

#endif /* EC_SIMD_KERN_H */
