/* SPDX-License-Identifier: MIT */
/*
 * Method benchmark: the paper's Table 3 (every method on a fly-through,
 * time and ratio to ideal skipping) and Tables 1-2 (progressive time by
 * initial interval and leaf size), measured side by side in one process.
 *
 *   bench_methods VOLUME.nrrd PATH.txt TF.txt [--size N] [--frames N]
 *                 [--reps N] [--threads N] [--step MM] [--grid]
 *
 * Every frame is rendered by every method in turn (so that machine noise
 * hits all methods alike); a frame's time is the best of --reps runs
 * (interference from other work only ever adds time), and the table gives
 * the median over frames. It also checks that the
 * lossless methods match brute force bit for bit and counts the pixels
 * where progressive_paper differs.
 */
#define _POSIX_C_SOURCE 200809L
#include "endocast.h"
#include "ec_io.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_d);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static void cpu_name(char *buf, size_t n)
{
    FILE *f = fopen("/proc/cpuinfo", "r");
    char line[512];
    snprintf(buf, n, "unknown CPU");
    if (!f) return;
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "model name", 10) == 0) {
            char *c = strchr(line, ':');
            if (c) {
                c += 2;
                c[strcspn(c, "\n")] = 0;
                snprintf(buf, n, "%s", c);
            }
            break;
        }
    }
    fclose(f);
}

typedef struct scene {
    ec_ctx *ctx;
    ec_volume *vol;
    float *cams;
    int32_t n_cams;
    float *nodes;
    int32_t n_nodes;
} scene;

static void camera_of(const scene *sc, int32_t i, ec_camera *c)
{
    const float *p = sc->cams + 9 * (size_t)i;
    memcpy(c->eye, p, 12);
    memcpy(c->forward, p + 3, 12);
    memcpy(c->up, p + 6, 12);
    c->fov_deg = 90.0f;
}

/* Renders `frames` path frames with the given methods; fills per-method
 * median ms and mean samples. */
static int run_methods(const scene *sc, int32_t leaf, int32_t ns, int32_t size,
                       int32_t frames, int32_t reps, int32_t threads, float step,
                       const int32_t *methods, int32_t n_methods, double *ms,
                       double *samples, long *paper_diff, int *lossless_ok)
{
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render *r = NULL;
    ec_render_desc rd;
    ec_settings st;
    size_t np = (size_t)size * size;
    float *ref = malloc(np * 16), *refz = malloc(np * 4);
    double *fms = malloc(sizeof(double) * (size_t)frames * (size_t)n_methods);
    double *rep_ms = malloc(sizeof(double) * (size_t)reps);
    int32_t f, m, q;
    int ok = 1;
    if (!ref || !refz || !fms || !rep_ms) return 1;
    if (ec_pyramid_build(sc->ctx, sc->vol, leaf, &pyr) != EC_OK ||
        ec_tf_create_from_nodes(sc->ctx, sc->nodes, sc->n_nodes, 4096, 0.0f,
                                &tf) != EC_OK) {
        fprintf(stderr, "bench: %s\n", ec_ctx_last_error(sc->ctx));
        return 1;
    }
    ec_render_desc_init(&rd);
    rd.width = rd.height = size;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
    rd.n_threads = threads;
    if (ec_render_create(sc->ctx, pyr, &rd, &r) != EC_OK ||
        ec_render_set_tf(r, tf) != EC_OK) {
        fprintf(stderr, "bench: %s\n", ec_ctx_last_error(sc->ctx));
        return 1;
    }
    ec_settings_init(&st);
    st.ns = ns;
    st.step = step;
    for (m = 0; m < n_methods; m++) samples[m] = 0.0;
    *paper_diff = 0;
    for (f = 0; f < frames; f++) {
        ec_camera cam;
        int32_t ci = frames > 1 ? (int32_t)((int64_t)f * (sc->n_cams - 1) /
                                            (frames - 1)) : 0;
        camera_of(sc, ci, &cam);
        for (m = 0; m < n_methods; m++) {
            ec_frame_stats fs;
            const float *o, *z;
            int32_t rr;
            st.method = methods[m];
            for (rr = 0; rr < reps; rr++) {
                fs.struct_size = sizeof fs;
                if (ec_render_run(r, &cam, &st, NULL, NULL, &fs) != EC_OK) {
                    fprintf(stderr, "bench: %s\n", ec_render_last_error(r));
                    return 1;
                }
                rep_ms[rr] = fs.ms;
            }
            /* best of the reps: interference from other tenants only ever
             * adds time */
            qsort(rep_ms, (size_t)reps, sizeof *rep_ms, cmp_d);
            fms[(size_t)m * frames + f] = rep_ms[0];
            samples[m] += (double)fs.samples / frames;
            o = ec_render_output(r, EC_OUT_RGBA);
            z = ec_render_output(r, EC_OUT_DEPTH);
            if (methods[m] == EC_BRUTE) {
                memcpy(ref, o, np * 16);
                memcpy(refz, z, np * 4);
            } else if (methods[0] == EC_BRUTE) {
                long d = 0;
                for (q = 0; q < (int32_t)np; q++)
                    d += memcmp(ref + 4 * (size_t)q, o + 4 * (size_t)q, 16) != 0 ||
                         memcmp(refz + q, z + q, 4) != 0;
                if (methods[m] == EC_PROGRESSIVE_PAPER) *paper_diff += d;
                else if (d) ok = 0;
            }
        }
    }
    for (m = 0; m < n_methods; m++) ms[m] = median(fms + (size_t)m * frames, frames);
    *lossless_ok = ok;
    ec_render_destroy(r);
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    free(ref);
    free(refz);
    free(fms);
    free(rep_ms);
    return 0;
}

int main(int argc, char **argv)
{
    scene sc;
    ec_io_volume iv;
    ec_volume_desc vd;
    char msg[256], cpu[256];
    int32_t size = 256, frames = 40, reps = 3, threads = 1, i, grid = 0;
    float step = 0.0f;
    static const int32_t all[5] = {EC_IDEAL, EC_BRUTE, EC_BLOCK,
                                   EC_PROGRESSIVE_PAPER, EC_PROGRESSIVE};
    /* brute first so that the others compare against it */
    static const int32_t order[5] = {EC_BRUTE, EC_BLOCK, EC_IDEAL,
                                     EC_PROGRESSIVE_PAPER, EC_PROGRESSIVE};
    double ms[5], smp[5];
    long pdiff;
    int ok;
    if (argc < 4) {
        fprintf(stderr, "usage: %s VOLUME.nrrd PATH TF [--size N] [--frames N] "
                        "[--reps N] [--threads N] [--step MM] [--grid]\n", argv[0]);
        return 2;
    }
    for (i = 4; i < argc; i++) {
        if (!strcmp(argv[i], "--grid")) grid = 1;
        else if (i + 1 < argc && !strcmp(argv[i], "--size")) size = atoi(argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--frames")) frames = atoi(argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--reps")) reps = atoi(argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--threads")) threads = atoi(argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--step")) step = (float)atof(argv[++i]);
        else {
            fprintf(stderr, "bench: unknown option %s\n", argv[i]);
            return 2;
        }
    }
    if (size < 1 || frames < 1 || reps < 1 || threads < 0) {
        fprintf(stderr, "bench: bad option value\n");
        return 2;
    }
    (void)all;
    if (ec_io_read_nrrd(argv[1], &iv, msg, sizeof msg) != EC_OK ||
        ec_io_read_path(argv[2], &sc.cams, &sc.n_cams, msg, sizeof msg) != EC_OK ||
        ec_io_read_tf(argv[3], &sc.nodes, &sc.n_nodes, msg, sizeof msg) != EC_OK) {
        fprintf(stderr, "bench: %s\n", msg);
        return 1;
    }
    if (frames > sc.n_cams) frames = sc.n_cams;
    ec_ctx_create(NULL, &sc.ctx);
    ec_volume_desc_init(&vd);
    vd.nx = iv.dims[0];
    vd.ny = iv.dims[1];
    vd.nz = iv.dims[2];
    vd.type = iv.type;
    memcpy(vd.spacing, iv.spacing, sizeof vd.spacing);
    memcpy(vd.origin, iv.origin, sizeof vd.origin);
    vd.data = iv.data;
    vd.flags = EC_VOLUME_BORROW;
    if (ec_volume_create(sc.ctx, &vd, &sc.vol) != EC_OK) {
        fprintf(stderr, "bench: %s\n", ec_ctx_last_error(sc.ctx));
        return 1;
    }
    cpu_name(cpu, sizeof cpu);
    printf("# %s: %dx%dx%d, %dx%d image, fov 90, median over %d frames of the best of %d reps, "
           "%d thread(s), scalar kernel (no SIMD), %s, endocast %s\n",
           argv[1], (int)vd.nx, (int)vd.ny, (int)vd.nz, (int)size, (int)size,
           (int)frames, (int)reps, (int)(threads < 1 ? 1 : threads), cpu,
           ec_version_string());
    if (run_methods(&sc, 4, 4, size, frames, reps, threads, step, order, 5, ms,
                    smp, &pdiff, &ok))
        return 1;
    printf("%-18s %10s %8s %12s %10s\n", "method", "ms/frame", "x ideal",
           "samples/frm", "Mray/s");
    for (i = 0; i < 5; i++)
        printf("%-18s %10.2f %8.2f %12.0f %10.2f\n", ec_method_name(order[i]),
               ms[i], ms[i] / ms[2], smp[i],
               (double)size * size / (ms[i] * 1e3));
    printf("lossless (block, ideal, progressive == brute, RGBA and Z bitwise): %s\n",
           ok ? "yes" : "NO");
    printf("progressive_paper: %ld of %ld pixels differ from brute\n", pdiff,
           (long)size * size * frames);
    printf("progressive vs brute: %.2fx faster (%.0f%% less time)\n",
           ms[0] / ms[4], 100.0 * (1.0 - ms[4] / ms[0]));
    if (grid) {
        static const int32_t leaves[2] = {4, 8}, nss[3] = {2, 4, 8};
        static const int32_t prog[1] = {EC_PROGRESSIVE};
        int32_t a, b;
        printf("\nprogressive ms/frame by initial interval (columns) and leaf "
               "size (rows), as the paper's Tables 1-2\n%-6s", "leaf");
        for (b = 0; b < 3; b++) printf(" %8s%d", "Ns=", (int)nss[b]);
        printf("\n");
        for (a = 0; a < 2; a++) {
            printf("%-6d", (int)leaves[a]);
            for (b = 0; b < 3; b++) {
                double m1, s1;
                long pd;
                int ok1;
                if (run_methods(&sc, leaves[a], nss[b], size, frames, reps,
                                threads, step, prog, 1, &m1, &s1, &pd, &ok1))
                    return 1;
                printf(" %9.2f", m1);
            }
            printf("\n");
        }
    }
    ec_volume_destroy(sc.vol);
    ec_ctx_destroy(sc.ctx);
    ec_io_volume_free(&iv);
    ec_io_free(sc.cams);
    ec_io_free(sc.nodes);
    return ok ? 0 : 1;
}
