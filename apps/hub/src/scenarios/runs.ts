import { spawn, type ChildProcess } from 'node:child_process';
import { mkdtemp, readFile, rm, writeFile } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { basename, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { CLI_MAIN } from '@cam/services/processes';
import { checkScenario, isScenarioFileName } from './catalog';

// Scenarios started from a browser run live on this hub as `cam run FILE --hub URL`, each in a
// child process of the hub: the runner flies the scenario's agents and plays its events, so the
// tab that started it can close and the run goes on until the scenario's end. When the hub runs
// the embedded convoy and SAR services, the runner gets --external-services: no second SAR or
// convoy service beside them (they adopt the scenario's convoy plans and SAR operations).

const EXIT_WITH_PARENT = fileURLToPath(new URL('../children/exit-with-parent.mjs', import.meta.url));
const MAX_TEXT = 1_000_000;

export interface ScenarioRun {
  id: string;
  /** The catalog file, or the uploaded file's name. */
  file: string;
  name: string;
  source: 'catalog' | 'upload';
  status: 'running' | 'finished' | 'failed' | 'stopped';
  /** The runner's ownerId on the hub (its agents' owner). */
  ownerId: string;
  startedAt: number;
  endedAt?: number;
  /** Simulated seconds of the scenario. */
  duration: number;
  exitCode?: number | null;
  /** The runner's last output lines when it failed. */
  error?: string;
}

export interface ScenarioRunsOptions {
  /** The server's scenarios folder. */
  dir: string;
  /** The hub's own URL (loopback), e.g. http://127.0.0.1:8080. */
  hubUrl: () => string;
  /** The hub runs the embedded services: runners must not start their own. */
  externalServices: boolean;
  /** A service token for each runner (CAM_TOKEN), when the hub authenticates. */
  token?: (sub: string) => Promise<string>;
  /** Runs at a time (default 4). */
  maxRunning?: number;
  /** Ended runs kept in the list, newest first (default 20); older ones are forgotten. */
  keepEnded?: number;
  log?: (message: string) => void;
}

/** A refusal the browser shows as is: its issues carry line and field. */
export class ScenarioRefused extends Error {
  constructor(message: string, readonly issues: string[], readonly status: number) {
    super(message);
  }
}

export type StartRequest = { file: string } | { name: string; text: string };

/** The runner's owner id for a scenario name, as `cam run --hub` derives it. */
export function runnerOwnerId(name: string): string {
  return `cam-run-${name.toLowerCase().replace(/[^a-z0-9]+/g, '-').replace(/^-|-$/g, '').slice(0, 60) || 'scenario'}`;
}

export class ScenarioRuns {
  private readonly runs = new Map<string, { run: ScenarioRun; child: ChildProcess; tmp?: string }>();
  private counter = 0;

  constructor(private readonly options: ScenarioRunsOptions) {}

  list(): ScenarioRun[] {
    return [...this.runs.values()].map((r) => ({ ...r.run }));
  }

  async start(req: StartRequest): Promise<ScenarioRun> {
    const running = [...this.runs.values()].filter((r) => r.run.status === 'running');
    if (running.length >= (this.options.maxRunning ?? 4)) throw new ScenarioRefused(`at most ${this.options.maxRunning ?? 4} scenarios run at a time; wait for one to end`, [], 429);
    let text: string;
    let file: string;
    let source: ScenarioRun['source'];
    if ('file' in req) {
      if (typeof req.file !== 'string' || !isScenarioFileName(req.file)) throw new ScenarioRefused(`file: must be the name of a .json or .yaml file of the server's scenarios, got ${JSON.stringify(req.file)}`, [], 400);
      file = req.file;
      source = 'catalog';
      try {
        text = await readFile(join(this.options.dir, file), 'utf8');
      } catch {
        throw new ScenarioRefused(`file: no scenario '${file}' on this server`, [], 404);
      }
    } else {
      if (typeof req.text !== 'string' || req.text.length === 0 || req.text.length > MAX_TEXT) throw new ScenarioRefused(`text: must be the scenario file's text, 1 to ${MAX_TEXT} characters`, [], 400);
      const name = typeof req.name === 'string' && req.name ? basename(req.name) : 'upload.json';
      file = isScenarioFileName(name) ? name : `${name.replace(/[^\w.-]+/g, '_').slice(0, 80)}.json`;
      source = 'upload';
      text = req.text;
    }
    const checked = checkScenario(text, file);
    if (!checked.ok) throw new ScenarioRefused(`scenario ${file} is invalid`, checked.issues, 422);
    const ownerId = runnerOwnerId(checked.entry.name ?? file);
    const clash = running.find((r) => r.run.ownerId === ownerId);
    if (clash) throw new ScenarioRefused(`scenario '${checked.entry.name}' is already running (run ${clash.run.id}); its runner's owner id ${ownerId} is taken`, [], 409);

    // The runner reads a file: uploads (and catalog files, so an edit mid-run changes nothing) go to a private temp folder.
    const tmp = await mkdtemp(join(tmpdir(), 'cam-scenario-'));
    const path = join(tmp, file);
    await writeFile(path, text);
    const id = `run-${++this.counter}`;
    const args = ['--import', EXIT_WITH_PARENT, CLI_MAIN, 'run', path, '--hub', this.options.hubUrl(), '--quiet', '--out', join(tmp, 'report.json')];
    if (this.options.externalServices) args.push('--external-services');
    const env: NodeJS.ProcessEnv = { ...process.env };
    if (this.options.token) env.CAM_TOKEN = await this.options.token(ownerId);
    const child = spawn(process.execPath, args, { stdio: ['ignore', 'ignore', 'pipe', 'ipc'], env });
    const run: ScenarioRun = { id, file, name: checked.entry.name ?? file, source, status: 'running', ownerId, startedAt: Date.now(), duration: checked.entry.duration ?? 0 };
    const tail: string[] = [];
    child.stderr?.on('data', (d: Buffer) => {
      for (const line of d.toString().split('\n')) if (line.trim()) tail.push(line);
      if (tail.length > 20) tail.splice(0, tail.length - 20);
    });
    child.once('exit', (code, signal) => {
      run.endedAt = Date.now();
      run.exitCode = code;
      if (run.status === 'running') run.status = code === 0 ? 'finished' : signal ? 'stopped' : 'failed';
      if (run.status === 'failed') run.error = tail.slice(-5).join('\n');
      this.options.log?.(`scenario ${run.name} (${id}) ${run.status}${code !== null ? ` (exit ${code})` : ''}`);
      void rm(tmp, { recursive: true, force: true });
      this.forgetOldEnded();
    });
    this.runs.set(id, { run, child, tmp });
    this.options.log?.(`scenario ${run.name} (${id}) started from ${source === 'upload' ? 'an upload' : file}${this.options.externalServices ? ', with the embedded services' : ''}`);
    return { ...run };
  }

  /** The list stays bounded: past `keepEnded` ended runs, the oldest ended ones go (running ones stay). */
  private forgetOldEnded(): void {
    const keep = this.options.keepEnded ?? 20;
    const ended = [...this.runs.entries()].filter(([, r]) => r.run.status !== 'running');
    // Map order is start order: the first ones are the oldest.
    for (const [id] of ended.slice(0, Math.max(0, ended.length - keep))) this.runs.delete(id);
  }

  /** Stops every running scenario (hub shutdown): the runners remove their agents as they go. */
  async stopAll(): Promise<void> {
    const waits: Promise<void>[] = [];
    for (const { run, child } of this.runs.values()) {
      if (run.status !== 'running' || child.exitCode !== null) continue;
      run.status = 'stopped';
      waits.push(new Promise((resolve) => child.once('exit', () => resolve())));
      child.kill('SIGTERM');
    }
    await Promise.all(waits);
  }
}
