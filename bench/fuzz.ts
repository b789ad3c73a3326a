// The fuzz campaign of apps/hub/test/adversarial at length: 100,000 frames over every CAM hub
// method against a hub in its own process, with the invariants of the CI run checked throughout.
//
//   node --import tsx bench/fuzz.ts            (or: npm run bench -- fuzz)
//   BENCH_FRAMES=100000 BENCH_SEEDS=10 to change the length (the frames are split over the seeds)
//
// Prints frames/s, answers, errors by kind, connections the hub closed, the canary's Time() round
// trip, the hub's RSS before and after, and every broken invariant with its seed (a seed that
// fails here is worth pinning in the CI test). Exits non-zero when an invariant broke.
import { counts, runCampaign, type CampaignReport } from '../apps/hub/test/adversarial/support/campaign';
import { startHubProcess } from './lib/hub-process';
import { median, quantile } from './lib/stats';

const FRAMES = Number(process.env.BENCH_FRAMES ?? 100_000);
const SEEDS = Math.max(1, Number(process.env.BENCH_SEEDS ?? 10));
const FIRST_SEED = 9_001;

const fmt = (x: number, d = 1) => (Number.isFinite(x) ? x.toFixed(d) : '-');

function add(into: Record<string, number>, from: Record<string, number>): void {
  for (const [k, v] of Object.entries(from)) into[k] = (into[k] ?? 0) + v;
}

async function main(): Promise<void> {
  const hub = await startHubProcess();
  const reports: CampaignReport[] = [];
  try {
    const rssBefore = hub.rssMb();
    const started = performance.now();
    const perSeed = Math.ceil(FRAMES / SEEDS);
    for (let i = 0; i < SEEDS; i++) {
      const seed = FIRST_SEED + i;
      const report = await runCampaign({ url: hub.url, seed, frames: Math.min(perSeed, FRAMES - i * perSeed), canaryBoundMs: 10_000 });
      reports.push(report);
      console.log(`seed ${seed}: ${report.frames} frames in ${fmt(report.durationMs / 1000)} s, ${report.answers}/${report.invocations} invocations answered, ${report.violations.length} violations; hub RSS ${fmt(hub.rssMb(), 0)} MB`);
      if (!hub.alive()) {
        console.log(`the hub EXITED during seed ${seed}`);
        break;
      }
    }
    const seconds = (performance.now() - started) / 1000;
    const sum = (f: (r: CampaignReport) => number) => reports.reduce((n, r) => n + f(r), 0);
    const frames = sum((r) => r.frames);
    const errors = counts();
    const closes = counts();
    const targets = counts();
    for (const r of reports) {
      add(errors, r.errorsByKind);
      add(closes, r.closesByReason);
      add(targets, r.callsByTarget);
    }
    const rtts = reports.flatMap((r) => r.canaryRoundTripsMs);
    console.log(`\n${frames} frames in ${fmt(seconds)} s: ${fmt(frames / seconds, 0)} frames/s`);
    console.log(`invocations ${sum((r) => r.invocations)}, answered ${sum((r) => r.answers)} (results ${sum((r) => r.results)}, errors ${sum((r) => r.answers - r.results)}); non-blocking sends ${sum((r) => r.sends)}`);
    console.log(`connections: ${sum((r) => r.connects)} opened, ${sum((r) => r.drops)} dropped abruptly by the fuzz, ${Object.values(closes).reduce((a, b) => a + b, 0)} closed by the hub`);
    console.log(`canary Time(): ${rtts.length} calls, p50 ${fmt(median(rtts), 2)} ms, p99 ${fmt(quantile(rtts, 0.99), 2)} ms, max ${fmt(Math.max(...rtts), 1)} ms`);
    console.log(`hub RSS: ${fmt(rssBefore, 0)} MB before, ${fmt(hub.rssMb(), 0)} MB after; hub ${hub.alive() ? 'running' : 'EXITED'}`);
    console.log('\nerrors by kind:');
    for (const [k, v] of Object.entries(errors).sort((a, b) => b[1] - a[1])) console.log(`  ${String(v).padStart(7)}  ${k}`);
    if (Object.keys(closes).length) {
      console.log('connections closed by the hub, by reason:');
      for (const [k, v] of Object.entries(closes).sort((a, b) => b[1] - a[1])) console.log(`  ${String(v).padStart(7)}  ${k}`);
    }
    console.log(`calls by target: ${Object.entries(targets).sort((a, b) => b[1] - a[1]).map(([k, v]) => `${JSON.stringify(k).slice(0, 30)} ${v}`).join(', ')}`);
    const violations = reports.flatMap((r) => r.violations);
    console.log(violations.length ? `\nBROKEN INVARIANTS (${violations.length}):\n  ${violations.join('\n  ')}` : '\nno invariant broken');
    if (violations.length || !hub.alive()) process.exitCode = 1;
  } finally {
    await hub.stop();
  }
}

await main();
