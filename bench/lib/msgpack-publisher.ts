// A lean SignalR MessagePack client for load generation, and PublishStates messages encoded once and
// then rewritten in place every tick: a publisher of thousands of agents then costs a few float writes
// per state, not an object, an array and a JSON number printout per field.
//
// The message is a complete SignalR MessagePack frame (VarInt length prefix, then the Invocation
// [1, {}, nil, "PublishStates", [{states: [...]}], []]). Every field that changes is written with a
// fixed-width MessagePack type (uint32 for seq, float64 for t and the vectors), so the frame's length
// and every field's offset stay the same from tick to tick.
import { decodeMulti, encode } from '@msgpack/msgpack';
import WebSocket from 'ws';

/** VarInt length prefix of the SignalR MessagePack framing. */
function varint(n: number): number[] {
  const out: number[] = [];
  do {
    let b = n & 0x7f;
    n >>>= 7;
    if (n > 0) b |= 0x80;
    out.push(b);
  } while (n > 0);
  return out;
}

function frame(body: Uint8Array): Buffer {
  return Buffer.concat([Buffer.from(varint(body.length)), body]);
}

/** Splits a binary WebSocket message into the MessagePack messages it frames. */
function* unframe(data: Buffer): Generator<Uint8Array> {
  let at = 0;
  while (at < data.length) {
    let size = 0;
    let shift = 0;
    let b: number;
    do {
      b = data[at++];
      size |= (b & 0x7f) << shift;
      shift += 7;
    } while (b & 0x80);
    yield data.subarray(at, at + size);
    at += size;
  }
}

export class MsgpackClient {
  private nextId = 1;
  private readonly waiting = new Map<string, { resolve: (result: unknown) => void; reject: (e: Error) => void }>();

  private constructor(private readonly ws: WebSocket) {
    ws.on('message', (data: Buffer, isBinary: boolean) => {
      if (!isBinary) return; // the handshake answer
      for (const body of unframe(data)) {
        for (const m of decodeMulti(body) as Iterable<unknown[]>) this.onMessage(m);
      }
    });
    ws.on('close', () => {
      for (const w of this.waiting.values()) w.reject(new Error('the connection closed'));
      this.waiting.clear();
    });
    ws.on('error', () => undefined);
  }

  static async connect(hubUrl: string, timeoutMs = 10_000): Promise<MsgpackClient> {
    const res = await fetch(`${hubUrl}/negotiate?negotiateVersion=1`, { method: 'POST', signal: AbortSignal.timeout(timeoutMs) });
    if (res.status !== 200) throw new Error(`negotiate answered ${res.status}`);
    const { connectionToken } = (await res.json()) as { connectionToken: string };
    const ws = new WebSocket(`${hubUrl.replace(/^http/, 'ws')}?id=${connectionToken}`, { perMessageDeflate: false });
    await new Promise<void>((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error(`no handshake answer within ${timeoutMs} ms`)), timeoutMs);
      ws.once('open', () => ws.send('{"protocol":"messagepack","version":1}\x1e'));
      ws.once('message', () => {
        clearTimeout(timer);
        resolve();
      });
      ws.once('error', (e) => {
        clearTimeout(timer);
        reject(e);
      });
    });
    return new MsgpackClient(ws);
  }

  /** An invocation; resolves with its result, rejects with the hub's error. */
  invoke(target: string, args: unknown[] = []): Promise<unknown> {
    const id = String(this.nextId++);
    const done = new Promise<unknown>((resolve, reject) => this.waiting.set(id, { resolve, reject }));
    this.ws.send(frame(encode([1, {}, id, target, args, []])));
    return done;
  }

  /** Sends a frame as is (see StateBatchTemplate). */
  sendFrame(bytes: Buffer): void {
    this.ws.send(bytes);
  }

  /** Bytes queued in this process that the kernel has not taken yet. */
  get sendBuffered(): number {
    return this.ws.bufferedAmount;
  }

  close(): void {
    this.ws.terminate();
  }

  private onMessage(m: unknown[]): void {
    if (m[0] === 6) {
      this.ws.send(frame(encode([6])));
      return;
    }
    if (m[0] !== 3) return;
    const w = this.waiting.get(m[2] as string);
    if (!w) return;
    this.waiting.delete(m[2] as string);
    if (m[3] === 1) w.reject(new Error(String(m[4])));
    else w.resolve(m[4]);
  }
}

/** Writes MessagePack by hand, remembering where each fixed-width field sits. */
class Writer {
  bytes: number[] = [];
  str(s: string): void {
    const b = Buffer.from(s, 'utf8');
    if (b.length < 32) this.bytes.push(0xa0 | b.length);
    else this.bytes.push(0xd9, b.length);
    this.bytes.push(...b);
  }
  /** A float64 placeholder; returns its offset. */
  f64(): number {
    this.bytes.push(0xcb);
    const at = this.bytes.length;
    this.bytes.push(0, 0, 0, 0, 0, 0, 0, 0);
    return at;
  }
  /** A uint32 placeholder; returns its offset. */
  u32(): number {
    this.bytes.push(0xce);
    const at = this.bytes.length;
    this.bytes.push(0, 0, 0, 0);
    return at;
  }
}

/** One AgentState's fields in a batch frame: offsets of seq, t and the nine vector components. */
interface Slots {
  seq: number;
  t: number;
  vec: number[];
}

/** A PublishStates frame for a fixed list of agents, rewritten in place each tick. */
export class StateBatchTemplate {
  readonly bytes: Buffer;
  private readonly view: DataView;
  private readonly slots: Slots[] = [];

  constructor(ids: readonly string[], mode: string) {
    const w = new Writer();
    // [1, {}, nil, "PublishStates", [{states: [...]}], []]
    w.bytes.push(0x96, 0x01, 0x80, 0xc0);
    w.str('PublishStates');
    w.bytes.push(0x91, 0x81);
    w.str('states');
    w.bytes.push(0xdc, ids.length >> 8, ids.length & 0xff); // array16
    for (const id of ids) {
      w.bytes.push(0x87); // fixmap of 7
      w.str('id');
      w.str(id);
      w.str('seq');
      const seq = w.u32();
      w.str('t');
      const t = w.f64();
      const vec: number[] = [];
      for (const key of ['position', 'velocity', 'attitude']) {
        w.str(key);
        w.bytes.push(0x93);
        for (let k = 0; k < 3; k++) vec.push(w.f64());
      }
      w.str('mode');
      w.str(mode);
      this.slots.push({ seq, t, vec });
    }
    w.bytes.push(0x90);
    const prefix = varint(w.bytes.length);
    this.bytes = Buffer.from([...prefix, ...w.bytes]);
    for (const s of this.slots) {
      s.seq += prefix.length;
      s.t += prefix.length;
      for (let k = 0; k < 9; k++) s.vec[k] += prefix.length;
    }
    this.view = new DataView(this.bytes.buffer, this.bytes.byteOffset, this.bytes.byteLength);
  }

  get count(): number {
    return this.slots.length;
  }

  /** Writes agent i's state: `vec` holds position, velocity and attitude (9 numbers) from `at`. */
  set(i: number, seq: number, t: number, vec: ArrayLike<number>, at = 0): void {
    const s = this.slots[i];
    this.view.setUint32(s.seq, seq >>> 0);
    this.view.setFloat64(s.t, t);
    for (let k = 0; k < 9; k++) this.view.setFloat64(s.vec[k], vec[at + k]);
  }
}
