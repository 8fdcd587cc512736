// sai web operator console (issue 19 §3, docs/web.md): one WebSocket to sai-host carrying
// protobuf-JSON sai.v1.Frames (host/web/web_server.hpp). Everything the robot does comes from
// sai-host's telemetry; every action is a request that sai-host's gateway validates exactly as
// a ZMQ client's, so this page holds no safety logic of its own beyond sending e-stop eagerly.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import uPlot from 'uplot';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.hash.slice(1));
const token = params.get('token') || '';
// #lite=1: no antialiasing and at most 4 frames/s, for software GL (a browser without a GPU, the
// headless test on a loaded machine).
const lite = params.get('lite') === '1';

// What the page knows, also for the browser test (tests/web/console_check.mjs) and the devtools.
const sai = {
  session: null, role: 'connecting', welcome: null, state: null, status: null, skill: null,
  pour: null, holdsLease: false, replies: 0, errors: [], scenes: 0, lastScene: null,
  jogsSent: 0, pickedJoint: 0, connected: false, estopReplies: [],
};
window.saiConsole = sai;

// ---------------------------------------------------------------- connection and requests
let ws = null;
let nextId = 1;
const pending = new Map();

function connect() {
  const url = `ws://${location.host}/ws` + (token ? `?token=${encodeURIComponent(token)}` : '');
  ws = new WebSocket(url);
  ws.onopen = () => { sai.connected = true; badge('link', 'connected', 'ok'); };
  ws.onclose = () => {
    sai.connected = false;
    sai.holdsLease = false;
    badge('link', 'disconnected: retrying', 'bad');
    for (const [, p] of pending) p.resolve({ error: { code: 'RT_UNAVAILABLE', message: 'disconnected' } });
    pending.clear();
    setTimeout(connect, 1000);
  };
  ws.onmessage = (ev) => {
    let m;
    try { m = JSON.parse(ev.data); } catch { return; }
    if (m.type === 'session') onSession(m);
    else if (m.type === 'reply') onReply(m.id, m.frame);
    else if (m.type === 'telemetry') onTelemetry(m.frame);
    else if (m.type === 'scene') { onScene(m.scene); onTf(m.tf); }
  };
}

// Sends one Frame body; resolves with the reply Frame (every request gets exactly one).
function request(body, what) {
  if (!ws || ws.readyState !== WebSocket.OPEN || !sai.session) {
    return Promise.resolve({ error: { code: 'RT_UNAVAILABLE', message: 'not connected' } });
  }
  const id = nextId++;
  const frame = { header: { version: sai.session.protocol_version, source: 'web-console' }, ...body };
  ws.send(JSON.stringify({ id, frame }));
  return new Promise((resolve) => pending.set(id, { resolve, what: what || Object.keys(body)[0] }));
}
sai.request = request;

function onReply(id, frame) {
  const p = pending.get(id);
  pending.delete(id);
  sai.replies++;
  const what = p ? p.what : `#${id}`;
  if (frame.error) {
    const e = { what, code: frame.error.code, message: frame.error.message };
    sai.errors.push(e);
    if (sai.errors.length > 200) sai.errors.shift();
    $('last-error').textContent = `${what} refused: ${e.code}: ${e.message}`;
    $('last-error').dataset.code = e.code;
    log(`${what}: ${e.code} ${e.message}`, true);
  } else if (what !== 'jog' && what !== 'status_request' && what !== 'lease-renew') {
    log(`${what}: ${frame.ok ? (frame.ok.detail || 'ok') : Object.keys(frame).filter((k) => k !== 'header')[0]}`);
  }
  if (p) p.resolve(frame);
}

function log(text, err) {
  const li = document.createElement('li');
  li.textContent = `${new Date().toLocaleTimeString()} ${text}`;
  if (err) li.className = 'err';
  const l = $('log');
  l.prepend(li);
  while (l.children.length > 50) l.lastChild.remove();
}

function badge(id, text, cls) {
  const b = $(id);
  b.textContent = text;
  b.className = 'badge' + (cls ? ' ' + cls : '');
}

async function onSession(s) {
  sai.session = s;
  sai.role = s.role;
  document.body.dataset.role = s.role;
  $('robot').textContent = s.robot;
  badge('role', s.role, s.role === 'operator' ? 'ok' : 'warn');
  if (s.auth_error) {
    $('auth-error').hidden = false;
    $('auth-error').textContent = `operator token refused (${s.auth_error}): observing only`;
  }
  buildArms(s.arms);
  const r = await request({
    hello: { client_name: s.role === 'operator' ? 'web-operator' : 'web-observer',
      client_version: '0.1.0', role: s.role === 'operator' ? 'ROLE_OPERATOR' : 'ROLE_OBSERVER' } });
  if (r.welcome) sai.welcome = r.welcome;
}

// ---------------------------------------------------------------- lease, e-stop, reset, mode
// A renewal answered after a newer acquire or release says nothing about the lease now.
let leaseEpoch = 0;
async function takeLease() {
  leaseEpoch++;
  const r = await request({ lease: { action: 'ACQUIRE' } }, 'lease');
  sai.holdsLease = !!(r.lease_reply && r.lease_reply.held);
  showLease();
}
async function releaseLease() {
  leaseEpoch++;
  sai.holdsLease = false;
  await request({ lease: { action: 'RELEASE' } }, 'lease-release');
  showLease();
}
function showLease(holder) {
  if (sai.holdsLease) badge('lease', 'lease: yours', 'ok');
  else badge('lease', 'lease: ' + (holder || (sai.status && sai.status.lease_holder) || 'free'));
}
// The lease lapses when its holder is silent for lease_timeout_s: renew well inside it.
setInterval(async () => {
  if (!sai.holdsLease) return;
  const epoch = leaseEpoch;
  const r = await request({ lease: { action: 'RENEW' } }, 'lease-renew');
  if (epoch === leaseEpoch && !(r.lease_reply && r.lease_reply.held)) {
    sai.holdsLease = false;
    showLease();
  }
}, 250);
setInterval(async () => {
  const r = await request({ status_request: {} });
  if (r.status) {
    sai.status = r.status;
    if (!sai.holdsLease) showLease(r.status.lease_holder);
    $('mode').textContent = r.status.mode;
  }
}, 1000);

function estop() {
  // Sent at once, whatever the page thinks of the state; sai-host replies when sai-rt latched.
  request({ estop: {} }, 'estop').then((r) => {
    sai.estopReplies.push(r.error ? `${r.error.code}: ${r.error.message}` : 'ok');
    if (!r.error) log('e-stop confirmed by sai-rt');
  });
}
$('estop').onclick = estop;
$('reset').onclick = () => request({ reset: {} }, 'reset');
$('lease-take').onclick = takeLease;
$('lease-release').onclick = releaseLease;
$('mode-direct').onclick = () => request({ set_mode: { mode: 'MODE_DIRECT' } }, 'set_mode');
$('mode-shared').onclick = () => request({ set_mode: { mode: 'MODE_SHARED' } }, 'set_mode');
$('pour-start').onclick = () => request({ pour_request: {
  liquid: $('pour-liquid').value, target_g: Number($('pour-target').value),
  controller: $('pour-controller').value } }, 'pour_request');
$('pour-cancel').onclick = () => request({ pour_cancel: {} }, 'pour_cancel');

// ---------------------------------------------------------------- telemetry
function buildArms(arms) {
  const root = $('arms');
  root.textContent = '';
  for (const a of arms) {
    const div = document.createElement('div');
    div.innerHTML = `<div><b>${a.name}</b> <span id="state-${a.name}">-</span>
      <span id="reason-${a.name}"></span> <span id="estop-${a.name}"></span></div>`;
    const t = document.createElement('table');
    t.className = 'joints';
    for (let k = 0; k < a.dof; k++) {
      const tr = document.createElement('tr');
      tr.id = `row-${a.name}-${k}`;
      tr.innerHTML = `<td>q${k + 1}</td><td id="q-${a.name}-${k}">-</td><td>rad</td>` +
        `<td id="v-${a.name}-${k}">-</td><td>rad/s</td>`;
      t.appendChild(tr);
    }
    div.appendChild(t);
    div.insertAdjacentHTML('beforeend', `<div>end effector <span id="ee-${a.name}">-</span> m,
      goal <span id="goal-${a.name}">none</span> plan <span id="plan-${a.name}">-</span></div>`);
    root.appendChild(div);
  }
  showPicked();
}

const STATE_NAMES = { SAFETY_DISABLED: 'DISABLED', SAFETY_READY: 'READY', SAFETY_ENABLED: 'ENABLED',
  SAFETY_HOLD: 'HOLD', SAFETY_FAULT: 'FAULT' };

function onTelemetry(f) {
  if (f.robot_state) onState(f.robot_state);
  else if (f.skill_status) onSkill(f.skill_status);
  else if (f.pour_status) onPour(f.pour_status);
}

// The DOM follows the state at most every 100 ms (lite: 250 ms): repainting the page for every
// state costs a browser without a GPU more than the rest of the console together.
let lastDom = 0;
function onState(rs) {
  sai.state = rs;
  const now = performance.now();
  if (now - lastDom < (lite ? 250 : 100)) return;
  lastDom = now;
  showState(rs);
}
function showState(rs) {
  let latched = false;
  for (const a of rs.arms) {
    const st = STATE_NAMES[a.state] || a.state;
    const s = $(`state-${a.arm}`);
    if (!s) continue;
    s.textContent = st;
    s.className = `state-${st}`;
    $(`reason-${a.arm}`).textContent = a.reason ? `(${a.reason})` : '';
    $(`estop-${a.arm}`).textContent = a.estop_latched ? 'E-STOP LATCHED' : '';
    latched = latched || a.estop_latched;
    a.position.forEach((q, k) => {
      const c = $(`q-${a.arm}-${k}`);
      if (c) c.textContent = q.toFixed(4);
      const v = $(`v-${a.arm}-${k}`);
      if (v) v.textContent = (a.velocity[k] || 0).toFixed(3);
    });
    const p = a.ee_pose && a.ee_pose.position;
    if (p) $(`ee-${a.arm}`).textContent = `(${p.x.toFixed(3)}, ${p.y.toFixed(3)}, ${p.z.toFixed(3)})`;
    $(`goal-${a.arm}`).textContent = a.goal_active ? 'active' : 'none';
    $(`plan-${a.arm}`).textContent = a.plan_status || '-';
  }
  document.body.dataset.estop = latched ? 'latched' : 'clear';
  $('estop-banner').hidden = !latched;
  if (rs.mode) $('mode').textContent = rs.mode;
  plotState(rs);
}

function onSkill(s) {
  sai.skill = s;
  $('skill').textContent = s.skill || 'none';
  $('skill-conf').textContent = (s.posterior || 0).toFixed(2);
  $('skill-mode').textContent = s.mode || '-';
  $('skill-alpha').textContent = (s.alpha || 0).toFixed(2);
}

// PourStatus telemetry of sai-host's pour task (Frame field 43).
function onPour(p) {
  sai.pour = p;
  $('pour-phase').textContent = p.phase + (p.active ? '' : ' (final)');
  $('pour-measured').textContent = (p.measured_g || 0).toFixed(1);
  $('pour-target-shown').textContent = (p.target_g || 0).toFixed(1);
  $('pour-progress').value = p.target_g > 0 ? Math.min(1, (p.measured_g || 0) / p.target_g) : 0;
  $('pour-reason').textContent = p.reason || '';
}

// ---------------------------------------------------------------- joint plot (uPlot)
const PLOT_S = 20;
let plot = null;
let plotData = null;
let lastPlot = 0;
function plotState(rs) {
  const a = rs.arms[0];
  if (!a) return;
  const t = performance.now() / 1000;
  if (!plot) {
    const series = [{}];
    const colors = ['#1565c0', '#c62828', '#2e7d32', '#6a1b9a', '#ef6c00', '#00838f', '#5d4037', '#9e9d24'];
    a.position.forEach((_, k) => series.push({ label: `q${k + 1}`, stroke: colors[k % colors.length] }));
    plotData = [[]].concat(a.position.map(() => []));
    plot = new uPlot({ width: $('view').clientWidth, height: 180, title: `${a.arm} joint positions (rad)`,
      scales: { x: { time: false } }, series, axes: [{ label: 's' }, {}] }, plotData, $('chart'));
  }
  plotData[0].push(t);
  a.position.forEach((q, k) => plotData[k + 1].push(q));
  while (plotData[0].length && plotData[0][0] < t - PLOT_S) plotData.forEach((s) => s.shift());
  if (t - lastPlot > (lite ? 1 : 0.25)) { lastPlot = t; plot.setData(plotData); }
}

// ---------------------------------------------------------------- 3-D view (three.js)
const view = $('view');
let renderer;
try {
  renderer = new THREE.WebGLRenderer({ antialias: !lite, preserveDrawingBuffer: true });
} catch (e) {
  // No WebGL (a browser without GPU or software GL): the rest of the console still works.
  view.textContent = `3-D view unavailable: ${e.message}`;
  renderer = { domElement: document.createElement('canvas'), setSize() {}, setPixelRatio() {}, render() {} };
  sai.noWebGL = String(e.message);
}
renderer.setPixelRatio(lite ? 1 : window.devicePixelRatio);
renderer.setSize(view.clientWidth, view.clientHeight);
view.appendChild(renderer.domElement);
const scene3 = new THREE.Scene();
scene3.background = new THREE.Color(0xfafafa);
const camera = new THREE.PerspectiveCamera(45, view.clientWidth / view.clientHeight, 0.01, 50);
camera.up.set(0, 0, 1);  // the robot's world frame is z-up
camera.position.set(1.4, -1.4, 1.1);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0, 0, 0.35);
controls.update();
scene3.add(new THREE.HemisphereLight(0xffffff, 0x666666, 2.0));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(2, -1, 3);
scene3.add(sun);
const grid = new THREE.GridHelper(2, 20, 0x999999, 0xdddddd);
grid.rotation.x = Math.PI / 2;
scene3.add(grid);
scene3.add(new THREE.AxesHelper(0.2));

const unitCyl = new THREE.CylinderGeometry(0.5, 0.5, 1, 24).rotateX(Math.PI / 2);  // along z
const unitSphere = new THREE.SphereGeometry(0.5, 20, 14);
const unitCube = new THREE.BoxGeometry(1, 1, 1);
const pools = { cylinders: [], spheres: [], cubes: [] };
const geoms = { cylinders: unitCyl, spheres: unitSphere, cubes: unitCube };

function onScene(su) {
  requestRender();
  sai.scenes++;
  sai.lastScene = su;
  const used = { cylinders: 0, spheres: 0, cubes: 0 };
  for (const e of su.entities || []) {
    for (const kind of ['cylinders', 'spheres', 'cubes']) {
      for (const p of e[kind] || []) {
        const pool = pools[kind];
        let m = pool[used[kind]];
        if (!m) {
          m = new THREE.Mesh(geoms[kind], new THREE.MeshStandardMaterial({ transparent: true }));
          pool.push(m);
          scene3.add(m);
        }
        used[kind]++;
        m.visible = true;
        const pos = p.pose.position, q = p.pose.orientation;
        m.position.set(pos.x, pos.y, pos.z);
        m.quaternion.set(q.x, q.y, q.z, q.w);
        m.scale.set(p.size.x || 1e-3, p.size.y || 1e-3, p.size.z || 1e-3);
        const c = p.color || { r: 0.5, g: 0.5, b: 0.5, a: 1 };
        m.material.color.setRGB(c.r, c.g, c.b);
        m.material.opacity = c.a === undefined ? 1 : c.a;
      }
    }
  }
  for (const kind of Object.keys(pools)) {
    for (let i = used[kind]; i < pools[kind].length; i++) pools[kind][i].visible = false;
  }
}

// The kinematic chain as a line through the link frames (FrameTransforms: parent -> child).
const chainLine = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0x263238 }));
scene3.add(chainLine);
function onTf(tf) {
  if (!tf || !tf.transforms) return;
  const world = { world: new THREE.Matrix4() };
  const pts = [];
  for (const t of tf.transforms) {
    const parent = world[t.parent_frame_id];
    if (!parent) continue;
    const m = new THREE.Matrix4().compose(
      new THREE.Vector3(t.translation.x, t.translation.y, t.translation.z),
      new THREE.Quaternion(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w),
      new THREE.Vector3(1, 1, 1));
    world[t.child_frame_id] = parent.clone().multiply(m);
    pts.push(new THREE.Vector3().setFromMatrixPosition(world[t.child_frame_id]));
  }
  chainLine.geometry.setFromPoints(pts);
  sai.chainPoints = pts.map((p) => [p.x, p.y, p.z]);
}

// Click a goal: the point on the horizontal plane through the end effector, orientation kept.
const goalMarker = new THREE.Mesh(new THREE.SphereGeometry(0.015, 16, 12),
  new THREE.MeshStandardMaterial({ color: 0xff9800 }));
goalMarker.visible = false;
scene3.add(goalMarker);
renderer.domElement.addEventListener('click', (ev) => {
  if (!$('goal-mode').checked || !sai.state || !sai.session) return;
  const a = sai.state.arms[0];
  const r = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(((ev.clientX - r.left) / r.width) * 2 - 1, -((ev.clientY - r.top) / r.height) * 2 + 1);
  const ray = new THREE.Raycaster();
  ray.setFromCamera(ndc, camera);
  const plane = new THREE.Plane(new THREE.Vector3(0, 0, 1), -a.ee_pose.position.z);
  const hit = new THREE.Vector3();
  if (!ray.ray.intersectPlane(plane, hit)) return;
  goalMarker.position.copy(hit);
  goalMarker.visible = true;
  requestRender();
  $('goal-info').textContent = `goal (${hit.x.toFixed(3)}, ${hit.y.toFixed(3)}, ${hit.z.toFixed(3)})`;
  request({ goal: { arm: a.arm, pose: { position: { x: hit.x, y: hit.y, z: hit.z },
    orientation: a.ee_pose.orientation } } }, 'goal');
});

// Rendered only when something changed, at most ~15 (lite: 4) frames/s: software GL in a
// browser without a GPU is slow, and an idle page asks for no frames at all.
let dirty = false;
let renderQueued = false;
let lastRender = -1e9;
function requestRender() {
  dirty = true;
  if (renderQueued) return;
  renderQueued = true;
  const wait = Math.max(0, (lite ? 250 : 66) - (performance.now() - lastRender));
  setTimeout(() => requestAnimationFrame(() => {
    renderQueued = false;
    if (!dirty) return;
    dirty = false;
    lastRender = performance.now();
    renderer.render(scene3, camera);
  }), wait);
}
controls.addEventListener('change', requestRender);
requestRender();
window.addEventListener('resize', () => {
  renderer.setSize(view.clientWidth, view.clientHeight);
  camera.aspect = view.clientWidth / view.clientHeight;
  camera.updateProjectionMatrix();
  requestRender();
});

// ---------------------------------------------------------------- jog: keyboard and gamepad
const keys = { up: false, down: false };
function showPicked() {
  $('jog-joint').textContent = String(sai.pickedJoint + 1);
  document.querySelectorAll('table.joints tr').forEach((tr) => tr.classList.remove('picked'));
  if (sai.session) {
    const row = $(`row-${sai.session.arms[0].name}-${sai.pickedJoint}`);
    if (row) row.classList.add('picked');
  }
}
function pick(j) {
  const dof = sai.session ? sai.session.arms[0].dof : 1;
  sai.pickedJoint = Math.max(0, Math.min(dof - 1, j));
  showPicked();
}
window.addEventListener('keydown', (ev) => {
  if (ev.target && ev.target.tagName === 'INPUT' && ev.target.type !== 'range' && ev.target.type !== 'checkbox') return;
  if (ev.code === 'Space' || ev.key === 'Escape') { ev.preventDefault(); estop(); return; }
  if (ev.key >= '1' && ev.key <= '9') { pick(Number(ev.key) - 1); return; }
  if (ev.key === 'l' || ev.key === 'L') { takeLease(); return; }
  if (ev.key === 'ArrowUp' || ev.key === 'ArrowRight') { ev.preventDefault(); keys.up = true; }
  if (ev.key === 'ArrowDown' || ev.key === 'ArrowLeft') { ev.preventDefault(); keys.down = true; }
});
window.addEventListener('keyup', (ev) => {
  if (ev.key === 'ArrowUp' || ev.key === 'ArrowRight') keys.up = false;
  if (ev.key === 'ArrowDown' || ev.key === 'ArrowLeft') keys.down = false;
});
window.addEventListener('blur', () => { keys.up = false; keys.down = false; });
$('jog-speed').oninput = () => { $('jog-speed-value').textContent = Number($('jog-speed').value).toFixed(2); };

let jogSeq = 0;
let zeroJogs = 0;
let jogging = false;
const padPrev = [];
function gamepadAxes() {
  const pads = navigator.getGamepads ? navigator.getGamepads() : [];
  const pad = [...pads].find((p) => p && p.connected);
  $('gamepad').textContent = pad ? `gamepad: ${pad.id.slice(0, 40)}` : 'no gamepad';
  if (!pad) return null;
  const pressed = (i) => pad.buttons[i] && pad.buttons[i].pressed;
  const edge = (i) => { const now = pressed(i); const was = padPrev[i]; padPrev[i] = now; return now && !was; };
  if (edge(1)) estop();                       // B
  if (edge(0)) takeLease();                   // A
  if (edge(14)) pick(sai.pickedJoint - 1);    // D-pad left
  if (edge(15)) pick(sai.pickedJoint + 1);    // D-pad right
  const dz = (x) => (Math.abs(x) < 0.15 ? 0 : x);
  // left stick x, -y; right stick x, -y
  return [dz(pad.axes[0] || 0), -dz(pad.axes[1] || 0), dz(pad.axes[2] || 0), -dz(pad.axes[3] || 0)];
}
setInterval(() => {
  const axes = gamepadAxes();
  if (!sai.session || !sai.state) return;
  const arm = sai.session.arms[0];
  const speed = Number($('jog-speed').value);
  const v = new Array(arm.dof).fill(0);
  const key = (keys.up ? 1 : 0) - (keys.down ? 1 : 0);
  if (key) v[sai.pickedJoint] = key * speed * arm.vel_max[sai.pickedJoint];
  if (axes) {
    axes.forEach((x, i) => {
      const j = sai.pickedJoint + i;
      if (x && j < arm.dof) v[j] = x * speed * arm.vel_max[j];
    });
  }
  const moving = v.some((x) => x !== 0);
  if (moving && !jogging) {
    jogging = true;
    // As saictl jog: a hold left by a stale stream or a user hold is cleared first (never an
    // e-stop or a fault: those need the Reset button).
    const a = sai.state.arms.find((s) => s.arm === arm.name);
    if (a && a.state === 'SAFETY_HOLD' && !a.estop_latched &&
        (a.reason === 'stale-command' || a.reason === 'user-hold')) request({ reset: {} }, 'reset');
  }
  if (!moving && jogging) { jogging = false; zeroJogs = 3; }
  if (!moving && zeroJogs === 0) return;
  if (!moving) zeroJogs--;
  sai.jogsSent++;
  request({ jog: { arm: arm.name, velocity: v, sample_seq: ++jogSeq } }, 'jog');
}, 20);

connect();
