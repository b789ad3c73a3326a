import { expect, test } from '@playwright/test';
import { agent, openTab, POLL } from './helpers';

// The canvas really draws: a WebGL2 context renders the scene, and the pixels where an agent is
// drawn change when it is selected (its highlight colour), which proves that it is drawn there.
// One screenshot is kept as an artefact of the run.

async function framesPass(page: import('@playwright/test').Page, n: number): Promise<void> {
  const start = await page.evaluate(() => window.__cam.stats().frames);
  await page.waitForFunction(([s, k]) => window.__cam.stats().frames >= s + k, [start, n] as const, { ...POLL, timeout: 20_000 });
}

/** Pixels of a square around (x, y) of the WebGL canvas, read back through a 2-D canvas. */
async function region(page: import('@playwright/test').Page, x: number, y: number, half: number): Promise<number[]> {
  return page.evaluate(
    ([cx, cy, h]) => {
      const gl = document.getElementById('view') as HTMLCanvasElement;
      const scale = gl.width / gl.clientWidth;
      const c = document.createElement('canvas');
      c.width = 2 * h;
      c.height = 2 * h;
      const ctx = c.getContext('2d')!;
      ctx.drawImage(gl, (cx - h) * scale, (cy - h) * scale, 2 * h * scale, 2 * h * scale, 0, 0, 2 * h, 2 * h);
      return [...ctx.getImageData(0, 0, 2 * h, 2 * h).data];
    },
    [x, y, half] as const,
  );
}

test('the canvas draws the airspace and the agents in it', async ({ browser }, testInfo) => {
  const tab = await openTab(browser, '');
  const { page } = tab;

  const context = await page.evaluate(() => {
    const canvas = document.getElementById('view') as HTMLCanvasElement;
    const gl = canvas.getContext('webgl2');
    return gl ? { width: gl.drawingBufferWidth, height: gl.drawingBufferHeight, version: String(gl.getParameter(gl.VERSION)) } : null;
  });
  expect(context, 'a WebGL2 context on the canvas').not.toBeNull();
  expect(context!.width).toBeGreaterThan(100);
  expect(context!.version).toContain('WebGL 2');

  const vtol = await page.evaluate(() => window.__cam.spawn({ type: 'vtol', position: [0, -160, 140] }));
  const quads = await page.evaluate(async () => Promise.all([[30, -170, 130], [-30, -150, 135], [10, -130, 150]].map((p) => window.__cam.spawn({ type: 'quadrotor', position: p as [number, number, number] }))));
  expect((await agent(page, vtol))?.mode).toBe('hold');

  // Look at the VTOL from 80 m away.
  await page.evaluate(() => window.__cam.view([-55, -225, 175], [0, -160, 140]));
  await framesPass(page, 3);
  const stats = await page.evaluate(() => window.__cam.stats());
  expect(stats.agentsDrawn).toBeGreaterThanOrEqual(4);
  // Each vehicle type is one instanced draw call, so draw calls do not grow with the agents.
  expect(stats.drawCalls).toBeLessThan(60);

  const at = await page.evaluate((id) => window.__cam.screenPosition(id), vtol);
  expect(at, 'the VTOL is on screen').toBeDefined();
  const [x, y] = at!;
  const before = await region(page, x, y, 30);
  // Non-uniform pixels where the agent is: many distinct colours (body, rotors, sky behind).
  const colours = new Set<number>();
  for (let i = 0; i < before.length; i += 4) colours.add(((before[i] >> 3) << 10) | ((before[i + 1] >> 3) << 5) | (before[i + 2] >> 3));
  expect(colours.size).toBeGreaterThan(8);

  await page.evaluate((id) => window.__cam.select([id]), vtol);
  await framesPass(page, 3);
  const after = await region(page, x, y, 30);
  let changed = 0;
  for (let i = 0; i < before.length; i += 4) {
    if (Math.abs(before[i] - after[i]) + Math.abs(before[i + 1] - after[i + 1]) + Math.abs(before[i + 2] - after[i + 2]) > 40) changed++;
  }
  expect(changed, 'pixels recoloured by the selection highlight').toBeGreaterThan(30);

  // The whole scene, with the agents and the selection label, as an artefact.
  await page.evaluate(() => window.__cam.view([-420, -760, 420], [0, -100, 60]));
  await framesPass(page, 2);
  const shot = testInfo.outputPath('airspace.png');
  await page.screenshot({ path: shot });
  await testInfo.attach('airspace', { path: shot, contentType: 'image/png' });
  expect(quads).toHaveLength(3);
  await tab.context.close();
});
