// Reads MCAP files with the TypeScript reference reader (@mcap/core), independently of the
// Python `mcap` package that the project writes and reads its logs with.
//
//   node read_mcap.mjs FILE.mcap [FILE.mcap ...]
//
// For every file: McapIndexedReader over a FileHandleReadable (so the footer, the summary and its
// CRC, the chunk indexes and the message indexes are all used), with the zstd/lz4/bz2 decompressors
// of @mcap/support; every message is read (chunk CRCs checked, the reader's default), and so is every
// attachment and metadata record. Prints one JSON line per file:
//   {"path", "messages", "channels": {topic: count}, "schemas": [names], "attachments": [names],
//    "metadata": [names], "start": first log time, "end": last log time}
// (times as decimal strings of nanoseconds, null for a file without messages). A file that cannot
// be read is reported on stderr; the exit status is then 1 (the other files are still read).
//
// Used by tests/runtime/test_independent_reader.py, which installs the packages of package.json
// beside a copy of this script.

import { open } from "node:fs/promises";

import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";

async function readOne(path, decompressHandlers) {
  const handle = await open(path, "r");
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: new FileHandleReadable(handle),
      decompressHandlers,
    });
    const channels = {};
    let messages = 0;
    let start;
    let end;
    for await (const message of reader.readMessages()) {
      const channel = reader.channelsById.get(message.channelId);
      if (channel === undefined) {
        throw new Error(`message on channel ${message.channelId}, which the summary does not have`);
      }
      channels[channel.topic] = (channels[channel.topic] ?? 0) + 1;
      messages += 1;
      if (start === undefined || message.logTime < start) start = message.logTime;
      if (end === undefined || message.logTime > end) end = message.logTime;
    }
    const attachments = [];
    for await (const attachment of reader.readAttachments()) attachments.push(attachment.name);
    const metadata = [];
    for await (const record of reader.readMetadata()) metadata.push(record.name);
    return {
      path,
      messages,
      channels,
      schemas: [...reader.schemasById.values()].map((s) => s.name),
      attachments,
      metadata,
      start: start === undefined ? null : start.toString(),
      end: end === undefined ? null : end.toString(),
    };
  } finally {
    await handle.close();
  }
}

async function main(paths) {
  if (paths.length === 0) {
    process.stderr.write("usage: node read_mcap.mjs FILE.mcap [FILE.mcap ...]\n");
    return 2;
  }
  const decompressHandlers = await loadDecompressHandlers();
  let failed = 0;
  for (const path of paths) {
    try {
      process.stdout.write(JSON.stringify(await readOne(path, decompressHandlers)) + "\n");
    } catch (err) {
      failed += 1;
      process.stderr.write(`${path}: cannot read: ${err instanceof Error ? err.message : String(err)}\n`);
    }
  }
  return failed ? 1 : 0;
}

process.exitCode = await main(process.argv.slice(2));
