/* SPDX-License-Identifier: MIT */
/* Shared by the optional I/O files (io_*.c). */
#ifndef EC_IO_INTERNAL_H
#define EC_IO_INTERNAL_H

#include <stddef.h>

/* printf-style message into msg (msg_size bytes); nothing if msg is NULL or
 * msg_size is 0. Defined in io_text.c. */
void ec__io_msg(char *msg, size_t msg_size, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

#endif /* EC_IO_INTERNAL_H */
