import { readdir, readFile } from 'node:fs/promises';
import { join } from 'node:path';
import { parseScenario, ScenarioError } from '@cam/services/scenario';

// The server's scenarios: every .json/.yaml/.yml file of one folder, checked with the scenario
// loader, so the browser lists what it can start and why a file cannot be.

export interface CatalogEntry {
  file: string;
  name?: string;
  description?: string;
  /** Simulated seconds. */
  duration?: number;
  agents?: number;
  convoys?: number;
  /** Why the file cannot be started (line and field of each problem). */
  issues?: string[];
}

const SCENARIO_FILE = /^[\w.-]+\.(json|ya?ml)$/i;

export function isScenarioFileName(name: string): boolean {
  return SCENARIO_FILE.test(name) && !name.startsWith('.');
}

/** Parses scenario text; problems as the loader words them (`file:line:col: field.path: message`). */
export function checkScenario(text: string, file: string): { ok: true; entry: CatalogEntry } | { ok: false; issues: string[] } {
  try {
    const s = parseScenario(text, file);
    return { ok: true, entry: { file, name: s.name, ...(s.description ? { description: s.description } : {}), duration: s.duration, agents: s.agents.length, convoys: s.convoys.length } };
  } catch (error) {
    if (error instanceof ScenarioError) return { ok: false, issues: error.issues };
    return { ok: false, issues: [`${file}: ${(error as Error).message}`] };
  }
}

export async function listScenarios(dir: string): Promise<CatalogEntry[]> {
  let names: string[];
  try {
    names = (await readdir(dir)).filter(isScenarioFileName).sort();
  } catch {
    return [];
  }
  return Promise.all(
    names.map(async (file) => {
      const checked = checkScenario(await readFile(join(dir, file), 'utf8'), file);
      return checked.ok ? checked.entry : { file, issues: checked.issues };
    }),
  );
}
