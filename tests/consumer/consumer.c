/* SPDX-License-Identifier: MIT */
/*
 * An outside program built against an installed endocast (pkg-config or
 * CMake's find_package, static or shared, by `make install-check`): renders
 * one frame of a small sphere and checks that its centre pixel is hit and
 * that the library's version is the header's.
 */
#include <stdio.h>
#include <stdlib.h>

#include <endocast.h>
#include <ec_io.h>

int main(void)
{
    enum { N = 24 };
    static unsigned char v[N * N * N];
    static const float nodes[] = {0, 0, 0, 0, 0, 100, 0, 0, 0, 0,
                                  200, 1, 1, 1, 1};
    ec_ctx *ctx = NULL;
    ec_volume_desc vd;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render *r = NULL;
    ec_render_desc rd;
    ec_camera cam = {{11.5f, 11.5f, -20.0f}, {0, 0, 1}, {0, 1, 0}, 40.0f};
    const float *rgba;
    int i, j, k;
    for (k = 0; k < N; k++)
        for (j = 0; j < N; j++)
            for (i = 0; i < N; i++) {
                double x = i - 11.5, y = j - 11.5, z = k - 11.5;
                v[i + N * (j + N * k)] = x * x + y * y + z * z < 64.0 ? 220 : 0;
            }
    if (ec_version_number() != EC_VERSION_NUMBER) {
        fprintf(stderr, "consumer: library %u, header %u\n",
                (unsigned)ec_version_number(), (unsigned)EC_VERSION_NUMBER);
        return 1;
    }
    ec_volume_desc_init(&vd);
    vd.nx = vd.ny = vd.nz = N;
    vd.type = EC_U8;
    vd.spacing[0] = vd.spacing[1] = vd.spacing[2] = 1.0f;
    vd.data = v;
    ec_render_desc_init(&rd);
    rd.width = rd.height = 16;
    if (ec_ctx_create(NULL, &ctx) || ec_volume_create(ctx, &vd, &vol) ||
        ec_pyramid_build(ctx, vol, 0, &pyr) ||
        ec_tf_create_from_nodes(ctx, nodes, 3, 0, 0.0f, &tf) ||
        ec_render_create(ctx, pyr, &rd, &r) || ec_render_set_tf(r, tf) ||
        ec_render_run(r, &cam, NULL, NULL, NULL, NULL)) {
        fprintf(stderr, "consumer: %s\n", ec_ctx_last_error(ctx));
        return 1;
    }
    rgba = ec_render_output(r, EC_OUT_RGBA);
    if (!(rgba[4 * (8 * 16 + 8) + 3] > 0.9f)) {
        fprintf(stderr, "consumer: centre pixel not hit\n");
        return 1;
    }
    printf("consumer: endocast %s, io features 0x%x, centre alpha %.3f\n",
           ec_version_string(), (unsigned)ec_io_features(),
           (double)rgba[4 * (8 * 16 + 8) + 3]);
    ec_render_destroy(r);
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    ec_ctx_destroy(ctx);
    return 0;
}
