import { userInfo } from 'node:os';
import { parseArgs } from 'node:util';
import { parseRoles } from '@cam/protocol';
import { hubKey } from '../auth/key-file';
import { mintToken, parseTtl } from '../auth/mint';

// `cam token --role R [--role R2] [--sub NAME] [--ttl 1h]`: prints a token signed with this machine's
// hub key (CAM_AUTH_SECRET, or the key file the hub uses), for programs that connect to the hub.

export const TOKEN_USAGE = `usage: cam token --role ROLE [--role ROLE ...] [--sub NAME] [--ttl 1h]
  Prints a bearer token for the hub on this machine, signed with its key (CAM_AUTH_SECRET, or the key
  file: CAM_AUTH_KEY_FILE, default $XDG_STATE_HOME/cam-sim/hub.key). Roles: viewer, pilot, operator,
  service, worker, bridge. --sub defaults to cli:<user>; --ttl (s, m, h, d) to 1h, at most 366d.
  Give it to a client as CAM_TOKEN, an Authorization: Bearer header, or ?access_token=.
`;

export async function tokenCommand(argv: string[]): Promise<number> {
  const { values, positionals } = parseArgs({
    args: argv,
    strict: true,
    allowPositionals: true,
    options: {
      role: { type: 'string', multiple: true },
      sub: { type: 'string' },
      ttl: { type: 'string', default: '1h' },
      help: { type: 'boolean', short: 'h' },
    },
  });
  if (values.help) {
    process.stdout.write(TOKEN_USAGE);
    return 0;
  }
  if (positionals.length > 0) throw new Error(`unexpected argument '${positionals[0]}'\n${TOKEN_USAGE}`);
  const names = (values.role ?? []).flatMap((r) => r.split(',')).map((r) => r.trim()).filter((r) => r !== '');
  if (names.length === 0) throw new Error(`give at least one --role\n${TOKEN_USAGE}`);
  const roles = parseRoles(names, '--role');
  const ttlSeconds = parseTtl(values.ttl);
  const key = hubKey();
  const token = await mintToken(key.key, { sub: values.sub ?? `cli:${userInfo().username}`, roles, ttlSeconds });
  if (key.created) process.stderr.write(`cam token: generated the hub key file ${key.source}\n`);
  process.stdout.write(`${token}\n`);
  return 0;
}
