"""endocast: lossless progressive perspective volume ray casting for
virtual endoscopy, from Python.

Arrays are indexed [z, y, x] (x fastest in memory); spacing, origin and
points are (x, y, z) in mm. Quick use::

    import endocast
    out = endocast.render(ct, spacing=(0.98, 0.98, 2.0), tf=nodes,
                          eye=(0, 0, 0), dir=(0, 0, 1), up=(0, 1, 0))
    out.rgba   # (256, 256, 4) float32, premultiplied

The object API (Volume, Pyramid, TransferFunction, Renderer) keeps the
pyramid and renderer for a fly-through; renderers of one pyramid, TF and
step can share one Classification (Renderer.set_class). ``read_volume``
reads NRRD, raw or a DICOM directory with the library's readers,
``path_frames`` interpolates a path's cameras, ``camera_ray`` gives a
pixel's ray and ``encode_png`` the PNG bytes the CLI writes. ``plan_path``
(module ``endocast.path``, command ``endocast-path``; needs scipy and
scikit-image) plans a camera path along a lumen; ``endocast-view`` (module
``endocast.view``) serves a fly-through viewer in the browser. Every
library status other than EC_OK raises an EndocastError subclass carrying
the library's message.

The C library's functions and constants are reachable as ``endocast.lib``
(cffi, generated from include/endocast.h and include/ec_io.h), and every
``EC_*`` constant is also an attribute of this module.
"""

from __future__ import annotations

from typing import Union

from ._endocast import ffi, lib
from ._errors import (BadState, Cancelled, DtypeError, EndocastError,
                      FileError, FormatError, InvalidArgument, NonFinite,
                      NoTransferFunction, OutOfMemory, Overflow, ThreadError,
                      Unsupported, status_str)
from ._core import (GRADIENTS, INTERPS, ISAS, METHODS, OUTPUTS, PRECISIONS,
                    SETTINGS_ALIASES, SETTINGS_FIELDS, Classification,
                    Context, FrameStats,
                    LevelCallback, LevelInfo, LevelStats, Pyramid, Renderer,
                    TransferFunction, Volume, camera_ray, method_value)
from ._io import (NrrdVolume, encode_png, encode_png_gray, io_features,
                  path_frames, read_nrrd, read_path, read_tf, read_volume)
from ._render import CLI_DEFAULTS, RenderResult, render
from .path import PathError, plan_path

__version__: str = ffi.string(lib.ec_version_string()).decode()

for _name in dir(lib):
    if _name.startswith("EC_"):
        globals()[_name] = getattr(lib, _name)
del _name


def version() -> str:
    """The loaded library's version string ("0.1.0")."""
    return __version__


def isa_best() -> str:
    """The ISA that "auto" resolves to on this CPU."""
    return ffi.string(lib.ec_isa_name(lib.ec_isa_best())).decode()


def isa_supported(isa: Union[str, int]) -> bool:
    """True if this build and CPU can run the ISA ("scalar", "sse41",
    "avx2", "neon", "auto")."""
    from ._core import _isa_value
    return bool(lib.ec_isa_supported(_isa_value(isa)))


__all__ = [
    "BadState", "Cancelled", "Classification", "Context", "DtypeError", "EndocastError",
    "FileError", "FormatError", "FrameStats", "GRADIENTS", "INTERPS", "ISAS",
    "InvalidArgument", "LevelCallback", "LevelInfo", "LevelStats", "METHODS",
    "NoTransferFunction", "NonFinite", "NrrdVolume", "OUTPUTS", "OutOfMemory",
    "Overflow", "PRECISIONS", "PathError", "Pyramid", "RenderResult", "Renderer",
    "SETTINGS_ALIASES", "SETTINGS_FIELDS", "ThreadError", "TransferFunction",
    "Unsupported", "Volume", "CLI_DEFAULTS", "camera_ray", "encode_png",
    "encode_png_gray", "ffi", "io_features", "isa_best", "isa_supported", "lib",
    "method_value", "path_frames", "plan_path", "read_nrrd", "read_path",
    "read_tf", "read_volume", "render", "status_str", "version",
]
