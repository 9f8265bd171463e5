// Reads an MCAP file back with @mcap/core, both ways (streaming, and indexed through the
// summary), and checks every record: node read_mcap.mjs FILE [--topic T]... [--min-messages N]
// Prints one JSON line of what it read; exits 1 with the reason on the first problem.
import { readFileSync } from "node:fs";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { decompress } from "fzstd";
import { check } from "./schema_check.mjs";

const args = process.argv.slice(2);
const file = args[0];
const topics = [];
let minMessages = 1;
for (let i = 1; i < args.length; ++i) {
  if (args[i] === "--topic") topics.push(args[++i]);
  else if (args[i] === "--min-messages") minMessages = Number(args[++i]);
}
const fail = (why) => {
  console.error(`${file}: ${why}`);
  process.exit(1);
};
const bytes = new Uint8Array(readFileSync(file));
const decompressHandlers = { zstd: (buf, size) => decompress(buf, new Uint8Array(Number(size))) };

// 1. Streaming, record by record, CRCs checked.
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
const schemas = new Map(), channels = new Map(), streamed = [];
let footer = false, dataEnd = false;
for (let r; (r = stream.nextRecord()); ) {
  if (r.type === "Schema") schemas.set(r.id, r);
  else if (r.type === "Channel") channels.set(r.id, r);
  else if (r.type === "Message") streamed.push(r);
  else if (r.type === "DataEnd") dataEnd = true;
  else if (r.type === "Footer") footer = true;
}
if (!stream.done()) fail(`${stream.bytesRemaining()} bytes left after the last record`);
if (!footer || !dataEnd) fail("no Data End or Footer record");

// 2. Indexed: the summary, the chunk indexes and the message indexes.
const reader = await McapIndexedReader.Initialize({
  readable: {
    size: async () => BigInt(bytes.length),
    read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
  },
  decompressHandlers,
});
const indexed = [];
for await (const m of reader.readMessages({ validateCrcs: true })) indexed.push(m);
if (indexed.length !== streamed.length) fail(`indexed read gives ${indexed.length} messages, streaming ${streamed.length}`);
const stats = reader.statistics;
if (!stats) fail("no Statistics record");
if (Number(stats.messageCount) !== streamed.length) fail(`Statistics say ${stats.messageCount} messages, the file has ${streamed.length}`);
if (reader.channelsById.size !== channels.size || reader.schemasById.size !== schemas.size) fail("the summary's channels or schemas differ from the data section's");
if (reader.chunkIndexes.length !== stats.chunkCount) fail("chunk indexes and Statistics disagree");

// 3. Every schema is JSON schema; every message is JSON that its schema accepts.
const decoder = new TextDecoder();
const parsedSchemas = new Map();
for (const [id, s] of schemas) {
  if (s.encoding !== "jsonschema") fail(`schema ${s.name}: encoding '${s.encoding}'`);
  try {
    parsedSchemas.set(id, JSON.parse(decoder.decode(s.data)));
  } catch (e) {
    fail(`schema ${s.name}: not JSON (${e.message})`);
  }
}
const perTopic = {};
let lastTime = 0n;
for (const m of indexed) {
  if (m.logTime < lastTime) fail("indexed messages out of log-time order");
  lastTime = m.logTime;
  const c = channels.get(m.channelId);
  if (!c) fail(`message on unknown channel ${m.channelId}`);
  if (c.messageEncoding !== "json") fail(`${c.topic}: encoding '${c.messageEncoding}'`);
  const schema = schemas.get(c.schemaId);
  let value;
  try {
    value = JSON.parse(decoder.decode(m.data));
  } catch (e) {
    fail(`${c.topic}: message ${m.sequence} is not JSON (${e.message})`);
  }
  try {
    check(value, parsedSchemas.get(c.schemaId), c.topic, schema.name.startsWith("mimic."));
  } catch (e) {
    fail(`message ${m.sequence}: ${e.message}`);
  }
  if (schema.name === "foxglove.CompressedImage") {
    const jpeg = Buffer.from(value.data, "base64");
    if (value.format !== "jpeg" || jpeg[0] !== 0xff || jpeg[1] !== 0xd8) fail(`${c.topic}: not a JPEG image`);
  }
  perTopic[c.topic] = (perTopic[c.topic] ?? 0) + 1;
}
for (const t of topics) if (!perTopic[t]) fail(`no message on ${t} (topics: ${Object.keys(perTopic).join(", ")})`);
if (streamed.length < minMessages) fail(`${streamed.length} messages, expected at least ${minMessages}`);
console.log(JSON.stringify({ messages: streamed.length, chunks: stats.chunkCount, schemas: schemas.size, topics: perTopic }));
