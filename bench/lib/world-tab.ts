// One headless Chromium tab of the built web app in a running world, measured from outside: frame
// intervals (requestAnimationFrame), the scene update and render call and publish-to-draw (the age of
// each state when a frame showing it reached the display: window.__cam.profile), and the
// main-thread time spent on hub messages. The latter is timed around the WebSocket's onmessage
// handler (installed before the app loads), which runs the SignalR parse, the frame decode and the
// store update in one synchronous call; __cam.stateFrames() gives the store-update part, so decoding
// is the difference. After that window, by default (BENCH_TAB_BASELINE=0 leaves it out), the same tab
// measures again with its level of detail off (window.__cam.lod(false): every live agent drawn with
// its full model, as the tab drew before it had one): the baseline, in the same world and run.
import { writeFileSync } from 'node:fs';
import { chromium, type Browser, type Page } from 'playwright-core';
import { CHROMIUM_ARGS } from '../../e2e/playwright.config';

export interface TabFigures {
  /** Frames drawn, per second, and the interval between drawn frames (p50, p99). */
  frames: number;
  fps: number;
  drawnP50Ms: number;
  drawnP99Ms: number;
  /** requestAnimationFrame intervals (the main thread's responsiveness; the loop draws on some of them only). */
  frameP50Ms: number;
  frameP99Ms: number;
  updateMedianMs: number;
  updateP95Ms: number;
  renderMedianMs: number;
  agentsDrawn: number;
  /** Of which live (a state in the last 3 s); the others are drawn as dimmed markers. */
  agentsLive: number;
  /** Of the live ones, drawn with their full model (the others with the far model). */
  agentsFull: number;
  /** Publish-to-draw: age (hub clock) of the states taken in, when the first frame showing them reached the display; and how many states. */
  drawAgeP50Ms: number;
  drawAgeP99Ms: number;
  drawAgeStates: number;
  /** Publish-to-receipt of the same states (the hub's and the socket's share). */
  receiptAgeP50Ms: number;
  receiptAgeP99Ms: number;
  /** Level of detail on while measured. */
  lod: boolean;
  /** Main-thread ms per second in the socket's message handler (parse + decode + store update). */
  messageMsPerSecond: number;
  /** Of which: applying decoded frames to the store. */
  applyMsPerSecond: number;
  /** The rest: SignalR parse and frame decoding, per second and per state. */
  decodeMsPerSecond: number;
  decodeNsPerState: number;
  statesPerSecond: number;
  framesPerSecond: number;
  /** Longest single message handler call in the window, and since the page loaded (the world snapshot included). */
  longestMessageMs: number;
  longestMessageSinceLoadMs: number;
  /** The same tab measured right after with its level of detail off (undefined when left out). */
  baseline?: TabFigures;
}

// Page scripts are plain text: a TypeScript function passed to the page would carry the bundler's
// helper calls (keepNames), which the page does not define.

/** Runs before the app: times every WebSocket onmessage handler the page installs. */
const TIME_SOCKET_HANDLERS = `(() => {
  const cost = { messages: 0, ms: 0, max: 0 };
  window.__camSocketCost = cost;
  const d = Object.getOwnPropertyDescriptor(WebSocket.prototype, 'onmessage');
  Object.defineProperty(WebSocket.prototype, 'onmessage', {
    configurable: true,
    get() { return d.get.call(this); },
    set(fn) {
      d.set.call(this, typeof fn !== 'function' ? fn : function (ev) {
        const t0 = performance.now();
        try { return fn.call(this, ev); } finally {
          const ms = performance.now() - t0;
          cost.messages++;
          cost.ms += ms;
          if (ms > cost.max) cost.max = ms;
        }
      });
    },
  });
})()`;

/** Measures for DURATION ms while the tab runs (frame intervals, __cam.profile, message handler time). */
const MEASURE = `(async (duration) => {
  const c0 = { ...window.__camSocketCost };
  const sinceLoad = window.__camSocketCost.max;
  window.__camSocketCost.max = 0;
  const f0 = window.__cam.stateFrames();
  const intervals = [];
  let last = performance.now();
  let on = true;
  const loop = (t) => { intervals.push(t - last); last = t; if (on) requestAnimationFrame(loop); };
  requestAnimationFrame(loop);
  const t0 = performance.now();
  const p = await window.__cam.profile(duration);
  on = false;
  const seconds = (performance.now() - t0) / 1000;
  const c1 = window.__camSocketCost;
  const f1 = window.__cam.stateFrames();
  intervals.shift();
  intervals.sort((a, b) => a - b);
  const q = (f) => (intervals.length ? intervals[Math.min(intervals.length - 1, Math.ceil(f * intervals.length) - 1)] : NaN);
  const messageMs = c1.ms - c0.ms;
  const applyMs = f1.applyMs - f0.applyMs;
  const states = f1.states - f0.states;
  return {
    frames: p.frames, fps: p.fps, drawnP50Ms: p.intervalP50Ms, drawnP99Ms: p.intervalP99Ms, frameP50Ms: q(0.5), frameP99Ms: q(0.99),
    updateMedianMs: p.updateMedianMs, updateP95Ms: p.updateP95Ms, renderMedianMs: p.renderMedianMs, agentsDrawn: p.agentsDrawn, agentsLive: p.agentsLive, agentsFull: p.agentsFull,
    drawAgeP50Ms: p.drawAgeP50Ms, drawAgeP99Ms: p.drawAgeP99Ms, drawAgeStates: p.drawAgeStates, receiptAgeP50Ms: p.receiptAgeP50Ms, receiptAgeP99Ms: p.receiptAgeP99Ms, lod: window.__cam.lod(),
    messageMsPerSecond: messageMs / seconds, applyMsPerSecond: applyMs / seconds,
    decodeMsPerSecond: (messageMs - applyMs) / seconds,
    decodeNsPerState: states > 0 ? ((messageMs - applyMs) * 1e6) / states : NaN,
    statesPerSecond: states / seconds, framesPerSecond: (f1.frames - f0.frames) / seconds, longestMessageMs: c1.max, longestMessageSinceLoadMs: Math.max(sinceLoad, c1.max),
  };
})`;

export class WorldTab {
  private constructor(
    private readonly browser: Browser,
    private readonly page: Page,
  ) {}

  /** Opens the app, waits (bounded) until it is connected, and points the camera at `target` from `eye`. */
  static async open(hubUrl: string, eye: [number, number, number], target: [number, number, number]): Promise<WorldTab> {
    const args = process.env.BENCH_TAB_GPU === '1' ? [...CHROMIUM_ARGS.filter((a) => a !== '--disable-gpu'), '--use-angle=swiftshader', '--ignore-gpu-blocklist'] : CHROMIUM_ARGS;
    const browser = await chromium.launch({ executablePath: process.env.CHROMIUM_PATH ?? '/usr/bin/chromium', args });
    try {
      const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
      const page = await context.newPage();
      await page.addInitScript({ content: TIME_SOCKET_HANDLERS });
      // BENCH_TAB_FLEET=full (or naive) draws with a baseline fleet (apps/web README, URL parameters).
      const fleet = process.env.BENCH_TAB_FLEET ? `&fleet=${encodeURIComponent(process.env.BENCH_TAB_FLEET)}` : '';
      // BENCH_TAB_QUERY=static=direct (say) adds URL parameters of the app (apps/web README), for a baseline run.
      const query = process.env.BENCH_TAB_QUERY ? `&${process.env.BENCH_TAB_QUERY}` : '';
      await page.goto(`${hubUrl}/?pixelRatio=0.5${fleet}${query}`, { timeout: 120_000 });
      await page.waitForFunction(() => window.__cam?.connected() === true, undefined, { polling: 100, timeout: 120_000 });
      await page.evaluate(`window.__cam.view(${JSON.stringify(eye)}, ${JSON.stringify(target)})`);
      return new WorldTab(browser, page);
    } catch (error) {
      await browser.close();
      throw error;
    }
  }

  /** Measures for `ms` as the tab runs (level of detail on). */
  async measure(ms: number): Promise<TabFigures> {
    // BENCH_TAB_PROFILE=FILE writes the page's main-thread CPU profile of the window there (.cpuprofile, for DevTools).
    const profilePath = process.env.BENCH_TAB_PROFILE;
    const cdp = profilePath ? await this.page.context().newCDPSession(this.page) : undefined;
    if (cdp) {
      await cdp.send('Profiler.enable');
      await cdp.send('Profiler.start');
    }
    // BENCH_TAB_TRACE=FILE writes a Chromium trace of the window there (main-thread tasks: layout, paint, GPU waits).
    const tracePath = process.env.BENCH_TAB_TRACE;
    if (tracePath) await this.browser.startTracing(this.page, { path: tracePath, categories: ['devtools.timeline', 'disabled-by-default-devtools.timeline', 'toplevel', 'gpu', 'cc', 'viz', 'blink'] });
    const figures = (await this.page.evaluate(`${MEASURE}(${Number(ms)})`)) as TabFigures;
    if (tracePath) await this.browser.stopTracing();
    if (cdp && profilePath) {
      const { profile } = await cdp.send('Profiler.stop');
      writeFileSync(profilePath, JSON.stringify(profile));
      await cdp.detach();
    }
    return figures;
  }

  /**
   * Measures for `ms` again with the level of detail off (every live agent with its full model), and
   * turns it back on; undefined when BENCH_TAB_BASELINE=0 or the tab has no level of detail. The
   * caller runs it after its own measured window: the full models take the machine's cores.
   */
  async measureBaseline(ms: number): Promise<TabFigures | undefined> {
    if (process.env.BENCH_TAB_BASELINE === '0' || !(await this.page.evaluate('typeof window.__cam.lod === "function" && window.__cam.lod()'))) return undefined;
    await this.page.evaluate('window.__cam.lod(false)');
    // Every live agent moves to its full model with the next frame; wait for it (bounded), then one more frame.
    await this.page.waitForFunction(() => window.__cam.stats().agentsFull === window.__cam.stats().agentsLive, undefined, { polling: 100, timeout: 30_000 });
    const frames = (await this.page.evaluate('window.__cam.stats().frames')) as number;
    await this.page.waitForFunction((f) => window.__cam.stats().frames > f, frames, { polling: 100, timeout: 30_000 });
    const baseline = (await this.page.evaluate(`${MEASURE}(${Number(ms)})`)) as TabFigures;
    await this.page.evaluate('window.__cam.lod(true)');
    return baseline;
  }

  async close(): Promise<void> {
    await this.browser.close();
  }
}
