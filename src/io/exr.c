/* SPDX-License-Identifier: MIT */
/*
 * OpenEXR writer of the optional I/O part: one scanline part with n float32
 * channels, through the OpenEXR 3 C API (OpenEXRCore) only. Compression is
 * ZIP (16 scanlines a chunk, lossless), which keeps float images of mostly
 * empty or constant areas (Z, S) small.
 *
 * The file is opened with fopen and handed to OpenEXRCore as a custom
 * write stream, so that the library's own stderr error printer is never
 * used (a silent handler is installed) and the status is mapped from the
 * exr_result_t of the failing step. OpenEXR stores the channel list sorted
 * by name; the order given by the caller is not kept in the file.
 * On failure a partial file may remain at path. Without EC_WITH_EXR the
 * writer returns EC_EUNSUPPORTED.
 */
#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "endocast.h"
#include "ec_io.h"
#include "io_internal.h"

#if defined(EC_WITH_EXR) && EC_WITH_EXR
#include <openexr.h>
#define EXR_BUILT 1
#else
#define EXR_BUILT 0
#endif

/* Longest channel name OpenEXR accepts (with long-name support on). */
#define EXR_NAME_MAX 255
#define EXR_SHORT_NAME_MAX 31


#if EXR_BUILT

/* Custom output stream: a FILE and its current position. */
typedef struct exr_sink {
    FILE *fp;
    uint64_t pos;
    int err; /* errno of the first failed write, or -1 */
} exr_sink;

static int64_t exr_sink_write(exr_const_context_t ctxt, void *user,
                              const void *buf, uint64_t sz, uint64_t offset,
                              exr_stream_error_func_ptr_t error_cb)
{
    exr_sink *s = (exr_sink *)user;
    size_t done;
    (void)ctxt;
    (void)error_cb;
    if (s == NULL || s->fp == NULL)
        return -1;
    if (offset > (uint64_t)LONG_MAX || sz > (uint64_t)SIZE_MAX ||
        sz > (uint64_t)INT64_MAX) {
        if (s->err == 0)
            s->err = EOVERFLOW;
        return -1;
    }
    if (offset != s->pos) {
        if (fseek(s->fp, (long)offset, SEEK_SET) != 0) {
            if (s->err == 0)
                s->err = errno != 0 ? errno : -1;
            return -1;
        }
        s->pos = offset;
    }
    done = fwrite(buf, 1, (size_t)sz, s->fp);
    s->pos += done;
    if (done != (size_t)sz) {
        if (s->err == 0)
            s->err = errno != 0 ? errno : -1;
        return -1;
    }
    return (int64_t)done;
}

static void exr_silent(exr_const_context_t ctxt, exr_result_t code,
                       const char *text)
{
    (void)ctxt;
    (void)code;
    (void)text;
}

static ec_status exr_status_of(exr_result_t rv)
{
    switch (rv) {
    case EXR_ERR_OUT_OF_MEMORY: return EC_ENOMEM;
    case EXR_ERR_INVALID_ARGUMENT:
    case EXR_ERR_ARGUMENT_OUT_OF_RANGE:
    case EXR_ERR_NAME_TOO_LONG: return EC_EINVAL;
    default: return EC_EIO;
    }
}

/* Encodes and writes the chunk starting at scanline y. */
static exr_result_t exr_write_chunk(exr_context_t ctx, int part, int32_t y,
                                    int32_t width, int32_t n,
                                    const char *const *names,
                                    const float *const *planes)
{
    exr_chunk_info_t ci;
    exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
    exr_result_t rv;
    int c;

    rv = exr_write_scanline_chunk_info(ctx, part, y, &ci);
    if (rv != EXR_ERR_SUCCESS)
        return rv;
    rv = exr_encoding_initialize(ctx, part, &ci, &enc);
    if (rv != EXR_ERR_SUCCESS)
        return rv;
    for (c = 0; c < enc.channel_count; ++c) {
        exr_coding_channel_info_t *ch = &enc.channels[c];
        const float *plane = NULL;
        int32_t i;
        for (i = 0; i < n; ++i)
            if (planes[i] != NULL && strcmp(names[i], ch->channel_name) == 0)
                plane = planes[i];
        if (plane == NULL) {
            rv = EXR_ERR_INVALID_ARGUMENT; /* cannot happen */
            break;
        }
        ch->user_bytes_per_element = 4;
        ch->user_data_type = EXR_PIXEL_FLOAT;
        ch->user_pixel_stride = 4;
        ch->user_line_stride = width * 4;
        ch->encode_from_ptr =
            (const uint8_t *)(plane + (size_t)(ci.start_y) * (size_t)width);
    }
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_encoding_choose_default_routines(ctx, part, &enc);
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_encoding_run(ctx, part, &enc);
    {
        exr_result_t rd = exr_encoding_destroy(ctx, &enc);
        if (rv == EXR_ERR_SUCCESS)
            rv = rd;
    }
    return rv;
}

#endif /* EXR_BUILT */

ec_status ec_io_write_exr(const char *path, int32_t width, int32_t height,
                          int32_t n, const char *const *names,
                          const float *const *planes, char *msg,
                          size_t msg_size)
{
#if EXR_BUILT
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    exr_context_t ctx = NULL;
    exr_sink sink;
    exr_result_t rv = EXR_ERR_SUCCESS;
    const char *step = "";
    int part = 0;
    int32_t used = 0;
    int32_t lpc = 0;
    int long_names = 0;
    int32_t i, j, y;
    int close_failed;

    if (path == NULL || n < 1 || names == NULL || planes == NULL) {
        ec__io_msg(msg, msg_size, "ec_io_write_exr: NULL argument or n < 1");
        return EC_EINVAL;
    }
    if (width < 1 || height < 1 || width > INT32_MAX / 4) {
        ec__io_msg(msg, msg_size, "ec_io_write_exr: image size %dx%d",
                (int)width, (int)height);
        return EC_EINVAL;
    }
    if ((size_t)width > SIZE_MAX / sizeof(float) / (size_t)height) {
        ec__io_msg(msg, msg_size, "ec_io_write_exr: image size overflows");
        return EC_EOVERFLOW;
    }
    for (i = 0; i < n; ++i) {
        size_t len;
        if (planes[i] == NULL)
            continue;
        if (names[i] == NULL || names[i][0] == '\0') {
            ec__io_msg(msg, msg_size, "ec_io_write_exr: channel %d has no name",
                    (int)i);
            return EC_EINVAL;
        }
        len = strlen(names[i]);
        if (len > EXR_NAME_MAX) {
            ec__io_msg(msg, msg_size,
                    "ec_io_write_exr: channel name %d longer than %d", (int)i,
                    EXR_NAME_MAX);
            return EC_EINVAL;
        }
        if (len > EXR_SHORT_NAME_MAX)
            long_names = 1;
        for (j = 0; j < i; ++j)
            if (planes[j] != NULL && strcmp(names[j], names[i]) == 0) {
                ec__io_msg(msg, msg_size,
                        "ec_io_write_exr: channel name '%.40s' given twice",
                        names[i]);
                return EC_EINVAL;
            }
        used++;
    }
    if (used == 0) {
        ec__io_msg(msg, msg_size, "ec_io_write_exr: every plane is NULL");
        return EC_EINVAL;
    }

    sink.fp = fopen(path, "wb");
    sink.pos = 0;
    sink.err = 0;
    if (sink.fp == NULL) {
        ec__io_msg(msg, msg_size, "cannot open '%s' for writing: %s", path,
                strerror(errno));
        return EC_EIO;
    }
    init.error_handler_fn = exr_silent;
    init.user_data = &sink;
    init.write_fn = exr_sink_write;

    step = "exr_start_write";
    rv = exr_start_write(&ctx, path, EXR_WRITE_FILE_DIRECTLY, &init);
    if (rv == EXR_ERR_SUCCESS && long_names) {
        step = "exr_set_longname_support";
        rv = exr_set_longname_support(ctx, 1);
    }
    if (rv == EXR_ERR_SUCCESS) {
        step = "exr_add_part";
        rv = exr_add_part(ctx, "main", EXR_STORAGE_SCANLINE, &part);
    }
    if (rv == EXR_ERR_SUCCESS) {
        step = "exr_initialize_required_attr_simple";
        rv = exr_initialize_required_attr_simple(ctx, part, width, height,
                                                 EXR_COMPRESSION_ZIP);
    }
    for (i = 0; i < n && rv == EXR_ERR_SUCCESS; ++i) {
        if (planes[i] == NULL)
            continue;
        step = "exr_add_channel";
        rv = exr_add_channel(ctx, part, names[i], EXR_PIXEL_FLOAT,
                             EXR_PERCEPTUALLY_LINEAR, 1, 1);
    }
    if (rv == EXR_ERR_SUCCESS) {
        step = "exr_write_header";
        rv = exr_write_header(ctx);
    }
    if (rv == EXR_ERR_SUCCESS) {
        step = "exr_get_scanlines_per_chunk";
        rv = exr_get_scanlines_per_chunk(ctx, part, &lpc);
        if (rv == EXR_ERR_SUCCESS && lpc < 1)
            rv = EXR_ERR_UNKNOWN;
    }
    for (y = 0; y < height && rv == EXR_ERR_SUCCESS;) {
        step = "encoding a scanline chunk";
        rv = exr_write_chunk(ctx, part, y, width, n, names, planes);
        if (lpc > height - y)
            break;
        y += lpc;
    }
    if (ctx != NULL) {
        /* Writes the chunk offset table on success. */
        exr_result_t rf = exr_finish(&ctx);
        if (rv == EXR_ERR_SUCCESS && rf != EXR_ERR_SUCCESS) {
            step = "exr_finish";
            rv = rf;
        }
    }
    close_failed = fclose(sink.fp) != 0;
    if (rv != EXR_ERR_SUCCESS || close_failed || sink.err != 0) {
        ec_status st;
        if (sink.err != 0 || close_failed) {
            int err = sink.err > 0 ? sink.err : errno;
            ec__io_msg(msg, msg_size, "writing EXR '%s' failed: %s", path,
                    err > 0 ? strerror(err) : "write error");
            return EC_EIO;
        }
        st = exr_status_of(rv);
        ec__io_msg(msg, msg_size, "writing EXR '%s' failed in %s: %s", path,
                step, exr_get_error_code_as_string(rv));
        return st;
    }
    return EC_OK;
#else
    (void)path;
    (void)width;
    (void)height;
    (void)n;
    (void)names;
    (void)planes;
    ec__io_msg(msg, msg_size,
            "the EXR writer was not built (OpenEXR was not found at build "
            "time: install libopenexr-dev and rebuild)");
    return EC_EUNSUPPORTED;
#endif
}
