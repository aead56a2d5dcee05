// Prints the messages of one topic of an MCAP file as JSON lines, decoded
// with the file's own protobuf descriptors by Foxglove's reader (@mcap/core,
// @mcap/support): an independent view of what nirtrack-record wrote.
//
//   node mcap_dump.mjs FILE TOPIC     one JSON object per message:
//                                     {log_time, publish_time, message}
// 64-bit integers print as strings; bytes as {"bytes": N}.
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers, protobufFromBinaryDescriptor } from "@mcap/support";
import { openReadable } from "./file_readable.mjs";

const [path, topic] = process.argv.slice(2);
if (!path || !topic) {
  console.error("usage: node mcap_dump.mjs FILE TOPIC");
  process.exit(2);
}
const readable = await openReadable(path);
const handle = readable.handle;
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers: await loadDecompressHandlers() });
const channelIds = [...reader.channelsById.values()].filter((c) => c.topic === topic).map((c) => c.id);
if (channelIds.length === 0) {
  console.error(`no channel '${topic}' in ${path}`);
  process.exit(1);
}
const types = new Map();
const out = [];
for await (const m of reader.readMessages({ topics: [topic], validateCrcs: true })) {
  const schema = reader.schemasById.get(reader.channelsById.get(m.channelId).schemaId);
  if (!types.has(schema.id)) types.set(schema.id, protobufFromBinaryDescriptor(schema.data).lookupType(schema.name));
  const type = types.get(schema.id);
  const message = type.toObject(type.decode(m.data), { longs: String, enums: String, defaults: true });
  for (const [k, v] of Object.entries(message)) if (v instanceof Uint8Array) message[k] = { bytes: v.length };
  out.push(JSON.stringify({ log_time: m.logTime.toString(), publish_time: m.publishTime.toString(), message }));
}
await handle.close();
process.stdout.write(out.join("\n") + (out.length ? "\n" : ""));
