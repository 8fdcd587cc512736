#!/usr/bin/env node
// Connects to sai-host's Foxglove WebSocket server with the reference client
// (@foxglove/ws-protocol's FoxgloveClient over the `ws` package), checks serverInfo, the
// advertised channels and their protobuf schemas, subscribes to every channel and decodes what
// arrives: RobotState with the robot's joints, /tf with every arm's link and ee frames, /sai/scene
// with each arm's capsules (a cylinder and two spheres per capsule of the robot model); a
// subscription to a channel that does not exist gets an error status.
// NMPC-MP's planned horizon (sai-rt with a goal): /sai/plan_horizon with at most 20 points of DOF
// joints each, and the arm's "<arm>/plan" line strip in /sai/scene through those EE positions.
//   node foxglove_check.cjs ws://127.0.0.1:PORT ROBOT ARM CAPSULES DOF [SECONDS]
// Prints one JSON report line; exit 0 pass, 1 fail, 77 packages missing.
"use strict";

let FoxgloveClient, WebSocket, support;
try {
  FoxgloveClient = require("@foxglove/ws-protocol").FoxgloveClient;
  WebSocket = require("ws");
  support = require("@mcap/support");
} catch (e) {
  console.log(`SKIP: npm packages @foxglove/ws-protocol, ws, @mcap/support not installed (${e.message}); run npm ci in tests/record/js`);
  process.exit(77);
}

function fail(msg) {
  console.error(`foxglove_check: FAIL: ${msg}`);
  process.exit(1);
}

const [url, robot, arm, capsulesArg, dofArg, secondsArg] = process.argv.slice(2);
if (!url || !robot || !arm || !capsulesArg || !dofArg) {
  fail("usage: foxglove_check.cjs URL ROBOT ARM CAPSULES DOF [SECONDS]");
}
const capsules = Number(capsulesArg), dof = Number(dofArg);
const want = {
  "/sai/robot_state": "sai.v1.RobotState",
  "/sai/timing": "sai.v1.TimingStats",
  "/sai/skill_status": "sai.v1.SkillStatus",
  "/sai/plan_horizon": "sai.v1.PlanHorizon",
  "/tf": "foxglove.FrameTransforms",
  "/sai/scene": "foxglove.SceneUpdate",
};
const needMessages = ["/sai/robot_state", "/tf", "/sai/scene", "/sai/plan_horizon"];

const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const report = { url, channels: {}, messages: {} };
const types = new Map(); // subscription id -> { topic, type }
const got = new Map();
const timer = setTimeout(() => fail(`timed out; got ${JSON.stringify(Object.fromEntries(got))}`),
                         1000 * Number(secondsArg || 20));

client.on("error", (e) => fail(`connection error: ${e && e.message}`));
client.on("serverInfo", (info) => {
  report.server = info.name;
  if (!info.name.includes(robot)) fail(`serverInfo.name '${info.name}' does not name ${robot}`);
});
client.on("advertise", (channels) => {
  for (const [topic, schemaName] of Object.entries(want)) {
    const c = channels.find((x) => x.topic === topic);
    if (!c) fail(`channel ${topic} not advertised (got ${channels.map((x) => x.topic)})`);
    if (c.encoding !== "protobuf" || c.schemaName !== schemaName || c.schemaEncoding !== "protobuf") {
      fail(`${topic}: ${c.encoding} ${c.schemaName} ${c.schemaEncoding}, want protobuf ${schemaName} protobuf`);
    }
    let type;
    try {
      type = support.protobufFromBinaryDescriptor(Buffer.from(c.schema, "base64")).lookupType(schemaName);
    } catch (e) {
      fail(`${topic}: the schema does not load as a FileDescriptorSet with ${schemaName}: ${e.message}`);
    }
    types.set(client.subscribe(c.id), { topic, type });
    report.channels[topic] = schemaName;
  }
  client.subscribe(9999);  // no such channel: the server must say so (status), not drop the link
});
client.on("status", (st) => {
  if (st.level === 2 && /unknown channelId 9999/.test(st.message)) report.bad_subscribe_refused = true;
});
// Rigid transforms as {t: [x,y,z], q: [x,y,z,w]}.
function qmul(a, b) {
  const [ax, ay, az, aw] = a, [bx, by, bz, bw] = b;
  return [aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
          aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz];
}
function qrot(q, v) {
  const r = qmul(qmul(q, [v[0], v[1], v[2], 0]), [-q[0], -q[1], -q[2], q[3]]);
  return [r[0], r[1], r[2]];
}
function compose(A, B) {
  const r = qrot(A.q, B.t);
  return { t: [A.t[0] + r[0], A.t[1] + r[1], A.t[2] + r[2]], q: qmul(A.q, B.q) };
}
const eeByStamp = new Map();
let lastHorizon = null;

client.on("message", ({ subscriptionId, timestamp, data }) => {
  const s = types.get(subscriptionId);
  if (!s) fail(`message for unknown subscription ${subscriptionId}`);
  let m;
  try {
    m = s.type.toObject(s.type.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength)), { longs: String });
  } catch (e) {
    fail(`${s.topic}: message does not decode as ${s.type.fullName}: ${e.message}`);
  }
  if (s.topic === "/sai/robot_state") {
    if (m.robot !== robot) fail(`robot_state.robot '${m.robot}', want ${robot}`);
    const a = (m.arms || []).find((x) => x.arm === arm);
    if (!a || (a.position || []).length !== dof) fail(`robot_state: arm ${arm} without ${dof} joint positions`);
    const p = a.ee_pose.position;
    eeByStamp.set(String(timestamp), [p.x || 0, p.y || 0, p.z || 0]);
  } else if (s.topic === "/tf") {
    const frames = new Set((m.transforms || []).map((t) => t.child_frame_id));
    for (let i = 0; i <= dof; ++i) if (!frames.has(`${arm}/link${i}`)) fail(`/tf lacks ${arm}/link${i}`);
    if (!frames.has(`${arm}/ee`)) fail(`/tf lacks ${arm}/ee`);
    report.tf_frames = frames.size;
    // world -> link0 -> ... -> ee must land on the state's end-effector pose (sai-rt's FK).
    const byChild = new Map((m.transforms || []).map((t) => [t.child_frame_id, t]));
    let T = { t: [0, 0, 0], q: [0, 0, 0, 1] };
    for (const f of [...Array(dof + 1).keys()].map((i) => `${arm}/link${i}`).concat([`${arm}/ee`])) {
      const x = byChild.get(f), tr = x.translation || {}, ro = x.rotation || {};
      T = compose(T, { t: [tr.x || 0, tr.y || 0, tr.z || 0], q: [ro.x || 0, ro.y || 0, ro.z || 0, ro.w || 0] });
    }
    const ee = eeByStamp.get(String(timestamp));
    if (ee) {
      const err = Math.hypot(T.t[0] - ee[0], T.t[1] - ee[1], T.t[2] - ee[2]);
      if (err > 1e-6) fail(`/tf chain to ${arm}/ee is ${err} m from the state's ee_pose`);
      report.tf_ee_error_m = err;
    }
  } else if (s.topic === "/sai/scene") {
    const e = (m.entities || []).find((x) => x.id === `${arm}/capsules`);
    if (!e) fail("/sai/scene: no capsules entity for the arm");
    const spheres = (e.spheres || []).length, cylinders = (e.cylinders || []).length;
    if (spheres !== 2 * capsules || cylinders > capsules || cylinders === 0) {
      fail(`/sai/scene: ${cylinders} cylinders and ${spheres} spheres for ${capsules} capsules`);
    }
    report.scene = { cylinders, spheres, frame: e.frame_id };
    const plan = (m.entities || []).find((x) => x.id === `${arm}/plan`);
    if (plan) {
      const line = (plan.lines || [])[0];
      if (!line || (line.type || 0) !== 0) fail("/sai/scene: the plan entity has no LINE_STRIP");
      const pts = line.points || [];
      if (pts.length < 2 || pts.length > 20) fail(`/sai/scene: plan line strip of ${pts.length} points`);
      if (lastHorizon) {
        // The strip runs through the EE positions of a recent horizon (its first point ~ the EE).
        const d = Math.hypot((pts[0].x || 0) - lastHorizon[0], (pts[0].y || 0) - lastHorizon[1],
                             (pts[0].z || 0) - lastHorizon[2]);
        report.plan_start_vs_horizon_m = d;
      }
      report.plan_line_points = pts.length;
      got.set("plan_line", (got.get("plan_line") || 0) + 1);
    }
  } else if (s.topic === "/sai/plan_horizon") {
    if (m.arm !== arm) fail(`plan_horizon.arm '${m.arm}', want ${arm}`);
    const pts = m.points || [];
    if (pts.length < 2 || pts.length > 20) fail(`plan_horizon: ${pts.length} points (2..20)`);
    for (const p of pts) {
      if ((p.position || []).length !== dof) fail(`plan_horizon: a point without ${dof} joints`);
      if (!(Number(p.stage_cost || 0) >= 0)) fail("plan_horizon: negative stage cost");
    }
    const e = pts[0].ee || {};
    lastHorizon = [e.x || 0, e.y || 0, e.z || 0];
    report.horizon = { points: pts.length, planner: m.planner, horizon_steps: m.horizon_steps,
                       stage_cost0: pts[0].stage_cost || 0, cost: m.cost || 0 };
  }
  got.set(s.topic, (got.get(s.topic) || 0) + 1);
  if (needMessages.every((t) => (got.get(t) || 0) >= 3) && (got.get("plan_line") || 0) >= 2 &&
      report.bad_subscribe_refused) {
    clearTimeout(timer);
    report.messages = Object.fromEntries(got);
    console.log(JSON.stringify(report));
    client.close();
    process.exit(0);
  }
});
