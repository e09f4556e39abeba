// SPDX-License-Identifier: MIT
//
// DICOM series reader of the optional I/O part (WITH_DICOM=1), on GDCM.
// A C++ unit behind the C function ec_io_read_dicom: the core stays C99.
//
// The directory must hold one series of axial slices (or --series picks
// one of several). GDCM's Scanner reads the headers (until the pixel
// data) of every file; the slices are sorted by their position along the
// slice normal, the spacing along it comes from the positions, PixelSpacing
// is (row spacing, column spacing) = (y, x), and stored values are rescaled
// to HU (int16 when every slope and intercept is an integer and every
// value fits, float32 otherwise). ImageReader then decodes each slice
// (whatever transfer syntax GDCM's codecs handle). The reader options'
// limits are checked before the volume is allocated.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <map>
#include <new>
#include <set>
#include <string>
#include <vector>

#include <gdcmDirectory.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmPixelFormat.h>
#include <gdcmScanner.h>
#include <gdcmTag.h>
#include <gdcmTransferSyntax.h>

#include "endocast.h"
#include "ec_io.h"
extern "C" {
#include "io_internal.h"
}

namespace {

const gdcm::Tag kTransferSyntax(0x0002, 0x0010);
const gdcm::Tag kSeriesUid(0x0020, 0x000e);
const gdcm::Tag kPosition(0x0020, 0x0032);
const gdcm::Tag kOrientation(0x0020, 0x0037);
const gdcm::Tag kRows(0x0028, 0x0010);
const gdcm::Tag kColumns(0x0028, 0x0011);
const gdcm::Tag kPixelSpacing(0x0028, 0x0030);
const gdcm::Tag kIntercept(0x0028, 0x1052);
const gdcm::Tag kSlope(0x0028, 0x1053);

struct Fail {
    ec_status status;
    std::string msg;
};

[[noreturn]] void fail(ec_status s, const std::string &m) { throw Fail{s, m}; }

std::string trim(const char *v)
{
    std::string s = v ? v : "";
    size_t a = 0, b = s.size();
    while (a < b && (s[a] == ' ' || s[a] == '\0')) a++;
    while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\0')) b--;
    return s.substr(a, b - a);
}

// Backslash-separated decimal strings (DS): exactly n finite numbers.
bool parse_ds(const char *v, int n, double *out)
{
    std::string s = trim(v);
    const char *p = s.c_str();
    for (int i = 0; i < n; i++) {
        char *end;
        errno = 0;
        double d = std::strtod(p, &end);
        if (end == p || errno == ERANGE || !std::isfinite(d)) return false;
        while (*end == ' ') end++;
        out[i] = d;
        if (i + 1 < n) {
            if (*end != '\\') return false;
            p = end + 1;
        } else if (*end != '\0') {
            return false;
        }
    }
    return true;
}

bool parse_uint(const char *v, long *out)
{
    std::string s = trim(v);
    char *end;
    if (s.empty()) return false;
    long x = std::strtol(s.c_str(), &end, 10);
    if (*end != '\0' || x < 1 || x > 65535) return false;
    *out = x;
    return true;
}

std::string base_name(const std::string &f)
{
    size_t k = f.find_last_of('/');
    return k == std::string::npos ? f : f.substr(k + 1);
}

struct Slice {
    std::string file;
    double pos[3];
    double slope, intercept;
};

// -1, 0, +1 if v is within tol of -1, 0, +1.
int unit(double v, double tol)
{
    if (std::fabs(v - 1.0) <= tol) return 1;
    if (std::fabs(v + 1.0) <= tol) return -1;
    if (std::fabs(v) <= tol) return 0;
    return 2;
}

ec_status read_series(const char *dir, const ec_io_read_options &o,
                      const char *series_uid, ec_io_volume *out)
{
    gdcm::Directory d;
    d.Load(dir, false);
    const gdcm::Directory::FilenamesType &all = d.GetFilenames();
    if (all.empty()) fail(EC_EIO, std::string("no files in '") + dir + "'");

    gdcm::Scanner sc;
    sc.AddTag(kTransferSyntax);
    sc.AddTag(kSeriesUid);
    sc.AddTag(kPosition);
    sc.AddTag(kOrientation);
    sc.AddTag(kRows);
    sc.AddTag(kColumns);
    sc.AddTag(kPixelSpacing);
    sc.AddTag(kIntercept);
    sc.AddTag(kSlope);
    if (!sc.Scan(all)) fail(EC_EIO, std::string("cannot scan '") + dir + "'");

    // Image files (DICOM with rows and columns), grouped by series.
    std::map<std::string, std::vector<std::string> > series;
    for (size_t i = 0; i < all.size(); i++) {
        const char *f = all[i].c_str();
        if (!sc.IsKey(f)) continue;
        if (!sc.GetValue(f, kRows) || !sc.GetValue(f, kColumns)) continue;
        series[trim(sc.GetValue(f, kSeriesUid))].push_back(all[i]);
    }
    if (series.empty())
        fail(EC_EFORMAT, std::string("no DICOM image in '") + dir + "'");
    std::vector<std::string> files;
    if (series_uid && *series_uid) {
        std::map<std::string, std::vector<std::string> >::const_iterator it =
            series.find(series_uid);
        if (it == series.end())
            fail(EC_EINVAL, std::string("no series ") + series_uid + " in '" +
                                dir + "'");
        files = it->second;
    } else if (series.size() > 1) {
        std::string m = std::string("'") + dir + "' holds " +
                        std::to_string(series.size()) +
                        " series (pick one with its SeriesInstanceUID):";
        for (std::map<std::string, std::vector<std::string> >::const_iterator
                 it = series.begin();
             it != series.end(); ++it)
            m += " " + (it->first.empty() ? std::string("(none)") : it->first) +
                 " (" + std::to_string(it->second.size()) + " files)";
        fail(EC_EINVAL, m);
    } else {
        files = series.begin()->second;
    }
    if (files.size() < 2)
        fail(EC_EFORMAT, std::string("a single slice in '") + dir +
                             "': a volume needs at least 2");

    // Geometry: one orientation, axial (rows along +-x, columns along +-y),
    // one size and pixel spacing.
    const char *f0 = files[0].c_str();
    double iop0[6], ps[2];
    long rows = 0, cols = 0;
    if (!parse_ds(sc.GetValue(f0, kOrientation), 6, iop0))
        fail(EC_EFORMAT, base_name(files[0]) +
                             ": missing or bad ImageOrientationPatient");
    if (!parse_ds(sc.GetValue(f0, kPixelSpacing), 2, ps) || !(ps[0] > 0.0) ||
        !(ps[1] > 0.0))
        fail(EC_EFORMAT, base_name(files[0]) + ": missing or bad PixelSpacing");
    if (!parse_uint(sc.GetValue(f0, kRows), &rows) ||
        !parse_uint(sc.GetValue(f0, kColumns), &cols))
        fail(EC_EFORMAT, base_name(files[0]) + ": bad Rows or Columns");
    const double tol = 1e-4;
    int rx = unit(iop0[0], tol), ry = unit(iop0[1], tol), rz = unit(iop0[2], tol);
    int cx = unit(iop0[3], tol), cy = unit(iop0[4], tol), cz = unit(iop0[5], tol);
    if (!(rx != 0 && rx != 2 && ry == 0 && rz == 0 && cx == 0 && cy != 0 &&
          cy != 2 && cz == 0))
        fail(EC_EUNSUPPORTED,
             "orientation " + trim(sc.GetValue(f0, kOrientation)) +
                 ": only axial slices (rows along x, columns along y) are "
                 "supported, not oblique, tilted or sagittal/coronal ones");

    std::vector<Slice> sl;
    for (size_t i = 0; i < files.size(); i++) {
        const char *f = files[i].c_str();
        Slice s;
        double iop[6], psi[2];
        long r = 0, c = 0;
        s.file = files[i];
        if (!parse_ds(sc.GetValue(f, kOrientation), 6, iop))
            fail(EC_EFORMAT, base_name(s.file) +
                                 ": missing or bad ImageOrientationPatient");
        for (int k = 0; k < 6; k++)
            if (std::fabs(iop[k] - iop0[k]) > tol)
                fail(EC_EFORMAT,
                     "mixed orientations: " + base_name(s.file) + " has " +
                         trim(sc.GetValue(f, kOrientation)) + ", " +
                         base_name(files[0]) + " has " +
                         trim(sc.GetValue(f0, kOrientation)));
        if (!parse_ds(sc.GetValue(f, kPosition), 3, s.pos))
            fail(EC_EFORMAT, base_name(s.file) +
                                 ": missing or bad ImagePositionPatient");
        if (!parse_uint(sc.GetValue(f, kRows), &r) ||
            !parse_uint(sc.GetValue(f, kColumns), &c) || r != rows || c != cols)
            fail(EC_EFORMAT, base_name(s.file) + ": slice size differs from " +
                                 base_name(files[0]));
        if (!parse_ds(sc.GetValue(f, kPixelSpacing), 2, psi) ||
            std::fabs(psi[0] - ps[0]) > 1e-6 * ps[0] ||
            std::fabs(psi[1] - ps[1]) > 1e-6 * ps[1])
            fail(EC_EFORMAT, base_name(s.file) +
                                 ": PixelSpacing differs from " +
                                 base_name(files[0]));
        s.slope = 1.0;
        s.intercept = 0.0;
        if (sc.GetValue(f, kSlope) && !trim(sc.GetValue(f, kSlope)).empty() &&
            !parse_ds(sc.GetValue(f, kSlope), 1, &s.slope))
            fail(EC_EFORMAT, base_name(s.file) + ": bad RescaleSlope");
        if (sc.GetValue(f, kIntercept) &&
            !trim(sc.GetValue(f, kIntercept)).empty() &&
            !parse_ds(sc.GetValue(f, kIntercept), 1, &s.intercept))
            fail(EC_EFORMAT, base_name(s.file) + ": bad RescaleIntercept");
        if (s.slope == 0.0)
            fail(EC_EFORMAT, base_name(s.file) + ": RescaleSlope 0");
        sl.push_back(s);
    }

    // Sort along the normal (+-z for axial slices): names and instance
    // numbers mean nothing. Positions must share x and y (no gantry tilt)
    // and be evenly spaced.
    std::sort(sl.begin(), sl.end(), [](const Slice &a, const Slice &b) {
        return a.pos[2] < b.pos[2];
    });
    const size_t n = sl.size();
    double dz = (sl[n - 1].pos[2] - sl[0].pos[2]) / (double)(n - 1);
    for (size_t i = 0; i < n; i++) {
        if (std::fabs(sl[i].pos[0] - sl[0].pos[0]) > 1e-3 ||
            std::fabs(sl[i].pos[1] - sl[0].pos[1]) > 1e-3)
            fail(EC_EUNSUPPORTED,
                 base_name(sl[i].file) +
                     ": slice origin moves across slices (tilted gantry or "
                     "sheared series): not supported");
        if (i + 1 < n) {
            double g = sl[i + 1].pos[2] - sl[i].pos[2];
            if (!(g > 1e-6))
                fail(EC_EFORMAT, base_name(sl[i].file) + " and " +
                                     base_name(sl[i + 1].file) +
                                     " are at the same position");
            if (std::fabs(g - dz) > 0.01 * dz + 1e-4)
                fail(EC_EFORMAT,
                     "uneven slice spacing: " + std::to_string(g) +
                         " mm between " + base_name(sl[i].file) + " and " +
                         base_name(sl[i + 1].file) + ", " +
                         std::to_string(dz) +
                         " mm on average (a missing slice?)");
        }
    }

    // Output type: int16 when every rescale is an integer map whose values
    // fit; checked again per voxel below.
    bool integral = true;
    for (size_t i = 0; i < n; i++)
        if (sl[i].slope != std::floor(sl[i].slope) ||
            sl[i].intercept != std::floor(sl[i].intercept) ||
            std::fabs(sl[i].slope) > 65535.0 ||
            std::fabs(sl[i].intercept) > 1e9)
            integral = false;

    // Limits before the allocation.
    size_t nvox = (size_t)cols * (size_t)rows;
    if (n > (size_t)INT32_MAX || nvox > SIZE_MAX / n)
        fail(EC_EOVERFLOW, "volume size overflows");
    nvox *= n;
    if (o.max_dim > 0 && ((long)o.max_dim < cols || (long)o.max_dim < rows ||
                          (size_t)o.max_dim < n))
        fail(EC_EOVERFLOW, std::to_string(cols) + "x" + std::to_string(rows) +
                               "x" + std::to_string(n) +
                               " is above the reader's max_dim " +
                               std::to_string(o.max_dim));
    if (o.max_voxels > 0 && (uint64_t)nvox > o.max_voxels)
        fail(EC_EOVERFLOW, std::to_string(nvox) +
                               " voxels are above the reader's max_voxels " +
                               std::to_string(o.max_voxels));

    // Decode each slice once, writing int16; a value past int16 (rare)
    // restarts the decoding with float32 output.
    std::vector<int32_t> ivals;   // stored values of one slice
    std::vector<char> buf;
    void *data = NULL;
    size_t elem = 2;
    bool as_float = !integral;
    for (;;) {
        bool restart = false;
        elem = as_float ? 4 : 2;
        size_t bytes = nvox * elem;
        if (o.max_bytes > 0 && (uint64_t)bytes > o.max_bytes)
            fail(EC_EOVERFLOW, std::to_string(bytes) +
                                   " bytes of data are above the reader's "
                                   "max_bytes " +
                                   std::to_string(o.max_bytes));
        data = ec__io_alloc(&o, bytes);
        if (!data) fail(EC_ENOMEM, "out of memory");
        try {
            for (size_t k = 0; k < n && !restart; k++) {
                gdcm::ImageReader r;
                r.SetFileName(sl[k].file.c_str());
                if (!r.Read()) {
                    fail(EC_EFORMAT, base_name(sl[k].file) +
                                         ": GDCM cannot read the image");
                }
                const gdcm::Image &img = r.GetImage();
                const gdcm::PixelFormat &pf = img.GetPixelFormat();
                if (pf.GetSamplesPerPixel() != 1 ||
                    (pf.GetBitsAllocated() != 8 && pf.GetBitsAllocated() != 16) ||
                    img.GetColumns() != (unsigned)cols ||
                    img.GetRows() != (unsigned)rows ||
                    (img.GetNumberOfDimensions() == 3 && img.GetDimension(2) != 1)) {
                    fail(EC_EUNSUPPORTED,
                         base_name(sl[k].file) +
                             ": only single-frame greyscale 8- or 16-bit images "
                             "are supported");
                }
                unsigned long len = img.GetBufferLength();
                size_t want = (size_t)cols * (size_t)rows *
                              (pf.GetBitsAllocated() / 8);
                if (len < want) {
                    fail(EC_EFORMAT, base_name(sl[k].file) + ": pixel data too short");
                }
                buf.resize(len);
                ivals.resize((size_t)cols * (size_t)rows);
                if (!img.GetBuffer(buf.data())) {
                    const gdcm::TransferSyntax &ts = img.GetTransferSyntax();
                    fail(EC_EUNSUPPORTED,
                         base_name(sl[k].file) + ": transfer syntax " +
                             trim(sc.GetValue(sl[k].file.c_str(), kTransferSyntax)) +
                             " (" + gdcm::TransferSyntax::GetTSString(ts) +
                             ") cannot be decoded by this GDCM build");
                }
                const int bits = pf.GetBitsStored() ? pf.GetBitsStored()
                                                    : pf.GetBitsAllocated();
                if (bits < 1 || bits > pf.GetBitsAllocated()) {
                    fail(EC_EFORMAT, base_name(sl[k].file) + ": BitsStored " +
                                         std::to_string(bits) + " with " +
                                         std::to_string(pf.GetBitsAllocated()) +
                                         " bits allocated");
                }
                const bool sgn = pf.GetPixelRepresentation() == 1;
                const size_t npx = (size_t)cols * (size_t)rows;
                for (size_t p = 0; p < npx; p++) {
                    uint32_t raw;
                    if (pf.GetBitsAllocated() == 8) {
                        raw = (unsigned char)buf[p];
                    } else {
                        uint16_t w;
                        std::memcpy(&w, buf.data() + 2 * p, 2); // host order
                        raw = w;
                    }
                    raw &= (1u << bits) - 1u;
                    int32_t v = (int32_t)raw;
                    if (sgn && ((raw >> (bits - 1)) & 1u))
                        v = (int32_t)(raw | ~((1u << bits) - 1u));
                    ivals[p] = v;
                }
                // rows of the image run along +-y, columns along +-x: written
                // with x and y ascending in world space
                for (size_t p = 0; p < npx; p++) {
                    size_t i = p % (size_t)cols, j = p / (size_t)cols;
                    size_t oi = rx > 0 ? i : (size_t)cols - 1 - i;
                    size_t oj = cy > 0 ? j : (size_t)rows - 1 - j;
                    size_t at = (k * (size_t)rows + oj) * (size_t)cols + oi;
                    if (!as_float) {
                        int64_t h = (int64_t)ivals[p] * (int64_t)sl[k].slope +
                                    (int64_t)sl[k].intercept;
                        if (h < INT16_MIN || h > INT16_MAX) {
                            restart = true;
                            break;
                        }
                        int16_t w = (int16_t)h;
                        std::memcpy((char *)data + 2 * at, &w, 2);
                    } else {
                        float w = (float)((double)ivals[p] * sl[k].slope +
                                          sl[k].intercept);
                        std::memcpy((char *)data + 4 * at, &w, 4);
                    }
                }
            }
        } catch (...) {
            ec__io_free(&o, data); // a Fail, bad_alloc or GDCM exception
            throw;
        }
        if (!restart) break;
        ec__io_free(&o, data);
        data = NULL;
        as_float = true;
    }

    out->dims[0] = (int32_t)cols;
    out->dims[1] = (int32_t)rows;
    out->dims[2] = (int32_t)n;
    out->type = as_float ? EC_F32 : EC_I16;
    out->spacing[0] = (float)ps[1];
    out->spacing[1] = (float)ps[0];
    out->spacing[2] = (float)dz;
    // voxel (0,0,0) after the flips: the corner of least x and y
    out->origin[0] = (float)(rx > 0 ? sl[0].pos[0]
                                    : sl[0].pos[0] - (double)(cols - 1) * ps[1]);
    out->origin[1] = (float)(cy > 0 ? sl[0].pos[1]
                                    : sl[0].pos[1] - (double)(rows - 1) * ps[0]);
    out->origin[2] = (float)sl[0].pos[2];
    out->data = data;
    out->bytes = nvox * elem;
    out->allocator = o.allocator;
    return EC_OK;
}

} // namespace

static ec_status read_dicom(const char *dir, const ec_io_read_options *opt,
                            const char *series_uid, ec_io_volume *out,
                            char *msg, size_t msg_size)
{
    ec_io_read_options o;
    ec_status st;
    if (out) std::memset(out, 0, sizeof *out);
    if (!dir || !out) {
        ec__io_msg(msg, msg_size, "ec_io_read_dicom: NULL argument");
        return EC_EINVAL;
    }
    st = ec__io_options(opt, &o, "ec_io_read_dicom", msg, msg_size);
    if (st != EC_OK) return st;
    try {
        return read_series(dir, o, series_uid, out);
    } catch (const Fail &f) {
        ec__io_msg(msg, msg_size, "%s: %s", dir, f.msg.c_str());
        std::memset(out, 0, sizeof *out);
        return f.status;
    } catch (const std::bad_alloc &) {
        ec__io_msg(msg, msg_size, "%s: out of memory", dir);
        std::memset(out, 0, sizeof *out);
        return EC_ENOMEM;
    } catch (...) {
        ec__io_msg(msg, msg_size, "%s: GDCM failed", dir);
        std::memset(out, 0, sizeof *out);
        return EC_EFORMAT;
    }
}

extern "C" ec_status ec_io_read_dicom(const char *dir,
                                      const ec_io_read_options *opt,
                                      const char *series_uid,
                                      ec_io_volume *out, char *msg,
                                      size_t msg_size)
{
    char local[EC__IO_MSG_LOCAL] = "";
    char *m = msg && msg_size ? msg : local;
    size_t ms = msg && msg_size ? msg_size : sizeof local;
    return ec__io_report(opt, read_dicom(dir, opt, series_uid, out, m, ms), m);
}
