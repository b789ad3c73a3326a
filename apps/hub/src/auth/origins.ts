import type { IncomingMessage } from 'node:http';

// Which browser origins may use the hub (CORS and WebSocket upgrades). Requests without an Origin
// header (Node, Java, Python and .NET clients, curl) are not cross-origin requests and always pass.

export type OriginCheck = (origin: string, req: IncomingMessage) => boolean;

/** CAM_ALLOWED_ORIGINS: a comma list of origins (scheme://host[:port]); `*` allows any origin. */
export function parseAllowedOrigins(raw: string | undefined): string[] | undefined {
  if (raw === undefined || raw.trim() === '') return undefined;
  return raw.split(',').map((s) => s.trim()).filter((s) => s !== '').map((s) => {
    if (s === '*') return s;
    let url: URL;
    try {
      url = new URL(s);
    } catch {
      throw new RangeError(`CAM_ALLOWED_ORIGINS: '${s}' is not an origin (scheme://host[:port])`);
    }
    if (url.origin === 'null' || url.pathname !== '/' || url.search || url.hash) {
      throw new RangeError(`CAM_ALLOWED_ORIGINS: '${s}' is not an origin (scheme://host[:port], no path)`);
    }
    return url.origin;
  });
}

/** The origin a request was addressed to, as a browser on the same page would send it. */
function ownOrigin(req: IncomingMessage): string | undefined {
  const host = req.headers.host;
  if (!host) return undefined;
  const secure = (req.socket as { encrypted?: boolean }).encrypted === true;
  try {
    return new URL(`${secure ? 'https' : 'http'}://${host}`).origin;
  } catch {
    return undefined;
  }
}

/**
 * The allow-list: the given origins when CAM_ALLOWED_ORIGINS is set; otherwise http://localhost:<port>,
 * http://127.0.0.1:<port>, http://[::1]:<port> and, when the hub listens beyond loopback, its own
 * origin (the Host the request came to). A loopback-only hub never trusts the Host header: a page
 * whose name was rebound to 127.0.0.1 sends its own name there, and would pass as "same origin".
 */
export function originPolicy(allowed: readonly string[] | undefined, port: () => number, loopbackOnly: boolean): OriginCheck {
  if (allowed) {
    const set = new Set(allowed);
    return (origin) => set.has('*') || set.has(origin);
  }
  return (origin, req) => {
    const p = port();
    if (origin === `http://localhost:${p}` || origin === `http://127.0.0.1:${p}` || origin === `http://[::1]:${p}`) return true;
    return !loopbackOnly && origin === ownOrigin(req);
  };
}
