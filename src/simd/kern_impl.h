/* SPDX-License-Identifier: MIT */
/*
 * The sampling kernels written once over a vector abstraction, included by
 * simd/sse41.c (4 lanes) and simd/avx2.c (8 lanes) after they define the
 * V* macros below. Each lane performs exactly the scalar reference's
 * operations in the same order (ec__sample_ty, ec__tf_eval and
 * ec__shade_ty in shade.h, the scalar kernels of simd/scalar.c):
 * truncation for floor, compare-and-blend for every clamp (never min/max,
 * whose choice on ties and signed zeros differs), no fused multiply-add,
 * correctly rounded division and square root. So every ISA gives the
 * scalar path's bits, which the tests check.
 *
 * Gathers read 32 bits at a byte offset (int32) from the volume:
 *   u16/i16: the voxel pair (i, i+1) of a row, low half first;
 *   u8:      rows in slice k read bytes [off, off+4) (a slice follows, so
 *            this stays inside the data), rows in slice k+1 read
 *            [off-2, off+2) (a slice precedes); the pair is taken from the
 *            right bytes;
 *   f32:     two gathers, at off and off+4.
 * ec__kern_select keeps volumes whose offsets exceed int32 on the scalar
 * kernels.
 *
 * Required macros: VF VI W, VF_SET1 VI_SET1 VF_ADD VF_SUB VF_MUL VF_DIV
 * VF_SQRT VF_AND VF_BLEND(a, b, m) (m ? b : a) VF_CMPGT VF_CMPLT VF_CMPNEQ (unordered: true) VF_MASK VF_CVT
 * VI_CVTT VI_MIN VI_MAX VI_SUB VI_CMPGT VI_BLEND(a, b, m) VI_MUL VI_ADD
 * VI_AND VI_OR VI_SRLI VI_SRAI VI_SLLI VI_CMPEQ VF_FROMBITS
 * VF_LOAD VF_STORE VI_LOAD VI_STORE VGATHER(base, off) VIOTA KNAME(x); optional
 * KSMALL(type) and VI_SRLV (per-lane logical right shift, AVX2).
 */

#include "volume.h"
#include "pyramid.h"
#include "tf.h"
#include "shade.h"
#include "classify.h"
#include "frame.h"
#include "gradient.h"

typedef struct kvec3 {
    VF x, y, z;
} kvec3;

EC_INLINE VF klerp(VF a, VF b, VF f)
{
    return VF_ADD(a, VF_MUL(f, VF_SUB(b, a)));
}

/* Lane pointers b + off[l], and 32-bit loads at p[l] + c assembled into
 * a vector: one offset extraction a lane for all the loads around it
 * (the reads of VGATHER(b, off + c), without extracting off + c again). */
EC_INLINE void klanes(const unsigned char *b, VI off,
                      const unsigned char *p[W])
{
    /* offsets are >= 0 (and below 2^31): read unsigned, they need no
     * sign extension */
    uint32_t o[W];
    int32_t l;
    VI_STORE(o, off);
    for (l = 0; l < W; l++) p[l] = b + o[l];
}

EC_INLINE __m128i kload4(const unsigned char *const *p, ptrdiff_t c)
{
    int32_t x0, x1, x2, x3;
    ec_memcpy(&x0, p[0] + c, 4);
    ec_memcpy(&x1, p[1] + c, 4);
    ec_memcpy(&x2, p[2] + c, 4);
    ec_memcpy(&x3, p[3] + c, 4);
    return _mm_insert_epi32(_mm_insert_epi32(_mm_insert_epi32(
               _mm_cvtsi32_si128(x0), x1, 1), x2, 2), x3, 3);
}

EC_INLINE VI kloadp(const unsigned char *const *p, ptrdiff_t c)
{
#if W == 8
    return _mm256_inserti128_si256(_mm256_castsi128_si256(kload4(p, c)),
                                   kload4(p + 4, c), 1);
#else
    return kload4(p, c);
#endif
}

/* min(trunc(u), n - 2) as in ec__cell */
EC_INLINE VI kcell(VF u, int32_t n)
{
    return VI_MIN(VI_CVTT(u), VI_SET1(n - 2));
}

/* The 8 corners c[x + 2y + 4z] of the cells of u and the fractions. */
EC_INLINE void kcorners(const ec_volume *v, const int32_t type, VF ux, VF uy,
                        VF uz, VF c[8], VF *fxo, VF *fyo, VF *fzo)
{
    const unsigned char *b = v->data;
    const int32_t row = (int32_t)v->row, sl = (int32_t)v->slice;
    VI ix = kcell(ux, v->n[0]), iy = kcell(uy, v->n[1]);
    VI iz = kcell(uz, v->n[2]);
    VF fx = VF_SUB(ux, VF_CVT(ix)), fy = VF_SUB(uy, VF_CVT(iy));
    VF fz = VF_SUB(uz, VF_CVT(iz));
    VI off = VI_ADD(VI_ADD(VI_MUL(ix, VI_SET1((int32_t)v->elem)),
                           VI_MUL(iy, VI_SET1(row))),
                    VI_MUL(iz, VI_SET1(sl)));
    VF c0, c1, c2, c3, c4, c5, c6, c7;
    const unsigned char *p[W];
    klanes(b, off, p);
    if (type == EC_U8) {
        const VI m8 = VI_SET1(0xff);
        VI g0 = kloadp(p, 0);
        VI g1 = kloadp(p, row);
        VI g2 = kloadp(p, sl - 2);
        VI g3 = kloadp(p, sl + row - 2);
        c0 = VF_CVT(VI_AND(g0, m8));
        c1 = VF_CVT(VI_AND(VI_SRLI(g0, 8), m8));
        c2 = VF_CVT(VI_AND(g1, m8));
        c3 = VF_CVT(VI_AND(VI_SRLI(g1, 8), m8));
        c4 = VF_CVT(VI_AND(VI_SRLI(g2, 16), m8));
        c5 = VF_CVT(VI_SRLI(g2, 24));
        c6 = VF_CVT(VI_AND(VI_SRLI(g3, 16), m8));
        c7 = VF_CVT(VI_SRLI(g3, 24));
    } else if (type == EC_U16 || type == EC_I16) {
        VI g0 = kloadp(p, 0);
        VI g1 = kloadp(p, row);
        VI g2 = kloadp(p, sl);
        VI g3 = kloadp(p, (ptrdiff_t)sl + row);
        if (type == EC_U16) {
            const VI m16 = VI_SET1(0xffff);
            c0 = VF_CVT(VI_AND(g0, m16));
            c1 = VF_CVT(VI_SRLI(g0, 16));
            c2 = VF_CVT(VI_AND(g1, m16));
            c3 = VF_CVT(VI_SRLI(g1, 16));
            c4 = VF_CVT(VI_AND(g2, m16));
            c5 = VF_CVT(VI_SRLI(g2, 16));
            c6 = VF_CVT(VI_AND(g3, m16));
            c7 = VF_CVT(VI_SRLI(g3, 16));
        } else {
            c0 = VF_CVT(VI_SRAI(VI_SLLI(g0, 16), 16));
            c1 = VF_CVT(VI_SRAI(g0, 16));
            c2 = VF_CVT(VI_SRAI(VI_SLLI(g1, 16), 16));
            c3 = VF_CVT(VI_SRAI(g1, 16));
            c4 = VF_CVT(VI_SRAI(VI_SLLI(g2, 16), 16));
            c5 = VF_CVT(VI_SRAI(g2, 16));
            c6 = VF_CVT(VI_SRAI(VI_SLLI(g3, 16), 16));
            c7 = VF_CVT(VI_SRAI(g3, 16));
        }
    } else {
        const ptrdiff_t o1 = row, o2 = sl, o3 = (ptrdiff_t)sl + row;
        c0 = VF_FROMBITS(kloadp(p, 0));
        c1 = VF_FROMBITS(kloadp(p, 4));
        c2 = VF_FROMBITS(kloadp(p, o1));
        c3 = VF_FROMBITS(kloadp(p, o1 + 4));
        c4 = VF_FROMBITS(kloadp(p, o2));
        c5 = VF_FROMBITS(kloadp(p, o2 + 4));
        c6 = VF_FROMBITS(kloadp(p, o3));
        c7 = VF_FROMBITS(kloadp(p, o3 + 4));
    }
    c[0] = c0; c[1] = c1; c[2] = c2; c[3] = c3;
    c[4] = c4; c[5] = c5; c[6] = c6; c[7] = c7;
    *fxo = fx;
    *fyo = fy;
    *fzo = fz;
}

EC_INLINE VF ktri(const ec_volume *v, const int32_t type, VF ux, VF uy,
                  VF uz)
{
    VF c[8], fx, fy, fz;
    kcorners(v, type, ux, uy, uz, c, &fx, &fy, &fz);
    {
        VF x00 = klerp(c[0], c[1], fx), x10 = klerp(c[2], c[3], fx);
        VF x01 = klerp(c[4], c[5], fx), x11 = klerp(c[6], c[7], fx);
        VF y0 = klerp(x00, x10, fy), y1 = klerp(x01, x11, fy);
        return klerp(y0, y1, fz);
    }
}

/* TF coordinate of values (ec__tf_x). */
EC_INLINE VF ktf_x(const ec__tfmap *t, VF val)
{
    const VF zero = VF_SET1(0.0f), xmax = VF_SET1(t->xmax);
    VF x = VF_MUL(VF_SUB(val, VF_SET1(t->lo)), VF_SET1(t->scale));
    x = VF_AND(VF_CMPGT(x, zero), x);          /* !(x > 0): +0 */
    return VF_BLEND(x, xmax, VF_CMPGT(x, xmax));
}

/* TF position at coordinate x (ec__tf_index): entry byte offset 16 * m
 * and weight w. */
EC_INLINE void ktf_pos(const ec__tfmap *t, VF x, VI *eoff, VF *w)
{
    VI m = VI_MIN(VI_CVTT(x), VI_SET1(t->m - 2));
    *w = VF_SUB(x, VF_CVT(m));
    *eoff = VI_SLLI(m, 4);
}

/* Channel 3 (opacity), as (1-w) e0 + w e1, from the pair table:
 * one 8-byte load a lane instead of two gathers. */
EC_INLINE VF ktf_alpha(const ec__tfmap *t, VI eoff, VF w)
{
    const unsigned char *a2 = (const unsigned char *)t->alpha2;
    uint32_t ao[W];
    int32_t g;
    __m128 e0[W / 4], e1[W / 4];
    /* eo = 16 m: the pair sits at float 2 m, byte 8 m = eo / 2 */
    VI_STORE(ao, VI_SRLI(eoff, 1));
    for (g = 0; g < W / 4; g++) {
        __m128 p01 = _mm_loadh_pi(_mm_loadl_pi(_mm_setzero_ps(),
                          (const __m64 *)(const void *)(a2 + ao[4 * g])),
                          (const __m64 *)(const void *)(a2 + ao[4 * g + 1]));
        __m128 p23 = _mm_loadh_pi(_mm_loadl_pi(_mm_setzero_ps(),
                          (const __m64 *)(const void *)(a2 + ao[4 * g + 2])),
                          (const __m64 *)(const void *)(a2 + ao[4 * g + 3]));
        e0[g] = _mm_shuffle_ps(p01, p23, _MM_SHUFFLE(2, 0, 2, 0));
        e1[g] = _mm_shuffle_ps(p01, p23, _MM_SHUFFLE(3, 1, 3, 1));
    }
    {
#if W == 8
        VF a0 = _mm256_set_m128(e0[1], e0[0]), a1 = _mm256_set_m128(e1[1], e1[0]);
#else
        VF a0 = e0[0], a1 = e1[0];
#endif
        return VF_ADD(VF_MUL(VF_SUB(VF_SET1(1.0f), w), a0), VF_MUL(w, a1));
    }
}

/* The colour channels of the interpolated entries, (1-w) e0 + w e1, from one 16-byte load of each entry per lane and 4x4 transposes
 * instead of six gathers. */
EC_INLINE void ktf_rgb(const ec__tfmap *t, VI eoff, VF w, VF col[3])
{
    const unsigned char *tb = (const unsigned char *)t->table;
    uint32_t eo[W];
    int32_t g;
    float wl[W];
    __m128 r[W / 4], gg[W / 4], b[W / 4];
    VI_STORE(eo, eoff);
    VF_STORE(wl, w);
    for (g = 0; g < W / 4; g++) {
        __m128 c[4];
        int q;
        for (q = 0; q < 4; q++) {
            const float *e = (const float *)(const void *)(tb + eo[4 * g + q]);
            __m128 wq = _mm_set1_ps(wl[4 * g + q]);
            c[q] = _mm_add_ps(_mm_mul_ps(_mm_sub_ps(_mm_set1_ps(1.0f), wq),
                                         _mm_loadu_ps(e)),
                              _mm_mul_ps(wq, _mm_loadu_ps(e + 4)));
        }
        _MM_TRANSPOSE4_PS(c[0], c[1], c[2], c[3]);
        r[g] = c[0];
        gg[g] = c[1];
        b[g] = c[2];
    }
#if W == 8
    col[0] = _mm256_set_m128(r[1], r[0]);
    col[1] = _mm256_set_m128(gg[1], gg[0]);
    col[2] = _mm256_set_m128(b[1], b[0]);
#else
    col[0] = r[0];
    col[1] = gg[0];
    col[2] = b[0];
#endif
}

/* Voxel coordinates of samples kk (as int32 lanes). */
EC_INLINE kvec3 kcoord(const ec__frame *fr, const ec__ray *r, VI kk, VF *t)
{
    kvec3 u;
    *t = VF_MUL(VF_CVT(kk), VF_SET1(fr->dt));
    u.x = VF_ADD(VF_SET1(r->ue[0]), VF_MUL(*t, VF_SET1(r->ud[0])));
    u.y = VF_ADD(VF_SET1(r->ue[1]), VF_MUL(*t, VF_SET1(r->ud[1])));
    u.z = VF_ADD(VF_SET1(r->ue[2]), VF_MUL(*t, VF_SET1(r->ud[2])));
    return u;
}

EC_INLINE uint32_t ksample_ty(const ec__frame *fr, const ec__ray *r,
                              int32_t k0, int32_t n, float *restrict tx,
                              float *restrict alpha, const int32_t type)
{
    int32_t i;
    uint32_t mask = 0;
    for (i = 0; i < n; i += W) {
        /* lanes past n repeat the last sample: inside the domain */
        VI kk = VI_MIN(VI_ADD(VI_SET1(k0 + i), VIOTA), VI_SET1(k0 + n - 1));
        VF t, x, w, a;
        VI eo;
        kvec3 u = kcoord(fr, r, kk, &t);
        x = ktf_x(&fr->tf, ktri(fr->vol, type, u.x, u.y, u.z));
        ktf_pos(&fr->tf, x, &eo, &w);
        VF_STORE(tx + i, x);
        a = ktf_alpha(&fr->tf, eo, w);
        VF_STORE(alpha + i, a);
        mask |= (uint32_t)VF_MASK(VF_CMPNEQ(a, VF_SET1(0.0f))) << i;
    }
    return mask & ((1u << n) - 1u);
}

/* c^e by squaring (ec__spec_pow in shade.h) for a small integer e. */
EC_INLINE VF kpow_int(VF c, int32_t n)
{
    VF r = VF_SET1(1.0f), b = c;
    while (n) {
        if (n & 1) r = VF_MUL(r, b);
        n >>= 1;
        if (n) b = VF_MUL(b, b);
    }
    return r;
}

/* SPEC 4 field gradient: six trilinear values. */
EC_INLINE void kgrad_field(const ec_volume *v, const int32_t type, kvec3 u,
                           VF g[3])
{
    const VF zero = VF_SET1(0.0f), one = VF_SET1(1.0f);
    int a;
    for (a = 0; a < 3; a++) {
        VF ua = a == 0 ? u.x : (a == 1 ? u.y : u.z);
        VF hi = VF_SET1((float)(v->n[a] - 1));
        VF p = VF_ADD(ua, one), s = VF_SUB(ua, one), fp, fq;
        p = VF_BLEND(p, hi, VF_CMPGT(p, hi));
        s = VF_BLEND(s, zero, VF_CMPLT(s, zero));
        if (a == 0) {
            fp = ktri(v, type, p, u.y, u.z);
            fq = ktri(v, type, s, u.y, u.z);
        } else if (a == 1) {
            fp = ktri(v, type, u.x, p, u.z);
            fq = ktri(v, type, u.x, s, u.z);
        } else {
            fp = ktri(v, type, u.x, u.y, p);
            fq = ktri(v, type, u.x, u.y, s);
        }
        g[a] = VF_DIV(VF_SUB(fp, fq), VF_SET1(2.0f * v->s[a]));
    }
}

/* SPEC 4 cell gradient (ec__grad_cell_c, lane by lane). */
EC_INLINE void kgrad_cell(const ec_volume *v, const int32_t type, kvec3 u,
                          VF g[3])
{
    VF c[8], fx, fy, fz;
    kcorners(v, type, u.x, u.y, u.z, c, &fx, &fy, &fz);
    g[0] = VF_DIV(klerp(klerp(VF_SUB(c[1], c[0]), VF_SUB(c[3], c[2]), fy),
                        klerp(VF_SUB(c[5], c[4]), VF_SUB(c[7], c[6]), fy), fz),
                  VF_SET1(v->s[0]));
    g[1] = VF_DIV(klerp(klerp(VF_SUB(c[2], c[0]), VF_SUB(c[3], c[1]), fx),
                        klerp(VF_SUB(c[6], c[4]), VF_SUB(c[7], c[5]), fx), fz),
                  VF_SET1(v->s[1]));
    g[2] = VF_DIV(klerp(klerp(VF_SUB(c[4], c[0]), VF_SUB(c[5], c[1]), fx),
                        klerp(VF_SUB(c[6], c[2]), VF_SUB(c[7], c[3]), fx), fy),
                  VF_SET1(v->s[2]));
}

/* The voxel pairs (x, x+1) at byte offsets off (x <= nx - 2 in every
 * lane) as floats. u8 reads 4 bytes from off, or from off - 2 for a pair
 * within the last 4 bytes of the data; 16-bit types read the pair itself;
 * f32 reads each voxel. No read leaves the data. */
EC_INLINE void kpair(const ec_volume *v, const int32_t type, VI off, VF *a,
                     VF *b)
{
    const unsigned char *base = v->data;
    if (type == EC_U8) {
        const int32_t end = (int32_t)((size_t)(v->n[0] - 1) * v->elem +
                                      (size_t)(v->n[1] - 1) * v->row +
                                      (size_t)(v->n[2] - 1) * v->slice) + 1;
        const VI m8 = VI_SET1(0xff);
        VI late = VI_CMPGT(off, VI_SET1(end - 4));
        VI g = VGATHER(base, VI_SUB(off, VI_AND(late, VI_SET1(2))));
        g = VI_BLEND(g, VI_SRLI(g, 16), late);
        *a = VF_CVT(VI_AND(g, m8));
        *b = VF_CVT(VI_AND(VI_SRLI(g, 8), m8));
    } else if (type == EC_U16) {
        VI g = VGATHER(base, off);
        *a = VF_CVT(VI_AND(g, VI_SET1(0xffff)));
        *b = VF_CVT(VI_SRLI(g, 16));
    } else if (type == EC_I16) {
        VI g = VGATHER(base, off);
        *a = VF_CVT(VI_SRAI(VI_SLLI(g, 16), 16));
        *b = VF_CVT(VI_SRAI(g, 16));
    } else {
        *a = VF_FROMBITS(VGATHER(base, off));
        *b = VF_FROMBITS(VGATHER(base, VI_ADD(off, VI_SET1(4))));
    }
}

EC_INLINE VF klerp8(const VF c[8], VF fx, VF fy, VF fz)
{
    VF x00 = klerp(c[0], c[1], fx), x10 = klerp(c[2], c[3], fx);
    VF x01 = klerp(c[4], c[5], fx), x11 = klerp(c[6], c[7], fx);
    return klerp(klerp(x00, x10, fy), klerp(x01, x11, fy), fz);
}

/* The two values of the voxel pairs g of a 16-bit type (low half first) */
EC_INLINE void kpair16(VI g, const int32_t type, VF *a, VF *b)
{
    if (type == EC_U16) {
        *a = VF_CVT(VI_AND(g, VI_SET1(0xffff)));
        *b = VF_CVT(VI_SRLI(g, 16));
    } else {
        *a = VF_CVT(VI_SRAI(VI_SLLI(g, 16), 16));
        *b = VF_CVT(VI_SRAI(g, 16));
    }
}

/* kpair's voxel pairs at p[l] + c, for the 16-bit types and f32. */
EC_INLINE void kpairp(const unsigned char *const *p, const int32_t type,
                      ptrdiff_t c, VF *a, VF *b)
{
    if (type == EC_U16 || type == EC_I16) {
        kpair16(kloadp(p, c), type, a, b);
    } else {
        *a = VF_FROMBITS(kloadp(p, c));
        *b = VF_FROMBITS(kloadp(p, c + 4));
    }
}

/* The 4 voxels x-1 .. x+2 of a 16-bit row at p[l] + c, one 8-byte load
 * a lane: lo holds the pairs (x-1, x), hi the pairs (x+1, x+2), lane by
 * lane, as kloadp(p, c) and kloadp(p, c + 4) would. */
EC_INLINE void krow4(const unsigned char *const *p, ptrdiff_t c, VI *lo,
                     VI *hi)
{
#define KQ(l) _mm_loadl_epi64((const __m128i *)(const void *)(p[l] + c))
#define KQH(a, l) _mm_castpd_si128(_mm_loadh_pd(_mm_castsi128_pd(a), \
                      (const double *)(const void *)(p[l] + c)))
    __m128i a01 = KQH(KQ(0), 1), a23 = KQH(KQ(2), 3);
#if W == 8
    __m128i a45 = KQH(KQ(4), 5), a67 = KQH(KQ(6), 7);
    /* [l0 l1 | l4 l5] and [l2 l3 | l6 l7], two dwords a lane */
    __m256 y0 = _mm256_castsi256_ps(_mm256_inserti128_si256(
        _mm256_castsi128_si256(a01), a45, 1));
    __m256 y1 = _mm256_castsi256_ps(_mm256_inserti128_si256(
        _mm256_castsi128_si256(a23), a67, 1));
    *lo = _mm256_castps_si256(_mm256_shuffle_ps(y0, y1, _MM_SHUFFLE(2, 0, 2, 0)));
    *hi = _mm256_castps_si256(_mm256_shuffle_ps(y0, y1, _MM_SHUFFLE(3, 1, 3, 1)));
#else
    __m128 y0 = _mm_castsi128_ps(a01), y1 = _mm_castsi128_ps(a23);
    *lo = _mm_castps_si128(_mm_shuffle_ps(y0, y1, _MM_SHUFFLE(2, 0, 2, 0)));
    *hi = _mm_castps_si128(_mm_shuffle_ps(y0, y1, _MM_SHUFFLE(3, 1, 3, 1)));
#endif
#undef KQ
#undef KQH
}

/* The end of the voxel gradient, shared by both read paths: D_y and D_z
 * at the corners from the corner values c and the pairs (x, x+1) of the
 * rows one below (ym, zm) and two above (yp, zp) the cell along y (for
 * each z index) and z (for each y index), then the three interpolations
 * and divisions. */
EC_INLINE void kgrad_voxel_end(const ec_volume *v, const VF c[8],
                               const VF dx[8], VF ym[2][2], VF yp[2][2],
                               VF zm[2][2], VF zp[2][2], VF fx, VF fy,
                               VF fz, VF g[3])
{
    VF dy[8], dz[8];
    int i;
    for (i = 0; i < 2; i++) {
        dy[4 * i] = VF_SUB(c[2 + 4 * i], ym[i][0]);
        dy[1 + 4 * i] = VF_SUB(c[3 + 4 * i], ym[i][1]);
        dy[2 + 4 * i] = VF_SUB(yp[i][0], c[4 * i]);
        dy[3 + 4 * i] = VF_SUB(yp[i][1], c[1 + 4 * i]);
        dz[2 * i] = VF_SUB(c[2 * i + 4], zm[i][0]);
        dz[1 + 2 * i] = VF_SUB(c[2 * i + 5], zm[i][1]);
        dz[2 * i + 4] = VF_SUB(zp[i][0], c[2 * i]);
        dz[2 * i + 5] = VF_SUB(zp[i][1], c[2 * i + 1]);
    }
    g[0] = VF_DIV(klerp8(dx, fx, fy, fz), VF_SET1(2.0f * v->s[0]));
    g[1] = VF_DIV(klerp8(dy, fx, fy, fz), VF_SET1(2.0f * v->s[1]));
    g[2] = VF_DIV(klerp8(dz, fx, fy, fz), VF_SET1(2.0f * v->s[2]));
}

/* The voxel gradient of kgrad_voxel for lanes whose cells are all at
 * least one voxel inside on every axis (no clamping): every voxel is at a
 * fixed offset from the cell's first corner, read at the lane pointers.
 * Each centre row x-1 .. x+2 is two pairs, which also give the corners.
 * Not for u8 (its pair reads need kpair's end-of-data rule). */
EC_INLINE void kgrad_voxel_in(const ec_volume *v, const int32_t type,
                              const unsigned char *const *p, VF fx, VF fy,
                              VF fz, VF g[3])
{
    const ptrdiff_t e = (ptrdiff_t)v->elem, row = (ptrdiff_t)v->row;
    const ptrdiff_t sl = (ptrdiff_t)v->slice;
    VF c[8], dx[8], ym[2][2], yp[2][2], zm[2][2], zp[2][2];
    int b, cc, i;
    for (cc = 0; cc < 2; cc++)
        for (b = 0; b < 2; b++) {
            const ptrdiff_t yz = b * row + cc * sl;
            VF lm, rp;
            int q = 2 * b + 4 * cc;
            if (type == EC_U16 || type == EC_I16) {
                VI lo, hi;
                krow4(p, yz - e, &lo, &hi);
                kpair16(lo, type, &lm, &c[q]);
                kpair16(hi, type, &c[q + 1], &rp);
            } else {
                kpairp(p, type, yz - e, &lm, &c[q]);
                kpairp(p, type, yz + e, &c[q + 1], &rp);
            }
            dx[q] = VF_SUB(c[q + 1], lm);
            dx[q + 1] = VF_SUB(rp, c[q]);
        }
    for (i = 0; i < 2; i++) {
        kpairp(p, type, i * sl - row, &ym[i][0], &ym[i][1]);
        kpairp(p, type, i * sl + 2 * row, &yp[i][0], &yp[i][1]);
        kpairp(p, type, i * row - sl, &zm[i][0], &zm[i][1]);
        kpairp(p, type, i * row + 2 * sl, &zp[i][0], &zp[i][1]);
    }
    kgrad_voxel_end(v, c, dx, ym, yp, zm, zp, fx, fy, fz, g);
}

/* SPEC 4 voxel gradient (ec__grad_voxel_ty, lane by lane): 20 pair reads
 * cover the 32 voxels, the differences are exact float subtractions of the
 * converted voxels, as in the scalar code. */
EC_INLINE void kgrad_voxel(const ec_volume *v, const int32_t type, kvec3 u,
                           VF g[3])
{
    const VI e = VI_SET1((int32_t)v->elem), row = VI_SET1((int32_t)v->row);
    const VI sl = VI_SET1((int32_t)v->slice), one = VI_SET1(1);
    const VI zero = VI_SET1(0);
    VI ix = kcell(u.x, v->n[0]), iy = kcell(u.y, v->n[1]);
    VI iz = kcell(u.z, v->n[2]);
    VF fx = VF_SUB(u.x, VF_CVT(ix)), fy = VF_SUB(u.y, VF_CVT(iy));
    VF fz = VF_SUB(u.z, VF_CVT(iz));
    VI ox0 = VI_MUL(ix, e);
    VI oxm = VI_MUL(VI_MAX(VI_SUB(ix, one), zero), e);
    VI oxr = VI_MUL(VI_MIN(VI_ADD(ix, one), VI_SET1(v->n[0] - 2)), e);
    VI oy[2], oz[2], oym, oyp, ozm, ozp;
    VF c[8], dx[8], ym[2][2], yp[2][2], zm[2][2], zp[2][2];
    int b, cc, i;
    if (type != EC_U8) {
        /* 1 <= i and i + 2 <= n - 1 on every axis, in every lane */
        VI in = VI_AND(VI_AND(VI_CMPGT(ix, zero), VI_CMPGT(VI_SET1(v->n[0] - 2), ix)),
                       VI_AND(VI_CMPGT(iy, zero), VI_CMPGT(VI_SET1(v->n[1] - 2), iy)));
        in = VI_AND(in, VI_AND(VI_CMPGT(iz, zero),
                               VI_CMPGT(VI_SET1(v->n[2] - 2), iz)));
        if (VF_MASK(VF_FROMBITS(in)) == (1 << W) - 1) {
            const unsigned char *p[W];
            klanes(v->data, VI_ADD(VI_ADD(ox0, VI_MUL(iy, row)),
                                   VI_MUL(iz, sl)), p);
            kgrad_voxel_in(v, type, p, fx, fy, fz, g);
            return;
        }
    }
    oy[0] = VI_MUL(iy, row);
    oy[1] = VI_ADD(oy[0], row);
    oz[0] = VI_MUL(iz, sl);
    oz[1] = VI_ADD(oz[0], sl);
    oym = VI_MUL(VI_MAX(VI_SUB(iy, one), zero), row);
    oyp = VI_MUL(VI_MIN(VI_ADD(iy, VI_SET1(2)), VI_SET1(v->n[1] - 1)), row);
    ozm = VI_MUL(VI_MAX(VI_SUB(iz, one), zero), sl);
    ozp = VI_MUL(VI_MIN(VI_ADD(iz, VI_SET1(2)), VI_SET1(v->n[2] - 1)), sl);
    for (cc = 0; cc < 2; cc++)
        for (b = 0; b < 2; b++) {
            VI yz = VI_ADD(oy[b], oz[cc]);
            VF lm, l1, r0, rp;
            int q = 2 * b + 4 * cc;
            kpair(v, type, VI_ADD(ox0, yz), &c[q], &c[q + 1]);
            kpair(v, type, VI_ADD(oxm, yz), &lm, &l1);
            kpair(v, type, VI_ADD(oxr, yz), &r0, &rp);
            (void)l1;
            (void)r0;
            dx[q] = VF_SUB(c[q + 1], lm);
            dx[q + 1] = VF_SUB(rp, c[q]);
        }
    for (i = 0; i < 2; i++) {
        kpair(v, type, VI_ADD(VI_ADD(ox0, oym), oz[i]), &ym[i][0], &ym[i][1]);
        kpair(v, type, VI_ADD(VI_ADD(ox0, oyp), oz[i]), &yp[i][0], &yp[i][1]);
        kpair(v, type, VI_ADD(VI_ADD(ox0, oy[i]), ozm), &zm[i][0], &zm[i][1]);
        kpair(v, type, VI_ADD(VI_ADD(ox0, oy[i]), ozp), &zp[i][0], &zp[i][1]);
    }
    kgrad_voxel_end(v, c, dx, ym, yp, zm, zp, fx, fy, fz, g);
}

/* Lanes j .. j+W-1 of a slot table row: 8 slots, one permute in AVX2;
 * element by element in 4-lane vectors. */
EC_INLINE VF kslot_row(const float *row, const int32_t *slot)
{
#if W == 8
    return _mm256_permutevar8x32_ps(_mm256_loadu_ps(row),
                                    VI_LOAD(slot));
#else
    return _mm_setr_ps(row[slot[0]], row[slot[1]], row[slot[2]],
                       row[slot[3]]);
#endif
}

/* Voxel-space eyes (in u) and directions (in rd) of lanes j ..; */
EC_INLINE void kslots(const ec__shadeq *q, int32_t j, kvec3 *u, VF rd[3])
{
    u->x = kslot_row(q->ue[0], q->slot + j);
    u->y = kslot_row(q->ue[1], q->slot + j);
    u->z = kslot_row(q->ue[2], q->slot + j);
    rd[0] = kslot_row(q->ud[0], q->slot + j);
    rd[1] = kslot_row(q->ud[1], q->slot + j);
    rd[2] = kslot_row(q->ud[2], q->slot + j);
}

/* Unit world directions of lanes j .. */
EC_INLINE void kslot_dir(const ec__shadeq *q, int32_t j, VF rd[3])
{
    rd[0] = kslot_row(q->d[0], q->slot + j);
    rd[1] = kslot_row(q->d[1], q->slot + j);
    rd[2] = kslot_row(q->d[2], q->slot + j);
}

/* The gradient is taken first, while only the lanes' positions are live;
 * the directions, the TF colour and t (for the attenuation) are read
 * after it. */
EC_INLINE void kshade_ty(const ec__frame *fr, const ec__shadeq *qu,
                         float *rgb, const int32_t type)
{
    const ec_volume *v = fr->vol;
    const ec__shade *sh = &fr->shade;
    const int32_t m = qu->n, mode = fr->gradient, on = sh->on;
    const int32_t ipow = sh->ipow >= 0, att = sh->att;
    int32_t j;
    for (j = 0; j < m; j += W) {
        int32_t q;
        VF w, col[3], g[3];
        VI eo;
        if (on) {
            kvec3 u;
            VF rd[3], t;
            /* the lanes' own rays (kcoord's operations) */
            kslots(qu, j, &u, rd);
            t = VF_MUL(VF_CVT(VI_LOAD(qu->k + j)), VF_SET1(fr->dt));
            u.x = VF_ADD(u.x, VF_MUL(t, rd[0]));
            u.y = VF_ADD(u.y, VF_MUL(t, rd[1]));
            u.z = VF_ADD(u.z, VF_MUL(t, rd[2]));
            if (mode == EC_GRADIENT_VOXEL) kgrad_voxel(v, type, u, g);
            else if (mode == EC_GRADIENT_CELL) kgrad_cell(v, type, u, g);
            else kgrad_field(v, type, u, g);
        }
        ktf_pos(&fr->tf, VF_LOAD(qu->x + j), &eo, &w);
        ktf_rgb(&fr->tf, eo, w, col);
        if (on) {
            VF rd[3], gg, pos, c, f, spec, f0;
            const VF zero = VF_SET1(0.0f), one = VF_SET1(1.0f);
            int a;
            kslot_dir(qu, j, rd);
            gg = VF_ADD(VF_ADD(VF_MUL(g[0], g[0]), VF_MUL(g[1], g[1])),
                        VF_MUL(g[2], g[2]));
            pos = VF_CMPGT(gg, zero);
            c = VF_ADD(VF_ADD(VF_MUL(g[0], rd[0]), VF_MUL(g[1], rd[1])),
                       VF_MUL(g[2], rd[2]));
            c = VF_AND(VF_FROMBITS(VI_SET1(0x7fffffff)), c);   /* fabsf */
            c = VF_DIV(c, VF_SQRT(gg));
            f = VF_ADD(VF_SET1(sh->ka), VF_MUL(VF_SET1(sh->kd), c));
            if (ipow) {
                spec = kpow_int(c, sh->ipow);
            } else {
                float cs[W];
                VF_STORE(cs, c);
                for (q = 0; q < W; q++) cs[q] = ec_powf(cs[q], sh->shininess);
                spec = VF_LOAD(cs);
            }
            spec = VF_MUL(VF_SET1(sh->ks), spec);
            f0 = VF_SET1(sh->ka + sh->kd);
            for (a = 0; a < 3; a++)
                col[a] = VF_BLEND(VF_MUL(col[a], f0),
                                  VF_ADD(VF_MUL(col[a], f), spec), pos);
            if (att) {
                VF t = VF_MUL(VF_CVT(VI_LOAD(qu->k + j)), VF_SET1(fr->dt));
                VF den = VF_ADD(VF_ADD(one, VF_MUL(VF_SET1(sh->k1), t)),
                                VF_MUL(VF_MUL(VF_SET1(sh->k2), t), t));
                VF at = VF_DIV(one, den);
                for (a = 0; a < 3; a++) col[a] = VF_MUL(col[a], at);
            }
        }
        VF_STORE(rgb + j, col[0]);
        VF_STORE(rgb + EC__BATCH + j, col[1]);
        VF_STORE(rgb + 2 * EC__BATCH + j, col[2]);
    }
}

/* The mask of the lanes of samples kk whose cell (kcoord and kcell, the
 * sampler's operations) is not transparent: their bit in the block-major
 * transparency words (classify.h), from shifts and masks of a
 * power-of-two leaf size sh. */
EC_INLINE uint32_t kcells_opaque(const ec__frame *fr, const ec__ray *r,
                                 VI kk, int32_t sh, const uint64_t *bits,
                                 const int one_word)
{
    const int32_t *nb = fr->pyr->nb[0];
    const VI bm = VI_SET1((1 << sh) - 1);
    VF t;
    kvec3 u = kcoord(fr, r, kk, &t);
    VI cx = kcell(u.x, fr->n[0]), cy = kcell(u.y, fr->n[1]);
    VI cz = kcell(u.z, fr->n[2]);
    /* cells are >= 0 in the domain: shifts are floor divisions */
    VI blk = VI_ADD(VI_SRLI(cx, sh),
                    VI_MUL(VI_SET1(nb[0]),
                           VI_ADD(VI_SRLI(cy, sh),
                                  VI_MUL(VI_SET1(nb[1]), VI_SRLI(cz, sh)))));
    VI bit = VI_ADD(VI_AND(cx, bm),
                    VI_ADD(VI_SLLI(VI_AND(cy, bm), sh),
                           VI_SLLI(VI_AND(cz, bm), 2 * sh)));
    /* one_word: leaves of at most 4^3 cells, a block's bits in one word */
    VI word = one_word ? blk : VI_ADD(VI_MUL(blk, VI_SET1(fr->cls->wpb)),
                                      VI_SRLI(bit, 6));
    VI bpos = one_word ? bit : VI_AND(bit, VI_SET1(63));
    uint32_t wo[W];
    VI_STORE(wo, word);
#ifdef VI_SRLV
    {
        /* the usual case: every lane's bit is in the word of the first
         * or of the last lane; both are read once and the bits are taken
         * with per-lane shifts, or not at all when both words are all
         * transparent */
        VI in0 = VI_CMPEQ(word, VI_SET1((int32_t)wo[0]));
        VI in1 = VI_CMPEQ(word, VI_SET1((int32_t)wo[W - 1]));
        if (VF_MASK(VF_FROMBITS(VI_OR(in0, in1))) == (1 << W) - 1) {
            const uint64_t a0 = bits[wo[0]], a1 = bits[wo[W - 1]];
            if ((a0 & a1) == ~(uint64_t)0) return 0;
            VI lo = VI_BLEND(VI_SET1((int32_t)(uint32_t)a1),
                             VI_SET1((int32_t)(uint32_t)a0), in0);
            VI hi = VI_BLEND(VI_SET1((int32_t)(uint32_t)(a1 >> 32)),
                             VI_SET1((int32_t)(uint32_t)(a0 >> 32)), in0);
            VI half = VI_BLEND(lo, hi, VI_CMPGT(bpos, VI_SET1(31)));
            VI b = VI_AND(VI_SRLV(half, VI_AND(bpos, VI_SET1(31))),
                          VI_SET1(1));
            return (uint32_t)VF_MASK(VF_FROMBITS(VI_CMPEQ(b, VI_SET1(0))));
        }
    }
#endif
#if defined(VI_SRLV) && W == 8
    {
        /* any words: each lane's own word, shifted by its bit in 64-bit
         * lanes */
        const __m256i one = _mm256_set1_epi64x(1), z = _mm256_setzero_si256();
        __m256i q0 = _mm256_set_epi64x((long long)bits[wo[3]], (long long)bits[wo[2]],
                                       (long long)bits[wo[1]], (long long)bits[wo[0]]);
        __m256i q1 = _mm256_set_epi64x((long long)bits[wo[7]], (long long)bits[wo[6]],
                                       (long long)bits[wo[5]], (long long)bits[wo[4]]);
        __m256i s0 = _mm256_cvtepu32_epi64(_mm256_castsi256_si128(bpos));
        __m256i s1 = _mm256_cvtepu32_epi64(_mm256_extracti128_si256(bpos, 1));
        q0 = _mm256_cmpeq_epi64(_mm256_and_si256(_mm256_srlv_epi64(q0, s0), one), z);
        q1 = _mm256_cmpeq_epi64(_mm256_and_si256(_mm256_srlv_epi64(q1, s1), one), z);
        return (uint32_t)_mm256_movemask_pd(_mm256_castsi256_pd(q0)) |
               (uint32_t)_mm256_movemask_pd(_mm256_castsi256_pd(q1)) << 4;
    }
#elif defined(VI_SRLV) && W == 4
    {
        const __m128i one = _mm_set1_epi64x(1), z = _mm_setzero_si128();
        __m128i q0 = _mm_set_epi64x((long long)bits[wo[1]], (long long)bits[wo[0]]);
        __m128i q1 = _mm_set_epi64x((long long)bits[wo[3]], (long long)bits[wo[2]]);
        __m128i s0 = _mm_cvtepu32_epi64(bpos);
        __m128i s1 = _mm_cvtepu32_epi64(_mm_srli_si128(bpos, 8));
        q0 = _mm_cmpeq_epi64(_mm_and_si128(_mm_srlv_epi64(q0, s0), one), z);
        q1 = _mm_cmpeq_epi64(_mm_and_si128(_mm_srlv_epi64(q1, s1), one), z);
        return (uint32_t)_mm_movemask_pd(_mm_castsi128_pd(q0)) |
               (uint32_t)_mm_movemask_pd(_mm_castsi128_pd(q1)) << 2;
    }
#else
    {
        uint32_t bo[W], mask = 0;
        int32_t l;
        VI_STORE(bo, bpos);
        for (l = 0; l < W; l++)
            mask |= (uint32_t)(~(bits[wo[l]] >> bo[l]) & 1u) << l;
        return mask;
    }
#endif
}

/* ec__kern.opaque_cells: W samples a step, up to the first with a cell
 * that is not transparent. Lanes past n repeat sample n-1, so the lowest
 * set bit is below n. */
EC_INLINE int32_t kcells_run(const ec__frame *fr, const ec__ray *r,
                              int32_t k0, int32_t n, int32_t sh,
                              const uint64_t *bits, const int one_word)
{
    const VI last = VI_SET1(k0 + n - 1);
    VI kk = VI_ADD(VI_SET1(k0), VIOTA);
    int32_t i;
    for (i = 0; i < n; i += W) {
        uint32_t m = kcells_opaque(fr, r, VI_MIN(kk, last), sh, bits,
                                   one_word);
        if (m) return i + ec__lowest_bit(m);
        kk = VI_ADD(kk, VI_SET1(W));
    }
    return n;
}

static int32_t KNAME(opaque_cells)(const ec__frame *fr, const ec__ray *r,
                                   int32_t k0, int32_t n)
{
    const int32_t sh = fr->leaf_shift;
    const uint64_t *bits = fr->cls->cell_t;
    if (sh < 0) return ec__opaque_cells_scalar(fr, r, k0, n);
    /* the default leaf size 4 with its shifts as constants */
    if (sh == 2) return kcells_run(fr, r, k0, n, 2, bits, 1);
    if (sh < 2) return kcells_run(fr, r, k0, n, sh, bits, 1);
    return kcells_run(fr, r, k0, n, sh, bits, 0);
}

/* KSMALL(type), when defined, names narrower kernels that take batches of
 * at most W/2 samples (the same bits, fewer idle lanes). */
#ifdef KSMALL
#define KSMALL_OK(count) ((count) <= W / 2)
#else
#define KSMALL_OK(count) 0
#define KSMALL(type) ((const ec__kern *)0)
#endif

#define KDEFINE(name, type)                                                \
    static uint32_t KNAME(sample_##name)(const ec__frame *fr,              \
                                         const ec__ray *r, int32_t k0,     \
                                         int32_t n, float *tx,             \
                                         float *alpha)                     \
    {                                                                      \
        if (KSMALL_OK(n)) return KSMALL(type)->sample(fr, r, k0, n, tx,    \
                                                      alpha);              \
        return ksample_ty(fr, r, k0, n, tx, alpha, type);                  \
    }                                                                      \
    static void KNAME(shade_##name)(const ec__frame *fr,                  \
                                    const ec__shadeq *q, float *rgb)       \
    {                                                                      \
        if (KSMALL_OK(q->n)) {                                             \
            KSMALL(type)->shade(fr, q, rgb);                               \
            return;                                                        \
        }                                                                  \
        kshade_ty(fr, q, rgb, type);                                       \
    }
KDEFINE(u8, EC_U8)
KDEFINE(u16, EC_U16)
KDEFINE(i16, EC_I16)
KDEFINE(f32, EC_F32)
#undef KDEFINE

static const ec__kern KNAME(table)[4] = {
    {KNAME(sample_u8), KNAME(shade_u8), KNAME(opaque_cells)},
    {KNAME(sample_u16), KNAME(shade_u16), KNAME(opaque_cells)},
    {KNAME(sample_i16), KNAME(shade_i16), KNAME(opaque_cells)},
    {KNAME(sample_f32), KNAME(shade_f32), KNAME(opaque_cells)}
};
