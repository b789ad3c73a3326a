import {
  PROTOCOL_VERSION,
  type AgentStateBatch as AgentStateBatchType,
  type HubMethodName,
  type WorldSnapshot,
} from '@cam/protocol';
import type { CloseReason } from '../signalr/close';
import type { HubDefinition, HubInvocationContext } from '../signalr/types';
import { systemClock, type Clock } from '../signalr/clock';
import type { CamMetrics } from '../metrics';
import { sendClientMethod } from './client-methods';
import { CamError } from './errors';
import type { Fanout } from './fanout';
import { bindHubMethods, receipted, type CamHandlers, type Receipted } from './inbound';
import { SNAPSHOTS_IN_FLIGHT, SnapshotCache, SnapshotFlights, snapshotBuilder, type SharedSnapshot } from './snapshots';
import { OwnershipService, ownerOf } from './ownership';
import { peekSession, setSession, type Session } from './session';
import { boundSubject, callerPrincipal } from './caller';
import { checkOwnerKind, forbidden, has } from './permissions';
import { newOwnerToken } from './owner-token';
import type { WorldStore } from './store';
import type { AgentHandles } from './handles';
import { regionCells } from './interest';
import { DEFAULT_LEASE_TTL_MS } from './leases';
import { DEFAULT_QUOTAS, Quotas, principalKeyOf, quotaConnected, quotaForAnnounce } from './quotas';

export { versionMismatch } from './inbound';

// The CAM hub: a handler for every method of HUB_METHODS over a WorldStore and a Fanout. Every argument
// is validated first (inbound.ts, with the schema of the map); every refusal is a CamError whose message
// names topic, field and problem.

export interface CamHubDeps {
  store: WorldStore;
  fanout: Fanout;
  ownership: OwnershipService;
  metrics: CamMetrics;
  /** Hub time (ms since the Unix epoch); the system clock by default. */
  clock?: Clock;
  /** Per owner, principal and connection limits (quotas.ts); the defaults when absent. */
  quotas?: Quotas;
  /** Full-world snapshots shared by callers (snapshots.ts); by default shared only by callers of one running build. */
  snapshots?: SnapshotCache;
  /** Builds a snapshot (of some agents, or the world); the cache's own builder, so agents' encodings are shared too. */
  buildSnapshot?: (agentIds?: readonly string[]) => Promise<SharedSnapshot>;
  /** Connections without a principal hold every role (a hub mounted without an auth hook: in-process use only). */
  trustUnauthenticated?: boolean;
  /** Agent handles of compact frames, named in every snapshot entry (the fanout's). */
  handles?: AgentHandles;
}

/** What the connection's authenticate step found in the URL (`?v=<protocol version>`). */
export interface CamConnectionInfo {
  queryVersion?: string;
  /** The client's address: anonymous principals are told apart by it (connection quotas). */
  remoteAddress?: string;
}

/** The methods that carry states: their refusals also go to the sender as StatesRefused (it may not wait for a completion). */
const STATE_METHODS: ReadonlySet<HubMethodName> = new Set<HubMethodName>(['PublishState', 'PublishStates']);

export function createCamHub(deps: CamHubDeps): HubDefinition {
  const { store, fanout, ownership, metrics, handles } = deps;
  const clock = deps.clock ?? systemClock;
  const now = () => clock.now();
  const quotas = deps.quotas ?? new Quotas(DEFAULT_QUOTAS, clock, metrics);
  const principal = (invocation: HubInvocationContext) => callerPrincipal(invocation.context, deps.trustUnauthenticated ?? false);
  const roles = (invocation: HubInvocationContext) => principal(invocation).roles;
  /** The owner token of this connection's Hello, kept beside its session (never in the shared session list). */
  const tokens = new WeakMap<Session, string>();

  // Interval 0: builds are shared only by callers that arrive while one runs (an in-process hub).
  const build = deps.buildSnapshot ?? snapshotBuilder(store, now, handles);
  const snapshots = deps.snapshots ?? new SnapshotCache(() => build(), clock, 0);
  const flights = new SnapshotFlights();

  /**
   * The snapshot for a caller holding its connection's snapshot slot: the shared full-world one, or
   * one of its own for some agents; sent with a receipt that frees the slot once it left.
   */
  async function snapshotFor(invocation: HubInvocationContext, release: () => void, agentIds?: readonly string[]): Promise<Receipted<WorldSnapshot>> {
    // No handle released from the call until the caller's bytes of its snapshot exist goes to another
    // agent (handles.ts): the layer queues the Completion right after those bytes, so a handle it names
    // for an agent removed meanwhile is never given to another agent whose announcement would be queued
    // ahead of it. Bounded by the encoding, not by how fast the caller reads.
    const unpin = handles?.pin() ?? (() => {});
    try {
      if (invocation.signal.aborted) throw new CamError('invalid', 'the connection closed before its snapshot was taken');
      const snapshot = agentIds ? await build(agentIds) : await snapshots.get();
      void snapshot.whenEncoded(invocation.context.protocol).then(unpin);
      return receipted<WorldSnapshot>(snapshot, () => {
        unpin();
        release();
      });
    } catch (error) {
      unpin();
      release();
      throw error;
    }
  }

  async function publishStates(session: Session, states: AgentStateBatchType['states'], topic: 'AgentState' | 'AgentStateBatch') {
    metrics.in('AgentState', states.length);
    // The rate is taken by the store as it finds each agent (one lookup per state for both).
    const rate = quotas.stateRate(session.connectionId);
    const result = await store.applyStates(states, ownerOf(session), rate);
    const over = rate.over;
    if (over.length > 0) for (let i = 0; i < over.length; i++) metrics.reject('quota');
    fanout.publishStates(result.accepted, session.connectionId);
    if (result.refused.length === 0) {
      if (over.length === 0) return;
      const refusal = quotas.statesRefusal(over, topic);
      throw new CountedCamError('quota', refusal.message, refusal.agentIds);
    }
    for (const refusal of result.refused) metrics.reject(refusal.reason);
    const first = result.refused[0];
    const where = topic === 'AgentStateBatch' ? `states.${first.index}.` : '';
    const more = result.refused.length > 1 ? ` (${result.refused.length} of ${states.length} states refused)` : '';
    const ids = [...new Set(result.refused.map((r) => states[r.index].id))];
    // Counted above, per state: the CamError must not be counted again.
    throw new CountedCamError(first.reason, `${topic}: ${where}${first.message}${more}`, ids);
  }

  /** Counts a refusal by reason; a refused state also reaches its sender as StatesRefused. */
  function refused(method: HubMethodName, error: unknown, invocation: HubInvocationContext): void {
    if (!(error instanceof CamError)) return;
    if (!(error instanceof CountedCamError)) metrics.reject(error.reason);
    if (!STATE_METHODS.has(method)) return;
    // A sender that fell behind gets the newest notice, never a backlog of them.
    sendClientMethod(
      invocation.clients.caller,
      'StatesRefused',
      {
        method: method as 'PublishState' | 'PublishStates',
        reason: error.reason,
        message: error.message,
        ...(error.agentIds && error.agentIds.length > 0 ? { agentIds: error.agentIds.slice(0, 5_000) } : {}),
      },
      { coalesceKey: 'StatesRefused' },
    );
  }

  const handlers: CamHandlers = {
    async Hello({ invocation, session: existing }, hello) {
      const { context } = invocation;
      const caller = principal(invocation);
      checkOwnerKind(hello.ownerKind, caller.roles);
      if (existing && (existing.ownerId !== hello.ownerId || existing.ownerKind !== hello.ownerKind)) {
        throw new CamError('conflict', `Hello: ownerId: this connection already said Hello as '${existing.ownerId}' (${existing.ownerKind})`);
      }
      let ownerToken = existing ? tokens.get(existing) : undefined;
      if (!existing || ownerToken === undefined) {
        // Nothing changes hands before the claim holds: no session, no hand-over.
        const claim = await store.claimOwner({ ownerId: hello.ownerId, presented: hello.ownerToken, sub: boundSubject(caller), fresh: newOwnerToken() });
        if (!claim.ok) {
          throw new CamError(
            'owner-token',
            claim.why === 'subject'
              ? `Hello: ownerId: owner '${hello.ownerId}' is bound to another principal than '${caller.sub}'`
              : hello.ownerToken === undefined
                ? `Hello: ownerToken: owner '${hello.ownerId}' is known to this hub; present its ownerToken`
                : `Hello: ownerToken: not the ownerToken of owner '${hello.ownerId}'`,
          );
        }
        ownerToken = claim.token;
      }
      if (!existing) {
        const session: Session = {
          connectionId: context.connectionId,
          ownerId: hello.ownerId,
          ownerKind: hello.ownerKind,
          protocol: context.protocol,
          since: now(),
          ...(hello.name !== undefined ? { name: hello.name } : {}),
          ...(hello.capacity !== undefined ? { capacity: hello.capacity } : {}),
        };
        tokens.set(session, ownerToken);
        setSession(context, session);
        await store.putSession(session);
        metrics.connected(session.ownerKind);
        await ownership.ownerArrived(session);
      }
      return { protocolVersion: PROTOCOL_VERSION, connectionId: context.connectionId, world: store.world, hubTime: now(), ownerToken };
    },

    async Subscribe({ invocation, session }, subscription) {
      // Subscribe first, then read: whatever happens in between is in the snapshot, and the client
      // holds live messages back until the snapshot is applied.
      if (subscription.region) {
        if (subscription.agentIds) throw new CamError('invalid', 'Subscription: region: cannot be combined with agentIds');
        regionCells(subscription.region, 'Subscription');
      }
      quotas.subscribe(session.connectionId, subscription);
      // One snapshot in flight per connection: a Subscribe waits for the one before to leave.
      const release = await flights.begin(session.connectionId);
      if (invocation.signal.aborted) {
        release();
        throw new CamError('invalid', 'Subscribe: the connection closed');
      }
      fanout.subscribe(session.connectionId, subscription);
      // The snapshot's build starts after this point (snapshots.ts), so it is never older than the subscription.
      return snapshotFor(invocation, release, subscription.agentIds);
    },

    async Unsubscribe({ session }, subscription) {
      fanout.unsubscribe(session.connectionId, subscription);
      quotas.unsubscribe(session.connectionId, subscription);
    },

    async Announce({ session }, announcement) {
      metrics.in('AgentAnnouncement');
      if (announcement.ownerId !== session.ownerId) {
        throw new CamError('not-owner', `AgentAnnouncement: ownerId: '${announcement.ownerId}' is not the caller's ownerId '${session.ownerId}' (from Hello)`);
      }
      if (announcement.ownerKind !== session.ownerKind) {
        throw new CamError('not-owner', `AgentAnnouncement: ownerKind: '${announcement.ownerKind}' is not the caller's ownerKind '${session.ownerKind}' (from Hello)`);
      }
      if (announcement.state.id !== announcement.id) {
        throw new CamError('invalid', `AgentAnnouncement: state.id: '${announcement.state.id}' must equal id '${announcement.id}'`);
      }
      await quotaForAnnounce(quotas, store, session, announcement.id);
      return { epoch: await ownership.announce(session, announcement) };
    },

    async PublishState({ session }, state) {
      await publishStates(session, [state], 'AgentState');
    },

    async PublishStates({ session }, batch) {
      metrics.in('AgentStateBatch');
      await publishStates(session, batch.states, 'AgentStateBatch');
    },

    async SendCommand({ invocation, session }, sent) {
      metrics.in('AgentCommand');
      quotas.command(session.connectionId);
      // issuedBy is the sender's ownerId, whatever the client wrote.
      const command = { ...sent, issuedBy: session.ownerId };
      const callerRoles = roles(invocation);
      if (!has(callerRoles, 'operator') && !has(callerRoles, 'service')) {
        const target = await store.getAgent(command.agentId);
        if (target && target.ownerId !== session.ownerId) {
          throw forbidden('SendCommand', ['operator', 'service'], callerRoles, `agentId: agent '${command.agentId}' is owned by '${target.ownerId}';`);
        }
      }
      const record = await store.setCommand(command.agentId, command.command);
      if (!record) throw new CamError('unknown-agent', `AgentCommand: agentId: no agent '${command.agentId}'`);
      // The owner gets it whether or not it subscribed; subscribers (monitors) get a copy.
      fanout.sendTo(record.connectionId, 'AgentCommand', command);
      fanout.publishEvent('AgentCommand', command, { agentId: command.agentId, except: record.connectionId });
    },

    async RemoveAgent({ invocation, session }, removal) {
      metrics.in('AgentRemoved');
      // Reason 'operator' ends any agent, and only an operator may give it.
      const operator = removal.reason === 'operator';
      if (operator && !has(roles(invocation), 'operator')) throw forbidden('RemoveAgent', ['operator'], roles(invocation), "reason: 'operator'");
      const result = await store.removeAgent(removal.id, operator ? null : ownerOf(session));
      if (!result.ok) throw new CamError(result.reason, `AgentRemoved: ${result.message}`);
      fanout.publishEvent('AgentRemoved', { id: removal.id, reason: removal.reason, by: session.ownerId }, { agentId: removal.id });
    },

    async ReleaseAgents({ session }, release) {
      await ownership.release(session, release.ids);
    },

    async PublishNoFlyZone({ invocation, session }, sent) {
      metrics.in('NoFlyZone');
      const zone = { ...sent, issuedBy: session.ownerId };
      quotas.zone(principalKeyOf(invocation.context), zone);
      const put = await store.putZone(zone, { ownerId: session.ownerId, ownerKind: session.ownerKind, override: has(roles(invocation), 'operator') });
      if (!put.ok) throw forbidden('PublishNoFlyZone', ['operator'], roles(invocation), `id: zone '${zone.id}' was issued by '${put.issuedBy}'; changing it`);
      fanout.publishEvent('NoFlyZone', zone);
    },

    async PublishSarOperation({ invocation, session }, sent) {
      metrics.in('SarOperation');
      const operation = { ...sent, issuedBy: session.ownerId };
      quotas.operation(principalKeyOf(invocation.context), operation);
      const put = await store.putOperation(operation, { ownerId: session.ownerId, ownerKind: session.ownerKind, override: has(roles(invocation), 'operator') });
      if (!put.ok) throw forbidden('PublishSarOperation', ['operator'], roles(invocation), `id: operation '${operation.id}' was issued by '${put.issuedBy}'; changing it`);
      fanout.publishEvent('SarOperation', operation);
    },

    async PublishConvoyPlan(_call, plan) {
      metrics.in('ConvoyPlan');
      await store.putConvoy(plan);
      fanout.publishEvent('ConvoyPlan', plan);
    },

    // Transient: relayed, never stored (a snapshot holds no advisory; the next cycle brings a fresh one).
    async PublishConflictAdvisory({ session }, advisory) {
      metrics.in('ConflictAdvisory');
      quotas.relay(session.connectionId, 'PublishConflictAdvisory');
      fanout.publishEvent('ConflictAdvisory', advisory);
    },

    // Vertiports and their slots are transient like advisories: relayed, never stored. The vertiport
    // service publishes each vertiport again every few seconds, so a late subscriber soon has them all.
    async PublishVertiport({ session }, vertiport) {
      metrics.in('Vertiport');
      quotas.relay(session.connectionId, 'PublishVertiport');
      fanout.publishEvent('Vertiport', { ...vertiport, issuedBy: session.ownerId });
    },

    async RequestVertiportSlot({ invocation, session }, sent) {
      metrics.in('VertiportSlotRequest');
      quotas.relay(session.connectionId, 'RequestVertiportSlot');
      const request = { ...sent, issuedBy: session.ownerId };
      const callerRoles = roles(invocation);
      if (!has(callerRoles, 'operator') && !has(callerRoles, 'service')) {
        const target = await store.getAgent(request.agentId);
        if (!target) throw new CamError('unknown-agent', `VertiportSlotRequest: agentId: no agent '${request.agentId}'`);
        if (target.ownerId !== session.ownerId) {
          throw forbidden('RequestVertiportSlot', ['operator', 'service'], callerRoles, `agentId: agent '${request.agentId}' is owned by '${target.ownerId}';`);
        }
      }
      fanout.publishEvent('VertiportSlotRequest', request);
    },

    async PublishVertiportSlot({ session }, slot) {
      metrics.in('VertiportSlot');
      quotas.relay(session.connectionId, 'PublishVertiportSlot');
      fanout.publishEvent('VertiportSlot', { ...slot, issuedBy: session.ownerId });
    },

    async GetSnapshot({ invocation, session }) {
      const release = flights.tryBegin(session.connectionId);
      if (!release) {
        metrics.quotaRefused(SNAPSHOTS_IN_FLIGHT);
        throw new CamError(
          'quota',
          `GetSnapshot: quota: this connection already has a snapshot in flight; wait for its result before asking again (limit ${SNAPSHOTS_IN_FLIGHT}=1)`,
        );
      }
      return snapshotFor(invocation, release);
    },

    async Time() {
      return now();
    },

    async UpdateRegion({ session }, update) {
      fanout.updateRegion(session.connectionId, update.region ?? null);
    },

    // Service leases (leases.ts): held under the caller's ownerId, so a reconnected instance keeps its own.
    async AcquireLease({ session }, request) {
      return store.acquireLease(request.kind, request.id, session.ownerId, request.ttlMs ?? DEFAULT_LEASE_TTL_MS);
    },

    async ReleaseLease({ session }, release) {
      await store.releaseLease(release.kind, release.id, session.ownerId);
    },
  };

  return {
    methods: bindHubMethods(handlers, { refused, roles }),

    onConnected(this: HubInvocationContext) {
      const info = this.context.user as CamConnectionInfo | undefined;
      if (info?.queryVersion !== undefined && info.queryVersion !== String(PROTOCOL_VERSION)) {
        metrics.reject('protocol-version');
        this.context.abort(`CAM protocol version mismatch: this hub speaks version ${PROTOCOL_VERSION}, the URL asked for v=${info.queryVersion}`);
        return;
      }
      quotaConnected(quotas, this.context);
    },

    async onDisconnected(this: HubInvocationContext, error: Error | undefined, reason: CloseReason) {
      const connectionId = this.context.connectionId;
      fanout.dropConnection(connectionId);
      flights.dropConnection(connectionId);
      quotas.connectionClosed(connectionId);
      const session = peekSession(this.context);
      if (!session) return;
      metrics.disconnected(session.ownerKind);
      await store.deleteSession(connectionId);
      await ownership.connectionClosed(session, error === undefined, error?.message, reason.kind);
    },
  };
}

/** A refusal of states already counted per state (a batch may refuse several). */
class CountedCamError extends CamError {}
