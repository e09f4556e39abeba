/* SPDX-License-Identifier: MIT */
/*
 * PNG writers of the optional I/O part (8-bit RGBA of a float RGBA image,
 * 8-bit grey of a float plane), through libpng's classic API, and
 * ec_io_features(). Without EC_WITH_PNG the writers return EC_EUNSUPPORTED.
 *
 * Every PNG is encoded in memory (ec_io_encode_png, ec_io_encode_png_gray:
 * libpng's write callback appends to a block from the options' allocator);
 * the file writers encode, then write the bytes, so a file and an encode of
 * the same image are the same bytes.
 *
 * libpng reports errors by longjmp: the error callback records the message
 * and jumps back into png_write_all(), whose only job after setjmp is to
 * call libpng; no local variable is read after the jump, so nothing needs
 * to be volatile. The default handlers (which print to stderr) are never
 * used. On a write failure a partial file may remain at path (it is not
 * removed: path may name a device or a file the caller owns).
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

/* The growing output of an encode: blocks from the options' allocator,
 * doubled as libpng writes (ec_allocator has no realloc). */
typedef struct png_mem {
    const ec_io_read_options *o;
    unsigned char *p;
    size_t n, cap;
    int oom;
} png_mem;

static void png_mem_write(png_structp png, png_bytep data, png_size_t len)
{
    png_mem *m = (png_mem *)png_get_io_ptr(png);
    if (len > m->cap - m->n) {
        size_t cap = m->cap != 0 ? m->cap : 4096;
        unsigned char *q;
        while (cap - m->n < len) {
            if (cap > SIZE_MAX / 2) {
                m->oom = 1;
                png_error(png, "encoded PNG too large");
            }
            cap *= 2;
        }
        q = (unsigned char *)ec__io_realloc(m->o, m->p, m->n, cap);
        if (q == NULL) {
            m->oom = 1;
            png_error(png, "out of memory");
        }
        m->p = q;
        m->cap = cap;
    }
    memcpy(m->p + m->n, data, len);
    m->n += len;
}

static void png_mem_flush(png_structp png)
{
    (void)png;
}

/* Everything that may longjmp. Returns 0 on success, 1 after a libpng
 * error. */
static int png_write_all(png_structp png, png_infop info, png_mem *m,
                         const unsigned char *pix, png_uint_32 w,
                         png_uint_32 h, int color_type, size_t stride)
{
    png_uint_32 y;
    if (setjmp(png_jmpbuf(png)))
        return 1;
    png_set_write_fn(png, m, png_mem_write, png_mem_flush);
    png_set_IHDR(png, info, w, h, 8, color_type, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (y = 0; y < h; ++y)
        png_write_row(png, pix + (size_t)y * stride);
    png_write_end(png, info);
    return 0;
}

/* Encodes w*h pixels of `channels` bytes (1: grey, 4: RGBA) into *m (its
 * allocator set, nothing held yet). On failure m holds nothing. */
static ec_status png_encode8(const unsigned char *pix, int32_t w, int32_t h,
                             int channels, png_mem *m, const char *fn,
                             char *msg, size_t msg_size)
{
    png_err_state es;
    png_structp png;
    png_infop info;
    int failed;

    es.text[0] = '\0';
    png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &es, png_on_error,
                                  png_on_warning);
    info = png != NULL ? png_create_info_struct(png) : NULL;
    if (png == NULL || info == NULL) {
        png_destroy_write_struct(&png, &info);
        ec__io_msg(msg, msg_size, "%s: out of memory creating the PNG "
                   "writer", fn);
        return EC_ENOMEM;
    }
    failed = png_write_all(png, info, m, pix, (png_uint_32)w, (png_uint_32)h,
                           channels == 4 ? PNG_COLOR_TYPE_RGBA
                                         : PNG_COLOR_TYPE_GRAY,
                           (size_t)w * (size_t)channels);
    png_destroy_write_struct(&png, &info);
    if (failed) {
        ec__io_free(m->o, m->p);
        m->p = NULL;
        m->n = m->cap = 0;
        ec__io_msg(msg, msg_size, "%s: %s", fn,
                   es.text[0] != '\0' ? es.text : "libpng error");
        return m->oom ? EC_ENOMEM : EC_EIO;
    }
    return EC_OK;
}

/* Writes n bytes to path. */
static ec_status png_write_file(const char *path, const void *p, size_t n,
                                char *msg, size_t msg_size)
{
    FILE *fp;
    int write_failed, close_failed, err;

    fp = fopen(path, "wb");
    if (fp == NULL) {
        ec__io_msg(msg, msg_size, "cannot open '%s' for writing: %s", path,
                strerror(errno));
        return EC_EIO;
    }
    errno = 0;
    write_failed = fwrite(p, 1, n, fp) != n;
    write_failed |= fflush(fp) != 0 || ferror(fp);
    err = errno;
    close_failed = fclose(fp) != 0;
    if (close_failed && err == 0)
        err = errno;
    if (write_failed || close_failed) {
        ec__io_msg(msg, msg_size, "writing PNG '%s' failed: %s", path,
                err != 0 ? strerror(err) : "write error");
        return EC_EIO;
    }
    return EC_OK;
}

/* Common argument checks of an image of w x h pixels of `channels` floats
 * with rows row_bytes apart (0: packed); *bytes = w*h*channels (the 8-bit
 * pixels), *stride the row step in floats. */
static ec_status png_check(const void *data, int32_t w, int32_t h,
                           size_t channels, size_t row_bytes, size_t *bytes,
                           size_t *stride, const char *fn, char *msg,
                           size_t msg_size)
{
    size_t n;
    if (data == NULL) {
        ec__io_msg(msg, msg_size, "%s: NULL image", fn);
        return EC_EINVAL;
    }
    if (w < 1 || h < 1) {
        ec__io_msg(msg, msg_size, "%s: image size %dx%d", fn, (int)w, (int)h);
        return EC_EINVAL;
    }
    if ((uint64_t)w > (uint64_t)PNG_UINT_31_MAX ||
        (uint64_t)h > (uint64_t)PNG_UINT_31_MAX) {
        ec__io_msg(msg, msg_size, "%s: image size %dx%d too large for PNG",
                   fn, (int)w, (int)h);
        return EC_EOVERFLOW;
    }
    n = (size_t)w;
    if (n > SIZE_MAX / (size_t)h || n * (size_t)h > SIZE_MAX / channels / 4) {
        ec__io_msg(msg, msg_size, "%s: image size %dx%d overflows", fn, (int)w,
                (int)h);
        return EC_EOVERFLOW;
    }
    if (row_bytes == 0)
        row_bytes = n * channels * sizeof(float);
    if (row_bytes % sizeof(float) != 0 ||
        row_bytes < n * channels * sizeof(float)) {
        ec__io_msg(msg, msg_size, "%s: row_bytes %lu is not a multiple of 4 "
                   "of at least %lu (the packed row)", fn,
                   (unsigned long)row_bytes,
                   (unsigned long)(n * channels * sizeof(float)));
        return EC_EINVAL;
    }
    if ((size_t)(h - 1) > (SIZE_MAX - n * channels * sizeof(float)) / row_bytes) {
        ec__io_msg(msg, msg_size, "%s: image of %dx%d with rows %lu bytes "
                   "apart overflows", fn, (int)w, (int)h,
                   (unsigned long)row_bytes);
        return EC_EOVERFLOW;
    }
    *bytes = n * (size_t)h * channels;
    *stride = row_bytes / sizeof(float);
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

/* The 8-bit pixels of an RGBA image. */
static void png_rgba8(const float *rgba, int32_t w, int32_t h, size_t stride,
                      unsigned char *pix)
{
    size_t x, y, rw = 4 * (size_t)w;
    for (y = 0; y < (size_t)h; ++y) {
        const float *row = rgba + y * stride;
        for (x = 0; x < rw; ++x)
            *pix++ = png_unit_to_u8(row[x]);
    }
}

/* The 8-bit pixels of a grey plane: [lo, hi] to [255, 0], non-finite 0. */
static void png_gray8(const float *plane, int32_t w, int32_t h, size_t stride,
                      float lo, float hi, unsigned char *pix)
{
    double dlo = (double)lo, range = (double)hi - (double)lo;
    size_t x, y;
    for (y = 0; y < (size_t)h; ++y) {
        const float *row = plane + y * stride;
        for (x = 0; x < (size_t)w; ++x) {
            double v = (double)row[x];
            double t;
            if (!isfinite(v)) {
                *pix++ = 0;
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
            *pix++ = (unsigned char)round(255.0 * (1.0 - t));
        }
    }
}

/* The encoders' common part: checks, 8-bit pixels, encoding into memory
 * from the resolved options o. gray: a plane mapped by lo/hi. */
static ec_status png_encode_float(const float *img, int32_t w, int32_t h,
                                  size_t row_bytes, int gray, float lo,
                                  float hi, const ec_io_read_options *o,
                                  png_mem *m, const char *fn, char *msg,
                                  size_t msg_size)
{
    size_t bytes = 0, stride = 0;
    unsigned char *pix;
    ec_status st = png_check(img, w, h, gray ? 1 : 4, row_bytes, &bytes,
                             &stride, fn, msg, msg_size);
    if (st != EC_OK)
        return st;
    if (gray && (!isfinite(lo) || !isfinite(hi))) {
        ec__io_msg(msg, msg_size, "%s: lo/hi not finite", fn);
        return EC_ENONFINITE;
    }
    pix = (unsigned char *)ec__io_alloc(o, bytes);
    if (pix == NULL) {
        ec__io_msg(msg, msg_size, "%s: out of memory", fn);
        return EC_ENOMEM;
    }
    if (gray)
        png_gray8(img, w, h, stride, lo, hi, pix);
    else
        png_rgba8(img, w, h, stride, pix);
    m->o = o;
    m->p = NULL;
    m->n = m->cap = 0;
    m->oom = 0;
    st = png_encode8(pix, w, h, gray ? 1 : 4, m, fn, msg, msg_size);
    ec__io_free(o, pix);
    return st;
}

/* ec_io_write_png / _gray: encoded in memory (libc), then written. */
static ec_status png_write_float(const char *path, const float *img,
                                 int32_t w, int32_t h, int gray, float lo,
                                 float hi, const char *fn, char *msg,
                                 size_t msg_size)
{
    ec_io_read_options o;
    png_mem m;
    ec_status st;
    if (path == NULL || img == NULL) {
        ec__io_msg(msg, msg_size, "%s: NULL argument", fn);
        return EC_EINVAL;
    }
    st = ec__io_options(NULL, &o, fn, msg, msg_size);
    if (st != EC_OK)
        return st;
    st = png_encode_float(img, w, h, 0, gray, lo, hi, &o, &m, fn, msg,
                          msg_size);
    if (st != EC_OK)
        return st;
    st = png_write_file(path, m.p, m.n, msg, msg_size);
    ec__io_free(&o, m.p);
    return st;
}

/* ec_io_encode_png / _gray. */
static ec_status png_encode_api(const float *img, int32_t w, int32_t h,
                                size_t row_bytes, int gray, float lo, float hi,
                                const ec_io_read_options *opt, void **out,
                                size_t *out_size, const char *fn, char *msg,
                                size_t msg_size)
{
    char local[EC__IO_MSG_LOCAL];
    ec_io_read_options o;
    png_mem m;
    ec_status st;
    if (msg == NULL || msg_size == 0) {
        msg = local;
        msg_size = sizeof local;
    }
    msg[0] = '\0';
    if (out != NULL)
        *out = NULL;
    if (out_size != NULL)
        *out_size = 0;
    if (out == NULL || out_size == NULL) {
        ec__io_msg(msg, msg_size, "%s: NULL out or out_size", fn);
        return ec__io_report(opt, EC_EINVAL, msg);
    }
    st = ec__io_options(opt, &o, fn, msg, msg_size);
    if (st != EC_OK)
        return ec__io_report(opt, st, msg);
    st = png_encode_float(img, w, h, row_bytes, gray, lo, hi, &o, &m, fn, msg,
                          msg_size);
    if (st != EC_OK)
        return ec__io_report(opt, st, msg);
    *out = m.p;
    *out_size = m.n;
    return EC_OK;
}

#else /* !PNG_BUILT */

static ec_status png_not_built(char *msg, size_t msg_size)
{
    ec__io_msg(msg, msg_size,
            "the PNG writer was not built (libpng was not found at build "
            "time: install libpng-dev and rebuild)");
    return EC_EUNSUPPORTED;
}

#endif /* PNG_BUILT */

ec_status ec_io_write_png(const char *path, const float *rgba,
                          int32_t width, int32_t height, char *msg,
                          size_t msg_size)
{
#if PNG_BUILT
    return png_write_float(path, rgba, width, height, 0, 0.0f, 0.0f,
                           "ec_io_write_png", msg, msg_size);
#else
    (void)path;
    (void)rgba;
    (void)width;
    (void)height;
    return png_not_built(msg, msg_size);
#endif
}

ec_status ec_io_write_png_gray(const char *path, const float *plane,
                               int32_t width, int32_t height, float lo,
                               float hi, char *msg, size_t msg_size)
{
#if PNG_BUILT
    return png_write_float(path, plane, width, height, 1, lo, hi,
                           "ec_io_write_png_gray", msg, msg_size);
#else
    (void)path;
    (void)plane;
    (void)width;
    (void)height;
    (void)lo;
    (void)hi;
    return png_not_built(msg, msg_size);
#endif
}

ec_status ec_io_encode_png(const float *rgba, int32_t width, int32_t height,
                           size_t row_bytes, const ec_io_read_options *opt,
                           void **out, size_t *out_size, char *msg,
                           size_t msg_size)
{
#if PNG_BUILT
    return png_encode_api(rgba, width, height, row_bytes, 0, 0.0f, 0.0f, opt,
                          out, out_size, "ec_io_encode_png", msg, msg_size);
#else
    (void)rgba;
    (void)width;
    (void)height;
    (void)row_bytes;
    (void)opt;
    if (out != NULL)
        *out = NULL;
    if (out_size != NULL)
        *out_size = 0;
    return png_not_built(msg, msg_size);
#endif
}

ec_status ec_io_encode_png_gray(const float *plane, int32_t width,
                                int32_t height, size_t row_bytes, float lo,
                                float hi, const ec_io_read_options *opt,
                                void **out, size_t *out_size, char *msg,
                                size_t msg_size)
{
#if PNG_BUILT
    return png_encode_api(plane, width, height, row_bytes, 1, lo, hi, opt,
                          out, out_size, "ec_io_encode_png_gray", msg,
                          msg_size);
#else
    (void)plane;
    (void)width;
    (void)height;
    (void)row_bytes;
    (void)lo;
    (void)hi;
    (void)opt;
    if (out != NULL)
        *out = NULL;
    if (out_size != NULL)
        *out_size = 0;
    return png_not_built(msg, msg_size);
#endif
}
