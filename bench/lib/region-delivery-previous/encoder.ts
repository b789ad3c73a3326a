// The previous compact-frame encoder of the hub's delivery path (packages/protocol/src/compact.ts
// before frames were gathered from columns): it writes a block from AgentState objects, reading each
// state's properties and arrays and looking its mode up by name, once per frame a state is in.
import { FLIGHT_MODES, FRAME_HEADER_BYTES, FrameBuffer, NO_EPOCH, blockBytes, type FrameState } from '@cam/protocol';

const BLOCK_HEADER_BYTES = 8;
const MODE_INDEX = new Map<string, number>(FLIGHT_MODES.map((m, i) => [m, i]));

function writeBlock(buffer: ArrayBuffer, offset: number, states: readonly FrameState[], handleAt: (i: number) => number): void {
  const n = states.length;
  const head = new Uint32Array(buffer, offset, 2);
  head[0] = n;
  let at = offset + BLOCK_HEADER_BYTES;
  const t = new Float64Array(buffer, at, n);
  at += 8 * n;
  const p = new Float32Array(buffer, at, 3 * n);
  at += 12 * n;
  const v = new Float32Array(buffer, at, 3 * n);
  at += 12 * n;
  const a = new Float32Array(buffer, at, 3 * n);
  at += 12 * n;
  const h = new Uint32Array(buffer, at, n);
  at += 4 * n;
  const seq = new Uint32Array(buffer, at, n);
  at += 4 * n;
  const epoch = new Uint32Array(buffer, at, n);
  at += 4 * n;
  const mode = new Uint8Array(buffer, at, n);
  for (let i = 0; i < n; i++) {
    const s = states[i];
    const k = 3 * i;
    t[i] = s.t;
    const sp = s.position, sv = s.velocity, sa = s.attitude;
    p[k] = sp[0];
    p[k + 1] = sp[1];
    p[k + 2] = sp[2];
    v[k] = sv[0];
    v[k + 1] = sv[1];
    v[k + 2] = sv[2];
    a[k] = sa[0];
    a[k + 1] = sa[1];
    a[k + 2] = sa[2];
    h[i] = handleAt(i);
    seq[i] = s.seq >>> 0;
    epoch[i] = s.epoch === undefined ? NO_EPOCH : s.epoch >>> 0;
    mode[i] = MODE_INDEX.get(s.mode) ?? 0;
  }
}

function writeHeader(out: Uint8Array, count: number, handleSpace: number, blocks: number, hubTime: number): void {
  const view = new DataView(out.buffer, out.byteOffset, FRAME_HEADER_BYTES);
  view.setUint8(0, 1);
  view.setUint8(1, 0);
  view.setUint16(2, FRAME_HEADER_BYTES, true);
  view.setUint32(4, count, true);
  view.setUint32(8, handleSpace >>> 0, true);
  view.setUint32(12, blocks, true);
  view.setFloat64(16, hubTime, true);
}

/** Encodes states as a frame of one block where the caller has each state's handle already (`handles[i]`). */
export function encodeStateFrameWithHandles(states: readonly FrameState[], handles: ArrayLike<number>, handleSpace: number, hubTime: number): FrameBuffer {
  if (handles.length !== states.length) throw new RangeError(`encodeStateFrameWithHandles: ${handles.length} handles for ${states.length} states`);
  const out = new FrameBuffer(FRAME_HEADER_BYTES + blockBytes(states.length));
  writeHeader(out, states.length, handleSpace, 1, hubTime);
  writeBlock(out.buffer as ArrayBuffer, FRAME_HEADER_BYTES, states, (i) => handles[i]);
  return out;
}
