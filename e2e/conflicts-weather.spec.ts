import { execFileSync, spawn, type ChildProcess } from 'node:child_process';
import { readFileSync, writeFileSync } from 'node:fs';
import { createServer } from 'node:net';
import { fileURLToPath } from 'node:url';
import { expect, test } from '@playwright/test';
import { POLL } from './helpers';

// Conflicts and weather in the browser. A hub of its own (started with a gusty CAM_WIND, no workers),
// the conflict service (`cam conflicts`) and the weather service (`cam weather`, one hazard cell
// drifting south) as separate processes. A tab spawns two quadrotors on crossing routes: the tab draws
// the service's advisory (a line between the two, coloured by time to conflict, and a row in the
// conflicts panel), the cell as a volume that moves, and the wind as arrows. One screenshot is kept.

const ROOT = fileURLToPath(new URL('..', import.meta.url));
const CAM = 'packages/services/bin/cam.mjs';
const WIND = { steady: [5, -2, 0], gusts: { amplitude: 1, seed: 5 } };

interface Proc {
  name: string;
  child: ChildProcess;
  output: string[];
  exited: Promise<number | string | null>;
}

function start(name: string, args: string[], env: NodeJS.ProcessEnv = {}): Proc {
  const child = spawn(process.execPath, args, { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, ...env } });
  const output: string[] = [];
  const keep = (d: Buffer) => {
    for (const line of d.toString().split('\n')) if (line.trim()) output.push(line);
    if (output.length > 200) output.splice(0, output.length - 200);
  };
  child.stdout?.on('data', keep);
  child.stderr?.on('data', keep);
  const exited = new Promise<number | string | null>((resolve) => child.once('exit', (code, signal) => resolve(code ?? signal)));
  return { name, child, output, exited };
}

/** A service token signed with this machine's hub key (the hub under test reads the same key): the services say Hello as services. */
function serviceToken(): string {
  return execFileSync(process.execPath, [CAM, 'token', '--role', 'service', '--sub', 'e2e-services', '--ttl', '1h'], { cwd: ROOT }).toString().trim();
}

/** Resolves when a line of the process matches; fails with its output when it exits first or after `ms`. */
async function line(p: Proc, pattern: RegExp, ms: number): Promise<void> {
  const deadline = Date.now() + ms;
  while (!p.output.some((l) => pattern.test(l))) {
    if (p.child.exitCode !== null) throw new Error(`${p.name} exited (${p.child.exitCode}) before ${pattern}:\n${p.output.slice(-20).join('\n')}`);
    if (Date.now() > deadline) throw new Error(`${p.name}: no line matching ${pattern} within ${ms} ms:\n${p.output.slice(-20).join('\n')}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}

async function stop(p: Proc | undefined): Promise<void> {
  if (!p || p.child.exitCode !== null || p.child.signalCode !== null) return;
  p.child.kill('SIGTERM');
  const timer = setTimeout(() => p.child.kill('SIGKILL'), 5_000);
  await p.exited;
  clearTimeout(timer);
}

function freePort(): Promise<number> {
  return new Promise((resolve, reject) => {
    const server = createServer();
    server.once('error', reject);
    server.listen(0, '127.0.0.1', () => {
      const address = server.address();
      const port = typeof address === 'object' && address ? address.port : 0;
      server.close(() => resolve(port));
    });
  });
}

test('the tab draws the conflict advisory between two crossing drones, a moving hazard cell and the wind', async ({ browser }, testInfo) => {
  test.setTimeout(120_000);
  const port = await freePort();
  const url = `http://127.0.0.1:${port}`;
  // The storm-cell scenario's cell, appearing at once 600 m north of the crossing and drifting south.
  const scenario = JSON.parse(readFileSync(`${ROOT}/scenarios/storm-cell.json`, 'utf8')) as { weather: { cells: Record<string, unknown>[] } };
  scenario.weather.cells = [{ ...scenario.weather.cells[0], center: [0, 600, 0], start: 0, lifetime: 600 }];
  const scenarioFile = testInfo.outputPath('cell.json');
  writeFileSync(scenarioFile, JSON.stringify(scenario));

  let hub: Proc | undefined;
  let conflicts: Proc | undefined;
  let weather: Proc | undefined;
  let context: Awaited<ReturnType<typeof browser.newContext>> | undefined;
  try {
    hub = start('hub', ['--import', 'tsx', 'apps/hub/src/main.ts'], { PORT: String(port), HOST: '127.0.0.1', CAM_WORKERS: '0', CAM_SERVICES: '0', CAM_WIND: JSON.stringify(WIND) });
    await line(hub, /CAM hub listening/, 30_000);
    const token = { CAM_TOKEN: serviceToken() };
    conflicts = start('cam conflicts', [CAM, 'conflicts', '--hub', url, '--rpz', '30', '--hpz', '10', '--lookahead', '40', '--period', '0.5', '--id', 'e2e-conflicts'], token);
    weather = start('cam weather', [CAM, 'weather', '--hub', url, '--scenario', scenarioFile, '--id', 'e2e-weather'], token);
    await Promise.all([line(conflicts, /cam conflicts: ready on/, 45_000), line(weather, /cam weather: ready on/, 45_000)]);

    context = await browser.newContext();
    const page = await context.newPage();
    page.on('pageerror', (err) => console.error(`[page error] ${err.message}`));
    await page.goto(`${url}/?maxFps=10`);
    await page.waitForFunction(() => window.__cam?.connected() === true, undefined, { ...POLL, timeout: 45_000 });
    // Looking north over the crossing: the pair, the cell coming south and the wind arrows in view.
    await page.evaluate(() => window.__cam.view([-500, -900, 600], [0, 50, 80]));

    // Two quadrotors 300 m from the crossing at the origin, flying at it at 12 m/s: a conflict in ~25 s.
    const ids = await page.evaluate(async () => {
      const west = await window.__cam.spawn({ type: 'quadrotor', position: [-300, 0, 80], name: 'West' });
      const south = await window.__cam.spawn({ type: 'quadrotor', position: [0, -300, 80], name: 'South' });
      await window.__cam.command(west, { kind: 'waypoints', waypoints: [[300, 0, 80]], speed: 12 });
      await window.__cam.command(south, { kind: 'waypoints', waypoints: [[0, 300, 80]], speed: 12 });
      return [west, south].sort();
    });

    // The advisory reaches the tab through the hub and is drawn as a line between the two.
    await page.waitForFunction(
      ([a, b]) => window.__cam.drawn().conflictLines.some((l) => l.a === a && l.b === b),
      ids,
      { ...POLL, timeout: 30_000 },
    );
    // One picture while the line is drawn: the pair's line, the cell and its closed sweep, the wind arrows.
    const shot = testInfo.outputPath('conflicts-weather.png');
    await page.screenshot({ path: shot });
    await testInfo.attach('conflicts-weather', { path: shot, contentType: 'image/png' });
    const advisory = await page.evaluate(() => window.__cam.conflicts());
    expect(advisory?.issuedBy).toBe('e2e-conflicts');
    const pair = advisory!.conflicts.find((c) => c.a === ids[0] && c.b === ids[1]);
    expect(pair).toBeDefined();
    expect(pair!.dcpa).toBeLessThan(30);
    const drawnLine = (await page.evaluate(() => window.__cam.drawn().conflictLines))[0];
    // coloured by its time to conflict: the band it falls in
    const band = drawnLine.tin < 0.001 ? '#ff2d55' : drawnLine.tin < 10 ? '#ff7a1a' : drawnLine.tin < 20 ? '#ffd21a' : '#7fd35b';
    expect(drawnLine.color).toBe(band);
    await expect(page.getByTestId('conflict-row').first()).toContainText(/West – South|South – West/);

    // The hazard cell: drawn as a volume that moves south with the cell.
    await page.waitForFunction(() => window.__cam.drawn().cells.some((c) => c.zoneId === 'hazard-storm-1'), undefined, { ...POLL, timeout: 30_000 });
    const first = (await page.evaluate(() => window.__cam.drawn().cells.find((c) => c.zoneId === 'hazard-storm-1')))!;
    expect(first.radius).toBe(300);
    expect(Math.abs(first.center[0])).toBeLessThan(5);
    await page.waitForFunction((y0) => (window.__cam.drawn().cells.find((c) => c.zoneId === 'hazard-storm-1')?.center[1] ?? y0) < y0 - 8, first.center[1], { ...POLL, timeout: 15_000 });
    expect(await page.evaluate(() => window.__cam.zones().find((z) => z.id === 'hazard-storm-1')?.cell?.radius)).toBe(300);

    // The wind: the world's field, as arrows.
    expect(await page.evaluate(() => window.__cam.drawn().windArrows)).toBeGreaterThan(0);

  } finally {
    await context?.close();
    await Promise.all([stop(conflicts), stop(weather)]);
    await stop(hub);
  }
});
