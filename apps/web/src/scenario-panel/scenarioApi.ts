import { currentToken } from '../net/token';

// The hub's scenario endpoints (see apps/hub/src/scenarios/routes.ts), with this tab's token.

export interface ScenarioEntry {
  file: string;
  name?: string;
  description?: string;
  duration?: number;
  agents?: number;
  convoys?: number;
  issues?: string[];
}

export interface ScenarioRunInfo {
  id: string;
  file: string;
  name: string;
  source: 'catalog' | 'upload';
  status: 'running' | 'finished' | 'failed' | 'stopped';
  ownerId: string;
  startedAt: number;
  endedAt?: number;
  duration: number;
  exitCode?: number | null;
  error?: string;
}

/** A refused start: the hub's message and each problem with its line and field. */
export class ScenarioStartError extends Error {
  constructor(message: string, readonly issues: string[]) {
    super(issues.length > 0 ? `${message}:\n  ${issues.join('\n  ')}` : message);
    this.name = 'ScenarioStartError';
  }
}

/** /api/scenarios… beside a hub URL such as http://host:8080/hub. */
export function apiUrl(hubUrl: string, path: string): string {
  const u = new URL(hubUrl, location.href);
  u.pathname = u.pathname.replace(/\/hub\/?$/, '') + path;
  u.search = '';
  return u.toString();
}

function headers(json = false): Record<string, string> {
  const token = currentToken();
  return { ...(token ? { Authorization: `Bearer ${token}` } : {}), ...(json ? { 'Content-Type': 'application/json' } : {}) };
}

async function read<T>(res: Response): Promise<T> {
  const body = (await res.json().catch(() => ({ error: `HTTP ${res.status}`, issues: [] }))) as T & { error?: string; issues?: string[] };
  if (!res.ok) throw new ScenarioStartError(body.error ?? `HTTP ${res.status}`, body.issues ?? []);
  return body;
}

export async function fetchScenarios(hubUrl: string): Promise<ScenarioEntry[]> {
  return (await read<{ scenarios: ScenarioEntry[] }>(await fetch(apiUrl(hubUrl, '/api/scenarios'), { headers: headers(), cache: 'no-store' }))).scenarios;
}

export async function fetchRuns(hubUrl: string): Promise<ScenarioRunInfo[]> {
  return (await read<{ runs: ScenarioRunInfo[] }>(await fetch(apiUrl(hubUrl, '/api/scenarios/runs'), { headers: headers(), cache: 'no-store' }))).runs;
}

/** Starts a server scenario (`{ file }`) or an uploaded one (`{ name, text }`); resolves to the run. */
export async function startScenario(hubUrl: string, req: { file: string } | { name: string; text: string }): Promise<ScenarioRunInfo> {
  const res = await fetch(apiUrl(hubUrl, '/api/scenarios/runs'), { method: 'POST', headers: headers(true), body: JSON.stringify(req) });
  return (await read<{ run: ScenarioRunInfo }>(res)).run;
}
