#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Pareto plot of bench/trade.c results: time per frame against PSNR of
RGB versus the gold image, one marker per setting and one panel per scene,
with the Pareto front (no other setting is both faster and more accurate)
drawn as a line. Only settings compared on RGB are plotted.

usage: trade_plot.py trade.csv out.png
"""
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def pareto(points):
    """Points (ms, psnr, id) not dominated by any other, by ascending ms."""
    front, best = [], -math.inf
    for p in sorted(points, key=lambda q: (q[0], -q[1])):
        if p[1] > best:
            front.append(p)
            best = p[1]
    return front


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    rows = list(csv.DictReader(open(sys.argv[1], newline="")))
    scenes = []
    for r in rows:
        if r["scene"] not in scenes:
            scenes.append(r["scene"])
    fig, axes = plt.subplots(1, len(scenes), figsize=(7 * len(scenes), 6),
                             squeeze=False)
    markers = {"default": "*", "step": "o", "eps": "s", "interp": "^",
               "precision": "D", "method": "P", "preview": "v", "combo": "X"}
    colours = {g: "C%d" % i for i, g in enumerate(markers)}
    for ax, sc in zip(axes[0], scenes):
        pts = []
        for r in rows:
            if r["scene"] != sc or r["compared"] != "rgb":
                continue
            psnr = float(r["psnr_db"])
            if not math.isfinite(psnr):
                continue
            ms = float(r["ms_median"])
            pts.append((ms, psnr, r["setting"]))
            g = r["group"]
            ax.scatter(ms, psnr, marker=markers.get(g, "o"), s=60, label=g,
                       color=colours.get(g, "grey"))
            ax.annotate(r["setting"], (ms, psnr), fontsize=7,
                        xytext=(4, 3), textcoords="offset points")
        front = pareto(pts)
        ax.plot([p[0] for p in front], [p[1] for p in front], "k--", lw=1,
                label="Pareto front")
        ax.set_xscale("log")
        ax.set_xlabel("ms per frame (median over frames, log scale)")
        ax.set_ylabel("PSNR of RGB against gold (dB)")
        ax.set_title(sc + " phantom")
        ax.grid(True, which="both", alpha=0.3)
        handles, labels = ax.get_legend_handles_labels()
        seen = {}
        for h, lab in zip(handles, labels):
            seen.setdefault(lab, h)
        ax.legend(seen.values(), seen.keys(), fontsize=8, loc="lower right")
    fig.suptitle("endocast speed/accuracy settings (make trade)")
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)
    print("trade: wrote " + sys.argv[2])


if __name__ == "__main__":
    main()
