"""One-call rendering with the defaults of the endocast-render CLI."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Optional, Sequence, Tuple, Union

import numpy as np

from ._core import (Context, FrameStats, LevelCallback, Pyramid, Renderer,
                    TransferFunction, Vec3, Volume)
from ._endocast import lib

#: Table size of a transfer function built from nodes, as the CLI's.
CLI_TF_ENTRIES = 4096

#: The CLI's settings defaults (tools/endocast-render.c options_init).
CLI_DEFAULTS = {
    "ns": 4,
    "ert_eps": 1.0 / 256.0,
    "interp": "trilinear",
    "precision": "float",
    "max_level": -1,
    "isa": "auto",
    "gradient": "voxel",
}


@dataclass
class RenderResult:
    """The outputs of render(): arrays it owns (copies), None for outputs
    not requested, and the frame's statistics."""

    rgba: Optional[np.ndarray]
    depth: Optional[np.ndarray]
    skip: Optional[np.ndarray]
    alpha: Optional[np.ndarray]
    stats: FrameStats


def render(volume: np.ndarray, spacing: Vec3,
           tf: Union[TransferFunction, Sequence[Sequence[float]], np.ndarray],
           eye: Vec3, dir: Vec3, up: Vec3, fov: float = 90.0,
           size: Tuple[int, int] = (256, 256),
           method: Union[str, int] = "progressive",
           step: Optional[float] = None, origin: Vec3 = (0.0, 0.0, 0.0),
           threads: int = 1, shade: bool = True, **kwargs: Any) -> RenderResult:
    """Renders one frame of a numpy volume, as ``endocast-render`` does
    with the same arguments (the same bits).

    Args:
        volume: [z, y, x] array of uint8, uint16, int16 or float32; read
            in place when its layout allows, else copied.
        spacing, origin: (x, y, z) mm.
        tf: transfer-function nodes (value, r, g, b, a), made into a table
            of 4096 entries with l_ref 0 (the smallest spacing) like the
            CLI's --tf; or a TransferFunction.
        eye, dir, up, fov: the camera (world mm, degrees).
        size: (width, height).
        method: a method name ("progressive", "brute", ...).
        step: sample spacing dt in mm; None or 0: half the smallest spacing.
        threads: render threads.
        shade: headlight shading.
        **kwargs: leaf (pyramid leaf size, default 4), outputs (default
            ("rgba", "depth")), callback (a level callback as for
            Renderer.run), entries and l_ref (of a TF made from nodes), and
            any ec_settings field: ns, ert / ert_eps, t_max, ka, kd, ks,
            shininess, k1, k2, isa, interp, precision, max_level, gradient.
            Settings default to the CLI's defaults.

    Returns:
        A RenderResult whose arrays are copies owned by it.
    """
    leaf = kwargs.pop("leaf", lib.EC_LEAF_DEFAULT)
    outputs: Iterable[str] = kwargs.pop("outputs", ("rgba", "depth"))
    callback: Optional[LevelCallback] = kwargs.pop("callback", None)
    entries = kwargs.pop("entries", CLI_TF_ENTRIES)
    l_ref = kwargs.pop("l_ref", 0.0)
    if "ert" in kwargs:
        kwargs["ert_eps"] = kwargs.pop("ert")
    settings = dict(CLI_DEFAULTS)
    settings.update(kwargs)
    settings["step"] = 0.0 if step is None else step
    settings["shade"] = shade

    ctx = Context()
    vol = Volume(volume, spacing, origin, copy=None, ctx=ctx)
    pyr = Pyramid(vol, leaf)
    tfo = tf if isinstance(tf, TransferFunction) else TransferFunction(
        tf, entries=entries, l_ref=l_ref, ctx=ctx)
    r = Renderer(pyr, size, outputs=outputs, methods=[method], threads=threads)
    try:
        r.set_tf(tfo)
        stats = r.run(eye, dir, up, fov, method=method, callback=callback,
                      **settings)

        def own(a: Optional[np.ndarray]) -> Optional[np.ndarray]:
            return None if a is None else np.array(a, copy=True)

        return RenderResult(rgba=own(r.rgba), depth=own(r.depth),
                            skip=own(r.skip), alpha=own(r.alpha), stats=stats)
    finally:
        r.close()
        pyr.close()
        vol.close()
