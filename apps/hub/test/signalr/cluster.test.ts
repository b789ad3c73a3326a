// `cam cluster --hubs 2` as a user runs it: Redis, two hub processes and the HAProxy front come up;
// /healthz answers through the front; two official-client connections through the front complete
// negotiate and the WebSocket (sticky: the transport reaches the hub that negotiated, or the
// connection would fail) and land on different hubs (balanced: each hub's own /metrics counts one).
// Cross-process traffic between them is the backplane's and the CAM fan-out's (backplane.test.ts
// and the CAM tests); this file tests the front.
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { CamClient } from '@cam/client';
import { afterAll, beforeAll, expect, it } from 'vitest';
import { cam, waitForOutput, type CamProcess } from '../services/cam-process';
import { until } from './helpers';

let proc: CamProcess;
let state: string;
let front: string;
let hubPorts: number[];

beforeAll(async () => {
  state = mkdtempSync(path.join(tmpdir(), 'cam-cluster-'));
  // Lean: no embedded worker or services (the first hub would run them).
  process.env.CAM_WORKERS = '0';
  process.env.CAM_SERVICES = '0';
  proc = cam(['cluster', '--hubs', '2', '--port', '0', '--state', state, '--quiet']);
  await waitForOutput(proc.stderr, /cam cluster: ready on (\S+) \(2 hubs on ports (\d+), (\d+);/, proc.child, 90_000);
  const m = /cam cluster: ready on (\S+) \(2 hubs on ports (\d+), (\d+);/.exec(proc.stderr())!;
  front = m[1];
  hubPorts = [Number(m[2]), Number(m[3])];
}, 120_000);

afterAll(async () => {
  if (proc && proc.child.exitCode === null) {
    proc.child.kill('SIGINT');
    await proc.exited;
  }
  if (state) rmSync(state, { recursive: true, force: true });
}, 30_000);

async function tabsOn(port: number): Promise<number> {
  const text = await (await fetch(`http://127.0.0.1:${port}/metrics`)).text();
  const line = text.split('\n').find((l) => l.startsWith('cam_connections{owner_kind="tab"}'));
  return line ? Number(line.split(' ').pop()) : 0;
}

it('answers /healthz through the front, routes negotiate and WebSocket to one hub, and balances two clients over both', async () => {
  const health = await fetch(`${front}/healthz`);
  expect(health.status).toBe(200);
  expect(await health.json()).toEqual({ status: 'ok' });
  expect(health.headers.get('set-cookie')).toMatch(/^CAMHUB=hub[12];/);

  const clients = [
    await CamClient.connect({ url: `${front}/hub`, ownerId: 'front-a', ownerKind: 'tab', transport: 'WebSockets', logLevel: 'none' }),
    await CamClient.connect({ url: `${front}/hub`, ownerId: 'front-b', ownerKind: 'tab', transport: 'WebSockets', logLevel: 'none' }),
  ];
  try {
    await until(async () => (await tabsOn(hubPorts[0])) === 1 && (await tabsOn(hubPorts[1])) === 1, 10_000, 'one tab on each hub');
  } finally {
    await Promise.all(clients.map((c) => c.close()));
  }
});

it('keeps clients without cookies sticky too: the transport id of each negotiate answer routes to its hub', async () => {
  for (const version of [1, 0, 1, 0]) {
    // fetch keeps no cookies: each negotiate is balanced anew, each request stands alone.
    const negotiate = await fetch(`${front}/hub/negotiate?negotiateVersion=${version}`, { method: 'POST' });
    const body = (await negotiate.json()) as { connectionId: string; connectionToken?: string };
    const id = version === 1 ? body.connectionToken! : body.connectionId;
    // The first long poll of a connection answers 200 at once on the hub that holds it, 404 elsewhere.
    const poll = await fetch(`${front}/hub?id=${encodeURIComponent(id)}`);
    expect(poll.status).toBe(200);
    await fetch(`${front}/hub?id=${encodeURIComponent(id)}`, { method: 'DELETE' });
  }
});

it('stops Redis, the hubs and the front on Ctrl-C, with exit code 0', async () => {
  proc.child.kill('SIGINT');
  expect(await proc.exited).toBe(0);
  const down = await fetch(`${front}/healthz`).then(
    () => 'up',
    () => 'down',
  );
  expect(down).toBe('down');
  expect(proc.stderr()).not.toMatch(/exited with code/);
}, 30_000);
