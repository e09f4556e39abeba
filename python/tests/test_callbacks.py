"""Level callbacks: order, intervals, views, cancellation, exceptions."""

from __future__ import annotations

import numpy as np
import pytest

import endocast
from conftest import tube_camera


def _levels(r, ns=8, **kw):
    seen = []

    def cb(info: endocast.LevelInfo):
        seen.append(dict(level=info.level, n_levels=info.n_levels,
                         interval=info.interval, stats=info.stats,
                         size=(info.width, info.height),
                         rgba=info.rgba.copy(), depth=info.depth.copy(),
                         shapes=(info.rgba.shape, info.depth.shape,
                                 info.skip.shape),
                         alpha=info.alpha, writeable=info.rgba.flags.writeable))
    stats = r.run(**tube_camera(), ns=ns, callback=cb, **kw)
    return seen, stats


def test_levels_in_order_with_intervals(tube_renderer):
    r = tube_renderer
    seen, stats = _levels(r, ns=8)
    assert [s["level"] for s in seen] == [0, 1, 2, 3]
    assert [s["interval"] for s in seen] == [8, 4, 2, 1]
    assert all(s["n_levels"] == 4 for s in seen)
    assert stats.n_levels == 4 and not stats.cancelled
    assert [ls.interval for ls in stats.levels] == [8, 4, 2, 1]
    for s, ls in zip(seen, stats.levels):
        assert s["stats"].level == ls.level
        assert s["stats"].rays == ls.rays and s["stats"].samples == ls.samples
    assert sum(ls.rays for ls in stats.levels) == stats.rays == 48 * 40
    assert seen[0]["shapes"] == ((40, 48, 4), (40, 48), (40, 48))
    assert seen[0]["size"] == (48, 40)
    assert seen[0]["alpha"] is None  # not requested
    assert not seen[0]["writeable"]
    # the last level's buffers are the frame's output
    assert np.array_equal(seen[-1]["rgba"], r.rgba)
    assert np.array_equal(seen[-1]["depth"], r.depth)
    # level 0 shows each cast pixel on its 8x8 block
    lvl0 = seen[0]["rgba"]
    assert np.array_equal(lvl0[0:8, 0:8], np.broadcast_to(lvl0[0, 0], (8, 8, 4)))


def test_non_progressive_has_one_level(tube_renderer):
    seen, stats = _levels(tube_renderer, ns=8, method="brute")
    assert [(s["level"], s["interval"], s["n_levels"]) for s in seen] == [(0, 1, 1)]
    assert stats.n_levels == 1


def test_cancel_by_returning_true(tube_renderer):
    r = tube_renderer
    kept = []

    def cb(info):
        kept.append(info.rgba.copy())
        return info.level == 1

    stats = r.run(**tube_camera(), ns=8, callback=cb)
    assert stats.cancelled
    assert stats.n_levels == 2 and len(kept) == 2
    # the buffers hold the levels done: the level-1 preview
    assert np.array_equal(r.rgba, kept[1])
    # a max_level preview equals the cancelled render's buffers
    prev = r.run(**tube_camera(), ns=8, max_level=1)
    assert not prev.cancelled and prev.n_levels == 2
    assert np.array_equal(r.rgba, kept[1])
    # the renderer is fine afterwards
    full = r.run(**tube_camera(), ns=8)
    assert full.n_levels == 4 and not full.cancelled


class Boom(Exception):
    pass


def test_exception_propagates_after_render(tube_renderer):
    r = tube_renderer
    calls = []

    def cb(info):
        calls.append(info.level)
        if info.level == 1:
            raise Boom("from the callback")

    with pytest.raises(Boom, match="from the callback"):
        r.run(**tube_camera(), ns=8, callback=cb)
    assert calls == [0, 1]  # the render stopped at the raising level
    stats = r.run(**tube_camera(), ns=8, callback=lambda info: None)
    assert stats.n_levels == 4


def test_base_exception_propagates(tube_renderer):
    def cb(info):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        tube_renderer.run(**tube_camera(), callback=cb)


def test_reentrant_calls_from_callback(tube_renderer):
    r = tube_renderer
    errors = []

    def cb(info):
        try:
            r.run(**tube_camera())
        except endocast.BadState as e:
            errors.append(e)
        with pytest.raises(endocast.BadState):
            r.set_tf(endocast.TransferFunction([(0, 0, 0, 0, 0), (1, 1, 1, 1, 1)]))
        r.last_error  # a const getter is allowed
        assert r.rgba is not None

    stats = r.run(**tube_camera(), ns=2, callback=cb)
    assert not stats.cancelled
    assert len(errors) == 2
    assert errors[0].status == endocast.EC_EBADSTATE
    assert "busy" in str(errors[0])


def test_close_inside_callback_is_deferred(tube):
    vol = endocast.Volume(tube, (1, 1, 1))
    r = endocast.Renderer(endocast.Pyramid(vol), (16, 16))
    r.set_tf(endocast.TransferFunction([(-1000, 0, 0, 0, 0), (0, 1, 1, 1, 1)]))

    def cb(info):
        r.close()  # the running render keeps the C renderer alive

    stats = r.run(**tube_camera(), ns=4, callback=cb)
    assert stats.n_levels == 3
    assert r.closed
    with pytest.raises(endocast.BadState):
        r.run(**tube_camera())


def test_callback_not_callable(tube_renderer):
    with pytest.raises(endocast.InvalidArgument):
        tube_renderer.run(**tube_camera(), callback=42)


def test_render_with_callback(tube):
    seen = []
    res = endocast.render(tube, (1, 1, 1.5), [(-1000, 0, 0, 0, 0), (0, 1, 1, 1, 1)],
                          **tube_camera(), size=(32, 32), ns=4,
                          callback=lambda info: seen.append(info.interval))
    assert seen == [4, 2, 1] and res.stats.n_levels == 3
