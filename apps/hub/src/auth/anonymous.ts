import { parseRoles, type Role } from '@cam/protocol';

// Roles of connections that present no token (CAM_ANON_ROLES). `none` refuses them; unset, a hub on
// loopback only trusts its local users as pilots and operators, a hub on other interfaces as pilots.

/** True for hosts that only this machine can reach. Unset or empty means all interfaces. */
export function isLoopbackHost(host: string | undefined): boolean {
  if (!host) return false;
  const h = host.replace(/^\[|\]$/g, '').toLowerCase();
  return h === 'localhost' || h === '::1' || /^127(\.\d{1,3}){3}$/.test(h) || h === '::ffff:127.0.0.1';
}

export function defaultAnonymousRoles(host: string | undefined): Role[] {
  return isLoopbackHost(host) ? ['pilot', 'operator'] : ['pilot'];
}

/** CAM_ANON_ROLES: a comma list of roles, or `none` (null: anonymous connections are refused). */
export function parseAnonymousRoles(raw: string | undefined, host: string | undefined): Role[] | null {
  if (raw === undefined || raw.trim() === '') return defaultAnonymousRoles(host);
  if (raw.trim().toLowerCase() === 'none') return null;
  const names = raw.split(',').map((s) => s.trim()).filter((s) => s !== '');
  return parseRoles(names, 'CAM_ANON_ROLES');
}
