// An @mcap/core IReadable over a file on disk (shared by the test scripts here).
import { open } from "node:fs/promises";

export async function openReadable(path) {
  const handle = await open(path, "r");
  return {
    handle,
    size: async () => BigInt((await handle.stat()).size),
    read: async (offset, length) => {
      const buf = Buffer.alloc(Number(length));
      const { bytesRead } = await handle.read(buf, 0, Number(length), Number(offset));
      if (bytesRead !== Number(length)) throw new Error(`short read at ${offset}`);
      return new Uint8Array(buf.buffer, buf.byteOffset, bytesRead);
    },
  };
}
