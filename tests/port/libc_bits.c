/* SPDX-License-Identifier: MIT */
/*
 * make musl-gate: one program built twice, against glibc and against musl
 * (static), whose output lines must be identical. It prints a 64-bit
 * FNV-1a hash of
 *   - the RGBA and Z of renders of a built-in phantom (every method, float
 *     and double precision, integer and non-integer shininess, several
 *     fields of view and steps, 1 and 3 threads): the image's dependence
 *     on the C library;
 *   - the library's own tan, sin, atan and pow over grids of inputs;
 *   - the C library's powf, which the shading uses, over the exponents and
 *     bases the renderer gives it: the stated dependence, tested.
 * Lines starting with "info" are the C library's own tan, pow, atan and
 * sin over the same grids, printed only to show whether the two libraries
 * differ there (make musl-gate reports them, does not compare them).
 * Exit status 0 unless a call failed. No cmocka, no I/O part: the core
 * and the C library only.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "endocast.h"
#include "ec_math.h"

#define W 64
#define H 48
#define N 40

static uint64_t fnv(uint64_t h, const void *p, size_t n)
{
    const unsigned char *b = (const unsigned char *)p;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= b[i];
        h *= 0x100000001b3u;
    }
    return h;
}
#define FNV0 0xcbf29ce484222325u

static int fails;
#define TRY(x)                                                     \
    do {                                                           \
        ec_status s_ = (x);                                        \
        if (s_ != EC_OK) {                                         \
            fprintf(stderr, "%s: %s\n", #x, ec_status_str(s_));    \
            fails++;                                               \
        }                                                          \
    } while (0)

/* A bent tube with a wall, ridges and integer noise: u16, anisotropic. */
static void phantom(uint16_t *v)
{
    uint32_t rng = 12345u;
    int32_t i, j, k;
    for (k = 0; k < N; k++)
        for (j = 0; j < N; j++)
            for (i = 0; i < N; i++) {
                int32_t cx = 20 + (k - 20) * (k - 20) / 40, cy = 20;
                int32_t dx = i - cx, dy = j - cy, r2 = dx * dx + dy * dy;
                int32_t val = 300;
                rng = rng * 1664525u + 1013904223u;
                if (r2 < 64) val = 50;
                else if (r2 < 110) val = 1200 + (int32_t)(k % 7) * 40;
                val += (int32_t)(rng >> 24) - 128;
                v[i + N * (j + N * k)] = (uint16_t)val;
            }
}

static void renders(void)
{
    static uint16_t vox[N * N * N];
    static const float nodes[] = {
        0.0f, 0.0f, 0.0f, 0.0f, 0.0f,
        500.0f, 0.0f, 0.0f, 0.0f, 0.0f,
        900.0f, 0.8f, 0.5f, 0.4f, 0.03f,
        1300.0f, 1.0f, 0.9f, 0.8f, 0.6f,
        2000.0f, 1.0f, 1.0f, 1.0f, 1.0f};
    static const float fovs[3] = {31.7f, 90.0f, 151.3f};
    static const float steps[2] = {0.0f, 0.37f};
    ec_ctx *ctx = NULL;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_volume_desc d;
    int32_t th;
    phantom(vox);
    TRY(ec_ctx_create(NULL, &ctx));
    ec_volume_desc_init(&d);
    d.nx = d.ny = d.nz = N;
    d.type = EC_U16;
    d.spacing[0] = 0.7f;
    d.spacing[1] = 0.7f;
    d.spacing[2] = 1.1f;
    d.data = vox;
    TRY(ec_volume_create(ctx, &d, &vol));
    TRY(ec_pyramid_build(ctx, vol, 4, &pyr));
    TRY(ec_tf_create_from_nodes(ctx, nodes, 5, 0, 0.0f, &tf));
    if (fails) exit(1);
    for (th = 1; th <= 3; th += 2) {
        ec_render_desc rd;
        ec_render *r = NULL;
        int32_t m, prec, sh, f, s;
        ec_render_desc_init(&rd);
        rd.width = W;
        rd.height = H;
        rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
        rd.n_threads = th;
        rd.methods = EC_METHODS_ALL;
        TRY(ec_render_create(ctx, pyr, &rd, &r));
        TRY(ec_render_set_tf(r, tf));
        if (fails) exit(1);
        for (m = 0; m < EC_N_METHODS; m++)
            for (prec = 0; prec < 2; prec++)
                for (sh = 0; sh < 2; sh++)
                    for (f = 0; f < 3; f++)
                        for (s = 0; s < 2; s++) {
                            ec_camera cam;
                            ec_settings st;
                            uint64_t h = FNV0;
                            memset(&cam, 0, sizeof cam);
                            cam.eye[0] = 20.0f * 0.7f;
                            cam.eye[1] = 20.0f * 0.7f;
                            cam.eye[2] = 1.5f;
                            cam.forward[0] = 0.15f;
                            cam.forward[1] = 0.05f;
                            cam.forward[2] = 1.0f;
                            cam.up[1] = 1.0f;
                            cam.fov_deg = fovs[f];
                            ec_settings_init(&st);
                            st.method = m;
                            st.precision = prec;
                            st.shininess = sh ? 7.3f : 20.0f;
                            st.step = steps[s];
                            TRY(ec_render_run(r, &cam, &st, NULL, NULL, NULL));
                            h = fnv(h, ec_render_output(r, EC_OUT_RGBA),
                                    sizeof(float) * 4 * W * H);
                            h = fnv(h, ec_render_output(r, EC_OUT_DEPTH),
                                    sizeof(float) * W * H);
                            printf("render threads=%d method=%s precision=%d "
                                   "shininess=%s fov=%g step=%g %016llx\n",
                                   (int)th, ec_method_name(m), (int)prec,
                                   sh ? "7.3" : "20", (double)fovs[f],
                                   (double)steps[s], (unsigned long long)h);
                        }
        ec_render_destroy(r);
    }
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    ec_ctx_destroy(ctx);
}

static uint64_t rs = 88172645463325252u;
static double u01(void)
{
    rs ^= rs << 13;
    rs ^= rs >> 7;
    rs ^= rs << 17;
    return (double)(rs >> 11) * (1.0 / 9007199254740992.0);
}

static void functions(void)
{
    uint64_t own[4] = {FNV0, FNV0, FNV0, FNV0}, lib[4] = {FNV0, FNV0, FNV0, FNV0};
    uint64_t pf = FNV0;
    int32_t i, diff[4] = {0, 0, 0, 0};
    static const char *const names[4] = {"tan", "sin", "atan", "pow"};
    for (i = 0; i < 1000000; i++) {
        double x = u01() * 1.5707963267948966, y = u01() * 20.0;
        double a = u01(), e = u01() * 8.0;
        double o[4], l[4];
        int32_t k;
        o[0] = ec__tan(x);
        l[0] = tan(x);
        o[1] = ec__sin(x);
        l[1] = sin(x);
        o[2] = ec__atan(y);
        l[2] = atan(y);
        o[3] = ec__pow(a, e);
        l[3] = pow(a, e);
        for (k = 0; k < 4; k++) {
            own[k] = fnv(own[k], &o[k], sizeof o[k]);
            lib[k] = fnv(lib[k], &l[k], sizeof l[k]);
            diff[k] += memcmp(&o[k], &l[k], sizeof o[k]) != 0;
        }
    }
    for (i = 0; i < 4; i++) {
        printf("own %s %016llx\n", names[i], (unsigned long long)own[i]);
        printf("info libm %s %016llx (the own one differs from it on %d of "
               "1000000 inputs)\n",
               names[i], (unsigned long long)lib[i], (int)diff[i]);
    }
    /* powf(c, e): c the cosine in [0, 1] (every 97th float), e the
     * non-integer shininess values a user may set */
    {
        static const float es[6] = {0.5f, 1.7f, 7.3f, 12.5f, 33.3f, 127.9f};
        uint32_t b;
        int32_t k;
        for (k = 0; k < 6; k++)
            for (b = 0; b <= 0x3f800000u; b += 97) {
                float c, p;
                memcpy(&c, &b, sizeof c);
                p = powf(c, es[k]);
                pf = fnv(pf, &p, sizeof p);
            }
        printf("libm powf %016llx\n", (unsigned long long)pf);
    }
}

int main(void)
{
    renders();
    functions();
    return fails ? 1 : 0;
}
