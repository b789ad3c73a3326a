import express, { type Request, type Response } from 'express';
import { hasRole, type Authenticate, type OriginCheck } from '../auth/index';
import { applyCors, bearerToken } from '../signalr/http';
import { listScenarios } from './catalog';
import { ScenarioRefused, type ScenarioRuns } from './runs';

// HTTP for scenarios from the browser (the same token as the hub connection, Authorization header
// or ?access_token=):
//   GET  /api/scenarios         the server's scenarios folder, checked: any principal
//   GET  /api/scenarios/runs    runs started here and their status: any principal
//   POST /api/scenarios/runs    { file } or { name, text }: starts one live; the operator role
// A refused start answers { error, issues } (issues: `file:line:col: field: problem`).

export function scenarioRoutes(options: { dir: string; runs: ScenarioRuns; authenticate: Authenticate; isOriginAllowed: OriginCheck }): express.Router {
  const router = express.Router();
  const who = async (req: Request, res: Response) => {
    applyCors(req, res, options.isOriginAllowed);
    res.set('Cache-Control', 'no-store');
    try {
      return await options.authenticate(bearerToken(req, new URL(req.originalUrl, 'http://localhost').searchParams));
    } catch (error) {
      res.status(401).json({ error: `Unauthorized: ${(error as Error).message}`, issues: [] });
      return undefined;
    }
  };
  router.get('/api/scenarios', async (req, res) => {
    if (!(await who(req, res))) return;
    res.json({ scenarios: await listScenarios(options.dir) });
  });
  router.get('/api/scenarios/runs', async (req, res) => {
    if (!(await who(req, res))) return;
    res.json({ runs: options.runs.list() });
  });
  router.post('/api/scenarios/runs', express.json({ limit: '2mb' }), async (req, res) => {
    const principal = await who(req, res);
    if (!principal) return;
    if (!hasRole(principal, 'operator')) {
      res.status(403).json({ error: `starting a scenario needs the operator role; this connection has ${principal.roles.join(', ') || 'no roles'}`, issues: [] });
      return;
    }
    const body = req.body as Record<string, unknown> | undefined;
    if (!body || typeof body !== 'object' || (typeof body.file !== 'string' && typeof body.text !== 'string')) {
      res.status(400).json({ error: 'body: must be JSON { file } (a scenario of the server) or { name, text } (an uploaded file)', issues: [] });
      return;
    }
    try {
      const run = await options.runs.start(typeof body.file === 'string' ? { file: body.file } : { name: String(body.name ?? ''), text: body.text as string });
      res.status(201).json({ run });
    } catch (error) {
      if (error instanceof ScenarioRefused) res.status(error.status).json({ error: error.message, issues: error.issues });
      else res.status(500).json({ error: (error as Error).message, issues: [] });
    }
  });
  return router;
}
