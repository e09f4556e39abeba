#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Where a frame's time goes, per method (make split).

For each scene and method, the renderer is run three ways on the same path
frames: depth only (every ray stops at its first non-empty sample, nothing
shaded), shading off, and the full render. Differences of their medians
split a frame into reaching the first hit (ray setup included), sampling
and compositing after it, and shading. The runs are interleaved in rounds
(the machine's speed drifts between minutes) and each configuration keeps
its best median over the rounds.

Where `perf record -e cpu-clock` works (a software clock: no PMU needed),
one full render per method is also profiled and its samples in the
renderer's functions are grouped by what they do (ray setup, corridors,
cell test, sampling kernel, shading, march and compositing, the rest).
EC_IDEAL is left out of the profile: its untimed brute pre-pass would be
counted with it.

  python3 bench/split.py BUILD_DIR [--out DIR] [--frames N] [--rounds N]
                         [--size N] [--scenes bronchus,colon,chest_ct]

Writes DIR/split.csv and DIR/split.md (DIR defaults to bench/results).
Scenes: the phantoms (made with BUILD_DIR/endocast-phantom when absent) and
the chest CT of ../shared/data, skipped with a message when it is absent.
"""
import argparse
import csv
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

METHODS = ["brute", "block", "distance", "ideal", "progressive"]
CONFIGS = [("depth", ["--only", "depth"]), ("noshade", ["--shade", "off"]),
           ("full", [])]
GROUPS = [
    ("ray setup", re.compile(r"ray_setup|camera_dir|first_true|first_k_at")),
    ("corridors", re.compile(r"corridor")),
    ("cell test", re.compile(r"opaque_cells")),
    ("sampling kernel", re.compile(r"_sample_|sample_scalar|sample_ty")),
    ("shading", re.compile(r"_shade_|shadeq_flush|shade_scalar")),
    ("march, jumps, compositing", re.compile(r"ec__march|composite|jump_")),
    ("rest of the row job", re.compile(r"row_job|cast_pixel|neighbour|put\b")),
]
LINE = re.compile(r"median ([0-9.]+) ms/frame, samples ([0-9.]+)([KMG]?)/frame")


def scene_files(name, phantoms, shared):
    if name == "chest_ct":
        v = os.path.join(shared, "chest_ct_512x512x141.nrrd")
        return (v, "bench/chest_ct.tf", "bench/chest_ct.path", ["--step", "0.4"])
    return (os.path.join(phantoms, name + ".nrrd"),
            os.path.join(phantoms, name + ".tf"),
            os.path.join(phantoms, name + ".path"), [])


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    m = LINE.search(p.stdout + p.stderr)
    if p.returncode != 0 or not m:
        sys.exit("split: failed: %s\n%s" % (" ".join(cmd), p.stderr[-2000:]))
    scale = {"": 1.0, "K": 1e3, "M": 1e6, "G": 1e9}[m.group(3)]
    return float(m.group(1)), float(m.group(2)) * scale


def profile(cmd, tmp):
    data = os.path.join(tmp, "perf.data")
    p = subprocess.run(["perf", "record", "-q", "-e", "cpu-clock", "-F", "4000",
                        "-o", data, "--"] + cmd, capture_output=True, text=True)
    if p.returncode != 0:
        return None
    rep = subprocess.run(["perf", "report", "-i", data, "--stdio", "--sort",
                          "symbol", "-F", "overhead,sym"],
                         capture_output=True, text=True)
    if rep.returncode != 0:
        return None
    share = {g: 0.0 for g, _ in GROUPS}
    for ln in rep.stdout.splitlines():
        m = re.match(r"\s*([0-9.]+)%\s+\[\.\]\s+(\S+)", ln)
        if not m:
            continue
        for g, rx in GROUPS:
            if rx.search(m.group(2)):
                share[g] += float(m.group(1))
                break
    total = sum(share.values())
    if total <= 0:
        return None
    return {g: 100.0 * s / total for g, s in share.items()}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--out", default="bench/results")
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--scenes", default="bronchus,colon,chest_ct")
    a = ap.parse_args()
    render = os.path.join(a.build, "endocast-render")
    phantoms = os.environ.get("EC_PHANTOMS", "phantoms")
    shared = os.environ.get("EC_SHARED_DATA", "../shared/data")
    os.makedirs(a.out, exist_ok=True)
    t0 = time.time()
    px = float(a.size * a.size)
    rows = []
    have_perf = shutil.which("perf") is not None
    for sc in a.scenes.split(","):
        vol, tf, path, extra = scene_files(sc, phantoms, shared)
        if sc != "chest_ct" and not os.path.exists(vol):
            subprocess.run([os.path.join(a.build, "endocast-phantom"), sc,
                            phantoms], check=True, capture_output=True)
        if not os.path.exists(vol):
            print("split: %s skipped: %s not found" % (sc, vol))
            continue
        base = [render, "--volume", vol, "--tf", tf, "--path", path,
                "--frames", str(a.frames), "--size", "%dx%d" % (a.size, a.size)]
        base += extra
        best = {}
        for rnd in range(a.rounds):
            for m in METHODS:
                for c, opt in CONFIGS:
                    ms, smp = run(base + ["--method", m] + opt)
                    k = (m, c)
                    if k not in best or ms < best[k][0]:
                        best[k] = (ms, smp)
        perf = {}
        if have_perf:
            with tempfile.TemporaryDirectory() as tmp:
                for m in METHODS:
                    if m != "ideal":
                        perf[m] = profile(base + ["--method", m, "--quiet"], tmp)
        for m in METHODS:
            d, n, f = best[(m, "depth")], best[(m, "noshade")], best[(m, "full")]
            row = {"scene": sc, "method": m, "frames": a.frames,
                   "size": a.size, "rounds": a.rounds,
                   "reach_ms": "%.2f" % d[0],
                   "reach_spp": "%.2f" % (d[1] / px),
                   "after_ms": "%.2f" % (n[0] - d[0]),
                   "spp": "%.2f" % (f[1] / px),
                   "shade_ms": "%.2f" % (f[0] - n[0]),
                   "full_ms": "%.2f" % f[0]}
            prof = perf.get(m)
            for g, _ in GROUPS:
                row["wall_%s" % g] = "%.1f" % prof[g] if prof else ""
            rows.append(row)
        print("split: %s done (%.0f s)" % (sc, time.time() - t0))
    if not rows:
        sys.exit("split: no scene found")
    with open(os.path.join(a.out, "split.csv"), "w", newline="") as fp:
        w = csv.DictWriter(fp, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    cpu = "?"
    try:
        for ln in open("/proc/cpuinfo"):
            if ln.startswith("model name"):
                cpu = ln.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    ver = subprocess.run(["git", "rev-parse", "--short", "HEAD"],
                         capture_output=True, text=True).stdout.strip() or "?"
    dirty = subprocess.run(["git", "diff", "--quiet", "HEAD", "--", ".",
                            ":(exclude)bench/results"]).returncode != 0
    with open(os.path.join(a.out, "split.md"), "w") as fp:
        fp.write("# Where a frame's time goes (make split)\n\n")
        fp.write("bench/split.py on %s, %s, endocast %s%s, %s UTC, %.0f s; "
                 "%d path frames at %dx%d, one thread, the default ISA and "
                 "gradient, best median of %d interleaved rounds.\n\n" %
                 (os.uname().machine, cpu, ver,
                  " (with local changes)" if dirty else "",
                  time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
                  time.time() - t0, a.frames, a.size, a.size, a.rounds))
        fp.write("Reach the first hit: `--only depth` (ray setup included). "
                 "After it: `--shade off` minus that (sampling and "
                 "compositing). Shading: the full render minus `--shade "
                 "off`. A difference of two medians can come out slightly "
                 "negative when a part is small against the noise.\n\n")
        for sc in dict.fromkeys(r["scene"] for r in rows):
            fp.write("## %s\n\n" % sc)
            fp.write("| method | reach the first hit, ms | samples/px to there "
                     "| after it, ms | samples/px in all | shading, ms (share) "
                     "| full frame, ms |\n|---|---|---|---|---|---|---|\n")
            for r in rows:
                if r["scene"] != sc:
                    continue
                sh = float(r["shade_ms"]) / float(r["full_ms"]) * 100.0
                fp.write("| %s | %s | %s | %s | %s | %s (%.0f %%) | %s |\n" % (
                    r["method"], r["reach_ms"], r["reach_spp"], r["after_ms"],
                    r["spp"], r["shade_ms"], sh, r["full_ms"]))
            prof = [r for r in rows if r["scene"] == sc and r["wall_shading"]]
            if prof:
                fp.write("\nWall-time profile of the full render (`perf record "
                         "-e cpu-clock`), percent of the samples in the "
                         "renderer's functions (inlined code counts with its "
                         "caller):\n\n| method | " +
                         " | ".join(g for g, _ in GROUPS) + " |\n|---|" +
                         "---|" * len(GROUPS) + "\n")
                for r in prof:
                    fp.write("| %s | " % r["method"] + " | ".join(
                        r["wall_%s" % g] for g, _ in GROUPS) + " |\n")
            fp.write("\n")
    print("split: wrote %s/split.csv and split.md" % a.out)


if __name__ == "__main__":
    main()
