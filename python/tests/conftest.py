"""Shared fixtures of the endocast Python tests.

Environment:
  ENDOCAST_TOOLS  directory holding endocast-render and endocast-phantom
                  (make check-python sets it to $(O)); unset: the tools are
                  built with the repository's Makefile into a temporary
                  directory.
  ENDOCAST_DATA   directory of the real CT volumes (default:
                  <repository>/../shared/data).
"""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import zlib
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np
import pytest

import endocast

REPO = Path(__file__).resolve().parents[2]


def _tools_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    env = os.environ.get("ENDOCAST_TOOLS")
    if env:
        d = Path(env)
        if not (d / "endocast-render").exists():
            pytest.fail("ENDOCAST_TOOLS=%s has no endocast-render" % env)
        return d
    if not (REPO / "Makefile").exists() or shutil.which("make") is None:
        pytest.skip("CLI tools unavailable: set ENDOCAST_TOOLS or run from "
                    "the endocast repository with make installed")
    d = tmp_path_factory.mktemp("tools")
    env_make = {k: v for k, v in os.environ.items()
                if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
    subprocess.run(["make", "--no-print-directory", "-C", str(REPO),
                    "O=%s" % d, "%s/endocast-render" % d,
                    "%s/endocast-phantom" % d],
                   check=True, env=env_make, stdout=subprocess.DEVNULL)
    return d


@pytest.fixture(scope="session")
def tools(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Directory of the built endocast-render and endocast-phantom."""
    return _tools_dir(tmp_path_factory)


@pytest.fixture(scope="session")
def cli_features(tools: Path) -> str:
    """The CLI's --version line (tells whether PNG / EXR are built in)."""
    return subprocess.run([str(tools / "endocast-render"), "--version"],
                          check=True, stdout=subprocess.PIPE,
                          universal_newlines=True).stdout


@pytest.fixture(scope="session")
def phantom(tools: Path, tmp_path_factory: pytest.TempPathFactory) -> Dict[str, Path]:
    """The small bronchus phantom: nrrd, tf and path files."""
    d = tmp_path_factory.mktemp("phantom")
    subprocess.run([str(tools / "endocast-phantom"), "bronchus", str(d),
                    "--small"], check=True, stdout=subprocess.DEVNULL)
    return {k: d / ("bronchus." + k) for k in ("nrrd", "tf", "path")}


def run_cli(tools: Path, *args: str) -> None:
    """Runs endocast-render, failing the test with its stderr on error."""
    res = subprocess.run([str(tools / "endocast-render"), "--quiet"] + list(args),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         universal_newlines=True)
    if res.returncode != 0:
        pytest.fail("endocast-render %s failed (%d): %s"
                    % (" ".join(args), res.returncode, res.stderr))


def read_png_rgba8(path: Path) -> np.ndarray:
    """An 8-bit RGBA, non-interlaced PNG as an (H, W, 4) uint8 array (the
    kind ec_io_write_png writes)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat = 8, b""
    w = h = 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert (depth, colour, interlace) == (8, 6, 0), "not 8-bit RGBA"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    bpp, stride = 4, 4 * w
    out = np.zeros((h, stride), dtype=np.uint8)
    prev = np.zeros(stride, dtype=np.int32)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int32)
        cur = np.zeros(stride, dtype=np.int32)
        for x in range(stride):
            a = cur[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if f == 0:
                p = 0
            elif f == 1:
                p = a
            elif f == 2:
                p = b
            elif f == 3:
                p = (a + b) // 2
            else:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                p = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            cur[x] = (line[x] + p) & 255
        out[y] = cur
        prev = cur
    return out.reshape(h, w, 4)


def png_quantise(rgba: np.ndarray) -> np.ndarray:
    """round(255 * clamp(v, 0, 1)) per channel, half away from zero, in
    double: what ec_io_write_png stores."""
    d = np.clip(rgba.astype(np.float64), 0.0, 1.0)
    d = np.where(np.isnan(d), 0.0, d)
    return np.floor(d * 255.0 + 0.5).astype(np.uint8)


# ---------------------------------------------------- synthetic tube

TUBE_TF: List[Sequence[float]] = [
    (-1024.0, 0.0, 0.0, 0.0, 0.0),
    (-500.0, 0.0, 0.0, 0.0, 0.0),
    (-100.0, 0.9, 0.5, 0.4, 0.5),
    (100.0, 1.0, 0.8, 0.7, 0.95),
    (2000.0, 1.0, 1.0, 1.0, 1.0),
]


def make_tube(n: int = 40, dtype: type = np.int16) -> np.ndarray:
    """[z, y, x] volume: an air-filled tube along z inside tissue, with a
    little deterministic texture on the wall."""
    z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float64)
    c = (n - 1) / 2.0
    r = np.hypot(x - c - 2.0 * np.sin(z / 7.0), y - c)
    hu = np.where(r < n * 0.3, -1000.0, 60.0 + 40.0 * np.sin(x * 0.9) * np.cos(y * 0.7 + z * 0.3))
    return hu.astype(dtype)


@pytest.fixture(scope="session")
def tube() -> np.ndarray:
    return make_tube()


TUBE_SPACING = (1.0, 1.0, 1.5)


def tube_camera(n: int = 40):
    c = (n - 1) / 2.0
    return dict(eye=(c, c, 3.0), dir=(0.1, 0.05, 1.0), up=(0.0, 1.0, 0.0))


@pytest.fixture
def tube_renderer(tube: np.ndarray):
    """A Renderer (48x40, default outputs) on the tube with its TF set."""
    vol = endocast.Volume(tube, TUBE_SPACING)
    pyr = endocast.Pyramid(vol)
    r = endocast.Renderer(pyr, (48, 40), outputs=("rgba", "depth", "skip"))
    r.set_tf(endocast.TransferFunction(TUBE_TF))
    yield r
    r.close()


def shared_data_dir() -> Optional[Path]:
    env = os.environ.get("ENDOCAST_DATA")
    d = Path(env) if env else REPO.parent / "shared" / "data"
    return d if d.is_dir() else None
