/* SPDX-License-Identifier: MIT */
/*
 * render_one: the README's "API in a dozen lines" as a complete program to
 * copy from. It makes a 64^3 int16 CT-like volume in memory (an air-filled
 * tube along z, closed at its far end, in soft tissue), builds the min/max
 * pyramid, sets a transfer function, renders one 128x128 frame from inside
 * the tube with the default (progressive) method, prints each level from
 * the level callback, and checks every status. Writes no file.
 *   cc -std=c99 render_one.c $(pkg-config --cflags --libs endocast) -lm
 */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include <endocast.h>

/* Stops at the first failed call, with the library's message. */
#define CHECK(call, why) do { ec_status s_ = (call); if (s_ != EC_OK) {    \
        fprintf(stderr, "render_one: %s failed: %s: %s\n", #call,         \
                ec_status_str(s_), (why));                                \
        goto done; } } while (0)

/* Called after each progressive level; return non-zero to stop early. */
static int32_t on_level(void *user, const ec_level_info *info)
{
    ++*(int *)user;
    printf("level %d (interval %d): %" PRIu64 " rays, %.3f ms\n",
           info->level, info->interval, info->stats.rays, info->stats.ms);
    return 0;
}

int main(void)
{
    enum { N = 64, W = 128, H = 128 };
    ec_ctx *ctx = NULL;  ec_volume *vol = NULL;  ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;    ec_render *r = NULL;
    ec_volume_desc vd;   ec_render_desc rd;   ec_frame_stats st = {0};
    int levels = 0, rc = 1, i, j, k;
    int16_t *voxels = malloc(sizeof *voxels * N * N * N);
    /* value r g b a: air transparent, soft tissue opaque and pink */
    static const float nodes[] = {-1024, 0, 0, 0, 0, -700, 0, 0, 0, 0,
        -450, .9f, .6f, .5f, .6f, 200, 1, .9f, .8f, 1};
    ec_camera cam = {{32, 32, 4}, {.2f, .1f, 1}, {0, 1, 0}, 90}; /* world mm */
    if (!voxels) { fprintf(stderr, "render_one: out of memory\n"); return 1; }
    /* 1 mm voxels: air (-1000 HU) within 16 mm of the z axis up to z = 52
     * mm, soft tissue (+40 HU) elsewhere, with a 1 mm partial-volume edge */
    for (k = 0; k < N; k++)
        for (j = 0; j < N; j++)
            for (i = 0; i < N; i++) {
                double d = fmax(hypot(i - 31.5, j - 31.5) - 16.0, k - 52.0);
                double t = fmin(fmax(d + 0.5, 0.0), 1.0);
                voxels[i + N * (j + N * k)] = (int16_t)lround(-1000 + 1040 * t);
            }

    CHECK(ec_ctx_create(NULL, &ctx), "no ctx to tell"); /* NULL: libc malloc */
    ec_volume_desc_init(&vd);
    vd.nx = vd.ny = vd.nz = N;  vd.type = EC_I16;  vd.data = voxels;
    vd.spacing[0] = vd.spacing[1] = vd.spacing[2] = 1.0f;
    CHECK(ec_volume_create(ctx, &vd, &vol), ec_ctx_last_error(ctx)); /* copy */
    CHECK(ec_pyramid_build(ctx, vol, 4, &pyr), ec_ctx_last_error(ctx));
    CHECK(ec_tf_create_from_nodes(ctx, nodes, 4, 4096, 0, &tf),
          ec_ctx_last_error(ctx));
    ec_render_desc_init(&rd);                   /* 1 thread */
    rd.width = W;  rd.height = H;  rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
    CHECK(ec_render_create(ctx, pyr, &rd, &r), ec_ctx_last_error(ctx));
    CHECK(ec_render_set_tf(r, tf), ec_render_last_error(r)); /* TF copied */
    st.struct_size = sizeof st;
    /* settings NULL: the defaults, the progressive method among them */
    CHECK(ec_render_run(r, &cam, NULL, on_level, &levels, &st),
          ec_render_last_error(r));
    {   /* the outputs stay valid until the next run or destroy */
        const float *rgba = ec_render_output(r, EC_OUT_RGBA);
        const float *depth = ec_render_output(r, EC_OUT_DEPTH);
        size_t c = (size_t)(H / 2) * W + W / 2;     /* the centre pixel */
        printf("frame: %d levels, %.3f ms; centre alpha %.3f, depth %.1f mm\n",
               st.n_levels, st.ms, rgba[4 * c + 3], depth[c]);
        if (levels != st.n_levels || !(rgba[4 * c + 3] > 0.5f)) {
            fprintf(stderr, "render_one: %s\n", levels != st.n_levels ?
                    "a level not seen" : "the centre ray missed the wall");
            goto done;
        }
    }
    rc = 0;
done: /* each object before the one it uses (EC_EBADSTATE otherwise) */
    if (ec_render_destroy(r) || ec_pyramid_destroy(pyr) ||
        ec_volume_destroy(vol)) {
        fprintf(stderr, "render_one: an object destroyed while in use\n");
        rc = 1;
    }
    ec_tf_destroy(tf);  ec_ctx_destroy(ctx);  free(voxels);
    return rc;
}
