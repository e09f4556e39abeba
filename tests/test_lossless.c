/* SPDX-License-Identifier: MIT */
/*
 * Lossless property test: on many random scenes (volume sizes, spacings,
 * scalar types, contents including adversarial one-voxel features placed
 * between the coarse progressive rays, transfer functions with empty
 * ranges, sharp steps and narrow bands, cameras inside, outside, far away
 * and exactly on faces, all settings) every lossless method (block, ideal,
 * progressive, distance) must give the brute-force RGBA and depth images bit for bit,
 * and every method must have S <= Z wherever Z is finite. The published
 * rule (progressive_paper) may differ: its differing pixels are counted
 * and printed, not asserted. A share of the cases is rendered again with
 * the speed/accuracy settings (nearest interpolation, double precision,
 * shading off, alpha-only and depth-only renderers): the same must hold,
 * and the alpha-only A and the depth-only Z must be those of the full
 * render with the same settings.
 *
 * EC_LOSSLESS_CASES=n   number of random cases (default 3000)
 * EC_LOSSLESS_SEED=s    base seed (default fixed)
 * EC_LOSSLESS_ONLY=i    run only case i (to reproduce a failure)
 * EC_LOSSLESS_VERBOSE=1 print every case's parameters
 * EC_DATA_DIR=dir       where chest_ct_512x512x141.nrrd lives (default:
 *                       ../shared/data relative to the repository)
 */
#include "ec_test.h"
#include "ec_io.h"
#include <float.h>

/* ---------------------------------------------------------------- PRNG */

typedef struct rng {
    uint64_t s;
} rng;

static uint64_t splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static uint64_t rn(rng *r) { return splitmix64(&r->s); }
static double ru(rng *r) { return (double)(rn(r) >> 11) / 9007199254740992.0; }
static int32_t ri(rng *r, int32_t lo, int32_t hi) /* inclusive */
{
    return lo + (int32_t)(rn(r) % (uint64_t)(hi - lo + 1));
}
static float rf(rng *r, double lo, double hi) { return (float)(lo + (hi - lo) * ru(r)); }
static int rp(rng *r, double p) { return ru(r) < p; }
static double rlog(rng *r, double lo, double hi) { return lo * pow(hi / lo, ru(r)); }

/* ---------------------------------------------------------- case model */

enum {
    C_BLOBS, C_NOISE, C_EMPTY, C_FULL, C_POINTS, C_SHEETS, C_TUBES, C_MIXED,
    C_BETWEEN, C_TINY, C_COUNT
};
static const char *const content_names[C_COUNT] = {
    "blobs", "noise", "empty", "full", "points", "sheets", "tubes", "mixed",
    "between-rays", "denormal"};

enum { T_RANDOM, T_STEP, T_BAND, T_OPAQUE, T_ZERO, T_TABLE, T_COUNT };
static const char *const tf_names[T_COUNT] = {"random", "step", "band",
                                              "opaque", "zero", "table"};

enum { E_INSIDE, E_NEAR, E_FAR, E_FACE, E_EDGE, E_GRID, E_COUNT };
static const char *const eye_names[E_COUNT] = {"inside", "near", "far", "face",
                                               "edge/corner", "grid-plane"};

#define MAX_NODES 8

typedef struct lcase {
    int32_t index;
    uint64_t seed;
    int32_t n[3], type;
    float sp[3], org[3];
    double vmin, vmax; /* content value domain */
    int32_t content;
    int32_t tfkind, tf_m, n_nodes;
    float nodes[5 * MAX_NODES];
    float *table; /* T_TABLE: m*4 */
    float tlo, thi, lref;
    int32_t eyekind;
    ec_camera cam;
    int32_t w, h, ns, leaf, threads;
    ec_settings st;
    int32_t rerender; /* 0 none, 1 second camera, 2 new tf, 3 new step */
    int32_t variant;  /* 1: also a renderer with one method and RGBA only */
    ec_camera cam2;
    float step2;
    int32_t knob;     /* 1: also rendered with the knob settings below */
    int32_t knob_interp, knob_prec, knob_shade, knob_out;
} lcase;

static size_t type_size(int32_t t)
{
    return t == EC_U8 ? 1 : t == EC_F32 ? 4 : 2;
}

static const char *type_name(int32_t t)
{
    return t == EC_U8 ? "u8" : t == EC_U16 ? "u16" : t == EC_I16 ? "i16" : "f32";
}

static void print_case(const lcase *c)
{
    int32_t i;
    print_message("case %d (seed 0x%016llx): reproduce with EC_LOSSLESS_ONLY=%d\n",
                  (int)c->index, (unsigned long long)c->seed, (int)c->index);
    print_message("  volume %dx%dx%d %s spacing (%.9g %.9g %.9g) origin (%.9g %.9g %.9g)"
                  " content %s range [%.9g, %.9g]\n",
                  (int)c->n[0], (int)c->n[1], (int)c->n[2], type_name(c->type),
                  (double)c->sp[0], (double)c->sp[1], (double)c->sp[2],
                  (double)c->org[0], (double)c->org[1], (double)c->org[2],
                  content_names[c->content], c->vmin, c->vmax);
    print_message("  tf %s m %d l_ref %.9g", tf_names[c->tfkind], (int)c->tf_m,
                  (double)c->lref);
    if (c->tfkind == T_TABLE) {
        print_message(" lo %.9g hi %.9g\n", (double)c->tlo, (double)c->thi);
    } else {
        print_message(" nodes:");
        for (i = 0; i < c->n_nodes; i++)
            print_message(" [%.9g %.3g %.3g %.3g %.9g]", (double)c->nodes[5 * i],
                          (double)c->nodes[5 * i + 1], (double)c->nodes[5 * i + 2],
                          (double)c->nodes[5 * i + 3], (double)c->nodes[5 * i + 4]);
        print_message("\n");
    }
    print_message("  eye %s (%.9g %.9g %.9g) forward (%.9g %.9g %.9g) up (%.9g %.9g %.9g)"
                  " fov %.9g\n",
                  eye_names[c->eyekind], (double)c->cam.eye[0], (double)c->cam.eye[1],
                  (double)c->cam.eye[2], (double)c->cam.forward[0],
                  (double)c->cam.forward[1], (double)c->cam.forward[2],
                  (double)c->cam.up[0], (double)c->cam.up[1], (double)c->cam.up[2],
                  (double)c->cam.fov_deg);
    if (c->knob)
        print_message("  knobs: interp %d precision %d shade %d outputs %d\n",
                      (int)c->knob_interp, (int)c->knob_prec, (int)c->knob_shade,
                      (int)c->knob_out);
    print_message("  image %dx%d ns %d leaf %d threads %d step %.9g eps %.9g t_max %.9g"
                  " shade %d (%.3g %.3g %.3g %.3g %.3g %.3g) rerender %d variant %d\n",
                  (int)c->w, (int)c->h, (int)c->ns, (int)c->leaf, (int)c->threads,
                  (double)c->st.step, (double)c->st.ert_eps, (double)c->st.t_max,
                  (int)c->st.shade, (double)c->st.ka, (double)c->st.kd,
                  (double)c->st.ks, (double)c->st.shininess, (double)c->st.k1,
                  (double)c->st.k2, (int)c->rerender, (int)c->variant);
    print_message("  gradient %s\n", ec_gradient_name(c->st.gradient));
}

/* Piecewise-linear node opacity (for choosing background/feature values). */
static double node_alpha(const lcase *c, double v)
{
    int32_t i, n = c->n_nodes;
    const float *N = c->nodes;
    if (v <= N[0]) return N[4];
    if (v >= N[5 * (n - 1)]) return N[5 * (n - 1) + 4];
    for (i = 0; i + 1 < n; i++)
        if (v >= N[5 * i] && v <= N[5 * (i + 1)]) {
            double w = (v - N[5 * i]) / ((double)N[5 * (i + 1)] - N[5 * i]);
            return (1 - w) * N[5 * i + 4] + w * N[5 * (i + 1) + 4];
        }
    return 0;
}

static double quantize(const lcase *c, double v)
{
    if (v < c->vmin) v = c->vmin;
    if (v > c->vmax) v = c->vmax;
    if (c->type != EC_F32) v = floor(v + 0.5);
    return (double)(float)v;
}

/* A content value whose TF opacity is (want_zero ? zero : non-zero), best
 * effort over a few tries. */
static double pick_value(rng *r, const lcase *c, int want_zero)
{
    int tries;
    double v = c->vmin;
    for (tries = 0; tries < 40; tries++) {
        double a;
        if (c->tfkind != T_TABLE && rp(r, 0.5)) {
            /* near a node */
            int32_t i = ri(r, 0, c->n_nodes - 1);
            v = c->nodes[5 * i] + (ru(r) - 0.5) * 0.1 * (c->vmax - c->vmin);
        } else {
            v = c->vmin + ru(r) * (c->vmax - c->vmin);
        }
        v = quantize(c, v);
        if (c->tfkind == T_TABLE) {
            double x = (v - c->tlo) / ((double)c->thi - c->tlo) * (c->tf_m - 1);
            int32_t m;
            if (x < 0) x = 0;
            if (x > c->tf_m - 1) x = c->tf_m - 1;
            m = (int32_t)x;
            if (m > c->tf_m - 2) m = c->tf_m - 2;
            a = c->table[4 * m + 3] + c->table[4 * m + 7];
        } else {
            a = node_alpha(c, v);
        }
        if ((a == 0) == (want_zero != 0)) return v;
    }
    return v;
}

/* -------------------------------------------------------------- camera */


static void box_world(const lcase *c, double lo[3], double hi[3])
{
    int a;
    for (a = 0; a < 3; a++) {
        lo[a] = c->org[a];
        hi[a] = c->org[a] + (double)(c->n[a] - 1) * c->sp[a];
    }
}

static void random_unit(rng *r, float v[3])
{
    double x, y, z, l;
    do {
        x = ru(r) * 2 - 1;
        y = ru(r) * 2 - 1;
        z = ru(r) * 2 - 1;
        l = x * x + y * y + z * z;
    } while (l > 1 || l < 1e-4);
    l = sqrt(l);
    v[0] = (float)(x / l);
    v[1] = (float)(y / l);
    v[2] = (float)(z / l);
}

static void random_axis(rng *r, float v[3])
{
    int a = ri(r, 0, 2);
    v[0] = v[1] = v[2] = 0.0f;
    v[a] = rp(r, 0.5) ? 1.0f : -1.0f;
}

static void gen_camera(rng *r, lcase *c, ec_camera *cam, int32_t *kind)
{
    double lo[3], hi[3], ctr[3], diag = 0;
    int a;
    float f[3], up[3], x[3];
    box_world(c, lo, hi);
    for (a = 0; a < 3; a++) {
        ctr[a] = 0.5 * (lo[a] + hi[a]);
        diag += (hi[a] - lo[a]) * (hi[a] - lo[a]);
    }
    diag = sqrt(diag);
    *kind = ri(r, 0, E_COUNT - 1);
    switch (*kind) {
    case E_INSIDE:
        for (a = 0; a < 3; a++) cam->eye[a] = (float)(lo[a] + ru(r) * (hi[a] - lo[a]));
        break;
    case E_NEAR:
        for (a = 0; a < 3; a++) {
            double ext = hi[a] - lo[a];
            cam->eye[a] = (float)(lo[a] - 0.5 * ext - 1 + ru(r) * (2 * ext + 2));
        }
        break;
    case E_FAR: {
        float dir[3];
        double dist = diag * rf(r, 2.0, 6.0) + 5.0;
        random_unit(r, dir);
        for (a = 0; a < 3; a++) cam->eye[a] = (float)(ctr[a] + dist * dir[a]);
        break;
    }
    case E_FACE:
    case E_EDGE: {
        int nf = *kind == E_FACE ? 1 : ri(r, 2, 3), i;
        for (a = 0; a < 3; a++) cam->eye[a] = (float)(lo[a] + ru(r) * (hi[a] - lo[a]));
        for (i = 0; i < nf; i++) {
            a = ri(r, 0, 2);
            cam->eye[a] = rp(r, 0.5) ? c->org[a] : c->org[a] + (float)(c->n[a] - 1) * c->sp[a];
        }
        break;
    }
    default: /* eye on voxel planes */
        for (a = 0; a < 3; a++)
            cam->eye[a] = c->org[a] + (float)ri(r, 0, c->n[a] - 1) * c->sp[a];
        if (rp(r, 0.5)) {
            a = ri(r, 0, 2);
            cam->eye[a] += 0.5f * c->sp[a];
        }
        break;
    }
    /* forward */
    {
        double p = ru(r);
        if (p < 0.6 || *kind == E_FAR) {
            double tgt[3];
            double len = 0;
            for (a = 0; a < 3; a++) {
                tgt[a] = lo[a] + ru(r) * (hi[a] - lo[a]);
                f[a] = (float)(tgt[a] - cam->eye[a]);
                len += (double)f[a] * f[a];
            }
            if (len < 1e-6) random_unit(r, f);
        } else if (p < 0.8) {
            random_axis(r, f);
        } else {
            random_unit(r, f);
        }
    }
    /* up: random or an axis, not (nearly) parallel to forward */
    for (;;) {
        double fl, ul, xl;
        if (rp(r, 0.4))
            random_axis(r, up);
        else
            random_unit(r, up);
        cross3(f, up, x);
        fl = sqrt((double)f[0] * f[0] + (double)f[1] * f[1] + (double)f[2] * f[2]);
        ul = sqrt((double)up[0] * up[0] + (double)up[1] * up[1] + (double)up[2] * up[2]);
        xl = sqrt((double)x[0] * x[0] + (double)x[1] * x[1] + (double)x[2] * x[2]);
        if (xl > 0.05 * fl * ul) break;
    }
    memcpy(cam->forward, f, sizeof f);
    memcpy(cam->up, up, sizeof up);
    {
        double p = ru(r);
        cam->fov_deg = p < 0.05 ? 1.0f : p < 0.1 ? 170.0f : rf(r, 1.0, 170.0);
    }
}

/* --------------------------------------------------------------- TF */

static void gen_tf(rng *r, lcase *c)
{
    double span = c->vmax - c->vmin;
    double lo = c->vmin, hi = c->vmax;
    int32_t i;
    float *N = c->nodes;
    /* TF range: the content range, or narrower, or wider */
    if (rp(r, 0.3)) {
        double a = lo + ru(r) * 0.5 * span, b = hi - ru(r) * 0.5 * span;
        if (b > a) {
            lo = a;
            hi = b;
        }
    } else if (rp(r, 0.2)) {
        lo -= ru(r) * span;
        hi += ru(r) * span;
    }
    if (c->type != EC_F32) {
        lo = floor(lo);
        hi = ceil(hi);
        if (hi <= lo) hi = lo + 1;
    }
    {
        double p = ru(r);
        c->tf_m = p < 0.15 ? 2 : p < 0.3 ? ri(r, 3, 20) : p < 0.5 ? 256 :
                  p < 0.7 ? ri(r, 21, 1024) : 4096;
    }
    c->lref = rp(r, 0.8) ? 0.0f : rf(r, 0.2, 5.0);
    c->tfkind = ri(r, 0, T_COUNT - 1);
    if (c->content == C_TINY && c->tfkind == T_TABLE) c->tfkind = T_RANDOM;
    for (i = 0; i < 5 * MAX_NODES; i++) N[i] = 0.0f;
    switch (c->tfkind) {
    case T_RANDOM:
    case T_OPAQUE:
    case T_ZERO: {
        int32_t n = ri(r, 2, MAX_NODES);
        double vals[MAX_NODES];
        for (i = 0; i < n; i++) vals[i] = lo + ru(r) * (hi - lo);
        vals[0] = lo;
        vals[n - 1] = hi;
        /* sort */
        {
            int32_t a, b;
            for (a = 1; a < n; a++)
                for (b = a; b > 0 && vals[b] < vals[b - 1]; b--) {
                    double t = vals[b];
                    vals[b] = vals[b - 1];
                    vals[b - 1] = t;
                }
        }
        c->n_nodes = 0;
        for (i = 0; i < n; i++) {
            float v = (float)vals[i];
            if (c->type != EC_F32 && rp(r, 0.7)) v = (float)floor(vals[i] + 0.5);
            if (c->n_nodes > 0 && !(v > N[5 * (c->n_nodes - 1)])) continue;
            N[5 * c->n_nodes] = v;
            N[5 * c->n_nodes + 1] = rf(r, 0, 1);
            N[5 * c->n_nodes + 2] = rf(r, 0, 1);
            N[5 * c->n_nodes + 3] = rf(r, 0, 1);
            if (c->tfkind == T_ZERO)
                N[5 * c->n_nodes + 4] = 0.0f;
            else if (c->tfkind == T_OPAQUE)
                N[5 * c->n_nodes + 4] = rp(r, 0.3) ? 1.0f : rf(r, 0.01, 1.0);
            else
                N[5 * c->n_nodes + 4] = rp(r, 0.5) ? 0.0f : rp(r, 0.2) ? 1.0f :
                                        rp(r, 0.1) ? rf(r, 1e-7, 1e-5) : rf(r, 0, 1);
            c->n_nodes++;
        }
        if (c->n_nodes < 2) {
            N[0] = (float)lo;
            N[5] = (float)hi;
            if (!(N[5] > N[0])) N[5] = nextafterf(N[0], INFINITY);
            N[4] = 0.0f;
            N[9] = c->tfkind == T_ZERO ? 0.0f : 0.7f;
            c->n_nodes = 2;
        }
        break;
    }
    case T_STEP: {
        /* opacity 0 up to s, then a jump to a within (almost) no scalar */
        double s = lo + (0.1 + 0.8 * ru(r)) * (hi - lo);
        float sv = (float)s, sv2;
        float a = rp(r, 0.5) ? 1.0f : rf(r, 0.05, 1.0);
        int up = rp(r, 0.5); /* rising or falling step */
        if (c->type != EC_F32) sv = (float)floor(s) + 0.5f * (float)ri(r, 0, 1);
        sv2 = rp(r, 0.5) ? nextafterf(sv, INFINITY) : sv + (float)(1e-3 * (hi - lo));
        if (!(sv2 > sv)) sv2 = nextafterf(sv, INFINITY);
        N[0] = (float)lo;
        N[5] = sv;
        N[10] = sv2;
        N[15] = (float)hi;
        if (!(N[5] > N[0])) N[0] = N[5] - 1.0f;
        if (!(N[15] > N[10])) N[15] = N[10] + 1.0f;
        for (i = 0; i < 4; i++) {
            N[5 * i + 1] = rf(r, 0, 1);
            N[5 * i + 2] = rf(r, 0, 1);
            N[5 * i + 3] = rf(r, 0, 1);
            N[5 * i + 4] = ((i >= 2) == up) ? a : 0.0f;
        }
        c->n_nodes = 4;
        break;
    }
    default: { /* T_BAND and T_TABLE's fallback */
        double ctr = lo + (0.05 + 0.9 * ru(r)) * (hi - lo);
        double wdt = (hi - lo) * rlog(r, 1e-5, 0.05);
        float b0, b1, bc;
        if (c->type != EC_F32) {
            ctr = floor(ctr + 0.5);
            wdt = floor(wdt) + ri(r, 0, 3);
        }
        b0 = (float)(ctr - wdt);
        bc = (float)ctr;
        b1 = (float)(ctr + wdt);
        if (!(bc > b0)) b0 = nextafterf(bc, -INFINITY);
        if (!(b1 > bc)) b1 = nextafterf(bc, INFINITY);
        N[0] = (float)lo;
        N[5] = b0;
        N[10] = bc;
        N[15] = b1;
        N[20] = (float)hi;
        if (!(N[5] > N[0])) N[0] = N[5] - 1.0f;
        if (!(N[20] > N[15])) N[20] = N[15] + 1.0f;
        for (i = 0; i < 5; i++) {
            N[5 * i + 1] = rf(r, 0, 1);
            N[5 * i + 2] = rf(r, 0, 1);
            N[5 * i + 3] = rf(r, 0, 1);
            N[5 * i + 4] = i == 2 ? (rp(r, 0.5) ? 1.0f : rf(r, 0.01, 1)) : 0.0f;
        }
        c->n_nodes = 5;
        break;
    }
    }
    if (c->tfkind == T_TABLE) {
        int32_t m = ri(r, 2, 64);
        c->tf_m = m;
        c->table = malloc(sizeof(float) * 4 * (size_t)m);
        assert_non_null(c->table);
        for (i = 0; i < m; i++) {
            c->table[4 * i + 0] = rf(r, 0, 2);
            c->table[4 * i + 1] = rf(r, 0, 1);
            c->table[4 * i + 2] = rf(r, 0, 1);
            c->table[4 * i + 3] = rp(r, 0.6) ? 0.0f : rp(r, 0.2) ? 1.0f : rf(r, 0, 1);
        }
        c->tlo = (float)lo;
        c->thi = (float)hi;
        if (!(c->thi > c->tlo)) c->thi = c->tlo + 1.0f;
    }
}

static ec_status make_tf(ec_ctx *ctx, const lcase *c, ec_tf **tf)
{
    if (c->tfkind == T_TABLE)
        return ec_tf_create(ctx, c->table, c->tf_m, c->tlo, c->thi, c->lref, tf);
    return ec_tf_create_from_nodes(ctx, c->nodes, c->n_nodes, c->tf_m, c->lref, tf);
}

/* ------------------------------------------------------------ content */

static size_t vidx(const lcase *c, int32_t i, int32_t j, int32_t k)
{
    return (size_t)i + (size_t)c->n[0] * ((size_t)j + (size_t)c->n[1] * k);
}

static void put(const lcase *c, double *v, int32_t i, int32_t j, int32_t k, double val)
{
    if (i < 0 || j < 0 || k < 0 || i >= c->n[0] || j >= c->n[1] || k >= c->n[2]) return;
    v[vidx(c, i, j, k)] = val;
}

/* A one-voxel tube (voxels within half a voxel of the line through p with
 * direction dir, in voxel coordinates). */
static void tube(const lcase *c, double *v, const double p[3], const float dir[3], double val)
{
    int32_t i, j, k;
    for (k = 0; k < c->n[2]; k++)
        for (j = 0; j < c->n[1]; j++)
            for (i = 0; i < c->n[0]; i++) {
                double q[3], t, d2 = 0;
                int a;
                q[0] = i - p[0];
                q[1] = j - p[1];
                q[2] = k - p[2];
                t = q[0] * dir[0] + q[1] * dir[1] + q[2] * dir[2];
                for (a = 0; a < 3; a++) {
                    double e = q[a] - t * dir[a];
                    d2 += e * e;
                }
                if (d2 <= 0.25) v[vidx(c, i, j, k)] = val;
            }
}

static void sheet(const lcase *c, double *v, int axis, int32_t at, double val)
{
    int32_t i, j, k;
    for (k = 0; k < c->n[2]; k++)
        for (j = 0; j < c->n[1]; j++)
            for (i = 0; i < c->n[0]; i++) {
                int32_t q = axis == 0 ? i : axis == 1 ? j : k;
                if (q == at) v[vidx(c, i, j, k)] = val;
            }
}

/* A voxel on the ray of a pixel that the coarse progressive lattice does
 * not cast (when there is one), at a random depth inside the volume. */
static int between_ray_voxel(rng *r, const lcase *c, int32_t out[3])
{
    rcam cm;
    float d[3];
    int32_t x, y, tries, a;
    double lo[3], hi[3];
    box_world(c, lo, hi);
    rcam_init(&cm, &c->cam, c->w, c->h);
    for (tries = 0; tries < 20; tries++) {
        double t0 = 0, t1 = 1e30, t;
        x = ri(r, 0, c->w - 1);
        y = ri(r, 0, c->h - 1);
        if ((c->w > 1 || c->h > 1) && c->ns > 1 && x % c->ns == 0 && y % c->ns == 0) {
            if (c->w > 1) x = (x / c->ns) * c->ns + ri(r, 1, c->ns - 1);
            else y = (y / c->ns) * c->ns + ri(r, 1, c->ns - 1);
            if (x >= c->w || y >= c->h) continue;
        }
        rcam_dir(&cm, x, y, d);
        for (a = 0; a < 3; a++) {
            if (fabs(d[a]) < 1e-12) {
                if (c->cam.eye[a] < lo[a] || c->cam.eye[a] > hi[a]) t1 = -1;
                continue;
            }
            {
                double ta = (lo[a] - c->cam.eye[a]) / d[a], tb = (hi[a] - c->cam.eye[a]) / d[a];
                if (ta > tb) {
                    double s = ta;
                    ta = tb;
                    tb = s;
                }
                if (ta > t0) t0 = ta;
                if (tb < t1) t1 = tb;
            }
        }
        if (t1 < t0) continue;
        t = t0 + ru(r) * (t1 - t0);
        if (c->st.t_max > 0 && t > c->st.t_max) t = t0 + ru(r) * (c->st.t_max - t0);
        for (a = 0; a < 3; a++) {
            double u = (c->cam.eye[a] + t * d[a] - c->org[a]) / c->sp[a];
            int32_t q = (int32_t)floor(u + 0.5);
            if (q < 0) q = 0;
            if (q > c->n[a] - 1) q = c->n[a] - 1;
            out[a] = q;
        }
        return 1;
    }
    return 0;
}

static void add_tubes(rng *r, const lcase *c, double *v)
{
    int32_t i, cnt = ri(r, 1, 3);
    for (i = 0; i < cnt; i++) {
        double p[3];
        float dir[3];
        p[0] = ru(r) * (c->n[0] - 1);
        p[1] = ru(r) * (c->n[1] - 1);
        p[2] = ru(r) * (c->n[2] - 1);
        if (rp(r, 0.3)) random_axis(r, dir); else random_unit(r, dir);
        tube(c, v, p, dir, pick_value(r, c, 0));
    }
}

static void add_points(rng *r, const lcase *c, double *v)
{
    int32_t i, cnt = ri(r, 1, 6);
    for (i = 0; i < cnt; i++)
        put(c, v, ri(r, 0, c->n[0] - 1), ri(r, 0, c->n[1] - 1), ri(r, 0, c->n[2] - 1),
            pick_value(r, c, 0));
}

static void gen_content(rng *r, lcase *c, double *v)
{
    size_t nv = (size_t)c->n[0] * c->n[1] * c->n[2], q;
    double bg = pick_value(r, c, 1);
    int32_t i, j, k, cnt;
    for (q = 0; q < nv; q++) v[q] = bg;
    switch (c->content) {
    case C_EMPTY:
        break;
    case C_FULL: {
        double fv = pick_value(r, c, 0);
        for (q = 0; q < nv; q++) v[q] = fv;
        break;
    }
    case C_NOISE: {
        double a = c->vmin + ru(r) * (c->vmax - c->vmin), b = c->vmin + ru(r) * (c->vmax - c->vmin);
        if (rp(r, 0.5)) {
            a = c->vmin;
            b = c->vmax;
        }
        for (q = 0; q < nv; q++)
            v[q] = rp(r, 0.3) ? bg : quantize(c, a + ru(r) * (b - a));
        break;
    }
    case C_BLOBS:
    case C_MIXED: {
        int32_t nb = ri(r, 1, 5), b;
        double cx[5], cy[5], cz[5], rad[5], amp[5];
        for (b = 0; b < nb; b++) {
            cx[b] = ru(r) * (c->n[0] - 1);
            cy[b] = ru(r) * (c->n[1] - 1);
            cz[b] = ru(r) * (c->n[2] - 1);
            rad[b] = 0.5 + ru(r) * 0.4 * (c->n[0] + c->n[1] + c->n[2]) / 3.0;
            amp[b] = pick_value(r, c, 0) - bg;
        }
        for (k = 0; k < c->n[2]; k++)
            for (j = 0; j < c->n[1]; j++)
                for (i = 0; i < c->n[0]; i++) {
                    double s = bg;
                    for (b = 0; b < nb; b++) {
                        double dx = i - cx[b], dy = j - cy[b], dz = k - cz[b];
                        s += amp[b] * exp(-(dx * dx + dy * dy + dz * dz) / (rad[b] * rad[b]));
                    }
                    v[vidx(c, i, j, k)] = quantize(c, s);
                }
        if (c->content == C_BLOBS) break;
        add_tubes(r, c, v);
        add_points(r, c, v);
        break;
    }
    case C_TUBES:
        add_tubes(r, c, v);
        break;
    case C_POINTS:
        add_points(r, c, v);
        break;
    case C_SHEETS:
        cnt = ri(r, 1, 3);
        for (i = 0; i < cnt; i++) {
            int axis = ri(r, 0, 2);
            sheet(c, v, axis, ri(r, 0, c->n[axis] - 1), pick_value(r, c, 0));
        }
        break;
    case C_BETWEEN:
        cnt = ri(r, 1, 4);
        for (i = 0; i < cnt; i++) {
            int32_t p[3];
            double val = pick_value(r, c, 0);
            if (!between_ray_voxel(r, c, p)) break;
            switch (ri(r, 0, 2)) {
            case 0:
                put(c, v, p[0], p[1], p[2], val);
                break;
            case 1: {
                double pp[3];
                float dir[3];
                pp[0] = p[0];
                pp[1] = p[1];
                pp[2] = p[2];
                if (rp(r, 0.3)) random_axis(r, dir); else random_unit(r, dir);
                tube(c, v, pp, dir, val);
                break;
            }
            default: {
                int axis = ri(r, 0, 2);
                sheet(c, v, axis, p[axis], val);
                break;
            }
            }
        }
        break;
    case C_TINY: {
        /* f32 only: zeros, denormals and values around FLT_MIN */
        static const float tiny[] = {0.0f, 1e-45f, 1e-41f, 1e-40f, 1e-39f, 1.1754944e-38f,
                                     2e-38f, 1e-37f, 1e-36f};
        for (q = 0; q < nv; q++)
            v[q] = rp(r, 0.5) ? 0.0 : (double)tiny[ri(r, 0, 8)] * (rp(r, 0.2) ? -1 : 1);
        break;
    }
    default:
        break;
    }
}

/* -------------------------------------------------------- generation */

static void gen_case(lcase *c, int32_t index, uint64_t base)
{
    rng r;
    int a;
    uint64_t s = base + (uint64_t)index * 0x632BE59BD9B4E019ull;
    memset(c, 0, sizeof *c);
    c->index = index;
    c->seed = splitmix64(&s);
    r.s = c->seed;
    for (a = 0; a < 3; a++) c->n[a] = rp(&r, 0.7) ? ri(&r, 2, 16) : ri(&r, 17, 40);
    if (rp(&r, 0.1)) c->n[ri(&r, 0, 2)] = 2;
    c->type = ri(&r, EC_U8, EC_F32);
    if (rp(&r, 0.3)) {
        c->sp[0] = c->sp[1] = c->sp[2] = (float)rlog(&r, 0.3, 3.0);
    } else {
        for (a = 0; a < 3; a++) c->sp[a] = (float)rlog(&r, 0.3, 3.0);
    }
    for (a = 0; a < 3; a++) c->org[a] = rp(&r, 0.5) ? 0.0f : rf(&r, -50, 50);
    switch (c->type) {
    case EC_U8: c->vmin = 0; c->vmax = 255; break;
    case EC_U16: c->vmin = 0; c->vmax = rp(&r, 0.5) ? 65535 : 4095; break;
    case EC_I16:
        if (rp(&r, 0.5)) { c->vmin = -32768; c->vmax = 32767; }
        else { c->vmin = -1024; c->vmax = 3071; }
        break;
    default: {
        double p = ru(&r), sc = p < 0.3 ? 1e-3 : p < 0.6 ? 1 : p < 0.95 ? 1e3 : 1e15;
        c->vmin = -sc * ru(&r);
        c->vmax = sc * (0.1 + 0.9 * ru(&r));
        break;
    }
    }
    c->content = ri(&r, 0, C_COUNT - 1);
    if (c->content == C_TINY) {
        if (c->type != EC_F32 || rp(&r, 0.5)) c->content = C_BETWEEN;
        else {
            c->vmin = -1e-36;
            c->vmax = 1e-36;
        }
    }
    /* image and progressive settings (needed by between-ray placement) */
    {
        double p = ru(&r);
        int32_t mx = p < 0.55 ? 12 : p < 0.9 ? 24 : 37;
        c->w = ri(&r, 1, mx);
        c->h = ri(&r, 1, mx);
        if (rp(&r, 0.1)) {
            /* extreme aspect: a very wide (or tall) field of view */
            c->w = ri(&r, 8, 37);
            c->h = ri(&r, 1, 3);
            if (rp(&r, 0.5)) {
                int32_t t = c->w;
                c->w = c->h;
                c->h = t;
            }
        }
    }
    c->ns = 1 << ri(&r, 0, 4);
    c->leaf = rp(&r, 0.85) ? ri(&r, 2, 16) : ri(&r, 17, EC_LEAF_MAX);
    c->threads = rp(&r, 0.2) ? 2 : 1;
    ec_settings_init(&c->st);
    c->st.ns = c->ns;
    {
        static const float epss[3] = {0.0f, 1.0f / 256.0f, 0.1f};
        c->st.ert_eps = epss[ri(&r, 0, 2)];
    }
    c->st.shade = rp(&r, 0.5);
    if (c->st.shade && rp(&r, 0.3)) {
        c->st.ka = rf(&r, 0, 1);
        c->st.kd = rf(&r, 0, 1);
        c->st.ks = rf(&r, 0, 1);
        c->st.shininess = rf(&r, 1, 64);
        c->st.k1 = rp(&r, 0.5) ? rf(&r, 0, 0.1) : 0.0f;
        c->st.k2 = rp(&r, 0.5) ? rf(&r, 0, 0.01) : 0.0f;
    }
    {
        float ms = c->sp[0] < c->sp[1] ? c->sp[0] : c->sp[1];
        if (c->sp[2] < ms) ms = c->sp[2];
        c->st.step = rp(&r, 0.5) ? 0.0f : ms * rf(&r, 0.3, 2.5);
        if (rp(&r, 0.05)) c->st.step = ms * 0.5f; /* explicit default value */
    }
    gen_camera(&r, c, &c->cam, &c->eyekind);
    if (rp(&r, 0.2)) {
        double lo[3], hi[3], d = 0;
        box_world(c, lo, hi);
        for (a = 0; a < 3; a++) d += (hi[a] - lo[a]) * (hi[a] - lo[a]);
        c->st.t_max = rf(&r, 0.01, 1.0) * (float)(sqrt(d) * 2.0 + 1.0);
        if (rp(&r, 0.3)) {
            /* exactly on a sample: t_max = t_k */
            float dt = c->st.step > 0.0f ? c->st.step
                       : 0.5f * fminf(c->sp[0], fminf(c->sp[1], c->sp[2]));
            c->st.t_max = (float)ri(&r, 1, 200) * dt;
        }
    }
    gen_tf(&r, c);
    c->rerender = rp(&r, 0.25) ? ri(&r, 1, 3) : 0;
    c->variant = rp(&r, 0.2);
    {
        int32_t k2;
        gen_camera(&r, c, &c->cam2, &k2);
        c->step2 = c->st.step > 0 ? c->st.step * rf(&r, 0.5, 1.5) : 0.37f * c->sp[ri(&r, 0, 2)];
    }
    /* drawn last, so that the cases above stay what they were */
    c->knob = rp(&r, 0.3);
    c->knob_interp = rp(&r, 0.5) ? EC_INTERP_NEAREST : EC_INTERP_TRILINEAR;
    c->knob_prec = rp(&r, 0.4) ? EC_PRECISION_DOUBLE : EC_PRECISION_FLOAT;
    c->knob_shade = rp(&r, 0.5) ? c->st.shade : !c->st.shade;
    c->knob_out = ri(&r, 0, 3);
    /* the gradient modes in turn (not drawn, so the cases stay the same) */
    c->st.gradient = (int32_t)(c->index % EC_N_GRADIENTS);
}

/* ----------------------------------------------------------- running */

/* Packs the voxels with row and slice strides of (nx + pad_row) and
 * (ny * row + pad_slice) elements, into a buffer that ends right after the
 * last voxel (so that sanitizers see any read past it). */
static void *pack_typed(const lcase *c, const double *v, size_t pad_row,
                        size_t pad_slice, size_t *row, size_t *slice)
{
    size_t es = type_size(c->type), i, j, k;
    size_t rs = ((size_t)c->n[0] + pad_row) * es;
    size_t ss = (size_t)c->n[1] * rs + pad_slice * es;
    size_t size = (size_t)(c->n[2] - 1) * ss + (size_t)(c->n[1] - 1) * rs +
                  (size_t)c->n[0] * es;
    unsigned char *b = malloc(size);
    assert_non_null(b);
    memset(b, 0xA5, size);
    for (k = 0; k < (size_t)c->n[2]; k++)
        for (j = 0; j < (size_t)c->n[1]; j++)
            for (i = 0; i < (size_t)c->n[0]; i++) {
                double x = v[i + (size_t)c->n[0] * (j + (size_t)c->n[1] * k)];
                unsigned char *q = b + k * ss + j * rs + i * es;
                switch (c->type) {
                case EC_U8: *q = (unsigned char)x; break;
                case EC_U16: { uint16_t y = (uint16_t)x; memcpy(q, &y, 2); break; }
                case EC_I16: { int16_t y = (int16_t)x; memcpy(q, &y, 2); break; }
                default: { float y = (float)x; memcpy(q, &y, 4); break; }
                }
            }
    *row = rs;
    *slice = ss;
    return b;
}

typedef struct totals {
    int32_t cases, failed, renders;
    uint64_t paper_px, paper_diff, paper_cases, pixels;
    uint64_t nonempty_px;
    uint64_t dist_samples, dist_skipped; /* distance: evaluated, jumped */
} totals;

#define N_CMP 4
static const int32_t methods_cmp[N_CMP] = {EC_BLOCK, EC_IDEAL, EC_PROGRESSIVE, EC_DISTANCE};

static int run_methods(const lcase *c, ec_render *R, const ec_camera *cam,
                       const ec_settings *st0, totals *tot, const char *what,
                       float *ref_rgba, float *ref_z)
{
    size_t np = (size_t)c->w * c->h, p;
    int32_t mi;
    int bad = 0;
    ec_settings st = *st0;
    ec_status rc;
    const float *rgba, *Z, *S;
    ec_frame_stats fs, fsb;
    /* brute, on the scalar reference path */
    st.method = EC_BRUTE;
    st.isa = EC_ISA_SCALAR;
    memset(&fsb, 0, sizeof fsb);
    fsb.struct_size = sizeof fsb;
    rc = ec_render_run(R, cam, &st, NULL, NULL, &fsb);
    if (rc != EC_OK) {
        print_case(c);
        print_message("  %s: brute: ec_render_run %d (%s): %s\n", what, (int)rc,
                      ec_status_str(rc), ec_render_last_error(R));
        return 1;
    }
    tot->renders++;
    if (fsb.skipped != 0 || fsb.rays != np) {
        print_case(c);
        print_message("  %s: brute: %llu rays, %llu skipped samples\n", what,
                      (unsigned long long)fsb.rays, (unsigned long long)fsb.skipped);
        bad = 1;
    }
    memcpy(ref_rgba, ec_render_output(R, EC_OUT_RGBA), np * 4 * sizeof(float));
    memcpy(ref_z, ec_render_output(R, EC_OUT_DEPTH), np * sizeof(float));
    S = ec_render_output(R, EC_OUT_SKIP);
    for (p = 0; p < np; p++) {
        const float *q = ref_rgba + 4 * p;
        if (!(q[3] >= 0.0f && q[3] <= 1.0f + 1e-6f) || !(q[0] >= 0.0f) || !(q[1] >= 0.0f) ||
            !(q[2] >= 0.0f) || !isfinite(q[0]) || !isfinite(q[1]) || !isfinite(q[2])) {
            if (!bad) print_case(c);
            print_message("  %s: brute pixel %d has RGBA (%g %g %g %g)\n", what, (int)p,
                          (double)q[0], (double)q[1], (double)q[2], (double)q[3]);
            bad = 1;
            break;
        }
        if (isfinite(ref_z[p])) {
            tot->nonempty_px++;
            if (!(S[p] <= ref_z[p])) {
                if (!bad) print_case(c);
                print_message("  %s: brute pixel %d: S %.9g > Z %.9g\n", what, (int)p,
                              (double)S[p], (double)ref_z[p]);
                bad = 1;
                break;
            }
        } else if (!(ref_z[p] > 0) || q[3] != 0.0f) {
            if (!bad) print_case(c);
            print_message("  %s: brute pixel %d: Z %g with A %g\n", what, (int)p,
                          (double)ref_z[p], (double)q[3]);
            bad = 1;
            break;
        }
    }
    /* brute on every other ISA: the same bits and the same sample count */
    for (mi = EC_ISA_SSE41; mi <= EC_ISA_NEON; mi++) {
        if (!ec_isa_supported(mi)) continue;
        st.isa = mi;
        memset(&fs, 0, sizeof fs);
        fs.struct_size = sizeof fs;
        rc = ec_render_run(R, cam, &st, NULL, NULL, &fs);
        tot->renders++;
        if (rc != EC_OK || fs.isa != mi || fs.samples != fsb.samples ||
            memcmp(ec_render_output(R, EC_OUT_RGBA), ref_rgba, np * 16) ||
            memcmp(ec_render_output(R, EC_OUT_DEPTH), ref_z, np * 4)) {
            const float *q = ec_render_output(R, EC_OUT_RGBA);
            if (!bad) print_case(c);
            bad = 1;
            print_message("  %s: brute on %s (status %d) differs from scalar: "
                          "samples %llu vs %llu\n", what, ec_isa_name(mi), (int)rc,
                          (unsigned long long)fs.samples, (unsigned long long)fsb.samples);
            for (p = 0; rc == EC_OK && p < np; p++)
                if (memcmp(q + 4 * p, ref_rgba + 4 * p, 16)) {
                    print_message("  first at pixel %d: (%.9g %.9g %.9g %.9g) vs "
                                  "(%.9g %.9g %.9g %.9g)\n", (int)p, (double)q[4 * p],
                                  (double)q[4 * p + 1], (double)q[4 * p + 2],
                                  (double)q[4 * p + 3], (double)ref_rgba[4 * p],
                                  (double)ref_rgba[4 * p + 1], (double)ref_rgba[4 * p + 2],
                                  (double)ref_rgba[4 * p + 3]);
                    break;
                }
        }
    }
    for (mi = 0; mi <= N_CMP; mi++) {
        int32_t m = mi < N_CMP ? methods_cmp[mi] : EC_PROGRESSIVE_PAPER;
        st.method = m;
        /* the methods run on the ISAs in turn (AUTO: the best one) */
        st.isa = (int32_t)((mi + c->seed) % 3) + 1;
        if (!ec_isa_supported(st.isa)) st.isa = EC_ISA_AUTO;
        memset(&fs, 0, sizeof fs);
        fs.struct_size = sizeof fs;
        rc = ec_render_run(R, cam, &st, NULL, NULL, &fs);
        if (rc != EC_OK) {
            if (!bad) print_case(c);
            print_message("  %s: %s: ec_render_run %d (%s): %s\n", what, ec_method_name(m),
                          (int)rc, ec_status_str(rc), ec_render_last_error(R));
            bad = 1;
            continue;
        }
        tot->renders++;
        if (m == EC_DISTANCE) {
            tot->dist_samples += fs.samples;
            tot->dist_skipped += fs.skipped;
        }
        /* a lossless method ends every ray where brute force does: the
         * samples it took and skipped add up to brute force's */
        if (m != EC_PROGRESSIVE_PAPER &&
            (fs.rays != np || fs.samples + fs.skipped != fsb.samples)) {
            if (!bad) print_case(c);
            print_message("  %s: %s: %llu rays, %llu samples + %llu skipped != brute's %llu\n",
                          what, ec_method_name(m), (unsigned long long)fs.rays,
                          (unsigned long long)fs.samples, (unsigned long long)fs.skipped,
                          (unsigned long long)fsb.samples);
            bad = 1;
        }
        rgba = ec_render_output(R, EC_OUT_RGBA);
        Z = ec_render_output(R, EC_OUT_DEPTH);
        S = ec_render_output(R, EC_OUT_SKIP);
        if (m == EC_PROGRESSIVE_PAPER) {
            uint64_t nd = 0;
            for (p = 0; p < np; p++)
                if (memcmp(rgba + 4 * p, ref_rgba + 4 * p, 16) || memcmp(Z + p, ref_z + p, 4))
                    nd++;
            tot->paper_px += np;
            tot->paper_diff += nd;
            if (nd) tot->paper_cases++;
        } else if (memcmp(rgba, ref_rgba, np * 16) || memcmp(Z, ref_z, np * 4)) {
            int shown = 0;
            if (!bad) print_case(c);
            bad = 1;
            for (p = 0; p < np && shown < 4; p++)
                if (memcmp(rgba + 4 * p, ref_rgba + 4 * p, 16) || memcmp(Z + p, ref_z + p, 4)) {
                    shown++;
                    print_message("  %s: %s differs at pixel (%d,%d): RGBA (%.9g %.9g %.9g %.9g)"
                                  " Z %.9g S %.9g; brute (%.9g %.9g %.9g %.9g) Z %.9g\n",
                                  what, ec_method_name(m), (int)(p % c->w), (int)(p / c->w),
                                  (double)rgba[4 * p], (double)rgba[4 * p + 1],
                                  (double)rgba[4 * p + 2], (double)rgba[4 * p + 3],
                                  (double)Z[p], (double)S[p], (double)ref_rgba[4 * p],
                                  (double)ref_rgba[4 * p + 1], (double)ref_rgba[4 * p + 2],
                                  (double)ref_rgba[4 * p + 3], (double)ref_z[p]);
                }
        }
        for (p = 0; p < np; p++)
            if (isfinite(Z[p]) && !(S[p] <= Z[p])) {
                if (!bad) print_case(c);
                bad = 1;
                print_message("  %s: %s pixel (%d,%d): S %.9g > Z %.9g\n", what,
                              ec_method_name(m), (int)(p % c->w), (int)(p / c->w),
                              (double)S[p], (double)Z[p]);
                break;
            }
    }
    return bad;
}

static ec_status open_renderer2(ec_ctx *ctx, const lcase *c, const ec_pyramid *pyr,
                                uint32_t outputs, uint32_t methods, ec_render **R)
{
    ec_render_desc rd;
    ec_render_desc_init(&rd);
    rd.width = c->w;
    rd.height = c->h;
    rd.outputs = outputs;
    rd.methods = methods;
    rd.n_threads = c->threads;
    return ec_render_create(ctx, pyr, &rd, R);
}

static ec_status open_renderer(ec_ctx *ctx, const lcase *c, const ec_pyramid *pyr,
                               ec_render **R)
{
    return open_renderer2(ctx, c, pyr, EC_OUT_RGBA | EC_OUT_DEPTH | EC_OUT_SKIP,
                          EC_METHODS_ALL, R);
}

/* Renderers made for one method and fewer outputs give the same colour. */
static int run_variants(ec_ctx *ctx, const lcase *c, const ec_pyramid *pyr, const ec_tf *tf,
                        const float *ref_rgba, const float *ref_z)
{
    static const uint32_t outs[N_CMP] = {EC_OUT_RGBA, EC_OUT_RGBA | EC_OUT_DEPTH,
                                         EC_OUT_RGBA | EC_OUT_SKIP,
                                         EC_OUT_RGBA | EC_OUT_DEPTH};
    size_t np = (size_t)c->w * c->h;
    int32_t mi, bad = 0;
    for (mi = 0; mi < N_CMP; mi++) {
        int32_t m = methods_cmp[mi];
        uint32_t o = outs[mi];
        ec_render *R = NULL;
        ec_settings st = c->st;
        ec_status rc = open_renderer2(ctx, c, pyr, o, EC_METHOD_BIT(m), &R);
        if (rc == EC_OK) rc = ec_render_set_tf(R, tf);
        st.method = m;
        if (rc == EC_OK) rc = ec_render_run(R, &c->cam, &st, NULL, NULL, NULL);
        if (rc != EC_OK) {
            if (!bad) print_case(c);
            print_message("  variant %s outputs 0x%x: %d (%s)\n", ec_method_name(m),
                          (unsigned)o, (int)rc, ec_status_str(rc));
            bad = 1;
        } else if (memcmp(ec_render_output(R, EC_OUT_RGBA), ref_rgba, np * 16) ||
                   ((o & EC_OUT_DEPTH) &&
                    memcmp(ec_render_output(R, EC_OUT_DEPTH), ref_z, np * 4))) {
            if (!bad) print_case(c);
            print_message("  a renderer for %s only, outputs 0x%x, differs from brute\n",
                          ec_method_name(m), (unsigned)o);
            bad = 1;
        }
        ec_render_destroy(R);
    }
    return bad;
}

/* The case again with its knob settings: every method against brute
 * force on a full renderer (RGBA, A, Z, S) and on a renderer with fewer
 * outputs (alpha only, depth only, alpha + depth, depth + skip), whose A
 * and Z must also be the full renderer's. */
static int run_knobs(ec_ctx *ctx, const lcase *c, const ec_pyramid *pyr, const ec_tf *tf,
                     totals *tot)
{
    static const uint32_t outs[4] = {EC_OUT_ALPHA, EC_OUT_DEPTH,
                                     EC_OUT_ALPHA | EC_OUT_DEPTH,
                                     EC_OUT_DEPTH | EC_OUT_SKIP};
    const uint32_t o2 = outs[c->knob_out];
    size_t np = (size_t)c->w * c->h, p;
    float *ref = malloc(np * 16), *refz = malloc(np * 4), *refs = malloc(np * 4);
    ec_render *F = NULL, *R = NULL;
    ec_settings st = c->st;
    ec_status rc;
    int32_t mi;
    int bad = 0;
    assert_non_null(ref);
    assert_non_null(refz);
    assert_non_null(refs);
    st.interp = c->knob_interp;
    st.precision = c->knob_prec;
    st.shade = c->knob_shade;
    rc = open_renderer2(ctx, c, pyr, EC_OUT_RGBA | EC_OUT_ALPHA | EC_OUT_DEPTH | EC_OUT_SKIP,
                        0, &F);
    if (rc == EC_OK) rc = ec_render_set_tf(F, tf);
    if (rc == EC_OK) rc = open_renderer2(ctx, c, pyr, o2, 0, &R);
    if (rc == EC_OK) rc = ec_render_set_tf(R, tf);
    for (mi = 0; mi < 5 && rc == EC_OK && !bad; mi++) {
        static const int32_t ms[5] = {EC_BRUTE, EC_BLOCK, EC_IDEAL, EC_PROGRESSIVE,
                                      EC_PROGRESSIVE_PAPER};
        const float *rgba, *A, *Z, *S;
        ec_frame_stats ff, fr;
        st.method = ms[mi];
        memset(&ff, 0, sizeof ff);
        ff.struct_size = sizeof ff;
        fr = ff;
        rc = ec_render_run(F, &c->cam, &st, NULL, NULL, &ff);
        if (rc == EC_OK) rc = ec_render_run(R, &c->cam, &st, NULL, NULL, &fr);
        if (rc != EC_OK) break;
        tot->renders += 2;
        rgba = ec_render_output(F, EC_OUT_RGBA);
        A = ec_render_output(F, EC_OUT_ALPHA);
        Z = ec_render_output(F, EC_OUT_DEPTH);
        S = ec_render_output(F, EC_OUT_SKIP);
        for (p = 0; p < np; p++)
            if (memcmp(A + p, rgba + 4 * p + 3, 4)) {
                print_case(c);
                print_message("  knobs %s: alpha output differs from RGBA's A at %d\n",
                              ec_method_name(ms[mi]), (int)p);
                bad = 1;
                break;
            }
        if (ms[mi] == EC_BRUTE) {
            memcpy(ref, rgba, np * 16);
            memcpy(refz, Z, np * 4);
            memcpy(refs, S, np * 4);
        } else if (ms[mi] != EC_PROGRESSIVE_PAPER &&
                   (memcmp(rgba, ref, np * 16) || memcmp(Z, refz, np * 4))) {
            if (!bad) print_case(c);
            print_message("  knobs: %s differs from brute\n", ec_method_name(ms[mi]));
            bad = 1;
        }
        if ((o2 & EC_OUT_ALPHA) &&
            memcmp(ec_render_output(R, EC_OUT_ALPHA), A, np * 4)) {
            if (!bad) print_case(c);
            print_message("  knobs: %s: alpha-only renderer (outputs 0x%x) differs from"
                          " the full render's A\n", ec_method_name(ms[mi]), (unsigned)o2);
            bad = 1;
        }
        if ((o2 & EC_OUT_DEPTH) &&
            memcmp(ec_render_output(R, EC_OUT_DEPTH), Z, np * 4)) {
            if (!bad) print_case(c);
            print_message("  knobs: %s: renderer with outputs 0x%x differs from the full"
                          " render's Z\n", ec_method_name(ms[mi]), (unsigned)o2);
            bad = 1;
        }
        if (o2 & EC_OUT_SKIP) {
            const float *S2 = ec_render_output(R, EC_OUT_SKIP);
            for (p = 0; p < np; p++)
                if (memcmp(S2 + p, S + p, 4)) {
                    if (!bad) print_case(c);
                    print_message("  knobs: %s: depth-only S differs at %d\n",
                                  ec_method_name(ms[mi]), (int)p);
                    bad = 1;
                    break;
                }
        }
        /* opacity alone evaluates the same samples; a depth render no more */
        if (ms[mi] != EC_PROGRESSIVE_PAPER &&
            ((o2 & EC_OUT_ALPHA) ? fr.samples != ff.samples : fr.samples > ff.samples)) {
            if (!bad) print_case(c);
            print_message("  knobs: %s: %llu samples with outputs 0x%x, %llu in full\n",
                          ec_method_name(ms[mi]), (unsigned long long)fr.samples,
                          (unsigned)o2, (unsigned long long)ff.samples);
            bad = 1;
        }
    }
    if (rc != EC_OK) {
        if (!bad) print_case(c);
        print_message("  knobs: %d (%s): %s\n", (int)rc, ec_status_str(rc),
                      F ? ec_render_last_error(F) : ec_ctx_last_error(ctx));
        bad = 1;
    }
    ec_render_destroy(F);
    ec_render_destroy(R);
    free(ref);
    free(refz);
    free(refs);
    return bad;
}

static int run_case(ec_ctx *ctx, lcase *c, totals *tot)
{
    size_t nv = (size_t)c->n[0] * c->n[1] * c->n[2], np = (size_t)c->w * c->h;
    double *vals = malloc(nv * sizeof(double));
    float *ref_rgba = malloc(np * 16), *ref_z = malloc(np * 4);
    void *buf;
    ec_volume_desc vd;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render *R = NULL;
    ec_status rc;
    int bad = 0;
    rng r;
    assert_non_null(vals);
    assert_non_null(ref_rgba);
    assert_non_null(ref_z);
    r.s = c->seed ^ 0xC0FFEEull;
    gen_content(&r, c, vals);
    ec_volume_desc_init(&vd);
    {
        /* a quarter of the cases borrow a strided layout */
        int strided = rp(&r, 0.25);
        buf = pack_typed(c, vals, strided ? (size_t)ri(&r, 1, 5) : 0,
                         strided ? (size_t)ri(&r, 0, 9) : 0, &vd.row_stride,
                         &vd.slice_stride);
        if (strided) vd.flags = EC_VOLUME_BORROW;
        else vd.flags = rp(&r, 0.5) ? EC_VOLUME_BORROW : 0;
    }
    vd.nx = c->n[0];
    vd.ny = c->n[1];
    vd.nz = c->n[2];
    vd.type = c->type;
    memcpy(vd.spacing, c->sp, sizeof vd.spacing);
    memcpy(vd.origin, c->org, sizeof vd.origin);
    vd.data = buf;
    rc = ec_volume_create(ctx, &vd, &vol);
    if (rc == EC_OK) rc = ec_pyramid_build(ctx, vol, c->leaf, &pyr);
    if (rc == EC_OK) rc = make_tf(ctx, c, &tf);
    if (rc == EC_OK) rc = open_renderer(ctx, c, pyr, &R);
    if (rc == EC_OK) rc = ec_render_set_tf(R, tf);
    if (rc != EC_OK) {
        print_case(c);
        print_message("  setup failed: %d (%s): %s\n", (int)rc, ec_status_str(rc),
                      ec_ctx_last_error(ctx));
        bad = 1;
        goto done;
    }
    bad |= run_methods(c, R, &c->cam, &c->st, tot, "frame 1", ref_rgba, ref_z);
    if (c->variant) bad |= run_variants(ctx, c, pyr, tf, ref_rgba, ref_z);
    if (c->knob) bad |= run_knobs(ctx, c, pyr, tf, tot);
    if (c->rerender) {
        /* the same renderer again: another camera, another TF, or another
         * step; the brute image must equal a fresh renderer's */
        ec_camera cam = c->cam;
        ec_settings st = c->st;
        ec_tf *tf2 = NULL;
        if (c->rerender == 1) cam = c->cam2;
        if (c->rerender == 3) st.step = c->step2;
        if (c->rerender == 2) {
            lcase c2 = *c;
            rng r2;
            r2.s = c->seed ^ 0x5EEDull;
            c2.table = NULL;
            gen_tf(&r2, &c2);
            rc = make_tf(ctx, &c2, &tf2);
            if (rc == EC_OK) rc = ec_render_set_tf(R, tf2);
            free(c2.table);
            if (rc != EC_OK) {
                print_case(c);
                print_message("  second tf failed: %d\n", (int)rc);
                bad = 1;
                ec_tf_destroy(tf2);
                goto done;
            }
        }
        bad |= run_methods(c, R, &cam, &st, tot, "frame 2 (same renderer)", ref_rgba, ref_z);
        {
            ec_render *R2 = NULL;
            rc = open_renderer(ctx, c, pyr, &R2);
            if (rc == EC_OK) rc = ec_render_set_tf(R2, tf2 ? tf2 : tf);
            if (rc == EC_OK) {
                st.method = EC_BRUTE;
                rc = ec_render_run(R2, &cam, &st, NULL, NULL, NULL);
            }
            if (rc != EC_OK) {
                if (!bad) print_case(c);
                print_message("  fresh renderer failed: %d\n", (int)rc);
                bad = 1;
            } else if (memcmp(ec_render_output(R2, EC_OUT_RGBA), ref_rgba, np * 16) ||
                       memcmp(ec_render_output(R2, EC_OUT_DEPTH), ref_z, np * 4)) {
                if (!bad) print_case(c);
                print_message("  frame 2: the reused renderer's brute image differs from a"
                              " fresh renderer's (rerender mode %d)\n", (int)c->rerender);
                bad = 1;
            }
            ec_render_destroy(R2);
        }
        ec_tf_destroy(tf2);
    }
done:
    tot->pixels += np;
    ec_render_destroy(R);
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    free(buf);
    free(vals);
    free(ref_rgba);
    free(ref_z);
    return bad;
}

static long env_long(const char *name, long def)
{
    const char *s = getenv(name);
    char *end;
    long v;
    if (!s || !*s) return def;
    v = strtol(s, &end, 0);
    return *end ? def : v;
}

/* Deterministic scenes where a new pixel's previous-lattice neighbours are
 * more than 90 degrees away from it (very wide fields of view): one
 * neighbour points away from the volume, the new ray hits it close to an
 * eye that sits just outside. */
static void test_wide_fov(void **state)
{
    static uint8_t v[8 * 8 * 8];
    static const float nodes[] = {0, 1, 1, 1, 1, 255, 1, 1, 1, 1};
    static const float fovs[4] = {120.0f, 150.0f, 170.0f, 179.0f};
    static const float offs[3] = {-1.5f, -2.5f, -4.0f};
    static const int32_t ws[3] = {4, 7, 12};
    ec_volume_desc d;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    int fi, oi, wi, ni, bad = 0;
    memset(v, 200, sizeof v);
    ec_volume_desc_init(&d);
    d.nx = d.ny = d.nz = 8;
    d.type = EC_U8;
    d.spacing[0] = d.spacing[1] = d.spacing[2] = 1.0f;
    d.data = v;
    assert_int_equal(ec_volume_create(*state, &d, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(*state, vol, 0, &pyr), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(*state, nodes, 2, 0, 0.0f, &tf), EC_OK);
    for (wi = 0; wi < 3; wi++) {
        ec_render_desc rd;
        ec_render *R = NULL;
        float *ref = malloc((size_t)ws[wi] * 16), *refz = malloc((size_t)ws[wi] * 4);
        assert_non_null(ref);
        assert_non_null(refz);
        ec_render_desc_init(&rd);
        rd.width = ws[wi];
        rd.height = 1;
        rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
        rd.methods = EC_METHODS_ALL;
        assert_int_equal(ec_render_create(*state, pyr, &rd, &R), EC_OK);
        assert_int_equal(ec_render_set_tf(R, tf), EC_OK);
        for (fi = 0; fi < 4; fi++)
            for (oi = 0; oi < 3; oi++)
                for (ni = 1; ni <= 8; ni *= 2) {
                    ec_camera cam = {{0, 3.5f, 3.5f}, {0, 0, 1}, {0, 1, 0}, 0};
                    ec_settings st;
                    int32_t m;
                    cam.eye[0] = offs[oi];
                    cam.fov_deg = fovs[fi];
                    ec_settings_init(&st);
                    st.ns = ni;
                    st.method = EC_BRUTE;
                    assert_int_equal(ec_render_run(R, &cam, &st, NULL, NULL, NULL), EC_OK);
                    memcpy(ref, ec_render_output(R, EC_OUT_RGBA), (size_t)ws[wi] * 16);
                    memcpy(refz, ec_render_output(R, EC_OUT_DEPTH), (size_t)ws[wi] * 4);
                    for (m = EC_BLOCK; m < EC_N_METHODS; m++) {
                        const float *Z;
                        if (m == EC_PROGRESSIVE_PAPER) continue;
                        st.method = m;
                        assert_int_equal(ec_render_run(R, &cam, &st, NULL, NULL, NULL), EC_OK);
                        Z = ec_render_output(R, EC_OUT_DEPTH);
                        if (memcmp(ec_render_output(R, EC_OUT_RGBA), ref, (size_t)ws[wi] * 16) ||
                            memcmp(Z, refz, (size_t)ws[wi] * 4)) {
                            int32_t x;
                            if (++bad > 4) continue;
                            print_message("wide fov: %s differs from brute: %dx1 image, fov %g,"
                                          " eye x %g, ns %d; Z:", ec_method_name(m),
                                          (int)ws[wi], (double)fovs[fi], (double)offs[oi], ni);
                            for (x = 0; x < ws[wi]; x++)
                                print_message(" %g/%g", (double)Z[x], (double)refz[x]);
                            print_message(" (method/brute)\n");
                        }
                    }
                }
        ec_render_destroy(R);
        free(ref);
        free(refz);
    }
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    if (bad) fail_msg("%d wide-fov renders differ from brute", bad);
}


static void test_random_cases(void **state)
{
    long n = env_long("EC_LOSSLESS_CASES", 3000), only = env_long("EC_LOSSLESS_ONLY", -1);
    uint64_t base = (uint64_t)env_long("EC_LOSSLESS_SEED", 0x3C0FFEE5L);
    int verbose = env_long("EC_LOSSLESS_VERBOSE", 0) != 0;
    totals tot;
    long i;
    memset(&tot, 0, sizeof tot);
    if (only >= n) n = only + 1;
    for (i = 0; i < n; i++) {
        lcase c;
        if (only >= 0 && i != only) continue;
        gen_case(&c, (int32_t)i, base);
        if (verbose) print_case(&c);
        tot.cases++;
        if (run_case(*state, &c, &tot)) tot.failed++;
        free(c.table);
    }
    print_message("lossless: %d cases, %d renders, %llu pixels (%llu hit); "
                  "progressive_paper differs from brute in %llu of %llu pixels (%llu cases)\n",
                  (int)tot.cases, (int)tot.renders, (unsigned long long)tot.pixels,
                  (unsigned long long)tot.nonempty_px, (unsigned long long)tot.paper_diff,
                  (unsigned long long)tot.paper_px, (unsigned long long)tot.paper_cases);
    print_message("lossless: distance evaluated %llu samples and jumped over %llu\n",
                  (unsigned long long)tot.dist_samples, (unsigned long long)tot.dist_skipped);
    if (tot.failed) fail_msg("%d of %d cases failed", (int)tot.failed, (int)tot.cases);
    /* the generator must produce meaningful scenes, and the distance map
     * must find empty space in them */
    if (only < 0 && n >= 100) {
        assert_true(tot.nonempty_px > tot.pixels / 10);
        assert_true(tot.dist_skipped > tot.dist_samples / 10);
    }
}

/* ------------------------------------------------------------ real CT */

static int find_data(const char *name, char *out, size_t n)
{
    static const char *const dirs[] = {"../shared/data", "../../shared/data",
                                       "../../../shared/data"};
    const char *env = getenv("EC_DATA_DIR");
    size_t i;
    FILE *f;
    if (env && *env) {
        snprintf(out, n, "%s/%s", env, name);
        if ((f = fopen(out, "rb")) != NULL) {
            fclose(f);
            return 1;
        }
    }
    for (i = 0; i < sizeof dirs / sizeof dirs[0]; i++) {
        snprintf(out, n, "%s/%s", dirs[i], name);
        if ((f = fopen(out, "rb")) != NULL) {
            fclose(f);
            return 1;
        }
    }
    return 0;
}

static void test_real_ct(void **state)
{
    static const float nodes[] = {
        -1024.0f, 0.0f, 0.0f, 0.0f, 0.0f,
        -700.0f, 0.0f, 0.0f, 0.0f, 0.0f,
        -450.0f, 0.9f, 0.6f, 0.5f, 0.6f,
        200.0f, 1.0f, 0.9f, 0.8f, 1.0f};
    char path[1024], msg[256];
    ec_io_volume iov;
    ec_status rc;
    ec_volume_desc vd;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render *R = NULL;
    ec_render_desc rd;
    ec_camera cam;
    ec_settings st;
    const int32_t W = 64, H = 64;
    float *ref_rgba = malloc((size_t)W * H * 16), *ref_z = malloc((size_t)W * H * 4);
    const int32_t eye_ijk[3] = {244, 237, 105}, tgt_ijk[3] = {236, 242, 85};
    int32_t m, a, hit = 0;
    size_t p;
    if (!find_data("chest_ct_512x512x141.nrrd", path, sizeof path)) {
        print_message("test_real_ct: ../shared/data/chest_ct_512x512x141.nrrd not found,"
                      " skipped\n");
        free(ref_rgba);
        free(ref_z);
        skip();
        return;
    }
    memset(&iov, 0, sizeof iov);
    msg[0] = 0;
    rc = ec_io_read_nrrd(path, NULL, &iov, msg, sizeof msg);
    if (rc == EC_EUNSUPPORTED) {
        print_message("test_real_ct: ec_io_read_nrrd: unsupported (%s), skipped\n", msg);
        free(ref_rgba);
        free(ref_z);
        skip();
        return;
    }
    if (rc != EC_OK) fail_msg("ec_io_read_nrrd(%s): %d %s", path, (int)rc, msg);
    assert_int_equal(iov.dims[0], 512);
    assert_int_equal(iov.dims[1], 512);
    assert_int_equal(iov.dims[2], 141);
    assert_int_equal(iov.type, EC_I16);
    ec_io_volume_desc(&iov, 1, &vd);
    assert_int_equal(ec_volume_create(*state, &vd, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(*state, vol, 0, &pyr), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(*state, nodes, 4, 0, 0.0f, &tf), EC_OK);
    ec_render_desc_init(&rd);
    rd.width = W;
    rd.height = H;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH | EC_OUT_SKIP;
    rd.methods = EC_METHODS_ALL;
    rd.n_threads = 2;
    assert_int_equal(ec_render_create(*state, pyr, &rd, &R), EC_OK);
    assert_int_equal(ec_render_set_tf(R, tf), EC_OK);
    /* world = origin + ijk * spacing, as the data README gives */
    for (a = 0; a < 3; a++) {
        float e = iov.origin[a] + (float)eye_ijk[a] * iov.spacing[a];
        float t = iov.origin[a] + (float)tgt_ijk[a] * iov.spacing[a];
        cam.eye[a] = e;
        cam.forward[a] = t - e;
    }
    cam.up[0] = 0.0f;
    cam.up[1] = -1.0f;
    cam.up[2] = 0.0f;
    cam.fov_deg = 90.0f;
    ec_settings_init(&st);
    st.method = EC_BRUTE;
    rc = ec_render_run(R, &cam, &st, NULL, NULL, NULL);
    if (rc != EC_OK) fail_msg("brute: %d %s", (int)rc, ec_render_last_error(R));
    memcpy(ref_rgba, ec_render_output(R, EC_OUT_RGBA), (size_t)W * H * 16);
    memcpy(ref_z, ec_render_output(R, EC_OUT_DEPTH), (size_t)W * H * 4);
    for (p = 0; p < (size_t)W * H; p++) hit += isfinite(ref_z[p]) ? 1 : 0;
    /* inside the trachea: the wall is seen in most directions */
    if (hit < W * H / 4) fail_msg("only %d of %d pixels hit the airway wall", (int)hit, (int)(W * H));
    for (m = EC_BLOCK; m < EC_N_METHODS; m++) {
        const float *rgba, *Z, *S;
        st.method = m;
        rc = ec_render_run(R, &cam, &st, NULL, NULL, NULL);
        if (rc != EC_OK) fail_msg("%s: %d %s", ec_method_name(m), (int)rc, ec_render_last_error(R));
        rgba = ec_render_output(R, EC_OUT_RGBA);
        Z = ec_render_output(R, EC_OUT_DEPTH);
        S = ec_render_output(R, EC_OUT_SKIP);
        for (p = 0; p < (size_t)W * H; p++)
            if (isfinite(Z[p]) && !(S[p] <= Z[p]))
                fail_msg("real CT, %s: pixel %d: S %g > Z %g", ec_method_name(m), (int)p,
                         (double)S[p], (double)Z[p]);
        if (m == EC_PROGRESSIVE_PAPER) {
            int nd = 0;
            for (p = 0; p < (size_t)W * H; p++)
                if (memcmp(rgba + 4 * p, ref_rgba + 4 * p, 16) || memcmp(Z + p, ref_z + p, 4))
                    nd++;
            print_message("real CT: progressive_paper differs from brute in %d of %d pixels\n",
                          nd, (int)(W * H));
            continue;
        }
        if (memcmp(rgba, ref_rgba, (size_t)W * H * 16) || memcmp(Z, ref_z, (size_t)W * H * 4)) {
            for (p = 0; p < (size_t)W * H; p++)
                if (memcmp(rgba + 4 * p, ref_rgba + 4 * p, 16) || memcmp(Z + p, ref_z + p, 4))
                    break;
            fail_msg("real CT: %s differs from brute, first at pixel (%d,%d): A %.9g vs %.9g,"
                     " Z %.9g vs %.9g",
                     ec_method_name(m), (int)(p % W), (int)(p / W), (double)rgba[4 * p + 3],
                     (double)ref_rgba[4 * p + 3], (double)Z[p], (double)ref_z[p]);
        }
    }
    ec_render_destroy(R);
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    ec_io_volume_free(&iov);
    free(ref_rgba);
    free(ref_z);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_random_cases, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_wide_fov, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_real_ct, setup_ctx, teardown_ctx),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
