/* SPDX-License-Identifier: MIT */
/*
 * endocast optional I/O: PNG writers (to a file or into memory), the
 * OpenEXR writer, NRRD/raw and DICOM series volume readers, transfer-function and camera-path text readers.
 *
 * This part is separate from the core library: the core never includes
 * png.h, openexr.h or zlib.h. Writers that were not built (WITH_PNG=0,
 * WITH_EXR=0) and gzip NRRD without zlib return EC_EUNSUPPORTED;
 * ec_io_features() tells which are present.
 *
 * Unlike the core, these functions do file I/O by path and allocate (with
 * the allocator of their ec_io_read_options, libc by default). They keep no global state and are thread-safe on distinct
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
    EC_IO_GZIP = 1u << 2, /* zlib: gzip-encoded NRRD readable */
    EC_IO_DICOM = 1u << 3 /* GDCM: DICOM series readable */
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

/* Options of every reader (ec_io_read_nrrd, ec_io_read_raw, ec_io_read_tf,
 * ec_io_read_path): where the memory comes from and how much a file may ask
 * for. A reader checks the limits against the header (and, for compressed
 * data, the file's size) before it allocates anything for the data, and
 * again while it inflates, so a hostile file costs at most the limits.
 * Pass NULL for the defaults of ec_io_read_options_init. A limit of 0 means
 * "no limit of this kind" (the size arithmetic is still checked). */
typedef struct ec_io_read_options {
    size_t struct_size;     /* sizeof(ec_io_read_options) */
    ec_allocator allocator; /* every allocation of the reader and the
                               memory it returns; alloc == NULL: libc.
                               The returned memory is freed with
                               ec_io_volume_free / ec_io_free, which use
                               the same allocator */
    int32_t max_dim;        /* largest size of one axis; default 16384 */
    uint64_t max_voxels;    /* largest nx*ny*nz; default 2^30 */
    uint64_t max_bytes;     /* largest voxel data as stored in memory
                               after decoding; default 2^30 (1 GiB) */
    uint32_t max_ratio;     /* largest compression ratio of encoded data
                               (decoded bytes / encoded bytes in the file);
                               default 256 */
    int32_t max_records;    /* text readers: most TF nodes or path
                               cameras; default 2^20 */
    uint32_t flags;         /* EC_IO_READ_* */
    ec_ctx *ctx;            /* optional: with a ctx, the reader allocates
                               with its allocator (unless allocator is
                               set) and reports a failure as the core does:
                               the ctx's last error and error hook get the
                               message too */
} ec_io_read_options;

enum {
    /* A detached NRRD header (.nhdr) may name any data file: an absolute
     * path or one that leaves the header's directory through "..". By
     * default only a relative name without ".." components is accepted
     * (a file in the header's directory or below it; symbolic links are
     * followed as the file system resolves them). */
    EC_IO_READ_ANY_DATA_FILE = 1u << 0
};

/* Fills *o with the defaults above (libc allocator, no flags). */
EC_API void ec_io_read_options_init_size(ec_io_read_options *o, size_t size);
#define ec_io_read_options_init(o) \
    ec_io_read_options_init_size((o), sizeof *(o))

/* A volume read from a file: packed voxels, x fastest, ready for an
 * ec_volume_desc. Free with ec_io_volume_free. */
typedef struct ec_io_volume {
    int32_t dims[3];
    int32_t type;        /* EC_U8, EC_U16, EC_I16, EC_F32 */
    float spacing[3];
    float origin[3];
    void *data;          /* from the reader options' allocator */
    size_t bytes;
    ec_allocator allocator; /* the allocator data came from */
} ec_io_volume;

/* Reads .nrrd (attached) or .nhdr (detached data file), raw or gzip
 * encoding, little or big endian; "spacings" or "space directions" (axis
 * aligned; negative directions are flipped so that spacing > 0 and world
 * positions are kept) and "space origin". Types: uchar/uint8, ushort/uint16,
 * short/int16, float; int32 data is converted to int16 when it fits.
 * opt may be NULL (defaults). A limit exceeded gives EC_EOVERFLOW, a data
 * file refused by the EC_IO_READ_ANY_DATA_FILE rule EC_EINVAL. */
EC_API ec_status ec_io_read_nrrd(const char *path,
                                 const ec_io_read_options *opt,
                                 ec_io_volume *out, char *msg,
                                 size_t msg_size);

/* Reads a headerless raw file of the given dims and type (little endian).
 * opt may be NULL (defaults). */
EC_API ec_status ec_io_read_raw(const char *path,
                                const ec_io_read_options *opt,
                                const int32_t dims[3], int32_t type,
                                const float spacing[3], ec_io_volume *out,
                                char *msg, size_t msg_size);

/* Reads one DICOM series from the directory dir (WITH_DICOM builds, on
 * GDCM; otherwise EC_EUNSUPPORTED). Files that are not DICOM images are
 * ignored. The series is series_uid (its SeriesInstanceUID), or, when that
 * is NULL or "", the only one in dir (several: EC_EINVAL naming them).
 * Slices are sorted by ImagePositionPatient along the slice normal (file
 * names and instance numbers are not used); the z spacing comes from the
 * positions (not SliceThickness); PixelSpacing is (row, column), i.e.
 * spacing[1], spacing[0]; stored values are rescaled (RescaleSlope,
 * RescaleIntercept, per slice) to int16 when every result is an exact
 * int16, float32 otherwise; origin and axes are LPS as DICOM gives them,
 * with rows or columns that run along -x or -y flipped like negative NRRD
 * directions. Refused: a single slice (EC_EFORMAT), uneven spacing or a
 * missing slice (EC_EFORMAT), two slices at one position, mixed
 * orientations or sizes (EC_EFORMAT), non-axial, oblique or tilted
 * series (EC_EUNSUPPORTED), colour, multi-frame or compressed images
 * GDCM cannot decode (EC_EUNSUPPORTED). opt's limits apply before the
 * volume is allocated. GDCM's own warnings follow its gdcm::Trace
 * settings, which belong to the application. */
EC_API ec_status ec_io_read_dicom(const char *dir,
                                  const ec_io_read_options *opt,
                                  const char *series_uid, ec_io_volume *out,
                                  char *msg, size_t msg_size);

/* Frees v->data with v->allocator and zeroes *v; NULL is accepted. */
EC_API void ec_io_volume_free(ec_io_volume *v);

/* Fills *desc (initialized as by ec_volume_desc_init) to describe v:
 * dims, type, spacing, origin and data, with flags = EC_VOLUME_BORROW when
 * borrow is non-zero (v must then outlive the volume). Allocates nothing. */
EC_API void ec_io_volume_desc(const ec_io_volume *v, int32_t borrow,
                              ec_volume_desc *desc);

/* Reads transfer-function nodes "value r g b a" (one a line, '#' comments,
 * ascending values) into *nodes (5 floats a node, from opt's allocator;
 * opt may be NULL). More than opt->max_records nodes: EC_EOVERFLOW. */
EC_API ec_status ec_io_read_tf(const char *path,
                               const ec_io_read_options *opt, float **nodes,
                               int32_t *n, char *msg, size_t msg_size);

/* Reads a camera path: one camera a line "x y z dx dy dz ux uy uz" (mm),
 * '#' comments, into *cams (9 floats a camera, from opt's allocator; opt
 * may be NULL). More than opt->max_records cameras: EC_EOVERFLOW. */
EC_API ec_status ec_io_read_path(const char *path,
                                 const ec_io_read_options *opt, float **cams,
                                 int32_t *n, char *msg, size_t msg_size);

/* The frames cameras of a fly-through along the n cameras of a path
 * (cams: 9 floats a camera as ec_io_read_path returns them) into *out
 * (9 floats a frame, from opt's allocator; free with ec_io_free). With
 * frames <= n, frame f is camera round(f (n-1) / (frames-1)): the first
 * and the last included, evenly picked. With more frames than cameras the
 * eyes follow a centripetal Catmull-Rom spline through the cameras' eyes
 * (the ends mirrored), at constant speed along its arc, and forward/up
 * are slerped between the cameras of each span; the first and last frames
 * are the first and last cameras. EC_EINVAL for a camera whose up is
 * parallel to its forward (when interpolating). */
EC_API ec_status ec_io_path_frames(const float *cams, int32_t n,
                                   int32_t frames,
                                   const ec_io_read_options *opt,
                                   float **out, char *msg, size_t msg_size);

/* Frees memory returned by ec_io_read_tf / ec_io_read_path /
 * ec_io_path_frames / ec_io_encode_png / ec_io_encode_png_gray, given the
 * options (or NULL) that made it. */
EC_API void ec_io_free(const ec_io_read_options *opt, void *p);

/* The PNG file of ec_io_write_png (the same bytes), in memory: the 8-bit
 * RGBA PNG of a premultiplied float RGBA image whose row y starts at
 * (const char *)rgba + y * row_bytes (0: packed, 16 * width bytes; else a
 * multiple of 4, at least 16 * width). On success *out holds *out_size
 * bytes from opt's allocator (NULL opt: libc); free it with
 * ec_io_free(opt, *out). On failure *out is NULL and *out_size 0: EC_EINVAL
 * for a NULL image, out or out_size, a size below 1x1 or a bad row_bytes,
 * EC_EOVERFLOW for sizes whose bytes overflow, EC_ENOMEM, and
 * EC_EUNSUPPORTED when libpng was not built in. Only the allocator and
 * ctx fields of opt are used. Writes nothing to any file. */
EC_API ec_status ec_io_encode_png(const float *rgba, int32_t width,
                                  int32_t height, size_t row_bytes,
                                  const ec_io_read_options *opt, void **out,
                                  size_t *out_size, char *msg,
                                  size_t msg_size);

/* The PNG file of ec_io_write_png_gray (the same bytes), in memory: one
 * float plane (row y at (const char *)plane + y * row_bytes; 0: packed,
 * 4 * width bytes) mapped linearly from [lo, hi] to [255, 0], non-finite
 * values black; lo > hi maps larger values brighter. Memory, errors and
 * opt as ec_io_encode_png; EC_ENONFINITE for a non-finite lo or hi. */
EC_API ec_status ec_io_encode_png_gray(const float *plane, int32_t width,
                                       int32_t height, size_t row_bytes,
                                       float lo, float hi,
                                       const ec_io_read_options *opt,
                                       void **out, size_t *out_size,
                                       char *msg, size_t msg_size);

#ifdef __cplusplus
}
#endif

#endif /* EC_IO_H */
