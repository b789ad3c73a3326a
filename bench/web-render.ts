// Main-thread cost of drawing many agents in the web app, in headless Chromium (software WebGL).
// For 1,000 and 5,000 moving agents (synthetic remote agents fed at 10 Hz inside the tab, so no
// network noise), measures the scene update per frame (interpolation, instance matrices, colours,
// trails: timed with performance.now() around the update, not the GPU) and the frame rate, and
// compares with a naive baseline in the same run: one Mesh per agent, for 1,000. The world cases
// draw 10,000 agents of which 2,500 circle the ballpark in view and get states, the others are only
// announced (agents outside the tab's region): the fleet that rewrites only what changed against
// the one that rewrote every instance every frame (?fleet=full), in the same run; and the level of
// detail (live agents drawn small get a 12-vertex far model) against the same fleet with it off
// (?lod=off: every live agent with its full model), where the GPU (SwiftShader) sets the frame rate;
// and the static-layer cache (sky, terrain, city, ballpark, grid drawn once while the camera is still)
// against drawing everything every frame (?static=direct), with the frame rate, the interval between
// drawn frames and, in the cached tab, a frame timed alone with renderer.render and a 1-pixel
// readPixels (which waits for SwiftShader): cached, direct and cache rebuilt, in the same page.
// Run: node --import tsx bench/web-render.ts [--rounds 3] [--seconds 6] [--skip-build] [--only world|small] [--case TEXT]
import { spawnSync } from 'node:child_process';
import { cpus, loadavg } from 'node:os';
import { fileURLToPath } from 'node:url';
import { chromium, type Browser } from 'playwright-core';
import { CHROMIUM_ARGS } from '../e2e/playwright.config';
import { spawnReady } from './lib/child';
import { median } from './lib/stats';

const ROOT = fileURLToPath(new URL('..', import.meta.url));
const arg = (name: string, fallback: number): number => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? Number(process.argv[i + 1]) : fallback;
};
const ROUNDS = arg('rounds', 3);
const SECONDS = arg('seconds', 6);

const ONLY = process.argv.includes('--only') ? process.argv[process.argv.indexOf('--only') + 1] : undefined;

interface Case {
  label: string;
  fleet: 'instanced' | 'naive' | 'full';
  agents: number;
  /** Of which fed with states (default all); the others are announced only. */
  live?: number;
  /** Level of detail off (?lod=off): every live agent drawn with its full model. */
  lodOff?: boolean;
  /** Static-layer cache off (?static=direct): the static stage drawn every frame. */
  staticDirect?: boolean;
  /** The cache put back with a blit instead of the full-screen triangle (?static=blit). */
  staticBlit?: boolean;
  group: 'small' | 'world';
}
const ALL_CASES: Case[] = [
  { label: 'instanced 1000', fleet: 'instanced', agents: 1000, group: 'small' },
  { label: 'naive 1000 (Mesh per agent)', fleet: 'naive', agents: 1000, group: 'small' },
  { label: 'instanced 5000', fleet: 'instanced', agents: 5000, group: 'small' },
  { label: 'world 10000/2500 live: changes', fleet: 'instanced', agents: 10_000, live: 2_500, group: 'world' },
  { label: 'world 10000/2500 live: full', fleet: 'full', agents: 10_000, live: 2_500, group: 'world' },
  { label: 'world 10000/2500 live: lod off', fleet: 'instanced', agents: 10_000, live: 2_500, lodOff: true, group: 'world' },
  { label: 'world 10000/2500 live: static direct', fleet: 'instanced', agents: 10_000, live: 2_500, staticDirect: true, group: 'world' },
  { label: 'world 10000/2500 live: cache, blit', fleet: 'instanced', agents: 10_000, live: 2_500, staticBlit: true, group: 'world' },
];
// --case TEXT keeps the cases whose label contains TEXT (several --case flags: any of them).
const PICK = process.argv.flatMap((a, i) => (a === '--case' ? [process.argv[i + 1]] : []));
const CASES = ALL_CASES.filter((c) => (!ONLY || c.group === ONLY) && (PICK.length === 0 || PICK.some((p) => c.label.includes(p))));
if (CASES.length === 0) throw new Error(`--only: must be 'world' or 'small', got '${ONLY}'; --case: must name part of a case's label`);

// In-page code as text: the bench's TypeScript loader would wrap named functions in a helper the page lacks.
/** Counts, for MS ms, the drawn frames and those that drew the static layer from its cache; resolves to their share. */
const COUNT_CACHED = `new Promise((resolve) => {
  let seen = window.__cam.staticCache().frames, frames = 0, cached = 0;
  const end = performance.now() + MS;
  requestAnimationFrame(function step() {
    const st = window.__cam.staticCache();
    if (st.frames !== seen) { seen = st.frames; frames++; if (st.path !== 'direct') cached++; }
    if (performance.now() < end) requestAnimationFrame(step);
    else resolve(frames ? cached / frames : 0);
  });
})`;
/** One frame drawn alone (render + 1-pixel readPixels) each way, interleaved 5 times so that drifting load hits all alike; medians. */
const TIME_DRAWS = `(() => {
  const med = (v) => [...v].sort((a, b) => a - b)[v.length >> 1];
  window.__cam.timeDraw(2, 'direct');
  window.__cam.timeDraw(2, 'cached');
  const s = { cached: [], direct: [], rebuilt: [] };
  for (let i = 0; i < 5; i++) for (const path of ['direct', 'cached', 'rebuilt']) s[path].push(...window.__cam.timeDraw(1, path));
  return { cached: med(s.cached), direct: med(s.direct), rebuilt: med(s.rebuilt) };
})()`;

interface Sample {
  /** Scene update called back to back (no drawing in between): robust even when frames are slow. */
  isolatedMedianMs: number;
  updateMedianMs: number;
  updateP95Ms: number;
  renderMedianMs: number;
  fps: number;
  drawCalls: number;
  agentsDrawn: number;
  agentsLive: number;
  agentsFull: number;
  frames: number;
  intervalP50Ms: number;
  intervalP99Ms: number;
  /** Frames that drew the static layer from its cache (or rebuilt it), of the profiled ones. */
  cachedShare: number;
  /** ms of one frame drawn alone with a 1-pixel readPixels (medians), in the cached tab only. */
  draw?: { cached: number; direct: number; rebuilt: number };
  /** Where a cached frame's drawing time goes (timeParts), in the cached tab only. */
  parts?: { all: number; withoutTrails: number; withoutFleet: number; staticOnly: number };
  /** How the cache is put back: blitFramebuffer or the full-screen triangle. */
  copy: string;
}

async function measure(browser: Browser, url: string, c: Case): Promise<Sample> {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await context.newPage();
  await page.goto(`${url}/?pixelRatio=0.5${c.fleet !== 'instanced' ? `&fleet=${c.fleet}` : ''}${c.lodOff ? '&lod=off' : ''}${c.staticDirect ? '&static=direct' : ''}${c.staticBlit ? '&static=blit' : ''}`);
  // Connected first: the hub's world snapshot would otherwise arrive after the synthetic agents.
  await page.waitForFunction(() => window.__cam?.connected() === true, undefined, { polling: 50, timeout: 60_000 });
  await page.evaluate(([n, live]) => {
    window.__cam.injectRemote(n, { live });
    window.__cam.view([-1400, -1600, 1300], [0, 0, 100]);
  }, [c.agents, c.live ?? c.agents]);
  const live = c.fleet === 'instanced' ? (c.live ?? c.agents) : c.agents; // the baselines count every agent as live
  // Agents without states turn stale 3 s after their announcement, at the first frame after that
  // (frames can be seconds apart on a loaded machine with software WebGL).
  await page.waitForFunction((n) => window.__cam.stats().agentsLive === n, live, { polling: 200, timeout: 60_000 });
  await page.evaluate(() => window.__cam.profile(2_000)); // warm-up: shaders, buffers, JIT
  // How the profiled frames drew the static layer (the camera stands still: from the cache, unless off).
  const counted = page.evaluate<number>(COUNT_CACHED.replace('MS', String(SECONDS * 1000)));
  const s = await page.evaluate((ms) => window.__cam.profile(ms), SECONDS * 1000);
  const cachedShare = await counted;
  const copy = await page.evaluate(() => window.__cam.staticCache().copy);
  const isolated = await page.evaluate(() => window.__cam.timeUpdates(30));
  let draw: Sample['draw'];
  let parts: Sample['parts'];
  if (c.group === 'world' && !c.staticDirect && !c.lodOff && c.fleet === 'instanced') {
    draw = await page.evaluate<{ cached: number; direct: number; rebuilt: number }>(TIME_DRAWS);
    parts = await page.evaluate(() => window.__cam.timeParts(15));
  }
  if (process.env.BENCH_DEBUG) console.log(c.label, s);
  await context.close();
  if (s.agentsDrawn !== c.agents) throw new Error(`${c.label}: ${s.agentsDrawn} agents drawn, expected ${c.agents}`);
  if (s.agentsLive !== live) throw new Error(`${c.label}: ${s.agentsLive} agents live, expected ${live}`);
  return { ...s, isolatedMedianMs: median(isolated), cachedShare, draw, parts, copy };
}

async function main(): Promise<void> {
  if (!process.argv.includes('--skip-build')) {
    const build = spawnSync('npm', ['run', 'build', '-w', '@cam/web'], { cwd: ROOT, stdio: 'ignore' });
    if (build.status !== 0) throw new Error('building the web app failed');
  }
  const hub = await spawnReady(process.execPath, ['--import', 'tsx', 'apps/hub/src/main.ts'], {
    cwd: ROOT,
    env: { ...process.env, PORT: '0', HOST: '127.0.0.1' },
    ready: /CAM hub listening on (\S+)/,
    timeoutMs: 30_000,
    name: 'hub',
  });
  const browser = await chromium.launch({ executablePath: process.env.CHROMIUM_PATH ?? '/usr/bin/chromium', args: CHROMIUM_ARGS });
  const results = new Map<string, Sample[]>(CASES.map((c) => [c.label, []]));
  try {
    // Interleaved rounds, so that drifting machine load hits every case alike.
    for (let r = 0; r < ROUNDS; r++) {
      for (const c of CASES) results.get(c.label)!.push(await measure(browser, hub.value, c));
    }
  } finally {
    await browser.close();
    await hub.stop();
  }

  const summary = CASES.map((c) => {
    const s = results.get(c.label)!;
    return {
      case: c.label,
      agents: c.agents,
      isolatedMedianMs: median(s.map((x) => x.isolatedMedianMs)),
      updateMedianMs: median(s.map((x) => x.updateMedianMs)),
      updateP95Ms: median(s.map((x) => x.updateP95Ms)),
      renderMedianMs: median(s.map((x) => x.renderMedianMs)),
      fps: median(s.map((x) => x.fps)),
      drawCalls: median(s.map((x) => x.drawCalls)),
      live: c.live ?? c.agents,
      full: median(s.map((x) => x.agentsFull)),
      frames: s.reduce((a, x) => a + x.frames, 0),
      intervalP50Ms: median(s.map((x) => x.intervalP50Ms)),
      intervalP99Ms: median(s.map((x) => x.intervalP99Ms)),
      cachedShare: median(s.map((x) => x.cachedShare)),
      parts: s[0].parts ? { all: median(s.map((x) => x.parts!.all)), withoutTrails: median(s.map((x) => x.parts!.withoutTrails)), withoutFleet: median(s.map((x) => x.parts!.withoutFleet)), staticOnly: median(s.map((x) => x.parts!.staticOnly)) } : undefined,
      draw: s[0].draw ? { cached: median(s.map((x) => x.draw!.cached)), direct: median(s.map((x) => x.draw!.direct)), rebuilt: median(s.map((x) => x.draw!.rebuilt)) } : undefined,
    };
  });
  console.log(`web-render: headless Chromium, software WebGL, 1280x800 at pixel ratio 0.5; ${ROUNDS} rounds of ${SECONDS} s; medians over rounds`);
  console.log('update ms: the scene update per frame (poses, instance buffers, trails, world matrices); "isolated" = 300 updates');
  console.log('back to back (30 batches of 10), "in loop" = during real frames; render ms = main-thread time of renderer.render()');
  console.log(`load average ${loadavg().map((l) => l.toFixed(1)).join(' ')} on ${cpus().length} cores (at the end of the run)`);
  console.log('interval: ms between drawn frames (p50, p99); cached: share of frames drawing the static layer from its cache');
  console.log('case                                   agents   live   full  isolated ms  in-loop ms  in-loop p95  render ms  fps    interval p50/p99  cached  draw calls  frames');
  for (const s of summary) {
    console.log(
      `${s.case.padEnd(38)}${String(s.agents).padStart(7)}  ${String(s.live).padStart(5)}  ${String(s.full).padStart(5)}  ${s.isolatedMedianMs.toFixed(3).padStart(11)}  ${s.updateMedianMs.toFixed(3).padStart(10)}  ${s.updateP95Ms.toFixed(3).padStart(11)}  ${s.renderMedianMs.toFixed(3).padStart(9)}  ${s.fps.toFixed(1).padStart(5)}  ${`${s.intervalP50Ms.toFixed(0)}/${s.intervalP99Ms.toFixed(0)}`.padStart(16)}  ${`${(s.cachedShare * 100).toFixed(0)}%`.padStart(6)}  ${String(s.drawCalls).padStart(10)}  ${String(s.frames).padStart(6)}`,
    );
  }
  const row = (label: string) => summary.find((x) => x.case === label);
  const [inst1k, naive1k, inst5k] = [row('instanced 1000'), row('naive 1000 (Mesh per agent)'), row('instanced 5000')];
  if (inst1k && naive1k && inst5k) {
    console.log(`ratio naive/instanced at 1000: update ${(naive1k.isolatedMedianMs / inst1k.isolatedMedianMs).toFixed(2)}x slower (isolated), ${(naive1k.updateMedianMs / inst1k.updateMedianMs).toFixed(2)}x (in loop); render call ${(naive1k.renderMedianMs / inst1k.renderMedianMs).toFixed(2)}x; fps ${(inst1k.fps / naive1k.fps).toFixed(2)}x in favour of instanced; draw calls ${naive1k.drawCalls} vs ${inst1k.drawCalls}`);
    console.log(`ratio instanced 5000/1000: update ${(inst5k.isolatedMedianMs / inst1k.isolatedMedianMs).toFixed(2)}x (isolated) for 5x the agents`);
  }
  const [changes, full] = [row('world 10000/2500 live: changes'), row('world 10000/2500 live: full')];
  if (changes && full) {
    console.log(
      `world of 10000, 2500 live: the full rewrite takes ${(full.isolatedMedianMs / changes.isolatedMedianMs).toFixed(2)}x the update of the changes-only fleet (isolated, ` +
        `${full.isolatedMedianMs.toFixed(3)} vs ${changes.isolatedMedianMs.toFixed(3)} ms), ${(full.updateMedianMs / changes.updateMedianMs).toFixed(2)}x in the loop ` +
        `(${full.updateMedianMs.toFixed(3)} vs ${changes.updateMedianMs.toFixed(3)} ms); render call ${(full.renderMedianMs / changes.renderMedianMs).toFixed(2)}x`,
    );
  }
  const lodOff = row('world 10000/2500 live: lod off');
  if (changes && lodOff) {
    console.log(
      `world of 10000, 2500 live: level of detail ${changes.fps.toFixed(2)} fps (${changes.full} full models) against ${lodOff.fps.toFixed(2)} fps with it off (${lodOff.full}): ` +
        `${(changes.fps / lodOff.fps).toFixed(2)}x; update ${changes.isolatedMedianMs.toFixed(3)} vs ${lodOff.isolatedMedianMs.toFixed(3)} ms (isolated)`,
    );
  }
  const direct = row('world 10000/2500 live: static direct');
  const blit = row('world 10000/2500 live: cache, blit');
  if (changes && direct) {
    console.log(
      `world of 10000, 2500 live, still camera: static-layer cache ${changes.fps.toFixed(2)} fps, frames ${changes.intervalP50Ms.toFixed(0)} ms apart (p99 ${changes.intervalP99Ms.toFixed(0)}) ` +
        `against ${direct.fps.toFixed(2)} fps, ${direct.intervalP50Ms.toFixed(0)} ms (p99 ${direct.intervalP99Ms.toFixed(0)}) drawn directly (?static=direct): ${(changes.fps / direct.fps).toFixed(2)}x the frame rate`,
    );
  }
  if (blit && direct) {
    console.log(`the same with the cache put back by a blit: ${blit.fps.toFixed(2)} fps, frames ${blit.intervalP50Ms.toFixed(0)} ms apart (p99 ${blit.intervalP99Ms.toFixed(0)}): ${(blit.fps / direct.fps).toFixed(2)}x direct`);
  }
  for (const r of [changes, blit]) {
    if (!r?.draw) continue;
    const d = r.draw;
    console.log(
      `one frame alone (renderer.render + 1-pixel readPixels, same page, medians of 5; cache put back with ${results.get(r.case)![0].copy}): cached ${d.cached.toFixed(1)} ms, direct ${d.direct.toFixed(1)} ms ` +
        `(${(d.direct / d.cached).toFixed(2)}x), rebuilding the cache ${d.rebuilt.toFixed(1)} ms (${(d.rebuilt / d.direct).toFixed(2)}x direct: the first still frame after a move)`,
    );
  }
  if (changes?.parts) {
    const p = changes.parts;
    console.log(
      `where a cached frame's drawing goes (each form drawn alone 15 times, interleaved, medians): all ${p.all.toFixed(1)} ms = trails ${(p.all - p.withoutTrails).toFixed(1)} ` +
        `(of the nearest agents) + fleet ${(p.withoutTrails - p.withoutFleet).toFixed(1)} + other overlays ${(p.withoutFleet - p.staticOnly).toFixed(1)} + static layer put back ${p.staticOnly.toFixed(1)}`,
    );
  }
}

main().catch((err: unknown) => {
  console.error(err);
  process.exit(1);
});
