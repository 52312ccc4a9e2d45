  /* (viewer-draw.js: sections 3 to 5, joined after viewer-model.js in one scope) */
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
