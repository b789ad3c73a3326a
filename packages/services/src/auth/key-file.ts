import { randomBytes } from 'node:crypto';
import { chmodSync, linkSync, mkdirSync, readFileSync, statSync, unlinkSync, writeFileSync } from 'node:fs';
import { homedir } from 'node:os';
import path from 'node:path';

// The hub key: the HS256 secret that signs the tokens the hub mints (for its own workers and
// services, and `cam token`) and verifies them. CAM_AUTH_SECRET gives it; otherwise it is 32 random
// bytes generated on first use into a key file outside the repository (mode 0600), so tokens stay
// valid across restarts. The hub and `cam token` on one machine find the same file.

export const MIN_SECRET_LENGTH = 32;

export interface HubKey {
  /** The HMAC key bytes. */
  key: Uint8Array;
  /** Where it came from: 'CAM_AUTH_SECRET' or the key file's path. */
  source: string;
  /** True when this call generated the key file. */
  created: boolean;
}

type Env = Readonly<Record<string, string | undefined>>;

/** CAM_AUTH_KEY_FILE, else $XDG_STATE_HOME/cam-sim/hub.key, else ~/.local/state/cam-sim/hub.key. */
export function keyFilePath(env: Env = process.env): string {
  if (env.CAM_AUTH_KEY_FILE) return path.resolve(env.CAM_AUTH_KEY_FILE);
  const state = env.XDG_STATE_HOME && path.isAbsolute(env.XDG_STATE_HOME) ? env.XDG_STATE_HOME : path.join(homedir(), '.local', 'state');
  return path.join(state, 'cam-sim', 'hub.key');
}

/** Reads the key file, or creates it (mode 0600, its folder 0700) when there is none. */
export function loadOrCreateKeyFile(file: string): HubKey {
  try {
    return { key: readKeyFile(file), source: file, created: false };
  } catch (error) {
    if ((error as NodeJS.ErrnoException).code !== 'ENOENT') throw error;
  }
  mkdirSync(path.dirname(file), { recursive: true, mode: 0o700 });
  // Written whole into a temporary file, then linked into place: when two processes start at once,
  // one link wins and the other reads the winner's key; nobody ever reads a half-written file.
  const tmp = `${file}.${process.pid}.${randomBytes(4).toString('hex')}.tmp`;
  writeFileSync(tmp, `${Buffer.from(randomBytes(32)).toString('base64url')}\n`, { flag: 'wx', mode: 0o600 });
  chmodSync(tmp, 0o600); // the umask may have narrowed the mode; never wider than 0600
  let created = true;
  try {
    linkSync(tmp, file);
  } catch (error) {
    if ((error as NodeJS.ErrnoException).code !== 'EEXIST') throw error;
    created = false;
  } finally {
    unlinkSync(tmp);
  }
  return { key: readKeyFile(file), source: file, created };
}

function readKeyFile(file: string): Uint8Array {
  const text = readFileSync(file, 'utf8').trim();
  const mode = statSync(file).mode & 0o777;
  if (process.platform !== 'win32' && (mode & 0o077) !== 0) {
    throw new Error(`hub key file ${file} is readable by others (mode ${mode.toString(8).padStart(4, '0')}); run chmod 600 on it`);
  }
  const key = Buffer.from(text, 'base64url');
  if (key.length < MIN_SECRET_LENGTH) throw new Error(`hub key file ${file} holds ${key.length} bytes; it needs at least ${MIN_SECRET_LENGTH} (delete it to have a new one generated)`);
  return key;
}

/** The hub key from CAM_AUTH_SECRET (at least 32 characters) or the key file. */
export function hubKey(env: Env = process.env): HubKey {
  const secret = env.CAM_AUTH_SECRET;
  if (secret !== undefined && secret !== '') {
    if (secret.length < MIN_SECRET_LENGTH) {
      throw new RangeError(`CAM_AUTH_SECRET must be at least ${MIN_SECRET_LENGTH} characters, got ${secret.length}`);
    }
    return { key: new TextEncoder().encode(secret), source: 'CAM_AUTH_SECRET', created: false };
  }
  return loadOrCreateKeyFile(keyFilePath(env));
}
