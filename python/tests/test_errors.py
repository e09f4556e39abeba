"""Status codes become exceptions carrying the library's message."""

from __future__ import annotations

import numpy as np
import pytest

import endocast
from conftest import tube_camera

CAM = tube_camera()


def test_error_attributes(tube_renderer):
    with pytest.raises(endocast.EndocastError) as ei:
        tube_renderer.run(CAM["eye"], (0, 0, 0), CAM["up"])
    e = ei.value
    assert isinstance(e, endocast.InvalidArgument) and isinstance(e, ValueError)
    assert e.status == endocast.EC_EINVAL and e.status_name == "EC_EINVAL"
    assert e.where == "ec_render_run"
    assert e.message == tube_renderer.last_error and "forward" in e.message
    assert e.message in str(e) and endocast.status_str(e.status) in str(e)


@pytest.mark.parametrize("cam,word", [
    (dict(CAM, dir=(0, 0, 0)), "forward"),
    (dict(CAM, up=CAM["dir"]), "parallel"),
    (dict(CAM, fov=180.0), "fov"),
    (dict(CAM, fov=0.0), "fov"),
])
def test_bad_camera(tube_renderer, cam, word):
    with pytest.raises(endocast.InvalidArgument) as ei:
        tube_renderer.run(**cam)
    assert word in ei.value.message
    with pytest.raises(endocast.InvalidArgument) as ei2:
        tube_renderer.check(**cam)
    assert ei2.value.message == ei.value.message


def test_non_finite_camera(tube_renderer):
    with pytest.raises(endocast.EndocastError) as ei:
        tube_renderer.run(**dict(CAM, eye=(float("nan"), 0, 0)))
    assert ei.value.status in (endocast.EC_ENONFINITE, endocast.EC_EINVAL)
    assert ei.value.message


def test_camera_shape(tube_renderer):
    with pytest.raises(endocast.InvalidArgument, match="eye"):
        tube_renderer.run(**dict(CAM, eye=(1, 2)))


@pytest.mark.parametrize("kw,word", [
    (dict(ns=3), "ns"),
    (dict(ns=2048), "ns"),
    (dict(step=-1.0), "step"),
    (dict(ert=1.0), "ert"),
    (dict(max_level=-2), "max_level"),
    (dict(method="distance"), "distance"),  # not in the renderer's methods
])
def test_bad_settings(tube_renderer, kw, word):
    with pytest.raises(endocast.EndocastError) as ei:
        tube_renderer.run(**CAM, **kw)
    assert ei.value.status == endocast.EC_EINVAL
    assert word in ei.value.message, ei.value.message


def test_bad_names(tube_renderer):
    with pytest.raises(endocast.InvalidArgument, match="unknown method 'fast'"):
        tube_renderer.run(**CAM, method="fast")
    with pytest.raises(endocast.InvalidArgument, match="gradient"):
        tube_renderer.run(**CAM, gradient="sobel")
    with pytest.raises(endocast.InvalidArgument, match="interp"):
        tube_renderer.run(**CAM, interp="cubic")
    with pytest.raises(endocast.InvalidArgument, match="isa"):
        tube_renderer.run(**CAM, isa="altivec")
    # a known ISA this build or CPU lacks (NEON off AArch64, AVX2 on ARM)
    for isa in ("neon", "avx2"):
        if not endocast.isa_supported(isa):
            with pytest.raises(endocast.Unsupported, match=isa):
                tube_renderer.run(**CAM, isa=isa)
    with pytest.raises(TypeError, match="unknown setting 'speed'"):
        tube_renderer.run(**CAM, speed=3)
    with pytest.raises(endocast.InvalidArgument, match="ns"):
        tube_renderer.run(**CAM, ns=2.5)  # an int field


def test_every_settings_field_is_accepted(tube_renderer):
    values = dict(method="block", ns=2, step=0.7, ert_eps=0.02, t_max=50.0,
                  shade=True, ka=0.3, kd=0.7, ks=0.1, shininess=10.0, k1=0.0,
                  k2=0.0, isa="scalar", interp="trilinear", precision="float",
                  max_level=-1, gradient="cell")
    assert set(values) == set(endocast.SETTINGS_FIELDS)
    stats = tube_renderer.run(**CAM, **values)
    assert stats.isa == "scalar"


@pytest.mark.parametrize("dtype", [np.float64, np.int32, np.int8, np.uint32, bool])
def test_wrong_dtype(tube, dtype):
    with pytest.raises(endocast.DtypeError) as ei:
        endocast.Volume(tube.astype(dtype), (1, 1, 1))
    assert isinstance(ei.value, TypeError) and isinstance(ei.value, endocast.EndocastError)
    assert ei.value.status == endocast.EC_EINVAL
    assert "dtype" in str(ei.value)


def test_bad_volumes(tube):
    with pytest.raises(endocast.InvalidArgument, match="3-D"):
        endocast.Volume(tube[0], (1, 1, 1))
    with pytest.raises(endocast.InvalidArgument, match="spacing"):
        endocast.Volume(tube, (0, 1, 1))
    with pytest.raises(endocast.InvalidArgument):
        endocast.Volume(tube[:1], (1, 1, 1))  # nz = 1
    f = tube.astype(np.float32)
    f[3, 4, 5] = np.nan
    with pytest.raises(endocast.NonFinite) as ei:
        endocast.Volume(f, (1, 1, 1))
    assert ei.value.where == "ec_volume_create" and ei.value.message
    with pytest.raises(endocast.InvalidArgument, match="pass copy=None"):
        endocast.Volume(tube.transpose(2, 1, 0), (1, 1, 1))


def test_bad_tf_and_pyramid(tube):
    with pytest.raises(endocast.InvalidArgument) as ei:
        endocast.TransferFunction([(0, 0, 0, 0, 0), (0, 1, 1, 1, 1)])
    assert ei.value.where == "ec_tf_create_from_nodes" and ei.value.message
    with pytest.raises(endocast.InvalidArgument, match="rows of 5"):
        endocast.TransferFunction([(0, 0, 0, 0), (1, 1, 1, 1)])
    vol = endocast.Volume(tube, (1, 1, 1))
    with pytest.raises(endocast.InvalidArgument) as ei:
        endocast.Pyramid(vol, leaf=64)
    assert ei.value.message


def test_no_tf(tube):
    r = endocast.Renderer(endocast.Pyramid(endocast.Volume(tube, (1, 1, 1))), (8, 8))
    with pytest.raises(endocast.NoTransferFunction):
        r.run(**CAM)


def test_bad_renderer(tube):
    pyr = endocast.Pyramid(endocast.Volume(tube, (1, 1, 1)))
    with pytest.raises(endocast.InvalidArgument) as ei:
        endocast.Renderer(pyr, (0, 10))
    assert ei.value.where == "ec_render_create" and ei.value.message
    with pytest.raises(endocast.InvalidArgument, match="output"):
        endocast.Renderer(pyr, (8, 8), outputs=("rgba", "normals"))
    ctx = endocast.Context(max_render_bytes=1000)
    pyr2 = endocast.Pyramid(endocast.Volume(tube, (1, 1, 1), ctx=ctx))
    with pytest.raises(endocast.Overflow) as ei:
        endocast.Renderer(pyr2, (64, 64))
    assert "max_render_bytes" in ei.value.message


def test_closed_objects(tube):
    vol = endocast.Volume(tube, (1, 1, 1))
    vol.close()
    with pytest.raises(endocast.BadState, match="closed"):
        endocast.Pyramid(vol)


def test_reader_errors(tmp_path):
    with pytest.raises(endocast.FileError) as ei:
        endocast.read_nrrd(tmp_path / "missing.nrrd")
    assert "missing.nrrd" in str(ei.value) and ei.value.message
    bad = tmp_path / "bad.nrrd"
    bad.write_bytes(b"NRRD0004\ntype: banana\n\n")
    with pytest.raises(endocast.EndocastError) as ei:
        endocast.read_nrrd(bad)
    assert ei.value.status == endocast.EC_EFORMAT and ei.value.message
    tf = tmp_path / "x.tf"
    tf.write_text("0 0 0 0 0\n1 1 1 1 1\n2 1 1 1 1\n")
    with pytest.raises(endocast.Overflow):
        endocast.read_tf(tf, max_records=2)
    with pytest.raises(TypeError, match="reader limit"):
        endocast.read_tf(tf, max_speed=2)
