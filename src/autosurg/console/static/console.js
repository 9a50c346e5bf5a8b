// The console page: one WebSocket, messages of schema autosurg.console/2 (see schema.py).
// Messages are handled as they come; what they change on screen is drawn at the next animation
// frame (frames and the 3-D view: see "drawing" below). A message's event-to-screen latency (that
// animation frame, once drawn, minus the message's "emitted" time) is kept in window.consoleStats.
const SCHEMA = "autosurg.console/2";
const base = location.pathname.endsWith("/") ? location.pathname : location.pathname + "/";
// frames: frames drawn; framesReceived; framesSkipped: received but never drawn (a newer one came
// before the next animation frame); renders: 3-D view draws
const stats = window.consoleStats = { latencies: [], byKind: {}, frames: 0, framesReceived: 0, framesSkipped: 0, renders: 0,
                                      frameTimes: [], three: "loading", messages: 0, lastSeq: 0, gaps: 0, plansShown: [], failuresShown: 0 };
const $ = (id) => document.getElementById(id);
const plans = {};
let current = 0, state = {}, ws = null, controlsOn = false, live = false;
const running = new Map(); // "plan:step:atom" -> state

function esc(s) { return String(s).replace(/[&<>"]/g, c => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c])); }

function feed(cls, text, t) {
  const li = document.createElement("li");
  li.className = cls;
  li.innerHTML = (t != null ? `<span class="small">${Number(t).toFixed(2)} s</span> ` : "") + esc(text);
  $("feed").prepend(li);
}

// ---------------------------------------------------------------- plan timeline
function renderPlan(v) {
  const p = plans[v]; if (!p) return;
  $("plan-title").textContent = `${v} (${p.actions.length} actions, ${p.status}${p.optimal ? ", optimal" : ""})`;
  $("plan-reason").textContent = p.reason || "";
  const arms = ["psm1", "psm2"], maxStep = Math.max(0, ...p.actions.map(a => a.step));
  const tl = $("timeline"); tl.innerHTML = "";
  for (const arm of arms) {
    const lane = document.createElement("div"); lane.className = "lane"; lane.dataset.arm = arm;
    lane.innerHTML = `<span class="arm">${arm}</span>`;
    for (let s = 1; s <= maxStep; s++) {
      const acts = p.actions.filter(a => a.step === s && a.arm === arm);
      if (!acts.length) { const g = document.createElement("span"); g.className = "act gap"; g.textContent = `${s}`; lane.appendChild(g); continue; }
      for (const a of acts) {
        const el = document.createElement("span");
        const key = `${v}:${a.step}:${a.atom}`;
        el.className = "act " + (running.get(key) || "pending"); el.dataset.key = key; el.title = (a.enabled_by || []).join(", ");
        el.textContent = `${a.step}. ${a.atom}`; lane.appendChild(el);
      }
    }
    tl.appendChild(lane);
  }
  if (!p.actions.length) tl.textContent = p.status === "plan" ? "goal reached: nothing left to do" : `no plan (${p.status})`;
}
function markAction(rec, st) {
  const key = `${rec.plan}:${rec.step}:${rec.atom}`; running.set(key, st);
  const el = document.querySelector(`.act[data-key="${CSS.escape(key)}"]`);
  if (el) el.className = "act " + st;
}

// ---------------------------------------------------------------- status and controls
function renderState() {
  const st = $("status");
  let text = "running", cls = "running";
  if (state.replay) { text = state.ended ? "replay ended" : "replay"; cls = state.ended ? "ended" : "running"; }
  else if (state.ended) { text = state.aborted ? "aborted, ended" : "ended"; cls = state.aborted ? "aborted" : "ended"; }
  else if (state.paused) { text = "paused: the arms hold"; cls = "paused"; }
  else if (state.waiting_for) { text = `holding: waiting for ${state.waiting_for}`; cls = "waiting"; }
  st.textContent = text; st.className = "status " + cls; st.dataset.state = cls;
  const live = controlsOn && !state.ended && !state.replay;
  document.querySelectorAll("#controls button").forEach(b => { b.disabled = !live; });
  $("approve").disabled = !(live && String(state.waiting_for || "").startsWith("approval"));
  $("approve-mode").disabled = !live; $("approve-mode").checked = !!state.approve_plans;
  $("resume").disabled = !(live && (state.paused || state.step_mode));
}
function send(obj) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(obj)); }
document.querySelectorAll("[data-control]").forEach(b => b.addEventListener("click", () => {
  const c = b.dataset.control;
  if (c === "approve") {
    const m = /approval of plan (\d+)/.exec(state.waiting_for || "");
    send({ control: "approve", plan: m ? Number(m[1]) : current });
  } else send({ control: c });
}));
document.querySelectorAll("[data-inject]").forEach(b => b.addEventListener("click", () => send({ control: "inject", kind: b.dataset.inject })));
$("approve-mode").addEventListener("change", e => send({ control: e.target.checked ? "approve_mode_on" : "approve_mode_off" }));

// ---------------------------------------------------------------- 3D view (three.js, vendored)
function bytesOf(b64) { const s = atob(b64), out = new Uint8Array(s.length); for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i); return out; }
// the frame's cloud as Float32Array [x, y, z, ...] (m): int16 in base64 (schema 2) or a JSON list (schema 1 recordings)
function cloudOf(d) {
  if (d.cloud_i16) {
    const b = bytesOf(d.cloud_i16), q = new Int16Array(b.buffer, 0, b.length >> 1), f = new Float32Array(q.length), u = d.cloud_unit_m;
    for (let i = 0; i < q.length; i++) f[i] = q[i] * u;
    return f;
  }
  return d.cloud ? Float32Array.from(d.cloud) : null;
}
function cloudColours(d) {
  if (d.cloud_rgb_u8) return bytesOf(d.cloud_rgb_u8);
  return d.cloud_rgb ? Uint8Array.from(d.cloud_rgb) : null;
}

let view = null;
// WebGL drawn by the CPU (SwiftShader, as in the tests; llvmpipe): no multisampling there, where
// it costs about 5 ms of CPU a frame (benchmarks/console_page_cost.py); a GPU keeps it
function softwareGL() {
  const gl = document.createElement("canvas").getContext("webgl");
  const ext = gl && gl.getExtension("WEBGL_debug_renderer_info");
  const name = ext ? String(gl.getParameter(ext.UNMASKED_RENDERER_WEBGL)) : "";
  if (gl) gl.getExtension("WEBGL_lose_context")?.loseContext();
  stats.gl = name;
  return /swiftshader|llvmpipe|softpipe|software/i.test(name);
}
const pending3d = {};
import("three").then(async (THREE) => {
  const { OrbitControls } = await import("three/addons/controls/OrbitControls.js");
  const host = $("scene3d");
  let renderer;
  try { renderer = new THREE.WebGLRenderer({ antialias: !softwareGL(), preserveDrawingBuffer: true }); }
  catch (e) { stats.three = "no-webgl"; $("scene-info").textContent = "3D view unavailable: this browser has no WebGL (" + e.message + ")"; return; }
  renderer.setSize(host.clientWidth, host.clientHeight); host.appendChild(renderer.domElement);
  const scene = new THREE.Scene(); scene.background = new THREE.Color(0x20242c);
  const cam = new THREE.PerspectiveCamera(40, host.clientWidth / host.clientHeight, 0.005, 5);
  cam.up.set(0, 0, 1); cam.position.set(0.0, -0.28, 0.22);
  const controls = new OrbitControls(cam, renderer.domElement); controls.target.set(0, 0, 0.01);
  scene.add(new THREE.AmbientLight(0xffffff, 1.2)); const dl = new THREE.DirectionalLight(0xffffff, 1.5); dl.position.set(0.1, -0.2, 0.5); scene.add(dl);
  const board = new THREE.Mesh(new THREE.PlaneGeometry(0.20, 0.14), new THREE.MeshStandardMaterial({ color: 0x8a8f99, transparent: true, opacity: 0.35 }));
  scene.add(board); scene.add(new THREE.AxesHelper(0.03));
  const groups = {}; for (const g of ["cloud", "rings", "tips", "pegs", "targets", "paths"]) { groups[g] = new THREE.Group(); scene.add(groups[g]); }
  const ringColour = { red: 0xe53935, green: 0x2e9e3a, blue: 0x2f5bff, yellow: 0xf2c200 };
  const armColour = { psm1: 0xff7ad9, psm2: 0x6ee7ff };
  // Every object is made once and then updated in place. A frame used to make a new cloud,
  // rings and arrows and dispose of the old ones: disposing of a material whose shader
  // program nobody else used deletes the program, so each frame compiled and linked the
  // same shaders again (costly where WebGL is software, as in the tests).
  const torus = new THREE.TorusGeometry(0.007, 0.0015, 10, 40), tipBall = new THREE.SphereGeometry(0.0022, 12, 8);
  const diamond = new THREE.OctahedronGeometry(0.002), targetMaterial = new THREE.MeshBasicMaterial({ color: 0xffffff });
  const materials = {}, lineMaterials = {};
  const material = (hex) => materials[hex] || (materials[hex] = new THREE.MeshStandardMaterial({ color: hex }));
  const lineMaterial = (hex) => lineMaterials[hex] || (lineMaterials[hex] = new THREE.LineBasicMaterial({ color: hex }));
  const cloudMaterial = new THREE.PointsMaterial({ size: 0.0012, vertexColors: true });
  let cloud = null;  // THREE.Points; its buffers are reused while the frame's points fit in them
  const setCloud = (pts, cols) => {
    const n = pts.length / 3;
    if (!cloud || cloud.userData.capacity < n) {
      if (cloud) { groups.cloud.remove(cloud); cloud.geometry.dispose(); }
      const geo = new THREE.BufferGeometry();
      geo.setAttribute("position", new THREE.BufferAttribute(new Float32Array(3 * n), 3).setUsage(THREE.DynamicDrawUsage));
      geo.setAttribute("color", new THREE.BufferAttribute(new Uint8Array(3 * n), 3, true).setUsage(THREE.DynamicDrawUsage));  // uint8, normalised
      cloud = new THREE.Points(geo, cloudMaterial);
      cloud.frustumCulled = false;  // the bounding sphere is not recomputed as the points change
      cloud.userData.capacity = n; groups.cloud.add(cloud);
    }
    const pos = cloud.geometry.attributes.position, col = cloud.geometry.attributes.color;
    pos.array.set(pts); pos.needsUpdate = true;
    if (cols && cols.length === pts.length) col.array.set(cols); else col.array.fill(255);  // white without colours
    col.needsUpdate = true;
    cloud.geometry.setDrawRange(0, n);
  };
  const rings = {}, tips = {};  // colour -> {mesh, arrow}; arm -> mesh
  const z = new THREE.Vector3(0, 0, 1), n = new THREE.Vector3();
  let dirty = true, info = "";
  view = {
    get dirty() { return dirty; },
    render() { renderer.render(scene, cam); dirty = false; stats.renders++; },
    frame(d) {
      const pts = cloudOf(d);
      if (pts) setCloud(pts, cloudColours(d));
      for (const r of Object.values(rings)) { r.mesh.visible = r.arrow.visible = false; }
      for (const [c, r] of Object.entries(d.rings || {})) {
        const hex = ringColour[c] || 0xffffff;
        const o = rings[c] || (rings[c] = { mesh: new THREE.Mesh(torus, material(hex)), arrow: new THREE.ArrowHelper(z, z, 0.018, hex) });
        if (!o.mesh.parent) groups.rings.add(o.mesh, o.arrow);
        n.set(...r.normal).normalize();
        o.mesh.position.set(...r.centre); o.mesh.quaternion.setFromUnitVectors(z, n);
        o.arrow.position.set(...r.centre); o.arrow.setDirection(n);
        o.mesh.visible = o.arrow.visible = true;
      }
      for (const m of Object.values(tips)) m.visible = false;
      for (const [a, p] of Object.entries(d.tips || {})) {
        const m = tips[a] || (tips[a] = groups.tips.add(new THREE.Mesh(tipBall, material(armColour[a] || 0xffffff))).children.at(-1));
        m.position.set(...p); m.visible = true;
      }
      if (d.pegs && !groups.pegs.children.length) {
        const peg = new THREE.CylinderGeometry(0.002, 0.002, 0.025, 12);
        for (const [k, xy] of Object.entries(d.pegs)) {
          const m = new THREE.Mesh(peg, material(ringColour[k] || 0x9e9e9e));
          m.rotation.x = Math.PI / 2; m.position.set(xy[0], xy[1], 0.0125); groups.pegs.add(m);
        }
      }
      dirty = true;
      const text = `cloud ${pts ? pts.length / 3 : 0} points; rings ${Object.keys(d.rings || {}).join(", ") || "none"}; tips ${Object.keys(d.tips || {}).join(", ")}; grey dots pegs, arrows ring normals, spheres tool tips, lines planned paths, diamonds targets`;
      if (text !== info) $("scene-info").textContent = info = text;  // an unchanged text is not laid out again
    },
    path(d) {
      for (const pts of d.paths) {
        const geo = new THREE.BufferGeometry().setFromPoints(pts.map(p => new THREE.Vector3(...p)));
        const line = new THREE.Line(geo, lineMaterial(armColour[d.arm] || 0xffffff));
        line.userData.atom = d.atom; groups.paths.add(line);
        while (groups.paths.children.length > 6) { const old = groups.paths.children[0]; groups.paths.remove(old); old.geometry.dispose(); }
      }
      dirty = true; schedule();
    },
    target(rec) {
      if (!rec.grasp_point_mm) return;
      const m = new THREE.Mesh(diamond, targetMaterial);
      m.position.set(...rec.grasp_point_mm.map(v => v / 1000)); groups.targets.add(m);
      while (groups.targets.children.length > 4) groups.targets.remove(groups.targets.children[0]);
      dirty = true; schedule();
    },
    objects() {
      const shown = (g) => g.children.filter(c => c.visible).length;
      return Object.fromEntries(Object.entries(groups).map(([k, g]) => [k, shown(g)]));
    },
    // the shader programs in use, by id (a new id: a program compiled again) and the geometries
    programs() { return renderer.info.programs.map(p => p.id); },
    geometries() { return renderer.info.memory.geometries; },
    antialias() { return renderer.getContext().getContextAttributes().antialias; },
    // the cloud drawn: its point count and its first k points (m, world frame)
    cloud(k = 10) { return cloud ? { count: cloud.geometry.drawRange.count, first: Array.from(cloud.geometry.attributes.position.array.subarray(0, 3 * k)) } : null; },
  };
  controls.addEventListener("change", () => { dirty = true; schedule(); });
  window.consoleView = view;  // for the tests and benchmarks (objects shown, draws)
  stats.three = "ok"; $("scene-info").textContent = `three.js r${THREE.REVISION}, waiting for a frame`;
  if (pending3d.path) view.path(pending3d.path);
  if (shown) view.frame(shown.d);  // the frame drawn before three.js had loaded
  schedule();
}).catch(e => { stats.three = "error: " + e.message; $("scene-info").textContent = "3D view unavailable: three.js did not load (run make setup to vendor it): " + e.message; });

// ---------------------------------------------------------------- drawing, once per animation frame
// A frame message is not drawn when it comes: it waits for the next animation frame, and a
// newer frame coming first replaces it. The page never falls behind the stream (when drawing
// is slower than the frames come, the frames in between are skipped, counted in
// stats.framesSkipped, and the page shows the latest), and the 3-D view is drawn at most
// once per animation frame, and only when something in it changed.
let nextFrame = null, shown = null, scheduled = false;
const timing = [];  // [kind, emitted] of the messages handled since the last animation frame
function schedule() { if (!scheduled) { scheduled = true; requestAnimationFrame(draw); } }
function draw() {
  scheduled = false;
  const f = nextFrame; nextFrame = null;
  if (f) {
    shown = f;
    const d = f.d;
    $("camera").src = "data:image/jpeg;base64," + d.jpeg;
    $("camera-info").textContent = `frame at ${Number(f.t).toFixed(2)} s, ${d.width}×${d.height}; rings seen: ${Object.keys(d.rings || {}).join(", ") || "none"}` +
      (stats.framesSkipped ? `; ${stats.framesSkipped} frames skipped (the page drew the latest)` : "");
    stats.frames++; stats.frameTimes.push(performance.timeOrigin + performance.now());
    if (view) view.frame(d);
    if (f.emitted) timing.push(["frame", f.emitted]);
  }
  if (view && view.dirty) view.render();
  // event to screen: now (the drawing is submitted in this animation frame) minus the event's time
  const now = performance.timeOrigin + performance.now();
  for (const [kind, emitted] of timing.splice(0)) {
    const lat = now - emitted;
    stats.latencies.push(lat); (stats.byKind[kind] = stats.byKind[kind] || []).push(lat);
  }
}

// ---------------------------------------------------------------- messages
const handlers = {
  hello(d) { live = true; controlsOn = !!d.controls; if (d.schema !== SCHEMA) feed("failure", `server speaks ${d.schema}, this page ${SCHEMA}`); renderState(); },
  state(d) { state = d; renderState(); if (d.error) feed("failure", d.error); },
  episode(d) { feed("", `episode: scenario ${d.scenario}, ${d.mode}, seed ${d.seed}, sensor ${d.sensor}`, d.t); },
  calibration(d) { feed("", `calibration at start ${d.accepted ? "accepted" : "rejected"}${d.reason ? ": " + d.reason : ""}`, d.t); },
  sense(d) {
    $("facts").innerHTML = (d.facts || []).map(f => `<li>${esc(f)}</li>`).join("") || "<li>(no facts)</li>";
    $("facts-t").textContent = `at ${Number(d.t).toFixed(2)} s` + (d.sensor ? `, sensor: ${d.sensor}` : "");
  },
  plan(d) {
    plans[d.version] = d; current = d.version; stats.plansShown.push(d.version); renderPlan(d.version);
    feed("plan", `plan ${d.version} (${d.actions.length} actions): ${d.reason || ""}` + (d.explanation && d.explanation.length ? " — " + d.explanation[0] : ""), d.t);
  },
  action_start(d) { markAction(d, "running"); feed("", d.why || d.atom, d.t); },
  action_end(d) { if (!d.helper) markAction(d, d.status); if (d.status !== "done" && !d.helper) feed("failure", `${d.atom} ${d.status}`, d.t); },
  target(d) { if (view) view.target(d); },
  failure(d) { stats.failuresShown++; feed("failure", `failure (${d.kind}) in ${d.action || "-"}: ${d.message}`, d.t); },
  recovery(d) { feed("", `recovery after ${d.after}: ${d.did}; new plan ${d.new_plan}`, d.t); },
  scene_change(d) { feed("failure", `scene change: ${d.message || ""} ${d.decision || ""}`, d.t); },
  observation(d) { if (d.message) feed("", "observed: " + d.message, d.t); },
  correction(d) { const li = document.createElement("li"); li.textContent = `${Number(d.t).toFixed(2)} s ${d.kind}: ${d.message}`; $("corrections").prepend(li); feed("", "correction: " + d.message, d.t); },
  control(d) { const li = document.createElement("li"); li.textContent = `${d.at_utc} ${d.who}: ${d.action} — ${d.detail}`; $("control-log").prepend(li); feed("control", `control: ${d.action} by ${d.who}: ${d.detail}`, d.t); },
  // the simulator's fault log (ground truth, never read by the supervisor): what an injection did
  fault(d) { feed("fault", `simulator: ${d.kind} ${d.fired ? "fired" : "did not fire"}: ${d.detail}`, d.t); },
  supervisor_end(d) { feed(d.success ? "plan" : "failure", `supervisor ${d.success ? "succeeded" : "stopped"} (${d.stop}): ${d.reason}`, d.t); },
  result(d) { feed(d.success ? "plan" : "failure", `result: ${d.reason}`, d.t); },
  frame(d, m) {
    stats.framesReceived++;
    if (nextFrame) stats.framesSkipped++;  // received, never drawn: a newer frame came first
    nextFrame = { d, t: m.t, emitted: live && m.emitted };
    schedule();
  },
  path(d) { if (view) view.path(d); else pending3d.path = d; },
};

function onMessage(ev) {
  const m = JSON.parse(ev.data);
  stats.messages++;
  if (live && m.seq > stats.lastSeq + 1 && m.kind !== "hello") stats.gaps++;
  if (m.kind !== "hello") stats.lastSeq = Math.max(stats.lastSeq, m.seq);
  const h = handlers[m.kind];
  if (h) h(m.data, m);
  if (m.t != null) $("clock").textContent = `t = ${Number(m.t).toFixed(2)} s`;
  if (!live) return;  // the history sent on connecting (before the hello): rendered, not timed
  if (m.emitted && m.kind !== "hello" && m.kind !== "frame") { timing.push([m.kind, m.emitted]); schedule(); }
}

function connect() {
  ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}${base}ws`);
  ws.onmessage = onMessage;
  ws.onopen = () => { stats.connected = true; };
  ws.onclose = () => { stats.connected = false; controlsOn = false; $("status").textContent = state.ended ? "ended (server closed)" : "disconnected"; renderState(); };
}
renderState();
connect();
