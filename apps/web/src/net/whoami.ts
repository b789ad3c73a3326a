import type { Role } from '@cam/protocol';

// Who the hub says this tab is: GET /whoami with the tab's token answers { sub, roles, anonymous }
// (401 with the reason for a refused token).

export interface WhoAmI {
  sub: string;
  roles: Role[];
  anonymous: boolean;
}

/** The /whoami address beside a hub URL such as http://host:8080/hub. */
export function whoamiUrl(hubUrl: string): string {
  const u = new URL(hubUrl, location.href);
  u.pathname = u.pathname.replace(/\/hub\/?$/, '') + '/whoami';
  u.search = '';
  return u.toString();
}

export async function fetchWhoAmI(hubUrl: string, token: string | undefined): Promise<WhoAmI> {
  const res = await fetch(whoamiUrl(hubUrl), { headers: token ? { Authorization: `Bearer ${token}` } : {}, cache: 'no-store' });
  if (!res.ok) throw new Error((await res.text()) || `HTTP ${res.status}`);
  const body = (await res.json()) as WhoAmI;
  if (typeof body.sub !== 'string' || !Array.isArray(body.roles)) throw new Error('unexpected /whoami answer');
  return body;
}
