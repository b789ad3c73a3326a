import { recordHub } from '../record/live';
import { defineCommand, number, required, untilSignal } from './command';
import { hubOption } from './hub';

// `cam record`: a live hub into an MCAP file, until SIGINT/SIGTERM (or --duration).

export const record = defineCommand({
  name: 'record',
  summary: 'record every topic of a live hub into an MCAP file until SIGINT/SIGTERM or --duration',
  details: `Log time is hub time at receipt. The world at the start (agents, zones, convoys, operations) is recorded
first. Prints "cam record: recording <url> to <file>" on stderr once subscribed; on a signal it writes the
summary and footer and exits 0 with a complete file.`,
  options: {
    hub: { type: 'string', value: 'URL', help: "the hub's base URL or its /hub endpoint" },
    out: { type: 'string', value: 'FILE.mcap', help: 'the recording to write' },
    duration: { type: 'string', value: 's', help: 'stop after this many seconds, 1-604800 (default: until a signal)' },
    quiet: { type: 'boolean', help: 'no closing line on stderr' },
  },
  async run(o) {
    const url = hubOption(o.hub);
    const path = required('out', o.out, 'FILE.mcap');
    const seconds = o.duration === undefined ? undefined : number('duration', o.duration, { min: 1, max: 7 * 86_400 });
    const signal = untilSignal();
    const until = seconds === undefined ? signal : Promise.race([signal, new Promise((r) => setTimeout(r, seconds * 1000).unref())]);
    const stats = await recordHub({
      url,
      path,
      until,
      onReady: (agents) => process.stderr.write(`cam record: recording ${url} to ${path} (${agents} agents in the world)\n`),
    });
    if (!o.quiet) process.stderr.write(`cam record: ${stats.messages} messages in ${path} (${Object.entries(stats.perTopic).map(([t, n]) => `${t} ${n}`).join(', ')})\n`);
    return 0;
  },
});
