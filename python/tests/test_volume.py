"""Volumes borrow numpy arrays without copying; life cycle and order."""

from __future__ import annotations

import gc
import sys
import warnings

import numpy as np
import pytest

import endocast
from conftest import TUBE_SPACING, TUBE_TF, tube_camera


def _frame(arr, **kw):
    res = endocast.render(arr, TUBE_SPACING, TUBE_TF, **tube_camera(),
                          size=(40, 32), **kw)
    return res.rgba.tobytes() + res.depth.tobytes()


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.int16, np.float32])
def test_dtypes_borrowed(tube, dtype):
    a = (tube.astype(np.float32) + 1000.0).clip(0, 255).astype(dtype)
    v = endocast.Volume(a, (1, 1, 1))
    assert v.borrowed and v.dtype == np.dtype(dtype)
    assert v.array is a and v.shape == a.shape
    endocast.Pyramid(v)


def test_strided_view_borrowed_same_bits(tube):
    big = np.full((50, 47, 45), 60, dtype=np.int16)
    big[3:43, 2:42, 4:44] = tube
    view = big[3:43, 2:42, 4:44]
    assert not view.flags["C_CONTIGUOUS"]
    v = endocast.Volume(view, TUBE_SPACING)
    assert v.borrowed and np.shares_memory(v.array, big)
    assert _frame(view) == _frame(np.ascontiguousarray(view))


def test_copy_modes(tube):
    t = tube.transpose(0, 2, 1)  # x not contiguous
    with pytest.raises(endocast.InvalidArgument):
        endocast.Volume(t, TUBE_SPACING)
    v = endocast.Volume(t, TUBE_SPACING, copy=None)
    assert not v.borrowed and v.array is not None
    assert not np.shares_memory(v.array, t)
    assert _frame(t) == _frame(np.ascontiguousarray(t))
    # copy=True: the library's own copy; the caller may change the array
    a = tube.copy()
    v = endocast.Volume(a, TUBE_SPACING, copy=True)
    assert not v.borrowed and v.array is None
    refs = sys.getrefcount(a)
    v2 = endocast.Volume(a, TUBE_SPACING)
    assert sys.getrefcount(a) == refs + 2
    del v2
    gc.collect()
    assert sys.getrefcount(a) == refs
    # reversed axes and big-endian data need a copy
    with pytest.raises(endocast.InvalidArgument, match="strides"):
        endocast.Volume(tube[:, ::-1], TUBE_SPACING)
    be = tube.astype(">i2")
    with pytest.raises(endocast.InvalidArgument, match="byte order"):
        endocast.Volume(be, TUBE_SPACING)
    assert _frame(be) == _frame(tube)


def _objects(arr):
    vol = endocast.Volume(arr, TUBE_SPACING)
    pyr = endocast.Pyramid(vol)
    r = endocast.Renderer(pyr, (24, 16))
    r.set_tf(endocast.TransferFunction(TUBE_TF))
    return vol, pyr, r


def test_parents_kept_alive_and_freed_in_order(tube):
    a = tube.copy()
    refs = sys.getrefcount(a)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a failed destroy warns
        vol, pyr, r = _objects(a)
        vol.close()
        pyr.close()  # the renderer still uses them: nothing destroyed yet
        r.run(**tube_camera())
        view = r.rgba
        r.close()
        # the view keeps the renderer's buffers (and so everything) alive
        assert view.shape == (16, 24, 4) and np.isfinite(view).all()
        assert sys.getrefcount(a) == refs + 2  # vol.array, its handle
        del vol, pyr, r
        gc.collect()
        assert sys.getrefcount(a) == refs + 1  # the volume's handle
        del view
        gc.collect()
        assert sys.getrefcount(a) == refs  # everything is freed


def test_cyclic_garbage_freed_in_order(tube):
    """A reference cycle holding every object is finalised by the garbage
    collector in arbitrary order: children are still destroyed first."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for _ in range(3):
            vol, pyr, r = _objects(tube)
            r.run(**tube_camera())
            bag = {"vol": vol, "pyr": pyr, "r": r, "view": r.rgba}
            bag["self"] = bag
            vol._bag = pyr._bag = r._bag = bag
            del vol, pyr, r, bag
            gc.collect()


def test_output_views(tube_renderer):
    r = tube_renderer
    r.run(**tube_camera())
    rgba, depth, skip = r.rgba, r.depth, r.skip
    assert rgba.dtype == np.float32 and rgba.shape == (40, 48, 4)
    assert depth.shape == skip.shape == (40, 48)
    assert r.alpha is None
    assert not rgba.flags.writeable
    with pytest.raises(ValueError):
        rgba[0, 0, 0] = 1.0
    # premultiplied: colour <= alpha for white-capped TF colours
    assert (rgba[..., :3] <= rgba[..., 3:] + 1e-6).all()
    # the views show the next run's frame (same buffers)
    before = rgba.copy()
    r.run(**tube_camera(), shade=False)
    assert not np.array_equal(before, rgba)


def test_depth_only_and_alpha_only(tube):
    pyr = endocast.Pyramid(endocast.Volume(tube, TUBE_SPACING))
    tf = endocast.TransferFunction(TUBE_TF)
    full = endocast.Renderer(pyr, (32, 24), outputs=("rgba", "depth"))
    full.set_tf(tf)
    full.run(**tube_camera())
    d = endocast.Renderer(pyr, (32, 24), outputs=("depth",))
    d.set_tf(tf)
    d.run(**tube_camera())
    assert d.rgba is None and np.array_equal(d.depth, full.depth)
    a = endocast.Renderer(pyr, (32, 24), outputs=("alpha",))
    a.set_tf(tf)
    a.run(**tube_camera())
    assert a.alpha.tobytes() == np.ascontiguousarray(full.rgba[..., 3]).tobytes()


def test_stats_and_info():
    assert endocast.version() == endocast.__version__
    assert endocast.isa_supported("scalar") and endocast.isa_supported("auto")
    assert endocast.isa_best() in endocast.ISAS
    assert "progressive" in endocast.METHODS
    # the binding is built without the EXR writer; PNG, gzip and DICOM
    # follow the libraries found at build time
    feats = set(endocast.io_features())
    assert "exr" not in feats and feats <= {"png", "gzip", "dicom"}


def test_frame_stats(tube_renderer):
    s = tube_renderer.run(**tube_camera(), ns=4)
    d = s.as_dict()
    assert d["n_levels"] == 3 and len(d["levels"]) == 3
    assert s.rays == 48 * 40 and s.samples > 0 and s.ms >= 0
    assert s.isa in endocast.ISAS and s.isa != "auto"


def test_tf_from_table(tube):
    t = np.zeros((256, 4), np.float32)
    t[128:] = (1.0, 0.9, 0.8, 0.9)
    tf = endocast.TransferFunction.from_table(t, -1024.0, 1024.0)
    r = endocast.Renderer(endocast.Pyramid(endocast.Volume(tube, TUBE_SPACING)), (16, 16))
    r.set_tf(tf)
    r.run(**tube_camera())
    assert r.rgba[..., 3].max() > 0


def test_nrrd_reader_owns_memory(phantom):
    n = endocast.read_nrrd(phantom["nrrd"])
    assert n.array.dtype == np.int16 and n.array.ndim == 3
    v = n.volume()
    assert v.borrowed and np.shares_memory(v.array, n.array)
    arr = n.array
    del n, v
    gc.collect()
    assert int(arr[0, 0, 0]) == int(arr[0, 0, 0])  # still readable
