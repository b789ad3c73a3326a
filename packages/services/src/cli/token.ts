import { userInfo } from 'node:os';
import { parseRoles } from '@cam/protocol';
import { hubKey } from '../auth/key-file';
import { mintToken, parseTtl } from '../auth/mint';
import { CliError, defineCommand } from './command';

// `cam token --role R [--role R2] [--sub NAME] [--ttl 1h]`: prints a token signed with this machine's
// hub key (CAM_AUTH_SECRET, or the key file the hub uses), for programs that connect to the hub.

export const token = defineCommand({
  name: 'token',
  summary: 'print a bearer token for the hub on this machine, signed with its key',
  options: {
    role: { type: 'string', value: 'ROLE', multiple: true, help: 'viewer, pilot, operator, service, worker or bridge (at least one; a comma list works too)' },
    sub: { type: 'string', value: 'NAME', help: 'the principal (default cli:<user>)' },
    ttl: { type: 'string', value: 'TIME', help: 'lifetime in s, m, h or d (default 1h, at most 366d)' },
  },
  details: `Signed with CAM_AUTH_SECRET, or the key file (CAM_AUTH_KEY_FILE, default
$XDG_STATE_HOME/cam-sim/hub.key). Give it to a client as CAM_TOKEN, an Authorization: Bearer
header, or ?access_token=.
`,
  async run(o) {
    const names = o.role.flatMap((r) => r.split(',')).map((r) => r.trim()).filter((r) => r !== '');
    if (names.length === 0) throw new CliError('give at least one --role (viewer, pilot, operator, service, worker, bridge)');
    let roles;
    let ttlSeconds;
    try {
      roles = parseRoles(names, '--role');
      ttlSeconds = parseTtl(o.ttl ?? '1h');
    } catch (err) {
      throw new CliError((err as Error).message);
    }
    const key = hubKey();
    const minted = await mintToken(key.key, { sub: o.sub ?? `cli:${userInfo().username}`, roles, ttlSeconds });
    if (key.created) process.stderr.write(`cam token: generated the hub key file ${key.source}\n`);
    process.stdout.write(`${minted}\n`);
    return 0;
  },
});
