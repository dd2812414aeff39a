// The live page of a real-time run: one EventSource on /events, four uPlot charts,
// the stop button. It keeps its data in window.monitor (read by the tests).
"use strict";
(function () {
  const token = document.querySelector('meta[name="monitor-token"]').content;
  const $ = (id) => document.getElementById(id);
  const state = {
    layout: null,
    current: { trial: null, points: [] },   // [time in trial, reference, position, velocity, stimulation, pulse width]
    previous: null,
    bars: [],
    status: null,
    end: null,
    received: 0,      // points received on this page
    lost: 0,          // messages this page lost (a slow connection)
    draws: 0,
    stopRequested: null,
  };
  window.monitor = state;

  const mm = (x) => (x === null || x === undefined ? null : x * 1000);
  const charts = {};

  function size(el) {
    const w = Math.max(280, el.clientWidth || 400);
    return { width: w, height: Math.round(Math.min(300, Math.max(200, w * 0.45))) };
  }

  function makeCharts() {
    const L = state.layout;
    const axis = (label) => ({ label, labelSize: 16, size: 50 });
    const time = { label: "time in trial (s)", labelSize: 16 };
    const mk = (id, series, axes, scales, extra) => {
      const el = $(id);
      const opts = Object.assign({ ...size(el), series, axes, scales: scales || { x: { time: false } }, legend: { live: false } }, extra || {});
      charts[id] = new uPlot(opts, series.map(() => []), el);
    };
    mk("position", [
      {},
      { label: "reference", stroke: "#222", dash: [6, 4], width: 1.5 },
      { label: "this trial", stroke: "#1565c0", width: 2 },
      { label: "previous trial", stroke: "#90a4ae", width: 1.5 },
    ], [time, axis("mm")]);
    const stim = [{}, { label: "stimulation", stroke: "#c62828", width: 2, scale: "y" }];
    const axes = [time, axis("stimulation")];
    const scales = { x: { time: false }, y: {} };
    if (L.pulseWidth) {
      stim.push({ label: "pulse width sent (us)", stroke: "#ef6c00", width: 1.5, scale: "us" });
      axes.push({ scale: "us", side: 1, label: "us", labelSize: 16, size: 50, grid: { show: false } });
      scales.us = {};
      $("pulse-unit").textContent = "and the pulse width the device was sent";
    }
    mk("stimulation", stim, axes, scales);
    mk("velocity", [
      {},
      { label: "velocity", stroke: "#2e7d32", width: 2 },
      { label: "+limit", stroke: "#c62828", dash: [4, 4], width: 1 },
      { label: "-limit", stroke: "#c62828", dash: [4, 4], width: 1 },
    ], [time, axis("mm/s")]);
    mk("bars", [
      {},
      { label: "RMSE (mm)", stroke: "#1565c0", fill: "rgba(21,101,192,0.35)", width: 1, paths: uPlot.paths.bars({ size: [0.6, 60] }), points: { show: false } },
    ], [{ label: "trial", labelSize: 16, incrs: [1, 2, 5, 10, 20, 50] }, axis("mm")], { x: { time: false, range: (u, lo, hi) => [lo - 0.6, hi + 0.6] }, y: { range: (u, lo, hi) => [0, Math.max(hi * 1.1, 1)] } });
    window.addEventListener("resize", () => {
      for (const id in charts) charts[id].setSize(size($(id)));
    });
  }

  let pending = false;
  function redraw() {
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => { pending = false; draw(); });
  }

  function draw() {
    if (!state.layout) return;
    const cur = state.current.points;
    const prev = state.previous ? state.previous.points : [];
    const n = Math.max(cur.length, prev.length);
    const x = new Array(n), ref = new Array(n), y = new Array(n), yp = new Array(n);
    const st = new Array(n), pw = new Array(n), v = new Array(n), vl = new Array(n), vln = new Array(n);
    const limit = state.status && state.status.velocityLimit ? state.status.velocityLimit * 1000 : null;
    for (let i = 0; i < n; i++) {
      const c = cur[i], p = prev[i];
      x[i] = c ? c[0] : p[0];
      ref[i] = c ? mm(c[1]) : mm(p[1]);
      y[i] = c ? mm(c[2]) : null;
      yp[i] = p ? mm(p[2]) : null;
      v[i] = c ? mm(c[3]) : null;
      st[i] = c ? c[4] : null;
      pw[i] = c ? c[5] : null;
      vl[i] = limit; vln[i] = limit === null ? null : -limit;
    }
    charts.position.setData([x, ref, y, yp]);
    charts.stimulation.setData(state.layout.pulseWidth ? [x, st, pw] : [x, st]);
    charts.velocity.setData([x, v, vl, vln]);
    charts.bars.setData([state.bars.map((b) => b.trial), state.bars.map((b) => b.rmse * 1000)]);
    state.draws++;
    facts();
  }

  function words(value) {
    const L = state.layout;
    if (value === null || value === undefined || !L.deviceStates) return "";
    const found = L.deviceStates.find((s) => s[0] === value);
    return found ? found[1] : "state " + value;
  }

  function facts() {
    const s = state.status, L = state.layout;
    if (!s || !L) return;
    const trials = L.trials ? " of " + L.trials : "";
    $("trial").textContent = s.trial === null ? "before the first point" : "trial " + (s.trial + 1) + trials;
    const left = Math.max(0, (s.points - s.point - 1) * L.step);
    $("left").textContent = "· " + Math.floor(left / 60) + " min " + Math.round(left % 60) + " s left";
    if (L.deviceState && s.deviceState !== null) {
      // after the run's end no point comes: the state is the last one the run read
      $("device").textContent = state.end ? "· the stimulator's last state read: " + words(s.deviceState) :
        "· stimulator: " + words(s.deviceState);
    } else {
      $("device").textContent = "";
    }
    $("limit-note").textContent = !L.velocityLimit ? "(the run has no velocity limit)" :
      (s.velocityLimit ? "" : "(not identified yet)");
    const us = (x) => (x * 1e6).toFixed(0) + " us";
    $("timing").textContent = "lateness p99 " + us(s.latenessP99) + ", max " + us(s.latenessMax) + "; overruns " + s.overruns + "; pages open " + s.streams;
    const lostAtLoop = s.lostAtTheLoop || 0;
    if (state.lost > 0 || lostAtLoop > 0) {
      $("lost").hidden = false;
      $("lost").textContent = (state.lost > 0 ? "this page missed " + state.lost + " updates (a slow connection); " : "") +
        (lostAtLoop > 0 ? lostAtLoop + " points were not shown (the monitor fell behind); " : "") + "the run and its record are not affected";
    }
    const last = state.bars[state.bars.length - 1];
    if (last) {
      const parts = Object.entries(last.atTrialEnd || {}).map(([k, v]) => k.split(".").pop() + " " + (v === null ? "-" : Number(v).toPrecision(4)));
      $("identified").textContent = "trial " + last.trial + ": RMSE " + (last.rmse * 1000).toFixed(3) + " mm" +
        (last.peakVelocity !== null && last.peakVelocity !== undefined ? ", peak velocity " + (last.peakVelocity * 1000).toFixed(1) + " mm/s" : "") +
        (parts.length ? "; " + parts.join(", ") : "");
    }
    if (state.end) {
      $("state").textContent = state.end.how === "completed" ? "finished" : state.end.words;
      $("state").className = "state " + state.end.how;
      $("stop").disabled = true;
      $("stop").textContent = state.end.how === "completed" ? "finished" : "stopped";
    } else {
      $("state").textContent = "running";
      $("state").className = "state running";
    }
  }

  function onMessage(event) {
    const m = JSON.parse(event.data);
    if (m.type === "snapshot") {
      const first = !state.layout;
      state.layout = m.layout;
      if (m.layout.system) $("title").textContent = m.layout.system;
      state.current = m.current;
      state.previous = m.previous;
      state.bars = m.bars;
      state.status = m.status;
      state.end = m.end;
      if (first) makeCharts();
    } else if (m.type === "points") {
      for (const p of m.points) {
        // [trial, time, time in trial, reference, position, velocity, stimulation, pulse width, limit, device state]
        if (p[0] !== state.current.trial) {
          if (state.current.points.length) state.previous = state.current;
          state.current = { trial: p[0], points: [] };
        }
        state.current.points.push([p[2], p[3], p[4], p[5], p[6], p[7]]);
        state.received++;
      }
      state.status = m.status;
    } else if (m.type === "trial") {
      state.bars.push(m.bar);
    } else if (m.type === "lost") {
      state.lost = m.total;
    } else if (m.type === "end") {
      state.end = { how: m.how, words: m.words };
      state.status = m.status;
    }
    redraw();
  }

  const source = new EventSource("/events?token=" + encodeURIComponent(token));
  source.onmessage = onMessage;
  source.onerror = () => {
    if (!state.end) {
      $("state").textContent = "connection lost; retrying";
      $("state").className = "state failed";
    }
  };

  $("stop").addEventListener("click", () => {
    state.stopRequested = performance.timeOrigin + performance.now();
    $("stop").textContent = "stopping";
    fetch("/stop?token=" + encodeURIComponent(token), { method: "POST", cache: "no-store" })
      .catch(() => { $("stop").textContent = "STOP (retry)"; });
  });
})();
