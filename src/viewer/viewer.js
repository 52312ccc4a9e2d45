/*
 * preselect viewer: the network following the pointer, the path played as the paper's
 * Fig. 12, the tiles and their kept rows as its Fig. 10. No framework, no request: the run's
 * data is the JSON of <script id="viewer-data"> (src/viewer.rs).
 *
 * Sections: 1 the model (twins of the Rust), 2 colours and legend, 3 the view transform,
 * 4 drawing, 5 the three modes and the side panel, 6 keyboard and pointer, 7 playing,
 * 8 the self-test (viewer.html#selftest, held to the Rust by tests/viewer.rs), 9 start.
 */
"use strict";

(function () {
  const DATA = JSON.parse(document.getElementById("viewer-data").textContent);
  const $ = (id) => document.getElementById(id);
  if (!DATA) {
    $("info").textContent =
      "No data: this is the template. Open a viewer.html written by `preselect run` or `preselect view RUN_DIR`.";
    return;
  }
  const SCN = DATA.scenario;
  const GEO = DATA.geometry;
  const N = SCN.arm.links.length;

  /* ---- 1. The model: the same computations as the Rust, written once here ----------- */

  /** mapminmax (src/nn/mlp.rs Scaling::scale / unscale), the same operations in order. */
  function scale(s, c, v) {
    return (2.0 * (v - s.min[c])) / (s.max[c] - s.min[c]) - 1.0;
  }
  function unscale(s, c, v) {
    return ((v + 1.0) * (s.max[c] - s.min[c])) / 2.0 + s.min[c];
  }

  /** Mlp::pose: tanh hidden layer, linear output, sums in the Rust's order, each angle held
   * to its joint limit. The Rust's tansig is tanh to a few ulp, so the angles agree to
   * about 1e-15. */
  function predict(net, p) {
    const u0 = scale(net.input_scaling, 0, p[0]);
    const u1 = scale(net.input_scaling, 1, p[1]);
    const h = net.w1.map((w, j) => Math.tanh(w[0] * u0 + w[1] * u1 + net.b1[j]));
    return net.w2.map((w, k) => {
      let acc = net.b2[k];
      for (let j = 0; j < h.length; j++) acc += w[j] * h[j];
      const b = unscale(net.output_scaling, k, acc);
      const l = GEO.limits_rad[k];
      return Math.min(Math.max(b, -l), l);
    });
  }

  /** arm::forward: p_0 = origin .. p_n, f64. */
  function forward(beta) {
    const links = SCN.arm.links;
    const p = [[0, 0]];
    let x = 0, y = 0, alpha = 0;
    for (let i = 0; i < links.length; i++) {
      alpha += beta[i];
      x += links[i] * Math.cos(alpha);
      y += links[i] * Math.sin(alpha);
      p.push([x, y]);
    }
    return p;
  }

  /** check::dense_path, with where each path point landed in it. */
  function densePath(path, step) {
    const points = [path[0]];
    const vertexIndex = [0];
    for (let i = 1; i < path.length; i++) {
      const a = path[i - 1], b = path[i];
      const dx = b[0] - a[0], dy = b[1] - a[1];
      const k = Math.max(Math.ceil(Math.sqrt(dx * dx + dy * dy) / step), 1);
      for (let j = 1; j <= k; j++) {
        const t = j / k;
        points.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
      }
      vertexIndex.push(points.length - 1);
    }
    return { points, vertexIndex };
  }

  /* The predicates of src/geometry.rs run in f32 on the pose rounded to f32 (check.rs), with
   * exact zero tests. f32 + - * are f64 operations rounded by Math.fround (exact: f64 holds
   * twice f32's precision); the Rust's fma(a, b, -t) is a*b - t in f64, whose sign, all that
   * the predicates use, is exact: the product of two f32 is exact in f64. */
  const f32 = Math.fround;
  function orient(a, b, c) {
    const t = f32(f32(b[1] - a[1]) * f32(c[0] - a[0]));
    return f32(f32(b[0] - a[0]) * f32(c[1] - a[1]) - t);
  }
  function withinBox(a, b, c) {
    return c[0] >= Math.min(a[0], b[0]) && c[0] <= Math.max(a[0], b[0]) &&
      c[1] >= Math.min(a[1], b[1]) && c[1] <= Math.max(a[1], b[1]);
  }
  function segmentsIntersect(a, b, c, d) {
    const d1 = orient(c, d, a), d2 = orient(c, d, b), d3 = orient(a, b, c), d4 = orient(a, b, d);
    if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) {
      return true;
    }
    return (d1 === 0 && withinBox(c, d, a)) || (d2 === 0 && withinBox(c, d, b)) ||
      (d3 === 0 && withinBox(a, b, c)) || (d4 === 0 && withinBox(a, b, d));
  }
  function pointInConvexPolygon(p, edges) {
    return edges.every((e) => orient(e.a, e.b, p) >= 0);
  }
  function segmentHitsPolygon(a, b, edges) {
    if (edges.some((e) => orient(e.a, e.b, a) < 0 && orient(e.a, e.b, b) < 0)) return false;
    let left = true, right = true;
    for (const e of edges) {
      const o = orient(a, b, e.a);
      left = left && o > 0;
      right = right && o < 0;
    }
    return !(left || right);
  }

  /** check::Checker::new: obstacle edges in f32, the F4 box in f64. */
  const CHECKER = {
    obstacles: GEO.polygons.map((poly) => poly.map((v, i) => {
      const w = poly[(i + 1) % poly.length];
      return { a: [f32(v[0]), f32(v[1])], b: [f32(w[0]), f32(w[1])] };
    })),
    above: GEO.polygons.map((poly) => [
      Math.min(...poly.map((v) => v[0])),
      Math.max(...poly.map((v) => v[0])),
      Math.max(...poly.map((v) => v[1])),
    ]),
  };

  const deg = (r) => (r * 180) / Math.PI;

  /** check::Checker::violations: every rule broken, in the Rust's order, each with the key
   * of viewer::rule_key, its name, and the joints or links to draw red. */
  function violations(beta, p64) {
    const out = [];
    const limits = GEO.limits_rad;
    beta.forEach((b, i) => {
      if (Math.abs(b) > limits[i] + 1e-12) {
        out.push({
          key: `joint_limit:${i + 1}`, joints: [i], links: [],
          text: `joint limit: beta_${i + 1} = ${deg(b).toFixed(1)} deg beyond \u00b1${deg(limits[i]).toFixed(0)}`,
        });
      }
    });
    p64 = p64 || forward(beta);
    const p = p64.map((q) => [f32(q[0]), f32(q[1])]);
    const n = beta.length;
    for (let i = 0; i < n; i++) {
      for (let j = i + 2; j < n; j++) {
        if (segmentsIntersect(p[i], p[i + 1], p[j], p[j + 1])) {
          out.push({ key: `self_crossing:${i + 1}-${j + 1}`, joints: [], links: [i, j],
            text: `self-crossing: links ${i + 1} and ${j + 1}` });
        }
      }
    }
    CHECKER.obstacles.forEach((edges, k) => {
      for (let i = 0; i < n; i++) {
        if (segmentHitsPolygon(p[i], p[i + 1], edges) || pointInConvexPolygon(p[i + 1], edges)) {
          out.push({ key: `obstacle:${i + 1}:${k}`, joints: [], links: [i],
            text: `obstacle: link ${i + 1} touches obstacle ${k}` });
        }
      }
      const [lo, hi, top] = CHECKER.above[k];
      const e = p64[n];
      if (SCN.feasibility.approach_from_above && e[0] >= lo && e[0] <= hi && e[1] > top &&
        p64[n - 1][1] <= e[1]) {
        out.push({ key: `approach:${k}`, joints: [n - 1], links: [n - 1],
          text: `approach from above: over obstacle ${k}` });
      }
    });
    return out;
  }

  /** A network's pose at a target, with what the page shows of it (eval::PathError). */
  function poseAt(net, target) {
    const beta = predict(net, target);
    return describePose(beta, target);
  }
  function describePose(beta, target) {
    const points = forward(beta);
    const reached = points[points.length - 1];
    const ex = reached[0] - target[0], ey = reached[1] - target[1];
    const [rx, ry] = GEO.trained_range;
    return {
      target, beta, points, reached, ex, ey,
      abs: Math.hypot(ex, ey),
      rel: 100 * Math.hypot(ex / rx, ey / ry),
      violations: violations(beta, points),
    };
  }

  const DENSE = densePath(SCN.path, GEO.dense_step);

  /* ---- 2. Colours, and the legend generated from them ------------------------------- */

  const COLOURS = {
    obstacle: "#3c3c3c",
    arm: "#1e50c8",
    joint: "#141414",
    violation: "#e00000",
    required: "#dc0000",
    trace: "#00bee1",
    readjusted: "#12a150",
    target: "#000000",
    reached: "#ff8c00",
    rowArm: "rgba(30, 80, 200, 0.28)",
    reference: "#f07c00",
    rowDot: "#006e28",
    grid: "#e4e4e4",
    areaEdge: "#8a8a8a",
    seam: "#a020c0",
    selected: "#000000",
  };
  /** Tile states, as pools.csv's `state` column names them. */
  const STATES = {
    kept: ["#d5e6cf", "kept: full training rows"],
    repaired: ["#a9cbf0", "kept, with rows repaired during smoothing"],
    short: ["#f5b971", "short of rows"],
    unreachable: ["#f2a7b8", "unreachable"],
    inactive: ["#ffffff", "inactive (outside the grey area)"],
  };
  const OTHER_STATE = "#cfcfcf";

  function tileFill(t) {
    return (STATES[t.state] || [OTHER_STATE])[0];
  }

  /** The legend of what the current mode draws. */
  function legendEntries(mode) {
    const e = [];
    const add = (colour, kind, label) => e.push({ colour, kind, label });
    if (SCN.obstacles.length) add(COLOURS.obstacle, "patch", "obstacle");
    if (mode !== "data") {
      add(COLOURS.arm, "line", "arm: the network's pose (joints black)");
      add(COLOURS.violation, "line", "a violated rule (named in red)");
      add(COLOURS.required, "cross", "required path points");
    }
    if (mode === "follow") {
      add(COLOURS.target, "cross", "target (the pointer)");
      add(COLOURS.reached, "dot", "reached end point; dashed: the error");
    }
    if (mode === "play") {
      add(COLOURS.trace, "line", `reached points every ${GEO.dense_step} units (the dense path)`);
      add(COLOURS.required, "dot", "reached point at each path point (Fig. 12)");
      add(COLOURS.readjusted, "line", "readjusted pose at a path point (exact)");
    }
    if (mode === "data") {
      add(COLOURS.rowDot, "dot", "end point of a kept row (dataset.csv)");
      add(COLOURS.rowArm, "line", "arms of the selected tile's kept rows");
      add(COLOURS.reference, "line", "the tile's reference pose");
      if (DATA.seams.length) add(COLOURS.seam, "line", "seam: neighbours with incompatible poses");
    }
    const present = new Map();
    for (const t of DATA.tiles) present.set(t.state, (present.get(t.state) || 0) + 1);
    for (const [state, count] of present) {
      const label = (STATES[state] || [null, state])[1];
      add(tileFill({ state }), "patch", `tile ${label} (${count})`);
    }
    return e;
  }

  function drawLegend(mode) {
    const ul = $("legend");
    ul.replaceChildren();
    for (const { colour, kind, label } of legendEntries(mode)) {
      const li = document.createElement("li");
      const sw = document.createElement("span");
      sw.className = "swatch" + (kind === "line" ? " line" : kind === "dot" ? " dot" : "");
      if (kind === "cross") {
        sw.style.border = "none";
        sw.style.background = `linear-gradient(45deg, transparent 42%, ${colour} 42%, ${colour} 58%, transparent 58%),` +
          `linear-gradient(-45deg, transparent 42%, ${colour} 42%, ${colour} 58%, transparent 58%)`;
        sw.style.width = sw.style.height = "12px";
        sw.style.margin = "0 5px";
      } else {
        sw.style.background = colour;
      }
      li.append(sw, document.createTextNode(label));
      ul.append(li);
    }
  }

  /* ---- 3. The view: world units to CSS pixels, y up ---------------------------------- */

  const canvas = $("canvas");
  const ctx = canvas.getContext("2d");
  const view = { k: 1, cx: 0, cy: 0, mx: 0, my: 0, w: 0, h: 0 };

  /** The area, the base at the origin and every obstacle, with a margin. */
  function worldBounds() {
    const a = SCN.area;
    let [x0, x1, y0, y1] = [Math.min(a.x[0], 0), Math.max(a.x[1], 0), Math.min(a.y[0], 0), a.y[1]];
    for (const poly of GEO.polygons) {
      for (const v of poly) {
        [x0, x1, y0, y1] = [Math.min(x0, v[0]), Math.max(x1, v[0]), Math.min(y0, v[1]), Math.max(y1, v[1])];
      }
    }
    const m = 0.02 * Math.max(x1 - x0, y1 - y0);
    return [x0 - m, x1 + m, y0 - m, y1 + m];
  }

  /** Fits the canvas to its box (device pixels for a sharp picture) and the world to it. */
  function resize() {
    const box = canvas.parentElement;
    const dpr = window.devicePixelRatio || 1;
    view.w = Math.max(box.clientWidth, 1);
    view.h = Math.max(box.clientHeight, 1);
    canvas.width = Math.round(view.w * dpr);
    canvas.height = Math.round(view.h * dpr);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    const [x0, x1, y0, y1] = worldBounds();
    const pad = 28; // CSS pixels for the axis labels
    view.k = Math.max(Math.min((view.w - 2 * pad) / (x1 - x0), (view.h - 2 * pad) / (y1 - y0)), 1e-3);
    [view.mx, view.my, view.cx, view.cy] = [(x0 + x1) / 2, (y0 + y1) / 2, view.w / 2, view.h / 2];
  }
  const sx = (p) => view.cx + (p[0] - view.mx) * view.k;
  const sy = (p) => view.cy - (p[1] - view.my) * view.k;
  function toWorld(px, py) {
    return [view.mx + (px - view.cx) / view.k, view.my - (py - view.cy) / view.k];
  }
  /** Where a client (pointer) position lies in the world. */
  function clientToWorld(ev) {
    const r = canvas.getBoundingClientRect();
    return toWorld(ev.clientX - r.left, ev.clientY - r.top);
  }

  /* ---- 4. Drawing ---------------------------------------------------------------------- */

  function tileRect(t) {
    const x0 = GEO.x_min + t.col * GEO.side, y0 = GEO.y_min + t.row * GEO.side;
    return [x0, y0, x0 + GEO.side, y0 + GEO.side];
  }
  function tileAt(p) {
    const c = Math.floor((p[0] - GEO.x_min) / GEO.side), r = Math.floor((p[1] - GEO.y_min) / GEO.side);
    if (c < 0 || r < 0 || c >= GEO.cols || r >= GEO.rows) return null;
    return TILE_INDEX.get(`${c},${r}`) ?? null;
  }
  const TILE_INDEX = new Map(DATA.tiles.map((t, i) => [`${t.col},${t.row}`, i]));
  const ROWS_OF = new Map();
  DATA.rows.forEach((r, i) => {
    const k = `${r.t[0]},${r.t[1]}`;
    if (!ROWS_OF.has(k)) ROWS_OF.set(k, []);
    ROWS_OF.get(k).push(i);
  });

  function fillRect(r, colour) {
    ctx.fillStyle = colour;
    ctx.fillRect(sx([r[0], 0]), sy([0, r[3]]), (r[2] - r[0]) * view.k, (r[3] - r[1]) * view.k);
  }

  function drawTiles(alpha) {
    ctx.globalAlpha = alpha;
    for (const t of DATA.tiles) {
      if (t.state !== "inactive") fillRect(tileRect(t), tileFill(t));
    }
    ctx.globalAlpha = 1;
    ctx.strokeStyle = COLOURS.grid;
    ctx.lineWidth = 1;
    ctx.beginPath();
    const [x1, y1] = [GEO.x_min + GEO.cols * GEO.side, GEO.y_min + GEO.rows * GEO.side];
    for (let c = 0; c <= GEO.cols; c++) {
      const x = sx([GEO.x_min + c * GEO.side, 0]);
      ctx.moveTo(x, sy([0, GEO.y_min]));
      ctx.lineTo(x, sy([0, y1]));
    }
    for (let r = 0; r <= GEO.rows; r++) {
      const y = sy([0, GEO.y_min + r * GEO.side]);
      ctx.moveTo(sx([GEO.x_min, 0]), y);
      ctx.lineTo(sx([x1, 0]), y);
    }
    ctx.stroke();
    const a = SCN.area;
    ctx.strokeStyle = COLOURS.areaEdge;
    ctx.lineWidth = 1.5;
    ctx.strokeRect(sx([a.x[0], 0]), sy([0, a.y[1]]), (a.x[1] - a.x[0]) * view.k, (a.y[1] - a.y[0]) * view.k);
  }

  /** A seam on the edge the two tiles share (between their centres if not neighbours). */
  function drawSeams() {
    ctx.strokeStyle = COLOURS.seam;
    ctx.lineWidth = 3;
    ctx.beginPath();
    for (const [[ca, ra], [cb, rb]] of DATA.seams) {
      const s = GEO.side;
      const centre = (c, r) => [GEO.x_min + (c + 0.5) * s, GEO.y_min + (r + 0.5) * s];
      const a = centre(ca, ra), b = centre(cb, rb);
      const m = [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2];
      const adjacent = Math.abs(ca - cb) + Math.abs(ra - rb) === 1;
      const [p, q] = !adjacent ? [a, b] : ca !== cb
        ? [[m[0], m[1] - s / 2], [m[0], m[1] + s / 2]] : [[m[0] - s / 2, m[1]], [m[0] + s / 2, m[1]]];
      ctx.moveTo(sx(p), sy(p));
      ctx.lineTo(sx(q), sy(q));
    }
    ctx.stroke();
  }

  function drawObstacles() {
    ctx.fillStyle = COLOURS.obstacle;
    for (const poly of GEO.polygons) {
      ctx.beginPath();
      poly.forEach((v, i) => (i ? ctx.lineTo(sx(v), sy(v)) : ctx.moveTo(sx(v), sy(v))));
      ctx.closePath();
      ctx.fill();
    }
  }

  function drawAxes() {
    const a = SCN.area;
    ctx.fillStyle = "#666";
    ctx.font = "11px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    const step = GEO.side * Math.max(1, Math.round(20 / GEO.side));
    for (let x = Math.ceil(a.x[0] / step) * step; x <= a.x[1] + 1e-9; x += step) {
      ctx.fillText(String(Math.round(x)), sx([x, 0]), sy([0, a.y[0]]) + 3);
    }
    ctx.textAlign = "right";
    ctx.textBaseline = "middle";
    for (let y = Math.ceil(a.y[0] / step) * step; y <= a.y[1] + 1e-9; y += step) {
      ctx.fillText(String(Math.round(y)), sx([a.x[0], 0]) - 4, sy([0, y]));
    }
    // The base of the arm.
    ctx.fillStyle = COLOURS.joint;
    ctx.fillRect(sx([0, 0]) - 7, sy([0, 0]), 14, 5);
  }

  function cross(p, colour, size, width) {
    ctx.strokeStyle = colour;
    ctx.lineWidth = width;
    ctx.beginPath();
    ctx.moveTo(sx(p) - size, sy(p) - size);
    ctx.lineTo(sx(p) + size, sy(p) + size);
    ctx.moveTo(sx(p) - size, sy(p) + size);
    ctx.lineTo(sx(p) + size, sy(p) - size);
    ctx.stroke();
  }
  function dot(p, colour, r) {
    ctx.fillStyle = colour;
    ctx.beginPath();
    ctx.arc(sx(p), sy(p), r, 0, 2 * Math.PI);
    ctx.fill();
  }

  /** A pose: links in `colour`, those a rule names in red, joints as dots. */
  function drawArm(points, colour, width, bad) {
    const redLinks = new Set(), redJoints = new Set();
    for (const v of bad || []) {
      v.links.forEach((l) => redLinks.add(l));
      v.joints.forEach((j) => redJoints.add(j));
    }
    ctx.lineCap = "round";
    ctx.lineJoin = "round";
    for (let i = 0; i + 1 < points.length; i++) {
      ctx.strokeStyle = redLinks.has(i) ? COLOURS.violation : colour;
      ctx.lineWidth = width;
      ctx.beginPath();
      ctx.moveTo(sx(points[i]), sy(points[i]));
      ctx.lineTo(sx(points[i + 1]), sy(points[i + 1]));
      ctx.stroke();
    }
    if (!bad) return;
    for (let i = 0; i + 1 < points.length; i++) {
      const red = redJoints.has(i);
      dot(points[i], red ? COLOURS.violation : COLOURS.joint, red ? 5 : 2.5);
    }
  }

  /** The broken rules' names in red, top left of the canvas. */
  function drawRuleNames(list) {
    if (!list.length) return;
    ctx.font = "600 13px system-ui, sans-serif";
    ctx.textAlign = "left";
    ctx.textBaseline = "top";
    const lines = list.map((v) => "\u2717 " + v.text);
    const w = Math.max(...lines.map((l) => ctx.measureText(l).width)) + 12;
    ctx.fillStyle = "rgba(255, 255, 255, 0.85)";
    ctx.fillRect(8, 8, w, 18 * lines.length + 6);
    ctx.fillStyle = COLOURS.violation;
    lines.forEach((l, i) => ctx.fillText(l, 14, 12 + 18 * i));
  }

  function drawRequired() {
    for (const p of SCN.path) cross(p, COLOURS.required, 4, 2);
  }

  /* ---- 5. State, the three modes, the side panel ------------------------------------- */

  const SPEEDS = [0.5, 1, 2, 4, 8, 16, 32];
  const state = {
    mode: DATA.nets.length ? "follow" : "data",
    net: 0,
    target: SCN.path[Math.floor(SCN.path.length / 2)].slice(),
    step: 0,
    playing: false,
    speed: 4,
    readjusted: false,
    tile: null,
    hover: null,
  };
  /** Per network, its dense-path poses, computed once. */
  const densePoses = DATA.nets.map(() => null);
  function denseOf(i) {
    if (!densePoses[i]) densePoses[i] = DENSE.points.map((p) => poseAt(DATA.nets[i].network, p));
    return densePoses[i];
  }
  const net = () => DATA.nets[state.net];

  function render() {
    ctx.clearRect(0, 0, view.w, view.h);
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, view.w, view.h);
    drawTiles(state.mode === "data" ? 1 : 0.55);
    if (state.mode === "data") drawSeams();
    drawObstacles();
    drawAxes();
    if (state.mode === "follow") renderFollow();
    else if (state.mode === "play") renderPlay();
    else renderData();
  }

  function renderFollow() {
    drawRequired();
    const pose = poseAt(net().network, state.target);
    drawArm(pose.points, COLOURS.arm, 4, pose.violations);
    ctx.setLineDash([4, 3]);
    ctx.strokeStyle = COLOURS.reached;
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.moveTo(sx(pose.target), sy(pose.target));
    ctx.lineTo(sx(pose.reached), sy(pose.reached));
    ctx.stroke();
    ctx.setLineDash([]);
    cross(state.target, "#ffffff", 6, 4);
    cross(state.target, COLOURS.target, 6, 1.5);
    dot(pose.reached, COLOURS.reached, 4);
    drawRuleNames(pose.violations);
    showPose("Follow the pointer", pose, []);
  }

  function renderPlay() {
    const poses = denseOf(state.net);
    const i = state.step;
    drawRequired();
    ctx.strokeStyle = COLOURS.trace;
    ctx.lineWidth = 2;
    ctx.beginPath();
    for (let j = 0; j <= i; j++) {
      const r = poses[j].reached;
      j ? ctx.lineTo(sx(r), sy(r)) : ctx.moveTo(sx(r), sy(r));
    }
    ctx.stroke();
    const adj = net().readjusted;
    DENSE.vertexIndex.forEach((d, k) => {
      if (d <= i) dot(state.readjusted ? forwardEnd(adj[k].beta) : poses[d].reached, COLOURS.required, 4);
    });
    const pose = poses[i];
    drawArm(pose.points, COLOURS.arm, 4, pose.violations);
    const k = DENSE.vertexIndex.indexOf(i);
    const extra = [["pose", `${i + 1} of ${poses.length}${k >= 0 ? ` (path point ${k + 1})` : ""}`],
      ["poses with a violation", String(poses.filter((p) => p.violations.length).length)]];
    if (state.readjusted && k >= 0) {
      const r = adj[k];
      drawArm(forward(r.beta), COLOURS.readjusted, 2.5, null);
      extra.push(["readjusted", `${r.method}, largest change ${r.max_change_deg.toFixed(2)}\u00b0, ` +
        `error ${r.error.toExponential(1)}${r.violations.length ? ", violates " + r.violations.join(" ") : ""}`]);
    }
    drawRuleNames(pose.violations);
    showPose("Play the path", pose, extra);
  }
  const forwardEnd = (beta) => forward(beta)[N];

  function renderData() {
    for (const r of DATA.rows) dot(r.p, COLOURS.rowDot, 1.6);
    const show = state.tile ?? state.hover;
    if (show != null) {
      const t = DATA.tiles[show];
      ctx.strokeStyle = COLOURS.selected;
      ctx.lineWidth = state.tile != null ? 2 : 1;
      const r = tileRect(t);
      ctx.strokeRect(sx([r[0], 0]), sy([0, r[3]]), GEO.side * view.k, GEO.side * view.k);
    }
    if (state.tile != null) {
      const t = DATA.tiles[state.tile];
      for (const i of ROWS_OF.get(`${t.col},${t.row}`) || []) {
        drawArm(forward(DATA.rows[i].b), COLOURS.rowArm, 1.5, null);
      }
      if (t.reference) drawArm(forward(t.reference.beta), COLOURS.reference, 3, null);
    }
    showData();
  }

  /* The side panel, built from DOM nodes (no HTML strings: the data's text stays text). */
  function el(tag, text, cls) {
    const e = document.createElement(tag);
    if (text != null) e.textContent = text;
    if (cls) e.className = cls;
    return e;
  }
  function table(rows) {
    const t = el("table");
    for (const [k, v, cls] of rows) {
      const tr = el("tr");
      tr.append(el("td", k), el("td", v, "num " + (cls || "")));
      t.append(tr);
    }
    return t;
  }
  const fmt = (p, d = 2) => `(${p[0].toFixed(d)}, ${p[1].toFixed(d)})`;

  function netLabel(n) {
    const tr = n.network.training;
    return `${n.name.toUpperCase()} run ${tr.run}, mse ${tr.final_performance.toExponential(3)}`;
  }

  function showPose(title, pose, extra) {
    const info = $("info");
    info.replaceChildren(el("h2", title), el("p", netLabel(net()) + ` (${net().file})`));
    const rows = [
      ["target", fmt(pose.target)],
      ["reached", fmt(pose.reached)],
      ["error ex, ey", `${pose.ex.toFixed(3)}, ${pose.ey.toFixed(3)}`],
      ["|e|, relative", `${pose.abs.toFixed(3)}, ${pose.rel.toFixed(2)} %`],
      ["angles (deg)", pose.beta.map((b) => deg(b).toFixed(1)).join(" ")],
      ...extra,
    ];
    const bad = pose.violations;
    rows.push(["rules", bad.length ? bad.map((v) => v.text).join("; ") : "feasible", bad.length ? "bad" : "ok"]);
    info.append(table(rows));
  }

  function showData() {
    const info = $("info");
    info.replaceChildren(el("h2", "Inspect the data"));
    const counts = {};
    for (const t of DATA.tiles) counts[t.state] = (counts[t.state] || 0) + 1;
    const show = state.tile ?? state.hover;
    if (show == null) {
      info.append(el("p", `${DATA.rows.length} rows in ${DATA.tiles.filter((t) => t.kept > 0).length} tiles; ` +
        Object.entries(counts).map(([s, c]) => `${c} ${s}`).join(", ") +
        (DATA.seams.length ? `; ${DATA.seams.length} seams` : "") + ". Click a tile to overlay its kept rows."));
      return;
    }
    info.append(tileTable(DATA.tiles[show]));
    if (state.tile != null) info.append(rowsTable(DATA.tiles[state.tile]));
  }

  function tileTable(t) {
    const r = tileRect(t);
    const rows = [
      ["tile", `column ${t.col}, row ${t.row}`],
      ["x, y", `[${r[0]}, ${r[2]}), [${r[1]}, ${r[3]})`],
      ["state", t.state + (t.component != null ? `, component ${t.component}` : "")],
    ];
    const raw = DATA.pools.rows[TILE_INDEX.get(`${t.col},${t.row}`)];
    DATA.pools.columns.forEach((c, i) => {
      if (!["tile_col", "tile_row"].includes(c) && !c.startsWith("ref_beta_") && raw && raw[i] !== "") {
        rows.push([c, raw[i]]);
      }
    });
    if (t.reference) rows.push(["reference", t.reference.source]);
    return table(rows);
  }

  /** The kept rows of a tile: how far each is from the reference, against delta. */
  function rowsTable(t) {
    const ids = ROWS_OF.get(`${t.col},${t.row}`) || [];
    const delta = SCN.smoothing.delta;
    const rows = ids.map((i, n) => {
      const r = DATA.rows[i];
      const d = t.reference ? Math.max(...r.b.map((b, j) => Math.abs(b - t.reference.beta[j]))) : NaN;
      const ok = !(d > delta + 1e-12);
      return [`row ${n + 1}`, `${fmt(r.p)} fitness ${r.f.toFixed(2)}, ` +
        `max |\u0394\u03b2| ${deg(d).toFixed(1)}\u00b0`, ok ? "" : "bad"];
    });
    const box = el("div");
    box.append(el("h2", `Kept rows (${ids.length}), best first`),
      el("p", `compatible: every angle within \u03b4 = ${delta} rad (${deg(delta).toFixed(1)}\u00b0) of the reference`),
      table(rows));
    return box;
  }

  function setMode(mode) {
    if (mode !== "data" && !DATA.nets.length) return;
    state.mode = mode;
    if (mode !== "play") state.playing = false;
    syncControls();
    render();
  }

  function syncControls() {
    for (const b of document.querySelectorAll("#modes button")) {
      b.setAttribute("aria-pressed", String(b.dataset.mode === state.mode));
      b.disabled = b.dataset.mode !== "data" && !DATA.nets.length;
    }
    document.querySelectorAll("#nets button").forEach((b, i) => b.setAttribute("aria-pressed", String(i === state.net)));
    $("play-controls").hidden = state.mode !== "play";
    $("play-toggle").textContent = state.playing ? "Pause" : "Play";
    $("speed").value = String(state.speed);
    $("speed-value").textContent = `${SPEEDS[state.speed]} poses/s`;
    $("readjusted").checked = state.readjusted;
    drawLegend(state.mode);
  }

  /* ---- 6. Keyboard and pointer --------------------------------------------------------- */

  function setNet(i) {
    if (!DATA.nets.length) return;
    state.net = (i + DATA.nets.length) % DATA.nets.length;
    syncControls();
    render();
  }

  function buildControls() {
    for (const b of document.querySelectorAll("#modes button")) b.onclick = () => setMode(b.dataset.mode);
    const nets = $("nets");
    DATA.nets.forEach((n, i) => {
      const b = el("button", n.name.toUpperCase());
      b.type = "button";
      b.title = `${netLabel(n)} (N: next network)`;
      b.onclick = () => setNet(i);
      nets.append(b);
    });
    if (!DATA.nets.length) nets.append(el("span", "no network in this folder (best-br.json, best-lm.json)"));
    $("play-toggle").onclick = togglePlay;
    $("step-back").onclick = () => step(-1);
    $("step-forward").onclick = () => step(1);
    $("speed").oninput = (e) => { state.speed = Number(e.target.value); syncControls(); };
    $("readjusted").onchange = (e) => { state.readjusted = e.target.checked; render(); };
    canvas.addEventListener("pointermove", onPointerMove);
    canvas.addEventListener("pointerdown", onPointerDown);
    canvas.addEventListener("pointerleave", () => { state.hover = null; if (state.mode === "data") render(); });
    window.addEventListener("keydown", onKey);
  }

  function onPointerMove(ev) {
    const p = clientToWorld(ev);
    if (state.mode === "follow") {
      state.target = p;
      render();
    } else if (state.mode === "data") {
      const t = tileAt(p);
      if (t !== state.hover) {
        state.hover = t;
        render();
      }
    }
  }

  function onPointerDown(ev) {
    canvas.focus();
    const p = clientToWorld(ev);
    if (state.mode === "data") {
      const t = tileAt(p);
      state.tile = t === state.tile ? null : t;
      render();
    } else if (state.mode === "follow") {
      state.target = p;
      render();
    }
  }

  /** Arrow keys: the target (follow), a pose (play), the selected tile (data). */
  function arrow(dx, dy, big) {
    if (state.mode === "follow") {
      const d = big ? 10 : 1;
      state.target = [state.target[0] + dx * d, state.target[1] + dy * d];
    } else if (state.mode === "play") {
      if (dx) step(dx * (big ? 10 : 1));
      return;
    } else {
      const t = DATA.tiles[state.tile ?? tileAt(state.target) ?? 0];
      const c = Math.min(Math.max(t.col + dx, 0), GEO.cols - 1), r = Math.min(Math.max(t.row + dy, 0), GEO.rows - 1);
      state.tile = TILE_INDEX.get(`${c},${r}`) ?? state.tile;
    }
    render();
  }

  const KEYS = {
    f: () => setMode("follow"), p: () => setMode("play"), d: () => setMode("data"),
    n: () => setNet(state.net + 1),
    " ": () => state.mode === "play" && togglePlay(),
    r: () => { state.readjusted = !state.readjusted; syncControls(); render(); },
    "+": () => setSpeed(1), "=": () => setSpeed(1), "-": () => setSpeed(-1),
    Home: () => { state.step = 0; render(); },
    Escape: () => { state.tile = null; state.playing = false; syncControls(); render(); },
  };

  function onKey(ev) {
    if (ev.ctrlKey || ev.metaKey || ev.altKey) return;
    if (ev.target instanceof HTMLInputElement && ev.target.type === "range") return;
    const arrows = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] };
    const key = ev.key.length === 1 ? ev.key.toLowerCase() : ev.key;
    if (arrows[ev.key]) arrow(...arrows[ev.key], ev.shiftKey);
    else if (KEYS[key]) KEYS[key]();
    else return;
    ev.preventDefault();
  }

  /* ---- 7. Playing the path ------------------------------------------------------------- */

  let lastFrame = null, carry = 0;

  function setSpeed(d) {
    state.speed = Math.min(Math.max(state.speed + d, 0), SPEEDS.length - 1);
    syncControls();
  }

  function step(d) {
    state.playing = false;
    state.step = Math.min(Math.max(state.step + d, 0), DENSE.points.length - 1);
    syncControls();
    render();
  }

  function togglePlay() {
    if (!state.playing && state.step === DENSE.points.length - 1) state.step = 0;
    state.playing = !state.playing;
    lastFrame = null;
    carry = 0;
    syncControls();
    if (state.playing) requestAnimationFrame(frame);
  }

  function frame(now) {
    if (!state.playing || state.mode !== "play") return;
    if (lastFrame != null) carry += ((now - lastFrame) / 1000) * SPEEDS[state.speed];
    lastFrame = now;
    const advance = Math.floor(carry);
    if (advance > 0) {
      carry -= advance;
      state.step = Math.min(state.step + advance, DENSE.points.length - 1);
      if (state.step === DENSE.points.length - 1) {
        state.playing = false;
        syncControls();
      }
      render();
    }
    if (state.playing) requestAnimationFrame(frame);
  }

  /* ---- 8. The self-test: the page's numbers written into the DOM for tests/viewer.rs -- */

  const keys = (list) => list.map((v) => v.key);
  const sample = (n, t) => {
    const p = poseAt(n.network, t);
    return { target: t, beta: p.beta, reached: p.reached, violations: keys(p.violations) };
  };

  /** Poses that break each rule, plus seeded random ones: the flags compared beyond the
   * network's own (mostly feasible) poses. */
  function syntheticPoses() {
    const up = [Math.PI / 2, ...Array(N - 1).fill(0)];
    const poses = [Array(N).fill(0), up, [Math.PI / 6, ...Array(N - 1).fill(0)],
      [1.5, ...Array(N - 1).fill((120 * Math.PI) / 180)], up.map((b, i) => (i === Math.min(3, N - 1) ? 2.2 : b))];
    let s = 0x9e3779b9;
    const random = () => {
      s = (s + 0x6d2b79f5) | 0;
      let t = Math.imul(s ^ (s >>> 15), 1 | s);
      t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
      return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
    };
    for (let k = 0; k < 600; k++) poses.push(GEO.limits_rad.map((l) => (2 * random() - 1) * 1.1 * l));
    return poses.map((beta) => ({ beta, violations: keys(violations(beta)) }));
  }

  function probeTargets() {
    const out = [];
    const a = SCN.area;
    for (let x = a.x[0]; x <= a.x[1] + 1e-9; x += 5) for (let y = a.y[0]; y <= a.y[1] + 1e-9; y += 5) out.push([x, y]);
    return out;
  }

  /** The Rust's readjusted poses, re-checked here: the same reach and the same flags. */
  function readjustChecks(checks) {
    for (const n of DATA.nets) {
      let worst = 0, same = true;
      for (const r of n.readjusted) {
        const e = forwardEnd(r.beta);
        worst = Math.max(worst, Math.abs(Math.hypot(e[0] - r.target[0], e[1] - r.target[1]) - r.error));
        same = same && keys(violations(r.beta)).join() === r.violations.join();
      }
      checks.push({ name: `${n.name}: readjusted poses reach as in Rust`, ok: worst < 1e-9, detail: worst });
      checks.push({ name: `${n.name}: readjusted poses' flags as in Rust`, ok: same, detail: same });
    }
  }

  /** Every mode drawn, driven through the page's own pointer and key handlers. */
  function interactionChecks(checks) {
    const press = (key, shiftKey) => window.dispatchEvent(new KeyboardEvent("keydown", { key, shiftKey, bubbles: true }));
    const at = (type, p) => {
      const r = canvas.getBoundingClientRect();
      canvas.dispatchEvent(new PointerEvent(type, { clientX: r.left + sx(p), clientY: r.top + sy(p), bubbles: true }));
    };
    const check = (name, ok, detail) => checks.push({ name, ok: Boolean(ok), detail });
    const p0 = SCN.path[0];
    if (DATA.nets.length) {
      press("f");
      at("pointermove", p0);
      const dist = Math.hypot(state.target[0] - p0[0], state.target[1] - p0[1]);
      check("pointer sets the target", state.mode === "follow" && dist < 1.5 / view.k, dist);
      press("ArrowUp");
      check("arrow key moves the target", Math.abs(state.target[1] - p0[1] - 1) < 1.5 / view.k, state.target);
      press("n");
      check("N switches the network", state.net === (DATA.nets.length > 1 ? 1 : 0), state.net);
      press("p"); press("ArrowRight"); press("ArrowRight"); press("r");
      check("play mode steps by key", state.mode === "play" && state.step === 2 && state.readjusted, state.step);
      state.step = DENSE.vertexIndex[1];
      render();
      press("n");
    }
    press("d");
    const tile = DATA.tiles.findIndex((t) => (ROWS_OF.get(`${t.col},${t.row}`) || []).length);
    if (tile >= 0) {
      const r = tileRect(DATA.tiles[tile]);
      at("pointerdown", [(r[0] + r[2]) / 2, (r[1] + r[3]) / 2]);
      check("a click selects a tile", state.mode === "data" && state.tile === tile, state.tile);
    }
    const legend = $("legend").children.length;
    check("the legend lists the colours", legend >= 3, legend);
    check("the canvas fills its box", canvas.width === Math.round(view.w * (window.devicePixelRatio || 1)) && view.w > 10, [canvas.width, view.w]);
  }

  function selfTest(errors) {
    const out = { status: "running", checks: [], errors, dense: DENSE, nets: [], synthetic: [], rows: {} };
    try {
      for (const n of DATA.nets) {
        out.nets.push({
          name: n.name,
          path: SCN.path.map((t) => sample(n, t)),
          dense: DENSE.points.map((t) => sample(n, t)),
          probe: probeTargets().map((t) => sample(n, t)),
        });
      }
      out.synthetic = syntheticPoses();
      DATA.rows.forEach((r, i) => {
        const v = keys(violations(r.b));
        if (v.length) out.rows[i] = v;
      });
      const onPath = DENSE.vertexIndex.every((d, k) => DENSE.points[d][0] === SCN.path[k][0] && DENSE.points[d][1] === SCN.path[k][1]);
      out.checks.push({ name: "the dense path passes every path point", ok: onPath, detail: DENSE.vertexIndex });
      readjustChecks(out.checks);
      interactionChecks(out.checks);
    } catch (e) {
      errors.push(String(e && e.stack ? e.stack : e));
    }
    out.status = errors.length === 0 && out.checks.every((c) => c.ok) ? "pass" : "fail";
    const pre = $("selftest-result");
    pre.dataset.status = out.status;
    pre.textContent = JSON.stringify(out);
  }

  /* ---- 9. Start: the state a URL fragment asks for (#mode=play&step=40&net=lm&tile=20,10) */

  function fromHash() {
    const h = new URLSearchParams(location.hash.replace(/^#/, ""));
    const num = (s) => s.split(",").map(Number);
    const ni = DATA.nets.findIndex((n) => n.name === h.get("net"));
    if (ni >= 0) state.net = ni;
    if (["follow", "play", "data"].includes(h.get("mode"))) state.mode = h.get("mode");
    if (!DATA.nets.length) state.mode = "data";
    if (h.has("step")) state.step = Math.min(Math.max(Number(h.get("step")) || 0, 0), DENSE.points.length - 1);
    if (h.has("target")) state.target = num(h.get("target"));
    if (h.has("tile")) state.tile = TILE_INDEX.get(num(h.get("tile")).join(",")) ?? null;
    if (h.get("readjusted") === "1") state.readjusted = true;
    return h.has("selftest");
  }

  const errors = [];
  window.addEventListener("error", (e) => errors.push(String(e.message)));
  $("title").textContent = `preselect viewer: ${SCN.name}`;
  document.title = `preselect viewer: ${SCN.name}`;
  const selftest = fromHash();
  buildControls();
  resize();
  syncControls();
  render();
  new ResizeObserver(() => { resize(); render(); }).observe(canvas.parentElement);
  if (selftest) selfTest(errors);
})();
