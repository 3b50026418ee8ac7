// The interactive 3-D view of a plan written by `stlc render --html`. Plain JavaScript on a
// 2-D canvas (no WebGL, no libraries, no network): a perspective camera that orbits the world's
// centre, regions as translucent polyhedra drawn back to front, each drone's trail up to the
// time on the slider. The scene is the JSON in <script id="scene">.
(function () {
  "use strict";
  const scene = JSON.parse(document.getElementById("scene").textContent);
  const canvas = document.getElementById("view");
  const ctx = canvas.getContext("2d");
  const slider = document.getElementById("time");
  const play = document.getElementById("play");
  const clock = document.getElementById("clock");
  const DRONE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#d62728"];
  const ROLE = { avoided: [220, 60, 60], reached: [60, 170, 90], other: [90, 120, 200] };
  const w = scene.world;
  const centre = [0, 1, 2].map((a) => (w.lo[a] + w.hi[a]) / 2);
  const size = Math.max(...[0, 1, 2].map((a) => w.hi[a] - w.lo[a]));
  const cam = { azimuth: -0.9, elevation: 0.55, distance: 2.0 * size };
  const last = scene.drones.length ? scene.drones[0].path.length - 1 : 0;
  let index = 0;
  let playing = false;
  let lastFrame = null;

  slider.max = String(last);
  slider.step = "1";

  function resize() {
    const r = canvas.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    canvas.width = Math.max(1, Math.round(r.width * dpr));
    canvas.height = Math.max(1, Math.round(r.height * dpr));
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  }

  // World point → [screen x, screen y, depth]; the camera looks at the centre.
  function project(p) {
    const ca = Math.cos(cam.azimuth), sa = Math.sin(cam.azimuth);
    const ce = Math.cos(cam.elevation), se = Math.sin(cam.elevation);
    const d = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
    const x = ca * d[0] + sa * d[1];
    const y0 = -sa * d[0] + ca * d[1];
    const y = ce * y0 + se * d[2];
    const z = -se * y0 + ce * d[2];
    const depth = cam.distance - y;
    const r = canvas.getBoundingClientRect();
    const f = Math.min(r.width, r.height) * 1.0;
    const s = f / Math.max(depth, 1e-3);
    return [r.width / 2 + x * s, r.height / 2 - z * s, depth];
  }

  function line(a, b, style, width) {
    const p = project(a), q = project(b);
    ctx.strokeStyle = style;
    ctx.lineWidth = width;
    ctx.beginPath();
    ctx.moveTo(p[0], p[1]);
    ctx.lineTo(q[0], q[1]);
    ctx.stroke();
  }

  function drawWorld() {
    const z0 = w.lo[2];
    const n = 8;
    for (let i = 0; i <= n; i++) {
      const x = w.lo[0] + ((w.hi[0] - w.lo[0]) * i) / n;
      const y = w.lo[1] + ((w.hi[1] - w.lo[1]) * i) / n;
      line([x, w.lo[1], z0], [x, w.hi[1], z0], "#e4e4e4", 1);
      line([w.lo[0], y, z0], [w.hi[0], y, z0], "#e4e4e4", 1);
    }
    const c = [];
    for (let i = 0; i < 8; i++) c.push([i & 1 ? w.hi[0] : w.lo[0], i & 2 ? w.hi[1] : w.lo[1], i & 4 ? w.hi[2] : w.lo[2]]);
    for (let i = 0; i < 8; i++) for (let b = 1; b < 8; b <<= 1) if (!(i & b)) line(c[i], c[i | b], "#8a8a8a", 1.2);
    const o = [w.lo[0], w.lo[1], z0];
    line(o, [w.lo[0] + size * 0.15, w.lo[1], z0], "#c0392b", 2);
    line(o, [w.lo[0], w.lo[1] + size * 0.15, z0], "#27ae60", 2);
    line(o, [w.lo[0], w.lo[1], z0 + size * 0.15], "#2c6fbb", 2);
  }

  function drawRegions() {
    const faces = [];
    for (const r of scene.regions) {
      const col = ROLE[r.role] || ROLE.other;
      for (const f of r.faces) {
        const pts = f.map((v) => project(r.vertices[v]));
        const depth = pts.reduce((s, p) => s + p[2], 0) / pts.length;
        faces.push({ pts, depth, col });
      }
    }
    faces.sort((a, b) => b.depth - a.depth);
    for (const f of faces) {
      ctx.beginPath();
      f.pts.forEach((p, i) => (i ? ctx.lineTo(p[0], p[1]) : ctx.moveTo(p[0], p[1])));
      ctx.closePath();
      ctx.fillStyle = `rgba(${f.col[0]},${f.col[1]},${f.col[2]},0.16)`;
      ctx.fill();
      ctx.strokeStyle = `rgba(${f.col[0]},${f.col[1]},${f.col[2]},0.55)`;
      ctx.lineWidth = 1;
      ctx.stroke();
    }
    ctx.font = "12px sans-serif";
    for (const r of scene.regions) {
      if (!r.vertices.length) continue;
      const top = r.vertices.reduce((a, v) => (v[2] > a[2] ? v : a), r.vertices[0]);
      const p = project(top);
      const col = ROLE[r.role] || ROLE.other;
      ctx.fillStyle = `rgb(${col[0]},${col[1]},${col[2]})`;
      ctx.fillText(`${r.name} (${r.role})`, p[0] + 4, p[1] - 4);
    }
  }

  // Screen position of every drone at the current time (also what the self-test reads).
  function positions() {
    return scene.drones.map((d) => project(d.path[Math.min(index, d.path.length - 1)]));
  }

  function drawDrones() {
    scene.drones.forEach((d, i) => {
      const col = DRONE[i % DRONE.length];
      ctx.strokeStyle = col;
      ctx.lineWidth = 2;
      ctx.beginPath();
      for (let k = 0; k <= Math.min(index, d.path.length - 1); k++) {
        const p = project(d.path[k]);
        k ? ctx.lineTo(p[0], p[1]) : ctx.moveTo(p[0], p[1]);
      }
      ctx.stroke();
      ctx.fillStyle = col;
      for (const wp of d.waypoints) {
        const p = project(wp);
        ctx.fillRect(p[0] - 2, p[1] - 2, 4, 4);
      }
      const s = project(d.start);
      ctx.beginPath();
      ctx.moveTo(s[0], s[1] - 6);
      ctx.lineTo(s[0] - 5, s[1] + 4);
      ctx.lineTo(s[0] + 5, s[1] + 4);
      ctx.closePath();
      ctx.fill();
      const p = project(d.path[Math.min(index, d.path.length - 1)]);
      ctx.beginPath();
      ctx.arc(p[0], p[1], 6, 0, 2 * Math.PI);
      ctx.fill();
      ctx.strokeStyle = "#222";
      ctx.lineWidth = 1;
      ctx.stroke();
      ctx.fillStyle = "#222";
      ctx.font = "11px sans-serif";
      ctx.fillText(d.name, p[0] + 8, p[1] - 8);
    });
  }

  function draw() {
    const r = canvas.getBoundingClientRect();
    ctx.clearRect(0, 0, r.width, r.height);
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, r.width, r.height);
    drawWorld();
    drawRegions();
    drawDrones();
    clock.textContent = `t = ${(index * scene.path_step).toFixed(2)} s / ${scene.horizon.toFixed(2)} s`;
  }

  function setIndex(i) {
    index = Math.max(0, Math.min(last, i));
    slider.value = String(index);
    draw();
  }

  slider.addEventListener("input", () => setIndex(Number(slider.value)));
  play.addEventListener("click", () => {
    playing = !playing;
    play.textContent = playing ? "pause" : "play";
    if (playing && index >= last) setIndex(0);
    lastFrame = null;
    if (playing) requestAnimationFrame(tick);
  });
  function tick(now) {
    if (!playing) return;
    if (lastFrame !== null) {
      const steps = Math.floor((now - lastFrame) / 1000 / scene.path_step);
      if (steps > 0) {
        lastFrame += steps * scene.path_step * 1000;
        setIndex(index + steps);
      }
    } else {
      lastFrame = now;
    }
    if (index >= last) {
      playing = false;
      play.textContent = "play";
      return;
    }
    requestAnimationFrame(tick);
  }

  let drag = null;
  canvas.addEventListener("pointerdown", (e) => {
    drag = [e.clientX, e.clientY];
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener("pointermove", (e) => {
    if (!drag) return;
    cam.azimuth -= (e.clientX - drag[0]) * 0.008;
    cam.elevation = Math.max(-1.5, Math.min(1.5, cam.elevation + (e.clientY - drag[1]) * 0.008));
    drag = [e.clientX, e.clientY];
    draw();
  });
  canvas.addEventListener("pointerup", () => (drag = null));
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    cam.distance = Math.max(0.3 * size, Math.min(10 * size, cam.distance * Math.exp(e.deltaY * 0.001)));
    draw();
  }, { passive: false });
  document.getElementById("reset").addEventListener("click", () => {
    Object.assign(cam, { azimuth: -0.9, elevation: 0.55, distance: 2.0 * size });
    draw();
  });
  window.addEventListener("resize", () => {
    resize();
    draw();
  });

  resize();
  setIndex(0);
  window.stlcViewer = { scene, setIndex, positions, draw, camera: cam };

  // `page.html#selftest`: draw, count painted pixels, move the slider to the end and check that
  // every drone moved on screen; the verdict goes into <pre id="selftest"> (headless tests read it).
  if (location.hash === "#selftest") {
    const before = positions();
    const img = ctx.getImageData(0, 0, canvas.width, canvas.height).data;
    let painted = 0;
    for (let i = 0; i < img.length; i += 4) if (img[i] < 250 || img[i + 1] < 250 || img[i + 2] < 250) painted++;
    slider.value = String(last);
    slider.dispatchEvent(new Event("input"));
    const after = positions();
    const moved = before.filter((p, i) => Math.hypot(p[0] - after[i][0], p[1] - after[i][1]) > 1).length;
    const moving = scene.drones.filter((d) => {
      const a = d.path[0], b = d.path[d.path.length - 1];
      return Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]) > 1e-3;
    }).length;
    const result = {
      ok: painted > 1000 && moved === moving && moving > 0 && Number(slider.value) === last,
      painted,
      drones: scene.drones.length,
      moving,
      moved,
      slider: Number(slider.value),
      last,
    };
    document.getElementById("selftest").textContent = JSON.stringify(result);
  }
})();
