import './style.css';
import { App } from './app';
import { installHook } from './hook';
import { claimIdentity } from './identity';
import { Renderer } from './render';
import { Input } from './ui/input';
import { Panels } from './ui/panels';
import { MetricsPanel } from './ui/metricsPanel';
import { ReplayController } from './replay/controller';
import { installTimelineBar } from './replay/timelineBar';
import { Cockpit } from './cockpit/cockpit';
import { ConvoyPanel } from './convoy-panel/convoyPanel';
import { convoyHook } from './convoy-panel/hook';
import { ScenarioPanel } from './scenario-panel/scenarioPanel';
import { scenarioHook } from './scenario-panel/hook';
import { installVertiports } from './vertiports/index';

// Boot: identity, controller, renderer, input, panels, the test hook; then connect.

async function boot(): Promise<void> {
  const identity = await claimIdentity();
  const params = new URLSearchParams(location.search);
  // ?hub=<url> points the tab at another hub; default: the one that served the page.
  const hubUrl = new URL(params.get('hub') ?? '/hub', location.href).toString();
  const app = new App(identity, hubUrl);
  const canvas = document.getElementById('view') as HTMLCanvasElement;
  const ratio = Number(params.get('pixelRatio'));
  const renderer = new Renderer(canvas, document.getElementById('labels')!, app, { pixelRatio: ratio > 0 && ratio <= 4 ? ratio : undefined, fleet: fleetParam(params.get('fleet')), lod: params.get('lod') !== 'off', staticCache: params.get('static') !== 'direct', staticCopy: params.get('static') === 'blit' ? 'blit' : undefined });
  const input = new Input(canvas, renderer);
  const panels = new Panels(app, renderer, input);
  input.handlers = {
    flyTo: (ids, [x, y]) => {
      const altitude = Number((document.querySelector('input[name=altitude]') as HTMLInputElement | null)?.value) || 120;
      void panels.commandSelected(() => ({ kind: 'waypoints', waypoints: [[x, y, altitude]] }));
      void ids;
    },
    spawnAt: (type, count, [x, y]) => {
      const altitude = type === 'vtol' ? 100 : 50;
      void panels.spawnMany(type, count, [x, y, altitude]);
    },
    selectionChanged: () => undefined,
  };
  const metrics = new MetricsPanel(app, new URL('/metrics', hubUrl).toString());
  const replay = new ReplayController(app, renderer, metrics);
  installTimelineBar(replay);
  const cockpit = new Cockpit(app, renderer, replay, canvas, document.getElementById('panels')!);
  const panelsRoot = document.getElementById('panels')!;
  const convoyPanel = new ConvoyPanel(app, renderer, cockpit.tools);
  panelsRoot.insertBefore(convoyPanel.section, panelsRoot.querySelector('[data-testid=sar-panel]'));
  const scenarioPanel = new ScenarioPanel(hubUrl);
  panelsRoot.insertBefore(scenarioPanel.section, convoyPanel.section);
  installHook(app, renderer, replay, metrics, { ...cockpit.hook(), ...convoyHook(app, () => [...renderer.selected]), ...scenarioHook(scenarioPanel) });
  installVertiports(app, renderer);
  const maxFps = Number(params.get('maxFps'));
  if (maxFps > 0) renderer.maxFps = maxFps;
  app.start();
  renderer.start();
  // Leaving (close, reload, navigation): a clean goodbye, so the others see it at once.
  window.addEventListener('pagehide', () => void app.link.stop().catch(() => undefined));
  window.addEventListener('pageshow', (e) => {
    if (e.persisted && !replay.player) app.link.restart();
  });
}

boot().catch((err: unknown) => {
  const banner = document.getElementById('banner');
  if (banner) {
    banner.hidden = false;
    banner.textContent = `CAM Sim could not start: ${(err as Error).message}`;
  }
  console.error(err);
});

/** `?fleet=naive` (a Mesh per agent) or `?fleet=full` (every instance rewritten every frame): the benchmarks' baselines. */
function fleetParam(value: string | null): 'naive' | 'full' | undefined {
  return value === 'naive' || value === 'full' ? value : undefined;
}
