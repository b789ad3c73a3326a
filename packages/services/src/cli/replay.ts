import { access } from 'node:fs/promises';
import { replay } from '../replay/replay';
import { progressBar } from '../runner/progress';
import { CliError, defineCommand, number, untilSignal } from './command';
import { hubOption } from './hub';

// `cam replay`: a recording published into a hub as an owner of kind `replay`.

export const replayCommand = defineCommand({
  name: 'replay',
  summary: 'publish an MCAP recording into a hub as one owner of kind replay, paced by its log times',
  args: ['<recording.mcap>'],
  details: `Agents are announced under the replay's owner id and removed at the end (unless --keep). Commands are not
replayed (the recording flies the agents), nor SAR requests still 'announced'. Replay into a hub without live
services (CAM_SERVICES=0), or they react to the replayed zones and operations. SIGINT/SIGTERM stops it cleanly.`,
  options: {
    hub: { type: 'string', value: 'URL', help: "the hub's base URL or its /hub endpoint" },
    speed: { type: 'string', value: 'x', help: 'recording seconds per wall second, 0.01-10000 (default 1)' },
    from: { type: 'string', value: 's', help: "start this many seconds after the recording's first message (default 0)" },
    id: { type: 'string', value: 'ownerId', help: "the replay's owner id (default cam-replay-<pid>)" },
    keep: { type: 'boolean', help: 'leave the agents in the hub at the end' },
    quiet: { type: 'boolean', help: 'no progress bar and no closing line' },
  },
  async run(o, [path]) {
    const url = hubOption(o.hub);
    const speed = number('speed', o.speed, { min: 0.01, max: 10_000 }, 1);
    const from = number('from', o.from, { min: 0, max: 1e9 }, 0);
    await access(path).catch(() => {
      throw new CliError(`no such recording: ${path}`);
    });
    const bar = o.quiet ? null : progressBar(process.stderr, 'replay');
    const stats = await replay({
      url,
      path,
      speed,
      from,
      ownerId: o.id,
      keep: o.keep,
      stop: untilSignal(),
      onReady: ({ duration, agents }) => process.stderr.write(`cam replay: ${path} (${duration.toFixed(1)} s, ${agents} agents at ${from} s) into ${url} at ${speed}x\n`),
      onProgress: bar ? (t, d) => bar.update(t, d) : undefined,
      onWarning: (m) => process.stderr.write(`cam replay: refused: ${m}\n`),
    });
    bar?.done();
    if (!o.quiet) {
      const rate = stats.states / Math.max(stats.wallSeconds, 1e-9);
      process.stderr.write(`cam replay: ${stats.states} states of ${stats.agents} agents, ${stats.replayed.toFixed(1)} s in ${stats.wallSeconds.toFixed(2)} s wall (${rate.toFixed(0)} states/s)${stats.stopped ? ', stopped' : ''}\n`);
    }
    return 0;
  },
});
