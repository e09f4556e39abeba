/* SPDX-License-Identifier: MIT */
/*
 * endocast-render: the command-line front end of endocast. It loads a volume
 * (NRRD or headerless raw) and a transfer function, builds the min/max
 * pyramid once, and renders one camera or a fly-through along a camera path
 * with any of the library's methods, writing PNG or OpenEXR frames, optional
 * depth images, per-level images of progressive renders and a JSON file of
 * per-frame and per-level statistics. With --compare it renders every frame
 * a second time with another method on the same renderer and reports the
 * time ratio and whether colour and depth are bit-identical.
 *
 * The command line is a stable interface used by scripts (examples/demo.sh,
 * tests/cli_test.sh, benchmarks): options are only ever added. Exit status:
 * 0 success, 1 run-time failure (files, library errors), 2 usage errors.
 * Timings are the library's ec_frame_stats.ms: render time only, without
 * loading, pyramid build, file output, EC_IDEAL's pre-pass, or the one-time
 * classification and distance map after a TF change (reported separately:
 * their sum over all runs in --stats, the distance map on the summary line).
 */
#define _POSIX_C_SOURCE 200809L

#include <ctype.h>
#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <sys/stat.h>
#include <unistd.h>

#include "endocast.h"
#include "ec_io.h"

#define PROG "endocast-render"
#define MSG_SIZE 512
#define MAX_IMAGE_DIM EC_IMAGE_DIM_MAX
#define MAX_THREADS EC_THREADS_MAX
#define MAX_REPEAT 10000
#define MAX_FRAMES 10000000
#define TF_ENTRIES 4096

enum { EXIT_RUNTIME = 1, EXIT_USAGE = 2 };
enum { FMT_NONE = 0, FMT_PNG = 1, FMT_EXR = 2 };
enum { ONLY_NONE = 0, ONLY_DEPTH = 1, ONLY_ALPHA = 2 };

/* ------------------------------------------------------------ messages */

#if defined(__GNUC__)
#define PRINTF_LIKE(a, b) __attribute__((format(printf, a, b)))
#else
#define PRINTF_LIKE(a, b)
#endif

static void fail_msg(const char *fmt, ...) PRINTF_LIKE(1, 2);

static void fail_msg(const char *fmt, ...)
{
    va_list ap;
    fputs(PROG ": ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

static void print_usage(FILE *fp)
{
    fputs(
"usage: " PROG " --volume FILE --tf FILE [options]\n"
"\n"
"Input\n"
"  --volume FILE       .nrrd / .nhdr volume, or .raw (then --dims and --type\n"
"                      are required; any other name with --dims is read raw),\n"
"                      or a directory: one DICOM series (builds with GDCM)\n"
"  --series UID        the DICOM series to read when the directory holds\n"
"                      several (its SeriesInstanceUID)\n"
"  --dims NX,NY,NZ     raw volume size (voxels, x fastest, little endian)\n"
"  --type T            raw voxel type: u8 | u16 | i16 | f32\n"
"  --spacing SX,SY,SZ  raw voxel spacing in mm (default 1,1,1; origin 0)\n"
"  --tf FILE           transfer function nodes \"value r g b a\" (ascending);\n"
"                      table of 4096 entries, opacity per smallest spacing\n"
"\n"
"Reader limits (checked against a file's header before its data are read;\n"
"0: no limit; sizes take a K, M or G suffix, powers of 1024)\n"
"  --max-dim N         largest axis size (default 16384)\n"
"  --max-voxels N      largest nx*ny*nz (default 1G)\n"
"  --max-bytes N       largest voxel data (default 1G)\n"
"  --max-ratio N       largest compression ratio of gzip data (default 256)\n"
"  --max-records N     most TF nodes or path cameras (default 1M)\n"
"  --any-data-file     a detached .nhdr may name a data file outside its\n"
"                      directory (absolute, or through ..)\n"
"  --max-render-bytes N most memory the renderer may hold (default 0: no\n"
"                      limit)\n"
"\n"
"Camera (world mm)\n"
"  --eye X,Y,Z         eye position (default: the centre of the volume)\n"
"  --dir X,Y,Z         view direction (default 0,0,1: along +z)\n"
"  --up X,Y,Z          up vector (default 0,1,0: +y)\n"
"  --fov DEG           vertical field of view, in (0, 180); default 90\n"
"  --path FILE         camera path \"x y z dx dy dz ux uy uz\" per line; its\n"
"                      cameras override --eye/--dir/--up\n"
"  --frames N          with --path: render N frames along the path (first\n"
"                      and last camera included); default: every camera.\n"
"                      Up to the number of cameras, cameras picked evenly;\n"
"                      more frames interpolate: a centripetal Catmull-Rom\n"
"                      spline through the eyes at constant speed, forward\n"
"                      and up slerped\n"
"\n"
"Rendering\n"
"  --size WxH          image size (default 256x256)\n"
"  --method M          brute | block | ideal | progressive |\n"
"                      progressive_paper | distance (default progressive)\n"
"  --ns N              initial progressive interval, power of two 1..1024\n"
"                      (default 4)\n"
"  --step MM           sample spacing dt (default 0: half the smallest\n"
"                      voxel spacing)\n"
"  --ert EPS           early ray termination at A >= 1 - EPS, [0, 1)\n"
"                      (default 1/256); --eps EPS is the same option\n"
"  --shade on|off      headlight shading (default on); --no-shade is\n"
"                      --shade off\n"
"  --interp I          trilinear | nearest (the nearest voxel, ties at\n"
"                      .5 go up); default trilinear\n"
"  --gradient G        field | voxel | cell: the shading gradient (SPEC 4):\n"
"                      central differences of the trilinear field, of the\n"
"                      voxels interpolated (the same up to rounding), or\n"
"                      the trilinear cell's own; default voxel\n"
"  --precision P       float | double (colour and opacity accumulated in\n"
"                      double: a reference for float error); default float\n"
"  --max-level L       progressive methods: stop after level L, a preview\n"
"                      at that level's interval (-1: all levels, default)\n"
"  --only O            render only what is asked: depth (Z alone, every\n"
"                      ray stops at its first non-empty sample, no\n"
"                      shading; write it with --depth) or alpha (opacity\n"
"                      alone, no shading; --out FILE.png writes it grey)\n"
"  --leaf N            pyramid leaf block size, 2..32 (default 4)\n"
"  --threads N         render threads, 1..256, or 0: every online core\n"
"                      (default 1)\n"
"  --isa I             sampling loop: scalar | sse41 | avx2 | neon | auto\n"
"                      (default auto: the best this CPU has); all give\n"
"                      the same bits\n"
"  --repeat N          render every frame N times and keep the median\n"
"                      (lower middle for even N); default 1\n"
"  --compare M         also render every frame with method M on the same\n"
"                      renderer (same repeat count): time ratio and whether\n"
"                      RGBA and Z are bit-identical (only when the\n"
"                      gradients are the same)\n"
"  --compare-gradient G the gradient of the --compare renders (default:\n"
"                      that of --gradient)\n"
"\n"
"Output\n"
"  --out FILE          FILE.png (8-bit RGBA) or FILE.exr (float R,G,B,A,Z,S)\n"
"  --depth FILE.png    grey depth image: the frame's finite Z range mapped\n"
"                      to bright (near) .. dark (far); no hit is black\n"
"  --levels PREFIX     one PNG per progressive level: PREFIX_L<level>.png.\n"
"                      These come from an extra, untimed render of the frame\n"
"                      so that PNG encoding is not counted in its time\n"
"  --stats FILE.json   per-frame and per-level statistics\n"
"  --quiet             no summary line on stdout, no progress line on\n"
"                      stderr (shown for paths when stderr is a terminal)\n"
"  --verbose           one line per frame on stdout\n"
"  --version           print version and built-in I/O features\n"
"  --help              this text\n"
"\n"
"With --path every output name gets the frame number before its extension:\n"
"out.png -> out_0000.png, out_0001.png, ...; levels: PREFIX_0000_L0.png.\n"
"Options also take the form --name=value. Exit status: 0 ok, 1 failure,\n"
"2 usage error.\n",
        fp);
}

/* ------------------------------------------------------------- parsing */

typedef struct options {
    const char *volume, *tf, *path, *out, *depth, *levels, *stats;
    const char *series;     /* DICOM SeriesInstanceUID, or NULL */
    int volume_is_dir;
    int have_dims, have_type, have_spacing;
    int32_t dims[3];
    int32_t type;
    float spacing[3];
    int have_eye, have_dir, have_up;
    float eye[3], dir[3], up[3];
    float fov;
    int32_t width, height;
    float step, ert;
    int32_t shade;
    int32_t interp, precision, max_level, gradient, cmp_gradient;
    int32_t only;         /* ONLY_NONE, ONLY_DEPTH, ONLY_ALPHA */
    int32_t method;
    int have_compare;
    int32_t compare;
    int32_t ns, leaf, threads;
    int32_t isa;
    int32_t frames;       /* 0: every camera of the path */
    int32_t repeat;
    int quiet, verbose;
    int out_fmt;
    ec_io_read_options rd;  /* reader limits */
    uint64_t max_render_bytes;
} options;

static int parse_float(const char *s, float *out)
{
    char *end;
    double v;
    if (s == NULL || *s == '\0' || isspace((unsigned char)*s)) return 0;
    errno = 0;
    v = strtod(s, &end);
    if (*end != '\0' || errno == ERANGE || !isfinite(v)) return 0;
    if (fabs(v) > 3.0e38) return 0;          /* must fit a float */
    *out = (float)v;
    return 1;
}

static int parse_int(const char *s, long lo, long hi, int32_t *out)
{
    char *end;
    long v;
    if (s == NULL || *s == '\0' || isspace((unsigned char)*s)) return 0;
    errno = 0;
    v = strtol(s, &end, 10);
    if (*end != '\0' || errno == ERANGE || v < lo || v > hi) return 0;
    *out = (int32_t)v;
    return 1;
}

/* Non-negative integer with an optional K, M or G suffix (powers of 1024),
 * at most hi. */
static int parse_size_u64(const char *s, uint64_t hi, uint64_t *out)
{
    char *end;
    unsigned long long v;
    uint64_t mul = 1;
    if (s == NULL || *s == '\0' || !isdigit((unsigned char)*s)) return 0;
    errno = 0;
    v = strtoull(s, &end, 10);
    if (errno == ERANGE) return 0;
    if (*end == 'K' || *end == 'k') mul = (uint64_t)1 << 10;
    else if (*end == 'M' || *end == 'm') mul = (uint64_t)1 << 20;
    else if (*end == 'G' || *end == 'g') mul = (uint64_t)1 << 30;
    if (mul != 1) end++;
    if (*end != '\0') return 0;
    if ((uint64_t)v > hi / mul) return 0;
    *out = (uint64_t)v * mul;
    return 1;
}

/* Splits "A,B,C" (exactly three comma-separated fields) into buf, which
 * must hold 256 bytes; part[i] points at field i. */
static int split3(const char *s, char *buf, char *part[3])
{
    char *p, *q;
    int i;
    size_t n = strlen(s);
    if (n == 0 || n >= 256) return 0;
    memcpy(buf, s, n + 1);
    p = buf;
    for (i = 0; i < 3; i++) {
        q = strchr(p, ',');
        if (i < 2) {
            if (q == NULL) return 0;
            *q = '\0';
        } else if (q != NULL) {
            return 0;
        }
        part[i] = p;
        p = q + 1;
    }
    return 1;
}

/* "X,Y,Z" of finite numbers. */
static int parse_vec3(const char *s, float v[3])
{
    char buf[256], *part[3];
    int i;
    if (!split3(s, buf, part)) return 0;
    for (i = 0; i < 3; i++)
        if (!parse_float(part[i], &v[i])) return 0;
    return 1;
}

static int parse_ivec3(const char *s, long lo, long hi, int32_t v[3])
{
    char buf[256], *part[3];
    int i;
    if (!split3(s, buf, part)) return 0;
    for (i = 0; i < 3; i++)
        if (!parse_int(part[i], lo, hi, &v[i])) return 0;
    return 1;
}

/* "WxH". */
static int parse_size(const char *s, int32_t *w, int32_t *h)
{
    char buf[64];
    char *x;
    size_t n = strlen(s);
    if (n == 0 || n >= sizeof buf) return 0;
    memcpy(buf, s, n + 1);
    x = strchr(buf, 'x');
    if (x == NULL) x = strchr(buf, 'X');
    if (x == NULL) return 0;
    *x = '\0';
    return parse_int(buf, 1, MAX_IMAGE_DIM, w) &&
           parse_int(x + 1, 1, MAX_IMAGE_DIM, h);
}

/* Case-insensitive test of a file name's ending. */
static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix), i;
    if (m > n) return 0;
    for (i = 0; i < m; i++)
        if (tolower((unsigned char)s[n - m + i]) !=
            tolower((unsigned char)suffix[i]))
            return 0;
    return 1;
}

static int usage_error(const char *fmt, ...) PRINTF_LIKE(1, 2);

static int usage_error(const char *fmt, ...)
{
    va_list ap;
    fputs(PROG ": ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputs(" (see --help)\n", stderr);
    return EXIT_USAGE;
}

static void options_init(options *o)
{
    memset(o, 0, sizeof *o);
    o->type = EC_U8;
    o->spacing[0] = o->spacing[1] = o->spacing[2] = 1.0f;
    o->dir[2] = 1.0f;
    o->up[1] = 1.0f;
    o->fov = 90.0f;
    o->width = o->height = 256;
    o->step = 0.0f;
    o->ert = 1.0f / 256.0f;
    o->shade = 1;
    o->interp = EC_INTERP_TRILINEAR;
    o->precision = EC_PRECISION_FLOAT;
    o->gradient = EC_GRADIENT_VOXEL;
    o->cmp_gradient = -1;
    o->max_level = -1;
    o->only = ONLY_NONE;
    o->method = EC_PROGRESSIVE;
    o->ns = 4;
    o->leaf = EC_LEAF_DEFAULT;
    o->threads = 1;
    o->frames = 0;
    o->repeat = 1;
    ec_io_read_options_init(&o->rd);
}

enum { PARSE_OK = 0, PARSE_HELP = -1, PARSE_VERSION = -2 };

/* Returns PARSE_OK, PARSE_HELP, PARSE_VERSION or EXIT_USAGE. */
static int parse_args(int argc, char **argv, options *o)
{
    int i;
    for (i = 1; i < argc; i++) {
        const char *arg = argv[i];
        char name[64];
        const char *val = NULL;
        const char *eq;
        size_t len;

        if (strncmp(arg, "--", 2) != 0)
            return usage_error("unexpected argument '%s'", arg);
        eq = strchr(arg, '=');
        len = eq ? (size_t)(eq - arg) : strlen(arg);
        if (len >= sizeof name)
            return usage_error("unknown option '%s'", arg);
        memcpy(name, arg, len);
        name[len] = '\0';

        /* Flags. */
        if (!strcmp(name, "--help") || !strcmp(name, "--quiet") ||
            !strcmp(name, "--verbose") || !strcmp(name, "--version") ||
            !strcmp(name, "--no-shade") || !strcmp(name, "--any-data-file")) {
            if (eq) return usage_error("%s takes no value", name);
            if (!strcmp(name, "--help")) return PARSE_HELP;
            if (!strcmp(name, "--version")) return PARSE_VERSION;
            if (!strcmp(name, "--quiet")) o->quiet = 1;
            else if (!strcmp(name, "--no-shade")) o->shade = 0;
            else if (!strcmp(name, "--any-data-file"))
                o->rd.flags |= EC_IO_READ_ANY_DATA_FILE;
            else o->verbose = 1;
            continue;
        }

        if (eq) {
            val = eq + 1;
        } else {
            if (i + 1 >= argc)
                return usage_error("%s needs a value", name);
            val = argv[++i];
        }

        if (!strcmp(name, "--volume")) {
            if (!*val) return usage_error("--volume: empty file name");
            o->volume = val;
        } else if (!strcmp(name, "--series")) {
            if (!*val) return usage_error("--series: empty UID");
            o->series = val;
        } else if (!strcmp(name, "--tf")) {
            if (!*val) return usage_error("--tf: empty file name");
            o->tf = val;
        } else if (!strcmp(name, "--path")) {
            if (!*val) return usage_error("--path: empty file name");
            o->path = val;
        } else if (!strcmp(name, "--out")) {
            if (ends_with(val, ".png")) o->out_fmt = FMT_PNG;
            else if (ends_with(val, ".exr")) o->out_fmt = FMT_EXR;
            else return usage_error("--out '%s': name must end in .png or "
                                    ".exr", val);
            o->out = val;
        } else if (!strcmp(name, "--depth")) {
            if (!ends_with(val, ".png"))
                return usage_error("--depth '%s': name must end in .png",
                                   val);
            o->depth = val;
        } else if (!strcmp(name, "--levels")) {
            if (!*val) return usage_error("--levels: empty prefix");
            o->levels = val;
        } else if (!strcmp(name, "--stats")) {
            if (!*val) return usage_error("--stats: empty file name");
            o->stats = val;
        } else if (!strcmp(name, "--dims")) {
            if (!parse_ivec3(val, 2, INT32_MAX, o->dims))
                return usage_error("--dims '%s': expected NX,NY,NZ, each an "
                                   "integer >= 2", val);
            o->have_dims = 1;
        } else if (!strcmp(name, "--type")) {
            if (!strcmp(val, "u8")) o->type = EC_U8;
            else if (!strcmp(val, "u16")) o->type = EC_U16;
            else if (!strcmp(val, "i16")) o->type = EC_I16;
            else if (!strcmp(val, "f32")) o->type = EC_F32;
            else return usage_error("--type '%s': expected u8, u16, i16 or "
                                    "f32", val);
            o->have_type = 1;
        } else if (!strcmp(name, "--spacing")) {
            if (!parse_vec3(val, o->spacing) || !(o->spacing[0] > 0.0f) ||
                !(o->spacing[1] > 0.0f) || !(o->spacing[2] > 0.0f))
                return usage_error("--spacing '%s': expected SX,SY,SZ, each a "
                                   "finite number > 0", val);
            o->have_spacing = 1;
        } else if (!strcmp(name, "--eye")) {
            if (!parse_vec3(val, o->eye))
                return usage_error("--eye '%s': expected X,Y,Z", val);
            o->have_eye = 1;
        } else if (!strcmp(name, "--dir")) {
            if (!parse_vec3(val, o->dir))
                return usage_error("--dir '%s': expected X,Y,Z", val);
            o->have_dir = 1;
        } else if (!strcmp(name, "--up")) {
            if (!parse_vec3(val, o->up))
                return usage_error("--up '%s': expected X,Y,Z", val);
            o->have_up = 1;
        } else if (!strcmp(name, "--fov")) {
            if (!parse_float(val, &o->fov) || !(o->fov > 0.0f) ||
                !(o->fov < 180.0f))
                return usage_error("--fov '%s': expected degrees in (0, 180)",
                                   val);
        } else if (!strcmp(name, "--size")) {
            if (!parse_size(val, &o->width, &o->height))
                return usage_error("--size '%s': expected WxH, each 1..%d",
                                   val, MAX_IMAGE_DIM);
        } else if (!strcmp(name, "--step")) {
            if (!parse_float(val, &o->step) || !(o->step >= 0.0f))
                return usage_error("--step '%s': expected mm >= 0 (0: half "
                                   "the smallest spacing)", val);
        } else if (!strcmp(name, "--ert") || !strcmp(name, "--eps")) {
            if (!parse_float(val, &o->ert) || !(o->ert >= 0.0f) ||
                !(o->ert < 1.0f))
                return usage_error("%s '%s': expected a number in [0, 1)",
                                   name, val);
        } else if (!strcmp(name, "--interp")) {
            if (!strcmp(val, "trilinear")) o->interp = EC_INTERP_TRILINEAR;
            else if (!strcmp(val, "nearest")) o->interp = EC_INTERP_NEAREST;
            else return usage_error("--interp '%s': expected trilinear or "
                                    "nearest", val);
        } else if (!strcmp(name, "--gradient") ||
                   !strcmp(name, "--compare-gradient")) {
            int32_t g;
            if (ec_gradient_from_name(val, &g) != EC_OK)
                return usage_error("%s '%s': expected field, voxel or cell",
                                   name, val);
            if (name[2] == 'g') o->gradient = g;
            else o->cmp_gradient = g;
        } else if (!strcmp(name, "--precision")) {
            if (!strcmp(val, "float")) o->precision = EC_PRECISION_FLOAT;
            else if (!strcmp(val, "double")) o->precision = EC_PRECISION_DOUBLE;
            else return usage_error("--precision '%s': expected float or "
                                    "double", val);
        } else if (!strcmp(name, "--max-level")) {
            if (!parse_int(val, -1, EC_MAX_LEVELS - 1, &o->max_level))
                return usage_error("--max-level '%s': expected an integer "
                                   "-1..%d", val, EC_MAX_LEVELS - 1);
        } else if (!strcmp(name, "--only")) {
            if (!strcmp(val, "depth")) o->only = ONLY_DEPTH;
            else if (!strcmp(val, "alpha")) o->only = ONLY_ALPHA;
            else return usage_error("--only '%s': expected depth or alpha",
                                    val);
        } else if (!strcmp(name, "--shade")) {
            if (!strcmp(val, "on")) o->shade = 1;
            else if (!strcmp(val, "off")) o->shade = 0;
            else return usage_error("--shade '%s': expected on or off", val);
        } else if (!strcmp(name, "--method") || !strcmp(name, "--compare")) {
            int32_t m;
            if (ec_method_from_name(val, &m) != EC_OK)
                return usage_error("%s '%s': expected brute, block, ideal, "
                                   "progressive or progressive_paper", name,
                                   val);
            if (name[2] == 'm') {
                o->method = m;
            } else {
                o->compare = m;
                o->have_compare = 1;
            }
        } else if (!strcmp(name, "--ns")) {
            if (!parse_int(val, 1, EC_NS_MAX, &o->ns) ||
                (o->ns & (o->ns - 1)) != 0)
                return usage_error("--ns '%s': expected a power of two "
                                   "1..%d", val, EC_NS_MAX);
        } else if (!strcmp(name, "--leaf")) {
            if (!parse_int(val, EC_LEAF_MIN, EC_LEAF_MAX, &o->leaf))
                return usage_error("--leaf '%s': expected an integer %d..%d",
                                   val, EC_LEAF_MIN, EC_LEAF_MAX);
        } else if (!strcmp(name, "--threads")) {
            if (!parse_int(val, 0, MAX_THREADS, &o->threads))
                return usage_error("--threads '%s': expected an integer "
                                   "0..%d", val, MAX_THREADS);
            if (o->threads == 0) {
                long n = sysconf(_SC_NPROCESSORS_ONLN);
                o->threads = n < 1 ? 1 : (n > MAX_THREADS ? MAX_THREADS
                                                          : (int32_t)n);
            }
        } else if (!strcmp(name, "--isa")) {
            if (ec_isa_from_name(val, &o->isa) != EC_OK)
                return usage_error("--isa '%s': expected scalar, sse41, avx2, "
                                   "neon or auto", val);
            if (!ec_isa_supported(o->isa))
                return usage_error("--isa '%s': not supported by this build "
                                   "or CPU", val);
        } else if (!strcmp(name, "--frames")) {
            if (!parse_int(val, 1, MAX_FRAMES, &o->frames))
                return usage_error("--frames '%s': expected an integer >= 1",
                                   val);
        } else if (!strcmp(name, "--max-dim") ||
                   !strcmp(name, "--max-records")) {
            uint64_t n;
            if (!parse_size_u64(val, INT32_MAX, &n))
                return usage_error("%s '%s': expected an integer 0..%ld "
                                   "(K, M, G suffixes)", name, val,
                                   (long)INT32_MAX);
            if (!strcmp(name, "--max-dim")) o->rd.max_dim = (int32_t)n;
            else o->rd.max_records = (int32_t)n;
        } else if (!strcmp(name, "--max-ratio")) {
            uint64_t n;
            if (!parse_size_u64(val, UINT32_MAX, &n))
                return usage_error("--max-ratio '%s': expected an integer "
                                   "0..%lu", val, (unsigned long)UINT32_MAX);
            o->rd.max_ratio = (uint32_t)n;
        } else if (!strcmp(name, "--max-voxels") ||
                   !strcmp(name, "--max-bytes") ||
                   !strcmp(name, "--max-render-bytes")) {
            uint64_t n;
            if (!parse_size_u64(val, UINT64_MAX, &n))
                return usage_error("%s '%s': expected an integer >= 0 (K, M, "
                                   "G suffixes)", name, val);
            if (!strcmp(name, "--max-voxels")) o->rd.max_voxels = n;
            else if (!strcmp(name, "--max-bytes")) o->rd.max_bytes = n;
            else o->max_render_bytes = n;
        } else if (!strcmp(name, "--repeat")) {
            if (!parse_int(val, 1, MAX_REPEAT, &o->repeat))
                return usage_error("--repeat '%s': expected an integer "
                                   "1..%d", val, MAX_REPEAT);
        } else {
            return usage_error("unknown option '%s'", name);
        }
    }

    if (o->volume == NULL) return usage_error("--volume is required");
    if (o->tf == NULL) return usage_error("--tf is required");
    if (o->frames > 0 && o->path == NULL)
        return usage_error("--frames needs --path");
    if (o->only == ONLY_DEPTH && (o->out || o->levels))
        return usage_error("--only depth renders no colour: write Z with "
                           "--depth FILE.png (not --out or --levels)");
    if (o->only == ONLY_ALPHA && o->out_fmt == FMT_EXR)
        return usage_error("--only alpha writes a grey PNG, not EXR");
    {
        struct stat sb;
        o->volume_is_dir = stat(o->volume, &sb) == 0 && S_ISDIR(sb.st_mode);
    }
    if (o->series && !o->volume_is_dir)
        return usage_error("--series is for a DICOM directory; '%s' is not "
                           "a directory", o->volume);
    if (o->volume_is_dir) {
        if (o->have_dims || o->have_type || o->have_spacing)
            return usage_error("--dims/--type/--spacing are for raw volumes; "
                               "'%s' is a DICOM directory", o->volume);
    } else if (!ends_with(o->volume, ".nrrd") && !ends_with(o->volume, ".nhdr")) {
        if (!o->have_dims || !o->have_type)
            return usage_error("raw volume '%s' needs --dims and --type (or "
                               "use a .nrrd/.nhdr file)", o->volume);
    } else if (o->have_dims || o->have_type || o->have_spacing) {
        return usage_error("--dims/--type/--spacing are for raw volumes; "
                           "'%s' is NRRD", o->volume);
    }
    return PARSE_OK;
}

/* --------------------------------------------------------------- names */

/* base with "_NNNN" inserted before the extension of its last path
 * component (frame < 0: base unchanged), then suffix. malloc'ed. */
static char *make_name(const char *base, int32_t frame, const char *suffix)
{
    const char *slash = strrchr(base, '/');
    const char *dot = strrchr(base, '.');
    size_t stem, n;
    char *s;
    char num[24] = "";
    if (dot == NULL || (slash != NULL && dot < slash) || dot == base ||
        (slash != NULL && dot == slash + 1))
        dot = base + strlen(base);
    if (suffix == NULL) suffix = "";
    if (frame >= 0) snprintf(num, sizeof num, "_%04" PRId32, frame);
    stem = (size_t)(dot - base);
    n = strlen(base) + strlen(num) + strlen(suffix) + 1;
    s = malloc(n);
    if (s == NULL) return NULL;
    memcpy(s, base, stem);
    snprintf(s + stem, n - stem, "%s%s%s", num, dot, suffix);
    return s;
}

/* Levels: PREFIX[_NNNN]_L<level>.png (the prefix is not an image name, so
 * nothing is treated as its extension). */
static char *make_level_name(const char *prefix, int32_t frame, int32_t level)
{
    size_t n = strlen(prefix) + 48;
    char *s = malloc(n);
    if (s == NULL) return NULL;
    if (frame >= 0)
        snprintf(s, n, "%s_%04" PRId32 "_L%" PRId32 ".png", prefix, frame,
                 level);
    else
        snprintf(s, n, "%s_L%" PRId32 ".png", prefix, level);
    return s;
}

/* --------------------------------------------------------------- misc */

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec * 1e-6;
}

static double finite_or_zero(double v)
{
    return isfinite(v) ? v : 0.0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Lower-middle median of n values (n >= 1); sorts a copy in tmp. */
static double median(const double *v, int32_t n, double *tmp)
{
    if (n <= 0) return 0.0;
    memcpy(tmp, v, (size_t)n * sizeof *tmp);
    qsort(tmp, (size_t)n, sizeof *tmp, cmp_double);
    return tmp[(n - 1) / 2];
}

/* Index of the run with the lower-middle median ms. */
static int32_t median_run(const ec_frame_stats *runs, int32_t n)
{
    int32_t i, j, best = 0;
    for (i = 0; i < n; i++) {
        int32_t below = 0, equal_before = 0;
        for (j = 0; j < n; j++) {
            if (runs[j].ms < runs[i].ms) below++;
            else if (runs[j].ms == runs[i].ms && j < i) equal_before++;
        }
        if (below + equal_before == (n - 1) / 2) {
            best = i;
            break;
        }
    }
    return best;
}

static void format_count(double v, char *buf, size_t n)
{
    if (v >= 1e9) snprintf(buf, n, "%.2fG", v / 1e9);
    else if (v >= 1e6) snprintf(buf, n, "%.2fM", v / 1e6);
    else if (v >= 1e3) snprintf(buf, n, "%.1fK", v / 1e3);
    else snprintf(buf, n, "%.0f", v);
}

/* Frame size in floats for c channels, with overflow check. */
static int plane_floats(int32_t w, int32_t h, size_t c, size_t *out)
{
    size_t n = (size_t)w * (size_t)h;
    if (c != 0 && n > SIZE_MAX / sizeof(float) / c) return 0;
    *out = n * c;
    return 1;
}

/* ---------------------------------------------------- level callback */

typedef struct level_writer {
    const char *prefix;
    int32_t frame;        /* -1: single camera, no frame number */
    int failed;
    char msg[3 * MSG_SIZE];
} level_writer;

static int32_t on_level(void *user, const ec_level_info *info)
{
    level_writer *lw = user;
    char io_msg[MSG_SIZE] = "";
    char *name;
    ec_status st;

    if (info->rgba == NULL && info->alpha == NULL) {
        lw->failed = 1;
        snprintf(lw->msg, sizeof lw->msg, "level %" PRId32 ": no RGBA buffer",
                 info->level);
        return 1;
    }
    name = make_level_name(lw->prefix, lw->frame, info->level);
    if (name == NULL) {
        lw->failed = 1;
        snprintf(lw->msg, sizeof lw->msg, "out of memory");
        return 1;
    }
    if (info->rgba)
        st = ec_io_write_png(name, info->rgba, info->width, info->height,
                             io_msg, sizeof io_msg);
    else  /* --only alpha: opaque is white */
        st = ec_io_write_png_gray(name, info->alpha, info->width,
                                  info->height, 1.0f, 0.0f, io_msg,
                                  sizeof io_msg);
    if (st != EC_OK) {
        lw->failed = 1;
        snprintf(lw->msg, sizeof lw->msg, "%s: %s%s%s", name,
                 ec_status_str(st), io_msg[0] ? ": " : "", io_msg);
    }
    free(name);
    return st == EC_OK ? 0 : 1;
}

/* ---------------------------------------------------------- outputs */

typedef struct frame_result {
    int32_t camera;           /* index into the path, -1: single camera */
    ec_frame_stats st;        /* the median run */
    int has_compare;
    double cmp_ms, cmp_prepass_ms;
    uint64_t cmp_samples;
    int rgba_same, z_same;
} frame_result;

static int io_fail(const char *what, const char *name, ec_status st,
                   const char *msg)
{
    fail_msg("%s %s: %s%s%s", what, name, ec_status_str(st),
             msg[0] ? ": " : "", msg);
    return EXIT_RUNTIME;
}

static int write_depth_png(const char *name, const float *z, int32_t w,
                           int32_t h)
{
    char msg[MSG_SIZE] = "";
    size_t i, n = (size_t)w * (size_t)h;
    float lo = INFINITY, hi = -INFINITY;
    ec_status st;
    for (i = 0; i < n; i++) {
        if (isfinite(z[i])) {
            if (z[i] < lo) lo = z[i];
            if (z[i] > hi) hi = z[i];
        }
    }
    if (!(lo <= hi)) {
        lo = 0.0f;
        hi = 1.0f;
    } else if (!(hi > lo)) {
        hi = lo + 1.0f;
    }
    st = ec_io_write_png_gray(name, z, w, h, lo, hi, msg, sizeof msg);
    if (st != EC_OK) return io_fail("writing depth image", name, st, msg);
    return 0;
}

static int write_exr(const char *name, const float *rgba, const float *z,
                     const float *s, float *planes, int32_t w, int32_t h)
{
    static const char *const names[6] = { "R", "G", "B", "A", "Z", "S" };
    const float *ptrs[6];
    char msg[MSG_SIZE] = "";
    size_t i, c, n = (size_t)w * (size_t)h;
    ec_status st;
    for (c = 0; c < 4; c++) {
        float *p = planes + c * n;
        for (i = 0; i < n; i++) p[i] = rgba[4 * i + c];
        ptrs[c] = p;
    }
    ptrs[4] = z;
    ptrs[5] = s;
    st = ec_io_write_exr(name, w, h, 6, names, ptrs, msg, sizeof msg);
    if (st != EC_OK) return io_fail("writing", name, st, msg);
    return 0;
}

/* One-time costs summed over every run of the renderer (they fall on the
 * first run after the TF is set, whichever run that is). */
typedef struct onetime {
    double classify_ms;       /* block/cell classification */
    double distance_ms;       /* distance map builds */
    uint64_t distance_bytes;  /* memory of the distance map, 0 none */
} onetime;

static void note_onetime(onetime *ot, const ec_frame_stats *s)
{
    ot->classify_ms += s->classify_ms;
    ot->distance_ms += s->distance_ms;
    if (s->distance_bytes) ot->distance_bytes = s->distance_bytes;
}

/* Writes the statistics to fp (opened before rendering, so that a bad name
 * fails before a long run) and closes it. */
static int write_stats(FILE *fp, const char *name, const options *o,
                       const frame_result *fr, int32_t n_frames,
                       int32_t path_count, double load_ms, double pyramid_ms,
                       const onetime *ot, double median_ms,
                       double median_cmp_ms)
{
    int32_t f, l;
    uint64_t tot_samples = 0, tot_skipped = 0, tot_rays = 0;
    double tot_ms = 0.0;
    fprintf(fp, "{\n  \"tool\": \"" PROG "\",\n  \"version\": \"%s\",\n",
            ec_version_string());
    fprintf(fp, "  \"method\": \"%s\",\n", ec_method_name(o->method));
    fprintf(fp, "  \"gradient\": \"%s\",\n  \"gradient_bytes\": 0,\n",
            ec_gradient_name(o->gradient));
    if (o->have_compare)
        fprintf(fp, "  \"compare_method\": \"%s\",\n"
                "  \"compare_gradient\": \"%s\",\n",
                ec_method_name(o->compare),
                ec_gradient_name(o->cmp_gradient >= 0 ? o->cmp_gradient
                                                      : o->gradient));
    fprintf(fp,
            "  \"width\": %" PRId32 ",\n  \"height\": %" PRId32 ",\n"
            "  \"fov\": %.6g,\n  \"ns\": %" PRId32 ",\n"
            "  \"step\": %.6g,\n  \"ert\": %.9g,\n  \"shade\": %s,\n"
            "  \"interp\": \"%s\",\n  \"precision\": \"%s\",\n"
            "  \"max_level\": %" PRId32 ",\n  \"only\": \"%s\",\n"
            "  \"leaf\": %" PRId32 ",\n  \"threads\": %" PRId32 ",\n"
            "  \"isa\": \"%s\",\n"
            "  \"repeat\": %" PRId32 ",\n  \"path_cameras\": %" PRId32 ",\n"
            "  \"load_ms\": %.3f,\n  \"pyramid_ms\": %.3f,\n"
            "  \"classify_ms\": %.3f,\n  \"distance_ms\": %.3f,\n"
            "  \"distance_bytes\": %" PRIu64 ",\n",
            o->width, o->height, (double)o->fov, o->ns, (double)o->step,
            (double)o->ert, o->shade ? "true" : "false",
            o->interp == EC_INTERP_NEAREST ? "nearest" : "trilinear",
            o->precision == EC_PRECISION_DOUBLE ? "double" : "float",
            o->max_level,
            o->only == ONLY_DEPTH ? "depth"
            : o->only == ONLY_ALPHA ? "alpha" : "all",
            o->leaf, o->threads,
            ec_isa_name(o->isa == EC_ISA_AUTO ? ec_isa_best() : o->isa),
            o->repeat, path_count, finite_or_zero(load_ms),
            finite_or_zero(pyramid_ms), finite_or_zero(ot->classify_ms),
            finite_or_zero(ot->distance_ms), ot->distance_bytes);
    fputs("  \"frames\": [", fp);
    for (f = 0; f < n_frames; f++) {
        const frame_result *r = &fr[f];
        const ec_frame_stats *s = &r->st;
        int32_t nl = s->n_levels;
        if (nl < 0) nl = 0;
        if (nl > EC_MAX_LEVELS) nl = EC_MAX_LEVELS;
        tot_samples += s->samples;
        tot_skipped += s->skipped;
        tot_rays += s->rays;
        tot_ms += finite_or_zero(s->ms);
        fprintf(fp,
                "%s\n    {\"frame\": %" PRId32 ", \"camera\": %" PRId32
                ", \"ms\": %.3f, \"prepass_ms\": %.3f, \"rays\": %" PRIu64
                ", \"samples\": %" PRIu64 ", \"skipped\": %" PRIu64
                ", \"levels\": [",
                f ? "," : "", f, r->camera, finite_or_zero(s->ms),
                finite_or_zero(s->prepass_ms), s->rays, s->samples,
                s->skipped);
        for (l = 0; l < nl; l++) {
            const ec_level_stats *ls = &s->levels[l];
            fprintf(fp,
                    "%s\n      {\"level\": %" PRId32 ", \"interval\": %" PRId32
                    ", \"rays\": %" PRIu64 ", \"samples\": %" PRIu64
                    ", \"skipped\": %" PRIu64 ", \"ms\": %.3f}",
                    l ? "," : "", ls->level, ls->interval, ls->rays,
                    ls->samples, ls->skipped, finite_or_zero(ls->ms));
        }
        fputs(nl ? "\n    ]" : "]", fp);
        if (r->has_compare)
            fprintf(fp,
                    ", \"compare\": {\"method\": \"%s\", \"ms\": %.3f"
                    ", \"prepass_ms\": %.3f, \"samples\": %" PRIu64
                    ", \"rgba_identical\": %s, \"z_identical\": %s}",
                    ec_method_name(o->compare), finite_or_zero(r->cmp_ms),
                    finite_or_zero(r->cmp_prepass_ms), r->cmp_samples,
                    r->rgba_same ? "true" : "false",
                    r->z_same ? "true" : "false");
        fputc('}', fp);
    }
    fputs(n_frames ? "\n  ],\n" : "],\n", fp);
    fprintf(fp,
            "  \"totals\": {\"frames\": %" PRId32 ", \"ms\": %.3f"
            ", \"median_ms\": %.3f, \"rays\": %" PRIu64 ", \"samples\": %"
            PRIu64 ", \"skipped\": %" PRIu64,
            n_frames, tot_ms, finite_or_zero(median_ms), tot_rays,
            tot_samples, tot_skipped);
    if (o->have_compare) {
        int32_t same = 0;
        for (f = 0; f < n_frames; f++)
            same += fr[f].rgba_same && fr[f].z_same;
        fprintf(fp, ", \"compare_median_ms\": %.3f, \"identical_frames\": %"
                PRId32, finite_or_zero(median_cmp_ms), same);
    }
    fputs("}\n}\n", fp);
    if (ferror(fp) | fclose(fp)) {
        fail_msg("error writing %s", name);
        return EXIT_RUNTIME;
    }
    return 0;
}

/* ---------------------------------------------------------------- main */

typedef struct app {
    options o;
    ec_ctx *ctx;
    ec_io_volume iov;     /* the voxels read, which vol borrows */
    ec_volume *vol;
    ec_pyramid *pyr;
    ec_render *r;
    float *cams;
    float *fcams;         /* the cameras of the frames (ec_io_path_frames) */
    int32_t n_cams;
    ec_frame_stats *runs;
    frame_result *fr;
    double *tmp, *tmp2;
    float *planes;        /* EXR channel planes, 4 * W*H */
    float *keep_rgba, *keep_z;  /* primary method's output for --compare */
    FILE *stats_fp;
    onetime ot;
} app;

static void app_free(app *a)
{
    ec_render_destroy(a->r);
    ec_pyramid_destroy(a->pyr);
    ec_volume_destroy(a->vol);
    ec_io_volume_free(&a->iov);   /* after the volume that borrows it */
    ec_ctx_destroy(a->ctx);
    if (a->cams) ec_io_free(&a->o.rd, a->cams);
    if (a->fcams) ec_io_free(&a->o.rd, a->fcams);
    free(a->runs);
    free(a->fr);
    free(a->tmp);
    free(a->tmp2);
    free(a->planes);
    free(a->keep_rgba);
    free(a->keep_z);
    if (a->stats_fp) {        /* still open: the run failed, drop the file */
        fclose(a->stats_fp);
        remove(a->o.stats);
    }
}

static int ctx_fail(const app *a, const char *what, ec_status st)
{
    const char *m = ec_ctx_last_error(a->ctx);
    fail_msg("%s: %s%s%s", what, ec_status_str(st), (m && *m) ? ": " : "",
             m ? m : "");
    return EXIT_RUNTIME;
}

static int render_fail(const app *a, const char *what, ec_status st)
{
    const char *m = ec_render_last_error(a->r);
    fail_msg("%s: %s%s%s", what, ec_status_str(st), (m && *m) ? ": " : "",
             m ? m : "");
    return EXIT_RUNTIME;
}

static int load_scene(app *a, double *load_ms, double *pyramid_ms)
{
    const options *o = &a->o;
    char msg[MSG_SIZE] = "";
    ec_io_volume *iov = &a->iov;
    ec_volume_desc vd;
    float *nodes = NULL;
    int32_t n_nodes = 0;
    ec_tf *tf = NULL;
    ec_status st;
    double t0 = now_ms(), t1;

    {
        ec_ctx_desc cd;
        ec_ctx_desc_init(&cd);
        cd.max_render_bytes = o->max_render_bytes;
        /* the core's own axis limit follows a larger reader limit */
        if (o->rd.max_dim == 0 || o->rd.max_dim > 32768)
            cd.max_dim = o->rd.max_dim == 0 ? INT32_MAX : o->rd.max_dim;
        st = ec_ctx_create(&cd, &a->ctx);
    }
    if (st != EC_OK) {
        fail_msg("ec_ctx_create: %s", ec_status_str(st));
        return EXIT_RUNTIME;
    }

    memset(iov, 0, sizeof *iov);
    if (o->volume_is_dir)
        st = ec_io_read_dicom(o->volume, &o->rd, o->series, iov, msg,
                              sizeof msg);
    else if (ends_with(o->volume, ".nrrd") || ends_with(o->volume, ".nhdr"))
        st = ec_io_read_nrrd(o->volume, &o->rd, iov, msg, sizeof msg);
    else
        st = ec_io_read_raw(o->volume, &o->rd, o->dims, o->type, o->spacing,
                            iov, msg, sizeof msg);
    if (st != EC_OK) {
        ec_io_volume_free(iov);
        return io_fail("reading volume", o->volume, st, msg);
    }

    /* borrowed: one copy of the voxels, freed after the volume */
    ec_io_volume_desc(iov, 1, &vd);
    st = ec_volume_create(a->ctx, &vd, &a->vol);
    if (st != EC_OK) {
        ec_io_volume_free(iov);
        return ctx_fail(a, "ec_volume_create", st);
    }

    /* Default camera: the centre of the volume, looking along +z. */
    if (!o->have_eye && o->path == NULL) {
        int c;
        for (c = 0; c < 3; c++)
            a->o.eye[c] = iov->origin[c] +
                          0.5f * (float)(iov->dims[c] - 1) * iov->spacing[c];
    }

    msg[0] = '\0';
    st = ec_io_read_tf(o->tf, &o->rd, &nodes, &n_nodes, msg, sizeof msg);
    if (st != EC_OK) {
        if (nodes) ec_io_free(&o->rd, nodes);
        return io_fail("reading transfer function", o->tf, st, msg);
    }
    st = ec_tf_create_from_nodes(a->ctx, nodes, n_nodes, TF_ENTRIES, 0.0f,
                                 &tf);
    ec_io_free(&o->rd, nodes);
    if (st != EC_OK) {
        char what[MSG_SIZE];
        snprintf(what, sizeof what, "transfer function %s", o->tf);
        return ctx_fail(a, what, st);
    }

    if (o->path) {
        msg[0] = '\0';
        st = ec_io_read_path(o->path, &o->rd, &a->cams, &a->n_cams, msg,
                             sizeof msg);
        if (st != EC_OK) {
            if (a->cams) ec_io_free(&o->rd, a->cams);
            a->cams = NULL;
            ec_tf_destroy(tf);
            return io_fail("reading camera path", o->path, st, msg);
        }
        if (a->n_cams < 1) {
            ec_tf_destroy(tf);
            fail_msg("camera path %s has no cameras", o->path);
            return EXIT_RUNTIME;
        }
        msg[0] = '\0';
        st = ec_io_path_frames(a->cams, a->n_cams,
                               o->frames > 0 ? o->frames : a->n_cams, &o->rd,
                               &a->fcams, msg, sizeof msg);
        if (st != EC_OK) {
            ec_tf_destroy(tf);
            return io_fail("interpolating camera path", o->path, st, msg);
        }
    }
    t1 = now_ms();
    *load_ms = t1 - t0;

    st = ec_pyramid_build(a->ctx, a->vol, o->leaf, &a->pyr);
    if (st != EC_OK) {
        ec_tf_destroy(tf);
        return ctx_fail(a, "ec_pyramid_build", st);
    }
    *pyramid_ms = now_ms() - t1;

    {
        ec_render_desc rd;
        ec_render_desc_init(&rd);
        rd.width = o->width;
        rd.height = o->height;
        rd.outputs = o->only == ONLY_DEPTH ? 0u
                     : o->only == ONLY_ALPHA ? (uint32_t)EC_OUT_ALPHA
                     : (uint32_t)EC_OUT_RGBA;
        if (o->out_fmt == FMT_EXR)
            rd.outputs |= EC_OUT_DEPTH | EC_OUT_SKIP;
        if (o->depth || o->have_compare || o->only == ONLY_DEPTH)
            rd.outputs |= EC_OUT_DEPTH;
        rd.methods = EC_METHOD_BIT(o->method);
        if (o->have_compare) rd.methods |= EC_METHOD_BIT(o->compare);
        rd.n_threads = o->threads;
        st = ec_render_create(a->ctx, a->pyr, &rd, &a->r);
        if (st != EC_OK) {
            ec_tf_destroy(tf);
            return ctx_fail(a, "ec_render_create", st);
        }
    }
    st = ec_render_set_tf(a->r, tf);
    ec_tf_destroy(tf);
    if (st != EC_OK) return render_fail(a, "ec_render_set_tf", st);
    return 0;
}

/* The camera of frame f of n_frames; *idx its path camera (-1: none). */
static void frame_camera(const app *a, int32_t f, int32_t n_frames,
                         ec_camera *cam, int32_t *idx)
{
    const options *o = &a->o;
    if (o->path != NULL) {
        /* ec_io_path_frames: cameras picked from the file up to its
         * number of cameras, interpolated beyond */
        const float *c = a->fcams + 9 * (size_t)f;
        if (n_frames > a->n_cams)
            *idx = -1;
        else if (n_frames == 1)
            *idx = 0;
        else
            *idx = (int32_t)(((int64_t)f * (a->n_cams - 1) +
                              (n_frames - 1) / 2) / (n_frames - 1));
        memcpy(cam->eye, c, 3 * sizeof(float));
        memcpy(cam->forward, c + 3, 3 * sizeof(float));
        memcpy(cam->up, c + 6, 3 * sizeof(float));
    } else {
        memcpy(cam->eye, o->eye, sizeof cam->eye);
        memcpy(cam->forward, o->dir, sizeof cam->forward);
        memcpy(cam->up, o->up, sizeof cam->up);
        *idx = -1;
    }
    cam->fov_deg = o->fov;
}

/* 0 if the file can be written: it exists and is writable, or its
 * directory is. */
static int writable(const char *name)
{
    const char *slash = strrchr(name, '/');
    char dir[4096];
    if (access(name, F_OK) == 0) return access(name, W_OK);
    if (slash == NULL) return access(".", W_OK | X_OK);
    if ((size_t)(slash - name) + 2 > sizeof dir) return -1;
    memcpy(dir, name, (size_t)(slash - name) + 1);
    dir[slash - name + 1] = '\0';
    return access(dir, W_OK | X_OK);
}

/* Everything a fly-through needs, checked before its first frame: every
 * camera with the settings (and the compared settings), and every output
 * file name of every frame. */
static int preflight(app *a, int32_t n_frames, const ec_settings *set,
                     const ec_settings *cmp_set)
{
    const options *o = &a->o;
    int fly = o->path != NULL;
    int32_t f;
    for (f = 0; f < n_frames; f++) {
        ec_camera cam;
        int32_t idx, k;
        ec_status st;
        frame_camera(a, f, n_frames, &cam, &idx);
        st = ec_render_check(a->r, &cam, set);
        if (st == EC_OK && o->have_compare)
            st = ec_render_check(a->r, &cam, cmp_set);
        if (st != EC_OK) {
            char what[128];
            if (fly)
                snprintf(what, sizeof what, "camera %" PRId32 " of %s (frame %"
                         PRId32 "), checked before the first frame", idx + 1,
                         o->path, f);
            else
                snprintf(what, sizeof what, "camera");
            return render_fail(a, what, st);
        }
        for (k = 0; k < 3; k++) {
            const char *base = k == 0 ? o->out : k == 1 ? o->depth : o->levels;
            char *name;
            int bad;
            if (base == NULL) continue;
            name = k == 2 ? make_level_name(base, fly ? f : -1, 0)
                          : make_name(base, fly ? f : -1, NULL);
            if (name == NULL) {
                fail_msg("out of memory");
                return EXIT_RUNTIME;
            }
            bad = writable(name) != 0;
            if (bad)
                fail_msg("cannot write %s (checked before the first frame): "
                         "%s", name, strerror(errno));
            free(name);
            if (bad) return EXIT_RUNTIME;
        }
    }
    return 0;
}

static int run(app *a)
{
    options *o = &a->o;
    ec_settings set, cmp_set;
    int32_t n_frames, f, k;
    int fly = o->path != NULL;
    size_t n4 = 0, n1 = 0;
    double load_ms = 0.0, pyramid_ms = 0.0, med = 0.0, med_cmp = 0.0;
    double mean_samples = 0.0;
    int32_t identical = 0;
    int rc, progress;
    double t_start;

    rc = load_scene(a, &load_ms, &pyramid_ms);
    if (rc) return rc;

    n_frames = fly ? (o->frames > 0 ? o->frames : a->n_cams) : 1;

    if (!plane_floats(o->width, o->height, 4, &n4) ||
        !plane_floats(o->width, o->height, 1, &n1)) {
        fail_msg("image %" PRId32 "x%" PRId32 " too large", o->width,
                 o->height);
        return EXIT_RUNTIME;
    }
    a->runs = calloc((size_t)o->repeat, sizeof *a->runs);
    a->fr = calloc((size_t)n_frames, sizeof *a->fr);
    a->tmp = calloc((size_t)n_frames, sizeof *a->tmp);
    a->tmp2 = calloc((size_t)n_frames, sizeof *a->tmp2);
    if (!a->runs || !a->fr || !a->tmp || !a->tmp2) {
        fail_msg("out of memory");
        return EXIT_RUNTIME;
    }
    if (o->out_fmt == FMT_EXR && (a->planes = malloc(n4 * sizeof(float))) ==
                                     NULL) {
        fail_msg("out of memory");
        return EXIT_RUNTIME;
    }
    if (o->have_compare) {
        a->keep_rgba = malloc(n4 * sizeof(float));
        a->keep_z = malloc(n1 * sizeof(float));
        if (!a->keep_rgba || !a->keep_z) {
            fail_msg("out of memory");
            return EXIT_RUNTIME;
        }
    }

    if (o->stats && (a->stats_fp = fopen(o->stats, "w")) == NULL) {
        fail_msg("cannot write %s: %s", o->stats, strerror(errno));
        return EXIT_RUNTIME;
    }

    ec_settings_init(&set);
    set.method = o->method;
    set.ns = o->ns;
    set.step = o->step;
    set.ert_eps = o->ert;
    set.shade = o->shade;
    set.interp = o->interp;
    set.precision = o->precision;
    set.max_level = o->max_level;
    set.isa = o->isa;
    set.gradient = o->gradient;
    cmp_set = set;
    if (o->have_compare) cmp_set.method = o->compare;
    if (o->cmp_gradient >= 0) cmp_set.gradient = o->cmp_gradient;
    rc = preflight(a, n_frames, &set, &cmp_set);
    if (rc) return rc;
    /* a progress line for long fly-throughs watched on a terminal */
    progress = fly && n_frames > 1 && !o->quiet && isatty(2);
    t_start = now_ms();

    for (f = 0; f < n_frames; f++) {
        frame_result *fr = &a->fr[f];
        int32_t frame_id = fly ? f : -1;
        ec_camera cam;
        ec_status st;
        const float *rgba, *z, *s;
        char what[64];

        frame_camera(a, f, n_frames, &cam, &fr->camera);
        if (fly)
            snprintf(what, sizeof what, "frame %" PRId32 " (camera %" PRId32
                     ")", f, fr->camera);
        else
            snprintf(what, sizeof what, "render");

        /* Level images: an extra, untimed run with the writing callback. */
        if (o->levels) {
            level_writer lw;
            ec_frame_stats tmp_st;
            memset(&lw, 0, sizeof lw);
            lw.prefix = o->levels;
            lw.frame = frame_id;
            memset(&tmp_st, 0, sizeof tmp_st);
            tmp_st.struct_size = sizeof tmp_st;
            st = ec_render_run(a->r, &cam, &set, on_level, &lw, &tmp_st);
            if (lw.failed) {
                fail_msg("writing level image: %s", lw.msg);
                return EXIT_RUNTIME;
            }
            if (st != EC_OK) return render_fail(a, what, st);
            note_onetime(&a->ot, &tmp_st);
        }

        for (k = 0; k < o->repeat; k++) {
            memset(&a->runs[k], 0, sizeof a->runs[k]);
            a->runs[k].struct_size = sizeof a->runs[k];
            st = ec_render_run(a->r, &cam, &set, NULL, NULL, &a->runs[k]);
            if (st != EC_OK) return render_fail(a, what, st);
            note_onetime(&a->ot, &a->runs[k]);
        }
        fr->st = a->runs[median_run(a->runs, o->repeat)];

        rgba = ec_render_output(a->r, o->only == ONLY_ALPHA ? EC_OUT_ALPHA
                                                            : EC_OUT_RGBA);
        z = ec_render_output(a->r, EC_OUT_DEPTH);
        s = ec_render_output(a->r, EC_OUT_SKIP);
        if ((rgba == NULL && o->only != ONLY_DEPTH) ||
            ((o->depth || o->have_compare || o->only == ONLY_DEPTH ||
                              o->out_fmt == FMT_EXR) && z == NULL) ||
            (o->out_fmt == FMT_EXR && s == NULL)) {
            fail_msg("%s: the renderer returned no output buffer", what);
            return EXIT_RUNTIME;
        }

        if (o->out) {
            char *name = make_name(o->out, frame_id, NULL);
            char msg[MSG_SIZE] = "";
            if (name == NULL) {
                fail_msg("out of memory");
                return EXIT_RUNTIME;
            }
            if (o->only == ONLY_ALPHA) {
                st = ec_io_write_png_gray(name, rgba, o->width, o->height,
                                          1.0f, 0.0f, msg, sizeof msg);
                rc = st == EC_OK ? 0 : io_fail("writing", name, st, msg);
            } else if (o->out_fmt == FMT_PNG) {
                st = ec_io_write_png(name, rgba, o->width, o->height, msg,
                                     sizeof msg);
                rc = st == EC_OK ? 0 : io_fail("writing", name, st, msg);
            } else {
                rc = write_exr(name, rgba, z, s, a->planes, o->width,
                               o->height);
            }
            free(name);
            if (rc) return rc;
        }
        if (o->depth) {
            char *name = make_name(o->depth, frame_id, NULL);
            if (name == NULL) {
                fail_msg("out of memory");
                return EXIT_RUNTIME;
            }
            rc = write_depth_png(name, z, o->width, o->height);
            free(name);
            if (rc) return rc;
        }

        if (o->have_compare) {
            const float *rgba2, *z2;
            int32_t m;
            size_t nc = o->only == ONLY_ALPHA ? n1 : o->only == ONLY_DEPTH
                        ? 0 : n4;
            if (nc) memcpy(a->keep_rgba, rgba, nc * sizeof(float));
            memcpy(a->keep_z, z, n1 * sizeof(float));
            for (k = 0; k < o->repeat; k++) {
                memset(&a->runs[k], 0, sizeof a->runs[k]);
                a->runs[k].struct_size = sizeof a->runs[k];
                st = ec_render_run(a->r, &cam, &cmp_set, NULL, NULL,
                                   &a->runs[k]);
                if (st != EC_OK) {
                    char w2[128];
                    snprintf(w2, sizeof w2, "%s with %s", what,
                             ec_method_name(o->compare));
                    return render_fail(a, w2, st);
                }
                note_onetime(&a->ot, &a->runs[k]);
            }
            m = median_run(a->runs, o->repeat);
            fr->has_compare = 1;
            fr->cmp_ms = a->runs[m].ms;
            fr->cmp_prepass_ms = a->runs[m].prepass_ms;
            fr->cmp_samples = a->runs[m].samples;
            rgba2 = ec_render_output(a->r, o->only == ONLY_ALPHA
                                               ? EC_OUT_ALPHA : EC_OUT_RGBA);
            z2 = ec_render_output(a->r, EC_OUT_DEPTH);
            if ((nc && rgba2 == NULL) || z2 == NULL) {
                fail_msg("%s: the renderer returned no output buffer", what);
                return EXIT_RUNTIME;
            }
            fr->rgba_same = nc == 0 || memcmp(a->keep_rgba, rgba2,
                                              nc * sizeof(float)) == 0;
            fr->z_same = memcmp(a->keep_z, z2, n1 * sizeof(float)) == 0;
            identical += fr->rgba_same && fr->z_same;
        }

        if (o->verbose) {
            printf(PROG ": frame %" PRId32 " camera %" PRId32 ": %.3f ms, "
                   "%" PRIu64 " samples, %" PRIu64 " skipped, %" PRId32
                   " levels", f, fr->camera, fr->st.ms, fr->st.samples,
                   fr->st.skipped, fr->st.n_levels);
            if (fr->has_compare)
                printf("; %s %.3f ms (%.2fx), identical: %s",
                       ec_method_name(o->compare), fr->cmp_ms,
                       fr->st.ms > 0.0 ? fr->cmp_ms / fr->st.ms : 0.0,
                       fr->rgba_same && fr->z_same ? "yes" : "no");
            putchar('\n');
        }
        if (progress) {
            /* wall time a frame so far, writing included */
            double spent = now_ms() - t_start, per = spent / (double)(f + 1);
            fprintf(stderr, "\r" PROG ": frame %" PRId32 "/%" PRId32
                    ", %.0f ms a frame, %.0f s left   ", f + 1, n_frames, per,
                    per * (double)(n_frames - f - 1) / 1000.0);
            if (f + 1 == n_frames) fputc('\n', stderr);
            fflush(stderr);
        }
    }

    for (f = 0; f < n_frames; f++) {
        a->tmp[f] = a->fr[f].st.ms;
        mean_samples += (double)a->fr[f].st.samples;
    }
    mean_samples /= (double)n_frames;
    med = median(a->tmp, n_frames, a->tmp2);
    if (o->have_compare) {
        for (f = 0; f < n_frames; f++) a->tmp[f] = a->fr[f].cmp_ms;
        med_cmp = median(a->tmp, n_frames, a->tmp2);
    }

    if (o->stats) {
        FILE *fp = a->stats_fp;
        a->stats_fp = NULL;
        rc = write_stats(fp, o->stats, o, a->fr, n_frames, a->n_cams, load_ms,
                         pyramid_ms, &a->ot, med, med_cmp);
        if (rc) return rc;
    }

    if (!o->quiet) {
        char cnt[32];
        format_count(mean_samples, cnt, sizeof cnt);
        printf(PROG ": %" PRId32 " frame%s %" PRId32 "x%" PRId32
               " %s, gradient %s: median %.1f ms/frame", n_frames,
               n_frames == 1 ? "" : "s", o->width, o->height,
               ec_method_name(o->method), ec_gradient_name(o->gradient), med);
        if (o->have_compare) {
            double ratio = med > 0.0 ? med_cmp / med : 0.0;
            if (o->cmp_gradient >= 0 && o->cmp_gradient != o->gradient)
                printf(" (%s --gradient %s %.1f ms, ",
                       ec_method_name(o->compare),
                       ec_gradient_name(o->cmp_gradient), med_cmp);
            else
                printf(" (%s %.1f ms, ", ec_method_name(o->compare), med_cmp);
            if (ratio >= 1.0 || ratio <= 0.0)
                printf("%.2fx faster)", ratio);
            else
                printf("%.2fx slower)", 1.0 / ratio);
        }
        printf(", samples %s/frame", cnt);
        if (o->method == EC_IDEAL) {
            for (f = 0; f < n_frames; f++) a->tmp[f] = a->fr[f].st.prepass_ms;
            printf(" (untimed pre-pass %.1f ms/frame)",
                   median(a->tmp, n_frames, a->tmp2));
        }
        if (o->method == EC_DISTANCE ||
            (o->have_compare && o->compare == EC_DISTANCE))
            printf(", distance map %.1f ms %.1f MiB", a->ot.distance_ms,
                   (double)a->ot.distance_bytes / 1048576.0);
        if (o->have_compare) {
            if (identical == n_frames)
                printf(", images identical: yes");
            else
                printf(", images identical: no (%" PRId32 " of %" PRId32
                       " frames differ)", n_frames - identical, n_frames);
        }
        putchar('\n');
    }
    if (fflush(stdout) != 0) {
        fail_msg("error writing to stdout");
        return EXIT_RUNTIME;
    }
    return 0;
}

int main(int argc, char **argv)
{
    app a;
    int rc;

    memset(&a, 0, sizeof a);
    options_init(&a.o);
    rc = parse_args(argc, argv, &a.o);
    if (rc == PARSE_HELP) {
        print_usage(stdout);
        return 0;
    }
    if (rc == PARSE_VERSION) {
        uint32_t feat = ec_io_features();
        printf(PROG " %s (png %s, exr %s, gzip %s, dicom %s)\n",
               ec_version_string(), (feat & EC_IO_PNG) ? "on" : "off",
               (feat & EC_IO_EXR) ? "on" : "off",
               (feat & EC_IO_GZIP) ? "on" : "off",
               (feat & EC_IO_DICOM) ? "on" : "off");
        return 0;
    }
    if (rc != PARSE_OK) return rc;

    rc = run(&a);
    app_free(&a);
    return rc;
}
