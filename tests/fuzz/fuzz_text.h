/* SPDX-License-Identifier: MIT */
/*
 * Shared by the reader fuzz targets (fuzz_tf.c, fuzz_path.c, and CHECK,
 * the hash and the counting allocator for fuzz_nrrd.c): the input written
 * to a file in a private temporary directory, reader options chosen from
 * a hash of the input, and an allocator that counts (and may refuse) what
 * the reader takes. Include it before any system header.
 */
#ifndef EC_FUZZ_TEXT_H
#define EC_FUZZ_TEXT_H

#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "ec_io.h"

/* Helpers a target may leave unused. */
#if defined(__GNUC__)
#define FZ_UNUSED __attribute__((unused))
#else
#define FZ_UNUSED
#endif

#define CHECK(c)                                                           \
    do {                                                                   \
        if (!(c)) {                                                        \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__,         \
                    __LINE__, #c);                                         \
            abort();                                                       \
        }                                                                  \
    } while (0)

typedef struct fz_alloc {
    long calls, fail_at, live;
} fz_alloc;

static void *fz_alloc_fn(void *user, size_t size, size_t align)
{
    fz_alloc *a = (fz_alloc *)user;
    void *p = NULL;
    CHECK(align >= 1 && align <= 64 && (align & (align - 1)) == 0);
    if (++a->calls == a->fail_at) return NULL;
    if (align < sizeof(void *)) align = sizeof(void *);
    if (posix_memalign(&p, align, size ? size : 1) != 0) return NULL;
    a->live++;
    return p;
}

static void fz_free_fn(void *user, void *p)
{
    fz_alloc *a = (fz_alloc *)user;
    if (!p) return;
    a->live--;
    free(p);
}

static uint64_t fz_hash(const uint8_t *p, size_t n)
{
    uint64_t h = 1469598103934665603ull;
    size_t i;
    for (i = 0; i < n; i++) h = (h ^ p[i]) * 1099511628211ull;
    return h ^ (h >> 29);
}

static char fz_dir[64];

static void fz_remove_dir(void)
{
    if (fz_dir[0]) rmdir(fz_dir);
}

/* Writes the input to a new file in this process's private directory;
 * path gets its name. 0 on failure. */
FZ_UNUSED static int fz_write_input(const char *tag, const uint8_t *p, size_t n,
                          char *path, size_t path_size)
{
    FILE *f;
    int fd, ok;
    if (!fz_dir[0]) {
        snprintf(fz_dir, sizeof fz_dir, "/tmp/ec_fuzz_%s.XXXXXX", tag);
        if (!mkdtemp(fz_dir)) {
            perror("mkdtemp");
            abort();
        }
        atexit(fz_remove_dir);
    }
    snprintf(path, path_size, "%s/inXXXXXX", fz_dir);
    fd = mkstemp(path);
    if (fd < 0) return 0;
    f = fdopen(fd, "wb");
    if (!f) {
        close(fd);
        unlink(path);
        return 0;
    }
    ok = n == 0 || fwrite(p, 1, n, f) == n;
    if (fclose(f) != 0 || !ok) {
        unlink(path);
        return 0;
    }
    return 1;
}

/* Reader options from the hash: the defaults, a small max_records, or the
 * counting allocator (failing at one call for some inputs). */
FZ_UNUSED static void fz_options(uint64_t h, ec_io_read_options *o, fz_alloc *a,
                       int *custom)
{
    ec_io_read_options_init(o);
    memset(a, 0, sizeof *a);
    *custom = 0;
    switch ((h >> 4) & 7) {
    case 0:
        o->max_records = (int32_t)(1 + ((h >> 8) & 7));
        break;
    case 1:
        a->fail_at = 1 + (long)((h >> 8) & 3);
        /* fall through */
    case 2:
    case 3:
        o->allocator.alloc = fz_alloc_fn;
        o->allocator.free = fz_free_fn;
        o->allocator.user = a;
        *custom = 1;
        break;
    default:
        break;
    }
}

#endif
