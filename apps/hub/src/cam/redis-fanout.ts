import type { AgentState, ClientMethodArg, ClientMethodName, Region, Subscription, TopicPayload } from '@cam/protocol';
import type { EventOptions, EventTopic, Fanout } from './fanout';
import type { WorldContents } from './store';
import type { LocalFanout } from './local-fanout';
import type { Keys } from './redis/keys';
import type { RedisCommands } from './redis/runner';

// Delivery across hub processes over Redis pub/sub, on channels of the CAM hub's own (keys.ts):
// `<p>events` carries each event once per hub message, `<p>states` each process's state batches of
// one tick, `<p>to:<process>` what one connection on that process must get (a command to its owner,
// AdoptAgents). Every process delivers to its own connections through a LocalFanout (composed, not
// copied): what this process publishes is delivered here at once and ignored when it comes back.
// Each message is `<origin process id>\n<JSON>`, received as bytes: a process drops its own messages
// by their first bytes, without decoding or parsing them.
//
// Pub/sub drops what is published while a subscriber is away. Every message carries its process's
// sequence number per channel, so a receiver counts what it missed (`missed`); the records in the
// store are not lost, and `resync` (run when Redis returns) brings subscribers up to date from them.

export interface RedisFanoutOptions {
  processId: string;
  keys: Keys;
  /** The command connection (PUBLISH). */
  publisher: RedisCommands;
  /** The hub process holding a connection (RedisWorldStore.processOf). */
  processOf(connectionId: string): Promise<string | undefined>;
  /** Whether a connection is on this process. */
  isLocal(connectionId: string): boolean;
  /** The world as the store has it (resync). */
  contents(): Promise<WorldContents>;
  /**
   * At most one states message per this many ms (default 5). States that arrive a tick or more after
   * the last message go out at once (before this process delivers them to its own subscribers);
   * states that arrive within a tick of it wait for the tick's end and go together. So a burst costs
   * one message a tick, and states after a pause reach the other processes without waiting.
   */
  stateTickMs?: number;
  log?: (message: string) => void;
}

// The origin process is the frame's header (see `frame`), not a field of these.
interface EventMessage {
  /** The origin process's sequence number on this channel. */
  q: number;
  topic: EventTopic;
  payload: unknown;
  agentId?: string;
  except?: string;
}

interface StatesMessage {
  q: number;
  /** [sender connection, its states] per publisher batch. */
  b: [string, AgentState[]][];
}

interface DirectMessage {
  q: number;
  to: string;
  method: ClientMethodName;
  payload: unknown;
}

export interface BackplaneCounts {
  published: Record<'events' | 'states' | 'direct', number>;
  received: Record<'events' | 'states' | 'direct', number>;
  /** Messages of other processes this one never got (sequence gaps), by channel. */
  missed: Record<'events' | 'states' | 'direct', number>;
  /** sendTo a connection no live process holds. */
  undeliverable: number;
  publishFailures: number;
  /** Times this process brought its subscribers up to date after Redis came back. */
  resyncs: number;
}

export const DEFAULT_STATE_TICK_MS = 5;
/** A tick's buffer is sent early past this many states (bounded message size). */
const MAX_STATES_PER_MESSAGE = 2_000;

type Channel = 'events' | 'states' | 'direct';

export class RedisFanout implements Fanout {
  readonly processId: string;
  readonly stateTickMs: number;
  readonly counts: BackplaneCounts = {
    published: { events: 0, states: 0, direct: 0 },
    received: { events: 0, states: 0, direct: 0 },
    missed: { events: 0, states: 0, direct: 0 },
    undeliverable: 0,
    publishFailures: 0,
    resyncs: 0,
  };
  /** Agents announced and not removed, as this process's subscribers were told (resync removes the others). */
  private readonly known = new Set<string>();
  private readonly seq: Record<Channel, number> = { events: 0, states: 0, direct: 0 };
  /** Last sequence number seen per channel and origin process. */
  private readonly seen: Record<Channel, Map<string, number>> = { events: new Map(), states: new Map(), direct: new Map() };
  private batches: [string, AgentState[]][] = [];
  private buffered = 0;
  private timer: ReturnType<typeof setTimeout> | undefined;
  /** When the last states message went out (performance.now()). */
  private lastFlush = Number.NEGATIVE_INFINITY;
  /** `<processId>\n`: the header of this process's frames. */
  private readonly header: Buffer;
  /** connectionId -> process, for sends to remote connections (a connection never changes process). */
  private readonly processes = new Map<string, string>();
  private direct: Promise<void> = Promise.resolve();
  private readonly log: (message: string) => void;

  constructor(
    readonly local: LocalFanout,
    private readonly options: RedisFanoutOptions,
  ) {
    this.processId = options.processId;
    this.stateTickMs = options.stateTickMs ?? DEFAULT_STATE_TICK_MS;
    this.log = options.log ?? (() => {});
    this.header = Buffer.from(`${this.processId}\n`, 'utf8');
  }

  /** The channels this process listens on, with their handler: subscribe them in buffer mode. */
  channels(): Record<string, (message: Buffer) => void> {
    const { keys } = this.options;
    return {
      [keys.eventsChannel]: (m) => this.receive('events', m),
      [keys.statesChannel]: (m) => this.receive('states', m),
      [keys.toProcessChannel(this.processId)]: (m) => this.receive('direct', m),
    };
  }

  subscribe(connectionId: string, subscription: Subscription): void {
    this.local.subscribe(connectionId, subscription);
  }

  unsubscribe(connectionId: string, subscription: Subscription): void {
    this.local.unsubscribe(connectionId, subscription);
  }

  // Regions and compact-frame handles are per process: each process encodes the states it delivers
  // (its own publishers' and those received from Redis) for its own connections.
  updateRegion(connectionId: string, region: Region | null): void {
    this.local.updateRegion(connectionId, region);
  }

  dropConnection(connectionId: string): void {
    this.local.dropConnection(connectionId);
  }

  publishEvent<T extends EventTopic>(topic: T, payload: TopicPayload<T>, options: EventOptions = {}): void {
    this.deliver(topic, payload, options);
    const message: EventMessage = { q: ++this.seq.events, topic, payload, ...options };
    this.publish('events', this.options.keys.eventsChannel, message);
  }

  publishStates(states: readonly AgentState[], sender: string): void {
    if (states.length === 0) return;
    this.batches.push([sender, states as AgentState[]]);
    this.buffered += states.length;
    // Out to the other processes first: the local delivery below takes a while, and they wait.
    if (this.buffered >= MAX_STATES_PER_MESSAGE || (!this.timer && performance.now() - this.lastFlush >= this.stateTickMs)) this.flushStates();
    else this.timer ??= setTimeout(() => this.flushStates(), Math.max(0, this.lastFlush + this.stateTickMs - performance.now()));
    this.local.publishStates(states, sender);
  }

  sendTo<M extends ClientMethodName>(connectionId: string, method: M, payload: ClientMethodArg<M>): void {
    if (this.options.isLocal(connectionId)) {
      this.local.sendTo(connectionId, method, payload);
      return;
    }
    // In order per call, even while a lookup is under way.
    this.direct = this.direct.then(async () => {
      let process = this.processes.get(connectionId);
      if (process === undefined) {
        process = await this.options.processOf(connectionId).catch(() => undefined);
        if (process === undefined) {
          this.counts.undeliverable++;
          return;
        }
        if (this.processes.size > 10_000) this.processes.clear();
        this.processes.set(connectionId, process);
      }
      const message: DirectMessage = { q: ++this.seq.direct, to: connectionId, method, payload };
      this.publish('direct', this.options.keys.toProcessChannel(process), message);
    });
  }

  /** Sends the states buffered this tick as one message. */
  flushStates(): void {
    if (this.timer) clearTimeout(this.timer);
    this.timer = undefined;
    if (this.batches.length === 0) return;
    this.lastFlush = performance.now();
    const message: StatesMessage = { q: ++this.seq.states, b: this.batches };
    this.batches = [];
    this.buffered = 0;
    this.publish('states', this.options.keys.statesChannel, message);
  }

  /** Resolves when the sends to remote connections queued so far went out. */
  idle(): Promise<void> {
    return this.direct;
  }

  dispose(): void {
    this.flushStates();
  }

  /**
   * After an outage: what was published meanwhile is lost to this process, so its subscribers get the
   * store's records again as events (every agent's announcement with its newest state and epoch, every
   * zone, operation and plan), and AgentRemoved (reason `removed`) for agents they knew that are gone:
   * those announced to them, and those only a snapshot named (each holds a compact-frame handle here,
   * which the removal lets go: a removal lost in the outage must not hold a handle for good). Taken as
   * of before the store is read and still known after it, so an agent announced while it is read is
   * not taken for gone, and one removed meanwhile is not told twice.
   */
  async resync(): Promise<void> {
    const knew = new Set([...this.known, ...this.local.handles.heldIds()]);
    const contents = await this.options.contents();
    this.counts.resyncs++;
    const live = new Set<string>();
    for (const record of contents.agents) {
      live.add(record.announcement.id);
      this.deliver('AgentAnnouncement', { ...record.announcement, state: record.state }, { agentId: record.announcement.id });
    }
    const handles = this.local.handles;
    for (const id of knew) {
      // Not those whose removal came while the store was read: they were told.
      if (live.has(id) || (!this.known.has(id) && handles.get(id) === undefined)) continue;
      this.deliver('AgentRemoved', { id, reason: 'removed' }, { agentId: id });
    }
    for (const zone of contents.zones) this.deliver('NoFlyZone', zone, {});
    for (const operation of contents.operations) this.deliver('SarOperation', operation, {});
    for (const plan of contents.convoys) this.deliver('ConvoyPlan', plan, {});
  }

  /** Delivers an event to this process's subscribers, keeping track of the agents they know. */
  private deliver<T extends EventTopic>(topic: T, payload: TopicPayload<T>, options: EventOptions): void {
    if (topic === 'AgentAnnouncement') this.known.add((payload as TopicPayload<'AgentAnnouncement'>).id);
    else if (topic === 'AgentRemoved') this.known.delete((payload as TopicPayload<'AgentRemoved'>).id);
    this.local.publishEvent(topic, payload, options);
  }

  private publish(channel: Channel, name: string, message: object): void {
    this.counts.published[channel]++;
    this.options.publisher.sendCommand(['PUBLISH', name, `${this.processId}\n${JSON.stringify(message)}`]).catch((error: Error) => {
      this.counts.publishFailures++;
      this.log(`publish on ${name} failed: ${error.message}`);
    });
  }

  private receive(channel: Channel, frame: Buffer): void {
    // Own messages (delivered here when published) are dropped before anything is decoded.
    if (frame.length > this.header.length && frame.compare(this.header, 0, this.header.length, 0, this.header.length) === 0) return;
    const end = frame.indexOf(0x0a);
    let message: EventMessage | StatesMessage | DirectMessage;
    let origin: string;
    try {
      if (end <= 0) throw new Error('no origin');
      origin = frame.toString('utf8', 0, end);
      message = JSON.parse(frame.toString('utf8', end + 1)) as EventMessage | StatesMessage | DirectMessage;
    } catch {
      this.log(`unreadable message on ${channel}`);
      return;
    }
    this.counts.received[channel]++;
    const last = this.seen[channel].get(origin);
    if (last !== undefined && message.q > last + 1) this.counts.missed[channel] += message.q - last - 1;
    this.seen[channel].set(origin, message.q);
    if (channel === 'events') {
      const m = message as EventMessage;
      this.deliver(m.topic, m.payload as TopicPayload<EventTopic>, {
        ...(m.agentId !== undefined ? { agentId: m.agentId } : {}),
        ...(m.except !== undefined ? { except: m.except } : {}),
      });
    } else if (channel === 'states') {
      for (const [sender, states] of (message as StatesMessage).b) this.local.publishStates(states, sender);
    } else {
      const m = message as DirectMessage;
      this.local.sendTo(m.to, m.method, m.payload as ClientMethodArg<ClientMethodName>);
    }
  }
}
