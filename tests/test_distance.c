/* SPDX-License-Identifier: MIT */
/*
 * The distance map of EC_DISTANCE against a brute-force chessboard distance
 * over the same cell bits: random volumes, leaf sizes and transfer
 * functions, grids with no non-transparent cell, and lines longer than the
 * saturation value. The images of the method are compared with brute force
 * in test_lossless; this checks the map itself, entry by entry.
 */
#include "ec_test.h"
#include "distance.h"
#include "classify.h"
#include "pool.h"
#include "ctx.h"
#include "pyramid.h"
#include "tf.h"

static uint64_t rs;
static uint32_t rnd(void)
{
    rs = rs * 6364136223846793005ull + 1442695040888963407ull;
    return (uint32_t)(rs >> 33);
}

typedef struct scene {
    int32_t n[3], leaf, threads;
    double density;        /* fraction of voxels set to 255 */
    int32_t thr;           /* first node value with non-zero opacity */
    int32_t corner;        /* 1: voxel (0,0,0) is 255 */
} scene;

/* Builds the classification and the map of one scene and compares every
 * entry with min over non-transparent cells of the chessboard distance,
 * saturated at EC__DIST_MAX. Returns the number of non-transparent cells;
 * *nsat gets the number of saturated entries, *n254 those of 254. */
static size_t check_scene(ec_ctx *ctx, const scene *sc, size_t *nsat, size_t *n254)
{
    const size_t nv = (size_t)sc->n[0] * sc->n[1] * sc->n[2];
    uint8_t *vox = malloc(nv);
    float nodes[15];
    ec_volume_desc vd;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec__pool *pool = NULL;
    ec__class cls;
    ec__dist dist;
    ec__tfmap map;
    float *table;
    int32_t nc[3], x, y, z, *opq;
    size_t i, nq = 0, ncell, bad = 0;
    assert_non_null(vox);
    for (i = 0; i < nv; i++)
        vox[i] = (double)rnd() / 4294967296.0 < sc->density ? 255 : (uint8_t)(rnd() % 40);
    if (sc->corner) vox[0] = 255;
    *nsat = *n254 = 0;
    ec_volume_desc_init(&vd);
    vd.nx = sc->n[0];
    vd.ny = sc->n[1];
    vd.nz = sc->n[2];
    vd.type = EC_U8;
    vd.spacing[0] = vd.spacing[1] = vd.spacing[2] = 1.0f;
    vd.data = vox;
    assert_int_equal(ec_volume_create(ctx, &vd, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, sc->leaf, &pyr), EC_OK);
    /* opacity 0 up to node 1, ramping up to 1 at 255 */
    memset(nodes, 0, sizeof nodes);
    nodes[5] = (float)sc->thr;
    nodes[10] = 255.0f;
    nodes[11] = nodes[12] = nodes[13] = nodes[14] = 1.0f;
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes, 3, 256, 1.0f, &tf), EC_OK);
    assert_int_equal(ec__pool_create(ctx, sc->threads, &pool), EC_OK);
    assert_int_equal(ec__class_alloc(ctx, pyr, 1, sc->threads, &cls), EC_OK);
    cls.nzc = ec__calloc(ctx, (size_t)tf->m + 2, sizeof(int32_t));
    cls.zrun = ec__calloc(ctx, (size_t)tf->m, sizeof(int32_t));
    table = malloc((size_t)tf->m * 4 * sizeof(float));
    assert_non_null(cls.nzc);
    assert_non_null(cls.zrun);
    assert_non_null(table);
    ec__tf_correct(tf->rgba, tf->m, 0.5, 1.0, table);
    map.table = table;
    map.alpha2 = NULL; /* classification reads the table only */
    map.m = tf->m;
    map.lo = tf->lo;
    map.scale = (float)((double)(tf->m - 1) / ((double)tf->hi - (double)tf->lo));
    map.xmax = (float)(tf->m - 1);
    ec__classify(pyr, &map, &cls, pool);
    assert_int_equal(ec__dist_alloc(ctx, pyr, sc->threads, &dist), EC_OK);
    ec__dist_build(pyr, &cls, &dist, pool);
    for (i = 0; i < 3; i++) nc[i] = sc->n[i] - 1;
    ncell = (size_t)nc[0] * nc[1] * nc[2];
    assert_true(dist.bytes >= ncell);
    opq = malloc(3 * sizeof(int32_t) * ncell);
    assert_non_null(opq);
    for (z = 0; z < nc[2]; z++)
        for (y = 0; y < nc[1]; y++)
            for (x = 0; x < nc[0]; x++)
                if (!ec__cellbit(&cls, cls.cell_t, pyr->nb[0], pyr->leaf, x, y, z)) {
                    opq[3 * nq] = x;
                    opq[3 * nq + 1] = y;
                    opq[3 * nq + 2] = z;
                    nq++;
                }
    for (z = 0; z < nc[2]; z++)
        for (y = 0; y < nc[1]; y++)
            for (x = 0; x < nc[0]; x++) {
                int32_t best = EC__DIST_MAX, got;
                size_t q;
                for (q = 0; q < nq && best > 0; q++) {
                    int32_t dx = abs(x - opq[3 * q]), dy = abs(y - opq[3 * q + 1]);
                    int32_t dz = abs(z - opq[3 * q + 2]), m = dx;
                    if (dy > m) m = dy;
                    if (dz > m) m = dz;
                    if (m < best) best = m;
                }
                got = dist.d[(size_t)x + (size_t)nc[0] * ((size_t)y + (size_t)nc[1] * z)];
                *nsat += got == EC__DIST_MAX;
                *n254 += got == EC__DIST_MAX - 1;
                if (got != best && bad++ < 5)
                    print_message("%dx%dx%d leaf %d: cell (%d,%d,%d) has %d, brute force %d\n",
                                  (int)sc->n[0], (int)sc->n[1], (int)sc->n[2],
                                  (int)sc->leaf, (int)x, (int)y, (int)z, (int)got,
                                  (int)best);
            }
    free(opq);
    free(table);
    ec__dist_free(ctx, &dist);
    ec__class_free(ctx, &cls);
    ec__pool_destroy(pool);
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    free(vox);
    if (bad) fail_msg("%d map entries differ from brute force", (int)bad);
    return nq;
}

static void test_random_maps(void **state)
{
    static const double dens[5] = {0.0, 0.0005, 0.003, 0.02, 0.2};
    int32_t i, some = 0, none = 0;
    rs = 0x5EED0D15ull;
    for (i = 0; i < 60; i++) {
        scene sc;
        size_t nq, ns, n4;
        int a;
        for (a = 0; a < 3; a++) sc.n[a] = 2 + (int32_t)(rnd() % 17);
        sc.leaf = 2 + (int32_t)(rnd() % 7);
        sc.threads = 1 + (int32_t)(rnd() % 3);
        sc.density = dens[i % 5];
        sc.thr = 60 + (int32_t)(rnd() % 150);
        sc.corner = (i % 7) == 3;
        nq = check_scene(*state, &sc, &ns, &n4);
        if (nq) some++;
        else none++;
    }
    /* both kinds of grid were exercised */
    assert_true(some > 10);
    assert_true(none > 5);
}

/* Lines longer than the saturation value: nothing at all, or one dense
 * voxel at one end (cells 255 or more away saturate, cell 254 does not). */
static void test_saturation(void **state)
{
    scene sc;
    size_t ns, n4;
    int a;
    sc.leaf = 4;
    sc.threads = 2;
    sc.density = 0.0;
    sc.thr = 100;
    for (a = 0; a < 3; a++) {
        sc.n[0] = sc.n[1] = sc.n[2] = 3;
        sc.n[a] = 300;
        sc.corner = 0;
        assert_int_equal(check_scene(*state, &sc, &ns, &n4), 0);
        assert_int_equal(ns, 299 * 4);
        sc.corner = 1;
        assert_int_equal(check_scene(*state, &sc, &ns, &n4), 1);
        /* cells 255..298 along the long axis, 2 x 2 of them each */
        assert_int_equal(ns, (298 - 255 + 1) * 4);
        assert_int_equal(n4, 4);
    }
}


int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_random_maps, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_saturation, setup_ctx, teardown_ctx),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
