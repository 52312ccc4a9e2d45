/*
 * preselect viewer: the network following the pointer, the path played as the paper's
 * Fig. 12, the tiles and their kept rows as its Fig. 10. No framework, no request: the run's
 * data is the JSON of <script id="viewer-data"> (src/viewer.rs). The script is three files
 * (viewer-model.js, viewer-draw.js, viewer-ui.js) that src/viewer.rs joins into one scope.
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
   * of check::Rule::key, its name, and the joints or links to draw red. */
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
