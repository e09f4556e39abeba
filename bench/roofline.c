/* SPDX-License-Identifier: MIT */
/*
 * Sampling roofline: how many samples a second one core evaluates when it
 * does nothing but the work every method shares per sample, the SPEC 1
 * trilinear interpolation (ec__sample_ty) and the SPEC 2 table lookup
 * (ec__tf_eval), with positions computed from the sample index as the
 * march does (u = ue + k * ud). No skipping, shading or compositing: the
 * methods' achieved samples a second (samples / frame time) divided by this
 * rate says how much of a frame is spent on anything but sampling.
 *
 *   roofline --csv FILE --tf TF.txt [--msamples N] [--reps N]
 *            [--volume NAME VOLUME.nrrd TF.txt]...
 *
 * Volumes: a 32^3 i16 one that fits in the L2 cache, a 512x512x141 i16 one
 * (74 MB) that does not, both of reproducible pseudo-random values mapped
 * through --tf, and each --volume (the benchmark scenes with their TFs).
 * Rays: bundles of 16x16 neighbouring pixel rays (the angular pitch of a
 * 256-pixel, 90 degree image) from a pseudo-random eye and direction inside
 * the volume, sampled every half voxel up to the volume's boundary, until
 * about --msamples million samples (default 8). They are run in bundle
 * order ("coherent", as an image is cast) and in a shuffled ray order
 * ("shuffled": neighbouring rays no longer share cache lines). The time is
 * the best of --reps runs (default 5).
 *
 * Kernels sit in a table of batch functions (a batch of rays in, a checksum
 * out), each tagged with the instruction set it needs; rows are written for
 * the ones ec_isa_supported() accepts: "scalar" is the per-sample loop,
 * "scalar8", "sse41" and "avx2" are the march's own batch kernels
 * (ec__kern.sample, EC__BATCH consecutive samples of one ray a call).
 */
#define _POSIX_C_SOURCE 200809L
#include "frame.h"
#include "volume.h"
#include "tf.h"
#include "ec_io.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* One ray in voxel coordinates: sample k at ue + k * ud, k < n. */
typedef struct rf_ray {
    float ue[3], ud[3];
    int32_t n;
} rf_ray;

typedef double (*rf_batch_fn)(const ec_volume *v, const ec__tfmap *tf,
                              const rf_ray *rays, size_t n_rays);

typedef struct rf_kernel {
    const char *name;
    int32_t isa;           /* EC_ISA_* the kernel needs */
    rf_batch_fn run;
} rf_kernel;

EC_INLINE double batch_ty(const ec_volume *v, int32_t type,
                          const ec__tfmap *tf, const rf_ray *rays,
                          size_t n_rays)
{
    double sum = 0.0;
    size_t i;
    for (i = 0; i < n_rays; i++) {
        const rf_ray *r = &rays[i];
        float acc = 0.0f;
        int32_t k;
        for (k = 0; k < r->n; k++) {
            float t = (float)k, c4[4], val;
            float ux = r->ue[0] + t * r->ud[0];
            float uy = r->ue[1] + t * r->ud[1];
            float uz = r->ue[2] + t * r->ud[2];
            val = ec__sample_ty(v, type, ux, uy, uz);
            ec__tf_eval(tf, val, c4);
            acc += c4[3];
        }
        sum += acc;
    }
    return sum;
}

static double batch_scalar(const ec_volume *v, const ec__tfmap *tf,
                           const rf_ray *rays, size_t n_rays)
{
    switch (v->type) {
    case EC_U8: return batch_ty(v, EC_U8, tf, rays, n_rays);
    case EC_U16: return batch_ty(v, EC_U16, tf, rays, n_rays);
    case EC_I16: return batch_ty(v, EC_I16, tf, rays, n_rays);
    default: return batch_ty(v, EC_F32, tf, rays, n_rays);
    }
}

/* The march's own batch kernels (ec__kern: value, opacity and the
 * non-empty mask of EC__BATCH consecutive samples). */
static double batch_kern(const ec_volume *v, const ec__tfmap *tf,
                         const rf_ray *rays, size_t n_rays, int32_t isa)
{
    const ec__kern *kn = ec__kern_select(isa, v);
    ec__frame fr;
    ec__ray ry;
    double sum = 0.0;
    size_t i;
    memset(&fr, 0, sizeof fr);
    memset(&ry, 0, sizeof ry);
    fr.vol = v;
    fr.tf = *tf;
    fr.dt = 1.0f;
    for (i = 0; i < n_rays; i++) {
        float val[EC__BATCH], alpha[EC__BATCH], acc = 0.0f;
        int32_t k, q;
        memcpy(ry.ue, rays[i].ue, sizeof ry.ue);
        memcpy(ry.ud, rays[i].ud, sizeof ry.ud);
        for (k = 0; k < rays[i].n; k += EC__BATCH) {
            int32_t m = rays[i].n - k < EC__BATCH ? rays[i].n - k : EC__BATCH;
            kn->sample(&fr, &ry, k, m, val, alpha);
            for (q = 0; q < m; q++) acc += alpha[q];
        }
        sum += acc;
    }
    return sum;
}

static double batch_scalar8(const ec_volume *v, const ec__tfmap *tf,
                            const rf_ray *rays, size_t n_rays)
{
    return batch_kern(v, tf, rays, n_rays, EC_ISA_SCALAR);
}
static double batch_sse41(const ec_volume *v, const ec__tfmap *tf,
                          const rf_ray *rays, size_t n_rays)
{
    return batch_kern(v, tf, rays, n_rays, EC_ISA_SSE41);
}
static double batch_avx2(const ec_volume *v, const ec__tfmap *tf,
                         const rf_ray *rays, size_t n_rays)
{
    return batch_kern(v, tf, rays, n_rays, EC_ISA_AVX2);
}

static const rf_kernel kernels[] = {
    {"scalar", EC_ISA_SCALAR, batch_scalar},
    {"scalar8", EC_ISA_SCALAR, batch_scalar8},
    {"sse41", EC_ISA_SSE41, batch_sse41},
    {"avx2", EC_ISA_AVX2, batch_avx2}
};

/* ------------------------------------------------------------ rays */

static uint64_t rng_next(uint64_t *s)
{
    /* xorshift64*: fixed seed, same rays on every run */
    uint64_t x = *s;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    *s = x;
    return x * 2685821657736338717ull;
}

static double rng_unit(uint64_t *s)
{
    return (double)(rng_next(s) >> 11) * (1.0 / 9007199254740992.0);
}

static void normalize3(double d[3])
{
    double l = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    d[0] /= l;
    d[1] /= l;
    d[2] /= l;
}

/* Distance from e (inside) along unit d to the boundary of [0, n-1]^3. */
static double exit_dist(const double e[3], const double d[3], const int32_t n[3])
{
    double t = 1e30;
    int a;
    for (a = 0; a < 3; a++) {
        double ta = 1e30;
        if (d[a] > 1e-12) ta = ((double)(n[a] - 1) - e[a]) / d[a];
        else if (d[a] < -1e-12) ta = -e[a] / d[a];
        if (ta < t) t = ta;
    }
    return t;
}

#define TILE 16
#define MAX_SAMPLES_A_RAY 256

/* Bundles of TILE x TILE rays until about `target` samples. */
static rf_ray *make_rays(const int32_t n[3], uint64_t target, size_t *n_rays,
                         uint64_t *n_samples)
{
    const double pitch = 2.0 * tan(0.25 * 3.14159265358979) / 256.0;
    uint64_t seed = 0x9e3779b97f4a7c15ull, total = 0;
    size_t cap = 4096, nr = 0;
    rf_ray *rays = malloc(cap * sizeof *rays);
    if (!rays) return NULL;
    while (total < target) {
        double e[3], f[3], up[3] = {0.0, 0.0, 1.0}, r[3], u[3];
        int a, x, y;
        for (a = 0; a < 3; a++) e[a] = 0.5 + rng_unit(&seed) * (n[a] - 2);
        for (a = 0; a < 3; a++) f[a] = rng_unit(&seed) * 2.0 - 1.0;
        normalize3(f);
        if (fabs(f[2]) > 0.9) up[0] = 1.0, up[2] = 0.0;
        r[0] = f[1] * up[2] - f[2] * up[1];
        r[1] = f[2] * up[0] - f[0] * up[2];
        r[2] = f[0] * up[1] - f[1] * up[0];
        normalize3(r);
        u[0] = r[1] * f[2] - r[2] * f[1];
        u[1] = r[2] * f[0] - r[0] * f[2];
        u[2] = r[0] * f[1] - r[1] * f[0];
        for (y = 0; y < TILE; y++)
            for (x = 0; x < TILE; x++) {
                double d[3], px = (x - TILE / 2 + 0.5) * pitch,
                             py = (y - TILE / 2 + 0.5) * pitch, len;
                rf_ray *ry;
                for (a = 0; a < 3; a++) d[a] = f[a] + px * r[a] + py * u[a];
                normalize3(d);
                len = exit_dist(e, d, n);
                if (nr == cap) {
                    rf_ray *nw = realloc(rays, 2 * cap * sizeof *rays);
                    if (!nw) {
                        free(rays);
                        return NULL;
                    }
                    rays = nw;
                    cap *= 2;
                }
                ry = &rays[nr++];
                for (a = 0; a < 3; a++) {
                    ry->ue[a] = (float)e[a];
                    ry->ud[a] = (float)(0.5 * d[a]);
                }
                /* samples k * 0.5 < len; one short of the boundary so
                 * float rounding cannot step outside the domain */
                ry->n = (int32_t)(len / 0.5);
                if (ry->n > MAX_SAMPLES_A_RAY) ry->n = MAX_SAMPLES_A_RAY;
                total += (uint64_t)ry->n;
            }
    }
    *n_rays = nr;
    *n_samples = total;
    return rays;
}

static void shuffle(rf_ray *rays, size_t n)
{
    uint64_t seed = 0x2545f4914f6cdd1dull;
    size_t i;
    for (i = n; i > 1; i--) {
        size_t j = (size_t)(rng_next(&seed) % i);
        rf_ray t = rays[i - 1];
        rays[i - 1] = rays[j];
        rays[j] = t;
    }
}

/* ------------------------------------------------------------ timing */

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

typedef struct rf_volume {
    const char *name;
    ec_volume *vol;
    ec__tfmap tf;
    float *table, *alpha2;
} rf_volume;

static int tfmap_of(ec_ctx *ctx, const ec_volume *vol, const float *nodes,
                    int32_t n_nodes, rf_volume *rv)
{
    ec_tf *tf;
    double lref, dt;
    float s = vol->s[0];
    if (vol->s[1] < s) s = vol->s[1];
    if (vol->s[2] < s) s = vol->s[2];
    if (ec_tf_create_from_nodes(ctx, nodes, n_nodes, 4096, 0.0f, &tf) != EC_OK)
        return 1;
    rv->table = malloc(sizeof(float) * 4 * (size_t)tf->m);
    rv->alpha2 = malloc(sizeof(float) * 2 * (size_t)tf->m);
    if (!rv->table || !rv->alpha2) return 1;
    /* the march's default step, half the smallest spacing, for the
     * opacity correction; the kernel itself steps half a voxel */
    lref = tf->l_ref > 0.0f ? tf->l_ref : s;
    dt = 0.5 * s;
    ec__tf_correct(tf->rgba, tf->m, dt, lref, rv->table);
    ec__tf_alpha_pairs(rv->table, tf->m, rv->alpha2);
    rv->tf.table = rv->table;
    rv->tf.alpha2 = rv->alpha2;
    rv->tf.m = tf->m;
    rv->tf.lo = tf->lo;
    rv->tf.scale = (float)((double)(tf->m - 1) / ((double)tf->hi - (double)tf->lo));
    rv->tf.xmax = (float)(tf->m - 1);
    ec_tf_destroy(tf);
    return 0;
}

/* The core's clock, estimated from a chain of dependent integer adds (one
 * a cycle on every core this runs on): GHz, best of 3. */
static double clock_ghz(void)
{
    double best = 0.0;
    int r;
    for (r = 0; r < 3; r++) {
        uint64_t x = 1, i, n = 200000000u;
        double t0 = now_s(), t;
        for (i = 0; i < n; i++) {
            x += 1u;
#if defined(__GNUC__)
            __asm__ volatile("" : "+r"(x));
#endif
        }
        t = now_s() - t0;
        if (x != 0 && n / t * 1e-9 > best) best = n / t * 1e-9;
    }
    return best;
}

/* Independent scalar 32-bit loads from L1 a second (8 streams), in G
 * loads/s. */
static double load_rate(void)
{
    static int32_t arr[4096];
    const volatile int32_t *a = arr;  /* scalar loads, never vectorized */
    double best = 0.0;
    int r, i;
    for (i = 0; i < 4096; i++) arr[i] = i;
    for (r = 0; r < 3; r++) {
        int32_t s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0, s5 = 0, s6 = 0, s7 = 0;
        volatile int32_t sink;
        uint32_t rep, j;
        const uint32_t reps = 20000;
        double t0 = now_s(), t;
        for (rep = 0; rep < reps; rep++)
            for (j = 0; j < 4096; j += 8) {
                s0 += a[j]; s1 += a[j + 1]; s2 += a[j + 2]; s3 += a[j + 3];
                s4 += a[j + 4]; s5 += a[j + 5]; s6 += a[j + 6]; s7 += a[j + 7];
            }
        t = now_s() - t0;
        sink = s0 + s1 + s2 + s3 + s4 + s5 + s6 + s7;
        (void)sink;
        if ((double)reps * 4096.0 / t * 1e-9 > best)
            best = (double)reps * 4096.0 / t * 1e-9;
    }
    return best;
}

/* Loads a sample of the march's kernels: 4 voxel pairs and the opacity
 * pair of the TF lookup (ALGORITHM.md section 6). */
#define LOADS_PER_SAMPLE 5.0

static double g_ghz, g_loads_per_cycle;

static int bench_volume(FILE *csv, const rf_volume *rv, uint64_t target,
                        int reps)
{
    const ec_volume *v = rv->vol;
    size_t nr, k;
    uint64_t ns;
    rf_ray *rays = make_rays(v->n, target, &nr, &ns);
    static const char *const orders[2] = {"coherent", "shuffled"};
    int o;
    if (!rays) return 1;
    for (o = 0; o < 2; o++) {
        if (o == 1) shuffle(rays, nr);
        for (k = 0; k < sizeof kernels / sizeof kernels[0]; k++) {
            const rf_kernel *kn = &kernels[k];
            double best = 1e30, sink = 0.0;
            int rr;
            if (!ec_isa_supported(kn->isa)) {
                printf("%-10s %-6s %-9s skipped: isa %s not supported\n",
                       rv->name, kn->name, orders[o], ec_isa_name(kn->isa));
                continue;
            }
            sink = kn->run(v, &rv->tf, rays, nr); /* warm-up */
            for (rr = 0; rr < reps; rr++) {
                double t0 = now_s(), t;
                sink += kn->run(v, &rv->tf, rays, nr);
                t = now_s() - t0;
                if (t < best) best = t;
            }
            fprintf(csv, "%s,%d,%d,%d,%.2f,%s,%s,%zu,%llu,%d,%.6f,%.2f,%.3f,"
                         "%.2f,%.2f\n",
                    rv->name, (int)v->n[0], (int)v->n[1], (int)v->n[2],
                    (double)v->n[0] * v->n[1] * v->n[2] * (double)v->elem /
                        1048576.0,
                    kn->name, orders[o], nr, (unsigned long long)ns, reps, best,
                    (double)ns / best * 1e-6, best * 1e9 / (double)ns,
                    best * 1e9 / (double)ns * g_ghz,
                    LOADS_PER_SAMPLE / g_loads_per_cycle);
            printf("%-10s %-6s %-9s %8.2f Msamples/s  %6.2f ns/sample  "
                   "%6.1f cycles/sample  (%llu samples, checksum %.6g)\n",
                   rv->name, kn->name, orders[o], (double)ns / best * 1e-6,
                   best * 1e9 / (double)ns, best * 1e9 / (double)ns * g_ghz,
                   (unsigned long long)ns, sink);
        }
    }
    free(rays);
    return 0;
}

/* Reproducible pseudo-random i16 volume in -1100..299 HU. */
static int16_t *synthetic(const int32_t n[3])
{
    size_t nv = (size_t)n[0] * n[1] * n[2], i;
    int16_t *d = malloc(nv * sizeof *d);
    uint64_t seed = 0x853c49e6748fea9bull;
    if (!d) return NULL;
    for (i = 0; i < nv; i++) d[i] = (int16_t)((int)(rng_next(&seed) % 1400u) - 1100);
    return d;
}

/* Uploads a volume, maps its TF and runs bench_volume on it. */
static int bench_desc(ec_ctx *ctx, FILE *csv, const ec_volume_desc *vd,
                      const float *nodes, int32_t n_nodes, rf_volume *rv,
                      uint64_t target, int reps)
{
    int rc;
    if (ec_volume_create(ctx, vd, &rv->vol) != EC_OK ||
        tfmap_of(ctx, rv->vol, nodes, n_nodes, rv)) {
        fprintf(stderr, "roofline: %s\n", ec_ctx_last_error(ctx));
        rc = 1;
    } else {
        rc = bench_volume(csv, rv, target, reps);
    }
    ec_volume_destroy(rv->vol);
    free(rv->table);
    free(rv->alpha2);
    return rc;
}

int main(int argc, char **argv)
{
    const char *csv_path = NULL, *tf_path = NULL;
    uint64_t target = 8000000;
    int reps = 5, i, rc = 0;
    ec_ctx *ctx;
    FILE *csv;
    char msg[256];
    float *nodes;
    int32_t n_nodes;
    static const int32_t small[3] = {32, 32, 32}, big[3] = {512, 512, 141};
    const int32_t *syn[2] = {small, big};
    static const char *const syn_names[2] = {"cache32", "big512"};
    setvbuf(stdout, NULL, _IOLBF, 0);
    for (i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--volume") && i + 3 < argc) {
            i += 3;
        } else if (i + 1 < argc && !strcmp(argv[i], "--csv")) {
            csv_path = argv[++i];
        } else if (i + 1 < argc && !strcmp(argv[i], "--tf")) {
            tf_path = argv[++i];
        } else if (i + 1 < argc && !strcmp(argv[i], "--msamples")) {
            target = (uint64_t)(atof(argv[++i]) * 1e6);
        } else if (i + 1 < argc && !strcmp(argv[i], "--reps")) {
            reps = atoi(argv[++i]);
        } else {
            fprintf(stderr, "usage: %s --csv FILE --tf TF [--msamples N] "
                            "[--reps N] [--volume NAME VOLUME TF]...\n", argv[0]);
            return 2;
        }
    }
    if (!csv_path || !tf_path || reps < 1 || target < 1000) {
        fprintf(stderr, "roofline: --csv and --tf are required, reps >= 1\n");
        return 2;
    }
    if (ec_io_read_tf(tf_path, NULL, &nodes, &n_nodes, msg, sizeof msg) != EC_OK) {
        fprintf(stderr, "roofline: %s\n", msg);
        return 1;
    }
    if (ec_ctx_create(NULL, &ctx) != EC_OK) return 1;
    csv = fopen(csv_path, "w");
    if (!csv) {
        fprintf(stderr, "roofline: cannot write %s\n", csv_path);
        return 1;
    }
    fprintf(csv, "volume,nx,ny,nz,mbytes,kernel,order,rays,samples,reps,best_s,"
                 "msamples_per_s,ns_per_sample,cycles_per_sample,"
                 "load_bound_cycles\n");
    g_ghz = clock_ghz();
    g_loads_per_cycle = load_rate() / g_ghz;
    printf("# clock %.2f GHz (dependent adds), %.2f loads a cycle from L1; "
           "the kernels' load bound: %.0f loads a sample = %.2f cycles\n",
           g_ghz, g_loads_per_cycle, LOADS_PER_SAMPLE,
           LOADS_PER_SAMPLE / g_loads_per_cycle);
    printf("# sampling roofline: trilinear + TF lookup, 1 thread, best of %d, "
           "about %.0f M samples a run\n", reps, (double)target * 1e-6);
    for (i = 0; i < 2 && !rc; i++) {
        ec_volume_desc vd;
        rf_volume rv;
        int16_t *data = synthetic(syn[i]);
        memset(&rv, 0, sizeof rv);
        rv.name = syn_names[i];
        ec_volume_desc_init(&vd);
        vd.nx = syn[i][0];
        vd.ny = syn[i][1];
        vd.nz = syn[i][2];
        vd.type = EC_I16;
        vd.spacing[0] = vd.spacing[1] = vd.spacing[2] = 1.0f;
        vd.data = data;
        vd.flags = EC_VOLUME_BORROW;
        rc = data ? bench_desc(ctx, csv, &vd, nodes, n_nodes, &rv, target, reps)
                  : 1;
        free(data);
    }
    for (i = 1; i < argc && !rc; i++) {
        ec_io_volume iv;
        ec_volume_desc vd;
        rf_volume rv;
        float *vn;
        int32_t nvn;
        if (strcmp(argv[i], "--volume") != 0) {
            if (strcmp(argv[i], "--csv") == 0 || strcmp(argv[i], "--tf") == 0 ||
                strcmp(argv[i], "--msamples") == 0 || strcmp(argv[i], "--reps") == 0)
                i++;
            continue;
        }
        memset(&rv, 0, sizeof rv);
        rv.name = argv[i + 1];
        if (ec_io_read_nrrd(argv[i + 2], NULL, &iv, msg, sizeof msg) != EC_OK ||
            ec_io_read_tf(argv[i + 3], NULL, &vn, &nvn, msg, sizeof msg) != EC_OK) {
            fprintf(stderr, "roofline: %s\n", msg);
            rc = 1;
            break;
        }
        i += 3;
        ec_io_volume_desc(&iv, 1, &vd);
        rc = bench_desc(ctx, csv, &vd, vn, nvn, &rv, target, reps);
        ec_io_free(NULL, vn);
        ec_io_volume_free(&iv);
    }
    fclose(csv);
    ec_io_free(NULL, nodes);
    ec_ctx_destroy(ctx);
    return rc;
}
