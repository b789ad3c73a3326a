import type { Request, Response } from 'express';
import { Counter, Gauge, Registry, collectDefaultMetrics } from 'prom-client';
import { OwnerKind, TopicName } from '@cam/protocol';
import { REJECT_REASONS, type RejectReason } from './cam/errors';

// Prometheus metrics of the hub, served at GET /metrics. One registry per hub instance, so tests
// can run several hubs in one process.

export interface AgentCounter {
  countAgentsByOwnerKind(): Promise<Partial<Record<OwnerKind, number>>>;
}

export class CamMetrics {
  readonly registry = new Registry();
  private readonly connections: Gauge<'owner_kind'>;
  private readonly messagesIn: Counter<'topic'>;
  private readonly messagesOut: Counter<'topic'>;
  private readonly rejected: Counter<'reason'>;
  private readonly queueDrops: Counter<'kind'>;
  private agentSource: AgentCounter | undefined;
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
      help: 'Outbound messages a slow receiver never got: replaced by a newer state (coalesced) or dropped from a full queue',
      labelNames: ['kind'],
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

  drops(kind: 'coalesced' | 'overflow', count: number): void {
    if (count > 0) this.queueDrops.inc({ kind }, count);
  }

  /** Express handler for GET /metrics. */
  handler(): (req: Request, res: Response) => Promise<void> {
    return async (_req, res) => {
      res.setHeader('Content-Type', this.registry.contentType);
      res.send(await this.registry.metrics());
    };
  }
}
