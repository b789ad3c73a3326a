// Real hub processes (the bin, as `npm start` runs it) on a real Redis: SIGKILL every hub and start it
// again, and the world comes back (agents with last state, command and epoch, zones, operations,
// plans); a @cam/client program that reconnects carries on with its agents: it announces them again
// when the hub holds them for its old connection or no longer has them. The waits for a hub process to
// start are long because a loaded machine takes its time to load the TypeScript (seconds otherwise).
import { spawn, type ChildProcess } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { CamClient } from '@cam/client';
import { LiveHost } from '@cam/services';
import { freePort, startRedis, until, type TestRedis } from '@cam/testing';

const ROOT = fileURLToPath(new URL('../../../../../', import.meta.url));
const MAIN = fileURLToPath(new URL('../../../src/main.ts', import.meta.url));

interface HubProcess {
  child: ChildProcess;
  output: () => string;
  exited: Promise<unknown>;
}

function startHubProcess(port: number, redisUrl: string): HubProcess {
  const env = { ...process.env, PORT: String(port), HOST: '127.0.0.1', CAM_REDIS_URL: redisUrl, CAM_WORKERS: '0', CAM_SERVICES: '0', CAM_ANON_ROLES: 'pilot,operator,service', CAM_AUTH_SECRET: 'processes-test-secret-0123456789abcdef' };
  const child = spawn(process.execPath, ['--import', 'tsx', MAIN], { cwd: ROOT, env, stdio: ['ignore', 'pipe', 'pipe'] });
  let out = '';
  child.stdout!.on('data', (d: Buffer) => (out += d.toString()));
  child.stderr!.on('data', (d: Buffer) => (out += d.toString()));
  const exited = new Promise((resolve) => child.once('exit', resolve));
  return { child, output: () => out, exited };
}

async function healthy(port: number): Promise<boolean> {
  try {
    return (await fetch(`http://127.0.0.1:${port}/healthz`)).status === 200;
  } catch {
    return false;
  }
}

describe('hub processes over Redis', () => {
  let redis: TestRedis;
  let port: number;
  let hub: HubProcess | undefined;
  const clients: CamClient[] = [];
  const hosts: LiveHost[] = [];

  beforeAll(async () => {
    redis = await startRedis({ appendonly: true });
    port = await freePort();
  });
  afterAll(async () => {
    for (const h of hosts) h.link.disconnect();
    await Promise.all(clients.map((c) => c.close().catch(() => {})));
    hub?.child.kill('SIGKILL');
    await hub?.exited;
    await redis?.stop();
  });

  it('SIGKILL the hub and start it again: the world comes back and the program carries on with its agents', { timeout: 240_000 }, async () => {
    hub = startHubProcess(port, redis.url);
    await until(() => healthy(port), 90_000, `the hub process to be healthy: ${hub.output()}`, { everyMs: 100 });
    const url = `http://127.0.0.1:${port}/hub`;
    const program = await CamClient.connect({ url, ownerId: 'program-1', ownerKind: 'service', logLevel: 'none', retryDelaysMs: [100, 250, 500] });
    clients.push(program);
    const live = await LiveHost.start({ client: program, ownerId: 'program-1', warn: () => {} });
    hosts.push(live);
    await live.spawn({ id: 'p-1', type: 'quadrotor', position: [0, 0, 50], velocity: [5, 0, 0], mode: 'hold' }, 'P 1');
    const operator = await CamClient.connect({ url, ownerId: 'operator-1', ownerKind: 'external', logLevel: 'none' });
    clients.push(operator);
    await operator.sendCommand({ agentId: 'p-1', issuedBy: 'operator-1', command: { kind: 'waypoints', waypoints: [[500, 0, 50]], speed: 5 } });
    await operator.publishNoFlyZone({ id: 'zone-1', active: true, area: { kind: 'circle', center: { lat: 37.7786, lon: -122.3893 }, radius: 100 }, floor: 0, ceiling: 300 });
    await operator.publishSarOperation({ id: 'op-1', name: 'op', area: { kind: 'circle', center: { lat: 37.78, lon: -122.39 }, radius: 100 }, status: 'announced', issuedBy: 'operator-1' });
    await operator.publishConvoyPlan({ id: 'cv-1', leaderId: 'p-1', members: ['p-1'], nominalRoute: [[0, 0, 50], [500, 0, 50]], route: [[0, 0, 50], [500, 0, 50]], revision: 0, params: { beta: 1, sigma: 250, spacing: 80, minSeparation: 30 }, speed: 5, status: 'enroute' });
    // The agent flies east; wait until the hub has kept a state some way along.
    await until(async () => ((await operator.getSnapshot()).agents.find((a) => a.announcement.id === 'p-1')?.state.position[0] ?? 0) > 3, 10_000, 'a state of p-1 past x = 3 in the store');
    const before = (await operator.getSnapshot()).agents.find((a) => a.announcement.id === 'p-1')!;

    hub.child.kill('SIGKILL');
    await hub.exited;
    hub = startHubProcess(port, redis.url);
    await until(() => healthy(port), 90_000, `the restarted hub process to be healthy: ${hub.output()}`, { everyMs: 100 });

    // The world as it was: a fresh client's snapshot.
    const fresh = await CamClient.connect({ url, ownerId: 'viewer-1', ownerKind: 'external', logLevel: 'none' });
    clients.push(fresh);
    const snap = await fresh.getSnapshot();
    const agent = snap.agents.find((a) => a.announcement.id === 'p-1');
    expect(agent).toBeDefined();
    expect(agent!.announcement.ownerId).toBe('program-1');
    expect(agent!.command).toEqual({ kind: 'waypoints', waypoints: [[500, 0, 50]], speed: 5 });
    expect(agent!.epoch).toBeGreaterThanOrEqual(before.epoch);
    // The newest state is written every 250 ms per agent: the one that came back is at most that old (plus slack).
    expect(agent!.state.position[0]).toBeGreaterThan(0);
    expect(agent!.state.t).toBeGreaterThanOrEqual(before.state.t - 0.75);
    expect(snap.zones.map((z) => z.id)).toEqual(['zone-1']);
    expect(snap.operations.map((o) => o.id)).toEqual(['op-1']);
    expect(snap.convoys.map((c) => c.id)).toEqual(['cv-1']);

    // The program reconnected by itself; the hub held p-1 for its old connection, so the program
    // announced it again (a higher epoch) and its states are accepted and stored once more.
    await until(() => program.status === 'connected', 15_000, 'the program to reconnect');
    await until(() => (live.link.epochOf('p-1') ?? 0) > before.epoch, 10_000, 'p-1 announced again under a new epoch');
    const resumedAt = agent!.state.position[0];
    await until(async () => ((await fresh.getSnapshot()).agents.find((a) => a.announcement.id === 'p-1')?.state.position[0] ?? 0) > resumedAt + 2, 10_000, 'new states of p-1 stored after the restart');
    const after = (await fresh.getSnapshot()).agents.find((a) => a.announcement.id === 'p-1')!;
    expect(after.epoch).toBe(live.link.epochOf('p-1'));
  });
});
