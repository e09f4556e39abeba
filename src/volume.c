/* SPDX-License-Identifier: MIT */
/*
 * Volume upload and trilinear interpolation (SPEC 1).
 *
 * A copied volume is packed (x fastest) in its own scalar type; a borrowed
 * one keeps the caller's strides. Voxels are read through ec__voxel, which
 * converts to float exactly, so both layouts give the same samples.
 */
#include "volume.h"
#include "ctx.h"

void ec_volume_desc_init_size(ec_volume_desc *desc, size_t size)
{
    ec_volume_desc d;
    ec_memset(&d, 0, sizeof d);
    d.struct_size = sizeof d;
    d.type = EC_I16;
    d.spacing[0] = d.spacing[1] = d.spacing[2] = 1.0f;
    ec__init_copy(desc, size, &d, sizeof d);
}

static size_t elem_size(int32_t type)
{
    switch (type) {
    case EC_U8: return 1;
    case EC_U16: case EC_I16: return 2;
    case EC_F32: return 4;
    default: return 0;
    }
}

/* Scans the voxels: value range, and for f32 finiteness and magnitude. */
static ec_status scan(ec_ctx *ctx, ec_volume *v)
{
    int32_t i, j, k;
    float lo = FLT_MAX, hi = -FLT_MAX;
    for (k = 0; k < v->n[2]; k++)
        for (j = 0; j < v->n[1]; j++)
            for (i = 0; i < v->n[0]; i++) {
                float x = ec__voxel(v, i, j, k);
                if (v->type == EC_F32) {
                    if (x != x || x - x != 0.0f)
                        return EC_CTX_FAIL(ctx, EC_ENONFINITE,
                            "volume: non-finite f32 value at voxel (%d, %d, %d)",
                            (int)i, (int)j, (int)k);
                    if (ec_fabsf(x) > EC_F32_MAX_ABS)
                        return EC_CTX_FAIL(ctx, EC_EINVAL,
                            "volume: |value| > %g at voxel (%d, %d, %d)",
                            (double)EC_F32_MAX_ABS, (int)i, (int)j, (int)k);
                }
                if (x < lo) lo = x;
                if (x > hi) hi = x;
            }
    v->vmin = lo;
    v->vmax = hi;
    return EC_OK;
}

ec_status ec_volume_create(ec_ctx *ctx, const ec_volume_desc *desc,
                           ec_volume **out)
{
    ec_volume_desc d;
    ec_volume *v;
    size_t elem, row, slice, bytes, n;
    ec_status st;
    int a;
    if (out) *out = NULL;
    if (!ctx) return EC_EINVAL;
    if (!desc || !out)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "volume: NULL argument");
    if (desc->struct_size < sizeof(size_t))
        return EC_CTX_FAIL(ctx, EC_EINVAL, "volume: struct_size not set");
    ec_volume_desc_init(&d);
    n = desc->struct_size < sizeof d ? desc->struct_size : sizeof d;
    ec_memcpy(&d, desc, n);
    if (!d.data) return EC_CTX_FAIL(ctx, EC_EINVAL, "volume: data is NULL");
    elem = elem_size(d.type);
    if (!elem)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "volume: unknown scalar type %d",
                           (int)d.type);
    if (d.nx < 2 || d.ny < 2 || d.nz < 2)
        return EC_CTX_FAIL(ctx, EC_EINVAL,
                           "volume: dims %dx%dx%d, each must be >= 2",
                           (int)d.nx, (int)d.ny, (int)d.nz);
    if (d.nx > ctx->max_dim || d.ny > ctx->max_dim || d.nz > ctx->max_dim)
        return EC_CTX_FAIL(ctx, EC_EOVERFLOW,
                           "volume: dims %dx%dx%d exceed max_dim %d",
                           (int)d.nx, (int)d.ny, (int)d.nz, (int)ctx->max_dim);
    for (a = 0; a < 3; a++) {
        float s = d.spacing[a], o = d.origin[a];
        if (s != s || s - s != 0.0f || o != o || o - o != 0.0f)
            return EC_CTX_FAIL(ctx, EC_ENONFINITE,
                               "volume: non-finite spacing or origin");
        if (!(s >= EC_SPACING_MIN && s <= EC_SPACING_MAX))
            return EC_CTX_FAIL(ctx, EC_EINVAL,
                               "volume: spacing %g outside [%g, %g] mm",
                               (double)s, (double)EC_SPACING_MIN,
                               (double)EC_SPACING_MAX);
        if (ec_fabsf(o) > EC_ORIGIN_MAX_ABS)
            return EC_CTX_FAIL(ctx, EC_EINVAL,
                               "volume: |origin| %g > 1e7 mm", (double)o);
    }
    /* packed sizes, checked */
    if (!ec__mul_ok((size_t)d.nx, elem, &row) ||
        !ec__mul_ok(row, (size_t)d.ny, &slice) ||
        !ec__mul_ok(slice, (size_t)d.nz, &bytes))
        return EC_CTX_FAIL(ctx, EC_EOVERFLOW, "volume: size overflows size_t");
    if (ctx->max_volume_bytes && (uint64_t)bytes > ctx->max_volume_bytes)
        return EC_CTX_FAIL(ctx, EC_EOVERFLOW,
                           "volume: %zu bytes exceed max_volume_bytes", bytes);
    if (d.row_stride == 0) d.row_stride = row;
    if (d.slice_stride == 0) {
        if (!ec__mul_ok(d.row_stride, (size_t)d.ny, &d.slice_stride))
            return EC_CTX_FAIL(ctx, EC_EOVERFLOW, "volume: stride overflow");
    }
    if (d.row_stride < row)
        return EC_CTX_FAIL(ctx, EC_EINVAL,
                           "volume: row stride %zu < row size %zu",
                           d.row_stride, row);
    {
        size_t need;
        if (!ec__mul_ok(d.row_stride, (size_t)d.ny, &need) ||
            d.slice_stride < need)
            return EC_CTX_FAIL(ctx, EC_EINVAL,
                               "volume: slice stride %zu < %zu rows",
                               d.slice_stride, (size_t)d.ny);
        if (!ec__mul_ok(d.slice_stride, (size_t)d.nz, &need))
            return EC_CTX_FAIL(ctx, EC_EOVERFLOW, "volume: extent overflow");
    }
    if ((d.flags & EC_VOLUME_BORROW) &&
        (((uintptr_t)d.data % elem) != 0 || d.row_stride % elem != 0 ||
         d.slice_stride % elem != 0))
        return EC_CTX_FAIL(ctx, EC_EINVAL,
                           "volume: borrowed data or strides not aligned to "
                           "the %zu-byte element", elem);
    if (d.flags & ~(uint32_t)EC_VOLUME_BORROW)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "volume: unknown flags 0x%x",
                           (unsigned)d.flags);

    v = (ec_volume *)ec__calloc(ctx, 1, sizeof *v);
    if (!v) return EC_CTX_FAIL(ctx, EC_ENOMEM, "volume: out of memory");
    v->ctx = ctx;
    v->n[0] = d.nx; v->n[1] = d.ny; v->n[2] = d.nz;
    v->type = d.type;
    v->elem = elem;
    for (a = 0; a < 3; a++) {
        v->s[a] = d.spacing[a];
        v->o[a] = d.origin[a];
    }
    if (d.flags & EC_VOLUME_BORROW) {
        v->data = (const unsigned char *)d.data;
        v->row = d.row_stride;
        v->slice = d.slice_stride;
    } else {
        unsigned char *dst = (unsigned char *)ec__alloc(ctx, bytes);
        const unsigned char *src = (const unsigned char *)d.data;
        int32_t j, k;
        if (!dst) {
            ec__free(ctx, v);
            return EC_CTX_FAIL(ctx, EC_ENOMEM,
                               "volume: out of memory for %zu bytes", bytes);
        }
        for (k = 0; k < d.nz; k++)
            for (j = 0; j < d.ny; j++)
                ec_memcpy(dst + (size_t)k * slice + (size_t)j * row,
                          src + (size_t)k * d.slice_stride +
                              (size_t)j * d.row_stride,
                          row);
        v->owned = dst;
        v->data = dst;
        v->row = row;
        v->slice = slice;
    }
    st = scan(ctx, v);
    if (st != EC_OK) {
        ec__free(ctx, v->owned);
        ec__free(ctx, v);
        return st;
    }
    *out = v;
    return EC_OK;
}

ec_status ec_volume_destroy(ec_volume *v)
{
    int32_t n;
    if (!v) return EC_OK;
    n = ec__count_get(&v->users);
    if (n != 0)
        return EC_CTX_FAIL(v->ctx, EC_EBADSTATE,
                           "volume_destroy: %d pyramid%s still use%s it",
                           (int)n, n == 1 ? "" : "s", n == 1 ? "s" : "");
    ec__free(v->ctx, v->owned);
    ec__free(v->ctx, v);
    return EC_OK;
}

float ec__trilinear(const ec_volume *v, const float u[3])
{
    return ec__sample(v, u[0], u[1], u[2]);
}
