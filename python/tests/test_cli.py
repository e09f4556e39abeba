"""endocast.render gives the bits of endocast-render with the same
arguments (phantom from endocast-phantom, one camera of its path)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List, Tuple

import numpy as np
import pytest

import endocast
from conftest import png_quantise, read_png_rgba8, run_cli

SIZE = (72, 56)
CAMERA = 20  # of the phantom's 40-camera path

# (CLI options, the same as endocast.render keywords)
CASES: List[Tuple[List[str], Dict[str, Any]]] = [
    ([], {}),
    (["--method", "block", "--gradient", "cell", "--ert", "0.01", "--ns", "8"],
     dict(method="block", gradient="cell", ert=0.01, ns=8)),
    (["--method", "brute", "--interp", "nearest", "--precision", "double",
      "--no-shade", "--step", "0.9"],
     dict(method="brute", interp="nearest", precision="double", shade=False,
          step=0.9)),
    (["--method", "progressive_paper", "--fov", "70", "--leaf", "8",
      "--max-level", "1", "--ns", "4"],
     dict(method="progressive_paper", fov=70.0, leaf=8, max_level=1, ns=4)),
    (["--method", "distance", "--gradient", "field"],
     dict(method="distance", gradient="field")),
    (["--threads", "2", "--isa", "scalar", "--method", "ideal"],
     dict(threads=2, isa="scalar", method="ideal")),
]


@pytest.fixture(scope="module")
def scene(phantom: Dict[str, Path], tmp_path_factory: pytest.TempPathFactory):
    """The phantom, its TF nodes and one camera, all read by the library's
    own readers, plus a one-camera path file for the CLI (so both sides
    parse the same text)."""
    lines = [ln for ln in phantom["path"].read_text().splitlines()
             if ln.strip() and not ln.lstrip().startswith("#")]
    one = tmp_path_factory.mktemp("cam") / "one.path"
    one.write_text(lines[CAMERA] + "\n")
    cam = endocast.read_path(one)[0]
    return dict(nrrd=phantom["nrrd"], tf=phantom["tf"], path=one,
                nodes=endocast.read_tf(phantom["tf"]),
                vol=endocast.read_nrrd(phantom["nrrd"]),
                eye=cam[0:3], dir=cam[3:6], up=cam[6:9])


def _cli(tools: Path, scene: Dict[str, Any], out: Path, opts: List[str]) -> Path:
    run_cli(tools, "--volume", str(scene["nrrd"]), "--tf", str(scene["tf"]),
            "--path", str(scene["path"]), "--size", "%dx%d" % SIZE,
            "--out", str(out), *opts)
    return out.with_name(out.stem + "_0000" + out.suffix)  # --path numbering


def _py(scene: Dict[str, Any], volume: np.ndarray, spacing, origin,
        kw: Dict[str, Any], outputs=("rgba", "depth", "skip")):
    return endocast.render(volume, spacing, scene["nodes"], scene["eye"],
                           scene["dir"], scene["up"], size=SIZE,
                           origin=origin, outputs=outputs, **kw)


def _volumes(scene: Dict[str, Any]):
    """The phantom as ec_io_read_nrrd reads it, and through pynrrd."""
    v = scene["vol"]
    out = [("ec_io", v.array, v.spacing, v.origin)]
    try:
        import nrrd
    except ImportError:
        return out
    data, hdr = nrrd.read(str(scene["nrrd"]), index_order="C")
    dirs = np.asarray(hdr["space directions"], dtype=np.float64)
    assert np.count_nonzero(dirs - np.diag(np.diag(dirs))) == 0
    out.append(("pynrrd", data, tuple(np.diag(dirs)),
                tuple(float(x) for x in hdr.get("space origin", (0, 0, 0)))))
    return out


@pytest.mark.parametrize("opts,kw", CASES, ids=[" ".join(c[0]) or "defaults" for c in CASES])
def test_same_bits_as_cli_exr(tools, cli_features, scene, tmp_path, opts, kw):
    if "exr on" not in cli_features:
        pytest.skip("endocast-render built without the EXR writer: %s"
                    % cli_features.strip())
    OpenEXR = pytest.importorskip(
        "OpenEXR", reason="the OpenEXR Python module is not installed "
        "(the PNG comparison still runs)")
    exr = _cli(tools, scene, tmp_path / "f.exr", opts)
    ch = OpenEXR.File(str(exr)).channels()
    if "RGBA" in ch:
        rgba = ch["RGBA"].pixels
    else:
        rgba = np.stack([ch[c].pixels for c in "RGBA"], axis=-1)
    z, s = ch["Z"].pixels, ch["S"].pixels
    assert rgba.dtype == np.float32 and rgba.shape == (SIZE[1], SIZE[0], 4)
    assert np.isfinite(z).any(), "the camera sees nothing: a useless test"
    for name, vol, sp, org in _volumes(scene):
        res = _py(scene, vol, sp, org, kw)
        assert res.rgba.tobytes() == rgba.tobytes(), "RGBA differs (%s)" % name
        assert res.depth.tobytes() == z.tobytes(), "Z differs (%s)" % name
        assert res.skip.tobytes() == s.tobytes(), "S differs (%s)" % name
    # The default outputs (no skip buffer) give the same bits.
    res = _py(scene, scene["vol"].array, scene["vol"].spacing,
              scene["vol"].origin, kw, outputs=("rgba", "depth"))
    assert res.skip is None
    assert res.rgba.tobytes() == rgba.tobytes()
    assert res.depth.tobytes() == z.tobytes()


@pytest.mark.parametrize("opts,kw", CASES[:3], ids=[" ".join(c[0]) or "defaults" for c in CASES[:3]])
def test_same_png_as_cli(tools, cli_features, scene, tmp_path, opts, kw):
    if "png on" not in cli_features:
        pytest.skip("endocast-render built without the PNG writer")
    png = read_png_rgba8(_cli(tools, scene, tmp_path / "f.png", opts))
    v = scene["vol"]
    res = _py(scene, v.array, v.spacing, v.origin, kw, outputs=("rgba",))
    assert np.array_equal(png_quantise(res.rgba), png)
