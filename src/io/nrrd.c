/* SPDX-License-Identifier: MIT */
/*
 * Volume readers of the optional I/O part: NRRD (attached .nrrd or detached
 * .nhdr + data file; raw or gzip encoding; little or big endian; spacings or
 * axis-aligned space directions, negative directions flipped so that the
 * spacing is positive and world positions are kept) and headerless raw
 * files. Every size computation is checked; a malformed header gives
 * EC_EFORMAT with a message naming the line, never a crash.
 */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "endocast.h"
#include "ec_io.h"
#include "io_internal.h"

#if defined(EC_WITH_ZLIB) && EC_WITH_ZLIB
#include <zlib.h>
#define NRRD_HAVE_ZLIB 1
#else
#define NRRD_HAVE_ZLIB 0
#endif

/* Longest accepted header line (bytes, without the newline). */
#define NRRD_LINE_MAX 65536
/* NRRD's own limit on the number of axes. */
#define NRRD_DIM_MAX 16
/* I/O chunk for skipping and inflating. */
#define NRRD_CHUNK 65536
/* Gzip data decoding to at most this many times the encoded bytes left
 * in the file get their output buffer at its full size at once. */
#define NRRD_PREALLOC_RATIO 8.0

/* Input sample types (NT_I32 is converted to EC_I16). */
enum { NT_NONE = 0, NT_U8, NT_U16, NT_I16, NT_I32, NT_F32 };
enum { END_NONE = 0, END_LITTLE, END_BIG };
enum { ENC_NONE = 0, ENC_RAW, ENC_GZIP };

typedef struct nrrd_hdr {
    int type;              /* NT_* */
    size_t elem;           /* bytes of one input sample */
    int dim;               /* 0: not given */
    int n_sizes;
    long sizes[NRRD_DIM_MAX];
    int endian;            /* END_* */
    int encoding;          /* ENC_* */
    int n_spacings;
    double spacings[NRRD_DIM_MAX];
    int n_dirs;            /* number of direction vectors */
    int dir_len;           /* components of each */
    double dirs[3][3];
    int n_origin;          /* components of the origin vector */
    double origin[3];
    int space_dim;         /* from "space dimension"; 0: not given */
    long line_skip;
    long byte_skip;        /* -1: data are the last bytes of the file */
    char *data_file;       /* from the options allocator; NULL: attached */
    unsigned seen;         /* NF_* bits of the fields already given */
} nrrd_hdr;

enum {
    NF_TYPE = 1u << 0, NF_DIM = 1u << 1, NF_SIZES = 1u << 2,
    NF_ENDIAN = 1u << 3, NF_ENCODING = 1u << 4, NF_SPACINGS = 1u << 5,
    NF_DIRS = 1u << 6, NF_ORIGIN = 1u << 7, NF_LINESKIP = 1u << 8,
    NF_BYTESKIP = 1u << 9, NF_DATAFILE = 1u << 10, NF_SPACE = 1u << 11,
    NF_SPACEDIM = 1u << 12
};


/* ------------------------------------------------------------ helpers */

static int nrrd_is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f' ||
           c == '\n';
}

static char nrrd_lower(char c)
{
    return (c >= 'A' && c <= 'Z') ? (char)(c - 'A' + 'a') : c;
}

static int nrrd_ieq(const char *a, const char *b)
{
    while (*a != '\0' && *b != '\0') {
        if (nrrd_lower(*a) != nrrd_lower(*b))
            return 0;
        a++;
        b++;
    }
    return *a == '\0' && *b == '\0';
}

/* Trims leading and trailing white space in place; returns the start. */
static char *nrrd_trim(char *s)
{
    size_t len;
    while (nrrd_is_space(*s))
        s++;
    len = strlen(s);
    while (len > 0 && nrrd_is_space(s[len - 1]))
        s[--len] = '\0';
    return s;
}

/* Lower-cases s and collapses runs of white space to one space. */
static void nrrd_normalize(char *s)
{
    char *w = s;
    char *start = s;
    int pending = 0;
    for (; *s != '\0'; ++s) {
        if (nrrd_is_space(*s)) {
            pending = w != start;
            continue;
        }
        if (pending)
            *w++ = ' ';
        pending = 0;
        *w++ = nrrd_lower(*s);
    }
    *w = '\0';
}

static int nrrd_host_little(void)
{
    const uint16_t one = 1;
    unsigned char b;
    memcpy(&b, &one, 1);
    return b == 1;
}

static void nrrd_swap_bytes(unsigned char *d, size_t n, size_t elem)
{
    size_t i;
    if (elem == 2) {
        for (i = 0; i < n; ++i) {
            unsigned char t = d[2 * i];
            d[2 * i] = d[2 * i + 1];
            d[2 * i + 1] = t;
        }
    } else if (elem == 4) {
        for (i = 0; i < n; ++i) {
            unsigned char *p = d + 4 * i;
            unsigned char t0 = p[0], t1 = p[1];
            p[0] = p[3];
            p[1] = p[2];
            p[2] = t1;
            p[3] = t0;
        }
    }
}

static int nrrd_mul(size_t a, size_t b, size_t *out)
{
    if (a != 0 && b > SIZE_MAX / a)
        return 0;
    *out = a * b;
    return 1;
}


/* Parses a decimal integer token at *pp (white space before it skipped);
 * the token must end at white space or the end of the string. */
static int nrrd_parse_long(char **pp, long *out)
{
    char *p = *pp;
    char *end;
    long v;
    while (nrrd_is_space(*p))
        p++;
    if (*p == '\0')
        return 0;
    errno = 0;
    v = strtol(p, &end, 10);
    if (end == p || errno == ERANGE)
        return 0;
    if (*end != '\0' && !nrrd_is_space(*end))
        return 0;
    *out = v;
    *pp = end;
    return 1;
}

/* Parses a floating-point token ("nan" accepted; the caller checks). */
static int nrrd_parse_double(char **pp, double *out, const char *stops)
{
    char *p = *pp;
    char *end;
    double v;
    while (nrrd_is_space(*p))
        p++;
    if (*p == '\0')
        return 0;
    v = strtod(p, &end);
    if (end == p)
        return 0;
    if (*end != '\0' && !nrrd_is_space(*end) &&
        (stops == NULL || strchr(stops, *end) == NULL))
        return 0;
    *out = v;
    *pp = end;
    return 1;
}

static int nrrd_at_end(const char *p)
{
    while (nrrd_is_space(*p))
        p++;
    return *p == '\0';
}

/* Parses "(a,b,c)" at *pp: up to max components into v, count in *n.
 * Returns 1, 0 (malformed) or 2 for the word "none". */
static int nrrd_parse_vector(char **pp, double *v, int max, int *n)
{
    char *p = *pp;
    int k = 0;
    while (nrrd_is_space(*p))
        p++;
    if (strncmp(p, "none", 4) == 0 &&
        (p[4] == '\0' || nrrd_is_space(p[4]))) {
        *pp = p + 4;
        *n = 0;
        return 2;
    }
    if (*p != '(')
        return 0;
    p++;
    for (;;) {
        double d;
        if (k >= max)
            return 0;
        if (!nrrd_parse_double(&p, &d, ",)"))
            return 0;
        v[k++] = d;
        while (nrrd_is_space(*p))
            p++;
        if (*p == ',') {
            p++;
            continue;
        }
        if (*p == ')') {
            p++;
            break;
        }
        return 0;
    }
    *pp = p;
    *n = k;
    return 1;
}

/* ------------------------------------------------------- field parsing */

typedef struct nrrd_err {
    char *msg;
    size_t msg_size;
    const char *path;
    long line;
    const ec_io_read_options *opt; /* resolved: allocator and limits */
} nrrd_err;

#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
static ec_status nrrd_fail(const nrrd_err *e, ec_status s, const char *fmt,
                           ...)
{
    char detail[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(detail, sizeof detail, fmt, ap);
    va_end(ap);
    if (e->line > 0)
        ec__io_msg(e->msg, e->msg_size, "%s:%ld: %s", e->path, e->line, detail);
    else
        ec__io_msg(e->msg, e->msg_size, "%s: %s", e->path, detail);
    return s;
}

static ec_status nrrd_field_type(nrrd_hdr *h, char *v, const nrrd_err *e)
{
    static const char *const u8[] = {"uchar", "unsigned char", "uint8",
                                     "uint8_t", NULL};
    static const char *const u16[] = {"ushort", "unsigned short",
                                      "unsigned short int", "uint16",
                                      "uint16_t", NULL};
    static const char *const i16[] = {"short", "short int", "signed short",
                                      "signed short int", "int16", "int16_t",
                                      NULL};
    static const char *const i32[] = {"int", "signed int", "int32",
                                      "int32_t", NULL};
    static const char *const other[] = {
        "signed char", "int8", "int8_t", "uint", "unsigned int", "uint32",
        "uint32_t", "longlong", "long long", "long long int",
        "signed long long", "signed long long int", "int64", "int64_t",
        "ulonglong", "unsigned long long", "unsigned long long int", "uint64",
        "uint64_t", "double", "block", NULL};
    int i;

    nrrd_normalize(v);
    for (i = 0; u8[i] != NULL; ++i)
        if (strcmp(v, u8[i]) == 0) {
            h->type = NT_U8;
            h->elem = 1;
            return EC_OK;
        }
    for (i = 0; u16[i] != NULL; ++i)
        if (strcmp(v, u16[i]) == 0) {
            h->type = NT_U16;
            h->elem = 2;
            return EC_OK;
        }
    for (i = 0; i16[i] != NULL; ++i)
        if (strcmp(v, i16[i]) == 0) {
            h->type = NT_I16;
            h->elem = 2;
            return EC_OK;
        }
    for (i = 0; i32[i] != NULL; ++i)
        if (strcmp(v, i32[i]) == 0) {
            h->type = NT_I32;
            h->elem = 4;
            return EC_OK;
        }
    if (strcmp(v, "float") == 0) {
        h->type = NT_F32;
        h->elem = 4;
        return EC_OK;
    }
    for (i = 0; other[i] != NULL; ++i)
        if (strcmp(v, other[i]) == 0)
            return nrrd_fail(e, EC_EUNSUPPORTED,
                             "sample type '%.40s' is not supported (uchar, "
                             "ushort, short, int, float)",
                             v);
    return nrrd_fail(e, EC_EFORMAT, "unknown sample type '%.40s'", v);
}

static ec_status nrrd_field_list(long *dst, int *n, char *v,
                                 const char *what, const nrrd_err *e)
{
    char *p = v;
    int k = 0;
    while (!nrrd_at_end(p)) {
        long x;
        if (k >= NRRD_DIM_MAX)
            return nrrd_fail(e, EC_EFORMAT, "too many %s", what);
        if (!nrrd_parse_long(&p, &x))
            return nrrd_fail(e, EC_EFORMAT, "malformed %s", what);
        dst[k++] = x;
    }
    if (k == 0)
        return nrrd_fail(e, EC_EFORMAT, "empty %s", what);
    *n = k;
    return EC_OK;
}

static ec_status nrrd_field_spacings(nrrd_hdr *h, char *v,
                                     const nrrd_err *e)
{
    char *p = v;
    int k = 0;
    while (!nrrd_at_end(p)) {
        double x;
        if (k >= NRRD_DIM_MAX)
            return nrrd_fail(e, EC_EFORMAT, "too many spacings");
        if (!nrrd_parse_double(&p, &x, NULL))
            return nrrd_fail(e, EC_EFORMAT, "malformed spacings");
        h->spacings[k++] = x;
    }
    if (k == 0)
        return nrrd_fail(e, EC_EFORMAT, "empty spacings");
    h->n_spacings = k;
    return EC_OK;
}

static ec_status nrrd_field_dirs(nrrd_hdr *h, char *v, const nrrd_err *e)
{
    char *p = v;
    int k = 0;
    while (!nrrd_at_end(p)) {
        double vec[NRRD_DIM_MAX];
        int n = 0;
        int r;
        int c;
        if (k >= 3)
            return nrrd_fail(e, EC_EUNSUPPORTED,
                             "more than 3 space directions");
        r = nrrd_parse_vector(&p, vec, NRRD_DIM_MAX, &n);
        if (r == 0)
            return nrrd_fail(e, EC_EFORMAT, "malformed space directions");
        if (r == 2)
            return nrrd_fail(e, EC_EUNSUPPORTED,
                             "space direction 'none' (non-spatial axis) is "
                             "not supported");
        if (n != 3)
            return nrrd_fail(e, EC_EUNSUPPORTED,
                             "space directions of %d components (only 3-D "
                             "space is supported)",
                             n);
        for (c = 0; c < 3; ++c) {
            if (!isfinite(vec[c]))
                return nrrd_fail(e, EC_EFORMAT,
                                 "non-finite space direction component");
            h->dirs[k][c] = vec[c];
        }
        k++;
    }
    if (k == 0)
        return nrrd_fail(e, EC_EFORMAT, "empty space directions");
    h->n_dirs = k;
    h->dir_len = 3;
    return EC_OK;
}

static ec_status nrrd_field_origin(nrrd_hdr *h, char *v, const nrrd_err *e)
{
    char *p = v;
    double vec[NRRD_DIM_MAX];
    int n = 0;
    int r = nrrd_parse_vector(&p, vec, NRRD_DIM_MAX, &n);
    int c;
    if (r != 1 || !nrrd_at_end(p))
        return nrrd_fail(e, EC_EFORMAT, "malformed space origin");
    if (n != 3)
        return nrrd_fail(e, EC_EUNSUPPORTED,
                         "space origin of %d components (only 3-D space is "
                         "supported)",
                         n);
    for (c = 0; c < 3; ++c) {
        if (!isfinite(vec[c]))
            return nrrd_fail(e, EC_EFORMAT, "non-finite space origin");
        h->origin[c] = vec[c];
    }
    h->n_origin = 3;
    return EC_OK;
}

static ec_status nrrd_field_datafile(nrrd_hdr *h, char *v,
                                     const nrrd_err *e)
{
    char *p;
    int tokens = 0;
    int in_tok = 0;
    size_t len;

    if (*v == '\0')
        return nrrd_fail(e, EC_EFORMAT, "empty data file name");
    if (strncmp(v, "LIST", 4) == 0 && (v[4] == '\0' || nrrd_is_space(v[4])))
        return nrrd_fail(e, EC_EUNSUPPORTED,
                         "'data file: LIST' (multiple data files) is not "
                         "supported");
    for (p = v; *p != '\0'; ++p) {
        if (nrrd_is_space(*p)) {
            in_tok = 0;
        } else if (!in_tok) {
            in_tok = 1;
            tokens++;
        }
    }
    if (tokens >= 3 && strchr(v, '%') != NULL)
        return nrrd_fail(e, EC_EUNSUPPORTED,
                         "formatted multi-file 'data file' is not "
                         "supported");
    len = strlen(v);
    h->data_file = (char *)ec__io_alloc(e->opt, len + 1);
    if (h->data_file == NULL)
        return nrrd_fail(e, EC_ENOMEM, "out of memory");
    memcpy(h->data_file, v, len + 1);
    return EC_OK;
}

/* Marks field bit f as seen; error if it was given before. */
static ec_status nrrd_once(nrrd_hdr *h, unsigned f, const char *key,
                           const nrrd_err *e)
{
    if (h->seen & f)
        return nrrd_fail(e, EC_EFORMAT, "field '%.40s' given twice", key);
    h->seen |= f;
    return EC_OK;
}

/* One "key: value" line. */
static ec_status nrrd_field(nrrd_hdr *h, char *line, const nrrd_err *e)
{
    char *colon = strchr(line, ':');
    char *key;
    char *val;
    ec_status st;

    if (colon == NULL)
        return nrrd_fail(e, EC_EFORMAT,
                         "malformed header line (no ':' separator)");
    if (colon[1] == '=')
        return EC_OK; /* "key:=value" pair: not used */
    *colon = '\0';
    key = nrrd_trim(line);
    val = nrrd_trim(colon + 1);
    if (*key == '\0')
        return nrrd_fail(e, EC_EFORMAT, "empty field name");

    if (nrrd_ieq(key, "type")) {
        if ((st = nrrd_once(h, NF_TYPE, key, e)) != EC_OK)
            return st;
        return nrrd_field_type(h, val, e);
    }
    if (nrrd_ieq(key, "dimension")) {
        long d;
        char *p = val;
        if ((st = nrrd_once(h, NF_DIM, key, e)) != EC_OK)
            return st;
        if (!nrrd_parse_long(&p, &d) || !nrrd_at_end(p) || d < 1 ||
            d > NRRD_DIM_MAX)
            return nrrd_fail(e, EC_EFORMAT, "malformed dimension");
        h->dim = (int)d;
        return EC_OK;
    }
    if (nrrd_ieq(key, "sizes")) {
        if ((st = nrrd_once(h, NF_SIZES, key, e)) != EC_OK)
            return st;
        return nrrd_field_list(h->sizes, &h->n_sizes, val, "sizes", e);
    }
    if (nrrd_ieq(key, "endian")) {
        if ((st = nrrd_once(h, NF_ENDIAN, key, e)) != EC_OK)
            return st;
        if (nrrd_ieq(val, "little"))
            h->endian = END_LITTLE;
        else if (nrrd_ieq(val, "big"))
            h->endian = END_BIG;
        else
            return nrrd_fail(e, EC_EFORMAT, "unknown endian '%.40s'", val);
        return EC_OK;
    }
    if (nrrd_ieq(key, "encoding")) {
        if ((st = nrrd_once(h, NF_ENCODING, key, e)) != EC_OK)
            return st;
        if (nrrd_ieq(val, "raw"))
            h->encoding = ENC_RAW;
        else if (nrrd_ieq(val, "gzip") || nrrd_ieq(val, "gz"))
            h->encoding = ENC_GZIP;
        else if (nrrd_ieq(val, "ascii") || nrrd_ieq(val, "text") ||
                 nrrd_ieq(val, "txt") || nrrd_ieq(val, "hex") ||
                 nrrd_ieq(val, "bzip2") || nrrd_ieq(val, "bz2") ||
                 nrrd_ieq(val, "zstd"))
            return nrrd_fail(e, EC_EUNSUPPORTED,
                             "encoding '%.40s' is not supported (raw, gzip)",
                             val);
        else
            return nrrd_fail(e, EC_EFORMAT, "unknown encoding '%.40s'", val);
        return EC_OK;
    }
    if (nrrd_ieq(key, "spacings")) {
        if ((st = nrrd_once(h, NF_SPACINGS, key, e)) != EC_OK)
            return st;
        return nrrd_field_spacings(h, val, e);
    }
    if (nrrd_ieq(key, "space directions")) {
        if ((st = nrrd_once(h, NF_DIRS, key, e)) != EC_OK)
            return st;
        return nrrd_field_dirs(h, val, e);
    }
    if (nrrd_ieq(key, "space origin")) {
        if ((st = nrrd_once(h, NF_ORIGIN, key, e)) != EC_OK)
            return st;
        return nrrd_field_origin(h, val, e);
    }
    if (nrrd_ieq(key, "space")) {
        if ((st = nrrd_once(h, NF_SPACE, key, e)) != EC_OK)
            return st;
        if (*val == '\0')
            return nrrd_fail(e, EC_EFORMAT, "empty space");
        return EC_OK; /* any named space: the directions say the rest */
    }
    if (nrrd_ieq(key, "space dimension")) {
        long d;
        char *p = val;
        if ((st = nrrd_once(h, NF_SPACEDIM, key, e)) != EC_OK)
            return st;
        if (!nrrd_parse_long(&p, &d) || !nrrd_at_end(p) || d < 1 ||
            d > NRRD_DIM_MAX)
            return nrrd_fail(e, EC_EFORMAT, "malformed space dimension");
        h->space_dim = (int)d;
        return EC_OK;
    }
    if (nrrd_ieq(key, "line skip") || nrrd_ieq(key, "lineskip")) {
        char *p = val;
        if ((st = nrrd_once(h, NF_LINESKIP, key, e)) != EC_OK)
            return st;
        if (!nrrd_parse_long(&p, &h->line_skip) || !nrrd_at_end(p) ||
            h->line_skip < 0)
            return nrrd_fail(e, EC_EFORMAT, "malformed line skip");
        return EC_OK;
    }
    if (nrrd_ieq(key, "byte skip") || nrrd_ieq(key, "byteskip")) {
        char *p = val;
        if ((st = nrrd_once(h, NF_BYTESKIP, key, e)) != EC_OK)
            return st;
        if (!nrrd_parse_long(&p, &h->byte_skip) || !nrrd_at_end(p) ||
            h->byte_skip < -1)
            return nrrd_fail(e, EC_EFORMAT, "malformed byte skip");
        return EC_OK;
    }
    if (nrrd_ieq(key, "data file") || nrrd_ieq(key, "datafile")) {
        if ((st = nrrd_once(h, NF_DATAFILE, key, e)) != EC_OK)
            return st;
        return nrrd_field_datafile(h, val, e);
    }
    /* kinds, content, centers, labels, units, min, max, measurement frame,
     * thicknesses, ...: informational, not needed for a scalar volume. */
    return EC_OK;
}

/* ---------------------------------------------------------- data input */

/* Skips n lines of the data file. */
static ec_status nrrd_skip_lines(FILE *f, long n, const nrrd_err *e)
{
    long k = 0;
    while (k < n) {
        int c = fgetc(f);
        if (c == EOF)
            return ferror(f) ? nrrd_fail(e, EC_EIO, "read error in line skip")
                             : nrrd_fail(e, EC_EFORMAT,
                                         "data end within line skip");
        if (c == '\n')
            k++;
    }
    return EC_OK;
}

/* Reads and discards n bytes. */
static ec_status nrrd_skip_bytes(FILE *f, unsigned char *scratch, size_t n,
                                 const nrrd_err *e)
{
    while (n > 0) {
        size_t want = n < NRRD_CHUNK ? n : NRRD_CHUNK;
        size_t got = fread(scratch, 1, want, f);
        n -= got;
        if (got < want)
            return ferror(f) ? nrrd_fail(e, EC_EIO, "read error in byte skip")
                             : nrrd_fail(e, EC_EFORMAT,
                                         "data end within byte skip");
    }
    return EC_OK;
}

/* Raw encoding: exactly `need` bytes after the skips into a new buffer. */
static ec_status nrrd_read_raw_data(FILE *f, const nrrd_hdr *h, size_t need,
                                    unsigned char **out, const nrrd_err *e)
{
    unsigned char *buf;
    unsigned char *scratch;
    size_t got;
    long pos;
    ec_status st;

    *out = NULL;
    if (h->byte_skip == -1) {
        /* The data are the last `need` bytes of the file. */
        long end;
        if (need > (size_t)LONG_MAX)
            return nrrd_fail(e, EC_EOVERFLOW, "data too large for byte "
                                              "skip -1");
        if (fseek(f, 0, SEEK_END) != 0 || (end = ftell(f)) < 0)
            return nrrd_fail(e, EC_EIO, "cannot seek in the data file");
        if ((size_t)end < need)
            return nrrd_fail(e, EC_EFORMAT,
                             "data file too short: %lu bytes of data "
                             "expected, the file has %ld",
                             (unsigned long)need, end);
        if (fseek(f, -(long)need, SEEK_END) != 0)
            return nrrd_fail(e, EC_EIO, "cannot seek in the data file");
    } else if (h->byte_skip > 0) {
        scratch = (unsigned char *)ec__io_alloc(e->opt, NRRD_CHUNK);
        if (scratch == NULL)
            return nrrd_fail(e, EC_ENOMEM, "out of memory");
        st = nrrd_skip_bytes(f, scratch, (size_t)h->byte_skip, e);
        ec__io_free(e->opt, scratch);
        if (st != EC_OK)
            return st;
    }

    /* Check the remaining size first, so that a header claiming a huge
     * volume over a small file fails without a huge allocation. */
    pos = ftell(f);
    if (pos >= 0 && fseek(f, 0, SEEK_END) == 0) {
        long end = ftell(f);
        if (fseek(f, pos, SEEK_SET) != 0)
            return nrrd_fail(e, EC_EIO, "cannot seek in the data file");
        if (end >= pos && (size_t)(end - pos) < need)
            return nrrd_fail(e, EC_EFORMAT,
                             "data truncated: %lu bytes expected, %lu "
                             "present",
                             (unsigned long)need,
                             (unsigned long)(end - pos));
    } else {
        clearerr(f);
        if (pos >= 0 && fseek(f, pos, SEEK_SET) != 0)
            return nrrd_fail(e, EC_EIO, "cannot seek in the data file");
    }

    buf = (unsigned char *)ec__io_alloc(e->opt, need);
    if (buf == NULL)
        return nrrd_fail(e, EC_ENOMEM, "out of memory (%lu bytes of data)",
                         (unsigned long)need);
    got = fread(buf, 1, need, f);
    if (got < need) {
        int err = ferror(f);
        ec__io_free(e->opt, buf);
        if (err)
            return nrrd_fail(e, EC_EIO, "read error in the data");
        return nrrd_fail(e, EC_EFORMAT,
                         "data truncated: %lu bytes expected, %lu present",
                         (unsigned long)need, (unsigned long)got);
    }
    *out = buf;
    return EC_OK;
}

#if NRRD_HAVE_ZLIB
static voidpf nrrd_zalloc(voidpf user, uInt items, uInt size)
{
    const ec_io_read_options *o = (const ec_io_read_options *)user;
    if (size != 0 && items > (uInt)-1 / size)
        return Z_NULL;
    return ec__io_alloc(o, (size_t)items * size);
}

static void nrrd_zfree(voidpf user, voidpf p)
{
    ec__io_free((const ec_io_read_options *)user, p);
}

/* Gzip (or zlib) encoding: inflates, drops byte_skip bytes of the
 * decompressed stream, keeps the next `need` bytes. The output buffer is
 * allocated whole when the file holds at least need / NRRD_PREALLOC_RATIO
 * encoded bytes, else it grows with the data actually decompressed, so a
 * header lying over a small file never allocates more than a bounded
 * multiple of the file's size. With a ratio limit, a file whose
 * size cannot hold `skip + need` bytes at that ratio is refused before
 * inflating, and inflating stops as soon as the output outgrows the input
 * read so far times the ratio (plus one chunk). */
static ec_status nrrd_read_gzip_data(FILE *f, const nrrd_hdr *h, size_t need,
                                     unsigned char **out, const nrrd_err *e)
{
    z_stream zs;
    unsigned char *in = NULL;
    unsigned char *scratch = NULL;
    unsigned char *buf = NULL;
    size_t cap = 0;
    size_t have = 0;
    size_t skip = h->byte_skip > 0 ? (size_t)h->byte_skip : 0;
    const uint32_t ratio = e->opt->max_ratio;
    double consumed = 0.0, produced_all = 0.0;
    double enc = -1.0; /* encoded bytes left in the file, -1: unknown */
    int eof = 0;
    int zr;
    ec_status st = EC_OK;

    *out = NULL;
    if (h->byte_skip == -1)
        return nrrd_fail(e, EC_EFORMAT,
                         "byte skip -1 is only valid with raw encoding");
    {
        long pos = ftell(f);
        if (pos >= 0 && fseek(f, 0, SEEK_END) == 0) {
            long end = ftell(f);
            if (fseek(f, pos, SEEK_SET) != 0)
                return nrrd_fail(e, EC_EIO, "cannot seek in the data file");
            if (end >= pos)
                enc = (double)(end - pos);
        } else {
            clearerr(f);
            if (pos >= 0 && fseek(f, pos, SEEK_SET) != 0)
                return nrrd_fail(e, EC_EIO, "cannot seek in the data file");
        }
    }
    if (ratio > 0 && enc >= 0.0) {
        /* The encoded bytes left in the file bound what they can decode
         * to. */
        double dec = (double)need + (double)skip;
        if (dec > enc * (double)ratio + (double)NRRD_CHUNK)
            return nrrd_fail(e, EC_EOVERFLOW,
                             "gzip data of %.0f bytes would decode to %.0f "
                             "bytes: ratio above the reader's max_ratio %lu",
                             enc, dec, (unsigned long)ratio);
    }
    memset(&zs, 0, sizeof zs);
    zs.zalloc = nrrd_zalloc;
    zs.zfree = nrrd_zfree;
    zs.opaque = (voidpf)e->opt;
    if (inflateInit2(&zs, 15 + 32) != Z_OK)
        return nrrd_fail(e, EC_ENOMEM, "cannot initialize zlib");
    in = (unsigned char *)ec__io_alloc(e->opt, NRRD_CHUNK);
    scratch = (unsigned char *)ec__io_alloc(e->opt, NRRD_CHUNK);
    /* The output takes its full size at once where the file is large
     * enough to hold it at NRRD_PREALLOC_RATIO (CT data compress 2-4x):
     * no copies as it grows, and a peak of the data alone. Otherwise it
     * starts at 1 MiB and doubles with the data actually decompressed,
     * so that a header lying over a small file allocates at most about
     * twice what the file decodes to. */
    if (enc >= 0.0 && (double)need <= enc * NRRD_PREALLOC_RATIO)
        cap = need;
    else
        cap = need < ((size_t)1 << 20) ? need : ((size_t)1 << 20);
    buf = (unsigned char *)ec__io_alloc(e->opt, cap);
    if (in == NULL || scratch == NULL || buf == NULL) {
        st = nrrd_fail(e, EC_ENOMEM, "out of memory");
        goto done;
    }

    while (have < need) {
        unsigned char *dst;
        size_t room;
        uInt before_out;

        if (zs.avail_in == 0 && !eof) {
            size_t got = fread(in, 1, NRRD_CHUNK, f);
            if (got < NRRD_CHUNK) {
                if (ferror(f)) {
                    st = nrrd_fail(e, EC_EIO, "read error in the data");
                    goto done;
                }
                eof = 1;
            }
            zs.next_in = in;
            zs.avail_in = (uInt)got;
        }
        if (skip > 0) {
            dst = scratch;
            room = skip < NRRD_CHUNK ? skip : NRRD_CHUNK;
        } else {
            if (have == cap) {
                size_t ncap = cap > need / 2 ? need : cap * 2;
                unsigned char *nb =
                    (unsigned char *)ec__io_realloc(e->opt, buf, have, ncap);
                if (nb == NULL) {
                    st = nrrd_fail(e, EC_ENOMEM,
                                   "out of memory (%lu bytes of data)",
                                   (unsigned long)need);
                    goto done;
                }
                buf = nb;
                cap = ncap;
            }
            dst = buf + have;
            room = cap - have;
            /* At most 1 MiB a call, so that the ratio check below runs
             * before the output can outgrow it by much. */
            if (room > ((size_t)1 << 20))
                room = (size_t)1 << 20;
        }
        zs.next_out = dst;
        zs.avail_out = (uInt)room;
        before_out = zs.avail_out;
        {
            uInt before_in = zs.avail_in;
            zr = inflate(&zs, Z_NO_FLUSH);
            consumed += (double)(before_in - zs.avail_in);
        }
        {
            size_t produced = (size_t)(before_out - zs.avail_out);
            if (skip > 0)
                skip -= produced;
            else
                have += produced;
            produced_all += (double)produced;
        }
        if (ratio > 0 &&
            produced_all > consumed * (double)ratio + (double)NRRD_CHUNK) {
            st = nrrd_fail(e, EC_EOVERFLOW,
                           "gzip data decode to more than max_ratio %lu "
                           "times their size (%.0f bytes from %.0f)",
                           (unsigned long)ratio, produced_all, consumed);
            goto done;
        }
        if (zr == Z_STREAM_END) {
            if (have >= need)
                break;
            /* Another gzip member may follow (concatenated streams). */
            if (zs.avail_in == 0 && eof)
                break;
            if (inflateReset(&zs) != Z_OK) {
                st = nrrd_fail(e, EC_EFORMAT, "corrupt gzip data");
                goto done;
            }
            continue;
        }
        if (zr == Z_BUF_ERROR) {
            if (zs.avail_in == 0 && eof)
                break; /* no more input: truncated */
            continue;
        }
        if (zr == Z_MEM_ERROR) {
            st = nrrd_fail(e, EC_ENOMEM, "out of memory in zlib");
            goto done;
        }
        if (zr != Z_OK) {
            st = nrrd_fail(e, EC_EFORMAT, "corrupt gzip data (%s)",
                           zs.msg != NULL ? zs.msg : "inflate error");
            goto done;
        }
        if (zs.avail_in == 0 && eof && zs.avail_out != 0)
            break; /* all input used, output not full: truncated */
    }
    if (have < need) {
        st = nrrd_fail(e, EC_EFORMAT,
                       "gzip data truncated: %lu bytes expected, %lu "
                       "decompressed",
                       (unsigned long)need, (unsigned long)have);
        goto done;
    }
    *out = buf;
    buf = NULL;
done:
    inflateEnd(&zs);
    ec__io_free(e->opt, in);
    ec__io_free(e->opt, scratch);
    ec__io_free(e->opt, buf);
    return st;
}
#endif

/* Reverses the order of voxels along one axis, in place. */
static void nrrd_swap_blocks(unsigned char *a, unsigned char *b, size_t len)
{
    unsigned char tmp[256];
    while (len > 0) {
        size_t k = len < sizeof tmp ? len : sizeof tmp;
        memcpy(tmp, a, k);
        memcpy(a, b, k);
        memcpy(b, tmp, k);
        a += k;
        b += k;
        len -= k;
    }
}

static void nrrd_flip(unsigned char *d, const size_t n[3], size_t elem,
                      int axis)
{
    size_t row = n[0] * elem;
    size_t slice = row * n[1];
    size_t i, j, k;
    if (axis == 0) {
        for (k = 0; k < n[1] * n[2]; ++k) {
            unsigned char *r = d + k * row;
            for (i = 0; i < n[0] / 2; ++i)
                nrrd_swap_blocks(r + i * elem, r + (n[0] - 1 - i) * elem,
                                 elem);
        }
    } else if (axis == 1) {
        for (k = 0; k < n[2]; ++k) {
            unsigned char *s = d + k * slice;
            for (j = 0; j < n[1] / 2; ++j)
                nrrd_swap_blocks(s + j * row, s + (n[1] - 1 - j) * row, row);
        }
    } else {
        for (k = 0; k < n[2] / 2; ++k)
            nrrd_swap_blocks(d + k * slice, d + (n[2] - 1 - k) * slice,
                             slice);
    }
}

/* Directory part of path (with the trailing separator) + name, unless name
 * is absolute. */
static char *nrrd_join(const ec_io_read_options *o, const char *path,
                        const char *name)
{
    size_t dir = 0;
    size_t i;
    size_t nl = strlen(name);
    char *r;
    int absolute = name[0] == '/';
#if defined(_WIN32)
    absolute = absolute || name[0] == '\\' ||
               (((name[0] >= 'A' && name[0] <= 'Z') ||
                 (name[0] >= 'a' && name[0] <= 'z')) &&
                name[1] == ':');
#endif
    if (!absolute) {
        for (i = 0; path[i] != '\0'; ++i) {
            if (path[i] == '/'
#if defined(_WIN32)
                || path[i] == '\\'
#endif
            )
                dir = i + 1;
        }
    }
    if (nl > SIZE_MAX - dir - 1)
        return NULL;
    r = (char *)ec__io_alloc(o, dir + nl + 1);
    if (r == NULL)
        return NULL;
    memcpy(r, path, dir);
    memcpy(r + dir, name, nl + 1);
    return r;
}

/* 1 if a detached data file name stays in the header's directory or
 * below it: relative, and no ".." component. */
static int nrrd_data_file_local(const char *name)
{
    const char *p = name;
    if (name[0] == '/')
        return 0;
#if defined(_WIN32)
    if (name[0] == '\\' || (name[0] != '\0' && name[1] == ':'))
        return 0;
#endif
    while (*p != '\0') {
        const char *q = p;
        while (*q != '\0' && *q != '/'
#if defined(_WIN32)
               && *q != '\\'
#endif
        )
            q++;
        if (q - p == 2 && p[0] == '.' && p[1] == '.')
            return 0;
        p = *q != '\0' ? q + 1 : q;
    }
    return 1;
}

/* Checks the sizes against the reader's limits, before any data are
 * allocated: axis sizes, voxel count, and the bytes of the data buffer
 * (the decoded samples as stored in the file, `need`). */
static ec_status nrrd_limits(const ec_io_read_options *o, const size_t n[3],
                             size_t nvox, size_t need, const nrrd_err *e)
{
    int a;
    for (a = 0; a < 3; ++a)
        if (o->max_dim > 0 && n[a] > (size_t)o->max_dim)
            return nrrd_fail(e, EC_EOVERFLOW,
                             "size %lu of axis %d is above the reader's "
                             "max_dim %ld",
                             (unsigned long)n[a], a, (long)o->max_dim);
    if (o->max_voxels > 0 && (uint64_t)nvox > o->max_voxels)
        return nrrd_fail(e, EC_EOVERFLOW,
                         "%lux%lux%lu = %.0f voxels is above the reader's "
                         "max_voxels %.0f",
                         (unsigned long)n[0], (unsigned long)n[1],
                         (unsigned long)n[2], (double)nvox,
                         (double)o->max_voxels);
    if (o->max_bytes > 0 && (uint64_t)need > o->max_bytes)
        return nrrd_fail(e, EC_EOVERFLOW,
                         "%.0f bytes of data are above the reader's "
                         "max_bytes %.0f",
                         (double)need, (double)o->max_bytes);
    return EC_OK;
}

/* Checks the header after the last line; fills voxel counts. */
static ec_status nrrd_validate(const nrrd_hdr *h, size_t n[3],
                               const nrrd_err *e)
{
    int a;
    if (!(h->seen & NF_TYPE))
        return nrrd_fail(e, EC_EFORMAT, "missing field 'type'");
    if (!(h->seen & NF_DIM))
        return nrrd_fail(e, EC_EFORMAT, "missing field 'dimension'");
    if (h->dim != 3)
        return nrrd_fail(e, EC_EUNSUPPORTED,
                         "dimension %d: only 3-D scalar volumes are "
                         "supported",
                         h->dim);
    if (!(h->seen & NF_SIZES))
        return nrrd_fail(e, EC_EFORMAT, "missing field 'sizes'");
    if (h->n_sizes != 3)
        return nrrd_fail(e, EC_EFORMAT, "%d sizes for dimension 3",
                         h->n_sizes);
    for (a = 0; a < 3; ++a) {
        if (h->sizes[a] < 2 || h->sizes[a] > INT32_MAX)
            return nrrd_fail(e, EC_EFORMAT,
                             "size %ld of axis %d out of range (>= 2 "
                             "required)",
                             h->sizes[a], a);
        n[a] = (size_t)h->sizes[a];
    }
    if (!(h->seen & NF_ENCODING))
        return nrrd_fail(e, EC_EFORMAT, "missing field 'encoding'");
    if (h->elem > 1 && h->endian == END_NONE)
        return nrrd_fail(e, EC_EFORMAT,
                         "missing field 'endian' (needed for multi-byte "
                         "samples)");
    if ((h->seen & NF_SPACINGS) && h->n_spacings != 3)
        return nrrd_fail(e, EC_EFORMAT, "%d spacings for dimension 3",
                         h->n_spacings);
    if ((h->seen & NF_DIRS) && h->n_dirs != 3)
        return nrrd_fail(e, EC_EFORMAT,
                         "%d space directions for dimension 3", h->n_dirs);
    if ((h->seen & NF_SPACEDIM) && h->space_dim != 3)
        return nrrd_fail(e, EC_EUNSUPPORTED,
                         "space dimension %d: only 3-D space is supported",
                         h->space_dim);
    if (h->encoding == ENC_GZIP && !NRRD_HAVE_ZLIB)
        return nrrd_fail(e, EC_EUNSUPPORTED,
                         "gzip encoding needs zlib, which this build does "
                         "not have (install zlib1g-dev and rebuild)");
    return EC_OK;
}

/* Spacing, origin and flip flags from spacings / space directions. */
static ec_status nrrd_geometry(const nrrd_hdr *h, const size_t n[3],
                               float spacing[3], float origin[3],
                               int flip[3], const nrrd_err *e)
{
    double s[3] = {1.0, 1.0, 1.0};
    double o[3] = {0.0, 0.0, 0.0};
    int a, c;

    if (h->n_origin == 3)
        for (a = 0; a < 3; ++a)
            o[a] = h->origin[a];
    if (h->seen & NF_DIRS) {
        for (a = 0; a < 3; ++a) {
            double diag = h->dirs[a][a];
            double tol = fabs(diag) * 1e-6;
            for (c = 0; c < 3; ++c)
                if (c != a && !(fabs(h->dirs[a][c]) <= tol))
                    return nrrd_fail(
                        e, EC_EUNSUPPORTED,
                        "space direction of axis %d is not aligned with "
                        "world axis %d (oblique or permuted volumes are not "
                        "supported)",
                        a, a);
            if (diag == 0.0)
                return nrrd_fail(e, EC_EFORMAT,
                                 "zero space direction for axis %d", a);
            s[a] = diag;
        }
    } else if (h->seen & NF_SPACINGS) {
        for (a = 0; a < 3; ++a) {
            double v = h->spacings[a];
            if (isnan(v))
                v = 1.0; /* "nan": spacing unknown */
            if (!isfinite(v) || v == 0.0)
                return nrrd_fail(e, EC_EFORMAT, "bad spacing of axis %d",
                                 a);
            s[a] = v;
        }
    }
    for (a = 0; a < 3; ++a) {
        flip[a] = s[a] < 0.0;
        if (flip[a]) {
            /* Voxel i sits at o + i*s; after the flip voxel j = n-1-i sits
             * at o + (n-1)*s + j*|s|. */
            o[a] += (double)(n[a] - 1) * s[a];
            s[a] = -s[a];
        }
        spacing[a] = (float)s[a];
        origin[a] = (float)o[a];
        if (!isfinite(spacing[a]) || !(spacing[a] > 0.0f))
            return nrrd_fail(e, EC_EFORMAT,
                             "spacing of axis %d not representable", a);
        if (!isfinite(origin[a]))
            return nrrd_fail(e, EC_EFORMAT,
                             "origin of axis %d not representable", a);
    }
    return EC_OK;
}

/* Converts int32 samples to int16 in place (n samples); 0 if one does not
 * fit. The int16 array shares the buffer: sample i is read (bytes 4i..4i+3)
 * before bytes 2i..2i+1 are written, and those belong to samples <= i. */
static int nrrd_i32_to_i16(unsigned char *d, size_t n, size_t *bad)
{
    size_t i;
    for (i = 0; i < n; ++i) {
        int32_t v;
        int16_t w;
        memcpy(&v, d + 4 * i, 4);
        if (v < INT16_MIN || v > INT16_MAX) {
            *bad = i;
            return 0;
        }
        w = (int16_t)v;
        memcpy(d + 2 * i, &w, 2);
    }
    return 1;
}

/* ----------------------------------------------------------- public */

static ec_status read_nrrd(const char *path, const ec_io_read_options *opt,
                           ec_io_volume *out, char *msg, size_t msg_size)
{
    ec_io_read_options o;
    nrrd_hdr h;
    nrrd_err e;
    FILE *hf = NULL;
    FILE *df = NULL;
    char *line = NULL;
    char *data_path = NULL;
    unsigned char *data = NULL;
    size_t n[3] = {0, 0, 0};
    size_t nvox = 0, need = 0;
    float spacing[3], origin[3];
    int flip[3] = {0, 0, 0};
    int ended_blank = 0;
    int r;
    int a;
    ec_status st = EC_OK;

    if (out != NULL)
        memset(out, 0, sizeof *out);
    if (path == NULL || out == NULL) {
        ec__io_msg(msg, msg_size, "ec_io_read_nrrd: NULL argument");
        return EC_EINVAL;
    }
    st = ec__io_options(opt, &o, "ec_io_read_nrrd", msg, msg_size);
    if (st != EC_OK)
        return st;
    memset(&h, 0, sizeof h);
    e.msg = msg;
    e.msg_size = msg_size;
    e.path = path;
    e.line = 0;
    e.opt = &o;

    hf = fopen(path, "rb");
    if (hf == NULL) {
        ec__io_msg(msg, msg_size, "cannot open '%s': %s", path,
                 strerror(errno));
        return EC_EIO;
    }
    line = (char *)ec__io_alloc(&o, NRRD_LINE_MAX + 1);
    if (line == NULL) {
        st = nrrd_fail(&e, EC_ENOMEM, "out of memory");
        goto done;
    }

    /* Magic. */
    e.line = 1;
    r = ec__io_read_line(hf, line, NRRD_LINE_MAX + 1, 0);
    if (r == LINE_ERR) {
        st = nrrd_fail(&e, EC_EIO, "read error");
        goto done;
    }
    if (r != LINE_OK || strncmp(line, "NRRD000", 7) != 0 ||
        line[7] < '1' || line[7] > '9' || !nrrd_at_end(line + 8)) {
        st = nrrd_fail(&e, EC_EFORMAT, "not a NRRD file (no NRRD000x "
                                       "magic)");
        goto done;
    }

    /* Fields until a blank line (attached data follow it) or the end. */
    for (;;) {
        e.line++;
        r = ec__io_read_line(hf, line, NRRD_LINE_MAX + 1, 0);
        if (r == LINE_EOF)
            break;
        if (r == LINE_LONG) {
            st = nrrd_fail(&e, EC_EFORMAT, "header line longer than %d "
                                           "bytes",
                           NRRD_LINE_MAX);
            goto done;
        }
        if (r == LINE_ERR) {
            st = nrrd_fail(&e, EC_EIO, "read error");
            goto done;
        }
        if (r == LINE_NUL) {
            st = nrrd_fail(&e, EC_EFORMAT, "NUL byte in the header");
            goto done;
        }
        if (line[0] == '\0') {
            ended_blank = 1;
            break;
        }
        if (line[0] == '#')
            continue;
        st = nrrd_field(&h, line, &e);
        if (st != EC_OK)
            goto done;
    }
    e.line = 0;

    st = nrrd_validate(&h, n, &e);
    if (st != EC_OK)
        goto done;
    st = nrrd_geometry(&h, n, spacing, origin, flip, &e);
    if (st != EC_OK)
        goto done;
    if (!nrrd_mul(n[0], n[1], &nvox) || !nrrd_mul(nvox, n[2], &nvox) ||
        !nrrd_mul(nvox, h.elem, &need)) {
        st = nrrd_fail(&e, EC_EOVERFLOW, "volume size overflows");
        goto done;
    }
    st = nrrd_limits(&o, n, nvox, need, &e);
    if (st != EC_OK)
        goto done;

    /* Data source. */
    if (h.data_file != NULL) {
        if (!(o.flags & EC_IO_READ_ANY_DATA_FILE) &&
            !nrrd_data_file_local(h.data_file)) {
            st = nrrd_fail(&e, EC_EINVAL,
                           "data file '%.200s' is outside the header's "
                           "directory (absolute or through '..'); "
                           "EC_IO_READ_ANY_DATA_FILE allows it",
                           h.data_file);
            goto done;
        }
        data_path = nrrd_join(&o, path, h.data_file);
        if (data_path == NULL) {
            st = nrrd_fail(&e, EC_ENOMEM, "out of memory");
            goto done;
        }
        df = fopen(data_path, "rb");
        if (df == NULL) {
            ec__io_msg(msg, msg_size, "%s: cannot open data file '%s': %s",
                     path, data_path, strerror(errno));
            st = EC_EIO;
            goto done;
        }
        e.path = data_path;
    } else {
        if (!ended_blank) {
            st = nrrd_fail(&e, EC_EFORMAT,
                           "no data: the header has neither a blank line "
                           "followed by data nor a 'data file' field");
            goto done;
        }
        df = hf;
    }

    st = nrrd_skip_lines(df, h.line_skip, &e);
    if (st != EC_OK)
        goto done;
    if (h.encoding == ENC_RAW) {
        st = nrrd_read_raw_data(df, &h, need, &data, &e);
    } else {
#if NRRD_HAVE_ZLIB
        st = nrrd_read_gzip_data(df, &h, need, &data, &e);
#else
        st = nrrd_fail(&e, EC_EUNSUPPORTED, "gzip encoding needs zlib");
#endif
    }
    if (st != EC_OK)
        goto done;

    if (h.elem > 1 && ((h.endian == END_LITTLE) != nrrd_host_little()))
        nrrd_swap_bytes(data, nvox, h.elem);

    if (h.type == NT_I32) {
        size_t bad = 0;
        unsigned char *shrunk;
        if (!nrrd_i32_to_i16(data, nvox, &bad)) {
            int32_t v;
            memcpy(&v, data + 4 * bad, 4);
            st = nrrd_fail(&e, EC_EUNSUPPORTED,
                           "int32 sample %lu = %ld does not fit in int16",
                           (unsigned long)bad, (long)v);
            goto done;
        }
        need = nvox * 2;
        shrunk = (unsigned char *)ec__io_realloc(&o, data, need, need);
        if (shrunk != NULL)
            data = shrunk;
    }
    {
        size_t elem_out = h.type == NT_I32 ? 2 : h.elem;
        for (a = 0; a < 3; ++a)
            if (flip[a])
                nrrd_flip(data, n, elem_out, a);
    }

    for (a = 0; a < 3; ++a) {
        out->dims[a] = (int32_t)n[a];
        out->spacing[a] = spacing[a];
        out->origin[a] = origin[a];
    }
    switch (h.type) {
    case NT_U8: out->type = EC_U8; break;
    case NT_U16: out->type = EC_U16; break;
    case NT_F32: out->type = EC_F32; break;
    default: out->type = EC_I16; break;
    }
    out->data = data;
    out->bytes = need;
    out->allocator = o.allocator;
    data = NULL;

done:
    if (df != NULL && df != hf)
        fclose(df);
    if (hf != NULL)
        fclose(hf);
    ec__io_free(&o, line);
    ec__io_free(&o, data_path);
    ec__io_free(&o, h.data_file);
    ec__io_free(&o, data);
    if (st != EC_OK && out != NULL)
        memset(out, 0, sizeof *out);
    return st;
}

static size_t nrrd_type_size(int32_t type)
{
    switch (type) {
    case EC_U8: return 1;
    case EC_U16: return 2;
    case EC_I16: return 2;
    case EC_F32: return 4;
    default: return 0;
    }
}

static ec_status read_raw(const char *path, const ec_io_read_options *opt,
                          const int32_t dims[3], int32_t type,
                          const float spacing[3], ec_io_volume *out, char *msg,
                          size_t msg_size)
{
    ec_io_read_options o;
    nrrd_err e;
    size_t n[3];
    ec_status st;
    FILE *f;
    size_t elem = nrrd_type_size(type);
    size_t nvox = 1, need = 0, got;
    unsigned char *data;
    unsigned char extra;
    int a;

    if (out != NULL)
        memset(out, 0, sizeof *out);
    if (path == NULL || dims == NULL || out == NULL) {
        ec__io_msg(msg, msg_size, "ec_io_read_raw: NULL argument");
        return EC_EINVAL;
    }
    st = ec__io_options(opt, &o, "ec_io_read_raw", msg, msg_size);
    if (st != EC_OK)
        return st;
    if (elem == 0) {
        ec__io_msg(msg, msg_size, "ec_io_read_raw: unknown type %d",
                 (int)type);
        return EC_EINVAL;
    }
    for (a = 0; a < 3; ++a) {
        if (dims[a] < 2) {
            ec__io_msg(msg, msg_size, "ec_io_read_raw: dims[%d] = %d < 2", a,
                     (int)dims[a]);
            return EC_EINVAL;
        }
        if (!nrrd_mul(nvox, (size_t)dims[a], &nvox)) {
            ec__io_msg(msg, msg_size, "ec_io_read_raw: size overflows");
            return EC_EOVERFLOW;
        }
        if (spacing != NULL && !isfinite(spacing[a])) {
            ec__io_msg(msg, msg_size, "ec_io_read_raw: spacing[%d] not finite",
                     a);
            return EC_ENONFINITE;
        }
    }
    if (!nrrd_mul(nvox, elem, &need)) {
        ec__io_msg(msg, msg_size, "ec_io_read_raw: size overflows");
        return EC_EOVERFLOW;
    }
    e.msg = msg;
    e.msg_size = msg_size;
    e.path = path;
    e.line = 0;
    e.opt = &o;
    for (a = 0; a < 3; ++a)
        n[a] = (size_t)dims[a];
    st = nrrd_limits(&o, n, nvox, need, &e);
    if (st != EC_OK)
        return st;

    f = fopen(path, "rb");
    if (f == NULL) {
        ec__io_msg(msg, msg_size, "cannot open '%s': %s", path,
                 strerror(errno));
        return EC_EIO;
    }
    /* Size check before the allocation when the file is seekable. */
    if (fseek(f, 0, SEEK_END) == 0) {
        long end = ftell(f);
        if (end >= 0 && (size_t)end != need) {
            fclose(f);
            ec__io_msg(msg, msg_size,
                     "%s: raw file has %ld bytes, %lu expected (%dx%dx%d "
                     "samples of %lu bytes)",
                     path, end, (unsigned long)need, (int)dims[0],
                     (int)dims[1], (int)dims[2], (unsigned long)elem);
            return EC_EFORMAT;
        }
    }
    clearerr(f);
    if (fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        ec__io_msg(msg, msg_size, "%s: cannot seek", path);
        return EC_EIO;
    }
    data = (unsigned char *)ec__io_alloc(&o, need);
    if (data == NULL) {
        fclose(f);
        ec__io_msg(msg, msg_size, "out of memory (%lu bytes)",
                 (unsigned long)need);
        return EC_ENOMEM;
    }
    got = fread(data, 1, need, f);
    if (got < need || fread(&extra, 1, 1, f) != 0) {
        int err = ferror(f);
        fclose(f);
        ec__io_free(&o, data);
        if (err) {
            ec__io_msg(msg, msg_size, "%s: read error", path);
            return EC_EIO;
        }
        ec__io_msg(msg, msg_size, "%s: raw file size is not %lu bytes", path,
                 (unsigned long)need);
        return EC_EFORMAT;
    }
    fclose(f);

    if (elem > 1 && !nrrd_host_little())
        nrrd_swap_bytes(data, nvox, elem);
    for (a = 0; a < 3; ++a) {
        out->dims[a] = dims[a];
        out->spacing[a] = spacing != NULL ? spacing[a] : 1.0f;
        out->origin[a] = 0.0f;
    }
    out->type = type;
    out->data = data;
    out->bytes = need;
    out->allocator = o.allocator;
    return EC_OK;
}

ec_status ec_io_read_nrrd(const char *path, const ec_io_read_options *opt,
                          ec_io_volume *out, char *msg, size_t msg_size)
{
    char local[EC__IO_MSG_LOCAL] = "";
    char *m = msg && msg_size ? msg : local;
    size_t ms = msg && msg_size ? msg_size : sizeof local;
    return ec__io_report(opt, read_nrrd(path, opt, out, m, ms), m);
}

ec_status ec_io_read_raw(const char *path, const ec_io_read_options *opt,
                         const int32_t dims[3], int32_t type,
                         const float spacing[3], ec_io_volume *out, char *msg,
                         size_t msg_size)
{
    char local[EC__IO_MSG_LOCAL] = "";
    char *m = msg && msg_size ? msg : local;
    size_t ms = msg && msg_size ? msg_size : sizeof local;
    return ec__io_report(opt, read_raw(path, opt, dims, type, spacing, out, m, ms),
                         m);
}

void ec_io_volume_desc(const ec_io_volume *v, int32_t borrow,
                       ec_volume_desc *desc)
{
    if (!desc) return;
    ec_volume_desc_init(desc);
    if (!v) return;
    desc->nx = v->dims[0];
    desc->ny = v->dims[1];
    desc->nz = v->dims[2];
    desc->type = v->type;
    memcpy(desc->spacing, v->spacing, sizeof desc->spacing);
    memcpy(desc->origin, v->origin, sizeof desc->origin);
    desc->data = v->data;
    desc->flags = borrow ? EC_VOLUME_BORROW : 0;
}

void ec_io_volume_free(ec_io_volume *v)
{
    if (v == NULL)
        return;
    if (v->data != NULL) {
        if (v->allocator.free != NULL)
            v->allocator.free(v->allocator.user, v->data);
        else
            free(v->data);
    }
    memset(v, 0, sizeof *v);
}
