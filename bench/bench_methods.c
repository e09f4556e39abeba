/* SPDX-License-Identifier: MIT */
/*
 * Method benchmark on one scene (a volume, a camera path and a TF):
 *
 *   table 3   every method on the fly-through: time per frame, ratio to
 *             ideal skipping, samples per pixel, pixels that differ from
 *             brute force (the paper's Table 3);
 *   grid      progressive by initial interval Ns and leaf block size:
 *             initial rendering (level 0), refinement (the other levels)
 *             and total (the paper's Tables 1-2);
 *   scaling   brute, ideal and progressive per instruction set at one
 *             thread, and per thread count with the best instruction set;
 *   sizes     brute and progressive at several image sizes (--sizes,
 *             default 256,512,1024) on --size-frames frames (default 6).
 * Table 3 and sizes also run brute force with the field gradient (SPEC 4's
 * reference), the baseline of the speed targets; it is another image when
 * the default gradient is not field, so it is not compared bit for bit.
 *
 *   bench_methods VOLUME.nrrd PATH.txt TF.txt --scene NAME --out DIR
 *                 [--size N] [--frames N] [--step MM] [--reps N]
 *                 [--grid-reps N] [--scaling-reps N] [--threads-list 1,2]
 *                 [--only table3,grid,scaling,sizes] [--sizes 256,512]
 *                 [--size-frames N]
 *
 * A measurement is a list of variants (renderer, method, Ns, ISA). Every
 * frame is rendered by every variant in turn, so that noise from other work
 * on the machine hits all of them alike. The first variant is always brute
 * force at one thread with the scalar kernel: every other variant's image
 * (RGBA and Z) is compared with it bit for bit. Before timing, each variant
 * renders the first frame once (warm-up: the lazy classification after a TF
 * change and any distance map are built there). A frame's time is the best
 * of the reps (interference only ever adds time); the tables give the
 * median over frames and the spread as p10/p90 and min/max.
 *
 * Rows are appended to DIR/scenes.csv, DIR/table3_methods.csv,
 * DIR/table12_ns_leaf.csv, DIR/isa.csv, DIR/threads.csv and DIR/sizes.csv (a header is
 * written when a file is new). Methods this build lacks (the distance map
 * method is looked up by name) and instruction sets the build or CPU lacks
 * are skipped with a note. The exit status is 1 if a lossless method ever
 * differs from brute force.
 */
#define _POSIX_C_SOURCE 200809L
#include "endocast.h"
#include "ec_io.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_REND 8
#define MAX_VAR 48

/* ------------------------------------------------------------ statistics */

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Spread of n values: median, p10, p90 (linear between order statistics),
 * min, max. */
typedef struct spread {
    double med, p10, p90, min, max;
} spread;

static double pct_sorted(const double *v, int n, double p)
{
    double x = p * (n - 1);
    int i = (int)x;
    if (i >= n - 1) return v[n - 1];
    return v[i] + (x - i) * (v[i + 1] - v[i]);
}

static spread spread_of(const double *v, int n)
{
    spread s;
    double *t = malloc(sizeof *t * (size_t)n);
    memset(&s, 0, sizeof s);
    if (!t || n < 1) {
        free(t);
        return s;
    }
    memcpy(t, v, sizeof *t * (size_t)n);
    qsort(t, (size_t)n, sizeof *t, cmp_d);
    s.med = pct_sorted(t, n, 0.5);
    s.p10 = pct_sorted(t, n, 0.1);
    s.p90 = pct_sorted(t, n, 0.9);
    s.min = t[0];
    s.max = t[n - 1];
    free(t);
    return s;
}

static double mean_of(const double *v, int n)
{
    double s = 0.0;
    int i;
    for (i = 0; i < n; i++) s += v[i];
    return n ? s / n : 0.0;
}

/* ------------------------------------------------------------- scene */

typedef struct scene {
    const char *name;
    ec_ctx *ctx;
    ec_volume *vol;
    int32_t dims[3];
    float spacing[3];
    float *cams;
    int32_t n_cams;
    float *nodes;
    int32_t n_nodes;
    ec_tf *tf;
    int32_t size, frames;
    float step;            /* fixed step, mm (never 0 here) */
    int32_t *cam_of_frame; /* path camera of each benchmark frame */
} scene;

static void camera_of(const scene *sc, int32_t frame, ec_camera *c)
{
    const float *p = sc->cams + 9 * (size_t)sc->cam_of_frame[frame];
    memcpy(c->eye, p, 12);
    memcpy(c->forward, p + 3, 12);
    memcpy(c->up, p + 6, 12);
    c->fov_deg = 90.0f;
}

/* ------------------------------------------------------- renderers */

typedef struct rend {
    int32_t leaf, threads;
    uint32_t methods;
    ec_pyramid *pyr;       /* owned unless shared with an earlier rend */
    int own_pyr;
    ec_render *r;
} rend;

typedef struct rends {
    rend v[MAX_REND];
    int n;
} rends;

/* Index of a renderer with this leaf, thread count and method mask,
 * created on first use; -1 on failure. Pyramids are shared by leaf. */
static int rend_get(const scene *sc, rends *rs, int32_t leaf, int32_t threads,
                    uint32_t methods)
{
    ec_render_desc rd;
    rend *e;
    int i;
    for (i = 0; i < rs->n; i++)
        if (rs->v[i].leaf == leaf && rs->v[i].threads == threads &&
            rs->v[i].methods == methods)
            return i;
    if (rs->n == MAX_REND) return -1;
    e = &rs->v[rs->n];
    memset(e, 0, sizeof *e);
    e->leaf = leaf;
    e->threads = threads;
    e->methods = methods;
    for (i = 0; i < rs->n; i++)
        if (rs->v[i].leaf == leaf) {
            e->pyr = rs->v[i].pyr;
            break;
        }
    if (!e->pyr) {
        if (ec_pyramid_build(sc->ctx, sc->vol, leaf, &e->pyr) != EC_OK) {
            fprintf(stderr, "bench: %s\n", ec_ctx_last_error(sc->ctx));
            return -1;
        }
        e->own_pyr = 1;
    }
    ec_render_desc_init(&rd);
    rd.width = rd.height = sc->size;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
    rd.methods = methods;
    rd.n_threads = threads;
    if (ec_render_create(sc->ctx, e->pyr, &rd, &e->r) != EC_OK ||
        ec_render_set_tf(e->r, sc->tf) != EC_OK) {
        fprintf(stderr, "bench: %s\n", ec_ctx_last_error(sc->ctx));
        if (e->own_pyr) ec_pyramid_destroy(e->pyr);
        return -1;
    }
    return rs->n++;
}

static void rends_free(rends *rs)
{
    int i;
    for (i = rs->n - 1; i >= 0; i--) ec_render_destroy(rs->v[i].r);
    for (i = rs->n - 1; i >= 0; i--)
        if (rs->v[i].own_pyr) ec_pyramid_destroy(rs->v[i].pyr);
    rs->n = 0;
}

/* --------------------------------------------------------- variants */

typedef struct variant {
    int rend;
    int32_t method, ns, isa;
    int32_t gradient;        /* EC_GRADIENT_*, or -1: the library default */
    /* per frame, of the fastest rep */
    double *ms, *ms0, *spp;
    long diff;               /* pixels differing from the reference */
    int32_t isa_ran;         /* EC_ISA_* the frames ran with */
    double classify_ms, distance_ms; /* seen in the warm-up frame */
    uint64_t distance_bytes;
} variant;

typedef struct varlist {
    variant v[MAX_VAR];
    int n;
} varlist;

/* Index of the variant, added on first use; -1 if the list is full. */
static int var_get_g(varlist *vl, int rend_i, int32_t method, int32_t ns,
                     int32_t isa, int32_t gradient)
{
    variant *v;
    int i;
    for (i = 0; i < vl->n; i++)
        if (vl->v[i].rend == rend_i && vl->v[i].method == method &&
            vl->v[i].ns == ns && vl->v[i].isa == isa &&
            vl->v[i].gradient == gradient)
            return i;
    if (vl->n == MAX_VAR) return -1;
    v = &vl->v[vl->n];
    memset(v, 0, sizeof *v);
    v->rend = rend_i;
    v->method = method;
    v->ns = ns;
    v->isa = isa;
    v->gradient = gradient;
    return vl->n++;
}

/* A variant with the library's default gradient. */
static int var_get(varlist *vl, int rend_i, int32_t method, int32_t ns,
                   int32_t isa)
{
    return var_get_g(vl, rend_i, method, ns, isa, -1);
}

/* The gradient a variant renders with. */
static int32_t grad_of(const variant *v)
{
    ec_settings st;
    if (v->gradient >= 0) return v->gradient;
    ec_settings_init(&st);
    return st.gradient;
}

static void vars_free(varlist *vl)
{
    int i;
    for (i = 0; i < vl->n; i++) {
        free(vl->v[i].ms);
        free(vl->v[i].ms0);
        free(vl->v[i].spp);
    }
    vl->n = 0;
}

static int render_once(const scene *sc, ec_render *r, const variant *v,
                       int32_t frame, ec_frame_stats *fs)
{
    ec_settings st;
    ec_camera cam;
    camera_of(sc, frame, &cam);
    ec_settings_init(&st);
    st.method = v->method;
    st.ns = v->ns;
    st.isa = v->isa;
    st.step = sc->step;
    if (v->gradient >= 0) st.gradient = v->gradient;
    memset(fs, 0, sizeof *fs);
    fs->struct_size = sizeof *fs;
    if (ec_render_run(r, &cam, &st, NULL, NULL, fs) != EC_OK) {
        fprintf(stderr, "bench: %s: %s\n", ec_method_name(v->method),
                ec_render_last_error(r));
        return 1;
    }
    return 0;
}

/* Renders every frame with every variant (variant 0 is the reference). */
static int run_variants(const scene *sc, rends *rs, varlist *vl, int32_t reps)
{
    size_t np = (size_t)sc->size * (size_t)sc->size, q;
    float *ref = malloc(np * 16), *refz = malloc(np * 4);
    int32_t f, rr;
    int i;
    if (!ref || !refz) return 1;
    for (i = 0; i < vl->n; i++) {
        variant *v = &vl->v[i];
        ec_frame_stats fs;
        v->ms = calloc((size_t)sc->frames, sizeof *v->ms);
        v->ms0 = calloc((size_t)sc->frames, sizeof *v->ms0);
        v->spp = calloc((size_t)sc->frames, sizeof *v->spp);
        if (!v->ms || !v->ms0 || !v->spp) return 1;
        if (render_once(sc, rs->v[v->rend].r, v, 0, &fs)) return 1;
        v->classify_ms = fs.classify_ms;
        v->distance_ms = fs.distance_ms;
        v->distance_bytes = fs.distance_bytes;
        v->isa_ran = fs.isa;
    }
    for (f = 0; f < sc->frames; f++) {
        for (i = 0; i < vl->n; i++) {
            variant *v = &vl->v[i];
            ec_render *r = rs->v[v->rend].r;
            double best = -1.0, best0 = 0.0;
            const float *o, *z;
            ec_frame_stats fs;
            for (rr = 0; rr < reps; rr++) {
                if (render_once(sc, r, v, f, &fs)) return 1;
                if (best < 0.0 || fs.ms < best) {
                    best = fs.ms;
                    best0 = fs.n_levels > 0 ? fs.levels[0].ms : fs.ms;
                }
            }
            v->ms[f] = best;
            v->ms0[f] = best0;
            v->spp[f] = (double)fs.samples / (double)np;
            o = ec_render_output(r, EC_OUT_RGBA);
            z = ec_render_output(r, EC_OUT_DEPTH);
            if (i == 0) {
                memcpy(ref, o, np * 16);
                memcpy(refz, z, np * 4);
            } else if (grad_of(v) != grad_of(&vl->v[0])) {
                v->diff = -1;      /* another image: not compared */
            } else {
                long d = 0;
                for (q = 0; q < np; q++)
                    d += memcmp(ref + 4 * q, o + 4 * q, 16) != 0 ||
                         memcmp(refz + q, z + q, 4) != 0;
                v->diff += d;
            }
        }
    }
    free(ref);
    free(refz);
    return 0;
}

/* --------------------------------------------------------- CSV output */

static FILE *csv_open(const char *dir, const char *file, const char *header)
{
    char path[1024];
    FILE *f;
    snprintf(path, sizeof path, "%s/%s", dir, file);
    f = fopen(path, "a");
    if (!f) {
        fprintf(stderr, "bench: cannot write %s\n", path);
        return NULL;
    }
    fseek(f, 0, SEEK_END);
    if (ftell(f) == 0) fprintf(f, "%s\n", header);
    return f;
}

static void put_spread(FILE *f, spread s)
{
    fprintf(f, ",%.3f,%.3f,%.3f,%.3f,%.3f", s.med, s.p10, s.p90, s.min, s.max);
}

/* Lossless methods must never differ from brute force. */
static int is_lossless(int32_t method)
{
    return method != EC_PROGRESSIVE_PAPER;
}

/* ------------------------------------------------------------ table 3 */

static int table3(const scene *sc, const char *out, int32_t reps, int *bad)
{
    static const char *const names[] = {"ideal", "brute", "distance", "block",
                                        "progressive_paper", "progressive"};
    int32_t ids[7], n = 0, k;
    uint32_t mask = 0;
    rends rs;
    varlist vl;
    int ri, vi[7], ideal = -1, brute = -1, prog = -1, bfield = -1;
    FILE *f;
    memset(&rs, 0, sizeof rs);
    memset(&vl, 0, sizeof vl);
    for (k = 0; k < 6; k++) {
        int32_t m;
        if (ec_method_from_name(names[k], &m) != EC_OK) {
            printf("note: method %s is not in this build, skipped\n", names[k]);
            continue;
        }
        ids[n++] = m;
        mask |= EC_METHOD_BIT(m);
    }
    ri = rend_get(sc, &rs, 4, 1, mask);
    if (ri < 0) return 1;
    /* brute at one thread with the scalar kernel first: the reference; then
     * the paper's order, all with the best instruction set */
    var_get(&vl, ri, EC_BRUTE, 4, EC_ISA_SCALAR);
    for (k = 0; k < n; k++) vi[k] = var_get(&vl, ri, ids[k], 4, ec_isa_best());
    /* and brute force with the reference gradient, the baseline of the
     * speed targets (another image when the default gradient differs) */
    vi[n] = var_get_g(&vl, ri, EC_BRUTE, 4, ec_isa_best(), EC_GRADIENT_FIELD);
    ids[n] = EC_BRUTE;
    if (run_variants(sc, &rs, &vl, reps)) return 1;
    for (k = 0; k < n; k++) {
        if (ids[k] == EC_IDEAL) ideal = vi[k];
        if (ids[k] == EC_BRUTE) brute = vi[k];
        if (ids[k] == EC_PROGRESSIVE) prog = vi[k];
    }
    bfield = vi[n];
    f = csv_open(out, "table3_methods.csv",
                 "scene,method,gradient,isa,threads,leaf,ns,frames,reps,ms_med,"
                 "ms_p10,ms_p90,ms_min,ms_max,ratio_ideal,samples_per_px,"
                 "msamples_per_s_med,diff_px,pixels,lossless,distance_ms,"
                 "distance_mb");
    if (!f) return 1;
    printf("%-18s %-8s %9s %9s %9s %8s %9s %10s\n", "method", "gradient",
           "ms_med", "ms_p10", "ms_p90", "x ideal", "smp/px", "px differ");
    for (k = 0; k <= n; k++) {
        const variant *v = &vl.v[vi[k]];
        spread s = spread_of(v->ms, sc->frames);
        double ideal_med = ideal >= 0 ? spread_of(vl.v[ideal].ms, sc->frames).med
                                      : 0.0;
        double *rate = malloc(sizeof *rate * (size_t)sc->frames);
        int32_t q;
        if (!rate) return 1;
        for (q = 0; q < sc->frames; q++)
            rate[q] = v->spp[q] * sc->size * sc->size / (v->ms[q] * 1e3);
        fprintf(f, "%s,%s,%s,%s,1,4,4,%d,%d", sc->name, ec_method_name(v->method),
                ec_gradient_name(grad_of(v)), ec_isa_name(v->isa_ran),
                (int)sc->frames, (int)reps);
        put_spread(f, s);
        fprintf(f, ",%.4f,%.3f,%.3f,%ld,%ld,%d,%.3f,%.3f\n",
                ideal_med > 0 ? s.med / ideal_med : 0.0,
                mean_of(v->spp, sc->frames), spread_of(rate, sc->frames).med,
                v->diff, (long)sc->size * sc->size * sc->frames,
                is_lossless(v->method), v->distance_ms,
                (double)v->distance_bytes / 1048576.0);
        printf("%-18s %-8s %9.2f %9.2f %9.2f %8.2f %9.2f %10ld\n",
               ec_method_name(v->method), ec_gradient_name(grad_of(v)), s.med,
               s.p10, s.p90, ideal_med > 0 ? s.med / ideal_med : 0.0,
               mean_of(v->spp, sc->frames), v->diff);
        if (is_lossless(v->method) && v->diff > 0) *bad = 1;
        free(rate);
    }
    fclose(f);
    if (brute >= 0 && prog >= 0 && ideal >= 0) {
        double b = spread_of(vl.v[brute].ms, sc->frames).med;
        double p = spread_of(vl.v[prog].ms, sc->frames).med;
        printf("brute/progressive %.2f, brute/ideal %.2f, brute with gradient "
               "field/progressive %.2f (medians)\n", b / p,
               b / spread_of(vl.v[ideal].ms, sc->frames).med,
               spread_of(vl.v[bfield].ms, sc->frames).med / p);
    }
    {
        double cls = 0.0;
        int i;
        for (i = 0; i < vl.n; i++)
            if (vl.v[i].classify_ms > cls) cls = vl.v[i].classify_ms;
        printf("classification after the TF change (warm-up frame): %.1f ms\n",
               cls);
    }
    vars_free(&vl);
    rends_free(&rs);
    return 0;
}

/* ------------------------------------------------------- tables 1-2 */

static int grid(const scene *sc, const char *out, int32_t reps, int *bad)
{
    static const int32_t leaves[4] = {2, 4, 8, 16}, nss[3] = {2, 4, 8};
    const uint32_t mask = EC_METHOD_BIT(EC_BRUTE) | EC_METHOD_BIT(EC_PROGRESSIVE);
    rends rs;
    varlist vl;
    int vi[4][3], a, b;
    FILE *f;
    memset(&rs, 0, sizeof rs);
    memset(&vl, 0, sizeof vl);
    a = rend_get(sc, &rs, 4, 1, mask);
    if (a < 0) return 1;
    var_get(&vl, a, EC_BRUTE, 4, EC_ISA_SCALAR);
    for (a = 0; a < 4; a++) {
        int ri = rend_get(sc, &rs, leaves[a], 1, mask);
        if (ri < 0) return 1;
        for (b = 0; b < 3; b++)
            vi[a][b] = var_get(&vl, ri, EC_PROGRESSIVE, nss[b], ec_isa_best());
    }
    if (run_variants(sc, &rs, &vl, reps)) return 1;
    f = csv_open(out, "table12_ns_leaf.csv",
                 "scene,leaf,ns,isa,frames,reps,initial_med,initial_p10,"
                 "initial_p90,initial_min,initial_max,refine_med,refine_p10,"
                 "refine_p90,refine_min,refine_max,total_med,total_p10,"
                 "total_p90,total_min,total_max,samples_per_px,diff_px");
    if (!f) return 1;
    printf("progressive: initial / refinement / total ms (medians over frames)\n"
           "%-6s", "leaf");
    for (b = 0; b < 3; b++) printf("   %-22s", b == 0 ? "Ns=2" : b == 1 ? "Ns=4" : "Ns=8");
    printf("\n");
    for (a = 0; a < 4; a++) {
        printf("%-6d", (int)leaves[a]);
        for (b = 0; b < 3; b++) {
            const variant *v = &vl.v[vi[a][b]];
            double *ref = malloc(sizeof *ref * (size_t)sc->frames);
            spread s0, s1, st;
            int32_t q;
            if (!ref) return 1;
            for (q = 0; q < sc->frames; q++) ref[q] = v->ms[q] - v->ms0[q];
            s0 = spread_of(v->ms0, sc->frames);
            s1 = spread_of(ref, sc->frames);
            st = spread_of(v->ms, sc->frames);
            fprintf(f, "%s,%d,%d,%s,%d,%d", sc->name, (int)leaves[a],
                    (int)nss[b], ec_isa_name(v->isa_ran), (int)sc->frames,
                    (int)reps);
            put_spread(f, s0);
            put_spread(f, s1);
            put_spread(f, st);
            fprintf(f, ",%.3f,%ld\n", mean_of(v->spp, sc->frames), v->diff);
            printf("   %6.1f /%6.1f /%6.1f ", s0.med, s1.med, st.med);
            if (v->diff) *bad = 1;
            free(ref);
        }
        printf("\n");
    }
    fclose(f);
    vars_free(&vl);
    rends_free(&rs);
    return 0;
}

/* ----------------------------------------------------------- scaling */

static int scaling(const scene *sc, const char *out, int32_t reps,
                   const int32_t *tl, int n_tl, int *bad)
{
    static const int32_t meths[3] = {EC_BRUTE, EC_IDEAL, EC_PROGRESSIVE};
    static const int32_t isas[3] = {EC_ISA_SCALAR, EC_ISA_SSE41, EC_ISA_AVX2};
    const uint32_t mask = EC_METHOD_BIT(EC_BRUTE) | EC_METHOD_BIT(EC_IDEAL) |
                          EC_METHOD_BIT(EC_PROGRESSIVE);
    const int32_t best = ec_isa_best();
    rends rs;
    varlist vl;
    int isa_v[3][3], thr_v[8][3], r1, a, m;
    FILE *fi, *ft;
    memset(&rs, 0, sizeof rs);
    memset(&vl, 0, sizeof vl);
    if (n_tl > 8) n_tl = 8;
    r1 = rend_get(sc, &rs, 4, 1, mask);
    if (r1 < 0) return 1;
    var_get(&vl, r1, EC_BRUTE, 4, EC_ISA_SCALAR);
    for (a = 0; a < 3; a++)
        for (m = 0; m < 3; m++) {
            isa_v[a][m] = -1;
            if (!ec_isa_supported(isas[a])) continue;
            isa_v[a][m] = var_get(&vl, r1, meths[m], 4, isas[a]);
        }
    for (a = 0; a < 3; a++)
        if (!ec_isa_supported(isas[a]))
            printf("note: isa %s not supported by this build or CPU, skipped\n",
                   ec_isa_name(isas[a]));
    for (a = 0; a < n_tl; a++) {
        int ri = tl[a] <= 1 ? r1 : rend_get(sc, &rs, 4, tl[a], mask);
        if (ri < 0) return 1;
        for (m = 0; m < 3; m++) thr_v[a][m] = var_get(&vl, ri, meths[m], 4, best);
    }
    if (run_variants(sc, &rs, &vl, reps)) return 1;
    fi = csv_open(out, "isa.csv",
                  "scene,isa,supported,threads,method,frames,reps,ms_med,ms_p10,"
                  "ms_p90,ms_min,ms_max,speedup_vs_scalar,samples_per_px,"
                  "diff_px,note");
    ft = csv_open(out, "threads.csv",
                  "scene,isa,threads,method,frames,reps,ms_med,ms_p10,ms_p90,"
                  "ms_min,ms_max,speedup_vs_1,samples_per_px,diff_px");
    if (!fi || !ft) return 1;
    printf("per instruction set, 1 thread (speedup vs scalar)\n"
           "%-8s %-8s %-12s %9s %9s %9s %8s\n", "isa", "threads", "method",
           "ms_med", "ms_p10", "ms_p90", "speedup");
    for (a = 0; a < 3; a++)
        for (m = 0; m < 3; m++) {
            const variant *v, *s0 = &vl.v[isa_v[0][m]];
            spread s;
            double sp;
            if (isa_v[a][m] < 0) {
                fprintf(fi, "%s,%s,0,1,%s,%d,%d,,,,,,,,,not supported by this "
                            "build or CPU\n", sc->name, ec_isa_name(isas[a]),
                        ec_method_name(meths[m]), (int)sc->frames, (int)reps);
                continue;
            }
            v = &vl.v[isa_v[a][m]];
            s = spread_of(v->ms, sc->frames);
            sp = spread_of(s0->ms, sc->frames).med / s.med;
            fprintf(fi, "%s,%s,1,1,%s,%d,%d", sc->name, ec_isa_name(isas[a]),
                    ec_method_name(meths[m]), (int)sc->frames, (int)reps);
            put_spread(fi, s);
            fprintf(fi, ",%.4f,%.3f,%ld,\n", sp, mean_of(v->spp, sc->frames),
                    v->diff);
            printf("%-8s %-8d %-12s %9.2f %9.2f %9.2f %8.2f\n",
                   ec_isa_name(isas[a]), 1, ec_method_name(meths[m]), s.med,
                   s.p10, s.p90, sp);
            if (v->diff) *bad = 1;
        }
    printf("per thread count (speedup vs the first count)\n");
    for (a = 0; a < n_tl; a++)
        for (m = 0; m < 3; m++) {
            const variant *v = &vl.v[thr_v[a][m]], *v1 = &vl.v[thr_v[0][m]];
            spread s = spread_of(v->ms, sc->frames);
            double sp = spread_of(v1->ms, sc->frames).med / s.med;
            fprintf(ft, "%s,%s,%d,%s,%d,%d", sc->name, ec_isa_name(v->isa_ran),
                    (int)tl[a], ec_method_name(meths[m]), (int)sc->frames,
                    (int)reps);
            put_spread(ft, s);
            fprintf(ft, ",%.4f,%.3f,%ld\n", sp, mean_of(v->spp, sc->frames),
                    v->diff);
            printf("%-8s %-8d %-12s %9.2f %9.2f %9.2f %8.2f\n",
                   ec_isa_name(v->isa_ran), (int)tl[a], ec_method_name(meths[m]),
                   s.med, s.p10, s.p90, sp);
            if (v->diff) *bad = 1;
        }
    fclose(fi);
    fclose(ft);
    vars_free(&vl);
    rends_free(&rs);
    return 0;
}

/* ------------------------------------------------------------ sizes */

/* Frame time against image size: brute force (default gradient, the
 * reference; and field) and progressive at each size, on n_fr frames
 * spread over the path. */
static int sizes(const scene *sc0, const char *out, int32_t reps,
                 const int32_t *sz, int n_sz, int32_t n_fr, int *bad)
{
    const uint32_t mask = EC_METHOD_BIT(EC_BRUTE) | EC_METHOD_BIT(EC_PROGRESSIVE);
    FILE *f = csv_open(out, "sizes.csv",
                       "scene,width,height,method,gradient,isa,frames,reps,"
                       "ms_med,ms_p10,ms_p90,ms_min,ms_max,ns_per_pixel,"
                       "samples_per_px,diff_px");
    int i;
    if (!f) return 1;
    if (n_fr > sc0->frames) n_fr = sc0->frames;
    printf("%-6s %-12s %-8s %9s %9s %10s %9s\n", "size", "method", "gradient",
           "ms_med", "ms_p10", "ns/pixel", "smp/px");
    for (i = 0; i < n_sz; i++) {
        scene sc = *sc0;
        rends rs;
        varlist vl;
        int ri, k, q;
        int32_t *map = malloc(sizeof *map * (size_t)n_fr);
        if (!map) return 1;
        for (q = 0; q < n_fr; q++)
            map[q] = sc0->cam_of_frame[n_fr > 1 ? (int32_t)((int64_t)q *
                                       (sc0->frames - 1) / (n_fr - 1)) : 0];
        sc.cam_of_frame = map;
        sc.frames = n_fr;
        sc.size = sz[i];
        memset(&rs, 0, sizeof rs);
        memset(&vl, 0, sizeof vl);
        ri = rend_get(&sc, &rs, 4, 1, mask);
        if (ri < 0) return 1;
        var_get(&vl, ri, EC_BRUTE, 4, ec_isa_best());
        var_get(&vl, ri, EC_PROGRESSIVE, 4, ec_isa_best());
        var_get_g(&vl, ri, EC_BRUTE, 4, ec_isa_best(), EC_GRADIENT_FIELD);
        if (run_variants(&sc, &rs, &vl, reps)) return 1;
        for (k = 0; k < vl.n; k++) {
            const variant *v = &vl.v[k];
            spread sp = spread_of(v->ms, sc.frames);
            double npx = (double)sc.size * (double)sc.size;
            fprintf(f, "%s,%d,%d,%s,%s,%s,%d,%d", sc.name, (int)sc.size,
                    (int)sc.size, ec_method_name(v->method),
                    ec_gradient_name(grad_of(v)), ec_isa_name(v->isa_ran),
                    (int)sc.frames, (int)reps);
            put_spread(f, sp);
            fprintf(f, ",%.2f,%.3f,%ld\n", sp.med * 1e6 / npx,
                    mean_of(v->spp, sc.frames), v->diff);
            printf("%-6d %-12s %-8s %9.2f %9.2f %10.1f %9.2f\n", (int)sc.size,
                   ec_method_name(v->method), ec_gradient_name(grad_of(v)),
                   sp.med, sp.p10, sp.med * 1e6 / npx,
                   mean_of(v->spp, sc.frames));
            if (v->diff > 0) *bad = 1;
        }
        vars_free(&vl);
        rends_free(&rs);
        free(map);
    }
    fclose(f);
    return 0;
}

/* -------------------------------------------------------------- main */

static int write_scene_row(const scene *sc, const char *out, const char *vol,
                           const char *tf, int32_t r3, int32_t rg, int32_t rsc)
{
    FILE *f = csv_open(out, "scenes.csv",
                       "scene,volume,nx,ny,nz,sx,sy,sz,step_mm,tf_file,"
                       "tf_nodes,path_cameras,frames,width,height,fov_deg,"
                       "reps_table3,reps_grid,reps_scaling");
    int32_t i;
    if (!f) return 1;
    fprintf(f, "%s,%s,%d,%d,%d,%g,%g,%g,%g,%s,\"", sc->name, vol,
            (int)sc->dims[0], (int)sc->dims[1], (int)sc->dims[2],
            (double)sc->spacing[0], (double)sc->spacing[1],
            (double)sc->spacing[2], (double)sc->step, tf);
    for (i = 0; i < sc->n_nodes; i++) {
        const float *p = sc->nodes + 5 * (size_t)i;
        fprintf(f, "%s%g %g %g %g %g", i ? "; " : "", (double)p[0],
                (double)p[1], (double)p[2], (double)p[3], (double)p[4]);
    }
    fprintf(f, "\",%d,%d,%d,%d,90,%d,%d,%d\n", (int)sc->n_cams, (int)sc->frames,
            (int)sc->size, (int)sc->size, (int)r3, (int)rg, (int)rsc);
    fclose(f);
    return 0;
}

static int parse_list(const char *s, int32_t *v, int max, long hi)
{
    int n = 0;
    while (*s && n < max) {
        char *end;
        long x = strtol(s, &end, 10);
        if (end == s || x < 1 || x > hi) return -1;
        v[n++] = (int32_t)x;
        s = *end == ',' ? end + 1 : end;
        if (*end && *end != ',') return -1;
    }
    return n;
}

int main(int argc, char **argv)
{
    scene sc;
    ec_io_volume iv;
    ec_volume_desc vd;
    char msg[256];
    const char *out = NULL, *only = "table3,grid,scaling,sizes";
    int32_t reps = 3, grid_reps = 1, sc_reps = 2, tl[8] = {1, 2}, i;
    int32_t szl[8] = {256, 512, 1024}, size_frames = 6;
    int n_tl = 2, n_sz = 3, bad = 0, rc = 0;
    setvbuf(stdout, NULL, _IOLBF, 0); /* progress shows through tee */
    memset(&sc, 0, sizeof sc);
    sc.size = 256;
    sc.frames = 40;
    if (argc < 4) {
        fprintf(stderr, "usage: %s VOLUME.nrrd PATH TF --scene NAME --out DIR "
                        "[--size N] [--frames N] [--step MM] [--reps N] "
                        "[--grid-reps N] [--scaling-reps N] [--threads-list 1,2] "
                        "[--only table3,grid,scaling,sizes] [--sizes 256,512,1024] "
                        "[--size-frames N]\n", argv[0]);
        return 2;
    }
    for (i = 4; i < argc; i++) {
        const char *a = argv[i], *b = i + 1 < argc ? argv[i + 1] : NULL;
        if (!b) {
            fprintf(stderr, "bench: option %s needs a value\n", a);
            return 2;
        }
        i++;
        if (!strcmp(a, "--scene")) sc.name = b;
        else if (!strcmp(a, "--out")) out = b;
        else if (!strcmp(a, "--size")) sc.size = atoi(b);
        else if (!strcmp(a, "--frames")) sc.frames = atoi(b);
        else if (!strcmp(a, "--step")) sc.step = (float)atof(b);
        else if (!strcmp(a, "--reps")) reps = atoi(b);
        else if (!strcmp(a, "--grid-reps")) grid_reps = atoi(b);
        else if (!strcmp(a, "--scaling-reps")) sc_reps = atoi(b);
        else if (!strcmp(a, "--only")) only = b;
        else if (!strcmp(a, "--size-frames")) size_frames = atoi(b);
        else if (!strcmp(a, "--sizes")) {
            n_sz = parse_list(b, szl, 8, 8192);
            if (n_sz < 1) {
                fprintf(stderr, "bench: bad --sizes %s\n", b);
                return 2;
            }
        }
        else if (!strcmp(a, "--threads-list")) {
            n_tl = parse_list(b, tl, 8, 256);
            if (n_tl < 1) {
                fprintf(stderr, "bench: bad --threads-list %s\n", b);
                return 2;
            }
        } else {
            fprintf(stderr, "bench: unknown option %s\n", a);
            return 2;
        }
    }
    if (!sc.name || !out || sc.size < 1 || sc.frames < 1 || reps < 1 ||
        grid_reps < 1 || sc_reps < 1 || sc.step < 0.0f) {
        fprintf(stderr, "bench: --scene and --out are required; sizes, frames "
                        "and reps must be >= 1, step >= 0\n");
        return 2;
    }
    if (ec_io_read_nrrd(argv[1], NULL, &iv, msg, sizeof msg) != EC_OK ||
        ec_io_read_path(argv[2], NULL, &sc.cams, &sc.n_cams, msg, sizeof msg) != EC_OK ||
        ec_io_read_tf(argv[3], NULL, &sc.nodes, &sc.n_nodes, msg, sizeof msg) != EC_OK) {
        fprintf(stderr, "bench: %s\n", msg);
        return 1;
    }
    if (sc.frames > sc.n_cams) sc.frames = sc.n_cams;
    sc.cam_of_frame = malloc(sizeof *sc.cam_of_frame * (size_t)sc.frames);
    if (!sc.cam_of_frame) return 1;
    for (i = 0; i < sc.frames; i++)
        sc.cam_of_frame[i] = sc.frames > 1 ? (int32_t)((int64_t)i * (sc.n_cams - 1) /
                                                       (sc.frames - 1)) : 0;
    if (ec_ctx_create(NULL, &sc.ctx) != EC_OK) return 1;
    ec_io_volume_desc(&iv, 1, &vd);
    if (ec_volume_create(sc.ctx, &vd, &sc.vol) != EC_OK ||
        ec_tf_create_from_nodes(sc.ctx, sc.nodes, sc.n_nodes, 4096, 0.0f,
                                &sc.tf) != EC_OK) {
        fprintf(stderr, "bench: %s\n", ec_ctx_last_error(sc.ctx));
        return 1;
    }
    memcpy(sc.dims, iv.dims, sizeof sc.dims);
    memcpy(sc.spacing, iv.spacing, sizeof sc.spacing);
    if (sc.step == 0.0f) {
        /* the library's default, written out so the run is reproducible */
        float s = sc.spacing[0];
        if (sc.spacing[1] < s) s = sc.spacing[1];
        if (sc.spacing[2] < s) s = sc.spacing[2];
        sc.step = 0.5f * s;
    }
    printf("# scene %s: %s %dx%dx%d, %dx%d image, fov 90, %d frames, step %g mm, "
           "endocast %s, best isa %s\n", sc.name, argv[1], (int)vd.nx, (int)vd.ny,
           (int)vd.nz, (int)sc.size, (int)sc.size, (int)sc.frames,
           (double)sc.step, ec_version_string(), ec_isa_name(ec_isa_best()));
    if (write_scene_row(&sc, out, argv[1], argv[3], reps, grid_reps, sc_reps))
        return 1;
    if (strstr(only, "table3")) {
        printf("## table 3: methods (best of %d reps a frame)\n", (int)reps);
        rc |= table3(&sc, out, reps, &bad);
    }
    if (!rc && strstr(only, "grid")) {
        printf("## tables 1-2: progressive by Ns and leaf (best of %d)\n",
               (int)grid_reps);
        rc |= grid(&sc, out, grid_reps, &bad);
    }
    if (!rc && strstr(only, "scaling")) {
        printf("## instruction sets and threads (best of %d)\n", (int)sc_reps);
        rc |= scaling(&sc, out, sc_reps, tl, n_tl, &bad);
    }
    if (!rc && strstr(only, "sizes")) {
        printf("## image sizes (best of %d)\n", (int)sc_reps);
        rc |= sizes(&sc, out, sc_reps, szl, n_sz, size_frames < 1 ? 1 : size_frames,
                    &bad);
    }
    if (bad) printf("LOSSLESS CHECK FAILED: a lossless method differs from brute\n");
    ec_tf_destroy(sc.tf);
    ec_volume_destroy(sc.vol);
    ec_ctx_destroy(sc.ctx);
    ec_io_volume_free(&iv);
    ec_io_free(NULL, sc.cams);
    ec_io_free(NULL, sc.nodes);
    free(sc.cam_of_frame);
    return rc ? 1 : bad ? 1 : 0;
}
