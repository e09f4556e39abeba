"""Exceptions: one class per library status code, all under EndocastError."""

from __future__ import annotations

from typing import Dict, Optional, Type

from ._endocast import ffi, lib


def status_str(status: int) -> str:
    """The library's static description of a status code."""
    return ffi.string(lib.ec_status_str(int(status))).decode("utf-8", "replace")


class EndocastError(Exception):
    """A failed endocast call.

    Attributes:
        status: the library's ec_status code (``endocast.EC_EINVAL`` ...).
        message: the library's message for the failure
            (ec_ctx_last_error / ec_render_last_error / the I/O reader's
            message), or the binding's own for checks it makes itself.
        where: the function or operation that failed.
    """

    def __init__(self, status: int, message: str = "", where: str = "") -> None:
        self.status = int(status)
        self.message = message
        self.where = where
        text = status_str(self.status)
        if message:
            text += ": " + message
        if where:
            text = where + ": " + text
        super().__init__(text)

    @property
    def status_name(self) -> str:
        """The status constant's name, e.g. ``"EC_EINVAL"``."""
        return _STATUS_NAMES.get(self.status, "EC_?%d" % self.status)


class InvalidArgument(EndocastError, ValueError):
    """EC_EINVAL: an invalid argument (range, shape, degenerate camera...)."""


class DtypeError(InvalidArgument, TypeError):
    """An array whose dtype the library does not take (EC_EINVAL)."""


class OutOfMemory(EndocastError, MemoryError):
    """EC_ENOMEM: an allocation failed."""


class Overflow(EndocastError, OverflowError):
    """EC_EOVERFLOW: a size computation overflowed or hit a limit."""


class BadState(EndocastError):
    """EC_EBADSTATE: the object is in use (a renderer busy with a call, or
    an object that is closed)."""


class Cancelled(EndocastError):
    """EC_ECANCELLED. Renderer.run does not raise it: a render stopped by
    its level callback returns FrameStats with ``cancelled=True``."""


class NonFinite(EndocastError, ValueError):
    """EC_ENONFINITE: NaN or infinity where a finite number is needed."""


class Unsupported(EndocastError):
    """EC_EUNSUPPORTED: feature not built in, or an ISA this CPU lacks."""


class FileError(EndocastError):
    """EC_EIO: a file could not be opened, read or written."""


class FormatError(EndocastError, ValueError):
    """EC_EFORMAT: malformed file contents."""


class NoTransferFunction(EndocastError):
    """EC_ENOTF: a render before Renderer.set_tf."""


class ThreadError(EndocastError):
    """EC_ETHREAD: worker threads could not be created."""


_BY_STATUS: Dict[int, Type[EndocastError]] = {
    lib.EC_EINVAL: InvalidArgument,
    lib.EC_ENOMEM: OutOfMemory,
    lib.EC_EOVERFLOW: Overflow,
    lib.EC_EBADSTATE: BadState,
    lib.EC_ECANCELLED: Cancelled,
    lib.EC_ENONFINITE: NonFinite,
    lib.EC_EUNSUPPORTED: Unsupported,
    lib.EC_EIO: FileError,
    lib.EC_EFORMAT: FormatError,
    lib.EC_ENOTF: NoTransferFunction,
    lib.EC_ETHREAD: ThreadError,
}

_STATUS_NAMES: Dict[int, str] = {
    getattr(lib, n): n for n in dir(lib)
    if n.startswith("EC_E") or n == "EC_OK"
}


def make_error(status: int, message: str = "", where: str = "",
               cls: Optional[Type[EndocastError]] = None) -> EndocastError:
    """The exception for a status code: the subclass of its status (or
    cls), carrying message."""
    if cls is None:
        cls = _BY_STATUS.get(int(status), EndocastError)
    return cls(status, message, where)
