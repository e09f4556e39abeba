// endocast-view page: asks the server for a frame whenever the camera or a
// setting changes and draws each progressive level as its message arrives.
//
// Canvas contract (for tests and scripts): #view carries data-frame (0
// before the first frame; incremented when the first level of a frame for
// a new camera or setting is drawn), data-level (the last level drawn for
// that frame, from 0) and data-levels (how many levels the frame has; it
// is complete when data-level is data-levels - 1). Levels of a frame that
// a newer request superseded are never drawn. window.endocastView.log
// records every level drawn: {frame, id, level, levels, t, key} where t is
// performance.now() just after drawing and key the timeStamp of the
// keydown that caused the frame (null otherwise).
"use strict";

(function () {
  const view = document.getElementById("view");
  const vctx = view.getContext("2d");
  const statusEl = document.getElementById("status");
  const depthEl = document.getElementById("depth");
  const form = document.getElementById("settings");

  const api = {
    log: [],          // levels drawn
    frames: [],       // end messages of frames
    errors: [],
    ready: false,
  };
  window.endocastView = api;

  let info = null;
  const cam = { eye: [0, 0, 0], dir: [0, 0, 1], up: [0, 1, 0], fov: 90 };
  let tf = [];
  let reqSeq = 0;          // id of the newest request
  let ctrl = null;         // AbortController of the request in flight
  let drawnId = -1;        // request id of the frame on the canvas
  let frameNo = 0;
  let pendingKey = null;   // keydown timeStamp of the newest request
  let levelMs = [];
  let samples = 0;
  let moveStep = 1.0;      // mm a key press moves

  // ---------------------------------------------------------- vectors
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const add = (a, b, s) => [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                           a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => { const l = Math.hypot(a[0], a[1], a[2]) || 1;
                        return [a[0] / l, a[1] / l, a[2] / l]; };
  // Rodrigues: v rotated by angle (radians) about the unit axis k.
  function rot(v, k, angle) {
    const c = Math.cos(angle), s = Math.sin(angle), kv = cross(k, v), d = dot(k, v);
    return [v[0] * c + kv[0] * s + k[0] * d * (1 - c),
            v[1] * c + kv[1] * s + k[1] * d * (1 - c),
            v[2] * c + kv[2] * s + k[2] * d * (1 - c)];
  }
  // The image's right: the renderer puts +right at increasing x.
  const right = () => norm(cross(cam.dir, cam.up));
  function orthonormal() {
    cam.dir = norm(cam.dir);
    cam.up = norm(add(cam.up, cam.dir, -dot(cam.up, cam.dir)));
  }

  // ---------------------------------------------------------- frames
  function size() {
    const [w, h] = form.elements.size.value.split("x").map(Number);
    return [w, h];
  }

  function settings() {
    const e = form.elements;
    return {
      method: e.method.value,
      ns: Number(e.ns.value),
      leaf: Number(e.leaf.value),
      step: Number(e.step.value) || 0,
      gradient: e.gradient.value,
      shade: e.shade.checked,
      max_level: Number(e.max_level.value),
    };
  }

  function requestFrame(keyStamp) {
    const id = ++reqSeq;
    pendingKey = keyStamp === undefined ? null : keyStamp;
    if (ctrl) ctrl.abort();
    const c = new AbortController();
    ctrl = c;
    cam.fov = Number(form.elements.fov.value) || 90;
    const body = JSON.stringify({ id, eye: cam.eye, dir: cam.dir, up: cam.up,
                                  fov: cam.fov, size: size(), settings: settings(),
                                  tf });
    const key = pendingKey;
    fetch("api/frame", { method: "POST", body, signal: c.signal,
                         headers: { "Content-Type": "application/json" } })
      .then((resp) => {
        if (!resp.ok) return resp.text().then((t) => { throw new Error(t); });
        return readStream(resp.body.getReader(), id, key);
      })
      .catch((e) => {
        if (e.name === "AbortError") return;
        showError("frame request: " + e.message);
      });
    drawMinimap(false);
  }

  // Messages: [u32 json bytes][u32 binary bytes][json][binary], little
  // endian. Chunks go into one buffer that doubles when full, so a large
  // frame costs linear time.
  async function readStream(reader, id, key) {
    let buf = new Uint8Array(1 << 16), start = 0, len = 0;
    const text = new TextDecoder();
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      if (id !== reqSeq) { reader.cancel().catch(() => {}); return; }
      if (len + value.length > buf.length) {
        const live = len - start;
        const grown = new Uint8Array(Math.max(2 * buf.length, live + value.length));
        grown.set(buf.subarray(start, len), 0);
        buf = grown;
        start = 0;
        len = live;
      }
      buf.set(value, len);
      len += value.length;
      while (len - start >= 8) {
        const dv = new DataView(buf.buffer, buf.byteOffset + start, 8);
        const nj = dv.getUint32(0, true), nb = dv.getUint32(4, true);
        if (len - start < 8 + nj + nb) break;
        const head = JSON.parse(text.decode(buf.subarray(start + 8, start + 8 + nj)));
        onMessage(head, buf.subarray(start + 8 + nj, start + 8 + nj + nb), id, key);
        start += 8 + nj + nb;
      }
      if (start === len) start = len = 0;
    }
  }

  function onMessage(head, payload, id, key) {
    if (id !== reqSeq) return;              // superseded: never drawn
    if (head.type === "level") {
      drawLevel(head, payload, id, key);
    } else if (head.type === "end") {
      api.frames.push(Object.assign({ frame: frameNo }, head));
      if (head.error) showError(head.error);
      else if (!head.cancelled) {
        status(head.isa, head.samples, head.n_levels);
        drawMinimap(true);   // new slices only between frames
        onFrameComplete();
      }
    }
  }

  function drawLevel(head, payload, id, key) {
    const w = head.width, h = head.height;
    if (id !== drawnId) {
      drawnId = id;
      frameNo += 1;
      levelMs = [];
      samples = 0;
      if (view.width !== w || view.height !== h) {
        view.width = w;
        view.height = h;
      }
      view.dataset.frame = String(frameNo);
    }
    // premultiplied RGBA over black: the colour as it is, alpha 255
    const img = new ImageData(w, h);
    const d = img.data;
    d.set(payload);
    for (let i = 3; i < d.length; i += 4) d[i] = 255;
    vctx.putImageData(img, 0, 0);
    view.dataset.levels = String(head.n_levels);
    view.dataset.level = String(head.level);
    api.log.push({ frame: frameNo, id, level: head.level, levels: head.n_levels,
                   t: performance.now(), key, size: [w, h] });
    levelMs[head.level] = head.ms;
    samples += head.samples;
    status(null, samples, head.n_levels);
  }

  function status(isa, nsamples, nlevels) {
    const [w, h] = size();
    const s = settings();
    const ms = levelMs.map((m) => (m === undefined ? "-" : m.toFixed(1))).join(" / ");
    statusEl.classList.remove("error");
    statusEl.textContent =
      "frame " + frameNo + "  levels " + levelMs.length + "/" + nlevels +
      "  ms per level: " + ms + "\n" +
      (nsamples / (w * h)).toFixed(1) + " samples/px  " + s.method + "  " +
      (isa || (info ? info.isa : "?")) + "  " +
      (info ? info.threads : "?") + " thread" + (info && info.threads === 1 ? "" : "s") +
      "  " + w + "x" + h;
  }

  function showError(msg) {
    api.errors.push(msg);
    statusEl.classList.add("error");
    statusEl.textContent = msg;
  }

  // ---------------------------------------------------------- depth
  let depthBusy = false, depthWant = null;
  function depthAt(ev) {
    const r = view.getBoundingClientRect();
    const x = Math.floor((ev.clientX - r.left) / r.width * view.width);
    const y = Math.floor((ev.clientY - r.top) / r.height * view.height);
    if (x < 0 || y < 0 || x >= view.width || y >= view.height || drawnId < 0) return;
    depthWant = [x, y];
    if (!depthBusy) depthFetch();
  }
  function depthFetch() {
    if (!depthWant) return;
    const [x, y] = depthWant;
    depthWant = null;
    depthBusy = true;
    fetch("api/depth?id=" + drawnId + "&x=" + x + "&y=" + y)
      .then((r) => (r.ok ? r.json() : null))
      .then((d) => {
        if (!d) return;
        depthEl.textContent = d.z === null
          ? "depth at (" + x + ", " + y + "): no wall along this ray"
          : "depth at (" + x + ", " + y + "): " + d.z.toFixed(1) + " mm to the wall, at (" +
            d.point.map((v) => v.toFixed(1)).join(", ") + ") mm" +
            (d.level + 1 < Number(view.dataset.levels) ? " (level " + d.level + ")" : "");
      })
      .catch(() => {})
      .finally(() => { depthBusy = false; if (depthWant) depthFetch(); });
  }

  // ---------------------------------------------------------- input
  const TURN = 3 * Math.PI / 180;
  function onKey(ev) {
    if (ev.target && ev.target.tagName && /INPUT|SELECT|TEXTAREA/.test(ev.target.tagName) &&
        ev.target.type !== "range" && ev.target.type !== "checkbox") return;
    const k = ev.key.length === 1 ? ev.key.toLowerCase() : ev.key;
    const rt = right();
    switch (k) {
      case "w": cam.eye = add(cam.eye, cam.dir, moveStep); break;
      case "s": cam.eye = add(cam.eye, cam.dir, -moveStep); break;
      case "a": cam.eye = add(cam.eye, rt, -moveStep); break;
      case "d": cam.eye = add(cam.eye, rt, moveStep); break;
      case "q": cam.up = rot(cam.up, cam.dir, -TURN); break;
      case "e": cam.up = rot(cam.up, cam.dir, TURN); break;
      case "ArrowLeft": cam.dir = rot(cam.dir, cam.up, TURN); break;
      case "ArrowRight": cam.dir = rot(cam.dir, cam.up, -TURN); break;
      case "ArrowUp": cam.dir = rot(cam.dir, rt, TURN); cam.up = rot(cam.up, rt, TURN); break;
      case "ArrowDown": cam.dir = rot(cam.dir, rt, -TURN); cam.up = rot(cam.up, rt, -TURN); break;
      case " ": togglePlay(); ev.preventDefault(); return;
      default: return;
    }
    ev.preventDefault();
    orthonormal();
    requestFrame(ev.timeStamp);
  }
  document.addEventListener("keydown", onKey);

  let drag = null;
  view.addEventListener("mousedown", (ev) => { drag = [ev.clientX, ev.clientY]; view.focus(); });
  window.addEventListener("mouseup", () => { drag = null; });
  view.addEventListener("mousemove", (ev) => {
    depthAt(ev);
    if (!drag) return;
    const dx = ev.clientX - drag[0], dy = ev.clientY - drag[1];
    drag = [ev.clientX, ev.clientY];
    if (!dx && !dy) return;
    const rad = (cam.fov * Math.PI / 180) / view.getBoundingClientRect().height;
    const rt = right();
    cam.dir = rot(cam.dir, cam.up, -dx * rad);
    cam.dir = rot(cam.dir, rt, -dy * rad);
    cam.up = rot(cam.up, rt, -dy * rad);
    orthonormal();
    requestFrame();
  });

  form.addEventListener("change", (ev) => {
    requestFrame();
    if (ev.target.type !== "number") view.focus();   // keys fly again
  });

  // ---------------------------------------------------------- path
  let path = [], pathPos = 0, playing = false, lastStep = 0;
  const playBtn = document.getElementById("play");
  const pathRange = document.getElementById("pathpos");
  function setPathCamera(i) {
    const c = path[i];
    cam.eye = c.slice(0, 3);
    cam.dir = c.slice(3, 6);
    cam.up = c.slice(6, 9);
    orthonormal();
    pathPos = i;
    pathRange.value = String(i);
    document.getElementById("pathinfo").textContent =
      "camera " + (i + 1) + " of " + path.length;
  }
  function togglePlay() {
    if (!path.length) return;
    playing = !playing;
    playBtn.textContent = playing ? "Pause" : "Play";
    if (playing) stepPath();
  }
  function stepPath() {
    if (!playing) return;
    const now = performance.now();
    const wait = Math.max(0, 40 - (now - lastStep));
    setTimeout(() => {
      if (!playing) return;
      lastStep = performance.now();
      setPathCamera((pathPos + 1) % path.length);
      requestFrame();
    }, wait);
  }
  function onFrameComplete() { if (playing) stepPath(); }
  playBtn.addEventListener("click", togglePlay);
  pathRange.addEventListener("input", () => {
    setPathCamera(Number(pathRange.value));
    requestFrame();
  });

  // ---------------------------------------------------------- TF editor
  const tfc = document.getElementById("tf");
  const tctx = tfc.getContext("2d");
  const tfColor = document.getElementById("tfcolor");
  let tfSel = -1, tfDrag = -1;
  let vlo = -1024, vhi = 1500;
  const tx = (v) => 6 + (v - vlo) / (vhi - vlo) * (tfc.width - 12);
  const ty = (a) => tfc.height - 6 - a * (tfc.height - 12);
  const fromX = (x) => vlo + (x - 6) / (tfc.width - 12) * (vhi - vlo);
  const fromY = (y) => Math.min(1, Math.max(0, (tfc.height - 6 - y) / (tfc.height - 12)));
  api.tfX = tx;   // for tests: where a node is drawn
  api.tfY = ty;
  const hex = (n) => "#" + [1, 2, 3].map((i) =>
    Math.round(Math.min(1, Math.max(0, n[i])) * 255).toString(16).padStart(2, "0")).join("");
  function drawTf() {
    tctx.clearRect(0, 0, tfc.width, tfc.height);
    const g = tctx.createLinearGradient(tx(tf[0][0]), 0, tx(tf[tf.length - 1][0]), 0);
    const span = tf[tf.length - 1][0] - tf[0][0] || 1;
    for (const n of tf) g.addColorStop((n[0] - tf[0][0]) / span, hex(n));
    tctx.fillStyle = g;
    tctx.globalAlpha = 0.35;
    tctx.fillRect(tx(tf[0][0]), 0, tx(tf[tf.length - 1][0]) - tx(tf[0][0]), tfc.height);
    tctx.globalAlpha = 1;
    tctx.strokeStyle = "#e0e0e0";
    tctx.beginPath();
    tf.forEach((n, i) => (i ? tctx.lineTo(tx(n[0]), ty(n[4])) : tctx.moveTo(tx(n[0]), ty(n[4]))));
    tctx.stroke();
    tf.forEach((n, i) => {
      tctx.beginPath();
      tctx.arc(tx(n[0]), ty(n[4]), i === tfSel ? 6 : 4.5, 0, 2 * Math.PI);
      tctx.fillStyle = hex(n);
      tctx.fill();
      tctx.strokeStyle = i === tfSel ? "#4a7bd0" : "#000";
      tctx.stroke();
    });
    const n = tf[tfSel];
    document.getElementById("tfnode").textContent = n
      ? "node " + (tfSel + 1) + ": value " + n[0].toFixed(0) + ", opacity " + n[4].toFixed(2)
      : "drag a node; click to add; double-click to remove";
  }
  function nodeAt(x, y) {
    for (let i = 0; i < tf.length; i++)
      if (Math.hypot(tx(tf[i][0]) - x, ty(tf[i][4]) - y) < 8) return i;
    return -1;
  }
  function tfPos(ev) {
    const r = tfc.getBoundingClientRect();
    return [(ev.clientX - r.left) * tfc.width / r.width, (ev.clientY - r.top) * tfc.height / r.height];
  }
  function tfChanged() { drawTf(); requestFrame(); }
  tfc.addEventListener("mousedown", (ev) => {
    const [x, y] = tfPos(ev);
    let i = nodeAt(x, y);
    if (i < 0) {
      const v = fromX(x);
      let j = tf.findIndex((n) => n[0] > v);
      if (j <= 0) return;   // outside the nodes' range
      const a = tf[j - 1], b = tf[j], t = (v - a[0]) / (b[0] - a[0]);
      const n = [v, 0, 0, 0, fromY(y)];
      for (let c = 1; c < 4; c++) n[c] = a[c] + t * (b[c] - a[c]);
      tf.splice(j, 0, n);
      i = j;
      tfChanged();
    }
    tfSel = tfDrag = i;
    tfColor.value = hex(tf[i]);
    drawTf();
  });
  window.addEventListener("mousemove", (ev) => {
    if (tfDrag < 0) return;
    const [x, y] = tfPos(ev);
    const n = tf[tfDrag];
    const lo = tfDrag > 0 ? tf[tfDrag - 1][0] + 1e-3 : -Infinity;
    const hi = tfDrag < tf.length - 1 ? tf[tfDrag + 1][0] - 1e-3 : Infinity;
    n[0] = Math.min(hi, Math.max(lo, fromX(x)));
    n[4] = fromY(y);
    tfChanged();
  });
  window.addEventListener("mouseup", () => { tfDrag = -1; });
  tfc.addEventListener("dblclick", (ev) => {
    const [x, y] = tfPos(ev);
    const i = nodeAt(x, y);
    if (i >= 0 && tf.length > 2) { tf.splice(i, 1); tfSel = -1; tfChanged(); }
  });
  tfColor.addEventListener("input", () => {
    if (tfSel < 0) return;
    const v = tfColor.value;
    for (let c = 0; c < 3; c++) tf[tfSel][c + 1] = parseInt(v.substr(1 + 2 * c, 2), 16) / 255;
    tfChanged();
  });
  document.querySelectorAll("button[data-preset]").forEach((b) =>
    b.addEventListener("click", () => {
      const p = b.dataset.preset;
      tf = (p === "command" ? info.tf : info.presets[p]).map((n) => n.slice());
      tfSel = -1;
      tfChanged();
    }));

  // ---------------------------------------------------------- minimap
  const maps = { z: document.getElementById("map-z"), y: document.getElementById("map-y"),
                 x: document.getElementById("map-x") };
  const mapImg = { z: null, y: null, x: null };
  const mapIdx = { z: -1, y: -1, x: -1 };
  // voxel coordinates (i, j, k) of a world point
  const vox = (p) => [0, 1, 2].map((c) => (p[c] - info.origin[c]) / info.spacing[c]);
  // (u, v) in slice pixels of voxel coordinates, per axis (rows from the top)
  function uv(axis, q) {
    const nz = info.dims[2];
    if (axis === "z") return [q[0], q[1]];
    if (axis === "y") return [q[0], nz - 1 - q[2]];
    return [q[1], nz - 1 - q[2]];
  }
  function mapGeom(axis) {
    const [nx, ny, nz] = info.dims, [sx, sy, sz] = info.spacing;
    const wmm = axis === "x" ? ny * sy : nx * sx;
    const hmm = axis === "z" ? ny * sy : nz * sz;
    const c = maps[axis], s = Math.min(c.width / wmm, c.height / hmm);
    const pw = axis === "x" ? ny : nx, ph = axis === "z" ? ny : nz;
    const dw = wmm * s, dh = hmm * s;
    return { ox: (c.width - dw) / 2, oy: (c.height - dh) / 2, kx: dw / pw, ky: dh / ph, dw, dh };
  }
  // Moves the camera's marks; with fetch, also asks for the slices
  // through the eye where it left the ones shown.
  function drawMinimap(fetchSlices) {
    if (!info) return;
    const q = vox(cam.eye);
    const idx = { z: Math.round(q[2]), y: Math.round(q[1]), x: Math.round(q[0]) };
    const lim = { z: info.dims[2], y: info.dims[1], x: info.dims[0] };
    for (const a of ["z", "y", "x"]) {
      const k = Math.min(lim[a] - 1, Math.max(0, idx[a]));
      if (fetchSlices && k !== mapIdx[a]) {
        mapIdx[a] = k;
        const im = new Image();
        im.onload = () => { if (mapIdx[a] === k) { mapImg[a] = im; paintMap(a); } };
        im.src = "api/slice?axis=" + a + "&index=" + k;
      }
      paintMap(a);
    }
  }
  function paintMap(a) {
    const c = maps[a], g = c.getContext("2d"), m = mapGeom(a);
    g.fillStyle = "#000";
    g.fillRect(0, 0, c.width, c.height);
    if (mapImg[a]) g.drawImage(mapImg[a], m.ox, m.oy, m.dw, m.dh);
    const P = (w) => { const [u, v] = uv(a, vox(w)); return [m.ox + (u + 0.5) * m.kx, m.oy + (v + 0.5) * m.ky]; };
    if (path.length) {
      g.strokeStyle = "rgba(80, 200, 255, 0.8)";
      g.beginPath();
      path.forEach((p, i) => { const [x, y] = P(p); if (i) g.lineTo(x, y); else g.moveTo(x, y); });
      g.stroke();
    }
    const [ex, ey] = P(cam.eye);
    const [fx, fy] = P(add(cam.eye, cam.dir, 15));
    g.strokeStyle = "#ffd54f";
    g.lineWidth = 2;
    g.beginPath(); g.moveTo(ex, ey); g.lineTo(fx, fy); g.stroke();
    g.lineWidth = 1;
    g.fillStyle = "#ff5252";
    g.beginPath(); g.arc(ex, ey, 3.5, 0, 2 * Math.PI); g.fill();
  }

  // ---------------------------------------------------------- start
  function fillSelect(sel, names, value) {
    sel.innerHTML = "";
    for (const n of names) {
      const o = document.createElement("option");
      o.textContent = n;
      if (n === value) o.selected = true;
      sel.appendChild(o);
    }
  }
  fetch("api/info").then((r) => r.json()).then((i) => {
    info = i;
    const e = form.elements, s = i.settings;
    fillSelect(e.method, i.methods, s.method);
    fillSelect(e.gradient, i.gradients, s.gradient);
    e.ns.value = String(s.ns);
    e.leaf.value = String(s.leaf);
    e.step.value = String(s.step);
    e.shade.checked = !!s.shade;
    tf = i.tf.map((n) => n.slice());
    // the editor spans the data's values from -1100 up to 300 past the
    // highest node of the TF and the presets (at least 400)
    const top = Math.max(400, ...[i.tf].concat(Object.values(i.presets))
      .filter((t) => t.length).map((t) => t[t.length - 1][0]));
    vlo = Math.max(i.value_range[0], -1100);
    vhi = Math.min(i.value_range[1], top + 300);
    if (tf.length) { vlo = Math.min(vlo, tf[0][0]); vhi = Math.max(vhi, tf[tf.length - 1][0]); }
    if (!(vhi > vlo)) vhi = vlo + 1;
    moveStep = Math.max(0.5, 2 * Math.min(...i.spacing));
    Object.assign(cam, i.camera);
    // a camera in the page's address: ?eye=X,Y,Z&dir=X,Y,Z&up=X,Y,Z&fov=F&size=WxH
    const q = new URLSearchParams(location.search);
    for (const k of ["eye", "dir", "up"]) {
      const v = (q.get(k) || "").split(",").map(Number);
      if (v.length === 3 && v.every(Number.isFinite)) cam[k] = v;
    }
    if (Number(q.get("fov")) > 0) cam.fov = Number(q.get("fov"));
    if (q.get("size")) {
      const sel = form.elements.size;
      if (![...sel.options].some((o) => o.value === q.get("size"))) {
        const o = document.createElement("option");
        o.textContent = q.get("size");
        sel.appendChild(o);
      }
      sel.value = q.get("size");
    }
    const fromAddress = q.has("eye") || q.has("dir");
    form.elements.fov.value = String(cam.fov);
    orthonormal();
    drawTf();
    const done = () => { api.ready = true; requestFrame(); };
    if (i.path.length) {
      fetch("api/path?frames=" + Math.max(i.path.length, 4 * i.path.length))
        .then((r) => r.json()).then((p) => {
          path = p.cameras;
          pathRange.max = String(path.length - 1);
          pathRange.disabled = false;
          playBtn.disabled = false;
          if (fromAddress) {
            document.getElementById("pathinfo").textContent = path.length + " cameras";
          } else {
            setPathCamera(0);
          }
          done();
        });
    } else {
      done();
    }
  }).catch((e) => showError("cannot read /api/info: " + e.message));
})();
