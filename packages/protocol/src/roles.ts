import { z } from 'zod';

// The roles a principal may hold. A connection's roles come from its token's `roles` claim, or from
// CAM_ANON_ROLES when it presents none. docs/security.md says what each one is for.

export const ROLES = ['viewer', 'pilot', 'operator', 'service', 'worker', 'bridge'] as const;

/** One role name. */
export const Role = z.enum(ROLES).meta({
  id: 'Role',
  description:
    'viewer: subscribe only; pilot: own and command agents; operator: zones, SAR operations, convoy plans, remove any agent; ' +
    'service, worker, bridge: Hello with that ownerKind',
});
export type Role = z.infer<typeof Role>;

export const isRole = (name: unknown): name is Role => typeof name === 'string' && (ROLES as readonly string[]).includes(name);

/**
 * Parses a list of role names (a token's claim, a comma list from the environment). Duplicates are
 * dropped; unknown names are refused in one error that names them all and the known ones.
 */
export function parseRoles(names: readonly unknown[], what = 'roles'): Role[] {
  const unknown = names.filter((n) => !isRole(n));
  if (unknown.length > 0) {
    const shown = unknown.map((n) => (typeof n === 'string' ? `'${n}'` : JSON.stringify(n) ?? String(n))).join(', ');
    throw new RangeError(`${what}: unknown role${unknown.length > 1 ? 's' : ''} ${shown}; known roles are ${ROLES.join(', ')}`);
  }
  return [...new Set(names as Role[])];
}
