import { el, toast } from '../ui/dom';
import { fetchRuns, fetchScenarios, startScenario, ScenarioStartError, type ScenarioEntry, type ScenarioRunInfo } from './scenarioApi';

// The scenario panel: the server's scenarios (from the hub), or a file of one's own, started live
// on the hub. The run belongs to the hub (a runner process it starts), so closing this tab does
// not end it; a bad file's problems are listed with their line and field.

export class ScenarioPanel {
  readonly section: HTMLElement;
  private readonly pick: HTMLSelectElement;
  private readonly about: HTMLElement;
  private readonly issues: HTMLElement;
  private readonly message: HTMLElement;
  private readonly runsList: HTMLElement;
  private entries: ScenarioEntry[] = [];
  runs: ScenarioRunInfo[] = [];
  /** The problems of the last refused start (line and field each). */
  lastIssues: string[] = [];

  constructor(private readonly hubUrl: string) {
    this.pick = el('select', { 'aria-label': 'scenario', 'data-testid': 'scenario-pick' });
    this.pick.addEventListener('change', () => this.showAbout());
    this.about = el('div', { class: 'row small', 'data-testid': 'scenario-about' });
    this.issues = el('ul', { class: 'issues', 'data-testid': 'scenario-issues' });
    this.message = el('div', { class: 'row small message', role: 'status', 'data-testid': 'scenario-message' });
    this.runsList = el('ul', { class: 'world', 'data-testid': 'scenario-runs' });
    const start = el('button', { type: 'button', text: 'Start', 'data-testid': 'scenario-start' });
    start.addEventListener('click', () => void this.start({ file: this.pick.value }).catch(() => undefined)); // shown in the panel
    const upload = el('input', { type: 'file', accept: '.json,.yaml,.yml,application/json', 'data-testid': 'scenario-upload', 'aria-label': 'scenario file' });
    upload.addEventListener('change', () => {
      const f = upload.files?.[0];
      if (f) void f.text().then((text) => this.start({ name: f.name, text })).catch(() => undefined); // shown in the panel
      upload.value = '';
    });
    const reload = el('button', { type: 'button', text: 'Reload', 'data-testid': 'scenario-reload' });
    reload.addEventListener('click', () => void this.load());
    this.section = el(
      'section',
      { 'data-testid': 'scenario-panel' },
      el('h2', { text: 'Scenarios' }),
      el('div', { class: 'row' }, this.pick, ' ', start, ' ', reload),
      this.about,
      el('label', { class: 'row small' }, 'Or a file of your own: ', upload),
      this.message,
      this.issues,
      el('h3', { text: 'Runs on the hub' }),
      this.runsList,
    );
    void this.load();
    setInterval(() => void this.refreshRuns(), 2_000);
  }

  async load(): Promise<void> {
    try {
      this.entries = await fetchScenarios(this.hubUrl);
      this.pick.replaceChildren(...this.entries.map((e) => el('option', { value: e.file, text: e.issues ? `${e.file} (invalid)` : `${e.name} (${e.file})` })));
      this.showAbout();
    } catch (err) {
      this.say(`Cannot list the server's scenarios: ${(err as Error).message}`, 'error');
    }
  }

  scenarioList(): ScenarioEntry[] {
    return this.entries.map((e) => ({ ...e }));
  }

  private showAbout(): void {
    const e = this.entries.find((x) => x.file === this.pick.value);
    if (!e) return void (this.about.textContent = 'No scenarios on this server.');
    this.about.textContent = e.issues
      ? `Invalid: ${e.issues[0]}`
      : `${e.agents} agents, ${e.convoys} convoys, ${Math.round(e.duration ?? 0)} s${e.description ? ` — ${e.description}` : ''}`;
  }

  private say(text: string, kind: 'info' | 'error' = 'info'): void {
    this.message.textContent = text;
    this.message.dataset.kind = kind;
    if (kind === 'error') toast(text.split('\n')[0], 'error');
  }

  /** Starts a run; a refusal lists its problems (line and field) in the panel and rejects. */
  async start(req: { file: string } | { name: string; text: string }): Promise<ScenarioRunInfo> {
    this.issues.replaceChildren();
    this.lastIssues = [];
    try {
      const run = await startScenario(this.hubUrl, req);
      this.say(`Started ${run.name} (${run.id}): it runs on the hub for ${Math.round(run.duration)} s, with this tab closed too`);
      await this.refreshRuns();
      return run;
    } catch (err) {
      const issues = err instanceof ScenarioStartError ? err.issues : [];
      this.lastIssues = issues;
      this.say(err instanceof ScenarioStartError ? err.message.split('\n')[0] : (err as Error).message, 'error');
      this.issues.replaceChildren(...issues.map((i) => el('li', { class: 'error', text: i })));
      throw err;
    }
  }

  async refreshRuns(): Promise<void> {
    try {
      this.runs = await fetchRuns(this.hubUrl);
    } catch {
      return; // the hub is away: the connection banner says so
    }
    this.runsList.replaceChildren(
      ...(this.runs.length === 0
        ? [el('li', { class: 'small', text: 'None started here yet.' })]
        : this.runs.map((r) => el('li', { 'data-run': r.id, 'data-status': r.status, text: `${r.id}: ${r.name} — ${r.status}${r.status === 'running' ? `, ${Math.max(0, Math.round(r.duration - (Date.now() - r.startedAt) / 1000))} s left` : ''}${r.error ? ` (${r.error.split('\n').pop()})` : ''}` }))),
    );
  }
}
