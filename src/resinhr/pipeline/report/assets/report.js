// The report's timeline strip (segments, words, gesture strokes and their anchor words) and the
// joint plots (angle, velocity, acceleration; planned dashed, executed solid), each with a
// playhead on the player's clock; clicking either seeks. Text from the turn is only ever drawn
// on a canvas or set as textContent.
"use strict";
(function () {
  const R = window.resinhrReport;
  const D = R.data;
  const END = R.end;
  const TL = D.timeline, CV = D.curves;
  const EMO = { NEUTRAL: "#9aa3ad", HAPPY: "#f2c14e", SAD: "#5b8def", ANGRY: "#e5534b", FEARFUL: "#9b72cf",
    DISGUSTED: "#57ab5a", SURPRISED: "#f0883e", UNKNOWN: "#c8ccd1" };
  const PALETTE = ["#2f81f7", "#e3892b", "#2da44e", "#cf222e", "#8250df", "#1b9aaa", "#d6409f", "#8c8c1e"];
  const FONT = "12px system-ui, -apple-system, 'Segoe UI', sans-serif";

  function hidpi(canvas, cssH) {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(200, canvas.clientWidth);
    canvas.style.height = cssH + "px";
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(cssH * dpr);
    const g = canvas.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    return { g: g, w: w, h: cssH, dpr: dpr };
  }
  function niceTicks(lo, hi, n) {
    const span = Math.max(hi - lo, 1e-9);
    const raw = span / n;
    const mag = Math.pow(10, Math.floor(Math.log10(raw)));
    const r = raw / mag;
    const step = (r < 1.5 ? 1 : r < 3 ? 2 : r < 7 ? 5 : 10) * mag;
    const out = [];
    for (let v = Math.ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-6; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
    return { ticks: out, digits: Math.max(0, -Math.floor(Math.log10(step) + 1e-9)) };
  }
  function lastAtOrBefore(ts, t) {
    let lo = 0, hi = ts.length - 1;
    if (hi < 0) return -1;
    if (t < ts[0]) return 0;
    if (t >= ts[hi]) return hi;
    while (hi - lo > 1) { const m = (lo + hi) >> 1; if (ts[m] <= t) lo = m; else hi = m; }
    return lo;
  }
  function ellipsize(g, text, width) {
    if (g.measureText(text).width <= width) return text;
    let lo = 0, hi = text.length;
    while (lo < hi) {
      const m = (lo + hi + 1) >> 1;
      if (g.measureText(text.slice(0, m) + "…").width <= width) lo = m; else hi = m - 1;
    }
    return lo > 0 ? text.slice(0, lo) + "…" : "";
  }

  // ---- timeline strip ---------------------------------------------------------------------
  const tl = document.getElementById("timeline");
  const tip = document.getElementById("tip");
  const TLH = 124, LEFT = 74, RIGHT = 14;
  const ROW = { axis: 14, seg: [20, 46], word: [54, 78], stroke: [88, 118] };
  let tlState = null;
  function tx(t, w) { return LEFT + (t / END) * (w - LEFT - RIGHT); }
  function tOf(x, w) { return ((x - LEFT) / (w - LEFT - RIGHT)) * END; }

  function drawTimelineStatic() {
    const s = hidpi(tl, TLH);
    const off = document.createElement("canvas");
    off.width = tl.width; off.height = tl.height;
    const g = off.getContext("2d");
    g.setTransform(s.dpr, 0, 0, s.dpr, 0, 0);
    const w = s.w;
    g.fillStyle = "#ffffff"; g.fillRect(0, 0, w, TLH);
    g.font = FONT; g.textBaseline = "middle";
    // row labels
    g.fillStyle = "#57606a";
    g.fillText("segments", 6, (ROW.seg[0] + ROW.seg[1]) / 2);
    g.fillText("words", 6, (ROW.word[0] + ROW.word[1]) / 2);
    g.fillText("strokes", 6, (ROW.stroke[0] + ROW.stroke[1]) / 2);
    // time axis
    const tk = niceTicks(0, END, Math.max(2, Math.floor((w - LEFT) / 80)));
    g.strokeStyle = "#d0d7de"; g.lineWidth = 1;
    g.fillStyle = "#57606a"; g.textAlign = "center";
    for (const v of tk.ticks) {
      const x = tx(v, w);
      g.beginPath(); g.moveTo(x, ROW.axis + 2); g.lineTo(x, TLH); g.stroke();
      g.fillText(v.toFixed(tk.digits) + " s", x, 7);
    }
    // segments: the spoken part solid, the motion running past it lighter
    for (const seg of TL.segments) {
      const col = EMO[seg.emotion] || EMO.UNKNOWN;
      const x0 = tx(seg.start, w), x1 = tx(seg.speech_end, w), x2 = tx(seg.end, w);
      g.globalAlpha = 0.35; g.fillStyle = col; g.fillRect(x1, ROW.seg[0], Math.max(0, x2 - x1), ROW.seg[1] - ROW.seg[0]);
      g.globalAlpha = 0.9; g.fillRect(x0, ROW.seg[0], Math.max(1, x1 - x0), ROW.seg[1] - ROW.seg[0]);
      g.globalAlpha = 1;
      g.strokeStyle = "#ffffff"; g.strokeRect(x0 + 0.5, ROW.seg[0] + 0.5, Math.max(1, x2 - x0) - 1, ROW.seg[1] - ROW.seg[0] - 1);
      g.fillStyle = "#1f2328"; g.textAlign = "left";
      const label = "#" + seg.index + " " + seg.emotion + " · " + seg.text;
      g.fillText(ellipsize(g, label, x2 - x0 - 8), x0 + 4, (ROW.seg[0] + ROW.seg[1]) / 2);
    }
    // words; anchor words outlined
    const anchored = new Set(TL.strokes.map(function (s) { return s.word; }));
    const wordX = {};
    for (const wd of TL.words) {
      const x0 = tx(wd.start, w), x1 = Math.max(x0 + 2, tx(wd.end, w));
      wordX[wd.index] = (x0 + x1) / 2;
      g.fillStyle = anchored.has(wd.index) ? "#ddf4ff" : "#f6f8fa";
      g.fillRect(x0, ROW.word[0], x1 - x0, ROW.word[1] - ROW.word[0]);
      g.strokeStyle = anchored.has(wd.index) ? "#0969da" : "#afb8c1";
      g.lineWidth = anchored.has(wd.index) ? 1.5 : 1;
      g.strokeRect(x0 + 0.5, ROW.word[0] + 0.5, x1 - x0 - 1, ROW.word[1] - ROW.word[0] - 1);
      g.fillStyle = "#1f2328"; g.textAlign = "center";
      const text = ellipsize(g, wd.text, x1 - x0 - 2);
      if (text) g.fillText(text, (x0 + x1) / 2, (ROW.word[0] + ROW.word[1]) / 2);
    }
    // strokes: ▲ where the plan puts the stroke, ● where the robot reached it, a line to the word
    const my = ROW.stroke[0] + 10;
    const xs = TL.strokes.map(function (st) { return tx(st.time, w); }).sort(function (a, b) { return a - b; });
    for (const st of TL.strokes) {
      const x = tx(st.time, w);
      // the anchor word beside its stroke, as far as the next stroke leaves room
      const next = xs.find(function (v) { return v > x + 0.5; });
      const room = (next === undefined ? w - RIGHT : next - 8) - (x + 9);
      g.fillStyle = "#0969da"; g.textAlign = "left";
      const label = ellipsize(g, st.word_text, room);
      if (label) g.fillText(label, x + 9, my + 1);
      if (st.word !== null && wordX[st.word] !== undefined) {
        g.strokeStyle = "#0969da"; g.setLineDash([3, 3]); g.lineWidth = 1;
        g.beginPath(); g.moveTo(x, my - 6); g.lineTo(wordX[st.word], ROW.word[1]); g.stroke();
        g.setLineDash([]);
      }
      g.fillStyle = "#0969da";
      g.beginPath(); g.moveTo(x, my - 7); g.lineTo(x - 6, my + 4); g.lineTo(x + 6, my + 4); g.closePath(); g.fill();
      if (st.executed !== null) {
        const xe = tx(st.executed, w);
        g.fillStyle = "#bf3989";
        g.beginPath(); g.arc(xe, my + 12, 3.5, 0, 2 * Math.PI); g.fill();
      }
    }
    tlState = { off: off, w: w, dpr: s.dpr, wordX: wordX };
  }
  function drawTimeline(t) {
    if (!tlState) return;
    const g = tl.getContext("2d");
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.drawImage(tlState.off, 0, 0);
    g.setTransform(tlState.dpr, 0, 0, tlState.dpr, 0, 0);
    const x = tx(t, tlState.w);
    g.strokeStyle = "#cf222e"; g.lineWidth = 2;
    g.beginPath(); g.moveTo(x, ROW.axis); g.lineTo(x, TLH); g.stroke();
  }
  function describe(x, y, w) {
    const t = tOf(x, w);
    if (y >= ROW.seg[0] && y <= ROW.seg[1]) {
      const s = TL.segments.find(function (s) { return t >= s.start && t <= s.end; });
      if (s) {
        return "segment " + s.index + " · " + s.emotion + " (valence " + s.valence + ", arousal " + s.arousal + ")\n" +
          s.text + "\ngesture: " + s.gesture + (s.gestures.length ? " (" + s.gestures.join(", ") + ")" : "");
      }
    } else if (y >= ROW.word[0] && y <= ROW.word[1]) {
      const wd = TL.words.find(function (wd) { return t >= wd.start && t <= wd.end; });
      if (wd) return "“" + wd.text + "” " + wd.start.toFixed(3) + "–" + wd.end.toFixed(3) + " s";
    } else if (y >= ROW.stroke[0]) {
      let best = null, bd = 8;
      for (const st of TL.strokes) {
        const d = Math.abs(tx(st.time, w) - x);
        if (d < bd) { bd = d; best = st; }
      }
      if (best) {
        return "stroke on “" + best.word_text + "”: planned " + best.time.toFixed(3) + " s" +
          (best.executed !== null ? ", executed " + best.executed.toFixed(3) + " s" : "") +
          (best.speech_time !== null ? ", word spoken " + best.speech_time.toFixed(3) + " s" : "");
      }
    }
    return "";
  }
  function seekable(el, toTime) {
    let down = false;
    el.addEventListener("pointerdown", function (e) { down = true; el.setPointerCapture(e.pointerId); R.seek(toTime(e)); });
    el.addEventListener("pointermove", function (e) { if (down) R.seek(toTime(e)); });
    el.addEventListener("pointerup", function () { down = false; });
    el.addEventListener("pointercancel", function () { down = false; });
  }
  seekable(tl, function (e) { const r = tl.getBoundingClientRect(); return tOf(e.clientX - r.left, r.width); });
  tl.addEventListener("mousemove", function (e) {
    const r = tl.getBoundingClientRect();
    const text = describe(e.clientX - r.left, e.clientY - r.top, r.width);
    tip.textContent = text;
    tip.hidden = !text;
    tip.style.left = (e.clientX + 12) + "px";
    tip.style.top = (e.clientY + 12) + "px";
  });
  tl.addEventListener("mouseleave", function () { tip.hidden = true; });

  // ---- curves -------------------------------------------------------------------------------
  const cache = {};
  function series(which, joint, q) {
    const key = which + "|" + joint + "|" + q;
    if (cache[key]) return cache[key];
    const enc = CV[which].joints[joint][q];
    const n = CV[which].t.length;
    const out = new Float64Array(n);
    if ("c" in enc) {
      out.fill(enc.c);
    } else {
      const ints = R.int16s(enc.d);
      for (let i = 0; i < n; i++) out[i] = enc.o + (ints[i] + 32500) * enc.s;
    }
    cache[key] = out;
    return out;
  }
  function medianStep(ts) {
    const d = [];
    for (let i = 1; i < ts.length; i++) d.push(ts[i] - ts[i - 1]);
    d.sort(function (a, b) { return a - b; });
    return d.length ? d[d.length >> 1] : 0.02;
  }
  const GAP = { planned: 3 * medianStep(CV.planned.t), executed: 3 * medianStep(CV.executed.t) };

  const plotsEl = document.getElementById("plots");
  const PH = 150, PL = LEFT, PR = RIGHT, PT = 20, PB = 22;  // the timeline's margins: one time axis
  const plots = CV.quantities.map(function (q) {
    const c = document.createElement("canvas");
    c.className = "plot";
    c.dataset.quantity = q;
    plotsEl.appendChild(c);
    return { q: q, canvas: c, off: null, w: 0, dpr: 1, y: null };
  });
  let selected = CV.defaults.slice();

  function px(t, w) { return PL + (t / END) * (w - PL - PR); }
  function drawPlotStatic(p) {
    const s = hidpi(p.canvas, PH);
    const off = document.createElement("canvas");
    off.width = p.canvas.width; off.height = p.canvas.height;
    const g = off.getContext("2d");
    g.setTransform(s.dpr, 0, 0, s.dpr, 0, 0);
    const w = s.w;
    g.fillStyle = "#ffffff"; g.fillRect(0, 0, w, PH);
    // segment bands
    TL.segments.forEach(function (seg, k) {
      g.fillStyle = k % 2 ? "#f3f5f8" : "#fafbfc";
      g.fillRect(px(seg.start, w), PT, px(seg.end, w) - px(seg.start, w), PH - PT - PB);
    });
    let lo = Infinity, hi = -Infinity;
    for (const j of selected) {
      for (const which of ["planned", "executed"]) {
        const v = series(which, j, p.q);
        for (let i = 0; i < v.length; i++) { if (v[i] < lo) lo = v[i]; if (v[i] > hi) hi = v[i]; }
      }
    }
    if (!isFinite(lo)) { lo = -1; hi = 1; }
    const pad = Math.max((hi - lo) * 0.08, p.q === "angle" ? 0.05 : 0.5);
    lo -= pad; hi += pad;
    const H = PH - PT - PB;
    const y = function (v) { return PT + (1 - (v - lo) / (hi - lo)) * H; };
    g.font = FONT; g.textBaseline = "middle";
    const yt = niceTicks(lo, hi, 4);
    g.strokeStyle = "#e6e9ed"; g.lineWidth = 1; g.fillStyle = "#57606a"; g.textAlign = "right";
    for (const v of yt.ticks) {
      g.beginPath(); g.moveTo(PL, y(v)); g.lineTo(w - PR, y(v)); g.stroke();
      g.fillText(v.toFixed(yt.digits), PL - 6, y(v));
    }
    const xt = niceTicks(0, END, Math.max(2, Math.floor((w - PL) / 80)));
    g.textAlign = "center";
    for (const v of xt.ticks) {
      g.beginPath(); g.moveTo(px(v, w), PT); g.lineTo(px(v, w), PH - PB); g.stroke();
      g.fillText(v.toFixed(xt.digits), px(v, w), PH - PB + 11);
    }
    g.strokeStyle = "#8c959f"; g.strokeRect(PL + 0.5, PT + 0.5, w - PL - PR - 1, H - 1);
    g.textAlign = "left"; g.fillStyle = "#1f2328";
    g.font = "bold " + FONT;
    g.fillText(p.q + " (" + CV.units[p.q] + ")", PL, 9);
    g.save();
    g.beginPath(); g.rect(PL, PT, w - PL - PR, H); g.clip();
    selected.forEach(function (j, k) {
      const col = PALETTE[k % PALETTE.length];
      for (const which of ["planned", "executed"]) {
        const ts = CV[which].t, v = series(which, j, p.q);
        g.strokeStyle = col;
        g.lineWidth = which === "planned" ? 1.4 : 1.8;
        g.setLineDash(which === "planned" ? [6, 4] : []);
        g.globalAlpha = which === "planned" ? 0.8 : 1;
        g.beginPath();
        for (let i = 0; i < ts.length; i++) {
          const X = px(ts[i], w), Y = y(v[i]);
          if (i === 0 || ts[i] - ts[i - 1] > GAP[which]) g.moveTo(X, Y); else g.lineTo(X, Y);
        }
        g.stroke();
      }
    });
    g.restore();
    g.setLineDash([]); g.globalAlpha = 1;
    p.off = off; p.w = w; p.dpr = s.dpr; p.y = y;
  }
  function drawPlot(p, t) {
    if (!p.off) return;
    const g = p.canvas.getContext("2d");
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.drawImage(p.off, 0, 0);
    g.setTransform(p.dpr, 0, 0, p.dpr, 0, 0);
    const x = px(t, p.w);
    g.strokeStyle = "#cf222e"; g.lineWidth = 1.5;
    g.beginPath(); g.moveTo(x, PT); g.lineTo(x, PH - PB); g.stroke();
    const ts = CV.executed.t;
    const i = lastAtOrBefore(ts, t);
    if (i < 0) return;
    selected.forEach(function (j, k) {
      const v = series("executed", j, p.q)[i];
      g.fillStyle = PALETTE[k % PALETTE.length];
      g.beginPath(); g.arc(px(ts[i], p.w), p.y(v), 3.5, 0, 2 * Math.PI); g.fill();
    });
  }
  plots.forEach(function (p) {
    seekable(p.canvas, function (e) {
      const r = p.canvas.getBoundingClientRect();
      return ((e.clientX - r.left - PL) / (r.width - PL - PR)) * END;
    });
  });

  // ---- joint selector and legend -------------------------------------------------------------
  const GROUPS = [
    ["head", /^Head/], ["left arm", /^L(Shoulder|Elbow|Wrist|Hand)/], ["right arm", /^R(Shoulder|Elbow|Wrist|Hand)/],
    ["left leg", /^L(Hip|Knee|Ankle)/], ["right leg", /^R(Hip|Knee|Ankle)/],
  ];
  const jointsEl = document.getElementById("joints");
  const legend = document.getElementById("legend");
  const boxes = {};
  for (const [label, re] of GROUPS) {
    const names = CV.names.filter(function (n) { return re.test(n); });
    if (!names.length) continue;
    const fs = document.createElement("fieldset");
    const lg = document.createElement("legend");
    lg.textContent = label;
    fs.appendChild(lg);
    for (const n of names) {
      const l = document.createElement("label");
      const cb = document.createElement("input");
      cb.type = "checkbox";
      cb.value = n;
      cb.checked = selected.indexOf(n) >= 0;
      cb.addEventListener("change", function () {
        if (cb.checked) { if (selected.indexOf(n) < 0) selected.push(n); }
        else selected = selected.filter(function (x) { return x !== n; });
        rebuild();
      });
      boxes[n] = cb;
      l.appendChild(cb);
      l.appendChild(document.createTextNode(" " + n));
      fs.appendChild(l);
    }
    jointsEl.appendChild(fs);
  }
  function drawLegend() {
    legend.textContent = "";
    selected.forEach(function (j, k) {
      const item = document.createElement("span");
      item.className = "item";
      const sw = document.createElement("i");
      sw.style.background = PALETTE[k % PALETTE.length];
      item.appendChild(sw);
      item.appendChild(document.createTextNode(j));
      legend.appendChild(item);
    });
    const key = document.createElement("span");
    key.className = "key";
    key.textContent = "solid: executed · dashed: planned";
    legend.appendChild(key);
  }

  function rebuild() {
    drawTimelineStatic();
    plots.forEach(drawPlotStatic);
    drawLegend();
    const t = R.time();
    drawTimeline(t);
    plots.forEach(function (p) { drawPlot(p, t); });
  }
  let pending = 0;
  window.addEventListener("resize", function () {
    clearTimeout(pending);
    pending = setTimeout(rebuild, 80);
  });
  rebuild();
  R.onTime(function (t) {
    drawTimeline(t);
    plots.forEach(function (p) { drawPlot(p, t); });
  });

  // the scrubber and the clock readout
  const scrub = document.getElementById("scrub");
  const clock = document.getElementById("clock");
  let scrubbing = false;
  scrub.max = String(END);
  scrub.addEventListener("input", function () { scrubbing = true; R.seek(parseFloat(scrub.value)); });
  scrub.addEventListener("change", function () { scrubbing = false; });
  R.onTime(function (t) {
    if (!scrubbing) scrub.value = String(t);
    clock.textContent = t.toFixed(2) + " / " + END.toFixed(2) + " s";
  });

  R.selectJoints = function (names) {
    selected = names.filter(function (n) { return CV.names.indexOf(n) >= 0; });
    for (const n in boxes) boxes[n].checked = selected.indexOf(n) >= 0;
    rebuild();
  };
  R.selectedJoints = function () { return selected.slice(); };
})();
