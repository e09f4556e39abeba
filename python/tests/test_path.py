"""endocast-path (endocast.path): camera paths along a lumen, on a
synthetic bent tube and on the real chest CT (trachea to the right main
bronchus), and its refusals."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Dict, Tuple

import numpy as np
import pytest

_REASON = ("the path planner needs scipy and scikit-image, which are not "
           "installed here (pip install 'endocast[path]'): its tests skip")
try:
    import scipy.ndimage  # noqa: F401
    import skimage.graph  # noqa: F401
except ImportError as _e:
    pytest.skip("%s (%s)" % (_REASON, _e), allow_module_level=True)

import endocast  # noqa: E402
from endocast.path import PathError, main, plan_path  # noqa: E402
from conftest import shared_data_dir  # noqa: E402

# ------------------------------------------------------------ helpers


def write_nrrd(path: Path, vol: np.ndarray, spacing, origin) -> Path:
    """A raw little-endian int16 NRRD of a [z, y, x] array."""
    nz, ny, nx = vol.shape
    sx, sy, sz = spacing
    hdr = ("NRRD0004\ntype: int16\ndimension: 3\nsizes: %d %d %d\n"
           "space: left-posterior-superior\n"
           "space directions: (%r,0,0) (0,%r,0) (0,0,%r)\n"
           "space origin: (%r,%r,%r)\nendian: little\nencoding: raw\n\n"
           % ((nx, ny, nz, sx, sy, sz) + tuple(origin)))
    path.write_bytes(hdr.encode() + np.ascontiguousarray(vol, dtype="<i2").tobytes())
    return path


def world_grid(shape, spacing, origin):
    """World x, y, z of every voxel of a [z, y, x] array."""
    k, j, i = np.meshgrid(*(np.arange(n) for n in shape), indexing="ij")
    return (origin[0] + i * spacing[0], origin[1] + j * spacing[1],
            origin[2] + k * spacing[2])


def seg_dist(px, pz, a, b):
    """In-plane (x, z) distance to the segment a-b."""
    ax, az = a
    dx, dz = b[0] - ax, b[1] - az
    t = np.clip(((px - ax) * dx + (pz - az) * dz) / (dx * dx + dz * dz), 0.0, 1.0)
    return np.hypot(px - ax - t * dx, pz - az - t * dz)


# The bent tube, world mm: in the plane y = YC, up along +z at x = X0 from
# z = Z0, a quarter circle of radius R (centre (X0 + R, Z1)) turning to +x,
# then along +x at z = Z1 + R up to x = X2.
ORIGIN = (-10.0, 5.0, 20.0)
SPACING = (0.8, 1.0, 1.25)
SHAPE = (45, 31, 76)           # z, y, x: 55 x 30 x 60 mm
X0, YC, Z0, Z1, R, X2 = 2.0, 20.0, 20.0, 45.0, 20.0, 50.0
RADIUS = 5.0
START = (X0, YC, 28.0)
END = (X2 - 4.0, YC, Z1 + R)
# Centre line length from START to END.
TUBE_LENGTH = (Z1 - START[2]) + 0.5 * math.pi * R + (END[0] - (X0 + R))


def tube_dist(x, y, z):
    """Distance (mm) to the tube's centre line."""
    x, y, z = (np.asarray(c, dtype=np.float64) for c in (x, y, z))
    d1 = seg_dist(x, z, (X0, Z0 - 50.0), (X0, Z1))
    d2 = seg_dist(x, z, (X0 + R, Z1 + R), (X2 + 50.0, Z1 + R))
    cx, cz = X0 + R, Z1
    ang = np.arctan2(z - cz, x - cx)
    d3 = np.where((ang >= 0.5 * math.pi) & (ang <= math.pi),
                  np.abs(np.hypot(x - cx, z - cz) - R), np.inf)
    return np.hypot(np.minimum(np.minimum(d1, d2), d3), y - YC)


def make_bent_tube() -> np.ndarray:
    """int16 [z, y, x]: air (-1000) in the tube, textured tissue around."""
    x, y, z = world_grid(SHAPE, SPACING, ORIGIN)
    tissue = 40.0 + 30.0 * np.sin(0.7 * x) * np.cos(0.5 * y + 0.3 * z)
    return np.where(tube_dist(x, y, z) < RADIUS, -1000.0, tissue).astype(np.int16)


@pytest.fixture(scope="module")
def bent(tmp_path_factory: pytest.TempPathFactory) -> Dict[str, object]:
    vol = make_bent_tube()
    d = tmp_path_factory.mktemp("bent")
    nrrd = write_nrrd(d / "bent.nrrd", vol, SPACING, ORIGIN)
    tf = d / "tube.tf"
    tf.write_text("# opacity 0 up to -500\n-1024 0 0 0 0\n-500 0 0 0 0\n"
                  "-100 0.9 0.5 0.4 0.5\n2000 1 1 1 1\n")
    return dict(vol=vol, nrrd=nrrd, tf=tf, dir=d)


def _cli(*args: str) -> int:
    return main([str(a) for a in args])


def _xyz(p) -> str:
    return ",".join(repr(float(c)) for c in p)


def check_frames(cams: np.ndarray, step: float) -> None:
    """Unit forward and up at right angles; eyes evenly spaced."""
    f, u = cams[:, 3:6], cams[:, 6:9]
    assert np.allclose(np.linalg.norm(f, axis=1), 1.0, atol=1e-5)
    assert np.allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-5)
    assert np.abs(np.sum(f * u, axis=1)).max() < 1e-5
    gaps = np.linalg.norm(np.diff(cams[:, :3], axis=0), axis=1)
    assert gaps.max() < 1.05 * step and gaps.min() > 0.85 * step


# ------------------------------------------------------- synthetic tube


def test_bent_tube_follows_centre_line(bent):
    info: dict = {}
    cams = plan_path(bent["vol"], SPACING, ORIGIN, START, END, lumen_hu=-500,
                     info=info)
    eyes = cams[:, :3]
    assert np.allclose(eyes[0], START) and np.allclose(eyes[-1], END)
    off = tube_dist(eyes[:, 0], eyes[:, 1], eyes[:, 2])
    assert off.max() < 0.8, "%.2f mm off the centre line" % off.max()
    length = float(np.sum(np.linalg.norm(np.diff(eyes, axis=0), axis=1)))
    assert abs(length - TUBE_LENGTH) < 0.03 * TUBE_LENGTH, (length, TUBE_LENGTH)
    check_frames(cams, 1.0)
    # The forward direction follows the bend: +z at the start, +x at the end.
    assert cams[0, 5] > 0.95 and cams[-1, 3] > 0.95
    # Default up: the path starts along z, so -y; the tube bends in the
    # x-z plane, so a rotation-minimising up never leaves -y.
    assert np.all(cams[:, 7] < -0.999), cams[:, 6:9].min(axis=0)
    assert info["smooth"] == pytest.approx(3.0)


def test_bent_tube_up_in_plane_does_not_roll(bent):
    """An up in the plane of the bend turns with the bend and nothing more:
    from +x (forward +z) to -z (forward +x)."""
    cams = plan_path(bent["vol"], SPACING, ORIGIN, START, END, lumen_hu=-500,
                     up=(1.0, 0.0, 0.3), step=0.5)
    u = cams[:, 6:9]
    assert np.allclose(u[0], (1.0, 0.0, 0.0), atol=1e-3)
    assert np.abs(u[:, 1]).max() < 1e-3          # stays in the x-z plane
    assert np.allclose(u[-1], (0.0, 0.0, -1.0), atol=0.05)
    check_frames(cams, 0.5)


def test_bent_tube_cli_and_tf(bent, capsys):
    out1 = bent["dir"] / "hu.path"
    out2 = bent["dir"] / "tf.path"
    assert _cli("--volume", bent["nrrd"], "--lumen", "-500", "--from", _xyz(START),
                "--to", _xyz(END), "--out", out1) == 0
    assert "cameras" in capsys.readouterr().out
    assert _cli("--volume", bent["nrrd"], "--tf", bent["tf"], "--from", _xyz(START),
                "--to", _xyz(END), "--out", out2, "--spacing-step", "2",
                "--smooth", "2", "--quiet") == 0
    assert capsys.readouterr().out == ""
    text = out1.read_text()
    assert text.startswith("#")
    a = endocast.read_path(out1)
    want = plan_path(bent["vol"], SPACING, ORIGIN, START, END, lumen_hu=-500)
    assert a.shape == want.shape and np.allclose(a, want, atol=1e-5)
    b = endocast.read_path(out2)
    want = plan_path(bent["vol"], SPACING, ORIGIN, START, END,
                     tf=endocast.read_tf(bent["tf"]), step=2.0, smooth=2.0)
    assert np.allclose(b, want, atol=1e-5)
    assert np.allclose(b, plan_path(bent["vol"], SPACING, ORIGIN, START, END,
                                    lumen_hu=-500, step=2.0, smooth=2.0),
                       atol=1e-5)
    check_frames(b.astype(np.float64), 2.0)


def test_margin_crop(bent):
    """A margin that leaves the whole tube in the box changes nothing; a
    small one searches a smaller box (whose faces count as wall) and still
    keeps to the centre line."""
    full: dict = {}
    a = plan_path(bent["vol"], SPACING, ORIGIN, START, END, lumen_hu=-500,
                  info=full)
    b = plan_path(bent["vol"], SPACING, ORIGIN, START, END, lumen_hu=-500,
                  margin=20.0)
    assert np.abs(a - b).max() < 1e-9
    small: dict = {}
    c = plan_path(bent["vol"], SPACING, ORIGIN, START, END, lumen_hu=-500,
                  margin=3.0, info=small)
    assert small["lumen_voxels"] < 0.8 * full["lumen_voxels"]
    off = tube_dist(c[:, 0], c[:, 1], c[:, 2])
    assert off.max() < 2.0, off.max()


# ------------------------------------------------------------ refusals


def _refused(capsys, bent, *args: str, start=START, end=END) -> str:
    rc = _cli("--volume", bent["nrrd"], "--lumen", "-500", "--from", _xyz(start),
              "--to", _xyz(end), "--out", bent["dir"] / "no.path", *args)
    err = capsys.readouterr().err
    assert rc == 1, err
    assert err.startswith("endocast-path: error: ")
    return err


def test_refuses_point_outside_volume(bent, capsys):
    err = _refused(capsys, bent, start=(START[0], START[1], ORIGIN[2] - 5.0))
    assert "start point" in err and "outside the volume" in err
    err = _refused(capsys, bent, end=(500.0, 0.0, 0.0))
    assert "end point" in err and "outside the volume" in err


def test_refuses_points_not_in_lumen(bent, capsys):
    err = _refused(capsys, bent, start=(X0 + 8.0, YC, 30.0))
    assert "start point" in err and "not in the lumen" in err and "below -500" in err
    err = _refused(capsys, bent, end=(X0, YC - 8.0, 30.0))
    assert "end point" in err and "not in the lumen" in err
    rc = _cli("--volume", bent["nrrd"], "--tf", bent["tf"], "--from",
              _xyz((X0 + 8.0, YC, 30.0)), "--to", _xyz(END), "--out",
              bent["dir"] / "no.path")
    err = capsys.readouterr().err
    assert rc == 1 and "opacity" in err and "not in the lumen" in err


def test_refuses_unconnected_points(tmp_path, capsys):
    x, y, z = world_grid((30, 30, 40), (1.0, 1.0, 1.0), (0.0, 0.0, 0.0))
    air = (np.hypot(x - 10.0, y - 15.0) < 4.0) | (np.hypot(x - 30.0, y - 15.0) < 4.0)
    vol = np.where(air, -1000, 50).astype(np.int16)
    f = write_nrrd(tmp_path / "two.nrrd", vol, (1.0, 1.0, 1.0), (0.0, 0.0, 0.0))
    rc = _cli("--volume", f, "--lumen", "-500", "--from", "10,15,5", "--to",
              "30,15,25", "--out", tmp_path / "no.path")
    err = capsys.readouterr().err
    assert rc == 1 and "not connected" in err and "6-connected" in err
    assert not (tmp_path / "no.path").exists()
    with pytest.raises(PathError, match="not connected"):
        plan_path(vol, (1.0, 1.0, 1.0), (0.0, 0.0, 0.0), (10, 15, 5), (30, 15, 25),
                  lumen_hu=-500)


def test_refuses_bad_inputs(bent, tmp_path, capsys):
    vol = bent["vol"]
    with pytest.raises(PathError, match="exactly one"):
        plan_path(vol, SPACING, ORIGIN, START, END)
    with pytest.raises(PathError, match="exactly one"):
        plan_path(vol, SPACING, ORIGIN, START, END, lumen_hu=-500,
                  tf=[(-1000, 0, 0, 0, 0), (0, 1, 1, 1, 1)])
    with pytest.raises(PathError, match="spacing"):
        plan_path(vol, (1.0, 0.0, 1.0), ORIGIN, START, END, lumen_hu=-500)
    with pytest.raises(PathError, match="same point|single point"):
        plan_path(vol, SPACING, ORIGIN, START, START, lumen_hu=-500)
    # A directory without a DICOM series (read as one).
    rc = _cli("--volume", tmp_path, "--lumen", "-500", "--from", _xyz(START),
              "--to", _xyz(END), "--out", tmp_path / "no.path")
    err = capsys.readouterr().err
    assert rc == 1 and "DICOM" in err
    rc = _cli("--volume", tmp_path / "missing.nrrd", "--lumen", "-500", "--from",
              _xyz(START), "--to", _xyz(END), "--out", tmp_path / "no.path")
    err = capsys.readouterr().err
    assert rc == 1 and "missing.nrrd" in err
    with pytest.raises(SystemExit) as e:   # usage errors: argparse's status 2
        _cli("--volume", bent["nrrd"], "--lumen", "-500", "--from", "1,2",
             "--to", _xyz(END), "--out", tmp_path / "no.path")
    assert e.value.code == 2
    capsys.readouterr()


def test_console_script_help():
    exe = Path(sys.executable).with_name("endocast-path")
    if not exe.exists():
        pytest.skip("the endocast-path console script is not installed next to "
                    "%s (package not installed with pip)" % sys.executable)
    res = subprocess.run([str(exe), "--help"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, universal_newlines=True)
    assert res.returncode == 0, res.stderr
    assert "--lumen" in res.stdout and "DICOM" in res.stdout and "NRRD" in res.stdout


# ------------------------------------------------------------- chest CT

# Voxel (i, j, k) landmarks of shared/data/README.md, in path order: the
# trachea from above to below, then the right main bronchus.
LANDMARKS = [(250, 230, 113), (244, 237, 105), (240, 241, 97), (238, 242, 89),
             (236, 242, 85), (227, 240, 81), (220, 238, 77), (213, 238, 69),
             (207, 241, 61), (203, 241, 57)]
# The airway wall from inside (shared/data/README.md): opacity 0 up to
# -700 HU, 0.6 at -450 HU, 1.0 at 200 HU.
AIRWAY_TF = [(-1024.0, 0.0, 0.0, 0.0, 0.0), (-700.0, 0.9, 0.6, 0.5, 0.0),
             (-450.0, 0.95, 0.7, 0.6, 0.6), (200.0, 1.0, 0.9, 0.8, 1.0),
             (3071.0, 1.0, 1.0, 1.0, 1.0)]


@pytest.fixture(scope="module")
def chest_path(tmp_path_factory: pytest.TempPathFactory) -> Tuple[object, np.ndarray, np.ndarray]:
    """The chest CT, the landmarks in world mm, and the cameras that
    endocast-path plans from the top of the trachea to the end of the
    right main bronchus (--lumen -900)."""
    d = shared_data_dir()
    f = d / "chest_ct_512x512x141.nrrd" if d else None
    if f is None or not f.exists():
        pytest.skip("chest_ct_512x512x141.nrrd not found in %s (set ENDOCAST_DATA)"
                    % (d or "<repository>/../shared/data"))
    ct = endocast.read_nrrd(f)
    sp, org = np.array(ct.spacing), np.array(ct.origin)
    marks = org + np.array(LANDMARKS, dtype=np.float64) * sp
    out = tmp_path_factory.mktemp("chest") / "trachea_rmb.path"
    assert _cli("--volume", f, "--lumen", "-900", "--from", _xyz(marks[0]),
                "--to", _xyz(marks[-1]), "--out", out, "--quiet") == 0
    return ct, marks, endocast.read_path(out).astype(np.float64)


def test_chest_path_passes_the_landmarks(chest_path):
    _, marks, cams = chest_path
    eyes = cams[:, :3]
    d = np.linalg.norm(eyes[:, None, :] - marks[None, :, :], axis=2)
    nearest, where = d.min(axis=0), d.argmin(axis=0)
    assert nearest.max() < 5.0, "landmark distances (mm): %s" % np.round(nearest, 2)
    assert np.all(np.diff(where) >= 0), "landmarks passed out of order: %s" % where
    length = float(np.sum(np.linalg.norm(np.diff(eyes, axis=0), axis=1)))
    poly = float(np.sum(np.linalg.norm(np.diff(marks, axis=0), axis=1)))
    assert length <= 1.3 * poly, (length, poly)
    check_frames(cams, 1.0)


def test_chest_path_views_are_clear(chest_path):
    """At every camera, the centre pixel's first non-empty sample (airway
    TF) is at least 2 mm ahead: no camera looks into a wall at close range."""
    ct, _, cams = chest_path
    vol = endocast.Volume(ct.array, ct.spacing, ct.origin)
    r = endocast.Renderer(endocast.Pyramid(vol), (5, 5), outputs=("depth",))
    r.set_tf(endocast.TransferFunction(AIRWAY_TF))
    depth = []
    for c in cams:
        r.run(c[0:3], c[3:6], c[6:9], fov=30.0)
        depth.append(float(r.depth[2, 2]))
    r.close()
    assert min(depth) >= 2.0, "centre-pixel depths (mm): min %.2f at camera %d" % (
        min(depth), int(np.argmin(depth)))
