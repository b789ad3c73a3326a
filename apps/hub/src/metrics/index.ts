import type { Request, Response } from 'express';
import { Counter, Gauge, Registry, collectDefaultMetrics } from 'prom-client';
import { OwnerKind, OwnershipChanged, TopicName } from '@cam/protocol';
import type { QueueEvent } from '../signalr/types';
import { REJECT_REASONS, type RejectReason } from './reject-reasons';

// Prometheus metrics of the hub, served at GET /metrics. One registry per hub instance, so tests
// can run several hubs in one process. Below the CAM hub (which counts through it), above signalr.

export { REJECT_REASONS, type RejectReason } from './reject-reasons';

export interface AgentCounter {
  countAgentsByOwnerKind(): Promise<Partial<Record<OwnerKind, number>>>;
}

/** Where the held-agents gauge reads its count (the worker hand-over). */
export interface HeldCounter {
  heldCount(): number;
}

export type HandoverReason = OwnershipChanged['reason'];
const HANDOVER_REASONS: readonly HandoverReason[] = OwnershipChanged.shape.reason.options;

export class CamMetrics {
  readonly registry = new Registry();
  private readonly connections: Gauge<'owner_kind'>;
  private readonly messagesIn: Counter<'topic'>;
  private readonly messagesOut: Counter<'topic'>;
  private readonly rejected: Counter<'reason'>;
  private readonly queueDrops: Counter<'kind'>;
  private readonly handovers: Counter<'reason'>;
  private readonly quotaRefusals: Counter<'limit'>;
  private agentSource: AgentCounter | undefined;
  private heldSource: HeldCounter | undefined;
  /**
   * Coalesced messages not yet added to the counter: a slow receiver coalesces on every state sent to
   * it, so the hot path only increments a number and the counter takes it when scraped.
   */
  private coalescedPending = 0;
  /** Label children resolved once: the state path counts on every message. */
  private readonly inByTopic = new Map<string, Counter.Internal>();
  private readonly outByTopic = new Map<string, Counter.Internal>();

  constructor(options: { defaultMetrics?: boolean } = {}) {
    const registers = [this.registry];
    const self = this;
    this.connections = new Gauge({
      name: 'cam_connections',
      help: 'Open CAM hub connections that said Hello, by owner kind',
      labelNames: ['owner_kind'],
      registers,
    });
    new Gauge({
      name: 'cam_agents',
      help: 'Live agents in the registry, by owner kind',
      labelNames: ['owner_kind'],
      registers,
      collect: async function (this: Gauge<'owner_kind'>) {
        const counts = (await self.agentSource?.countAgentsByOwnerKind()) ?? {};
        for (const kind of OwnerKind.options) this.set({ owner_kind: kind }, counts[kind] ?? 0);
      },
    });
    this.messagesIn = new Counter({
      name: 'cam_messages_in_total',
      help: 'Messages received, by topic (a state batch counts once as AgentStateBatch and once per state as AgentState)',
      labelNames: ['topic'],
      registers,
    });
    this.messagesOut = new Counter({
      name: 'cam_messages_out_total',
      help: 'Messages queued for delivery, by topic (one per receiver)',
      labelNames: ['topic'],
      registers,
    });
    this.rejected = new Counter({
      name: 'cam_rejected_messages_total',
      help: 'Refused invocations, by reason',
      labelNames: ['reason'],
      registers,
    });
    this.queueDrops = new Counter({
      name: 'cam_queue_drops_total',
      help: 'Outbound messages a slow receiver never got, by kind: coalesced = replaced in its queue by a newer one with the same key; overflow = its queue passed the bound and the connection was closed (once per connection)',
      labelNames: ['kind'],
      registers,
      collect: function (this: Counter<'kind'>) {
        if (self.coalescedPending === 0) return;
        this.inc({ kind: 'coalesced' }, self.coalescedPending);
        self.coalescedPending = 0;
      },
    });
    this.handovers = new Counter({
      name: 'cam_handovers_total',
      help: 'Agents that changed owner, by reason (owner-left, worker-left, reclaimed, assigned), one per OwnershipChanged',
      labelNames: ['reason'],
      registers,
    });
    new Gauge({
      name: 'cam_handover_held_agents',
      help: 'Agents whose owner is gone and that no worker had room for (held by the hub until one has)',
      registers,
      collect: function (this: Gauge) {
        this.set(self.heldSource?.heldCount() ?? 0);
      },
    });
    this.quotaRefusals = new Counter({
      name: 'cam_quota_refusals_total',
      help: 'Refusals because a limit was reached, by limit (the environment variable that sets it)',
      labelNames: ['limit'],
      registers,
    });
    for (const kind of OwnerKind.options) this.connections.set({ owner_kind: kind }, 0);
    for (const topic of TopicName.options) {
      this.inByTopic.set(topic, this.messagesIn.labels(topic));
      this.outByTopic.set(topic, this.messagesOut.labels(topic));
    }
    for (const reason of REJECT_REASONS) this.rejected.labels(reason).inc(0);
    this.queueDrops.labels('coalesced').inc(0);
    this.queueDrops.labels('overflow').inc(0);
    for (const reason of HANDOVER_REASONS) this.handovers.labels(reason).inc(0);
    if (options.defaultMetrics !== false) collectDefaultMetrics({ register: this.registry, prefix: 'cam_hub_' });
  }

  /** Where the cam_agents gauge reads its counts. */
  countAgentsFrom(source: AgentCounter): void {
    this.agentSource = source;
  }

  connected(kind: OwnerKind): void {
    this.connections.inc({ owner_kind: kind });
  }

  disconnected(kind: OwnerKind): void {
    this.connections.dec({ owner_kind: kind });
  }

  in(topic: TopicName, count = 1): void {
    this.inByTopic.get(topic)?.inc(count);
  }

  out(topic: TopicName, count: number): void {
    if (count > 0) this.outByTopic.get(topic)?.inc(count);
  }

  reject(reason: RejectReason): void {
    this.rejected.inc({ reason });
  }

  /** A quota refused something; `limit` names it (CAM_MAX_…, or a SignalR option). */
  quotaRefused(limit: string): void {
    this.quotaRefusals.inc({ limit });
  }

  /** Starts each limit's series at 0, so a scrape shows every limit before the first refusal. */
  knowQuotas(limits: readonly string[]): void {
    for (const limit of limits) this.quotaRefusals.labels(limit).inc(0);
  }

  drops(kind: 'coalesced' | 'overflow', count: number): void {
    if (count > 0) this.queueDrops.inc({ kind }, count);
  }

  /** The SignalR layer's HubOptions.onQueueEvent: cheap, it runs inside sends to a slow receiver. */
  readonly queueEvent = (event: QueueEvent): void => {
    if (event.kind === 'coalesced') this.coalescedPending++;
    else this.queueDrops.inc({ kind: 'overflow' });
  };

  /** One agent changed owner. */
  handover(reason: HandoverReason): void {
    this.handovers.inc({ reason });
  }

  /** Where the cam_handover_held_agents gauge reads its count. */
  countHeldFrom(source: HeldCounter): void {
    this.heldSource = source;
  }

  /** Express handler for GET /metrics. */
  handler(): (req: Request, res: Response) => Promise<void> {
    return async (_req, res) => {
      res.setHeader('Content-Type', this.registry.contentType);
      res.send(await this.registry.metrics());
    };
  }
}
