import { timingSafeEqual } from 'node:crypto';
import type { NextFunction, Request, Response } from 'express';

// GET /metrics behind a static bearer token (CAM_METRICS_TOKEN), as Prometheus' bearer_token setting sends it.

export function metricsGuard(token: string): (req: Request, res: Response, next: NextFunction) => void {
  const expected = Buffer.from(token, 'utf8');
  return (req, res, next) => {
    const m = /^Bearer\s+(.+)$/i.exec(req.headers.authorization?.trim() ?? '');
    const given = m ? Buffer.from(m[1], 'utf8') : undefined;
    if (given && given.length === expected.length && timingSafeEqual(given, expected)) {
      next();
      return;
    }
    res.status(401).set('WWW-Authenticate', 'Bearer realm="metrics"').type('text/plain').send(
      given ? 'Unauthorized: wrong metrics token.' : 'Unauthorized: /metrics needs Authorization: Bearer <CAM_METRICS_TOKEN>.',
    );
  };
}
