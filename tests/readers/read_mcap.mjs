// Independent check of a flightbench MCAP file with the TypeScript `@mcap/core` and
// `@mcap/support` packages (the libraries Foxglove uses).
//
// Usage: node read_mcap.mjs FILE EXPECTED_JSON
//
// Verifies chunk and data-section CRCs (stream reader) and the summary CRC (indexed reader),
// decodes every message with the protobuf schema embedded in the file, checks counts and the
// expected values, and prints a JSON report. Any failure exits 1.

import { readFile } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers, protobufFromBinaryDescriptor } from "@mcap/support";

function fail(msg) {
  process.stderr.write(`read_mcap.mjs: ${msg}\n`);
  process.exit(1);
}

function camel(name) {
  return name.replace(/_([a-z0-9])/g, (_, c) => c.toUpperCase());
}

/** Value of `a.b[i]` (message-path fields) in a decoded protobufjs message. */
function value(msg, path) {
  let cur = msg;
  for (const part of path.split(".")) {
    const m = /^(\w+)(?:\[(\d+)\])?$/.exec(part);
    if (!m) fail(`bad path segment ${part}`);
    cur = cur[m[1]] ?? cur[camel(m[1])];
    if (cur === undefined) fail(`no field ${m[1]} in ${path}`);
    if (m[2] !== undefined) cur = cur[Number(m[2])];
  }
  return Number(cur);
}

async function main() {
  const [file, expectedPath] = process.argv.slice(2);
  if (!file || !expectedPath) fail("usage: node read_mcap.mjs FILE EXPECTED_JSON");
  const expected = JSON.parse(await readFile(expectedPath, "utf8"));
  const data = new Uint8Array(await readFile(file));
  const decompressHandlers = await loadDecompressHandlers();

  // Stream pass: chunk CRCs and the data-section CRC; decode every message.
  const schemas = new Map();
  const channels = new Map();
  const types = new Map();
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  stream.append(data);
  let streamed = 0;
  let footer = false;
  for (let rec; (rec = stream.nextRecord()); ) {
    if (rec.type === "Schema") schemas.set(rec.id, rec);
    else if (rec.type === "Channel") channels.set(rec.id, rec);
    else if (rec.type === "Message") {
      const ch = channels.get(rec.channelId);
      if (!types.has(rec.channelId)) {
        const schema = schemas.get(ch.schemaId);
        if (schema.encoding !== "protobuf" || ch.messageEncoding !== "protobuf") {
          fail(`${ch.topic}: not protobuf`);
        }
        const root = protobufFromBinaryDescriptor(schema.data);
        types.set(rec.channelId, root.lookupType(schema.name));
      }
      types.get(rec.channelId).decode(rec.data);
      streamed++;
    } else if (rec.type === "Footer") footer = true;
  }
  if (!stream.done() || !footer) fail("file ends before its footer");

  // Indexed pass: summary CRC, indexes, every message decoded again.
  const readable = {
    size: async () => BigInt(data.byteLength),
    read: async (offset, length) => data.subarray(Number(offset), Number(offset + length)),
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  if (!reader.statistics) fail("no statistics");
  const checks = new Map();
  for (const c of expected.checks) {
    const key = `${c.path.split(".")[0]}@${c.log_time_ns}`;
    if (!checks.has(key)) checks.set(key, []);
    checks.get(key).push(c);
  }
  let decoded = 0;
  let passed = 0;
  let lastLog;
  let lastLogTime = -1n;
  const counts = {};
  const indexedTypes = new Map();
  for await (const msg of reader.readMessages({ validateCrcs: true })) {
    const ch = reader.channelsById.get(msg.channelId);
    if (!indexedTypes.has(msg.channelId)) {
      const schema = reader.schemasById.get(ch.schemaId);
      indexedTypes.set(msg.channelId, protobufFromBinaryDescriptor(schema.data).lookupType(schema.name));
    }
    const proto = indexedTypes.get(msg.channelId).decode(msg.data);
    if (msg.logTime !== msg.publishTime) fail(`${ch.topic}: log_time != publish_time`);
    decoded++;
    counts[ch.topic] = (counts[ch.topic] ?? 0) + 1;
    if (ch.topic === "/log" && msg.logTime >= lastLogTime) {
      lastLog = proto.message;
      lastLogTime = msg.logTime;
    }
    for (const c of checks.get(`${ch.topic}@${msg.logTime}`) ?? []) {
      const got = value(proto, c.path.slice(c.path.indexOf(".") + 1));
      if (got !== c.value) fail(`${c.path} at ${c.log_time_ns} ns: decoded ${got}, Rust ${c.value}`);
      passed++;
    }
  }
  const total = Number(reader.statistics.messageCount);
  if (!(decoded === streamed && decoded === total && decoded === expected.message_count)) {
    fail(`counts differ: indexed ${decoded}, stream ${streamed}, statistics ${total}, Rust ${expected.message_count}`);
  }
  for (const [topic, n] of Object.entries(expected.topic_counts)) {
    if ((counts[topic] ?? 0) !== n) fail(`${topic}: ${counts[topic]} messages, Rust wrote ${n}`);
  }
  if (passed !== expected.checks.length) fail(`only ${passed} of ${expected.checks.length} checks found their message`);
  if (!lastLog || !lastLog.startsWith(expected.last_log_prefix)) fail(`last log ${lastLog}`);
  let scenario;
  for await (const m of reader.readMetadata({ name: "flightbench.provenance" })) {
    scenario = m.metadata.get("scenario");
  }
  if (scenario !== expected.metadata_scenario) fail(`provenance scenario ${scenario}`);
  const attachments = [];
  for await (const a of reader.readAttachments({ validateCrcs: true })) attachments.push(a.name);
  if (attachments.sort().join(",") !== "airframe.toml,scenario.toml") fail(`attachments ${attachments}`);
  process.stdout.write(
    JSON.stringify({ reader: "typescript-mcap", crc_validated: true, decoded, checks_passed: passed }) + "\n",
  );
}

main().catch((e) => fail(e.stack ?? String(e)));
