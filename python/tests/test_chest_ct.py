"""The real chest CT (shared/data/chest_ct_*.nrrd), read with pynrrd and
borrowed without a copy, rendered from inside the trachea."""

from __future__ import annotations

import gc
import resource
import sys

import numpy as np
import pytest

import endocast
from conftest import run_cli, shared_data_dir

# Opacity 0 up to -700 HU, 0.6 at -450 HU, 1.0 at 200 HU (shared/data/README).
AIRWAY_TF = [
    (-1024.0, 0.0, 0.0, 0.0, 0.0),
    (-700.0, 0.9, 0.6, 0.5, 0.0),
    (-450.0, 0.95, 0.7, 0.6, 0.6),
    (200.0, 1.0, 0.9, 0.8, 1.0),
    (3071.0, 1.0, 1.0, 1.0, 1.0),
]
# Trachea centre line points (voxel i, j, k) from shared/data/README.
EYE_IJK = (244, 237, 105)
AT_IJK = (238, 242, 89)


def _rss_bytes() -> int:
    """Current resident set size."""
    with open("/proc/self/statm") as fp:
        return int(fp.read().split()[1]) * resource.getpagesize()


def _peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


@pytest.fixture(scope="module")
def chest():
    d = shared_data_dir()
    files = sorted(d.glob("chest_ct_*.nrrd")) if d else []
    if not files:
        pytest.skip("no chest_ct_*.nrrd in %s (set ENDOCAST_DATA)"
                    % (d or "<repository>/../shared/data"))
    nrrd = pytest.importorskip("nrrd", reason="pynrrd is not installed "
                               "(pip install pynrrd)")
    data, hdr = nrrd.read(str(files[0]), index_order="C")  # [z, y, x]
    dirs = np.asarray(hdr["space directions"], dtype=np.float64)
    assert np.count_nonzero(dirs - np.diag(np.diag(dirs))) == 0, "not axis aligned"
    spacing = tuple(float(x) for x in np.diag(dirs))
    assert min(spacing) > 0, "negative directions: not handled by this test"
    origin = tuple(float(x) for x in hdr["space origin"])
    return dict(path=files[0], data=data, spacing=spacing, origin=origin)


def _world(ijk, spacing, origin):
    return tuple(o + i * s for i, s, o in zip(ijk, spacing, origin))


def test_borrowed_without_copy(chest):
    data = chest["data"]
    assert data.dtype == np.int16 and data.ndim == 3
    gc.collect()
    refs = sys.getrefcount(data)
    rss0, peak0 = _rss_bytes(), _peak_rss_bytes()
    vol = endocast.Volume(data, chest["spacing"], chest["origin"], copy=False)
    rss1, peak1 = _rss_bytes(), _peak_rss_bytes()
    assert vol.borrowed
    assert vol.array is data and np.shares_memory(vol.array, data)
    assert vol.shape == data.shape and vol.nbytes == data.nbytes
    # the volume keeps the array alive: one more reference
    assert sys.getrefcount(data) == refs + 2  # vol.array and the C handle
    # no copy: memory grows by far less than the voxels
    assert rss1 - rss0 < data.nbytes // 10, (rss0, rss1, data.nbytes)
    assert peak1 - peak0 < data.nbytes // 10, (peak0, peak1, data.nbytes)
    vol.close()
    del vol
    gc.collect()
    assert sys.getrefcount(data) == refs


def test_render_trachea(chest, tmp_path):
    sp, org = chest["spacing"], chest["origin"]
    eye = _world(EYE_IJK, sp, org)
    at = _world(AT_IJK, sp, org)
    d = tuple(b - a for a, b in zip(eye, at))
    res = endocast.render(chest["data"], sp, AIRWAY_TF, eye, d, (0.0, -1.0, 0.0),
                          fov=80.0, size=(96, 96), origin=org, threads=2)
    a = res.rgba[..., 3]
    assert res.rgba.shape == (96, 96, 4) and res.depth.shape == (96, 96)
    # the airway wall surrounds the camera: most rays hit it
    assert np.isfinite(res.depth).mean() > 0.9
    assert a.mean() > 0.5
    assert res.stats.n_levels == 3 and res.stats.rays == 96 * 96
    assert not np.shares_memory(res.rgba, chest["data"])


def test_render_trachea_same_as_cli(chest, tools, cli_features, tmp_path):
    """The CLI reads the gzip NRRD itself (ec_io_read_nrrd); the binding
    gets pynrrd's array: the same frame bit for bit (PNG comparison when
    the CLI or Python lacks EXR)."""
    sp, org = chest["spacing"], chest["origin"]
    eye = _world(EYE_IJK, sp, org)
    at = _world(AT_IJK, sp, org)
    d = tuple(np.float32(b - a) for a, b in zip(eye, at))
    tf = tmp_path / "airway.tf"
    tf.write_text("".join("%r %r %r %r %r\n" % n for n in AIRWAY_TF))
    cam = tmp_path / "cam.path"
    cam.write_text("%s\n" % " ".join(repr(float(x)) for x in
                                       eye + tuple(float(x) for x in d) + (0.0, -1.0, 0.0)))
    c = endocast.read_path(cam)[0]
    nodes = endocast.read_tf(tf)
    res = endocast.render(chest["data"], sp, nodes, c[0:3], c[3:6], c[6:9],
                          fov=80.0, size=(64, 64), origin=org)
    try:
        import OpenEXR
    except ImportError:
        OpenEXR = None
    if OpenEXR is not None and "exr on" in cli_features:
        out = tmp_path / "f.exr"
        run_cli(tools, "--volume", str(chest["path"]), "--tf", str(tf), "--path",
                str(cam), "--fov", "80", "--size", "64x64", "--out", str(out))
        ch = OpenEXR.File(str(tmp_path / "f_0000.exr")).channels()
        rgba = ch["RGBA"].pixels if "RGBA" in ch else np.stack(
            [ch[k].pixels for k in "RGBA"], axis=-1)
        assert res.rgba.tobytes() == rgba.tobytes()
        assert res.depth.tobytes() == ch["Z"].pixels.tobytes()
    elif "png on" in cli_features:
        from conftest import png_quantise, read_png_rgba8
        out = tmp_path / "f.png"
        run_cli(tools, "--volume", str(chest["path"]), "--tf", str(tf), "--path",
                str(cam), "--fov", "80", "--size", "64x64", "--out", str(out))
        assert np.array_equal(png_quantise(res.rgba),
                              read_png_rgba8(tmp_path / "f_0000.png"))
    else:
        pytest.skip("endocast-render has neither PNG nor EXR output")
