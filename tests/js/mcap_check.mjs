// Reads an MCAP file with Foxglove's own reader (@mcap/core), independent of
// nirtrack's C++ code: the indexed reader (footer, summary and its CRC, chunk
// indexes, message indexes, chunk CRCs) and the streaming reader (every
// record from the start, chunk CRCs), and decodes every message with the
// protobuf descriptors stored in the file (@mcap/support + protobufjs).
//
//   node mcap_check.mjs FILE            prints a JSON report on stdout
// Exit 1 (with the error) if either reader or any decode fails.
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers, protobufFromBinaryDescriptor } from "@mcap/support";
import { openReadable } from "./file_readable.mjs";

const path = process.argv[2];
if (!path) {
  console.error("usage: node mcap_check.mjs FILE");
  process.exit(2);
}

const readable = await openReadable(path);
const handle = readable.handle;
const decompressHandlers = await loadDecompressHandlers();
const report = { file: path, indexed: {}, stream: {}, topics: {} };

const types = new Map(); // schema id -> protobufjs Type
function typeFor(schema) {
  if (!types.has(schema.id)) {
    if (schema.encoding !== "protobuf") throw new Error(`schema ${schema.name}: encoding ${schema.encoding}`);
    types.set(schema.id, protobufFromBinaryDescriptor(schema.data).lookupType(schema.name));
  }
  return types.get(schema.id);
}

const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
report.indexed.library = reader.header.library;
report.indexed.chunks = reader.chunkIndexes.length;
report.indexed.statistics_messages = Number(reader.statistics?.messageCount ?? -1n);
let indexedCount = 0;
for await (const m of reader.readMessages({ validateCrcs: true })) {
  const channel = reader.channelsById.get(m.channelId);
  const schema = reader.schemasById.get(channel.schemaId);
  const decoded = typeFor(schema).toObject(typeFor(schema).decode(m.data), { longs: String, bytes: String, defaults: true });
  const t = (report.topics[channel.topic] ??= {
    schema: schema.name,
    role: channel.metadata.get("nirtrack.role") ?? "",
    count: 0,
    log_time_ordered: true,
    last_log_time: "0",
  });
  if (BigInt(t.last_log_time) > m.logTime) t.log_time_ordered = false;
  t.last_log_time = m.logTime.toString();
  t.count += 1;
  if (t.count === 1) {
    // A small, readable excerpt of the first message (long byte fields summarised).
    const excerpt = {};
    for (const [k, v] of Object.entries(decoded)) {
      excerpt[k] = typeof v === "string" && v.length > 64 ? { base64_length: v.length } : v;
      if (Array.isArray(v) && v.length > 8) excerpt[k] = { length: v.length, head: v.slice(0, 2) };
    }
    if (schema.name === "foxglove.RawImage") excerpt.data_bytes = typeFor(schema).decode(m.data).data.length;
    t.first = excerpt;
    t.first_publish_time = m.publishTime.toString();
  }
  indexedCount += 1;
}
report.indexed.messages = indexedCount;

// The streaming reader, as a tool reading a file from the start would.
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
const whole = await readable.read(0n, await readable.size());
stream.append(whole);
let streamMessages = 0;
let sawFooter = false;
for (let r; (r = stream.nextRecord()); ) {
  if (r.type === "Message") streamMessages += 1;
  if (r.type === "Footer") sawFooter = true;
}
report.stream.messages = streamMessages;
report.stream.footer = sawFooter;
report.stream.done = stream.done();
await handle.close();
console.log(JSON.stringify(report, null, 1));
