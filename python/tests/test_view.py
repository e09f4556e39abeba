"""endocast-view: its HTTP contract, and the page in a real browser
(headless Debian chromium driven by Playwright; skipped, saying so, when
either is missing).

Environment:
  ENDOCAST_CHROMIUM   the Chromium executable (default: chromium on PATH)
  ENDOCAST_ARTEFACTS  where screenshots are kept (default:
                      <repository>/build/view-artefacts)
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Dict, Iterator, List, Optional

import pytest

import endocast
from conftest import REPO, run_cli, shared_data_dir

CARINA = dict(eye="-11.7,67.4,45.5", dir="0,0,-1")
AIRWAY_TF = "-1024 0 0 0 0\n-700 0 0 0 0\n-450 0.9 0.6 0.5 0.6\n200 1 0.9 0.8 1\n"


class Server:
    """An endocast-view process on a free port of 127.0.0.1."""

    def __init__(self, args: List[str]) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "endocast.view", "--port", "0"] + args,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            universal_newlines=True)
        line = self.proc.stdout.readline()
        if not line.startswith("endocast-view: http://"):
            self.proc.kill()
            out, err = self.proc.communicate()
            pytest.fail("endocast-view did not start: %r %s %s" % (line, out, err))
        self.url = line.split(": ", 1)[1].strip()

    def get(self, path: str):
        """(status, body bytes, content type) of GET path."""
        try:
            with urllib.request.urlopen(self.url + path.lstrip("/"), timeout=120) as r:
                return r.status, r.read(), r.headers.get("Content-Type")
        except urllib.error.HTTPError as e:
            return e.code, e.read(), e.headers.get("Content-Type")

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture(scope="module")
def bronchus(tools: Path, tmp_path_factory) -> Dict[str, Path]:
    """The full-size bronchus phantom of endocast-phantom."""
    d = tmp_path_factory.mktemp("bronchus")
    subprocess.run([str(tools / "endocast-phantom"), "bronchus", str(d)],
                   check=True, stdout=subprocess.DEVNULL)
    return {k: d / ("bronchus." + k) for k in ("nrrd", "tf", "path")}


@pytest.fixture(scope="module")
def chest_ct(tmp_path_factory) -> Dict[str, Path]:
    d = shared_data_dir()
    f = d / "chest_ct_512x512x141.nrrd" if d else None
    if f is None or not f.exists():
        pytest.skip("the chest CT (shared/data/chest_ct_512x512x141.nrrd) is "
                    "absent: set ENDOCAST_DATA")
    tf = tmp_path_factory.mktemp("chest") / "airway.tf"
    tf.write_text(AIRWAY_TF)
    return dict(nrrd=f, tf=tf)


@pytest.fixture(scope="module")
def server(bronchus) -> Iterator[Server]:
    s = Server(["--volume", str(bronchus["nrrd"]), "--tf", str(bronchus["tf"]),
                "--path", str(bronchus["path"]), "--threads", "2"])
    yield s
    s.stop()


def _needs_png(cli_features: str) -> None:
    if "png" not in endocast.io_features() or "png on" not in cli_features:
        pytest.skip("no libpng in the binding or the CLI")


def _same_as_cli(srv: Server, tools: Path, vol: Path, tf: Path, tmp: Path,
                 query: Dict[str, str], cli: List[str]) -> bytes:
    qs = "&".join("%s=%s" % kv for kv in query.items())
    code, body, ctype = srv.get("/render.png?" + qs)
    assert code == 200, body
    assert ctype == "image/png"
    out = tmp / ("cli_%d.png" % abs(hash(qs)))
    run_cli(tools, "--volume", str(vol), "--tf", str(tf), "--out", str(out), *cli)
    assert body == out.read_bytes(), "render.png?%s differs from the CLI" % qs
    return body


# ------------------------------------------------------------ HTTP contract


def test_render_png_is_the_cli_png_phantom(server, bronchus, tools, cli_features,
                                           tmp_path):
    _needs_png(cli_features)
    cams = endocast.read_path(bronchus["path"])
    c = [repr(float(x)) for x in cams[20]]
    q = dict(eye=",".join(c[0:3]), dir=",".join(c[3:6]), up=",".join(c[6:9]),
             fov="75", size="200x150")
    a = _same_as_cli(server, tools, bronchus["nrrd"], bronchus["tf"], tmp_path, q,
                     ["--eye=" + q["eye"], "--dir=" + q["dir"], "--up=" + q["up"],
                      "--fov", "75", "--size", "200x150"])
    # the CLI's defaults where the query gives none: the centre, along +z
    b = _same_as_cli(server, tools, bronchus["nrrd"], bronchus["tf"], tmp_path,
                     dict(size="64x48"), ["--size", "64x48"])
    assert a != b


def test_render_png_follows_the_command_line_settings(bronchus, tools, cli_features,
                                                    tmp_path):
    _needs_png(cli_features)
    opts = ["--method", "block", "--gradient", "cell", "--shade", "off",
            "--leaf", "8", "--step", "0.9", "--ns", "8"]
    srv = Server(["--volume", str(bronchus["nrrd"]), "--tf", str(bronchus["tf"])]
                 + opts)
    try:
        _same_as_cli(srv, tools, bronchus["nrrd"], bronchus["tf"], tmp_path,
                     dict(eye="60,70,90", dir="0.1,0.2,1", size="80x60"),
                     ["--eye=60,70,90", "--dir=0.1,0.2,1", "--size", "80x60"] + opts)
        _same_as_cli(srv, tools, bronchus["nrrd"], bronchus["tf"], tmp_path,
                     dict(eye="60,70,90", dir="0.1,0.2,1", size="80x60"),
                     ["--eye=60,70,90", "--dir=0.1,0.2,1", "--size", "80x60",
                      "--method", "brute", "--gradient", "cell", "--shade", "off",
                      "--step", "0.9"])  # lossless: brute force's bytes
    finally:
        srv.stop()


def _post_frame(srv: Server, req: dict):
    """The messages of one /api/frame answer: [(header, payload bytes)]."""
    import json
    import struct
    r = urllib.request.Request(srv.url + "api/frame", data=json.dumps(req).encode(),
                               headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(r, timeout=120) as resp:
        data = resp.read()
    out, pos = [], 0
    while pos < len(data):
        nj, nb = struct.unpack_from("<II", data, pos)
        head = json.loads(data[pos + 8:pos + 8 + nj])
        out.append((head, data[pos + 8 + nj:pos + 8 + nj + nb]))
        pos += 8 + nj + nb
    assert pos == len(data)
    return out


def test_frame_stream_is_the_level_callback(server, bronchus):
    """/api/frame streams each level as endocast.render's level callback
    sees it (8-bit), in order, then the end with the frame's statistics."""
    import numpy as np
    cams = endocast.read_path(bronchus["path"])
    c = [float(x) for x in cams[7]]
    size = (96, 72)
    req = dict(id=41, eye=c[0:3], dir=c[3:6], up=c[6:9], fov=80.0, size=size,
               settings=dict(ns=8, gradient="field"))
    msgs = _post_frame(server, req)
    levels = [(h, b) for h, b in msgs if h["type"] == "level"]
    end = msgs[-1][0]
    assert end["type"] == "end" and not end["cancelled"] and end["id"] == 41
    assert [h["level"] for h, _ in levels] == [0, 1, 2, 3]
    assert [h["interval"] for h, _ in levels] == [8, 4, 2, 1]
    assert end["n_levels"] == 4 and end["levels_sent"] == 4
    v = endocast.read_volume(bronchus["nrrd"])
    seen = []
    res = endocast.render(v.array, v.spacing, endocast.read_tf(bronchus["tf"]),
                          c[0:3], c[3:6], c[6:9], fov=80.0, size=size,
                          origin=v.origin, ns=8, gradient="field",
                          callback=lambda info: seen.append(info.rgba.copy()))
    assert len(seen) == 4
    for (h, payload), want in zip(levels, seen):
        assert (h["width"], h["height"]) == size
        got = np.frombuffer(payload, np.uint8).reshape(size[1], size[0], 4)
        q = (np.clip(want, 0, 1) * 255.0 + 0.5).astype(np.uint8)
        assert np.array_equal(got, q), h["level"]
    assert end["samples"] == res.stats.samples and end["rays"] == size[0] * size[1]
    bad = _post_frame(server, dict(req, settings=dict(ns=3)))
    assert bad[-1][0]["type"] == "end" and "ns" in bad[-1][0]["error"].lower()
    bad = _post_frame(server, dict(req, size=[4096, 8]))
    assert "2048" in bad[-1][0]["error"]


def test_a_newer_request_cancels_the_stream_in_flight(bronchus):
    """Without a browser: a second /api/frame while the first waits after
    its level 0 ends the first after that level, cancelled."""
    import json
    import threading
    srv = Server(["--volume", str(bronchus["nrrd"]), "--tf", str(bronchus["tf"]),
                  "--ns", "8", "--level-delay", "800"])
    try:
        c = [float(x) for x in endocast.read_path(bronchus["path"])[3]]
        req = dict(eye=c[0:3], dir=c[3:6], up=c[6:9], fov=90, size=[64, 64])
        first: list = []
        t = threading.Thread(target=lambda: first.extend(
            _post_frame(srv, dict(req, id=1))))
        t.start()
        deadline = time.time() + 60
        while time.time() < deadline:  # until the first frame sent a level
            cur = json.loads(srv.get("/api/log")[1])["current"]
            if cur and cur["id"] == 1 and cur["levels_sent"] >= 1:
                break
            time.sleep(0.05)
        second = _post_frame(srv, dict(req, id=2))
        t.join(60)
        assert [h["level"] for h, _ in first if h["type"] == "level"] == [0]
        assert first[-1][0]["type"] == "end" and first[-1][0]["cancelled"] is True
        assert [h["level"] for h, _ in second if h["type"] == "level"] == [0, 1, 2, 3]
        assert second[-1][0]["cancelled"] is False
        frames = {r["id"]: r for r in json.loads(srv.get("/api/log")[1])["frames"]}
        assert frames[1]["cancelled"] and frames[1]["levels_sent"] == 1
    finally:
        srv.stop()


@pytest.mark.parametrize("query, says", [
    ("size=2049x16", "2048"),
    ("size=16x4096", "2048"),
    ("size=0x16", "1..2048"),
    ("size=16", "WxH"),
    ("eye=1,2", "X,Y,Z"),
    ("eye=1,2,nan", "not a number"),
    ("eye=1,2,1e39", "out of range"),
    ("fov=abc", "not a number"),
    ("fov=180", "fov"),
    ("dir=0,1,0", "parallel"),
    ("dir=0,0,0", "camera"),
    ("zoom=2", "unknown parameter"),
    ("size=8x8&size=9x9", "2 times"),
])
def test_render_png_refuses(server, query, says):
    code, body, ctype = server.get("/render.png?" + query)
    assert code == 400, (query, code, body)
    assert ctype.startswith("text/plain")
    assert says in body.decode(), (query, body)


def test_info_path_and_slices(server, bronchus):
    import json
    code, body, _ = server.get("/api/info")
    info = json.loads(body)
    assert info["dims"] == [256, 256, 283]
    assert {"airway", "colon"} <= set(info["presets"])
    assert len(info["path"]) == len(endocast.read_path(bronchus["path"]))
    code, body, _ = server.get("/api/path?frames=97")
    cams = json.loads(body)["cameras"]
    want = endocast.path_frames(endocast.read_path(bronchus["path"]), 97)
    assert len(cams) == 97 and cams == want.tolist()
    for axis, index in (("x", 0), ("y", 255), ("z", 282)):
        code, body, ctype = server.get("/api/slice?axis=%s&index=%d" % (axis, index))
        assert code == 200 and ctype == "image/png" and body[:4] == b"\x89PNG"
    code, body, _ = server.get("/api/slice?axis=z&index=283")
    assert code == 400


def test_render_png_is_the_cli_png_chest_ct(chest_ct, tools, cli_features, tmp_path):
    _needs_png(cli_features)
    srv = Server(["--volume", str(chest_ct["nrrd"]), "--tf", str(chest_ct["tf"]),
                  "--threads", "2"])
    try:
        _same_as_cli(srv, tools, chest_ct["nrrd"], chest_ct["tf"], tmp_path,
                     dict(CARINA, size="256x256"),
                     ["--eye=" + CARINA["eye"], "--dir", CARINA["dir"],
                      "--size", "256x256"])
        _same_as_cli(srv, tools, chest_ct["nrrd"], chest_ct["tf"], tmp_path,
                     dict(eye="-5.86,60.61,61.5", dir="-0.18,0.15,-0.97",
                          up="0,-1,0", fov="80", size="96x80"),
                     ["--eye=-5.86,60.61,61.5", "--dir=-0.18,0.15,-0.97",
                      "--up=0,-1,0", "--fov", "80", "--size", "96x80"])
    finally:
        srv.stop()


# ---------------------------------------------------------------- browser


def _chromium() -> str:
    exe = os.environ.get("ENDOCAST_CHROMIUM") or shutil.which("chromium") or \
        shutil.which("chromium-browser")
    if not exe:
        pytest.skip("no chromium on PATH (apt-get install chromium): the "
                    "browser tests are skipped")
    return exe


@pytest.fixture(scope="module")
def browser():
    exe = _chromium()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("playwright is not installed (pip install playwright): the "
                    "browser tests are skipped")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe,
                              args=["--no-sandbox", "--disable-gpu"])
        yield b
        b.close()


class Page:
    """A Playwright page on the viewer, collecting console errors."""

    def __init__(self, browser, url: str) -> None:
        self.page = browser.new_page(viewport={"width": 1100, "height": 860})
        self.errors: List[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text)
                     if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(url)

    def attr(self, name: str) -> int:
        return int(self.page.get_attribute("#view", "data-" + name))

    def wait_complete(self, frame: int, timeout: float = 60000) -> None:
        """Until frame `frame` (or a later one) is drawn to its last level."""
        self.page.wait_for_function(
            """(f) => { const v = document.getElementById('view');
                 const n = Number(v.dataset.frame);
                 return n >= f && Number(v.dataset.level) === Number(v.dataset.levels) - 1
                        && Number(v.dataset.levels) > 0; }""",
            arg=frame, timeout=timeout)

    def pixels(self) -> str:
        return self.page.evaluate("""() => { const v = document.getElementById('view');
            const d = v.getContext('2d').getImageData(0, 0, v.width, v.height).data;
            let h = 0, a = 255;
            for (let i = 0; i < d.length; i++) { h = (h * 31 + d[i]) | 0;
                if ((i & 3) === 3) a = Math.min(a, d[i]); }
            return h + ':' + a + ':' + v.width + 'x' + v.height; }""")

    def log(self) -> List[dict]:
        return self.page.evaluate("window.endocastView.log")

    def close(self) -> None:
        self.page.close()


def artefacts() -> Path:
    d = Path(os.environ.get("ENDOCAST_ARTEFACTS") or REPO / "build" / "view-artefacts")
    d.mkdir(parents=True, exist_ok=True)
    return d


def test_page_loads_and_levels_arrive_in_order(server, browser):
    pg = Page(browser, server.url)
    try:
        assert pg.attr("frame") in (0, 1)
        pg.wait_complete(1)
        log = [e for e in pg.log() if e["frame"] == 1]
        n = pg.attr("levels")
        assert n == 3  # Ns 4 at 256x256: intervals 4, 2, 1
        assert [e["level"] for e in log] == list(range(n))
        assert all(e["levels"] == n for e in log)
        assert all(a["t"] <= b["t"] for a, b in zip(log, log[1:]))
        status = pg.page.inner_text("#status")
        assert "samples/px" in status and "progressive" in status
        assert endocast.isa_best() in status and "2 threads" in status
        px = pg.pixels()
        assert px.split(":")[1] == "255"  # drawn over black, opaque
        pg.page.wait_for_timeout(300)  # slices and late messages
        assert pg.errors == [], pg.errors
    finally:
        pg.close()


def test_key_moves_the_camera(server, browser):
    pg = Page(browser, server.url)
    try:
        pg.wait_complete(1)
        before, f0 = pg.pixels(), pg.attr("frame")
        pg.page.keyboard.press("w")
        pg.wait_complete(f0 + 1)
        assert pg.attr("frame") == f0 + 1
        after = pg.pixels()
        assert after != before
        keyed = [e for e in pg.log() if e["frame"] == f0 + 1]
        assert keyed and all(e["key"] is not None for e in keyed)
        for key in ("ArrowLeft", "q", "d"):
            f = pg.attr("frame")
            pg.page.keyboard.press(key)
            pg.wait_complete(f + 1)
            now = pg.pixels()
            assert now != after, key
            after = now
        # the depth readout under the cursor
        box = pg.page.locator("#view").bounding_box()
        pg.page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        pg.page.wait_for_function(
            "document.getElementById('depth').textContent.includes('mm')", timeout=20000)
        assert "to the wall" in pg.page.inner_text("#depth")
        assert pg.errors == [], pg.errors
    finally:
        pg.close()


def test_a_newer_camera_cancels_the_frame_in_flight(bronchus, browser):
    """With 600 ms after each level, the camera moves while the frame is at
    its first level: its later levels are never drawn (the page) and the
    server cancelled its render (the level callback returned True)."""
    import json
    srv = Server(["--volume", str(bronchus["nrrd"]), "--tf", str(bronchus["tf"]),
                  "--ns", "8", "--threads", "2", "--level-delay", "600"])
    pg = Page(browser, srv.url)
    try:
        pg.wait_complete(1)
        f = pg.attr("frame")
        pg.page.keyboard.press("w")
        pg.page.wait_for_function(
            "(f) => Number(document.getElementById('view').dataset.frame) === f",
            arg=f + 1, timeout=60000)
        assert pg.attr("level") == 0
        pg.page.keyboard.press("d")   # during frame f + 1's first level
        pg.wait_complete(f + 2)
        log = pg.log()
        stale = [e for e in log if e["frame"] == f + 1]
        fresh = [e for e in log if e["frame"] == f + 2]
        n = fresh[0]["levels"]
        assert n == 4  # Ns 8
        assert [e["level"] for e in stale] == [0]
        assert [e["level"] for e in fresh] == list(range(n))
        # nothing of the stale frame after the fresh one started
        assert max(e["t"] for e in stale) < min(e["t"] for e in fresh)
        pg.page.wait_for_timeout(1300)  # past any late message
        assert [e["level"] for e in pg.log() if e["frame"] == f + 1] == [0]
        frames = json.loads(srv.get("/api/log")[1])["frames"]
        rec = {r["id"]: r for r in frames}
        sid, fid = stale[0]["id"], fresh[0]["id"]
        assert rec[sid]["cancelled"] is True
        assert rec[sid]["levels_sent"] == 1 and rec[sid]["n_levels"] == n
        assert rec[fid]["cancelled"] is False and rec[fid]["levels_sent"] == n
        assert pg.errors == [], pg.errors
    finally:
        pg.close()
        srv.stop()


def test_chest_ct_carina_screenshot(chest_ct, browser):
    srv = Server(["--volume", str(chest_ct["nrrd"]), "--tf", str(chest_ct["tf"]),
                  "--threads", "2"])
    pg = Page(browser, srv.url + "?eye=%s&dir=%s&size=512x512" % (CARINA["eye"],
                                                                     CARINA["dir"]))
    try:
        pg.wait_complete(1)
        assert pg.attr("levels") == 3
        shot = artefacts() / "chest_ct_carina.png"
        pg.page.screenshot(path=str(shot))
        assert shot.stat().st_size > 10000
        sys.stderr.write("endocast-view screenshot: %s\n" % shot)
        assert pg.errors == [], pg.errors
    finally:
        pg.close()
        srv.stop()


def test_settings_tf_editor_and_path_play(server, browser):
    """Each setting, a TF edit and a preset give a new frame; the method
    and the preview level change the levels a frame has; Play walks the
    path's interpolated cameras."""
    code, png_before, _ = server.get("/render.png?size=64x48")
    assert code == 200
    pg = Page(browser, server.url)
    p = pg.page
    try:
        pg.wait_complete(1)
        f = pg.attr("frame")
        p.select_option("select[name=method]", "brute")
        pg.wait_complete(f + 1)
        assert pg.attr("levels") == 1
        f = pg.attr("frame")
        p.select_option("select[name=method]", "progressive")
        pg.wait_complete(f + 1)
        f = pg.attr("frame")
        p.select_option("select[name=ns]", "8")
        pg.wait_complete(f + 1)
        assert pg.attr("levels") == 4
        f = pg.attr("frame")
        p.select_option("select[name=max_level]", "1")
        pg.wait_complete(f + 1)
        assert pg.attr("levels") == 2  # a preview: stopped after level 1
        f = pg.attr("frame")
        p.select_option("select[name=max_level]", "-1")
        pg.wait_complete(f + 1)
        shaded = pg.pixels()
        f = pg.attr("frame")
        p.uncheck("input[name=shade]")
        pg.wait_complete(f + 1)
        assert pg.pixels() != shaded
        for sel, value in (("select[name=gradient]", "cell"),
                           ("select[name=leaf]", "8"),
                           ("select[name=size]", "128x128")):
            f = pg.attr("frame")
            p.select_option(sel, value)
            pg.wait_complete(f + 1)
        assert p.evaluate("document.getElementById('view').width") == 128
        # the TF editor: drag the highest node down to half its opacity
        before = pg.pixels()
        nodes = p.evaluate("window.endocastView.frames.length")
        box = p.locator("#tf").bounding_box()
        f = pg.attr("frame")
        tf = endocast.read_tf(server_tf(server))
        n = tf[-1]
        x, y = tf_xy(p, float(n[0]), float(n[4]))
        p.mouse.move(box["x"] + x, box["y"] + y)
        p.mouse.down()
        p.mouse.move(box["x"] + x, box["y"] + box["height"] * 0.7, steps=3)
        p.mouse.up()
        pg.wait_complete(f + 1)
        assert pg.pixels() != before
        assert p.evaluate("window.endocastView.frames.length") > nodes
        f, dragged = pg.attr("frame"), pg.pixels()
        p.click("button[data-preset=colon]")
        pg.wait_complete(f + 1)
        assert pg.pixels() != dragged
        # Play along the path: the camera follows the interpolated path
        f = pg.attr("frame")
        p.click("#play")
        pg.wait_complete(f + 3)
        p.click("#play")
        assert "camera" in p.inner_text("#pathinfo")
        pos = int(p.input_value("#pathpos"))
        assert pos >= 2
        assert pg.errors == [], pg.errors
        # the page's edits leave /render.png as the command line made it
        assert server.get("/render.png?size=64x48")[1] == png_before
    finally:
        pg.close()


def server_tf(srv: Server) -> str:
    """The --tf file of a Server started by the module's fixture."""
    args = srv.proc.args
    return args[args.index("--tf") + 1]


def tf_xy(page, value: float, opacity: float):
    """Where the TF editor draws a node (canvas pixels, as view.js maps
    them)."""
    return page.evaluate("""([v, a]) => { const c = document.getElementById('tf');
        const r = c.getBoundingClientRect();
        return [window.endocastView.tfX(v) * r.width / c.width,
                window.endocastView.tfY(a) * r.height / c.height]; }""",
                         [value, opacity])


@pytest.mark.parametrize("opts, says", [
    (["--ns", "3"], "power of two"),
    (["--leaf", "99"], "leaf"),
    (["--step", "-1"], "step"),
])
def test_bad_command_line_settings_stop_the_server(bronchus, opts, says):
    res = subprocess.run([sys.executable, "-m", "endocast.view", "--port", "0",
                          "--volume", str(bronchus["nrrd"]), "--tf",
                          str(bronchus["tf"])] + opts,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         universal_newlines=True, timeout=120)
    assert res.returncode == 1 and says in res.stderr, res.stderr
    assert "http://" not in res.stdout
