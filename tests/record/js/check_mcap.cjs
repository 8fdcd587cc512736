#!/usr/bin/env node
// Checks one sai recording with the official MCAP reader (@mcap/core + @mcap/support's zstd / lz4
// handlers and protobuf descriptors), against what `sai-record info --json` says about it.
//   node check_mcap.cjs FILE INFO.json [--truncated] [--robot NAME]
// Complete file: the indexed reader (footer, summary, statistics, chunk and message indexes)
// must open it, list the channels and schemas sai-record lists, count the same messages, and
// every message must decode with its channel's protobuf schema; the streaming reader with CRC
// checks must read it to the end. --truncated (a recorder that was SIGKILLed): the indexed
// reader must refuse it, and the streaming reader must decode exactly the messages sai-record
// counted up to the last complete chunk.
// Exit 0: all checks passed; 1: a check failed (the reason on stderr); 77: packages missing.
"use strict";

let core, support, nodejs;
try {
  core = require("@mcap/core");
  support = require("@mcap/support");
  nodejs = require("@mcap/nodejs");
} catch (e) {
  console.log(`SKIP: npm packages @mcap/core, @mcap/support, @mcap/nodejs not installed (${e.message}); run npm ci in tests/record/js`);
  process.exit(77);
}
const fs = require("node:fs");

function fail(msg) {
  console.error(`check_mcap: FAIL: ${msg}`);
  process.exit(1);
}

function decoderFor(schema, cache) {
  if (cache.has(schema.id)) return cache.get(schema.id);
  if (schema.encoding !== "protobuf") fail(`schema ${schema.name}: encoding ${schema.encoding}, want protobuf`);
  const root = support.protobufFromBinaryDescriptor(schema.data);
  const type = root.lookupType(schema.name);
  cache.set(schema.id, type);
  return type;
}

function checkMessage(topic, type, data, robot, counts) {
  let obj;
  try {
    obj = type.toObject(type.decode(data), { longs: String, defaults: false });
  } catch (e) {
    fail(`${topic}: message does not decode as ${type.fullName}: ${e.message}`);
  }
  if (topic === "/sai/robot_state" && robot) {
    if (obj.robot !== robot) fail(`${topic}: robot '${obj.robot}', want '${robot}'`);
    if (!obj.arms || obj.arms.length === 0 || !obj.arms[0].position || obj.arms[0].position.length === 0) {
      fail(`${topic}: a RobotState without arm positions`);
    }
  }
  counts.set(topic, (counts.get(topic) || 0) + 1);
}

async function main() {
  const args = process.argv.slice(2);
  const file = args[0], infoFile = args[1];
  const truncated = args.includes("--truncated");
  const ri = args.indexOf("--robot");
  const robot = ri >= 0 ? args[ri + 1] : undefined;
  if (!file || !infoFile) fail("usage: check_mcap.cjs FILE INFO.json [--truncated] [--robot NAME]");
  const info = JSON.parse(fs.readFileSync(infoFile, "utf8"));
  const decompressHandlers = await support.loadDecompressHandlers();
  const wantCounts = new Map(info.channels.map((c) => [c.topic, c.message_count]));
  const report = { file, mode: truncated ? "truncated" : "complete" };

  // 1. The indexed reader.
  const handle = await fs.promises.open(file, "r");
  let indexed;
  try {
    indexed = await core.McapIndexedReader.Initialize({
      readable: new nodejs.FileHandleReadable(handle),
      decompressHandlers,
    });
  } catch (e) {
    if (!truncated) fail(`the indexed reader refused a complete file: ${e.message}`);
    report.indexed_reader = `refused as expected: ${e.message}`;
  }
  if (indexed) {
    if (truncated) fail("the indexed reader opened a file that should have no footer");
    const stats = indexed.statistics;
    if (!stats) fail("no Statistics record in the summary");
    if (Number(stats.messageCount) !== info.message_count) {
      fail(`Statistics.messageCount ${stats.messageCount}, sai-record info says ${info.message_count}`);
    }
    if (indexed.chunkIndexes.length !== info.chunks) {
      fail(`${indexed.chunkIndexes.length} chunk indexes, sai-record info says ${info.chunks} chunks`);
    }
    const topics = [...indexed.channelsById.values()].map((c) => c.topic).sort();
    const want = info.channels.map((c) => c.topic).sort();
    if (JSON.stringify(topics) !== JSON.stringify(want)) fail(`channels ${topics}, want ${want}`);
    for (const c of indexed.channelsById.values()) {
      const s = indexed.schemasById.get(c.schemaId);
      const w = info.channels.find((x) => x.topic === c.topic);
      if (!s || s.name !== w.schema || c.messageEncoding !== w.encoding) {
        fail(`channel ${c.topic}: schema ${s && s.name} / ${c.messageEncoding}, want ${w.schema} / ${w.encoding}`);
      }
    }
    const cache = new Map(), counts = new Map();
    let last = -1n;
    for await (const m of indexed.readMessages()) {
      const c = indexed.channelsById.get(m.channelId);
      if (m.logTime < last) fail(`${c.topic}: messages out of log-time order`);
      last = m.logTime;
      checkMessage(c.topic, decoderFor(indexed.schemasById.get(c.schemaId), cache), m.data, robot, counts);
    }
    for (const [t, n] of wantCounts) {
      if ((counts.get(t) || 0) !== n) fail(`indexed reader: ${t}: ${counts.get(t) || 0} messages, want ${n}`);
    }
    report.indexed_reader = { messages: Number(stats.messageCount), chunks: indexed.chunkIndexes.length, channels: topics };
    report.attachments = indexed.attachmentIndexes.map((a) => a.name);
  }
  await handle.close();

  // 2. The streaming reader, every CRC checked.
  const reader = new core.McapStreamReader({ decompressHandlers, validateCrcs: true });
  reader.append(new Uint8Array(fs.readFileSync(file)));
  const channels = new Map(), schemas = new Map(), cache = new Map(), counts = new Map();
  let footer = false, rec;
  try {
    while ((rec = reader.nextRecord()) !== undefined) {
      if (rec.type === "Schema") schemas.set(rec.id, rec);
      else if (rec.type === "Channel") channels.set(rec.id, rec);
      else if (rec.type === "Footer") footer = true;
      else if (rec.type === "Message") {
        const c = channels.get(rec.channelId);
        if (!c) fail(`stream: message on unknown channel ${rec.channelId}`);
        checkMessage(c.topic, decoderFor(schemas.get(c.schemaId), cache), rec.data, robot, counts);
      }
    }
  } catch (e) {
    fail(`the streaming reader failed: ${e.message}`);
  }
  if (!truncated && (!footer || !reader.done())) fail("the streaming reader did not reach the footer");
  if (truncated && footer) fail("a footer in a file that should be cut short");
  for (const [t, n] of wantCounts) {
    if ((counts.get(t) || 0) !== n) fail(`streaming reader: ${t}: ${counts.get(t) || 0} messages, want ${n}`);
  }
  let total = 0;
  for (const n of counts.values()) total += n;
  if (total !== info.message_count) fail(`streaming reader: ${total} messages, want ${info.message_count}`);
  if (total === 0) fail("no messages at all");
  report.stream_reader = { messages: total, footer, per_topic: Object.fromEntries(counts) };
  console.log(JSON.stringify(report));
}

main().catch((e) => fail(e.stack || String(e)));
