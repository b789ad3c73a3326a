import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { HUB_METHOD_NAMES, PROTOCOL_VERSION, ROLES, type HubMethodName, type Role } from '@cam/protocol';
import { PERMISSIONS, checkMethod, permissionTableMarkdown } from '../../src/cam/permissions';
import { CamTestHub } from '../cam/unit/support/cam-hub';

// The permission table: the doc shows it as the code has it, and the hub applies it to every method
// (over the in-memory pair, with a principal per connection from an authenticate hook).

const DOC = fileURLToPath(new URL('../../../../docs/security.md', import.meta.url));

describe('permission table', () => {
  it('docs/security.md shows the table of the code', () => {
    const doc = readFileSync(DOC, 'utf8');
    const shown = /<!-- permissions:begin -->\n([\s\S]*?)\n<!-- permissions:end -->/.exec(doc)?.[1];
    expect(shown, 'regenerate with permissionTableMarkdown()').toBe(permissionTableMarkdown());
  });

  it('has an entry for every hub method, and a viewer may only watch', () => {
    expect(Object.keys(PERMISSIONS).sort()).toEqual([...HUB_METHOD_NAMES].sort());
    const viewer = HUB_METHOD_NAMES.filter((m) => PERMISSIONS[m].roles.includes('viewer'));
    expect(viewer.sort()).toEqual(['GetSnapshot', 'Hello', 'Subscribe', 'Time', 'Unsubscribe', 'UpdateRegion']);
    expect(() => checkMethod('PublishNoFlyZone', ['pilot'])).toThrow('PublishNoFlyZone: needs one of the roles operator, service (you have: pilot)');
    expect(() => checkMethod('Announce', [])).toThrow('Announce: needs one of the roles pilot, service, worker, bridge (you have: none)');
  });

  it('the hub refuses each method to every role the table leaves out, before the argument is looked at', async () => {
    const hub = CamTestHub.create({
      hubOptions: {
        authenticate: (token) => ({ sub: `user-${token}`, roles: token ? [token as Role] : [], anonymous: false }),
      },
    });
    try {
      for (const role of ROLES) {
        const ownerKind = role === 'service' || role === 'worker' || role === 'bridge' ? role : 'external';
        const c = await hub.connect(`owner-${role}`, ownerKind, { request: { headers: { authorization: `Bearer ${role}` }, query: { v: String(PROTOCOL_VERSION) } } });
        for (const method of HUB_METHOD_NAMES) {
          if (method === 'Hello' || PERMISSIONS[method].roles.includes(role)) continue;
          // A malformed argument: the role check comes first, so the refusal is about the role.
          const call = c.call(method as Exclude<HubMethodName, 'Hello' | 'GetSnapshot' | 'Time'>, {} as never);
          await expect(call, `${role} ${method}`).rejects.toThrow(`${method}: needs`);
        }
      }
    } finally {
      await hub.close();
    }
  });
});
