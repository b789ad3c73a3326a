import { assembleFrame, encodeBlock, type AgentState } from '@cam/protocol';
import type { HubContext } from '../signalr/types';
import type { Clock } from '../signalr/clock';
import type { CamMetrics } from '../metrics';
import { sendClientMethod } from './client-methods';
import { FAR, type InterestTable, type StateTopic } from './interest';
import type { SpatialIndex } from './spatial-index';

// Delivery of states to region subscribers. A publisher batch is cut by grid cell; each cell's
// subscribers (InterestTable) get the cell's states, all of them when near, only the far-rate ones
// when far. A compact frame is assembled per subscriber from blocks encoded once per cell and level
// of detail, so the encoding work does not grow with the number of subscribers; JSON subscribers
// get one AgentStateBatch (or AgentState messages) of their states.

interface Pending {
  near: Uint8Array[];
  far: Uint8Array[];
  states: AgentState[];
  farStates: AgentState[];
}

export class RegionDelivery {
  constructor(
    private readonly hub: () => HubContext,
    private readonly metrics: CamMetrics,
    private readonly interest: InterestTable,
    private readonly handleOf: (id: string) => number,
    private readonly handleSpace: number,
    private readonly clock: Clock,
  ) {}

  /** `cells[i]` is the cell of `states[i]`; `far[i]` is 1 when it also goes out at the far rate. */
  deliver(states: readonly AgentState[], sender: string, cells: Float64Array, far: Uint8Array): void {
    const byCell = new Map<number, number[]>();
    for (let i = 0; i < states.length; i++) {
      const list = byCell.get(cells[i]);
      if (list) list.push(i);
      else byCell.set(cells[i], [i]);
    }
    const pending = new Map<string, Pending>();
    for (const [cell, indices] of byCell) {
      const subscribers = this.interest.at(cell);
      if (!subscribers) continue;
      // Built on first use, once per cell and level of detail, whatever the number of subscribers.
      let all: AgentState[] | undefined;
      let farOnly: AgentState[] | undefined;
      let allBlock: Uint8Array | undefined;
      let farBlock: Uint8Array | undefined;
      for (const [connectionId, detail] of subscribers) {
        if (connectionId === sender) continue;
        const topics = this.interest.get(connectionId)!.topics;
        let p = pending.get(connectionId);
        if (!p) pending.set(connectionId, (p = { near: [], far: [], states: [], farStates: [] }));
        if (detail === FAR) {
          farOnly ??= indices.filter((i) => far[i] === 1).map((i) => states[i]);
          if (farOnly.length === 0) continue;
          if (topics.has('AgentStateFrame')) p.far.push((farBlock ??= encodeBlock(farOnly, this.handleOf)));
          if (topics.has('AgentState') || topics.has('AgentStateBatch')) for (const s of farOnly) p.farStates.push(s);
        } else {
          all ??= indices.map((i) => states[i]);
          if (topics.has('AgentStateFrame')) p.near.push((allBlock ??= encodeBlock(all, this.handleOf)));
          if (topics.has('AgentState') || topics.has('AgentStateBatch')) for (const s of all) p.states.push(s);
        }
      }
    }
    if (pending.size === 0) return;
    const key = `${sender}:${states[0].id}:${states.length}`;
    for (const [connectionId, p] of pending) {
      const topics = this.interest.get(connectionId)!.topics;
      if (p.near.length > 0) this.sendFrame(connectionId, p.near, `AgentStateFrame:${key}`);
      if (p.far.length > 0) this.sendFrame(connectionId, p.far, `AgentStateFrame:far:${key}`);
      this.sendJson(connectionId, topics, p.states, `${key}`);
      this.sendJson(connectionId, topics, p.farStates, `far:${key}`);
    }
  }

  /** The latest state of every agent in `cells` (but the connection's own), to one connection now. */
  sendLatest(connectionId: string, topics: ReadonlySet<StateTopic>, cells: readonly number[], index: SpatialIndex): void {
    const states: AgentState[] = [];
    for (const cell of cells) index.statesIn(cell, connectionId, states);
    if (states.length === 0) return;
    for (let i = 0; i < states.length; i += 5_000) {
      const part = states.slice(i, i + 5_000);
      if (topics.has('AgentStateFrame')) this.sendFrame(connectionId, [encodeBlock(part, this.handleOf)], undefined);
      this.sendJson(connectionId, topics, part, undefined);
    }
  }

  private sendFrame(connectionId: string, blocks: Uint8Array[], coalesceKey: string | undefined): void {
    const frame = assembleFrame(blocks, this.handleSpace, this.clock.now());
    sendClientMethod(this.hub().clients.client(connectionId), 'AgentStateFrame', { frame }, coalesceKey ? { coalesceKey } : undefined);
    this.metrics.out('AgentStateFrame', 1);
  }

  private sendJson(connectionId: string, topics: ReadonlySet<StateTopic>, states: AgentState[], key: string | undefined): void {
    if (states.length === 0) return;
    const client = this.hub().clients.client(connectionId);
    if (topics.has('AgentStateBatch')) {
      sendClientMethod(client, 'AgentStateBatch', { states }, key ? { coalesceKey: `AgentStateBatch:${key}` } : undefined);
      this.metrics.out('AgentStateBatch', 1);
    }
    if (topics.has('AgentState')) {
      for (const state of states) sendClientMethod(client, 'AgentState', state, key ? { coalesceKey: `AgentState:${state.id}` } : undefined);
      this.metrics.out('AgentState', states.length);
    }
  }
}
