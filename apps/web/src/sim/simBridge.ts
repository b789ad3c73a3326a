import type { AgentSnapshot, AgentState, Command, ConvoyPlan, FlightMode } from '@cam/protocol';
import { FRAME_STRIDE, MODES, type FromWorker, type SpawnSpec, type ToWorker } from './messages';

// The main thread's handle on the simulation worker: request/response for spawn, adopt and
// command, and callbacks for due states (to publish) and pose frames (to draw).


const REPLY_TIMEOUT_MS = 5_000;

export class SimBridge {
  private readonly worker: Worker;
  private nextReq = 1;
  private readonly pending = new Map<number, { resolve: (s: AgentState | undefined) => void; reject: (e: Error) => void; timer: ReturnType<typeof setTimeout> }>();
  private ids: string[] = [];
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
          if (m.ids) this.ids = m.ids;
          for (const l of this.frameListeners) l(this.ids, m.modes, m.data);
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

  async spawn(spec: SpawnSpec): Promise<AgentState> {
    const state = await this.request((req) => ({ kind: 'spawn', req, spec }));
    if (!state) throw new Error(`spawn of ${spec.id} returned no state`);
    return state;
  }

  async adopt(snapshot: AgentSnapshot): Promise<AgentState | undefined> {
    return this.request((req) => ({ kind: 'adopt', req, snapshot }));
  }

  async command(id: string, command: Command): Promise<AgentState | undefined> {
    return this.request((req) => ({ kind: 'command', req, id, command }));
  }

  remove(id: string): void {
    this.send({ kind: 'remove', id });
  }

  setEpoch(id: string, epoch: number): void {
    this.send({ kind: 'epoch', id, epoch });
  }

  /** A remote agent left the world: stop treating it as a neighbour. */
  forget(id: string): void {
    this.send({ kind: 'forget', id });
  }

  setConvoy(plan: ConvoyPlan): void {
    this.send({ kind: 'convoy', plan });
  }

  observe(states: AgentState[]): void {
    if (states.length > 0) this.send({ kind: 'observe', states });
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
