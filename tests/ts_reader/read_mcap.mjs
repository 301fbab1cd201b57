// Reads one MCAP log with the TypeScript @mcap/core library, independently of
// the Python writer and reader, and prints what it found as one JSON object:
// every record in file order (McapStreamReader, chunk CRCs checked) and again
// every message through the summary and indexes (McapIndexedReader).
// Usage: node read_mcap.mjs LOG.mcap
import { open } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { decompress } from "fzstd";

const decompressHandlers = {
  zstd: (data, size) => {
    const out = decompress(data, new Uint8Array(Number(size)));
    if (out.byteLength !== Number(size)) throw new Error(`zstd chunk: ${out.byteLength} bytes, expected ${size}`);
    return out;
  },
};

function channelTable(schemas, channels, counts) {
  const out = {};
  for (const [id, ch] of channels) {
    const schema = schemas.get(ch.schemaId);
    out[ch.topic] = {
      message_encoding: ch.messageEncoding,
      schema: schema ? schema.name : null,
      schema_encoding: schema ? schema.encoding : null,
      messages: counts.get(id) ?? 0,
    };
  }
  return out;
}

async function streamed(bytes) {
  const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  reader.append(bytes);
  const schemas = new Map();
  const channels = new Map();
  const counts = new Map();
  const metadata = [];
  let messages = 0;
  for (let record; (record = reader.nextRecord()); ) {
    if (record.type === "Schema") schemas.set(record.id, record);
    else if (record.type === "Channel") channels.set(record.id, record);
    else if (record.type === "Metadata") metadata.push(record.name);
    else if (record.type === "Message") {
      if (!channels.has(record.channelId)) throw new Error(`message on unknown channel ${record.channelId}`);
      counts.set(record.channelId, (counts.get(record.channelId) ?? 0) + 1);
      messages += 1;
    }
  }
  if (!reader.done()) throw new Error("the stream reader did not reach a valid footer");
  return { messages, channels: channelTable(schemas, channels, counts), metadata };
}

async function indexed(handle, size) {
  const readable = {
    size: async () => BigInt(size),
    read: async (offset, length) => {
      const buf = new Uint8Array(Number(length));
      await handle.read(buf, 0, Number(length), Number(offset));
      return buf;
    },
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  const counts = new Map();
  let messages = 0;
  for await (const m of reader.readMessages()) {
    counts.set(m.channelId, (counts.get(m.channelId) ?? 0) + 1);
    messages += 1;
  }
  return {
    messages,
    channels: channelTable(reader.schemasById, reader.channelsById, counts),
    statistics_messages: Number(reader.statistics?.messageCount ?? -1n),
    chunks: reader.chunkIndexes.length,
  };
}

const path = process.argv[2];
if (!path) {
  console.error("usage: node read_mcap.mjs LOG.mcap");
  process.exit(2);
}
const handle = await open(path, "r");
try {
  const { size } = await handle.stat();
  const bytes = new Uint8Array(size);
  await handle.read(bytes, 0, size, 0);
  console.log(JSON.stringify({ stream: await streamed(bytes), indexed: await indexed(handle, size) }));
} finally {
  await handle.close();
}
