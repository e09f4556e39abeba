/* SPDX-License-Identifier: MIT */
/*
 * The DICOM series reader (ec_io_read_dicom, GDCM) on the real chest CT of
 * ../shared/data: its 64 slices are NRRD slices k = 53..116 of
 * chest_ct_512x512x141.nrrd. Checked: dimensions, spacing, origin and every
 * voxel equal that slab; a render of the DICOM volume equals bit for bit
 * the render of the slab; shuffled file names give the same volume; a
 * missing slice, a slice of another series, mixed orientations, sagittal
 * slices and a single slice are refused with a clear message, and another
 * series can be picked by its UID. Skips, saying so, without GDCM or
 * without the data (EC_DATA_DIR overrides ../shared/data).
 */
#define _DEFAULT_SOURCE /* symlink */
#include "ec_test.h"
#include "ec_io.h"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#define NSL 64
#define K0 53 /* NRRD slice of the lowest DICOM slice */

static char g_src[1024];     /* the DICOM directory */
static char g_nrrd[1024];
static char g_tmp[512];      /* scratch directories live below it */
static char *g_files[NSL];   /* source file names, sorted */
static int g_nfiles;
static ec_io_volume g_ref;   /* the NRRD volume */
static char g_msg[512];

static int skip_all;

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static int group_setup(void **state)
{
    const char *data = getenv("EC_DATA_DIR");
    DIR *d;
    struct dirent *de;
    (void)state;
    if (!(ec_io_features() & EC_IO_DICOM)) {
        printf("dicom: skipped (this build has no DICOM reader: "
               "apt-get install libgdcm-dev and rebuild)\n");
        skip_all = 1;
        return 0;
    }
    if (!data || !*data) data = "../shared/data";
    snprintf(g_src, sizeof g_src, "%s/chest_ct_dicom", data);
    snprintf(g_nrrd, sizeof g_nrrd, "%s/chest_ct_512x512x141.nrrd", data);
    d = opendir(g_src);
    if (!d || access(g_nrrd, R_OK) != 0) {
        if (d) closedir(d);
        printf("dicom: skipped (%s or %s not found; set EC_DATA_DIR)\n", g_src,
               g_nrrd);
        skip_all = 1;
        return 0;
    }
    while ((de = readdir(d)) != NULL && g_nfiles < NSL) {
        size_t n = strlen(de->d_name);
        if (n > 4 && strcmp(de->d_name + n - 4, ".dcm") == 0)
            g_files[g_nfiles++] = strdup(de->d_name);
    }
    closedir(d);
    if (g_nfiles != NSL) {
        printf("dicom: skipped (%d .dcm files in %s, %d expected)\n", g_nfiles,
               g_src, NSL);
        skip_all = 1;
        return 0;
    }
    qsort(g_files, NSL, sizeof g_files[0], cmp_str);
    if (ec_io_read_nrrd(g_nrrd, NULL, &g_ref, g_msg, sizeof g_msg) != EC_OK) {
        printf("dicom: cannot read %s: %s\n", g_nrrd, g_msg);
        return -1;
    }
    snprintf(g_tmp, sizeof g_tmp, "%s/ec_test_dicom_XXXXXX",
             getenv("TMPDIR") && *getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    return mkdtemp(g_tmp) ? 0 : -1;
}

static void rm_dir(const char *path)
{
    DIR *d = opendir(path);
    struct dirent *de;
    if (!d) return;
    while ((de = readdir(d)) != NULL) {
        char p[1536];
        if (!strcmp(de->d_name, ".") || !strcmp(de->d_name, "..")) continue;
        snprintf(p, sizeof p, "%s/%s", path, de->d_name);
        unlink(p);
    }
    closedir(d);
    rmdir(path);
}

static int group_teardown(void **state)
{
    int i;
    (void)state;
    for (i = 0; i < g_nfiles; i++) free(g_files[i]);
    ec_io_volume_free(&g_ref);
    if (g_tmp[0]) rmdir(g_tmp);
    return 0;
}

/* A scratch directory name below g_tmp. */
static void scratch(char *out, size_t n, const char *name)
{
    snprintf(out, n, "%s/%s", g_tmp, name);
    rm_dir(out);
    assert_int_equal(mkdir(out, 0700), 0);
}

/* Links source file i into dir as name. */
static void link_file(const char *dir, int i, const char *name)
{
    char src[4096], dst[1536];
    snprintf(src, sizeof src, "%s/%s", g_src, g_files[i]);
    if (src[0] != '/') {
        char cwd[1024];
        assert_non_null(getcwd(cwd, sizeof cwd));
        snprintf(src, sizeof src, "%s/%s/%s", cwd, g_src, g_files[i]);
    }
    snprintf(dst, sizeof dst, "%s/%s", dir, name);
    assert_int_equal(symlink(src, dst), 0);
}

/* Copies source file i into dir as name, replacing the value of the
 * first element with tag (group, elem) (implicit VR little endian: tag,
 * 4-byte length, value) by val, which must have the value's length. */
static void copy_patched(const char *dir, int i, const char *name,
                         uint16_t group, uint16_t elem, const char *val)
{
    char src[4096], dst[1536];
    FILE *f;
    long len;
    unsigned char *b;
    long k;
    int done = 0;
    snprintf(src, sizeof src, "%s/%s", g_src, g_files[i]);
    snprintf(dst, sizeof dst, "%s/%s", dir, name);
    f = fopen(src, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    len = ftell(f);
    fseek(f, 0, SEEK_SET);
    b = malloc((size_t)len);
    assert_non_null(b);
    assert_int_equal(fread(b, 1, (size_t)len, f), (size_t)len);
    fclose(f);
    for (k = 132; k + 8 < len && !done; k++) {
        if (b[k] == (group & 0xff) && b[k + 1] == (group >> 8) &&
            b[k + 2] == (elem & 0xff) && b[k + 3] == (elem >> 8)) {
            uint32_t vl = (uint32_t)b[k + 4] | ((uint32_t)b[k + 5] << 8) |
                          ((uint32_t)b[k + 6] << 16) | ((uint32_t)b[k + 7] << 24);
            assert_int_equal(vl, strlen(val));
            memcpy(b + k + 8, val, vl);
            done = 1;
        }
    }
    assert_true(done);
    f = fopen(dst, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(b, 1, (size_t)len, f), (size_t)len);
    fclose(f);
    free(b);
}

static ec_status read_dir(const char *dir, const char *uid, ec_io_volume *v)
{
    g_msg[0] = '\0';
    return ec_io_read_dicom(dir, NULL, uid, v, g_msg, sizeof g_msg);
}

static void expect_fail(const char *dir, ec_status want, const char *words)
{
    ec_io_volume v;
    ec_status st = read_dir(dir, NULL, &v);
    if (st != want || !strstr(g_msg, words))
        fail_msg("%s: status %d (want %d), message '%s' (want '%s')", dir,
                 (int)st, (int)want, g_msg, words);
    assert_null(v.data);
}

/* The slab of the NRRD volume that the series covers. */
static const int16_t *slab(void)
{
    return (const int16_t *)g_ref.data + (size_t)K0 * 512 * 512;
}

static void test_matches_nrrd(void **state)
{
    ec_io_volume v;
    size_t i, n = (size_t)512 * 512 * NSL;
    (void)state;
    if (skip_all) skip();
    assert_int_equal(read_dir(g_src, NULL, &v), EC_OK);
    assert_int_equal(v.dims[0], 512);
    assert_int_equal(v.dims[1], 512);
    assert_int_equal(v.dims[2], NSL);
    assert_int_equal(v.type, EC_I16);
    assert_true(v.spacing[0] == g_ref.spacing[0]);
    assert_true(v.spacing[1] == g_ref.spacing[1]);
    assert_true(v.spacing[2] == g_ref.spacing[2]);
    assert_true(v.origin[0] == g_ref.origin[0]);
    assert_true(v.origin[1] == g_ref.origin[1]);
    assert_true(v.origin[2] == g_ref.origin[2] + (float)K0 * g_ref.spacing[2]);
    assert_int_equal(v.bytes, n * 2);
    for (i = 0; i < n; i++)
        if (((const int16_t *)v.data)[i] != slab()[i])
            fail_msg("voxel %zu: DICOM %d, NRRD %d", i,
                     ((const int16_t *)v.data)[i], slab()[i]);
    ec_io_volume_free(&v);
}

/* Renders a 64x64 frame from inside the trachea of volume desc. */
static void render(const ec_volume_desc *vd, float *rgba, float *z)
{
    static const float nodes[] = {-1024, 0, 0, 0, 0,      -700, 0, 0, 0, 0,
                                  -450, .9f, .6f, .5f, .6f, 200, 1, .9f, .8f, 1};
    ec_ctx *ctx = NULL;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render *r = NULL;
    ec_render_desc rd;
    ec_camera cam;
    assert_int_equal(ec_ctx_create(NULL, &ctx), EC_OK);
    assert_int_equal(ec_volume_create(ctx, vd, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, 0, &pyr), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes, 4, 4096, 0.0f, &tf),
                     EC_OK);
    ec_render_desc_init(&rd);
    rd.width = rd.height = 64;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_OK);
    assert_int_equal(ec_render_set_tf(r, tf), EC_OK);
    /* trachea centre (244, 237, 105), looking down it */
    cam.eye[0] = -250.0f + 244.0f * 0.9765625f;
    cam.eye[1] = -164.0f + 237.0f * 0.9765625f;
    cam.eye[2] = -164.5f + 105.0f * 2.0f;
    cam.forward[0] = -0.1f;
    cam.forward[1] = 0.05f;
    cam.forward[2] = -1.0f;
    cam.up[0] = 0.0f;
    cam.up[1] = 1.0f;
    cam.up[2] = 0.0f;
    cam.fov_deg = 90.0f;
    assert_int_equal(ec_render_run(r, &cam, NULL, NULL, NULL, NULL), EC_OK);
    memcpy(rgba, ec_render_output(r, EC_OUT_RGBA), 64 * 64 * 16);
    memcpy(z, ec_render_output(r, EC_OUT_DEPTH), 64 * 64 * 4);
    assert_int_equal(ec_render_destroy(r), EC_OK);
    ec_tf_destroy(tf);
    assert_int_equal(ec_pyramid_destroy(pyr), EC_OK);
    assert_int_equal(ec_volume_destroy(vol), EC_OK);
    ec_ctx_destroy(ctx);
}

static void test_render_equals_slab(void **state)
{
    ec_io_volume v;
    ec_volume_desc a, b;
    float *ra, *rb, *za, *zb;
    int i, hit = 0;
    (void)state;
    /* before any allocation: a skipped test returns here */
    if (skip_all) skip();
    ra = malloc(64 * 64 * 16);
    rb = malloc(64 * 64 * 16);
    za = malloc(64 * 64 * 4);
    zb = malloc(64 * 64 * 4);
    assert_non_null(ra);
    assert_non_null(rb);
    assert_non_null(za);
    assert_non_null(zb);
    assert_int_equal(read_dir(g_src, NULL, &v), EC_OK);
    ec_io_volume_desc(&v, 1, &a);
    ec_io_volume_desc(&g_ref, 1, &b);
    b.nz = NSL;
    b.data = slab();
    b.origin[2] = g_ref.origin[2] + (float)K0 * g_ref.spacing[2];
    render(&a, ra, za);
    render(&b, rb, zb);
    assert_memory_equal(ra, rb, 64 * 64 * 16);
    assert_memory_equal(za, zb, 64 * 64 * 4);
    for (i = 0; i < 64 * 64; i++) hit += ra[4 * i + 3] > 0.5f;
    assert_true(hit > 64 * 64 / 2); /* the trachea wall is seen */
    ec_io_volume_free(&v);
    free(ra);
    free(rb);
    free(za);
    free(zb);
}

static void test_shuffled_names(void **state)
{
    char dir[1024];
    ec_io_volume v, w;
    int i;
    (void)state;
    if (skip_all) skip();
    scratch(dir, sizeof dir, "shuffled");
    for (i = 0; i < NSL; i++) {
        char name[64];
        /* a permutation of the names, unrelated to the slice order */
        snprintf(name, sizeof name, "img%02d", (i * 37 + 11) % NSL);
        link_file(dir, i, name);
    }
    assert_int_equal(read_dir(dir, NULL, &v), EC_OK);
    assert_int_equal(read_dir(g_src, NULL, &w), EC_OK);
    assert_int_equal(v.bytes, w.bytes);
    assert_memory_equal(v.data, w.data, v.bytes);
    assert_memory_equal(v.origin, w.origin, sizeof v.origin);
    assert_memory_equal(v.spacing, w.spacing, sizeof v.spacing);
    ec_io_volume_free(&v);
    ec_io_volume_free(&w);
    rm_dir(dir);
}

static void test_refusals(void **state)
{
    char dir[1024];
    ec_io_volume v;
    int i;
    (void)state;
    if (skip_all) skip();

    /* a slice missing in the middle: a gap */
    scratch(dir, sizeof dir, "gap");
    for (i = 0; i < NSL; i++)
        if (i != 30) link_file(dir, i, g_files[i]);
    expect_fail(dir, EC_EFORMAT, "uneven slice spacing");

    /* one file of another series: two series, and either can be picked */
    scratch(dir, sizeof dir, "series");
    for (i = 1; i < NSL; i++) link_file(dir, i, g_files[i]);
    {
        /* the same UID with its last digit changed */
        char uid[128];
        FILE *f;
        char path[1536];
        size_t n;
        assert_int_equal(read_dir(g_src, NULL, &v), EC_OK);
        ec_io_volume_free(&v);
        /* read the UID from the file: tag (0020,000E) */
        snprintf(path, sizeof path, "%s/%s", g_src, g_files[0]);
        f = fopen(path, "rb");
        assert_non_null(f);
        {
            static unsigned char b[4096];
            size_t got = fread(b, 1, sizeof b, f), k;
            uint32_t vl = 0;
            fclose(f);
            for (k = 132; k + 8 < got; k++)
                if (b[k] == 0x20 && b[k + 1] == 0 && b[k + 2] == 0x0e &&
                    b[k + 3] == 0)
                    break;
            assert_true(k + 8 < got);
            vl = (uint32_t)b[k + 4] | ((uint32_t)b[k + 5] << 8);
            assert_true(vl < sizeof uid);
            memcpy(uid, b + k + 8, vl);
            uid[vl] = '\0';
        }
        n = strlen(uid);
        while (n > 0 && (uid[n - 1] == '\0' || uid[n - 1] == ' ')) n--;
        assert_true(n > 0);
        {
            char other[128];
            memcpy(other, uid, sizeof other);
            other[n - 1] = other[n - 1] == '9' ? '8' : '9';
            copy_patched(dir, 0, "x.dcm", 0x0020, 0x000e, other);
            expect_fail(dir, EC_EINVAL, "2 series");
            other[n] = '\0';
            assert_int_equal(read_dir(dir, other, &v), EC_EFORMAT);
            assert_non_null(strstr(g_msg, "single slice"));
            uid[n] = '\0';
            assert_int_equal(read_dir(dir, uid, &v), EC_OK);
            assert_int_equal(v.dims[2], NSL - 1);
            ec_io_volume_free(&v);
            assert_int_equal(read_dir(dir, "1.2.3.4", &v), EC_EINVAL);
            assert_non_null(strstr(g_msg, "no series 1.2.3.4"));
        }
    }

    /* one slice with another orientation */
    scratch(dir, sizeof dir, "orient");
    for (i = 1; i < NSL; i++) link_file(dir, i, g_files[i]);
    copy_patched(dir, 0, "x.dcm", 0x0020, 0x0037, "0\\1\\0\\0\\0\\1 ");
    expect_fail(dir, EC_EFORMAT, "mixed orientations");

    /* every slice coronal (rows along x, columns along z) */
    scratch(dir, sizeof dir, "coronal");
    for (i = 0; i < 4; i++) {
        char name[32];
        snprintf(name, sizeof name, "c%d.dcm", i);
        copy_patched(dir, i, name, 0x0020, 0x0037, "1\\0\\0\\0\\0\\1 ");
    }
    expect_fail(dir, EC_EUNSUPPORTED, "only axial");

    /* a single slice */
    scratch(dir, sizeof dir, "single");
    link_file(dir, 5, g_files[5]);
    expect_fail(dir, EC_EFORMAT, "single slice");

    /* limits apply before the volume is allocated */
    {
        ec_io_read_options o;
        ec_io_read_options_init(&o);
        o.max_voxels = (uint64_t)512 * 512 * NSL - 1;
        assert_int_equal(ec_io_read_dicom(g_src, &o, NULL, &v, g_msg,
                                          sizeof g_msg),
                         EC_EOVERFLOW);
        assert_non_null(strstr(g_msg, "max_voxels"));
        o.max_voxels = 0;
        o.max_bytes = (uint64_t)512 * 512 * NSL * 2 - 1;
        assert_int_equal(ec_io_read_dicom(g_src, &o, NULL, &v, g_msg,
                                          sizeof g_msg),
                         EC_EOVERFLOW);
    }

    /* no images at all */
    scratch(dir, sizeof dir, "empty");
    {
        char p[1536];
        FILE *f;
        snprintf(p, sizeof p, "%s/readme.txt", dir);
        f = fopen(p, "w");
        assert_non_null(f);
        fputs("not DICOM\n", f);
        fclose(f);
    }
    expect_fail(dir, EC_EFORMAT, "no DICOM image");

    {
        const char *names[] = {"gap", "series", "orient", "coronal", "single",
                               "empty"};
        for (i = 0; i < 6; i++) {
            snprintf(dir, sizeof dir, "%s/%s", g_tmp, names[i]);
            rm_dir(dir);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_matches_nrrd),
        cmocka_unit_test(test_render_equals_slab),
        cmocka_unit_test(test_shuffled_names),
        cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests(tests, group_setup, group_teardown);
}
