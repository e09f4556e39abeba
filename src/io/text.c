/* SPDX-License-Identifier: MIT */
/*
 * Text readers of the optional I/O part: transfer-function nodes
 * ("value r g b a" a line) and camera paths ("x y z dx dy dz ux uy uz" a
 * line). '#' starts a comment that runs to the end of the line; blank
 * lines are ignored. Every parse error names the offending line.
 */
#define _POSIX_C_SOURCE 200809L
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


void ec__io_msg(char *msg, size_t msg_size, const char *fmt, ...)
{
    va_list ap;
    if (msg == NULL || msg_size == 0)
        return;
    va_start(ap, fmt);
    vsnprintf(msg, msg_size, fmt, ap);
    va_end(ap);
}
/* ------------------------------------------------------ reader options */

void ec_io_read_options_init_size(ec_io_read_options *out, size_t size)
{
    ec_io_read_options d;
    memset(&d, 0, sizeof d);
    d.struct_size = sizeof d;
    d.max_dim = 16384;
    d.max_voxels = (uint64_t)1 << 30;
    d.max_bytes = (uint64_t)1 << 30;
    d.max_ratio = 256;
    d.max_records = 1 << 20;
    /* as ec__init_copy in the core: the caller's size, no more */
    if (out == NULL || size < sizeof(size_t))
        return;
    memcpy(out, &d, size < sizeof d ? size : sizeof d);
    if (size > sizeof d)
        memset((unsigned char *)out + sizeof d, 0, size - sizeof d);
    memcpy(out, &size, sizeof size);
}

ec_status ec__io_options(const ec_io_read_options *in, ec_io_read_options *o,
                         const char *who, char *msg, size_t msg_size)
{
    ec_io_read_options_init(o);
    if (in != NULL) {
        size_t n = in->struct_size;
        if (n < sizeof(size_t) || n > sizeof *o) {
            ec__io_msg(msg, msg_size, "%s: options struct_size %lu is not "
                       "that of ec_io_read_options_init (%lu)",
                       who, (unsigned long)n, (unsigned long)sizeof *o);
            return EC_EINVAL;
        }
        memcpy(o, in, n);
        o->struct_size = sizeof *o;
    }
    if ((o->allocator.alloc == NULL) != (o->allocator.free == NULL)) {
        ec__io_msg(msg, msg_size, "%s: options allocator needs both alloc "
                   "and free (or neither)", who);
        return EC_EINVAL;
    }
    if (o->max_dim < 0 || o->max_records < 0) {
        ec__io_msg(msg, msg_size, "%s: negative limit in the options", who);
        return EC_EINVAL;
    }
    if (o->allocator.alloc == NULL) {
        if (o->struct_size >= offsetof(ec_io_read_options, ctx) +
                                  sizeof o->ctx &&
            o->ctx != NULL)
            ec__ctx_allocator(o->ctx, &o->allocator);
        else
            ec__libc_allocator(&o->allocator);
    }
    return EC_OK;
}

ec_status ec__io_report(const ec_io_read_options *opt, ec_status st,
                        const char *msg)
{
    if (st != EC_OK && opt != NULL &&
        opt->struct_size >= offsetof(ec_io_read_options, ctx) + sizeof opt->ctx &&
        opt->ctx != NULL)
        ec__ctx_report(opt->ctx, st, msg);
    return st;
}

void *ec__io_alloc(const ec_io_read_options *o, size_t size)
{
    return o->allocator.alloc(o->allocator.user, size ? size : 1, 64);
}

void ec__io_free(const ec_io_read_options *o, void *p)
{
    if (p != NULL)
        o->allocator.free(o->allocator.user, p);
}

void *ec__io_realloc(const ec_io_read_options *o, void *p, size_t keep,
                     size_t size)
{
    void *q = ec__io_alloc(o, size);
    if (q == NULL)
        return NULL;
    if (p != NULL) {
        memcpy(q, p, keep < size ? keep : size);
        ec__io_free(o, p);
    }
    return q;
}

/* ------------------------------------------------------------- text */

/* Longest accepted line (bytes, without the newline). */
#define TEXT_LINE_MAX 4096
/* Upper bound on the number of records, keeps size math trivially safe. */
#define TEXT_RECORDS_MAX (1 << 24)


int ec__io_read_line(FILE *f, char *buf, size_t cap, int swallow)
{
    size_t len = 0;
    int c;
    int any = 0;
    int nul = 0;

    while ((c = fgetc(f)) != EOF) {
        any = 1;
        if (c == '\n')
            break;
        if (c == '\0')
            nul = 1;
        if (len + 1 >= cap) {
            while (swallow && (c = fgetc(f)) != EOF && c != '\n') {
            }
            return LINE_LONG;
        }
        buf[len++] = (char)c;
    }
    if (ferror(f))
        return LINE_ERR;
    if (!any)
        return LINE_EOF;
    if (len > 0 && buf[len - 1] == '\r')
        len--;
    buf[len] = '\0';
    return nul ? LINE_NUL : LINE_OK;
}

static int text_is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/* Parses exactly k whitespace-separated finite floats from s (comment
 * already stripped). Returns 1 on success, 0 if blank, -1 on a malformed
 * line (too few/many numbers, garbage), -2 if a number is not finite. */
static int text_parse_floats(const char *s, float *v, int k)
{
    const char *p = s;
    int i;

    while (text_is_space(*p))
        p++;
    if (*p == '\0')
        return 0;
    for (i = 0; i < k; ++i) {
        char *end;
        double d;
        while (text_is_space(*p))
            p++;
        if (*p == '\0')
            return -1;
        errno = 0;
        d = strtod(p, &end);
        if (end == p)
            return -1;
        if (*end != '\0' && !text_is_space(*end))
            return -1;
        if (!isfinite(d) || d > 3.4028234663852886e38 ||
            d < -3.4028234663852886e38)
            return -2;
        v[i] = (float)d;
        p = end;
    }
    while (text_is_space(*p))
        p++;
    return *p == '\0' ? 1 : -1;
}

/* Reads records of k floats a line. check_ascending: the first float of
 * each record must be strictly greater than the previous record's.
 * what: "transfer function" / "camera path" for messages. */
static ec_status text_read_records(const char *path,
                                   const ec_io_read_options *opt, int k,
                                   int check_ascending, int32_t min_records,
                                   const char *what, float **out,
                                   int32_t *n_out, char *msg, size_t msg_size)
{
    ec_io_read_options o;
    size_t max_records;
    FILE *f;
    char *line = NULL;
    float *data = NULL;
    size_t cap = 0;
    size_t count = 0;
    long lineno = 0;
    ec_status st = EC_OK;

    if (out != NULL)
        *out = NULL;
    if (n_out != NULL)
        *n_out = 0;
    if (path == NULL || out == NULL || n_out == NULL) {
        ec__io_msg(msg, msg_size, "%s reader: NULL argument", what);
        return EC_EINVAL;
    }
    st = ec__io_options(opt, &o, what, msg, msg_size);
    if (st != EC_OK)
        return st;
    max_records = o.max_records > 0 && o.max_records < TEXT_RECORDS_MAX
                      ? (size_t)o.max_records
                      : (size_t)TEXT_RECORDS_MAX;
    f = fopen(path, "rb");
    if (f == NULL) {
        ec__io_msg(msg, msg_size, "cannot open %s file '%s': %s", what, path,
                 strerror(errno));
        return EC_EIO;
    }
    line = (char *)ec__io_alloc(&o, TEXT_LINE_MAX + 1);
    if (line == NULL) {
        fclose(f);
        ec__io_msg(msg, msg_size, "out of memory reading '%s'", path);
        return EC_ENOMEM;
    }

    for (;;) {
        float v[16];
        char *hash;
        int r = ec__io_read_line(f, line, TEXT_LINE_MAX + 1, 1);
        int pr;

        if (r == LINE_EOF)
            break;
        lineno++;
        if (r == LINE_LONG) {
            ec__io_msg(msg, msg_size, "%s:%ld: line longer than %d bytes",
                     path, lineno, TEXT_LINE_MAX);
            st = EC_EFORMAT;
            break;
        }
        if (r == LINE_ERR) {
            ec__io_msg(msg, msg_size, "%s: read error after line %ld", path,
                     lineno - 1);
            st = EC_EIO;
            break;
        }
        if (r == LINE_NUL) {
            ec__io_msg(msg, msg_size, "%s:%ld: NUL byte in a text line", path,
                     lineno);
            st = EC_EFORMAT;
            break;
        }
        hash = strchr(line, '#');
        if (hash != NULL)
            *hash = '\0';
        pr = text_parse_floats(line, v, k);
        if (pr == 0)
            continue;
        if (pr == -1) {
            ec__io_msg(msg, msg_size,
                     "%s:%ld: expected %d numbers in a %s line", path,
                     lineno, k, what);
            st = EC_EFORMAT;
            break;
        }
        if (pr == -2) {
            ec__io_msg(msg, msg_size, "%s:%ld: non-finite number", path,
                     lineno);
            st = EC_EFORMAT;
            break;
        }
        if (check_ascending && count > 0 &&
            !(v[0] > data[(count - 1) * (size_t)k])) {
            ec__io_msg(msg, msg_size,
                     "%s:%ld: node values must be strictly ascending "
                     "(%g after %g)",
                     path, lineno, (double)v[0],
                     (double)data[(count - 1) * (size_t)k]);
            st = EC_EFORMAT;
            break;
        }
        if (count == max_records) {
            ec__io_msg(msg, msg_size,
                       "%s:%ld: more than %lu %s entries (the reader's "
                       "max_records limit)",
                       path, lineno, (unsigned long)max_records, what);
            st = EC_EOVERFLOW;
            break;
        }
        if (count == cap) {
            size_t ncap = cap ? cap * 2 : 16;
            float *nd;
            if (ncap > max_records)
                ncap = max_records;
            nd = (float *)ec__io_realloc(&o, data,
                                         cap * (size_t)k * sizeof(float),
                                         ncap * (size_t)k * sizeof(float));
            if (nd == NULL) {
                ec__io_msg(msg, msg_size, "out of memory reading '%s'", path);
                st = EC_ENOMEM;
                break;
            }
            data = nd;
            cap = ncap;
        }
        memcpy(data + count * (size_t)k, v, (size_t)k * sizeof(float));
        count++;
    }
    ec__io_free(&o, line);
    fclose(f);

    if (st == EC_OK && count < (size_t)min_records) {
        ec__io_msg(msg, msg_size, "%s: %s needs at least %d entr%s, found %lu",
                 path, what, (int)min_records, min_records == 1 ? "y" : "ies",
                 (unsigned long)count);
        st = EC_EFORMAT;
    }
    if (st != EC_OK) {
        ec__io_free(&o, data);
        return st;
    }
    *out = data;
    *n_out = (int32_t)count;
    return EC_OK;
}

ec_status ec_io_read_tf(const char *path, const ec_io_read_options *opt,
                        float **nodes, int32_t *n, char *msg, size_t msg_size)
{
    char local[EC__IO_MSG_LOCAL] = "";
    char *m = msg && msg_size ? msg : local;
    size_t ms = msg && msg_size ? msg_size : sizeof local;
    return ec__io_report(opt, text_read_records(path, opt, 5, 1, 2,
                                                "transfer function", nodes, n,
                                                m, ms),
                         m);
}

ec_status ec_io_read_path(const char *path, const ec_io_read_options *opt,
                          float **cams, int32_t *n, char *msg,
                          size_t msg_size)
{
    char local[EC__IO_MSG_LOCAL] = "";
    char *m = msg && msg_size ? msg : local;
    size_t ms = msg && msg_size ? msg_size : sizeof local;
    return ec__io_report(opt, text_read_records(path, opt, 9, 0, 1,
                                                "camera path", cams, n, m, ms),
                         m);
}

void ec_io_free(const ec_io_read_options *opt, void *p)
{
    ec_io_read_options o;
    if (p == NULL || ec__io_options(opt, &o, "ec_io_free", NULL, 0) != EC_OK)
        return;
    ec__io_free(&o, p);
}
