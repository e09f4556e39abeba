/* SPDX-License-Identifier: MIT */
/*
 * One frame of the bronchus phantom (the first camera of its fly-through)
 * for tests/cross/count.sh, which counts the AArch64 instructions that
 * frame executes under qemu-user:
 *   count DIR ISA METHOD SIZE
 * DIR holds bronchus.nrrd/.tf/.path (endocast-phantom); one thread, a
 * SIZE x SIZE frame of RGBA and depth. Prints the rays and samples of the
 * frame on stderr (stdout is not used).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "endocast.h"
#include "ec_io.h"

static int fail(const char *what, const char *msg)
{
    fprintf(stderr, "count: %s: %s\n", what, msg);
    return 1;
}

int main(int argc, char **argv)
{
    char p[1024], msg[256];
    ec_io_volume iov;
    ec_volume_desc vd;
    ec_ctx *ctx = NULL;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render *R = NULL;
    ec_render_desc rd;
    ec_settings st;
    ec_frame_stats fs;
    ec_camera cam;
    float *nodes = NULL, *cams = NULL;
    int32_t nn = 0, nc = 0, isa, m, a, size;
    if (argc != 5) return fail("usage", "count DIR ISA METHOD SIZE");
    size = atoi(argv[4]);
    if (ec_isa_from_name(argv[2], &isa) != EC_OK) return fail("isa", argv[2]);
    if (ec_method_from_name(argv[3], &m) != EC_OK) return fail("method", argv[3]);
    if (ec_ctx_create(NULL, &ctx) != EC_OK) return fail("ctx", "create");
    snprintf(p, sizeof p, "%s/bronchus.nrrd", argv[1]);
    if (ec_io_read_nrrd(p, NULL, &iov, msg, sizeof msg) != EC_OK) return fail(p, msg);
    snprintf(p, sizeof p, "%s/bronchus.tf", argv[1]);
    if (ec_io_read_tf(p, NULL, &nodes, &nn, msg, sizeof msg) != EC_OK) return fail(p, msg);
    snprintf(p, sizeof p, "%s/bronchus.path", argv[1]);
    if (ec_io_read_path(p, NULL, &cams, &nc, msg, sizeof msg) != EC_OK || nc < 1)
        return fail(p, msg);
    ec_io_volume_desc(&iov, 1, &vd);
    if (ec_volume_create(ctx, &vd, &vol) != EC_OK ||
        ec_pyramid_build(ctx, vol, 0, &pyr) != EC_OK ||
        ec_tf_create_from_nodes(ctx, nodes, nn, 0, 0.0f, &tf) != EC_OK)
        return fail("scene", ec_ctx_last_error(ctx));
    ec_render_desc_init(&rd);
    rd.width = rd.height = size;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
    rd.n_threads = 1;
    if (ec_render_create(ctx, pyr, &rd, &R) != EC_OK || ec_render_set_tf(R, tf) != EC_OK)
        return fail("renderer", ec_ctx_last_error(ctx));
    for (a = 0; a < 3; a++) {
        cam.eye[a] = cams[a];
        cam.forward[a] = cams[3 + a];
        cam.up[a] = cams[6 + a];
    }
    cam.fov_deg = 90.0f;
    ec_settings_init(&st);
    st.isa = isa;
    st.method = m;
    memset(&fs, 0, sizeof fs);
    fs.struct_size = sizeof fs;
    if (ec_render_run(R, &cam, &st, NULL, NULL, &fs) != EC_OK)
        return fail("render", ec_render_last_error(R));
    fprintf(stderr, "frame: isa %s method %s rays %llu samples %llu\n",
            ec_isa_name(fs.isa), ec_method_name(m), (unsigned long long)fs.rays,
            (unsigned long long)fs.samples);
    ec_render_destroy(R);
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    ec_io_volume_free(&iov);
    ec_io_free(NULL, nodes);
    ec_io_free(NULL, cams);
    ec_ctx_destroy(ctx);
    return 0;
}
