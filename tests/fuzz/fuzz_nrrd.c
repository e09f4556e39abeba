/* SPDX-License-Identifier: MIT */
/*
 * libFuzzer target for the NRRD reader (`make fuzz`): every input is
 * written to a temporary file and read back with ec_io_read_nrrd, which
 * must return a status (never crash, hang or leak) and, on success, a
 * volume whose size matches its dimensions and type.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "ec_io.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[64], msg[256];
    ec_io_volume v;
    FILE *f;
    snprintf(path, sizeof path, "/tmp/ec_fuzz_nrrd_%ld.nrrd", (long)getpid());
    f = fopen(path, "wb");
    if (!f) return 0;
    if (size) fwrite(data, 1, size, f);
    fclose(f);
    if (ec_io_read_nrrd(path, &v, msg, sizeof msg) == EC_OK) {
        size_t elem = v.type == EC_U8 ? 1 : v.type == EC_F32 ? 4 : 2;
        size_t want = (size_t)v.dims[0] * (size_t)v.dims[1] * (size_t)v.dims[2] * elem;
        if (v.bytes != want || !v.data) abort();
        ec_io_volume_free(&v);
    } else if (msg[0] == '\0') {
        abort(); /* a failure must say why */
    }
    unlink(path);
    return 0;
}
