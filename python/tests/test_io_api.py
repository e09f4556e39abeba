"""read_volume, camera_ray, path_frames and the in-memory PNG encoders."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import endocast
from conftest import (png_quantise, read_png_rgba8, run_cli, shared_data_dir)

SIZE = (40, 30)
CAMERA = 12  # of the phantom's path


def _needs_png(cli_features: str) -> None:
    if "png" not in endocast.io_features():
        pytest.skip("this build of the binding has no libpng (io_features: %s)"
                    % (endocast.io_features(),))
    if "png on" not in cli_features:
        pytest.skip("the CLI was built without libpng")


# ------------------------------------------------------------ read_volume


def test_read_volume_nrrd_is_read_nrrd(phantom):
    a = endocast.read_volume(phantom["nrrd"])
    b = endocast.read_nrrd(phantom["nrrd"])
    assert a.array.dtype == b.array.dtype and a.array.shape == b.array.shape
    assert np.array_equal(a.array, b.array)
    assert a.spacing == b.spacing and a.origin == b.origin


def test_read_volume_raw(tmp_path, tube):
    f = tmp_path / "tube.raw"
    tube.astype("<i2").tofile(f)
    nz, ny, nx = tube.shape
    v = endocast.read_volume(f, dims=(nx, ny, nz), type="i16",
                             spacing=(0.5, 0.75, 2.0))
    assert v.array.shape == tube.shape and v.array.dtype == np.int16
    assert np.array_equal(v.array, tube)
    assert v.spacing == (0.5, 0.75, 2.0) and v.origin == (0.0, 0.0, 0.0)
    u8 = endocast.read_volume(f, dims=(nx * 2, ny, nz), type=np.uint8)
    assert u8.array.tobytes() == tube.astype("<i2").tobytes()
    assert u8.spacing == (1.0, 1.0, 1.0)
    with pytest.raises(endocast.InvalidArgument, match="dims"):
        endocast.read_volume(f)
    with pytest.raises(endocast.InvalidArgument, match="both"):
        endocast.read_volume(f, dims=(nx, ny, nz))
    with pytest.raises(endocast.InvalidArgument, match="type"):
        endocast.read_volume(f, dims=(nx, ny, nz), type="i64")
    with pytest.raises(endocast.InvalidArgument, match="series"):
        endocast.read_volume(f, dims=(nx, ny, nz), type="i16", series="1.2")
    with pytest.raises(endocast.EndocastError):  # larger than the file
        endocast.read_volume(f, dims=(nx, ny, nz + 1), type="i16")
    with pytest.raises(endocast.Overflow):
        endocast.read_volume(f, dims=(nx, ny, nz), type="i16", max_voxels=10)


def test_read_volume_refuses(tmp_path, phantom):
    with pytest.raises(endocast.InvalidArgument, match="raw"):
        endocast.read_volume(phantom["nrrd"], dims=(1, 1, 1), type="u8")
    with pytest.raises(endocast.FileError):
        endocast.read_volume(tmp_path / "missing.nrrd")
    empty = tmp_path / "not_dicom"
    empty.mkdir()
    (empty / "notes.txt").write_text("not a DICOM file\n")
    if "dicom" in endocast.io_features():
        with pytest.raises(endocast.FormatError, match="no DICOM image"):
            endocast.read_volume(empty)
    else:
        with pytest.raises(endocast.Unsupported):
            endocast.read_volume(empty)


def test_read_volume_dicom_is_the_nrrd():
    """The shared DICOM series holds NRRD slices k = 53..116 of the chest
    CT (shared/data/README.md): the same voxels, spacing and positions."""
    d = shared_data_dir()
    if d is None or not (d / "chest_ct_dicom").is_dir() or \
            not (d / "chest_ct_512x512x141.nrrd").exists():
        pytest.skip("shared/data/chest_ct_dicom or the chest CT NRRD is absent")
    if "dicom" not in endocast.io_features():
        pytest.skip("this build of the binding has no DICOM reader (GDCM was "
                    "not found at build time)")
    dc = endocast.read_volume(d / "chest_ct_dicom")
    nr = endocast.read_volume(d / "chest_ct_512x512x141.nrrd")
    assert dc.array.shape == (64, 512, 512)
    assert dc.array.dtype == nr.array.dtype == np.int16
    assert np.array_equal(dc.array, nr.array[53:117])
    assert dc.spacing == pytest.approx(nr.spacing, abs=1e-6)
    k0 = round((dc.origin[2] - nr.origin[2]) / nr.spacing[2])
    assert k0 == 53 and dc.origin[:2] == pytest.approx(nr.origin[:2])


# ------------------------------------------------------------- camera_ray


def test_camera_ray_geometry():
    eye, fwd, up = (1.0, 2.0, 3.0), (0.0, 0.0, 2.0), (0.0, 1.0, 0.0)
    w, h = 9, 7
    centre = endocast.camera_ray(eye, fwd, up, 60.0, (w, h), 4, 3)
    assert centre.dtype == np.float32 and centre.shape == (3,)
    assert np.allclose(centre, (0, 0, 1), atol=1e-7)
    for x, y in ((0, 0), (8, 0), (0, 6), (8, 6), (2, 5)):
        d = endocast.camera_ray(eye, fwd, up, 60.0, (w, h), x, y)
        assert abs(float(np.linalg.norm(d.astype(np.float64))) - 1.0) < 1e-6
        m = endocast.camera_ray(eye, fwd, up, 60.0, (w, h), w - 1 - x, y)
        assert m[0] == pytest.approx(-d[0], abs=1e-6) and m[1] == pytest.approx(d[1])
    top = endocast.camera_ray(eye, fwd, up, 60.0, (w, h), 4, 0)
    assert top[1] > 0  # row 0 is the top: towards up
    # the vertical field of view spans the image's height (pixel centres)
    half = math.atan(math.tan(math.radians(30.0)) * (h - 1) / h)
    assert math.atan2(float(top[1]), float(top[2])) == pytest.approx(half, rel=1e-5)
    for bad in ((w, 0), (-1, 0), (0, h)):
        with pytest.raises(endocast.InvalidArgument):
            endocast.camera_ray(eye, fwd, up, 60.0, (w, h), *bad)
    with pytest.raises(endocast.InvalidArgument):
        endocast.camera_ray(eye, fwd, (0, 0, 1), 60.0, (w, h), 0, 0)  # parallel
    with pytest.raises(endocast.EndocastError):
        endocast.camera_ray(eye, fwd, up, 180.0, (w, h), 0, 0)
    with pytest.raises(endocast.InvalidArgument):
        endocast.camera_ray(eye, (0, 0), up, 60.0, (w, h), 0, 0)


def test_camera_ray_with_depth_finds_the_wall():
    """eye + Z * camera_ray lands on the wall the renderer hit: a slab of
    tissue from z = 20 mm on, seen from z = 5."""
    n = 32
    vol = np.full((n, n, n), -1000, dtype=np.int16)
    vol[20:] = 100
    tf = [(-1000, 0, 0, 0, 0), (-200, 0, 0, 0, 0), (0, 1, 1, 1, 1)]
    eye, fwd, up, fov = (15.5, 15.5, 5.0), (0.2, -0.1, 1.0), (0.0, 1.0, 0.0), 70.0
    res = endocast.render(vol, (1, 1, 1), tf, eye, fwd, up, fov=fov,
                          size=SIZE, step=0.25)
    hit = 0
    for y in range(0, SIZE[1], 5):
        for x in range(0, SIZE[0], 7):
            z = float(res.depth[y, x])
            if not math.isfinite(z):
                continue
            d = endocast.camera_ray(eye, fwd, up, fov, SIZE, x, y)
            p = np.asarray(eye) + z * d.astype(np.float64)
            # the first non-empty sample: past z = 19 + (-200 of -1000..100)
            assert 19.0 <= p[2] <= 19.0 + 1.0 + 0.25 + 1e-3, (x, y, p)
            hit += 1
    assert hit > 10


# ------------------------------------------------------------ path_frames


def test_path_frames(phantom):
    cams = endocast.read_path(phantom["path"])
    n = len(cams)
    same = endocast.path_frames(cams, n)
    assert same.dtype == np.float32 and np.array_equal(same, cams)
    few = endocast.path_frames(cams, 5)
    for f in range(5):
        assert np.array_equal(few[f], cams[(f * (n - 1) + 2) // 4])
    many = endocast.path_frames(cams, 3 * n)
    assert many.shape == (3 * n, 9)
    assert np.array_equal(many[0], cams[0]) and np.array_equal(many[-1], cams[-1])
    steps = np.linalg.norm(np.diff(many[:, :3].astype(np.float64), axis=0), axis=1)
    assert steps.max() < 1.5 * np.median(steps)  # constant speed
    assert np.allclose(np.linalg.norm(many[:, 3:6], axis=1), 1.0, atol=1e-4)
    with pytest.raises(endocast.InvalidArgument):
        endocast.path_frames(cams, 0)
    with pytest.raises(endocast.InvalidArgument):
        endocast.path_frames(cams[:, :6], 4)
    bad = cams[:3].copy()
    bad[1, 6:9] = bad[1, 3:6]  # up parallel to forward
    with pytest.raises(endocast.InvalidArgument):
        endocast.path_frames(bad, 10)


# ------------------------------------------------------------ encode_png


def test_encode_png_is_the_cli_png(phantom, tools, cli_features, tmp_path):
    _needs_png(cli_features)
    lines = [ln for ln in phantom["path"].read_text().splitlines()
             if ln.strip() and not ln.lstrip().startswith("#")]
    one = tmp_path / "one.path"
    one.write_text(lines[CAMERA] + "\n")
    c = endocast.read_path(one)[0]
    v = endocast.read_volume(phantom["nrrd"])
    out = tmp_path / "f.png"
    run_cli(tools, "--volume", str(phantom["nrrd"]), "--tf", str(phantom["tf"]),
            "--path", str(one), "--size", "%dx%d" % SIZE, "--out", str(out),
            "--depth", str(tmp_path / "d.png"))
    res = endocast.render(v.array, v.spacing, endocast.read_tf(phantom["tf"]),
                          c[0:3], c[3:6], c[6:9], size=SIZE, origin=v.origin)
    data = endocast.encode_png(res.rgba)
    assert data == (tmp_path / "f_0000.png").read_bytes()
    back = tmp_path / "back.png"
    back.write_bytes(data)
    assert np.array_equal(read_png_rgba8(back), png_quantise(res.rgba))
    # rows with a stride (a view into a wider image) give the same bytes
    wide = np.zeros((SIZE[1], SIZE[0] + 3, 4), dtype=np.float32)
    wide[:, :SIZE[0]] = res.rgba
    wide[:, SIZE[0]:] = 0.7
    assert endocast.encode_png(wide[:, :SIZE[0]]) == data
    assert endocast.encode_png(res.rgba.astype(np.float64)) == data
    # the CLI's depth image: the finite Z range, near bright
    z = res.depth
    fin = z[np.isfinite(z)]
    gray = endocast.encode_png_gray(z, float(fin.min()), float(fin.max()))
    assert gray == (tmp_path / "d_0000.png").read_bytes()


def test_encode_png_refuses(cli_features):
    _needs_png(cli_features)
    with pytest.raises(endocast.InvalidArgument):
        endocast.encode_png(np.zeros((4, 4, 3), np.float32))
    with pytest.raises(endocast.InvalidArgument):
        endocast.encode_png(np.zeros((0, 4, 4), np.float32))
    with pytest.raises(endocast.InvalidArgument):
        endocast.encode_png_gray(np.zeros((4, 4, 4), np.float32), 0, 1)
    with pytest.raises(endocast.NonFinite):
        endocast.encode_png_gray(np.zeros((4, 4), np.float32), 0, float("nan"))
