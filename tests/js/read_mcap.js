// Reads an MCAP file the way the Foxglove app does (@mcap/core McapIndexedReader, readMessages)
// and prints {"messages": {topic: count}, "chunks": n} as JSON; exits 1 with the error on stderr.
// Usage: node read_mcap.js FILE
"use strict";
const fs = require("node:fs/promises");
const { McapIndexedReader } = require("@mcap/core");
const { FileHandleReadable } = require("@mcap/nodejs");
const { loadDecompressHandlers } = require("@mcap/support");

async function main(file) {
  const handle = await fs.open(file, "r");
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: new FileHandleReadable(handle),
      decompressHandlers: await loadDecompressHandlers(),
    });
    const counts = {};
    for await (const msg of reader.readMessages()) {
      const topic = reader.channelsById.get(msg.channelId).topic;
      counts[topic] = (counts[topic] ?? 0) + 1;
    }
    const out = { messages: counts, chunks: reader.chunkIndexes.length };
    process.stdout.write(JSON.stringify(out) + "\n");
  } finally {
    await handle.close();
  }
}

main(process.argv[2]).catch((err) => {
  process.stderr.write(`${err && err.message ? err.message : err}\n`);
  process.exit(1);
});
