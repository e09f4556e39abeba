/* SPDX-License-Identifier: MIT */
/*
 * The start buffer of EC_PROGRESSIVE (src/startbuf.c) against its claim:
 * for every pixel, no sample of the ray before the start it gives (the
 * first k with t_k at or after the bound; none at all where the bound is
 * +inf) lies in a cell of a leaf block that is not transparent. Random
 * volumes of tubes, shells and points, leaf sizes 2..8, eyes inside,
 * outside and far away, fields of view from narrow to wide; every sample
 * of every ray is placed with the renderer's own float operations and its
 * cell's block looked up. The images themselves are compared with brute
 * force in test_lossless.
 */
#include "ec_test.h"
#include "frame.h"
#include "classify.h"
#include "pyramid.h"
#include "volume.h"

static uint64_t rs;
static uint32_t rnd(void)
{
    rs = rs * 6364136223846793005ull + 1442695040888963407ull;
    return (uint32_t)(rs >> 33);
}
static double ru(void) { return (double)rnd() / 4294967296.0; }

typedef struct tally {
    int64_t rays, certified, samples_passed, frames, valid, bad;
} tally;

/* One frame: returns after checking every pixel's certificate. */
static void check_frame(ec_render *r, const ec_camera *cam, int32_t w,
                        int32_t h, tally *tl)
{
    ec_settings st;
    const ec__frame *fr;
    int32_t x, y;
    ec_settings_init(&st);
    assert_int_equal(ec_render_run(r, cam, &st, NULL, NULL, NULL), EC_OK);
    fr = ec__render_frame(r);
    tl->frames++;
    if (!fr->sb_valid) return;
    tl->valid++;
    for (y = 0; y < h; y++)
        for (x = 0; x < w; x++) {
            const float t = fr->sb[(size_t)y * (size_t)w + (size_t)x];
            const int32_t *nb = fr->pyr->nb[0];
            ec__ray ray;
            int32_t ks, k;
            ec__ray_setup(fr, x, y, &ray);
            ec__ray_exit(fr, &ray);
            ks = t < INFINITY ? ec__first_k_at_or_after(fr, (double)t) : ray.k_out;
            if (ks > ray.k_out) ks = ray.k_out;
            tl->rays++;
            if (ks > ray.k_in) {
                tl->certified++;
                tl->samples_passed += ks - ray.k_in;
            }
            for (k = ray.k_in; k < ks; k++) {
                const float tk = ec__sample_t(fr, k);
                int32_t c[3], a;
                size_t b;
                for (a = 0; a < 3; a++)
                    c[a] = ec__cell(ray.ue[a] + tk * ray.ud[a], fr->n[a]) /
                           fr->leaf;
                b = (size_t)c[0] + (size_t)nb[0] *
                    ((size_t)c[1] + (size_t)nb[1] * (size_t)c[2]);
                if (!fr->cls->blk_t[b]) {
                    if (tl->bad++ < 5)
                        print_message("pixel (%d,%d): start %d (t %.9g) passes "
                                      "sample %d in block (%d,%d,%d), not "
                                      "transparent\n", (int)x, (int)y, (int)ks,
                                      (double)t, (int)k, (int)c[0], (int)c[1],
                                      (int)c[2]);
                    break;
                }
            }
        }
}

/* Air (0) with walls (200) around random tubes along z, shells and
 * points; TF transparent below 100. */
static void scene(ec_ctx *ctx, tally *tl, int32_t it)
{
    int32_t n[3], leaf, i, x, y, z, w, h, f;
    size_t nv;
    uint8_t *vox;
    float sp[3], nodes[15];
    ec_volume_desc vd;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render_desc rd;
    ec_render *r = NULL;
    double cx, cy, rad;
    static const int32_t leaves[5] = {2, 3, 4, 4, 8};
    /* a lumen wider than two leaf blocks, so that the eye's block can be
     * transparent */
    leaf = leaves[rnd() % 5];
    rad = 2.0 * leaf + 2.0 + ru() * 4.0;
    for (i = 0; i < 3; i++) {
        n[i] = (i < 2 ? 2 * (int32_t)rad + 14 : 12) + (int32_t)(rnd() % 24);
        sp[i] = (float)(0.5 + ru());
    }
    nv = (size_t)n[0] * n[1] * n[2];
    vox = malloc(nv);
    assert_non_null(vox);
    cx = n[0] * 0.5 + (ru() - 0.5) * 2.0;
    cy = n[1] * 0.5 + (ru() - 0.5) * 2.0;
    for (z = 0; z < n[2]; z++)
        for (y = 0; y < n[1]; y++)
            for (x = 0; x < n[0]; x++) {
                /* a tube that bends with z, its wall one voxel thick,
                 * and a few points inside it */
                double bx = cx + 3.0 * sin(z * 0.2 + it), by = cy;
                double d = sqrt((x - bx) * (x - bx) + (y - by) * (y - by));
                uint8_t v = fabs(d - rad) < 0.8 || d > rad + 4.0 ? 200 : 0;
                if (rnd() % 2000 == 0) v = 200;
                vox[(size_t)x + (size_t)n[0] * ((size_t)y + (size_t)n[1] * z)] = v;
            }
    ec_volume_desc_init(&vd);
    vd.nx = n[0];
    vd.ny = n[1];
    vd.nz = n[2];
    vd.type = EC_U8;
    for (i = 0; i < 3; i++) {
        vd.spacing[i] = sp[i];
        vd.origin[i] = (float)(ru() * 10.0 - 5.0);
    }
    vd.data = vox;
    assert_int_equal(ec_volume_create(ctx, &vd, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, leaf, &pyr), EC_OK);
    memset(nodes, 0, sizeof nodes);
    nodes[5] = 100.0f;
    nodes[10] = 255.0f;
    nodes[11] = nodes[12] = nodes[13] = nodes[14] = 1.0f;
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes, 3, 256, 0.0f, &tf), EC_OK);
    w = 8 + (int32_t)(rnd() % 40);
    h = 8 + (int32_t)(rnd() % 40);
    ec_render_desc_init(&rd);
    rd.width = w;
    rd.height = h;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
    rd.n_threads = 1 + (int32_t)(rnd() % 2);
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_OK);
    assert_int_equal(ec_render_set_tf(r, tf), EC_OK);
    for (f = 0; f < 4; f++) {
        ec_camera cam;
        double ang = ru() * 6.283, el = (ru() - 0.5) * 3.0;
        int where = (int)(rnd() % 4);
        memset(&cam, 0, sizeof cam);
        if (where < 2) {
            /* on the tube's axis */
            double ez = n[2] * (0.2 + 0.6 * ru());
            cam.eye[0] = vd.origin[0] + (float)((cx + 3.0 * sin(ez * 0.2 + it)) * sp[0]);
            cam.eye[1] = vd.origin[1] + (float)(cy * sp[1]);
            cam.eye[2] = vd.origin[2] + (float)(ez * sp[2]);
        } else {
            /* anywhere in the box, or up to one size away from it */
            double sc = where == 2 ? 1.0 : 3.0;
            for (i = 0; i < 3; i++)
                cam.eye[i] = vd.origin[i] +
                             (float)((ru() * sc - (sc - 1.0) / 2.0) * n[i] * sp[i]);
        }
        cam.forward[0] = (float)(cos(ang) * sin(el));
        cam.forward[1] = (float)(sin(ang) * sin(el));
        cam.forward[2] = (float)cos(el) * (rnd() % 2 ? 1.0f : -1.0f);
        if (where >= 2)
            for (i = 0; i < 3; i++)
                cam.forward[i] = (float)(0.5 * n[i] * sp[i]) + vd.origin[i] - cam.eye[i];
        cam.up[0] = 0.3f;
        cam.up[1] = 1.0f;
        cam.up[2] = 0.1f;
        cam.fov_deg = (float)(10.0 + ru() * 160.0);
        check_frame(r, &cam, w, h, tl);
    }
    ec_render_destroy(r);
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    free(vox);
}

static void test_certificates(void **state)
{
    ec_ctx *ctx = (ec_ctx *)*state;
    tally tl;
    int32_t i, n = 120;
    const char *env = getenv("EC_STARTBUF_SCENES");
    if (env && atoi(env) > 0) n = atoi(env);
    memset(&tl, 0, sizeof tl);
    rs = 12345;
    for (i = 0; i < n; i++) scene(ctx, &tl, i);
    print_message("start buffer: %lld frames, %lld with the buffer, %lld rays, "
                  "%lld started past their entry, %.1f samples passed a "
                  "ray on average\n", (long long)tl.frames, (long long)tl.valid,
                  (long long)tl.rays, (long long)tl.certified,
                  tl.rays ? (double)tl.samples_passed / (double)tl.rays : 0.0);
    assert_int_equal(tl.bad, 0);
    /* the scenes are made so that most frames use the buffer and most of
     * their rays start past the eye: a check that passes nothing would
     * show here */
    assert_true(tl.valid * 2 > tl.frames);
    assert_true(tl.certified * 2 > tl.rays);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_certificates, setup_ctx, teardown_ctx),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
