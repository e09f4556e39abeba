/* SPDX-License-Identifier: MIT */
/* Shared by the optional I/O files (io_*.c). */
#ifndef EC_IO_INTERNAL_H
#define EC_IO_INTERNAL_H

#include <stddef.h>
#include <stdio.h>

#include "ec_io.h"

/* printf-style message into msg (msg_size bytes); nothing if msg is NULL or
 * msg_size is 0. Defined in text.c. */
void ec__io_msg(char *msg, size_t msg_size, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Results of ec__io_read_line. */
enum { LINE_OK = 1, LINE_EOF = 0, LINE_LONG = -1, LINE_ERR = -2,
       LINE_NUL = -3 };

/* Reads one line into buf (NUL-terminated, newline and a trailing CR
 * removed; cap bytes with the NUL). LINE_EOF only when nothing at all was
 * read, LINE_NUL when the line holds a NUL byte. On LINE_LONG the rest of
 * the line is consumed when swallow is non-zero (so that a caller can go
 * on counting lines), else left unread. Defined in text.c. */
int ec__io_read_line(FILE *f, char *buf, size_t cap, int swallow);

/* Resolves reader options: NULL or a short struct_size gives the defaults
 * for the missing fields, a NULL allocator the libc one. EC_EINVAL (with
 * a message) for an unusable struct_size, a half-set allocator or a
 * negative limit. Defined in text.c. */
ec_status ec__io_options(const ec_io_read_options *in, ec_io_read_options *o,
                         const char *who, char *msg, size_t msg_size);

/* The core's default allocator (ctx.c): posix_memalign and free. */
void ec__libc_allocator(ec_allocator *a);

/* The ctx's allocator, and a failure recorded as the ctx's last error and
 * passed to its hook (ctx.c). */
void ec__ctx_allocator(const ec_ctx *ctx, ec_allocator *a);
void ec__ctx_report(ec_ctx *ctx, ec_status s, const char *msg);

/* A reader's exit: a failure (st != EC_OK) is also reported to opt->ctx
 * when there is one. Returns st. Defined in text.c. */
ec_status ec__io_report(const ec_io_read_options *opt, ec_status st,
                        const char *msg);

/* The message buffer of a reader: the caller's, or local (n bytes) when
 * the caller gave none, so that a ctx still gets the message. */
#define EC__IO_MSG_LOCAL 512

/* Allocation through resolved options (64-byte aligned; size 0 allowed). */
void *ec__io_alloc(const ec_io_read_options *o, size_t size);
void ec__io_free(const ec_io_read_options *o, void *p);
/* Grows (or shrinks) a block by alloc + copy + free: ec_allocator has no
 * realloc. keep bytes of p are copied; p is freed only on success. */
void *ec__io_realloc(const ec_io_read_options *o, void *p, size_t keep,
                     size_t size);

#endif /* EC_IO_INTERNAL_H */
