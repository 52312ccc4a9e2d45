  /* (viewer-ui.js: sections 6 to 9, joined after viewer-draw.js in one scope) */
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
