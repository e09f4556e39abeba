/* SPDX-License-Identifier: MIT */
/*
 * libFuzzer target for the transfer-function text reader (`make fuzz`):
 * each input is written to a file and read with ec_io_read_tf (options from
 * a hash of the input: defaults, a small max_records, an allocator that
 * may fail). The reader must return a status, and a message on failure; on
 * success n is within 0..max_records, the nodes are finite numbers with
 * strictly ascending values. ec_tf_create_from_nodes must then accept
 * every node list within its documented limits (colour >= 0 and opacity in
 * [0, 1] at every node, first and last value 0 or normal, range at most
 * 1e30), and refuse any whose bounds are outside them. (A node beyond the
 * colour or opacity range may be accepted: only the table entries sampled
 * from the nodes are checked.)
 */
#include "fuzz_text.h" /* first: it sets _POSIX_C_SOURCE */

#include <float.h>
#include <math.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* The bounds of the table (first and last node value) as ec_tf_create
 * requires them: each 0 or normal, hi - lo at most 1e30. */
static int bounds_valid(const float *nd, int32_t n)
{
    double lo, hi;
    if (n < 2) return 0;
    lo = nd[0];
    hi = nd[5 * (n - 1)];
    if (!(lo == 0.0 || fabs(lo) >= FLT_MIN)) return 0;
    if (!(hi == 0.0 || fabs(hi) >= FLT_MIN)) return 0;
    return hi - lo <= 1e30;
}

/* Valid bounds and every node's colour >= 0 and opacity in [0, 1]: the
 * entries, convex combinations of two nodes, are then valid too. */
static int nodes_valid(const float *nd, int32_t n)
{
    int32_t i;
    if (!bounds_valid(nd, n)) return 0;
    for (i = 0; i < n; i++) {
        const float *p = nd + 5 * i;
        if (!(p[1] >= 0.0f && p[2] >= 0.0f && p[3] >= 0.0f)) return 0;
        if (!(p[4] >= 0.0f && p[4] <= 1.0f)) return 0;
    }
    return 1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static ec_ctx *ctx;
    static const int32_t ms[] = {0, 2, 256, 3};
    char path[96], msg[256];
    uint64_t h = fz_hash(data, size);
    ec_io_read_options o;
    fz_alloc a;
    float *nodes = NULL;
    int32_t n = -1, i;
    ec_status st;
    int custom;

    if (!ctx && ec_ctx_create(NULL, &ctx) != EC_OK) abort();
    if (!fz_write_input("tf", data, size, path, sizeof path)) return 0;
    fz_options(h, &o, &a, &custom);
    msg[0] = '\0';
    st = ec_io_read_tf(path, &o, &nodes, &n, msg, sizeof msg);
    unlink(path);
    CHECK(st >= EC_OK && st <= EC_ETHREAD);
    if (st != EC_OK) {
        CHECK(msg[0] != '\0');
        CHECK(a.live == 0);
        return 0;
    }
    CHECK(n >= 0);
    CHECK(o.max_records <= 0 || n <= o.max_records);
    CHECK(n == 0 || nodes != NULL);
    for (i = 0; i < 5 * n; i++) CHECK(isfinite(nodes[i]));
    for (i = 1; i < n; i++) CHECK(nodes[5 * i] > nodes[5 * (i - 1)]);

    {
        ec_tf *tf = NULL;
        int32_t m = ms[(h >> 12) & 3];
        st = ec_tf_create_from_nodes(ctx, nodes, n, m, 0.0f, &tf);
        CHECK(st >= EC_OK && st <= EC_ETHREAD);
        if (st == EC_OK) {
            CHECK(tf != NULL);
            CHECK(bounds_valid(nodes, n));
            ec_tf_destroy(tf);
        } else {
            CHECK(ec_ctx_last_error(ctx)[0] != '\0');
            CHECK(st == EC_ENOMEM || !nodes_valid(nodes, n));
        }
    }
    ec_io_free(&o, nodes);
    CHECK(a.live == 0);
    return 0;
}
