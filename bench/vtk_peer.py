#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Peer benchmark: endocast against VTK's CPU ray caster.

Renders the same scenes as bench/run.sh (the bronchus, colon and tube phantoms of
endocast-phantom, and the real chest CT when ../shared/data has it) with
vtkFixedPointVolumeRayCastMapper and with build/endocast-render, on the same
cameras, image size, field of view, sample distance, transfer function and
thread counts, and writes

  bench/results/vtk.csv                     one row per scene, threads, timer
  bench/results/vtk.md                      machine, versions, settings, table
  bench/results/vtk_side_by_side_<s>.png    one frame: endocast | VTK

Usage: vtk_peer.py --build BUILD_DIR [--phantoms DIR] [--ct FILE]
                   [--frames N] [--threads 1,2] [--shade on,off] [--rounds R]
                   [--scenes a,b] [--out DIR]
       vtk_peer.py --probe      (exit 0 when an offscreen OpenGL window works)

VTK renders headless through EGL (VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow,
Mesa llvmpipe); no X server is used. docs/BENCH-VTK.md describes the method
and its caveats.
"""

import argparse
import csv
import datetime
import gzip
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import numpy as np  # noqa: E402
import vtkmodules  # noqa: E402
import vtkmodules.vtkRenderingOpenGL2  # noqa: E402,F401  (OpenGL factories)
import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: E402,F401
from vtkmodules.util import numpy_support  # noqa: E402
from vtkmodules.vtkCommonCore import vtkVersion  # noqa: E402
from vtkmodules.vtkCommonDataModel import vtkImageData, vtkPiecewiseFunction  # noqa: E402
from vtkmodules.vtkIOImage import vtkPNGReader, vtkPNGWriter  # noqa: E402
from vtkmodules.vtkRenderingCore import (  # noqa: E402
    vtkColorTransferFunction, vtkLight, vtkRenderer, vtkRenderWindow,
    vtkVolume, vtkVolumeProperty, vtkWindowToImageFilter)
from vtkmodules.vtkRenderingVolume import vtkFixedPointVolumeRayCastMapper  # noqa: E402

SIZE = 256          # image width = height (pixels)
FOV = 90.0          # vertical view angle (degrees)
WARMUP = 2          # untimed VTK renders before the timed frames
KA, KD, KS, SHININESS = 0.2, 0.8, 0.2, 20.0   # SPEC 4 defaults
NEAR_MM = 0.01      # VTK near clipping plane: rays start this close to the eye
OURS_ISA = set()    # sampling ISAs endocast-render reported in --stats
TIMERS = ("vtk_time_to_draw", "vtk_render_wall", "endocast_progressive",
          "endocast_brute")


class PeerError(Exception):
    pass


# --------------------------------------------------------------- inputs

NRRD_TYPES = {
    "int8": "i1", "signed char": "i1", "char": "i1",
    "uint8": "u1", "uchar": "u1", "unsigned char": "u1",
    "int16": "i2", "short": "i2", "signed short": "i2", "short int": "i2",
    "signed short int": "i2", "int16_t": "i2",
    "uint16": "u2", "ushort": "u2", "unsigned short": "u2",
    "unsigned short int": "u2", "uint16_t": "u2",
    "float": "f4",
}


def read_nrrd(path):
    """Attached-header NRRD, raw or gzip, axis-aligned: (array z,y,x; spacing; origin).

    Negative space directions are flipped into positive spacing with the
    origin moved to the other end, as endocast's reader does, so that both
    renderers see the same world coordinates."""
    with open(path, "rb") as f:
        blob = f.read()
    if not blob.startswith(b"NRRD000"):
        raise PeerError("%s: not a NRRD file" % path)
    end = blob.find(b"\n\n")
    if end < 0:
        raise PeerError("%s: no end of header" % path)
    fields = {}
    for line in blob[:end].decode("latin-1").split("\n")[1:]:
        line = line.strip()
        if not line or line.startswith("#") or ":=" in line:
            continue
        key, _, val = line.partition(":")
        fields[key.strip().lower()] = val.strip()
    data = blob[end + 2:]
    if "data file" in fields or "datafile" in fields:
        raise PeerError("%s: detached NRRD data is not supported here" % path)
    if fields.get("dimension") != "3":
        raise PeerError("%s: dimension must be 3" % path)
    typ = NRRD_TYPES.get(fields.get("type", "").lower())
    if typ is None:
        raise PeerError("%s: unsupported type '%s'" % (path, fields.get("type")))
    dims = [int(v) for v in fields["sizes"].split()]
    spacing = [1.0, 1.0, 1.0]
    origin = [0.0, 0.0, 0.0]
    flip = [False, False, False]
    if "space directions" in fields:
        vecs = fields["space directions"].replace(")", " ").split("(")[1:]
        for a, vec in enumerate(vecs):
            comp = [float(c) for c in vec.replace(",", " ").split()]
            nz = [c for c in range(3) if comp[c] != 0.0]
            if nz != [a]:
                raise PeerError("%s: space direction %d is not axis-aligned" % (path, a))
            spacing[a] = abs(comp[a])
            flip[a] = comp[a] < 0.0
    elif "spacings" in fields:
        spacing = [float(v) for v in fields["spacings"].split()]
    if "space origin" in fields:
        origin = [float(c) for c in
                  fields["space origin"].strip("()").replace(",", " ").split()]
    enc = fields.get("encoding", "raw").lower()
    if enc in ("gzip", "gz"):
        data = gzip.decompress(data)
    elif enc != "raw":
        raise PeerError("%s: unsupported encoding '%s'" % (path, enc))
    endian = "<" if fields.get("endian", "little") == "little" else ">"
    count = dims[0] * dims[1] * dims[2]
    arr = np.frombuffer(data, dtype=np.dtype(endian + typ), count=count)
    arr = arr.astype(np.dtype(typ).newbyteorder("="), copy=False)
    arr = arr.reshape(dims[2], dims[1], dims[0])
    for a in range(3):
        if flip[a]:
            arr = np.flip(arr, axis=2 - a)
            origin[a] -= (dims[a] - 1) * spacing[a]
    return np.ascontiguousarray(arr), spacing, origin


def read_records(path, k):
    """Text records of k numbers a line; '#' starts a comment."""
    out = []
    with open(path) as f:
        for lineno, line in enumerate(f, 1):
            line = line.split("#", 1)[0].split()
            if not line:
                continue
            if len(line) != k:
                raise PeerError("%s:%d: expected %d numbers" % (path, lineno, k))
            out.append([float(v) for v in line])
    return out


def frame_cameras(cams, n_frames):
    """The cameras endocast-render --frames N picks: evenly along the path."""
    n = len(cams)
    if n_frames <= 0 or n_frames > n:
        n_frames = n
    if n_frames == 1:
        return [0]
    return [(f * (n - 1) + (n_frames - 1) // 2) // (n_frames - 1)
            for f in range(n_frames)]


# ------------------------------------------------------------------ VTK

def vtk_image(arr, spacing, origin):
    img = vtkImageData()
    img.SetDimensions(arr.shape[2], arr.shape[1], arr.shape[0])
    img.SetSpacing(*spacing)
    img.SetOrigin(*origin)
    flat = arr.ravel()
    scal = numpy_support.numpy_to_vtk(flat, deep=True)
    scal.SetName("scalars")
    img.GetPointData().SetScalars(scal)
    return img


class VtkScene:
    """vtkFixedPointVolumeRayCastMapper set up like SPEC 2-5 as far as it goes."""

    def __init__(self, img, nodes, l_ref, step):
        ctf = vtkColorTransferFunction()
        ctf.SetColorSpaceToRGB()
        otf = vtkPiecewiseFunction()
        for v, r, g, b, a in nodes:
            ctf.AddRGBPoint(v, r, g, b)
            otf.AddPoint(v, a)
        ctf.ClampingOn()
        otf.ClampingOn()
        prop = vtkVolumeProperty()
        prop.SetColor(ctf)
        prop.SetScalarOpacity(otf)
        # Opacity per l_ref: VTK corrects 1-(1-a)^(SampleDistance/unit).
        prop.SetScalarOpacityUnitDistance(l_ref)
        prop.SetInterpolationTypeToLinear()
        prop.ShadeOn()
        prop.SetAmbient(KA)
        prop.SetDiffuse(KD)
        prop.SetSpecular(KS)
        prop.SetSpecularPower(SHININESS)

        m = vtkFixedPointVolumeRayCastMapper()
        m.SetInputData(img)
        m.SetBlendModeToComposite()
        m.SetSampleDistance(step)
        m.AutoAdjustSampleDistancesOff()
        m.LockSampleDistanceToInputSpacingOff()
        m.SetImageSampleDistance(1.0)
        # Intermixing on only so that the image is drawn at all: with it off,
        # VTK draws the ray-cast image as a quad at the depth of the volume's
        # centre, which lies behind an eye inside the volume for many frames
        # of a fly-through (those frames come out black). With no other prop
        # in the scene no z-buffer is read, so the ray casting is unchanged.
        m.IntermixIntersectingGeometryOn()
        m.CroppingOff()

        vol = vtkVolume()
        vol.SetMapper(m)
        vol.SetProperty(prop)

        ren = vtkRenderer()
        ren.SetBackground(0.0, 0.0, 0.0)
        ren.AddVolume(vol)
        # A headlight (a light that sits at the camera and follows it), as
        # the renderer's automatic light would be; made explicit here.
        ren.AutomaticLightCreationOff()
        light = vtkLight()
        light.SetLightTypeToHeadlight()
        light.SetIntensity(1.0)
        light.SetColor(1.0, 1.0, 1.0)
        # vtkLight's ambient colour defaults to black, which drops the ka
        # term altogether; white makes VTK's ambient the SPEC's ka.
        light.SetAmbientColor(1.0, 1.0, 1.0)
        ren.AddLight(light)
        ren.TwoSidedLightingOn()

        rw = vtkRenderWindow()
        rw.SetOffScreenRendering(1)
        rw.SetMultiSamples(0)
        rw.SetSize(SIZE, SIZE)
        rw.AddRenderer(ren)

        cam = ren.GetActiveCamera()
        cam.SetViewAngle(FOV)
        cam.UseHorizontalViewAngleOff()
        cam.ParallelProjectionOff()

        b = img.GetBounds()
        self.far = 2.0 * ((b[1] - b[0]) ** 2 + (b[3] - b[2]) ** 2 +
                          (b[5] - b[4]) ** 2) ** 0.5 + 10.0
        self.mapper, self.ren, self.rw, self.cam = m, ren, rw, cam
        self.prop, self.light = prop, light

    def set_camera(self, c):
        eye, fwd, up = c[0:3], c[3:6], c[6:9]
        n = sum(v * v for v in fwd) ** 0.5
        self.cam.SetPosition(*eye)
        self.cam.SetFocalPoint(*[eye[i] + 10.0 * fwd[i] / n for i in range(3)])
        self.cam.SetViewUp(*up)
        self.cam.SetClippingRange(NEAR_MM, self.far)

    def render(self):
        t0 = time.perf_counter()
        self.rw.Render()
        wall = (time.perf_counter() - t0) * 1000.0
        return self.mapper.GetTimeToDraw() * 1000.0, wall

    def grab(self):
        """The window as a uint8 H x W x 3 array, top row first."""
        w2i = vtkWindowToImageFilter()
        w2i.SetInput(self.rw)
        w2i.SetInputBufferTypeToRGB()
        w2i.ReadFrontBufferOff()
        w2i.Update()
        out = w2i.GetOutput()
        w, h, _ = out.GetDimensions()
        a = numpy_support.vtk_to_numpy(out.GetPointData().GetScalars())
        return a.reshape(h, w, 3)[::-1].copy()


def gl_info(rw):
    try:
        cap = rw.ReportCapabilities()
    except Exception:  # pragma: no cover - depends on the VTK build
        return "unknown"
    keep = []
    for line in cap.splitlines():
        low = line.lower()
        if low.startswith("opengl renderer") or low.startswith("opengl version"):
            keep.append(line.split(":", 1)[1].strip())
    return "; ".join(keep) if keep else "unknown"


def probe():
    """Exit 0 when an offscreen OpenGL window renders, else 1 with a reason."""
    rw = vtkRenderWindow()
    rw.SetOffScreenRendering(1)
    rw.SetSize(8, 8)
    ren = vtkRenderer()
    rw.AddRenderer(ren)
    if not rw.SupportsOpenGL():
        print("no offscreen OpenGL context (%s)" % type(rw).__name__)
        return 1
    rw.Render()
    print("%s, %s" % (type(rw).__name__, gl_info(rw)))
    return 0


def vtk_pass(vs, cams, idx):
    """WARMUP untimed renders, then one timed render per frame: (TimeToDraw, wall) ms."""
    vs.set_camera(cams[idx[0]])
    for _ in range(WARMUP):
        vs.render()
    ttd, wall = [], []
    for i in idx:
        vs.set_camera(cams[i])
        a, b = vs.render()
        ttd.append(a)
        wall.append(b)
    return ttd, wall


# ------------------------------------------------------------- endocast

def run_ours(tool, scene, method, threads, n_frames, shade, tmpdir):
    stats = os.path.join(tmpdir, "stats.json")
    cmd = [tool, "--volume", scene["volume"], "--tf", scene["tf"],
           "--path", scene["path"], "--frames", str(n_frames),
           "--size", "%dx%d" % (SIZE, SIZE), "--fov", "%g" % FOV,
           "--step", "%.9g" % scene["step"], "--threads", str(threads),
           "--method", method, "--shade", "on" if shade else "off",
           "--stats", stats, "--quiet"]
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       universal_newlines=True)
    if r.returncode != 0:
        raise PeerError("%s failed (%d): %s" % (" ".join(cmd), r.returncode,
                                                r.stderr.strip()))
    with open(stats) as f:
        js = json.load(f)
    OURS_ISA.add(js.get("isa", "unknown"))
    return [fr["ms"] for fr in js["frames"]], [fr["samples"] for fr in js["frames"]]


def render_ours_rgb(tool, scene, cam, threads, tmpdir, shade):
    path = os.path.join(tmpdir, "ours_%s_%s.png" % (scene["name"], "on" if shade else "off"))
    cmd = [tool, "--volume", scene["volume"], "--tf", scene["tf"],
           "--eye", ",".join("%.9g" % v for v in cam[0:3]),
           "--dir", ",".join("%.9g" % v for v in cam[3:6]),
           "--up", ",".join("%.9g" % v for v in cam[6:9]),
           "--size", "%dx%d" % (SIZE, SIZE), "--fov", "%g" % FOV,
           "--step", "%.9g" % scene["step"], "--threads", str(threads),
           "--method", "progressive", "--shade", "on" if shade else "off",
           "--out", path, "--quiet"]
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       universal_newlines=True)
    if r.returncode != 0:
        raise PeerError("%s failed: %s" % (" ".join(cmd), r.stderr.strip()))
    return read_png_rgb(path)


def image_diff(ours, theirs):
    d = np.abs(ours.astype(np.int32) - theirs.astype(np.int32))
    return {"mad": float(d.mean()), "p99": float(np.percentile(d, 99)),
            "ours": float(ours.mean()), "theirs": float(theirs.mean())}


def read_png_rgb(path):
    rd = vtkPNGReader()
    rd.SetFileName(path)
    rd.Update()
    out = rd.GetOutput()
    w, h, _ = out.GetDimensions()
    nc = out.GetNumberOfScalarComponents()
    a = numpy_support.vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, nc)
    # vtkPNGReader puts the bottom row first; endocast's RGBA is premultiplied,
    # so its RGB is already the image over black.
    return a[::-1, :, :3].copy()


def write_png_rgb(path, rgb):
    h, w, _ = rgb.shape
    img = vtkImageData()
    img.SetDimensions(w, h, 1)
    arr = numpy_support.numpy_to_vtk(np.ascontiguousarray(rgb[::-1]).reshape(-1, 3),
                                     deep=True)
    img.GetPointData().SetScalars(arr)
    wr = vtkPNGWriter()
    wr.SetFileName(path)
    wr.SetInputData(img)
    wr.Write()


# ---------------------------------------------------------------- stats

def summary(v):
    s = sorted(v)
    q = statistics.quantiles(s, n=4, method="inclusive") if len(s) > 1 else [s[0]] * 3
    return {"median": statistics.median(s), "q1": q[0], "q3": q[2],
            "min": s[0], "max": s[-1], "mean": statistics.fmean(s)}


def machine_info():
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "os": platform.platform(),
            "python": platform.python_version()}


# ----------------------------------------------------------------- main

def scenes_from_args(args):
    ph = args.phantoms
    out = []
    for name in ("bronchus", "colon", "tube"):
        out.append({"name": name, "volume": os.path.join(ph, name + ".nrrd"),
                    "path": os.path.join(ph, name + ".path"),
                    "tf": os.path.join(ph, name + ".tf"), "step": None,
                    "what": "%s phantom" % name})
    out.append({"name": "chest_ct", "volume": args.ct, "path": "bench/chest_ct.path",
                "tf": "bench/chest_ct.tf", "step": 0.4,
                "what": "real chest CT, trachea to right main bronchus"})
    if args.scenes:
        want = args.scenes.split(",")
        out = [s for s in out if s["name"] in want]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("--phantoms", default=os.environ.get("EC_PHANTOMS", "phantoms"))
    ap.add_argument("--ct", default="../shared/data/chest_ct_512x512x141.nrrd")
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--rounds", type=int, default=2,
                    help="timed passes per renderer; each frame keeps its fastest")
    ap.add_argument("--shade", default="on",
                    help="on, off or on,off: shading modes to time")
    ap.add_argument("--scenes", default="")
    ap.add_argument("--out", default="bench/results")
    ap.add_argument("--probe", action="store_true")
    args = ap.parse_args()
    if args.probe:
        return probe()

    tool = os.path.join(args.build, "endocast-render")
    phantom_tool = os.path.join(args.build, "endocast-phantom")
    if not os.access(tool, os.X_OK):
        raise PeerError("%s not found: build it first (make)" % tool)
    threads = [int(t) for t in args.threads.split(",")]
    shades = [{"on": True, "off": False}[v] for v in args.shade.split(",")]
    os.makedirs(args.out, exist_ok=True)
    os.makedirs(args.phantoms, exist_ok=True)
    ver = subprocess.run([tool, "--version"], stdout=subprocess.PIPE,
                         universal_newlines=True).stdout.strip()

    load_start = os.getloadavg() if hasattr(os, "getloadavg") else None
    t_start = time.time()
    rows, table, notes_img, skipped = [], [], [], []
    gl = None
    with tempfile.TemporaryDirectory(prefix="ec_vtk_") as tmp:
        for sc in scenes_from_args(args):
            if sc["name"] in ("bronchus", "colon", "tube") and not os.path.exists(sc["volume"]):
                subprocess.run([phantom_tool, sc["name"], args.phantoms], check=True,
                               stdout=subprocess.DEVNULL)
            if not os.path.exists(sc["volume"]):
                skipped.append("%s: skipped (%s not found)" % (sc["name"], sc["volume"]))
                print("== %s" % skipped[-1], flush=True)
                continue
            arr, spacing, origin = read_nrrd(sc["volume"])
            l_ref = min(spacing)
            if sc["step"] is None:
                sc["step"] = 0.5 * l_ref        # endocast-render's default step
            nodes = read_records(sc["tf"], 5)
            cams = read_records(sc["path"], 9)
            idx = frame_cameras(cams, args.frames)
            print("== %s: %dx%dx%d, spacing %s mm, step %.4g mm, l_ref %.4g mm, "
                  "%d frames" % (sc["what"], arr.shape[2], arr.shape[1], arr.shape[0],
                                 "x".join("%.4g" % s for s in spacing), sc["step"],
                                 l_ref, len(idx)), flush=True)
            vs = VtkScene(vtk_image(arr, spacing, origin), nodes, l_ref, sc["step"])
            # Frames whose camera faces away from the volume's centre: those
            # VTK would not show with intermixing off (see VtkScene).
            ctr = [origin[a] + 0.5 * (arr.shape[2 - a] - 1) * spacing[a] for a in range(3)]
            behind = sum(1 for i in idx if sum((ctr[a] - cams[i][a]) * cams[i][3 + a]
                                               for a in range(3)) < 0.0)
            if gl is None:
                gl = "%s, %s" % (type(vs.rw).__name__, "")
            for shade, t in [(sh, t) for sh in shades for t in threads]:
                vs.mapper.SetNumberOfThreads(t)
                vs.prop.SetShade(1 if shade else 0)
                runs = {k: [] for k in TIMERS}
                samp = bsamp = None
                # Rounds alternate the order (VTK, progressive, brute, then
                # backwards) so that a load change on the shared machine hits
                # all three alike; each frame keeps its fastest round.
                for rnd in range(args.rounds):
                    order = ["vtk", "progressive", "brute"]
                    if rnd % 2:
                        order.reverse()
                    for what in order:
                        if what == "vtk":
                            ttd, wall = vtk_pass(vs, cams, idx)
                            runs["vtk_time_to_draw"].append(ttd)
                            runs["vtk_render_wall"].append(wall)
                        elif what == "progressive":
                            ms, samp = run_ours(tool, sc, "progressive", t, len(idx),
                                                shade, tmp)
                            runs["endocast_progressive"].append(ms)
                        else:
                            ms, bsamp = run_ours(tool, sc, "brute", t, len(idx),
                                                 shade, tmp)
                            runs["endocast_brute"].append(ms)
                if gl.endswith(", "):
                    gl = "%s, %s" % (type(vs.rw).__name__, gl_info(vs.rw))
                res = {k: [min(v) for v in zip(*runs[k])] for k in TIMERS}
                summ = {k: summary(v) for k, v in res.items()}
                base = summ["vtk_time_to_draw"]["median"]
                for k in TIMERS:
                    sk = summ[k]
                    rows.append({"scene": sc["name"], "shade": "on" if shade else "off",
                                 "threads": t, "timer": k, "frames": len(res[k]),
                                 "median_ms": "%.2f" % sk["median"],
                                 "q1_ms": "%.2f" % sk["q1"], "q3_ms": "%.2f" % sk["q3"],
                                 "min_ms": "%.2f" % sk["min"], "max_ms": "%.2f" % sk["max"],
                                 "vtk_ttd_over_this": "%.2f" % (base / sk["median"])})
                table.append((sc, shade, t, summ, statistics.fmean(samp),
                              statistics.fmean(bsamp)))
                print("   shade %s, threads %d: VTK TimeToDraw %.1f ms [%.1f..%.1f], "
                      "Render() %.1f ms; endocast progressive %.1f ms (%.2fx), brute "
                      "%.1f ms (%.2fx)" % ("on" if shade else "off", t, base,
                                           summ["vtk_time_to_draw"]["q1"],
                                           summ["vtk_time_to_draw"]["q3"],
                                           summ["vtk_render_wall"]["median"],
                                           summ["endocast_progressive"]["median"],
                                           base / summ["endocast_progressive"]["median"],
                                           summ["endocast_brute"]["median"],
                                           base / summ["endocast_brute"]["median"]),
                      flush=True)
            vs.prop.ShadeOn()

            # One frame side by side: the middle of the fly-through.
            mid = idx[len(idx) // 2]
            vs.mapper.SetNumberOfThreads(threads[-1])
            vs.set_camera(cams[mid])
            vs.render()
            theirs = vs.grab()
            ours = render_ours_rgb(tool, sc, cams[mid], threads[-1], tmp, True)
            gap = np.full((SIZE, 4, 3), 255, dtype=np.uint8)
            side = os.path.join(args.out, "vtk_side_by_side_%s.png" % sc["name"])
            write_png_rgb(side, np.concatenate([ours, gap, theirs], axis=1))
            # The same frame unshaded: what is left when lighting is taken out
            # (camera, rays, TF, opacity correction, compositing).
            vs.prop.ShadeOff()
            vs.render()
            theirs_u = vs.grab()
            vs.prop.ShadeOn()
            ours_u = render_ours_rgb(tool, sc, cams[mid], threads[-1], tmp, False)
            im = {"scene": sc["name"], "camera": mid, "png": side, "behind": behind,
                  "frames": len(idx),
                  "shaded": image_diff(ours, theirs),
                  "unshaded": image_diff(ours_u, theirs_u)}
            notes_img.append(im)
            print("   side by side (camera %d): %s; mean |endocast-VTK| shaded "
                  "%.1f/255 (mean level %.1f vs %.1f), unshaded %.1f/255"
                  % (mid, side, im["shaded"]["mad"], im["shaded"]["ours"],
                     im["shaded"]["theirs"], im["unshaded"]["mad"]), flush=True)
            del vs

    write_csv(os.path.join(args.out, "vtk.csv"), rows)
    load_end = os.getloadavg() if hasattr(os, "getloadavg") else None
    load = None
    if load_start and load_end:
        load = "1-minute load average %.1f at the start, %.1f at the end; run time %.0f s" % (
            load_start[0], load_end[0], time.time() - t_start)
    write_md(os.path.join(args.out, "vtk.md"), args, table, notes_img, skipped, ver,
             gl or "not used", threads, load)
    print("VTK peer: wrote %s/vtk.csv, %s/vtk.md" % (args.out, args.out))
    return 0


def write_csv(path, rows):
    cols = ["scene", "shade", "threads", "timer", "frames", "median_ms", "q1_ms", "q3_ms",
            "min_ms", "max_ms", "vtk_ttd_over_this"]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow(r)


def fmt(s):
    return "%.1f [%.1f-%.1f]" % (s["median"], s["q1"], s["q3"])


def write_md(path, args, table, imgs, skipped, ver, gl, threads, load):
    mi = machine_info()
    L = []
    L.append("# endocast vs VTK vtkFixedPointVolumeRayCastMapper")
    L.append("")
    L.append("Written by `bench/vtk_peer.py` (`make bench-vtk` runs it through "
             "`bench/vtk_peer.sh`) on %s, as `%s`. docs/BENCH-VTK.md describes "
             "the method and its caveats."
             % (datetime.date.today().isoformat(),
                " ".join(["vtk_peer.py"] + sys.argv[1:])))
    L.append("")
    L.append("## Machine and versions")
    L.append("")
    L.append("- CPU: %s, %s logical cores (shared with other jobs: absolute times "
             "are noisy, the ratios are measured side by side in one run)"
             % (mi["cpu"], mi["cores"]))
    if load:
        L.append("- machine load during the run: %s" % load)
    L.append("- OS: %s; Python %s, numpy %s" % (mi["os"], mi["python"], np.__version__))
    L.append("- VTK %s (PyPI wheel), offscreen window: %s"
             % (vtkVersion.GetVTKVersion(), gl))
    L.append("- %s, sampling ISA %s (`--isa auto`)"
             % (ver, ", ".join(sorted(OURS_ISA)) or "unknown"))
    L.append("")
    L.append("## Settings (both renderers)")
    L.append("")
    L.append("- image %dx%d, vertical field of view %g degrees, one ray per pixel "
             "through its centre; cameras of each scene's .path file (%d frames "
             "picked as `endocast-render --frames` picks them)" % (SIZE, SIZE, FOV,
                                                                  args.frames))
    L.append("- sample distance = endocast's step: phantoms half the smallest "
             "spacing (endocast-render's default), chest CT 0.4 mm; "
             "VTK `SetSampleDistance(step)`, `AutoAdjustSampleDistancesOff`, "
             "`LockSampleDistanceToInputSpacingOff`, `ImageSampleDistance 1`, "
             "`IntermixIntersectingGeometryOn` (see the notes: with it off VTK "
             "draws its image at the depth of the volume's centre, and every "
             "frame whose camera faces away from that centre comes out black)")
    L.append("- transfer function: the scene's .tf nodes as vtkColorTransferFunction "
             "(RGB) + vtkPiecewiseFunction; opacity per l_ref = the smallest spacing, "
             "`ScalarOpacityUnitDistance = l_ref`; trilinear interpolation")
    L.append("- shading: ka %.1f, kd %.1f, ks %.1f, shininess %g; VTK: one headlight "
             "(vtkLight SetLightTypeToHeadlight, intensity 1, white; its ambient "
             "colour set to white, since vtkLight's default black ambient colour "
             "would drop the ka term), two-sided lighting on" % (KA, KD, KS, SHININESS))
    L.append("- threads: %s (VTK `SetNumberOfThreads`, endocast `--threads`)"
             % ", ".join(str(t) for t in threads))
    L.append("- VTK: %d untimed warm-up renders before each pass (the very first "
             "builds gradients and the min-max space-leaping volume), then one "
             "timed render per frame. endocast: `endocast-render --method "
             "progressive` and `--method brute` over the same frames, one render "
             "each; their time is `ec_frame_stats.ms` (render only)" % WARMUP)
    L.append("- %d rounds per scene and thread count, alternating the order (VTK, "
             "progressive, brute, then the reverse); each frame keeps its fastest "
             "round, then median and quartiles are taken over the frames"
             % args.rounds)
    L.append("")
    L.append("## Time per frame (ms, median [quartiles] over the frames)")
    L.append("")
    L.append("VTK TimeToDraw is the mapper's own timer (`GetTimeToDraw()`: table "
             "updates, ray casting, drawing the image); Render() is the wall time of "
             "`vtkRenderWindow::Render()`. The ratio columns are VTK TimeToDraw "
             "divided by endocast's time (above 1: endocast is faster).")
    L.append("")
    L.append("| scene | shading | threads | VTK TimeToDraw | VTK Render() | endocast "
             "progressive | endocast brute | VTK / progressive | VTK / brute | "
             "endocast samples/frame progressive, brute |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for sc, shade, t, s, sp, sb in table:
        base = s["vtk_time_to_draw"]["median"]
        L.append("| %s | %s | %d | %s | %s | %s | %s | %.2f | %.2f | %.2fM, %.2fM |" % (
            sc["name"], "on" if shade else "off", t, fmt(s["vtk_time_to_draw"]),
            fmt(s["vtk_render_wall"]),
            fmt(s["endocast_progressive"]), fmt(s["endocast_brute"]),
            base / s["endocast_progressive"]["median"],
            base / s["endocast_brute"]["median"], sp / 1e6, sb / 1e6))
    for line in skipped:
        L.append("")
        L.append("- %s" % line)
    L.append("")
    L.append("## Same frame side by side (endocast | VTK)")
    L.append("")
    L.append("Mean absolute difference per 8-bit channel over the frame, shaded "
             "(the picture) and with shading off in both (not pictured), and the "
             "mean level of each image.")
    L.append("")
    L.append("| scene | camera | picture | shaded: mean diff (99th pct) | mean level "
             "endocast, VTK | unshaded: mean diff (99th pct) | frames facing away "
             "from the volume centre |")
    L.append("|---|---|---|---|---|---|---|")
    for im in imgs:
        sh, un = im["shaded"], im["unshaded"]
        L.append("| %s | %d | `%s` | %.1f (%.0f) | %.1f, %.1f | %.1f (%.0f) | %d of %d |"
                 % (im["scene"], im["camera"], os.path.basename(im["png"]), sh["mad"],
                    sh["p99"], sh["ours"], sh["theirs"], un["mad"], un["p99"],
                    im["behind"], im["frames"]))
    L.append("")
    L.append("## What differs between the two renderers")
    L.append("")
    for para in NOTES:
        L.append("- " + para)
    L.append("")
    with open(path, "w") as f:
        f.write("\n".join(L))


NOTES = [
    "Lighting inside a tube. VTK's CPU mapper turns every light into a "
    "directional one and shades from a table indexed by the quantized voxel "
    "normal, built once per frame for one light direction and one view "
    "direction: the camera's direction of projection f. A headlight thus "
    "lights every sample with l = h = -f, whatever the pixel. endocast shades "
    "each sample with its own ray, l = h = -d (SPEC 4). Looking down an airway "
    "or colon the wall runs nearly parallel to f, so VTK's N.L is near 0 on "
    "the wall around the image border and the wall there is lit mostly by the "
    "ambient term; endocast's per-ray light hits the same wall at the ray's "
    "angle, so near walls are bright and the far lumen is dark, as an "
    "endoscope's light does. VTK has no way to place a point light at the eye "
    "in this mapper (positional lights are treated as directional).",
    "Shading detail. VTK computes gradients once per volume at the voxels "
    "(central differences, spacing-scaled), quantizes their directions "
    "(vtkSphericalDirectionEncoder) and interpolates the eight corner voxels' "
    "shaded values; endocast takes central differences of the trilinear field "
    "at each sample. VTK's two-sided lighting flips normals that face away "
    "from the viewer, which is the |N.L| that endocast uses; a zero gradient "
    "gets ka only in VTK (its gradient shader's ZeroNormalDiffuseIntensity is "
    "0 and the mapper does not expose the shader) and ka + kd in endocast.",
    "Opacity correction. Both use a = 1 - (1 - a0)^(dt / l_ref), evaluated "
    "once per table entry in double; VTK leaves entries with a0 <= 0.0001 "
    "uncorrected and stores colour and opacity as 15-bit fixed point. VTK "
    "samples the TF at every integer scalar of the data's range; endocast "
    "samples the node function at 4096 entries over the TF's range and "
    "interpolates between entries.",
    "Interpolation and sampling. Both are post-classification trilinear; VTK "
    "interpolates in fixed point (15-bit weights) and rounds the scalar to "
    "an integer table index. VTK's samples start at the near plane "
    "(%.2g mm here) clipped to the volume, one step apart; endocast's at "
    "t = k*dt from the eye (SPEC 3). Both step the same world distance." % NEAR_MM,
    "Early ray termination. VTK stops when the remaining transparency drops "
    "below 255/32767 (A > 0.9922); endocast stops at A >= 1 - 1/256 "
    "(0.9961), so VTK stops slightly earlier.",
    "Empty space. VTK keeps a min-max volume of 4x4x4-voxel blocks with a "
    "per-TF flag and skips the interpolation of samples that fall in an empty "
    "block, but still steps through them one sample at a time; endocast's "
    "progressive method jumps whole empty stretches (min/max pyramid and "
    "depth guidance). endocast brute force samples every step.",
    "Display. VTK's CPU mapper casts into its own image and draws it as a "
    "textured quad. With IntermixIntersectingGeometry off the quad sits at "
    "the depth of the volume's centre; with the eye inside the volume and the "
    "centre behind it the quad is clipped and the frame is black (the last "
    "column of the table above counts those frames). The benchmark therefore turns "
    "intermixing on, which places the quad at the near plane; with no other "
    "prop in the scene no z-buffer is read and the ray casting is the same.",
    "Timers. VTK's TimeToDraw also includes its per-frame table updates "
    "(shading table of all encoded normals) and drawing the image through "
    "OpenGL (Mesa llvmpipe); endocast's time is the ray casting alone.",
]


if __name__ == "__main__":
    try:
        sys.exit(main())
    except PeerError as e:
        print("vtk_peer: %s" % e, file=sys.stderr)
        sys.exit(1)
