import { runScenario } from '../runner/inprocess';
import { parseScenario } from '../scenario/load';

// One sweep worker process: takes runs over IPC (the scenario text with the run's seed and values set), runs
// each headless and sends the report back. Exits when the parent disconnects.

export interface RunRequest {
  index: number;
  name: string;
  text: string;
}
export type RunReply = { index: number; report: unknown } | { index: number; error: string };

process.on('message', (m: RunRequest) => {
  let reply: RunReply;
  try {
    reply = { index: m.index, report: runScenario(parseScenario(m.text, m.name)).report };
  } catch (err) {
    reply = { index: m.index, error: (err as Error).message };
  }
  process.send!(reply);
});
process.on('disconnect', () => process.exit(0));
