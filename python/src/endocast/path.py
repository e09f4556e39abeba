"""endocast-path: plans a fly-through camera path along a lumen.

Given a volume, a definition of the lumen (voxels below a value, or the
voxels where a transfer function's opacity is 0) and two world points
inside it, ``plan_path`` finds a centred route from the first point to the
second and returns cameras "x y z dx dy dz ux uy uz" ready for a path file
(``endocast-render --path``, ``endocast.read_path``).

Steps:

1. The lumen mask, reduced to the voxels 6-connected (face neighbours) to
   the start point (``scipy.ndimage.label``). 6-connectivity is the
   conservative choice: two air pockets that touch only at an edge or a
   corner, as happens across a thin wall blurred by the partial-volume
   effect, stay apart.
2. The work region is the bounding box of that component (plus one voxel
   of wall all around), so the distance map and the path search cost what
   the lumen costs, not what the whole volume costs. ``margin`` crops the
   volume around the two points before step 1 as well.
3. The Euclidean distance from each lumen voxel to the nearest voxel that
   is not lumen, in mm (``scipy.ndimage.distance_transform_edt`` with the
   voxel spacing); outside the volume counts as wall.
4. The minimal-cost route between the two voxels (``skimage.graph.
   MCP_Geometric``, 26-neighbour moves weighted by their length in mm from
   the anisotropic spacing) through the cost ``1 / (eps + d)^power`` per
   mm, infinite outside the lumen: long detours cost length, hugging a wall
   costs far more, so the route follows the centre line.
   ``route_through_array`` wraps the same search but has no spacing
   argument, which matters for CT slices thicker than the pixels.
5. Smoothing: a Gaussian of standard deviation ``smooth`` mm along the arc
   length, with point-reflected ends so that the end points stay put; if a
   smoothed point falls outside the lumen the width is halved until none
   does (in the end the unsmoothed route).
6. Even resampling along the arc length (``step`` mm), then cameras: the
   eye at each point, the forward direction towards the point
   ``look_ahead`` mm further along the path, and up vectors carried along
   by the double-reflection rotation-minimising frame (Wang, Juettler,
   Zheng and Liu, ACM TOG 2008) from an initial up perpendicular to the
   first forward direction: the view does not roll more than the path
   bends.

Voxel (i, j, k) of an array indexed [k, j, i] lies at world
``origin + (i, j, k) * spacing`` (axis-aligned volumes, as the library's
readers give them).

Needs numpy, scipy and scikit-image (``pip install endocast[path]``).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from typing import Any, List, Optional, Sequence, Tuple, Union

import numpy as np

#: Default distance between consecutive cameras (mm).
DEFAULT_STEP = 1.0
#: Default Gaussian smoothing width along the path (mm).
DEFAULT_SMOOTH = 3.0
#: Default distance ahead along the path that the camera looks at (mm).
DEFAULT_LOOK_AHEAD = 5.0
#: Default exponent of the cost 1 / (eps + d)^power.
DEFAULT_POWER = 3.0
#: eps of the cost (mm).
COST_EPS = 0.1

Vec3 = Sequence[float]


class PathError(Exception):
    """A path that cannot be planned: a point outside the volume or the
    lumen, points not connected through the lumen, or bad arguments."""


def _need_scipy() -> Tuple[Any, Any]:
    """scipy.ndimage and skimage.graph, or a PathError naming the install."""
    try:
        from scipy import ndimage
        from skimage import graph
    except ImportError as e:
        raise PathError("the path planner needs scipy and scikit-image (%s); "
                        "install them with: pip install 'endocast[path]'"
                        % e) from None
    return ndimage, graph


def _vec3(v: Any, what: str) -> np.ndarray:
    """Three finite floats."""
    try:
        a = np.asarray(v, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise PathError("%s must be three numbers, not %r" % (what, v)) from None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise PathError("%s must be three finite numbers, not %r" % (what, v))
    return a


def _fmt(p: np.ndarray) -> str:
    return "(%s)" % ", ".join("%.6g" % x for x in p)


def tf_opacity(nodes: Union[np.ndarray, Sequence[Sequence[float]]],
               values: np.ndarray) -> np.ndarray:
    """The opacity of transfer-function nodes "value r g b a" at values:
    piecewise linear between nodes, the first / last node's opacity below /
    above them (as the library's table built from nodes)."""
    n = np.asarray(nodes, dtype=np.float64)
    if n.ndim != 2 or n.shape[1] != 5 or n.shape[0] < 2:
        raise PathError("a transfer function needs at least 2 nodes of 5 "
                        "numbers (value r g b a)")
    if not np.all(np.diff(n[:, 0]) > 0):
        raise PathError("transfer-function node values must be strictly "
                        "ascending")
    return np.interp(values, n[:, 0], n[:, 4])


def lumen_mask(volume: np.ndarray, lumen_hu: Optional[float] = None,
               tf: Optional[Any] = None) -> np.ndarray:
    """Boolean mask of the lumen: ``volume < lumen_hu``, or, with tf
    (nodes), the voxels where the transfer function's opacity is 0."""
    if (lumen_hu is None) == (tf is None):
        raise PathError("give exactly one of lumen_hu and tf")
    if lumen_hu is not None:
        hu = float(lumen_hu)
        if not math.isfinite(hu):
            raise PathError("lumen_hu must be finite")
        return volume < hu
    nodes = np.asarray(tf, dtype=np.float64)
    tf_opacity(nodes, np.zeros(1))  # validates the nodes
    if volume.dtype.kind in "iu" and volume.dtype.itemsize <= 2:
        # A table over every bit pattern, indexed by the unsigned view.
        udt = np.dtype("u%d" % volume.dtype.itemsize).newbyteorder(
            volume.dtype.byteorder)
        bits = np.arange(1 << (8 * volume.dtype.itemsize)).astype(udt)
        table = tf_opacity(nodes, bits.view(volume.dtype)) <= 0.0
        return table[volume.view(udt)]
    out = np.empty(volume.shape, dtype=bool)
    for k in range(volume.shape[0]):  # one slice at a time: no big float64 copy
        out[k] = tf_opacity(nodes, volume[k]) <= 0.0
    return out


def _index(p: np.ndarray, origin: np.ndarray, spacing: np.ndarray,
           shape_xyz: np.ndarray, what: str) -> np.ndarray:
    """The voxel (i, j, k) nearest to world point p; PathError outside."""
    f = (p - origin) / spacing
    idx = np.floor(f + 0.5).astype(np.int64)
    if np.any(idx < 0) or np.any(idx >= shape_xyz):
        lo = origin - 0.5 * spacing
        hi = origin + (shape_xyz - 0.5) * spacing
        raise PathError("the %s point %s mm is outside the volume (x %.6g..%.6g, "
                        "y %.6g..%.6g, z %.6g..%.6g mm)"
                        % (what, _fmt(p), lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]))
    return idx


def _arclength(p: np.ndarray) -> np.ndarray:
    """Cumulative arc length of a polyline (n, 3)."""
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    return np.concatenate(([0.0], np.cumsum(seg)))


def _resample(p: np.ndarray, s: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Points of the polyline p (arc length s) at arc lengths at."""
    return np.stack([np.interp(at, s, p[:, c]) for c in range(3)], axis=1)


def _dedupe(p: np.ndarray) -> np.ndarray:
    """The polyline without repeated consecutive points."""
    keep = np.concatenate(([True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9))
    return p[keep]


def _gauss_smooth(p: np.ndarray, sigma: float, ndimage: Any) -> np.ndarray:
    """Gaussian smoothing of evenly spaced points (sigma in samples) with
    point-reflected ends, so that both end points are kept exactly."""
    n = len(p)
    if sigma <= 0 or n < 3:
        return p.copy()
    m = min(n - 1, int(math.ceil(4.0 * sigma)))
    head = 2.0 * p[0] - p[m:0:-1]
    tail = 2.0 * p[-1] - p[-2:-m - 2:-1]
    ext = np.concatenate((head, p, tail))
    out = ndimage.gaussian_filter1d(ext, sigma, axis=0, mode="nearest")
    out = out[m:m + n]
    out[0], out[-1] = p[0], p[-1]
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _initial_up(f0: np.ndarray, up: Optional[np.ndarray]) -> np.ndarray:
    """An up vector perpendicular to f0: the given one (or world +z, or -y
    when +z is within about 25 degrees of f0) with its f0 part removed."""
    if up is None:
        cands = [np.array([0.0, 0.0, 1.0]), np.array([0.0, -1.0, 0.0])]
        up = cands[0] if abs(float(np.dot(cands[0], f0))) < 0.9 else cands[1]
    u = up - np.dot(up, f0) * f0
    if np.linalg.norm(u) < 1e-6:
        raise PathError("the up vector %s is parallel to the first view "
                        "direction %s" % (_fmt(up), _fmt(f0)))
    return _unit(u)


def _rmf_up(eyes: np.ndarray, fwd: np.ndarray, u0: np.ndarray) -> np.ndarray:
    """Up vectors carried along the eyes by double reflection: each up is
    the previous one reflected in the bisector plane of the step between
    the eyes, then in the one that maps the reflected forward onto the next
    forward (a rotation-minimising frame of the forward directions)."""
    ups = np.empty_like(fwd)
    ups[0] = u0
    for i in range(len(eyes) - 1):
        r, t = ups[i], fwd[i]
        v1 = eyes[i + 1] - eyes[i]
        c1 = float(np.dot(v1, v1))
        if c1 > 1e-18:
            r = r - (2.0 / c1) * np.dot(v1, r) * v1
            t = t - (2.0 / c1) * np.dot(v1, t) * v1
        v2 = fwd[i + 1] - t
        c2 = float(np.dot(v2, v2))
        if c2 > 1e-18:
            r = r - (2.0 / c2) * np.dot(v2, r) * v2
        r = r - np.dot(r, fwd[i + 1]) * fwd[i + 1]  # rounding drift
        nr = np.linalg.norm(r)
        if nr < 1e-9:  # forward flipped by 180 degrees: keep the previous up
            r = ups[i] - np.dot(ups[i], fwd[i + 1]) * fwd[i + 1]
            nr = np.linalg.norm(r)
        ups[i + 1] = r / nr
    return ups


def cameras_along(points: np.ndarray, step: float = DEFAULT_STEP,
                  look_ahead: float = DEFAULT_LOOK_AHEAD,
                  up: Optional[Vec3] = None) -> np.ndarray:
    """Cameras (n, 9) along a polyline of world points: eyes resampled every
    ``step`` mm (end points included, the spacing evened out), forward
    towards the point ``look_ahead`` mm further on, rotation-minimising up
    vectors starting from ``up`` (default: world +z, or -y for a path
    starting along z) made perpendicular to the first forward."""
    p = _dedupe(np.asarray(points, dtype=np.float64))
    if len(p) < 2:
        raise PathError("the path is a single point: start and end coincide")
    if not (step > 0 and math.isfinite(step)):
        raise PathError("step must be > 0 mm")
    if not (look_ahead > 0 and math.isfinite(look_ahead)):
        raise PathError("look_ahead must be > 0 mm")
    s = _arclength(p)
    total = float(s[-1])
    n = max(2, int(round(total / step)) + 1)
    at = np.linspace(0.0, total, n)
    eyes = _resample(p, s, at)
    ahead = _resample(p, s, np.minimum(at + look_ahead, total))
    fwd = ahead - eyes
    norms = np.linalg.norm(fwd, axis=1)
    ok = norms > 1e-6 * max(1.0, look_ahead)
    fwd[ok] /= norms[ok, None]
    for i in range(n):  # the last eye (nothing ahead): the previous forward
        if not ok[i]:
            fwd[i] = fwd[i - 1] if i > 0 else _unit(p[-1] - p[0])
    u0 = _initial_up(fwd[0], None if up is None else _vec3(up, "up"))
    ups = _rmf_up(eyes, fwd, u0)
    return np.concatenate((eyes, fwd, ups), axis=1)


def plan_path(volume: Any, spacing: Optional[Vec3] = None,
              origin: Optional[Vec3] = None, start: Vec3 = (0.0, 0.0, 0.0),
              end: Vec3 = (0.0, 0.0, 0.0), *, lumen_hu: Optional[float] = None,
              tf: Optional[Any] = None, step: float = DEFAULT_STEP,
              smooth: float = DEFAULT_SMOOTH,
              look_ahead: float = DEFAULT_LOOK_AHEAD,
              up: Optional[Vec3] = None, power: float = DEFAULT_POWER,
              margin: Optional[float] = None,
              info: Optional[dict] = None) -> np.ndarray:
    """Plans cameras along the lumen from start to end.

    Args:
        volume: [z, y, x] array, or an ``endocast.NrrdVolume`` (then
            spacing and origin default to its own).
        spacing, origin: (x, y, z) mm; world = origin + (i, j, k) * spacing.
        start, end: world points (x, y, z) mm inside the lumen.
        lumen_hu: the lumen is ``volume < lumen_hu`` ...
        tf: ... or, with transfer-function nodes (n, 5) "value r g b a",
            where their piecewise-linear opacity is 0. Exactly one of the two.
        step: distance between cameras (mm).
        smooth: Gaussian width (standard deviation, mm) of the smoothing
            along the path; 0: none.
        look_ahead: the camera looks at the point this far ahead (mm).
        up: the first camera's preferred up vector (default world +z, or
            -y for a path starting along z), made perpendicular to its view.
        power: exponent of the cost 1 / (eps + d)^power (d: distance to
            the wall, mm); larger keeps the path nearer the centre.
        margin: if given (mm), only the box around start and end widened by
            this much on every side is searched (faster on a large lumen;
            the points must then be connected inside it, and the box's
            faces count as wall in the distance map).
        info: if a dict, receives diagnostics: "centerline" (the smoothed
            route, world mm), "route" (the unsmoothed one), "length" (mm),
            "smooth" (the width used), "box" (the voxel box searched,
            ((i0, i1), (j0, j1), (k0, k1))), "lumen_voxels", "seconds".

    Returns:
        (n, 9) float64 array: eye, forward (unit) and up (unit, at right
        angles to forward) of each camera, in world mm.

    Raises:
        PathError: a point outside the volume or the lumen, the points not
            connected through the lumen, or a bad argument.
    """
    t0 = time.perf_counter()
    ndimage, graph = _need_scipy()
    if spacing is None or origin is None:
        if not hasattr(volume, "array"):
            raise PathError("spacing and origin are needed with a plain array")
        spacing = volume.spacing if spacing is None else spacing
        origin = volume.origin if origin is None else origin
    if hasattr(volume, "array"):
        volume = volume.array
    vol = np.asarray(volume)
    if vol.ndim != 3 or min(vol.shape) < 1:
        raise PathError("the volume must be a 3-D array [z, y, x], not shape %r"
                        % (vol.shape,))
    sp = _vec3(spacing, "spacing")
    if np.any(sp <= 0):
        raise PathError("spacing must be > 0, not %s" % _fmt(sp))
    org = _vec3(origin, "origin")
    p0 = _vec3(start, "start")
    p1 = _vec3(end, "end")
    if not (smooth >= 0 and math.isfinite(smooth)):
        raise PathError("smooth must be >= 0 mm")
    if not (step > 0 and math.isfinite(step)):
        raise PathError("step must be > 0 mm")
    if not (look_ahead > 0 and math.isfinite(look_ahead)):
        raise PathError("look_ahead must be > 0 mm")
    if not (power > 0 and math.isfinite(power)):
        raise PathError("power must be > 0")
    if (lumen_hu is None) == (tf is None):
        raise PathError("give exactly one of a lumen threshold (lumen_hu) "
                        "and a transfer function (tf)")
    shape_xyz = np.array(vol.shape[::-1], dtype=np.int64)
    i0 = _index(p0, org, sp, shape_xyz, "start")
    i1 = _index(p1, org, sp, shape_xyz, "end")

    # Optional crop around the two points.
    lo = np.zeros(3, dtype=np.int64)
    hi = shape_xyz.copy()
    if margin is not None:
        if not (margin >= 0 and math.isfinite(margin)):
            raise PathError("margin must be >= 0 mm")
        pad = np.ceil(margin / sp).astype(np.int64)
        lo = np.maximum(np.minimum(i0, i1) - pad, 0)
        hi = np.minimum(np.maximum(i0, i1) + pad + 1, shape_xyz)
    sub = vol[lo[2]:hi[2], lo[1]:hi[1], lo[0]:hi[0]]
    mask = lumen_mask(sub, lumen_hu=lumen_hu, tf=tf)
    a0 = tuple((i0 - lo)[::-1])
    a1 = tuple((i1 - lo)[::-1])
    how = ("below %.6g" % lumen_hu if lumen_hu is not None
           else "where the transfer function's opacity is 0")
    for a, idx, p, what in ((a0, i0, p0, "start"), (a1, i1, p1, "end")):
        if not mask[a]:
            val = float(sub[a])
            extra = ("" if lumen_hu is not None else ", opacity %.3g"
                     % float(tf_opacity(tf, np.array([val]))[0]))
            raise PathError("the %s point %s mm is not in the lumen (voxel "
                            "(%d, %d, %d) = %.6g%s; the lumen is %s)"
                            % ((what, _fmt(p)) + tuple(int(x) for x in idx)
                               + (val, extra, how)))

    # The component of the start (6-connectivity).
    labels, _ = ndimage.label(mask)
    del mask
    lab = labels[a0]
    if labels[a1] != lab:
        raise PathError("the start %s and end %s mm are not connected through "
                        "the lumen (6-connected voxels %s%s)"
                        % (_fmt(p0), _fmt(p1), how,
                           "" if margin is None else
                           " within %.6g mm of the box around them" % margin))
    box = ndimage.find_objects(labels, max_label=int(lab))[int(lab) - 1]  # z, y, x
    comp = np.pad(labels[box] == lab, 1)
    del labels
    off = np.array([box[2].start, box[1].start, box[0].start]) - 1 + lo  # x, y, z
    zyx_sp = tuple(sp[::-1])

    dist = ndimage.distance_transform_edt(comp, sampling=zyx_sp)
    cost = np.full(comp.shape, np.inf)
    cost[comp] = (COST_EPS + dist[comp]) ** (-power)
    c0 = tuple((i0 - off)[::-1])
    c1 = tuple((i1 - off)[::-1])
    mcp = graph.MCP_Geometric(cost, fully_connected=True, sampling=zyx_sp)
    cum, _ = mcp.find_costs([c0], [c1])
    if not np.isfinite(cum[c1]):  # cannot happen within one component
        raise PathError("no route from start to end through the lumen")
    route_zyx = np.asarray(mcp.traceback(c1), dtype=np.float64)
    route = org + (route_zyx[:, ::-1] + off) * sp
    if len(route) < 2:  # both points in one voxel
        route = np.stack((p0, p1))
    route[0], route[-1] = p0, p1  # the exact points, in their voxels
    route = _dedupe(route)
    if len(route) < 2:
        raise PathError("start and end are the same point")

    # Smoothing along the arc length, kept inside the lumen.
    s = _arclength(route)
    h = min(0.5, 0.25 * float(step))
    fine_n = max(2, int(math.ceil(s[-1] / h)) + 1)
    fine = _resample(route, s, np.linspace(0.0, s[-1], fine_n))
    h = s[-1] / (fine_n - 1)
    width = float(smooth)
    centre = fine
    while width > 0:
        cand = _gauss_smooth(fine, width / h, ndimage)
        vox = np.floor((cand - org) / sp + 0.5).astype(np.int64) - off
        inside = np.all((vox >= 0) & (vox < np.array(comp.shape[::-1])), axis=1)
        if inside.all() and comp[vox[:, 2], vox[:, 1], vox[:, 0]].all():
            centre = cand
            break
        width = width / 2.0 if width > h else 0.0
    cams = cameras_along(centre, step=step, look_ahead=look_ahead, up=up)
    if info is not None:
        info.update(centerline=centre, route=route,
                    length=float(_arclength(centre)[-1]), smooth=width,
                    box=tuple((int(off[c]) + 1, int(off[c]) + comp.shape[2 - c] - 1)
                              for c in range(3)),
                    lumen_voxels=int(np.count_nonzero(comp)),
                    seconds=time.perf_counter() - t0)
    return cams


def format_path(cameras: np.ndarray, header: Sequence[str] = ()) -> str:
    """The text of a path file: '#' header lines, then one camera a line
    "x y z dx dy dz ux uy uz"."""
    lines = ["# " + h for h in header]
    lines.append("# x y z dx dy dz ux uy uz (world mm: eye, view direction, up)")
    for c in np.asarray(cameras, dtype=np.float64):
        lines.append(" ".join("%.6f" % x for x in c))
    return "\n".join(lines) + "\n"


def write_path(path: Any, cameras: np.ndarray, header: Sequence[str] = ()) -> None:
    """Writes cameras (n, 9) as a path file (see format_path)."""
    with open(path, "w") as fp:
        fp.write(format_path(cameras, header))


# ------------------------------------------------------------------- CLI


def _point(text: str) -> Tuple[float, float, float]:
    parts = text.replace(" ", "").split(",")
    try:
        v = tuple(float(x) for x in parts)
    except ValueError:
        v = ()
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise argparse.ArgumentTypeError("expected X,Y,Z (three numbers), "
                                         "not %r" % text)
    return v  # type: ignore[return-value]


_POINT_OPTIONS = ("--from", "--to", "--up")


def _join_points(argv: List[str]) -> List[str]:
    """["--from", "-12.5,3,4"] as ["--from=-12.5,3,4"]: argparse would take
    a value starting with '-' for an option."""
    out: List[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if (a in _POINT_OPTIONS and i + 1 < len(argv)
                and argv[i + 1][:1] == "-" and argv[i + 1][1:2] in "0123456789."
                and argv[i + 1][1:2] != ""):
            out.append(a + "=" + argv[i + 1])
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="endocast-path",
        description="Plans a virtual-endoscopy camera path along a lumen "
        "from one world point to another and writes it as a path file "
        "(one camera a line: x y z dx dy dz ux uy uz). The lumen is the "
        "voxels below --lumen HU, or where the opacity of --tf is 0, "
        "6-connected to the start; the path follows the lumen's centre "
        "(minimal cost 1/(eps+d)^p, d the distance to the wall), smoothed, "
        "resampled evenly, with rotation-minimising up vectors.",
        epilog="Volumes: NRRD (.nrrd or .nhdr, axis-aligned) or a directory "
        "holding one DICOM series (when the binding was built with GDCM), "
        "read with the library's readers. Points are "
        "world mm as in path files: origin + (i, j, k) * spacing. Exit "
        "status 1 when a point lies outside the volume or the lumen, or the "
        "two are not connected.")
    p.add_argument("--volume", required=True, metavar="FILE|DIR",
                   help="the volume (.nrrd / .nhdr, or a DICOM directory)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--lumen", type=float, metavar="HU",
                   help="the lumen is the voxels below HU (e.g. -900 for air)")
    g.add_argument("--tf", metavar="FILE",
                   help="transfer-function file (value r g b a nodes): the "
                   "lumen is where its opacity is 0")
    p.add_argument("--from", dest="start", required=True, type=_point,
                   metavar="X,Y,Z", help="start point, world mm")
    p.add_argument("--to", dest="end", required=True, type=_point,
                   metavar="X,Y,Z", help="end point, world mm")
    p.add_argument("--out", required=True, metavar="FILE.path",
                   help="the path file to write")
    p.add_argument("--spacing-step", dest="step", type=float,
                   default=DEFAULT_STEP, metavar="MM",
                   help="distance between cameras (default %g mm)" % DEFAULT_STEP)
    p.add_argument("--smooth", type=float, default=DEFAULT_SMOOTH, metavar="MM",
                   help="Gaussian smoothing width along the path (standard "
                   "deviation, default %g mm; 0: none); narrowed where the "
                   "smoothed path would leave the lumen" % DEFAULT_SMOOTH)
    p.add_argument("--look-ahead", type=float, default=DEFAULT_LOOK_AHEAD,
                   metavar="MM", help="each camera looks at the path point "
                   "this far ahead (default %g mm)" % DEFAULT_LOOK_AHEAD)
    p.add_argument("--up", type=_point, metavar="X,Y,Z",
                   help="up vector of the first camera (default world +z, "
                   "or -y when the path starts along z)")
    p.add_argument("--power", type=float, default=DEFAULT_POWER, metavar="P",
                   help="exponent p of the cost (default %g)" % DEFAULT_POWER)
    p.add_argument("--margin", type=float, metavar="MM",
                   help="search only the box around the two points widened "
                   "by MM, whose faces then count as wall (default: the "
                   "bounding box of the whole lumen component)")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    return p


def main(argv: Optional[List[str]] = None) -> int:
    """The endocast-path command; returns the exit status (0, or 1 with a
    message on stderr)."""
    args = _parser().parse_args(_join_points(sys.argv[1:] if argv is None
                                             else list(argv)))
    prog = "endocast-path"
    t0 = time.perf_counter()
    try:
        from ._errors import EndocastError
        from ._io import read_tf, read_volume
        try:
            vol = read_volume(args.volume)
            nodes = None if args.tf is None else read_tf(args.tf)
        except EndocastError as e:
            if os.path.isdir(args.volume):
                raise PathError("DICOM series %s: %s" % (args.volume, e)) from None
            raise PathError(str(e)) from None
        info: dict = {}
        cams = plan_path(vol, start=args.start, end=args.end,
                         lumen_hu=args.lumen, tf=nodes, step=args.step,
                         smooth=args.smooth, look_ahead=args.look_ahead,
                         up=args.up, power=args.power, margin=args.margin,
                         info=info)
        lumen = ("below %g" % args.lumen if args.tf is None
                 else "opacity 0 in %s" % os.path.basename(args.tf))
        header = ["endocast-path: %d cameras, %.1f mm, from %s to %s mm"
                  % (len(cams), info["length"], _fmt(np.array(args.start)),
                     _fmt(np.array(args.end))),
                  "volume %s, lumen %s, step %g mm, smooth %g mm"
                  % (os.path.basename(args.volume), lumen, args.step,
                     info["smooth"])]
        try:
            write_path(args.out, cams, header)
        except OSError as e:
            raise PathError("cannot write %s: %s" % (args.out, e.strerror)) from None
    except PathError as e:
        print("%s: error: %s" % (prog, e), file=sys.stderr)
        return 1
    if not args.quiet:
        print("%s: %d cameras along %.1f mm written to %s (%.1f s)"
              % (prog, len(cams), info["length"], args.out,
                 time.perf_counter() - t0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
