/* SPDX-License-Identifier: MIT */
/*
 * Memory footprint (docs/FOOTPRINT.md): the bytes the library holds,
 * counted by an allocator given to the ctx, after ec_render_set_tf and one
 * frame, for the bronchus phantom (made by endocast-phantom) and the chest
 * CT (../shared/data, skipped when absent), voxels borrowed. Every block
 * the library holds is attributed to a structure (pyramid, TF, the
 * renderer's image buffers, its per-method scratch, its TF tables, the
 * classification, the distance map) by looking its pointer up in the
 * renderer's fields, and the figures are printed per method; the test
 * asserts the footprint targets for 16-bit scenes:
 *   - a 256x256 renderer of ec_render_desc_init's defaults plus RGBA and
 *     depth, with the pyramid and the TF: at most 12 % of the voxel bytes
 *     plus 48 bytes a pixel;
 *   - a second renderer on the same pyramid, TF and step, sharing the
 *     first one's classification: at most 48 bytes a pixel plus 64 KiB.
 *
 *   EC_TOOLS=build build/tests/test_footprint   prints the table
 * EC_TOOLS: where endocast-phantom is (default build); EC_DATA_DIR: where
 * chest_ct_512x512x141.nrrd is (default ../shared/data).
 */
#include "ec_test.h"
#include "ec_io.h"
#include "render_internal.h"
#include <unistd.h>

/* ------------------------------------------------- counting allocator */

#define MAX_LIVE 8192

typedef struct live_block {
    void *p;
    size_t n;
} live_block;

typedef struct counter {
    live_block b[MAX_LIVE];
    int32_t nb;
    size_t live, peak;
    int overflow;
} counter;

static void *cnt_alloc(void *user, size_t n, size_t align)
{
    counter *c = (counter *)user;
    void *p = NULL;
    if (align < sizeof(void *)) align = sizeof(void *);
    if (c->nb >= MAX_LIVE) {
        c->overflow = 1;
        return NULL;
    }
    if (posix_memalign(&p, align, n ? n : 1) != 0) return NULL;
    c->b[c->nb].p = p;
    c->b[c->nb].n = n;
    c->nb++;
    c->live += n;
    if (c->live > c->peak) c->peak = c->live;
    return p;
}

static void cnt_free(void *user, void *p)
{
    counter *c = (counter *)user;
    int32_t i;
    if (!p) return;
    for (i = 0; i < c->nb; i++)
        if (c->b[i].p == p) {
            c->live -= c->b[i].n;
            c->b[i] = c->b[--c->nb];
            free(p);
            return;
        }
    fail_msg("free of a block the counter did not allocate");
}

/* Bytes of the live block at p (0 for NULL or a pointer into a block). */
static size_t held(const counter *c, const void *p)
{
    int32_t i;
    if (!p) return 0;
    for (i = 0; i < c->nb; i++)
        if (c->b[i].p == p) return c->b[i].n;
    return 0;
}

/* ------------------------------------------------ attribution */

enum {
    S_IMAGE,     /* outputs and per-thread rows */
    S_SCRATCH,   /* per-method per-pixel buffers (start buffer, depths) */
    S_TFTAB,     /* the renderer's TF tables */
    S_CLASS,     /* block and cell classification */
    S_DIST,      /* distance map */
    S_OTHER,     /* the renderer object and the rest */
    S_COUNT
};
static const char *const s_names[S_COUNT] = {
    "image", "scratch", "tf tables", "class", "distance", "object+rest"};

typedef struct usage {
    size_t s[S_COUNT];
    size_t total;
} usage;

/* A classification object's blocks: its TF tables into tab, the struct
 * and the classification arrays into cls. */
static void class_bytes(const counter *c, const ec_class *o, size_t *tab,
                        size_t *cls)
{
    const ec__class *cl = &o->c;
    int a;
    *tab += held(c, o->raw) + held(c, o->table) + held(c, o->alpha2) +
            held(c, cl->nzc) + held(c, cl->zrun);
    *cls += held(c, o) + held(c, cl->blk_t) + held(c, cl->blk_n) +
            held(c, cl->blk_nh) + held(c, cl->blk_b) + held(c, cl->cell_t) +
            held(c, cl->scratch_id) + held(c, cl->scratch_line);
    for (a = 0; a < 3; a++)
        *cls += held(c, cl->cdiv[a]) + held(c, cl->cmod[a]);
}

/* What renderer r holds, by structure; total is every byte the counter
 * gained since base. */
static void render_usage(const counter *c, const ec_render *r, size_t base,
                         usage *u)
{
    int k;
    size_t known = 0;
    memset(u, 0, sizeof *u);
    for (k = 0; k < 4; k++) u->s[S_IMAGE] += held(c, r->own[k]);
    u->s[S_IMAGE] += held(c, r->rowdirs) + held(c, r->ws);
    u->s[S_SCRATCH] += held(c, r->scratch) + held(c, r->sbtile) +
                       held(c, r->sbdirty);
    if (r->tfc) class_bytes(c, r->tfc, &u->s[S_TFTAB], &u->s[S_CLASS]);
    u->s[S_DIST] += held(c, r->dist.d) + held(c, r->dist.scratch);
    u->total = c->live - base;
    for (k = 0; k < S_OTHER; k++) known += u->s[k];
    u->s[S_OTHER] = u->total - known;
}

/* ---------------------------------------------------------- scenes */

typedef struct scene {
    const char *name;
    ec_io_volume iov;
    float *nodes;
    int32_t n_nodes;
    ec_camera cam;
} scene;

static int find_data(const char *name, char *out, size_t n)
{
    static const char *const dirs[] = {"../shared/data", "../../shared/data",
                                       "../../../shared/data"};
    const char *env = getenv("EC_DATA_DIR");
    size_t i;
    if (env && *env) {
        snprintf(out, n, "%s/%s", env, name);
        if (access(out, R_OK) == 0) return 1;
    }
    for (i = 0; i < sizeof dirs / sizeof dirs[0]; i++) {
        snprintf(out, n, "%s/%s", dirs[i], name);
        if (access(out, R_OK) == 0) return 1;
    }
    return 0;
}

/* The first camera of a path file, 90 degrees as the CLI's default. */
static void first_camera(const char *path, ec_camera *cam)
{
    float *cams = NULL;
    int32_t n = 0;
    char msg[256] = "";
    if (ec_io_read_path(path, NULL, &cams, &n, msg, sizeof msg) != EC_OK ||
        n < 1)
        fail_msg("camera path %s: %s", path, msg);
    memcpy(cam->eye, cams, 3 * sizeof(float));
    memcpy(cam->forward, cams + 3, 3 * sizeof(float));
    memcpy(cam->up, cams + 6, 3 * sizeof(float));
    cam->fov_deg = 90.0f;
    ec_io_free(NULL, cams);
}

static void read_tf(const char *path, scene *s)
{
    char msg[256] = "";
    if (ec_io_read_tf(path, NULL, &s->nodes, &s->n_nodes, msg, sizeof msg) !=
        EC_OK)
        fail_msg("TF %s: %s", path, msg);
}

/* 0: loaded; 1: not available (skip). */
static int load_bronchus(scene *s, char *dir, size_t n)
{
    const char *tools = getenv("EC_TOOLS");
    char cmd[1024], p[1024], msg[256] = "";
    memset(s, 0, sizeof *s);
    s->name = "bronchus phantom";
    snprintf(dir, n, "/tmp/ec_footprint_XXXXXX");
    if (!mkdtemp(dir)) fail_msg("mkdtemp failed");
    snprintf(cmd, sizeof cmd, "%s/endocast-phantom bronchus %s >/dev/null",
             tools && *tools ? tools : "build", dir);
    if (system(cmd) != 0) {
        print_message("footprint: '%s' failed (set EC_TOOLS to the build "
                      "directory): bronchus skipped\n", cmd);
        rmdir(dir);
        return 1;
    }
    snprintf(p, sizeof p, "%s/bronchus.nrrd", dir);
    if (ec_io_read_nrrd(p, NULL, &s->iov, msg, sizeof msg) != EC_OK)
        fail_msg("%s: %s", p, msg);
    snprintf(p, sizeof p, "%s/bronchus.tf", dir);
    read_tf(p, s);
    snprintf(p, sizeof p, "%s/bronchus.path", dir);
    first_camera(p, &s->cam);
    return 0;
}

static void remove_bronchus(const char *dir)
{
    static const char *const f[] = {"bronchus.nrrd", "bronchus.tf",
                                    "bronchus.path"};
    char p[1024];
    size_t i;
    for (i = 0; i < 3; i++) {
        snprintf(p, sizeof p, "%s/%s", dir, f[i]);
        remove(p);
    }
    rmdir(dir);
}

static int load_chest(scene *s)
{
    char p[1024], msg[256] = "";
    ec_status st;
    memset(s, 0, sizeof *s);
    s->name = "chest CT";
    if (!find_data("chest_ct_512x512x141.nrrd", p, sizeof p)) {
        print_message("footprint: chest_ct_512x512x141.nrrd not found "
                      "(EC_DATA_DIR): chest CT skipped\n");
        return 1;
    }
    st = ec_io_read_nrrd(p, NULL, &s->iov, msg, sizeof msg);
    if (st == EC_EUNSUPPORTED) {
        print_message("footprint: %s: %s: chest CT skipped\n", p, msg);
        return 1;
    }
    if (st != EC_OK) fail_msg("%s: %s", p, msg);
    read_tf("bench/chest_ct.tf", s);
    first_camera("bench/chest_ct.path", &s->cam);
    return 0;
}

static void free_scene(scene *s)
{
    ec_io_volume_free(&s->iov);
    ec_io_free(NULL, s->nodes);
}

/* --------------------------------------------------------- measuring */

#define W 256
#define H 256
#define TF_M 4096

static double mb(size_t n) { return (double)n / 1e6; }

/* A renderer of desc on pyr, its TF set and one frame of method run. */
static ec_render *one_renderer(ec_ctx *ctx, ec_pyramid *pyr, ec_tf *tf,
                               const ec_render_desc *rd, const scene *s,
                               int32_t method)
{
    ec_render *r = NULL;
    ec_settings st;
    ec_status rc;
    assert_int_equal(ec_render_create(ctx, pyr, rd, &r), EC_OK);
    assert_int_equal(ec_render_set_tf(r, tf), EC_OK);
    ec_settings_init(&st);
    st.method = method;
    rc = ec_render_run(r, &s->cam, &st, NULL, NULL, NULL);
    if (rc != EC_OK)
        fail_msg("%s, %s: %s", s->name, ec_method_name(method),
                 ec_render_last_error(r));
    return r;
}

static void print_usage(const char *what, const usage *u, size_t vbytes)
{
    int k;
    print_message("  %-22s %8.3f MB (%5.2f %% of voxels)", what, mb(u->total),
                  100.0 * (double)u->total / (double)vbytes);
    for (k = 0; k < S_COUNT; k++)
        if (u->s[k]) print_message("  %s %.3f", s_names[k], mb(u->s[k]));
    print_message("\n");
}

static void measure(const scene *s)
{
    counter *c = calloc(1, sizeof *c);
    ec_ctx_desc cd;
    ec_ctx *ctx = NULL;
    ec_volume_desc vd;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render_desc rd;
    ec_render *r1 = NULL;
    usage u;
    size_t vbytes = s->iov.bytes, base, pyr_b, tf_b, total;
    const size_t npix = (size_t)W * H;
    int32_t m;
    assert_non_null(c);
    ec_ctx_desc_init(&cd);
    cd.allocator.alloc = cnt_alloc;
    cd.allocator.free = cnt_free;
    cd.allocator.user = c;
    assert_int_equal(ec_ctx_create(&cd, &ctx), EC_OK);
    ec_io_volume_desc(&s->iov, 1, &vd);
    assert_int_equal(ec_volume_create(ctx, &vd, &vol), EC_OK);
    base = c->live;
    assert_int_equal(ec_pyramid_build(ctx, vol, 0, &pyr), EC_OK);
    pyr_b = c->live - base;
    base = c->live;
    assert_int_equal(ec_tf_create_from_nodes(ctx, s->nodes, s->n_nodes, TF_M,
                                             0.0f, &tf), EC_OK);
    tf_b = c->live - base;
    print_message("footprint: %s %dx%dx%d type %d, %.3f MB of voxels "
                  "(borrowed); %dx%d renderers, one thread\n", s->name,
                  (int)s->iov.dims[0], (int)s->iov.dims[1],
                  (int)s->iov.dims[2], (int)s->iov.type, mb(vbytes), W, H);
    print_message("  %-22s %8.3f MB (%5.2f %%)\n", "volume object",
                  mb(c->live - pyr_b - tf_b), 100.0 * (double)(c->live - pyr_b - tf_b) / (double)vbytes);
    print_message("  %-22s %8.3f MB (%5.2f %%)\n", "pyramid", mb(pyr_b),
                  100.0 * (double)pyr_b / (double)vbytes);
    print_message("  %-22s %8.3f MB (%5.2f %%)\n", "tf", mb(tf_b),
                  100.0 * (double)tf_b / (double)vbytes);

    /* per method: a renderer of that method alone, RGBA and depth */
    for (m = 0; m < EC_N_METHODS; m++) {
        ec_render *r;
        char what[64];
        ec_render_desc_init(&rd);
        rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
        rd.methods = EC_METHOD_BIT(m);
        base = c->live;
        r = one_renderer(ctx, pyr, tf, &rd, s, m);
        render_usage(c, r, base, &u);
        snprintf(what, sizeof what, "renderer %s", ec_method_name(m));
        print_usage(what, &u, vbytes);
        assert_int_equal(ec_render_destroy(r), EC_OK);
        assert_int_equal(c->live, base);
    }

    /* the target: defaults plus RGBA and depth, progressive's frame */
    ec_render_desc_init(&rd);
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
    base = c->live;
    r1 = one_renderer(ctx, pyr, tf, &rd, s, EC_PROGRESSIVE);
    render_usage(c, r1, base, &u);
    print_usage("renderer default mask", &u, vbytes);
    total = pyr_b + tf_b + u.total;
    print_message("  %-22s %8.3f MB (%5.2f %% of voxels), 16-bit target "
                  "%.3f MB (12 %% + 48 B/px)\n", "all, default renderer",
                  mb(total), 100.0 * (double)total / (double)vbytes,
                  mb(vbytes * 12 / 100 + 48 * npix));
    if (s->iov.type == EC_I16 || s->iov.type == EC_U16)
        assert_true(total <= vbytes * 12 / 100 + 48 * npix);

    /* a second renderer on the same pyramid, TF and step: both use one
     * shared classification; the second costs its own buffers */
    {
        ec_class *cl = NULL;
        ec_render *r2 = NULL, *r3 = NULL;
        ec_settings st;
        size_t cl_b, r2_b, u1, u2;
        usage v;
        const float *img1, *img2;
        base = c->live;
        assert_int_equal(ec_class_create(ctx, pyr, tf, 0.0f, 0, &cl), EC_OK);
        cl_b = c->live - base;
        {
            size_t tab = 0, cls = 0;
            class_bytes(c, cl, &tab, &cls);
            assert_int_equal(tab + cls, cl_b);
            print_message("  %-22s %8.3f MB (%5.2f %%)  tf tables %.3f  "
                          "class %.3f\n", "shared classification",
                          mb(cl_b), 100.0 * (double)cl_b / (double)vbytes,
                          mb(tab), mb(cls));
        }
        base = c->live;
        assert_int_equal(ec_render_create(ctx, pyr, &rd, &r2), EC_OK);
        assert_int_equal(ec_render_set_class(r2, cl), EC_OK);
        ec_settings_init(&st);
        assert_int_equal(ec_render_run(r2, &s->cam, &st, NULL, NULL, NULL),
                         EC_OK);
        render_usage(c, r2, base, &v);
        r2_b = v.total;
        print_usage("renderer on it", &v, vbytes);
        base = c->live;
        assert_int_equal(ec_render_create(ctx, pyr, &rd, &r3), EC_OK);
        assert_int_equal(ec_render_set_class(r3, cl), EC_OK);
        assert_int_equal(ec_render_run(r3, &s->cam, &st, NULL, NULL, NULL),
                         EC_OK);
        render_usage(c, r3, base, &v);
        print_usage("second renderer on it", &v, vbytes);
        print_message("  %-22s %8.3f MB, target %.3f MB (48 B/px + 64 KiB)"
                      "\n", "second renderer", mb(v.total),
                      mb(48 * npix + 65536));
        assert_true(v.total <= 48 * npix + 65536);
        /* the shared classification alone with one renderer meets the
         * first target too */
        total = pyr_b + tf_b + cl_b + r2_b;
        print_message("  %-22s %8.3f MB (%5.2f %% of voxels)\n",
                      "all, shared + 1", mb(total),
                      100.0 * (double)total / (double)vbytes);
        if (s->iov.type == EC_I16 || s->iov.type == EC_U16)
            assert_true(total <= vbytes * 12 / 100 + 48 * npix);
        /* the same image as the renderer with its own classification */
        img1 = ec_render_output(r1, EC_OUT_RGBA);
        img2 = ec_render_output(r3, EC_OUT_RGBA);
        u1 = (size_t)W * H * 16;
        assert_memory_equal(img1, img2, u1);
        u2 = (size_t)W * H * 4;
        assert_memory_equal(ec_render_output(r1, EC_OUT_DEPTH),
                            ec_render_output(r3, EC_OUT_DEPTH), u2);
        /* in use: not destroyed */
        assert_int_equal(ec_class_destroy(cl), EC_EBADSTATE);
        assert_int_equal(ec_render_destroy(r2), EC_OK);
        assert_int_equal(ec_render_destroy(r3), EC_OK);
        assert_int_equal(ec_class_destroy(cl), EC_OK);
    }

    /* every method, distance included: the shared classification holds
     * the distance map, and a renderer on it does not */
    {
        ec_class *cl = NULL;
        ec_render *r2 = NULL;
        ec_render_desc ra;
        ec_settings st;
        usage v;
        size_t cl_b;
        base = c->live;
        assert_int_equal(ec_class_create(ctx, pyr, tf, 0.0f, EC_METHODS_ALL,
                                         &cl), EC_OK);
        cl_b = c->live - base;
        print_message("  %-22s %8.3f MB (%5.2f %%)  distance map %.3f\n",
                      "shared, all methods", mb(cl_b),
                      100.0 * (double)cl_b / (double)vbytes,
                      mb(held(c, cl->dmap)));
        assert_int_equal(held(c, cl->dmap), cl->dmap_bytes);
        ec_render_desc_init(&ra);
        ra.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
        ra.methods = EC_METHODS_ALL;
        base = c->live;
        assert_int_equal(ec_render_create(ctx, pyr, &ra, &r2), EC_OK);
        assert_int_equal(ec_render_set_class(r2, cl), EC_OK);
        ec_settings_init(&st);
        st.method = EC_DISTANCE;
        assert_int_equal(ec_render_run(r2, &s->cam, &st, NULL, NULL, NULL),
                         EC_OK);
        render_usage(c, r2, base, &v);
        print_usage("distance renderer on it", &v, vbytes);
        assert_true(v.total <= 48 * npix + 65536);
        assert_int_equal(ec_render_destroy(r2), EC_OK);
        assert_int_equal(ec_class_destroy(cl), EC_OK);
    }
    assert_int_equal(ec_render_destroy(r1), EC_OK);
    ec_tf_destroy(tf);
    assert_int_equal(ec_pyramid_destroy(pyr), EC_OK);
    assert_int_equal(ec_volume_destroy(vol), EC_OK);
    ec_ctx_destroy(ctx);
    assert_int_equal(c->live, 0);
    assert_false(c->overflow);
    free(c);
}

static void test_bronchus(void **state)
{
    scene s;
    char dir[256];
    (void)state;
    if (load_bronchus(&s, dir, sizeof dir)) {
        skip();
        return;
    }
    measure(&s);
    {
        /* the same scene in u8: (HU + 1024) / 8, the TF's values alike */
        scene u = s;
        const size_t nv = s.iov.bytes / 2;
        uint8_t *d8 = malloc(nv);
        float *n8 = malloc((size_t)s.n_nodes * 5 * sizeof(float));
        size_t i;
        int32_t k, kept = 0;
        assert_non_null(d8);
        assert_non_null(n8);
        assert_int_equal(s.iov.type, EC_I16);
        for (i = 0; i < nv; i++) {
            int16_t q;
            int32_t v;
            memcpy(&q, (const char *)s.iov.data + 2 * i, 2);
            v = ((int32_t)q + 1024) / 8;
            d8[i] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
        }
        for (k = 0; k < s.n_nodes; k++) {
            float v = (s.nodes[5 * k] + 1024.0f) / 8.0f;
            if (v < 0.0f || v > 255.0f) continue;
            if (kept > 0 && !(v > n8[5 * (kept - 1)])) continue;
            memcpy(n8 + 5 * kept, s.nodes + 5 * k, 5 * sizeof(float));
            n8[5 * kept] = v;
            kept++;
        }
        assert_true(kept >= 2);
        u.name = "bronchus phantom, u8";
        u.iov.type = EC_U8;
        u.iov.data = d8;
        u.iov.bytes = nv;
        u.nodes = n8;
        u.n_nodes = kept;
        measure(&u);
        free(d8);
        free(n8);
    }
    free_scene(&s);
    remove_bronchus(dir);
}

static void test_chest(void **state)
{
    scene s;
    (void)state;
    if (load_chest(&s)) {
        skip();
        return;
    }
    measure(&s);
    free_scene(&s);
}

/* The compact pyramid holds the ranges a float pyramid held: for random
 * volumes of every type (extreme values included) and leaf sizes, every
 * block's ec__pyr_range equals the float min/max of its voxels (leaves:
 * voxels [bB, min(bB + B, n - 1)] per axis; coarser levels: the union of
 * their children, i.e. of the voxels of the leaves below), and each pair
 * takes the type's own bytes. The classification reads only these
 * floats, so its decisions are those of the float pyramid. */
static void test_pyramid_ranges(void **state)
{
    static const int32_t types[4] = {EC_U8, EC_U16, EC_I16, EC_F32};
    static const size_t pair[4] = {2, 4, 4, 8};
    ec_ctx *ctx = (ec_ctx *)*state;
    uint64_t seed = 12345;
    int32_t t, rep;
    for (t = 0; t < 4; t++)
        for (rep = 0; rep < 6; rep++) {
            const int32_t n[3] = {2 + (int32_t)(rep * 7 % 19),
                                  2 + (int32_t)(rep * 5 % 13), 3 + rep};
            const int32_t leaf = 2 + rep % 4;
            const size_t nv = (size_t)n[0] * n[1] * n[2];
            const size_t bpv = types[t] == EC_U8 ? 1 : (types[t] == EC_F32 ? 4 : 2);
            unsigned char *data = malloc(nv * bpv);
            float *fv = malloc(nv * sizeof(float));
            ec_volume_desc vd;
            ec_volume *vol = NULL;
            ec_pyramid *pyr = NULL;
            size_t i;
            int32_t l;
            assert_non_null(data);
            assert_non_null(fv);
            for (i = 0; i < nv; i++) {
                uint32_t x;
                seed = seed * 6364136223846793005ull + 1442695040888963407ull;
                x = (uint32_t)(seed >> 33);
                /* a share of the type's extremes */
                if (x % 16 == 0) x = 0;
                else if (x % 16 == 1) x = 0xFFFFFFFFu;
                switch (types[t]) {
                case EC_U8: data[i] = (uint8_t)x; fv[i] = (float)data[i]; break;
                case EC_U16: {
                    uint16_t q = (uint16_t)(x >> 8);
                    if (x == 0xFFFFFFFFu) q = 65535;
                    memcpy(data + 2 * i, &q, 2); fv[i] = (float)q; break;
                }
                case EC_I16: {
                    int16_t q = (int16_t)(uint16_t)(x >> 8);
                    if (x == 0) q = -32768;
                    else if (x == 0xFFFFFFFFu) q = 32767;
                    memcpy(data + 2 * i, &q, 2); fv[i] = (float)q; break;
                }
                default: {
                    float q = ((float)(x >> 8) - 8388608.0f) * 1e-3f;
                    memcpy(data + 4 * i, &q, 4); fv[i] = q; break;
                }
                }
            }
            ec_volume_desc_init(&vd);
            vd.nx = n[0]; vd.ny = n[1]; vd.nz = n[2];
            vd.type = types[t];
            vd.data = data;
            vd.flags = EC_VOLUME_BORROW;
            assert_int_equal(ec_volume_create(ctx, &vd, &vol), EC_OK);
            assert_int_equal(ec_pyramid_build(ctx, vol, leaf, &pyr), EC_OK);
            assert_int_equal(pyr->mm_type, types[t]);
            assert_int_equal(ec__pyr_pair_bytes(types[t]), pair[t]);
            for (l = 0; l < pyr->n_levels; l++) {
                const int32_t B = leaf << l;   /* cells a block spans */
                int32_t bi, bj, bk;
                for (bk = 0; bk < pyr->nb[l][2]; bk++)
                    for (bj = 0; bj < pyr->nb[l][1]; bj++)
                        for (bi = 0; bi < pyr->nb[l][0]; bi++) {
                            const int32_t b0[3] = {bi, bj, bk};
                            int32_t lo3[3], hi3[3], a, x, y, z;
                            float lo = INFINITY, hi = -INFINITY, plo, phi;
                            for (a = 0; a < 3; a++) {
                                lo3[a] = b0[a] * B;
                                hi3[a] = lo3[a] + B;
                                if (hi3[a] > n[a] - 1) hi3[a] = n[a] - 1;
                            }
                            for (z = lo3[2]; z <= hi3[2]; z++)
                                for (y = lo3[1]; y <= hi3[1]; y++)
                                    for (x = lo3[0]; x <= hi3[0]; x++) {
                                        float v = fv[(size_t)x + (size_t)n[0] *
                                                     ((size_t)y + (size_t)n[1] * z)];
                                        lo = v < lo ? v : lo;
                                        hi = v > hi ? v : hi;
                                    }
                            ec__pyr_range(pyr, pyr->off[l] + (size_t)bi +
                                          (size_t)pyr->nb[l][0] *
                                          ((size_t)bj + (size_t)pyr->nb[l][1] * bk),
                                          &plo, &phi);
                            if (memcmp(&plo, &lo, 4) || memcmp(&phi, &hi, 4))
                                fail_msg("type %d leaf %d level %d block "
                                         "(%d,%d,%d): [%g, %g], voxels [%g, %g]",
                                         (int)types[t], (int)leaf, (int)l,
                                         (int)bi, (int)bj, (int)bk,
                                         (double)plo, (double)phi,
                                         (double)lo, (double)hi);
                        }
            }
            assert_int_equal(ec_pyramid_destroy(pyr), EC_OK);
            assert_int_equal(ec_volume_destroy(vol), EC_OK);
            free(data);
            free(fv);
        }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_pyramid_ranges, setup_ctx,
                                        teardown_ctx),
        cmocka_unit_test(test_bronchus),
        cmocka_unit_test(test_chest),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
