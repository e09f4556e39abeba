#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Writes DIR/summary.md (and DIR/roofline_fraction.csv) from the CSV files
that bench/run.sh leaves in DIR. Standard library only.

    python3 bench/summary.py DIR
"""
import csv
import os
import sys

# Ra, Kim & Kwon 2005 (AMD 800 MHz): Tables 1-2, ms (initial, refinement,
# total) by leaf and Ns; Table 3, ms and ratio to ideal.
PAPER_T12 = {
    "bronchus": {4: {2: (290, 358, 648), 4: (74, 463, 537), 8: (19, 558, 577)},
                 8: {2: (368, 353, 721), 4: (95, 468, 563), 8: (24, 590, 614)}},
    "colon": {4: {2: (339, 292, 631), 4: (80, 390, 470), 8: (22, 556, 578)},
              8: {2: (390, 298, 688), 4: (98, 418, 516), 8: (26, 711, 737)}},
}
PAPER_T3 = {  # method: (ms, ratio to ideal); colon brute ms is not legible
    "bronchus": {"ideal": (396, 1.00), "brute": (1897, 4.79),
                 "distance": (1229, 3.10), "block": (1381, 3.39),
                 "progressive_paper": (493, 1.24)},
    "colon": {"ideal": (365, 1.00), "brute": (None, 6.44),
              "distance": (1027, 2.81), "block": (1552, 4.25),
              "progressive_paper": (431, 1.18)},
}
SCENE_ORDER = ["bronchus", "colon", "tube", "chest_ct"]


def read(d, name):
    p = os.path.join(d, name)
    if not os.path.exists(p):
        return []
    with open(p, newline="") as f:
        return list(csv.DictReader(f))


def fnum(x, nd=1):
    try:
        return f"{float(x):.{nd}f}"
    except (TypeError, ValueError):
        return "-"


def scenes_of(rows):
    seen = [r["scene"] for r in rows]
    order = [s for s in SCENE_ORDER if s in seen]
    return order + sorted(set(seen) - set(order))


def table(head, rows):
    out = ["| " + " | ".join(head) + " |",
           "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def main():
    d = sys.argv[1] if len(sys.argv) > 1 else "bench/results"
    mach = {r["key"]: r["value"] for r in read(d, "machine.csv")}
    scenes = read(d, "scenes.csv")
    t3 = read(d, "table3_methods.csv")
    t12 = read(d, "table12_ns_leaf.csv")
    isa = read(d, "isa.csv")
    thr = read(d, "threads.csv")
    szs = read(d, "sizes.csv")
    roof = read(d, "roofline.csv")
    md = []
    w = md.append

    w("# endocast benchmark results\n")
    w("Made by `make bench` (bench/run.sh; `BENCH_QUICK=1` for a short run); "
      "every number below comes from the CSV files beside this file.\n")
    w(table(["machine", ""], [
        ["date", mach.get("date", "?")],
        ["CPU", mach.get("cpu", "?")],
        ["cores (nproc)", mach.get("cores", "?")],
        ["compiler", mach.get("compiler", "?")],
        ["flags", mach.get("cflags", "?")],
        ["kernel", mach.get("kernel", "?")],
        ["endocast commit", mach.get("commit", "?")],
        ["load average (1/5/15 min) at start, end",
         f"{mach.get('load_start', '?')}; {mach.get('load_end', '?')}"],
        ["wall time of the run", f"{mach.get('wall_s', '?')} s"],
    ]))
    if mach.get("quick") == "1":
        w("**Quick run (BENCH_QUICK=1): few frames and one rep; not for "
          "quoting.**\n")
    w("The machine is shared with other jobs, so absolute times are noisy "
      "(the load averages above show how busy it was). Every frame is "
      "rendered by all variants of a table in turn, a frame's time is the "
      "best of its reps, and tables give the **median over frames** with "
      "the spread as **p10-p90 over frames** (min and max are in the CSV "
      "files). Ratios within one table were measured side by side and are "
      "more reliable than the absolute times.\n")

    w("## Scenes\n")
    rows = []
    for s in scenes:
        rows.append([s["scene"], f"{s['nx']}x{s['ny']}x{s['nz']}",
                     f"{s['sx']}x{s['sy']}x{s['sz']}", s["step_mm"],
                     f"{s['frames']} of {s['path_cameras']}",
                     f"{s['width']}x{s['height']}, fov {s['fov_deg']}",
                     f"{s['reps_table3']} / {s['reps_grid']} / {s['reps_scaling']}",
                     f"`{s['tf_nodes']}`"])
    w(table(["scene", "voxels", "spacing (mm)", "step (mm)", "frames",
             "image", "reps (T3 / T1-2 / scaling)", "TF nodes (value r g b a)"],
            rows))
    w("Volumes: `phantoms/*.nrrd` from `build/endocast-phantom` (the paper's "
      "sizes), the real chest CT from the shared data folder; camera paths "
      "`phantoms/*.path` and `bench/chest_ct.path`. Shading on (SPEC 4 "
      "defaults), early ray termination at 1/256, one thread unless said.\n")

    for s in scenes_of(t12):
        rs = [r for r in t12 if r["scene"] == s]
        w(f"## Tables 1-2: progressive by initial interval and leaf size, {s}\n")
        w("Initial rendering (level 0) / refinement (the other levels) / "
          "total, median ms over frames; below, the total's p10-p90 and "
          "samples per pixel. `progressive`, "
          f"isa {rs[0]['isa']}, best of {rs[0]['reps']}, {rs[0]['frames']} "
          "frames.\n")
        nss = sorted({int(r["ns"]) for r in rs})
        leaves = sorted({int(r["leaf"]) for r in rs})
        get = {(int(r["leaf"]), int(r["ns"])): r for r in rs}
        head = ["leaf"] + [f"Ns={n}" for n in nss]
        w(table(head, [[f"{l}^3"] + [
            f"{fnum(get[l, n]['initial_med'])} / {fnum(get[l, n]['refine_med'])}"
            f" / **{fnum(get[l, n]['total_med'])}**" for n in nss]
            for l in leaves]))
        w(table(["leaf"] + [f"Ns={n} total p10-p90, samples/px" for n in nss],
                [[f"{l}^3"] + [
                    f"{fnum(get[l, n]['total_p10'])}-{fnum(get[l, n]['total_p90'])}"
                    f", {fnum(get[l, n]['samples_per_px'], 2)}" for n in nss]
                 for l in leaves]))
        if len({r["samples_per_px"] for r in rs}) == 1:
            w("Samples per pixel are the same in every configuration: "
              "from each ray's start the cell test passes every sample in a "
              "transparent cell and evaluates from the first that is not, "
              "whatever Ns and the leaf size (docs/ALGORITHM.md sections 4 "
              "and 4a), so the times differ only by the cost of the start "
              "buffer (a larger leaf: fewer, larger blocks and a looser "
              "start), the cell tests and, with Ns, the levels, not by "
              "samples.\n")
        best = min(rs, key=lambda r: float(r["total_med"]))
        w(f"Fastest here: leaf {best['leaf']}, Ns {best['ns']} "
          f"({fnum(best['total_med'])} ms). Pixels differing from brute "
          f"force over all configurations: "
          f"{sum(int(r['diff_px']) for r in rs)}.\n")
        if s in PAPER_T12:
            p = PAPER_T12[s]
            w("The paper (800 MHz AMD, ms; it chose leaf 4, Ns 4):\n")
            w(table(head, [[f"{l}^3"] + [
                "%d / %d / **%d**" % p[l][n] for n in nss if n in p[l]]
                for l in sorted(p)]))

    for s in scenes_of(t3):
        rs = [r for r in t3 if r["scene"] == s]
        w(f"## Table 3: methods, {s}\n")
        w(f"Leaf 4, Ns 4, isa {rs[0]['isa']}, 1 thread, best of "
          f"{rs[0]['reps']} reps, {rs[0]['frames']} frames; "
          "differing pixels are counted over all frames, RGBA and Z bitwise "
          "against brute force.\n")
        ps = PAPER_T3.get(s, {})
        rows = []
        dgrad = rs[0].get("gradient", "field")
        for r in rs:
            g = r.get("gradient", "field")
            pp = ps.get(r["method"]) if g == dgrad else None
            rows.append([r["method"], g, fnum(r["ms_med"]),
                         f"{fnum(r['ms_p10'])}-{fnum(r['ms_p90'])}",
                         fnum(r["ratio_ideal"], 2),
                         fnum(r["samples_per_px"], 2),
                         fnum(r["msamples_per_s_med"], 1),
                         ("another image" if r["diff_px"] == "-1" else
                          r["diff_px"] + ("" if r["lossless"] == "1" else
                                          " (not lossless)")),
                         fnum(pp[1], 2) if pp else "-"])
        w(table(["method", "gradient", "ms (median)", "p10-p90",
                 "ratio to ideal", "samples/px", "Msamples/s",
                 "px differing from brute", "paper's ratio"], rows))
        m = {r["method"]: float(r["ms_med"]) for r in rs
             if r.get("gradient", "field") == dgrad}
        bf = [float(r["ms_med"]) for r in rs
              if r["method"] == "brute" and r.get("gradient") == "field"]
        if "brute" in m and "progressive" in m and "ideal" in m:
            line = (f"brute/progressive **{m['brute'] / m['progressive']:.2f}**"
                    f", brute/ideal **{m['brute'] / m['ideal']:.2f}**")
            if "progressive_paper" in m:
                line += f", brute/progressive_paper {m['brute'] / m['progressive_paper']:.2f}"
            if s in PAPER_T3:
                pr = PAPER_T3[s]
                line += (f" (paper: brute/proposed "
                         f"{pr['brute'][1] / pr['progressive_paper'][1]:.2f}, "
                         f"brute/ideal {pr['brute'][1]:.2f})")
            if bf and dgrad != "field":
                line += (f"; brute with gradient field / progressive with "
                         f"gradient {dgrad} **{bf[0] / m['progressive']:.2f}**")
            w(line + ".\n")
        if "distance" not in m:
            w("`distance` (distance-map skipping, the paper's potential-field "
              "method) is not in this build: skipped.\n")
        else:
            dr = [r for r in rs if r["method"] == "distance"][0]
            w(f"`distance` built its distance map in {fnum(dr['distance_ms'])} "
              f"ms ({fnum(dr['distance_mb'])} MB) in the warm-up frame; not "
              "counted in its frame times.\n")

    if szs:
        w("## Frame time against image size\n")
        w("Brute force (default gradient and `field`) and progressive, 1 "
          f"thread, {szs[0]['frames']} frames spread over each path, best of "
          f"{szs[0]['reps']}; ns per pixel is the median frame time over the "
          "pixel count, and the last column progressive's time over brute "
          "force's in the same gradient.\n")
        rows = []
        for r in szs:
            b = [x for x in szs if x["scene"] == r["scene"] and
                 x["width"] == r["width"] and x["method"] == "brute" and
                 x["gradient"] == r["gradient"]]
            ratio = (fnum(float(b[0]["ms_med"]) / float(r["ms_med"]), 2)
                     if b and r["method"] != "brute" else "-")
            rows.append([r["scene"], f"{r['width']}x{r['height']}", r["method"],
                         r["gradient"], fnum(r["ms_med"]),
                         fnum(r["ns_per_pixel"], 0), fnum(r["samples_per_px"], 1),
                         ratio])
        w(table(["scene", "image", "method", "gradient", "ms (median)",
                 "ns/pixel", "samples/px", "brute / progressive"], rows))

    if isa:
        w("## Instruction sets (1 thread)\n")
        rows = []
        for r in isa:
            if r["supported"] != "1":
                rows.append([r["scene"], r["isa"], r["method"], "-", "-", "-",
                             "-", "skipped: " + r["note"]])
            else:
                rows.append([r["scene"], r["isa"], r["method"], fnum(r["ms_med"]),
                             f"{fnum(r['ms_p10'])}-{fnum(r['ms_p90'])}",
                             fnum(r["speedup_vs_scalar"], 2), r["diff_px"], ""])
        w(table(["scene", "isa", "method", "ms (median)", "p10-p90",
                 "speedup vs scalar", "px differing from brute", "note"], rows))
    if thr:
        w("## Threads\n")
        w("One renderer per thread count, leaf 4, Ns 4, the best instruction "
          "set; the frames of all thread counts are interleaved.\n")
        rows = [[r["scene"], r["isa"], r["threads"], r["method"],
                 fnum(r["ms_med"]), f"{fnum(r['ms_p10'])}-{fnum(r['ms_p90'])}",
                 fnum(r["speedup_vs_1"], 2), r["diff_px"]] for r in thr]
        w(table(["scene", "isa", "threads", "method", "ms (median)", "p10-p90",
                 "speedup vs 1 thread", "px differing from brute"], rows))

    if roof:
        w("## Sampling roofline (bench/roofline.c)\n")
        w("The bare per-sample work every method shares, trilinear "
          "interpolation and the TF table lookup, on one core: rays from "
          "pseudo-random eyes inside the volume in 16x16 bundles at the "
          "pixel pitch of a 256-pixel 90 degree image, a sample every half "
          "voxel, at most 256 samples a ray; `coherent` runs them bundle by "
          "bundle, `shuffled` in a random ray order. Best of "
          f"{roof[0]['reps']} runs of about {int(roof[0]['samples']) / 1e6:.0f}"
          " M samples.\n")
        cyc = "cycles_per_sample" in roof[0]
        if cyc:
            w("Cycles come from the clock the tool estimates with a chain of "
              "dependent adds (its log line gives it); the load bound is the "
              "kernels' 5 loads a sample at the L1 load rate it measures, "
              f"{fnum(roof[0]['load_bound_cycles'], 2)} cycles a sample: the "
              "kernels run far above it, on the instructions that assemble "
              "per-lane loads into vectors and on the arithmetic.\n")
        w(table(["volume", "voxels", "MB", "kernel", "order", "Msamples/s",
                 "ns/sample"] + (["cycles/sample", "load bound"] if cyc else []),
                [[r["volume"], f"{r['nx']}x{r['ny']}x{r['nz']}", r["mbytes"],
                  r["kernel"], r["order"], fnum(r["msamples_per_s"]),
                  fnum(r["ns_per_sample"], 2)] +
                 ([fnum(r["cycles_per_sample"], 1),
                   fnum(r["load_bound_cycles"], 2)] if cyc else [])
                 for r in roof]))
        ceil = {(r["volume"], r["kernel"]): float(r["msamples_per_s"])
                for r in roof if r["order"] == "coherent"}
        frac = []
        for r in t3:
            # the roofline kernel of the frames' ISA, else the scalar one
            kern = r["isa"] if (r["scene"], r["isa"]) in ceil else "scalar"
            c = ceil.get((r["scene"], kern))
            if not c:
                continue
            a = float(r["msamples_per_s_med"])
            frac.append({"scene": r["scene"], "method": r["method"],
                         "isa": r["isa"], "roofline_kernel": kern,
                         "achieved_msamples_per_s": f"{a:.2f}",
                         "roofline_msamples_per_s": f"{c:.2f}",
                         "fraction": f"{a / c:.3f}"})
        if frac:
            with open(os.path.join(d, "roofline_fraction.csv"), "w",
                      newline="") as f:
                wr = csv.DictWriter(f, fieldnames=list(frac[0]))
                wr.writeheader()
                wr.writerows(frac)
            w("Each method's achieved rate (samples evaluated / frame time, "
              "median over the Table 3 frames) as a fraction of the coherent "
              "roofline of its scene's volume "
              "(`roofline_fraction.csv`):\n")
            w(table(["scene", "method", "frames' isa", "roofline kernel",
                     "achieved Msamples/s", "roofline Msamples/s", "fraction"],
                    [[x["scene"], x["method"], x["isa"], x["roofline_kernel"],
                      x["achieved_msamples_per_s"],
                      x["roofline_msamples_per_s"], x["fraction"]]
                     for x in frac]))
            if any(x["isa"] != x["roofline_kernel"] for x in frac):
                w("Where the frames ran with a SIMD kernel and the roofline "
                  "has no kernel for that instruction set yet, the fraction "
                  "is against the scalar roofline and can exceed 1.\n")
            w("A frame does more than the roofline loop: every non-empty "
              "sample is shaded (a central-difference gradient is six more "
              "trilinear samples) and composited, and the skipping methods "
              "spend time on block and cell tests, corridor DDAs and walks "
              "that evaluate no sample. A low fraction therefore means time "
              "outside the counted samples, not a slow sampling loop.\n")
            if any(float(x["fraction"]) > 1.0 for x in frac):
                w("A fraction above 1 means the frame's samples were cheaper "
                  "than the roofline's: in the uniform air of the lumen "
                  "neighbouring rays read the same cache lines and TF "
                  "entries, more than the roofline's random rays do.\n")

    figs = [f for f in ("table3_ratio.png", "tables12.png", "scaling.png",
                        "roofline.png") if os.path.exists(os.path.join(d, f))]
    if figs:
        w("## Figures\n")
        for f in figs:
            w(f"![{f}]({f})\n")
    else:
        w("Figures: not made (`make bench-deps` installs matplotlib; then "
          "`python3 bench/plot.py " + d + "`).\n")
    with open(os.path.join(d, "summary.md"), "w") as f:
        f.write("\n".join(md))
    print(f"summary: {os.path.join(d, 'summary.md')}")


if __name__ == "__main__":
    main()
