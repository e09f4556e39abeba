/* SPDX-License-Identifier: MIT */
/*
 * PNG writers of the optional I/O part (8-bit RGBA of a float RGBA image,
 * 8-bit grey of a float plane), through libpng's classic API, and
 * ec_io_features(). Without EC_WITH_PNG the writers return EC_EUNSUPPORTED.
 *
 * libpng reports errors by longjmp: the error callback records the message
 * and jumps back into png_write_all(), whose only job after setjmp is to
 * call libpng; no local variable is read after the jump, so nothing needs
 * to be volatile. The default handlers (which print to stderr) are never
 * used. On failure a partial file may remain at path (it is not removed:
 * path may name a device or a file the caller owns).
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "endocast.h"
#include "ec_io.h"
#include "io_internal.h"

#if defined(EC_WITH_PNG) && EC_WITH_PNG
#include <png.h>
#define PNG_BUILT 1
#else
#define PNG_BUILT 0
#endif

uint32_t ec_io_features(void)
{
    uint32_t f = 0;
#if defined(EC_WITH_PNG) && EC_WITH_PNG
    f |= EC_IO_PNG;
#endif
#if defined(EC_WITH_EXR) && EC_WITH_EXR
    f |= EC_IO_EXR;
#endif
#if defined(EC_WITH_ZLIB) && EC_WITH_ZLIB
    f |= EC_IO_GZIP;
#endif
#if defined(EC_WITH_DICOM) && EC_WITH_DICOM
    f |= EC_IO_DICOM;
#endif
    return f;
}


#if PNG_BUILT

typedef struct png_err_state {
    char text[200];
} png_err_state;

static void png_on_error(png_structp png, png_const_charp text)
{
    png_err_state *es = (png_err_state *)png_get_error_ptr(png);
    if (es != NULL)
        snprintf(es->text, sizeof es->text, "%s",
                 text != NULL ? text : "libpng error");
    png_longjmp(png, 1);
}

static void png_on_warning(png_structp png, png_const_charp text)
{
    (void)png;
    (void)text;
}

/* Everything that may longjmp. Returns 0 on success, 1 after a libpng
 * error. */
static int png_write_all(png_structp png, png_infop info, FILE *fp,
                         const unsigned char *pix, png_uint_32 w,
                         png_uint_32 h, int color_type, size_t stride)
{
    png_uint_32 y;
    if (setjmp(png_jmpbuf(png)))
        return 1;
    png_init_io(png, fp);
    png_set_IHDR(png, info, w, h, 8, color_type, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (y = 0; y < h; ++y)
        png_write_row(png, pix + (size_t)y * stride);
    png_write_end(png, info);
    return 0;
}

/* Writes w*h pixels of `channels` bytes (1: grey, 4: RGBA) to path. */
static ec_status png_write8(const char *path, const unsigned char *pix,
                            int32_t w, int32_t h, int channels, char *msg,
                            size_t msg_size)
{
    png_err_state es;
    png_structp png;
    png_infop info;
    FILE *fp;
    int failed;
    int close_failed;
    int write_failed;
    int err;

    fp = fopen(path, "wb");
    if (fp == NULL) {
        ec__io_msg(msg, msg_size, "cannot open '%s' for writing: %s", path,
                strerror(errno));
        return EC_EIO;
    }
    es.text[0] = '\0';
    png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &es, png_on_error,
                                  png_on_warning);
    info = png != NULL ? png_create_info_struct(png) : NULL;
    if (png == NULL || info == NULL) {
        png_destroy_write_struct(&png, &info);
        fclose(fp);
        ec__io_msg(msg, msg_size, "out of memory creating the PNG writer");
        return EC_ENOMEM;
    }
    failed = png_write_all(png, info, fp, pix, (png_uint_32)w,
                           (png_uint_32)h,
                           channels == 4 ? PNG_COLOR_TYPE_RGBA
                                         : PNG_COLOR_TYPE_GRAY,
                           (size_t)w * (size_t)channels);
    png_destroy_write_struct(&png, &info);
    errno = 0;
    write_failed = fflush(fp) != 0 || ferror(fp);
    err = errno;
    close_failed = fclose(fp) != 0;
    if (close_failed && err == 0)
        err = errno;
    if (failed || write_failed || close_failed) {
        if (failed)
            ec__io_msg(msg, msg_size, "writing PNG '%s' failed: %s", path,
                    es.text[0] != '\0' ? es.text : "libpng error");
        else
            ec__io_msg(msg, msg_size, "writing PNG '%s' failed: %s", path,
                    err != 0 ? strerror(err) : "write error");
        return EC_EIO;
    }
    return EC_OK;
}

/* Common argument checks; *bytes = w*h*channels. */
static ec_status png_check(const char *path, const void *data, int32_t w,
                           int32_t h, size_t channels, size_t *bytes,
                           const char *fn, char *msg, size_t msg_size)
{
    size_t n;
    if (path == NULL || data == NULL) {
        ec__io_msg(msg, msg_size, "%s: NULL argument", fn);
        return EC_EINVAL;
    }
    if (w < 1 || h < 1) {
        ec__io_msg(msg, msg_size, "%s: image size %dx%d", fn, (int)w, (int)h);
        return EC_EINVAL;
    }
    n = (size_t)w;
    if (n > SIZE_MAX / (size_t)h || n * (size_t)h > SIZE_MAX / channels / 4) {
        ec__io_msg(msg, msg_size, "%s: image size %dx%d overflows", fn, (int)w,
                (int)h);
        return EC_EOVERFLOW;
    }
    *bytes = n * (size_t)h * channels;
    return EC_OK;
}

/* round(255 * clamp(v, 0, 1)), NaN -> 0. */
static unsigned char png_unit_to_u8(float v)
{
    double d = (double)v;
    if (!(d > 0.0))
        return 0; /* also NaN */
    if (d >= 1.0)
        return 255;
    return (unsigned char)round(d * 255.0);
}

#endif /* PNG_BUILT */

ec_status ec_io_write_png(const char *path, const float *rgba,
                          int32_t width, int32_t height, char *msg,
                          size_t msg_size)
{
#if PNG_BUILT
    size_t bytes = 0, i;
    unsigned char *pix;
    ec_status st = png_check(path, rgba, width, height, 4, &bytes,
                             "ec_io_write_png", msg, msg_size);
    if (st != EC_OK)
        return st;
    pix = (unsigned char *)malloc(bytes);
    if (pix == NULL) {
        ec__io_msg(msg, msg_size, "ec_io_write_png: out of memory");
        return EC_ENOMEM;
    }
    for (i = 0; i < bytes; ++i)
        pix[i] = png_unit_to_u8(rgba[i]);
    st = png_write8(path, pix, width, height, 4, msg, msg_size);
    free(pix);
    return st;
#else
    (void)path;
    (void)rgba;
    (void)width;
    (void)height;
    ec__io_msg(msg, msg_size,
            "the PNG writer was not built (libpng was not found at build "
            "time: install libpng-dev and rebuild)");
    return EC_EUNSUPPORTED;
#endif
}

ec_status ec_io_write_png_gray(const char *path, const float *plane,
                               int32_t width, int32_t height, float lo,
                               float hi, char *msg, size_t msg_size)
{
#if PNG_BUILT
    size_t bytes = 0, i;
    unsigned char *pix;
    double dlo = (double)lo, range = (double)hi - (double)lo;
    ec_status st = png_check(path, plane, width, height, 1, &bytes,
                             "ec_io_write_png_gray", msg, msg_size);
    if (st != EC_OK)
        return st;
    if (!isfinite(lo) || !isfinite(hi)) {
        ec__io_msg(msg, msg_size, "ec_io_write_png_gray: lo/hi not finite");
        return EC_ENONFINITE;
    }
    pix = (unsigned char *)malloc(bytes);
    if (pix == NULL) {
        ec__io_msg(msg, msg_size, "ec_io_write_png_gray: out of memory");
        return EC_ENOMEM;
    }
    for (i = 0; i < bytes; ++i) {
        double v = (double)plane[i];
        double t;
        if (!isfinite(v)) {
            pix[i] = 0;
            continue;
        }
        if (range != 0.0)
            t = (v - dlo) / range;
        else
            t = v <= dlo ? 0.0 : 1.0; /* lo == hi: at or nearer is white */
        if (t < 0.0)
            t = 0.0;
        if (t > 1.0)
            t = 1.0;
        pix[i] = (unsigned char)round(255.0 * (1.0 - t));
    }
    st = png_write8(path, pix, width, height, 1, msg, msg_size);
    free(pix);
    return st;
#else
    (void)path;
    (void)plane;
    (void)width;
    (void)height;
    (void)lo;
    (void)hi;
    ec__io_msg(msg, msg_size,
            "the PNG writer was not built (libpng was not found at build "
            "time: install libpng-dev and rebuild)");
    return EC_EUNSUPPORTED;
#endif
}
