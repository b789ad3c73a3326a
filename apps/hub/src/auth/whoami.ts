import type { Request, Response } from 'express';
import { applyCors, bearerToken } from '../signalr/http';
import type { Authenticate } from './authenticate';
import type { OriginCheck } from './origins';

// GET /whoami: the principal the hub would give a connection presenting this request's token (the
// Authorization header or ?access_token=): 200 { sub, roles, anonymous }, or 401 with the reason.

export function whoami(authenticate: Authenticate, isOriginAllowed: OriginCheck): (req: Request, res: Response) => Promise<void> {
  return async (req, res) => {
    applyCors(req, res, isOriginAllowed);
    res.set('Cache-Control', 'no-store');
    const url = new URL(req.originalUrl, 'http://localhost');
    try {
      const p = await authenticate(bearerToken(req, url.searchParams));
      res.json({ sub: p.sub, roles: p.roles, anonymous: p.anonymous });
    } catch (error) {
      res.status(401).type('text/plain').send(`Unauthorized: ${(error as Error).message}`);
    }
  };
}
