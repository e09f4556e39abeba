"""The library's optional I/O part (include/ec_io.h): volume readers (NRRD,
with gzip when zlib was found at build time; raw; a DICOM series when GDCM
was), transfer-function and camera-path text files, the interpolated
cameras of a fly-through, and the in-memory PNG encoders (when libpng was
found). ``io_features()`` tells which of these the build has. The EXR
writer is not built into the binding.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Optional, Tuple

import numpy as np

from ._core import Context, Volume, _Memory
from ._endocast import ffi, lib
from ._errors import InvalidArgument, make_error

_MSG = 1024

_TYPESTR = {
    lib.EC_U8: np.dtype(np.uint8).str,
    lib.EC_U16: np.dtype(np.uint16).str,
    lib.EC_I16: np.dtype(np.int16).str,
    lib.EC_F32: np.dtype(np.float32).str,
}

#: Reader limits a keyword may set (ec_io_read_options fields).
READ_LIMITS: Tuple[str, ...] = tuple(
    n for n, _ in ffi.typeof("ec_io_read_options").fields
    if n not in ("struct_size", "allocator", "flags"))


def io_features() -> Tuple[str, ...]:
    """The I/O features built in: a subset of ("dicom", "exr", "gzip",
    "png")."""
    f = lib.ec_io_features()
    names = [n[len("EC_IO_"):].lower() for n in dir(lib)
             if n.startswith("EC_IO_") and not n.startswith("EC_IO_READ_")]
    return tuple(n for n in sorted(names) if f & getattr(lib, "EC_IO_" + n.upper()))


def _options(limits: dict) -> Any:
    """An ec_io_read_options with the defaults, then the keywords."""
    o = ffi.new("ec_io_read_options *")
    lib.ec_io_read_options_init_size(o, ffi.sizeof("ec_io_read_options"))
    for k, v in limits.items():
        if k == "any_data_file":
            if v:
                o.flags |= lib.EC_IO_READ_ANY_DATA_FILE
            continue
        if k not in READ_LIMITS:
            raise TypeError("unknown reader limit %r (known: %s, any_data_file)"
                            % (k, ", ".join(READ_LIMITS)))
        try:
            setattr(o, k, v)
        except (TypeError, OverflowError) as e:
            raise InvalidArgument(lib.EC_EINVAL, "%s=%r: %s" % (k, v, e),
                                  "reader options") from None
    return o


def _path(path: Any) -> bytes:
    """A file name (str, bytes or os.PathLike) as bytes for C."""
    return os.fsencode(path)


def _fail(st: int, msg: Any, where: str, path: Any) -> Exception:
    """The exception of a failed reader, with its message."""
    text = ffi.string(msg).decode("utf-8", "replace")
    return make_error(st, text, "%s %s" % (where, path))


class _IoVolume:
    """Owns an ec_io_volume; frees its data when the last view goes."""

    __slots__ = ("v",)

    def __init__(self, v: Any) -> None:
        self.v = v

    def __del__(self) -> None:
        """Frees the reader's buffer."""
        v, self.v = self.v, None
        if v is not None:
            lib.ec_io_volume_free(v)


@dataclass
class NrrdVolume:
    """A volume read by read_nrrd or read_volume: array [z, y, x] (the
    reader's own memory, freed when the array goes), spacing and origin
    (x, y, z) mm."""

    array: np.ndarray
    spacing: Tuple[float, float, float]
    origin: Tuple[float, float, float]

    def volume(self, ctx: Optional[Context] = None) -> Volume:
        """A Volume that borrows the array."""
        return Volume(self.array, self.spacing, self.origin, copy=False, ctx=ctx)


def _wrap_volume(v: Any) -> NrrdVolume:
    """An NrrdVolume over a filled ec_io_volume (owned from now on)."""
    owner = _IoVolume(v)
    nx, ny, nz = (int(x) for x in v.dims)
    arr = np.asarray(_Memory(v.data, (nz, ny, nx), _TYPESTR[v.type], owner,
                             readonly=False))
    return NrrdVolume(arr, tuple(float(x) for x in v.spacing),  # type: ignore[arg-type]
                      tuple(float(x) for x in v.origin))  # type: ignore[arg-type]


def read_nrrd(path: Any, **limits: Any) -> NrrdVolume:
    """Reads a .nrrd or .nhdr file with ec_io_read_nrrd (no copy is made:
    the array wraps the reader's buffer).

    Keywords set the reader limits (max_dim, max_voxels, max_bytes,
    max_ratio, max_records; 0: no limit) and any_data_file=True allows a
    detached header to name a data file outside its directory.
    """
    opt = _options(limits)
    v = ffi.new("ec_io_volume *")
    msg = ffi.new("char[]", _MSG)
    st = lib.ec_io_read_nrrd(_path(path), opt, v, msg, _MSG)
    if st != lib.EC_OK:
        lib.ec_io_volume_free(v)
        raise _fail(st, msg, "reading", path)
    return _wrap_volume(v)


_RAW_TYPES = {"u8": lib.EC_U8, "u16": lib.EC_U16, "i16": lib.EC_I16,
              "f32": lib.EC_F32}


def _raw_type(t: Any) -> int:
    """EC_U8 .. EC_F32 from a name (u8, u16, i16, f32, as the CLI's
    --type), a numpy dtype or an int."""
    if isinstance(t, str) and t.lower() in _RAW_TYPES:
        return _RAW_TYPES[t.lower()]
    if isinstance(t, int) and not isinstance(t, bool):
        return t
    try:
        dt = np.dtype(t)
    except TypeError:
        dt = None
    for code, ts in _TYPESTR.items():
        if dt is not None and dt.str == ts:
            return code
    raise InvalidArgument(lib.EC_EINVAL, "raw voxel type %r: expected one of "
                          "u8, u16, i16, f32" % (t,), "read_volume")


def read_volume(path: Any, dims: Optional[Tuple[int, int, int]] = None,
                type: Any = None, spacing: Optional[Tuple[float, float, float]] = None,
                series: Optional[str] = None, **limits: Any) -> NrrdVolume:
    """Reads a volume with the library's readers, chosen as endocast-render
    --volume chooses them: a directory is one DICOM series
    (ec_io_read_dicom; ``series`` picks a SeriesInstanceUID when it holds
    several; builds without GDCM raise Unsupported), a .nrrd/.nhdr file
    NRRD (ec_io_read_nrrd), any other file headerless raw data
    (ec_io_read_raw) of ``dims`` (nx, ny, nz) voxels of ``type`` ("u8",
    "u16", "i16", "f32" or a numpy dtype), little endian, with ``spacing``
    (x, y, z) mm (default 1, 1, 1; origin 0).

    Keywords set the reader limits as for read_nrrd. The array wraps the
    reader's buffer (no copy).
    """
    p = os.fspath(path)
    name = os.fsdecode(p).lower()
    opt = _options(limits)
    v = ffi.new("ec_io_volume *")
    msg = ffi.new("char[]", _MSG)
    is_dir = os.path.isdir(p)
    if not is_dir and (dims is None) != (type is None):
        raise InvalidArgument(lib.EC_EINVAL, "a raw volume needs both dims "
                              "and type", "read_volume")
    if is_dir or name.endswith((".nrrd", ".nhdr")):
        if dims is not None or type is not None or spacing is not None:
            raise InvalidArgument(lib.EC_EINVAL, "dims/type/spacing are for "
                                  "raw volumes; %s is %s" % (
                                      os.fsdecode(p),
                                      "a directory" if is_dir else "NRRD"),
                                  "read_volume")
    if series is not None and not is_dir:
        raise InvalidArgument(lib.EC_EINVAL, "series is for a DICOM "
                              "directory; %s is not a directory"
                              % os.fsdecode(p), "read_volume")
    if is_dir:
        st = lib.ec_io_read_dicom(_path(p), opt, series.encode()
                                  if series else ffi.NULL, v, msg, _MSG)
    elif name.endswith((".nrrd", ".nhdr")):
        st = lib.ec_io_read_nrrd(_path(p), opt, v, msg, _MSG)
    else:
        if dims is None:
            raise InvalidArgument(lib.EC_EINVAL, "raw volume %s needs dims "
                                  "and type (or use a .nrrd/.nhdr file)"
                                  % os.fsdecode(p), "read_volume")
        try:
            d = [int(x) for x in dims]
            sp = [1.0, 1.0, 1.0] if spacing is None else [float(x) for x in spacing]
        except (TypeError, ValueError):
            raise InvalidArgument(lib.EC_EINVAL, "dims and spacing must be 3 "
                                  "numbers each", "read_volume") from None
        if len(d) != 3 or len(sp) != 3:
            raise InvalidArgument(lib.EC_EINVAL, "dims and spacing must be 3 "
                                  "numbers each", "read_volume")
        try:
            cd = ffi.new("int32_t[3]", d)
        except OverflowError as e:
            raise InvalidArgument(lib.EC_EINVAL, "dims %r: %s" % (d, e),
                                  "read_volume") from None
        st = lib.ec_io_read_raw(_path(p), opt, cd, _raw_type(type),
                                ffi.new("float[3]", sp), v, msg, _MSG)
    if st != lib.EC_OK:
        lib.ec_io_volume_free(v)
        raise _fail(st, msg, "reading", path)
    return _wrap_volume(v)


def _records(fn: Any, path: Any, width: int, limits: dict, where: str) -> np.ndarray:
    """Runs a text reader; its records as an (n, width) float32 copy."""
    opt = _options(limits)
    p = ffi.new("float **")
    n = ffi.new("int32_t *")
    msg = ffi.new("char[]", _MSG)
    st = fn(_path(path), opt, p, n, msg, _MSG)
    try:
        if st != lib.EC_OK:
            raise _fail(st, msg, where, path)
        count = int(n[0])
        if count == 0:
            return np.empty((0, width), dtype=np.float32)
        out = np.frombuffer(ffi.buffer(p[0], 4 * width * count),
                            dtype=np.float32).reshape(count, width).copy()
    finally:
        if p[0] != ffi.NULL:
            lib.ec_io_free(opt, p[0])
    return out


def read_tf(path: Any, **limits: Any) -> np.ndarray:
    """Transfer-function nodes "value r g b a" of a text file
    (ec_io_read_tf) as an (n, 5) float32 array."""
    return _records(lib.ec_io_read_tf, path, 5, limits, "reading transfer function")


def read_path(path: Any, **limits: Any) -> np.ndarray:
    """Cameras "x y z dx dy dz ux uy uz" of a path file (ec_io_read_path)
    as an (n, 9) float32 array: eye, dir and up of each camera."""
    return _records(lib.ec_io_read_path, path, 9, limits, "reading camera path")


def path_frames(cameras: Any, frames: int) -> np.ndarray:
    """The cameras of a fly-through of ``frames`` frames along a path
    (ec_io_path_frames, as endocast-render --path --frames): cameras is an
    (n, 9) array of eye, dir, up (read_path's rows). Up to n frames pick
    cameras evenly (the first and the last included); more frames follow a
    centripetal Catmull-Rom spline through the eyes at constant speed, dir
    and up slerped. Returns a (frames, 9) float32 array."""
    cams = np.ascontiguousarray(cameras, dtype=np.float32)
    if cams.ndim != 2 or cams.shape[1] != 9 or cams.shape[0] < 1:
        raise InvalidArgument(lib.EC_EINVAL, "cameras must be an (n, 9) array "
                              "with n >= 1, not shape %r" % (cams.shape,),
                              "path_frames")
    try:
        nf = int(frames)
        n = int(cams.shape[0])
        ffi.new("int32_t *", nf)
        ffi.new("int32_t *", n)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgument(lib.EC_EINVAL, "frames must be an int32, not %r"
                              % (frames,), "path_frames") from None
    opt = _options({})
    p = ffi.new("float **")
    msg = ffi.new("char[]", _MSG)
    st = lib.ec_io_path_frames(ffi.from_buffer("float[]", cams), n, nf, opt,
                               p, msg, _MSG)
    try:
        if st != lib.EC_OK:
            raise _fail(st, msg, "interpolating", "%d cameras into %d frames"
                        % (n, nf))
        out = np.frombuffer(ffi.buffer(p[0], 4 * 9 * nf),
                            dtype=np.float32).reshape(nf, 9).copy()
    finally:
        if p[0] != ffi.NULL:
            lib.ec_io_free(opt, p[0])
    return out


def _image_rows(img: Any, channels: int, what: str) -> Tuple[np.ndarray, int]:
    """A float32 image whose rows the encoder can read in place (x and
    channels contiguous, rows any positive stride), and its row bytes."""
    a = np.asarray(img)
    if a.dtype != np.float32:
        a = a.astype(np.float32)
    want = 3 if channels > 1 else 2
    if a.ndim != want or (channels > 1 and a.shape[2] != channels):
        raise InvalidArgument(lib.EC_EINVAL, "%s must be a (height, width%s) "
                              "array, not shape %r" % (
                                  what, ", %d" % channels if channels > 1 else "",
                                  a.shape), what)
    inner_ok = a.strides[1] == 4 * channels and (channels == 1 or a.strides[2] == 4)
    if not inner_ok or a.strides[0] < 4 * channels * a.shape[1] or \
            not a.dtype.isnative:
        a = np.ascontiguousarray(a)
    return a, int(a.strides[0])


def _encode(fn: Any, img: Any, channels: int, what: str, *extra: float) -> bytes:
    a, row_bytes = _image_rows(img, channels, what)
    h, w = int(a.shape[0]), int(a.shape[1])
    opt = _options({})
    out = ffi.new("void **")
    n = ffi.new("size_t *")
    msg = ffi.new("char[]", _MSG)
    ptr = ffi.cast("const float *", a.__array_interface__["data"][0])
    try:
        st = fn(ptr, w, h, row_bytes, *extra, opt, out, n, msg, _MSG)
    except OverflowError as e:
        raise InvalidArgument(lib.EC_EINVAL, "%s: %s" % (what, e), what) from None
    try:
        if st != lib.EC_OK:
            raise _fail(st, msg, "encoding", "a %dx%d PNG" % (w, h))
        return bytes(ffi.buffer(out[0], n[0]))
    finally:
        if out[0] != ffi.NULL:
            lib.ec_io_free(opt, out[0])


def encode_png(rgba: Any) -> bytes:
    """The 8-bit RGBA PNG of a premultiplied float RGBA image (height,
    width, 4), each channel round(255 * clamp(v, 0, 1)) (ec_io_encode_png):
    the bytes endocast-render --out FILE.png writes for the same image.
    Raises Unsupported when the build has no libpng."""
    return _encode(lib.ec_io_encode_png, rgba, 4, "rgba")


def encode_png_gray(plane: Any, lo: float, hi: float) -> bytes:
    """The 8-bit grey PNG of a float plane (height, width) mapped from
    [lo, hi] to [255, 0] (lo > hi: larger values brighter), non-finite
    values black (ec_io_encode_png_gray)."""
    return _encode(lib.ec_io_encode_png_gray, plane, 1, "plane", float(lo),
                   float(hi))
