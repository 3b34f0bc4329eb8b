// node foxglove_check.mjs FILE
// Opens a terrain-recorder MCAP file (record --foxglove or convert) with @mcap/core's indexed
// reader, lists its channels, and decodes every message of the derived channels /grid
// (foxglove.Grid) and /plan (foxglove.SceneUpdate) with protobufjs built from the schema data
// stored in the file (a FileDescriptorSet, schema encoding "protobuf"), as Foxglove does. Prints
// one JSON line: the channels, the first Grid (sizes, fields, the first known cell) and the
// first SceneUpdate (entity, primitive counts). Exits non-zero on any problem. (protobufjs keeps
// the descriptor's field names: column_count, not columnCount.)
import { readFile } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";

const [file] = process.argv.slice(2);
if (!file) throw new Error("usage: node foxglove_check.mjs FILE");
const bytes = new Uint8Array(await readFile(file));
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
};
const reader = await McapIndexedReader.Initialize({
  readable, decompressHandlers: await loadDecompressHandlers(),
});

const channels = [...reader.channelsById.values()].map((c) => {
  const schema = reader.schemasById.get(c.schemaId);
  return {
    topic: c.topic, messageEncoding: c.messageEncoding, schemaName: schema?.name ?? "",
    schemaEncoding: schema?.encoding ?? "", derived: c.metadata.get("terrain_derived") ?? "",
    derivedFrom: c.metadata.get("derived_from") ?? "",
    messages: Number(reader.statistics?.channelMessageCounts.get(c.id) ?? 0n),
  };
});

// Every message of `topic` decoded with the type built from the channel's stored schema.
async function decodeAll(topic, expectedSchema) {
  const channel = [...reader.channelsById.values()].find((c) => c.topic === topic);
  if (!channel) throw new Error(`no channel ${topic}`);
  const schema = reader.schemasById.get(channel.schemaId);
  if (schema.name !== expectedSchema || schema.encoding !== "protobuf" ||
      channel.messageEncoding !== "protobuf") {
    throw new Error(`${topic}: ${schema.name} ${schema.encoding}/${channel.messageEncoding}`);
  }
  const set = descriptor.FileDescriptorSet.decode(schema.data);
  const type = protobuf.Root.fromDescriptor(set).lookupType(schema.name);
  const messages = [];
  for await (const m of reader.readMessages({ topics: [topic] })) messages.push(type.decode(m.data));
  if (messages.length === 0) throw new Error(`no message on ${topic}`);
  return messages;
}

const grids = await decodeAll("/grid", "foxglove.Grid");
const g = grids[0];
const data = Buffer.from(g.data);
const rows = data.length / g.row_stride;
const elevation = g.fields.find((f) => f.name === "elevation");
const cls = g.fields.find((f) => f.name === "class");
let firstKnown = null;
for (let i = 0; i < g.column_count * rows && !firstKnown; i++) {
  const h = data.readFloatLE(i * g.cell_stride + elevation.offset);
  if (!Number.isNaN(h)) {
    firstKnown = { index: i, elevation: h, class: data.readUInt8(i * g.cell_stride + cls.offset) };
  }
}

const scenes = await decodeAll("/plan", "foxglove.SceneUpdate");
const e = scenes[0].entities[0];
console.log(JSON.stringify({
  ok: true,
  channels,
  grid: {
    messages: grids.length, frame_id: g.frame_id, columns: g.column_count, rows,
    cell_stride: g.cell_stride, cell_size: g.cell_size.x, origin_x: g.pose.position?.x ?? 0,
    fields: g.fields.map((f) => f.name), first_known: firstKnown,
  },
  plan: {
    messages: scenes.length, entity: e.id, frame_id: e.frame_id, lines: e.lines.length,
    line_points: e.lines[0]?.points.length ?? 0, cubes: e.cubes.length, spheres: e.spheres.length,
    arrows: e.arrows.length, text: e.texts[0]?.text ?? "",
  },
}));
