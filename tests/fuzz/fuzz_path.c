/* SPDX-License-Identifier: MIT */
/*
 * libFuzzer target for the camera-path text reader (`make fuzz`): each
 * input is written to a file and read with ec_io_read_path (options from a
 * hash of the input: defaults, a small max_records, an allocator that may
 * fail). The reader must return a status, and a message on failure; on
 * success n is within 0..max_records and every number is finite. The first
 * cameras then go to a 1x1 renderer of a tiny volume, which must render
 * each or refuse it with EC_EINVAL / EC_ENONFINITE and a message, the
 * status ec_render_check gives for it.
 */
#include "fuzz_text.h" /* first: it sets _POSIX_C_SOURCE */

#include <math.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define MAX_RENDERED 4

/* A 2x2x2 u8 volume whose every voxel is opaque, and its 1x1 renderer. */
static ec_render *tiny_renderer(void)
{
    static ec_render *r;
    static uint8_t vox[8] = {10, 200, 30, 90, 255, 0, 120, 60};
    ec_ctx *ctx = NULL;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_volume_desc vd;
    ec_render_desc rd;
    float nodes[10] = {0.0f, 1, 0.5f, 0.2f, 0.3f, 255.0f, 0.2f, 0.5f, 1, 0.9f};
    if (r) return r;
    ec_volume_desc_init(&vd);
    vd.nx = vd.ny = vd.nz = 2;
    vd.type = EC_U8;
    vd.spacing[0] = vd.spacing[1] = vd.spacing[2] = 1.0f;
    vd.data = vox;
    ec_render_desc_init(&rd);
    rd.width = rd.height = 1;
    if (ec_ctx_create(NULL, &ctx) != EC_OK ||
        ec_volume_create(ctx, &vd, &vol) != EC_OK ||
        ec_pyramid_build(ctx, vol, 0, &pyr) != EC_OK ||
        ec_tf_create_from_nodes(ctx, nodes, 2, 16, 0.0f, &tf) != EC_OK ||
        ec_render_create(ctx, pyr, &rd, &r) != EC_OK ||
        ec_render_set_tf(r, tf) != EC_OK)
        abort();
    ec_tf_destroy(tf);
    return r;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[96], msg[256];
    uint64_t h = fz_hash(data, size);
    ec_io_read_options o;
    fz_alloc a;
    float *cams = NULL;
    int32_t n = -1, i;
    ec_status st;
    int custom;

    if (!fz_write_input("path", data, size, path, sizeof path)) return 0;
    fz_options(h, &o, &a, &custom);
    msg[0] = '\0';
    st = ec_io_read_path(path, &o, &cams, &n, msg, sizeof msg);
    unlink(path);
    CHECK(st >= EC_OK && st <= EC_ETHREAD);
    if (st != EC_OK) {
        CHECK(msg[0] != '\0');
        CHECK(a.live == 0);
        return 0;
    }
    CHECK(n >= 0);
    CHECK(o.max_records <= 0 || n <= o.max_records);
    CHECK(n == 0 || cams != NULL);
    for (i = 0; i < 9 * n; i++) CHECK(isfinite(cams[i]));

    for (i = 0; i < n && i < MAX_RENDERED; i++) {
        ec_render *r = tiny_renderer();
        ec_camera cam;
        ec_settings s;
        memcpy(cam.eye, cams + 9 * i, sizeof cam.eye);
        memcpy(cam.forward, cams + 9 * i + 3, sizeof cam.forward);
        memcpy(cam.up, cams + 9 * i + 6, sizeof cam.up);
        cam.fov_deg = 60.0f;
        ec_settings_init(&s);
        /* far eyes need a coarse step (the 2^24 samples a ray limit) */
        s.step = 8.0f;
        s.method = (int32_t)((h >> (8 + 3 * i)) % EC_N_METHODS);
        if (s.method == EC_DISTANCE) s.method = EC_BRUTE;
        st = ec_render_check(r, &cam, &s);
        CHECK(ec_render_run(r, &cam, &s, NULL, NULL, NULL) == st);
        CHECK(st == EC_OK || st == EC_EINVAL || st == EC_ENONFINITE);
        if (st != EC_OK) CHECK(ec_render_last_error(r)[0] != '\0');
    }
    ec_io_free(&o, cams);
    CHECK(a.live == 0);
    return 0;
}
