/* SPDX-License-Identifier: MIT */
/*
 * Camera and primary rays (SPEC 3), all in float as the spec writes them:
 * f normalized, r = normalize(f x u), u' = r x f,
 * px = (2*(x+0.5)/W - 1)*t*a, py = (1 - 2*(y+0.5)/H)*t,
 * d = normalize(f + px*r + py*u'), normalize dividing by sqrtf(dot).
 * tan(theta/2) is evaluated in double and rounded once to float.
 */
#include "camera.h"
#include "cpu.h"
#include "ec_math.h"

static int finite3(const float v[3])
{
    int a;
    for (a = 0; a < 3; a++)
        if (!(v[a] == v[a] && v[a] - v[a] == 0.0f)) return 0;
    return 1;
}

static void cross(const float a[3], const float b[3], float o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

static float norm3(const float v[3])
{
    return ec_sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

ec_status ec__camera_setup(ec__camera *c, const ec_camera *cam, int32_t w,
                           int32_t h, const char **why)
{
    float fl, rl, fu[3];
    double ff = 0, uu = 0, cc = 0;
    int a;
    *why = "";
    if (!finite3(cam->eye) || !finite3(cam->forward) || !finite3(cam->up) ||
        !(cam->fov_deg == cam->fov_deg && cam->fov_deg - cam->fov_deg == 0.0f)) {
        *why = "camera: non-finite eye, forward, up or fov";
        return EC_ENONFINITE;
    }
    if (!(cam->fov_deg > 0.0f && cam->fov_deg < 180.0f)) {
        *why = "camera: fov must be in (0, 180) degrees";
        return EC_EINVAL;
    }
    if (w < 1 || h < 1) {
        *why = "camera: image size must be >= 1";
        return EC_EINVAL;
    }
    for (a = 0; a < 3; a++) {
        if (ec_fabsf(cam->eye[a]) > EC_EYE_MAX_ABS) {
            *why = "camera: |eye| > 1e8 mm";
            return EC_EINVAL;
        }
        if (ec_fabsf(cam->forward[a]) > 1e18f || ec_fabsf(cam->up[a]) > 1e18f) {
            *why = "camera: forward/up components too large (> 1e18)";
            return EC_EINVAL;
        }
    }
    /* the parallel test in double: exact enough for any float input */
    {
        double f3[3], u3[3], x3[3];
        for (a = 0; a < 3; a++) {
            f3[a] = cam->forward[a];
            u3[a] = cam->up[a];
        }
        x3[0] = f3[1] * u3[2] - f3[2] * u3[1];
        x3[1] = f3[2] * u3[0] - f3[0] * u3[2];
        x3[2] = f3[0] * u3[1] - f3[1] * u3[0];
        for (a = 0; a < 3; a++) {
            ff += f3[a] * f3[a];
            uu += u3[a] * u3[a];
            cc += x3[a] * x3[a];
        }
    }
    if (!(ff > 1e-30)) {
        *why = "camera: forward vector is zero or too small";
        return EC_EINVAL;
    }
    if (!(uu > 1e-30)) {
        *why = "camera: up vector is zero or too small";
        return EC_EINVAL;
    }
    if (!(cc > 1e-12 * ff * uu)) {
        *why = "camera: forward and up are parallel";
        return EC_EINVAL;
    }
    fl = norm3(cam->forward);
    for (a = 0; a < 3; a++) {
        c->e[a] = cam->eye[a];
        c->f[a] = cam->forward[a] / fl;
    }
    cross(c->f, cam->up, fu);
    rl = norm3(fu);
    if (!(rl > 0.0f)) {
        *why = "camera: forward and up are parallel";
        return EC_EINVAL;
    }
    for (a = 0; a < 3; a++) c->r[a] = fu[a] / rl;
    cross(c->r, c->f, c->u);
    c->t = (float)ec__tan((double)cam->fov_deg * 3.14159265358979323846 / 360.0);
    c->a = (float)w / (float)h;
    c->w = w;
    c->h = h;
    return EC_OK;
}

void ec__camera_v(const ec__camera *c, int32_t x, int32_t y, float v[3])
{
    float px = (2.0f * ((float)x + 0.5f) / (float)c->w - 1.0f) * c->t * c->a;
    float py = (1.0f - 2.0f * ((float)y + 0.5f) / (float)c->h) * c->t;
    int a;
    for (a = 0; a < 3; a++) v[a] = c->f[a] + px * c->r[a] + py * c->u[a];
}

void ec__camera_dir(const ec__camera *c, int32_t x, int32_t y, float d[3])
{
    float v[3], l;
    int a;
    ec__camera_v(c, x, y, v);
    l = norm3(v);
    for (a = 0; a < 3; a++) d[a] = v[a] / l;
}

ec_status ec_camera_ray(const ec_camera *cam, int32_t width, int32_t height,
                        int32_t x, int32_t y, float dir[3])
{
    ec__camera c;
    const char *why;
    ec_status s;
    uint32_t fpu;
    if (!cam || !dir) return EC_EINVAL;
    if (x < 0 || y < 0 || x >= width || y >= height) return EC_EINVAL;
    /* the frame's FPU mode, so that the bits are the renderer's */
    fpu = ec__fpu_enter();
    s = ec__camera_setup(&c, cam, width, height, &why);
    if (s == EC_OK) ec__camera_dir(&c, x, y, dir);
    ec__fpu_leave(fpu);
    return s;
}
