import { ROLES, type HubMethodName, type OwnerKind, type Role } from '@cam/protocol';
import { CamError } from './errors';

// Who may call what: one table, checked for every call before its handler runs (inbound.ts), and
// rendered into docs/security.md (a test keeps the two equal). A method missing from the table does
// not compile. The table says which roles may call a method at all; the finer rules it names in
// `scope` (whose agents, whose zones) are checked by the handler, which knows the records.

export interface MethodPermission {
  /** Roles of which the caller needs at least one. */
  readonly roles: readonly Role[];
  /** What else the hub checks for this method, in one sentence (shown in docs/security.md). */
  readonly scope?: string;
}

const EVERYONE: readonly Role[] = ROLES;
const OWNERS: readonly Role[] = ['pilot', 'service', 'worker', 'bridge'];

export const PERMISSIONS: { readonly [M in HubMethodName]: MethodPermission } = {
  Hello: { roles: EVERYONE, scope: "ownerKind 'service', 'worker' and 'bridge' need that role; a known ownerId needs its ownerToken" },
  Subscribe: { roles: EVERYONE },
  Unsubscribe: { roles: EVERYONE },
  GetSnapshot: { roles: EVERYONE },
  Time: { roles: EVERYONE },
  UpdateRegion: { roles: EVERYONE, scope: "the caller's own state subscription" },
  Announce: { roles: OWNERS, scope: "the caller's own ownerId and ownerKind only" },
  PublishState: { roles: OWNERS, scope: "agents the caller's connection holds" },
  PublishStates: { roles: OWNERS, scope: "agents the caller's connection holds" },
  ReleaseAgents: { roles: OWNERS, scope: "agents the caller's connection holds" },
  RemoveAgent: { roles: [...OWNERS, 'operator'], scope: "its own agents; reason 'operator' (any agent) needs operator" },
  SendCommand: { roles: ['pilot', 'operator', 'service'], scope: 'pilot: agents it owns; operator and service: any agent' },
  PublishNoFlyZone: { roles: ['operator', 'service'], scope: "replacing or lifting a service's zone needs that service or operator; a service may take over others' zones" },
  PublishSarOperation: { roles: ['operator', 'service'], scope: "updating or ending a service's operation needs that service or operator; a service may take over others' operations, and another service's while it is only announced" },
  PublishConvoyPlan: { roles: ['operator', 'service'] },
  PublishConflictAdvisory: { roles: ['operator', 'service'], scope: 'relayed to subscribers, never stored' },
  PublishVertiport: { roles: ['operator', 'service'], scope: 'relayed to subscribers, never stored (the vertiport service publishes each vertiport again every few seconds)' },
  RequestVertiportSlot: { roles: ['pilot', 'operator', 'service', 'worker'], scope: 'pilot and worker: agents they own; relayed to subscribers (the vertiport service), never stored' },
  PublishVertiportSlot: { roles: ['operator', 'service'], scope: 'relayed to subscribers, never stored' },
  AcquireLease: { roles: ['service'], scope: "held under the caller's ownerId; another holder's lease only once it expired" },
  ReleaseLease: { roles: ['service'], scope: "only a lease the caller's ownerId holds" },
};

/** The role an ownerKind needs in Hello (tabs and external programs need none beyond Hello's). */
export const OWNER_KIND_ROLE: { readonly [K in OwnerKind]: Role | undefined } = {
  tab: undefined,
  external: undefined,
  replay: undefined,
  service: 'service',
  worker: 'worker',
  bridge: 'bridge',
};

export function has(roles: readonly Role[], role: Role): boolean {
  return roles.includes(role);
}

/** `<method>: needs role R (you have: ...)`, the one wording of every refusal for a missing role. */
export function forbidden(method: string, needed: readonly Role[], roles: readonly Role[], what?: string): CamError {
  const need = needed.length === 1 ? `role ${needed[0]}` : `one of the roles ${needed.join(', ')}`;
  const you = roles.length === 0 ? 'none' : roles.join(', ');
  return new CamError('forbidden', `${method}: ${what ? `${what} ` : ''}needs ${need} (you have: ${you})`);
}

/** Refuses the call unless the caller holds one of the method's roles. */
export function checkMethod(method: HubMethodName, roles: readonly Role[]): void {
  const allowed = PERMISSIONS[method].roles;
  if (!allowed.some((role) => roles.includes(role))) throw forbidden(method, allowed, roles);
}

/** Refuses a Hello whose ownerKind needs a role the caller lacks. */
export function checkOwnerKind(ownerKind: OwnerKind, roles: readonly Role[]): void {
  const role = OWNER_KIND_ROLE[ownerKind];
  if (role && !roles.includes(role)) throw forbidden('Hello', [role], roles, `ownerKind: '${ownerKind}'`);
}

/** The table as the markdown docs/security.md shows it. */
export function permissionTableMarkdown(): string {
  const lines = ['| method | roles | also checked |', '| --- | --- | --- |'];
  for (const [method, permission] of Object.entries(PERMISSIONS) as [HubMethodName, MethodPermission][]) {
    const roles = permission.roles.length === ROLES.length ? 'any role' : permission.roles.join(', ');
    lines.push(`| \`${method}\` | ${roles} | ${permission.scope ?? ''} |`);
  }
  return lines.join('\n');
}
