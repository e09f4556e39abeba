/* SPDX-License-Identifier: MIT */
/*
 * Tests of the optional I/O part: NRRD/raw volume readers (raw, gzip,
 * detached, endianness, flips, malformed headers, mutated files), PNG and
 * EXR writers read back with libpng and OpenEXRCore, and the transfer
 * function / camera path text readers. Tests of parts this build lacks
 * (ec_io_features) are skipped.
 */
#include "ec_test.h"
#include "ec_io.h"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

/* What the test itself can use to write inputs / read outputs back: the
 * build's EC_WITH_* flags when given, else whatever headers exist. */
#if defined(EC_WITH_ZLIB)
#define T_ZLIB EC_WITH_ZLIB
#elif defined(__has_include)
#if __has_include(<zlib.h>)
#define T_ZLIB 1
#endif
#endif
#ifndef T_ZLIB
#define T_ZLIB 0
#endif

#if defined(EC_WITH_PNG)
#define T_PNG EC_WITH_PNG
#elif defined(__has_include)
#if __has_include(<png.h>)
#define T_PNG 1
#endif
#endif
#ifndef T_PNG
#define T_PNG 0
#endif

#if defined(EC_WITH_EXR)
#define T_EXR EC_WITH_EXR
#define T_EXR_INC <openexr.h>
#elif defined(__has_include)
#if __has_include(<openexr.h>)
#define T_EXR 1
#define T_EXR_INC <openexr.h>
#elif __has_include(<OpenEXR/openexr.h>)
#define T_EXR 1
#define T_EXR_INC <OpenEXR/openexr.h>
#endif
#endif
#ifndef T_EXR
#define T_EXR 0
#endif

#if T_ZLIB
#include <zlib.h>
#endif
#if T_PNG
#include <png.h>
#endif
#if T_EXR
#include T_EXR_INC
#endif

static char g_dir[512];
static char g_msg[512];

static void tpath(char *buf, size_t n, const char *name)
{
    snprintf(buf, n, "%s/%s", g_dir, name);
}

static int group_setup(void **state)
{
    const char *tmp = getenv("TMPDIR");
    (void)state;
    if (tmp == NULL || tmp[0] == '\0')
        tmp = "/tmp";
    snprintf(g_dir, sizeof g_dir, "%s/ec_test_io_XXXXXX", tmp);
    return mkdtemp(g_dir) != NULL ? 0 : -1;
}

static int group_teardown(void **state)
{
    DIR *d = opendir(g_dir);
    struct dirent *de;
    (void)state;
    if (d != NULL) {
        while ((de = readdir(d)) != NULL) {
            char p[1024];
            if (strcmp(de->d_name, ".") == 0 || strcmp(de->d_name, "..") == 0)
                continue;
            snprintf(p, sizeof p, "%s/%s", g_dir, de->d_name);
            unlink(p);
        }
        closedir(d);
    }
    rmdir(g_dir);
    return 0;
}

static void write_bytes(const char *path, const void *a, size_t na,
                        const void *b, size_t nb)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    if (na > 0)
        assert_int_equal(fwrite(a, 1, na, f), na);
    if (nb > 0)
        assert_int_equal(fwrite(b, 1, nb, f), nb);
    assert_int_equal(fclose(f), 0);
}

static void write_text(const char *path, const char *text)
{
    write_bytes(path, text, strlen(text), NULL, 0);
}

/* Reads an NRRD expecting failure with status want; checks *out zeroed. */
static void expect_nrrd_fail(const char *path, ec_status want)
{
    ec_io_volume v;
    ec_io_volume zero;
    ec_status st;
    memset(&v, 0x5a, sizeof v);
    memset(&zero, 0, sizeof zero);
    g_msg[0] = '\0';
    st = ec_io_read_nrrd(path, NULL, &v, g_msg, sizeof g_msg);
    if (st != want)
        print_error("%s: status %d, expected %d (%s)\n", path, (int)st,
                    (int)want, g_msg);
    assert_int_equal(st, want);
    assert_true(g_msg[0] != '\0');
    assert_memory_equal(&v, &zero, sizeof v);
}

static void put_be16(unsigned char *p, int v)
{
    p[0] = (unsigned char)(((unsigned)v >> 8) & 0xff);
    p[1] = (unsigned char)((unsigned)v & 0xff);
}

static void put_le16(unsigned char *p, int v)
{
    p[0] = (unsigned char)((unsigned)v & 0xff);
    p[1] = (unsigned char)(((unsigned)v >> 8) & 0xff);
}

static void put_le32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v & 0xff);
    p[1] = (unsigned char)((v >> 8) & 0xff);
    p[2] = (unsigned char)((v >> 16) & 0xff);
    p[3] = (unsigned char)((v >> 24) & 0xff);
}

static void put_be32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)((v >> 24) & 0xff);
    p[1] = (unsigned char)((v >> 16) & 0xff);
    p[2] = (unsigned char)((v >> 8) & 0xff);
    p[3] = (unsigned char)(v & 0xff);
}

static uint32_t float_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    return u;
}

/* ------------------------------------------------------------ features */

static void test_features(void **state)
{
    uint32_t f = ec_io_features();
    (void)state;
    assert_int_equal(f & ~(uint32_t)(EC_IO_PNG | EC_IO_EXR | EC_IO_GZIP |
                                     EC_IO_DICOM),
                     0);
#if defined(EC_WITH_DICOM)
    assert_int_equal((f & EC_IO_DICOM) != 0, EC_WITH_DICOM);
#endif
    if (!(f & EC_IO_DICOM)) {
        /* without GDCM the reader says how to get it */
        ec_io_volume v;
        char msg[256] = "";
        assert_int_equal(ec_io_read_dicom(".", NULL, NULL, &v, msg, sizeof msg),
                         EC_EUNSUPPORTED);
        assert_non_null(strstr(msg, "GDCM"));
    }
}

/* ---------------------------------------------------------------- NRRD */

static void test_nrrd_u8_spacings(void **state)
{
    char p[1024];
    unsigned char data[3 * 4 * 5];
    ec_io_volume v;
    size_t i;
    const char *hdr = "NRRD0004\n"
                      "# a comment\n"
                      "type: uchar\n"
                      "dimension: 3\n"
                      "sizes: 3 4 5\n"
                      "spacings: 0.5 1 2.25\n"
                      "kinds: domain domain domain\n"
                      "content: test volume\n"
                      "encoding: raw\n"
                      "creator:=endocast test\n"
                      "\n";
    (void)state;
    for (i = 0; i < sizeof data; ++i)
        data[i] = (unsigned char)(i * 7 + 1);
    tpath(p, sizeof p, "u8.nrrd");
    write_bytes(p, hdr, strlen(hdr), data, sizeof data);
    assert_int_equal(ec_io_read_nrrd(p, NULL, &v, g_msg, sizeof g_msg), EC_OK);
    assert_int_equal(v.dims[0], 3);
    assert_int_equal(v.dims[1], 4);
    assert_int_equal(v.dims[2], 5);
    assert_int_equal(v.type, EC_U8);
    assert_true(v.spacing[0] == 0.5f && v.spacing[1] == 1.0f &&
                v.spacing[2] == 2.25f);
    assert_true(v.origin[0] == 0.0f && v.origin[1] == 0.0f &&
                v.origin[2] == 0.0f);
    assert_int_equal(v.bytes, sizeof data);
    assert_memory_equal(v.data, data, sizeof data);
    {
        /* the desc a volume upload takes, borrowing or not */
        ec_volume_desc d;
        ec_ctx *ctx = NULL;
        ec_volume *vol = NULL;
        memset(&d, 0x5A, sizeof d);
        ec_io_volume_desc(&v, 1, &d);
        assert_int_equal(d.struct_size, sizeof d);
        assert_int_equal(d.nx, 3);
        assert_int_equal(d.ny, 4);
        assert_int_equal(d.nz, 5);
        assert_int_equal(d.type, EC_U8);
        assert_true(d.spacing[2] == 2.25f && d.origin[0] == 0.0f);
        assert_ptr_equal(d.data, v.data);
        assert_int_equal(d.row_stride, 0);
        assert_int_equal(d.flags, EC_VOLUME_BORROW);
        ec_io_volume_desc(&v, 0, &d);
        assert_int_equal(d.flags, 0);
        assert_int_equal(ec_ctx_create(NULL, &ctx), EC_OK);
        assert_int_equal(ec_volume_create(ctx, &d, &vol), EC_OK);
        ec_volume_destroy(vol);
        ec_ctx_destroy(ctx);
    }
    ec_io_volume_free(&v);
    assert_null(v.data);
    ec_io_volume_free(NULL);
}

static void test_nrrd_be_short_flip(void **state)
{
    enum { NX = 3, NY = 4, NZ = 2 };
    char p[1024];
    unsigned char data[NX * NY * NZ * 2];
    ec_io_volume v;
    int i, j, k;
    const char *hdr =
        "NRRD0005\r\n"
        "type: signed short\r\n"
        "dimension: 3\r\n"
        "space: left-posterior-superior\r\n"
        "sizes: 3 4 2\r\n"
        "space directions: (0.5,0,0) (0, -2, 0) (0,0,3)\r\n"
        "space origin: (10,20,30)\r\n"
        "kinds: space space space\r\n"
        "endian: big\r\n"
        "encoding: raw\r\n"
        "\r\n";
    (void)state;
    for (k = 0; k < NZ; ++k)
        for (j = 0; j < NY; ++j)
            for (i = 0; i < NX; ++i)
                put_be16(data + 2 * (i + NX * (j + NY * k)),
                         1000 * k + 10 * j + i - 1500);
    tpath(p, sizeof p, "be16.nrrd");
    write_bytes(p, hdr, strlen(hdr), data, sizeof data);
    assert_int_equal(ec_io_read_nrrd(p, NULL, &v, g_msg, sizeof g_msg), EC_OK);
    assert_int_equal(v.type, EC_I16);
    assert_int_equal(v.dims[0], NX);
    assert_int_equal(v.dims[1], NY);
    assert_int_equal(v.dims[2], NZ);
    assert_true(v.spacing[0] == 0.5f && v.spacing[1] == 2.0f &&
                v.spacing[2] == 3.0f);
    /* y: 20 + (4-1)*(-2) = 14 */
    assert_true(v.origin[0] == 10.0f && v.origin[1] == 14.0f &&
                v.origin[2] == 30.0f);
    assert_int_equal(v.bytes, sizeof data);
    for (k = 0; k < NZ; ++k)
        for (j = 0; j < NY; ++j)
            for (i = 0; i < NX; ++i) {
                int16_t got;
                memcpy(&got, (const unsigned char *)v.data +
                                 2 * (i + NX * (j + NY * k)),
                       2);
                /* Output row j holds input row NY-1-j: same world y. */
                assert_int_equal(got, 1000 * k + 10 * (NY - 1 - j) + i - 1500);
            }
    ec_io_volume_free(&v);
}

static void test_nrrd_float_flip_all(void **state)
{
    enum { NX = 4, NY = 3, NZ = 5 };
    char p[1024];
    unsigned char data[NX * NY * NZ * 4];
    ec_io_volume v;
    int i, j, k;
    const char *hdr = "NRRD0004\n"
                      "type: float\n"
                      "dimension: 3\n"
                      "sizes: 4 3 5\n"
                      "spacings: -1 2 -0.5\n"
                      "endian: little\n"
                      "encoding: raw\n"
                      "\n";
    (void)state;
    for (k = 0; k < NZ; ++k)
        for (j = 0; j < NY; ++j)
            for (i = 0; i < NX; ++i)
                put_le32(data + 4 * (i + NX * (j + NY * k)),
                         float_bits((float)(100 * k + 10 * j + i) + 0.25f));
    tpath(p, sizeof p, "f32.nrrd");
    write_bytes(p, hdr, strlen(hdr), data, sizeof data);
    assert_int_equal(ec_io_read_nrrd(p, NULL, &v, g_msg, sizeof g_msg), EC_OK);
    assert_int_equal(v.type, EC_F32);
    assert_true(v.spacing[0] == 1.0f && v.spacing[1] == 2.0f &&
                v.spacing[2] == 0.5f);
    assert_true(v.origin[0] == -3.0f && v.origin[1] == 0.0f &&
                v.origin[2] == -2.0f);
    for (k = 0; k < NZ; ++k)
        for (j = 0; j < NY; ++j)
            for (i = 0; i < NX; ++i) {
                float got;
                memcpy(&got, (const unsigned char *)v.data +
                                 4 * (i + NX * (j + NY * k)),
                       4);
                assert_true(got == (float)(100 * (NZ - 1 - k) + 10 * j +
                                           (NX - 1 - i)) +
                                       0.25f);
            }
    ec_io_volume_free(&v);
}

static void test_nrrd_detached(void **state)
{
    enum { NX = 2, NY = 3, NZ = 4 };
    char p[1024], d[1024];
    unsigned char raw[8 + 2 * NX * NY * NZ];
    ec_io_volume v;
    int i;
    const char *hdr = "NRRD0004\n"
                      "type: uint16\n"
                      "dimension: 3\n"
                      "sizes: 2 3 4\n"
                      "endian: little\n"
                      "encoding: raw\n"
                      "space dimension: 3\n"
                      "space directions: (1.5,0,0) (0,1.5,0) (0,0,2)\n"
                      "space origin: (-1, -2.5, 3)\n"
                      "line skip: 1\n"
                      "byte skip: 3\n"
                      "data file: det.raw\n";
    (void)state;
    /* One line to skip, then 3 bytes to skip, then the samples. */
    memcpy(raw, "skip\nABC", 8);
    for (i = 0; i < NX * NY * NZ; ++i)
        put_le16(raw + 8 + 2 * i, 60000 + i);
    tpath(p, sizeof p, "det.nhdr");
    tpath(d, sizeof d, "det.raw");
    write_text(p, hdr);
    write_bytes(d, raw, sizeof raw, NULL, 0);
    assert_int_equal(ec_io_read_nrrd(p, NULL, &v, g_msg, sizeof g_msg), EC_OK);
    assert_int_equal(v.type, EC_U16);
    assert_true(v.spacing[0] == 1.5f && v.spacing[1] == 1.5f &&
                v.spacing[2] == 2.0f);
    assert_true(v.origin[0] == -1.0f && v.origin[1] == -2.5f &&
                v.origin[2] == 3.0f);
    for (i = 0; i < NX * NY * NZ; ++i) {
        uint16_t got;
        memcpy(&got, (const unsigned char *)v.data + 2 * i, 2);
        assert_int_equal(got, 60000 + i);
    }
    ec_io_volume_free(&v);

    /* Data file missing. */
    write_text(p, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
                  "encoding: raw\ndata file: nothere.raw\n");
    expect_nrrd_fail(p, EC_EIO);
    /* Multi-file forms. */
    write_text(p, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
                  "encoding: raw\ndata file: LIST\na.raw\n");
    expect_nrrd_fail(p, EC_EUNSUPPORTED);
    write_text(p, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
                  "encoding: raw\ndata file: s%03d.raw 1 2 1\n");
    expect_nrrd_fail(p, EC_EUNSUPPORTED);
}

static void test_nrrd_int32(void **state)
{
    char p[1024];
    unsigned char data[2 * 2 * 2 * 4];
    ec_io_volume v;
    int i;
    const char *hdr = "NRRD0004\ntype: int\ndimension: 3\nsizes: 2 2 2\n"
                      "endian: big\nencoding: raw\n\n";
    (void)state;
    for (i = 0; i < 8; ++i)
        put_be32(data + 4 * i, (uint32_t)(int32_t)(i * 9000 - 32768));
    tpath(p, sizeof p, "i32.nrrd");
    write_bytes(p, hdr, strlen(hdr), data, sizeof data);
    assert_int_equal(ec_io_read_nrrd(p, NULL, &v, g_msg, sizeof g_msg), EC_OK);
    assert_int_equal(v.type, EC_I16);
    assert_int_equal(v.bytes, 16);
    for (i = 0; i < 8; ++i) {
        int16_t got;
        memcpy(&got, (const unsigned char *)v.data + 2 * i, 2);
        assert_int_equal(got, i * 9000 - 32768);
    }
    ec_io_volume_free(&v);
    /* 40000 does not fit. */
    put_be32(data + 4 * 5, 40000u);
    write_bytes(p, hdr, strlen(hdr), data, sizeof data);
    expect_nrrd_fail(p, EC_EUNSUPPORTED);
}

#if T_ZLIB
static void write_gzip_nrrd(const char *path, const char *hdr,
                            const void *data, size_t n)
{
    gzFile gz;
    write_text(path, hdr);
    gz = gzopen(path, "ab");
    assert_non_null(gz);
    assert_int_equal(gzwrite(gz, data, (unsigned)n), (int)n);
    assert_int_equal(gzclose(gz), Z_OK);
}
#endif

static void test_nrrd_gzip(void **state)
{
#if T_ZLIB
    enum { NX = 40, NY = 30, NZ = 20 };
    char p[1024], d[1024];
    static uint16_t vals[NX * NY * NZ];
    static unsigned char le[NX * NY * NZ * 2];
    static unsigned char comp[NX * NY * NZ * 3 + 64];
    uLongf clen = sizeof comp;
    ec_io_volume v;
    size_t i;
    const char *hdr = "NRRD0004\ntype: ushort\ndimension: 3\n"
                      "sizes: 40 30 20\nendian: little\nencoding: gzip\n"
                      "spacings: 1 1 1\n\n";
    (void)state;
    if (!(ec_io_features() & EC_IO_GZIP)) {
        tpath(p, sizeof p, "gz_nozlib.nrrd");
        write_text(p, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
                      "encoding: gzip\n\nxxxxxxxx");
        expect_nrrd_fail(p, EC_EUNSUPPORTED);
        skip();
    }
    for (i = 0; i < (size_t)NX * NY * NZ; ++i) {
        vals[i] = (uint16_t)((i * 2654435761u) >> 16);
        if (i % 7 < 3)
            vals[i] = (uint16_t)(i / 100); /* some compressible runs */
        put_le16(le + 2 * i, vals[i]);
    }
    tpath(p, sizeof p, "gz.nrrd");
    write_gzip_nrrd(p, hdr, le, sizeof le);
    assert_int_equal(ec_io_read_nrrd(p, NULL, &v, g_msg, sizeof g_msg), EC_OK);
    assert_int_equal(v.type, EC_U16);
    assert_int_equal(v.bytes, sizeof le);
    assert_memory_equal(v.data, vals, sizeof vals);
    ec_io_volume_free(&v);

    /* Detached, zlib-wrapped (compress()), with a byte skip that applies to
     * the decompressed stream. */
    {
        static unsigned char withskip[5 + NX * NY * NZ * 2];
        memcpy(withskip, "12345", 5);
        memcpy(withskip + 5, le, sizeof le);
        assert_int_equal(compress(comp, &clen, withskip, sizeof withskip),
                         Z_OK);
        tpath(p, sizeof p, "gzdet.nhdr");
        tpath(d, sizeof d, "gzdet.raw.gz");
        write_text(p, "NRRD0004\ntype: uint16_t\ndimension: 3\n"
                      "sizes: 40 30 20\nendian: little\nencoding: gz\n"
                      "byte skip: 5\ndata file: gzdet.raw.gz\n\n");
        write_bytes(d, comp, clen, NULL, 0);
        assert_int_equal(ec_io_read_nrrd(p, NULL, &v, g_msg, sizeof g_msg), EC_OK);
        assert_memory_equal(v.data, vals, sizeof vals);
        ec_io_volume_free(&v);

        /* Truncated compressed stream. */
        write_bytes(d, comp, clen / 2, NULL, 0);
        expect_nrrd_fail(p, EC_EFORMAT);
        /* Corrupt compressed stream. */
        memset(comp + 10, 0xff, 64);
        write_bytes(d, comp, clen, NULL, 0);
        expect_nrrd_fail(p, EC_EFORMAT);
    }

    /* Gzip data shorter than the header says. */
    tpath(p, sizeof p, "gzshort.nrrd");
    write_gzip_nrrd(p,
                    "NRRD0004\ntype: ushort\ndimension: 3\n"
                    "sizes: 40 30 21\nendian: little\nencoding: gzip\n\n",
                    le, sizeof le);
    expect_nrrd_fail(p, EC_EFORMAT);
#else
    (void)state;
    skip();
#endif
}

static void test_nrrd_errors(void **state)
{
    char p[1024];
    char *big;
    size_t i;
    unsigned char eight[8] = {0};
    static const struct {
        const char *hdr;
        ec_status want;
    } cases[] = {
        {"NRRD0004\ntype: uchar\ndimension: 3\nencoding: raw\n\n",
         EC_EFORMAT}, /* missing sizes */
        {"NRRD0004\ntype: pixel\ndimension: 3\nsizes: 2 2 2\n"
         "encoding: raw\n\n",
         EC_EFORMAT}, /* bad type */
        {"NRRD0004\ntype: double\ndimension: 3\nsizes: 2 2 2\n"
         "endian: little\nencoding: raw\n\n",
         EC_EUNSUPPORTED},
        {"NRRD0004\ntype: uchar\ndimension: 2\nsizes: 2 2\n"
         "encoding: raw\n\n",
         EC_EUNSUPPORTED}, /* dimension 2 */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "space directions: (1,0.5,0) (0,1,0) (0,0,1)\nencoding: raw\n\n",
         EC_EUNSUPPORTED}, /* oblique */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "space directions: (0,1,0) (1,0,0) (0,0,1)\nencoding: raw\n\n",
         EC_EUNSUPPORTED}, /* permuted */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "space directions: (1,0,0) (0,1,0)\nencoding: raw\n\n",
         EC_EFORMAT}, /* two directions */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "space directions: (1,0,0) (0,1,0) (0,0,1\nencoding: raw\n\n",
         EC_EFORMAT},
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "space directions: (1,0,0) (0,0,0) (0,0,1)\nencoding: raw\n\n",
         EC_EFORMAT}, /* zero direction */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 x 2\n"
         "encoding: raw\n\n",
         EC_EFORMAT}, /* garbage number */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 99999999999999999999"
         "\nencoding: raw\n\n",
         EC_EFORMAT},
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 1 2\n"
         "encoding: raw\n\n",
         EC_EFORMAT}, /* size 1 */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2 2\n"
         "encoding: raw\n\n",
         EC_EFORMAT},
        {"NRRD0004\ntype: uchar\ndimension: three\nsizes: 2 2 2\n"
         "encoding: raw\n\n",
         EC_EFORMAT},
        {"NRRD0004\ntype: ushort\ndimension: 3\nsizes: 2 2 2\n"
         "encoding: raw\n\n",
         EC_EFORMAT}, /* no endian */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n\n",
         EC_EFORMAT}, /* no encoding */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "encoding: ascii\n\n",
         EC_EUNSUPPORTED},
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "encoding: lzw\n\n",
         EC_EFORMAT},
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "endian: middle\nencoding: raw\n\n",
         EC_EFORMAT},
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "spacings: 1 0 1\nencoding: raw\n\n",
         EC_EFORMAT},
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "spacings: 1 1\nencoding: raw\n\n",
         EC_EFORMAT},
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "space origin: (1,2)\nencoding: raw\n\n",
         EC_EUNSUPPORTED},
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "space origin: (1,2,nan)\nencoding: raw\n\n",
         EC_EFORMAT},
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "byte skip: -2\nencoding: raw\n\n",
         EC_EFORMAT},
        {"NRRD0004\ntype: uchar\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "encoding: raw\n\n",
         EC_EFORMAT}, /* duplicate */
        {"NRRD0004\ntype uchar\ndimension: 3\nsizes: 2 2 2\n"
         "encoding: raw\n\n",
         EC_EFORMAT}, /* no colon */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "encoding: raw\n",
         EC_EFORMAT}, /* no blank line, no data file */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "encoding: raw\n\nabc",
         EC_EFORMAT}, /* truncated data */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "encoding: raw\nline skip: 3\n\nab\ncd\n",
         EC_EFORMAT}, /* data end in line skip */
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "encoding: raw\nbyte skip: 100\n\n12345678",
         EC_EFORMAT}, /* data end in byte skip */
        {"NRRD0004\ntype: uchar\ndimension: 3\n"
         "sizes: 100000 100000 1000\nencoding: raw\n\nab",
         EC_EOVERFLOW}, /* huge claim: above the default limits */
        {"NRRD0004\ntype: uchar\ndimension: 3\n"
         "sizes: 16384 16384 2\nencoding: raw\n\nab",
         EC_EFORMAT}, /* within the limits, over a tiny file */
        {"NRRD0004\ntype: uchar\ndimension: 3\nspace dimension: 2\n"
         "sizes: 2 2 2\nencoding: raw\n\n12345678",
         EC_EUNSUPPORTED},
        {"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
         "space directions: none (0,1,0) (0,0,1)\nencoding: raw\n\n",
         EC_EUNSUPPORTED},
        {"NRRD9\ntype: uchar\n\n", EC_EFORMAT},
        {"P5\n2 2\n255\n", EC_EFORMAT},
        {"", EC_EFORMAT},
    };
    (void)state;
    tpath(p, sizeof p, "bad.nrrd");
    for (i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        write_text(p, cases[i].hdr);
        expect_nrrd_fail(p, cases[i].want);
    }

    /* The size arithmetic overflows size_t on 32-bit, not on 64-bit: either
     * way it fails cleanly. */
    write_text(p, "NRRD0004\ntype: float\ndimension: 3\nendian: little\n"
                  "sizes: 2147483647 2147483647 2147483647\n"
                  "encoding: raw\n\n");
    {
        ec_io_volume v;
        ec_status st = ec_io_read_nrrd(p, NULL, &v, g_msg, sizeof g_msg);
        assert_true(st == EC_EOVERFLOW || st == EC_EFORMAT);
        assert_null(v.data);
    }

    /* A 100 kB header line. */
    big = (char *)malloc(100040);
    assert_non_null(big);
    strcpy(big, "NRRD0004\ncontent: ");
    i = strlen(big);
    memset(big + i, 'x', 100000);
    strcpy(big + i + 100000, "\n\n");
    write_text(p, big);
    free(big);
    expect_nrrd_fail(p, EC_EFORMAT);

    /* NUL inside the header. */
    write_bytes(p, "NRRD0004\ntype: uc\0har\n\n", 23, eight, 8);
    expect_nrrd_fail(p, EC_EFORMAT);

    /* Missing file, NULL arguments. */
    tpath(p, sizeof p, "does-not-exist.nrrd");
    expect_nrrd_fail(p, EC_EIO);
    {
        ec_io_volume v;
        assert_int_equal(ec_io_read_nrrd(NULL, NULL, &v, NULL, 0), EC_EINVAL);
        assert_int_equal(ec_io_read_nrrd(p, NULL, NULL, g_msg, sizeof g_msg),
                         EC_EINVAL);
    }

    /* Byte skip -1: the data are the last bytes of the file. */
    tpath(p, sizeof p, "tail.nrrd");
    {
        const char *hdr = "NRRD0004\ntype: uchar\ndimension: 3\n"
                          "sizes: 2 2 2\nencoding: raw\nbyte skip: -1\n\n";
        unsigned char tail[12] = {9, 9, 9, 9, 1, 2, 3, 4, 5, 6, 7, 8};
        ec_io_volume v;
        write_bytes(p, hdr, strlen(hdr), tail, sizeof tail);
        assert_int_equal(ec_io_read_nrrd(p, NULL, &v, g_msg, sizeof g_msg), EC_OK);
        assert_memory_equal(v.data, tail + 4, 8);
        ec_io_volume_free(&v);
    }
}

/* Mutated and truncated copies of a valid file never crash and either
 * read or fail with a zeroed volume. */
static void test_nrrd_fuzz(void **state)
{
    char p[1024];
    char base[1024];
    size_t len, cut, it;
    uint32_t rng = 12345u;
    unsigned char data[3 * 3 * 3 * 2];
    int ok = 0, fail = 0;
    (void)state;
    for (it = 0; it < sizeof data; ++it)
        data[it] = (unsigned char)it;
    snprintf(base, sizeof base,
             "NRRD0004\ntype: short\ndimension: 3\nsizes: 3 3 3\n"
             "space directions: (1,0,0) (0,-1,0) (0,0,-2)\n"
             "space origin: (1,2,3)\nendian: big\nencoding: raw\n\n");
    len = strlen(base);
    memcpy(base + len, data, sizeof data);
    len += sizeof data;
    tpath(p, sizeof p, "fuzz.nrrd");

    for (cut = 0; cut <= len; ++cut) {
        ec_io_volume v;
        ec_status st;
        write_bytes(p, base, cut, NULL, 0);
        st = ec_io_read_nrrd(p, NULL, &v, g_msg, sizeof g_msg);
        if (st == EC_OK) {
            assert_int_equal(cut, len);
            ec_io_volume_free(&v);
        } else {
            assert_null(v.data);
        }
    }
    for (it = 0; it < 3000; ++it) {
        char m[1024];
        ec_io_volume v;
        ec_status st;
        int k, nmut;
        memcpy(m, base, len);
        rng = rng * 1664525u + 1013904223u;
        nmut = 1 + (int)((rng >> 24) % 4);
        for (k = 0; k < nmut; ++k) {
            size_t at;
            rng = rng * 1664525u + 1013904223u;
            at = (size_t)(rng >> 8) % (len - sizeof data);
            rng = rng * 1664525u + 1013904223u;
            switch ((rng >> 28) % 4) {
            case 0: m[at] = (char)(rng >> 16); break;
            case 1: m[at] = "0123456789-.,() :\n#e"[(rng >> 12) % 20]; break;
            case 2: m[at] = '\n'; break;
            default: m[at] = (char)(m[at] ^ (1 << ((rng >> 8) % 8))); break;
            }
        }
        write_bytes(p, m, len, NULL, 0);
        st = ec_io_read_nrrd(p, NULL, &v, g_msg, sizeof g_msg);
        if (st == EC_OK) {
            size_t nvox = (size_t)v.dims[0] * (size_t)v.dims[1] *
                          (size_t)v.dims[2];
            assert_non_null(v.data);
            assert_true(v.bytes == nvox || v.bytes == 2 * nvox ||
                        v.bytes == 4 * nvox);
            assert_true(v.spacing[0] > 0 && v.spacing[1] > 0 &&
                        v.spacing[2] > 0);
            ok++;
            ec_io_volume_free(&v);
        } else {
            assert_null(v.data);
            assert_int_equal(v.bytes, 0);
            fail++;
        }
    }
    assert_true(ok > 0 && fail > 0);
}

static void test_raw(void **state)
{
    char p[1024];
    unsigned char data[2 * 3 * 4 * 2];
    const int32_t dims[3] = {2, 3, 4};
    const float sp[3] = {0.5f, 0.75f, 1.25f};
    ec_io_volume v;
    int i;
    (void)state;
    for (i = 0; i < 24; ++i)
        put_le16(data + 2 * i, i * 1000 - 12000);
    tpath(p, sizeof p, "vol.raw");
    write_bytes(p, data, sizeof data, NULL, 0);
    assert_int_equal(ec_io_read_raw(p, NULL, dims, EC_I16, sp, &v, g_msg,
                                    sizeof g_msg),
                     EC_OK);
    assert_int_equal(v.type, EC_I16);
    assert_int_equal(v.dims[0], 2);
    assert_int_equal(v.dims[2], 4);
    assert_true(v.spacing[0] == 0.5f && v.spacing[1] == 0.75f &&
                v.spacing[2] == 1.25f);
    assert_true(v.origin[0] == 0.0f && v.origin[1] == 0.0f &&
                v.origin[2] == 0.0f);
    assert_int_equal(v.bytes, sizeof data);
    for (i = 0; i < 24; ++i) {
        int16_t got;
        memcpy(&got, (const unsigned char *)v.data + 2 * i, 2);
        assert_int_equal(got, i * 1000 - 12000);
    }
    ec_io_volume_free(&v);

    /* Shorter and longer files. */
    write_bytes(p, data, sizeof data - 1, NULL, 0);
    assert_int_equal(ec_io_read_raw(p, NULL, dims, EC_I16, sp, &v, g_msg,
                                    sizeof g_msg),
                     EC_EFORMAT);
    assert_null(v.data);
    write_bytes(p, data, sizeof data, "x", 1);
    assert_int_equal(ec_io_read_raw(p, NULL, dims, EC_I16, sp, &v, g_msg,
                                    sizeof g_msg),
                     EC_EFORMAT);
    /* Same bytes as u8 of 48 voxels. */
    {
        const int32_t d8[3] = {4, 3, 4};
        write_bytes(p, data, sizeof data, NULL, 0);
        assert_int_equal(ec_io_read_raw(p, NULL, d8, EC_U8, sp, &v, g_msg,
                                        sizeof g_msg),
                         EC_OK);
        assert_memory_equal(v.data, data, sizeof data);
        ec_io_volume_free(&v);
    }
    {
        const int32_t bad[3] = {2, 1, 4};
        assert_int_equal(ec_io_read_raw(p, NULL, bad, EC_I16, sp, &v, g_msg,
                                        sizeof g_msg),
                         EC_EINVAL);
        assert_int_equal(ec_io_read_raw(p, NULL, dims, 99, sp, &v, g_msg,
                                        sizeof g_msg),
                         EC_EINVAL);
    }
    tpath(p, sizeof p, "missing.raw");
    assert_int_equal(ec_io_read_raw(p, NULL, dims, EC_I16, sp, &v, g_msg,
                                    sizeof g_msg),
                     EC_EIO);
}

/* ----------------------------------------------------------------- PNG */

#if T_PNG
static unsigned char ref_u8(float v)
{
    if (!(v > 0.0f))
        return 0;
    if (v >= 1.0f)
        return 255;
    return (unsigned char)round((double)v * 255.0);
}
#endif

static void test_png(void **state)
{
    enum { W = 5, H = 3 };
    char p[1024];
    float rgba[W * H * 4];
    float plane[W * H];
    int i;
    (void)state;
    for (i = 0; i < W * H * 4; ++i)
        rgba[i] = (float)i / (W * H * 4 - 1) * 1.4f - 0.2f;
    rgba[0] = NAN;
    rgba[1] = INFINITY;
    rgba[2] = -INFINITY;
    rgba[3] = 0.5f;        /* 127.5 -> 128 */
    rgba[4] = 0.5f / 255;  /* 0.5 -> 1 */
    rgba[5] = 1.0f;
    rgba[6] = 0.0f;
    rgba[7] = 0.75f;       /* 191.25 -> 191 */
    for (i = 0; i < W * H; ++i)
        plane[i] = 10.0f + (float)i;
    plane[0] = INFINITY;
    plane[1] = NAN;
    plane[2] = 5.0f;  /* below lo: white */
    plane[3] = 40.0f; /* above hi: black */
    tpath(p, sizeof p, "img.png");
    if (!(ec_io_features() & EC_IO_PNG)) {
        assert_int_equal(ec_io_write_png(p, rgba, W, H, g_msg, sizeof g_msg),
                         EC_EUNSUPPORTED);
        assert_non_null(strstr(g_msg, "PNG"));
        assert_int_equal(ec_io_write_png_gray(p, plane, W, H, 0.0f, 1.0f,
                                              g_msg, sizeof g_msg),
                         EC_EUNSUPPORTED);
        skip();
    }

    assert_int_equal(ec_io_write_png(p, rgba, W, H, g_msg, sizeof g_msg),
                     EC_OK);
#if T_PNG
    {
        png_image img;
        unsigned char buf[W * H * 4];
        memset(&img, 0, sizeof img);
        img.version = PNG_IMAGE_VERSION;
        assert_true(png_image_begin_read_from_file(&img, p) != 0);
        assert_int_equal(img.width, W);
        assert_int_equal(img.height, H);
        assert_int_equal(img.format, PNG_FORMAT_RGBA);
        img.format = PNG_FORMAT_RGBA;
        assert_true(png_image_finish_read(&img, NULL, buf, 0, NULL) != 0);
        for (i = 0; i < W * H * 4; ++i)
            assert_int_equal(buf[i], ref_u8(rgba[i]));
        assert_int_equal(buf[0], 0);
        assert_int_equal(buf[1], 255);
        assert_int_equal(buf[3], 128);
        assert_int_equal(buf[4], 1);
        assert_int_equal(buf[7], 191);
    }
#endif
    tpath(p, sizeof p, "depth.png");
    assert_int_equal(ec_io_write_png_gray(p, plane, W, H, 10.0f, 24.0f,
                                          g_msg, sizeof g_msg),
                     EC_OK);
#if T_PNG
    {
        png_image img;
        unsigned char buf[W * H];
        memset(&img, 0, sizeof img);
        img.version = PNG_IMAGE_VERSION;
        assert_true(png_image_begin_read_from_file(&img, p) != 0);
        assert_int_equal(img.width, W);
        assert_int_equal(img.height, H);
        assert_int_equal(img.format, PNG_FORMAT_GRAY);
        assert_true(png_image_finish_read(&img, NULL, buf, 0, NULL) != 0);
        assert_int_equal(buf[0], 0);   /* inf */
        assert_int_equal(buf[1], 0);   /* NaN */
        assert_int_equal(buf[2], 255); /* below lo */
        assert_int_equal(buf[3], 0);   /* above hi */
        for (i = 4; i < W * H; ++i) {
            double t = ((double)plane[i] - 10.0) / 14.0;
            if (t > 1.0)
                t = 1.0;
            assert_int_equal(buf[i], (int)round(255.0 * (1.0 - t)));
        }
        assert_int_equal(buf[14], 0); /* 24 == hi */
    }
#endif
    /* lo == hi. */
    assert_int_equal(ec_io_write_png_gray(p, plane, W, H, 12.0f, 12.0f,
                                          g_msg, sizeof g_msg),
                     EC_OK);
    /* Errors. */
    assert_int_equal(ec_io_write_png(p, rgba, 0, H, g_msg, sizeof g_msg),
                     EC_EINVAL);
    assert_int_equal(ec_io_write_png(p, NULL, W, H, g_msg, sizeof g_msg),
                     EC_EINVAL);
    assert_int_equal(ec_io_write_png(NULL, rgba, W, H, NULL, 0), EC_EINVAL);
    assert_int_equal(ec_io_write_png_gray(p, plane, W, H, NAN, 1.0f, g_msg,
                                          sizeof g_msg),
                     EC_ENONFINITE);
    /* A device that refuses every write. */
    {
        FILE *f = fopen("/dev/full", "wb");
        if (f != NULL) {
            fclose(f);
            g_msg[0] = '\0';
            assert_int_equal(ec_io_write_png("/dev/full", rgba, W, H, g_msg,
                                             sizeof g_msg),
                             EC_EIO);
            assert_true(g_msg[0] != '\0');
        }
    }
    tpath(p, sizeof p, "no-such-dir/img.png");
    g_msg[0] = '\0';
    assert_int_equal(ec_io_write_png(p, rgba, W, H, g_msg, sizeof g_msg),
                     EC_EIO);
    assert_true(g_msg[0] != '\0');
}

/* ----------------------------------------------------------------- EXR */

#if T_EXR
static void exr_quiet(exr_const_context_t c, exr_result_t r, const char *m)
{
    (void)c;
    (void)r;
    (void)m;
}
#endif

static void test_exr(void **state)
{
    enum { W = 7, H = 37, NC = 6 };
    char p[1024];
    static float planes[NC][W * H];
    const char *names[NC + 1] = {"R", "G", "B", "A", "Z", "S", "unused"};
    const float *pp[NC + 1];
    int c, i;
    (void)state;
    for (c = 0; c < NC; ++c) {
        for (i = 0; i < W * H; ++i)
            planes[c][i] = (float)(c * 1000 + i) * 0.125f - 3.0f;
        pp[c] = planes[c];
    }
    pp[NC] = NULL; /* skipped */
    planes[4][0] = INFINITY;
    planes[4][W * H - 1] = INFINITY;
    planes[5][3] = -0.0f;
    planes[0][5] = 1e-30f;
    tpath(p, sizeof p, "img.exr");
    if (!(ec_io_features() & EC_IO_EXR)) {
        assert_int_equal(ec_io_write_exr(p, W, H, NC + 1, names, pp, g_msg,
                                         sizeof g_msg),
                         EC_EUNSUPPORTED);
        assert_non_null(strstr(g_msg, "EXR"));
        skip();
    }
    g_msg[0] = '\0';
    if (ec_io_write_exr(p, W, H, NC + 1, names, pp, g_msg, sizeof g_msg) !=
        EC_OK)
        print_error("%s\n", g_msg);
    assert_int_equal(ec_io_write_exr(p, W, H, NC + 1, names, pp, g_msg,
                                     sizeof g_msg),
                     EC_OK);
#if T_EXR
    {
        exr_context_initializer_t ini = EXR_DEFAULT_CONTEXT_INITIALIZER;
        exr_context_t rc = NULL;
        const exr_attr_chlist_t *cl = NULL;
        exr_attr_box2i_t dw;
        exr_storage_t storage;
        exr_compression_t comp;
        int nparts = 0;
        int32_t lpc = 0;
        int y;
        static float got[NC][W * H];
        const char *sorted[NC] = {"A", "B", "G", "R", "S", "Z"};
        const int src_of_sorted[NC] = {3, 2, 1, 0, 5, 4};

        ini.error_handler_fn = exr_quiet;
        assert_int_equal(exr_start_read(&rc, p, &ini), EXR_ERR_SUCCESS);
        assert_int_equal(exr_get_count(rc, &nparts), EXR_ERR_SUCCESS);
        assert_int_equal(nparts, 1);
        assert_int_equal(exr_get_storage(rc, 0, &storage), EXR_ERR_SUCCESS);
        assert_int_equal(storage, EXR_STORAGE_SCANLINE);
        assert_int_equal(exr_get_compression(rc, 0, &comp), EXR_ERR_SUCCESS);
        assert_int_equal(comp, EXR_COMPRESSION_ZIP);
        assert_int_equal(exr_get_data_window(rc, 0, &dw), EXR_ERR_SUCCESS);
        assert_int_equal(dw.min.x, 0);
        assert_int_equal(dw.min.y, 0);
        assert_int_equal(dw.max.x, W - 1);
        assert_int_equal(dw.max.y, H - 1);
        assert_int_equal(exr_get_channels(rc, 0, &cl), EXR_ERR_SUCCESS);
        assert_int_equal(cl->num_channels, NC);
        for (c = 0; c < NC; ++c) {
            assert_string_equal(cl->entries[c].name.str, sorted[c]);
            assert_int_equal(cl->entries[c].pixel_type, EXR_PIXEL_FLOAT);
            assert_int_equal(cl->entries[c].x_sampling, 1);
            assert_int_equal(cl->entries[c].y_sampling, 1);
        }
        assert_int_equal(exr_get_scanlines_per_chunk(rc, 0, &lpc),
                         EXR_ERR_SUCCESS);
        assert_true(lpc >= 1);
        memset(got, 0xee, sizeof got);
        for (y = dw.min.y; y <= dw.max.y; y += lpc) {
            exr_chunk_info_t ci;
            exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
            assert_int_equal(exr_read_scanline_chunk_info(rc, 0, y, &ci),
                             EXR_ERR_SUCCESS);
            assert_int_equal(exr_decoding_initialize(rc, 0, &ci, &dec),
                             EXR_ERR_SUCCESS);
            assert_int_equal(dec.channel_count, NC);
            for (c = 0; c < dec.channel_count; ++c) {
                int k, dst = -1;
                for (k = 0; k < NC; ++k)
                    if (strcmp(dec.channels[c].channel_name, sorted[k]) == 0)
                        dst = src_of_sorted[k];
                assert_true(dst >= 0);
                dec.channels[c].decode_to_ptr =
                    (uint8_t *)(got[dst] + (size_t)ci.start_y * W);
                dec.channels[c].user_pixel_stride = 4;
                dec.channels[c].user_line_stride = 4 * W;
                dec.channels[c].user_bytes_per_element = 4;
                dec.channels[c].user_data_type = EXR_PIXEL_FLOAT;
            }
            assert_int_equal(
                exr_decoding_choose_default_routines(rc, 0, &dec),
                EXR_ERR_SUCCESS);
            assert_int_equal(exr_decoding_run(rc, 0, &dec), EXR_ERR_SUCCESS);
            assert_int_equal(exr_decoding_destroy(rc, &dec), EXR_ERR_SUCCESS);
        }
        assert_int_equal(exr_finish(&rc), EXR_ERR_SUCCESS);
        for (c = 0; c < NC; ++c)
            for (i = 0; i < W * H; ++i)
                assert_int_equal(float_bits(got[c][i]),
                                 float_bits(planes[c][i]));
    }
#endif
    /* A single row and a single column. */
    assert_int_equal(ec_io_write_exr(p, W, 1, 1, names, pp, g_msg,
                                     sizeof g_msg),
                     EC_OK);
    assert_int_equal(ec_io_write_exr(p, 1, H, 1, names, pp, g_msg,
                                     sizeof g_msg),
                     EC_OK);
    /* Errors. */
    {
        const char *dup[2] = {"Z", "Z"};
        const char *noname[2] = {"Z", NULL};
        const float *none[1] = {NULL};
        assert_int_equal(ec_io_write_exr(p, W, H, 2, dup, pp, g_msg,
                                         sizeof g_msg),
                         EC_EINVAL);
        assert_int_equal(ec_io_write_exr(p, W, H, 2, noname, pp, g_msg,
                                         sizeof g_msg),
                         EC_EINVAL);
        assert_int_equal(ec_io_write_exr(p, W, H, 1, names, none, g_msg,
                                         sizeof g_msg),
                         EC_EINVAL);
        assert_int_equal(ec_io_write_exr(p, 0, H, 1, names, pp, g_msg,
                                         sizeof g_msg),
                         EC_EINVAL);
        assert_int_equal(ec_io_write_exr(p, W, H, 0, names, pp, NULL, 0),
                         EC_EINVAL);
    }
    {
        FILE *f = fopen("/dev/full", "wb");
        if (f != NULL) {
            fclose(f);
            g_msg[0] = '\0';
            assert_int_equal(ec_io_write_exr("/dev/full", W, H, NC, names,
                                             pp, g_msg, sizeof g_msg),
                             EC_EIO);
            assert_true(g_msg[0] != '\0');
        }
    }
    tpath(p, sizeof p, "no-such-dir/img.exr");
    g_msg[0] = '\0';
    assert_int_equal(ec_io_write_exr(p, W, H, NC, names, pp, g_msg,
                                     sizeof g_msg),
                     EC_EIO);
    assert_true(g_msg[0] != '\0');
}

/* ------------------------------------------------------------- TF/path */

static void test_tf(void **state)
{
    char p[1024];
    float *nodes = NULL;
    int32_t n = -1;
    (void)state;
    tpath(p, sizeof p, "tf.txt");
    write_text(p, "# value r g b a\n"
                  "\n"
                  "-1000  0 0 0 0\n"
                  "  100\t1 0.5 0.25 0.1   # soft tissue\r\n"
                  "#\n"
                  "3000 1 1 1 1e0\n");
    assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_OK);
    assert_int_equal(n, 3);
    assert_non_null(nodes);
    assert_true(nodes[0] == -1000.0f && nodes[4] == 0.0f);
    assert_true(nodes[5] == 100.0f && nodes[6] == 1.0f &&
                nodes[7] == 0.5f && nodes[8] == 0.25f && nodes[9] == 0.1f);
    assert_true(nodes[10] == 3000.0f && nodes[14] == 1.0f);
    ec_io_free(NULL, nodes);
    ec_io_free(NULL, NULL);

    /* Unsorted: the message names line 4. */
    write_text(p, "# c\n0 0 0 0 0\n10 1 1 1 1\n5 1 1 1 1\n");
    g_msg[0] = '\0';
    nodes = (float *)1;
    assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EFORMAT);
    assert_null(nodes);
    assert_int_equal(n, 0);
    assert_non_null(strstr(g_msg, ":4:"));
    /* Equal values. */
    write_text(p, "0 0 0 0 0\n0 1 1 1 1\n");
    assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EFORMAT);
    assert_non_null(strstr(g_msg, ":2:"));
    /* Too few nodes. */
    write_text(p, "# only one\n0 0 0 0 0\n\n");
    assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EFORMAT);
    write_text(p, "");
    assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EFORMAT);
    /* Wrong number of fields, garbage, non-finite. */
    write_text(p, "0 0 0 0 0\n1 1 1 1\n");
    assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EFORMAT);
    assert_non_null(strstr(g_msg, ":2:"));
    write_text(p, "0 0 0 0 0\n1 1 1 1 1 1\n");
    assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EFORMAT);
    write_text(p, "0 0 0 0 0\n1 1 1x 1 1\n");
    assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EFORMAT);
    write_text(p, "0 0 0 0 0\n1 1 nan 1 1\n");
    assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EFORMAT);
    write_text(p, "0 0 0 0 0\ninf 1 1 1 1\n");
    assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EFORMAT);
    write_text(p, "0 0 0 0 0\n1e39 1 1 1 1\n");
    assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EFORMAT);
    /* Many nodes (buffer growth). */
    {
        FILE *f = fopen(p, "wb");
        int i;
        assert_non_null(f);
        for (i = 0; i < 1000; ++i)
            fprintf(f, "%d 0.5 0.5 0.5 0.01\n", i);
        fclose(f);
        assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                         EC_OK);
        assert_int_equal(n, 1000);
        assert_true(nodes[5 * 999] == 999.0f);
        ec_io_free(NULL, nodes);
    }
    tpath(p, sizeof p, "missing-tf.txt");
    assert_int_equal(ec_io_read_tf(p, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EIO);
    assert_int_equal(ec_io_read_tf(NULL, NULL, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EINVAL);
    assert_int_equal(ec_io_read_tf(p, NULL, NULL, &n, NULL, 0), EC_EINVAL);
}

static void test_path(void **state)
{
    char p[1024];
    float *cams = NULL;
    int32_t n = -1;
    (void)state;
    tpath(p, sizeof p, "path.txt");
    write_text(p, "# x y z dx dy dz ux uy uz\n"
                  "1 2 3  0 0 1  0 1 0\n"
                  "\n"
                  "4.5 -2 3e1 1 0 0 0 0 1 # second\n");
    assert_int_equal(ec_io_read_path(p, NULL, &cams, &n, g_msg, sizeof g_msg),
                     EC_OK);
    assert_int_equal(n, 2);
    assert_true(cams[0] == 1.0f && cams[2] == 3.0f && cams[5] == 1.0f &&
                cams[7] == 1.0f);
    assert_true(cams[9] == 4.5f && cams[10] == -2.0f && cams[11] == 30.0f &&
                cams[17] == 1.0f);
    ec_io_free(NULL, cams);

    /* One camera is enough; zero is not. */
    write_text(p, "0 0 0 0 0 1 0 1 0\n");
    assert_int_equal(ec_io_read_path(p, NULL, &cams, &n, g_msg, sizeof g_msg),
                     EC_OK);
    assert_int_equal(n, 1);
    ec_io_free(NULL, cams);
    write_text(p, "# nothing\n\n");
    assert_int_equal(ec_io_read_path(p, NULL, &cams, &n, g_msg, sizeof g_msg),
                     EC_EFORMAT);
    assert_null(cams);
    write_text(p, "0 0 0 0 0 1 0 1 0\n0 0 0 0 0 1 0 1\n");
    assert_int_equal(ec_io_read_path(p, NULL, &cams, &n, g_msg, sizeof g_msg),
                     EC_EFORMAT);
    assert_non_null(strstr(g_msg, ":2:"));
    /* A line longer than the limit. */
    {
        FILE *f = fopen(p, "wb");
        int i;
        assert_non_null(f);
        fputs("0 0 0 0 0 1 0 1 0 ", f);
        for (i = 0; i < 10000; ++i)
            fputc(' ', f);
        fputs("\n", f);
        fclose(f);
        assert_int_equal(ec_io_read_path(p, NULL, &cams, &n, g_msg, sizeof g_msg),
                         EC_EFORMAT);
    }
}


/* ------------------------------------------------ reader options, limits */

/* Counting allocator: live bytes, peak bytes, calls. Each block carries
 * its size in a 64-byte prefix. */
typedef struct count_alloc {
    size_t live, peak;
    long allocs, frees;
} count_alloc;

static void *count_alloc_fn(void *user, size_t size, size_t align)
{
    count_alloc *c = (count_alloc *)user;
    unsigned char *p;
    assert_true(align <= 64);
    p = (unsigned char *)malloc(size + 64);
    if (p == NULL)
        return NULL;
    memcpy(p, &size, sizeof size);
    c->live += size;
    if (c->live > c->peak)
        c->peak = c->live;
    c->allocs++;
    return p + 64;
}

static void count_free_fn(void *user, void *ptr)
{
    count_alloc *c = (count_alloc *)user;
    size_t size;
    unsigned char *p;
    if (ptr == NULL)
        return;
    p = (unsigned char *)ptr - 64;
    memcpy(&size, p, sizeof size);
    c->live -= size;
    c->frees++;
    free(p);
}

static void counted_options(ec_io_read_options *o, count_alloc *c)
{
    memset(c, 0, sizeof *c);
    ec_io_read_options_init(o);
    o->allocator.alloc = count_alloc_fn;
    o->allocator.free = count_free_fn;
    o->allocator.user = c;
}

static ec_status read_counted(const char *path, ec_io_read_options *o,
                              ec_io_volume *v)
{
    g_msg[0] = '\0';
    return ec_io_read_nrrd(path, o, v, g_msg, sizeof g_msg);
}

static void test_reader_options(void **state)
{
    char p[1024];
    ec_io_read_options o;
    count_alloc c;
    ec_io_volume v;
    unsigned char vox[4 * 3 * 2];
    float *nodes = NULL;
    int32_t n = 0;
    int i;
    (void)state;

    /* Defaults as documented. */
    ec_io_read_options_init(&o);
    assert_int_equal(o.struct_size, sizeof o);
    assert_int_equal(o.max_dim, 16384);
    assert_true(o.max_voxels == ((uint64_t)1 << 30));
    assert_true(o.max_bytes == ((uint64_t)1 << 30));
    assert_int_equal(o.max_ratio, 256);
    assert_int_equal(o.max_records, 1 << 20);
    assert_int_equal(o.flags, 0);

    for (i = 0; i < (int)sizeof vox; ++i)
        vox[i] = (unsigned char)(i * 7);
    tpath(p, sizeof p, "opt.nrrd");
    {
        const char *h = "NRRD0004\ntype: uchar\ndimension: 3\n"
                        "sizes: 4 3 2\nencoding: raw\n\n";
        write_bytes(p, h, strlen(h), vox, sizeof vox);
    }

    /* Every allocation goes through the options' allocator, the volume is
     * freed with it, and nothing is left behind. */
    counted_options(&o, &c);
    assert_int_equal(read_counted(p, &o, &v), EC_OK);
    assert_memory_equal(v.data, vox, sizeof vox);
    assert_true(c.allocs >= 2); /* the line buffer and the data */
    assert_true(c.live == sizeof vox);
    ec_io_volume_free(&v);
    assert_true(c.live == 0);
    assert_int_equal(c.allocs, c.frees);

    /* Each volume limit, exactly at and just below the file's size. */
    counted_options(&o, &c);
    o.max_dim = 4;
    assert_int_equal(read_counted(p, &o, &v), EC_OK);
    ec_io_volume_free(&v);
    o.max_dim = 3;
    assert_int_equal(read_counted(p, &o, &v), EC_EOVERFLOW);
    assert_non_null(strstr(g_msg, "max_dim"));
    ec_io_read_options_init(&o);
    o.max_voxels = 24;
    assert_int_equal(read_counted(p, &o, &v), EC_OK);
    ec_io_volume_free(&v);
    o.max_voxels = 23;
    assert_int_equal(read_counted(p, &o, &v), EC_EOVERFLOW);
    assert_non_null(strstr(g_msg, "max_voxels"));
    ec_io_read_options_init(&o);
    o.max_bytes = 24;
    assert_int_equal(read_counted(p, &o, &v), EC_OK);
    ec_io_volume_free(&v);
    o.max_bytes = 23;
    assert_int_equal(read_counted(p, &o, &v), EC_EOVERFLOW);
    assert_non_null(strstr(g_msg, "max_bytes"));
    /* 0: no limit of that kind. */
    o.max_bytes = 0;
    o.max_dim = 0;
    o.max_voxels = 0;
    assert_int_equal(read_counted(p, &o, &v), EC_OK);
    ec_io_volume_free(&v);

    /* The raw reader applies the same limits before reading. */
    {
        const int32_t dims[3] = {4, 3, 2};
        tpath(p, sizeof p, "opt.raw");
        write_bytes(p, vox, sizeof vox, NULL, 0);
        ec_io_read_options_init(&o);
        o.max_voxels = 23;
        assert_int_equal(ec_io_read_raw(p, &o, dims, EC_U8, NULL, &v, g_msg,
                                        sizeof g_msg),
                         EC_EOVERFLOW);
        o.max_voxels = 24;
        assert_int_equal(ec_io_read_raw(p, &o, dims, EC_U8, NULL, &v, g_msg,
                                        sizeof g_msg),
                         EC_OK);
        ec_io_volume_free(&v);
    }

    /* A header claiming 4096^3 over a tiny file: refused from the header,
     * before any allocation of its size (the peak stays at the line
     * buffer's). */
    tpath(p, sizeof p, "opt_huge.nrrd");
    write_text(p, "NRRD0004\ntype: uchar\ndimension: 3\n"
                  "sizes: 4096 4096 4096\nencoding: raw\n\nxx");
    counted_options(&o, &c);
    assert_int_equal(read_counted(p, &o, &v), EC_EOVERFLOW);
    assert_true(c.peak < ((size_t)1 << 20));
    assert_int_equal(c.allocs, c.frees);

    /* Text readers: max_records and the allocator. */
    tpath(p, sizeof p, "opt.tf");
    write_text(p, "0 0 0 0 0\n1 1 1 1 1\n2 1 1 1 1\n");
    counted_options(&o, &c);
    o.max_records = 3;
    assert_int_equal(ec_io_read_tf(p, &o, &nodes, &n, g_msg, sizeof g_msg),
                     EC_OK);
    assert_int_equal(n, 3);
    ec_io_free(&o, nodes);
    assert_true(c.live == 0);
    assert_int_equal(c.allocs, c.frees);
    o.max_records = 2;
    assert_int_equal(ec_io_read_tf(p, &o, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EOVERFLOW);
    assert_non_null(strstr(g_msg, "max_records"));
    assert_null(nodes);
    tpath(p, sizeof p, "opt.path");
    write_text(p, "0 0 0 0 0 1 0 1 0\n0 0 1 0 0 1 0 1 0\n");
    o.max_records = 1;
    assert_int_equal(ec_io_read_path(p, &o, &nodes, &n, g_msg, sizeof g_msg),
                     EC_EOVERFLOW);
    assert_int_equal(c.allocs, c.frees);

    /* Unusable options. */
    ec_io_read_options_init(&o);
    o.struct_size = 2;
    assert_int_equal(read_counted(p, &o, &v), EC_EINVAL);
    ec_io_read_options_init(&o);
    o.allocator.alloc = count_alloc_fn; /* free missing */
    assert_int_equal(read_counted(p, &o, &v), EC_EINVAL);
    ec_io_read_options_init(&o);
    o.max_dim = -1;
    assert_int_equal(read_counted(p, &o, &v), EC_EINVAL);
    assert_true(g_msg[0] != '\0');
}

/* With a ctx in the options, a reader allocates with the ctx's allocator
 * and reports a failure as the core does: the ctx's last error and hook
 * get the message, also when the caller gives no message buffer. */
typedef struct io_hook {
    int calls;
    ec_status last;
    char msg[512];
} io_hook;

static void io_hook_fn(void *user, ec_status s, const char *msg)
{
    io_hook *h = (io_hook *)user;
    h->calls++;
    h->last = s;
    snprintf(h->msg, sizeof h->msg, "%s", msg);
}

static void test_reader_ctx(void **state)
{
    char p[1024];
    count_alloc c;
    io_hook h;
    ec_ctx_desc cd;
    ec_ctx *ctx = NULL;
    ec_io_read_options o;
    ec_io_volume v;
    float *nodes = NULL;
    int32_t n = 0;
    (void)state;
    memset(&c, 0, sizeof c);
    memset(&h, 0, sizeof h);
    ec_ctx_desc_init(&cd);
    cd.allocator.alloc = count_alloc_fn;
    cd.allocator.free = count_free_fn;
    cd.allocator.user = &c;
    cd.error_fn = io_hook_fn;
    cd.error_user = &h;
    assert_int_equal(ec_ctx_create(&cd, &ctx), EC_OK);
    ec_io_read_options_init(&o);
    o.ctx = ctx;
    tpath(p, sizeof p, "ctx.tf");
    write_text(p, "0 0 0 0 0\n1 1 1 1 1\n");
    c.allocs = c.frees = 0;
    assert_int_equal(ec_io_read_tf(p, &o, &nodes, &n, NULL, 0), EC_OK);
    assert_true(c.allocs >= 2); /* the line buffer and the nodes, the ctx's */
    ec_io_free(&o, nodes);
    assert_int_equal(c.allocs, c.frees);
    assert_int_equal(h.calls, 0);
    /* failures: hook and last error, with or without a message buffer */
    write_text(p, "0 0 0 0 0\n1 1 1 1\n");
    assert_int_equal(ec_io_read_tf(p, &o, &nodes, &n, NULL, 0), EC_EFORMAT);
    assert_int_equal(h.calls, 1);
    assert_int_equal(h.last, EC_EFORMAT);
    assert_non_null(strstr(h.msg, "ctx.tf:2"));
    assert_string_equal(ec_ctx_last_error(ctx), h.msg);
    tpath(p, sizeof p, "no-such.nrrd");
    assert_int_equal(read_counted(p, &o, &v), EC_EIO);
    assert_int_equal(h.calls, 2);
    assert_string_equal(h.msg, g_msg);
    {
        float cams[9] = {0, 0, 0, 0, 0, 1, 0, 0, 1}; /* up along forward */
        float cams2[18];
        float *fr = NULL;
        memcpy(cams2, cams, sizeof cams);
        memcpy(cams2 + 9, cams, sizeof cams);
        cams2[11] = 5.0f;
        assert_int_equal(ec_io_path_frames(cams2, 2, 4, &o, &fr, NULL, 0),
                         EC_EINVAL);
        assert_int_equal(h.calls, 3);
    }
    assert_int_equal(c.allocs, c.frees);
    ec_ctx_destroy(ctx);
}

#if T_ZLIB
/* A gzip bomb: 64 MiB of zeros (about 64 KiB compressed) under a header
 * that claims them, within max_bytes. */
static void write_bomb(const char *path, size_t pad)
{
    const size_t n = (size_t)64 << 20;
    unsigned char *zeros = (unsigned char *)calloc(1, n);
    uLongf clen = compressBound((uLong)n);
    unsigned char *comp = (unsigned char *)malloc(clen);
    unsigned char *junk = (unsigned char *)malloc(pad ? pad : 1);
    const char *hdr = "NRRD0004\ntype: uchar\ndimension: 3\n"
                      "sizes: 256 256 1024\nencoding: gzip\n\n";
    FILE *f;
    assert_non_null(zeros);
    assert_non_null(comp);
    assert_non_null(junk);
    assert_int_equal(compress2(comp, &clen, zeros, (uLong)n, 9), Z_OK);
    memset(junk, 0x55, pad ? pad : 1);
    f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(hdr, 1, strlen(hdr), f), strlen(hdr));
    assert_int_equal(fwrite(comp, 1, clen, f), clen);
    if (pad)
        assert_int_equal(fwrite(junk, 1, pad, f), pad);
    assert_int_equal(fclose(f), 0);
    free(zeros);
    free(comp);
    free(junk);
}

/* A gzip volume of 4 MiB that compresses about 2x (CT-like): its buffer
 * is allocated once, at its size, so the reader's peak is the data and
 * its chunks, not the data and a half-size copy of it (1.5 times). */
static void test_gzip_peak(void **state)
{
    enum { N = 128 };
    const size_t nvox = (size_t)N * N * N, need = nvox * 2;
    const char *hdr = "NRRD0004\ntype: ushort\ndimension: 3\n"
                      "sizes: 128 128 128\nendian: little\n"
                      "encoding: gzip\n\n";
    unsigned char *le = (unsigned char *)malloc(need);
    char p[1024];
    ec_io_read_options o;
    count_alloc c;
    ec_io_volume v;
    uint32_t x = 12345u;
    size_t i;
    (void)state;
    assert_non_null(le);
    for (i = 0; i < nvox; i++) {
        /* a smooth ramp plus 6 bits of noise */
        unsigned val;
        x = x * 1664525u + 1013904223u;
        val = (unsigned)((i % N) * 64u + (x >> 26));
        le[2 * i] = (unsigned char)(val & 0xffu);
        le[2 * i + 1] = (unsigned char)(val >> 8);
    }
    tpath(p, sizeof p, "peak.nrrd");
    write_gzip_nrrd(p, hdr, le, need);
    counted_options(&o, &c);
    assert_int_equal(read_counted(p, &o, &v), EC_OK);
    assert_true(v.bytes == need);
    assert_memory_equal(v.data, le, need);
    /* the data, two 64 KiB chunks, zlib's state and the header's lines */
    assert_true(c.peak < need + ((size_t)512 << 10));
    ec_io_volume_free(&v);
    assert_true(c.live == 0);
    assert_int_equal(c.allocs, c.frees);
    unlink(p);
    free(le);
}

static void test_gzip_bomb(void **state)
{
    char p[1024];
    ec_io_read_options o;
    count_alloc c;
    ec_io_volume v;
    (void)state;

    /* Refused from the file's size, before inflating anything. */
    tpath(p, sizeof p, "bomb.nrrd");
    write_bomb(p, 0);
    counted_options(&o, &c);
    assert_int_equal(read_counted(p, &o, &v), EC_EOVERFLOW);
    assert_non_null(strstr(g_msg, "max_ratio"));
    assert_true(c.peak < ((size_t)1 << 20));
    assert_int_equal(c.allocs, c.frees);

    /* Padding after the stream hides the ratio from the file's size: the
     * check while inflating stops it, with a few MiB at most. */
    tpath(p, sizeof p, "bomb_pad.nrrd");
    write_bomb(p, (size_t)1 << 20);
    counted_options(&o, &c);
    assert_int_equal(read_counted(p, &o, &v), EC_EOVERFLOW);
    assert_non_null(strstr(g_msg, "max_ratio"));
    assert_true(c.peak < ((size_t)8 << 20));
    assert_int_equal(c.allocs, c.frees);

    /* Without a ratio limit the same file is a valid volume. */
    counted_options(&o, &c);
    o.max_ratio = 0;
    assert_int_equal(read_counted(p, &o, &v), EC_OK);
    assert_true(v.bytes == ((size_t)64 << 20));
    ec_io_volume_free(&v);
    assert_true(c.live == 0);
    unlink(p);
    tpath(p, sizeof p, "bomb.nrrd");
    unlink(p);
}
#endif

/* Detached data files: by default only in the header's directory or below
 * it. */
static void test_nrrd_data_file_rule(void **state)
{
    char p[1024], d[1024], sub[1024];
    const unsigned char vox[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    ec_io_read_options o;
    ec_io_volume v;
    char hdr[2048];
    const char *base = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
                       "encoding: raw\ndata file: ";
    (void)state;
    tpath(sub, sizeof sub, "sub");
    assert_int_equal(mkdir(sub, 0700), 0);
    tpath(d, sizeof d, "sub/in.raw");
    write_bytes(d, vox, sizeof vox, NULL, 0);
    tpath(p, sizeof p, "top.raw");
    write_bytes(p, vox, sizeof vox, NULL, 0);

    /* Below the header's directory: accepted. */
    tpath(p, sizeof p, "rule.nhdr");
    snprintf(hdr, sizeof hdr, "%ssub/in.raw\n", base);
    write_text(p, hdr);
    assert_int_equal(ec_io_read_nrrd(p, NULL, &v, g_msg, sizeof g_msg), EC_OK);
    assert_memory_equal(v.data, vox, sizeof vox);
    ec_io_volume_free(&v);
    /* A name with ".." in it but not as a component is a plain name. */
    snprintf(hdr, sizeof hdr, "%s..top.raw\n", base);
    write_text(p, hdr);
    expect_nrrd_fail(p, EC_EIO); /* allowed, but no such file */

    /* Out of it: refused, whether the file exists or not. */
    snprintf(hdr, sizeof hdr, "%s../%s/top.raw\n", base,
             strrchr(g_dir, '/') + 1);
    write_text(p, hdr);
    expect_nrrd_fail(p, EC_EINVAL);
    assert_non_null(strstr(g_msg, "outside"));
    snprintf(hdr, sizeof hdr, "%ssub/../../etc/passwd\n", base);
    write_text(p, hdr);
    expect_nrrd_fail(p, EC_EINVAL);
    snprintf(hdr, sizeof hdr, "%s%s/top.raw\n", base, g_dir);
    write_text(p, hdr);
    expect_nrrd_fail(p, EC_EINVAL);
    snprintf(hdr, sizeof hdr, "%s/etc/passwd\n", base);
    write_text(p, hdr);
    expect_nrrd_fail(p, EC_EINVAL);

    /* The option allows them. */
    ec_io_read_options_init(&o);
    o.flags = EC_IO_READ_ANY_DATA_FILE;
    snprintf(hdr, sizeof hdr, "%s%s/top.raw\n", base, g_dir);
    write_text(p, hdr);
    assert_int_equal(ec_io_read_nrrd(p, &o, &v, g_msg, sizeof g_msg), EC_OK);
    assert_memory_equal(v.data, vox, sizeof vox);
    ec_io_volume_free(&v);
    snprintf(hdr, sizeof hdr, "%s../%s/sub/in.raw\n", base,
             strrchr(g_dir, '/') + 1);
    write_text(p, hdr);
    assert_int_equal(ec_io_read_nrrd(p, &o, &v, g_msg, sizeof g_msg), EC_OK);
    ec_io_volume_free(&v);

    unlink(d);
    rmdir(sub);
}


/* ec_io_path_frames: picking up to n frames, the spline beyond. */
static void set_cam(float *c, float x, float y, float z, float fx, float fy,
                    float fz)
{
    c[0] = x; c[1] = y; c[2] = z;
    c[3] = fx; c[4] = fy; c[5] = fz;
    c[6] = 0.0f; c[7] = 1.0f; c[8] = 0.0f;
}

static double dist3f(const float *a, const float *b)
{
    double d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2];
    return sqrt(d0 * d0 + d1 * d1 + d2 * d2);
}

static void test_path_frames(void **state)
{
    float cams[5 * 9], *fr = NULL;
    const float zs[5] = {0.0f, 1.0f, 5.0f, 6.0f, 20.0f};
    int32_t i, f;
    (void)state;
    /* a straight path with uneven camera spacing */
    for (i = 0; i < 5; i++) set_cam(cams + 9 * i, 0, 0, zs[i], 0, 0, 1);

    /* up to n frames: cameras picked as before */
    assert_int_equal(ec_io_path_frames(cams, 5, 3, NULL, &fr, g_msg,
                                       sizeof g_msg), EC_OK);
    assert_memory_equal(fr, cams, 9 * sizeof(float));
    assert_memory_equal(fr + 9, cams + 18, 9 * sizeof(float));
    assert_memory_equal(fr + 18, cams + 36, 9 * sizeof(float));
    ec_io_free(NULL, fr);

    /* more: evenly spaced along the line, looking along it */
    assert_int_equal(ec_io_path_frames(cams, 5, 41, NULL, &fr, g_msg,
                                       sizeof g_msg), EC_OK);
    assert_memory_equal(fr, cams, 9 * sizeof(float));
    assert_memory_equal(fr + 40 * 9, cams + 36, 9 * sizeof(float));
    for (f = 0; f < 41; f++) {
        const float *c = fr + 9 * f;
        assert_true(fabsf(c[0]) < 1e-5f && fabsf(c[1]) < 1e-5f);
        assert_true(fabsf(c[5] - 1.0f) < 1e-5f && fabsf(c[7] - 1.0f) < 1e-5f);
        if (f > 0) {
            double d = dist3f(c, c - 9);
            if (fabs(d - 0.5) > 0.5e-3) /* 20 mm over 40 steps */
                fail_msg("frame %d: step %g mm, 0.5 expected", (int)f, d);
        }
    }
    ec_io_free(NULL, fr);

    /* a bent path: the spline passes through every camera */
    set_cam(cams + 0, 0, 0, 0, 0, 0, 1);
    set_cam(cams + 9, 0, 0, 10, 1, 0, 1);
    set_cam(cams + 18, 10, 0, 12, 1, 0, 0);
    set_cam(cams + 27, 20, 3, 12, 1, 0.2f, 0);
    set_cam(cams + 36, 25, 10, 14, 0, 1, 0.3f);
    cams[36 + 6] = 0.0f; cams[36 + 7] = 0.0f; cams[36 + 8] = 1.0f;
    {
        const int32_t nf = 2001;
        double len = 0.0;
        assert_int_equal(ec_io_path_frames(cams, 5, nf, NULL, &fr, g_msg,
                                           sizeof g_msg), EC_OK);
        for (f = 1; f < nf; f++) len += dist3f(fr + 9 * f, fr + 9 * (f - 1));
        for (i = 0; i < 5; i++) {
            double best = 1e30;
            for (f = 0; f < nf; f++) {
                double d = dist3f(fr + 9 * f, cams + 9 * i);
                if (d < best) best = d;
            }
            /* within half a frame step of the knot */
            if (best > 0.5 * len / (nf - 1) + 1e-4)
                fail_msg("camera %d: nearest frame %g mm away", (int)i, best);
        }
        /* unit forward, up orthogonal to it */
        for (f = 0; f < nf; f += 100) {
            const float *c = fr + 9 * f;
            double fl = sqrt(c[3] * c[3] + c[4] * c[4] + c[5] * c[5]);
            double ul = sqrt(c[6] * c[6] + c[7] * c[7] + c[8] * c[8]);
            double d = c[3] * c[6] + c[4] * c[7] + c[5] * c[8];
            if (f == 0 || f == nf - 1) continue; /* the cameras as given */
            assert_true(fabs(fl - 1.0) < 1e-5 && fabs(ul - 1.0) < 1e-5);
            assert_true(fabs(d) < 1e-5);
        }
        ec_io_free(NULL, fr);
    }

    /* two cameras turning by 90 degrees: halfway looks halfway */
    set_cam(cams + 0, 0, 0, 0, 0, 0, 1);
    set_cam(cams + 9, 0, 0, 10, 1, 0, 0);
    assert_int_equal(ec_io_path_frames(cams, 2, 3, NULL, &fr, g_msg,
                                       sizeof g_msg), EC_OK);
    assert_true(fabsf(fr[9 + 2] - 5.0f) < 1e-4f);
    assert_true(fabsf(fr[9 + 3] - 0.70710678f) < 1e-5f &&
                fabsf(fr[9 + 5] - 0.70710678f) < 1e-5f);
    ec_io_free(NULL, fr);

    /* a camera whose up is parallel to its forward cannot be slerped */
    set_cam(cams + 9, 0, 0, 10, 0, 1, 0);
    assert_int_equal(ec_io_path_frames(cams, 2, 5, NULL, &fr, g_msg,
                                       sizeof g_msg), EC_EINVAL);
    assert_null(fr);
    assert_non_null(strstr(g_msg, "camera 2"));
    assert_int_equal(ec_io_path_frames(cams, 0, 5, NULL, &fr, g_msg,
                                       sizeof g_msg), EC_EINVAL);
}

/* ------------------------------------------------- PNG encoded in memory */

/* The whole file at path into buf (cap bytes); its size, or 0. */
static size_t slurp(const char *path, unsigned char *buf, size_t cap)
{
    FILE *f = fopen(path, "rb");
    size_t n;
    if (f == NULL)
        return 0;
    n = fread(buf, 1, cap, f);
    fclose(f);
    return n;
}

/* An allocator that fails its fail_at-th call (1-based; 0: never), over
 * the counting one. */
typedef struct fail_alloc {
    count_alloc c;
    long calls, fail_at;
} fail_alloc;

static void *fail_alloc_fn(void *user, size_t size, size_t align)
{
    fail_alloc *f = (fail_alloc *)user;
    if (++f->calls == f->fail_at)
        return NULL;
    return count_alloc_fn(&f->c, size, align);
}

static void fail_free_fn(void *user, void *ptr)
{
    count_free_fn(&((fail_alloc *)user)->c, ptr);
}

static void test_png_encode(void **state)
{
    enum { W = 37, H = 23, PAD = 3 };  /* PAD floats after each row */
    static float rgba[W * H * 4], padded[H * (W * 4 + PAD)];
    static float plane[W * H], plane_padded[H * (W + PAD)];
    static unsigned char file[1 << 16];
#if T_PNG
    static unsigned char dec[W * H * 4];
#endif
    char p[1024];
    void *out = NULL, *out2 = NULL;
    size_t n = 0, n2 = 0, nf;
    ec_io_read_options o;
    count_alloc c;
    int i, x, y;
    (void)state;

    for (i = 0; i < W * H * 4; ++i)  /* every 8-bit level, and beyond */
        rgba[i] = (float)((i * 7919) % 1400) / 1000.0f - 0.2f;
    rgba[0] = NAN;
    rgba[5] = INFINITY;
    for (i = 0; i < W * H; ++i)
        plane[i] = (float)((i * 31) % 101) - 20.0f;
    plane[3] = NAN;
    for (y = 0; y < H; ++y) {
        for (x = 0; x < W * 4 + PAD; ++x)  /* padding: 0.9, never encoded */
            padded[y * (W * 4 + PAD) + x] = x < W * 4 ? rgba[y * W * 4 + x]
                                                      : 0.9f;
        for (x = 0; x < W + PAD; ++x)
            plane_padded[y * (W + PAD) + x] = x < W ? plane[y * W + x] : 7.0f;
    }

    if (!(ec_io_features() & EC_IO_PNG)) {
        out = (void *)rgba;
        n = 5;
        assert_int_equal(ec_io_encode_png(rgba, W, H, 0, NULL, &out, &n, g_msg,
                                          sizeof g_msg),
                         EC_EUNSUPPORTED);
        assert_null(out);
        assert_int_equal(n, 0);
        skip();
    }

    /* The file writer's bytes, packed or with padded rows. */
    tpath(p, sizeof p, "enc.png");
    assert_int_equal(ec_io_write_png(p, rgba, W, H, g_msg, sizeof g_msg), EC_OK);
    nf = slurp(p, file, sizeof file);
    assert_true(nf > 8 && nf < sizeof file);
    counted_options(&o, &c);
    assert_int_equal(ec_io_encode_png(rgba, W, H, 0, &o, &out, &n, g_msg,
                                      sizeof g_msg),
                     EC_OK);
    assert_non_null(out);
    assert_int_equal(n, nf);
    assert_memory_equal(out, file, nf);
    assert_int_equal(ec_io_encode_png(padded, W, H, (W * 4 + PAD) * 4, &o,
                                      &out2, &n2, g_msg, sizeof g_msg),
                     EC_OK);
    assert_int_equal(n2, nf);
    assert_memory_equal(out2, file, nf);
    ec_io_free(&o, out2);
    out2 = NULL;
    assert_true(c.allocs > 0);

#if T_PNG
    /* Round trip through libpng's reader. */
    {
        png_image img;
        memset(&img, 0, sizeof img);
        img.version = PNG_IMAGE_VERSION;
        assert_true(png_image_begin_read_from_memory(&img, out, n) != 0);
        assert_int_equal(img.width, W);
        assert_int_equal(img.height, H);
        assert_int_equal(img.format, PNG_FORMAT_RGBA);
        assert_true(png_image_finish_read(&img, NULL, dec, 0, NULL) != 0);
        for (i = 0; i < W * H * 4; ++i)
            assert_int_equal(dec[i], ref_u8(rgba[i]));
    }
#endif
    ec_io_free(&o, out);
    out = NULL;
    assert_int_equal(c.live, 0);
    assert_int_equal(c.allocs, c.frees);

    /* Grey: the file writer's bytes, and larger values brighter when
     * lo > hi. */
    tpath(p, sizeof p, "enc_gray.png");
    assert_int_equal(ec_io_write_png_gray(p, plane, W, H, 80.0f, -20.0f, g_msg,
                                          sizeof g_msg),
                     EC_OK);
    nf = slurp(p, file, sizeof file);
    assert_true(nf > 8);
    assert_int_equal(ec_io_encode_png_gray(plane_padded, W, H, (W + PAD) * 4,
                                           80.0f, -20.0f, &o, &out, &n, g_msg,
                                           sizeof g_msg),
                     EC_OK);
    assert_int_equal(n, nf);
    assert_memory_equal(out, file, nf);
#if T_PNG
    {
        png_image img;
        memset(&img, 0, sizeof img);
        img.version = PNG_IMAGE_VERSION;
        assert_true(png_image_begin_read_from_memory(&img, out, n) != 0);
        assert_int_equal(img.format, PNG_FORMAT_GRAY);
        assert_true(png_image_finish_read(&img, NULL, dec, 0, NULL) != 0);
        for (i = 0; i < W * H; ++i) {
            double t, v = (double)plane[i];
            if (i == 3) {
                assert_int_equal(dec[i], 0);  /* NaN: black */
                continue;
            }
            t = (v - 80.0) / -100.0;
            t = t < 0.0 ? 0.0 : t > 1.0 ? 1.0 : t;
            assert_int_equal(dec[i], (int)round(255.0 * (1.0 - t)));
        }
    }
#endif
    ec_io_free(&o, out);
    out = NULL;
    assert_int_equal(c.live, 0);

    /* Every allocation failing in turn: EC_ENOMEM, nothing returned,
     * nothing leaked; then it succeeds. */
    {
        fail_alloc fa;
        ec_io_read_options fo;
        long k;
        ec_status st = EC_ENOMEM;
        for (k = 1; k < 100 && st == EC_ENOMEM; ++k) {
            memset(&fa, 0, sizeof fa);
            fa.fail_at = k;
            ec_io_read_options_init(&fo);
            fo.allocator.alloc = fail_alloc_fn;
            fo.allocator.free = fail_free_fn;
            fo.allocator.user = &fa;
            out = (void *)rgba;
            n = 1;
            st = ec_io_encode_png(rgba, W, H, 0, &fo, &out, &n, g_msg,
                                  sizeof g_msg);
            if (st == EC_ENOMEM) {
                assert_null(out);
                assert_int_equal(n, 0);
                assert_int_equal(fa.c.live, 0);
                assert_non_null(strstr(g_msg, "memory"));
            }
        }
        assert_int_equal(st, EC_OK);
        assert_true(k > 2);  /* the pixels and the output both failed once */
        ec_io_free(&fo, out);
        assert_int_equal(fa.c.live, 0);
        out = NULL;
    }

    /* Bad arguments: EC_EINVAL (EC_ENONFINITE), *out NULL, *out_size 0. */
#define ENC_FAILS(call, code)                                               \
    do {                                                                    \
        out = (void *)rgba;                                                 \
        n = 99;                                                             \
        g_msg[0] = '\0';                                                    \
        assert_int_equal((call), (code));                                   \
        assert_null(out);                                                   \
        assert_int_equal(n, 0);                                             \
        assert_true(g_msg[0] != '\0');                                      \
    } while (0)
    ENC_FAILS(ec_io_encode_png(NULL, W, H, 0, NULL, &out, &n, g_msg,
                               sizeof g_msg), EC_EINVAL);
    ENC_FAILS(ec_io_encode_png(rgba, 0, H, 0, NULL, &out, &n, g_msg,
                               sizeof g_msg), EC_EINVAL);
    ENC_FAILS(ec_io_encode_png(rgba, W, -1, 0, NULL, &out, &n, g_msg,
                               sizeof g_msg), EC_EINVAL);
    ENC_FAILS(ec_io_encode_png(rgba, W, H, W * 16 - 4, NULL, &out, &n, g_msg,
                               sizeof g_msg), EC_EINVAL);
    ENC_FAILS(ec_io_encode_png(rgba, W, H, W * 16 + 2, NULL, &out, &n, g_msg,
                               sizeof g_msg), EC_EINVAL);
    ENC_FAILS(ec_io_encode_png(rgba, INT32_MAX, INT32_MAX, 0, NULL, &out, &n,
                               g_msg, sizeof g_msg), EC_EOVERFLOW);
    ENC_FAILS(ec_io_encode_png_gray(plane, W, H, 0, NAN, 1.0f, NULL, &out, &n,
                                    g_msg, sizeof g_msg), EC_ENONFINITE);
    ENC_FAILS(ec_io_encode_png_gray(plane, W, H, 0, 0.0f, INFINITY, NULL, &out,
                                    &n, g_msg, sizeof g_msg), EC_ENONFINITE);
    {
        ec_io_read_options bad;
        ec_io_read_options_init(&bad);
        bad.struct_size = 3;
        ENC_FAILS(ec_io_encode_png(rgba, W, H, 0, &bad, &out, &n, g_msg,
                                   sizeof g_msg), EC_EINVAL);
        ec_io_read_options_init(&bad);
        bad.allocator.alloc = count_alloc_fn;  /* no free */
        ENC_FAILS(ec_io_encode_png(rgba, W, H, 0, &bad, &out, &n, g_msg,
                                   sizeof g_msg), EC_EINVAL);
    }
#undef ENC_FAILS
    n = 5;
    assert_int_equal(ec_io_encode_png(rgba, W, H, 0, NULL, NULL, &n, g_msg,
                                      sizeof g_msg),
                     EC_EINVAL);
    assert_int_equal(n, 0);
    out = (void *)rgba;
    assert_int_equal(ec_io_encode_png(rgba, W, H, 0, NULL, &out, NULL, NULL, 0),
                     EC_EINVAL);
    assert_null(out);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_features),
        cmocka_unit_test(test_nrrd_u8_spacings),
        cmocka_unit_test(test_nrrd_be_short_flip),
        cmocka_unit_test(test_nrrd_float_flip_all),
        cmocka_unit_test(test_nrrd_detached),
        cmocka_unit_test(test_nrrd_int32),
        cmocka_unit_test(test_nrrd_gzip),
        cmocka_unit_test(test_nrrd_errors),
        cmocka_unit_test(test_nrrd_fuzz),
        cmocka_unit_test(test_raw),
        cmocka_unit_test(test_png),
        cmocka_unit_test(test_png_encode),
        cmocka_unit_test(test_exr),
        cmocka_unit_test(test_tf),
        cmocka_unit_test(test_path),
        cmocka_unit_test(test_reader_options),
        cmocka_unit_test(test_path_frames),
        cmocka_unit_test(test_reader_ctx),
        cmocka_unit_test(test_nrrd_data_file_rule),
#if T_ZLIB
        cmocka_unit_test(test_gzip_bomb),
        cmocka_unit_test(test_gzip_peak),
#endif
    };
    return cmocka_run_group_tests(tests, group_setup, group_teardown);
}
