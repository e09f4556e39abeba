/* SPDX-License-Identifier: MIT */
/*
 * Context, allocator, status strings and version.
 *
 * The ctx owns nothing but its settings and the message of the last failed
 * setup call. All library memory goes through ec__alloc/ec__free with the
 * ctx allocator; the default allocator is ec_deps.h's ec_aligned_alloc
 * (posix_memalign for the alignment the renderer asks for). The clock of
 * the frame statistics is the ctx's hook or ec_deps.h's ec_clock_ms.
 */
#define _POSIX_C_SOURCE 200809L
#define EC_DEPS_ALLOC
#define EC_DEPS_CLOCK
#include "ctx.h"

uint32_t ec_version_number(void) { return EC_VERSION_NUMBER; }

#define EC__STR2(x) #x
#define EC__STR(x) EC__STR2(x)
/* from the header's macros: the version has one source */
const char *ec_version_string(void)
{
    return EC__STR(EC_VERSION_MAJOR) "." EC__STR(EC_VERSION_MINOR) "." EC__STR(
        EC_VERSION_PATCH);
}

const char *ec_status_str(ec_status s)
{
    switch (s) {
    case EC_OK: return "ok";
    case EC_EINVAL: return "invalid argument";
    case EC_ENOMEM: return "out of memory";
    case EC_EOVERFLOW: return "size overflow or limit exceeded";
    case EC_EBADSTATE: return "object in a bad state";
    case EC_ECANCELLED: return "cancelled by the level callback";
    case EC_ENONFINITE: return "non-finite number";
    case EC_EUNSUPPORTED: return "not supported by this build";
    case EC_EIO: return "input/output error";
    case EC_EFORMAT: return "malformed file";
    case EC_ENOTF: return "no transfer function set";
    case EC_ETHREAD: return "could not create worker threads";
    default: return "unknown status";
    }
}

static const char *const method_names[] = {
    "brute", "block", "ideal", "progressive_paper", "progressive", "distance"
};

const char *ec_method_name(int32_t method)
{
    if (method < 0 || method >= EC_N_METHODS) return NULL;
    return method_names[method];
}

ec_status ec_method_from_name(const char *name, int32_t *method)
{
    int32_t i;
    if (!name || !method) return EC_EINVAL;
    for (i = 0; i < EC_N_METHODS; i++) {
        if (ec_strcmp(name, method_names[i]) == 0) {
            *method = i;
            return EC_OK;
        }
    }
    return EC_EINVAL;
}

/* ------------------------------------------------------------ memory */

#define EC_ALIGN 64

static void *libc_alloc(void *user, size_t size, size_t align)
{
    (void)user;
    if (align < sizeof(void *)) align = sizeof(void *);
    return ec_aligned_alloc(size ? size : 1, align);
}

static void libc_free(void *user, void *p)
{
    (void)user;
    ec_aligned_free(p);
}

void ec__libc_allocator(ec_allocator *a)
{
    a->alloc = libc_alloc;
    a->free = libc_free;
    a->user = NULL;
}

void ec__ctx_allocator(const ec_ctx *ctx, ec_allocator *a)
{
    *a = ctx->alloc;
}

double ec__now_ms(const ec_ctx *ctx)
{
    if (ctx->clock_fn) return ctx->clock_fn(ctx->clock_user);
#if EC_CLOCK
    return ec_clock_ms();
#else
    return 0.0;
#endif
}

void ec__ctx_report(ec_ctx *ctx, ec_status s, const char *msg)
{
    (void)ec__fail(ctx, ctx->msg, s, "%s", msg ? msg : "");
}

int ec__mul_ok(size_t a, size_t b, size_t *out)
{
    if (a != 0 && b > SIZE_MAX / a) return 0;
    *out = a * b;
    return 1;
}

void *ec__alloc(const ec_ctx *ctx, size_t size)
{
    return ctx->alloc.alloc(ctx->alloc.user, size ? size : 1, EC_ALIGN);
}

void *ec__calloc(const ec_ctx *ctx, size_t n, size_t size)
{
    size_t bytes;
    void *p;
    if (!ec__mul_ok(n, size, &bytes)) return NULL;
    p = ec__alloc(ctx, bytes);
    if (p) ec_memset(p, 0, bytes);
    return p;
}

void ec__free(const ec_ctx *ctx, void *p)
{
    if (p) ctx->alloc.free(ctx->alloc.user, p);
}

ec_status ec__fail(const ec_ctx *ctx, char *buf, ec_status s, const char *fmt,
                   ...)
{
    va_list ap;
    va_start(ap, fmt);
    ec_vsnprintf(buf, EC_MSG_SIZE, fmt, ap);
    va_end(ap);
    if (ctx && ctx->error_fn) ctx->error_fn(ctx->error_user, s, buf);
    return s;
}

/* --------------------------------------------------------------- ctx */

void ec__init_copy(void *dst, size_t size, const void *full, size_t full_size)
{
    unsigned char *d = (unsigned char *)dst;
    if (!dst || size < sizeof(size_t)) return;
    ec_memcpy(d, full, size < full_size ? size : full_size);
    if (size > full_size) ec_memset(d + full_size, 0, size - full_size);
    ec_memcpy(d, &size, sizeof size);
}

void ec_ctx_desc_init_size(ec_ctx_desc *desc, size_t size)
{
    ec_ctx_desc d;
    ec_memset(&d, 0, sizeof d);
    d.struct_size = sizeof d;
    ec__init_copy(desc, size, &d, sizeof d);
}

ec_status ec_ctx_create(const ec_ctx_desc *desc, ec_ctx **out)
{
    ec_ctx_desc d;
    ec_allocator a;
    ec_ctx *ctx;
    if (!out) return EC_EINVAL;
    *out = NULL;
    ec_ctx_desc_init(&d);
    if (desc) {
        size_t n = desc->struct_size;
        if (n < sizeof(size_t)) return EC_EINVAL;
        if (n > sizeof d) n = sizeof d;
        ec_memcpy(&d, desc, n);
        d.struct_size = sizeof d;
    }
    if ((d.allocator.alloc == NULL) != (d.allocator.free == NULL))
        return EC_EINVAL;
    if (d.max_dim < 0) return EC_EINVAL;
    if (d.thread_stack_size > (uint64_t)SIZE_MAX / 2) return EC_EINVAL;
    a = d.allocator;
    if (!a.alloc) ec__libc_allocator(&a);
    ctx = (ec_ctx *)a.alloc(a.user, sizeof *ctx, EC_ALIGN);
    if (!ctx) return EC_ENOMEM;
    ec_memset(ctx, 0, sizeof *ctx);
    ctx->alloc = a;
    ctx->error_fn = d.error_fn;
    ctx->error_user = d.error_user;
    ctx->max_volume_bytes = d.max_volume_bytes;
    ctx->max_render_bytes = d.max_render_bytes;
    ctx->max_dim = d.max_dim ? d.max_dim : EC_DIM_MAX_DEFAULT;
    ctx->thread_start = d.thread_start;
    ctx->thread_user = d.thread_user;
    ctx->thread_stack_size = d.thread_stack_size;
    ctx->clock_fn = d.clock_fn;
    ctx->clock_user = d.clock_user;
    *out = ctx;
    return EC_OK;
}

void ec_ctx_destroy(ec_ctx *ctx)
{
    if (!ctx) return;
    ctx->alloc.free(ctx->alloc.user, ctx);
}

const char *ec_ctx_last_error(const ec_ctx *ctx)
{
    return ctx ? ctx->msg : "";
}

/* ------------------------------------------------------------ limits */

ec_status ec_param_bounds(const char *name, double *lo, double *hi)
{
    static const struct {
        const char *name;
        double lo, hi;
    } tab[] = {
        {"nx", 2, EC_DIM_MAX_DEFAULT},
        {"ny", 2, EC_DIM_MAX_DEFAULT},
        {"nz", 2, EC_DIM_MAX_DEFAULT},
        {"spacing", EC_SPACING_MIN, EC_SPACING_MAX},
        {"origin", -(double)EC_ORIGIN_MAX_ABS, EC_ORIGIN_MAX_ABS},
        {"f32_abs", 0, EC_F32_MAX_ABS},
        {"leaf_size", EC_LEAF_MIN, EC_LEAF_MAX},
        {"tf_entries", 2, EC_TF_ENTRIES_MAX},
        {"width", 1, EC_IMAGE_DIM_MAX},
        {"height", 1, EC_IMAGE_DIM_MAX},
        {"n_threads", 0, EC_THREADS_MAX},
        {"eye", -(double)EC_EYE_MAX_ABS, EC_EYE_MAX_ABS},
        /* (0, 180) exclusive: the float below 180, and FLT_MIN (frames
         * read denormals as 0) */
        {"fov_deg", 1.1754943508222875e-38, 179.99998474121094},
        {"ns", 1, EC_NS_MAX},
        /* [0, 1): the float below 1 */
        {"ert_eps", 0, 0.99999994039535522}};
    size_t i;
    if (!name || !lo || !hi) return EC_EINVAL;
    for (i = 0; i < sizeof tab / sizeof tab[0]; i++) {
        const char *a = tab[i].name, *b = name;
        while (*a && *a == *b) a++, b++;
        if (*a == '\0' && *b == '\0') {
            *lo = tab[i].lo;
            *hi = tab[i].hi;
            return EC_OK;
        }
    }
    return EC_EINVAL;
}

/* ------------------------------------------------------------ layouts */

/* The public structs' layouts, pinned so that a change shows at compile
 * time: fields are only ever appended, and every such change moves these
 * numbers on purpose. LP64 targets (x86-64, AArch64); the 32-bit ones of
 * ARM EABI (armhf, 64-bit fields aligned to 8) and of i386 (aligned to 4).
 * Other targets are not pinned. */
#define EC__PIN(name, cond) typedef char ec__pin_##name[(cond) ? 1 : -1]
#if UINTPTR_MAX == 0xffffffffffffffffu && SIZE_MAX == 0xffffffffffffffffu
EC__PIN(ctx_desc, sizeof(ec_ctx_desc) == 112 &&
                      offsetof(ec_ctx_desc, max_dim) == 56 &&
                      offsetof(ec_ctx_desc, max_render_bytes) == 64 &&
                      offsetof(ec_ctx_desc, thread_start) == 72 &&
                      offsetof(ec_ctx_desc, thread_stack_size) == 88 &&
                      offsetof(ec_ctx_desc, clock_user) == 104);
EC__PIN(volume_desc, sizeof(ec_volume_desc) == 80 &&
                         offsetof(ec_volume_desc, data) == 48 &&
                         offsetof(ec_volume_desc, flags) == 72);
EC__PIN(render_desc, sizeof(ec_render_desc) == 32 &&
                         offsetof(ec_render_desc, n_threads) == 24);
EC__PIN(settings, sizeof(ec_settings) == 80 &&
                      offsetof(ec_settings, max_level) == 68 &&
                      offsetof(ec_settings, gradient) == 72);
EC__PIN(camera, sizeof(ec_camera) == 40);
EC__PIN(level_stats, sizeof(ec_level_stats) == 40);
EC__PIN(frame_stats, sizeof(ec_frame_stats) == 728);
EC__PIN(level_info, sizeof(ec_level_info) == 136);
#elif UINTPTR_MAX == 0xffffffffu && SIZE_MAX == 0xffffffffu && defined(__arm__)
EC__PIN(ctx_desc, sizeof(ec_ctx_desc) == 72 &&
                      offsetof(ec_ctx_desc, max_dim) == 32 &&
                      offsetof(ec_ctx_desc, max_render_bytes) == 40 &&
                      offsetof(ec_ctx_desc, thread_start) == 48 &&
                      offsetof(ec_ctx_desc, thread_stack_size) == 56 &&
                      offsetof(ec_ctx_desc, clock_user) == 68);
EC__PIN(volume_desc, sizeof(ec_volume_desc) == 60 &&
                         offsetof(ec_volume_desc, data) == 44 &&
                         offsetof(ec_volume_desc, flags) == 56);
EC__PIN(render_desc, sizeof(ec_render_desc) == 24 &&
                         offsetof(ec_render_desc, n_threads) == 20);
EC__PIN(settings, sizeof(ec_settings) == 72 &&
                      offsetof(ec_settings, max_level) == 64 &&
                      offsetof(ec_settings, gradient) == 68);
EC__PIN(camera, sizeof(ec_camera) == 40);
EC__PIN(level_stats, sizeof(ec_level_stats) == 40);
EC__PIN(frame_stats, sizeof(ec_frame_stats) == 720);
EC__PIN(level_info, sizeof(ec_level_info) == 104);
#elif UINTPTR_MAX == 0xffffffffu && SIZE_MAX == 0xffffffffu && defined(__i386__)
EC__PIN(ctx_desc, sizeof(ec_ctx_desc) == 68 &&
                      offsetof(ec_ctx_desc, max_dim) == 32 &&
                      offsetof(ec_ctx_desc, max_render_bytes) == 36 &&
                      offsetof(ec_ctx_desc, thread_start) == 44 &&
                      offsetof(ec_ctx_desc, thread_stack_size) == 52 &&
                      offsetof(ec_ctx_desc, clock_user) == 64);
EC__PIN(volume_desc, sizeof(ec_volume_desc) == 60 &&
                         offsetof(ec_volume_desc, data) == 44 &&
                         offsetof(ec_volume_desc, flags) == 56);
EC__PIN(render_desc, sizeof(ec_render_desc) == 24 &&
                         offsetof(ec_render_desc, n_threads) == 20);
EC__PIN(settings, sizeof(ec_settings) == 72 &&
                      offsetof(ec_settings, max_level) == 64 &&
                      offsetof(ec_settings, gradient) == 68);
EC__PIN(camera, sizeof(ec_camera) == 40);
EC__PIN(level_stats, sizeof(ec_level_stats) == 40);
EC__PIN(frame_stats, sizeof(ec_frame_stats) == 716);
EC__PIN(level_info, sizeof(ec_level_info) == 96);
#endif
