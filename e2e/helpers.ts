import { test, type Browser, type BrowserContext, type Page } from '@playwright/test';
import type { CamAgentInfo } from '../apps/web/src/hook';
import { clearWorld } from './worker-world';

// Opening simulated users (one browser context each) and reading the world through window.__cam.

export interface Tab {
  context: BrowserContext;
  page: Page;
  ownerId: string;
}

export function hubUrl(): string {
  const url = process.env.CAM_E2E_URL;
  if (!url) throw new Error('CAM_E2E_URL is not set: run the specs through playwright.config.ts (global-setup starts the hub)');
  return url;
}

/** Polling interval for waits: rAF-based polling would follow the (slow, software) frame rate. */
export const POLL = { polling: 50 } as const;

/** Tabs in the specs draw at most 10 frames a second (query `maxFps`), so that several software-rendered tabs leave CPU to the hub. */
export async function openTab(browser: Browser, query = '?maxFps=10'): Promise<Tab> {
  await startFromEmptyWorld();
  const context = await browser.newContext();
  const page = await context.newPage();
  page.on('pageerror', (err) => console.error(`[page error] ${err.message}`));
  await page.goto(`${hubUrl()}/${query}`);
  // Generous: on a loaded machine software WebGL makes page start-up slow; the specs time what matters.
  await page.waitForFunction(() => window.__cam?.connected() === true, undefined, { ...POLL, timeout: 45_000 });
  const ownerId = await page.evaluate(() => window.__cam.ownerId());
  return { context, page, ownerId };
}

let clearedFor = '';

/** The first tab of each test clears what earlier tests left in the world (the worker keeps their agents alive). */
async function startFromEmptyWorld(): Promise<void> {
  const testId = test.info().testId;
  if (clearedFor === testId) return;
  clearedFor = testId;
  await clearWorld(hubUrl());
}

export function agents(page: Page): Promise<CamAgentInfo[]> {
  return page.evaluate(() => window.__cam.agents());
}

export async function agent(page: Page, id: string): Promise<CamAgentInfo | undefined> {
  return (await agents(page)).find((a) => a.id === id);
}

/** Resolves when every id is known to the page; returns how long that took, ms. */
export async function waitForAgents(page: Page, ids: string[], timeoutMs: number): Promise<number> {
  const t0 = Date.now();
  await page.waitForFunction((want) => {
    const have = new Set(window.__cam.agents().map((a) => a.id));
    return want.every((id) => have.has(id));
  }, ids, { ...POLL, timeout: timeoutMs });
  return Date.now() - t0;
}

export function distance(a: readonly number[], b: readonly number[]): number {
  return Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}
