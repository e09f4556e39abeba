"""Thread counts and concurrent renderers give the same bits."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import endocast
from conftest import TUBE_SPACING, TUBE_TF, tube_camera


@pytest.mark.parametrize("method", ["progressive", "brute", "block", "distance"])
def test_two_threads_same_bits_as_one(tube, method):
    res = [endocast.render(tube, TUBE_SPACING, TUBE_TF, **tube_camera(),
                           size=(80, 64), method=method, threads=t,
                           outputs=("rgba", "depth", "skip"))
           for t in (1, 2)]
    a, b = res
    assert a.rgba.tobytes() == b.rgba.tobytes()
    assert a.depth.tobytes() == b.depth.tobytes()
    assert a.skip.tobytes() == b.skip.tobytes()
    assert a.stats.samples == b.stats.samples
    assert np.isfinite(a.depth).any() and a.rgba[..., 3].max() > 0


def test_renderer_threads_and_views(tube):
    pyr = endocast.Pyramid(endocast.Volume(tube, TUBE_SPACING))
    tf = endocast.TransferFunction(TUBE_TF)
    out = []
    for t in (1, 2):
        r = endocast.Renderer(pyr, (64, 48), threads=t)
        r.set_tf(tf)
        r.run(**tube_camera(), ns=8)
        out.append((r.rgba.copy(), r.depth.copy()))
        r.close()
    assert out[0][0].tobytes() == out[1][0].tobytes()
    assert out[0][1].tobytes() == out[1][1].tobytes()


def test_concurrent_renderers_in_python_threads(tube):
    """Renderers on separate Python threads (the GIL is released while the
    library renders) give the single-threaded bits."""
    pyr = endocast.Pyramid(endocast.Volume(tube, TUBE_SPACING))
    tf = endocast.TransferFunction(TUBE_TF)
    ref = endocast.Renderer(pyr, (64, 48))
    ref.set_tf(tf)
    ref.run(**tube_camera())
    want = ref.rgba.tobytes()
    got, errors = [], []

    def work():
        try:
            r = endocast.Renderer(pyr, (64, 48))
            r.set_tf(tf)
            for _ in range(3):
                r.run(**tube_camera())
                got.append(r.rgba.tobytes())
        except BaseException as e:  # reported below
            errors.append(e)

    ts = [threading.Thread(target=work) for _ in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert not errors
    assert len(got) == 6 and all(g == want for g in got)
