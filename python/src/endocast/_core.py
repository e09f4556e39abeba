"""Core objects: Context, Volume, Pyramid, TransferFunction, Renderer.

Life cycle. Every C object is owned by a private handle that holds strong
references to the handles it depends on: a renderer's handle holds its
pyramid's, a pyramid's its volume's, a volume's its ctx's and the numpy
array it borrows. A handle destroys its C object only once all its
children are gone, so the library's rule (render before pyramid before
volume before ctx) always holds, even when the garbage collector
finalises a reference cycle in arbitrary order. ``close()`` on a public
object drops that object's reference: the C object is destroyed at once
unless something still uses it (a child object, a numpy view of a
renderer's buffers, a render in progress), and then as soon as that goes.

Threads. cffi releases the GIL around every C call, so renders on
separate Renderer objects run in parallel from separate Python threads.
Setup calls on one Context are serialised by a lock (the library requires
a ctx to be used from one thread at a time). One Renderer runs one call
at a time; a second concurrent call raises BadState.
"""

from __future__ import annotations

import threading
import warnings
from dataclasses import asdict, dataclass
from typing import (Any, Callable, Dict, Iterable, List, Mapping, Optional,
                    Sequence, Tuple, Union)

import numpy as np

from ._endocast import ffi, lib
from ._errors import (BadState, DtypeError, EndocastError, InvalidArgument,
                      make_error)

Vec3 = Sequence[float]

# ------------------------------------------------------------ names


def _enum_names(prefix: str) -> Dict[str, int]:
    """{lower-case suffix: value} of the header's enum constants PREFIX*."""
    return {n[len(prefix):].lower(): getattr(lib, n) for n in dir(lib)
            if n.startswith(prefix)}


def _names_from(fn: Callable[[int], Any], values: Iterable[int]) -> Dict[str, int]:
    """{name: value} from a library *_name function over values (values
    it has no name for are left out)."""
    out = {}
    for v in values:
        p = fn(v)
        if p != ffi.NULL:
            out[ffi.string(p).decode()] = v
    return out


METHODS: Dict[str, int] = _names_from(lib.ec_method_name, range(lib.EC_N_METHODS))
GRADIENTS: Dict[str, int] = _names_from(lib.ec_gradient_name,
                                        range(lib.EC_N_GRADIENTS))
ISAS: Dict[str, int] = _names_from(lib.ec_isa_name,
                                   sorted(_enum_names("EC_ISA_").values()))
INTERPS: Dict[str, int] = _enum_names("EC_INTERP_")
PRECISIONS: Dict[str, int] = _enum_names("EC_PRECISION_")
OUTPUTS: Dict[str, int] = _enum_names("EC_OUT_")

_DTYPES: Dict[np.dtype, int] = {
    np.dtype(np.uint8): lib.EC_U8,
    np.dtype(np.uint16): lib.EC_U16,
    np.dtype(np.int16): lib.EC_I16,
    np.dtype(np.float32): lib.EC_F32,
}


def _from_name(kind: str, value: Union[str, int],
               parse: Optional[Callable[[bytes, Any], int]],
               table: Mapping[str, int]) -> int:
    """An enum value from its name (through the library's *_from_name
    function when it has one) or from an int."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return int(value)
    if not isinstance(value, str):
        raise InvalidArgument(lib.EC_EINVAL, "%s must be a name or an int, not %r"
                              % (kind, value), kind)
    if parse is not None:
        out = ffi.new("int32_t *")
        if parse(value.encode(), out) == lib.EC_OK:
            return int(out[0])
    elif value.lower() in table:
        return table[value.lower()]
    raise InvalidArgument(lib.EC_EINVAL, "unknown %s %r (expected one of: %s)"
                          % (kind, value, ", ".join(table)), kind)


def method_value(method: Union[str, int]) -> int:
    """EC_BRUTE .. EC_DISTANCE from a method name ("progressive", ...)."""
    return _from_name("method", method, lib.ec_method_from_name, METHODS)


def _isa_value(isa: Union[str, int]) -> int:
    """EC_ISA_* from a name (ec_isa_from_name) or an int."""
    return _from_name("isa", isa, lib.ec_isa_from_name, ISAS)


def _gradient_value(g: Union[str, int]) -> int:
    """EC_GRADIENT_* from a name (ec_gradient_from_name) or an int."""
    return _from_name("gradient", g, lib.ec_gradient_from_name, GRADIENTS)


def _interp_value(v: Union[str, int]) -> int:
    """EC_INTERP_* from a name ("trilinear", "nearest") or an int."""
    return _from_name("interp", v, None, INTERPS)


def _precision_value(v: Union[str, int]) -> int:
    """EC_PRECISION_* from a name ("float", "double") or an int."""
    return _from_name("precision", v, None, PRECISIONS)


def _shade_value(v: Union[bool, int, str]) -> int:
    """ec_settings.shade (0 or 1) from a bool, an int or "on"/"off"."""
    if isinstance(v, str):
        if v.lower() in ("on", "true", "yes", "1"):
            return 1
        if v.lower() in ("off", "false", "no", "0"):
            return 0
        raise InvalidArgument(lib.EC_EINVAL, "shade %r: expected on or off" % v,
                              "shade")
    return 1 if v else 0


_CONVERTERS: Dict[str, Callable[[Any], int]] = {
    "method": method_value,
    "isa": _isa_value,
    "gradient": _gradient_value,
    "interp": _interp_value,
    "precision": _precision_value,
    "shade": _shade_value,
}

#: Every ec_settings field a keyword may set (read from the header's struct).
SETTINGS_FIELDS: Tuple[str, ...] = tuple(
    name for name, _ in ffi.typeof("ec_settings").fields if name != "struct_size")
#: Short keyword names for settings fields.
SETTINGS_ALIASES: Dict[str, str] = {"ert": "ert_eps"}


def _settings(values: Mapping[str, Any]) -> Any:
    """An ec_settings initialised by ec_settings_init_size, then the keywords."""
    s = ffi.new("ec_settings *")
    lib.ec_settings_init_size(s, ffi.sizeof("ec_settings"))
    for key, value in values.items():
        name = SETTINGS_ALIASES.get(key, key)
        if name not in SETTINGS_FIELDS:
            raise TypeError("unknown setting %r (known: %s)" % (
                key, ", ".join(SETTINGS_FIELDS + tuple(SETTINGS_ALIASES))))
        if value is None:
            continue  # keep the library's default
        conv = _CONVERTERS.get(name)
        if conv is not None:
            value = conv(value)
        try:
            setattr(s, name, value)
        except (TypeError, OverflowError) as e:
            raise InvalidArgument(lib.EC_EINVAL, "setting %s=%r: %s"
                                  % (key, value, e), "settings") from None
    return s


def _vec3(v: Vec3, what: str) -> List[float]:
    """Three floats from a sequence, or InvalidArgument naming what."""
    try:
        out = [float(x) for x in v]
    except (TypeError, ValueError):
        raise InvalidArgument(lib.EC_EINVAL, "%s must be 3 numbers, not %r"
                              % (what, v), what) from None
    if len(out) != 3:
        raise InvalidArgument(lib.EC_EINVAL, "%s must have 3 components, has %d"
                              % (what, len(out)), what)
    return out


# ----------------------------------------------------------- handles


class _Handle:
    """Owns one C object, the handles of its parents and other references
    it needs (a borrowed array).

    A handle counts its live children. It destroys its C object when it
    goes away and has no child left; if it still has some (possible when a
    cycle of garbage is finalised in arbitrary order, e.g. at interpreter
    exit), the last child to go destroys it, so children always go first.
    """

    __slots__ = ("ptr", "_destroy", "_parents", "_keep", "_what",
                 "_children", "_dying", "__weakref__")

    def __init__(self, ptr: Any, destroy: Callable[[Any], Any],
                 parents: Tuple["_Handle", ...], keep: Tuple[Any, ...],
                 what: str) -> None:
        self.ptr = ptr
        self._destroy = destroy
        self._parents = parents
        self._keep = keep
        self._what = what
        self._children = 0
        self._dying = False
        for p in parents:
            p._children += 1

    def __del__(self) -> None:
        """Destroys the C object now, or when the last child goes."""
        self._dying = True
        self._release()

    def _release(self) -> None:
        """Destroys the C object if no child is left, then lets parents
        that are already dying go too."""
        if self._children or self.ptr is None:
            return
        ptr, self.ptr = self.ptr, None
        st = self._destroy(ptr)
        if st:  # the C object still uses its parents: keep them all
            try:
                warnings.warn("endocast: destroying a %s failed (status %d); "
                              "it is leaked" % (self._what, st), RuntimeWarning)
            except Exception:
                pass
            return
        parents, self._parents, self._keep = self._parents, (), ()
        for p in parents:
            p._children -= 1
            if p._dying:
                p._release()


class Context:
    """An ec_ctx: limits and the last error message of setup calls.

    Each Volume and TransferFunction makes its own Context unless one is
    given; pass one to share limits. Setup calls on a Context are
    serialised by a lock.

    Args:
        max_volume_bytes: largest volume accepted (0: no limit).
        max_dim: largest nx/ny/nz accepted (0: the library's 32768).
        max_render_bytes: most memory one renderer may hold (0: no limit).
    """

    def __init__(self, max_volume_bytes: int = 0, max_dim: int = 0,
                 max_render_bytes: int = 0) -> None:
        desc = ffi.new("ec_ctx_desc *")
        lib.ec_ctx_desc_init_size(desc, ffi.sizeof("ec_ctx_desc"))
        try:
            desc.max_volume_bytes = max_volume_bytes
            desc.max_dim = max_dim
            desc.max_render_bytes = max_render_bytes
        except (TypeError, OverflowError) as e:
            raise InvalidArgument(lib.EC_EINVAL, str(e), "Context") from None
        out = ffi.new("ec_ctx **")
        st = lib.ec_ctx_create(desc, out)
        if st != lib.EC_OK:
            raise make_error(st, "", "ec_ctx_create")
        self._h = _Handle(out[0], lib.ec_ctx_destroy, (), (), "ctx")
        self._lock = threading.RLock()

    @property
    def last_error(self) -> str:
        """The message of the last failed setup call on this ctx."""
        return ffi.string(lib.ec_ctx_last_error(self._h.ptr)).decode("utf-8", "replace")

    def _call(self, where: str, fn: Callable[..., int], *args: Any) -> None:
        """Runs a setup call under the lock; raises with the ctx's message."""
        with self._lock:
            st = fn(*args)
            if st != lib.EC_OK:
                raise make_error(st, self.last_error, where)


def _ctx_or_new(ctx: Optional[Context]) -> Context:
    """ctx, or a new Context when it is None."""
    if ctx is None:
        return Context()
    if not isinstance(ctx, Context):
        raise InvalidArgument(lib.EC_EINVAL, "ctx must be an endocast.Context",
                              "ctx")
    return ctx


class _Closable:
    """Base of the public objects that own a handle."""

    _h: Optional[_Handle]
    _kind = "object"

    def _handle(self) -> _Handle:
        """The handle, or BadState once closed."""
        h = self._h
        if h is None:
            raise BadState(lib.EC_EBADSTATE, "this %s is closed" % self._kind,
                           type(self).__name__)
        return h

    def close(self) -> None:
        """Drops this object's reference to its C object. It is destroyed
        now, or as soon as nothing else uses it (children, output views, a
        render in progress). Further calls on this object raise BadState."""
        self._h = None

    @property
    def closed(self) -> bool:
        """True after close()."""
        return self._h is None

    def __enter__(self: Any) -> Any:
        """The object itself; close() at the end of the with block."""
        return self

    def __exit__(self, *exc: Any) -> None:
        """Calls close()."""
        self.close()


# ------------------------------------------------------------ volume


def _borrow_problem(a: np.ndarray) -> Optional[str]:
    """Why the library cannot read a in place (None: it can)."""
    e = a.itemsize
    sz, sy, sx = a.strides
    nz, ny, nx = a.shape
    if not a.dtype.isnative:
        return "byte order is not native"
    if sx != e:
        return "x (the last axis) is not contiguous (stride %d, item %d)" % (sx, e)
    if sy <= 0 or sz <= 0 or sy % e or sz % e:
        return "strides %r are not positive multiples of the item size %d" % (
            a.strides, e)
    if sy < nx * e or sz < ny * sy:
        return "strides %r overlap or are not ordered [z, y, x]" % (a.strides,)
    if a.__array_interface__["data"][0] % e:
        return "data are not aligned to the item size"
    return None


class Volume(_Closable):
    """A scalar volume (ec_volume) from a numpy array indexed [z, y, x].

    Args:
        array: 3-D array of uint8, uint16, int16 or float32, indexed
            [z, y, x] with x fastest in memory (a SimpleITK
            GetArrayViewFromImage array, a stack of pydicom slices, pynrrd
            with index_order='C'). Each axis needs at least 2 voxels.
        spacing: voxel size (x, y, z) in mm.
        origin: world position (x, y, z) of voxel [0, 0, 0] in mm.
        copy: False (default): borrow the array without copying
            (EC_VOLUME_BORROW with the array's strides); raises
            InvalidArgument if that is impossible (x not contiguous,
            negative, unordered or unaligned strides, non-native byte
            order). None: borrow if possible, else copy. True: always keep
            a private copy, so the caller may change or drop the array.
            A borrowed array is kept alive while the volume (or anything
            built on it) lives, and must not be modified meanwhile: the
            pyramid's block bounds would no longer hold.
        ctx: the Context to create it in (default: a new one).
    """

    _kind = "volume"

    def __init__(self, array: np.ndarray, spacing: Vec3,
                 origin: Vec3 = (0.0, 0.0, 0.0), copy: Optional[bool] = False,
                 ctx: Optional[Context] = None) -> None:
        self._h = None
        if not isinstance(array, np.ndarray):
            raise InvalidArgument(lib.EC_EINVAL, "array must be a numpy.ndarray, "
                                  "not %s" % type(array).__name__, "Volume")
        if array.ndim != 3:
            raise InvalidArgument(lib.EC_EINVAL, "array must be 3-D [z, y, x], "
                                  "has shape %r" % (array.shape,), "Volume")
        dt = array.dtype.newbyteorder("=") if array.dtype.byteorder != "|" else array.dtype
        if dt not in _DTYPES:
            raise DtypeError(lib.EC_EINVAL, "dtype %s not supported (uint8, "
                             "uint16, int16 or float32)" % array.dtype, "Volume")
        sp = _vec3(spacing, "spacing")
        org = _vec3(origin, "origin")
        ctx = _ctx_or_new(ctx)

        problem = _borrow_problem(array)
        if copy is False and problem is not None:
            raise InvalidArgument(lib.EC_EINVAL, "cannot borrow the array (%s); "
                                  "pass copy=None or copy=True to copy it"
                                  % problem, "Volume")
        src = array
        borrow = True
        if problem is not None:
            # A private packed copy, borrowed: one copy, not two.
            src = np.ascontiguousarray(array, dtype=dt)
        elif copy is True:
            borrow = False  # the library copies (packed)

        nz, ny, nx = src.shape
        d = ffi.new("ec_volume_desc *")
        lib.ec_volume_desc_init_size(d, ffi.sizeof("ec_volume_desc"))
        d.nx, d.ny, d.nz = nx, ny, nz
        d.type = _DTYPES[dt]
        d.spacing = sp
        d.origin = org
        d.data = ffi.cast("const void *", src.__array_interface__["data"][0])
        d.row_stride = src.strides[1]
        d.slice_stride = src.strides[0]
        d.flags = lib.EC_VOLUME_BORROW if borrow else 0
        out = ffi.new("ec_volume **")
        ctx._call("ec_volume_create", lib.ec_volume_create, ctx._h.ptr, d, out)
        self._h = _Handle(out[0], lib.ec_volume_destroy, (ctx._h,),
                          (src,) if borrow else (), "volume")
        self.ctx: Context = ctx
        self.shape: Tuple[int, int, int] = (nz, ny, nx)
        self.dtype: np.dtype = dt
        self.spacing: Tuple[float, float, float] = tuple(float(x) for x in d.spacing)  # type: ignore[assignment]
        self.origin: Tuple[float, float, float] = tuple(float(x) for x in d.origin)  # type: ignore[assignment]
        #: True when the volume reads the caller's array in place.
        self.borrowed: bool = borrow and src is array
        #: The array the volume reads (the caller's, or the binding's own
        #: packed copy); None when the library holds its own copy.
        self.array: Optional[np.ndarray] = src if borrow else None

    @property
    def nbytes(self) -> int:
        """Voxel bytes of the volume (packed)."""
        nz, ny, nx = self.shape
        return nz * ny * nx * self.dtype.itemsize

    def __repr__(self) -> str:
        return "<endocast.Volume %s %s spacing=%s%s>" % (
            "x".join(map(str, self.shape[::-1])), self.dtype, self.spacing,
            " borrowed" if self.borrowed else "")


class Pyramid(_Closable):
    """The min/max block hierarchy of a volume (ec_pyramid_build).

    Args:
        volume: the Volume (kept alive by the pyramid).
        leaf: leaf block size in cells, EC_LEAF_MIN..EC_LEAF_MAX (0: 4).
    """

    _kind = "pyramid"

    def __init__(self, volume: Volume, leaf: int = lib.EC_LEAF_DEFAULT) -> None:
        self._h = None
        if not isinstance(volume, Volume):
            raise InvalidArgument(lib.EC_EINVAL, "volume must be an "
                                  "endocast.Volume", "Pyramid")
        vh = volume._handle()
        ctx = volume.ctx
        out = ffi.new("ec_pyramid **")
        try:
            leaf = int(leaf)
            ctx._call("ec_pyramid_build", lib.ec_pyramid_build, ctx._h.ptr,
                      vh.ptr, leaf, out)
        except OverflowError as e:
            raise InvalidArgument(lib.EC_EINVAL, "leaf %r: %s" % (leaf, e),
                                  "ec_pyramid_build") from None
        self._h = _Handle(out[0], lib.ec_pyramid_destroy, (vh, ctx._h), (),
                          "pyramid")
        self.volume: Volume = volume
        self.ctx: Context = ctx
        self.leaf: int = leaf if leaf else lib.EC_LEAF_DEFAULT


class TransferFunction(_Closable):
    """A transfer function table (ec_tf).

    Args:
        nodes: sequence of (value, r, g, b, a) with strictly ascending
            values; the table is the piecewise-linear node function
            (ec_tf_create_from_nodes).
        entries: table size (<= 0: 4096).
        l_ref: reference length (mm) of the opacities; <= 0: the volume's
            smallest spacing.
        ctx: the Context to create it in (default: a new one).
    """

    _kind = "transfer function"

    def __init__(self, nodes: Union[Sequence[Sequence[float]], np.ndarray],
                 entries: int = 4096, l_ref: float = 0.0,
                 ctx: Optional[Context] = None) -> None:
        self._h = None
        arr = _float_rows(nodes, 5, "nodes")
        ctx = _ctx_or_new(ctx)
        out = ffi.new("ec_tf **")
        ctx._call("ec_tf_create_from_nodes", lib.ec_tf_create_from_nodes,
                  ctx._h.ptr, ffi.from_buffer("float[]", arr), arr.shape[0],
                  int(entries), float(l_ref), out)
        self._h = _Handle(out[0], _tf_destroy, (ctx._h,), (),
                          "transfer function")
        self.ctx: Context = ctx
        self.nodes: np.ndarray = arr

    @classmethod
    def from_table(cls, rgba: Union[Sequence[Sequence[float]], np.ndarray],
                   lo: float, hi: float, l_ref: float = 0.0,
                   ctx: Optional[Context] = None) -> "TransferFunction":
        """A transfer function from a table of m >= 2 (r, g, b, a) entries
        over [lo, hi] (ec_tf_create)."""
        arr = _float_rows(rgba, 4, "rgba")
        ctx = _ctx_or_new(ctx)
        out = ffi.new("ec_tf **")
        ctx._call("ec_tf_create", lib.ec_tf_create, ctx._h.ptr,
                  ffi.from_buffer("float[]", arr), arr.shape[0], float(lo),
                  float(hi), float(l_ref), out)
        self = cls.__new__(cls)
        self._h = _Handle(out[0], _tf_destroy, (ctx._h,), (),
                          "transfer function")
        self.ctx = ctx
        self.nodes = None  # type: ignore[assignment]
        return self


def _tf_destroy(ptr: Any) -> int:
    """ec_tf_destroy, which returns nothing, as a status-returning call."""
    lib.ec_tf_destroy(ptr)
    return 0


def _float_rows(rows: Any, width: int, what: str) -> np.ndarray:
    """rows as a C-contiguous float32 (n, width) array, or InvalidArgument."""
    try:
        arr = np.ascontiguousarray(rows, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise InvalidArgument(lib.EC_EINVAL, "%s: %s" % (what, e), what) from None
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InvalidArgument(lib.EC_EINVAL, "%s must be rows of %d numbers, "
                              "has shape %r" % (what, width, arr.shape), what)
    return arr


# ----------------------------------------------------------- stats


@dataclass(frozen=True)
class LevelStats:
    """Statistics of one level (ec_level_stats)."""

    level: int
    interval: int
    rays: int
    samples: int
    skipped: int
    ms: float

    @classmethod
    def _from_c(cls, s: Any) -> "LevelStats":
        """From an ec_level_stats."""
        return cls(int(s.level), int(s.interval), int(s.rays), int(s.samples),
                   int(s.skipped), float(s.ms))


@dataclass(frozen=True)
class FrameStats:
    """Statistics of one frame (ec_frame_stats), plus ``cancelled``: True
    when the level callback stopped the render (EC_ECANCELLED)."""

    n_levels: int
    rays: int
    samples: int
    skipped: int
    ms: float
    prepass_ms: float
    levels: Tuple[LevelStats, ...]
    isa: str
    classify_ms: float
    distance_ms: float
    distance_bytes: int
    cancelled: bool = False

    @classmethod
    def _from_c(cls, s: Any, cancelled: bool) -> "FrameStats":
        """From an ec_frame_stats."""
        n = max(0, min(int(s.n_levels), lib.EC_MAX_LEVELS))
        isa = lib.ec_isa_name(s.isa)
        return cls(
            n_levels=int(s.n_levels), rays=int(s.rays), samples=int(s.samples),
            skipped=int(s.skipped), ms=float(s.ms),
            prepass_ms=float(s.prepass_ms),
            levels=tuple(LevelStats._from_c(s.levels[i]) for i in range(n)),
            isa=ffi.string(isa).decode() if isa != ffi.NULL else str(int(s.isa)),
            classify_ms=float(s.classify_ms), distance_ms=float(s.distance_ms),
            distance_bytes=int(s.distance_bytes), cancelled=cancelled)

    def as_dict(self) -> Dict[str, Any]:
        """The statistics as a plain dict (levels as dicts)."""
        return asdict(self)


@dataclass(frozen=True)
class LevelInfo:
    """What the level callback receives (ec_level_info).

    rgba (height, width, 4), depth, skip and alpha (height, width) are
    read-only float32 views of the renderer's own buffers (None for
    outputs not requested). The library defines them only during the
    callback: a later level or run overwrites them, so copy what you keep.
    Pixels not cast yet show the cast pixel at (x - x % interval,
    y - y % interval).
    """

    level: int
    n_levels: int
    interval: int
    width: int
    height: int
    stats: LevelStats
    rgba: Optional[np.ndarray]
    depth: Optional[np.ndarray]
    skip: Optional[np.ndarray]
    alpha: Optional[np.ndarray]


#: A level callback: return True to stop the render after this level.
LevelCallback = Callable[[LevelInfo], Optional[bool]]


class _Memory:
    """Exposes C memory to numpy and keeps its owner alive."""

    __slots__ = ("__array_interface__", "_owner")

    def __init__(self, ptr: Any, shape: Tuple[int, ...], typestr: str,
                 owner: Any, readonly: bool = True) -> None:
        self.__array_interface__ = {
            "shape": shape, "typestr": typestr, "version": 3,
            "data": (int(ffi.cast("uintptr_t", ptr)), readonly),
        }
        self._owner = owner


_F32 = np.dtype(np.float32).str


def _plane(ptr: Any, h: int, w: int, c: int, owner: Any) -> Optional[np.ndarray]:
    """A read-only (h, w[, c]) float32 view of a buffer (None for NULL)
    that keeps owner alive."""
    if ptr == ffi.NULL:
        return None
    shape = (h, w, c) if c > 1 else (h, w)
    return np.asarray(_Memory(ptr, shape, _F32, owner))


class _RunState:
    """What the level callback trampoline needs during one run."""

    __slots__ = ("callback", "handle", "error")

    def __init__(self, callback: LevelCallback, handle: _Handle) -> None:
        self.callback = callback
        self.handle = handle
        self.error: Optional[BaseException] = None


@ffi.def_extern(error=1)
def _endocast_level_cb(user: Any, info: Any) -> int:
    """The ec_level_fn the library calls: runs the Python callback; an
    exception is stored for run() to re-raise and stops the render."""
    state: _RunState = ffi.from_handle(user)
    try:
        h, w = int(info.height), int(info.width)
        li = LevelInfo(
            level=int(info.level), n_levels=int(info.n_levels),
            interval=int(info.interval), width=w, height=h,
            stats=LevelStats._from_c(info.stats),
            rgba=_plane(info.rgba, h, w, 4, state.handle),
            depth=_plane(info.depth, h, w, 1, state.handle),
            skip=_plane(info.skip, h, w, 1, state.handle),
            alpha=_plane(info.alpha, h, w, 1, state.handle))
        return 1 if state.callback(li) else 0
    except BaseException as e:  # re-raised by Renderer.run after the render
        state.error = e
        return 1


# ---------------------------------------------------------- renderer


def _mask(values: Union[None, int, str, Iterable[Union[str, int]]],
          table_fn: Callable[[Union[str, int]], int], bit: bool) -> int:
    """A bit mask from names or values (bit: value v is bit 1 << v), or an
    int mask as it is; None is 0 (the library's default)."""
    if values is None:
        return 0
    if isinstance(values, (int, np.integer)) and not isinstance(values, bool):
        return int(values)
    if isinstance(values, str):
        values = [values]
    m = 0
    for v in values:
        x = table_fn(v)
        m |= (1 << x) if bit else x
    return m


def _output_bit(v: Union[str, int]) -> int:
    """EC_OUT_* from a name ("rgba", "depth", "skip", "alpha") or an int."""
    return _from_name("output", v, None, OUTPUTS)


class Classification(_Closable):
    """A classification that renderers of one pyramid, TF and step share
    (ec_class_create): the TF's table corrected for the step, the block
    flags and cell bits (and with "distance" among the methods, the
    distance map), held once instead of by every renderer. Immutable:
    renderers on any threads may use it at once (Renderer.set_class).

    Args:
        pyramid: the Pyramid (kept alive by the classification).
        tf: the TransferFunction (copied; not kept).
        step: the step the renderers will use (mm; 0: half the smallest
            spacing, as the run settings' default); a run at another step
            raises InvalidArgument.
        methods: the methods of the renderers that will use it, as
            Renderer's methods (None: the default mask).
        ctx: the Context (default: the pyramid's).
    """

    _kind = "classification"

    def __init__(self, pyramid: Pyramid, tf: TransferFunction,
                 step: float = 0.0,
                 methods: Union[None, int, Iterable[Union[str, int]]] = None,
                 ctx: Optional[Context] = None) -> None:
        self._h = None
        if not isinstance(pyramid, Pyramid):
            raise InvalidArgument(lib.EC_EINVAL, "pyramid must be an "
                                  "endocast.Pyramid", "Classification")
        if not isinstance(tf, TransferFunction):
            raise InvalidArgument(lib.EC_EINVAL, "tf must be an "
                                  "endocast.TransferFunction", "Classification")
        ph = pyramid._handle()
        th = tf._handle()
        ctx = pyramid.ctx if ctx is None else ctx
        try:
            m = _mask(methods, method_value, True)
        except OverflowError as e:
            raise InvalidArgument(lib.EC_EINVAL, str(e),
                                  "Classification") from None
        out = ffi.new("ec_class **")
        ctx._call("ec_class_create", lib.ec_class_create, ctx._h.ptr, ph.ptr,
                  th.ptr, float(step), m, out)
        self._h = _Handle(out[0], lib.ec_class_destroy, (ph, ctx._h), (),
                          "classification")
        self.pyramid: Pyramid = pyramid
        self.tf: TransferFunction = tf
        self.ctx: Context = ctx
        self.step: float = float(step)


class Renderer(_Closable):
    """A renderer (ec_render) for one pyramid and image size.

    Args:
        pyramid: the Pyramid (kept alive by the renderer).
        size: (width, height) in pixels.
        outputs: buffers to keep: names from "rgba", "depth", "skip",
            "alpha" (or an EC_OUT_* mask). Without "rgba" and "alpha" a
            render is depth-only.
        methods: the methods this renderer will run: names ("brute",
            "block", "ideal", "progressive_paper", "progressive",
            "distance"), or an EC_METHOD_BIT mask; None: every method but
            "distance" (whose map costs a byte a cell).
        threads: render threads (0 or 1: the calling thread only).
        ctx: the Context (default: the pyramid's).
    """

    _kind = "renderer"

    def __init__(self, pyramid: Pyramid, size: Tuple[int, int] = (256, 256),
                 outputs: Union[int, Iterable[str]] = ("rgba", "depth"),
                 methods: Union[None, int, Iterable[Union[str, int]]] = None,
                 threads: int = 1, ctx: Optional[Context] = None) -> None:
        self._h = None
        if not isinstance(pyramid, Pyramid):
            raise InvalidArgument(lib.EC_EINVAL, "pyramid must be an "
                                  "endocast.Pyramid", "Renderer")
        ph = pyramid._handle()
        ctx = pyramid.ctx if ctx is None else ctx
        try:
            w, h = (int(x) for x in size)
        except (TypeError, ValueError):
            raise InvalidArgument(lib.EC_EINVAL, "size must be (width, height),"
                                  " not %r" % (size,), "Renderer") from None
        d = ffi.new("ec_render_desc *")
        lib.ec_render_desc_init_size(d, ffi.sizeof("ec_render_desc"))
        try:
            d.width, d.height = w, h
            d.outputs = _mask(outputs, _output_bit, False)
            d.methods = _mask(methods, method_value, True)
            d.n_threads = int(threads)
        except OverflowError as e:
            raise InvalidArgument(lib.EC_EINVAL, str(e), "Renderer") from None
        out = ffi.new("ec_render **")
        ctx._call("ec_render_create", lib.ec_render_create, ctx._h.ptr,
                  ph.ptr, d, out)
        self._h = _Handle(out[0], lib.ec_render_destroy, (ph, ctx._h), (),
                          "renderer")
        self.pyramid: Pyramid = pyramid
        self.ctx: Context = ctx
        self.width: int = w
        self.height: int = h
        self.outputs: int = int(d.outputs) or lib.EC_OUT_RGBA
        self.threads: int = int(threads)
        self.tf: Optional[TransferFunction] = None
        self._class_h: Optional[_Handle] = None

    @property
    def size(self) -> Tuple[int, int]:
        """(width, height)."""
        return (self.width, self.height)

    @property
    def last_error(self) -> str:
        """Message of the last failed call on this renderer."""
        h = self._handle()
        return ffi.string(lib.ec_render_last_error(h.ptr)).decode("utf-8", "replace")

    def _fail(self, h: _Handle, st: int, where: str) -> EndocastError:
        """The exception for a failed renderer call, with its message."""
        if st == lib.EC_EBADSTATE:
            msg = ("the renderer is busy with another call (another thread, "
                   "or its own level callback)")
        else:
            msg = ffi.string(lib.ec_render_last_error(h.ptr)).decode("utf-8", "replace")
        return make_error(st, msg, where)

    def set_tf(self, tf: TransferFunction) -> None:
        """Sets the transfer function (the library copies its table)."""
        h = self._handle()
        if not isinstance(tf, TransferFunction):
            raise InvalidArgument(lib.EC_EINVAL, "tf must be an "
                                  "endocast.TransferFunction", "set_tf")
        st = lib.ec_render_set_tf(h.ptr, tf._handle().ptr)
        if st != lib.EC_OK:
            raise self._fail(h, st, "ec_render_set_tf")
        self.tf = tf
        self._use_class(h, None)

    def set_class(self, cls: Classification) -> None:
        """Renders with a shared Classification from the next run on,
        instead of tables and a classification of its own (which are
        freed; set_tf goes back to them). The classification is kept alive
        while the renderer uses it."""
        h = self._handle()
        if not isinstance(cls, Classification):
            raise InvalidArgument(lib.EC_EINVAL, "cls must be an "
                                  "endocast.Classification", "set_class")
        ch = cls._handle()
        st = lib.ec_render_set_class(h.ptr, ch.ptr)
        if st != lib.EC_OK:
            raise self._fail(h, st, "ec_render_set_class")
        self.tf = cls.tf
        self._use_class(h, ch)

    def _use_class(self, h: _Handle, ch: Optional[_Handle]) -> None:
        """Makes ch (None: none) the classification handle h depends on:
        a parent of h, so that it outlives the renderer's C object."""
        old = self._class_h
        if old is ch:
            return
        if ch is not None:
            ch._children += 1
            h._parents = h._parents + (ch,)
        self._class_h = ch
        if old is not None:
            h._parents = tuple(p for p in h._parents if p is not old)
            old._children -= 1
            if old._dying:
                old._release()

    @staticmethod
    def _camera(eye: Vec3, dir: Vec3, up: Vec3, fov: float) -> Any:
        """An ec_camera."""
        cam = ffi.new("ec_camera *")
        cam.eye = _vec3(eye, "eye")
        cam.forward = _vec3(dir, "dir")
        cam.up = _vec3(up, "up")
        try:
            cam.fov_deg = float(fov)
        except (TypeError, ValueError):
            raise InvalidArgument(lib.EC_EINVAL, "fov must be a number, not %r"
                                  % (fov,), "fov") from None
        return cam

    def check(self, eye: Vec3, dir: Vec3, up: Vec3, fov: float = 90.0,
              method: Union[str, int] = "progressive", **settings: Any) -> None:
        """Validates a camera and settings exactly as run() would
        (ec_render_check), rendering nothing; raises on a problem."""
        h = self._handle()
        cam = self._camera(eye, dir, up, fov)
        s = _settings(dict(settings, method=method))
        st = lib.ec_render_check(h.ptr, cam, s)
        if st != lib.EC_OK:
            raise self._fail(h, st, "ec_render_check")

    def run(self, eye: Vec3, dir: Vec3, up: Vec3, fov: float = 90.0,
            method: Union[str, int] = "progressive",
            callback: Optional[LevelCallback] = None,
            **settings: Any) -> FrameStats:
        """Renders one frame (ec_render_run).

        Args:
            eye, dir, up: camera position, view direction and up vector
                (x, y, z) in world mm.
            fov: vertical field of view in degrees, in (0, 180).
            method: a method name or EC_* value; it must be in the
                renderer's methods.
            callback: called after each level with a LevelInfo; a truthy
                return stops the render after that level. The render then
                returns normally with ``cancelled=True`` in its stats and
                the buffers hold the levels done. An exception raised by the
                callback stops the render too and is re-raised by run()
                once the library has returned.
            **settings: any ec_settings field by name: ns, step, ert_eps
                (or ert), t_max, shade (bool or "on"/"off"), ka, kd, ks,
                shininess, k1, k2, isa ("auto", "scalar", "sse41",
                "avx2", "neon"), interp ("trilinear", "nearest"), precision
                ("float", "double"), max_level, gradient ("field",
                "voxel", "cell"). Omitted fields keep ec_settings_init's
                defaults; None also keeps the default.

        Returns:
            The frame's FrameStats. The output views (rgba, depth, skip,
            alpha) then show this frame until the next run.
        """
        h = self._handle()
        cam = self._camera(eye, dir, up, fov)
        s = _settings(dict(settings, method=method))
        stats = ffi.new("ec_frame_stats *")
        stats.struct_size = ffi.sizeof("ec_frame_stats")
        if callback is None:
            st = lib.ec_render_run(h.ptr, cam, s, ffi.NULL, ffi.NULL, stats)
            state = None
        else:
            if not callable(callback):
                raise InvalidArgument(lib.EC_EINVAL, "callback must be callable",
                                      "run")
            state = _RunState(callback, h)
            user = ffi.new_handle(state)
            st = lib.ec_render_run(h.ptr, cam, s, lib._endocast_level_cb,
                                   user, stats)
            del user
        if state is not None and state.error is not None:
            err, state.error = state.error, None
            try:
                raise err
            finally:  # no cycle through this frame and the traceback
                err = state = h = None
        if st == lib.EC_ECANCELLED:
            return FrameStats._from_c(stats, True)
        if st != lib.EC_OK:
            raise self._fail(h, st, "ec_render_run")
        return FrameStats._from_c(stats, False)

    def _output(self, which: int, c: int) -> Optional[np.ndarray]:
        """A view of ec_render_output(which) with c channels."""
        h = self._handle()
        return _plane(lib.ec_render_output(h.ptr, which), self.height,
                      self.width, c, h)

    @property
    def rgba(self) -> Optional[np.ndarray]:
        """(height, width, 4) float32, premultiplied RGBA of the last run:
        a read-only view of the renderer's buffer (row 0 is the top row),
        overwritten by the next run; copy it to keep it. The view keeps the
        renderer's memory alive. None if not requested."""
        return self._output(lib.EC_OUT_RGBA, 4)

    @property
    def depth(self) -> Optional[np.ndarray]:
        """(height, width) float32 Z: t (mm) of each ray's first non-empty
        sample, +inf for none. A view like rgba; None if not requested."""
        return self._output(lib.EC_OUT_DEPTH, 1)

    @property
    def skip(self) -> Optional[np.ndarray]:
        """(height, width) float32 S: t of each ray's first evaluated
        sample, +inf for none. A view like rgba; None if not requested."""
        return self._output(lib.EC_OUT_SKIP, 1)

    @property
    def alpha(self) -> Optional[np.ndarray]:
        """(height, width) float32 opacity (EC_OUT_ALPHA). A view like
        rgba; None if not requested."""
        return self._output(lib.EC_OUT_ALPHA, 1)


def camera_ray(eye: Vec3, dir: Vec3, up: Vec3, fov: float,
               size: Tuple[int, int], x: int, y: int) -> np.ndarray:
    """The unit direction (float32, 3) of the ray through the centre of
    pixel (x, y) (y = 0 the top row) of a (width, height) image
    (ec_camera_ray): bitwise the direction the renderer casts, so the
    pixel's depth Z puts its first non-empty sample at eye + Z * dir.
    Raises InvalidArgument for a pixel outside the image or a bad camera."""
    cam = Renderer._camera(eye, dir, up, fov)
    try:
        w, h = (int(v) for v in size)
        px, py = int(x), int(y)
    except (TypeError, ValueError):
        raise InvalidArgument(lib.EC_EINVAL, "size must be (width, height) and "
                              "x, y ints", "camera_ray") from None
    out = ffi.new("float[3]")
    try:
        st = lib.ec_camera_ray(cam, w, h, px, py, out)
    except OverflowError as e:
        raise InvalidArgument(lib.EC_EINVAL, str(e), "camera_ray") from None
    if st != lib.EC_OK:
        raise make_error(st, "pixel (%d, %d) of a %dx%d image, camera eye %s "
                         "dir %s up %s fov %g" % (px, py, w, h, list(cam.eye),
                                                  list(cam.forward),
                                                  list(cam.up), cam.fov_deg),
                         "ec_camera_ray")
    return np.array([out[0], out[1], out[2]], dtype=np.float32)
