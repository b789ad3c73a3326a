import type { ScenarioEntry, ScenarioRunInfo } from './scenarioApi';
import type { ScenarioPanel } from './scenarioPanel';

// The scenario members of window.__cam (see README.md).

export interface ScenarioHook {
  /** Starts a server scenario (`{ file }`) or an uploaded one (`{ name, text }`) live on the hub; resolves to the run; a bad file rejects with its problems, each with line and field. */
  startScenario(req: { file: string } | { name: string; text: string }): Promise<ScenarioRunInfo>;
  /** The server's scenarios, as the panel lists them. */
  scenarios(): Promise<ScenarioEntry[]>;
  /** Runs started on this hub and their status. */
  scenarioRuns(): Promise<ScenarioRunInfo[]>;
}

export function scenarioHook(panel: ScenarioPanel): ScenarioHook {
  return {
    startScenario: (req) => panel.start(req),
    scenarios: async () => {
      await panel.load();
      return panel.scenarioList();
    },
    scenarioRuns: async () => {
      await panel.refreshRuns();
      return panel.runs.map((r) => ({ ...r }));
    },
  };
}
