"""A Classification shared by renderers: the bits of a renderer's own, a
step it was not made for refused, kept alive by the renderers using it."""

from __future__ import annotations

import gc
import warnings

import pytest

import endocast
from conftest import TUBE_SPACING, TUBE_TF, tube_camera

METHODS = ["brute", "block", "ideal", "progressive_paper", "progressive",
           "distance"]


@pytest.mark.parametrize("step", [0.0, 0.3])
def test_shared_same_bits_as_own(tube, step):
    pyr = endocast.Pyramid(endocast.Volume(tube, TUBE_SPACING))
    tf = endocast.TransferFunction(TUBE_TF)
    own = endocast.Renderer(pyr, (48, 40), methods=METHODS)
    own.set_tf(tf)
    cls = endocast.Classification(pyr, tf, step=step, methods=METHODS)
    shared = [endocast.Renderer(pyr, (48, 40), methods=METHODS)
              for _ in range(2)]
    for r in shared:
        r.set_class(cls)
    for m in METHODS:
        own.run(**tube_camera(), method=m, step=step)
        for r in shared:
            s = r.run(**tube_camera(), method=m, step=step)
            assert s.classify_ms == 0.0
            assert r.rgba.tobytes() == own.rgba.tobytes(), m
            assert r.depth.tobytes() == own.depth.tobytes(), m
    assert own.rgba[..., 3].max() > 0
    with pytest.raises(endocast.InvalidArgument, match="ec_class_create"):
        shared[0].run(**tube_camera(), step=0.25)


def test_class_refusals(tube):
    pyr = endocast.Pyramid(endocast.Volume(tube, TUBE_SPACING))
    tf = endocast.TransferFunction(TUBE_TF)
    cls = endocast.Classification(pyr, tf)           # default methods
    r = endocast.Renderer(pyr, (16, 16), methods=METHODS)
    with pytest.raises(endocast.InvalidArgument, match="distance"):
        r.set_class(cls)
    with pytest.raises(endocast.InvalidArgument):
        r.set_class(tf)  # type: ignore[arg-type]
    with pytest.raises(endocast.InvalidArgument):
        endocast.Classification(pyr, tf, step=-1.0)
    other = endocast.Pyramid(endocast.Volume(tube, TUBE_SPACING))
    r2 = endocast.Renderer(other, (16, 16))
    with pytest.raises(endocast.InvalidArgument, match="another pyramid"):
        r2.set_class(cls)


def test_class_outlives_its_python_object(tube):
    """Closing or dropping the Classification while renderers use it
    destroys nothing they need; it goes with the last of them."""
    pyr = endocast.Pyramid(endocast.Volume(tube, TUBE_SPACING))
    tf = endocast.TransferFunction(TUBE_TF)
    cls = endocast.Classification(pyr, tf)
    r = endocast.Renderer(pyr, (32, 24))
    r.set_class(cls)
    cls.close()
    del cls
    gc.collect()
    r.run(**tube_camera())
    assert r.rgba[..., 3].max() > 0
    # back to its own tables: the classification is let go
    r.set_tf(tf)
    r.run(**tube_camera())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        del r, pyr, tf
        gc.collect()
