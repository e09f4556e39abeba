/* SPDX-License-Identifier: MIT */
/*
 * endocast optional I/O: PNG and OpenEXR writers, NRRD/raw volume reader,
 * transfer-function and camera-path text readers.
 *
 * This part is separate from the core library: the core never includes
 * png.h, openexr.h or zlib.h. Writers that were not built (WITH_PNG=0,
 * WITH_EXR=0) and gzip NRRD without zlib return EC_EUNSUPPORTED;
 * ec_io_features() tells which are present.
 *
 * Unlike the core, these functions allocate with libc malloc and do file
 * I/O by path. They keep no global state and are thread-safe on distinct
 * arguments. On failure a message is written to msg (msg_size bytes, may be
 * NULL/0).
 */
#ifndef EC_IO_H
#define EC_IO_H

#include "endocast.h"

#ifdef __cplusplus
extern "C" {
#endif

enum {
    EC_IO_PNG = 1u << 0,  /* libpng writer built in */
    EC_IO_EXR = 1u << 1,  /* OpenEXR (OpenEXRCore C API) writer built in */
    EC_IO_GZIP = 1u << 2  /* zlib: gzip-encoded NRRD readable */
};

/* EC_IO_* mask of what this build has. */
EC_API uint32_t ec_io_features(void);

/* 8-bit RGBA PNG of a premultiplied float RGBA image (4 floats a pixel,
 * row-major, y = 0 the top row): each channel round(255*clamp(v, 0, 1)). */
EC_API ec_status ec_io_write_png(const char *path, const float *rgba,
                                 int32_t width, int32_t height, char *msg,
                                 size_t msg_size);

/* 8-bit grey PNG of one float plane mapped linearly from [lo, hi] to
 * [255, 0] (near is bright); non-finite values are written as 0 (black).
 * Used for depth (Z) and skip (S) images. */
EC_API ec_status ec_io_write_png_gray(const char *path, const float *plane,
                                      int32_t width, int32_t height, float lo,
                                      float hi, char *msg, size_t msg_size);

/* OpenEXR scanline file with n float32 channels (names[i], planes[i] of
 * width*height floats, row-major). OpenEXR stores channels sorted by name
 * whatever the order given; NULL planes are skipped. */
EC_API ec_status ec_io_write_exr(const char *path, int32_t width,
                                 int32_t height, int32_t n,
                                 const char *const *names,
                                 const float *const *planes, char *msg,
                                 size_t msg_size);

/* A volume read from a file: packed voxels, x fastest, ready for an
 * ec_volume_desc. Free with ec_io_volume_free. */
typedef struct ec_io_volume {
    int32_t dims[3];
    int32_t type;        /* EC_U8, EC_U16, EC_I16, EC_F32 */
    float spacing[3];
    float origin[3];
    void *data;          /* malloc'ed */
    size_t bytes;
} ec_io_volume;

/* Reads .nrrd (attached) or .nhdr (detached data file), raw or gzip
 * encoding, little or big endian; "spacings" or "space directions" (axis
 * aligned; negative directions are flipped so that spacing > 0 and world
 * positions are kept) and "space origin". Types: uchar/uint8, ushort/uint16,
 * short/int16, float; int32 data is converted to int16 when it fits. */
EC_API ec_status ec_io_read_nrrd(const char *path, ec_io_volume *out,
                                 char *msg, size_t msg_size);

/* Reads a headerless raw file of the given dims and type (little endian). */
EC_API ec_status ec_io_read_raw(const char *path, const int32_t dims[3],
                                int32_t type, const float spacing[3],
                                ec_io_volume *out, char *msg, size_t msg_size);

EC_API void ec_io_volume_free(ec_io_volume *v);

/* Fills *desc (initialized as by ec_volume_desc_init) to describe v:
 * dims, type, spacing, origin and data, with flags = EC_VOLUME_BORROW when
 * borrow is non-zero (v must then outlive the volume). Allocates nothing. */
EC_API void ec_io_volume_desc(const ec_io_volume *v, int32_t borrow,
                              ec_volume_desc *desc);

/* Reads transfer-function nodes "value r g b a" (one a line, '#' comments,
 * ascending values) into *nodes (malloc'ed, 5 floats a node). */
EC_API ec_status ec_io_read_tf(const char *path, float **nodes, int32_t *n,
                               char *msg, size_t msg_size);

/* Reads a camera path: one camera a line "x y z dx dy dz ux uy uz" (mm),
 * '#' comments, into *cams (malloc'ed, 9 floats a camera). */
EC_API ec_status ec_io_read_path(const char *path, float **cams, int32_t *n,
                                 char *msg, size_t msg_size);

/* Frees memory returned by ec_io_read_tf / ec_io_read_path. */
EC_API void ec_io_free(void *p);

#ifdef __cplusplus
}
#endif

#endif /* EC_IO_H */
