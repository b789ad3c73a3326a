import type { HostWind, LinkedHost } from '@cam/client';
import type { AgentSnapshot, AgentState, Command, ConvoyPlan } from '@cam/protocol';
import { FRAME_STRIDE, MODES, type FromWorker, type SpawnSpec, type ToWorker } from './messages';

// The main thread's handle on the simulation worker: request/response for spawn, adopt and
// command, and callbacks for due states (to publish) and pose frames (to draw). It is the host an
// AgentLink binds to the hub (LinkedHost): it knows which agents the worker flies (those it asked
// the worker to spawn or adopt and did not remove), and it collects neighbours' states so they
// cross to the worker in one message per flush, not one per state received.

const REPLY_TIMEOUT_MS = 5_000;

export class SimBridge implements LinkedHost {
  private readonly worker: Worker;
  private nextReq = 1;
  private readonly pending = new Map<number, { resolve: (s: AgentState | undefined) => void; reject: (e: Error) => void; timer: ReturnType<typeof setTimeout> }>();
  private frameIds: string[] = [];
  /** Agents the worker flies (or was asked to). */
  private readonly flown = new Set<string>();
  /** Neighbours' states not yet sent to the worker, newest per agent. */
  private observed = new Map<string, AgentState>();
  private readonly publishListeners = new Set<(states: AgentState[]) => void>();
  private readonly frameListeners = new Set<(ids: readonly string[], modes: Uint8Array, data: Float64Array) => void>();
  private readonly warningListeners = new Set<(message: string) => void>();
  readonly ready: Promise<void>;

  constructor() {
    this.worker = new Worker(new URL('./sim.worker.ts', import.meta.url), { type: 'module', name: 'cam-sim' });
    let markReady: () => void = () => {};
    this.ready = new Promise((resolve) => (markReady = resolve));
    this.worker.onmessage = (ev: MessageEvent<FromWorker>) => {
      const m = ev.data;
      switch (m.kind) {
        case 'ready':
          markReady();
          break;
        case 'reply': {
          const p = this.pending.get(m.req);
          if (!p) return;
          this.pending.delete(m.req);
          clearTimeout(p.timer);
          if (m.error) p.reject(new Error(m.error));
          else p.resolve(m.state);
          break;
        }
        case 'warning':
          for (const l of this.warningListeners) l(m.message);
          break;
        case 'publish':
          for (const l of this.publishListeners) l(m.states);
          break;
        case 'frame':
          if (m.ids) this.frameIds = m.ids;
          for (const l of this.frameListeners) l(this.frameIds, m.modes, m.data);
          break;
      }
    };
    this.worker.onerror = (ev) => {
      const error = new Error(`simulation worker failed: ${ev.message}`);
      for (const p of this.pending.values()) {
        clearTimeout(p.timer);
        p.reject(error);
      }
      this.pending.clear();
    };
  }

  private request(build: (req: number) => ToWorker): Promise<AgentState | undefined> {
    const req = this.nextReq++;
    return new Promise((resolve, reject) => {
      const timer = setTimeout(() => {
        this.pending.delete(req);
        reject(new Error(`simulation worker did not answer within ${REPLY_TIMEOUT_MS} ms`));
      }, REPLY_TIMEOUT_MS);
      this.pending.set(req, { resolve, reject, timer });
      this.worker.postMessage(build(req));
    });
  }

  has(id: string): boolean {
    return this.flown.has(id);
  }

  ids(): string[] {
    return [...this.flown];
  }

  async spawn(spec: SpawnSpec): Promise<AgentState> {
    this.flown.add(spec.id);
    try {
      const state = await this.request((req) => ({ kind: 'spawn', req, spec }));
      if (!state) throw new Error(`spawn of ${spec.id} returned no state`);
      return state;
    } catch (err) {
      this.flown.delete(spec.id);
      throw err;
    }
  }

  async adopt(snapshot: AgentSnapshot): Promise<AgentState | undefined> {
    const id = snapshot.announcement.id;
    this.flown.add(id);
    this.observed.delete(id);
    try {
      return await this.request((req) => ({ kind: 'adopt', req, snapshot }));
    } catch (err) {
      this.flown.delete(id);
      throw err;
    }
  }

  async command(id: string, command: Command): Promise<AgentState | undefined> {
    return this.request((req) => ({ kind: 'command', req, id, command }));
  }

  remove(id: string): void {
    if (this.flown.delete(id)) this.send({ kind: 'remove', id });
  }

  setEpoch(id: string, epoch: number): void {
    this.send({ kind: 'epoch', id, epoch });
  }

  /** A remote agent left the world: stop treating it as a neighbour. */
  forget(id: string): void {
    this.observed.delete(id);
    this.send({ kind: 'forget', id });
  }

  setConvoy(plan: ConvoyPlan): void {
    this.send({ kind: 'convoy', plan });
  }

  /** The world's wind: sent before any agent, the worker's host flies in it (see sim.worker.ts). */
  setWind(air: HostWind): void {
    this.send({ kind: 'wind', ...air });
  }

  /** Neighbours' states: kept (newest per agent) until the next flushObserved(). */
  observe(states: readonly AgentState[]): void {
    for (const s of states) if (!this.flown.has(s.id)) this.observed.set(s.id, s);
  }

  /** Sends the neighbours' states collected since the last flush to the worker. */
  flushObserved(): void {
    if (this.observed.size === 0) return;
    const states = [...this.observed.values()];
    this.observed = new Map();
    this.send({ kind: 'observe', states });
  }

  private send(m: ToWorker): void {
    this.worker.postMessage(m);
  }

  onPublish(l: (states: AgentState[]) => void): () => void {
    this.publishListeners.add(l);
    return () => this.publishListeners.delete(l);
  }

  onWarning(l: (message: string) => void): () => void {
    this.warningListeners.add(l);
    return () => this.warningListeners.delete(l);
  }

  onFrame(l: (ids: readonly string[], modes: Uint8Array, data: Float64Array) => void): () => void {
    this.frameListeners.add(l);
    return () => this.frameListeners.delete(l);
  }
}

export { FRAME_STRIDE, MODES };
