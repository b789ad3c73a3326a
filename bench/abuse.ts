// A bystander's Time() round trip while one client abuses the hub, and the hub's memory meanwhile.
//
//   node --import tsx bench/abuse.ts            (or: npm run bench -- abuse)
//   BENCH_SECONDS=5 (per case), BENCH_AGENTS=10000, BENCH_RSS_CAP_MB=1000 to change the shape
//
// The hub runs in its own process (no embedded worker, no services); the world's owners (5 tab
// connections of 2,000 agents each, so a per-owner agent limit does not shrink the world), the
// abuser and the bystander each run in a process of their own, so the round trip measured is the
// hub's. Cases: the bystander alone; while the abuser (a) keeps 60 GetSnapshot calls in flight,
// (b) stops reading its socket and pipelines 400 GetSnapshot calls, (c) floods SendCommand calls
// (1,000 in flight). Each case has a fresh hub and world. A case stops after BENCH_SECONDS, or at once when the hub's
// RSS has grown by BENCH_RSS_CAP_MB (so a hub without byte bounds cannot take the machine's memory).
// Aim (the trust issue): p99 with an abuser within 3x of alone, RSS growth under 200 MB.
import { fork, type ChildProcess } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { PROTOCOL_VERSION } from '@cam/protocol';
import { startHubProcess, type HubProcess } from './lib/hub-process';
import { LightClient } from './lib/light-client';
import { quantile } from './lib/stats';

const SELF = fileURLToPath(import.meta.url);
const SECONDS = Number(process.env.BENCH_SECONDS ?? 5);
const AGENTS = Number(process.env.BENCH_AGENTS ?? 10_000);
const RSS_CAP_MB = Number(process.env.BENCH_RSS_CAP_MB ?? 1_000);
const OWNERS = 5;
const CALL_TIMEOUT_MS = 15_000;

type Mode = 'snapshots' | 'no-read' | 'commands';
type ToChild = { type: 'go' } | { type: 'stop' };
type FromChild = { type: 'ready'; detail?: string } | { type: 'stopped'; detail: string } | { type: 'failed'; error: string };

const hello = (ownerId: string) => [{ protocolVersion: PROTOCOL_VERSION, ownerId, ownerKind: 'tab' }];

function agentId(owner: number, i: number): string {
  return `w${owner}-a${i}`;
}

function state(id: string, i: number) {
  return { id, seq: 1, t: 0.1, position: [(i % 100) * 20 - 1000, Math.floor(i / 100) * 20 - 1000, 60 + (i % 7) * 10], velocity: [1, 0, 0], attitude: [0, 0, 0], mode: 'hold' };
}

function within<T>(p: Promise<T>, ms: number, what: string): Promise<T> {
  let timer: NodeJS.Timeout | undefined;
  return Promise.race([p, new Promise<never>((_, reject) => (timer = setTimeout(() => reject(new Error(`${what}: no answer within ${ms} ms`)), ms)))]).finally(() => clearTimeout(timer));
}

const detailOf = (m: FromChild): string => ('error' in m ? m.error : (m.detail ?? ''));

function tell(message: FromChild): void {
  process.send!(message);
}

// ---------------------------------------------------------------- child roles

/** The world: OWNERS tab connections announce AGENTS agents, then stay, reading what comes. */
async function worldRole(url: string): Promise<void> {
  const owners: LightClient[] = [];
  const perOwner = Math.ceil(AGENTS / OWNERS);
  for (let k = 0; k < OWNERS; k++) {
    const c = await LightClient.connect(url);
    const h = await within(c.invoke('Hello', hello(`world-owner-${k}`)), CALL_TIMEOUT_MS, 'Hello');
    if (h.error) throw new Error(`Hello: ${h.error}`);
    owners.push(c);
    for (let start = 0; start < perOwner; start += 250) {
      const calls = [];
      for (let i = start; i < Math.min(perOwner, start + 250); i++) {
        const id = agentId(k, i);
        calls.push(c.invoke('Announce', [{ id, type: 'quadrotor', ownerId: `world-owner-${k}`, ownerKind: 'tab', name: id, state: state(id, k * perOwner + i) }]));
      }
      const answers = await within(Promise.all(calls), 60_000, 'Announce');
      const refused = answers.find((a) => a.error);
      if (refused) throw new Error(`Announce refused: ${refused.error}`);
    }
  }
  tell({ type: 'ready', detail: `${perOwner * OWNERS} agents` });
  await new Promise<void>((resolve) => process.on('message', (m: ToChild) => m.type === 'stop' && resolve()));
  const gone = owners.filter((c) => c.closed).length;
  tell({ type: 'stopped', detail: gone ? `${gone} world owner connection(s) were closed by the hub` : 'world owners connected throughout' });
  for (const c of owners) c.close();
}

/** The abuser: one connection doing one bad thing until told to stop. */
async function abuserRole(url: string, mode: Mode): Promise<void> {
  const c = await LightClient.connect(url, '/hub', 60_000);
  const h = await within(c.invoke('Hello', hello(`abuser-${mode}`)), CALL_TIMEOUT_MS, 'Hello');
  if (h.error) throw new Error(`Hello: ${h.error}`);
  tell({ type: 'ready' });
  let stopping = false;
  let answered = 0;
  let refused = 0;
  let sent = 0;
  const firstErrors = new Set<string>();
  const count = (p: Promise<{ error?: string }>) =>
    p.then(
      (a) => {
        answered++;
        if (a.error) {
          refused++;
          if (firstErrors.size < 2) firstErrors.add(a.error.slice(0, 100));
        }
      },
      () => undefined,
    );
  const stopped = new Promise<void>((resolve) => process.on('message', (m: ToChild) => m.type === 'stop' && resolve()));
  await new Promise<void>((resolve) => process.once('message', (m: ToChild) => m.type === 'go' && resolve()));
  if (mode === 'snapshots') {
    // keep 60 snapshot calls in flight: each answer sends the next
    const one = (): void => {
      if (stopping || c.closed) return;
      sent++;
      void count(c.invoke('GetSnapshot')).then(one);
    };
    for (let i = 0; i < 60; i++) one();
  } else if (mode === 'no-read') {
    c.pauseReading();
    for (let i = 0; i < 400; i++, sent++) void count(c.invoke('GetSnapshot'));
  } else {
    // commands to the world's agents, 1,000 in flight, as fast as the hub takes them
    const perOwner = Math.ceil(AGENTS / OWNERS);
    let n = 0;
    const one = (): void => {
      if (stopping || c.closed) return;
      const i = n++;
      sent++;
      const command = { agentId: agentId(i % OWNERS, Math.floor(i / OWNERS) % perOwner), issuedBy: `abuser-${mode}`, command: { kind: 'velocity', velocity: [1, 0, 0] } };
      void count(c.invoke('SendCommand', [command])).then(one);
    };
    for (let i = 0; i < 1_000; i++) one();
  }
  await stopped;
  stopping = true;
  const closedByHub = c.closed;
  c.close();
  const errors = firstErrors.size ? `; errors such as: ${[...firstErrors].join(' | ')}` : '';
  tell({ type: 'stopped', detail: `${sent} sent, ${answered} answered (${refused} refused)${closedByHub ? ', closed by the hub' : ''}${errors}` });
}

// ---------------------------------------------------------------- the run

function forkRole(args: string[]): { child: ChildProcess; next: (type: FromChild['type'], ms: number) => Promise<FromChild> } {
  const child = fork(SELF, args, { execArgv: ['--import', 'tsx'], stdio: ['ignore', 'inherit', 'inherit', 'ipc'] });
  const inbox: FromChild[] = [];
  let wake = (): void => undefined;
  child.on('message', (m: FromChild) => {
    inbox.push(m);
    wake();
  });
  child.on('exit', () => wake());
  const next = (type: FromChild['type'], ms: number): Promise<FromChild> =>
    within(
      new Promise<FromChild>((resolve, reject) => {
        const check = (): void => {
          const i = inbox.findIndex((m) => m.type === type || m.type === 'failed');
          if (i >= 0) {
            const m = inbox.splice(i, 1)[0];
            if (m.type === 'failed') reject(new Error(`${args[0]}: ${m.error}`));
            else resolve(m);
          } else if (child.exitCode !== null) reject(new Error(`${args[0]} exited (${child.exitCode}) before '${type}'`));
          else wake = check;
        };
        check();
      }),
      ms,
      `${args[0]} '${type}'`,
    );
  return { child, next };
}

async function ended(child: ChildProcess, ms: number): Promise<void> {
  if (child.exitCode !== null || child.signalCode !== null) return;
  const exited = new Promise<void>((resolve) => child.once('exit', () => resolve()));
  const timer = setTimeout(() => child.kill('SIGKILL'), ms);
  await exited;
  clearTimeout(timer);
}

interface Row {
  label: string;
  rtts: number[];
  lost: number;
  rssBefore: number;
  rssPeak: number;
  capped: boolean;
  abuser: string;
  /** After the abuser left: how long until the bystander's next Time() was answered (ms). */
  recoveryMs: number;
}

async function measure(hub: HubProcess, bystander: LightClient, label: string, mode?: Mode): Promise<Row> {
  let abuser: ReturnType<typeof forkRole> | undefined;
  if (mode) {
    abuser = forkRole(['abuser', hub.url, mode]);
    await abuser.next('ready', 30_000);
  }
  const rssBefore = hub.rssMb();
  let rssPeak = rssBefore;
  let capped = false;
  const rtts: number[] = [];
  let lost = 0;
  abuser?.child.send({ type: 'go' } satisfies ToChild);
  const deadline = performance.now() + SECONDS * 1000;
  const sampler = setInterval(() => {
    rssPeak = Math.max(rssPeak, hub.rssMb());
    if (rssPeak - rssBefore > RSS_CAP_MB) capped = true;
  }, 100);
  try {
    while (performance.now() < deadline && !capped && !bystander.closed) {
      const t0 = performance.now();
      try {
        const m = await within(bystander.invoke('Time'), CALL_TIMEOUT_MS, 'Time');
        if (m.error) throw new Error(m.error);
        rtts.push(performance.now() - t0);
      } catch {
        lost++;
        rtts.push(performance.now() - t0);
      }
    }
  } finally {
    clearInterval(sampler);
  }
  rssPeak = Math.max(rssPeak, hub.rssMb());
  let detail = '-';
  if (abuser) {
    abuser.child.send({ type: 'stop' } satisfies ToChild);
    detail = detailOf(await abuser.next('stopped', 30_000).catch((e: Error): FromChild => ({ type: 'failed', error: e.message })));
    await ended(abuser.child, 10_000);
  }
  // the hub may still be busy with what the abuser left behind: wait (bounded) until it answers
  const t0 = performance.now();
  await within(bystander.invoke('Time'), 180_000, 'Time after the abuser left').catch(() => undefined);
  const recoveryMs = performance.now() - t0;
  rssPeak = Math.max(rssPeak, hub.rssMb());
  return { label, rtts, lost, rssBefore, rssPeak, capped, abuser: detail, recoveryMs };
}

const fmt = (x: number, d = 1) => (Number.isFinite(x) ? x.toFixed(d) : '-');

/** One case on a hub of its own (so each starts from the same memory): world, bystander, abuser. */
async function runCase(label: string, mode?: Mode): Promise<Row & { world: string; worldRss: number; hubAlive: boolean }> {
  const hub = await startHubProcess();
  let world: ReturnType<typeof forkRole> | undefined;
  try {
    world = forkRole(['world', hub.url]);
    await world.next('ready', 180_000);
    const worldRss = hub.rssMb();
    const bystander = await LightClient.connect(hub.url);
    await within(bystander.invoke('Hello', hello('bystander')), CALL_TIMEOUT_MS, 'Hello');
    for (let i = 0; i < 50; i++) await bystander.invoke('Time'); // warm-up
    const row = await measure(hub, bystander, label, mode);
    world.child.send({ type: 'stop' } satisfies ToChild);
    const worldEnd = detailOf(await world.next('stopped', 30_000).catch((e: Error): FromChild => ({ type: 'failed', error: e.message })));
    const closed = bystander.closed;
    bystander.close();
    return { ...row, world: `${worldEnd}; bystander ${closed ? 'was closed by the hub' : 'connected throughout'}`, worldRss, hubAlive: hub.alive() };
  } finally {
    if (world) await ended(world.child, 5_000).catch(() => undefined);
    await hub.stop();
  }
}

async function main(): Promise<void> {
  const started = performance.now();
  const rows = [];
  rows.push(await runCase('alone'));
  rows.push(await runCase('(a) 60 GetSnapshot in flight', 'snapshots'));
  rows.push(await runCase('(b) not reading, 400 GetSnapshot', 'no-read'));
  rows.push(await runCase('(c) SendCommand flood, 1,000 in flight', 'commands'));
  const alone = rows[0];
  const p99Alone = quantile(alone.rtts, 0.99);
  console.log(`${AGENTS} agents from ${OWNERS} owners; a fresh hub per case (RSS with the world: ${rows.map((r) => fmt(r.worldRss, 0)).join(', ')} MB)`);
  console.log(`bystander Time() round trip, ${SECONDS} s per case (ms); hub RSS (MB) at the start of the case and its peak during it;`);
  console.log('"answers again after": from the abuser leaving to the bystander\'s next answer (what the hub still did for a gone client)');
  const header = ['case', 'calls', 'lost', 'p50', 'p99', 'max', 'p99 / alone', 'RSS before', 'RSS peak', 'growth', 'answers again after', ''];
  const lines = rows.map((r) => {
    const p99 = quantile(r.rtts, 0.99);
    return [r.label, String(r.rtts.length), String(r.lost), fmt(quantile(r.rtts, 0.5), 2), fmt(p99, 2), fmt(Math.max(...r.rtts), 1), `${fmt(p99 / p99Alone, 1)}x`, fmt(r.rssBefore, 0), fmt(r.rssPeak, 0), `+${fmt(r.rssPeak - r.rssBefore, 0)}`, `${fmt(r.recoveryMs / 1000, 2)} s`, r.capped ? `stopped: growth past ${RSS_CAP_MB} MB` : ''];
  });
  const widths = header.map((h, i) => Math.max(h.length, ...lines.map((l) => l[i].length)));
  for (const l of [header, ...lines]) console.log(l.map((c, i) => (i === 0 ? c.padEnd(widths[i]) : c.padStart(widths[i]))).join('  '));
  console.log('\ncase by case:');
  for (const r of rows) console.log(`  ${r.label}: abuser ${r.abuser}; ${r.world}; hub ${r.hubAlive ? 'running' : 'EXITED'}`);
  const abused = rows.slice(1);
  const latencyMet = abused.every((r) => quantile(r.rtts, 0.99) <= 3 * p99Alone && r.lost === 0);
  const memoryMet = abused.every((r) => r.rssPeak - r.rssBefore < 200 && !r.capped);
  console.log(`\naim: p99 with an abuser within 3x of alone: ${latencyMet ? 'met' : 'NOT met'}; RSS growth under 200 MB: ${memoryMet ? 'met' : 'NOT met'}`);
  console.log(`(${fmt((performance.now() - started) / 1000, 0)} s in all)`);
}

const [role, url, mode] = process.argv.slice(2);
if (role === 'world' || role === 'abuser') {
  const run = role === 'world' ? worldRole(url) : abuserRole(url, mode as Mode);
  run.then(
    () => process.exit(0),
    (e: Error) => {
      tell({ type: 'failed', error: e.message });
      process.exit(1);
    },
  );
} else {
  await main();
}
