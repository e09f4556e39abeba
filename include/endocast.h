/* SPDX-License-Identifier: MIT */
/*
 * endocast: lossless progressive perspective volume ray casting for virtual
 * endoscopy.
 *
 * One umbrella header, plain C99, usable from C++ and through FFI (ctypes,
 * cffi, bindgen): opaque handles, fixed-width fields, status codes, option
 * structs that start with their own size and are filled by exported
 * initializer functions that take the caller's size: ec_X_init(p) is a
 * macro for ec_X_init_size(p, sizeof *p), and FFI callers call the _size
 * function with their struct's size. They never write past that size, so
 * a program built against an older, smaller struct keeps working with a
 * newer library, which reads only struct_size bytes of what it is given
 * (fields are only ever appended).
 *
 * ABI (0.x): the soname is libendocast.so.0; within 0.x a minor version
 * may add functions, enum values and struct fields at the end of a
 * struct, never remove or reorder them; struct layouts are pinned by
 * compile-time checks in src/ctx.c.
 *
 * Objects and their life cycle
 *   ec_ctx      allocator, limits, the thread-start and clock hooks, last
 *               error message of setup calls.
 *   ec_volume   scalar field (u8/u16/i16/f32), copied or borrowed.
 *   ec_pyramid  min/max block hierarchy of one volume (TF independent).
 *   ec_tf       transfer function table (SPEC section 2).
 *   ec_render   one renderer for one pyramid and image size; owns every
 *               per-image buffer and its worker threads, so a frame
 *               allocates nothing.
 *   ec_class    optional: a classification of one pyramid for one TF and
 *               step that several renderers share (immutable).
 * Children must be destroyed before their parents (render before class
 * before pyramid before volume before ctx). A volume still used by a
 * pyramid, a pyramid still used by a renderer or a class, or a class
 * still used by a renderer, is not destroyed: its destroy call
 * returns EC_EBADSTATE and leaves it intact. Every *_destroy(NULL) is a
 * no-op returning EC_OK.
 *
 * Thread safety
 *   A ctx is configured from one thread: calls that take a non-const ctx
 *   must not run concurrently on the same ctx. Volumes, pyramids, TFs and
 *   classes are immutable after creation and may be read by many
 *   renderers at once.
 *   Separate renderers may run concurrently on separate threads; one renderer
 *   runs one call at a time. ec_render_run, ec_render_set_tf and
 *   ec_render_destroy made while another of these runs on the same renderer
 *   (from another thread, or from inside its own level callback) return
 *   EC_EBADSTATE at once and change nothing; the const getters
 *   (ec_render_output, ec_render_last_error) may be called from the
 *   callback. Detection is atomic with GCC and Clang.
 *
 * Errors
 *   Every fallible function returns ec_status (EC_OK = 0). Setup calls store
 *   a message in their ctx (ec_ctx_last_error); renderer calls store it in the
 *   renderer (ec_render_last_error). The library never prints, never exits and
 *   keeps no global mutable state.
 */
#ifndef ENDOCAST_H
#define ENDOCAST_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32) && !defined(EC_STATIC)
#  if defined(EC_BUILD)
#    define EC_API __declspec(dllexport)
#  else
#    define EC_API __declspec(dllimport)
#  endif
#elif defined(__GNUC__)
#  define EC_API __attribute__((visibility("default")))
#else
#  define EC_API
#endif

#define EC_VERSION_MAJOR 0
#define EC_VERSION_MINOR 1
#define EC_VERSION_PATCH 0
#define EC_VERSION_NUMBER \
    (EC_VERSION_MAJOR * 10000 + EC_VERSION_MINOR * 100 + EC_VERSION_PATCH)

/* Run-time version of the loaded library: EC_VERSION_NUMBER and "0.1.0". */
EC_API uint32_t ec_version_number(void);
EC_API const char *ec_version_string(void);

/* ---------------------------------------------------------------- status */

typedef int32_t ec_status;

/* Explicit values, append-only, never renumbered. */
enum {
    EC_OK = 0,
    EC_EINVAL = 1,        /* invalid argument (NULL, range, degenerate) */
    EC_ENOMEM = 2,        /* an allocation failed */
    EC_EOVERFLOW = 3,     /* a size computation overflowed or hit a limit */
    EC_EBADSTATE = 4,     /* the object is in use: a renderer running a
                             call, or a volume / pyramid that another
                             object still uses */
    EC_ECANCELLED = 5,    /* the level callback asked to stop */
    EC_ENONFINITE = 6,    /* NaN or infinity where a finite number is needed */
    EC_EUNSUPPORTED = 7,  /* feature not built in (e.g. no PNG/EXR writer) */
    EC_EIO = 8,           /* file could not be opened, read or written */
    EC_EFORMAT = 9,       /* malformed file contents */
    EC_ENOTF = 10,        /* render called before a transfer function was set */
    EC_ETHREAD = 11       /* worker threads could not be created (or a
                             thread_start hook failed) */
};

/* A static, never-NULL description of a status code ("unknown status" for
 * values this version does not know). */
EC_API const char *ec_status_str(ec_status s);

/* ------------------------------------------------------------ allocation */

/* User allocator: alloc returns memory aligned to `align` (a power of two,
 * at most 64) or NULL; free accepts NULL. Called from the thread that calls
 * the create/build function; never while a frame renders. */
typedef struct ec_allocator {
    void *(*alloc)(void *user, size_t size, size_t align);
    void (*free)(void *user, void *ptr);
    void *user;
} ec_allocator;

/* Optional error hook, called on the failing thread with the same message
 * that ec_ctx_last_error / ec_render_last_error return afterwards. */
typedef void (*ec_error_fn)(void *user, ec_status status, const char *msg);

/* Optional thread-start hook (RTOS and real-time ports): called on each
 * worker thread a renderer starts (ec_render_create with n_threads > 1),
 * on that thread, before it renders anything, with worker in
 * [1, n_threads) (the caller's thread is worker 0 and is not started).
 * It may set the thread's priority, CPU affinity or name with the
 * platform's calls. ec_render_create returns after every worker's hook
 * has returned; a nonzero return from any of them makes it fail with
 * EC_ETHREAD (the threads already started are joined). Calls of one
 * renderer's hooks may run concurrently on different threads. A build
 * without threads (make EC_THREADS=0) starts none and never calls it. */
typedef int32_t (*ec_thread_fn)(void *user, int32_t worker);

/* Optional clock: milliseconds of a monotonic clock, for the timings of
 * ec_frame_stats and ec_level_stats. Called on the thread that called
 * ec_render_run, a few times a frame; NULL uses the platform's
 * (clock_gettime), and a build without a clock (make EC_CLOCK=0) reports
 * 0 for every timing unless this is set. */
typedef double (*ec_clock_fn)(void *user);

/* ------------------------------------------------------------------- ctx */

typedef struct ec_ctx ec_ctx;

typedef struct ec_ctx_desc {
    size_t struct_size;        /* sizeof(ec_ctx_desc) */
    ec_allocator allocator;    /* alloc == NULL: libc */
    ec_error_fn error_fn;      /* may be NULL */
    void *error_user;
    uint64_t max_volume_bytes; /* 0: no limit beyond SIZE_MAX */
    int32_t max_dim;           /* largest nx/ny/nz accepted; 0: 32768 */
    uint64_t max_render_bytes; /* most memory one renderer may hold (its
                                  image buffers, classification, distance
                                  map and TF tables); an ec_render_create
                                  or ec_render_set_tf that would pass it
                                  fails with EC_EOVERFLOW before the
                                  allocation, and so does an
                                  ec_class_create whose classification
                                  and tables alone would; 0: no limit */
    /* appended fields: a smaller struct_size leaves them NULL / 0 */
    ec_thread_fn thread_start; /* may be NULL */
    void *thread_user;
    uint64_t thread_stack_size; /* stack bytes of each worker thread
                                   (rounded up to the platform's minimum
                                   and to 64 KiB); 0: the platform's
                                   default */
    ec_clock_fn clock_fn;       /* may be NULL */
    void *clock_user;
} ec_ctx_desc;

/* Fills *desc with defaults (libc allocator, no hook, no limits). */
EC_API void ec_ctx_desc_init_size(ec_ctx_desc *desc, size_t size);
#define ec_ctx_desc_init(d) ec_ctx_desc_init_size((d), sizeof *(d))

/* Creates a ctx. desc may be NULL for defaults. Allocates the ctx only. */
EC_API ec_status ec_ctx_create(const ec_ctx_desc *desc, ec_ctx **out);
EC_API void ec_ctx_destroy(ec_ctx *ctx);

/* Message of the last failed setup call on this ctx ("" if none). The
 * pointer stays valid until the next call on the ctx. */
EC_API const char *ec_ctx_last_error(const ec_ctx *ctx);

/* ---------------------------------------------------------------- limits */

/* Limits the API enforces (docs/LIMITS.md says why), for callers and
 * bindings that check input before they call. */
#define EC_DIM_MAX_DEFAULT 32768    /* ec_ctx_desc.max_dim when 0 */
#define EC_ORIGIN_MAX_ABS 1e7f      /* |volume origin| per axis, mm */
#define EC_EYE_MAX_ABS 1e8f         /* |camera eye| per axis, mm */
#define EC_IMAGE_DIM_MAX 65536      /* image width and height */
#define EC_THREADS_MAX 256          /* ec_render_desc.n_threads */
#define EC_TF_ENTRIES_MAX (1 << 24) /* TF table entries */

/* The accepted closed range [*lo, *hi] of a numeric parameter by name, the
 * same numbers as the macros (for bindings that cannot read macros):
 * "nx" (also "ny", "nz": 2 .. EC_DIM_MAX_DEFAULT, a ctx may allow more),
 * "spacing", "origin", "f32_abs", "leaf_size", "tf_entries", "width",
 * "height", "n_threads", "eye", "fov_deg" (exclusive ends: the nearest
 * floats inside are given), "ns", "ert_eps" (hi exclusive: the float
 * below 1). EC_EINVAL for an unknown name. */
EC_API ec_status ec_param_bounds(const char *name, double *lo, double *hi);

/* ---------------------------------------------------------------- volume */

typedef struct ec_volume ec_volume;

enum {
    EC_U8 = 1,
    EC_U16 = 2,
    EC_I16 = 3,
    EC_F32 = 4
};

enum {
    EC_VOLUME_BORROW = 1u << 0  /* keep the caller's buffer, do not copy */
};

/* Largest |value| accepted in an f32 volume: keeps every difference,
 * gradient and dot product of the rendering model finite. */
#define EC_F32_MAX_ABS 1e15f
/* Accepted spacing range (mm). */
#define EC_SPACING_MIN 1e-4f
#define EC_SPACING_MAX 1e4f

typedef struct ec_volume_desc {
    size_t struct_size;    /* sizeof(ec_volume_desc) */
    int32_t nx, ny, nz;    /* >= 2 each */
    int32_t type;          /* EC_U8, EC_U16, EC_I16, EC_F32 */
    float spacing[3];      /* mm, in [EC_SPACING_MIN, EC_SPACING_MAX] */
    float origin[3];       /* mm */
    const void *data;      /* voxel (i,j,k) at data + i*elem + j*row_stride
                              + k*slice_stride, x fastest */
    size_t row_stride;     /* bytes between rows; 0: packed (nx*elem) */
    size_t slice_stride;   /* bytes between slices; 0: ny*row_stride */
    uint32_t flags;        /* EC_VOLUME_BORROW */
} ec_volume_desc;

EC_API void ec_volume_desc_init_size(ec_volume_desc *desc, size_t size);
#define ec_volume_desc_init(d) ec_volume_desc_init_size((d), sizeof *(d))

/* Creates a volume. Without EC_VOLUME_BORROW the voxels are copied (packed)
 * and desc->data may be freed afterwards; with it the buffer must outlive
 * the volume and stay unchanged, and data and strides must be multiples of
 * the element size. f32 volumes are scanned: NaN, infinity and
 * |v| > EC_F32_MAX_ABS give EC_ENONFINITE / EC_EINVAL. Allocates the copy. */
EC_API ec_status ec_volume_create(ec_ctx *ctx, const ec_volume_desc *desc,
                                  ec_volume **out);
/* EC_EBADSTATE (nothing destroyed) while a pyramid is built on it. */
EC_API ec_status ec_volume_destroy(ec_volume *vol);

/* ------------------------------------------------------------ pyramid */

typedef struct ec_pyramid ec_pyramid;

#define EC_LEAF_MIN 2
#define EC_LEAF_MAX 32
#define EC_LEAF_DEFAULT 4

/* Builds the min/max block hierarchy: leaf blocks of leaf_size^3 cells (the
 * cube between 8 voxels is a cell), each storing the min and max of every
 * voxel a trilinear sample inside it may read, and coarser levels of 2x2x2
 * blocks up to a single root block. Independent of the TF: build once per
 * volume. The volume must outlive the pyramid. leaf_size 0 means 4. */
EC_API ec_status ec_pyramid_build(ec_ctx *ctx, const ec_volume *vol,
                                  int32_t leaf_size, ec_pyramid **out);
/* EC_EBADSTATE (nothing destroyed) while a renderer is created on it. */
EC_API ec_status ec_pyramid_destroy(ec_pyramid *pyr);

/* -------------------------------------------------- transfer function */

typedef struct ec_tf ec_tf;

/* Table of m >= 2 RGBA entries (rgba[4*i+c], premultiplied is not assumed:
 * colour and opacity as in SPEC section 2) over [lo, hi], lo < hi. Opacity
 * is per reference length l_ref (mm); l_ref <= 0 means the volume's smallest
 * spacing. Colour must be finite and >= 0, opacity in [0, 1]. lo and hi
 * are each 0 or a normal float, |x| >= FLT_MIN (EC_EINVAL otherwise). The table is copied. */
EC_API ec_status ec_tf_create(ec_ctx *ctx, const float *rgba, int32_t m,
                              float lo, float hi, float l_ref, ec_tf **out);

/* Table of m entries (m <= 0: 4096) from n >= 2 nodes, nodes[5*i + 0..4] =
 * value r g b a with strictly ascending values: each entry is the
 * piecewise-linear node function at its scalar, lo/hi the first/last node
 * value. */
EC_API ec_status ec_tf_create_from_nodes(ec_ctx *ctx, const float *nodes,
                                         int32_t n, int32_t m, float l_ref,
                                         ec_tf **out);
EC_API void ec_tf_destroy(ec_tf *tf);

/* --------------------------------------------------------------- render */

typedef struct ec_render ec_render;

/* Rendering methods. All produce the same image (bit for bit) except
 * EC_PROGRESSIVE_PAPER, which follows the published rule and may differ. */
enum {
    EC_BRUTE = 0,              /* every sample inside the domain */
    EC_BLOCK = 1,              /* hierarchical transparent-block skipping */
    EC_IDEAL = 2,              /* start at the known first non-empty sample
                                  (found by an untimed brute pre-pass) */
    EC_PROGRESSIVE_PAPER = 3,  /* Ra, Kim & Kwon 2005, eq. (1)-(5) */
    EC_PROGRESSIVE = 4,        /* progressive, provably lossless (default) */
    EC_DISTANCE = 5            /* empty-space skipping with a distance map of
                                  the current TF (Wan et al. 1999): one byte
                                  a cell, allocated when the method is in
                                  the renderer's mask, built at the first
                                  distance frame after a TF change */
};
#define EC_N_METHODS 6

/* Output buffers, a bit each (ec_render_desc.outputs). */
enum {
    EC_OUT_RGBA = 1u << 0,   /* 4 floats a pixel, premultiplied */
    EC_OUT_DEPTH = 1u << 1,  /* Z: t of the first non-empty sample, +inf.
                                Without RGBA and ALPHA (a depth-only
                                render, e.g. for collision checks) every
                                ray stops at its first non-empty sample
                                and nothing is shaded */
    EC_OUT_SKIP = 1u << 2,   /* S: t of the first evaluated sample, +inf */
    EC_OUT_ALPHA = 1u << 3   /* A alone, 1 float a pixel, bitwise the A of
                                RGBA: with EC_OUT_RGBA absent no colour
                                or shading work is done */
};

/* Instruction sets of the sampling loop (ec_settings.isa). Every one gives
 * the scalar path's image bit for bit. */
enum {
    EC_ISA_AUTO = 0,    /* the best one this CPU supports */
    EC_ISA_SCALAR = 1,  /* portable C, the reference */
    EC_ISA_SSE41 = 2,   /* x86 SSE4.1 */
    EC_ISA_AVX2 = 3,    /* x86 AVX2 */
    EC_ISA_NEON = 4     /* AArch64 NEON (every AArch64 CPU has it) */
};

/* 1 if this build and CPU can run isa (EC_ISA_AUTO and EC_ISA_SCALAR always
 * can), else 0. */
EC_API int32_t ec_isa_supported(int32_t isa);
/* The ISA EC_ISA_AUTO resolves to here. */
EC_API int32_t ec_isa_best(void);
/* "auto", "scalar", "sse41", "avx2", "neon" or NULL; and the reverse
 * (EC_EINVAL if unknown). */
EC_API const char *ec_isa_name(int32_t isa);
EC_API ec_status ec_isa_from_name(const char *name, int32_t *isa);

/* Interpolation (ec_settings.interp). */
enum {
    EC_INTERP_TRILINEAR = 0,  /* SPEC section 1 */
    EC_INTERP_NEAREST = 1     /* the voxel nearest to the sample point, per
                                 axis floor(u) + 1 if the fraction is
                                 >= 1/2 (ties go up); shading uses central
                                 differences on the voxel grid at that
                                 voxel. docs/SPEC-NOTES.md */
};

/* Precision of compositing (ec_settings.precision). */
enum {
    EC_PRECISION_FLOAT = 0,   /* SPEC section 5 in float */
    EC_PRECISION_DOUBLE = 1   /* C and A accumulated in double, and the
                                 value, TF lookup and shading of every
                                 non-empty sample in double: a reference
                                 for measuring float error. Which samples
                                 are non-empty, and Z, are float's.
                                 Output converted to float; slower.
                                 Nearest and double run the scalar
                                 kernels (ec_frame_stats.isa: scalar) */
};

/* Gradient of shading (ec_settings.gradient; SPEC section 4). Each mode
 * is exact in its own right: every lossless method equals brute force
 * bit for bit within a mode, on every ISA and thread count. None holds
 * memory: each computes its gradient from the voxels at the sample.
 * Nearest interpolation keeps its voxel-grid differences in every mode;
 * double precision computes the chosen mode in double. */
enum {
    EC_GRADIENT_FIELD = 0,  /* central differences of the trilinear field,
                               one voxel each way: six more trilinear
                               interpolations (48 voxel reads) a shaded
                               sample; the reference */
    EC_GRADIENT_VOXEL = 1,  /* central differences at the 8 voxels of the
                               sample's cell, interpolated like values (32
                               voxel reads): the field gradient up to float
                               rounding, borders included; the default */
    EC_GRADIENT_CELL = 2    /* the analytic gradient of the trilinear
                               interpolant in the sample's cell (its 8
                               voxels): cheapest, but constant along its
                               own axis within a cell, so close-ups show
                               the cells */
};
#define EC_N_GRADIENTS 3
/* "field", "voxel", "cell" or NULL; and the reverse (EC_EINVAL if
 * unknown). */
EC_API const char *ec_gradient_name(int32_t gradient);
EC_API ec_status ec_gradient_from_name(const char *name, int32_t *gradient);

#define EC_METHOD_BIT(m) (1u << (m))
/* Every method, and the default mask (ec_render_desc.methods = 0): every
 * method but EC_DISTANCE, whose map holds a byte a cell. */
#define EC_METHODS_ALL ((1u << EC_N_METHODS) - 1u)
#define EC_METHODS_DEFAULT (EC_METHODS_ALL & ~EC_METHOD_BIT(EC_DISTANCE))
#define EC_MAX_LEVELS 16
#define EC_NS_MAX 1024

typedef struct ec_render_desc {
    size_t struct_size;  /* sizeof(ec_render_desc) */
    int32_t width;       /* >= 1 */
    int32_t height;      /* >= 1 */
    uint32_t outputs;    /* EC_OUT_* mask; 0 means EC_OUT_RGBA */
    uint32_t methods;    /* EC_METHOD_BIT mask of methods this renderer
                            will run, bits below EC_N_METHODS only; 0 means
                            EC_METHODS_DEFAULT (all but EC_DISTANCE).
                            Buffers a method needs are allocated only when
                            it is in the mask (EC_DISTANCE: one byte a
                            cell, so it is opt-in). */
    int32_t n_threads;   /* 0 or 1: the calling thread only */
} ec_render_desc;

EC_API void ec_render_desc_init_size(ec_render_desc *desc, size_t size);
#define ec_render_desc_init(d) ec_render_desc_init_size((d), sizeof *(d))

/* Camera (SPEC section 3), world mm. forward and up must be finite,
 * non-zero and not parallel; fov_deg in (0, 180). */
typedef struct ec_camera {
    float eye[3];
    float forward[3];
    float up[3];
    float fov_deg;
} ec_camera;

/* Per-frame settings. */
typedef struct ec_settings {
    size_t struct_size;  /* sizeof(ec_settings) */
    int32_t method;      /* EC_BRUTE .. EC_DISTANCE (below EC_N_METHODS);
                            default progressive */
    int32_t ns;          /* initial interval, power of two 1..EC_NS_MAX;
                            default 4; ignored by non-progressive methods */
    float step;          /* dt (mm); 0: half the smallest spacing. A ray
                            may take at most about 2^24 samples: a frame
                            whose ray length / step exceeds that gives
                            EC_EINVAL, the ray length being the distance
                            to the farthest domain point, or t_max when
                            that is nearer */
    float ert_eps;       /* early ray termination at A >= 1 - eps, [0, 1);
                            default 1/256 */
    float t_max;         /* sampling stops past t_max (mm); 0: no limit.
                            Also bounds the ray length in the step limit,
                            so a tiny step is accepted with a small t_max */
    int32_t shade;       /* 1: headlight shading (SPEC section 4); 0: off */
    float ka, kd, ks, shininess, k1, k2;  /* defaults 0.2 0.8 0.2 20 0 0 */
    int32_t isa;         /* EC_ISA_*; default EC_ISA_AUTO. An ISA the CPU
                            lacks gives EC_EUNSUPPORTED */
    int32_t interp;      /* EC_INTERP_*; default trilinear */
    int32_t precision;   /* EC_PRECISION_*; default float */
    int32_t max_level;   /* progressive methods: stop after level L (a
                            preview at its interval: the buffers are those
                            the level callback sees for L, stats n_levels =
                            L+1); -1: all (default); ignored by the other
                            methods */
    int32_t gradient;    /* EC_GRADIENT_*; default EC_GRADIENT_VOXEL.
                            Callers built against an older ec_settings
                            (a smaller struct_size) get the default */
} ec_settings;

EC_API void ec_settings_init_size(ec_settings *s, size_t size);
#define ec_settings_init(s) ec_settings_init_size((s), sizeof *(s))

/* Statistics of one level. rays counts the pixels cast; samples counts
 * the sample positions evaluated (trilinear value and TF lookup) up to
 * where each ray stopped (samples are evaluated 8 or 16 at a time, the
 * same way on every ISA, so the count does not depend on the ISA or the
 * thread count); skipped counts the lattice samples between each ray's domain
 * entry and where it stopped that were never evaluated. ms is the wall
 * time of casting the level's rays, not counting the level callback. */
typedef struct ec_level_stats {
    int32_t level;
    int32_t interval;
    uint64_t rays;
    uint64_t samples;
    uint64_t skipped;
    double ms;
} ec_level_stats;

typedef struct ec_frame_stats {
    size_t struct_size;   /* sizeof(ec_frame_stats), set by the caller */
    int32_t n_levels;
    uint64_t rays, samples, skipped;
    double ms;            /* sum of the levels' ms: without the level
                             callbacks, ideal's pre-pass, and the one-time
                             classification and distance map after a TF
                             change */
    double prepass_ms;    /* EC_IDEAL's untimed brute pre-pass, else 0 */
    ec_level_stats levels[EC_MAX_LEVELS];
    int32_t isa;          /* EC_ISA_* the frame ran with (never AUTO) */
    double classify_ms;   /* > 0 exactly when this frame redid the block/
                             cell classification (first frame after
                             ec_render_set_tf, or a step that changes which
                             table entries are zero): its wall time, at
                             least 1e-6 */
    double distance_ms;   /* > 0 exactly when this frame rebuilt the
                             distance map (the first EC_DISTANCE frame after
                             a reclassification): its wall time, at least
                             1e-6 */
    uint64_t distance_bytes; /* memory held by the distance map (map and
                             its build scratch), 0 when the renderer has
                             none; reported by every frame */
} ec_frame_stats;

/* What the level callback sees. Buffers are the renderer's own, valid only
 * during the call, NULL for outputs not requested. Pixels not cast yet show
 * the cast pixel at (x - x % interval, y - y % interval). */
typedef struct ec_level_info {
    size_t struct_size;
    int32_t level;        /* 0 .. n_levels-1 */
    int32_t n_levels;
    int32_t interval;     /* lattice interval of this level (last: 1) */
    int32_t width, height;
    const float *rgba;    /* width*height*4 */
    const float *depth;   /* width*height */
    const float *skip;    /* width*height */
    ec_level_stats stats;
    const float *alpha;   /* width*height (EC_OUT_ALPHA) */
    size_t rgba_stride;   /* bytes between rows of rgba (16 width unless
                             set by ec_render_set_output), and of the */
    size_t depth_stride;  /* other planes (4 width unless set) */
    size_t skip_stride;
    size_t alpha_stride;
} ec_level_info;

/* Called after each level on the thread that called ec_render_run,
 * serialized. Return 0 to go on, non-zero to stop (EC_ECANCELLED). */
typedef int32_t (*ec_level_fn)(void *user, const ec_level_info *info);

/* Creates a renderer for a pyramid (which must outlive it) and an image
 * size. Allocates every per-image buffer and the distance map (EC_DISTANCE
 * in the mask: one byte a cell) here, and starts desc->n_threads - 1
 * worker threads that live until destroy; the TF tables and the
 * classification come with ec_render_set_tf (or are shared:
 * ec_render_set_class). Per pixel it holds 16 bytes for RGBA and 4 for
 * each other output, plus the methods' buffers, which share one block
 * sized for the largest method in the mask (a frame runs one method):
 * EC_PROGRESSIVE 20 bytes (its start buffer, docs/ALGORITHM.md section
 * 4a, and 5 bytes per 8x8 pixel tile besides), EC_PROGRESSIVE_PAPER 8,
 * EC_IDEAL 4, the others none. Every renderer also holds, per thread, 28
 * bytes per image column for the rays of the row it casts.
 * docs/FOOTPRINT.md gives the figures of two scenes. */
EC_API ec_status ec_render_create(ec_ctx *ctx, const ec_pyramid *pyr,
                                  const ec_render_desc *desc,
                                  ec_render **out);
/* EC_EBADSTATE (nothing destroyed) when called while a call runs on r,
 * e.g. from its own level callback. */
EC_API ec_status ec_render_destroy(ec_render *r);

/* Sets the transfer function (copied: tf may be destroyed afterwards).
 * Allocates the renderer's own TF tables (the table, its copy corrected
 * for the step, its opacity pairs and two index tables: 48 bytes an
 * entry) and, at the first call (or the first after ec_render_set_class),
 * its classification arrays: a byte per block of every pyramid level,
 * about 8/7 byte per leaf block for the corridor flags, and with
 * EC_PROGRESSIVE or EC_DISTANCE in the mask a bit per cell and a bit per
 * leaf block (about 1/6 byte a voxel in all), plus per thread
 * (leaf_size + 1)^3 ints of scratch. It drops a shared classification
 * the renderer used. The block and cell classification is redone
 * lazily at the next frame, in time linear in the number of blocks plus
 * the voxels of blocks that straddle the TF's zero set, and the distance
 * map (if allocated) at the next EC_DISTANCE frame, in time linear in the
 * number of cells. A later change of step redoes the classification only
 * if it changes which corrected entries are zero; nothing else does
 * (ec_frame_stats.classify_ms > 0 on the frames that classified). */
EC_API ec_status ec_render_set_tf(ec_render *r, const ec_tf *tf);

/* ------------------------------------------------- shared classification */

typedef struct ec_class ec_class;

/* A classification for renderers to share: the TF's table corrected for
 * one step and the block flags and cell bits of pyr under it, the memory
 * each renderer would otherwise hold itself after ec_render_set_tf (about
 * 1/6 byte a voxel with cell bits, docs/FOOTPRINT.md). step is
 * ec_settings.step's (mm; 0: half the volume's smallest spacing); methods
 * the ec_render_desc.methods mask of the renderers that will use it (0:
 * EC_METHODS_DEFAULT), cell bits being made when it holds EC_PROGRESSIVE
 * or EC_DISTANCE, and with EC_DISTANCE the distance map too (a byte a
 * cell), which renderers using c then do not hold. The TF is copied (tf may be destroyed afterwards); pyr
 * must outlive it. Allocates it and classifies on the calling thread,
 * within the ctx's max_render_bytes (EC_EOVERFLOW). Immutable afterwards:
 * any number of renderers on any threads may use it at once. */
EC_API ec_status ec_class_create(ec_ctx *ctx, const ec_pyramid *pyr,
                                 const ec_tf *tf, float step,
                                 uint32_t methods, ec_class **out);
/* EC_EBADSTATE (nothing destroyed) while a renderer uses it. */
EC_API ec_status ec_class_destroy(ec_class *c);

/* Makes r use c (which must outlive that use) as its TF and
 * classification from the next frame on, in place of its own: the TF
 * tables and classification that ec_render_set_tf allocated are freed,
 * and so is r's distance map (c holds one when r's methods need it), so
 * renderers of one pyramid, TF and step hold them once
 * (ec_render_set_tf allocates r's map again). A frame whose
 * step is not c's fails with EC_EINVAL; a later ec_render_set_tf goes
 * back to tables of r's own and lets c go. Frames on c never classify
 * (ec_frame_stats.classify_ms 0). EC_EINVAL for a c of another pyramid,
 * or without the cell bits or the distance map r's methods need (c made
 * for fewer methods); EC_EBADSTATE while a call runs on r. Allocates
 * nothing. */
EC_API ec_status ec_render_set_class(ec_render *r, const ec_class *c);

/* Renders one frame. settings may be NULL (defaults), fn may be NULL,
 * stats may be NULL. Allocates nothing. Returns EC_ECANCELLED if fn asked
 * to stop; the buffers then hold the levels done so far. EC_EBADSTATE if
 * another call runs on r (a second thread, or fn itself): that call's
 * last error message is left alone, only the ctx's error hook hears. */
EC_API ec_status ec_render_run(ec_render *r, const ec_camera *cam,
                               const ec_settings *settings, ec_level_fn fn,
                               void *user, ec_frame_stats *stats);

/* The unit direction of the ray through the centre of pixel (x, y) of a
 * width x height image (SPEC 3), bitwise the one ec_render_run casts; the
 * ray starts at cam->eye, and the pixel's depth Z puts its first non-empty
 * sample at eye + Z * dir. EC_EINVAL for a pixel outside the image, and
 * the camera's own errors as ec_render_run reports them. */
EC_API ec_status ec_camera_ray(const ec_camera *cam, int32_t width,
                               int32_t height, int32_t x, int32_t y,
                               float dir[3]);

/* Checks a camera and settings exactly as ec_render_run does before it
 * renders, and renders nothing: the status (and message) that
 * ec_render_run would return for them, except EC_ENOTF. For a whole
 * fly-through checked before its first frame. Allocates nothing. */
EC_API ec_status ec_render_check(ec_render *r, const ec_camera *cam,
                                 const ec_settings *settings);

/* Renders output `which` (one EC_OUT_* bit requested at create time) into
 * the caller's buffer from the next frame on: row y of the image starts at
 * (char *)buf + y * row_bytes (0: packed, 16 or 4 bytes a pixel), with
 * RGBA as 4 floats a pixel. buf must be float-aligned, row_bytes a
 * multiple of 4 and at least the packed row; NULL goes back to the
 * renderer's own buffer. The buffer must hold height rows and outlive its
 * use; ec_render_output then returns buf. Pixels outside the image (the
 * row padding) are never touched. Allocates nothing; EC_EBADSTATE while a
 * call runs on r. */
EC_API ec_status ec_render_set_output(ec_render *r, uint32_t which,
                                      float *buf, size_t row_bytes);

/* The renderer's output buffer for one EC_OUT_* bit (row-major, y = 0 the
 * top row), or NULL if not requested. Valid until the next run or destroy. */
EC_API const float *ec_render_output(const ec_render *r, uint32_t which);

/* Message of the last failed call on this renderer ("" if none). */
EC_API const char *ec_render_last_error(const ec_render *r);

/* Name of a method ("brute", "block", "ideal", "progressive_paper",
 * "progressive", "distance") or NULL; and the reverse (EC_EINVAL if
 * unknown). */
EC_API const char *ec_method_name(int32_t method);
EC_API ec_status ec_method_from_name(const char *name, int32_t *method);

#ifdef __cplusplus
}
#endif

#endif /* ENDOCAST_H */
