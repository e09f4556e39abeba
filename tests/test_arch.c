/* SPDX-License-Identifier: MIT */
/*
 * The same bytes on every architecture: renders of the bronchus phantom,
 * of the real chest CT and of a synthetic f32 volume at the FLT_MIN
 * boundary, with every ISA this build and CPU run, must have the SHA-256
 * sums of RGBA and Z committed in tests/arch.sha256, which were made on
 * x86-64 (make check there checks them too). The inputs are checked first
 * against their own committed sums: the phantom is made by the x86 host's
 * endocast-phantom (its libm may differ from another architecture's), and
 * a wrong input is reported as such, not as a wrong render.
 *
 * EC_ARCH_DATA=dir  where bronchus.nrrd/.tf/.path are (make check-aarch64
 *                   and check-armhf make them on the host); without it
 *                   $EC_TOOLS/arch-data, made there by running
 *                   $EC_TOOLS/endocast-phantom when missing; the test
 *                   skips, saying so, when neither is there
 * EC_DATA_DIR=dir   where chest_ct_512x512x141.nrrd is (default:
 *                   ../shared/data); skipped, saying so, when absent
 * EC_ARCH_PRINT=1   print the sums in the format of tests/arch.sha256
 *                   instead of checking them (to remake that file on x86
 *                   after a change that moves the images on purpose)
 */
#include "ec_test.h"
#include "ec_io.h"
#include <float.h>

#ifndef FLT_TRUE_MIN /* C11 */
#define FLT_TRUE_MIN 1.40129846432481707e-45F
#endif

/* ------------------------------------------------------------ SHA-256 */
/* FIPS 180-4. */

typedef struct sha256 {
    uint32_t h[8];
    uint64_t len;
    unsigned char buf[64];
    size_t nbuf;
} sha256;

static const uint32_t sha_k[64] = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1,
    0x923f82a4, 0xab1c5ed5, 0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3,
    0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786,
    0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147,
    0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13,
    0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b,
    0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a,
    0x5b9cca4f, 0x682e6ff3, 0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208,
    0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

#define ROR(x, n) (((x) >> (n)) | ((x) << (32 - (n))))

static void sha_block(sha256 *s, const unsigned char *p)
{
    uint32_t w[64], a, b, c, d, e, f, g, h, t1, t2;
    int i;
    for (i = 0; i < 16; i++)
        w[i] = (uint32_t)p[4 * i] << 24 | (uint32_t)p[4 * i + 1] << 16 |
               (uint32_t)p[4 * i + 2] << 8 | (uint32_t)p[4 * i + 3];
    for (i = 16; i < 64; i++) {
        uint32_t s0 = ROR(w[i - 15], 7) ^ ROR(w[i - 15], 18) ^ (w[i - 15] >> 3);
        uint32_t s1 = ROR(w[i - 2], 17) ^ ROR(w[i - 2], 19) ^ (w[i - 2] >> 10);
        w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    a = s->h[0]; b = s->h[1]; c = s->h[2]; d = s->h[3];
    e = s->h[4]; f = s->h[5]; g = s->h[6]; h = s->h[7];
    for (i = 0; i < 64; i++) {
        t1 = h + (ROR(e, 6) ^ ROR(e, 11) ^ ROR(e, 25)) + ((e & f) ^ (~e & g)) +
             sha_k[i] + w[i];
        t2 = (ROR(a, 2) ^ ROR(a, 13) ^ ROR(a, 22)) + ((a & b) ^ (a & c) ^ (b & c));
        h = g; g = f; f = e; e = d + t1;
        d = c; c = b; b = a; a = t1 + t2;
    }
    s->h[0] += a; s->h[1] += b; s->h[2] += c; s->h[3] += d;
    s->h[4] += e; s->h[5] += f; s->h[6] += g; s->h[7] += h;
}

static void sha_init(sha256 *s)
{
    static const uint32_t h0[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372,
                                   0xa54ff53a, 0x510e527f, 0x9b05688c,
                                   0x1f83d9ab, 0x5be0cd19};
    memcpy(s->h, h0, sizeof h0);
    s->len = 0;
    s->nbuf = 0;
}

static void sha_update(sha256 *s, const void *data, size_t n)
{
    const unsigned char *p = data;
    s->len += n;
    while (n) {
        size_t k = 64 - s->nbuf;
        if (k > n) k = n;
        memcpy(s->buf + s->nbuf, p, k);
        s->nbuf += k;
        p += k;
        n -= k;
        if (s->nbuf == 64) {
            sha_block(s, s->buf);
            s->nbuf = 0;
        }
    }
}

/* hex: 65 bytes */
static void sha_final(sha256 *s, char *hex)
{
    uint64_t bits = s->len * 8;
    unsigned char pad = 0x80, z = 0, l[8];
    int i;
    sha_update(s, &pad, 1);
    while (s->nbuf != 56) sha_update(s, &z, 1);
    for (i = 0; i < 8; i++) l[i] = (unsigned char)(bits >> (56 - 8 * i));
    sha_update(s, l, 8);
    for (i = 0; i < 32; i++)
        snprintf(hex + 2 * i, 3, "%02x", (unsigned)(s->h[i / 4] >> (24 - 8 * (i % 4))) & 0xffu);
}

static void sha_mem(const void *p, size_t n, char *hex)
{
    sha256 s;
    sha_init(&s);
    sha_update(&s, p, n);
    sha_final(&s, hex);
}

/* 0 if the file cannot be read */
static int sha_file(const char *path, char *hex)
{
    static unsigned char buf[1 << 16];
    FILE *f = fopen(path, "rb");
    sha256 s;
    size_t n;
    if (!f) return 0;
    sha_init(&s);
    while ((n = fread(buf, 1, sizeof buf, f)) > 0) sha_update(&s, buf, n);
    fclose(f);
    sha_final(&s, hex);
    return 1;
}

/* The FIPS 180-4 examples: the hash itself could be wrong. */
static void test_sha256(void **state)
{
    char hex[65];
    static char big[1000000];
    (void)state;
    sha_mem("abc", 3, hex);
    assert_string_equal(hex, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    sha_mem("", 0, hex);
    assert_string_equal(hex, "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    sha_mem("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq", 56, hex);
    assert_string_equal(hex, "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
    memset(big, 'a', sizeof big);
    sha_mem(big, sizeof big, hex);
    assert_string_equal(hex, "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

/* ------------------------------------------------------ committed sums */

#define SUMS_FILE "tests/arch.sha256"
#define MAX_SUMS 64

static struct {
    char hex[65], name[96];
} g_sum[MAX_SUMS];
static int g_nsum = -1;
static int g_print;

static void load_sums(void)
{
    FILE *f;
    char line[256];
    if (g_nsum >= 0) return;
    g_nsum = 0;
    f = fopen(SUMS_FILE, "r");
    if (!f) fail_msg("%s: not found (run from the repository's root)", SUMS_FILE);
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '#' || line[0] == '\n') continue;
        if (g_nsum == MAX_SUMS) fail_msg("%s: more than %d sums", SUMS_FILE, MAX_SUMS);
        if (sscanf(line, "%64s %95s", g_sum[g_nsum].hex, g_sum[g_nsum].name) != 2)
            fail_msg("%s: bad line %s", SUMS_FILE, line);
        g_nsum++;
    }
    fclose(f);
}

/* Checks (or with EC_ARCH_PRINT prints) the sum of name. */
static void check_sum(const char *name, const char *hex, const char *what)
{
    int i;
    if (g_print) {
        print_message("%s  %s\n", hex, name);
        return;
    }
    load_sums();
    for (i = 0; i < g_nsum; i++)
        if (!strcmp(g_sum[i].name, name)) {
            if (strcmp(g_sum[i].hex, hex))
                fail_msg("%s: %s has SHA-256 %s, the committed x86 sum is %s",
                         what, name, hex, g_sum[i].hex);
            return;
        }
    fail_msg("%s: no committed sum for %s in %s", what, name, SUMS_FILE);
}

/* ------------------------------------------------------------- renders */

enum { RW = 256, RH = 256 };

/* Renders with every supported ISA, the default method and brute force,
 * and checks each against the sums of scene-method-rgba/-z. */
static void render_check(ec_ctx *ctx, const char *scene, ec_pyramid *pyr,
                         ec_tf *tf, const ec_camera *cam)
{
    static const int32_t methods[2] = {EC_PROGRESSIVE, EC_BRUTE};
    ec_render_desc rd;
    ec_render *R = NULL;
    ec_settings st;
    ec_frame_stats fs;
    int32_t isa, mi, lit = 0;
    char name[96], hex[65], what[128];
    ec_render_desc_init(&rd);
    rd.width = RW;
    rd.height = RH;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
    rd.methods = EC_METHOD_BIT(EC_PROGRESSIVE) | EC_METHOD_BIT(EC_BRUTE);
    rd.n_threads = 2;
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &R), EC_OK);
    assert_int_equal(ec_render_set_tf(R, tf), EC_OK);
    for (mi = 0; mi < 2; mi++)
        for (isa = EC_ISA_SCALAR; isa <= EC_ISA_NEON; isa++) {
            const float *rgba, *z;
            ec_status rc;
            size_t p;
            if (!ec_isa_supported(isa)) continue;
            ec_settings_init(&st);
            st.method = methods[mi];
            st.isa = isa;
            memset(&fs, 0, sizeof fs);
            fs.struct_size = sizeof fs;
            rc = ec_render_run(R, cam, &st, NULL, NULL, &fs);
            if (rc != EC_OK)
                fail_msg("%s: %s: %d %s", scene, ec_method_name(methods[mi]), (int)rc,
                         ec_render_last_error(R));
            assert_int_equal(fs.isa, isa);
            rgba = ec_render_output(R, EC_OUT_RGBA);
            z = ec_render_output(R, EC_OUT_DEPTH);
            if (isa == EC_ISA_SCALAR && mi == 0) {
                for (p = 0; p < (size_t)RW * RH; p++) lit += isfinite(z[p]) ? 1 : 0;
                /* a scene that shows something, so that the sums mean it */
                if (lit < RW * RH / 8)
                    fail_msg("%s: only %d of %d pixels hit", scene, (int)lit, RW * RH);
            }
            snprintf(what, sizeof what, "%s, %s, isa %s", scene,
                     ec_method_name(methods[mi]), ec_isa_name(isa));
            sha_mem(rgba, (size_t)RW * RH * 16, hex);
            snprintf(name, sizeof name, "%s-%s-rgba", scene, ec_method_name(methods[mi]));
            if (!g_print || isa == EC_ISA_SCALAR) check_sum(name, hex, what);
            sha_mem(z, (size_t)RW * RH * 4, hex);
            snprintf(name, sizeof name, "%s-%s-z", scene, ec_method_name(methods[mi]));
            if (!g_print || isa == EC_ISA_SCALAR) check_sum(name, hex, what);
        }
    ec_render_destroy(R);
}

static void cam_from(ec_camera *cam, const float *c9, float fov)
{
    int a;
    for (a = 0; a < 3; a++) {
        cam->eye[a] = c9[a];
        cam->forward[a] = c9[3 + a];
        cam->up[a] = c9[6 + a];
    }
    cam->fov_deg = fov;
}

/* Reads a volume file, a TF and a camera path, all checked against their
 * committed sums first, and renders camera cam_i of the path. */
static void scene_files(ec_ctx *ctx, const char *scene, const char *vol_path,
                        const char *vol_name, const char *tf_path,
                        const char *tf_name, const char *path_path,
                        const char *path_name, int32_t cam_i, float fov)
{
    char hex[65], msg[256];
    ec_io_volume iov;
    ec_volume_desc vd;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    float *nodes = NULL, *cams = NULL;
    int32_t nn = 0, nc = 0;
    ec_camera cam;
    ec_status rc;
    if (!sha_file(vol_path, hex)) fail_msg("%s: cannot read", vol_path);
    check_sum(vol_name, hex, "input (made on x86)");
    if (!sha_file(tf_path, hex)) fail_msg("%s: cannot read", tf_path);
    check_sum(tf_name, hex, "input (made on x86)");
    if (!sha_file(path_path, hex)) fail_msg("%s: cannot read", path_path);
    check_sum(path_name, hex, "input (made on x86)");
    memset(&iov, 0, sizeof iov);
    msg[0] = 0;
    rc = ec_io_read_nrrd(vol_path, NULL, &iov, msg, sizeof msg);
    if (rc != EC_OK) fail_msg("ec_io_read_nrrd(%s): %d %s", vol_path, (int)rc, msg);
    assert_int_equal(ec_io_read_tf(tf_path, NULL, &nodes, &nn, msg, sizeof msg), EC_OK);
    assert_int_equal(ec_io_read_path(path_path, NULL, &cams, &nc, msg, sizeof msg), EC_OK);
    assert_true(cam_i < nc);
    ec_io_volume_desc(&iov, 1, &vd);
    assert_int_equal(ec_volume_create(ctx, &vd, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, 0, &pyr), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes, nn, 0, 0.0f, &tf), EC_OK);
    cam_from(&cam, cams + 9 * cam_i, fov);
    render_check(ctx, scene, pyr, tf, &cam);
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    ec_io_volume_free(&iov);
    ec_io_free(NULL, nodes);
    ec_io_free(NULL, cams);
}

static int readable(const char *p)
{
    FILE *f = fopen(p, "rb");
    if (!f) return 0;
    fclose(f);
    return 1;
}

/* The bronchus phantom: camera 0 and camera 20 of its fly-through. */
static void test_bronchus(void **state)
{
    char dir[768], v[1024], t[1024], p[1024], cmd[2048];
    const char *env = getenv("EC_ARCH_DATA"), *tools = getenv("EC_TOOLS");
    if (env && *env) {
        snprintf(dir, sizeof dir, "%s", env);
    } else if (tools && *tools) {
        snprintf(dir, sizeof dir, "%s/arch-data", tools);
    } else {
        print_message("test_bronchus: neither EC_ARCH_DATA nor EC_TOOLS set, skipped\n");
        skip();
        return;
    }
    snprintf(v, sizeof v, "%s/bronchus.nrrd", dir);
    snprintf(t, sizeof t, "%s/bronchus.tf", dir);
    snprintf(p, sizeof p, "%s/bronchus.path", dir);
    if (!readable(v) && !(env && *env)) {
        /* made here, by this build's generator (x86: where the committed
         * sums come from) */
        snprintf(cmd, sizeof cmd, "mkdir -p '%s' && '%s/endocast-phantom' bronchus '%s' >/dev/null",
                 dir, tools, dir);
        if (system(cmd) != 0) fail_msg("could not run: %s", cmd);
    }
    if (!readable(v)) {
        print_message("test_bronchus: %s not found, skipped\n", v);
        skip();
        return;
    }
    scene_files(*state, "bronchus-cam0", v, "bronchus.nrrd", t, "bronchus.tf", p,
                "bronchus.path", 0, 90.0f);
    scene_files(*state, "bronchus-cam20", v, "bronchus.nrrd", t, "bronchus.tf", p,
                "bronchus.path", 20, 90.0f);
}

/* The real chest CT (gzip NRRD: needs zlib) with the camera and TF of
 * bench/chest_ct.path and bench/chest_ct.tf. */
static void test_chest_ct(void **state)
{
    static const char *const dirs[] = {"../shared/data", "../../shared/data",
                                       "../../../shared/data"};
    const char *env = getenv("EC_DATA_DIR");
    char v[1024];
    size_t i;
    int found = 0;
    if (env && *env) {
        snprintf(v, sizeof v, "%s/chest_ct_512x512x141.nrrd", env);
        found = readable(v);
    }
    for (i = 0; !found && i < sizeof dirs / sizeof dirs[0]; i++) {
        snprintf(v, sizeof v, "%s/chest_ct_512x512x141.nrrd", dirs[i]);
        found = readable(v);
    }
    if (!found) {
        print_message("test_chest_ct: ../shared/data/chest_ct_512x512x141.nrrd not found, skipped\n");
        skip();
        return;
    }
    if (!(ec_io_features() & EC_IO_GZIP)) {
        print_message("test_chest_ct: built without zlib (gzip NRRD), skipped\n");
        skip();
        return;
    }
    scene_files(*state, "chest-ct", v, "chest_ct_512x512x141.nrrd", "bench/chest_ct.tf",
                "chest_ct.tf", "bench/chest_ct.path", "chest_ct.path", 0, 90.0f);
}

/* An f32 volume at the FLT_MIN boundary, made here from exact values
 * (no libm): voxels 0, denormals, FLT_MIN times 1, 1 + 2^-23, 1.5, 2,
 * 3 and 4, under a TF over [0, 4 FLT_MIN], so that trilinear weights
 * times voxel values make results just below, at and above FLT_MIN. */
static void test_flt_min_boundary(void **state)
{
    enum { N = 24 };
    ec_ctx *ctx = *state;
    static const float mult[8] = {0.0f, 0.0f, 1.0f, 1.00000012f, 1.5f, 2.0f, 3.0f, 4.0f};
    static const float tab[4 * 4] = {1, 1, 1, 0, 1, 0.5f, 0.25f, 0.3f,
                                     0.5f, 1, 0.5f, 0.6f, 1, 1, 1, 1};
    float *v = malloc(sizeof(float) * N * N * N);
    ec_volume_desc d;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_camera cam = {{11.3f, 10.7f, -14.0f}, {0.05f, 0.03f, 1.0f}, {0, 1, 0}, 70.0f};
    char hex[65];
    uint32_t h;
    int32_t i;
    assert_non_null(v);
    for (i = 0; i < N * N * N; i++) {
        int32_t x = i % N, y = (i / N) % N, z = i / (N * N);
        int32_t r2 = (x - 12) * (x - 12) + (y - 12) * (y - 12) + (z - 12) * (z - 12);
        h = (uint32_t)i * 2654435761u;
        h ^= h >> 15;
        /* a shell of radius 6..10, hashed values; denormals in lane 1 */
        if (r2 < 36 || r2 > 100) v[i] = 0.0f;
        else if ((h & 7) == 1) v[i] = FLT_TRUE_MIN * (float)(1 + (h >> 8) % 8000000);
        else v[i] = FLT_MIN * mult[h & 7];
    }
    sha_mem(v, sizeof(float) * N * N * N, hex);
    check_sum("flt-min-volume", hex, "input (made here, exact)");
    ec_volume_desc_init(&d);
    d.nx = d.ny = d.nz = N;
    d.type = EC_F32;
    d.spacing[0] = d.spacing[1] = d.spacing[2] = 1.0f;
    d.data = v;
    d.flags = EC_VOLUME_BORROW;
    assert_int_equal(ec_volume_create(ctx, &d, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, 0, &pyr), EC_OK);
    assert_int_equal(ec_tf_create(ctx, tab, 4, 0.0f, 4.0f * FLT_MIN, 0.0f, &tf), EC_OK);
    render_check(ctx, "flt-min", pyr, tf, &cam);
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    free(v);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sha256),
        cmocka_unit_test_setup_teardown(test_bronchus, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_chest_ct, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_flt_min_boundary, setup_ctx, teardown_ctx),
    };
    const char *p = getenv("EC_ARCH_PRINT");
    g_print = p && *p && strcmp(p, "0") != 0;
    return cmocka_run_group_tests(tests, NULL, NULL);
}
