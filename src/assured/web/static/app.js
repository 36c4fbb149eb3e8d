// The assured dashboard: the live view of a run, the replay of a trace, the drawing of a controller.
// Plain JavaScript, no libraries: the page works offline, served by the package.
"use strict";

const QUERY = location.search;  // carries ?token= when the server asks for one
const SVG = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);

function el(tag, attrs, parent) {
  const node = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}
function html(tag, cls, text, parent) {
  const node = document.createElement(tag);
  if (cls) node.className = cls;
  if (text !== undefined && text !== null) node.textContent = text;
  if (parent) parent.appendChild(node);
  return node;
}
const fmt = (x, d = 1) => (x === null || x === undefined ? "–" : Number(x).toFixed(d));
function clock(seconds) {
  if (seconds === null || seconds === undefined) return "–";
  const m = Math.floor(seconds / 60), s = seconds - 60 * m;
  return `${m}:${s.toFixed(1).padStart(4, "0")}`;
}

// ---- the workspace ---------------------------------------------------------------------------
const arena = { scene: null, cell: 60, layers: {}, robots: {} };
const PAD = 22;

function drawScene(scene) {
  arena.scene = scene;
  const svg = $("arena");
  svg.innerHTML = "";
  const cell = (arena.cell = scene.cell_px || 60);
  const w = scene.cols * cell, h = scene.rows * cell;
  svg.setAttribute("viewBox", `${-PAD} ${-PAD} ${w + PAD + 4} ${h + PAD + 4}`);
  svg.style.maxWidth = `${Math.max(360, scene.cols * 120)}px`;  // a small grid is not blown up
  const defs = el("defs", {}, svg);
  const hatch = el("pattern", { id: "hatch", width: 8, height: 8, patternUnits: "userSpaceOnUse",
                                patternTransform: "rotate(45)" }, defs);
  el("rect", { width: 8, height: 8, fill: "rgba(255,241,118,0.35)" }, hatch);
  el("line", { x1: 0, y1: 0, x2: 0, y2: 8, stroke: "#f9a825", "stroke-width": 2.2 }, hatch);
  const key = (c) => `${c[0]},${c[1]}`;
  const roles = {};
  for (const r of ["patrol", "avoid", "obstacle"]) roles[r] = new Set();
  scene.patrol.forEach((c) => roles.patrol.add(key(c)));
  scene.avoid.forEach((c) => roles.avoid.add(key(c)));
  scene.obstacles.forEach((c) => roles.obstacle.add(key(c)));
  const base = el("g", {}, svg);
  for (let r = 0; r < scene.rows; r++) {
    for (let c = 0; c < scene.cols; c++) {
      const k = `${r},${c}`;
      const cls = ["cell"];
      if (roles.obstacle.has(k)) cls.push("obstacle");
      else if (roles.avoid.has(k)) cls.push("avoid");
      else if (roles.patrol.has(k)) cls.push("patrol");
      el("rect", { x: c * cell, y: r * cell, width: cell, height: cell, class: cls.join(" "),
                   "data-cell": k }, base);
      if (roles.patrol.has(k)) {
        const t = el("text", { x: c * cell + 5, y: r * cell + 14, class: "tag" }, base);
        t.textContent = "P";
      }
    }
  }
  for (const c of scene.alert_zone) {
    el("rect", { x: c[1] * cell, y: c[0] * cell, width: cell, height: cell, class: "zone" }, base);
  }
  const s = scene.start;
  el("rect", { x: s[1] * cell + 4, y: s[0] * cell + 4, width: cell - 8, height: cell - 8,
               rx: 6, class: "start" }, base);
  for (let c = 0; c < scene.cols; c++) {
    const t = el("text", { x: c * cell + cell / 2, y: -7, "text-anchor": "middle", class: "axis" }, base);
    t.textContent = c;
  }
  for (let r = 0; r < scene.rows; r++) {
    const t = el("text", { x: -8, y: r * cell + cell / 2 + 4, "text-anchor": "end", class: "axis" }, base);
    t.textContent = r;
  }
  arena.layers.overlay = el("g", { id: "overlay" }, svg);
  arena.layers.trails = el("g", { id: "trails" }, svg);
  arena.layers.robots = el("g", { id: "robots-layer" }, svg);
  arena.robots = {};
  $("title").textContent = scene.name || "mission";
}

function robotShape(name, colour) {
  if (arena.robots[name]) return arena.robots[name];
  const trail = el("polyline", { class: "trail", stroke: colour, points: "", id: `trail-${name}` },
                   arena.layers.trails);
  const target = el("rect", { class: "target hidden", stroke: colour, width: arena.cell - 10,
                              height: arena.cell - 10, rx: 5 }, arena.layers.trails);
  const g = el("g", { class: "robot hidden", id: `robot-${name}` }, arena.layers.robots);
  el("circle", { r: 11, fill: colour }, g);
  el("path", { d: "M 4 -5 L 15 0 L 4 5 Z", class: "nose" }, g);
  const label = el("text", { class: "hidden", "font-size": 9, "font-weight": 700, fill: colour,
                             stroke: "#fff", "stroke-width": 3, "paint-order": "stroke" }, arena.layers.robots);
  label.textContent = name;
  arena.robots[name] = { g, label, trail, target, points: [] };
  return arena.robots[name];
}

function placeRobot(name, colour, pose, target, trailPoints) {
  const shape = robotShape(name, colour);
  if (trailPoints) {
    shape.points = trailPoints.slice();
  } else if (pose) {
    const last = shape.points[shape.points.length - 1];
    if (!last || Math.hypot(last[0] - pose.x, last[1] - pose.y) > 0.6) shape.points.push([pose.x, pose.y]);
    if (shape.points.length > 6000) shape.points.splice(0, shape.points.length - 6000);
  }
  shape.trail.setAttribute("points", shape.points.map((p) => `${p[0].toFixed(1)},${p[1].toFixed(1)}`).join(" "));
  if (pose) {
    const deg = (pose.heading * 180) / Math.PI;
    shape.g.setAttribute("transform", `translate(${pose.x.toFixed(2)} ${pose.y.toFixed(2)}) rotate(${deg.toFixed(1)})`);
    shape.g.dataset.x = pose.x.toFixed(2);
    shape.g.dataset.y = pose.y.toFixed(2);
    shape.g.classList.remove("hidden");
    shape.label.setAttribute("x", (pose.x + 14).toFixed(1));
    shape.label.setAttribute("y", (pose.y - 13).toFixed(1));
    shape.label.classList.remove("hidden");
  }
  if (target) {
    shape.target.setAttribute("x", target[1] * arena.cell + 5);
    shape.target.setAttribute("y", target[0] * arena.cell + 5);
    shape.target.classList.remove("hidden");
  } else {
    shape.target.classList.add("hidden");
  }
}

// ---- robot cards and the event log -----------------------------------------------------------
function card(robot) {
  let node = $(`card-${robot.name}`);
  if (!node) {
    node = html("div", "card", null, $("robots"));
    node.id = `card-${robot.name}`;
    node.style.setProperty("--c", robot.colour);
    const head = html("div", "head", null, node);
    html("span", "name", robot.name, head);
    const pill = html("span", "pill", "–", head);
    pill.id = `status-${robot.name}`;
    html("dl", "kv", null, node).id = `kv-${robot.name}`;
    const fault = html("div", "fault-box hidden", null, node);
    fault.id = `fault-${robot.name}`;
    html("div", "verdicts", null, node).id = `verdicts-${robot.name}`;
  }
  return node;
}

function showRobot(robot) {
  card(robot);
  const pill = $(`status-${robot.name}`);
  pill.textContent = robot.status;
  pill.className = `pill ${robot.status}`;
  const alert = robot.alert === null || robot.alert === undefined ? "–" : robot.alert ? "ON" : "off";
  const rows = [
    ["time", `${clock(robot.elapsed_s)}  (t = ${fmt(robot.t, 2)} s)`],
    ["rounds", String(robot.rounds)],
    ["controller state", robot.state === null || robot.state === undefined ? "–" : `Q${robot.state}`],
    ["offered action", robot.offered || "–"],
    ["expected events", robot.expected && robot.expected.length ? robot.expected.join(", ") : "–"],
    ["motion", `${robot.phase}${robot.target ? ` → (${robot.target.join(", ")})` : ""}`],
    ["wheels (PWM)", `${fmt(robot.wheels[0], 2)} / ${fmt(robot.wheels[1], 2)}`],
    ["pose (px)", robot.pose ? `${fmt(robot.pose.x)}, ${fmt(robot.pose.y)}, ${fmt((robot.pose.heading * 180) / Math.PI, 0)}°` : "not seen"],
    ["alert", alert],
  ];
  if (robot.reason && !robot.fault) rows.push(["reason", robot.reason]);
  const kv = $(`kv-${robot.name}`);
  kv.innerHTML = "";
  for (const [k, v] of rows) {
    html("dt", "", k, kv);
    const dd = html("dd", "", v, kv);
    if (k === "alert") dd.className = robot.alert ? "alert-on" : "alert-off";
    if (k === "controller state") dd.id = `state-${robot.name}`;
  }
  const fault = $(`fault-${robot.name}`);
  if (robot.fault) {
    fault.textContent = `fault [${robot.fault.kind}] from ${robot.fault.module}: ${robot.fault.detail}`;
    fault.classList.remove("hidden");
  } else {
    fault.classList.add("hidden");
  }
  const verdicts = $(`verdicts-${robot.name}`);
  verdicts.innerHTML = "";
  const entries = Object.entries(robot.verdicts || {});
  if (entries.length) html("h2", "", "live FLTL monitor", verdicts);
  for (const [formula, verdict] of entries) {
    const row = html("div", "", null, verdicts);
    html("span", `v ${verdict}`, verdict === "undecided" ? "holds so far" : verdict, row);
    html("span", "mono", formula, row);
  }
}

const log = { seen: new Set(), items: [] };
function addEvents(robot) {
  let added = false;
  for (const e of robot.events || []) {
    const id = `${robot.name}#${e.seq}`;
    if (log.seen.has(id)) continue;
    log.seen.add(id);
    log.items.push({ robot: robot.name, colour: robot.colour, ...e });
    added = true;
  }
  if (added) renderEvents(log.items);
}
function renderEvents(items) {
  const list = $("events");
  list.innerHTML = "";
  const shown = items.slice(-300).reverse();
  for (const e of shown) {
    const li = html("li", e.kind, null, list);
    html("span", "", `${fmt(e.t, 2)} s`, li);
    const who = html("span", "who", e.robot, li);
    who.style.color = e.colour;
    html("span", "", e.text, li);
  }
  $("event-count").textContent = String(items.length);
}

// ---- the camera ------------------------------------------------------------------------------
const camera = { image: new Image(), pending: null };
function showFrame(frame, robots) {
  const canvas = $("camera");
  const ctx = canvas.getContext("2d");
  const img = new Image();
  img.onload = () => {
    canvas.width = frame.width;
    canvas.height = frame.height;
    ctx.drawImage(img, 0, 0);
    const scene = arena.scene;
    if (scene) {  // the grid as the camera sees it
      ctx.strokeStyle = "rgba(255,255,255,0.35)";
      ctx.lineWidth = 1;
      const [ox, oy] = scene.origin_px;
      for (let r = 0; r <= scene.rows; r++) {
        ctx.beginPath(); ctx.moveTo(ox, oy + r * scene.cell_px);
        ctx.lineTo(ox + scene.cols * scene.cell_px, oy + r * scene.cell_px); ctx.stroke();
      }
      for (let c = 0; c <= scene.cols; c++) {
        ctx.beginPath(); ctx.moveTo(ox + c * scene.cell_px, oy);
        ctx.lineTo(ox + c * scene.cell_px, oy + scene.rows * scene.cell_px); ctx.stroke();
      }
    }
    const pose = frame.image_pose;
    const colour = (robots[frame.robot] && robots[frame.robot].colour) || "#4fc3f7";
    if (pose) {  // the detection
      ctx.strokeStyle = colour; ctx.lineWidth = 3;
      ctx.beginPath(); ctx.arc(pose.x, pose.y, 16, 0, 2 * Math.PI); ctx.stroke();
      ctx.beginPath(); ctx.moveTo(pose.x, pose.y);
      ctx.lineTo(pose.x + 28 * Math.cos(pose.heading), pose.y + 28 * Math.sin(pose.heading)); ctx.stroke();
      // white on the robot's colour: readable over blue obstacles and the grey floor alike
      const text = `${frame.robot} (${pose.x.toFixed(0)}, ${pose.y.toFixed(0)})`;
      ctx.font = "bold 13px system-ui";
      const width = ctx.measureText(text).width;
      ctx.fillStyle = colour; ctx.fillRect(pose.x + 16, pose.y - 32, width + 8, 19);
      ctx.fillStyle = "#ffffff"; ctx.fillText(text, pose.x + 20, pose.y - 18);
    } else {
      ctx.fillStyle = "#ff8a80"; ctx.font = "bold 14px system-ui";
      ctx.fillText("robot not detected", 12, 22);
    }
  };
  img.src = `data:image/jpeg;base64,${frame.jpeg}`;
  $("camera-info").textContent = `${frame.robot} · frame ${frame.index}`;
}

// ---- live ------------------------------------------------------------------------------------
const live = { ws: null, robots: {}, updates: 0 };
function setLink(up, text) {
  $("link").className = `link ${up ? "up" : "down"}`;
  $("link-text").textContent = text;
}
function banner(text) {
  const b = $("banner");
  b.textContent = text;
  b.classList.toggle("hidden", !text);
}
function send(command, robot) {
  if (!live.ws || live.ws.readyState !== WebSocket.OPEN) return;
  live.ws.send(JSON.stringify({ type: "command", command, robot: robot === undefined ? null : robot }));
}
function startLive() {
  $("mode").textContent = "live";
  const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws${QUERY}`);
  live.ws = ws;
  ws.onopen = () => setLink(true, "live");
  ws.onclose = (e) => setLink(false, e.reason ? `closed: ${e.reason}` : "disconnected");
  ws.onmessage = (e) => {
    const msg = JSON.parse(e.data);
    if (msg.type === "scene") {
      if (msg.scene && msg.scene.rows) drawScene(msg.scene);
      else $("title").textContent = "waiting for the run to start…";
      for (const r of msg.robots) placeRobot(r.name, r.colour, null, null, r.trail);
    } else if (msg.type === "update") {
      live.updates += 1;
      live.robots = msg.robots;
      let anyControls = false;
      for (const robot of Object.values(msg.robots)) {
        if (arena.scene) placeRobot(robot.name, robot.colour, robot.pose, robot.target);
        showRobot(robot);
        addEvents(robot);
        anyControls = anyControls || robot.controls;
        if (robot.fault) banner(`${robot.name}: ${robot.fault.detail}`);
      }
      const finished = Object.values(msg.robots).every((r) => ["fault", "stopped", "aborted", "completed"].includes(r.status));
      for (const id of ["pause", "resume", "estop"]) $(id).disabled = !anyControls || finished;
      if (msg.frame) showFrame(msg.frame, msg.robots);
      document.body.dataset.updates = String(live.updates);
    } else if (msg.type === "error") {
      banner(`the server refused a message: ${msg.detail}`);
    }
  };
  $("pause").onclick = () => send("pause");
  $("resume").onclick = () => send("resume");
  $("estop").onclick = () => send("estop");
  document.addEventListener("keydown", (e) => {
    if (e.key === "Escape" || e.key === " ") {
      e.preventDefault();
      send("estop");
    }
  });
}

// ---- replay ----------------------------------------------------------------------------------
function lastAtOrBefore(list, t, key) {
  let lo = 0, hi = list.length - 1, found = -1;
  while (lo <= hi) {
    const mid = (lo + hi) >> 1;
    if (key(list[mid]) <= t) { found = mid; lo = mid + 1; } else hi = mid - 1;
  }
  return found;
}
function startReplay(data) {
  $("mode").textContent = "replay";
  $("controls").classList.add("hidden");
  $("camera-box").classList.add("hidden");
  $("replay-bar").classList.remove("hidden");
  setLink(true, data.source);
  drawScene(data.scene);
  const slider = $("slider");
  const t0 = data.t0, t1 = data.t1;
  const show = (t) => {
    $("replay-time").textContent = `${(t - t0).toFixed(1)} s of ${(t1 - t0).toFixed(1)} s`;
    const items = [];
    for (const robot of data.robots) {
      const p = lastAtOrBefore(robot.poses, t, (q) => q[0]);
      const pts = robot.poses.slice(0, p + 1).map((q) => [q[1], q[2]]);
      const pose = p >= 0 ? { x: robot.poses[p][1], y: robot.poses[p][2], heading: robot.poses[p][3] } : null;
      const s = lastAtOrBefore(robot.snapshots, t, (q) => q.t);
      const snap = s >= 0 ? robot.snapshots[s].view : robot.initial;
      placeRobot(robot.name, robot.colour, pose, snap.target, pts);
      showRobot({ ...snap, pose, t, elapsed_s: t - t0 });
      for (const e of robot.events) if (e.t === null || e.t <= t) items.push({ robot: robot.name, colour: robot.colour, ...e });
    }
    items.sort((a, b) => (a.t || 0) - (b.t || 0));
    renderEvents(items);
  };
  slider.max = 1000;
  const at = () => t0 + ((t1 - t0) * Number(slider.value)) / 1000;
  slider.oninput = () => show(at());
  let timer = null;
  $("play").onclick = () => {
    if (timer) { clearInterval(timer); timer = null; $("play").innerHTML = "&#9654;"; return; }
    $("play").innerHTML = "&#10074;&#10074;";
    timer = setInterval(() => {
      const step = Math.max(1, Math.round(1000 * 0.05 / Math.max(0.1, t1 - t0)));
      slider.value = String(Math.min(1000, Number(slider.value) + step));
      show(at());
      if (Number(slider.value) >= 1000) { clearInterval(timer); timer = null; $("play").innerHTML = "&#9654;"; }
    }, 50);
  };
  slider.value = "1000";
  show(at());
}

// ---- controller ------------------------------------------------------------------------------
function startController(data) {
  $("mode").textContent = data.realizable ? "controller" : "unrealizable";
  $("controls").classList.add("hidden");
  $("camera-box").classList.add("hidden");
  $("replay-bar").classList.add("hidden");
  setLink(true, data.source);
  if (data.scene) drawScene(data.scene); else $("arena").classList.add("hidden");
  $("title").textContent = data.name;
  const details = $("details");
  details.classList.remove("hidden");
  if (!data.realizable) {
    $("arena-title").textContent = "Workspace and the environment's winning play";
    const cell = arena.cell;
    const path = (cells) => cells.map((c) => `${c[1] * cell + cell / 2},${c[0] * cell + cell / 2}`).join(" ");
    if (data.explanation.prefix.length > 1) el("polyline", { class: "lasso-prefix", points: path(data.explanation.prefix) }, arena.layers.overlay);
    if (data.explanation.loop.length > 1) el("polyline", { class: "lasso-loop", points: path(data.explanation.loop) }, arena.layers.overlay);
    html("h2", "", "why there is no controller", details);
    html("pre", "", data.explanation.lines.join("\n"), details);
    $("events").parentElement.classList.add("hidden");
    return;
  }
  // the LTS, drawn in layers of breadth-first depth; click a state to see what is behind it
  $("events").parentElement.classList.add("hidden");
  const box = html("div", "", null, $("robots"));
  html("h2", "", `controller: ${data.states.length} states, ${data.edges.length} transitions`, box);
  const svg = el("svg", { id: "graph" }, box);
  const W = data.width, H = data.height;
  svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
  const marker = el("marker", { id: "arrow", viewBox: "0 0 10 10", refX: 10, refY: 5, markerWidth: 6, markerHeight: 6, orient: "auto-start-reverse" }, el("defs", {}, svg));
  el("path", { d: "M 0 0 L 10 5 L 0 10 z", fill: "#78909c" }, marker);
  const pos = {};
  data.states.forEach((s) => { pos[s.id] = s; });
  for (const [a, label, b, controllable] of data.edges) {
    const p = pos[a], q = pos[b];
    let d;
    if (a === b) d = `M ${p.x - 6} ${p.y - 14} C ${p.x - 26} ${p.y - 50}, ${p.x + 26} ${p.y - 50}, ${p.x + 6} ${p.y - 14}`;
    else {
      const dx = q.x - p.x, dy = q.y - p.y, len = Math.hypot(dx, dy) || 1;
      const sx = p.x + (dx / len) * 14, sy = p.y + (dy / len) * 14, ex = q.x - (dx / len) * 16, ey = q.y - (dy / len) * 16;
      const mx = (sx + ex) / 2 - (dy / len) * 18, my = (sy + ey) / 2 + (dx / len) * 18;
      d = `M ${sx} ${sy} Q ${mx} ${my} ${ex} ${ey}`;
    }
    const path = el("path", { d, class: `edge${controllable ? " controllable" : ""}`, "marker-end": "url(#arrow)" }, svg);
    const t = el("title", {}, path);
    t.textContent = label;
  }
  const show = (s) => {
    svg.querySelectorAll(".state").forEach((n) => n.classList.remove("selected"));
    $(`state-node-${s.id}`).classList.add("selected");
    details.innerHTML = "";
    html("h2", "", `state ${s.label}`, details);
    html("pre", "", s.info.join("\n"), details);
    if (arena.layers.overlay) {
      arena.layers.overlay.innerHTML = "";
      if (s.cell) {
        el("rect", { x: s.cell[1] * arena.cell + 3, y: s.cell[0] * arena.cell + 3, width: arena.cell - 6, height: arena.cell - 6, rx: 6,
                     fill: "none", stroke: "#ef6c00", "stroke-width": 4 }, arena.layers.overlay);
      }
    }
  };
  for (const s of data.states) {
    const node = el("circle", { cx: s.x, cy: s.y, r: 13, class: `state${s.initial ? " initial" : ""}`, id: `state-node-${s.id}` }, svg);
    const label = el("text", { x: s.x, y: s.y + 3.5, "text-anchor": "middle", class: "label" }, svg);
    label.textContent = s.id;
    node.addEventListener("click", () => show(s));
  }
  if (data.states.length) show(data.states[0]);
}

// ---- start -----------------------------------------------------------------------------------
fetch(`api/mode${QUERY}`).then((r) => r.json()).then((m) => {
  if (m.mode === "live") startLive();
  else if (m.mode === "replay") fetch(`api/replay${QUERY}`).then((r) => r.json()).then(startReplay);
  else fetch(`api/controller${QUERY}`).then((r) => r.json()).then(startController);
});
