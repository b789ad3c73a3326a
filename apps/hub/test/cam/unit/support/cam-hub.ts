// The CAM hub in memory, on a ManualClock: a SignalR server that never listens, the CAM hub mapped
// on it as startHub maps it, and clients over in-process links. Nothing is delivered and no time
// passes until the test says so: `settle()` delivers every queued message both ways (and lets the
// hub's asynchronous work run) until nothing moves; `advance(ms)` moves the clock, then settles.
import { createServer } from 'node:http';
import express from 'express';
import {
  PROTOCOL_VERSION,
  type AdoptAgents,
  type AgentAnnouncement,
  type AgentCommand,
  type AgentRemoved,
  type AgentState,
  type AgentStateBatch,
  type ClientMethodName,
  type ConflictAdvisory,
  type Vertiport,
  type VertiportSlot,
  type VertiportSlotRequest,
  type ConvoyPlan,
  type Hello,
  type HubMethodName,
  type LeaseRelease,
  type LeaseRequest,
  type LeaseResult,
  type NoFlyZone,
  type OwnerKind,
  type RegionUpdate,
  type ReleaseAgents,
  type SarOperation,
  type Subscription,
  type TopicName,
  type TopicPayload,
  type Welcome,
  type WorldSnapshot,
} from '@cam/protocol';
import { mountCamHub, type CamHub, type CamMetrics } from '../../../../src/cam/index';
import { CamMetrics as Metrics } from '../../../../src/metrics';
import { DEFAULT_GRACE_MS, installHandover, type HandoverOptions, type WorkerHandover } from '../../../../src/cam/handover/index';
import { ManualClock } from '../../../../src/signalr/clock';
import { SignalRServer } from '../../../../src/signalr/signalr-server';
import { connectInMemory, type MemoryLink, type MemoryRequest } from '../../../../src/signalr/transports/memory';
import type { HubOptions } from '../../../../src/signalr/types';
import { HubTestClient } from './hub-client';

/** Argument and result of each hub method (checked against the protocol's list of names below). */
export interface HubCalls {
  Hello: [Hello, Welcome];
  Subscribe: [Subscription, WorldSnapshot];
  Unsubscribe: [Subscription, void];
  Announce: [AgentAnnouncement, { epoch: number }];
  PublishState: [AgentState, void];
  PublishStates: [AgentStateBatch, void];
  SendCommand: [AgentCommand, void];
  RemoveAgent: [AgentRemoved, void];
  ReleaseAgents: [ReleaseAgents, void];
  PublishNoFlyZone: [NoFlyZone, void];
  PublishSarOperation: [SarOperation, void];
  PublishConvoyPlan: [ConvoyPlan, void];
  PublishConflictAdvisory: [ConflictAdvisory, void];
  PublishVertiport: [Vertiport, void];
  RequestVertiportSlot: [VertiportSlotRequest, void];
  PublishVertiportSlot: [VertiportSlot, void];
  GetSnapshot: [undefined, WorldSnapshot];
  Time: [undefined, number];
  UpdateRegion: [RegionUpdate, void];
  AcquireLease: [LeaseRequest, LeaseResult];
  ReleaseLease: [LeaseRelease, void];
}
// Every hub method of the protocol has an entry, and nothing else does.
type Exact<A, B> = [A] extends [B] ? ([B] extends [A] ? true : never) : never;
const everyMethod: Exact<keyof HubCalls, HubMethodName> = true;
void everyMethod;

type Arg<M extends keyof HubCalls> = HubCalls[M][0];
type Result<M extends keyof HubCalls> = HubCalls[M][1];
/** What arrives as client method `name`: a topic's payload, or AdoptAgents. */
export type Incoming<N extends TopicName | ClientMethodName> = N extends TopicName ? TopicPayload<N> : AdoptAgents;

/** Delivers queued bytes on every link and lets pending promise work run, until nothing moves. */
export class MemoryNet {
  private readonly links = new Set<MemoryLink>();
  /** When set (a seeded random source), each round visits the links in a shuffled order. */
  shuffle: (() => number) | undefined;

  add(link: MemoryLink): void {
    this.links.add(link);
  }

  private order(): MemoryLink[] {
    const list = [...this.links];
    const rnd = this.shuffle;
    if (!rnd) return list;
    for (let i = list.length - 1; i > 0; i--) {
      const j = Math.floor(rnd() * (i + 1));
      [list[i], list[j]] = [list[j], list[i]];
    }
    return list;
  }

  async settle(maxRounds = 10_000): Promise<void> {
    for (let round = 0; round < maxRounds; round++) {
      let moved = 0;
      for (const link of this.order()) moved += link.deliverToServer() + link.deliverToClient();
      // One macrotask turn: every promise continuation queued so far (hub methods, hooks, the
      // hand-over's decision chain) runs before it.
      await new Promise<void>((resolve) => setImmediate(resolve));
      let pending = 0;
      for (const link of this.links) pending += link.pendingToServer + link.pendingToClient;
      if (moved === 0 && pending === 0) return;
    }
    throw new Error(`MemoryNet.settle: messages still moving after ${maxRounds} rounds`);
  }
}

/** A CAM client over an in-process link, typed by the protocol. */
export class CamTestClient {
  constructor(
    readonly raw: HubTestClient,
    private readonly net: MemoryNet,
    readonly ownerId: string,
    readonly ownerKind: OwnerKind,
  ) {}

  get connectionId(): string {
    return this.raw.connectionId;
  }

  get link(): MemoryLink {
    return this.raw.link;
  }

  /** Invokes without delivering: the answer comes with a later settle(). */
  invoke<M extends keyof HubCalls>(method: M, ...arg: Arg<M> extends undefined ? [] : [Arg<M>]): Promise<Result<M>> {
    return this.raw.invoke(method, arg) as Promise<Result<M>>;
  }

  /** Invokes and settles the network: the result, or the hub's refusal as a rejection. */
  async call<M extends keyof HubCalls>(method: M, ...arg: Arg<M> extends undefined ? [] : [Arg<M>]): Promise<Result<M>> {
    let answered = false;
    const answer = this.invoke(method, ...arg).finally(() => (answered = true));
    answer.catch(() => {}); // observed below; keeps an early rejection from counting as unhandled
    await this.net.settle();
    // Never wait past a settled network: an answer held back (a blocked link) is a test error.
    if (!answered) throw new Error(`${method}: no answer once the network settled (is the link blocked?); use invoke()`);
    return answer;
  }

  /** A non-blocking send: no answer, no error back. */
  send<M extends keyof HubCalls>(method: M, ...arg: Arg<M> extends undefined ? [] : [Arg<M>]): void {
    this.raw.send(method, arg);
  }

  /** Every payload of one topic or client method received so far, in order. */
  received<N extends TopicName | ClientMethodName>(name: N): Incoming<N>[] {
    return this.raw.argsOf(name).map((args) => args[0] as Incoming<N>);
  }

  /** The order in which client methods arrived, by name. */
  order(): string[] {
    return this.raw.received.map((r) => r.target);
  }

  clearReceived(): void {
    this.raw.received.length = 0;
  }

  /** Clean close (Close message, then the socket); settle() to let the hub see it. */
  close(): void {
    this.raw.close();
  }

  /** Abrupt loss; settle() to let the hub see it. */
  drop(): void {
    this.raw.drop();
  }
}

export interface CamTestHubOptions {
  /** The worker hand-over (as `startHub({ handover })`); off by default. */
  handover?: boolean | Omit<HandoverOptions, 'clock'>;
  hubOptions?: HubOptions;
  clock?: ManualClock;
}

export interface ConnectOptions {
  capacity?: number;
  name?: string;
  /** Say Hello after the handshake (default true). */
  hello?: boolean;
  /**
   * The ownerToken to present: by default the one the hub gave this ownerId last (as an app that
   * keeps its token would); null presents none.
   */
  ownerToken?: string | null;
  request?: MemoryRequest;
}

export class CamTestHub {
  readonly net = new MemoryNet();
  readonly metrics: CamMetrics = new Metrics({ defaultMetrics: false });
  readonly cam: CamHub;
  readonly handover: WorkerHandover | undefined;
  private readonly signalr: SignalRServer;
  /** ownerId -> the ownerToken of its last Welcome, presented again by later connects. */
  readonly ownerTokens = new Map<string, string>();

  constructor(
    readonly clock: ManualClock,
    options: CamTestHubOptions,
  ) {
    const app = express();
    // The HTTP server is never listened on: no port; connections come in through connectInMemory.
    this.signalr = new SignalRServer(app, createServer(app), { logger: () => {}, clock });
    const handover = options.handover ? (options.handover === true ? {} : options.handover) : undefined;
    // As startHub: with hand-over, a stateful reconnect must come back within the grace period.
    const hubOptions = handover ? { disconnectGraceMs: Math.max(1, handover.graceMs ?? DEFAULT_GRACE_MS), ...options.hubOptions } : options.hubOptions;
    this.cam = mountCamHub(this.signalr, app, { clock, metrics: this.metrics, ...(hubOptions ? { hubOptions } : {}) });
    this.handover = handover ? installHandover(this.cam, { ...handover, clock }) : undefined;
  }

  static create(options: CamTestHubOptions = {}): CamTestHub {
    return new CamTestHub(options.clock ?? new ManualClock(), options);
  }

  /** A client that has done the handshake (and Hello, unless `hello: false`). */
  async connect(ownerId: string, ownerKind: OwnerKind = 'tab', options: ConnectOptions = {}): Promise<CamTestClient> {
    const raw = await this.rawClient(options.request ?? {});
    const handshake = raw.start();
    await this.net.settle();
    await handshake;
    const client = new CamTestClient(raw, this.net, ownerId, ownerKind);
    if (options.hello !== false) {
      const ownerToken = options.ownerToken === null ? undefined : (options.ownerToken ?? this.ownerTokens.get(ownerId));
      const welcome = await client.call('Hello', {
        protocolVersion: PROTOCOL_VERSION,
        ownerId,
        ownerKind,
        ...(options.capacity !== undefined ? { capacity: options.capacity } : {}),
        ...(options.name !== undefined ? { name: options.name } : {}),
        ...(ownerToken !== undefined ? { ownerToken } : {}),
      });
      this.ownerTokens.set(ownerId, welcome.ownerToken);
    }
    return client;
  }

  /** A SignalR client on /hub before its handshake. */
  async rawClient(request: MemoryRequest = {}): Promise<HubTestClient> {
    const endpoint = this.signalr.endpoint('/hub');
    if (!endpoint) throw new Error('the CAM hub is not mapped');
    const link = await connectInMemory(endpoint, request);
    this.net.add(link);
    return new HubTestClient(link);
  }

  settle(): Promise<void> {
    return this.net.settle();
  }

  /** Moves the hub's clock (firing its timers on the way), then settles. */
  async advance(ms: number): Promise<void> {
    this.clock.advance(ms);
    await this.net.settle();
  }

  async close(): Promise<void> {
    this.handover?.dispose();
    await this.signalr.close();
  }
}

export { announcement, state } from './samples';
