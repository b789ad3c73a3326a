// Bundled into a headless Chromium page by bench/compact.ts: the subscriber's decode in a browser's
// main thread, JSON AgentStateBatch text against a MessagePack AgentStateFrame, both as the hub
// writes them (SignalR invocation, one message per batch), reading every position.
import { Decoder, encode } from '@msgpack/msgpack';
import { StateFrameDecoder, encodeStateFrame, type AgentState } from '@cam/protocol';
import { rng } from '@cam/testing';

export function run(n: number, rounds: number): Record<string, number> {
  const r = rng(14);
  const states: AgentState[] = Array.from({ length: n }, (_, i) => ({
    id: `worker-1:vtol-${i}`,
    seq: 1000 + i,
    t: 100 + r(),
    position: [(r() * 2 - 1) * 20_000, (r() * 2 - 1) * 20_000, r() * 600],
    velocity: [(r() * 2 - 1) * 60, (r() * 2 - 1) * 60, r() * 4],
    attitude: [r() * 0.1, r() * 0.1, r() * 6.28],
    mode: 'waypoint',
    epoch: 1,
  }));
  const text = JSON.stringify({ type: 1, target: 'AgentStateBatch', arguments: [{ states }] });
  const frame = encodeStateFrame(states, (id) => Number(id.slice(15)) + 1, 1, 0);
  const bytes = encode([1, {}, null, 'AgentStateFrame', [{ frame }], []]);
  const positions = new Float32Array(3 * n);
  const pack = new Decoder();
  const frames = new StateFrameDecoder();
  let sink = 0;
  const cases: Record<string, () => void> = {
    'JSON AgentStateBatch': () => {
      const list = (JSON.parse(text) as { arguments: [{ states: AgentState[] }] }).arguments[0].states;
      for (let i = 0; i < list.length; i++) {
        const p = list[i].position;
        positions[3 * i] = p[0];
        positions[3 * i + 1] = p[1];
        positions[3 * i + 2] = p[2];
      }
      sink += positions[0];
    },
    'MessagePack AgentStateFrame': () => {
      const m = pack.decode(bytes) as [number, object, null, string, [{ frame: Uint8Array }]];
      frames.decode(m[4][0].frame);
      positions.set(frames.position.subarray(0, 3 * frames.count));
      sink += positions[0];
    },
  };
  const out: Record<string, number> = {};
  for (const [name, fn] of Object.entries(cases)) {
    const runs: number[] = [];
    for (let k = 0; k < rounds; k++) {
      fn();
      let reps = 1;
      for (;;) {
        const t0 = performance.now();
        for (let i = 0; i < reps; i++) fn();
        const ms = performance.now() - t0;
        if (ms > 150) {
          runs.push((ms * 1e6) / reps / n);
          break;
        }
        reps *= 2;
      }
    }
    runs.sort((a, b) => a - b);
    out[name] = runs[runs.length >> 1];
  }
  if (sink === 42) out.sink = sink;
  return out;
}
