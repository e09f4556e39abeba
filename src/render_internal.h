/* SPDX-License-Identifier: MIT */
/*
 * Renderer internals: the per-frame constants every worker reads, the
 * classification bit arrays, and the marching kernel's interface.
 */
#ifndef EC_RENDER_INTERNAL_H
#define EC_RENDER_INTERNAL_H

#include "internal.h"

/* Classification of the current TF, owned by the renderer.
 * Cell bits are stored block-major: the B^3 cells of leaf block b occupy
 * wpb words from b*wpb, cell (lx,ly,lz) of the block at bit
 * lx + B*(ly + B*lz). Whole blocks are then set with a word store, and a
 * sample's cell bit sits next to its block's other cells. */
typedef struct ec__class {
    uint8_t *blk_t;        /* per block of every pyramid level: transparent */
    uint8_t *blk_n;        /* padded leaf grid: block and its 26 neighbours
                              transparent */
    int32_t pb[3];         /* padded leaf grid dims: nb + 2 */
    uint8_t *blk_nh;       /* AND pyramid of blk_n: level l >= 1 holds, per
                              cube of 2^l x 2^l x 2^l padded leaf blocks
                              (clipped to the grid), the AND of their
                              blk_n; level l starts at nh_off[l] */
    int32_t nh_levels;     /* levels 1 .. nh_levels - 1 exist */
    int32_t nh_dims[EC_PYR_MAX_LEVELS][3];
    size_t nh_off[EC_PYR_MAX_LEVELS];
    int32_t wpb;           /* 64-bit words a block of cell bits */
    uint64_t *cell_t;      /* cells: transparent (NULL if unused) */
    uint64_t *cell_n;      /* padded blocks of cells: cell and its 26
                              neighbours transparent */
    int32_t *cdiv[3];      /* per axis, cell c in [-1, nc]: [c+1] = block
                              floor(c/B) */
    int32_t *cmod[3];      /* [c+1] = c - B*floor(c/B) */
    int32_t *nzc;          /* prefix count of non-zero opacity entries, m+2 */
    int32_t *zrun;         /* per entry: id (>= 1) of its run of zero
                              opacities, 0 where non-zero; m entries */
    float margin;          /* widening of every scalar range (see classify.c) */
    int32_t *scratch_id;   /* per worker: (B+1)^3 run ids of one block's
                              voxels */
    uint8_t *scratch_t;    /* per worker: (B+2)^3 cell bits around a block */
    uint8_t *scratch_line; /* per worker: one grid line for the erosion */
    size_t line_size;
} ec__class;

static inline int ec__bit(const uint64_t *b, size_t i)
{
    return (int)((b[i >> 6] >> (i & 63)) & 1u);
}

/* Bit of cell c (each axis in [-1, nc]) in a block-major array over the
 * padded (pad = 1) or real (pad = 0) block grid with dims bd. */
static inline int ec__cellbit(const ec__class *cl, const uint64_t *bits,
                              const int32_t bd[3], int pad, int32_t B,
                              int32_t x, int32_t y, int32_t z)
{
    size_t b = (size_t)(cl->cdiv[0][x + 1] + pad) + (size_t)bd[0] *
               ((size_t)(cl->cdiv[1][y + 1] + pad) + (size_t)bd[1] *
                (size_t)(cl->cdiv[2][z + 1] + pad));
    size_t bit = (size_t)cl->cmod[0][x + 1] + (size_t)B *
                 ((size_t)cl->cmod[1][y + 1] + (size_t)B *
                  (size_t)cl->cmod[2][z + 1]);
    return ec__bit(bits + b * (size_t)cl->wpb, bit);
}

/* Chessboard distance map of the cell transparency (distance.c). */
#define EC__DIST_MAX 255
typedef struct ec__dist {
    uint8_t *d;            /* per cell, x fastest: chessboard distance in
                              cells to the nearest non-transparent cell,
                              saturated at EC__DIST_MAX; 0: not transparent */
    int32_t nc[3];         /* cells per axis */
    int32_t *scratch;      /* per worker: 5 lines of `line` ints */
    size_t line;           /* longest grid line, cells */
    size_t bytes;          /* memory held (map and scratch) */
} ec__dist;

struct ec__frame;
struct ec__ray;

/* Samples are evaluated in batches of consecutive sample indices. */
#define EC__BATCH 8
/* A batch that follows an all-empty one is twice as long: two independent
 * vectors in flight in empty space. */
#define EC__BATCH_MAX 16

/* Sampling kernels of one instruction set and scalar type. Each computes,
 * lane by lane, exactly the scalar reference's operations (SPEC 1, 2, 4),
 * so every ISA gives the same bits. */
typedef struct ec__kern {
    /* Trilinear value and corrected opacity of samples k0 .. k0+n-1
     * (1 <= n <= EC__BATCH_MAX, all inside the domain): val[i], alpha[i];
     * returns the mask of the non-empty ones (bit i: alpha[i] != 0). */
    uint32_t (*sample)(const struct ec__frame *fr, const struct ec__ray *r,
                       int32_t k0, int32_t n, float *val, float *alpha);
    /* Colour of the m samples ks[j] (1 <= m <= EC__BATCH, values
     * val[j]): TF colour, shaded when fr->shade.on with the gradient
     * fr->gradient; rgb[c * EC__BATCH + j]. */
    void (*shade)(const struct ec__frame *fr, const struct ec__ray *r,
                  int32_t m, const int32_t *ks, const float *val,
                  float *rgb);
} ec__kern;

/* The kernels for isa (EC_ISA_SCALAR/SSE41/AVX2) and a volume; the scalar
 * ones when the ISA is not built in or the volume's byte offsets exceed
 * the 32-bit range of the gathers. */
const ec__kern *ec__kern_select(int32_t isa, const ec_volume *v);
const ec__kern *ec__kern_scalar(int32_t type);
/* Scalar kernels of nearest interpolation (EC_INTERP_NEAREST). */
const ec__kern *ec__kern_nearest(int32_t type);
#if EC_HAVE_SIMD
const ec__kern *ec__kern_sse41(int32_t type);
const ec__kern *ec__kern_avx2(int32_t type);
const ec__kern *ec__kern_avx2x4(int32_t type);
#endif

/* Everything a worker needs for one frame; read-only while workers run. */
typedef struct ec__frame {
    const ec_volume *vol;
    const ec_pyramid *pyr;
    const ec__class *cls;
    ec__camera cam;
    ec__tfmap tf;
    ec__shade shade;
    int32_t n[3], nc[3], leaf;
    float dt;
    float ue[3];           /* (eye - origin) / spacing: every ray's ue */
    int32_t k_max;         /* no sample index beyond this is ever taken
                              (past the domain or past t_max) */
    int32_t k_tmax;        /* last sample index with t_k <= t_max */
    float a_stop;          /* 1 - eps */
    double a_stop_d;       /* 1 - eps in double (EC_PRECISION_DOUBLE) */
    int32_t interp;        /* EC_INTERP_* */
    int32_t precision;     /* EC_PRECISION_*: double composites in
                              ec__march's double branch */
    int32_t gradient;      /* EC_GRADIENT_* of shading */
    unsigned mflags;       /* added to every march: EC__M_ALPHA without an
                              RGBA output, and EC__M_FIRST too when no
                              opacity is wanted (rays stop at their first
                              non-empty sample) */
    double tf_scale_d;     /* (M-1)/(hi-lo) in double (double precision) */
    float s_min;
    double inv_s[3];       /* 1 / spacing, for the corridor separation rate */
    int32_t method;
    int32_t isa;           /* EC_ISA_* resolved (never AUTO) */
    const ec__kern *kern;  /* sampling kernels for isa and the volume */
    int32_t corridors;     /* 1: corridor starts are valid this frame */
    double eta;            /* slack for float rounding, in cells: corridors
                              keep the separation below 1 - eta cells (or
                              B(1 - eta)); docs/ALGORITHM.md */
    double t_cap_v;        /* cell corridor DDA stops here */
    double t_cap_b;        /* block corridor DDA stops here */
    double t_far;          /* no in-domain point is farther from the eye */
    int32_t w, h;
    float *rgba, *z, *s;   /* outputs (NULL if not requested) */
    float *alpha;
    float *dv, *db;        /* per pixel: corridor lengths, or the paper's
                              voxel-/block-wise depths */
    float *dirs;           /* progressive: unit direction of each cast ray
                              that later levels read (3 floats a pixel) */
    int32_t *kfirst;       /* ideal: first non-empty sample, -1 none */
    const uint8_t *dist;   /* distance: ec__dist.d (NULL if not allocated) */
    /* current level */
    int32_t last_level;
    double r_v, r_b;       /* progressive_paper criteria of this level */
} ec__frame;

/* Per-worker statistics. */
typedef struct ec__wstats {
    uint64_t rays, samples, skipped;
    char pad[64 - 3 * sizeof(uint64_t)];
} ec__wstats;

/* A primary ray in voxel coordinates. */
typedef struct ec__ray {
    float d[3];            /* world direction, unit */
    float ue[3], ud[3];    /* voxel-space eye and direction */
    double inv_ud[3];      /* 1 / (ud * dt), 0 where ud = 0: box exits in
                              samples, estimates only (jumps verify) */
    int32_t k_in, k_out;   /* samples k_in <= k < k_out are in the domain */
} ec__ray;

typedef struct ec__ray_out {
    float rgba[4];
    float z, s;
    int32_t k_first;       /* first non-empty sample, -1 none */
    int32_t k_dblock;      /* first sample in a non-transparent leaf, -1 */
    uint32_t samples;      /* trilinear evaluations */
    int32_t k_stop;        /* where sampling ended */
} ec__ray_out;

enum {
    EC__M_BLOCKS = 1,      /* jump over transparent pyramid blocks */
    EC__M_FIRST = 4,       /* stop at the first non-empty sample (k_stop
                              is the sample after it) */
    EC__M_DBLOCK = 8,      /* record k_dblock (progressive_paper) */
    EC__M_ALPHA = 16,      /* opacity only: no colour, no shading */
    EC__M_DIST = 32        /* jump by the distance map (distance) */
};

void ec__ray_setup(const ec__frame *fr, int32_t x, int32_t y, ec__ray *ray);
float ec__sample_t(const ec__frame *fr, int32_t k);
void ec__march(const ec__frame *fr, const ec__ray *ray, int32_t k_start,
               unsigned flags, ec__ray_out *o);
/* Corridor lengths of a ray from t0 (docs/ALGORITHM.md): *db where it
 * first enters a leaf block whose 3x3x3 block neighbourhood is not all
 * transparent (or cap_b), *dv where it first enters a cell whose 3x3x3
 * cell neighbourhood is not (or cap_v), searched from *db; *dv >= *db. */
void ec__corridors(const ec__frame *fr, const ec__ray *ray, double t0,
                   double cap_b, double cap_v, double *dv, double *db);
/* Smallest k with t_k >= t (t >= 0). */
int32_t ec__first_k_at_or_after(const ec__frame *fr, double t);

/* classify.c. cells: 0 no cell bits, 1 transparency bits (cell_t) only,
 * 2 also the neighbourhood bits (cell_n). */
ec_status ec__class_alloc(const ec_ctx *ctx, const ec_pyramid *pyr,
                          int cells, int32_t n_workers, ec__class *c);
void ec__class_free(const ec_ctx *ctx, ec__class *c);
/* Classifies blocks (and cells when allocated) for a corrected table. */
struct ec__pool;
void ec__classify(const ec_pyramid *pyr, const ec__tfmap *tf, ec__class *c,
                  struct ec__pool *pool);

/* distance.c: the map and per-worker scratch for the pyramid's cell grid;
 * build from the cell bits of a classification (cl->cell_t allocated). */
ec_status ec__dist_alloc(const ec_ctx *ctx, const ec_pyramid *pyr,
                         int32_t n_workers, ec__dist *d);
void ec__dist_free(const ec_ctx *ctx, ec__dist *d);
void ec__dist_build(const ec_pyramid *pyr, const ec__class *cl, ec__dist *d,
                    struct ec__pool *pool);

/* sched.c */
typedef struct ec__pool ec__pool;
typedef void (*ec__job_fn)(void *arg, int32_t worker, int32_t item);
ec_status ec__pool_create(const ec_ctx *ctx, int32_t n_threads,
                          ec__pool **out);
/* Runs fn(arg, worker, item) for item in [0, n_items) on the caller and the
 * pool's workers; returns when all are done. worker is in [0, n_threads). */
void ec__pool_run(ec__pool *p, ec__job_fn fn, void *arg, int32_t n_items);
void ec__pool_destroy(ec__pool *p);

/* cpu.c: flush-to-zero / denormals-are-zero for the rendering threads. */
uint32_t ec__fpu_enter(void);
void ec__fpu_leave(uint32_t saved);
double ec__now_ms(void);

#endif /* EC_RENDER_INTERNAL_H */
