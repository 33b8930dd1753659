// The robot view and the player: NAO drawn from the body points of each executed frame, on a
// clock that is the audio element's currentTime whenever there is speech (so sound and motion
// cannot drift apart), else performance.now().
"use strict";
(function () {
  const DATA = JSON.parse(document.getElementById("resinhr-data").textContent);
  const CLIP = DATA.mode === "clip";
  const END = DATA.end;

  function bytes(b64) {
    const bin = atob(b64);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }
  // little-endian int16, as the page's writer packs them, whatever this machine's byte order
  function int16s(b64) {
    const u = bytes(b64);
    const dv = new DataView(u.buffer);
    const out = new Int16Array(u.length >> 1);
    for (let i = 0; i < out.length; i++) out[i] = dv.getInt16(2 * i, true);
    return out;
  }

  // ---- frames ------------------------------------------------------------------------------
  const F = DATA.frames;
  const T = F.t;
  const NP = F.points;
  const MM = int16s(F.mm);
  const I = {};
  F.names.forEach(function (n, i) { I[n] = i; });
  function point(frame, name) {
    const o = (frame * NP + I[name]) * 3;
    return [MM[o] / 1000, MM[o + 1] / 1000, MM[o + 2] / 1000];
  }
  function frameAt(t) {
    // the last frame at or before t
    let lo = 0, hi = T.length - 1;
    if (t <= T[0]) return 0;
    if (t >= T[hi]) return hi;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (T[mid] <= t) lo = mid; else hi = mid;
    }
    return lo;
  }

  // ---- vectors -----------------------------------------------------------------------------
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function add(a, b) { return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]; }
  function mul(a, s) { return [a[0] * s, a[1] * s, a[2] * s]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function norm(a) { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; }
  function mid(a, b) { return mul(add(a, b), 0.5); }

  // ---- camera: an orbit around the robot, z up; the default is a front three-quarter view ---
  const HOME = { az: 0.55, el: 0.2, dist: 1.3, target: [0.0, 0.0, -0.065] };
  const view = { az: HOME.az, el: HOME.el, dist: HOME.dist, target: HOME.target.slice() };
  let cam = null;
  function setupCamera(w, h) {
    const ca = Math.cos(view.az), sa = Math.sin(view.az), ce = Math.cos(view.el), se = Math.sin(view.el);
    const eye = add(view.target, [view.dist * ce * ca, view.dist * ce * sa, view.dist * se]);
    const f = [-ce * ca, -ce * sa, -se];
    const r = [-sa, ca, 0];
    const u = cross(r, f);
    // light from the viewer's upper left, a little above
    const light = norm(add(add(mul(r, -0.45), mul(u, 0.75)), mul(f, -0.6)));
    cam = { eye: eye, f: f, r: r, u: u, cx: w / 2, cy: h * 0.5, focal: Math.min(w * 1.9, h * 1.42), light: light };
  }
  function project(p) {
    const d = sub(p, cam.eye);
    const z = Math.max(dot(d, cam.f), 0.05);
    const s = cam.focal / z;
    return { x: cam.cx + dot(d, cam.r) * s, y: cam.cy - dot(d, cam.u) * s, z: z, s: s };
  }

  // ---- colours: NAO's white shell, grey joints, dark hands, blue eyes ----------------------
  const SHELL = [236, 238, 240], JOINT = [150, 156, 166], DARK = [78, 84, 96], EYE = [70, 195, 255];
  const ACCENT = [64, 140, 220];
  const BG = "#262e3a";
  function rgb(c, k) {
    const f = k === undefined ? 1 : k;
    return "rgb(" + Math.round(Math.min(255, c[0] * f)) + "," + Math.round(Math.min(255, c[1] * f)) + "," +
      Math.round(Math.min(255, c[2] * f)) + ")";
  }

  // ---- primitives, drawn far to near --------------------------------------------------------
  function capsule(list, a, b, r, col, bias) {
    const pa = project(a), pb = project(b);
    list.push({ z: (pa.z + pb.z) / 2 + (bias || 0), draw: function (g) {
      const w = r * (pa.s + pb.s);
      g.lineCap = "round";
      g.strokeStyle = rgb(col, 0.5);
      g.lineWidth = w + 2;
      g.beginPath(); g.moveTo(pa.x, pa.y); g.lineTo(pb.x, pb.y); g.stroke();
      g.strokeStyle = rgb(col, 0.86);
      g.lineWidth = w;
      g.beginPath(); g.moveTo(pa.x, pa.y); g.lineTo(pb.x, pb.y); g.stroke();
      g.strokeStyle = rgb(col, 1.08);
      g.lineWidth = w * 0.45;
      const ox = -w * 0.14, oy = -w * 0.14;
      g.beginPath(); g.moveTo(pa.x + ox, pa.y + oy); g.lineTo(pb.x + ox, pb.y + oy); g.stroke();
    } });
  }
  function sphere(list, c, r, col, bias) {
    const p = project(c);
    list.push({ z: p.z - (bias || 0), draw: function (g) {
      const R = r * p.s;
      const grad = g.createRadialGradient(p.x - R * 0.35, p.y - R * 0.4, R * 0.1, p.x, p.y, R);
      grad.addColorStop(0, rgb(col, 1.1));
      grad.addColorStop(0.7, rgb(col, 0.9));
      grad.addColorStop(1, rgb(col, 0.62));
      g.fillStyle = grad;
      g.beginPath(); g.arc(p.x, p.y, R, 0, 2 * Math.PI); g.fill();
      g.strokeStyle = rgb(col, 0.45);
      g.lineWidth = 1;
      g.stroke();
    } });
  }
  // a box from its centre, three unit axes and half sizes, its +z face scaled by ``top`` (a
  // chest that widens to the shoulders); only the faces turned to the camera are drawn
  function box(list, c, axes, half, col, top) {
    const k = top || [1, 1];
    const corners = [];
    for (let i = 0; i < 8; i++) {
      const sx = i & 1 ? 1 : -1, sy = i & 2 ? 1 : -1, sz = i & 4 ? 1 : -1;
      const fx = sz > 0 ? k[0] : 1, fy = sz > 0 ? k[1] : 1;
      corners.push(add(add(add(c, mul(axes[0], sx * half[0] * fx)), mul(axes[1], sy * half[1] * fy)), mul(axes[2], sz * half[2])));
    }
    const P = corners.map(project);
    const faces = [];
    for (let a = 0; a < 3; a++) {
      for (const s of [-1, 1]) {
        const others = [0, 1, 2].filter(function (j) { return j !== a; }).map(function (j) { return 1 << j; });
        const base = s > 0 ? 1 << a : 0;
        const idx = [base, base | others[0], base | others[0] | others[1], base | others[1]];
        const q = idx.map(function (j) { return corners[j]; });
        const fc = mul(add(add(q[0], q[1]), add(q[2], q[3])), 0.25);
        let n = norm(cross(sub(q[2], q[0]), sub(q[3], q[1])));
        if (dot(n, sub(fc, c)) < 0) n = mul(n, -1);
        if (dot(n, sub(cam.eye, fc)) <= 0) continue;
        faces.push({ idx: idx, shade: 0.62 + 0.45 * Math.max(0, dot(n, cam.light)) });
      }
    }
    const pc = project(c);
    list.push({ z: pc.z, draw: function (g) {
      for (const f of faces) {
        g.fillStyle = rgb(col, f.shade);
        g.strokeStyle = rgb(col, 0.5);
        g.lineWidth = 1;
        g.lineJoin = "round";
        g.beginPath();
        f.idx.forEach(function (j, m) { if (m === 0) g.moveTo(P[j].x, P[j].y); else g.lineTo(P[j].x, P[j].y); });
        g.closePath(); g.fill(); g.stroke();
      }
    } });
  }

  const X = [1, 0, 0], Y = [0, 1, 0], Z = [0, 0, 1];
  function floorAndShadow(g, floor) {
    g.lineWidth = 1;
    g.strokeStyle = "rgba(255,255,255,0.10)";
    const n = 3, step = 0.1;
    for (let i = -n; i <= n; i++) {
      for (const dir of [0, 1]) {
        const a = dir ? [i * step, -n * step, floor] : [-n * step, i * step, floor];
        const b = dir ? [i * step, n * step, floor] : [n * step, i * step, floor];
        const pa = project(a), pb = project(b);
        g.beginPath(); g.moveTo(pa.x, pa.y); g.lineTo(pb.x, pb.y); g.stroke();
      }
    }
    g.fillStyle = "rgba(0,0,0,0.28)";
    g.beginPath();
    for (let k = 0; k <= 32; k++) {
      const a = (k / 32) * 2 * Math.PI;
      const p = project([0.02 + 0.12 * Math.cos(a), 0.15 * Math.sin(a), floor]);
      if (k === 0) g.moveTo(p.x, p.y); else g.lineTo(p.x, p.y);
    }
    g.fill();
  }

  function robotParts(i) {
    const L = [];
    // torso: chest, waist, pelvis (fixed in the torso frame), the chest button
    box(L, [-0.008, 0, 0.058], [X, Y, Z], [0.046, 0.062, 0.047], SHELL, [1.08, 1.22]);
    box(L, [-0.01, 0, -0.018], [X, Y, Z], [0.042, 0.054, 0.03], SHELL);
    box(L, [-0.015, 0, -0.072], [X, Y, Z], [0.04, 0.066, 0.024], JOINT);
    sphere(L, [0.04, 0, 0.064], 0.016, ACCENT, 0.0);
    const head = point(i, "HeadCentre"), le = point(i, "LEye"), re = point(i, "REye");
    const hy = norm(sub(le, re));
    capsule(L, [-0.005, 0, 0.1], point(i, "Neck"), 0.02, DARK, 0.06);  // always behind the head
    sphere(L, head, 0.064, SHELL);
    sphere(L, add(head, mul(hy, 0.06)), 0.025, JOINT);
    sphere(L, sub(head, mul(hy, 0.06)), 0.025, JOINT);
    sphere(L, le, 0.014, EYE, -0.002);
    sphere(L, re, 0.014, EYE, -0.002);
    for (const s of ["L", "R"]) {
      const sh = point(i, s + "Shoulder"), el = point(i, s + "Elbow"), wr = point(i, s + "Wrist"), tip = point(i, s + "HandTip");
      sphere(L, sh, 0.034, JOINT);
      capsule(L, sh, el, 0.027, SHELL);
      sphere(L, el, 0.023, JOINT);
      capsule(L, el, wr, 0.025, SHELL);
      capsule(L, wr, tip, 0.019, DARK);
      const hip = point(i, s + "Hip"), knee = point(i, s + "Knee"), ank = point(i, s + "Ankle");
      sphere(L, hip, 0.03, JOINT);
      capsule(L, hip, knee, 0.037, SHELL);
      sphere(L, knee, 0.028, JOINT);
      capsule(L, knee, ank, 0.033, SHELL);
      sphere(L, ank, 0.025, JOINT);
      const toe = point(i, s + "Toe"), heel = point(i, s + "Heel"), sole = point(i, s + "Sole");
      const fx = norm(sub(toe, heel)), fz = norm(sub(ank, sole)), fy = norm(cross(fz, fx));
      const len = Math.hypot(toe[0] - heel[0], toe[1] - heel[1], toe[2] - heel[2]);
      box(L, add(mid(toe, heel), mul(fz, 0.02)), [fx, fy, fz], [len / 2, 0.046, 0.02], SHELL, [0.92, 0.9]);
    }
    return L;
  }

  // ---- drawing --------------------------------------------------------------------------------
  const canvas = document.getElementById("robot");
  const g = canvas.getContext("2d");
  let drawn = -1, dirty = true;
  function fit() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(160, Math.round(canvas.clientWidth * dpr));
    const h = Math.max(160, Math.round(canvas.clientHeight * dpr));
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; dirty = true; }
  }
  function draw(i) {
    fit();
    setupCamera(canvas.width, canvas.height);
    g.save();  // every frame from the same context state, so that one view always looks the same
    g.fillStyle = BG;
    g.fillRect(0, 0, canvas.width, canvas.height);
    floorAndShadow(g, F.floor);
    const parts = robotParts(i);
    parts.sort(function (a, b) { return b.z - a.z; });
    for (const p of parts) p.draw(g);
    g.restore();
    drawn = i;
    dirty = false;
  }

  // ---- the clock ------------------------------------------------------------------------------
  const audio = document.getElementById("resinhr-audio");
  let playing = false;
  let tail = false; // past the audio's end while the motion goes on: the clock takes over
  let offset = 0, since = 0;
  function now() { return performance.now() / 1000; }
  function audioEnd() { return audio && isFinite(audio.duration) ? audio.duration : END; }
  function time() {
    if (audio && !tail) return Math.min(audio.currentTime, END);
    return Math.min(playing ? offset + now() - since : offset, END);
  }
  function seek(t) {
    t = Math.max(0, Math.min(END, t));
    if (audio && t < audioEnd() - 1e-3) {
      tail = false;
      audio.currentTime = t;
    } else {
      if (audio) { tail = true; audio.pause(); }
      offset = t; since = now();
    }
    dirty = true;
  }
  function play() {
    if (time() >= END - 1e-3) seek(0);
    playing = true;
    if (audio && !tail) {
      const p = audio.play();
      if (p && p.catch) p.catch(function () { playing = false; updateButton(); });
    } else {
      since = now();
    }
    updateButton();
  }
  function pause() {
    if (audio && !tail) audio.pause();
    else offset = time();
    playing = false;
    updateButton();
    // the robot shows the paused instant at once, not one animation frame later
    const i = frameAt(time());
    if (i !== drawn) draw(i);
  }
  if (audio) {
    audio.addEventListener("ended", function () {
      if (playing && audioEnd() < END - 0.02) { tail = true; offset = audioEnd(); since = now(); }
      else { playing = false; updateButton(); }
    });
  }

  const button = document.getElementById("play");
  function updateButton() {
    if (!button) return;
    button.textContent = playing ? "❚❚" : "▶";
    button.setAttribute("aria-label", playing ? "Pause" : "Play");
    button.classList.toggle("playing", playing);
  }
  if (button) button.addEventListener("click", function () { if (playing) pause(); else play(); });
  document.addEventListener("keydown", function (e) {
    const tag = (e.target && e.target.tagName) || "";
    if (e.code === "Space" && tag !== "INPUT" && tag !== "BUTTON" && tag !== "SUMMARY") {
      e.preventDefault();
      if (playing) pause(); else play();
    }
  });

  // ---- rotating the view ----------------------------------------------------------------------
  if (!CLIP) {
    let drag = null;
    canvas.addEventListener("pointerdown", function (e) {
      drag = { x: e.clientX, y: e.clientY };
      canvas.setPointerCapture(e.pointerId);
    });
    canvas.addEventListener("pointermove", function (e) {
      if (!drag) return;
      view.az -= (e.clientX - drag.x) * 0.01;
      view.el = Math.max(-0.35, Math.min(1.45, view.el + (e.clientY - drag.y) * 0.01));
      drag = { x: e.clientX, y: e.clientY };
      dirty = true;
    });
    const stop = function () { drag = null; };
    canvas.addEventListener("pointerup", stop);
    canvas.addEventListener("pointercancel", stop);
    canvas.addEventListener("wheel", function (e) {
      e.preventDefault();
      view.dist = Math.max(0.6, Math.min(3.5, view.dist * Math.exp(e.deltaY * 0.001)));
      dirty = true;
    }, { passive: false });
    canvas.addEventListener("dblclick", resetView);
    const reset = document.getElementById("reset-view");
    if (reset) reset.addEventListener("click", resetView);
  }
  function resetView() {
    view.az = HOME.az; view.el = HOME.el; view.dist = HOME.dist; view.target = HOME.target.slice();
    dirty = true;
  }

  // ---- the loop: every animation frame reads the clock and redraws what changed --------------
  const listeners = [];
  let lastT = -1;
  function tick() {
    const t = time();
    if (playing && t >= END - 1e-4) pause();
    const i = frameAt(t);
    if (i !== drawn || dirty) draw(i);
    if (t !== lastT) {
      lastT = t;
      for (const fn of listeners) fn(t);
    }
    requestAnimationFrame(tick);
  }
  window.addEventListener("resize", function () { dirty = true; });
  updateButton();
  draw(0);
  requestAnimationFrame(tick);

  window.resinhrReport = {
    data: DATA,
    end: END,
    int16s: int16s,
    time: time,
    seek: seek,
    play: play,
    pause: pause,
    playing: function () { return playing; },
    frameIndex: function () { return drawn; },
    frameCount: T.length,
    frameTime: function (i) { return T[i]; },
    onTime: function (fn) { listeners.push(fn); fn(time()); },
    view: view,
    resetView: resetView,
    redraw: function () { draw(frameAt(time())); },
  };
})();
