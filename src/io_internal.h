/* SPDX-License-Identifier: MIT */
/* Shared by the optional I/O files (io_*.c). */
#ifndef EC_IO_INTERNAL_H
#define EC_IO_INTERNAL_H

#include <stddef.h>
#include <stdio.h>

/* printf-style message into msg (msg_size bytes); nothing if msg is NULL or
 * msg_size is 0. Defined in io_text.c. */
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
 * on counting lines), else left unread. Defined in io_text.c. */
int ec__io_read_line(FILE *f, char *buf, size_t cap, int swallow);

#endif /* EC_IO_INTERNAL_H */
