"""Build support for the endocast Python package.

Two steps run at build time, both driven by setup.py:

* ``build_static_library`` builds ``libendocast.a`` with the project's own
  Makefile (``make O=<dir> <dir>/libendocast.a``) so that the SIMD kernels
  get exactly the project's per-file ISA flags. ``-fPIC`` is added because
  the archive is linked into a shared Python extension. The PNG writers
  and encoders (libpng), gzip NRRD (zlib) and the DICOM reader (GDCM) are
  built when the Makefile finds their libraries, as for the command-line
  tools; the OpenEXR writer is left out (WITH_EXR=0). The libraries to
  link come from the Makefile itself (``make print-io-libs``).

* ``make_ffi`` builds the cffi declarations from the public headers: the C
  preprocessor expands ``include/ec_io.h`` (which includes
  ``include/endocast.h``) with stand-in ``stddef.h``/``stdint.h`` that are
  empty (cffi knows ``size_t`` and the fixed-width types itself) and with
  ``__attribute__(x)`` defined away, so that ``EC_API`` expands to nothing.
  Everything from endocast.h is kept; of ec_io.h, its types and the
  functions in IO_FUNCTIONS (the readers, the path interpolation and the
  in-memory PNG encoders; the file writers are left out).
  Object-like ``EC_*`` macros are read back with ``-dM`` and declared as
  constants whose values the C compiler supplies. Nothing in the cdef is
  written by hand except the one Python callback the binding defines.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

HEADERS = ("endocast.h", "ec_io.h")

# The ec_io.h functions the binding declares (the rest of that header is
# left out of the cdef).
IO_FUNCTIONS = frozenset((
    "ec_io_features", "ec_io_read_options_init_size", "ec_io_read_nrrd",
    "ec_io_read_raw", "ec_io_read_dicom", "ec_io_volume_free",
    "ec_io_volume_desc", "ec_io_read_tf", "ec_io_read_path",
    "ec_io_path_frames", "ec_io_encode_png", "ec_io_encode_png_gray",
    "ec_io_free",
))

# Declared in addition to the headers: the trampoline through which the
# library calls Python level callbacks (cffi "extern Python").
EXTRA_CDEF = """
extern "Python" int32_t _endocast_level_cb(void *, const ec_level_info *);
"""

_FLOAT_RE = re.compile(
    r"[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+|[0-9]+(?=[eE]))(?:[eE][-+]?[0-9]+)?[fF]?"
)
_INT_EXPR_RE = re.compile(r"[\sA-Za-z0-9_()+\-*/%<>&|^~]+")


class BuildError(RuntimeError):
    """The C library or the cffi declarations could not be built."""


def repo_root(start: Optional[str] = None) -> str:
    """The endocast repository root: the parent of the ``python/``
    directory that holds this file (or ``start``), checked by the presence
    of the Makefile and the public headers."""
    here = os.path.dirname(os.path.abspath(start or __file__))
    root = os.path.dirname(here)
    for rel in ("Makefile",) + tuple(os.path.join("include", h) for h in HEADERS):
        if not os.path.isfile(os.path.join(root, rel)):
            raise BuildError(
                "endocast sources not found: expected %s (the python/ "
                "directory must stay inside the endocast repository)"
                % os.path.join(root, rel)
            )
    return root


def _cc() -> List[str]:
    return shlex.split(os.environ.get("CC", "") or "cc")


def _run(cmd: Sequence[str], **kw) -> str:
    try:
        res = subprocess.run(
            list(cmd), check=False, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, universal_newlines=True, **kw
        )
    except OSError as e:
        raise BuildError("cannot run %s: %s" % (cmd[0], e)) from e
    if res.returncode != 0:
        raise BuildError(
            "command failed (%d): %s\n%s%s"
            % (res.returncode, " ".join(cmd), res.stdout, res.stderr)
        )
    return res.stdout


# ------------------------------------------------------------ cdef


def _preprocess(root: str, extra: Sequence[str]) -> str:
    """Runs the preprocessor on ec_io.h with empty stand-ins for the two
    system headers it includes, so that only endocast's own declarations
    come out."""
    with tempfile.TemporaryDirectory(prefix="endocast-cdef-") as stub:
        for name in ("stddef.h", "stdint.h"):
            with open(os.path.join(stub, name), "w") as fp:
                fp.write("/* size_t and intN_t are cffi built-ins */\n")
        cmd = _cc() + [
            "-E", "-nostdinc", "-I" + stub,
            "-I" + os.path.join(root, "include"),
            "-D__attribute__(x)=",
        ] + list(extra) + [os.path.join(root, "include", "ec_io.h")]
        return _run(cmd)


def _constants(root: str) -> Tuple[List[str], List[str]]:
    """(integer macro names, float macro names) among the headers'
    object-like EC_* macros."""
    text = _preprocess(root, ["-dM"])
    ints: List[str] = []
    floats: List[str] = []
    for line in text.splitlines():
        m = re.match(r"#define (EC_[A-Za-z0-9_]+)(\(| |$)(.*)", line)
        if not m or m.group(2) == "(":
            continue  # not ours, or function-like
        name, value = m.group(1), m.group(3).strip()
        if name in ("EC_API", "EC_IO_H") or not value:
            continue
        if _FLOAT_RE.fullmatch(value):
            floats.append(name)
        elif _INT_EXPR_RE.fullmatch(value) and '"' not in value:
            ints.append(name)
    return sorted(ints), sorted(floats)


def _split_by_header(text: str) -> Dict[str, str]:
    """Preprocessor output (with line markers) split by the header each
    line came from (basename), other files dropped."""
    parts: Dict[str, List[str]] = {h: [] for h in HEADERS}
    current: Optional[str] = None
    for line in text.splitlines():
        m = re.match(r'#\s*(?:line\s+)?\d+\s+"([^"]*)"', line)
        if m:
            base = os.path.basename(m.group(1))
            current = base if base in parts else None
            continue
        if line.startswith("#"):
            continue  # #pragma and the like
        if current is not None and line.strip():
            parts[current].append(line.rstrip())
    return {h: "\n".join(v) for h, v in parts.items()}


def _declarations(text: str) -> List[str]:
    """Top-level declarations of C text (split at ';' outside braces)."""
    out, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        elif ch == ";" and depth == 0:
            out.append(text[start:i + 1].strip())
            start = i + 1
    rest = text[start:].strip()
    if rest:
        raise BuildError("unterminated declaration in the headers: %r" % rest)
    return out


def _function_name(decl: str) -> Optional[str]:
    """The name a function declaration declares, None for other kinds."""
    if decl.startswith("typedef") or "{" in decl:
        return None
    m = re.search(r"\b([A-Za-z_][A-Za-z0-9_]*)\s*\(", decl)
    return m.group(1) if m else None


def generate_cdef(root: str) -> str:
    """The cffi cdef text: the preprocessed declarations of endocast.h,
    those of ec_io.h that the binding uses, then the constants."""
    parts = _split_by_header(_preprocess(root, []))
    core = parts["endocast.h"]
    if "ec_render_run" not in core:
        raise BuildError("no declarations found in include/endocast.h")
    io = []
    for decl in _declarations(parts["ec_io.h"]):
        name = _function_name(decl)
        if name is None or name in IO_FUNCTIONS:
            io.append(decl)
    body = core + "\n" + "\n".join(io)
    ints, floats = _constants(root)
    lines = [body, ""]
    lines += ["#define %s ..." % n for n in ints]
    lines += ["static const double %s;" % n for n in floats]
    lines.append(EXTRA_CDEF)
    return "\n".join(lines) + "\n"


# ------------------------------------------------- static library


@dataclass
class LibraryBuild:
    """Where the static library was built and what to link with it."""

    archive: str
    libraries: List[str] = field(default_factory=list)
    library_dirs: List[str] = field(default_factory=list)
    with_zlib: bool = False


def _make_env() -> Dict[str, str]:
    """The environment for a nested make: a make that runs pip (make
    check-python) must not pass its own command-line variables (O=...) or
    jobserver down."""
    env = dict(os.environ)
    for var in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "MAKEOVERRIDES"):
        env.pop(var, None)
    return env


def build_static_library(root: str, out_dir: str) -> LibraryBuild:
    """Builds ``<out_dir>/libendocast.a`` with the project's Makefile
    (incremental when out_dir is reused)."""
    out_dir = os.path.abspath(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    make = os.environ.get("MAKE", "make")
    if shutil.which(make) is None:
        raise BuildError("GNU make is needed to build libendocast.a")
    archive = os.path.join(out_dir, "libendocast.a")
    env = _make_env()
    opts = ["O=" + out_dir, "CFLAGS=-fPIC", "WITH_EXR=0"]
    cmd = [make, "--no-print-directory", "-C", root] + opts + [archive]
    sys.stderr.write("endocast: %s\n" % " ".join(cmd))
    _run(cmd, env=env)
    if not os.path.isfile(archive):
        raise BuildError("make did not produce %s" % archive)
    flags = shlex.split(_run([make, "--no-print-directory", "-s", "-C", root]
                             + opts + ["print-io-libs"], env=env))
    libs = [f[2:] for f in flags if f.startswith("-l")]
    dirs = [f[2:] for f in flags if f.startswith("-L")]
    libs = [lib for i, lib in enumerate(libs) if lib not in libs[:i]]
    libs += [x for x in ("m", "pthread") if x not in libs]
    return LibraryBuild(archive=archive, libraries=libs, library_dirs=dirs,
                        with_zlib="z" in libs)


def make_ffi(root: str, lib: LibraryBuild):
    """A cffi FFI builder for the extension ``endocast._endocast``, linking
    the static library."""
    import cffi

    ffi = cffi.FFI()
    ffi.cdef(generate_cdef(root))
    ffi.set_source(
        "endocast._endocast",
        '#include "endocast.h"\n#include "ec_io.h"\n',
        include_dirs=[os.path.join(root, "include")],
        extra_objects=[lib.archive],
        libraries=lib.libraries,
        library_dirs=lib.library_dirs,
    )
    return ffi


if __name__ == "__main__":  # print the generated cdef
    sys.stdout.write(generate_cdef(repo_root()))
