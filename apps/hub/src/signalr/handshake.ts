// The handshake: the client's first record is `{"protocol":"json"|"messagepack","version":N}` + 0x1E,
// always JSON-framed, in a text or a binary frame. The server answers `{}` or `{"error":"..."}`.
import { RECORD_SEPARATOR, tooLarge } from './framing';
import type { HubProtocolCodec, TransferFormat } from './protocols/protocol';
import { MAX_JSON_DEPTH, nestsDeeperThan } from './protocols/json';

export type HandshakeResult =
  | { kind: 'incomplete' }
  | { kind: 'ok'; protocol: HubProtocolCodec; version: number; rest: Buffer }
  | { kind: 'error'; error: string };

export const HANDSHAKE_OK = Buffer.from('{}\x1e');

export function handshakeError(error: string): Buffer {
  return Buffer.from(JSON.stringify({ error }) + '\x1e');
}

/**
 * Parses a handshake request from the bytes buffered so far. `supportedFormats` is what the transport
 * can carry (Server-Sent Events carry text only).
 */
export function parseHandshake(
  data: Buffer,
  protocols: ReadonlyMap<string, HubProtocolCodec>,
  supportedFormats: readonly TransferFormat[],
  maxSize: number,
): HandshakeResult {
  const end = data.indexOf(RECORD_SEPARATOR);
  if (end < 0) {
    if (data.length > maxSize) return { kind: 'error', error: tooLarge(data.length, maxSize).message };
    return { kind: 'incomplete' };
  }
  if (nestsDeeperThan(data.subarray(0, end), MAX_JSON_DEPTH)) {
    return { kind: 'error', error: `Invalid handshake request: nested deeper than ${MAX_JSON_DEPTH} levels (MAX_JSON_DEPTH).` };
  }
  let request: unknown;
  try {
    request = JSON.parse(data.subarray(0, end).toString('utf8'));
  } catch (e) {
    return { kind: 'error', error: `Invalid handshake request: ${(e as Error).message}` };
  }
  if (typeof request !== 'object' || request === null || Array.isArray(request)) {
    return { kind: 'error', error: 'Invalid handshake request: expected a JSON object.' };
  }
  const { protocol: name, version } = request as { protocol?: unknown; version?: unknown };
  if (typeof name !== 'string') {
    return { kind: 'error', error: "Invalid handshake request: 'protocol' must be a string." };
  }
  if (typeof version !== 'number' || !Number.isInteger(version) || version < 0) {
    return { kind: 'error', error: "Invalid handshake request: 'version' must be a non-negative integer." };
  }
  const protocol = protocols.get(name);
  if (!protocol) {
    return { kind: 'error', error: `The protocol '${name}' is not supported.` };
  }
  if (version > protocol.maxVersion) {
    return {
      kind: 'error',
      error: `The server does not support version ${version} of the '${name}' protocol (highest: ${protocol.maxVersion}).`,
    };
  }
  if (!supportedFormats.includes(protocol.transferFormat)) {
    return {
      kind: 'error',
      error: `Cannot use the '${name}' protocol on the current transport. The transport does not support '${protocol.transferFormat}' transfer format.`,
    };
  }
  return { kind: 'ok', protocol, version, rest: data.subarray(end + 1) };
}
