// Checks docs/protocol.md against a running hub: the examples it shows are accepted, the refusal texts it
// quotes are the hub's own, and its Python, JavaScript and Java snippets connect, say Hello, subscribe and
// print the states of an agent. Run by scripts/test-protocol-docs.sh; exits non-zero on any failure.
import { spawn } from 'node:child_process';
import { existsSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import * as signalR from '@microsoft/signalr';
import { CLIENT_METHODS, NoFlyZone, PROTOCOL_VERSION, validate, type AgentState, type OwnershipChanged } from '../../src/index';
import { COMMAND_EXAMPLES, EXAMPLES } from '../../scripts/examples';
import { ERROR_EXAMPLES } from '../../scripts/error-examples';
import { REPO_ROOT } from '../../scripts/outputs';
import { startHubProcess } from './hub-process';

const DOC = readFileSync(join(REPO_ROOT, 'docs/protocol.md'), 'utf8');
const SNIPPETS = join(REPO_ROOT, 'packages/protocol/scripts/snippets');
const failures: string[] = [];

function check(name: string, ok: boolean, detail = ''): void {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${name}${ok || !detail ? '' : `\n     ${detail}`}`);
  if (!ok) failures.push(name);
}

function withTimeout<T>(promise: Promise<T>, ms: number, what: string): Promise<T> {
  let timer: NodeJS.Timeout | undefined;
  const timeout = new Promise<never>((_, reject) => {
    timer = setTimeout(() => reject(new Error(`${what}: no answer within ${ms} ms`)), ms);
  });
  return Promise.race([promise, timeout]).finally(() => clearTimeout(timer));
}

async function connect(url: string): Promise<signalR.HubConnection> {
  const connection = new signalR.HubConnectionBuilder()
    .withUrl(`${url}/hub`, { transport: signalR.HttpTransportType.WebSockets })
    .configureLogging(signalR.LogLevel.None)
    .build();
  await withTimeout(connection.start(), 10_000, 'connect');
  return connection;
}

/** ownerId -> the ownerToken of its last Welcome: a later Hello with the id presents it, as a client that keeps it does. */
const ownerTokens = new Map<string, string>();

async function hello(connection: signalR.HubConnection, ownerId: string, ownerKind: string, extra: Record<string, unknown> = {}): Promise<void> {
  const ownerToken = ownerTokens.get(ownerId);
  const welcome = (await withTimeout(
    connection.invoke('Hello', { protocolVersion: PROTOCOL_VERSION, ownerId, ownerKind, ...extra, ...(ownerToken ? { ownerToken } : {}) }),
    5_000,
    'Hello',
  )) as { ownerToken: string };
  ownerTokens.set(ownerId, welcome.ownerToken);
}

/** The error text of a refused invocation (the hub's Completion error). */
async function refusal(connection: signalR.HubConnection, method: string, arg?: unknown): Promise<string> {
  try {
    await withTimeout(arg === undefined ? connection.invoke(method) : connection.invoke(method, arg), 5_000, method);
    return '(accepted)';
  } catch (error) {
    return error instanceof Error ? error.message : String(error);
  }
}

function quoted(text: string): boolean {
  return DOC.includes(`\`${text}\``) || DOC.includes(`\`${text.replace(/\|/g, '\\|')}\``);
}

function state(id: string, seq: number, epoch?: number): AgentState {
  return { id, seq, t: seq / 10, position: [seq, 0, 50], velocity: [1, 0, 0], attitude: [0, 0, 0], mode: 'hold', ...(epoch ? { epoch } : {}) };
}

function announcement(id: string, ownerId: string, ownerKind: string, type: 'vtol' | 'quadrotor' = 'vtol') {
  return { id, type, ownerId, ownerKind, name: id, state: { ...state(id, 0), mode: 'landed' } };
}

/** The refusal table of the Errors section, case by case, against the live hub. */
async function checkRefusals(url: string): Promise<void> {
  const tab = await connect(url);
  await hello(tab, 'tab-7f3a', 'tab');
  await tab.invoke('Announce', announcement('vtol-1', 'tab-7f3a', 'tab'));

  const fresh = await connect(url);
  check('refusal before Hello is the documented text', quoted(await refusal(fresh, 'Subscribe', { topics: ['AgentState'] })));
  const versionText = await refusal(fresh, 'Hello', { protocolVersion: PROTOCOL_VERSION + 1, ownerId: 'python-demo', ownerKind: 'external' });
  check('protocol version mismatch is the documented text', quoted(versionText), versionText);
  await fresh.stop();

  const py = await connect(url);
  await hello(py, 'python-demo', 'external');
  const texts: Array<[string, string]> = [
    ['second Hello as someone else', await refusal(tab, 'Hello', { protocolVersion: PROTOCOL_VERSION, ownerId: 'tab-other', ownerKind: 'tab' })],
    ['state of an agent owned by another', await refusal(py, 'PublishState', state('vtol-1', 1))],
    ['state of an unknown agent', await refusal(py, 'PublishState', state('vtol-9', 1))],
    ['announce of an id owned by another', await refusal(py, 'Announce', announcement('vtol-1', 'python-demo', 'external'))],
    ['announce with another ownerId', await refusal(py, 'Announce', announcement('vtol-5', 'tab-1', 'external'))],
    ['remove by a non-owner', await refusal(py, 'RemoveAgent', { id: 'vtol-1', reason: 'removed' })],
    ['command to an unknown agent', await refusal(py, 'SendCommand', { agentId: 'vtol-9', command: { kind: 'land' }, issuedBy: 'python-demo' })],
  ];
  // A batch of 10 where the states at 3 and 7 belong to someone else.
  const mine = Array.from({ length: 8 }, (_, i) => `py-${i}`);
  for (const id of mine) await py.invoke('Announce', announcement(id, 'python-demo', 'external'));
  const batch = Array.from({ length: 10 }, (_, i) => (i === 3 || i === 7 ? state('vtol-1', 2) : state(mine[i < 3 ? i : i < 7 ? i - 1 : i - 2], 1)));
  texts.push(['batch with 2 of 10 states not yours', await refusal(py, 'PublishStates', { states: batch })]);
  // A reload of the tab reclaims vtol-1 at a higher epoch; a state with the old epoch is stale.
  const reloaded = await connect(url);
  await hello(reloaded, 'tab-7f3a', 'tab');
  const { epoch } = (await reloaded.invoke('Announce', announcement('vtol-1', 'tab-7f3a', 'tab'))) as { epoch: number };
  check('re-announcing from the same ownerId raises the epoch', epoch === 2, `epoch ${epoch}`);
  texts.push(['state with a stale epoch', await refusal(reloaded, 'PublishState', state('vtol-1', 3, 1))]);
  for (const [what, text] of texts) check(`refusal "${what}" is quoted in the doc`, quoted(text), text);
  for (const example of ERROR_EXAMPLES) {
    const text = await refusal(py, example.method, example.value);
    check(`validation example "${example.what}" is what the hub answers`, text === example.error, text);
  }
  await Promise.all([tab.stop(), py.stop(), reloaded.stop()]);
}

/** A state sent without waiting (the wire example) gets no completion, and its refusal comes back as StatesRefused. */
async function checkSentStates(url: string): Promise<void> {
  const py = await connect(url);
  await hello(py, 'raw-demo', 'external');
  const notices: unknown[] = [];
  py.on('StatesRefused', (n: unknown) => notices.push(n));
  await py.send('PublishState', { ...state('vtol 1', 1) });
  const notice = (await waitFor(notices, () => true, 5_000, 'StatesRefused')) as { method?: string; reason?: string; message?: string };
  const valid = validate('StatesRefused', CLIENT_METHODS.StatesRefused, notice);
  check('a refused sent state comes back as a valid StatesRefused', valid.ok, valid.ok ? '' : valid.error);
  check('StatesRefused names the method and reason of the wire example', notice.method === 'PublishState' && notice.reason === 'invalid', JSON.stringify(notice));
  const wire = `"message":"${notice.message ?? ''}"`;
  check('the StatesRefused of the wire example is the hub\'s own', DOC.includes(wire), wire);
  // Sent states of an agent of your own go through with no answer at all.
  await py.invoke('Announce', announcement('vtol-1', 'raw-demo', 'external'));
  await py.send('PublishStates', { states: [state('vtol-1', 1)] });
  const snapshot = (await py.invoke('GetSnapshot')) as { agents: Array<{ state: { id: string; seq: number } }> };
  check('a sent state is applied before the next invocation', snapshot.agents.some((a) => a.state.id === 'vtol-1' && a.state.seq === 1));
  check('an accepted sent state gets no StatesRefused', notices.length === 1, JSON.stringify(notices));
  await py.stop();
}

/** Every example message of the page is accepted by the hub, and a subscriber gets it back as documented. */
async function checkExamples(url: string): Promise<void> {
  const monitor = await connect(url);
  const received: Record<string, unknown[]> = {};
  for (const topic of ['NoFlyZone', 'SarOperation', 'ConvoyPlan', 'ConflictAdvisory', 'AgentCommand', 'AgentAnnouncement']) {
    monitor.on(topic, (value: unknown) => (received[topic] ??= []).push(value));
  }
  await hello(monitor, 'docs-monitor', 'external');
  await monitor.invoke('Subscribe', { topics: ['NoFlyZone', 'SarOperation', 'ConvoyPlan', 'ConflictAdvisory', 'AgentCommand', 'AgentAnnouncement'] });

  const owner = await connect(url);
  await hello(owner, 'tab-7f3a', 'tab');
  const ann = await refusal(owner, 'Announce', EXAMPLES.AgentAnnouncement[0]);
  check('the AgentAnnouncement example is accepted', ann === '(accepted)', ann);
  for (const id of ['sar-quad-1', 'vtol-2']) await owner.invoke('Announce', announcement(id, 'tab-7f3a', 'tab', id.startsWith('sar') ? 'quadrotor' : 'vtol'));
  const stateText = await refusal(owner, 'PublishStates', EXAMPLES.AgentStateBatch[0]);
  check('the AgentStateBatch example is accepted', stateText === '(accepted)', stateText);
  for (const command of COMMAND_EXAMPLES) {
    const text = await refusal(owner, 'SendCommand', command);
    check(`the ${command.command.kind} command example is accepted`, text === '(accepted)', text);
  }
  for (const [method, topic] of [['PublishNoFlyZone', 'NoFlyZone'], ['PublishSarOperation', 'SarOperation'], ['PublishConvoyPlan', 'ConvoyPlan'], ['PublishConflictAdvisory', 'ConflictAdvisory']]) {
    for (const example of EXAMPLES[topic]) {
      const text = await refusal(owner, method, example);
      check(`the ${topic} example ${(example as { id?: string }).id ?? ''} is accepted`, text === '(accepted)', text);
    }
  }
  const sparse = { id: 'sparse-zone', area: { kind: 'circle', center: { lat: 37.77, lon: -122.39 }, radius: 50 }, active: true, note: 'dropped' };
  await owner.invoke('PublishNoFlyZone', sparse);
  const snapshot = (await owner.invoke('GetSnapshot')) as { zones: unknown[] };
  const stored = snapshot.zones.find((z) => (z as { id: string }).id === 'sparse-zone');
  // issuedBy is the publisher's ownerId, set by the hub.
  const expected = NoFlyZone.parse({ ...sparse, issuedBy: 'tab-7f3a' });
  check('receivers get defaults filled in and unknown fields dropped', JSON.stringify(stored) === JSON.stringify(expected), JSON.stringify(stored));
  const deadline = Date.now() + 5_000;
  while ((received.NoFlyZone?.length ?? 0) < 3 && Date.now() < deadline) await new Promise((r) => setTimeout(r, 20));
  check('a subscriber received the zone examples as published', JSON.stringify(received.NoFlyZone?.[0]) === JSON.stringify({ ...(EXAMPLES.NoFlyZone[0] as object), issuedBy: 'tab-7f3a' }));
  while ((received.ConflictAdvisory?.length ?? 0) < 1 && Date.now() < deadline) await new Promise((r) => setTimeout(r, 20));
  check('a subscriber received the ConflictAdvisory example as published', JSON.stringify(received.ConflictAdvisory?.[0]) === JSON.stringify(EXAMPLES.ConflictAdvisory[0], (_k, v: unknown) => (v === null ? undefined : v)), JSON.stringify(received.ConflictAdvisory?.[0]));
  const kept = (await owner.invoke('GetSnapshot')) as Record<string, unknown>;
  check('the hub keeps no advisory in the snapshot', !JSON.stringify(kept).includes('"conflicts"'));
  await Promise.all([monitor.stop(), owner.stop()]);
}

/** The documented message size limit: a batch over 1 MiB ends the connection with an error naming it. */
async function checkSizeLimit(url: string): Promise<void> {
  const limit = 1024 * 1024;
  const big = await connect(url);
  await hello(big, 'size-probe', 'external');
  const closed = new Promise<string>((resolve) => big.onclose((error) => resolve(error?.message ?? '(no error)')));
  const full = (i: number): AgentState => {
    const r = (k: number) => Math.sin(i * 7.31 + k) * 1_000;
    return { id: `tab-7f3a:vtol-${i}`, seq: 100_000 + i, t: 1234.56, position: [r(1), r(2), r(3)], velocity: [r(4) / 50, r(5) / 50, r(6) / 100], attitude: [r(7) / 1e3, r(8) / 1e3, r(9) / 300], mode: 'waypoint', epoch: 1 };
  };
  const states = Array.from({ length: 5_000 }, (_, i) => full(i));
  const size = JSON.stringify({ states }).length;
  void big.send('PublishStates', { states }).catch(() => undefined);
  const text = await withTimeout(closed, 10_000, 'close after an oversized message');
  check(`a ${size}-byte message closes the connection with an error naming the 1 MiB limit`, size > limit && /1048576|maximumReceiveMessageSize/.test(text), text);
  const fits = JSON.stringify({ states: states.slice(0, 3_500) }).length;
  check(`3,500 full-precision states fit in 1 MiB (${fits} bytes), as the doc says`, fits < limit && DOC.includes('3,500 to 5,000 states'));
}

/** `?v=` of another protocol version: the hub closes the connection at once, naming both versions. */
async function checkQueryVersion(url: string): Promise<void> {
  const other = PROTOCOL_VERSION + 1;
  const connection = new signalR.HubConnectionBuilder()
    .withUrl(`${url}/hub?v=${other}`, { transport: signalR.HttpTransportType.WebSockets })
    .configureLogging(signalR.LogLevel.None)
    .build();
  const closed = new Promise<string>((resolve) => connection.onclose((error) => resolve(error?.message ?? '(no error)')));
  const started = await connection.start().then(() => 'started', (error: Error) => error.message);
  const text = started === 'started' ? await withTimeout(closed, 10_000, 'close after ?v= mismatch') : started;
  check('a ?v= of another version is turned away, naming both versions', text.includes(`version ${PROTOCOL_VERSION}`) && text.includes(`v=${other}`), text);
}

/** The same messages work over MessagePack: a zone published in MessagePack reaches a JSON subscriber intact. */
async function checkMessagePack(url: string): Promise<void> {
  const { MessagePackHubProtocol } = await import('@microsoft/signalr-protocol-msgpack');
  const packed = new signalR.HubConnectionBuilder()
    .withUrl(`${url}/hub`, { transport: signalR.HttpTransportType.WebSockets })
    .withHubProtocol(new MessagePackHubProtocol())
    .configureLogging(signalR.LogLevel.None)
    .build();
  await withTimeout(packed.start(), 10_000, 'connect (MessagePack)');
  const listener = await connect(url);
  const got = new Promise<unknown>((resolve) => listener.on('NoFlyZone', resolve));
  await hello(listener, 'mp-listener', 'external');
  await listener.invoke('Subscribe', { topics: ['NoFlyZone'] });
  const welcome = (await packed.invoke('Hello', EXAMPLES.Hello[0])) as { protocolVersion: number };
  check('Hello over MessagePack is answered with a Welcome', welcome.protocolVersion === PROTOCOL_VERSION);
  const zone = EXAMPLES.NoFlyZone[1];
  await packed.invoke('PublishNoFlyZone', zone);
  const received = await withTimeout(got, 5_000, 'NoFlyZone from a MessagePack publisher');
  check('a MessagePack publisher reaches a JSON subscriber with the same message', JSON.stringify(received) === JSON.stringify({ ...(zone as object), issuedBy: (EXAMPLES.Hello[0] as { ownerId: string }).ownerId }), JSON.stringify(received));
  await Promise.all([packed.stop(), listener.stop()]);
}

/** Waits until `pick` finds something in `list` (filled by handlers), within a bound. */
async function waitFor<T>(list: T[], pick: (item: T) => boolean, ms: number, what: string): Promise<T> {
  const deadline = Date.now() + ms;
  for (;;) {
    const found = list.find(pick);
    if (found !== undefined) return found;
    if (Date.now() > deadline) throw new Error(`${what}: not within ${ms} ms`);
    await new Promise((r) => setTimeout(r, 20));
  }
}

/** The hand-over rules of the Ownership section, with a worker of our own (the hub runs none). */
async function checkHandover(url: string): Promise<void> {
  const changes: OwnershipChanged[] = [];
  const monitor = await connect(url);
  monitor.on('OwnershipChanged', (c: OwnershipChanged) => changes.push(c));
  await hello(monitor, 'docs-monitor', 'external');
  await monitor.invoke('Subscribe', { topics: ['OwnershipChanged'] });

  const adoptions: unknown[] = [];
  const worker = await connect(url);
  worker.on('AdoptAgents', (a: unknown) => adoptions.push(a));
  await hello(worker, 'docs-worker', 'worker', { capacity: 10 });

  const tab = await connect(url);
  await hello(tab, 'tab-7f3a', 'tab');
  const first = (await tab.invoke('Announce', announcement('vtol-1', 'tab-7f3a', 'tab'))) as { epoch: number };
  await tab.invoke('PublishState', state('vtol-1', 1, first.epoch));
  await tab.stop(); // a clean close: hand-over at once

  const adopted = await waitFor(adoptions, () => true, 5_000, 'AdoptAgents after the owner closed');
  const valid = validate('AdoptAgents', CLIENT_METHODS.AdoptAgents, adopted);
  check('a clean close hands the agent to a worker with an AdoptAgents that passes its schema', valid.ok, valid.ok ? '' : valid.error);
  if (!valid.ok) return;
  const entry = valid.value.agents[0];
  check(
    'the adoption carries the new owner, a higher epoch, the last state and its hub time',
    valid.value.reason === 'owner-left' && entry.announcement.ownerId === 'docs-worker' && (entry.announcement.epoch ?? 0) > first.epoch &&
      entry.state.seq === 1 && typeof entry.receivedAt === 'number',
    JSON.stringify(valid.value),
  );
  const workerEpoch = entry.announcement.epoch ?? 0;
  const change = await waitFor(changes, (c) => c.id === 'vtol-1' && c.reason === 'owner-left', 5_000, 'OwnershipChanged owner-left');
  check('subscribers see OwnershipChanged (owner-left) to the worker', change.ownerId === 'docs-worker' && change.epoch === workerEpoch && change.previousOwnerId === 'tab-7f3a', JSON.stringify(change));
  const workerState = await refusal(worker, 'PublishState', state('vtol-1', 2, workerEpoch));
  check('the worker publishes under the new epoch', workerState === '(accepted)', workerState);

  // The tab comes back with the same ownerId: Hello alone reclaims its agents.
  const back = await connect(url);
  await hello(back, 'tab-7f3a', 'tab');
  const reclaimed = await waitFor(changes, (c) => c.id === 'vtol-1' && c.reason === 'reclaimed', 5_000, 'OwnershipChanged reclaimed');
  const snapshot = (await back.invoke('Subscribe', { topics: ['AgentState'] })) as { agents: Array<{ announcement: { id: string; ownerId: string }; epoch: number }> };
  const mine = snapshot.agents.find((a) => a.announcement.id === 'vtol-1');
  check('a tab that says Hello again reclaims its agent at a higher epoch, and its snapshot says so',
    reclaimed.ownerId === 'tab-7f3a' && reclaimed.epoch > workerEpoch && mine?.announcement.ownerId === 'tab-7f3a' && mine.epoch === reclaimed.epoch,
    `${JSON.stringify(reclaimed)} ${JSON.stringify(mine)}`);
  const stale = await refusal(worker, 'PublishState', state('vtol-1', 3, workerEpoch));
  check('the former owner is refused after the reclaim', stale !== '(accepted)' && stale.startsWith('AgentState: id: '), stale);

  // ReleaseAgents (the page's example) hands it over on purpose.
  const before = adoptions.length;
  const released = await refusal(back, 'ReleaseAgents', EXAMPLES.ReleaseAgents[0]);
  check('the ReleaseAgents example is accepted', released === '(accepted)', released);
  await waitFor(adoptions.slice(before), () => true, 5_000, 'AdoptAgents after ReleaseAgents').then(
    () => check('ReleaseAgents gives the agent to the worker at once', true),
    (error: Error) => check('ReleaseAgents gives the agent to the worker at once', false, error.message),
  );
  await Promise.all([monitor.stop(), worker.stop(), back.stop()]);
}

interface SnippetRun {
  name: string;
  command: string;
  args: string[];
}

/** Runs a snippet until it has printed the Hello answer and a state of `agentId`, or the time is up. */
function runSnippet(run: SnippetRun, agentId: string, timeoutMs = 60_000): Promise<void> {
  return new Promise((resolve) => {
    const child = spawn(run.command, run.args, { cwd: REPO_ROOT, stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '';
    let done = false;
    const statePattern = new RegExp(`^${agentId} seq=\\d+ at \\[-?[\\d.]+, -?[\\d.]+, -?[\\d.]+\\] m, hold$`, 'm');
    const finish = (ok: boolean, detail: string) => {
      if (done) return;
      done = true;
      clearTimeout(timer);
      child.kill('SIGKILL');
      check(`${run.name} snippet connects, says Hello, subscribes and prints AgentState`, ok, detail);
      resolve();
    };
    const tail = () => (out.length > 2_000 ? `...${out.slice(-2_000)}` : out);
    const timer = setTimeout(() => finish(false, `timed out after ${timeoutMs} ms; output:\n${tail()}`), timeoutMs);
    const onData = (chunk: Buffer) => {
      out += chunk.toString();
      if (out.includes('connected to world San Francisco waterfront') && /agents in the world now/.test(out) && statePattern.test(out)) {
        finish(true, '');
      }
    };
    child.stdout.on('data', onData);
    child.stderr.on('data', (chunk: Buffer) => (out += chunk.toString()));
    child.once('error', (error) => finish(false, String(error)));
    child.once('exit', (code) => finish(false, `exited with ${code}; output:\n${tail()}`));
  });
}

/** The Java snippet's classpath, built with Maven (without blocking the event loop, so open connections keep
 * their keep-alives); undefined (and a failure) when that does not work. */
async function buildJava(): Promise<string | undefined> {
  const project = join(REPO_ROOT, 'packages/protocol/test/live/java');
  const args = ['-q', '-B', '-Dstyle.color=never', 'compile', 'dependency:build-classpath', '-Dmdep.outputFile=target/classpath.txt'];
  const result = await new Promise<{ code: number | null; output: string }>((resolve) => {
    const child = spawn('mvn', args, { cwd: project, stdio: ['ignore', 'pipe', 'pipe'] });
    let output = '';
    child.stdout.on('data', (c: Buffer) => (output += c.toString()));
    child.stderr.on('data', (c: Buffer) => (output += c.toString()));
    const timer = setTimeout(() => child.kill('SIGKILL'), 300_000);
    child.once('error', (error) => resolve({ code: -1, output: String(error) }));
    child.once('exit', (code) => {
      clearTimeout(timer);
      resolve({ code, output });
    });
  });
  if (result.code !== 0) {
    check('the Java snippet compiles', false, result.output.slice(-2_000));
    return undefined;
  }
  check('the Java snippet compiles', true);
  return `${join(project, 'target/classes')}:${readFileSync(join(project, 'target/classpath.txt'), 'utf8').trim()}`;
}

async function checkSnippets(url: string): Promise<void> {
  const classpath = await buildJava();
  // An agent that keeps flying, so every snippet has states to print.
  const publisher = await connect(url);
  await hello(publisher, 'snippet-publisher', 'external');
  await publisher.invoke('Announce', announcement('snippet-agent-1', 'snippet-publisher', 'external'));
  let seq = 1;
  const ticker = setInterval(() => {
    publisher.send('PublishStates', { states: [state('snippet-agent-1', seq++)] }).catch(() => undefined);
  }, 100);
  try {
    const hubUrl = `${url}/hub`;
    const python = join(REPO_ROOT, '.venv/bin/python');
    if (existsSync(python)) {
      await runSnippet({ name: 'Python', command: python, args: [join(SNIPPETS, 'cam_demo.py'), hubUrl] }, 'snippet-agent-1');
      const msgpack = join(REPO_ROOT, 'packages/protocol/test/live/msgpack_demo.py');
      await runSnippet({ name: 'Python (MessagePack)', command: python, args: [msgpack, hubUrl] }, 'snippet-agent-1');
    } else {
      check('Python snippet (needs .venv with pysignalr: scripts/ensure-deps.sh)', false);
    }
    await runSnippet({ name: 'JavaScript', command: process.execPath, args: [join(SNIPPETS, 'demo.mjs'), hubUrl] }, 'snippet-agent-1');
    if (classpath) await runSnippet({ name: 'Java', command: 'java', args: ['-cp', classpath, 'CamDemo', hubUrl] }, 'snippet-agent-1');
    console.log('skip C# snippet: no .NET SDK on this machine');
  } finally {
    clearInterval(ticker);
    await publisher.stop();
  }
}

const sections: Array<[string, (url: string) => Promise<void>, Record<string, string>?]> = [
  ['refusal texts', checkRefusals],
  ['states sent without waiting', checkSentStates],
  ['hand-over', checkHandover, { CAM_WORKERS: '0' }],
  ['examples', checkExamples],
  ['size limit', checkSizeLimit],
  ['?v= version check', checkQueryVersion],
  ['MessagePack', checkMessagePack],
  ['snippets', checkSnippets],
];
// Each section gets a hub of its own, so agents left behind by one (or adopted by the embedded worker)
// cannot change what the next one sees.
for (const [name, run, env] of sections) {
  // Every role for anonymous connections: these checks say Hello as workers and services (the role
  // checks have their own suite, apps/hub/test/adversarial).
  const hub = await startHubProcess(REPO_ROOT, { CAM_ANON_ROLES: 'viewer,pilot,operator,service,worker,bridge', ...env });
  console.log(`== ${name} (hub at ${hub.url})`);
  const before = failures.length;
  try {
    await run(hub.url);
  } catch (error) {
    check(`${name}: the checks ran to the end`, false, error instanceof Error ? (error.stack ?? error.message) : String(error));
  } finally {
    await hub.stop();
  }
  if (failures.length > before) console.log(`-- hub log (last 3000 characters)\n${hub.log().slice(-3_000)}`);
}
if (failures.length > 0) {
  console.log(`\n${failures.length} check(s) failed:\n- ${failures.join('\n- ')}`);
  process.exit(1);
}
console.log('\nall checks passed');
