import { PROTOCOL_VERSION } from '@cam/protocol';
import { runScenario, type RunOptions, type RunResult } from '../runner/inprocess';
import type { Scenario } from '../scenario/schema';
import { McapRecorder, secondsToNs, type RecorderStats } from './recorder';

// `cam run SCENARIO --record F.mcap`: the headless run with every message it publishes recorded, log time =
// simulation time (t = 0 at the start of the run). The scenario and the report go in as attachments, the run's
// facts as metadata.

export interface RecordedRun extends RunResult {
  stats: RecorderStats;
}

export async function recordRun(scenario: Scenario, path: string, options: RunOptions = {}): Promise<RecordedRun> {
  const recorder = await McapRecorder.create(path);
  try {
    recorder.metadata('cam.run', {
      mode: 'headless',
      timeBase: 'simulation seconds since the start of the run',
      scenario: scenario.name,
      seed: String(scenario.seed),
      duration: String(scenario.duration),
      dt: String(scenario.dt),
      origin: JSON.stringify(scenario.world.origin),
      protocolVersion: String(PROTOCOL_VERSION),
    });
    recorder.attach('scenario.json', 'application/json', JSON.stringify(scenario, null, 2), 0n);
    const result = runScenario(scenario, {
      ...options,
      onPublish: (message, t) => {
        recorder.add(message.topic, message.value, secondsToNs(t));
        options.onPublish?.(message, t);
      },
    });
    recorder.attach('report.json', 'application/json', `${JSON.stringify(result.report, null, 2)}\n`, secondsToNs(result.report.simulated));
    await recorder.close();
    return { ...result, stats: recorder.stats };
  } catch (err) {
    await recorder.close().catch(() => undefined);
    throw err;
  }
}
