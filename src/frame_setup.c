/* SPDX-License-Identifier: MIT */
/*
 * Frame setup: the settings of a frame copied and checked against the
 * renderer and its camera, and the frame's constants (r->fr) derived from
 * them in a fixed order: the sampling kernels, the march flags, the step
 * and the sample limits, the shading terms, the volume and the buffers,
 * the TF table corrected for the step (reclassifying when its zero
 * entries changed), the corridor slack and the corridor caps.
 * ec_render_run (levels.c) and ec_render_check (render.c) share the
 * checks, so both refuse the same settings.
 */
#include "render_internal.h"

/* ---------------------------------------------------------- TF state */

/* The renderer's own classification corrected for dt, and reclassified
 * when the set of zero-opacity entries changed (or was never classified),
 * which also invalidates the distance map; r->classify_ms records the
 * time (0 otherwise). A shared classification is made for its step
 * (ec__validate_settings checked it) and is only read. */
static void prepare_tf(ec_render *r, double dt, double lref)
{
    const ec_class *c = ec__render_class(r);
    r->classify_ms = 0.0;
    if (r->tfc) {
        double t0 = ec__now_ms(r->ctx);
        if (ec__tfc_prepare(r->tfc, r->tfc->raw, dt, lref, r->pool)) {
            r->dist_valid = 0;
            r->classify_ms = ec__positive_ms(ec__now_ms(r->ctx) - t0);
        }
    }
    ec__tfc_map(c, &r->fr.tf, &r->fr.tf_scale_d);
}

static int finite_f(float x) { return x == x && x - x == 0.0f; }

/* -------------------------------------------------------------- frame */

/* The smallest spacing *s_min, the step *dt_f, the distance *tfar_out
 * from the eye at cam->e to the farthest domain corner and the ray length
 * *tlen_out that must fit in 2^24 samples. Shared by ec__validate_settings
 * and derive_step_and_limits, so that both compute the same bits. */
static void ray_lengths(const ec_volume *v, const ec__camera *cam,
                        const ec_settings *st, float *s_min, float *dt_f,
                        double *tfar_out, double *tlen_out)
{
    double tfar = 0.0, tlen;
    int a, c;
    *s_min = v->s[0];
    if (v->s[1] < *s_min) *s_min = v->s[1];
    if (v->s[2] < *s_min) *s_min = v->s[2];
    *dt_f = st->step > 0.0f ? st->step : 0.5f * *s_min;
    /* farthest domain corner from the eye bounds every in-domain t */
    for (c = 0; c < 8; c++) {
        double d2 = 0.0;
        for (a = 0; a < 3; a++) {
            double corner = (double)v->o[a] +
                            ((c >> a) & 1 ? (double)(v->n[a] - 1) * v->s[a] : 0.0);
            double dd = corner - (double)cam->e[a];
            d2 += dd * dd;
        }
        if (d2 > tfar) tfar = d2;
    }
    tfar = ec_sqrt(tfar);
    /* no sample past t_max is taken, so the ray length that must fit in
     * 2^24 samples is the nearer of t_max and the farthest domain point */
    tlen = tfar * 1.001;
    if (st->t_max > 0.0f && (double)st->t_max < tlen) tlen = st->t_max;
    *tfar_out = tfar;
    *tlen_out = tlen;
}

/* Checks the settings against the renderer and the camera *cam (already
 * set up). Writes nothing but the error message: r->fr is not touched. */
ec_status ec__validate_settings(ec_render *r, const ec_settings *st,
                                   const ec__camera *cam)
{
    float s_min, dt_f;
    double dt, tfar, tlen;
    if (st->method < EC_BRUTE || st->method >= EC_N_METHODS)
        return R_FAIL(r, EC_EINVAL, "settings: unknown method %d",
                      (int)st->method);
    if (!(r->methods & EC_METHOD_BIT(st->method)))
        return R_FAIL(r, EC_EINVAL,
                      "settings: method %s not in the renderer's method mask",
                      ec_method_name(st->method));
    if (st->ns < 1 || st->ns > EC_NS_MAX || (st->ns & (st->ns - 1)) != 0)
        return R_FAIL(r, EC_EINVAL,
                      "settings: ns %d must be a power of two in 1..%d",
                      (int)st->ns, EC_NS_MAX);
    if (!finite_f(st->step) || !finite_f(st->ert_eps) || !finite_f(st->t_max) ||
        !finite_f(st->ka) || !finite_f(st->kd) || !finite_f(st->ks) ||
        !finite_f(st->shininess) || !finite_f(st->k1) || !finite_f(st->k2))
        return R_FAIL(r, EC_ENONFINITE, "settings: non-finite value");
    if (st->step < 0.0f)
        return R_FAIL(r, EC_EINVAL, "settings: step %g < 0", (double)st->step);
    if (!(st->ert_eps >= 0.0f && st->ert_eps < 1.0f))
        return R_FAIL(r, EC_EINVAL, "settings: ert_eps %g not in [0, 1)",
                      (double)st->ert_eps);
    if (st->t_max < 0.0f)
        return R_FAIL(r, EC_EINVAL, "settings: t_max %g < 0", (double)st->t_max);
    if (st->ka < 0.0f || st->kd < 0.0f || st->ks < 0.0f ||
        st->shininess < 0.0f || st->k1 < 0.0f || st->k2 < 0.0f)
        return R_FAIL(r, EC_EINVAL, "settings: shading terms must be >= 0");
    if (st->isa < EC_ISA_AUTO || st->isa > EC_ISA_NEON)
        return R_FAIL(r, EC_EINVAL, "settings: unknown isa %d", (int)st->isa);
    if (!ec_isa_supported(st->isa))
        return R_FAIL(r, EC_EUNSUPPORTED,
                      "settings: isa %s not supported by this build or CPU",
                      ec_isa_name(st->isa));
    if (st->interp != EC_INTERP_TRILINEAR && st->interp != EC_INTERP_NEAREST)
        return R_FAIL(r, EC_EINVAL, "settings: unknown interp %d",
                      (int)st->interp);
    if (st->precision != EC_PRECISION_FLOAT &&
        st->precision != EC_PRECISION_DOUBLE)
        return R_FAIL(r, EC_EINVAL, "settings: unknown precision %d",
                      (int)st->precision);
    if (st->gradient < 0 || st->gradient >= EC_N_GRADIENTS)
        return R_FAIL(r, EC_EINVAL, "settings: unknown gradient %d",
                      (int)st->gradient);
    if (st->gradient == EC_GRADIENT_CELL && st->shade) {
        /* the cell gradient divides a difference by s, not 2 s: at the
         * volume limits (docs/LIMITS.md) its squared length could pass
         * FLT_MAX; refuse rather than shade with infinities */
        const ec_volume *v = r->vol;
        double sm = v->s[0] < v->s[1] ? v->s[0] : v->s[1];
        double g = ((double)v->vmax - (double)v->vmin) / (sm < v->s[2] ? sm : v->s[2]);
        if (3.0 * g * g * 1.0001 > (double)FLT_MAX)
            return R_FAIL(r, EC_EINVAL,
                          "settings: gradient cell: differences up to %g over "
                          "a spacing of %g mm overflow float; use voxel or field",
                          (double)v->vmax - (double)v->vmin,
                          (double)(sm < v->s[2] ? sm : v->s[2]));
    }
    if (st->max_level < -1)
        return R_FAIL(r, EC_EINVAL, "settings: max_level %d < -1",
                      (int)st->max_level);
    ray_lengths(r->vol, cam, st, &s_min, &dt_f, &tfar, &tlen);
    if (r->shared && dt_f != r->shared->dt_f)
        return R_FAIL(r, EC_EINVAL,
                      "settings: step %g mm differs from the %g mm the "
                      "renderer's shared classification was made for "
                      "(ec_class_create)", (double)dt_f,
                      (double)r->shared->dt_f);
    dt = dt_f;
    if (tlen / dt + 8.0 > 16777216.0 - 8.0)
        return R_FAIL(r, EC_EINVAL,
                      "settings: step %g mm too small for rays of %g mm "
                      "(more than 2^24 samples)", dt, tlen);
    return EC_OK;
}

/* ISA, interpolation, precision, gradient and the sampling kernels. */
static void derive_kernels(ec_render *r, const ec_settings *st)
{
    ec__frame *fr = &r->fr;
    const ec_volume *v = r->vol;
    fr->isa = st->isa == EC_ISA_AUTO ? ec_isa_best() : st->isa;
    fr->interp = st->interp;
    fr->precision = st->precision;
    fr->gradient = st->gradient;
    /* the SIMD kernels serve trilinear float; nearest and double run the
     * scalar reference kernels (simd/scalar.c) */
    if (st->interp == EC_INTERP_NEAREST) {
        fr->kern = ec__kern_nearest(v->type);
        fr->isa = EC_ISA_SCALAR;
    } else if (st->precision == EC_PRECISION_DOUBLE) {
        fr->kern = ec__kern_scalar(v->type);
        fr->isa = EC_ISA_SCALAR;
    } else {
        fr->kern = ec__kern_select(fr->isa, v);
        /* volumes beyond the kernels' 32-bit offsets run the scalar ones:
         * report what runs */
        if (fr->kern == ec__kern_scalar(v->type)) fr->isa = EC_ISA_SCALAR;
    }
}

/* March flags added to every ray from the requested outputs. */
static void derive_march_flags(ec_render *r)
{
    ec__frame *fr = &r->fr;
    /* render only what is asked: colour work only for RGBA, and rays that
     * stop at their first non-empty sample when no opacity is wanted */
    fr->mflags = (r->outputs & EC_OUT_RGBA) ? 0u : EC__M_ALPHA;
    if (!(r->outputs & (EC_OUT_RGBA | EC_OUT_ALPHA)))
        fr->mflags |= EC__M_FIRST;
}

/* Voxel-space eye, step, sample index limits and the opacity at which
 * rays stop; *dt_out the step in double, *tfar_out the distance to the
 * farthest domain corner. */
static void derive_step_and_limits(ec_render *r, const ec_settings *st,
                                   double *dt_out, double *tfar_out)
{
    ec__frame *fr = &r->fr;
    const ec_volume *v = r->vol;
    double dt, tfar, tlen;
    int a;
    for (a = 0; a < 3; a++) {
        double m;
        fr->ue[a] = (fr->cam.e[a] - v->o[a]) / v->s[a];
        /* near a face, |u| and |t_k ud| are at most m: three roundings
         * to nearest (t_k, t_k ud, ue + t_k ud) within 2^-24 of values up
         * to m, taken as 4 m 2^-24, plus what flush-to-zero can take;
         * 1e-9 m for the relative rounding of the double estimate
         * (m - ue) / (ud dt), added in units of ud dt */
        m = ec_fabs((double)fr->ue[a]) + (double)(v->n[a] - 1);
        fr->u_err[a] = 4.0 * 5.9604644775390625e-08 * m + 1e-37 + 1e-9 * m;
    }
    /* sample 0 is at u = ue + 0 ud = ue on every ray (0 ud is a signed
     * zero, and ue + -0 = ue): inside when ue is, whatever the direction */
    fr->eye_in = 1;
    for (a = 0; a < 3; a++)
        if (!(fr->ue[a] >= 0.0f && fr->ue[a] <= (float)(v->n[a] - 1)))
            fr->eye_in = 0;
    ray_lengths(v, &fr->cam, st, &fr->s_min, &fr->dt, &tfar, &tlen);
    dt = fr->dt;
    fr->t_far = tfar * 1.001 + 4.0 * dt;
    fr->k_max = (int32_t)(tlen / dt) + 8;
    if (st->t_max > 0.0f) {
        double q = (double)st->t_max / dt;  /* may exceed INT32_MAX */
        int32_t k = q < (double)fr->k_max ? (int32_t)q : fr->k_max;
        while (k > 0 && ec__sample_t(fr, k) > st->t_max) k--;
        while (k < fr->k_max && ec__sample_t(fr, k + 1) <= st->t_max) k++;
        fr->k_tmax = k;
    } else {
        fr->k_tmax = fr->k_max;
    }
    fr->a_stop = 1.0f - st->ert_eps;
    fr->a_stop_d = 1.0 - (double)st->ert_eps;
    *dt_out = dt;
    *tfar_out = tfar;
}

/* Shading terms. */
static void derive_shading(ec__frame *fr, const ec_settings *st)
{
    fr->shade.on = st->shade != 0;
    fr->shade.ka = st->ka;
    fr->shade.kd = st->kd;
    fr->shade.ks = st->ks;
    fr->shade.shininess = st->shininess;
    fr->shade.k1 = st->k1;
    fr->shade.k2 = st->k2;
    ec__shade_derive(&fr->shade);
}

/* Volume, pyramid, classification, method and the output buffers. */
static void bind_frame_data(ec_render *r, const ec_settings *st)
{
    ec__frame *fr = &r->fr;
    const ec_volume *v = r->vol;
    int a;
    fr->vol = v;
    fr->pyr = r->pyr;
    fr->cls = &ec__render_class(r)->c;
    fr->leaf = r->pyr->leaf;
    for (a = 0; a < 3; a++) {
        fr->n[a] = v->n[a];
        fr->nc[a] = v->n[a] - 1;
    }
    fr->method = st->method;
    fr->w = r->w;
    fr->h = r->h;
    fr->rgba = r->rgba;
    fr->z = r->z;
    fr->s = r->s;
    fr->alpha = r->a;
    fr->rgba_rs = r->rs[0];
    fr->z_rs = r->rs[1];
    fr->s_rs = r->rs[2];
    fr->alpha_rs = r->rs[3];
    fr->dv = r->dv;
    fr->db = r->db;
    fr->sb = r->sb;
    fr->sbdir = r->sbdir;
    fr->sbtile = r->sbtile;
    /* the rows' bounds follow the tiles' (none without EC_PROGRESSIVE) */
    fr->sbrow = r->sbtile ? r->sbtile + (size_t)((r->w + 7) / 8) *
                                        (size_t)((r->h + 7) / 8)
                          : NULL;
    fr->sbdirty = r->sbdirty;
    fr->sb_valid = 0;
    fr->kfirst = r->kfirst;
    fr->dist = r->shared && r->shared->dmap ? r->shared->dmap : r->dist.d;
    fr->leaf_shift = -1;
    for (a = 1; a <= 5; a++)
        if (fr->leaf == (1 << a)) fr->leaf_shift = a;
}

/* Corridors need the float rounding of sample positions, at most
 * 4 m 2^-24 cells with m the largest |u| involved, far below the slack
 * eta (docs/ALGORITHM.md): eta = max(1/16, 64 * that), and no corridors
 * when that exceeds 1/4 (eyes very far from the volume). */
static void derive_corridor_slack(ec_render *r)
{
    ec__frame *fr = &r->fr;
    const ec_volume *v = r->vol;
    int a;
    double m = 0.0, eps;
    for (a = 0; a < 3; a++) {
        double ue = ec_fabs(((double)fr->cam.e[a] - v->o[a]) / v->s[a]);
        if (ue > m) m = ue;
        if ((double)v->n[a] > m) m = v->n[a];
    }
    eps = 4.0 * m * ec_ldexp(1.0, -24);
    fr->eta = 64.0 * eps > 1.0 / 16.0 ? 64.0 * eps : 1.0 / 16.0;
    fr->corridors = fr->eta <= 0.25;
}

/* Corridor caps (docs/ALGORITHM.md, Lemma 2). The unit directions of two
 * pixels o pixels apart (along a row or a column) differ by at most o
 * times the pitch of the image plane at distance 1, plus the rounding of
 * their computation (the relative and absolute margins); a separation
 * rate of that over s_min cells per mm keeps a neighbour's corridor valid
 * up to (1 - eta) * shell * s_min / that. */
double ec__corridor_cap(const ec__frame *fr, double o)
{
    return (1.0 - fr->eta) * (double)fr->cls->shell * (double)fr->s_min /
           (o * fr->pitch * (1.0 + 1.0 / 64.0) + 4e-6);
}

/* The image-plane pitch and the DDA cap: no reader uses a corridor beyond
 * the cap of the nearest neighbours (one pixel). */
static void derive_dda_caps(ec_render *r, double tfar)
{
    ec__frame *fr = &r->fr;
    double px = 2.0 * (double)fr->cam.t * (double)fr->cam.a / (double)r->w;
    double py = 2.0 * (double)fr->cam.t / (double)r->h;
    fr->pitch = px > py ? px : py;
    fr->t_cap = ec__corridor_cap(fr, 1.0);
    if (fr->t_cap > tfar) fr->t_cap = tfar;
}

/* Sets up r->fr for a frame: the camera, then the settings are checked
 * and the frame's values derived in a fixed order. */
ec_status ec__setup_frame(ec_render *r, const ec_camera *cam,
                             const ec_settings *st)
{
    ec__frame *fr = &r->fr;
    const char *why;
    ec_status s;
    double dt, tfar, lref;
    s = ec__camera_setup(&fr->cam, cam, r->w, r->h, &why);
    if (s != EC_OK) return R_FAIL(r, s, "%s", why);
    s = ec__validate_settings(r, st, &fr->cam);
    if (s != EC_OK) return s;
    derive_kernels(r, st);
    derive_march_flags(r);
    derive_step_and_limits(r, st, &dt, &tfar);
    derive_shading(fr, st);
    bind_frame_data(r, st);
    lref = ec__render_class(r)->lref > 0.0f
           ? (double)ec__render_class(r)->lref : (double)fr->s_min;
    prepare_tf(r, dt, lref);
    derive_corridor_slack(r);
    derive_dda_caps(r, tfar);
    return EC_OK;
}

/* The settings as ec_render_run reads them (NULL: defaults). */
ec_status ec__copy_settings(ec_render *r, const ec_settings *settings,
                               ec_settings *st)
{
    ec_settings_init(st);
    if (settings) {
        size_t n = settings->struct_size;
        if (n < sizeof(size_t))
            return R_FAIL(r, EC_EINVAL, "run: settings->struct_size not set");
        ec_memcpy(st, settings, n < sizeof *st ? n : sizeof *st);
        st->struct_size = sizeof *st;
    }
    return EC_OK;
}
