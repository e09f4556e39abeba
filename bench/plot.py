#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""PNG figures from the CSV files of bench/run.sh (python3 + matplotlib):

    table3_ratio.png  Table 3: time per method as a ratio to ideal skipping
                      (bars, p10-p90 whiskers), the paper's ratios as marks
    tables12.png      Tables 1-2: progressive total time by Ns, a line per
                      leaf size (p10-p90 band), initial rendering dotted
    scaling.png       thread speedup and per-ISA time, per method and scene
    roofline.png      achieved samples/s per method against the roofline

    python3 bench/plot.py DIR
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from summary import PAPER_T3, read, scenes_of  # noqa: E402


def f(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


def plot_table3(d, t3):
    scenes = scenes_of(t3)
    fig, axes = plt.subplots(1, len(scenes), figsize=(4.6 * len(scenes), 4.2),
                             squeeze=False)
    for ax, s in zip(axes[0], scenes):
        rs = [r for r in t3 if r["scene"] == s]
        ideal = next((f(r["ms_med"]) for r in rs if r["method"] == "ideal"), 1.0)
        names = [r["method"].replace("progressive_paper", "prog._paper") +
                 (" (field)" if r.get("gradient") == "field" and
                  rs[0].get("gradient") != "field" else "")
                 for r in rs]
        y = [f(r["ratio_ideal"]) for r in rs]
        lo = [y[i] - f(r["ms_p10"]) / ideal for i, r in enumerate(rs)]
        hi = [f(r["ms_p90"]) / ideal - y[i] for i, r in enumerate(rs)]
        x = range(len(rs))
        ax.bar(x, y, yerr=[lo, hi], capsize=3, color="#4a7fb0",
               label="endocast (median, p10-p90)")
        px = [i for i, r in enumerate(rs) if r["method"] in PAPER_T3.get(s, {})
              and r.get("gradient") == rs[0].get("gradient")]
        if px:
            ax.plot(px, [PAPER_T3[s][rs[i]["method"]][1] for i in px], "D",
                    color="#c0504d", label="paper (800 MHz)")
        for i, v in enumerate(y):
            ax.text(i, v, f"{v:.2f}", ha="center", va="bottom", fontsize=8)
        ax.set_xticks(list(x))
        ax.set_xticklabels(names, rotation=30, ha="right", fontsize=8)
        ax.axhline(1.0, color="gray", lw=0.8)
        ax.set_title(f"{s}: ideal = {ideal:.1f} ms")
        ax.set_ylabel("time / ideal")
        ax.legend(fontsize=7)
    fig.suptitle("Table 3: time per frame relative to ideal skipping")
    fig.tight_layout()
    fig.savefig(os.path.join(d, "table3_ratio.png"), dpi=110)
    plt.close(fig)


def plot_tables12(d, t12):
    scenes = scenes_of(t12)
    fig, axes = plt.subplots(1, len(scenes), figsize=(4.6 * len(scenes), 4.0),
                             squeeze=False)
    for ax, s in zip(axes[0], scenes):
        rs = [r for r in t12 if r["scene"] == s]
        for leaf in sorted({int(r["leaf"]) for r in rs}):
            lr = sorted((r for r in rs if int(r["leaf"]) == leaf),
                        key=lambda r: int(r["ns"]))
            ns = [int(r["ns"]) for r in lr]
            line, = ax.plot(ns, [f(r["total_med"]) for r in lr], "o-",
                            label=f"leaf {leaf}: total")
            ax.fill_between(ns, [f(r["total_p10"]) for r in lr],
                            [f(r["total_p90"]) for r in lr],
                            color=line.get_color(), alpha=0.12)
            ax.plot(ns, [f(r["initial_med"]) for r in lr], ":",
                    color=line.get_color(), label=f"leaf {leaf}: initial")
        ax.set_xscale("log", base=2)
        ax.set_xticks([2, 4, 8])
        ax.set_xticklabels(["2", "4", "8"])
        ax.set_xlabel("initial interval Ns")
        ax.set_ylabel("ms per frame (median)")
        ax.set_title(s)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=6, ncol=2)
    fig.suptitle("Tables 1-2: progressive, total (band p10-p90) and initial "
                 "rendering")
    fig.tight_layout()
    fig.savefig(os.path.join(d, "tables12.png"), dpi=110)
    plt.close(fig)


def plot_scaling(d, isa, thr):
    scenes = scenes_of(thr or isa)
    fig, axes = plt.subplots(2, len(scenes), figsize=(4.4 * len(scenes), 7.0),
                             squeeze=False)
    for j, s in enumerate(scenes):
        ax = axes[0][j]
        rs = [r for r in thr if r["scene"] == s]
        methods = list(dict.fromkeys(r["method"] for r in rs))
        counts = sorted({int(r["threads"]) for r in rs})
        wdt = 0.8 / max(1, len(counts))
        for k, c in enumerate(counts):
            ys = [f(next((r["speedup_vs_1"] for r in rs if r["method"] == m and
                          int(r["threads"]) == c), "nan")) for m in methods]
            ax.bar([i + k * wdt for i in range(len(methods))], ys, wdt,
                   label=f"{c} thread{'s' if c > 1 else ''}")
            for i, v in enumerate(ys):
                ax.text(i + k * wdt, v, f"{v:.2f}", ha="center", va="bottom",
                        fontsize=7)
        ax.set_xticks([i + wdt * (len(counts) - 1) / 2 for i in range(len(methods))])
        ax.set_xticklabels(methods, fontsize=8)
        ax.set_ylabel("speedup vs 1 thread")
        ax.set_title(f"{s}: threads")
        ax.legend(fontsize=7)
        ax = axes[1][j]
        rs = [r for r in isa if r["scene"] == s]
        methods = list(dict.fromkeys(r["method"] for r in rs))
        isas = list(dict.fromkeys(r["isa"] for r in rs))
        wdt = 0.8 / max(1, len(isas))
        for k, a in enumerate(isas):
            ys = []
            for m in methods:
                r = next(r for r in rs if r["method"] == m and r["isa"] == a)
                ys.append(f(r["ms_med"]) if r["supported"] == "1" else 0.0)
            ax.bar([i + k * wdt for i in range(len(methods))], ys, wdt,
                   label=a if any(ys) else f"{a} (not supported)")
        ax.set_xticks([i + wdt * (len(isas) - 1) / 2 for i in range(len(methods))])
        ax.set_xticklabels(methods, fontsize=8)
        ax.set_ylabel("ms per frame, 1 thread (median)")
        ax.set_title(f"{s}: instruction sets")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "scaling.png"), dpi=110)
    plt.close(fig)


def plot_roofline(d, t3, roof):
    ceil = {r["volume"]: f(r["msamples_per_s"]) for r in roof
            if r["order"] == "coherent" and r["kernel"] == "scalar"}
    scenes = [s for s in scenes_of(t3) if s in ceil]
    if not scenes:
        return
    fig, ax = plt.subplots(figsize=(3.2 * len(scenes) + 2, 4.0))
    methods = list(dict.fromkeys(r["method"] for r in t3))
    wdt = 0.8 / len(methods)
    for k, m in enumerate(methods):
        ys = [f(next((r["msamples_per_s_med"] for r in t3 if r["scene"] == s and
                      r["method"] == m), "nan")) for s in scenes]
        ax.bar([i + k * wdt for i in range(len(scenes))], ys, wdt, label=m)
    for i, s in enumerate(scenes):
        ax.hlines(ceil[s], i - wdt / 2, i + 0.8 - wdt / 2, colors="k",
                  linestyles="--")
    ax.set_xticks([i + 0.4 - wdt / 2 for i in range(len(scenes))])
    ax.set_xticklabels(scenes)
    ax.set_ylabel("M samples / s (1 thread)")
    ax.set_title("achieved sampling rate; dashed: bare trilinear + TF roofline")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "roofline.png"), dpi=110)
    plt.close(fig)


def main():
    d = sys.argv[1] if len(sys.argv) > 1 else "bench/results"
    t3 = read(d, "table3_methods.csv")
    t12 = read(d, "table12_ns_leaf.csv")
    isa = read(d, "isa.csv")
    thr = read(d, "threads.csv")
    roof = read(d, "roofline.csv")
    made = []
    if t3:
        plot_table3(d, t3)
        made.append("table3_ratio.png")
    if t12:
        plot_tables12(d, t12)
        made.append("tables12.png")
    if isa or thr:
        plot_scaling(d, isa, thr)
        made.append("scaling.png")
    if t3 and roof:
        plot_roofline(d, t3, roof)
        made.append("roofline.png")
    print("plots: " + ", ".join(os.path.join(d, m) for m in made))


if __name__ == "__main__":
    main()
