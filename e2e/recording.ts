import { spawn } from 'node:child_process';
import { readFile } from 'node:fs/promises';
import { fileURLToPath } from 'node:url';
import * as zstd from '@foxglove/wasm-zstd';
import { McapIndexedReader, type IReadable } from '@mcap/core';

// Headless recordings for the browser specs: `cam run --record`, and the file read back in Node
// with @mcap/core (the reference reader, independent of the web app's own loader).

const ROOT = fileURLToPath(new URL('..', import.meta.url));

/** Runs `cam run SCENARIO --record MCAP --out REPORT`; rejects with its stderr if it fails or overruns. */
export function recordHeadless(scenario: string, mcap: string, report: string, timeoutMs: number): Promise<void> {
  return new Promise((resolve, reject) => {
    const child = spawn(process.execPath, ['packages/services/bin/cam.mjs', 'run', scenario, '--record', mcap, '--out', report, '--quiet'], { cwd: ROOT, stdio: ['ignore', 'ignore', 'pipe'] });
    let stderr = '';
    child.stderr.on('data', (d: Buffer) => (stderr += d.toString()));
    const timer = setTimeout(() => {
      child.kill('SIGKILL');
      reject(new Error(`cam run --record did not finish within ${timeoutMs} ms`));
    }, timeoutMs);
    child.on('exit', (code) => {
      clearTimeout(timer);
      if (code === 0) resolve();
      else reject(new Error(`cam run --record exited with ${code}: ${stderr}`));
    });
  });
}

export interface RecordedPositions {
  startNs: bigint;
  /** Per agent: log times (s since the first message) and positions, ascending. */
  agents: Map<string, { t: number[]; p: [number, number, number][] }>;
}

export async function readPositions(path: string): Promise<RecordedPositions> {
  await zstd.isLoaded;
  const bytes = new Uint8Array(await readFile(path));
  const readable: IReadable = {
    size: async () => BigInt(bytes.byteLength),
    read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers: { zstd: (data, size) => zstd.decompress(data, Number(size)) } });
  const startNs = reader.statistics!.messageStartTime;
  const topics = new Map([...reader.channelsById].map(([id, c]) => [id, c.topic]));
  const agents: RecordedPositions['agents'] = new Map();
  const text = new TextDecoder();
  for await (const m of reader.readMessages({ topics: ['AgentAnnouncement', 'AgentState'], validateCrcs: true })) {
    const value = JSON.parse(text.decode(m.data));
    const state = topics.get(m.channelId) === 'AgentAnnouncement' ? value.state : value;
    const t = Number(m.logTime - startNs) / 1e9;
    let a = agents.get(state.id);
    if (!a) agents.set(state.id, (a = { t: [], p: [] }));
    if (a.t.length > 0 && a.t[a.t.length - 1] >= t) continue; // the announcement's state and the first state share a time
    a.t.push(t);
    a.p.push(state.position);
  }
  return { startNs, agents };
}

/** Position at t between the bracketing recorded states (linear), or undefined before the first. */
export function positionAt(track: { t: number[]; p: [number, number, number][] }, t: number): [number, number, number] | undefined {
  let i = -1;
  while (i + 1 < track.t.length && track.t[i + 1] <= t) i++;
  if (i < 0) return undefined;
  const next = track.t[i + 1];
  if (next === undefined) return track.p[i];
  const f = (t - track.t[i]) / (next - track.t[i]);
  const a = track.p[i];
  const b = track.p[i + 1];
  return [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f];
}
