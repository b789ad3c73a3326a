// The fuzz campaign: a seeded sequence of connects, bursts of fuzzed calls on several connections
// at once, graceful closes and abrupt drops, against a running hub over real sockets. It never
// throws for what the hub does: it records each broken invariant as a violation, so a test can
// assert there are none and a benchmark can print them.
//
// Invariants:
// - every invocation (a call with an invocation id) gets exactly one Completion, or its connection
//   is closed by the hub with a reason (a Close message with an error, or a size/policy close code);
//   nothing else closes a connection, and no Completion comes for a non-blocking send;
// - a call the schemas refuse (or an unknown method, a wrong argument count) is answered with an
//   error; every error is a non-empty sentence, never an internal one (a stack overflow, a
//   TypeError, "an unexpected error");
// - a canary connection's Time() is answered within a loose bound throughout;
// - a canary agent announced at the start is in the snapshot at the end with its last state.
import { decode, encode } from '@msgpack/msgpack';
import { PROTOCOL_VERSION } from '@cam/protocol';
import { rng } from '@cam/testing';
import { RawClient, type HubProtocolName } from '../../raw/raw-client';
import { jsonRecord, lengthPrefixed, type WireMessage } from '../../raw/wire';
import { fuzzCall, refused, type CallContext, type FuzzCall, type FrameChoice } from './frames';
import { int, pick, type IdSource, type Rand } from './schema-values';

export interface CampaignOptions {
  /** The hub's base URL (http://127.0.0.1:PORT); the CAM hub is at /hub. */
  url: string;
  seed: number;
  /** Fuzzed frames to send in all. */
  frames: number;
  /** Fuzz connections open at once (default 4). */
  connections?: number;
  /** How long an answer may take before it counts as lost (default 10 s). */
  answerTimeoutMs?: number;
  /** The canary's Time() bound (default 5 s: loose, the machine may be loaded). */
  canaryBoundMs?: number;
  choice?: FrameChoice;
}

export interface CampaignReport {
  seed: number;
  frames: number;
  invocations: number;
  sends: number;
  answers: number;
  results: number;
  /** Error answers by kind (the text up to its first colon, or its first words). */
  errorsByKind: Record<string, number>;
  /** Calls sent, by target (unknown methods under their own names) and by protocol. */
  callsByTarget: Record<string, number>;
  callsByProtocol: Record<HubProtocolName, number>;
  /** Connections the hub closed, by reason. */
  closesByReason: Record<string, number>;
  connects: number;
  drops: number;
  canaryRoundTripsMs: number[];
  violations: string[];
  durationMs: number;
}

/** Error texts that mean the hub failed inside, not that it refused the input. */
const INTERNAL = /unexpected error|maximum call stack|is not a function|cannot read propert|is not defined|is not iterable|of undefined|of null|\[object Object\]/i;
/** WebSocket close codes that are a stated refusal: bad data, policy, too big. */
const REASONED_CODES = new Set([1007, 1008, 1009]);
const MAX_VIOLATIONS = 20;

/** A tally keyed by text the fuzz chose ('constructor', 'toString' included): no prototype behind it. */
export function counts(): Record<string, number> {
  return Object.create(null) as Record<string, number>;
}

export function errorKind(error: string): string {
  const colon = error.indexOf(':');
  const head = colon > 0 && colon < 40 ? error.slice(0, colon) : error.split(/\s+/).slice(0, 3).join(' ');
  return head.length > 40 ? `${head.slice(0, 40)}…` : head;
}

class IdPool implements IdSource {
  constructor(private readonly ids: readonly string[]) {}
  id(r: Rand): string {
    return pick(r, this.ids);
  }
}

interface FuzzConnection {
  client: RawClient;
  protocol: HubProtocolName;
  ctx: CallContext;
  pending: Map<string, FuzzCall>;
  nextId: number;
}

/**
 * The frame of a call, and the call as the hub will decode it: JSON turns NaN and Infinity into
 * null and drops undefined fields, so whether the schemas refuse it is decided on what arrives.
 */
function encodeCall(protocol: HubProtocolName, call: FuzzCall, id: string | undefined): { frame: Buffer | string; call: FuzzCall } {
  const type = call.kind === 'stream' ? 4 : 1;
  if (protocol === 'json') {
    const text = jsonRecord({ type, ...(id !== undefined ? { invocationId: id } : {}), target: call.target, arguments: call.args });
    const args = (JSON.parse(text.slice(0, -1)) as { arguments: unknown[] }).arguments;
    return { frame: text, call: { ...call, args, invalid: call.mutation === 'unknown method' || refused(call.target, args) } };
  }
  const payload = encode([type, {}, id ?? null, call.target, call.args, []], { ignoreUndefined: true, maxDepth: 1_000 });
  const args = (decode(payload) as unknown[])[4] as unknown[];
  return { frame: lengthPrefixed(payload), call: { ...call, args, invalid: call.mutation === 'unknown method' || refused(call.target, args) } };
}

function describe(call: FuzzCall): string {
  return `${call.kind} ${JSON.stringify(call.target).slice(0, 40)} (${call.mutation})`;
}

export async function runCampaign(options: CampaignOptions): Promise<CampaignReport> {
  const started = performance.now();
  const r = rng(options.seed);
  const answerTimeout = options.answerTimeoutMs ?? 10_000;
  const canaryBound = options.canaryBoundMs ?? 5_000;
  const width = options.connections ?? 4;
  const hubUrl = options.url;
  const report: CampaignReport = {
    seed: options.seed, frames: 0, invocations: 0, sends: 0, answers: 0, results: 0,
    errorsByKind: counts(), callsByTarget: counts(), callsByProtocol: { json: 0, messagepack: 0 }, closesByReason: counts(), connects: 0, drops: 0, canaryRoundTripsMs: [], violations: [], durationMs: 0,
  };
  const violate = (what: string): void => {
    if (report.violations.length < MAX_VIOLATIONS) report.violations.push(`seed ${options.seed}: ${what}`);
  };
  // The fuzz's ids: agents, owners, zones all share a small pool, so calls meet each other's
  // agents. The canary's ids are outside it: an operator may remove any agent, and the fuzz is
  // not meant to guess the canary's ids, only to leave them alone by accident.
  const ids = new IdPool(Array.from({ length: 16 }, (_, i) => `fz-${options.seed % 1000}-${i}`));
  const owners = Array.from({ length: 6 }, (_, i) => `fz-${options.seed % 1000}-${i}`);

  // ---- the canaries
  const canaryOwner = `canary-${options.seed}`;
  const canaryAgentId = `canary-agent-${options.seed}`;
  const keeper = await RawClient.connect(hubUrl, 'json', { path: '/hub' });
  const watch = await RawClient.connect(hubUrl, 'messagepack', { path: '/hub' });
  const lastState = { id: canaryAgentId, seq: 3, t: 0.3, position: [12.5, -40, 80], velocity: [1, 0, 0], attitude: [0, 0, 0.5], mode: 'hold' };
  try {
    const hello = await keeper.invoke('Hello', [{ protocolVersion: PROTOCOL_VERSION, ownerId: canaryOwner, ownerKind: 'tab' }]);
    if (hello.error) throw new Error(`the canary's Hello was refused: ${hello.error}`);
    const watchHello = await watch.invoke('Hello', [{ protocolVersion: PROTOCOL_VERSION, ownerId: `${canaryOwner}-watch`, ownerKind: 'tab' }]);
    if (watchHello.error) throw new Error(`the watcher's Hello was refused: ${watchHello.error}`);
    const first = { ...lastState, seq: 1, t: 0.1, position: [0, 0, 50] };
    const announced = await keeper.invoke('Announce', [{ id: canaryAgentId, type: 'quadrotor', ownerId: canaryOwner, ownerKind: 'tab', name: 'Canary', state: first }]);
    if (announced.error) throw new Error(`the canary's Announce was refused: ${announced.error}`);
    const epoch = (announced.result as { epoch: number }).epoch;
    for (const seq of [2, 3]) {
      const s = seq === 3 ? { ...lastState, epoch } : { ...first, seq, t: seq / 10, epoch };
      const done = await keeper.invoke('PublishState', [s]);
      if (done.error) throw new Error(`the canary's state ${seq} was refused: ${done.error}`);
    }

    // ---- the fuzz
    const live: FuzzConnection[] = [];
    const open = async (): Promise<void> => {
      const protocol: HubProtocolName = r() < 0.5 ? 'json' : 'messagepack';
      const ownerKind = r() < 0.8 ? 'tab' : pick(r, ['external', 'service', 'worker', 'bridge', 'replay']);
      report.connects++;
      try {
        const client = await RawClient.connect(hubUrl, protocol, { path: '/hub' });
        live.push({ client, protocol, ctx: { ownerId: pick(r, owners), ownerKind, helloSent: false }, pending: new Map(), nextId: 1 });
      } catch (e) {
        // a refused connect is an answer too (a connection limit, say), as long as it is an answer
        const message = (e as Error).message;
        if (!/refused with HTTP 4\d\d|handshake refused|negotiate answered 4\d\d|429|503/.test(message)) violate(`a connect failed: ${message}`);
        else report.closesByReason[`connect refused: ${message.slice(0, 60)}`] = (report.closesByReason[`connect refused: ${message.slice(0, 60)}`] ?? 0) + 1;
      }
    };
    const remove = (c: FuzzConnection): void => {
      live.splice(live.indexOf(c), 1);
    };

    /** Waits for every pending answer of one connection; records what broke. */
    const settle = async (c: FuzzConnection): Promise<void> => {
      for (const [id, call] of c.pending) {
        let m: WireMessage;
        try {
          m = await c.client.next((x) => x.type === 3 && x.invocationId === id, answerTimeout, `the Completion of ${id}`);
        } catch (e) {
          if (c.client.isOpen) {
            violate(`no answer within ${answerTimeout} ms to ${describe(call)} on an open connection`);
            c.client.ws.terminate();
          } else {
            await closedWithReason(c);
          }
          c.pending.clear();
          remove(c);
          return;
        }
        c.pending.delete(id);
        report.answers++;
        if (m.error !== undefined) {
          const error = String(m.error);
          report.errorsByKind[errorKind(error)] = (report.errorsByKind[errorKind(error)] ?? 0) + 1;
          if (error.trim().length === 0) violate(`an empty error for ${describe(call)}`);
          if (INTERNAL.test(error)) violate(`an internal error for ${describe(call)}: ${error.slice(0, 200)}`);
        } else {
          report.results++;
          if (call.invalid) violate(`${describe(call)} was accepted, but its schema refuses it: ${JSON.stringify(call.args).slice(0, 200)}`);
        }
      }
      // whatever Completion is left over answers nothing we asked, or answers it twice
      const extra = c.client.received.filter((m) => m.type === 3);
      for (const m of extra) violate(`an extra Completion (id ${String(m.invocationId)}): ${JSON.stringify(m.raw).slice(0, 200)}`);
      if (extra.length) c.client.received.splice(0, c.client.received.length, ...c.client.received.filter((m) => m.type !== 3));
    };

    /** A connection the hub closed: fine with a stated reason, a broken invariant without one. */
    const closedWithReason = async (c: FuzzConnection): Promise<void> => {
      const socket = await c.client.socketClosed(answerTimeout).catch(() => undefined);
      const close = c.client.received.find((m) => m.type === 7);
      let reason: string | undefined;
      if (close && typeof close.error === 'string' && close.error.length > 0) reason = close.error;
      else if (socket && REASONED_CODES.has(socket.code)) reason = `close code ${socket.code}${socket.reason ? `: ${socket.reason}` : ''}`;
      if (!reason) {
        violate(`the hub closed a connection without a reason (close code ${socket?.code ?? '?'}, Close message ${JSON.stringify(close?.raw)})`);
        return;
      }
      if (INTERNAL.test(reason)) violate(`a connection closed for an internal error: ${reason.slice(0, 200)}`);
      const kind = errorKind(reason);
      report.closesByReason[kind] = (report.closesByReason[kind] ?? 0) + 1;
    };

    while (report.frames < options.frames && report.violations.length < MAX_VIOLATIONS) {
      while (live.length < width) await open();
      // churn: an abrupt drop with calls in flight, a graceful close, an extra connection
      const roll = r();
      if (roll < 0.04 && live.length > 0) {
        const victim = pick(r, live);
        const call = fuzzCall(r, ids, victim.ctx, options.choice);
        victim.client.send(encodeCall(victim.protocol, call, 'dropped').frame, victim.protocol === 'messagepack');
        victim.client.ws.terminate();
        report.frames++;
        report.drops++;
        remove(victim);
      } else if (roll < 0.06 && live.length > 0) {
        const leaving = pick(r, live);
        await settle(leaving);
        if (live.includes(leaving)) {
          await leaving.client.close();
          remove(leaving);
        }
      }
      // bursts on a few connections at once, the canary's Time() among them
      const busy = live.slice().sort(() => r() - 0.5).slice(0, int(r, 1, Math.min(3, live.length)));
      const t0 = performance.now();
      const canary = watch.invoke('Time', [], canaryBound).then(
        (m) => {
          report.canaryRoundTripsMs.push(performance.now() - t0);
          if (m.error !== undefined || typeof m.result !== 'number') violate(`the canary's Time() answered ${JSON.stringify(m.raw)}`);
        },
        (e: Error) => violate(`the canary's Time() was not answered within ${canaryBound} ms: ${e.message.slice(0, 200)}`),
      );
      for (const c of busy) {
        for (let i = 0, n = int(r, 1, 8); i < n && report.frames < options.frames; i++) {
          const generated = fuzzCall(r, ids, c.ctx, options.choice);
          if (generated.target === 'Hello') c.ctx.helloSent = true;
          const id = generated.kind === 'send' ? undefined : `${c.nextId++}`;
          const { frame, call } = encodeCall(c.protocol, generated, id);
          if (id !== undefined) c.pending.set(id, call);
          if (id === undefined) report.sends++;
          else report.invocations++;
          if (!c.client.isOpen) break;
          c.client.send(frame, c.protocol === 'messagepack' || r() < 0.2);
          report.callsByTarget[call.target] = (report.callsByTarget[call.target] ?? 0) + 1;
          report.callsByProtocol[c.protocol]++;
          report.frames++;
        }
      }
      for (const c of busy) if (live.includes(c)) await settle(c);
      await canary;
    }
    for (const c of live.slice()) {
      await settle(c);
      if (live.includes(c)) await c.client.close();
    }

    // ---- nothing accepted was lost
    const snap = await keeper.invoke('GetSnapshot', [], answerTimeout);
    const agents = ((snap.result as { agents?: Array<{ announcement: { id: string }; state: Record<string, unknown> }> })?.agents ?? []);
    const mine = agents.find((a) => a.announcement.id === canaryAgentId);
    if (!mine) violate(`the canary agent ${canaryAgentId} is gone from the snapshot (${snap.error ?? `${agents.length} agents`})`);
    else {
      const s = mine.state;
      if (s.seq !== lastState.seq || JSON.stringify(s.position) !== JSON.stringify(lastState.position)) {
        violate(`the canary agent's last state changed: seq ${String(s.seq)}, position ${JSON.stringify(s.position)}`);
      }
    }
    if (!keeper.isOpen || !watch.isOpen) violate('a canary connection was closed');
  } finally {
    await keeper.close();
    await watch.close();
  }
  report.durationMs = performance.now() - started;
  return report;
}
