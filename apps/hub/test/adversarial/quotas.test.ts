// Attacks on the hub's quotas, each against a real hub over real sockets with the official client:
// refused past the limit with an error naming it, counted in /metrics, and a bystander (another
// principal) unaffected.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import type { CamClient } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { announcement, connect, hubUrl, startCamHub, state, within } from '../cam/helpers';

const RS = '\u001e';

async function metric(hub: RunningHub, name: string, label: string): Promise<number> {
  const text = await (await fetch(`${hub.url}/metrics`)).text();
  const line = text.split('\n').find((l) => l.startsWith(`${name}{${label}}`));
  return line ? Number(line.split(' ').pop()) : NaN;
}

/** The bystander: a principal of its own, whose round trip must stay short. */
async function bystanderRoundTrip(client: CamClient): Promise<number> {
  const start = performance.now();
  await client.hubTime();
  return performance.now() - start;
}

describe('quotas against a real hub', () => {
  let hub: RunningHub;
  let bystander: CamClient;

  beforeAll(async () => {
    hub = await startCamHub({ cam: { quotas: { connectionsPerPrincipal: 8 } } });
    const token = await hub.mintToken('bystander', ['pilot', 'operator'], 600);
    bystander = await connect(hub, 'bystander-1', 'tab', { accessToken: () => token });
  });

  afterAll(async () => {
    await bystander?.close();
    await hub?.close();
  });

  it('refuses agents past CAM_MAX_AGENTS_PER_OWNER (2,000 for a tab) and keeps those it took', async () => {
    const attacker = await connect(hub, 'tab-1');
    try {
      const results = await Promise.allSettled(Array.from({ length: 2_050 }, (_, i) => attacker.announce(announcement(`flood-${i}`, 'tab-1'))));
      const refused = results.filter((r): r is PromiseRejectedResult => r.status === 'rejected');
      expect(results.length - refused.length).toBe(2_000);
      expect(refused).toHaveLength(50);
      expect(String(refused[0].reason)).toContain(`Announce: quota: owner 'tab-1' has 2000 live agents (limit CAM_MAX_AGENTS_PER_OWNER=2000)`);
      // Re-announcing an agent it holds is not a new agent.
      await expect(attacker.announce(announcement('flood-7', 'tab-1'))).resolves.toBeDefined();
      expect(await metric(hub, 'cam_quota_refusals_total', 'limit="CAM_MAX_AGENTS_PER_OWNER"')).toBe(50);
      expect(await bystanderRoundTrip(bystander)).toBeLessThan(2_000);
      await expect(bystander.announce(announcement('by-1', 'bystander-1'))).resolves.toBeDefined();
    } finally {
      await attacker.close();
    }
  });

  it('refuses subscribed ghost ids past CAM_MAX_SUBSCRIBED_AGENTS (a total over Subscribe calls)', async () => {
    const attacker = await connect(hub, 'ghost-sub');
    try {
      let accepted = 0;
      let refusal = '';
      // 600,000 ids in calls of 10,000 (the schema's per-call limit).
      for (let call = 0; call < 60; call++) {
        const agentIds = Array.from({ length: 10_000 }, (_, i) => `ghost-${call}-${i}`);
        try {
          await attacker.subscribe({ topics: ['AgentState'], agentIds });
          accepted++;
        } catch (e) {
          refusal ||= String(e);
        }
      }
      expect(accepted).toBe(5);
      expect(refusal).toContain('Subscribe: quota: agentIds: this connection would subscribe to 60000 agent ids (limit CAM_MAX_SUBSCRIBED_AGENTS=50000)');
      expect(await bystanderRoundTrip(bystander)).toBeLessThan(2_000);
    } finally {
      await attacker.close();
    }
  });

  it('refuses commands past CAM_MAX_COMMANDS_PER_SECOND on one connection', async () => {
    const attacker = await connect(hub, 'commander');
    try {
      const results = await Promise.allSettled(
        Array.from({ length: 600 }, (_, i) => attacker.sendCommand({ agentId: 'nobody', command: { kind: 'hold' }, issuedBy: 'commander', commandId: `c${i}` })),
      );
      const messages = results.map((r) => (r.status === 'rejected' ? String(r.reason) : 'ok'));
      const quota = messages.filter((m) => m.includes('quota'));
      // The bucket holds 200 and refills at 200/s: most of 600 commands sent at once are refused.
      expect(quota.length).toBeGreaterThan(100);
      expect(quota[0]).toContain('SendCommand: quota: more than 200 commands per second on this connection (limit CAM_MAX_COMMANDS_PER_SECOND=200)');
      // The bystander's own command is judged on its merits (no such agent), not on the attacker's rate.
      await expect(bystander.sendCommand({ agentId: 'nobody', command: { kind: 'hold' }, issuedBy: 'bystander-1' })).rejects.toThrow(/no agent 'nobody'/);
    } finally {
      await attacker.close();
    }
  });

  it('refuses states past CAM_MAX_STATES_PER_AGENT_PER_SECOND and passes the rest', async () => {
    const attacker = await connect(hub, 'chatty');
    try {
      await attacker.announce(announcement('chatty-1', 'chatty'));
      // 2,000 states of one agent in one call: the burst (twice the rate of 1,000/s) passes, the rest is refused.
      const states = Array.from({ length: 2_500 }, (_, i) => state('chatty-1', i + 1));
      const before = await metric(hub, 'cam_quota_refusals_total', 'limit="CAM_MAX_STATES_PER_AGENT_PER_SECOND"');
      await expect(
        attacker.call('PublishStates', { states }),
      ).rejects.toThrow(/quota: more than 1000 states per second for agent 'chatty-1' \(\d+ states refused\) \(limit CAM_MAX_STATES_PER_AGENT_PER_SECOND=1000\)/);
      expect(await metric(hub, 'cam_quota_refusals_total', 'limit="CAM_MAX_STATES_PER_AGENT_PER_SECOND"')).toBe(before + 1);
      const record = await hub.cam.store.getAgent('chatty-1');
      expect(record!.state.seq).toBeGreaterThanOrEqual(2_000);
      expect(record!.state.seq).toBeLessThan(2_500);
    } finally {
      await attacker.close();
    }
  });

  it('a batch with states over the rate and a refused state names the refused one at its place in the batch', async () => {
    const attacker = await connect(hub, 'mixed');
    try {
      await attacker.announce(announcement('mixed-1', 'mixed'));
      // 2,000 pass (the burst), 100 are over the rate, then one for an agent that does not exist.
      const states = [...Array.from({ length: 2_100 }, (_, i) => state('mixed-1', i + 1)), state('nobody-1', 1)];
      await expect(attacker.call('PublishStates', { states })).rejects.toThrow("AgentStateBatch: states.2100.id: no agent 'nobody-1'; announce it first");
      expect((await hub.cam.store.getAgent('mixed-1'))!.state.seq).toBe(2_000);
    } finally {
      await attacker.close();
    }
  });

  it('refuses connections past CAM_MAX_CONNECTIONS_PER_PRINCIPAL (anonymous: per address)', async () => {
    const opened: CamClient[] = [];
    const errors: string[] = [];
    try {
      // The bystander has a principal of its own, so all 8 anonymous slots are free.
      for (let i = 0; i < 10; i++) {
        try {
          opened.push(await connect(hub, `many-${i}`, 'tab', { reconnect: false }));
        } catch (e) {
          errors.push(String(e));
        }
      }
      expect(opened).toHaveLength(8);
      expect(errors).toHaveLength(2);
      expect(errors[0]).toMatch(/quota: principal 'anonymous@[^']+' has 8 open connections \(limit CAM_MAX_CONNECTIONS_PER_PRINCIPAL=8\)/);
      expect(await bystanderRoundTrip(bystander)).toBeLessThan(2_000);
    } finally {
      await Promise.all(opened.map((c) => c.close()));
    }
    // Closed connections give their slots back.
    const again = await connect(hub, 'many-again');
    await again.close();
  });

  it('closes a connection that sends JSON nested 10,000 deep with an error naming the limit; the hub lives on', async () => {
    const negotiate = (await (await fetch(`${hubUrl(hub)}/negotiate?negotiateVersion=1`, { method: 'POST' })).json()) as { connectionToken: string };
    const ws = new WebSocket(`${hubUrl(hub).replace('http', 'ws')}?id=${negotiate.connectionToken}`);
    await within(new Promise((resolve, reject) => ws.once('open', resolve).once('error', reject)), 5_000, 'socket open');
    const frames: string[] = [];
    ws.on('message', (data) => frames.push(...data.toString().split(RS).filter(Boolean)));
    const closed = new Promise<void>((resolve) => ws.once('close', () => resolve()));
    ws.send(JSON.stringify({ protocol: 'json', version: 1 }) + RS);
    const deep = '['.repeat(10_000) + ']'.repeat(10_000);
    ws.send(`{"type":1,"invocationId":"1","target":"Time","arguments":[${deep}]}${RS}`);
    await within(closed, 5_000, 'close after the deep message');
    const close = frames.map((f) => JSON.parse(f) as { type: number; error?: string }).find((m) => m.type === 7);
    expect(close?.error).toContain('nested deeper than 64 levels');
    expect(await bystanderRoundTrip(bystander)).toBeLessThan(2_000);
  });

  it('refuses positions of 1e300 and velocities past 1,000 m/s, naming the field', async () => {
    const attacker = await connect(hub, 'far-away');
    try {
      const far = announcement('far-1', 'far-away');
      await expect(attacker.announce({ ...far, state: { ...far.state, position: [1e300, 0, 50] } })).rejects.toThrow(/position/);
      await attacker.announce(far);
      await expect(attacker.call('PublishState', { ...state('far-1', 1), position: [0, 0, 1e300] })).rejects.toThrow(/position/);
      await expect(attacker.call('PublishState', { ...state('far-1', 2), velocity: [5_000, 0, 0] })).rejects.toThrow(/velocity/);
      expect((await hub.cam.store.getAgent('far-1'))!.state.position).toEqual(far.state.position);
    } finally {
      await attacker.close();
    }
  });
});
