"""Readers of the library's optional I/O part (include/ec_io.h).

This build of the binding has the readers (NRRD with gzip when zlib was
found at build time, raw, transfer-function and camera-path text files);
the PNG and EXR writers are not built into it.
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
    """The I/O features built in: a subset of ("png", "exr", "gzip")."""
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
    """A volume read by read_nrrd: array [z, y, x] (the reader's own
    memory, freed when the array goes), spacing and origin (x, y, z) mm."""

    array: np.ndarray
    spacing: Tuple[float, float, float]
    origin: Tuple[float, float, float]

    def volume(self, ctx: Optional[Context] = None) -> Volume:
        """A Volume that borrows the array."""
        return Volume(self.array, self.spacing, self.origin, copy=False, ctx=ctx)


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
    owner = _IoVolume(v)
    if st != lib.EC_OK:
        raise _fail(st, msg, "reading", path)
    nx, ny, nz = (int(x) for x in v.dims)
    arr = np.asarray(_Memory(v.data, (nz, ny, nx), _TYPESTR[v.type], owner,
                             readonly=False))
    return NrrdVolume(arr, tuple(float(x) for x in v.spacing),  # type: ignore[arg-type]
                      tuple(float(x) for x in v.origin))  # type: ignore[arg-type]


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
