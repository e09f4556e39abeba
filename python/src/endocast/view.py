"""endocast-view: a local web viewer that flies through a volume and shows
each progressive level as it lands.

The server (standard library ``http.server``, bound to 127.0.0.1) holds the
volume, a pyramid per leaf size and one renderer for the page. The page
(``view_static/``: plain HTML, CSS and JavaScript) posts each new camera
or setting to ``/api/frame``; the answer is a stream of messages, one per
level, written by the level callback while the render goes on, then one
that closes the frame. A newer ``/api/frame`` makes the level callback of
the render in flight return True, which cancels it (``EC_ECANCELLED``)
before any later level is computed.

HTTP interface (all on 127.0.0.1):

``GET /``, ``/view.js``, ``/view.css``
    the page.
``GET /api/info``
    JSON: the volume's dims, spacing, origin and value range, the command
    line's transfer function and settings, the TF presets, the path's
    cameras, the build's ISA and the thread count.
``GET /api/path?frames=N``
    JSON ``{"cameras": [[eye, dir, up (9 numbers)], ...]}``:
    ``endocast.path_frames`` of the ``--path`` cameras.
``POST /api/frame``
    body JSON ``{"id", "eye", "dir", "up", "fov", "size": [w, h],
    "settings": {...}, "tf": [[value, r, g, b, a], ...]}``; answer
    ``application/octet-stream``: messages ``[u32 json bytes][u32 binary
    bytes][json][binary]`` (little endian). A level's JSON has ``"type":
    "level"`` and its binary part is the level's premultiplied RGBA as
    bytes (round(255 clamp(v)), row 0 the top); the last message has
    ``"type": "end"`` with ``cancelled``, the frame's statistics or an
    ``error``.
``GET /api/depth?id=N&x=X&y=Y``
    JSON: the depth Z under pixel (x, y) of the last level sent for frame
    N, the ray (``endocast.camera_ray``) and the world point eye + Z dir.
``GET /api/slice?axis=x|y|z&index=K``
    a grey PNG of one orthogonal slice (z: rows y, columns x; y: rows z
    from the top down, columns x; x: rows z from the top down, columns y).
``GET /render.png?eye=X,Y,Z&dir=X,Y,Z&up=X,Y,Z&fov=F&size=WxH``
    the bytes of ``endocast-render --out FILE.png`` with the same camera
    and size and the command line's volume, TF and settings (the defaults
    of ``endocast-render`` where neither gives one); sizes up to
    2048x2048; a malformed or larger request gets 400 with a message.
``GET /api/log``
    JSON: the last frames rendered for the page (id, levels sent, levels
    of the frame, cancelled) and the one rendering now, if any: what the
    tests check cancellation with.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import struct
import sys
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any, Dict, List, Optional, Tuple
from urllib.parse import parse_qs, urlsplit

import numpy as np

from ._core import (GRADIENTS, METHODS, Context, Pyramid, Renderer,
                    TransferFunction, Volume, camera_ray)
from ._endocast import ffi, lib
from ._errors import EndocastError
from ._io import (encode_png, encode_png_gray, path_frames, read_path, read_tf,
                  read_volume)
from ._render import CLI_DEFAULTS, CLI_TF_ENTRIES

STATIC_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                          "view_static")
STATIC_FILES = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/view.js": ("view.js", "text/javascript; charset=utf-8"),
    "/view.css": ("view.css", "text/css; charset=utf-8"),
}

#: Largest width and height of /render.png and of the page's frames.
MAX_SIZE = 2048
#: endocast-render's defaults of what the command line may set.
DEFAULT_FOV = 90.0
DEFAULT_SIZE = (256, 256)

#: Transfer-function presets of the page's editor (value r g b a).
PRESETS: Dict[str, List[List[float]]] = {
    # airway wall from inside: opacity 0 up to -700 HU (shared/data/README.md)
    "airway": [[-1024, 0, 0, 0, 0], [-700, 0, 0, 0, 0],
               [-450, 0.9, 0.6, 0.5, 0.6], [200, 1, 0.9, 0.8, 1]],
    # colon wall: air below -800 HU, soft tissue pink-orange, opaque by 0 HU
    "colon": [[-1024, 0, 0, 0, 0], [-800, 0, 0, 0, 0],
              [-500, 0.85, 0.45, 0.35, 0.5], [0, 0.95, 0.7, 0.55, 1],
              [400, 1, 0.95, 0.9, 1]],
}

_NUM = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
_NUM_RE = re.compile(_NUM + r"\Z")
_SIZE_RE = re.compile(r"([0-9]+)[xX]([0-9]+)\Z")


class BadRequest(Exception):
    """A request the server answers with 400 and this message."""


def parse_number(text: str, what: str) -> float:
    """A finite decimal number that fits a float, as endocast-render's
    parser takes it (strtod of the whole text), as a float32 value."""
    if not _NUM_RE.match(text):
        raise BadRequest("%s: %r is not a number" % (what, text))
    v = float(text)
    if not math.isfinite(v) or abs(v) > 3.0e38:
        raise BadRequest("%s: %r is out of range" % (what, text))
    return float(np.float32(v))


def parse_vec3(text: str, what: str) -> Tuple[float, float, float]:
    """"X,Y,Z" of three numbers."""
    parts = text.split(",")
    if len(parts) != 3:
        raise BadRequest("%s: expected X,Y,Z, not %r" % (what, text))
    return tuple(parse_number(p, what) for p in parts)  # type: ignore[return-value]


def parse_size(text: str) -> Tuple[int, int]:
    """"WxH" with 1 <= W, H <= MAX_SIZE."""
    m = _SIZE_RE.match(text)
    if not m:
        raise BadRequest("size: expected WxH, not %r" % text)
    w, h = int(m.group(1)), int(m.group(2))
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise BadRequest("size %dx%d: width and height must be 1..%d"
                         % (w, h, MAX_SIZE, ))
    return w, h


def rgba8(rgba: np.ndarray) -> bytes:
    """round(255 clamp(v, 0, 1)) of each channel, as bytes."""
    a = np.clip(rgba, 0.0, 1.0)
    a = np.multiply(a, 255.0, out=a)
    a += 0.5
    return a.astype(np.uint8).tobytes()


def message(header: Dict[str, Any], payload: bytes = b"") -> bytes:
    """One message of the /api/frame stream."""
    j = json.dumps(header, separators=(",", ":")).encode()
    return struct.pack("<II", len(j), len(payload)) + j + payload


def _finite(x: float) -> Optional[float]:
    return float(x) if math.isfinite(x) else None


def online_cores() -> int:
    """The online cores (what endocast-render --threads 0 uses), at most
    EC_THREADS_MAX."""
    try:
        n = int(os.sysconf("SC_NPROCESSORS_ONLN"))
    except (AttributeError, ValueError, OSError):
        n = os.cpu_count() or 1
    return max(1, min(n, int(lib.EC_THREADS_MAX)))


class Scene:
    """The command line's volume, TF, path and settings, and the
    pyramids built from the volume (one per leaf size, kept)."""

    def __init__(self, args: argparse.Namespace) -> None:
        raw = {}
        if args.dims is not None:
            raw = dict(dims=args.dims, type=args.type, spacing=args.spacing)
        self.data = read_volume(args.volume, **raw)
        self.ctx = Context()
        self.volume = Volume(self.data.array, self.data.spacing,
                             self.data.origin, copy=None, ctx=self.ctx)
        self.nodes = read_tf(args.tf)
        self.tf = TransferFunction(self.nodes, entries=CLI_TF_ENTRIES,
                                   l_ref=0.0, ctx=self.ctx)
        self.path = (read_path(args.path) if args.path
                     else np.empty((0, 9), np.float32))
        if args.path and len(self.path) < 1:
            raise EndocastError(lib.EC_EFORMAT, "camera path %s has no cameras"
                                % args.path, "endocast-view")
        self.threads = args.threads or online_cores()
        self.leaf = args.leaf
        self.settings: Dict[str, Any] = dict(CLI_DEFAULTS)
        self.settings.update(method=args.method, ns=args.ns, step=args.step,
                             gradient=args.gradient, shade=args.shade,
                             isa=args.isa)
        self._pyr: Dict[int, Pyramid] = {}
        self._pyr_lock = threading.Lock()
        arr = self.data.array
        nz, ny, nx = arr.shape
        self.dims = (nx, ny, nz)
        # endocast-render's default eye: the centre, in float arithmetic
        f32 = np.float32
        self.centre = tuple(float(f32(o) + f32(0.5) * f32(d - 1) * f32(s))
                            for o, d, s in zip(self.data.origin, self.dims,
                                               self.data.spacing))
        sub = arr[::max(1, nz // 16), ::4, ::4]
        self.value_lo = float(np.percentile(sub, 1))
        self.value_hi = float(np.percentile(sub, 99.5))
        self.value_min = float(arr.min())
        self.value_max = float(arr.max())

    def pyramid(self, leaf: int) -> Pyramid:
        with self._pyr_lock:
            p = self._pyr.get(leaf)
            if p is None:
                p = Pyramid(self.volume, leaf)
                self._pyr[leaf] = p
            return p

    def start_camera(self) -> Dict[str, Any]:
        """The first camera of the path, else endocast-render's default."""
        if len(self.path):
            c = [float(x) for x in self.path[0]]
            return dict(eye=c[0:3], dir=c[3:6], up=c[6:9], fov=DEFAULT_FOV)
        return dict(eye=list(self.centre), dir=[0.0, 0.0, 1.0],
                    up=[0.0, 1.0, 0.0], fov=DEFAULT_FOV)

    def info(self) -> Dict[str, Any]:
        s = dict(self.settings)
        s["leaf"] = self.leaf
        s["shade"] = bool(s["shade"])
        s["max_level"] = -1
        return dict(
            dims=self.dims, spacing=self.data.spacing, origin=self.data.origin,
            value_range=[self.value_min, self.value_max],
            window=[self.value_lo, self.value_hi],
            tf=self.nodes.tolist(), presets=PRESETS,
            path=self.path.tolist(), camera=self.start_camera(),
            settings=s, methods=sorted(METHODS, key=METHODS.get),
            gradients=sorted(GRADIENTS, key=GRADIENTS.get),
            isa=ffi.string(lib.ec_isa_name(lib.ec_isa_best())).decode(),
            threads=self.threads, max_size=MAX_SIZE,
            version=ffi.string(lib.ec_version_string()).decode())

    def slice_png(self, axis: str, index: int) -> bytes:
        nx, ny, nz = self.dims
        a = self.data.array
        if axis == "z" and 0 <= index < nz:
            img = a[index]
        elif axis == "y" and 0 <= index < ny:
            img = a[::-1, index, :]
        elif axis == "x" and 0 <= index < nx:
            img = a[::-1, :, index]
        else:
            raise BadRequest("slice: axis must be x, y or z and index inside "
                             "the volume, not %s=%d" % (axis, index))
        return encode_png_gray(np.ascontiguousarray(img, dtype=np.float32),
                               self.value_hi, self.value_lo)


class FrameLog:
    """The last frames rendered for the page, for /api/log."""

    def __init__(self, keep: int = 64) -> None:
        self.keep = keep
        self.items: List[Dict[str, Any]] = []
        self.lock = threading.Lock()

    def add(self, item: Dict[str, Any]) -> None:
        with self.lock:
            self.items.append(item)
            del self.items[:-self.keep]

    def snapshot(self) -> List[Dict[str, Any]]:
        with self.lock:
            return [dict(x) for x in self.items]


class PageRenderer:
    """Renders the page's frames, one at a time; a newer request cancels
    the one in flight through the level callback's return value."""

    def __init__(self, scene: Scene, level_delay: float) -> None:
        self.scene = scene
        self.level_delay = level_delay
        self.lock = threading.Lock()      # one render at a time
        self.seq_lock = threading.Lock()
        self.latest = 0                   # the newest request's number
        self.renderer: Optional[Renderer] = None
        self.key: Optional[Tuple[int, int, int]] = None
        self.tf_key: Optional[Tuple[Tuple[float, ...], ...]] = None
        self.last: Optional[Dict[str, Any]] = None   # depth of the last level sent
        self.last_lock = threading.Lock()
        self.log = FrameLog()
        self.current: Optional[Dict[str, Any]] = None  # the frame rendering

    def _renderer(self, leaf: int, w: int, h: int) -> Renderer:
        if self.key != (leaf, w, h):
            if self.renderer is not None:
                self.renderer.close()
                self.renderer = None
                self.tf_key = None
            self.renderer = Renderer(self.scene.pyramid(leaf), (w, h),
                                     outputs=("rgba", "depth"),
                                     methods=lib.EC_METHODS_ALL,
                                     threads=self.scene.threads)
            self.key = (leaf, w, h)
        return self.renderer

    def _set_tf(self, r: Renderer, nodes: Optional[List[List[float]]]) -> None:
        if nodes is None:
            nodes = self.scene.nodes.tolist()
        key = tuple(tuple(float(v) for v in n) for n in nodes)
        if key != self.tf_key:
            r.set_tf(TransferFunction(nodes, entries=CLI_TF_ENTRIES, l_ref=0.0,
                                      ctx=self.scene.ctx))
            self.tf_key = key

    def frame(self, req: Dict[str, Any], write) -> None:
        """Renders one request, writing its messages with write(bytes)."""
        with self.seq_lock:
            self.latest += 1
            mine = self.latest
        fid = req.get("id", mine)
        try:
            eye = [float(v) for v in req["eye"]]
            fwd = [float(v) for v in req["dir"]]
            up = [float(v) for v in req["up"]]
            fov = float(req.get("fov", DEFAULT_FOV))
            w, h = (int(v) for v in req.get("size", DEFAULT_SIZE))
            if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
                raise BadRequest("size %dx%d: 1..%d" % (w, h, MAX_SIZE))
            s = dict(req.get("settings") or {})
            leaf = int(s.pop("leaf", self.scene.leaf))
            settings = dict(self.scene.settings)
            for k in ("ns", "step", "gradient", "method", "shade", "max_level",
                      "isa"):
                if k in s and s[k] is not None:
                    settings[k] = s[k]
            method = settings.pop("method")
        except (KeyError, TypeError, ValueError, BadRequest) as e:
            write(message(dict(type="end", id=fid, error="bad frame request: %s"
                               % e)))
            return
        record = dict(id=fid, levels_sent=0, n_levels=None, cancelled=False,
                      error=None)
        with self.lock:
            if mine != self.latest:   # a newer camera came while waiting
                record["cancelled"] = True
                self.log.add(record)
                write(message(dict(type="end", id=fid, cancelled=True,
                                   levels_sent=0)))
                return
            t0 = time.perf_counter()

            def on_level(info) -> bool:
                if self.latest != mine:
                    return True
                payload = rgba8(info.rgba)
                head = dict(type="level", id=fid, level=info.level,
                            n_levels=info.n_levels, interval=info.interval,
                            width=info.width, height=info.height,
                            ms=info.stats.ms, rays=info.stats.rays,
                            samples=info.stats.samples,
                            wall_ms=(time.perf_counter() - t0) * 1e3)
                with self.last_lock:
                    self.last = dict(id=fid, depth=info.depth.copy(),
                                     interval=info.interval, eye=eye, dir=fwd,
                                     up=up, fov=fov, size=(w, h),
                                     level=info.level)
                write(message(head, payload))
                record["levels_sent"] = info.level + 1
                record["n_levels"] = info.n_levels
                if self.level_delay > 0:
                    time.sleep(self.level_delay)
                return self.latest != mine

            self.current = record
            try:
                r = self._renderer(leaf, w, h)
                self._set_tf(r, req.get("tf"))
                stats = r.run(eye, fwd, up, fov, method=method,
                              callback=on_level, **settings)
            except (BrokenPipeError, ConnectionResetError):
                record["cancelled"] = True
                record["error"] = "the page closed the stream"
                self.log.add(record)
                return
            except (EndocastError, TypeError, ValueError) as e:
                record["error"] = str(e)
                self.log.add(record)
                write(message(dict(type="end", id=fid, error=str(e))))
                return
            finally:
                self.current = None
            record["cancelled"] = stats.cancelled
            self.log.add(record)
            write(message(dict(
                type="end", id=fid, cancelled=stats.cancelled,
                levels_sent=record["levels_sent"], n_levels=stats.n_levels,
                ms=stats.ms, samples=stats.samples, rays=stats.rays,
                isa=stats.isa, method=method, threads=self.scene.threads,
                classify_ms=stats.classify_ms,
                levels=[dict(level=l.level, interval=l.interval, ms=l.ms,
                             rays=l.rays, samples=l.samples)
                        for l in stats.levels])))

    def depth(self, fid: int, x: int, y: int) -> Dict[str, Any]:
        with self.last_lock:
            last = self.last
        if last is None or last["id"] != fid:
            raise BadRequest("frame %d is not the last frame drawn" % fid)
        w, h = last["size"]
        if not (0 <= x < w and 0 <= y < h):
            raise BadRequest("pixel (%d, %d) outside the %dx%d image"
                             % (x, y, w, h))
        k = last["interval"]
        cx, cy = x - x % k, y - y % k  # the pixel cast for (x, y) so far
        z = float(last["depth"][y, x])
        d = camera_ray(last["eye"], last["dir"], last["up"], last["fov"],
                       (w, h), cx, cy)
        point = None
        if math.isfinite(z):
            point = [float(e + z * float(c)) for e, c in zip(last["eye"], d)]
        return dict(id=fid, x=x, y=y, cast=[cx, cy], level=last["level"],
                    z=_finite(z), dir=[float(c) for c in d], point=point)


class CliRenderer:
    """/render.png: the command line's volume, TF and settings, a renderer
    made like endocast-render's (RGBA only, the one method)."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.lock = threading.Lock()
        self.renderer: Optional[Renderer] = None
        self.size: Optional[Tuple[int, int]] = None

    def png(self, query: Dict[str, List[str]]) -> bytes:
        known = {"eye", "dir", "up", "fov", "size"}
        for k, v in query.items():
            if k not in known:
                raise BadRequest("unknown parameter %r (known: eye, dir, up, "
                                 "fov, size)" % k)
            if len(v) != 1:
                raise BadRequest("parameter %r given %d times" % (k, len(v)))
        q = {k: v[0] for k, v in query.items()}
        eye = parse_vec3(q["eye"], "eye") if "eye" in q else self.scene.centre
        fwd = parse_vec3(q["dir"], "dir") if "dir" in q else (0.0, 0.0, 1.0)
        up = parse_vec3(q["up"], "up") if "up" in q else (0.0, 1.0, 0.0)
        fov = parse_number(q["fov"], "fov") if "fov" in q else DEFAULT_FOV
        w, h = parse_size(q["size"]) if "size" in q else DEFAULT_SIZE
        s = dict(self.scene.settings)
        method = s.pop("method")
        with self.lock:
            if self.size != (w, h):
                if self.renderer is not None:
                    self.renderer.close()
                    self.renderer = None
                self.renderer = Renderer(self.scene.pyramid(self.scene.leaf),
                                         (w, h), outputs=("rgba",),
                                         methods=[method],
                                         threads=self.scene.threads)
                self.renderer.set_tf(self.scene.tf)
                self.size = (w, h)
            r = self.renderer
            try:
                r.check(eye, fwd, up, fov, method=method, **s)
            except EndocastError as e:
                raise BadRequest(str(e)) from None
            r.run(eye, fwd, up, fov, method=method, **s)
            return encode_png(r.rgba)


class Handler(BaseHTTPRequestHandler):
    """The viewer's HTTP handler (HTTP/1.0: one response a connection, so
    a frame's stream ends when its connection closes)."""

    server_version = "endocast-view"
    app: "App"

    def log_message(self, fmt: str, *args: Any) -> None:  # noqa: D102
        if self.app.verbose:
            sys.stderr.write("endocast-view: %s\n" % (fmt % args))

    def _send(self, code: int, body: bytes, ctype: str) -> None:
        self.send_response(code)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, obj: Any, code: int = 200) -> None:
        self._send(code, json.dumps(obj).encode(), "application/json")

    def _error(self, code: int, msg: str) -> None:
        self._send(code, (msg + "\n").encode(), "text/plain; charset=utf-8")

    def do_GET(self) -> None:  # noqa: N802
        url = urlsplit(self.path)
        try:
            query = parse_qs(url.query, keep_blank_values=True,
                             strict_parsing=False)
        except ValueError as e:
            self._error(400, "bad query: %s" % e)
            return
        try:
            if url.path in STATIC_FILES:
                name, ctype = STATIC_FILES[url.path]
                with open(os.path.join(STATIC_DIR, name), "rb") as fp:
                    self._send(200, fp.read(), ctype)
            elif url.path == "/render.png":
                self._send(200, self.app.cli.png(query), "image/png")
            elif url.path == "/api/info":
                self._json(self.app.scene.info())
            elif url.path == "/api/path":
                n = int(query.get("frames", ["0"])[0] or 0)
                cams = self.app.scene.path
                if len(cams) == 0:
                    self._json(dict(cameras=[]))
                    return
                if not (1 <= n <= 100000):
                    n = len(cams)
                self._json(dict(cameras=path_frames(cams, n).tolist()))
            elif url.path == "/api/depth":
                fid = int(query["id"][0])
                x, y = int(query["x"][0]), int(query["y"][0])
                self._json(self.app.page.depth(fid, x, y))
            elif url.path == "/api/slice":
                axis = query.get("axis", [""])[0]
                index = int(query.get("index", ["-1"])[0])
                self._send(200, self.app.scene.slice_png(axis, index),
                           "image/png")
            elif url.path == "/api/log":
                cur = self.app.page.current
                self._json(dict(frames=self.app.page.log.snapshot(),
                                current=dict(cur) if cur else None))
            else:
                self._error(404, "no such page: %s" % url.path)
        except BadRequest as e:
            self._error(400, str(e))
        except (KeyError, ValueError) as e:
            self._error(400, "bad request: %s" % e)
        except EndocastError as e:
            self._error(500, str(e))
        except (BrokenPipeError, ConnectionResetError):
            pass

    def do_POST(self) -> None:  # noqa: N802
        url = urlsplit(self.path)
        if url.path != "/api/frame":
            self._error(404, "no such page: %s" % url.path)
            return
        try:
            n = int(self.headers.get("Content-Length", "0"))
            if not (0 < n <= 1 << 20):
                raise ValueError("body of %d bytes" % n)
            req = json.loads(self.rfile.read(n))
            if not isinstance(req, dict):
                raise ValueError("the body is not a JSON object")
        except ValueError as e:
            self._error(400, "bad frame request: %s" % e)
            return
        self.send_response(200)
        self.send_header("Content-Type", "application/octet-stream")
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        out = self.wfile

        def write(b: bytes) -> None:
            out.write(b)
            out.flush()

        try:
            self.app.page.frame(req, write)
        except (BrokenPipeError, ConnectionResetError):
            pass


class App:
    """The server's state: the scene and its two renderers."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.scene = Scene(args)
        self.page = PageRenderer(self.scene, args.level_delay / 1000.0)
        self.cli = CliRenderer(self.scene)
        self.verbose = args.verbose
        # the command line's settings checked (and the pyramid built) now,
        # by a 1x1 frame of the default camera
        try:
            self.cli.png({"size": ["1x1"]})
        except BadRequest as e:
            raise EndocastError(lib.EC_EINVAL, "the command line's settings: %s"
                                % e) from None


def make_server(args: argparse.Namespace) -> ThreadingHTTPServer:
    """The HTTP server on 127.0.0.1:args.port (0: a free port)."""
    app = App(args)
    handler = type("BoundHandler", (Handler,), {"app": app})
    srv = ThreadingHTTPServer(("127.0.0.1", args.port), handler)
    srv.daemon_threads = True
    srv.app = app  # type: ignore[attr-defined]
    return srv


def _vec_arg(text: str) -> Tuple[float, float, float]:
    try:
        return parse_vec3(text, "value")
    except BadRequest as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _dims_arg(text: str) -> Tuple[int, int, int]:
    try:
        d = tuple(int(x) for x in text.split(","))
    except ValueError:
        d = ()
    if len(d) != 3 or min(d) < 1:
        raise argparse.ArgumentTypeError("expected NX,NY,NZ, not %r" % text)
    return d  # type: ignore[return-value]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="endocast-view",
        description="Serves a fly-through viewer of a volume on "
        "http://127.0.0.1:PORT/ : the page shows each progressive level "
        "as it lands, with mouse-look and keys (W/S forward/back, A/D "
        "sideways, Q/E roll, arrows turn), play/pause along --path, a "
        "transfer-function editor, the renderer's settings, per-frame "
        "statistics, the depth under the cursor and a minimap. GET "
        "/render.png?eye=X,Y,Z&dir=X,Y,Z&up=X,Y,Z&fov=F&size=WxH returns "
        "the PNG endocast-render --out writes for that camera with this "
        "command line's volume, TF and settings.")
    p.add_argument("--volume", required=True, metavar="FILE|DIR",
                   help=".nrrd / .nhdr, raw (with --dims and --type) or a "
                   "DICOM directory (builds with GDCM)")
    p.add_argument("--tf", required=True, metavar="FILE",
                   help="transfer function nodes \"value r g b a\"")
    p.add_argument("--path", metavar="FILE",
                   help="camera path \"x y z dx dy dz ux uy uz\" per line: "
                   "the page plays it")
    p.add_argument("--port", type=int, default=8765,
                   help="port on 127.0.0.1 (default 8765; 0: any free port)")
    p.add_argument("--threads", type=int, default=1,
                   help="render threads (default 1; 0: every core)")
    p.add_argument("--dims", type=_dims_arg, metavar="NX,NY,NZ",
                   help="raw volume size")
    p.add_argument("--type", choices=("u8", "u16", "i16", "f32"),
                   help="raw voxel type")
    p.add_argument("--spacing", type=_vec_arg, metavar="SX,SY,SZ",
                   help="raw voxel spacing (mm; default 1,1,1)")
    g = p.add_argument_group("settings (endocast-render's options and "
                             "defaults; the page starts from them and "
                             "/render.png always uses them)")
    g.add_argument("--method", default="progressive", choices=sorted(METHODS),
                   help="default progressive")
    g.add_argument("--ns", type=int, default=CLI_DEFAULTS["ns"],
                   help="initial progressive interval (default 4)")
    g.add_argument("--leaf", type=int, default=int(lib.EC_LEAF_DEFAULT),
                   help="pyramid leaf size (default %d)" % lib.EC_LEAF_DEFAULT)
    g.add_argument("--step", type=float, default=0.0,
                   help="sample spacing mm (default 0: half the smallest "
                   "voxel spacing)")
    g.add_argument("--gradient", default=CLI_DEFAULTS["gradient"],
                   choices=sorted(GRADIENTS), help="default voxel")
    g.add_argument("--shade", choices=("on", "off"), default="on",
                   help="headlight shading (default on)")
    g.add_argument("--isa", default="auto",
                   choices=("auto", "scalar", "sse41", "avx2"),
                   help="sampling loop (default auto)")
    p.add_argument("--level-delay", type=float, default=0.0, metavar="MS",
                   help="for tests: sleep MS milliseconds after sending each "
                   "level, so that a newer camera lands while a frame is "
                   "in flight")
    p.add_argument("--verbose", action="store_true",
                   help="log every request on stderr")
    return p


def main(argv: Optional[List[str]] = None) -> int:
    """The endocast-view command."""
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    args.shade = args.shade == "on"
    if not 0 <= args.threads <= int(lib.EC_THREADS_MAX):
        print("endocast-view: error: --threads must be 0..%d"
              % lib.EC_THREADS_MAX, file=sys.stderr)
        return 2
    if (args.dims is None) != (args.type is None):
        print("endocast-view: error: a raw volume needs --dims and --type",
              file=sys.stderr)
        return 2
    try:
        srv = make_server(args)
    except (EndocastError, OSError) as e:
        print("endocast-view: error: %s" % e, file=sys.stderr)
        return 1
    host, port = srv.server_address[:2]
    print("endocast-view: http://%s:%d/" % (host, port), flush=True)
    try:
        srv.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        pass
    finally:
        srv.server_close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
