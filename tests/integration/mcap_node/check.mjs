// node check.mjs FILE TOPIC
// Reads FILE with @mcap/core (stream reader with CRC validation, then the indexed reader over
// the summary), checks the data-section and summary CRCs independently, decodes the first
// message of TOPIC with @foxglove/omgidl-serialization against the channel's embedded omgidl
// schema, and prints one JSON line. Exits non-zero on any problem.
import { readFile } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";

const [file, topic] = process.argv.slice(2);
if (!file || !topic) throw new Error("usage: node check.mjs FILE TOPIC");
const bytes = new Uint8Array(await readFile(file));
const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);

// CRC-32 (ISO-HDLC), independent of the libraries under test.
const table = new Uint32Array(256).map((_, n) => {
  let c = n;
  for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
  return c >>> 0;
});
const crc32 = (data) => {
  let c = 0xffffffff;
  for (let i = 0; i < data.length; i++) c = table[(c ^ data[i]) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
};

// Footer: summary CRC over [summary_start, footer + 9 + 16).
const footer = bytes.length - 8 - 29;
if (view.getUint8(footer) !== 0x02) throw new Error("no Footer record");
const summaryStart = Number(view.getBigUint64(footer + 9, true));
const summaryCrc = view.getUint32(footer + 25, true);
const summaryCrcComputed = crc32(bytes.subarray(summaryStart, footer + 9 + 16));
if (summaryCrc === 0 || summaryCrc !== summaryCrcComputed) {
  throw new Error(`summary CRC ${summaryCrc} != computed ${summaryCrcComputed}`);
}
// Data End sits just before the summary: opcode, length 4, crc (13 bytes).
const dataEnd = summaryStart - 13;
if (view.getUint8(dataEnd) !== 0x0f) throw new Error("no Data End record before the summary");
const dataCrc = view.getUint32(dataEnd + 9, true);
const dataCrcComputed = crc32(bytes.subarray(0, dataEnd));
if (dataCrc === 0 || dataCrc !== dataCrcComputed) {
  throw new Error(`data-section CRC ${dataCrc} != computed ${dataCrcComputed}`);
}

const decompressHandlers = await loadDecompressHandlers();

// 1. Every record through the stream reader, chunk CRCs validated.
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
const counts = {};
for (let record; (record = stream.nextRecord()); ) counts[record.type] = (counts[record.type] ?? 0) + 1;
if (!stream.done()) throw new Error("stream reader did not reach the end of the file");

// 2. The indexed reader over the summary.
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
};
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const messageCount = Number(reader.statistics.messageCount);
if (messageCount !== (counts.Message ?? 0)) {
  throw new Error(`statistics say ${messageCount} messages, the stream reader read ${counts.Message}`);
}
const channel = [...reader.channelsById.values()].find((c) => c.topic === topic);
if (!channel) throw new Error(`no channel ${topic}`);
const schema = reader.schemasById.get(channel.schemaId);
if (schema.encoding !== "omgidl" || channel.messageEncoding !== "cdr") throw new Error("not omgidl/cdr");
const definitions = parseIDL(new TextDecoder().decode(schema.data));
const messageReader = new MessageReader(schema.name, definitions);
let first;
let topicCount = 0;
for await (const message of reader.readMessages({ topics: [topic] })) {
  if (!first) first = messageReader.readMessage(message.data);
  topicCount++;
}
if (!first) throw new Error(`no message on ${topic}`);

// Arrays as length + first element, BigInts as strings.
const compact = (value) => {
  if (typeof value === "bigint") return value.toString();
  if (ArrayBuffer.isView(value) || Array.isArray(value)) {
    return { length: value.length, first: value.length ? compact(value[0]) : null };
  }
  if (value && typeof value === "object") {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, compact(v)]));
  }
  return value;
};
console.log(JSON.stringify({
  ok: true, messages: messageCount, chunks: counts.Chunk ?? 0, records: counts,
  topic, schema: schema.name, qos_profile: channel.metadata.get("qos_profile"),
  topic_messages: topicCount, first: compact(first),
}));
