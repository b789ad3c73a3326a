import {
  AgentAnnouncement,
  AgentCommand,
  AgentRemoved,
  ConvoyPlan,
  Hello,
  NoFlyZone,
  PROTOCOL_VERSION,
  ReleaseAgents,
  SarOperation,
  Subscription,
  type AgentStateBatch as AgentStateBatchType,
  type Welcome,
  type WorldSnapshot,
} from '@cam/protocol';
import type { CloseReason } from '../signalr/close';
import type { HubDefinition, HubInvocationContext } from '../signalr/types';
import { systemClock, type Clock } from '../signalr/clock';
import type { CamMetrics } from '../metrics';
import { CamError } from './errors';
import type { Fanout } from './fanout';
import { parse, parseState, parseStateBatch } from './inbound';
import { OwnershipService, ownerOf } from './ownership';
import { peekSession, requireSession, setSession, type Session } from './session';
import type { WorldStore } from './store';

// The CAM hub: the methods of HUB_METHODS over a WorldStore and a Fanout. Every argument is
// validated first; every refusal is a CamError whose message names topic, field and problem.

export interface CamHubDeps {
  store: WorldStore;
  fanout: Fanout;
  ownership: OwnershipService;
  metrics: CamMetrics;
  /** Hub time (ms since the Unix epoch); the system clock by default. */
  clock?: Clock;
}

/** What the connection's authenticate step found in the URL (`?v=<protocol version>`). */
export interface CamConnectionInfo {
  queryVersion?: string;
}

export function versionMismatch(got: unknown): string {
  return `Hello: protocolVersion: this hub speaks CAM protocol version ${PROTOCOL_VERSION}, the client sent ${String(got)}; use a client of the same protocol version`;
}

export function createCamHub(deps: CamHubDeps): HubDefinition {
  const { store, fanout, ownership, metrics } = deps;
  const clock = deps.clock ?? systemClock;
  const now = () => clock.now();

  /** Runs a method body, counting refusals by reason. */
  async function guarded<T>(body: () => Promise<T> | T): Promise<T> {
    try {
      return await body();
    } catch (error) {
      if (error instanceof CamError) metrics.reject(error.reason);
      throw error;
    }
  }

  async function snapshot(agentIds?: readonly string[]): Promise<WorldSnapshot> {
    const contents = await store.contents(agentIds ? new Set(agentIds) : undefined);
    return {
      world: store.world,
      hubTime: now(),
      agents: contents.agents.map((record) => {
        const agent: WorldSnapshot['agents'][number] = {
          announcement: record.announcement,
          state: record.state,
          epoch: record.epoch,
        };
        if (record.command) agent.command = record.command;
        if (record.stateAt !== undefined) agent.receivedAt = record.stateAt;
        return agent;
      }),
      zones: contents.zones,
      convoys: contents.convoys,
      operations: contents.operations,
    };
  }

  async function publishStates(session: Session, states: AgentStateBatchType['states'], topic: 'AgentState' | 'AgentStateBatch') {
    metrics.in('AgentState', states.length);
    const result = await store.applyStates(states, ownerOf(session));
    fanout.publishStates(result.accepted, session.connectionId);
    if (result.refused.length === 0) return;
    for (const refusal of result.refused) metrics.reject(refusal.reason);
    const first = result.refused[0];
    const where = topic === 'AgentStateBatch' ? `states.${first.index}.` : '';
    const more = result.refused.length > 1 ? ` (${result.refused.length} of ${states.length} states refused)` : '';
    throw new CamError(first.reason, `${topic}: ${where}${first.message}${more}`);
  }

  return {
    methods: {
      Hello(this: HubInvocationContext, hello: unknown): Promise<Welcome> {
        return guarded(async () => {
          const version = (hello as { protocolVersion?: unknown } | null)?.protocolVersion;
          if (typeof version === 'number' && version !== PROTOCOL_VERSION) {
            throw new CamError('protocol-version', versionMismatch(version));
          }
          const value = parse('Hello', Hello, hello);
          const existing = peekSession(this.context);
          if (existing && (existing.ownerId !== value.ownerId || existing.ownerKind !== value.ownerKind)) {
            throw new CamError('conflict', `Hello: ownerId: this connection already said Hello as '${existing.ownerId}' (${existing.ownerKind})`);
          }
          if (!existing) {
            const session: Session = {
              connectionId: this.context.connectionId,
              ownerId: value.ownerId,
              ownerKind: value.ownerKind,
              protocol: this.context.protocol,
              since: now(),
              ...(value.name !== undefined ? { name: value.name } : {}),
              ...(value.capacity !== undefined ? { capacity: value.capacity } : {}),
            };
            setSession(this.context, session);
            await store.putSession(session);
            metrics.connected(session.ownerKind);
            await ownership.ownerArrived(session);
          }
          return { protocolVersion: PROTOCOL_VERSION, connectionId: this.context.connectionId, world: store.world, hubTime: now() };
        });
      },

      Subscribe(this: HubInvocationContext, subscription: unknown): Promise<WorldSnapshot> {
        return guarded(async () => {
          const session = requireSession(this.context, 'Subscribe');
          const value = parse('Subscription', Subscription, subscription);
          // Subscribe first, then read: whatever happens in between is in the snapshot, and the client
          // holds live messages back until the snapshot is applied.
          fanout.subscribe(session.connectionId, value);
          return snapshot(value.agentIds);
        });
      },

      Unsubscribe(this: HubInvocationContext, subscription: unknown): Promise<void> {
        return guarded(async () => {
          const session = requireSession(this.context, 'Unsubscribe');
          fanout.unsubscribe(session.connectionId, parse('Subscription', Subscription, subscription));
        });
      },

      Announce(this: HubInvocationContext, announcement: unknown): Promise<{ epoch: number }> {
        return guarded(async () => {
          const session = requireSession(this.context, 'Announce');
          const value = parse('AgentAnnouncement', AgentAnnouncement, announcement);
          metrics.in('AgentAnnouncement');
          if (value.ownerId !== session.ownerId) {
            throw new CamError('not-owner', `AgentAnnouncement: ownerId: '${value.ownerId}' is not the caller's ownerId '${session.ownerId}' (from Hello)`);
          }
          if (value.ownerKind !== session.ownerKind) {
            throw new CamError('not-owner', `AgentAnnouncement: ownerKind: '${value.ownerKind}' is not the caller's ownerKind '${session.ownerKind}' (from Hello)`);
          }
          if (value.state.id !== value.id) {
            throw new CamError('invalid', `AgentAnnouncement: state.id: '${value.state.id}' must equal id '${value.id}'`);
          }
          return { epoch: await ownership.announce(session, value) };
        });
      },

      PublishState(this: HubInvocationContext, state: unknown): Promise<void> {
        return guarded(async () => {
          const session = requireSession(this.context, 'PublishState');
          await publishStates(session, [parseState(state)], 'AgentState');
        });
      },

      PublishStates(this: HubInvocationContext, batch: unknown): Promise<void> {
        return guarded(async () => {
          const session = requireSession(this.context, 'PublishStates');
          const value = parseStateBatch(batch);
          metrics.in('AgentStateBatch');
          await publishStates(session, value.states, 'AgentStateBatch');
        });
      },

      SendCommand(this: HubInvocationContext, command: unknown): Promise<void> {
        return guarded(async () => {
          requireSession(this.context, 'SendCommand');
          const value = parse('AgentCommand', AgentCommand, command);
          metrics.in('AgentCommand');
          const record = await store.setCommand(value.agentId, value.command);
          if (!record) throw new CamError('unknown-agent', `AgentCommand: agentId: no agent '${value.agentId}'`);
          // The owner gets it whether or not it subscribed; subscribers (monitors) get a copy.
          fanout.sendTo(record.connectionId, 'AgentCommand', value);
          fanout.publishEvent('AgentCommand', value, { agentId: value.agentId, except: record.connectionId });
        });
      },

      RemoveAgent(this: HubInvocationContext, removal: unknown): Promise<void> {
        return guarded(async () => {
          const session = requireSession(this.context, 'RemoveAgent');
          const value = parse('AgentRemoved', AgentRemoved, removal);
          metrics.in('AgentRemoved');
          // An operator (an external program or a service) may end any agent with reason 'operator'.
          const operator = value.reason === 'operator' && (session.ownerKind === 'external' || session.ownerKind === 'service');
          const result = await store.removeAgent(value.id, operator ? null : ownerOf(session));
          if (!result.ok) throw new CamError(result.reason, `AgentRemoved: ${result.message}`);
          fanout.publishEvent('AgentRemoved', { id: value.id, reason: value.reason, by: session.ownerId }, { agentId: value.id });
        });
      },

      ReleaseAgents(this: HubInvocationContext, release: unknown): Promise<void> {
        return guarded(async () => {
          const session = requireSession(this.context, 'ReleaseAgents');
          const value = parse('ReleaseAgents', ReleaseAgents, release);
          await ownership.release(session, value.ids);
        });
      },

      PublishNoFlyZone(this: HubInvocationContext, zone: unknown): Promise<void> {
        return guarded(async () => {
          requireSession(this.context, 'PublishNoFlyZone');
          const value = parse('NoFlyZone', NoFlyZone, zone);
          metrics.in('NoFlyZone');
          await store.putZone(value);
          fanout.publishEvent('NoFlyZone', value);
        });
      },

      PublishSarOperation(this: HubInvocationContext, operation: unknown): Promise<void> {
        return guarded(async () => {
          requireSession(this.context, 'PublishSarOperation');
          const value = parse('SarOperation', SarOperation, operation);
          metrics.in('SarOperation');
          await store.putOperation(value);
          fanout.publishEvent('SarOperation', value);
        });
      },

      PublishConvoyPlan(this: HubInvocationContext, plan: unknown): Promise<void> {
        return guarded(async () => {
          requireSession(this.context, 'PublishConvoyPlan');
          const value = parse('ConvoyPlan', ConvoyPlan, plan);
          metrics.in('ConvoyPlan');
          await store.putConvoy(value);
          fanout.publishEvent('ConvoyPlan', value);
        });
      },

      GetSnapshot(this: HubInvocationContext): Promise<WorldSnapshot> {
        return guarded(async () => {
          requireSession(this.context, 'GetSnapshot');
          return snapshot();
        });
      },

      Time(this: HubInvocationContext): Promise<number> {
        return guarded(async () => {
          requireSession(this.context, 'Time');
          return now();
        });
      },
    },

    onConnected(this: HubInvocationContext) {
      const info = this.context.user as CamConnectionInfo | undefined;
      if (info?.queryVersion !== undefined && info.queryVersion !== String(PROTOCOL_VERSION)) {
        metrics.reject('protocol-version');
        this.context.abort(`CAM protocol version mismatch: this hub speaks version ${PROTOCOL_VERSION}, the URL asked for v=${info.queryVersion}`);
      }
    },

    async onDisconnected(this: HubInvocationContext, error: Error | undefined, reason: CloseReason) {
      const connectionId = this.context.connectionId;
      fanout.dropConnection(connectionId);
      const session = peekSession(this.context);
      if (!session) return;
      metrics.disconnected(session.ownerKind);
      await store.deleteSession(connectionId);
      await ownership.connectionClosed(session, error === undefined, error?.message, reason.kind);
    },
  };
}
