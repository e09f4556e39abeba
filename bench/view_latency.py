#!/usr/bin/env python3
"""Key-press latency of endocast-view, measured in headless Chromium.

For each scene and image size an endocast-view server is started, its page
is opened in Debian's chromium (Playwright, ``executable_path``), and keys
are pressed one at a time, each after the previous frame was drawn to its
last level. For every press the page's own log gives the time from the
``keydown`` event's timeStamp to the first level drawn on the canvas
(after putImageData) and to the final level. Prints a Markdown table with
the median and the 90th percentile over the presses, the machine and its
load average before and after.

Usage (from the repository root, after make and make check-python):

    build/py-venv/bin/python bench/view_latency.py --tools build \\
        [--data ../shared/data] [--presses 20] [--sizes 256,512] [--threads 2]

Not part of the tests: a report, not a target.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Dict, List, Optional

AIRWAY_TF = "-1024 0 0 0 0\n-700 0 0 0 0\n-450 0.9 0.6 0.5 0.6\n200 1 0.9 0.8 1\n"
# keys pressed in turn: small moves that stay inside the lumen
KEYS = ["w", "ArrowLeft", "s", "ArrowRight", "q", "e", "ArrowUp", "ArrowDown"]


def cpu_name() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"


def loadavg() -> str:
    try:
        return open("/proc/loadavg").read().split()[0]
    except OSError:
        return "?"


def start(args: List[str]):
    p = subprocess.Popen([sys.executable, "-m", "endocast.view", "--port", "0"] + args,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         universal_newlines=True)
    line = p.stdout.readline()
    if not line.startswith("endocast-view: http://"):
        p.kill()
        raise SystemExit("endocast-view did not start: %s %s" % (line, p.communicate()[1]))
    return p, line.split(": ", 1)[1].strip()


def pct(v: List[float], q: float) -> float:
    s = sorted(v)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def measure(browser, url: str, presses: int) -> Dict[str, float]:
    page = browser.new_page(viewport={"width": 1300, "height": 1100})
    errors: List[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(url)
    done = """(f) => { const v = document.getElementById('view');
        return Number(v.dataset.frame) >= f &&
               Number(v.dataset.level) === Number(v.dataset.levels) - 1; }"""
    page.wait_for_function(done, arg=1, timeout=120000)
    page.wait_for_timeout(300)
    first, final, levels, server_ms = [], [], None, []
    for i in range(presses):
        f = int(page.get_attribute("#view", "data-frame"))
        page.keyboard.press(KEYS[i % len(KEYS)])
        page.wait_for_function(done, arg=f + 1, timeout=120000)
        log = page.evaluate("(f) => window.endocastView.log.filter(e => e.frame === f)",
                            f + 1)
        page.wait_for_function("(id) => window.endocastView.frames.some(e => e.id === id)",
                               arg=log[0]["id"], timeout=60000)
        ends = [e for e in page.evaluate("window.endocastView.frames")
                if e["id"] == log[0]["id"]]
        key = log[0]["key"]
        first.append(log[0]["t"] - key)
        final.append(log[-1]["t"] - key)
        levels = log[-1]["levels"]
        server_ms.append(ends[-1].get("ms", float("nan")))
        page.wait_for_timeout(150)
    page.close()
    if errors:
        raise SystemExit("console errors: %s" % errors)
    return dict(first_med=statistics.median(first), first_p90=pct(first, 0.9),
                final_med=statistics.median(final), final_p90=pct(final, 0.9),
                render_med=statistics.median(server_ms), levels=levels,
                n=presses)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tools", default="build", help="directory of endocast-phantom")
    ap.add_argument("--data", default=None, help="shared data folder (chest CT)")
    ap.add_argument("--presses", type=int, default=20)
    ap.add_argument("--sizes", default="256,512")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--chromium", default=shutil.which("chromium") or "chromium")
    a = ap.parse_args()
    from playwright.sync_api import sync_playwright

    tmp = Path(tempfile.mkdtemp(prefix="endocast-latency-"))
    scenes = []
    for name in ("bronchus", "colon", "tube"):
        subprocess.run([str(Path(a.tools) / "endocast-phantom"), name, str(tmp)],
                       check=True, stdout=subprocess.DEVNULL)
        scenes.append((name + " phantom", ["--volume", str(tmp / (name + ".nrrd")),
                                           "--tf", str(tmp / (name + ".tf")),
                                           "--path", str(tmp / (name + ".path"))], ""))
    data = Path(a.data) if a.data else Path(__file__).resolve().parents[1].parent / "shared" / "data"
    chest = data / "chest_ct_512x512x141.nrrd"
    if chest.exists():
        (tmp / "airway.tf").write_text(AIRWAY_TF)
        scenes.append(("chest CT, carina view", ["--volume", str(chest), "--tf",
                                                 str(tmp / "airway.tf")],
                       "&eye=-11.7,67.4,45.5&dir=0,0,-1"))
    else:
        print("(chest CT absent: %s)" % chest)
    sizes = [int(s) for s in a.sizes.split(",")]
    load0 = loadavg()
    t0 = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    rows = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=a.chromium,
                                    args=["--no-sandbox", "--disable-gpu"])
        for label, args, extra in scenes:
            proc, url = start(args + ["--threads", str(a.threads)])
            try:
                for s in sizes:
                    r = measure(browser, url + "?size=%dx%d%s" % (s, s, extra), a.presses)
                    rows.append((label, s, r))
                    print("%s %dx%d: %s" % (label, s, s, r), file=sys.stderr)
            finally:
                proc.terminate()
                proc.wait()
        browser.close()
    shutil.rmtree(tmp, ignore_errors=True)
    print("%s, %d vCPU, %s; load average %s before, %s after; %d key presses "
          "a row, %d render threads, progressive, Ns 4, gradient voxel"
          % (cpu_name(), os.cpu_count() or 0, t0, load0, loadavg(), a.presses,
             a.threads))
    print()
    print("| scene | size | levels | key to first level, ms (median / p90) "
          "| key to final level, ms (median / p90) | render, ms (median) |")
    print("|---|---|---|---|---|---|")
    for label, s, r in rows:
        print("| %s | %dx%d | %d | %.0f / %.0f | %.0f / %.0f | %.0f |"
              % (label, s, s, r["levels"], r["first_med"], r["first_p90"],
                 r["final_med"], r["final_p90"], r["render_med"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
