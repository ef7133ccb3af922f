// Reads an MCAP file as the Foxglove app does and prints what it found as JSON, for the Rust
// tests to compare with what they wrote and with ../read_mcap.py (same shape):
// - the summary, channels, schemas, attachments and metadata records, with npm @mcap/core
//   (@foxglove/wasm-zstd for the zstd chunks; versions pinned by package-lock.json);
// - `messages`: every message in file order, read as a stream with CRCs checked;
// - `indexed_messages`: the same through the summary and the message indexes (log-time order),
//   as the app reads a file when it seeks;
// - `json_errors`: the `json` messages and `jsonschema` schemas JSON.parse rejects;
// - `foxglove_errors`, `foxglove_checked`: every `foxglove.*` schema compared field by field
//   with Foxglove's own of that name (npm @foxglove/schemas), and every message on its
//   channels validated against Foxglove's (ajv).
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import * as zstd from "@foxglove/wasm-zstd";

const require = createRequire(import.meta.url);
const Ajv = require("ajv");
const foxglove = require("@foxglove/schemas/jsonschema");

const path = process.argv[2];
if (!path) {
  console.error("usage: node read_mcap.mjs FILE.mcap");
  process.exit(2);
}
await zstd.isLoaded;
const decompressHandlers = {
  zstd: (buffer, decompressedSize) => zstd.decompress(buffer, Number(decompressedSize)),
};
const bytes = new Uint8Array(readFileSync(path));

// JSON numbers for the 64-bit fields, written exactly (not as strings, not through a double).
const BIG = "\u0000big:";
const big = (v) => `${BIG}${v}`;
const message = (m) => [
  m.channelId,
  m.sequence,
  big(m.logTime),
  big(m.publishTime),
  Buffer.from(m.data).toString("base64"),
];

// The whole file in order, as a stream. The app decodes `json` messages with JSON.parse, and
// `jsonschema` schemas too: what it cannot parse is listed in `json_errors`.
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
const messages = [];
const jsonErrors = [];
const jsonChannels = new Set();
const text = new TextDecoder("utf-8", { fatal: true });
const parsed = (data, what) => {
  try {
    return JSON.parse(text.decode(data));
  } catch (e) {
    jsonErrors.push([what, String(e)]);
    return undefined;
  }
};

// Foxglove's schemas: each field we declare must be one of theirs, of the same type (they
// may have more, optional ones); each message must validate against theirs.
const ajv = new Ajv({ strict: false, allErrors: true });
const foxgloveErrors = [];
const foxgloveChecked = {};
const validators = new Map(); // schema id -> [name, validate]
const sameFields = (ours, theirs, at) => {
  if (!theirs) {
    foxgloveErrors.push([at, "not a field of Foxglove's schema"]);
    return;
  }
  if (ours.type !== theirs.type) {
    foxgloveErrors.push([at, `type ${ours.type}, Foxglove's is ${theirs.type}`]);
  }
  for (const [k, v] of Object.entries(ours.properties ?? {})) {
    sameFields(v, (theirs.properties ?? {})[k], `${at}.${k}`);
  }
  if (ours.items) {
    sameFields(ours.items, theirs.items, `${at}[]`);
  }
};
const schemasSeen = new Set(); // the summary section repeats the schemas
const schemaRecord = (rec) => {
  if (!rec.name.startsWith("foxglove.") || schemasSeen.has(rec.id)) {
    return;
  }
  schemasSeen.add(rec.id);
  const theirs = foxglove[rec.name.slice("foxglove.".length)];
  if (!theirs || theirs.title !== rec.name) {
    foxgloveErrors.push([rec.name, "not one of Foxglove's schemas"]);
    return;
  }
  const ours = parsed(rec.data, `schema ${rec.name}`);
  if (ours) {
    sameFields(ours, theirs, rec.name);
  }
  validators.set(rec.id, [rec.name, ajv.compile(theirs)]);
};

const channelSchema = new Map(); // channel id -> schema id
for (let rec; (rec = stream.nextRecord()); ) {
  if (rec.type === "Schema" && rec.encoding === "jsonschema") {
    schemaRecord(rec);
  } else if (rec.type === "Channel" && rec.messageEncoding === "json") {
    jsonChannels.add(rec.id);
    channelSchema.set(rec.id, rec.schemaId);
  } else if (rec.type === "Message") {
    messages.push(message(rec));
    if (jsonChannels.has(rec.channelId)) {
      const what = `channel ${rec.channelId} sequence ${rec.sequence}`;
      const value = parsed(rec.data, what);
      const check = validators.get(channelSchema.get(rec.channelId));
      if (value !== undefined && check) {
        const [name, validate] = check;
        foxgloveChecked[name] = (foxgloveChecked[name] ?? 0) + 1;
        if (!validate(value) && foxgloveErrors.length < 20) {
          foxgloveErrors.push([`${name} ${what}`, ajv.errorsText(validate.errors)]);
        }
      }
    }
  }
}
if (!stream.done()) {
  throw new Error(`the stream reader did not reach the end magic (${stream.bytesRemaining()} bytes left)`);
}

// The same file through its summary and indexes.
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
};
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const st = reader.statistics;
if (!st) {
  throw new Error("no statistics record in the summary");
}
const schemaName = (id) => (id === 0 ? "" : reader.schemasById.get(id).name);
const schemaEncoding = (id) => (id === 0 ? "" : reader.schemasById.get(id).encoding);
const out = {
  summary: {
    message_count: big(st.messageCount),
    channel_count: st.channelCount,
    schema_count: st.schemaCount,
    attachment_count: st.attachmentCount,
    metadata_count: st.metadataCount,
    chunk_count: st.chunkCount,
    chunk_compression: [...new Set(reader.chunkIndexes.map((c) => c.compression))].sort(),
    channel_message_counts: Object.fromEntries(
      [...st.channelMessageCounts].map(([id, n]) => [String(id), big(n)]),
    ),
  },
  channels: Object.fromEntries(
    [...reader.channelsById.values()].map((c) => [
      String(c.id),
      {
        topic: c.topic,
        message_encoding: c.messageEncoding,
        metadata: Object.fromEntries(c.metadata),
        schema_name: schemaName(c.schemaId),
        schema_encoding: schemaEncoding(c.schemaId),
      },
    ]),
  ),
  messages,
  json_errors: jsonErrors,
  foxglove_errors: foxgloveErrors,
  foxglove_checked: foxgloveChecked,
  indexed_messages: [],
  attachments: [],
  metadata: [],
};
for await (const m of reader.readMessages({ validateCrcs: true })) {
  out.indexed_messages.push(message(m));
}
for await (const a of reader.readAttachments({ validateCrcs: true })) {
  out.attachments.push([a.name, a.mediaType, a.data.length]);
}
for await (const m of reader.readMetadata()) {
  out.metadata.push([m.name, Object.fromEntries(m.metadata)]);
}
process.stdout.write(JSON.stringify(out).replace(/"\\u0000big:(\d+)"/g, "$1"));
