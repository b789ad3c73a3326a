import {
  HttpTransportType,
  HubConnectionBuilder,
  HubConnectionState,
  LogLevel,
  type HubConnection,
  type IHubProtocol,
} from '@microsoft/signalr';
import { MessagePackHubProtocol } from '@microsoft/signalr-protocol-msgpack';
import {
  AdoptAgents,
  AgentState,
  CLIENT_METHOD_NAMES,
  HUB_METHODS,
  PROTOCOL_VERSION,
  StatesRefused,
  TOPICS,
  isPlainAgentState,
  validate,
  type AgentAnnouncement,
  type AgentCommand,
  type AgentRemoved,
  type ClientMethodName,
  type ConflictAdvisory,
  type ConvoyPlan,
  type Hello,
  type HubMethodArgs,
  type HubMethodName,
  type HubMethodResult,
  type HubSendMethodName,
  type Named,
  type ReleaseAgents,
  type SarOperation,
  type Subscription,
  type TopicName,
  type ClientMethodArg,
  type WorldDescription,
  type WorldSnapshot,
} from '@cam/protocol';
import type { z } from 'zod';
import { MAX_BATCH, StateBatcher } from './batcher';
import { StateFrames, type StateFrame } from './frames';
import { measureClock, type ClockEstimate } from './clock';
import type { CamClientOptions, CamLogLevel, CamStatus } from './options';

// Typed client of the CAM hub over the official SignalR client, for browsers and Node. Method names,
// arguments and results come from the protocol's maps (HUB_METHODS, CLIENT_METHODS).

type Handler<T extends TopicName> = (payload: ClientMethodArg<T>) => void;
type AnyHandler = (payload: unknown) => void;

/** A receiver per topic, each handing its payload on under its own name. */
function topicReceivers(deliver: (topic: TopicName, payload: unknown) => void): Record<TopicName, (payload: unknown) => void> {
  const out = {} as Record<TopicName, (payload: unknown) => void>;
  for (const topic of Object.keys(TOPICS) as TopicName[]) out[topic] = (payload) => deliver(topic, payload);
  return out;
}

const LOG_LEVELS: Record<CamLogLevel, LogLevel> = {
  none: LogLevel.None,
  error: LogLevel.Error,
  warning: LogLevel.Warning,
  information: LogLevel.Information,
  debug: LogLevel.Debug,
};

/** Checks an outgoing message against the argument schema of its hub method; throws before anything is sent. */
function check<S extends z.ZodType>(argument: Named<string, S>, value: unknown): z.output<S> {
  const result = validate(argument.name, argument.schema, value);
  if (!result.ok) throw new Error(result.error);
  return result.value;
}

/** The hub's refusal as an Error that carries only the hub's message. */
function hubError(error: unknown): Error {
  if (!(error instanceof Error)) return new Error(String(error));
  // The official client prefixes some errors; the hub's own message is what the caller needs.
  const message = error.message.replace(/^An unexpected error occurred invoking '[^']+' on the server\. ?/, '');
  const out = new Error(message || error.message);
  out.cause = error;
  return out;
}

export class CamClient {
  /** Connection id on the hub (changes after a full reconnect). */
  connectionId = '';
  world: WorldDescription = { name: '', origin: { lat: 0, lon: 0 } };
  /** The latest snapshot received (from subscribe or after a reconnect). */
  lastSnapshot: WorldSnapshot | undefined;
  /** The latest hub clock estimate. */
  clock: ClockEstimate = { offset: 0, roundTrip: 0 };
  /** The secret proving this client's ownerId (from Welcome): persist it beside the id to come back as the same owner. */
  ownerToken: string | undefined;

  private readonly connection: HubConnection;
  private readonly handlers = new Map<TopicName, Set<AnyHandler>>();
  private readonly snapshotHandlers = new Set<(snapshot: WorldSnapshot) => void>();
  private readonly statusHandlers = new Set<(status: CamStatus) => void>();
  private readonly errorHandlers = new Set<(error: Error) => void>();
  private readonly adoptHandlers = new Set<(adoption: AdoptAgents) => void>();
  private readonly frameHandlers = new Set<(frame: StateFrame) => void>();
  /** Handles and the decoder of compact state frames (subscriptions with encoding 'compact'). */
  readonly frames = new StateFrames();
  private readonly refusedHandlers = new Set<(refusal: StatesRefused) => void>();
  private earlyAdoptions: unknown[] = [];
  /** Subscribe/Unsubscribe in the order made, replayed after a full reconnect. */
  private readonly subscriptionLog: { op: 'Subscribe' | 'Unsubscribe'; value: Subscription }[] = [];
  /** Live messages held back while a snapshot is on its way, so handlers see the snapshot first. */
  private holding = 0;
  /** The last UpdateRegion, replayed after the subscriptions on a full reconnect. */
  private regionLog: HubMethodArgs<'UpdateRegion'>[0] | undefined;
  private held: [TopicName, unknown][] = [];
  private readonly batcher: StateBatcher;
  private currentStatus: CamStatus = 'disconnected';
  private closeError: Error | undefined;
  private unreportedErrors = 0;
  private closing = false;

  private constructor(private readonly options: CamClientOptions) {
    this.ownerToken = options.ownerToken;
    this.connection = this.build();
    this.batcher = new StateBatcher(
      // A send, not an invocation: the hub answers nothing, and refusals come back as StatesRefused.
      (states) => this.sendNow('PublishStates', { states }),
      () => this.connection.state === HubConnectionState.Connected && this.currentStatus === 'connected',
      MAX_BATCH,
      // Time is answered after the batches sent before it (the hub runs a connection's calls in order).
      options.statesInFlight ? { confirm: () => this.connection.invoke('Time'), window: options.statesInFlight } : undefined,
    );
  }

  /** Connects, says Hello (refused on a protocol version mismatch) and estimates the hub clock. */
  static async connect(options: CamClientOptions): Promise<CamClient> {
    const client = new CamClient(options);
    await client.start();
    return client;
  }

  get status(): CamStatus {
    return this.currentStatus;
  }

  /** Handles a topic (and AgentCommand for own agents); returns a function that removes the handler. */
  on<T extends TopicName>(topic: T, handler: Handler<T>): () => void {
    let set = this.handlers.get(topic);
    if (!set) this.handlers.set(topic, (set = new Set()));
    set.add(handler as AnyHandler);
    return () => set!.delete(handler as AnyHandler);
  }

  /**
   * Workers: agents the hub hands to this client (client method AdoptAgents), checked against the
   * schema first (a malformed hand-over goes to onError). Returns a function that removes the handler.
   */
  onAdopt(handler: (adoption: AdoptAgents) => void): () => void {
    this.adoptHandlers.add(handler);
    // Hand-overs that came before any handler (the hub may send some right after Hello) go to the first one.
    const early = this.earlyAdoptions;
    this.earlyAdoptions = [];
    for (const payload of early) this.adopted(payload);
    return () => this.adoptHandlers.delete(handler);
  }

  /**
   * Compact state frames (a subscription with `encoding: 'compact'`), decoded into typed columns
   * with ids by handle. The frame's arrays are reused: read them inside the handler, do not keep them.
   */
  onStateFrame(handler: (frame: StateFrame) => void): () => void {
    this.frameHandlers.add(handler);
    return () => this.frameHandlers.delete(handler);
  }

  /** Moves the region of this connection's state subscription (null: the whole world); replayed after a reconnect. */
  async updateRegion(region: HubMethodArgs<'UpdateRegion'>[0]['region']): Promise<void> {
    const value = check(HUB_METHODS.UpdateRegion.argument, region ? { region } : {});
    await this.call('UpdateRegion', value);
    this.regionLog = value;
  }

  /** The hub's refusals of states this client sent (client method StatesRefused), parsed; they also go to onError. */
  onStatesRefused(handler: (refusal: StatesRefused) => void): () => void {
    this.refusedHandlers.add(handler);
    return () => this.refusedHandlers.delete(handler);
  }

  /** Every snapshot: the first subscribe's and each one after a reconnect. */
  onSnapshot(handler: (snapshot: WorldSnapshot) => void): () => void {
    this.snapshotHandlers.add(handler);
    return () => this.snapshotHandlers.delete(handler);
  }

  onStatus(handler: (status: CamStatus) => void): () => void {
    this.statusHandlers.add(handler);
    return () => this.statusHandlers.delete(handler);
  }

  /** Errors of fire-and-forget calls (publishStates) and of re-subscribing after a reconnect. */
  onError(handler: (error: Error) => void): () => void {
    this.errorHandlers.add(handler);
    return () => this.errorHandlers.delete(handler);
  }

  /** Subscribes and returns the world as it is now; live messages follow the snapshot. */
  async subscribe(subscription: Subscription): Promise<WorldSnapshot> {
    const value = check(HUB_METHODS.Subscribe.argument, subscription);
    const snapshot = await this.runSubscribe(value);
    this.subscriptionLog.push({ op: 'Subscribe', value });
    return snapshot;
  }

  async unsubscribe(subscription: Subscription): Promise<void> {
    const value = check(HUB_METHODS.Unsubscribe.argument, subscription);
    await this.call('Unsubscribe', value);
    this.subscriptionLog.push({ op: 'Unsubscribe', value });
  }

  async announce(announcement: AgentAnnouncement): Promise<HubMethodResult<'Announce'>> {
    return this.call('Announce', check(HUB_METHODS.Announce.argument, announcement));
  }

  /**
   * Fire-and-forget: states are checked now, then sent in batches (newest per agent) as non-blocking
   * PublishStates sends; the hub's refusals (StatesRefused) go to onError.
   */
  publishStates(states: readonly AgentState[]): void {
    for (let i = 0; i < states.length; i++) {
      if (isPlainAgentState(states[i])) continue;
      const result = validate('AgentState', AgentState, states[i]);
      if (!result.ok) throw new Error(states.length > 1 ? `${result.error} (state ${i})` : result.error);
    }
    this.batcher.add(states);
  }

  publishState(state: AgentState): void {
    this.publishStates([state]);
  }

  async sendCommand(command: AgentCommand): Promise<void> {
    await this.call('SendCommand', check(HUB_METHODS.SendCommand.argument, command));
  }

  async removeAgent(removal: AgentRemoved): Promise<void> {
    await this.call('RemoveAgent', check(HUB_METHODS.RemoveAgent.argument, removal));
  }

  /** Hands some of this client's agents to the hub, which gives them to a worker now. */
  async releaseAgents(release: ReleaseAgents): Promise<void> {
    await this.call('ReleaseAgents', check(HUB_METHODS.ReleaseAgents.argument, release));
  }

  /** Floor and ceiling may be left out (defaults 0 and 1000 m). */
  async publishNoFlyZone(zone: HubMethodArgs<'PublishNoFlyZone'>[0]): Promise<void> {
    await this.call('PublishNoFlyZone', check(HUB_METHODS.PublishNoFlyZone.argument, zone));
  }

  async publishSarOperation(operation: SarOperation): Promise<void> {
    await this.call('PublishSarOperation', check(HUB_METHODS.PublishSarOperation.argument, operation));
  }

  async publishConvoyPlan(plan: ConvoyPlan): Promise<void> {
    await this.call('PublishConvoyPlan', check(HUB_METHODS.PublishConvoyPlan.argument, plan));
  }

  /** Relayed to ConflictAdvisory subscribers; the hub keeps no advisory. */
  async publishConflictAdvisory(advisory: ConflictAdvisory): Promise<void> {
    await this.call('PublishConflictAdvisory', check(HUB_METHODS.PublishConflictAdvisory.argument, advisory));
  }

  async getSnapshot(): Promise<WorldSnapshot> {
    return this.call('GetSnapshot');
  }

  /** The hub's current time, ms. */
  async hubTime(): Promise<number> {
    return this.call('Time');
  }

  /**
   * Invokes a hub method and waits for its result; name, argument and result are typed from
   * HUB_METHODS. The argument is not checked here (the named methods above do that); the hub checks
   * it and a refusal rejects with the hub's message. States published before go first.
   */
  async call<M extends HubMethodName>(method: M, ...args: HubMethodArgs<M>): Promise<HubMethodResult<M>> {
    // States published before this call go first: the hub sees one sender's messages in order.
    this.batcher.flush(true);
    try {
      return (await this.connection.invoke(method, ...args)) as HubMethodResult<M>;
    } catch (error) {
      throw hubError(error);
    }
  }

  /**
   * Sends a non-blocking hub method (PublishState, PublishStates): no invocation id, no completion.
   * Pending states go first. A refusal arrives later as StatesRefused, reported to onError.
   */
  send<M extends HubSendMethodName>(method: M, ...args: HubMethodArgs<M>): void {
    this.batcher.flush(true);
    this.sendNow(method, ...args);
  }

  /** Estimated hub clock, ms since the Unix epoch. */
  hubNow(): number {
    return Date.now() + this.clock.offset;
  }

  /** Measures the hub clock offset again. */
  async syncClock(): Promise<ClockEstimate> {
    this.clock = await measureClock(() => this.call('Time'), this.options.clockSamples ?? 5);
    return this.clock;
  }

  /** Sends pending states, then closes. */
  async close(): Promise<void> {
    this.closing = true;
    this.batcher.flush(true);
    this.batcher.clear();
    await this.connection.stop();
    this.setStatus('disconnected');
  }

  private build(): HubConnection {
    const o = this.options;
    const url = new URL(o.url);
    url.searchParams.set('v', String(PROTOCOL_VERSION));
    const builder = new HubConnectionBuilder()
      .withUrl(url.toString(), {
        ...(o.transport ? { transport: HttpTransportType[o.transport] } : {}),
        ...(o.accessToken ? { accessTokenFactory: o.accessToken } : {}),
      })
      .configureLogging(LOG_LEVELS[o.logLevel ?? 'warning']);
    if (o.protocol === 'messagepack') {
      // Absent optional fields must stay absent: the hub reads null as "absent", but others may not.
      builder.withHubProtocol(new MessagePackHubProtocol({ ignoreUndefined: true }) as IHubProtocol);
    }
    if (o.reconnect !== false) {
      const delays = o.retryDelaysMs ?? [0, 250, 1000, 2000, 5000];
      builder.withAutomaticReconnect({
        nextRetryDelayInMilliseconds: (ctx) => delays[Math.min(ctx.previousRetryCount, delays.length - 1)],
      });
    }
    if (o.statefulReconnect !== false) builder.withStatefulReconnect();
    const connection = builder.build();
    // A receiver for every client method of the protocol: a new one without a receiver does not compile.
    const receivers: Record<ClientMethodName, (payload: unknown) => void> = {
      ...topicReceivers((topic, payload) => this.deliver(topic, payload)),
      AdoptAgents: (payload) => this.adopted(payload),
      StatesRefused: (payload) => this.statesRefused(payload),
    };
    for (const method of CLIENT_METHOD_NAMES) connection.on(method, receivers[method]);
    connection.onreconnecting(() => this.setStatus('reconnecting'));
    connection.onreconnected(() => {
      this.resume().catch((error) => {
        this.reportError(hubError(error));
        void this.connection.stop();
      });
    });
    connection.onclose((error) => {
      this.closeError = error;
      this.setStatus('disconnected');
    });
    return connection;
  }

  private async start(): Promise<void> {
    try {
      await this.connection.start();
    } catch (error) {
      throw new Error(`CamClient: cannot connect to ${this.options.url}: ${(error as Error).message}`, { cause: error });
    }
    try {
      await this.hello();
      await this.syncClock();
    } catch (error) {
      await this.connection.stop().catch(() => undefined);
      throw this.closeError ? hubError(this.closeError) : error;
    }
    this.setStatus('connected');
  }

  private async hello(): Promise<void> {
    const hello: Hello = {
      protocolVersion: PROTOCOL_VERSION,
      ownerId: this.options.ownerId,
      ownerKind: this.options.ownerKind,
      ...(this.options.name !== undefined ? { name: this.options.name } : {}),
      ...(this.options.capacity !== undefined ? { capacity: this.options.capacity } : {}),
      ...(this.ownerToken !== undefined ? { ownerToken: this.ownerToken } : {}),
    };
    const welcome = await this.call('Hello', hello);
    if (welcome.protocolVersion !== PROTOCOL_VERSION) {
      throw new Error(`CamClient: the hub speaks CAM protocol version ${welcome.protocolVersion}, this client ${PROTOCOL_VERSION}`);
    }
    this.connectionId = welcome.connectionId;
    this.world = welcome.world;
    if (welcome.ownerToken !== this.ownerToken) {
      this.ownerToken = welcome.ownerToken;
      this.options.onOwnerToken?.(welcome.ownerToken);
    }
  }

  /** After a full reconnect: a new connection, so Hello again and replay the subscriptions. */
  private async resume(): Promise<void> {
    await this.hello();
    await this.syncClock();
    for (const { op, value } of this.subscriptionLog) {
      if (op === 'Subscribe') await this.runSubscribe(value);
      else await this.call('Unsubscribe', value);
    }
    if (this.regionLog) await this.call('UpdateRegion', this.regionLog);
    this.setStatus('connected');
    this.batcher.resume();
  }

  private async runSubscribe(value: Subscription): Promise<WorldSnapshot> {
    this.holding++;
    try {
      const snapshot = await this.call('Subscribe', value);
      this.lastSnapshot = snapshot;
      this.frames.snapshot(snapshot);
      for (const handler of this.snapshotHandlers) this.safely(() => handler(snapshot));
      return snapshot;
    } finally {
      // Release held messages after the caller has seen the snapshot too.
      setTimeout(() => {
        this.holding--;
        if (this.holding === 0) this.releaseHeld();
      }, 0);
    }
  }

  private deliver(topic: TopicName, payload: unknown): void {
    if (this.holding > 0) {
      this.held.push([topic, payload]);
      return;
    }
    if (topic === 'AgentAnnouncement') this.frames.announced(payload as AgentAnnouncement);
    else if (topic === 'AgentRemoved') this.frames.removed(payload as AgentRemoved);
    else if (topic === 'AgentStateFrame' && this.frameHandlers.size > 0) this.deliverFrame(payload);
    const set = this.handlers.get(topic);
    if (!set) return;
    for (const handler of set) this.safely(() => handler(payload));
  }

  private deliverFrame(payload: unknown): void {
    const bytes = (payload as { frame?: unknown } | null)?.frame;
    if (!(bytes instanceof Uint8Array) && typeof bytes !== 'string') {
      this.reportError(new Error('AgentStateFrame: frame: expected bytes (MessagePack bin) or base64 text'));
      return;
    }
    let frame: StateFrame | undefined;
    try {
      frame = this.frames.decode(bytes);
    } catch (error) {
      this.reportError(error as Error);
      return;
    }
    if (!frame) return;
    for (const handler of this.frameHandlers) this.safely(() => handler(frame));
  }

  private adopted(payload: unknown): void {
    if (this.adoptHandlers.size === 0) {
      if (this.earlyAdoptions.length < 1_000) this.earlyAdoptions.push(payload);
      return;
    }
    const result = validate('AdoptAgents', AdoptAgents, payload);
    if (!result.ok) {
      this.reportError(new Error(result.error));
      return;
    }
    for (const handler of this.adoptHandlers) this.safely(() => handler(result.value));
  }

  private releaseHeld(): void {
    const held = this.held;
    this.held = [];
    for (const [topic, payload] of held) this.deliver(topic, payload);
  }

  /** A refusal of states this client sent: the hub's message, as an invocation would have failed with it. */
  private statesRefused(payload: unknown): void {
    const result = validate('StatesRefused', StatesRefused, payload);
    if (result.ok) for (const handler of this.refusedHandlers) this.safely(() => handler(result.value));
    this.reportError(new Error(result.ok ? result.value.message : `the hub refused states; its notice was malformed: ${result.error}`));
  }

  private sendNow<M extends HubSendMethodName>(method: M, ...args: HubMethodArgs<M>): void {
    // Fails only when the message cannot be written (the connection dropped): the states are lost.
    this.connection.send(method, ...args).catch((error) => this.reportError(hubError(error)));
  }

  private setStatus(status: CamStatus): void {
    if (status === this.currentStatus) return;
    if (status !== 'disconnected' && this.closing) return;
    this.currentStatus = status;
    for (const handler of this.statusHandlers) this.safely(() => handler(status));
  }

  private reportError(error: Error): void {
    // Calls cut short by close() are not news to the caller.
    if (this.closing) return;
    if (this.errorHandlers.size === 0) {
      if (this.unreportedErrors++ % 100 === 0) console.warn(`CamClient: ${error.message}`);
      return;
    }
    for (const handler of this.errorHandlers) this.safely(() => handler(error));
  }

  /** A handler's exception must not break delivery to the others. */
  private safely(fn: () => void): void {
    try {
      fn();
    } catch (error) {
      if (this.errorHandlers.size > 0) {
        for (const handler of this.errorHandlers) {
          try {
            handler(error as Error);
          } catch {
            // an error handler that throws is ignored
          }
        }
      } else {
        console.error('CamClient: a handler threw', error);
      }
    }
  }
}
