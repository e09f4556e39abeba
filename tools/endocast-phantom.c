/* SPDX-License-Identifier: MIT */
/*
 * endocast-phantom: procedural CT-like test volumes for virtual endoscopy,
 * at the sizes of the data sets of Ra, Kim & Kwon 2005.
 *
 *   bronchus  256 x 256 x 283 voxels, 0.703 x 0.703 x 1.0 mm, int16 HU. A
 *             chest: air outside an elliptic body of soft tissue (+40 HU),
 *             two lungs of parenchyma (-850 HU) and an airway tree whose
 *             lumen is air (-1000 HU) inside a soft-tissue wall (+40 HU).
 *             The trachea (17 mm across) enters from the top, splits at the
 *             carina into the two main bronchi, and the tree then grows
 *             into each lung by splitting the lung's volume in two at every
 *             branch, until the airways are about 1 mm (1-2 voxels) across.
 *   colon     512 x 512 x 127 voxels, 0.553 x 0.553 x 1.0 mm, int16 HU. A
 *             distended colon: a winding tube 20-30 mm across with a 2 mm
 *             wall and haustral folds every 8-12 mm, in soft tissue whose
 *             value drifts slowly between +20 and +60 HU.
 *   tube      256 x 256 x 283 voxels, 0.703 x 0.703 x 1.0 mm, int16 HU (the
 *             bronchus's grid). One winding tube of air, 31 mm (44 voxels)
 *             across, with a 3 mm soft-tissue wall (+40 HU) in fat (-100
 *             HU), that coils up through the volume: its centreline turns
 *             by 60-75 degrees over 50 mm of its length and by 90-100 over
 *             80 mm, so that the ray straight ahead from an eye on the
 *             centreline meets the wall about 40-55 mm away and the lumen
 *             bends out of sight beside it: a scene where start distances
 *             taken from neighbouring rays stop short of the wall.
 *
 * All have partial-volume edges about one voxel wide (whatever the
 * surface's orientation in the anisotropic grid) and mild Gaussian noise
 * (sigma 15 HU, 12 HU on the tube), and are fully determined by --seed.
 * Next to each volume go a 40-camera fly-through along the centreline
 * (NAME.path) and a transfer function that shows the wall from inside
 * (NAME.tf); every eye of the path is checked to lie in air, a few mm away
 * from the wall.
 *
 * Usage: endocast-phantom bronchus|colon|tube OUTDIR [--seed N] [--small]
 * --small halves the resolution on every axis (doubled spacing, same
 * anatomy in mm) for fast tests.
 *
 * Only libc and libm are used, so the tool builds before the library does.
 */
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 200809L
#endif

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#if defined(_WIN32)
#include <direct.h>
#else
#include <sys/stat.h>
#include <sys/types.h>
#endif

#include "endocast.h"

#define PI 3.14159265358979323846

/* Tissue values (HU). */
#define HU_AIR (-1000.0)
#define HU_LUNG (-850.0)
#define HU_SOFT 40.0
#define HU_WALL 40.0
#define HU_FAT (-100.0)
#define HU_MIN (-1024.0)
#define HU_MAX 3071.0
#define NOISE_SIGMA 15.0

/* Number of cameras of a fly-through. */
#define PATH_CAMERAS 40
/* Every eye must see air (below this HU) in all eight voxels around it... */
#define EYE_HU_MAX (-900)
/* ...and be at least this far (mm) from the lumen surface. */
#define EYE_CLEARANCE 2.0

/* Distance buffers start "far": no tube anywhere near. */
#define FAR_MM 1.0e6f
/* Partial volume: a smooth step across PV_WIDTH voxel footprints along the
 * surface normal, i.e. a 10-90% rise over about 1.2 voxels. Much narrower
 * steps leave the 1 mm slices visible as terraces on shaded surfaces. */
#define PV_WIDTH 2.0

/* ------------------------------------------------------------- vectors */

typedef struct vec3 {
    double x, y, z;
} vec3;

static vec3 v3(double x, double y, double z)
{
    vec3 v;
    v.x = x;
    v.y = y;
    v.z = z;
    return v;
}

static vec3 v_add(vec3 a, vec3 b)
{
    return v3(a.x + b.x, a.y + b.y, a.z + b.z);
}

static vec3 v_sub(vec3 a, vec3 b)
{
    return v3(a.x - b.x, a.y - b.y, a.z - b.z);
}

static vec3 v_scale(vec3 a, double s) { return v3(a.x * s, a.y * s, a.z * s); }
static double v_dot(vec3 a, vec3 b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

static double v_len(vec3 a) { return sqrt(v_dot(a, a)); }

static vec3 v_cross(vec3 a, vec3 b)
{
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z,
              a.x * b.y - a.y * b.x);
}

static vec3 v_lerp(vec3 a, vec3 b, double t)
{
    return v_add(a, v_scale(v_sub(b, a), t));
}

static vec3 v_norm(vec3 a)
{
    double l = v_len(a);
    return l > 0.0 ? v_scale(a, 1.0 / l) : a;
}

static double v_axis(vec3 a, int axis)
{
    return axis == 0 ? a.x : axis == 1 ? a.y : a.z;
}

/* Component of u perpendicular to the unit vector t, normalized; falls back
 * to any perpendicular when u is (nearly) parallel to t. */
static vec3 v_perp(vec3 u, vec3 t)
{
    vec3 p = v_sub(u, v_scale(t, v_dot(u, t)));
    if (v_len(p) < 1e-6) {
        vec3 alt = fabs(t.x) < 0.9 ? v3(1, 0, 0) : v3(0, 1, 0);
        p = v_sub(alt, v_scale(t, v_dot(alt, t)));
    }
    return v_norm(p);
}

static double clampd(double v, double lo, double hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

/* ---------------------------------------------------------------- PRNG */

/* splitmix64: one 64-bit state, a Weyl step and an output mix. */
typedef struct rng {
    uint64_t s;
} rng;

static uint64_t rng_next(rng *r)
{
    uint64_t z = (r->s += UINT64_C(0x9E3779B97F4A7C15));
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

/* Uniform in [0, 1). */
static double rng_unit(rng *r)
{
    return (double)(rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

static double rng_range(rng *r, double lo, double hi)
{
    return lo + (hi - lo) * rng_unit(r);
}

/* Independent stream number `stream` of a seed. */
static rng rng_make(uint64_t seed, uint64_t stream)
{
    rng r;
    r.s = seed ^ (stream * UINT64_C(0xD1B54A32D192ED03));
    (void)rng_next(&r);
    return r;
}

/* ---------------------------------------------------------------- grid */

/* The voxel grid with two signed-distance fields, negative inside: `lum`
 * to the lumen surface (the air/wall boundary) and `outer` to the outer
 * wall surface, each the minimum over all tubes, so that lumen and wall are
 * unions over the tubes and air wins where tubes overlap. Distances are
 * stored in units of the partial-volume width along the surface normal (see
 * pv_width), so that the step has the same width in voxels whatever the
 * surface's orientation in the anisotropic grid. */
typedef struct grid {
    int32_t n[3];
    double sp[3];
    size_t count;
    double pad;  /* mm beyond a surface that still sees partial volume */
    float *lum;
    float *outer;
    int16_t *hu;
} grid;

static int grid_init(grid *g, int32_t nx, int32_t ny, int32_t nz, double sx,
                     double sy, double sz, int small)
{
    size_t i;
    memset(g, 0, sizeof *g);
    if (small) {
        nx = (nx + 1) / 2;
        ny = (ny + 1) / 2;
        nz = (nz + 1) / 2;
        sx *= 2.0;
        sy *= 2.0;
        sz *= 2.0;
    }
    g->n[0] = nx;
    g->n[1] = ny;
    g->n[2] = nz;
    g->sp[0] = sx;
    g->sp[1] = sy;
    g->sp[2] = sz;
    g->count = (size_t)nx * (size_t)ny * (size_t)nz;
    g->pad = 0.5 * PV_WIDTH * sqrt(sx * sx + sy * sy + sz * sz);
    g->lum = malloc(g->count * sizeof *g->lum);
    g->outer = malloc(g->count * sizeof *g->outer);
    g->hu = malloc(g->count * sizeof *g->hu);
    if (g->lum == NULL || g->outer == NULL || g->hu == NULL)
        return -1;
    for (i = 0; i < g->count; i++) {
        g->lum[i] = FAR_MM;
        g->outer[i] = FAR_MM;
    }
    return 0;
}

static void grid_free(grid *g)
{
    free(g->lum);
    free(g->outer);
    free(g->hu);
    memset(g, 0, sizeof *g);
}

static size_t grid_index(const grid *g, int32_t i, int32_t j, int32_t k)
{
    return (size_t)i +
           (size_t)g->n[0] * ((size_t)j + (size_t)g->n[1] * (size_t)k);
}

/* Partial-volume width (mm) along the unit normal n: PV_WIDTH times the
 * voxel box's extent along n, the distance over which a plane with that
 * normal sweeps through one voxel. */
static double pv_width(const grid *g, vec3 n)
{
    return PV_WIDTH * (g->sp[0] * fabs(n.x) + g->sp[1] * fabs(n.y) +
                       g->sp[2] * fabs(n.z));
}

/* Fraction (0..1) of a voxel on the negative side of a surface at signed
 * distance u (in partial-volume widths): the partial-volume model. */
static double pv_inside(double u)
{
    double t = clampd(0.5 - u, 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

/* ----------------------------------------------------------- tube model */

/* A sample of a tube's centreline: lumen radius r and wall thickness w at
 * arc length s; n is a unit normal of the centreline's rotation-minimizing
 * frame (it fixes where the colon's taeniae run). */
typedef struct tube_node {
    vec3 c;
    double r, w, s;
    vec3 n;
} tube_node;

/* Haustral folds: the colon's lumen radius is reduced by
 * F(s) * A(theta), A = base + (1 - base) * (1 + cos 3 theta) / 2, theta the
 * angle around the centreline from the frame normal: crescent ridges that
 * are highest between the three taeniae and lowest on them. F(s) is
 * tabulated every `ds` mm of arc length. */
typedef struct fold_model {
    float *height;
    size_t count;
    double ds;
    double hmax;
    double base;
} fold_model;

/* F(s) and dF/ds. */
static double fold_height(const fold_model *fm, double s, double *slope)
{
    double x = s / fm->ds, f;
    size_t i;
    *slope = 0.0;
    if (fm->count < 2 || x <= 0.0)
        return fm->count ? fm->height[0] : 0.0;
    i = (size_t)x;
    if (i >= fm->count - 1)
        return fm->height[fm->count - 1];
    f = x - (double)i;
    *slope = (fm->height[i + 1] - fm->height[i]) / fm->ds;
    return fm->height[i] + f * (fm->height[i + 1] - fm->height[i]);
}

/* One piece of tube between two centreline nodes: a cone with rounded ends,
 * radius, wall and arc length interpolated along its axis. */
typedef struct piece {
    const tube_node *a, *b;
    const fold_model *fm;
    vec3 ab, dir;
    double inv_len2;
    double dr, ds;  /* radius and arc length change per mm of axis */
} piece;

static void piece_init(piece *pc, const tube_node *a, const tube_node *b,
                       const fold_model *fm)
{
    double len;
    pc->a = a;
    pc->b = b;
    pc->fm = fm;
    pc->ab = v_sub(b->c, a->c);
    len = v_len(pc->ab);
    pc->dir = len > 0.0 ? v_scale(pc->ab, 1.0 / len) : v3(0, 0, 1);
    pc->inv_len2 = len > 0.0 ? 1.0 / (len * len) : 0.0;
    pc->dr = len > 0.0 ? (b->r - a->r) / len : 0.0;
    pc->ds = len > 0.0 ? (b->s - a->s) / len : 0.0;
}

/* Signed distances (mm) of p to the piece's lumen and outer surfaces and
 * their unit normals; 0 when p is more than `pad` outside the outer wall.
 * The lumen surface is the zero set of rho - r(s) + F(s) A(theta); its
 * value is divided by its gradient length, a first-order distance that
 * stays right on the steep flanks of the folds. */
static int piece_eval(const piece *pc, vec3 p, double pad, double *lum,
                      double *outer, vec3 *n_lum, vec3 *n_out)
{
    const tube_node *a = pc->a, *b = pc->b;
    vec3 ap = v_sub(p, a->c), d, e;
    double t_axis = v_dot(ap, pc->ab) * pc->inv_len2, t;
    int inside_span = t_axis > 0.0 && t_axis < 1.0;
    double rho2, rho, r, w, lim, raw, g_axis = 0.0, g_round = 0.0, glen;

    t = clampd(t_axis, 0.0, 1.0);
    d = v_sub(ap, v_scale(pc->ab, t));
    rho2 = v_dot(d, d);
    r = a->r + t * (b->r - a->r);
    w = a->w + t * (b->w - a->w);
    lim = r + w + pad;
    if (rho2 > lim * lim)
        return 0;
    rho = sqrt(rho2);
    e = rho > 1e-9 ? v_scale(d, 1.0 / rho) : v_perp(v3(1, 0, 0), pc->dir);
    raw = rho - r;
    if (inside_span)
        g_axis = -pc->dr;
    if (pc->fm != NULL && rho > r - pc->fm->hmax - pad) {
        const fold_model *fm = pc->fm;
        /* Arc length from the unclamped axis position: past a piece's end
         * the folds continue as on the next piece, so that the rounded
         * ends, which only fill the gaps at bends, add no steps. */
        double ts = clampd(t_axis, -1.0, 2.0);
        double slope, h = fold_height(fm, a->s + ts * (b->s - a->s), &slope);
        if (h > 0.0) {
            vec3 n = v_lerp(a->n, b->n, t);
            vec3 bn = v_cross(pc->dir, n);
            double c = clampd(v_dot(e, n), -1.0, 1.0);
            double sn = clampd(v_dot(e, bn), -1.0, 1.0);
            double c3 = 4.0 * c * c * c - 3.0 * c;
            double s3 = 3.0 * sn - 4.0 * sn * sn * sn;
            double amp = fm->base + (1.0 - fm->base) * 0.5 * (1.0 + c3);
            raw += h * amp;
            g_axis += slope * amp * pc->ds;
            if (rho > 1e-6)
                g_round = -h * (1.0 - fm->base) * 1.5 * s3 / rho;
        }
    }
    {
        vec3 grad = v_add(v_add(e, v_scale(pc->dir, g_axis)),
                          v_scale(v_norm(v_cross(pc->dir, e)), g_round));
        glen = v_len(grad);
        if (glen < 1e-6) {
            grad = e;
            glen = 1.0;
        }
        *n_lum = v_scale(grad, 1.0 / glen);
    }
    *lum = raw / glen;
    *outer = rho - r - w;
    *n_out = e;
    return 1;
}

/* Rasterizes a piece into its bounding box only, merging distances (in
 * partial-volume widths) into the grid by minimum. */
static void raster_piece(grid *g, const piece *pc)
{
    double reach = fmax(pc->a->r + pc->a->w, pc->b->r + pc->b->w) + g->pad;
    int32_t lo[3], hi[3];
    int32_t i, j, k, ax;

    for (ax = 0; ax < 3; ax++) {
        double pa = v_axis(pc->a->c, ax), pb = v_axis(pc->b->c, ax);
        double mn = fmin(pa, pb) - reach, mx = fmax(pa, pb) + reach;
        double l = ceil(mn / g->sp[ax]), h = floor(mx / g->sp[ax]);
        if (l < 0.0)
            l = 0.0;
        if (h > g->n[ax] - 1)
            h = g->n[ax] - 1;
        if (l > h)
            return;
        lo[ax] = (int32_t)l;
        hi[ax] = (int32_t)h;
    }

    for (k = lo[2]; k <= hi[2]; k++) {
        for (j = lo[1]; j <= hi[1]; j++) {
            size_t row = grid_index(g, 0, j, k);
            for (i = lo[0]; i <= hi[0]; i++) {
                vec3 p = v3(i * g->sp[0], j * g->sp[1], k * g->sp[2]);
                double lum, outer;
                vec3 nl, no;
                size_t idx = row + (size_t)i;
                if (!piece_eval(pc, p, g->pad, &lum, &outer, &nl, &no))
                    continue;
                lum /= pv_width(g, nl);
                outer /= pv_width(g, no);
                if (lum < g->lum[idx])
                    g->lum[idx] = (float)lum;
                if (outer < g->outer[idx])
                    g->outer[idx] = (float)outer;
            }
        }
    }
}

/* Distance (mm) from p to the lumen surface of the nearest of n pieces
 * (negative inside the lumen). */
static double pieces_lumen_distance(const piece *pcs, size_t n, vec3 p)
{
    double best = FAR_MM, lum, outer;
    vec3 nl, no;
    size_t i;
    for (i = 0; i < n; i++)
        if (piece_eval(&pcs[i], p, 0.0, &lum, &outer, &nl, &no) && lum < best)
            best = lum;
    return best;
}

/* Gaussian noise (Box-Muller, both values of each pair used). */
typedef struct gauss {
    rng r;
    double spare;
    int have_spare;
} gauss;

static double gauss_next(gauss *gs)
{
    double u1, u2, m;
    if (gs->have_spare) {
        gs->have_spare = 0;
        return gs->spare;
    }
    u1 = ((double)(rng_next(&gs->r) >> 11) + 1.0) * (1.0 / 9007199254740992.0);
    u2 = rng_unit(&gs->r);
    m = sqrt(-2.0 * log(u1));
    gs->spare = m * sin(2.0 * PI * u2);
    gs->have_spare = 1;
    return m * cos(2.0 * PI * u2);
}

/* The CT value of a voxel: its noiseless value plus noise of standard
 * deviation sigma, rounded and clamped to the CT range. Called in voxel
 * order, so the noise sequence depends on the seed only. */
static int16_t ct_value(gauss *gs, double value, double sigma)
{
    return (int16_t)floor(
        clampd(value + sigma * gauss_next(gs), HU_MIN, HU_MAX) + 0.5);
}

/* Voxel value from the fractions of lumen air and of lumen-or-wall in the
 * voxel (from the two distance fields) over a background value. */
static double mix_tube(const grid *g, size_t idx, double background)
{
    double air = pv_inside(g->lum[idx]);
    double solid = pv_inside(g->outer[idx]);
    return HU_AIR * air + HU_WALL * (solid - air) + background * (1.0 - solid);
}

/* --------------------------------------------------------- bronchus model */

/* Chest geometry (mm, world coordinates of the full-size volume, whose
 * extent is 179.3 x 179.3 x 282 mm; +x patient left, +y posterior, +z
 * superior). The body is an elliptic cylinder; each lung an ellipsoid cut
 * from below by a domed diaphragm, with a mediastinum between the lungs
 * that holds the trachea. */
#define BODY_CX 90.0
#define BODY_CY 90.0
#define BODY_AX 86.0
#define BODY_AY 70.0
#define LUNG_DX 44.0   /* lung centre offset from the midline */
#define LUNG_CY 94.0
#define LUNG_CZ 115.0
#define LUNG_AX 30.0
#define LUNG_AY 48.0
#define LUNG_AZ 125.0
#define DIAPHRAGM_Z 10.0
#define DIAPHRAGM_DOME 30.0

#define TRACHEA_R 8.5        /* lumen radius: 17 mm across */
#define CARINA_Z 180.0
#define RIGHT_MAIN_RATIO 0.78  /* main bronchus / trachea diameter */
#define LEFT_MAIN_RATIO 0.70
#define MURRAY_EXP 2.7       /* r^k = r1^k + r2^k at every branching */
#define AIRWAY_R_MIN 0.5     /* no airway narrower than 1 mm */
#define LUNG_POINTS 8000     /* samples of each lung's volume */
#define BRANCH_ANGLE_MAX 60.0

typedef struct lung {
    vec3 c;
    vec3 a;
} lung;

/* Approximate signed distance (mm) to an ellipse (dims 2, in the xy plane)
 * or ellipsoid: f / |grad f| with f = e^2 - 1, exact on the surface and of
 * the right sign elsewhere; *n is the unit outward normal. */
static double ellipsoid_sd(vec3 p, vec3 c, vec3 a, int dims, vec3 *n)
{
    double ex = (p.x - c.x) / a.x, ey = (p.y - c.y) / a.y;
    double ez = dims == 3 ? (p.z - c.z) / a.z : 0.0;
    double f = ex * ex + ey * ey + ez * ez - 1.0;
    vec3 g = v3(2.0 * ex / a.x, 2.0 * ey / a.y,
                dims == 3 ? 2.0 * ez / a.z : 0.0);
    double gl = v_len(g);
    if (gl < 1e-12) {
        *n = v3(1, 0, 0);
        return -fmin(a.x, a.y);
    }
    *n = v_scale(g, 1.0 / gl);
    return f / gl;
}

/* Signed distance (mm) to a lung: inside its ellipsoid and above the
 * diaphragm z = DIAPHRAGM_Z + DIAPHRAGM_DOME * (1 - ex^2 - ey^2), a dome
 * that pushes up into the lung's base; *n the normal of the nearer part. */
static double lung_sd(const lung *L, vec3 p, vec3 *n)
{
    double ex = (p.x - L->c.x) / L->a.x, ey = (p.y - L->c.y) / L->a.y;
    double q = 1.0 - ex * ex - ey * ey;
    double dome = DIAPHRAGM_Z + DIAPHRAGM_DOME * fmax(0.0, q);
    vec3 gd = q > 0.0 ? v3(-2.0 * DIAPHRAGM_DOME * ex / L->a.x,
                           -2.0 * DIAPHRAGM_DOME * ey / L->a.y, -1.0)
                      : v3(0, 0, -1);
    double gl = v_len(gd), sd_dome = (dome - p.z) / gl;
    vec3 ne;
    double sd_ell = ellipsoid_sd(p, L->c, L->a, 3, &ne);
    if (sd_ell >= sd_dome) {
        *n = ne;
        return sd_ell;
    }
    *n = v_scale(gd, 1.0 / gl);
    return sd_dome;
}

static double body_sd(vec3 p, vec3 *n)
{
    return ellipsoid_sd(p, v3(BODY_CX, BODY_CY, 0), v3(BODY_AX, BODY_AY, 1), 2,
                        n);
}

/* Wall thickness of an airway of lumen radius r: about 2 mm on the trachea,
 * 0.5 mm on the smallest airways. */
static double airway_wall(double r)
{
    return 0.35 + 0.18 * r;
}

typedef struct branch {
    vec3 a, b;      /* start and end of the centreline */
    double r;       /* lumen radius */
    int32_t gen;    /* 0 = trachea */
    int32_t child[2];
} branch;

static double branch_length(const branch *br)
{
    return v_len(v_sub(br->b, br->a));
}

typedef struct tree {
    branch *br;
    int32_t n, cap;
} tree;

static int32_t tree_add(tree *t, vec3 a, vec3 b, double r, int32_t gen)
{
    branch *br;
    if (t->n == t->cap) {
        int32_t cap = t->cap ? 2 * t->cap : 1024;
        branch *nb = realloc(t->br, (size_t)cap * sizeof *nb);
        if (nb == NULL)
            return -1;
        t->br = nb;
        t->cap = cap;
    }
    br = &t->br[t->n];
    br->a = a;
    br->b = b;
    br->r = r;
    br->gen = gen;
    br->child[0] = br->child[1] = -1;
    return t->n++;
}

typedef struct keyed_point {
    double key;
    vec3 p;
} keyed_point;

static int keyed_cmp(const void *x, const void *y)
{
    double a = ((const keyed_point *)x)->key, b = ((const keyed_point *)y)->key;
    return (a > b) - (a < b);
}

/* Largest-spread direction of points, perpendicular to the unit vector d
 * (power iteration on the covariance projected off d). */
static vec3 principal_axis(const keyed_point *pts, size_t n, vec3 d)
{
    double c[3][3] = {{0}};
    vec3 m = v3(0, 0, 0), v;
    size_t i;
    int it, r, s;
    for (i = 0; i < n; i++)
        m = v_add(m, pts[i].p);
    m = v_scale(m, 1.0 / (double)n);
    for (i = 0; i < n; i++) {
        vec3 q = v_sub(pts[i].p, m);
        double e[3];
        q = v_sub(q, v_scale(d, v_dot(q, d)));
        e[0] = q.x;
        e[1] = q.y;
        e[2] = q.z;
        for (r = 0; r < 3; r++)
            for (s = 0; s < 3; s++)
                c[r][s] += e[r] * e[s];
    }
    v = v_perp(v3(0.577, 0.577, 0.577), d);
    for (it = 0; it < 40; it++) {
        vec3 w = v3(c[0][0] * v.x + c[0][1] * v.y + c[0][2] * v.z,
                    c[1][0] * v.x + c[1][1] * v.y + c[1][2] * v.z,
                    c[2][0] * v.x + c[2][1] * v.y + c[2][2] * v.z);
        if (v_len(w) < 1e-12)
            break;
        v = v_perp(w, d);
    }
    return v;
}

typedef struct grow_ctx {
    tree *t;
    rng r;
    const lung *lung;
    int failed;
} grow_ctx;

/* Space-filling growth: a branch starting at `start` serves the lung volume
 * sampled by pts. It heads for the centroid of its points (at most 60
 * degrees off its parent's direction) and covers the fraction `reach` of
 * the way there (40% below the main bronchi), at least one diameter;
 * at its end the points are split in two by a plane along the branch,
 * across their widest spread, at a random fraction near one half, and
 * each part grows a child. Child radii follow Murray's law with the share
 * of volume each serves, so the diameter shrinks by about 0.71-0.83 per
 * generation until it would fall below 1 mm. */
static int32_t grow(grow_ctx *gc, vec3 start, vec3 dpar, double r,
                    keyed_point *pts, size_t n, int32_t gen, double reach)
{
    vec3 c = v3(0, 0, 0), d, end, nrm;
    double dist, len, cosmax = cos(BRANCH_ANGLE_MAX * PI / 180.0);
    size_t i, m;
    int32_t self, tries;

    for (i = 0; i < n; i++)
        c = v_add(c, pts[i].p);
    c = v_scale(c, 1.0 / (double)n);
    d = v_sub(c, start);
    dist = v_len(d);
    d = dist > 1e-9 ? v_scale(d, 1.0 / dist) : dpar;
    if (v_dot(d, dpar) < cosmax) {
        vec3 side = v_perp(d, dpar);
        d = v_norm(v_add(v_scale(dpar, cosmax),
                         v_scale(side, sqrt(1.0 - cosmax * cosmax))));
    }
    len = fmax(reach * dist, 2.0 * r);
    end = v_add(start, v_scale(d, len));
    /* Stay inside the lung: shorten, then give up on the branch. */
    for (tries = 0; gen > 1 && tries < 4 &&
                    lung_sd(gc->lung, end, &nrm) > -(r + airway_wall(r));
         tries++) {
        len *= 0.6;
        end = v_add(start, v_scale(d, len));
    }
    if (gen > 1 && lung_sd(gc->lung, end, &nrm) > -(r + airway_wall(r)))
        return -1;

    self = tree_add(gc->t, start, end, r, gen);
    if (self < 0) {
        gc->failed = 1;
        return -1;
    }
    if (n < 2)
        return self;

    {
        vec3 axis = principal_axis(pts, n, d);
        double q = rng_range(&gc->r, 0.4, 0.6);
        double r1, r2;
        int32_t c0 = -1, c1 = -1;
        for (i = 0; i < n; i++)
            pts[i].key = v_dot(v_sub(pts[i].p, end), axis);
        qsort(pts, n, sizeof *pts, keyed_cmp);
        m = (size_t)floor(q * (double)n + 0.5);
        if (m < 1)
            m = 1;
        if (m > n - 1)
            m = n - 1;
        r1 = r * pow((double)m / (double)n, 1.0 / MURRAY_EXP);
        r2 = r * pow((double)(n - m) / (double)n, 1.0 / MURRAY_EXP);
        if (r1 >= AIRWAY_R_MIN)
            c0 = grow(gc, end, d, r1, pts, m, gen + 1, 0.4);
        if (gc->failed)
            return -1;
        if (r2 >= AIRWAY_R_MIN)
            c1 = grow(gc, end, d, r2, pts + m, n - m, gen + 1, 0.4);
        if (gc->failed)
            return -1;
        gc->t->br[self].child[0] = c0;
        gc->t->br[self].child[1] = c1;
    }
    return self;
}

/* Uniform samples of a lung's volume, kept 3 mm inside its surface. */
static void sample_lung(const lung *L, rng *r, keyed_point *pts, size_t n)
{
    size_t i = 0;
    vec3 nrm;
    while (i < n) {
        vec3 p = v3(rng_range(r, L->c.x - L->a.x, L->c.x + L->a.x),
                    rng_range(r, L->c.y - L->a.y, L->c.y + L->a.y),
                    rng_range(r, DIAPHRAGM_Z, L->c.z + L->a.z));
        if (lung_sd(L, p, &nrm) < -3.0) {
            pts[i].p = p;
            pts[i].key = 0.0;
            i++;
        }
    }
}

/* ---------------------------------------------------------- camera path */

typedef struct camera {
    vec3 eye, fwd, up;
} camera;

/* Cameras evenly spaced by arc length along a dense polyline (spacing well
 * below a millimetre): forward is the unit tangent, up is carried along by
 * parallel transport from `up0`, so it stays perpendicular to forward and
 * turns only as much as the curve does. */
static int path_cameras(const vec3 *pts, size_t n, vec3 up0, camera *cams,
                        int32_t ncams)
{
    double *s = malloc(n * sizeof *s);
    vec3 *tg = malloc(n * sizeof *tg);
    vec3 *up = malloc(n * sizeof *up);
    size_t i, seg = 0;
    int32_t c;

    if (s == NULL || tg == NULL || up == NULL || n < 8) {
        free(s);
        free(tg);
        free(up);
        return -1;
    }
    s[0] = 0.0;
    for (i = 1; i < n; i++)
        s[i] = s[i - 1] + v_len(v_sub(pts[i], pts[i - 1]));
    for (i = 0; i < n; i++) {
        size_t lo = i >= 4 ? i - 4 : 0, hi = i + 4 < n ? i + 4 : n - 1;
        tg[i] = v_norm(v_sub(pts[hi], pts[lo]));
    }
    up[0] = v_perp(up0, tg[0]);
    for (i = 1; i < n; i++)
        up[i] = v_perp(up[i - 1], tg[i]);

    for (c = 0; c < ncams; c++) {
        double want = s[n - 1] * (double)c / (double)(ncams - 1), f;
        while (seg + 2 < n && s[seg + 1] < want)
            seg++;
        f = s[seg + 1] > s[seg] ? (want - s[seg]) / (s[seg + 1] - s[seg]) : 0.0;
        f = clampd(f, 0.0, 1.0);
        cams[c].eye = v_lerp(pts[seg], pts[seg + 1], f);
        cams[c].fwd = v_norm(v_lerp(tg[seg], tg[seg + 1], f));
        cams[c].up = v_perp(v_lerp(up[seg], up[seg + 1], f), cams[c].fwd);
    }
    free(s);
    free(tg);
    free(up);
    return 0;
}

/* Highest HU of the eight voxels around a world point (HU_MAX outside). */
static int eye_hu_max(const grid *g, vec3 p)
{
    double u[3];
    int32_t i0[3], ax;
    int corner, best = -32768;
    u[0] = p.x / g->sp[0];
    u[1] = p.y / g->sp[1];
    u[2] = p.z / g->sp[2];
    for (ax = 0; ax < 3; ax++) {
        if (!(u[ax] >= 0.0 && u[ax] <= g->n[ax] - 1))
            return (int)HU_MAX;
        i0[ax] = (int32_t)floor(u[ax]);
        if (i0[ax] > g->n[ax] - 2)
            i0[ax] = g->n[ax] - 2;
    }
    for (corner = 0; corner < 8; corner++) {
        int v = g->hu[grid_index(g, i0[0] + (corner & 1),
                                 i0[1] + ((corner >> 1) & 1),
                                 i0[2] + ((corner >> 2) & 1))];
        if (v > best)
            best = v;
    }
    return best;
}

/* Every eye must be in air and clear of the wall (clear[c]: signed
 * distance in mm from eye c to the lumen surface of the geometry); returns
 * the number of cameras that are not, each reported on stderr. */
static int check_path(const char *name, const grid *g, const camera *cams,
                      const double *clear, int32_t n)
{
    int32_t c;
    int bad = 0;
    for (c = 0; c < n; c++) {
        int hu = eye_hu_max(g, cams[c].eye);
        double d = clear[c];
        if (hu >= EYE_HU_MAX || d > -EYE_CLEARANCE) {
            fprintf(stderr,
                    "endocast-phantom: warning: %s camera %d at (%.2f %.2f "
                    "%.2f) is not clear inside the lumen (%d HU, %.2f mm "
                    "from the wall)\n",
                    name, (int)c, cams[c].eye.x, cams[c].eye.y,
                    cams[c].eye.z, hu, -d);
            bad++;
        }
    }
    return bad;
}

/* -------------------------------------------------------------- bronchus */

/* A dense polyline through pts[0..n) with spacing ds, then smoothed by a
 * moving average of half-width `half` samples (shrinking at the ends so
 * that the end points stay): the fly-through then rounds the corners at
 * the branchings instead of turning on the spot. */
static vec3 *dense_smooth_polyline(const vec3 *pts, size_t n, double ds,
                                   size_t half, size_t *out_n)
{
    size_t total = 1, i, k, o = 0;
    vec3 *d, *sm;
    for (i = 0; i + 1 < n; i++)
        total += (size_t)ceil(v_len(v_sub(pts[i + 1], pts[i])) / ds);
    d = malloc(total * sizeof *d);
    sm = malloc(total * sizeof *sm);
    if (d == NULL || sm == NULL) {
        free(d);
        free(sm);
        return NULL;
    }
    for (i = 0; i + 1 < n; i++) {
        size_t steps = (size_t)ceil(v_len(v_sub(pts[i + 1], pts[i])) / ds);
        for (k = 0; k < steps; k++)
            d[o++] = v_lerp(pts[i], pts[i + 1], (double)k / (double)steps);
    }
    d[o++] = pts[n - 1];
    for (k = 0; k < 2; k++) {
        for (i = 0; i < o; i++) {
            size_t h = half, a;
            vec3 acc = v3(0, 0, 0);
            if (h > i)
                h = i;
            if (h > o - 1 - i)
                h = o - 1 - i;
            for (a = i - h; a <= i + h; a++)
                acc = v_add(acc, d[a]);
            sm[i] = v_scale(acc, 1.0 / (double)(2 * h + 1));
        }
        memcpy(d, sm, o * sizeof *d);
    }
    free(sm);
    *out_n = o;
    return d;
}

typedef struct phantom {
    grid g;
    camera cams[PATH_CAMERAS];
    double clear[PATH_CAMERAS];  /* eye to lumen surface, mm (negative) */
} phantom;

static int make_bronchus(phantom *ph, uint64_t seed, int small)
{
    grid *g = &ph->g;
    lung lungs[2];
    keyed_point *pts = NULL;
    tree t = {NULL, 0, 0};
    grow_ctx gc;
    gauss noise;
    vec3 top, carina, path_pts[4], *dense = NULL;
    tube_node *nodes = NULL;
    piece *pieces = NULL;
    size_t ndense = 0;
    int32_t trachea, rmain, lmain, lobar, b, i, j, k;
    rng r = rng_make(seed, 1);
    int rc = -1;

    if (grid_init(g, 256, 256, 283, 0.703, 0.703, 1.0, small) != 0)
        goto done;

    /* lungs[0] is the right lung (patient right = -x). */
    lungs[0].c = v3(BODY_CX - LUNG_DX, LUNG_CY, LUNG_CZ);
    lungs[1].c = v3(BODY_CX + LUNG_DX, LUNG_CY, LUNG_CZ);
    lungs[0].a = lungs[1].a = v3(LUNG_AX, LUNG_AY, LUNG_AZ);

    /* The trachea runs from above the volume down to the carina, leaning
     * slightly backwards as it descends. */
    top = v3(BODY_CX, BODY_CY - 6.0, 293.0);
    carina = v3(BODY_CX, BODY_CY + 2.0, CARINA_Z);
    memset(&gc, 0, sizeof gc);
    gc.t = &t;
    gc.r = rng_make(seed, 2);
    trachea = tree_add(&t, top, carina, TRACHEA_R, 0);
    pts = malloc(2 * LUNG_POINTS * sizeof *pts);
    if (trachea < 0 || pts == NULL)
        goto done;
    sample_lung(&lungs[0], &r, pts, LUNG_POINTS);
    sample_lung(&lungs[1], &r, pts + LUNG_POINTS, LUNG_POINTS);

    /* The carina splits the tree by lung: the right main bronchus is wider
     * and shorter, the left one narrower and longer. */
    {
        vec3 down = v_norm(v_sub(carina, top));
        gc.lung = &lungs[0];
        rmain = grow(&gc, carina, down, TRACHEA_R * RIGHT_MAIN_RATIO, pts,
                     LUNG_POINTS, 1, 0.33);
        gc.lung = &lungs[1];
        lmain = grow(&gc, carina, down, TRACHEA_R * LEFT_MAIN_RATIO,
                     pts + LUNG_POINTS, LUNG_POINTS, 1, 0.5);
        if (gc.failed || rmain < 0 || lmain < 0)
            goto done;
        t.br[trachea].child[0] = rmain;
        t.br[trachea].child[1] = lmain;
    }

    /* Each branch is one slightly tapering piece of tube. */
    nodes = calloc(2 * (size_t)t.n, sizeof *nodes);
    pieces = malloc((size_t)t.n * sizeof *pieces);
    if (nodes == NULL || pieces == NULL)
        goto done;
    for (b = 0; b < t.n; b++) {
        const branch *br = &t.br[b];
        tube_node *na = &nodes[2 * b], *nb = &nodes[2 * b + 1];
        na->c = br->a;
        nb->c = br->b;
        na->r = br->r;
        nb->r = br->r * 0.95;
        na->w = airway_wall(na->r);
        nb->w = airway_wall(nb->r);
        piece_init(&pieces[b], na, nb, NULL);
        raster_piece(g, &pieces[b]);
    }

    /* Tissue classes with partial-volume mixing: outside the body air, in
     * it soft tissue, in the lungs parenchyma; the airway's lumen and wall
     * replace whatever is underneath. */
    memset(&noise, 0, sizeof noise);
    noise.r = rng_make(seed, 7);
    for (k = 0; k < g->n[2]; k++) {
        for (j = 0; j < g->n[1]; j++) {
            for (i = 0; i < g->n[0]; i++) {
                vec3 p = v3(i * g->sp[0], j * g->sp[1], k * g->sp[2]);
                size_t idx = grid_index(g, i, j, k);
                vec3 n0, n1;
                double sd = body_sd(p, &n0);
                double body = pv_inside(sd / pv_width(g, n0));
                double lung_f = 0.0, bg;
                if (body > 0.0) {
                    double s0 = lung_sd(&lungs[0], p, &n0);
                    double s1 = lung_sd(&lungs[1], p, &n1);
                    lung_f = s0 < s1 ? pv_inside(s0 / pv_width(g, n0))
                                     : pv_inside(s1 / pv_width(g, n1));
                }
                bg = HU_AIR * (1.0 - body) +
                     body * (HU_SOFT * (1.0 - lung_f) + HU_LUNG * lung_f);
                g->hu[idx] =
                    ct_value(&noise, mix_tube(g, idx, bg), NOISE_SIGMA);
            }
        }
    }

    /* Fly-through: down the trachea, through the carina into the right main
     * bronchus and on into its longer child, the lobar bronchus that runs
     * down into the lower lung (the other one turns sideways at once). */
    lobar = -1;
    for (b = 0; b < 2; b++) {
        int32_t ch = t.br[rmain].child[b];
        if (ch >= 0 && (lobar < 0 || branch_length(&t.br[ch]) >
                                         branch_length(&t.br[lobar])))
            lobar = ch;
    }
    if (lobar < 0) {
        fprintf(stderr, "endocast-phantom: no lobar bronchus\n");
        goto done;
    }
    path_pts[0] = v_lerp(top, carina, (top.z - 266.0) / (top.z - carina.z));
    path_pts[1] = carina;
    path_pts[2] = t.br[rmain].b;
    path_pts[3] = v_lerp(t.br[lobar].a, t.br[lobar].b, 0.7);
    dense = dense_smooth_polyline(path_pts, 4, 0.25, 24, &ndense);
    if (dense == NULL ||
        path_cameras(dense, ndense, v3(0, -1, 0), ph->cams, PATH_CAMERAS) != 0)
        goto done;
    for (b = 0; b < PATH_CAMERAS; b++)
        ph->clear[b] = pieces_lumen_distance(pieces, (size_t)t.n,
                                             ph->cams[b].eye);
    rc = 0;
done:
    free(nodes);
    free(pieces);
    free(dense);
    free(pts);
    free(t.br);
    return rc;
}

/* ------------------------------------------------------------------ colon */

#define COLON_R_MEAN 12.5
#define COLON_WALL 2.0
#define COLON_PIECE 4.0     /* mm of centreline per rasterized piece */
#define FOLD_SIGMA 1.0      /* Gaussian width (mm) of a fold along the tube */
#define FOLD_TAENIA 0.35    /* fold height on a taenia, relative */

/* Control polygon of the centreline (mm in the full-size volume, 282.6 x
 * 282.6 x 126 mm): up one side, across with a sagging transverse part, down
 * the other side and back into a sigmoid loop in the middle, about 680 mm
 * long. Limbs that are not neighbours along the curve stay at least 50 mm
 * apart (centre to centre), and the radius of curvature stays above 30 mm,
 * well over the tube's outer radius. */
static const double colon_ctrl[][3] = {
    {60, 232, 42},  {56, 185, 50},  {58, 125, 58},  {68, 70, 66},
    {108, 46, 76},  {150, 72, 84},  {196, 48, 78},  {232, 80, 70},
    {236, 140, 60}, {228, 200, 52}, {190, 236, 46}, {142, 226, 54},
    {118, 182, 64}, {132, 138, 78}, {166, 118, 90},
};

/* Uniform cubic B-spline point of 4 control points. */
static vec3 bspline(vec3 p0, vec3 p1, vec3 p2, vec3 p3, double u)
{
    double u2 = u * u, u3 = u2 * u;
    double b0 = (1 - 3 * u + 3 * u2 - u3) / 6.0;
    double b1 = (4 - 6 * u2 + 3 * u3) / 6.0;
    double b2 = (1 + 3 * u + 3 * u2 - 3 * u3) / 6.0;
    double b3 = u3 / 6.0;
    return v_add(v_add(v_scale(p0, b0), v_scale(p1, b1)),
                 v_add(v_scale(p2, b2), v_scale(p3, b3)));
}

/* Dense samples of the uniform cubic B-spline of the control polygon
 * ctrl[0 .. nctrl + 4), whose first and last points are tripled so that the
 * curve starts and ends on them: `sub` samples a span, with the arc length
 * (mm) at each. Returns the number of samples, 0 when out of memory. */
static size_t bspline_curve(const vec3 *ctrl, size_t nctrl, size_t sub,
                            vec3 **out_curve, double **out_arc)
{
    size_t n = (nctrl + 1) * sub + 1, q;
    vec3 *curve = malloc(n * sizeof *curve);
    double *arc = malloc(n * sizeof *arc);
    if (curve == NULL || arc == NULL) {
        free(curve);
        free(arc);
        return 0;
    }
    for (q = 0; q < n; q++) {
        size_t span = q / sub;
        double u = (double)(q % sub) / (double)sub;
        if (span > nctrl) {
            span = nctrl;
            u = 1.0;
        }
        curve[q] = bspline(ctrl[span], ctrl[span + 1], ctrl[span + 2],
                           ctrl[span + 3], u);
        arc[q] = q ? arc[q - 1] + v_len(v_sub(curve[q], curve[q - 1])) : 0.0;
    }
    *out_curve = curve;
    *out_arc = arc;
    return n;
}

/* Centreline nodes evenly spaced by arc length along a dense curve, at most
 * `ds` mm apart: centre and arc length set, the rest zero. NULL when out of
 * memory. */
static tube_node *curve_nodes(const vec3 *curve, const double *arc,
                              size_t ncurve, double ds, size_t *out_n)
{
    double length = arc[ncurve - 1];
    size_t n = (size_t)ceil(length / ds) + 1, q, seg = 0;
    tube_node *nodes = calloc(n, sizeof *nodes);
    if (nodes == NULL)
        return NULL;
    for (q = 0; q < n; q++) {
        double s = length * (double)q / (double)(n - 1), f;
        while (seg + 2 < ncurve && arc[seg + 1] < s)
            seg++;
        f = clampd((s - arc[seg]) / (arc[seg + 1] - arc[seg]), 0.0, 1.0);
        nodes[q].c = v_lerp(curve[seg], curve[seg + 1], f);
        nodes[q].s = s;
    }
    *out_n = n;
    return nodes;
}

/* The fly-through of a single tube: PATH_CAMERAS cameras along its dense
 * centreline from `margin` mm of arc length after its start to `margin` mm
 * before its end, up carried from up0, and each eye's signed distance to
 * the lumen surface of the tube's npieces pieces. */
static int tube_path(phantom *ph, const vec3 *curve, const double *arc,
                     size_t ncurve, double margin, vec3 up0,
                     const piece *pieces, size_t npieces)
{
    double length = arc[ncurve - 1];
    size_t first = 0, last = ncurve - 1;
    int32_t c;
    while (first < ncurve && arc[first] < margin)
        first++;
    while (last > first && arc[last] > length - margin)
        last--;
    if (path_cameras(curve + first, last - first + 1, up0, ph->cams,
                     PATH_CAMERAS) != 0)
        return -1;
    for (c = 0; c < PATH_CAMERAS; c++)
        ph->clear[c] = pieces_lumen_distance(pieces, npieces, ph->cams[c].eye);
    return 0;
}

static int make_colon(phantom *ph, uint64_t seed, int small)
{
    enum { NCTRL = sizeof colon_ctrl / sizeof colon_ctrl[0] };
    enum { SUB = 400 };  /* curve samples per control span */
    grid *g = &ph->g;
    rng r = rng_make(seed, 3);
    vec3 ctrl[NCTRL + 4];
    vec3 *curve = NULL;
    double *arc = NULL;
    tube_node *nodes = NULL;
    piece *pieces = NULL;
    fold_model fm;
    gauss noise;
    double length, ph1, ph2, tph[4];
    size_t ncurve, nnodes = 0, q;
    int32_t i, j, k, c;
    float *tab_x = NULL, *tab_y = NULL, *tab_z = NULL, *tab_x2 = NULL;
    int rc = -1;

    memset(&fm, 0, sizeof fm);
    if (grid_init(g, 512, 512, 127, 0.553, 0.553, 1.0, small) != 0)
        goto done;

    /* Control points jittered by up to 3 mm, the ends tripled so that the
     * curve starts and ends on them. */
    for (c = 0; c < NCTRL; c++)
        ctrl[c + 2] = v3(colon_ctrl[c][0] + rng_range(&r, -3, 3),
                         colon_ctrl[c][1] + rng_range(&r, -3, 3),
                         colon_ctrl[c][2] + rng_range(&r, -3, 3));
    ctrl[0] = ctrl[1] = ctrl[2];
    ctrl[NCTRL + 3] = ctrl[NCTRL + 2] = ctrl[NCTRL + 1];

    ncurve = bspline_curve(ctrl, NCTRL, SUB, &curve, &arc);
    if (ncurve == 0)
        goto done;
    length = arc[ncurve - 1];

    /* Centreline nodes every COLON_PIECE mm with a rotation-minimizing
     * frame; the lumen radius drifts as two slow sines around 12.5 mm
     * (20-30 mm across). */
    nodes = curve_nodes(curve, arc, ncurve, COLON_PIECE, &nnodes);
    if (nodes == NULL)
        goto done;
    ph1 = rng_range(&r, 0, 2 * PI);
    ph2 = rng_range(&r, 0, 2 * PI);
    for (q = 0; q < nnodes; q++) {
        double s = nodes[q].s;
        nodes[q].r = COLON_R_MEAN + 1.5 * sin(2 * PI * s / 173.0 + ph1) +
                     0.9 * sin(2 * PI * s / 61.0 + ph2);
        nodes[q].w = COLON_WALL;
    }
    for (q = 0; q < nnodes; q++) {
        size_t lo = q ? q - 1 : 0, hi = q + 1 < nnodes ? q + 1 : nnodes - 1;
        vec3 tg = v_norm(v_sub(nodes[hi].c, nodes[lo].c));
        nodes[q].n = v_perp(q ? nodes[q - 1].n : v3(0, 0, 1), tg);
    }

    /* Haustral folds every 8-12 mm, 2.5-5 mm high, none on the last 15 mm
     * at either end. */
    fm.ds = 0.05;
    fm.count = (size_t)ceil(length / fm.ds) + 1;
    fm.base = FOLD_TAENIA;
    fm.height = calloc(fm.count, sizeof *fm.height);
    if (fm.height == NULL)
        goto done;
    {
        double s = 15.0 + rng_range(&r, 0, 5);
        while (s < length - 15.0) {
            double h = rng_range(&r, 2.5, 5.0);
            double lo = s - 4 * FOLD_SIGMA, hi = s + 4 * FOLD_SIGMA, x;
            size_t a = (size_t)fmax(0.0, floor(lo / fm.ds));
            for (; a < fm.count && (x = a * fm.ds) <= hi; a++) {
                double v = h * exp(-(x - s) * (x - s) /
                                   (2 * FOLD_SIGMA * FOLD_SIGMA));
                if (v > fm.height[a])
                    fm.height[a] = (float)v;
            }
            if (h > fm.hmax)
                fm.hmax = h;
            s += rng_range(&r, 8.0, 12.0);
        }
    }

    pieces = malloc((nnodes - 1) * sizeof *pieces);
    if (pieces == NULL)
        goto done;
    for (q = 0; q + 1 < nnodes; q++) {
        piece_init(&pieces[q], &nodes[q], &nodes[q + 1], &fm);
        raster_piece(g, &pieces[q]);
    }

    /* Surrounding soft tissue: 40 HU plus a slow separable drift of up to
     * +-20 HU. */
    tab_x = malloc((size_t)g->n[0] * sizeof *tab_x);
    tab_x2 = malloc((size_t)g->n[0] * sizeof *tab_x2);
    tab_y = malloc((size_t)g->n[1] * sizeof *tab_y);
    tab_z = malloc((size_t)g->n[2] * sizeof *tab_z);
    if (tab_x == NULL || tab_x2 == NULL || tab_y == NULL || tab_z == NULL)
        goto done;
    for (c = 0; c < 4; c++)
        tph[c] = rng_range(&r, 0, 2 * PI);
    for (i = 0; i < g->n[0]; i++) {
        tab_x[i] = (float)sin(2 * PI * i * g->sp[0] / 71.0 + tph[0]);
        tab_x2[i] = (float)sin(2 * PI * i * g->sp[0] / 113.0 + tph[1]);
    }
    for (j = 0; j < g->n[1]; j++)
        tab_y[j] = (float)sin(2 * PI * j * g->sp[1] / 57.0 + tph[2]);
    for (k = 0; k < g->n[2]; k++)
        tab_z[k] = (float)sin(2 * PI * k * g->sp[2] / 43.0 + tph[3]);
    memset(&noise, 0, sizeof noise);
    noise.r = rng_make(seed, 7);
    for (k = 0; k < g->n[2]; k++) {
        for (j = 0; j < g->n[1]; j++) {
            size_t row = grid_index(g, 0, j, k);
            for (i = 0; i < g->n[0]; i++) {
                size_t idx = row + (size_t)i;
                double bg = HU_SOFT + 12.0 * tab_x[i] * tab_y[j] +
                            8.0 * tab_x2[i] * tab_z[k];
                g->hu[idx] = ct_value(&noise, mix_tube(g, idx, bg),
                                      NOISE_SIGMA);
            }
        }
    }

    /* Fly-through along the whole centreline, 25 mm in from either end. */
    if (tube_path(ph, curve, arc, ncurve, 25.0, v3(0, 0, 1), pieces,
                  nnodes - 1) != 0)
        goto done;
    rc = 0;
done:
    free(pieces);
    free(tab_x);
    free(tab_x2);
    free(tab_y);
    free(tab_z);
    free(fm.height);
    free(nodes);
    free(arc);
    free(curve);
    return rc;
}

/* ------------------------------------------------------------------- tube */

#define TUBE_R 15.5          /* lumen radius: 22 voxels of 0.703 mm */
#define TUBE_WALL 3.0
#define TUBE_PIECE 2.0       /* mm of centreline per rasterized piece */
#define TUBE_NOISE_SIGMA 12.0

/* Control polygon of the centreline (mm in the full-size volume, 179.3 x
 * 179.3 x 282 mm): a coil that rises from near the bottom face to near the
 * top one, circling the volume's axis one and a half times, about 460 mm
 * long. It turns by 60-75 degrees over 50 mm of arc and by 90-100 over 80
 * mm; its radius of curvature stays above 25 mm, more than the tube's
 * outer radius of 18.5 mm, so the inside of a bend has no crease. Inside
 * the convex hull of the jittered control points, the centreline stays at
 * least 31 mm from the side faces and 21 mm from the bottom and top ones,
 * and turns of the coil that are not neighbours along the curve stay more
 * than 60 mm apart (centre to centre). */
static const double tube_ctrl[][3] = {
    {100, 60, 24},  {60, 60, 45},   {35, 110, 75},  {55, 145, 110},
    {110, 130, 135}, {145, 80, 160}, {125, 35, 190}, {70, 45, 215},
    {50, 100, 240}, {80, 120, 258},
};

static int make_tube(phantom *ph, uint64_t seed, int small)
{
    enum { NCTRL = sizeof tube_ctrl / sizeof tube_ctrl[0] };
    enum { SUB = 400 };  /* curve samples per control span */
    grid *g = &ph->g;
    rng r = rng_make(seed, 4);
    vec3 ctrl[NCTRL + 4];
    vec3 *curve = NULL;
    double *arc = NULL;
    tube_node *nodes = NULL;
    piece *pieces = NULL;
    gauss noise;
    size_t ncurve, nnodes = 0, q, idx;
    int32_t c;
    int rc = -1;

    if (grid_init(g, 256, 256, 283, 0.703, 0.703, 1.0, small) != 0)
        goto done;

    /* Control points jittered by up to 3 mm, the ends tripled. */
    for (c = 0; c < NCTRL; c++) {
        double jx = rng_range(&r, -3, 3);
        double jy = rng_range(&r, -3, 3);
        double jz = rng_range(&r, -3, 3);
        ctrl[c + 2] = v3(tube_ctrl[c][0] + jx, tube_ctrl[c][1] + jy,
                         tube_ctrl[c][2] + jz);
    }
    ctrl[0] = ctrl[1] = ctrl[2];
    ctrl[NCTRL + 3] = ctrl[NCTRL + 2] = ctrl[NCTRL + 1];
    ncurve = bspline_curve(ctrl, NCTRL, SUB, &curve, &arc);
    if (ncurve == 0)
        goto done;

    /* One radius and wall all along; the end pieces' rounded ends close the
     * tube inside the volume. */
    nodes = curve_nodes(curve, arc, ncurve, TUBE_PIECE, &nnodes);
    pieces = nodes != NULL ? malloc((nnodes - 1) * sizeof *pieces) : NULL;
    if (pieces == NULL)
        goto done;
    for (q = 0; q < nnodes; q++) {
        nodes[q].r = TUBE_R;
        nodes[q].w = TUBE_WALL;
    }
    for (q = 0; q + 1 < nnodes; q++) {
        piece_init(&pieces[q], &nodes[q], &nodes[q + 1], NULL);
        raster_piece(g, &pieces[q]);
    }

    /* Fat around the wall. */
    memset(&noise, 0, sizeof noise);
    noise.r = rng_make(seed, 7);
    for (idx = 0; idx < g->count; idx++)
        g->hu[idx] = ct_value(&noise, mix_tube(g, idx, HU_FAT),
                              TUBE_NOISE_SIGMA);

    /* Fly-through along the whole centreline, 25 mm in from either end. */
    if (tube_path(ph, curve, arc, ncurve, 25.0, v3(0, -1, 0), pieces,
                  nnodes - 1) != 0)
        goto done;
    rc = 0;
done:
    free(pieces);
    free(nodes);
    free(arc);
    free(curve);
    return rc;
}

/* ----------------------------------------------------------------- output */

static const char *nrrd_type_name(int32_t type)
{
    switch (type) {
    case EC_U8:
        return "uchar";
    case EC_U16:
        return "ushort";
    case EC_I16:
        return "short";
    case EC_F32:
        return "float";
    default:
        return NULL;
    }
}

static int write_nrrd(const char *path, const grid *g)
{
    FILE *f = fopen(path, "wb");
    unsigned char *buf;
    size_t plane = (size_t)g->n[0] * (size_t)g->n[1], k, i;
    int ok = 1;

    if (f == NULL) {
        fprintf(stderr, "endocast-phantom: cannot create %s: %s\n", path,
                strerror(errno));
        return -1;
    }
    buf = malloc(plane * 2);
    if (buf == NULL) {
        fclose(f);
        fprintf(stderr, "endocast-phantom: out of memory\n");
        return -1;
    }
    if (fprintf(f,
                "NRRD0004\n"
                "type: %s\n"
                "dimension: 3\n"
                "space: left-posterior-superior\n"
                "sizes: %d %d %d\n"
                "space directions: (%.9g,0,0) (0,%.9g,0) (0,0,%.9g)\n"
                "kinds: domain domain domain\n"
                "endian: little\n"
                "encoding: raw\n"
                "space origin: (0,0,0)\n"
                "\n",
                nrrd_type_name(EC_I16), (int)g->n[0], (int)g->n[1],
                (int)g->n[2], g->sp[0], g->sp[1], g->sp[2]) < 0)
        ok = 0;
    for (k = 0; ok && k < (size_t)g->n[2]; k++) {
        const int16_t *src = g->hu + k * plane;
        for (i = 0; i < plane; i++) {
            uint16_t u = (uint16_t)src[i];
            buf[2 * i] = (unsigned char)(u & 0xFF);
            buf[2 * i + 1] = (unsigned char)(u >> 8);
        }
        if (fwrite(buf, 1, plane * 2, f) != plane * 2)
            ok = 0;
    }
    free(buf);
    if (fclose(f) != 0)
        ok = 0;
    if (!ok) {
        fprintf(stderr, "endocast-phantom: cannot write %s: %s\n", path,
                strerror(errno));
        return -1;
    }
    return 0;
}

static int write_path(const char *path, const char *name, uint64_t seed,
                      const camera *cams, int32_t n)
{
    FILE *f = fopen(path, "w");
    int32_t c;
    int ok = 1;
    if (f == NULL) {
        fprintf(stderr, "endocast-phantom: cannot create %s: %s\n", path,
                strerror(errno));
        return -1;
    }
    if (fprintf(f,
                "# endocast camera path: fly-through of the %s phantom "
                "(seed %llu), %d cameras\n"
                "# one camera a line: x y z dx dy dz ux uy uz\n"
                "# x y z: eye in world mm (origin + index * spacing), inside "
                "the air lumen on the centreline\n"
                "# dx dy dz: forward, the unit tangent of the centreline\n"
                "# ux uy uz: up, unit and perpendicular to forward, "
                "parallel-transported along the path\n",
                name, (unsigned long long)seed, (int)n) < 0)
        ok = 0;
    for (c = 0; ok && c < n; c++) {
        if (fprintf(f, "%.4f %.4f %.4f %.6f %.6f %.6f %.6f %.6f %.6f\n",
                    cams[c].eye.x, cams[c].eye.y, cams[c].eye.z,
                    cams[c].fwd.x, cams[c].fwd.y, cams[c].fwd.z,
                    cams[c].up.x, cams[c].up.y, cams[c].up.z) < 0)
            ok = 0;
    }
    if (fclose(f) != 0)
        ok = 0;
    if (!ok) {
        fprintf(stderr, "endocast-phantom: cannot write %s: %s\n", path,
                strerror(errno));
        return -1;
    }
    return 0;
}

/* Transfer functions: fully transparent to -600 HU (air, and lung
 * parenchyma with its noise), then a pinkish mucosa colour whose opacity
 * (per smallest voxel spacing) climbs through the partial-volume band to
 * 0.85 at the wall value. The colour is constant over the band and the
 * climb spans several samples of a half-voxel step, which keeps the
 * wood-grain rings of fixed-step sampling faint. */
static const double tf_bronchus[][5] = {
    {-1024, 0, 0, 0, 0},
    {-600, 0.95, 0.62, 0.58, 0},
    {-350, 0.95, 0.62, 0.58, 0.12},
    {-150, 0.95, 0.62, 0.58, 0.5},
    {40, 0.95, 0.62, 0.58, 0.85},
    {300, 0.98, 0.80, 0.75, 0.95},
    {3071, 1, 1, 1, 1},
};
static const double tf_colon[][5] = {
    {-1024, 0, 0, 0, 0},
    {-600, 0.96, 0.66, 0.54, 0},
    {-350, 0.96, 0.66, 0.54, 0.12},
    {-150, 0.96, 0.66, 0.54, 0.5},
    {40, 0.96, 0.66, 0.54, 0.85},
    {300, 0.98, 0.82, 0.74, 0.95},
    {3071, 1, 1, 1, 1},
};
static const double tf_tube[][5] = {
    {-1024, 0, 0, 0, 0},
    {-600, 0.93, 0.60, 0.60, 0},
    {-350, 0.93, 0.60, 0.60, 0.12},
    {-150, 0.93, 0.60, 0.60, 0.5},
    {40, 0.93, 0.60, 0.60, 0.85},
    {300, 0.97, 0.80, 0.78, 0.95},
    {3071, 1, 1, 1, 1},
};

static int write_tf(const char *path, const char *name,
                    const double (*nodes)[5], int32_t n)
{
    FILE *f = fopen(path, "w");
    int32_t i;
    int ok = 1;
    if (f == NULL) {
        fprintf(stderr, "endocast-phantom: cannot create %s: %s\n", path,
                strerror(errno));
        return -1;
    }
    if (fprintf(f,
                "# endocast transfer function for the %s phantom\n"
                "# one node a line: value r g b a (value in HU, strictly "
                "ascending)\n"
                "# r g b: colour in [0,1], not premultiplied; a: opacity per "
                "smallest voxel spacing\n"
                "# air (-1000) and lung parenchyma (-850) are transparent; "
                "the wall (+40) is nearly opaque\n",
                name) < 0)
        ok = 0;
    for (i = 0; ok && i < n; i++)
        if (fprintf(f, "%g %g %g %g %g\n", nodes[i][0], nodes[i][1],
                    nodes[i][2], nodes[i][3], nodes[i][4]) < 0)
            ok = 0;
    if (fclose(f) != 0)
        ok = 0;
    if (!ok) {
        fprintf(stderr, "endocast-phantom: cannot write %s: %s\n", path,
                strerror(errno));
        return -1;
    }
    return 0;
}

/* ------------------------------------------------------------------- main */

static int make_dir(const char *path)
{
#if defined(_WIN32)
    return _mkdir(path);
#else
    return mkdir(path, 0777);
#endif
}

/* mkdir -p: creates every missing component of dir. */
static int make_dirs(const char *dir)
{
    size_t len = strlen(dir), i;
    char *p = malloc(len + 1);
    int rc = 0;
    if (p == NULL)
        return -1;
    memcpy(p, dir, len + 1);
    for (i = 1; i <= len && rc == 0; i++) {
        if (p[i] == '/' || p[i] == '\\' || p[i] == '\0') {
            char save = p[i];
            p[i] = '\0';
            if (make_dir(p) != 0 && errno != EEXIST) {
                fprintf(stderr, "endocast-phantom: cannot create %s: %s\n",
                        p, strerror(errno));
                rc = -1;
            }
            p[i] = save;
        }
    }
    free(p);
    return rc;
}

static char *join_path(const char *dir, const char *name, const char *ext)
{
    size_t n = strlen(dir) + strlen(name) + strlen(ext) + 3;
    char *p = malloc(n);
    if (p != NULL) {
        size_t dl = strlen(dir);
        int sep = dl > 0 && dir[dl - 1] != '/';
        snprintf(p, n, "%s%s%s.%s", dir, sep ? "/" : "", name, ext);
    }
    return p;
}

static double now_seconds(void)
{
#if defined(_WIN32)
    return (double)clock() / CLOCKS_PER_SEC;
#else
    struct timespec ts;
    if (clock_gettime(CLOCK_MONOTONIC, &ts) != 0)
        return (double)clock() / CLOCKS_PER_SEC;
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
#endif
}

/* The phantoms by name, with their builder and transfer function. */
typedef struct phantom_kind {
    const char *name;
    int (*make)(phantom *ph, uint64_t seed, int small);
    const double (*tf)[5];
    int32_t tf_nodes;
} phantom_kind;

#define TF_NODES(t) ((int32_t)(sizeof(t) / sizeof((t)[0])))

static const phantom_kind kinds[] = {
    {"bronchus", make_bronchus, tf_bronchus, TF_NODES(tf_bronchus)},
    {"colon", make_colon, tf_colon, TF_NODES(tf_colon)},
    {"tube", make_tube, tf_tube, TF_NODES(tf_tube)},
};

static void usage(FILE *f)
{
    fprintf(f,
            "usage: endocast-phantom bronchus|colon|tube OUTDIR [--seed N] "
            "[--small]\n"
            "  writes OUTDIR/NAME.nrrd (int16 HU volume), OUTDIR/NAME.path\n"
            "  (40-camera fly-through) and OUTDIR/NAME.tf (transfer "
            "function)\n"
            "  bronchus   256x256x283, 0.703x0.703x1.0 mm: an airway tree\n"
            "  colon      512x512x127, 0.553x0.553x1.0 mm: a colon with "
            "folds\n"
            "  tube       256x256x283, 0.703x0.703x1.0 mm: a coiled tube "
            "whose\n"
            "             lumen turns by 60-75 degrees over 50 mm\n"
            "  --seed N   noise and anatomy variation (default 1)\n"
            "  --small    half resolution on every axis, doubled spacing\n");
}

static int parse_seed(const char *s, uint64_t *out)
{
    char *end;
    unsigned long long v;
    if (s == NULL || *s == '\0' || *s == '-')
        return -1;
    errno = 0;
    v = strtoull(s, &end, 0);
    if (errno != 0 || *end != '\0')
        return -1;
    *out = (uint64_t)v;
    return 0;
}

int main(int argc, char **argv)
{
    const char *name = NULL, *outdir = NULL;
    const phantom_kind *kind = NULL;
    uint64_t seed = 1;
    int small = 0, a, rc = 1, bad;
    size_t q;
    char *vol_path = NULL, *path_path = NULL, *tf_path = NULL;
    phantom *ph = NULL;
    double t0 = now_seconds();

    for (a = 1; a < argc; a++) {
        const char *s = argv[a];
        if (strcmp(s, "--help") == 0 || strcmp(s, "-h") == 0) {
            usage(stdout);
            return 0;
        } else if (strcmp(s, "--small") == 0) {
            small = 1;
        } else if (strcmp(s, "--seed") == 0 || strncmp(s, "--seed=", 7) == 0) {
            const char *v = s[6] == '=' ? s + 7
                                        : (a + 1 < argc ? argv[++a] : NULL);
            if (parse_seed(v, &seed) != 0) {
                fprintf(stderr, "endocast-phantom: bad --seed value '%s'\n",
                        v ? v : "");
                usage(stderr);
                return 2;
            }
        } else if (s[0] == '-' && s[1] != '\0') {
            fprintf(stderr, "endocast-phantom: unknown option '%s'\n", s);
            usage(stderr);
            return 2;
        } else if (name == NULL) {
            name = s;
        } else if (outdir == NULL) {
            outdir = s;
        } else {
            fprintf(stderr, "endocast-phantom: unexpected argument '%s'\n", s);
            usage(stderr);
            return 2;
        }
    }
    if (name == NULL || outdir == NULL || *outdir == '\0') {
        usage(stderr);
        return 2;
    }
    for (q = 0; q < sizeof kinds / sizeof kinds[0]; q++)
        if (strcmp(name, kinds[q].name) == 0)
            kind = &kinds[q];
    if (kind == NULL) {
        fprintf(stderr, "endocast-phantom: unknown phantom '%s' (bronchus, "
                        "colon or tube)\n", name);
        usage(stderr);
        return 2;
    }

    if (make_dirs(outdir) != 0)
        return 1;
    vol_path = join_path(outdir, name, "nrrd");
    path_path = join_path(outdir, name, "path");
    tf_path = join_path(outdir, name, "tf");
    ph = calloc(1, sizeof *ph);
    if (vol_path == NULL || path_path == NULL || tf_path == NULL ||
        ph == NULL) {
        fprintf(stderr, "endocast-phantom: out of memory\n");
        goto done;
    }

    if (kind->make(ph, seed, small) != 0) {
        fprintf(stderr, "endocast-phantom: cannot build the %s phantom (out "
                        "of memory?)\n", name);
        goto done;
    }
    bad = check_path(name, &ph->g, ph->cams, ph->clear, PATH_CAMERAS);
    if (bad)
        fprintf(stderr, "endocast-phantom: warning: %d of %d cameras of the "
                        "%s path are not clear inside the lumen\n",
                bad, PATH_CAMERAS, name);
    if (write_nrrd(vol_path, &ph->g) != 0 ||
        write_path(path_path, name, seed, ph->cams, PATH_CAMERAS) != 0)
        goto done;
    if (write_tf(tf_path, name, kind->tf, kind->tf_nodes) != 0)
        goto done;

    printf("endocast-phantom: %s %dx%dx%d int16, spacing %gx%gx%g mm, seed "
           "%llu -> %s %s (%d cameras) %s in %.2f s\n",
           name, (int)ph->g.n[0], (int)ph->g.n[1], (int)ph->g.n[2],
           ph->g.sp[0], ph->g.sp[1], ph->g.sp[2], (unsigned long long)seed,
           vol_path, path_path, PATH_CAMERAS, tf_path, now_seconds() - t0);
    rc = 0;
done:
    if (ph != NULL)
        grid_free(&ph->g);
    free(ph);
    free(vol_path);
    free(path_path);
    free(tf_path);
    return rc;
}
