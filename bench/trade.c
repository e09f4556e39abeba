/* SPDX-License-Identifier: MIT */
/*
 * Speed/accuracy trade-off of the rendering settings, on one scene.
 *
 *   trade VOLUME.nrrd PATH TF NAME OUTDIR [--size N] [--every K]
 *         [--reps N] [--threads N] [--gold-threads N]
 *
 * Every K-th camera of the path (default 8) is rendered once as the gold
 * image (step 1/8 of the smallest spacing, no early ray termination,
 * trilinear, double precision, shaded, progressive: lossless, so the brute
 * force image; on --gold-threads threads, default 2, untimed) and then
 * with each setting of a grid (on --threads, default 1). For each setting it
 * reports the median time per frame (each frame the best of --reps runs)
 * and, pooled over the frames, the error against gold: RMSE and PSNR of
 * premultiplied RGB clamped to [0, 1], the largest absolute channel error,
 * the share of pixels whose largest channel error exceeds 1/255 and 8/255,
 * and |Z - Z_gold| in mm (median and max over pixels hit in both) with the
 * share of pixels hit in only one. Settings that do not shade are compared
 * on what shading leaves alone (A and Z), not on RGB.
 *
 * It also compares progressive_paper with the exact progressive method at
 * the same settings (pixels that differ, by how much, on which frames) and
 * times the renders that ask for less (alpha only, depth only, shading
 * off) against the full one.
 *
 * Output: CSV rows on OUTDIR/trade_NAME.csv, a markdown section on
 * OUTDIR/trade_NAME.md, difference images OUTDIR/trade_diff_NAME_*.png.
 */
#define _POSIX_C_SOURCE 200809L
#include "endocast.h"
#include "ec_io.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAXF 64

typedef struct setting {
    const char *id, *group;
    float step_vox, eps;
    int32_t interp, precision, shade, method, ns, max_level;
    uint32_t outputs;       /* EC_OUT_* of the renderer used */
    int diff_png;           /* write the worst frame's difference image */
    int32_t grad;           /* 0: the library's default gradient, else
                               1 + EC_GRADIENT_* */
} setting;

/* The grid: one factor at a time from the default, plus a few
 * combinations meant for previews. */
static const setting grid[] = {
    {"default", "default", 0.5f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 0, 0},
    {"step0.25", "step", 0.25f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 0, 0},
    {"step1", "step", 1.0f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 0, 0},
    {"step2", "step", 2.0f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 0, 0},
    {"step4", "step", 4.0f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 1, 0},
    {"eps0", "eps", 0.5f, 0.0f, 0, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 0, 0},
    {"eps0.02", "eps", 0.5f, 0.02f, 0, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 0, 0},
    {"eps0.1", "eps", 0.5f, 0.1f, 0, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 1, 0},
    {"nearest", "interp", 0.5f, 1.0f / 256, 1, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 1, 0},
    {"nearest_step1", "interp", 1.0f, 1.0f / 256, 1, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 0, 0},
    {"double", "precision", 0.5f, 1.0f / 256, 0, 1, 1, EC_PROGRESSIVE, 4, -1, 0, 0, 0},
    {"grad_field", "gradient", 0.5f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 0,
     1 + EC_GRADIENT_FIELD},
    {"grad_voxel", "gradient", 0.5f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 0,
     1 + EC_GRADIENT_VOXEL},
    {"grad_cell", "gradient", 0.5f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 1,
     1 + EC_GRADIENT_CELL},
    {"brute_field", "gradient", 0.5f, 1.0f / 256, 0, 0, 1, EC_BRUTE, 4, -1, 0, 0,
     1 + EC_GRADIENT_FIELD},
    {"paper", "method", 0.5f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE_PAPER, 4, -1, 0, 0, 0},
    {"ns4_L0", "preview", 0.5f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 4, 0, 0, 0, 0},
    {"ns4_L1", "preview", 0.5f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 4, 1, 0, 0, 0},
    {"ns8_L0", "preview", 0.5f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 8, 0, 0, 1, 0},
    {"ns8_L1", "preview", 0.5f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 8, 1, 0, 0, 0},
    {"ns8_L2", "preview", 0.5f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 8, 2, 0, 0, 0},
    {"step1_eps0.02", "combo", 1.0f, 0.02f, 0, 0, 1, EC_PROGRESSIVE, 4, -1, 0, 0, 0},
    {"step2_eps0.1_ns8_L1", "combo", 2.0f, 0.1f, 0, 0, 1, EC_PROGRESSIVE, 8, 1, 0, 1, 0},
    /* asking for less: compared on A and Z */
    {"shade_off", "outputs", 0.5f, 1.0f / 256, 0, 0, 0, EC_PROGRESSIVE, 4, -1, 0, 0, 0},
    {"alpha_only", "outputs", 0.5f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 4, -1,
     EC_OUT_ALPHA, 0, 0},
    {"depth_only", "outputs", 0.5f, 1.0f / 256, 0, 0, 1, EC_PROGRESSIVE, 4, -1,
     EC_OUT_DEPTH, 0, 0},
};
#define NSET ((int)(sizeof grid / sizeof grid[0]))

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, size_t n)
{
    if (n == 0) return NAN;
    qsort(v, n, sizeof *v, cmp_d);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static float clamp01(float x) { return x < 0.0f ? 0.0f : x > 1.0f ? 1.0f : x; }

typedef struct err {
    double se, n_ch;          /* RGB squared error and channel count */
    double se_a, n_a;         /* A */
    double max_abs;
    uint64_t px, gt1, gt8;
    uint64_t hit_mismatch;
    double *zerr;             /* |Z - Zg| of pixels hit in both */
    size_t nz, zcap;
} err;

static void err_add_z(err *e, double v)
{
    if (e->nz == e->zcap) {
        e->zcap = e->zcap ? 2 * e->zcap : 65536;
        e->zerr = realloc(e->zerr, e->zcap * sizeof *e->zerr);
        if (!e->zerr) { fprintf(stderr, "trade: out of memory\n"); exit(1); }
    }
    e->zerr[e->nz++] = v;
}

/* Accumulates the error of one frame; returns the frame's RGB squared
 * error (or A's when rgba is NULL). */
static double err_frame(err *e, size_t np, const float *rgba, const float *A,
                        const float *Z, const float *g, const float *gz)
{
    double fse = 0.0;
    size_t p;
    int c;
    for (p = 0; p < np; p++) {
        double pm = 0.0;
        if (rgba) {
            for (c = 0; c < 3; c++) {
                double d = fabs((double)clamp01(rgba[4 * p + c]) -
                                (double)clamp01(g[4 * p + c]));
                e->se += d * d;
                fse += d * d;
                if (d > pm) pm = d;
            }
            e->n_ch += 3;
        }
        if (A || rgba) {
            double a = A ? A[p] : rgba[4 * p + 3];
            double d = fabs((double)clamp01((float)a) - (double)clamp01(g[4 * p + 3]));
            e->se_a += d * d;
            e->n_a += 1;
            if (!rgba) {
                fse += d * d;
                if (d > pm) pm = d;
            }
        }
        if (rgba || A) {
            if (pm > e->max_abs) e->max_abs = pm;
            e->px++;
            e->gt1 += pm > 1.0 / 255.0;
            e->gt8 += pm > 8.0 / 255.0;
        }
        if (Z) {
            int h1 = isfinite(Z[p]) != 0, h2 = isfinite(gz[p]) != 0;
            if (h1 && h2) err_add_z(e, fabs((double)Z[p] - (double)gz[p]));
            else if (h1 != h2) e->hit_mismatch++;
        }
    }
    return fse;
}

/* |a - b| of RGB, times gain, as an opaque PNG. */
static void write_diff(const char *name, const float *a, const float *b,
                       int32_t w, int32_t h, float gain)
{
    size_t np = (size_t)w * h, p;
    float *img = malloc(np * 16);
    char msg[256] = "";
    int c;
    if (!img) return;
    for (p = 0; p < np; p++) {
        for (c = 0; c < 3; c++)
            img[4 * p + c] = clamp01(gain * fabsf(clamp01(a[4 * p + c]) -
                                                  clamp01(b[4 * p + c])));
        img[4 * p + 3] = 1.0f;
    }
    if (ec_io_write_png(name, img, w, h, msg, sizeof msg) != EC_OK)
        fprintf(stderr, "trade: %s: %s\n", name, msg);
    free(img);
}

typedef struct scene {
    ec_ctx *ctx;
    ec_volume *vol;
    ec_pyramid *pyr;
    ec_tf *tf;
    float *cams;
    int32_t n_cams;
    float s_min;
} scene;

static void camera_of(const scene *sc, int32_t i, ec_camera *c)
{
    const float *p = sc->cams + 9 * (size_t)i;
    memcpy(c->eye, p, 12);
    memcpy(c->forward, p + 3, 12);
    memcpy(c->up, p + 6, 12);
    c->fov_deg = 90.0f;
}

static ec_render *mk_render(const scene *sc, int32_t size, uint32_t outputs,
                            int32_t threads)
{
    ec_render_desc rd;
    ec_render *r = NULL;
    ec_render_desc_init(&rd);
    rd.width = rd.height = size;
    rd.outputs = outputs;
    rd.n_threads = threads;
    if (ec_render_create(sc->ctx, sc->pyr, &rd, &r) != EC_OK ||
        ec_render_set_tf(r, sc->tf) != EC_OK) {
        fprintf(stderr, "trade: %s\n", ec_ctx_last_error(sc->ctx));
        exit(1);
    }
    return r;
}

static void settings_of(const scene *sc, const setting *s, ec_settings *st)
{
    ec_settings_init(st);
    st->method = s->method;
    st->ns = s->ns;
    st->step = s->step_vox * sc->s_min;
    st->ert_eps = s->eps;
    st->interp = s->interp;
    st->precision = s->precision;
    st->shade = s->shade;
    st->max_level = s->max_level;
    if (s->grad > 0) st->gradient = s->grad - 1;
}

/* Best of reps runs; returns ms, fills *samples. */
static double timed(ec_render *r, const ec_camera *cam, const ec_settings *st,
                    int32_t reps, uint64_t *samples)
{
    double best = INFINITY;
    int32_t k;
    for (k = 0; k < reps; k++) {
        ec_frame_stats fs;
        memset(&fs, 0, sizeof fs);
        fs.struct_size = sizeof fs;
        if (ec_render_run(r, cam, st, NULL, NULL, &fs) != EC_OK) {
            fprintf(stderr, "trade: %s\n", ec_render_last_error(r));
            exit(1);
        }
        if (fs.ms < best) best = fs.ms;
        *samples = fs.samples;
    }
    return best;
}

int main(int argc, char **argv)
{
    scene sc;
    ec_io_volume iv;
    ec_volume_desc vd;
    float *nodes;
    int32_t n_nodes, size = 256, every = 8, reps = 3, threads = 1, i, f, nf = 0;
    int32_t gold_threads = 2;
    int32_t frames[MAXF];
    char msg[256], path[1024];
    const char *name, *outdir;
    size_t np;
    float *gold, *goldz;
    ec_render *r_full, *r_alpha, *r_depth, *r_gold;
    double ms[NSET][MAXF], smp[NSET], frame_se[NSET][MAXF];
    err E[NSET];
    FILE *csv, *md;
    if (argc < 6) {
        fprintf(stderr, "usage: %s VOLUME.nrrd PATH TF NAME OUTDIR [--size N] "
                        "[--every K] [--reps N] [--threads N] [--gold-threads N]\n", argv[0]);
        return 2;
    }
    name = argv[4];
    outdir = argv[5];
    for (i = 6; i < argc; i++) {
        if (i + 1 < argc && !strcmp(argv[i], "--size")) size = atoi(argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--every")) every = atoi(argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--reps")) reps = atoi(argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--threads")) threads = atoi(argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--gold-threads"))
            gold_threads = atoi(argv[++i]);
        else {
            fprintf(stderr, "trade: unknown option %s\n", argv[i]);
            return 2;
        }
    }
    if (size < 8 || every < 1 || reps < 1 || threads < 0 || gold_threads < 0) {
        fprintf(stderr, "trade: bad option value\n");
        return 2;
    }
    if (ec_io_read_nrrd(argv[1], NULL, &iv, msg, sizeof msg) != EC_OK ||
        ec_io_read_path(argv[2], NULL, &sc.cams, &sc.n_cams, msg, sizeof msg) != EC_OK ||
        ec_io_read_tf(argv[3], NULL, &nodes, &n_nodes, msg, sizeof msg) != EC_OK) {
        fprintf(stderr, "trade: %s\n", msg);
        return 1;
    }
    ec_ctx_create(NULL, &sc.ctx);
    ec_io_volume_desc(&iv, 1, &vd);
    if (ec_volume_create(sc.ctx, &vd, &sc.vol) != EC_OK ||
        ec_pyramid_build(sc.ctx, sc.vol, 4, &sc.pyr) != EC_OK ||
        ec_tf_create_from_nodes(sc.ctx, nodes, n_nodes, 4096, 0.0f, &sc.tf) != EC_OK) {
        fprintf(stderr, "trade: %s\n", ec_ctx_last_error(sc.ctx));
        return 1;
    }
    sc.s_min = vd.spacing[0];
    if (vd.spacing[1] < sc.s_min) sc.s_min = vd.spacing[1];
    if (vd.spacing[2] < sc.s_min) sc.s_min = vd.spacing[2];
    for (f = 0; f < sc.n_cams && nf < MAXF; f += every) frames[nf++] = f;
    np = (size_t)size * size;
    gold = malloc(np * 16 * (size_t)nf);
    goldz = malloc(np * 4 * (size_t)nf);
    if (!gold || !goldz) return 1;
    r_full = mk_render(&sc, size, EC_OUT_RGBA | EC_OUT_DEPTH, threads);
    r_alpha = mk_render(&sc, size, EC_OUT_ALPHA, threads);
    r_depth = mk_render(&sc, size, EC_OUT_DEPTH, threads);
    r_gold = mk_render(&sc, size, EC_OUT_RGBA | EC_OUT_DEPTH, gold_threads);
    memset(E, 0, sizeof E);
    memset(smp, 0, sizeof smp);

    /* gold */
    {
        ec_settings st;
        double gms = 0.0;
        ec_settings_init(&st);
        st.method = EC_PROGRESSIVE;
        st.step = 0.125f * sc.s_min;
        st.ert_eps = 0.0f;
        st.precision = EC_PRECISION_DOUBLE;
        st.gradient = EC_GRADIENT_FIELD;
        for (f = 0; f < nf; f++) {
            ec_camera cam;
            uint64_t s;
            camera_of(&sc, frames[f], &cam);
            gms += timed(r_gold, &cam, &st, 1, &s);
            memcpy(gold + np * 4 * f, ec_render_output(r_gold, EC_OUT_RGBA), np * 16);
            memcpy(goldz + np * f, ec_render_output(r_gold, EC_OUT_DEPTH), np * 4);
        }
        fprintf(stderr, "trade %s: gold %d frames, %.0f ms a frame on %d thread(s)\n",
                name, (int)nf, gms / nf, (int)gold_threads);
        ec_render_destroy(r_gold);
    }

    /* the grid, frame by frame so that machine noise hits all settings */
    for (f = 0; f < nf; f++) {
        ec_camera cam;
        int32_t k;
        camera_of(&sc, frames[f], &cam);
        {
            /* warm-up: the frame's first render pays for cold caches */
            ec_settings st;
            uint64_t sm;
            settings_of(&sc, &grid[0], &st);
            (void)timed(r_full, &cam, &st, 1, &sm);
        }
        for (k = 0; k < NSET; k++) {
            const setting *s = &grid[k];
            ec_render *r = s->outputs == EC_OUT_ALPHA ? r_alpha
                           : s->outputs == EC_OUT_DEPTH ? r_depth : r_full;
            ec_settings st;
            uint64_t sm;
            const float *rgba, *A, *Z;
            settings_of(&sc, s, &st);
            ms[k][f] = timed(r, &cam, &st, reps, &sm);
            smp[k] += (double)sm / nf;
            rgba = s->shade && !s->outputs ? ec_render_output(r, EC_OUT_RGBA) : NULL;
            A = s->outputs == EC_OUT_ALPHA ? ec_render_output(r, EC_OUT_ALPHA) : NULL;
            Z = ec_render_output(r, EC_OUT_DEPTH);
            if (!s->shade) {
                /* shading off: compare A (RGBA's fourth channel) */
                static float *tmpa;
                const float *o = ec_render_output(r, EC_OUT_RGBA);
                size_t p;
                if (!tmpa) tmpa = malloc(np * 4);
                for (p = 0; p < np; p++) tmpa[p] = o[4 * p + 3];
                A = tmpa;
            }
            frame_se[k][f] = err_frame(&E[k], np, rgba, A, Z, gold + np * 4 * f,
                                       goldz + np * f);
        }
        fprintf(stderr, "trade %s: frame %d/%d\n", name, (int)f + 1, (int)nf);
    }

    /* difference images of the worst frame of some settings */
    for (i = 0; i < NSET; i++) {
        int32_t k, worst = 0;
        ec_settings st;
        ec_camera cam;
        if (!grid[i].diff_png) continue;
        for (k = 1; k < nf; k++)
            if (frame_se[i][k] > frame_se[i][worst]) worst = k;
        camera_of(&sc, frames[worst], &cam);
        settings_of(&sc, &grid[i], &st);
        if (ec_render_run(r_full, &cam, &st, NULL, NULL, NULL) != EC_OK) return 1;
        snprintf(path, sizeof path, "%s/trade_diff_%s_%s_x8.png", outdir, name,
                 grid[i].id);
        write_diff(path, ec_render_output(r_full, EC_OUT_RGBA),
                   gold + np * 4 * worst, size, size, 8.0f);
    }

    /* CSV and markdown */
    snprintf(path, sizeof path, "%s/trade_%s.csv", outdir, name);
    csv = fopen(path, "w");
    snprintf(path, sizeof path, "%s/trade_%s.md", outdir, name);
    md = fopen(path, "w");
    if (!csv || !md) {
        fprintf(stderr, "trade: cannot write in %s\n", outdir);
        return 1;
    }
    fprintf(csv, "scene,setting,group,step_vox,eps,interp,precision,gradient,shade,method,ns,"
                 "max_level,outputs,frames,ms_median,ms_ratio,samples_per_frame,"
                 "compared,rmse,psnr_db,max_abs,share_gt1,share_gt8,a_rmse,"
                 "z_median_mm,z_max_mm,hit_mismatch_share\n");
    fprintf(md, "### %s (%dx%d, %d frames: every %d-th of the %d path cameras; "
                "%d thread(s); each frame the best of %d runs; gold: step 1/8 "
                "voxel, eps 0, trilinear, double, gradient field)\n\n",
            name, (int)size, (int)size, (int)nf, (int)every, (int)sc.n_cams,
            (int)(threads < 1 ? 1 : threads), (int)reps);
    fprintf(md, "| setting | ms/frame | x default | samples/frame | compared | PSNR dB "
                "| RMSE | max err | >1/255 | >8/255 | Z median mm | Z max mm |\n"
                "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    {
        double ms_def = median(ms[0], (size_t)nf);
        int32_t def_grad;
        {
            ec_settings d;
            ec_settings_init(&d);
            def_grad = d.gradient;
        }
        for (i = 0; i < NSET; i++) {
            const setting *s = &grid[i];
            err *e = &E[i];
            double m = median(ms[i], (size_t)nf);
            int rgb = e->n_ch > 0;
            double rmse = rgb ? sqrt(e->se / e->n_ch) : sqrt(e->se_a / e->n_a);
            double psnr = rmse > 0 ? 20.0 * log10(1.0 / rmse) : INFINITY;
            double zmed = median(e->zerr, e->nz);
            double zmax = 0.0;
            size_t q;
            const char *cmpd = rgb ? "rgb" : s->outputs == EC_OUT_DEPTH ? "z" : "alpha";
            char outs[16];
            for (q = 0; q < e->nz; q++)
                if (e->zerr[q] > zmax) zmax = e->zerr[q];
            snprintf(outs, sizeof outs, "%s",
                     s->outputs == EC_OUT_ALPHA ? "alpha"
                     : s->outputs == EC_OUT_DEPTH ? "depth" : "rgba+depth");
            fprintf(csv, "%s,%s,%s,%g,%g,%s,%s,%s,%d,%s,%d,%d,%s,%d,%.3f,%.3f,%.0f,%s,",
                    name, s->id, s->group, (double)s->step_vox, (double)s->eps,
                    s->interp ? "nearest" : "trilinear",
                    s->precision ? "double" : "float",
                    ec_gradient_name(s->grad > 0 ? s->grad - 1 : def_grad), (int)s->shade,
                    ec_method_name(s->method), (int)s->ns, (int)s->max_level, outs,
                    (int)nf, m, m / ms_def, smp[i], cmpd);
            if (s->outputs == EC_OUT_DEPTH)
                fprintf(csv, ",,,,,,");
            else
                fprintf(csv, "%.6g,%.3f,%.6g,%.6g,%.6g,%.6g,", rmse, psnr, e->max_abs,
                        (double)e->gt1 / e->px, (double)e->gt8 / e->px,
                        sqrt(e->se_a / e->n_a));
            if (e->nz)
                fprintf(csv, "%.6g,%.6g,%.6g\n", zmed, zmax,
                        (double)e->hit_mismatch / (double)(np * nf));
            else
                fprintf(csv, ",,\n");
            fprintf(md, "| %s | %.1f | %.2f | %.2fM | %s | ", s->id, m, m / ms_def,
                    smp[i] / 1e6, cmpd);
            if (s->outputs == EC_OUT_DEPTH)
                fprintf(md, "- | - | - | - | - | ");
            else
                fprintf(md, "%.1f | %.2g | %.3f | %.2f%% | %.2f%% | ", psnr, rmse,
                        e->max_abs, 100.0 * e->gt1 / e->px, 100.0 * e->gt8 / e->px);
            if (e->nz) fprintf(md, "%.3g | %.3g |\n", zmed, zmax);
            else fprintf(md, "- | - |\n");
        }
    }

    /* the published rule against exact progressive, same settings */
    {
        ec_settings st;
        float *ex = malloc(np * 16), *exz = malloc(np * 4);
        uint64_t total = 0;
        double dmax = 0.0;
        int32_t worst = -1;
        uint64_t worst_n = 0;
        if (!ex || !exz) return 1;
        settings_of(&sc, &grid[0], &st);
        fprintf(md, "\nprogressive_paper against exact progressive (default "
                    "settings): frames with differing pixels:");
        for (f = 0; f < nf; f++) {
            ec_camera cam;
            const float *o, *z;
            uint64_t n = 0;
            size_t p;
            int c;
            camera_of(&sc, frames[f], &cam);
            st.method = EC_PROGRESSIVE;
            if (ec_render_run(r_full, &cam, &st, NULL, NULL, NULL) != EC_OK) return 1;
            memcpy(ex, ec_render_output(r_full, EC_OUT_RGBA), np * 16);
            memcpy(exz, ec_render_output(r_full, EC_OUT_DEPTH), np * 4);
            st.method = EC_PROGRESSIVE_PAPER;
            if (ec_render_run(r_full, &cam, &st, NULL, NULL, NULL) != EC_OK) return 1;
            o = ec_render_output(r_full, EC_OUT_RGBA);
            z = ec_render_output(r_full, EC_OUT_DEPTH);
            for (p = 0; p < np; p++) {
                if (memcmp(o + 4 * p, ex + 4 * p, 16) || memcmp(z + p, exz + p, 4)) {
                    n++;
                    for (c = 0; c < 4; c++) {
                        double d = fabs((double)o[4 * p + c] - (double)ex[4 * p + c]);
                        if (d > dmax) dmax = d;
                    }
                }
            }
            if (n) fprintf(md, " camera %d: %llu px;", (int)frames[f],
                           (unsigned long long)n);
            total += n;
            if (n > worst_n) {
                worst_n = n;
                worst = f;
            }
            if (n && f == worst) {
                snprintf(path, sizeof path, "%s/trade_diff_%s_paper_vs_exact_x8.png",
                         outdir, name);
                write_diff(path, o, ex, size, size, 8.0f);
            }
        }
        fprintf(md, " %s\n\nIn all: %llu of %llu pixels differ (%.4f%%), largest "
                    "channel difference %.4f%s.\n\n",
                total ? "" : "none;", (unsigned long long)total,
                (unsigned long long)(np * nf), 100.0 * total / (double)(np * nf), dmax,
                total ? "; the worst frame's difference image (x8) is "
                        "trade_diff_<scene>_paper_vs_exact_x8.png"
                      : "");
        free(ex);
        free(exz);
    }

    /* asking for less, side by side */
    {
        ec_settings st;
        double t[4][MAXF], s4[4] = {0, 0, 0, 0};
        static const char *const what[4] = {"full (RGBA + Z)", "shading off",
                                            "alpha only", "depth only"};
        int same_a = 1, same_z = 1;
        float *fa = malloc(np * 4), *fz = malloc(np * 4);
        if (!fa || !fz) return 1;
        for (f = 0; f < nf; f++) {
            ec_camera cam;
            uint64_t sm;
            size_t p;
            camera_of(&sc, frames[f], &cam);
            settings_of(&sc, &grid[0], &st);
            t[0][f] = timed(r_full, &cam, &st, reps, &sm);
            s4[0] += (double)sm / nf;
            for (p = 0; p < np; p++) fa[p] = ec_render_output(r_full, EC_OUT_RGBA)[4 * p + 3];
            memcpy(fz, ec_render_output(r_full, EC_OUT_DEPTH), np * 4);
            t[2][f] = timed(r_alpha, &cam, &st, reps, &sm);
            s4[2] += (double)sm / nf;
            same_a &= memcmp(fa, ec_render_output(r_alpha, EC_OUT_ALPHA), np * 4) == 0;
            t[3][f] = timed(r_depth, &cam, &st, reps, &sm);
            s4[3] += (double)sm / nf;
            same_z &= memcmp(fz, ec_render_output(r_depth, EC_OUT_DEPTH), np * 4) == 0;
            st.shade = 0;
            t[1][f] = timed(r_full, &cam, &st, reps, &sm);
            s4[1] += (double)sm / nf;
        }
        fprintf(md, "Renders that ask for less (default settings, progressive), "
                    "side by side:\n\n| render | ms/frame | x full | samples/frame |\n"
                    "|---|---|---|---|\n");
        {
            double full = median(t[0], (size_t)nf);
            for (i = 0; i < 4; i++) {
                double m = median(t[i], (size_t)nf);
                fprintf(md, "| %s | %.1f | %.2f | %.2fM |\n", what[i], m, m / full,
                        s4[i] / 1e6);
            }
        }
        fprintf(md, "\nalpha-only A equals the full render's A bit for bit: %s; "
                    "depth-only Z equals the full render's Z bit for bit: %s.\n\n",
                same_a ? "yes" : "NO", same_z ? "yes" : "NO");
        free(fa);
        free(fz);
    }
    fclose(csv);
    fclose(md);
    ec_render_destroy(r_full);
    ec_render_destroy(r_alpha);
    ec_render_destroy(r_depth);
    ec_tf_destroy(sc.tf);
    ec_pyramid_destroy(sc.pyr);
    ec_volume_destroy(sc.vol);
    ec_ctx_destroy(sc.ctx);
    ec_io_volume_free(&iv);
    ec_io_free(NULL, sc.cams);
    ec_io_free(NULL, nodes);
    for (i = 0; i < NSET; i++) free(E[i].zerr);
    free(gold);
    free(goldz);
    return 0;
}
