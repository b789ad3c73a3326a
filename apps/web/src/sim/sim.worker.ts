/// <reference lib="webworker" />
import { AgentHost } from '@cam/sim';
import { FRAME_STRIDE, MODES, type FromWorker, type ToWorker } from './messages';

// Runs the AgentHost for this tab's own agents off the render loop. Steps in real time, hands
// due states to the main thread for publishing, and posts every own agent's pose ~30 times a
// second in one transferable buffer for drawing.

const scope = self as unknown as DedicatedWorkerGlobalScope;
const seed = (Math.random() * 2 ** 31) >>> 0;
let host = new AgentHost({ dt: 0.02, publishHz: 10, seed });
/** The wind the host flies in (JSON), so a reconnect to the same world keeps the host. */
let windKey = 'none';
const STEP_MS = 16;
const FRAME_MS = 33;
const modeIndex = new Map(MODES.map((m, i) => [m, i]));

let last = performance.now();
let lastFrame = 0;
let layout = 0;
let lastIds: string[] = [];

function post(message: FromWorker, transfer: Transferable[] = []): void {
  scope.postMessage(message, transfer);
}

function fail(req: number, err: unknown): void {
  post({ kind: 'reply', req, error: err instanceof Error ? err.message : String(err) });
}

scope.onmessage = (ev: MessageEvent<ToWorker>) => {
  const m = ev.data;
  switch (m.kind) {
    case 'spawn':
      try {
        const state = host.spawn({ id: m.spec.id, type: m.spec.type, position: m.spec.position, yaw: m.spec.yaw, mode: m.spec.mode });
        post({ kind: 'reply', req: m.req, state });
      } catch (err) {
        fail(m.req, err);
      }
      break;
    case 'adopt':
      try {
        host.adopt(m.snapshot);
        post({ kind: 'reply', req: m.req, state: host.state(m.snapshot.announcement.id) });
      } catch (err) {
        fail(m.req, err);
      }
      break;
    case 'command':
      try {
        host.command(m.id, m.command);
        post({ kind: 'reply', req: m.req, state: host.state(m.id) });
      } catch (err) {
        fail(m.req, err);
      }
      break;
    case 'remove':
      host.remove(m.id);
      break;
    case 'epoch':
      if (host.has(m.id)) host.setEpoch(m.id, m.epoch);
      break;
    case 'forget':
      host.forget(m.id);
      break;
    case 'convoy':
      try {
        host.setConvoy(m.plan); // a disbanded plan clears the convoy
      } catch (err) {
        post({ kind: 'warning', message: `convoy ${m.plan.id}: ${err instanceof Error ? err.message : String(err)}` });
      }
      break;
    case 'observe':
      host.observe(m.states);
      break;
    case 'wind': {
      // The world's wind is fixed for a hub's life; it comes with the world, before any agent.
      const key = m.wind ? JSON.stringify(m.wind) : 'none';
      if (key === windKey) break;
      if (host.ids().length > 0) {
        post({ kind: 'warning', message: `the hub's wind changed while this tab flies agents; they keep the previous wind until reload` });
        break;
      }
      try {
        host = new AgentHost({ dt: 0.02, publishHz: 10, seed, ...(m.wind ? { wind: m.wind } : {}), ...(m.startTick !== undefined ? { startTick: m.startTick } : {}) });
        windKey = key;
      } catch (err) {
        post({ kind: 'warning', message: `wind: ${err instanceof Error ? err.message : String(err)}` });
      }
      break;
    }
  }
};

function sameIds(a: string[], b: string[]): boolean {
  if (a.length !== b.length) return false;
  for (let i = 0; i < a.length; i++) if (a[i] !== b[i]) return false;
  return true;
}

function tick(): void {
  const now = performance.now();
  // Cap a long pause (a throttled background tab) so the agents do not leap.
  const elapsed = Math.min(0.25, (now - last) / 1000);
  last = now;
  host.advance(elapsed);
  const due = host.takeDue();
  if (due.length > 0) post({ kind: 'publish', states: due });
  if (now - lastFrame < FRAME_MS) return;
  lastFrame = now;
  const states = host.states();
  const ids = states.map((s) => s.id);
  const changed = !sameIds(ids, lastIds);
  if (changed) {
    layout++;
    lastIds = ids;
  }
  const data = new Float64Array(states.length * FRAME_STRIDE);
  const modes = new Uint8Array(states.length);
  states.forEach((s, i) => {
    const o = i * FRAME_STRIDE;
    data[o] = s.position[0];
    data[o + 1] = s.position[1];
    data[o + 2] = s.position[2];
    data[o + 3] = s.velocity[0];
    data[o + 4] = s.velocity[1];
    data[o + 5] = s.velocity[2];
    data[o + 6] = s.attitude[0];
    data[o + 7] = s.attitude[1];
    data[o + 8] = s.attitude[2];
    data[o + 9] = s.t;
    modes[i] = modeIndex.get(s.mode) ?? 0;
  });
  post({ kind: 'frame', layout, ids: changed ? ids : undefined, modes, data }, [data.buffer, modes.buffer]);
}

setInterval(tick, STEP_MS);
post({ kind: 'ready' });
