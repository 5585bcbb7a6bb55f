// Outside judge: npm's @mcap/core (the Foxglove team's reader) reads an MCAP file two ways,
// through its summary and indexes (McapIndexedReader) and front to back with every CRC
// checked (McapStreamReader), and prints what it found as one JSON object for the C++ test
// to compare with what was recorded. Usage: node mcap_read.mjs FILE.mcap
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { decompress } from "fzstd";
import { open, readFile } from "node:fs/promises";

const path = process.argv[2];
const decompressHandlers = { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) };
// FNV-1a 64 of the bytes as 16 hex digits (stylecast/common/fnv1a.hpp computes the same).
const fnv1a64 = (bytes) => {
  let h = 0xcbf29ce484222325n;
  for (const b of bytes) h = BigInt.asUintN(64, (h ^ BigInt(b)) * 0x100000001b3n);
  return h.toString(16).padStart(16, "0");
};

const handle = await open(path, "r");
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, length) => {
    const buffer = new Uint8Array(Number(length));
    await handle.read(buffer, 0, Number(length), Number(offset));
    return buffer;
  },
};
const indexed = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const messages = [];
for await (const m of indexed.readMessages()) {
  messages.push({
    topic: indexed.channelsById.get(m.channelId).topic,
    log_time: m.logTime.toString(),
    publish_time: m.publishTime.toString(),
    sequence: m.sequence,
    bytes: m.data.length,
    fnv1a64: fnv1a64(m.data),
  });
}
const out = {
  header: { profile: indexed.header.profile, library: indexed.header.library },
  schemas: [...indexed.schemasById.values()].map((s) => ({ id: s.id, name: s.name, encoding: s.encoding, bytes: s.data.length })),
  channels: [...indexed.channelsById.values()].map((c) => ({
    id: c.id, topic: c.topic, schema_id: c.schemaId, message_encoding: c.messageEncoding })),
  statistics: indexed.statistics && {
    message_count: indexed.statistics.messageCount.toString(),
    chunk_count: indexed.statistics.chunkCount,
    message_start_time: indexed.statistics.messageStartTime.toString(),
    message_end_time: indexed.statistics.messageEndTime.toString(),
  },
  chunk_indexes: indexed.chunkIndexes.length,
  messages,
};
await handle.close();

const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(await readFile(path));
const records = {};
for (let r; (r = stream.nextRecord()) !== undefined;) records[r.type] = (records[r.type] ?? 0) + 1;
out.stream = { done: stream.done(), records };
console.log(JSON.stringify(out));
