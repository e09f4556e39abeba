/* SPDX-License-Identifier: MIT */
/*
 * libFuzzer target for the NRRD and raw readers (`make fuzz`). Each input
 * is written to a file in a private temporary directory and read back with
 * ec_io_read_nrrd. An input that holds the separator line SEP_LINE is
 * split there: the part after it becomes the file "d.raw" next to the
 * header, so that "data file: d.raw" reaches the detached-data path. The
 * reader options (small limits, an allocator that may fail, no message
 * buffer) are chosen from a hash of the input. Every read must return a
 * status (never crash, hang or leak), a failure must leave a message, and
 * a success must give:
 *   - dims >= 1 within max_dim, max_voxels and max_bytes, a known type,
 *     bytes == dims product * element size, non-NULL data from the
 *     options' allocator;
 *   - finite positive spacing and a finite origin;
 *   - a data file name that is neither absolute nor through ".." (the
 *     default rule);
 * and the volume then goes through ec_io_volume_desc and ec_volume_create.
 * The same file is also read with ec_io_read_raw at sizes from the hash.
 */
#include "fuzz_text.h" /* first: it sets _POSIX_C_SOURCE */

#include <math.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define SEP_LINE "\n==> d.raw <==\n"
#define DATA_NAME "d.raw"
/* Volumes up to this size also go through ec_volume_create. */
#define CREATE_MAX_BYTES ((size_t)1 << 20)

static char g_dir[64];

static void remove_dir(void)
{
    if (g_dir[0]) rmdir(g_dir);
}

/* The private directory of this process, made once. */
static const char *temp_dir(void)
{
    if (!g_dir[0]) {
        const char *t = getenv("TMPDIR");
        snprintf(g_dir, sizeof g_dir, "%s/ec_fuzz_nrrd.XXXXXX",
                 t && t[0] && strlen(t) < 32 ? t : "/tmp");
        if (!mkdtemp(g_dir)) {
            perror("fuzz_nrrd: mkdtemp");
            abort();
        }
        atexit(remove_dir);
    }
    return g_dir;
}

static int write_file(const char *path, int fd, const uint8_t *p, size_t n)
{
    FILE *f = fd >= 0 ? fdopen(fd, "wb") : fopen(path, "wb");
    int ok;
    if (!f) {
        if (fd >= 0) close(fd);
        return 0;
    }
    ok = n == 0 || fwrite(p, 1, n, f) == n;
    return fclose(f) == 0 && ok;
}

/* ------------------------------------------------- the header's data file */

static int is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f' ||
           c == '\n';
}

static int key_is(const char *k, size_t n, const char *want)
{
    size_t i;
    if (strlen(want) != n) return 0;
    for (i = 0; i < n; i++) {
        char c = k[i];
        if (c >= 'A' && c <= 'Z') c = (char)(c - 'A' + 'a');
        if (c != want[i]) return 0;
    }
    return 1;
}

/* 1 if a header line "data file: NAME" names a file outside the header's
 * directory (absolute, or a ".." component). Header lines run up to the
 * first empty line. */
static int names_outside_file(const uint8_t *p, size_t n)
{
    size_t at = 0;
    while (at < n) {
        size_t end = at, e;
        const char *line = (const char *)p + at;
        const char *colon;
        while (end < n && p[end] != '\n') end++;
        e = end - at;
        if (e > 0 && line[e - 1] == '\r') e--;
        if (e == 0 && at > 0) break; /* blank line: data follow */
        colon = memchr(line, ':', e);
        if (colon && (size_t)(colon - line) + 1 < e && colon[1] != '=') {
            const char *k = line, *v = colon + 1, *ve = line + e;
            size_t kn = (size_t)(colon - line);
            while (kn > 0 && is_space(*k)) { k++; kn--; }
            while (kn > 0 && is_space(k[kn - 1])) kn--;
            while (v < ve && is_space(*v)) v++;
            while (ve > v && is_space(ve[-1])) ve--;
            if ((key_is(k, kn, "data file") || key_is(k, kn, "datafile")) &&
                ve > v) {
                const char *c = v;
                if (*v == '/') return 1;
                while (c < ve) {
                    const char *q = c;
                    while (q < ve && *q != '/') q++;
                    if (q - c == 2 && c[0] == '.' && c[1] == '.') return 1;
                    c = q < ve ? q + 1 : q;
                }
            }
        }
        at = end + 1;
    }
    return 0;
}

/* ------------------------------------------------------------------ main */

static size_t elem_of(int32_t type)
{
    return type == EC_U8 ? 1 : type == EC_F32 ? 4 : 2;
}

static void check_volume(const ec_io_volume *v, const ec_io_read_options *o,
                         const fz_alloc *ca, int custom)
{
    size_t want = 1;
    int a;
    CHECK(v->type == EC_U8 || v->type == EC_U16 || v->type == EC_I16 ||
          v->type == EC_F32);
    for (a = 0; a < 3; a++) {
        CHECK(v->dims[a] >= 1);
        if (o->max_dim > 0) CHECK(v->dims[a] <= o->max_dim);
        want *= (size_t)v->dims[a];
        CHECK(isfinite(v->spacing[a]) && v->spacing[a] > 0.0f);
        CHECK(isfinite(v->origin[a]));
    }
    if (o->max_voxels > 0) CHECK((uint64_t)want <= o->max_voxels);
    want *= elem_of(v->type);
    CHECK(v->bytes == want);
    if (o->max_bytes > 0) CHECK((uint64_t)v->bytes <= o->max_bytes);
    CHECK(v->data != NULL);
    if (custom) {
        CHECK(v->allocator.alloc == fz_alloc_fn && v->allocator.user == ca);
        CHECK(ca->live >= 1);
    }
}

/* The volume as the core sees it: must give a status, and EC_OK when it
 * is within the core's documented limits. */
static void create_volume(const ec_io_volume *v)
{
    static ec_ctx *ctx;
    ec_volume_desc d;
    ec_volume *vol = NULL;
    ec_status st;
    int a, in_range = 1;
    if (v->bytes > CREATE_MAX_BYTES) return;
    if (!ctx && ec_ctx_create(NULL, &ctx) != EC_OK) return;
    ec_io_volume_desc(v, (int32_t)(v->bytes & 1), &d);
    CHECK(d.nx == v->dims[0] && d.ny == v->dims[1] && d.nz == v->dims[2]);
    CHECK(d.type == v->type && d.data == v->data);
    st = ec_volume_create(ctx, &d, &vol);
    CHECK(st >= EC_OK && st <= EC_ETHREAD);
    for (a = 0; a < 3; a++)
        in_range &= v->dims[a] >= 2 && v->spacing[a] >= EC_SPACING_MIN &&
                    v->spacing[a] <= EC_SPACING_MAX &&
                    fabsf(v->origin[a]) <= 1e7f;
    if (st == EC_OK) {
        CHECK(in_range);
        CHECK(ec_volume_destroy(vol) == EC_OK);
    } else {
        CHECK(ec_ctx_last_error(ctx)[0] != '\0');
        /* f32 data may hold NaN or huge values: refused, as documented */
        CHECK(!in_range || v->type == EC_F32);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char hdr[96], dat[96], msg[256];
    const char *dir = temp_dir();
    const uint8_t *sep = NULL;
    size_t head = size, i;
    const size_t sl = sizeof SEP_LINE - 1;
    uint64_t h = fz_hash(data, size);
    ec_io_read_options o;
    fz_alloc ca;
    ec_io_volume v;
    ec_status st;
    int fd, custom = 0, with_msg = (h & 15) != 0, outside;

    for (i = 0; i + sl <= size; i++)
        if (data[i] == '\n' && memcmp(data + i, SEP_LINE, sl) == 0) {
            sep = data + i;
            head = i + 1;
            break;
        }
    snprintf(hdr, sizeof hdr, "%s/hXXXXXX", dir);
    snprintf(dat, sizeof dat, "%s/" DATA_NAME, dir);
    fd = mkstemp(hdr);
    if (fd < 0) return 0;
    if (!write_file(hdr, fd, data, head) ||
        (sep && !write_file(dat, -1, sep + sl, size - (size_t)(sep + sl - data)))) {
        unlink(hdr);
        unlink(dat);
        return 0;
    }

    /* options: small limits, sometimes tiny ones or a failing allocator */
    ec_io_read_options_init(&o);
    o.max_dim = 4096;
    o.max_voxels = (uint64_t)1 << 24;
    o.max_bytes = (uint64_t)64 << 20;
    memset(&ca, 0, sizeof ca);
    switch ((h >> 4) & 7) {
    case 0: /* tiny limits */
        o.max_dim = (int32_t)(2 + ((h >> 8) & 15));
        o.max_voxels = 1 + ((h >> 12) & 1023);
        o.max_bytes = 1 + ((h >> 22) & 4095);
        o.max_ratio = (uint32_t)(1 + ((h >> 34) & 7));
        break;
    case 1: /* an allocator that fails at one call */
        ca.fail_at = 1 + (long)((h >> 8) & 7);
        /* fall through */
    case 2:
        o.allocator.alloc = fz_alloc_fn;
        o.allocator.free = fz_free_fn;
        o.allocator.user = &ca;
        custom = 1;
        break;
    case 3: /* no ratio limit */
        o.max_ratio = 0;
        break;
    default:
        break;
    }
    outside = names_outside_file(data, head);

    memset(msg, 0, sizeof msg);
    st = ec_io_read_nrrd(hdr, &o, &v, with_msg ? msg : NULL,
                         with_msg ? sizeof msg : 0);
    CHECK(st >= EC_OK && st <= EC_ETHREAD);
    if (st == EC_OK) {
        CHECK(!outside);
        check_volume(&v, &o, &ca, custom);
        create_volume(&v);
        ec_io_volume_free(&v);
        CHECK(v.data == NULL);
    } else if (with_msg) {
        CHECK(msg[0] != '\0'); /* a failure must say why */
    }
    CHECK(ca.live == 0);

    /* the raw reader on the same bytes */
    if (((h >> 40) & 7) == 0) {
        static const int32_t types[] = {EC_U8, EC_U16, EC_I16, EC_F32};
        int32_t dims[3];
        float sp[3] = {1.0f, 0.5f, 2.0f};
        int32_t type = types[(h >> 43) & 3];
        dims[0] = (int32_t)(1 + ((h >> 45) & 7));
        dims[1] = (int32_t)(1 + ((h >> 48) & 7));
        dims[2] = (int32_t)(1 + ((h >> 51) & 7));
        st = ec_io_read_raw(hdr, &o, dims, type, sp, &v, msg, sizeof msg);
        CHECK(st >= EC_OK && st <= EC_ETHREAD);
        if (st == EC_OK) {
            check_volume(&v, &o, &ca, custom);
            CHECK(v.bytes == head);
            ec_io_volume_free(&v);
        } else {
            CHECK(msg[0] != '\0');
        }
        CHECK(ca.live == 0);
    }

    unlink(hdr);
    if (sep) unlink(dat);
    return 0;
}
