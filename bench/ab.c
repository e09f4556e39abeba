/* SPDX-License-Identifier: MIT */
/*
 * Two builds of the library side by side in one process: each shared
 * library is loaded with dlopen(RTLD_LOCAL), so both keep their own
 * symbols, and every path frame is rendered by both in turn (the first
 * of the two alternating from frame to frame), so that the machine's
 * drift and other jobs hit them alike. This resolves differences of a
 * few percent on a shared VM, where separate runs of two binaries differ
 * by tens of percent.
 *
 *   ab LIB_A.so LIB_B.so VOLUME.nrrd PATH.txt TF.txt [--frames N]
 *      [--reps N] [--size N] [--step MM] [--method NAME]
 *      [--gradient NAME] [--isa NAME] [--ns N] [--threads N]
 *
 * Settings not given keep each library's defaults (leaf size, Ns, step,
 * method progressive, gradient). A frame's time is the best of --reps renders (ec_frame_stats.ms: no
 * classification, no level callbacks), after one untimed warm-up frame
 * per library. Prints the median ms of each library, the median of the
 * per-frame ratios B/A with their p10-p90, and whether the two images
 * (RGBA and Z) are bitwise the same on every frame. The volume, path and
 * TF are read with LIB_A's readers; both libraries must have the API of
 * include/endocast.h (any build of it, e.g. `make O=/tmp/old` at another
 * commit). Exit status: 0, or 1 on an error, 3 if the images differ.
 */
#define _POSIX_C_SOURCE 200809L
#include "endocast.h"
#include "ec_io.h"
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The entry points used, looked up in each library. */
typedef struct api {
    void *h;
    const char *path;
    ec_status (*ctx_create)(const ec_ctx_desc *, ec_ctx **);
    const char *(*ctx_last_error)(const ec_ctx *);
    void (*volume_desc_init_size)(ec_volume_desc *, size_t);
    ec_status (*volume_create)(ec_ctx *, const ec_volume_desc *, ec_volume **);
    ec_status (*pyramid_build)(ec_ctx *, const ec_volume *, int32_t,
                               ec_pyramid **);
    ec_status (*tf_create_from_nodes)(ec_ctx *, const float *, int32_t,
                                      int32_t, float, ec_tf **);
    void (*render_desc_init_size)(ec_render_desc *, size_t);
    ec_status (*render_create)(ec_ctx *, const ec_pyramid *,
                               const ec_render_desc *, ec_render **);
    ec_status (*render_set_tf)(ec_render *, const ec_tf *);
    void (*settings_init_size)(ec_settings *, size_t);
    ec_status (*render_run)(ec_render *, const ec_camera *,
                            const ec_settings *, ec_level_fn, void *,
                            ec_frame_stats *);
    const float *(*render_output)(const ec_render *, uint32_t);
    const char *(*render_last_error)(const ec_render *);
    ec_status (*method_from_name)(const char *, int32_t *);
    ec_status (*gradient_from_name)(const char *, int32_t *);
    ec_status (*isa_from_name)(const char *, int32_t *);
    /* readers (used from LIB_A only) */
    ec_status (*read_nrrd)(const char *, const ec_io_read_options *,
                           ec_io_volume *, char *, size_t);
    ec_status (*read_path)(const char *, const ec_io_read_options *,
                           float **, int32_t *, char *, size_t);
    ec_status (*read_tf)(const char *, const ec_io_read_options *, float **,
                         int32_t *, char *, size_t);
    ec_status (*path_frames)(const float *, int32_t, int32_t,
                             const ec_io_read_options *, float **, char *,
                             size_t);
    void (*io_volume_desc)(const ec_io_volume *, int32_t, ec_volume_desc *);
    /* the scene in this library */
    ec_ctx *ctx;
    ec_volume *vol;
    ec_pyramid *pyr;
    ec_tf *tf;
    ec_render *r;
} api;

static void *sym(api *a, const char *name)
{
    void *p = dlsym(a->h, name);
    if (!p) {
        fprintf(stderr, "ab: %s: no symbol %s\n", a->path, name);
        exit(1);
    }
    return p;
}

/* Converts a dlsym result to a function pointer (POSIX guarantees that a
 * void * from dlsym holds one). */
#define LOAD(a, field, name) memcpy(&(a)->field, &(void *){sym((a), (name))}, \
                                    sizeof (a)->field)

static void load(api *a, const char *path)
{
    memset(a, 0, sizeof *a);
    a->path = path;
    a->h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!a->h) {
        fprintf(stderr, "ab: %s\n", dlerror());
        exit(1);
    }
    LOAD(a, ctx_create, "ec_ctx_create");
    LOAD(a, ctx_last_error, "ec_ctx_last_error");
    LOAD(a, volume_desc_init_size, "ec_volume_desc_init_size");
    LOAD(a, volume_create, "ec_volume_create");
    LOAD(a, pyramid_build, "ec_pyramid_build");
    LOAD(a, tf_create_from_nodes, "ec_tf_create_from_nodes");
    LOAD(a, render_desc_init_size, "ec_render_desc_init_size");
    LOAD(a, render_create, "ec_render_create");
    LOAD(a, render_set_tf, "ec_render_set_tf");
    LOAD(a, settings_init_size, "ec_settings_init_size");
    LOAD(a, render_run, "ec_render_run");
    LOAD(a, render_output, "ec_render_output");
    LOAD(a, render_last_error, "ec_render_last_error");
    LOAD(a, method_from_name, "ec_method_from_name");
    LOAD(a, gradient_from_name, "ec_gradient_from_name");
    LOAD(a, isa_from_name, "ec_isa_from_name");
    LOAD(a, read_nrrd, "ec_io_read_nrrd");
    LOAD(a, read_path, "ec_io_read_path");
    LOAD(a, read_tf, "ec_io_read_tf");
    LOAD(a, path_frames, "ec_io_path_frames");
    LOAD(a, io_volume_desc, "ec_io_volume_desc");
}

static int cmp_d(const void *x, const void *y)
{
    double a = *(const double *)x, b = *(const double *)y;
    return a < b ? -1 : a > b;
}

/* The q-quantile of n sorted values, linear between order statistics. */
static double quantile(const double *v, int n, double q)
{
    double p = q * (double)(n - 1);
    int i = (int)p;
    if (i >= n - 1) return v[n - 1];
    return v[i] + (p - (double)i) * (v[i + 1] - v[i]);
}

static double run(api *a, const ec_camera *cam, const ec_settings *st,
                  int reps)
{
    double best = 1e300;
    int k;
    for (k = 0; k < reps; k++) {
        ec_frame_stats fs;
        memset(&fs, 0, sizeof fs);
        fs.struct_size = sizeof fs;
        if (a->render_run(a->r, cam, st, NULL, NULL, &fs) != EC_OK) {
            fprintf(stderr, "ab: %s: %s\n", a->path,
                    a->render_last_error(a->r));
            exit(1);
        }
        if (fs.ms < best) best = fs.ms;
    }
    return best;
}

int main(int argc, char **argv)
{
    api lib[2];
    ec_settings st[2];
    ec_io_volume iv;
    ec_volume_desc vd;
    float *cams = NULL, *nodes = NULL, *frames = NULL;
    int32_t n_cams = 0, n_nodes = 0;
    int n_frames = 20, reps = 2, size = 256, threads = 1, ns = 0, i, f;
    float step = 0.0f;
    const char *method = "progressive", *gradient = NULL, *isa = NULL;
    char msg[512];
    double *t[2], *ratio;
    int same = 1;
    size_t np;

    if (argc < 6) {
        fprintf(stderr, "usage: ab LIB_A.so LIB_B.so VOLUME.nrrd PATH.txt "
                        "TF.txt [--frames N] [--reps N] [--size N] "
                        "[--step MM] [--method NAME] [--gradient NAME] "
                        "[--isa NAME] [--ns N] [--threads N]\n");
        return 1;
    }
    for (i = 6; i + 1 < argc; i += 2) {
        const char *o = argv[i], *v = argv[i + 1];
        if (!strcmp(o, "--frames")) n_frames = atoi(v);
        else if (!strcmp(o, "--reps")) reps = atoi(v);
        else if (!strcmp(o, "--size")) size = atoi(v);
        else if (!strcmp(o, "--step")) step = (float)atof(v);
        else if (!strcmp(o, "--method")) method = v;
        else if (!strcmp(o, "--gradient")) gradient = v;
        else if (!strcmp(o, "--isa")) isa = v;
        else if (!strcmp(o, "--ns")) ns = atoi(v);
        else if (!strcmp(o, "--threads")) threads = atoi(v);
        else {
            fprintf(stderr, "ab: unknown option %s\n", o);
            return 1;
        }
    }
    if (i != argc || n_frames < 1 || n_frames > 100000 || reps < 1 ||
        size < 1 || size > 8192 || threads < 1) {
        fprintf(stderr, "ab: bad option value\n");
        return 1;
    }
    load(&lib[0], argv[1]);
    load(&lib[1], argv[2]);
    if (lib[0].read_nrrd(argv[3], NULL, &iv, msg, sizeof msg) != EC_OK ||
        lib[0].read_path(argv[4], NULL, &cams, &n_cams, msg, sizeof msg) != EC_OK ||
        lib[0].read_tf(argv[5], NULL, &nodes, &n_nodes, msg, sizeof msg) != EC_OK ||
        lib[0].path_frames(cams, n_cams, n_frames, NULL, &frames, msg,
                           sizeof msg) != EC_OK) {
        fprintf(stderr, "ab: %s\n", msg);
        return 1;
    }
    for (i = 0; i < 2; i++) {
        api *a = &lib[i];
        ec_render_desc rd;
        a->volume_desc_init_size(&vd, sizeof vd);
        lib[0].io_volume_desc(&iv, 1, &vd);
        a->render_desc_init_size(&rd, sizeof rd);
        rd.width = rd.height = size;
        rd.n_threads = threads;
        rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
        rd.methods = EC_METHODS_ALL;
        if (a->ctx_create(NULL, &a->ctx) != EC_OK) return 1;
        if (a->volume_create(a->ctx, &vd, &a->vol) != EC_OK ||
            a->pyramid_build(a->ctx, a->vol, 0, &a->pyr) != EC_OK ||
            a->tf_create_from_nodes(a->ctx, nodes, n_nodes, 4096, 0.0f,
                                    &a->tf) != EC_OK ||
            a->render_create(a->ctx, a->pyr, &rd, &a->r) != EC_OK ||
            a->render_set_tf(a->r, a->tf) != EC_OK) {
            fprintf(stderr, "ab: %s: %s\n", a->path,
                    a->ctx_last_error(a->ctx));
            return 1;
        }
    }
    /* the same settings for every frame, in each library's own defaults */
    for (i = 0; i < 2; i++) {
        api *a = &lib[i];
        a->settings_init_size(&st[i], sizeof st[i]);
        st[i].step = step;
        if (ns > 0) st[i].ns = ns;
        if (a->method_from_name(method, &st[i].method) != EC_OK ||
            (gradient && a->gradient_from_name(gradient,
                                               &st[i].gradient) != EC_OK) ||
            (isa && a->isa_from_name(isa, &st[i].isa) != EC_OK)) {
            fprintf(stderr, "ab: %s: unknown method %s, gradient %s or "
                    "isa %s\n", a->path, method,
                    gradient ? gradient : "(default)",
                    isa ? isa : "(default)");
            return 1;
        }
    }
    np = (size_t)size * (size_t)size;
    t[0] = (double *)malloc(sizeof(double) * (size_t)n_frames);
    t[1] = (double *)malloc(sizeof(double) * (size_t)n_frames);
    ratio = (double *)malloc(sizeof(double) * (size_t)n_frames);
    if (!t[0] || !t[1] || !ratio) return 1;
    for (f = -1; f < n_frames; f++) {
        const float *p = frames + 9 * (size_t)(f < 0 ? 0 : f);
        ec_camera cam;
        int first = f < 0 ? 0 : f % 2, j;
        memcpy(cam.eye, p, sizeof cam.eye);
        memcpy(cam.forward, p + 3, sizeof cam.forward);
        memcpy(cam.up, p + 6, sizeof cam.up);
        cam.fov_deg = 90.0f;
        for (j = 0; j < 2; j++) {
            i = (first + j) % 2;
            if (f < 0) (void)run(&lib[i], &cam, &st[i], 1);
            else t[i][f] = run(&lib[i], &cam, &st[i], reps);
        }
        if (f >= 0) {
            ratio[f] = t[1][f] / t[0][f];
            if (memcmp(lib[0].render_output(lib[0].r, EC_OUT_RGBA),
                       lib[1].render_output(lib[1].r, EC_OUT_RGBA),
                       np * 4 * sizeof(float)) != 0 ||
                memcmp(lib[0].render_output(lib[0].r, EC_OUT_DEPTH),
                       lib[1].render_output(lib[1].r, EC_OUT_DEPTH),
                       np * sizeof(float)) != 0)
                same = 0;
        }
    }
    qsort(t[0], (size_t)n_frames, sizeof(double), cmp_d);
    qsort(t[1], (size_t)n_frames, sizeof(double), cmp_d);
    qsort(ratio, (size_t)n_frames, sizeof(double), cmp_d);
    printf("A %s: median %.2f ms\nB %s: median %.2f ms\n"
           "B/A per frame: median %.3f, p10-p90 %.3f-%.3f (%d frames %dx%d, "
           "%s, best of %d)\nimages identical: %s\n",
           argv[1], quantile(t[0], n_frames, 0.5), argv[2],
           quantile(t[1], n_frames, 0.5), quantile(ratio, n_frames, 0.5),
           quantile(ratio, n_frames, 0.1), quantile(ratio, n_frames, 0.9),
           n_frames, size, size, method, reps, same ? "yes" : "no");
    return same ? 0 : 3;
}
