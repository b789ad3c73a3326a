import type { AgentState, ConvoyPlan, NoFlyZone, SarOperation, TopicName, TopicPayload } from '@cam/protocol';
import { AgentHost } from '@cam/sim';
import { convoyComms, type Scenario } from '../scenario/schema';
import { ConvoyService } from '../services/convoy';
import { ConflictRun, type ConflictFigures } from '../services/conflictRun';
import { WeatherRun, type WeatherFigures } from '../services/weatherRun';
import { SarService } from '../services/sar';
import { zoneToObstacle } from '../services/zones';
import { Metrics, type ActiveZone } from './metrics';
import { toEnu } from '../scenario/places';
import { buildReport, type Report } from './report';
import { makeTraffic } from './traffic';
import { InProcessBus } from './world';
import { VertiportRun, type VertiportRunFigures } from '../vertiports/run';

// Runs a scenario in one process, as fast as the machine allows, on simulation time only: the same scenario
// and seed give the same report, byte for byte.

export interface RunOptions {
  /** Called now and then with simulation time and duration, seconds. */
  onProgress?: (t: number, duration: number) => void;
  /** Every message the run publishes, in order, at simulation time t (seconds): what a recorder records. */
  onPublish?: (message: PublishedMessage, t: number) => void;
}

export type PublishedMessage = { [K in TopicName]: { topic: K; value: TopicPayload<K> } }[TopicName];

export interface RunResult {
  report: Report & { conflicts?: ConflictFigures; weather?: WeatherFigures; vertiports?: VertiportRunFigures };
  /** Wall-clock seconds the run took (not part of the report, which must not depend on the machine). */
  wallSeconds: number;
  speedup: number;
}

const SERVICE_ID = 'cam-runner';

export function runScenario(scenario: Scenario, options: RunOptions = {}): RunResult {
  const started = performance.now();
  const origin = scenario.world.origin;
  const host = new AgentHost({ dt: scenario.dt, publishHz: scenario.report.sampleHz, seed: scenario.seed, wind: scenario.weather?.wind });
  const bus = new InProcessBus(SERVICE_ID, origin, host);
  const conflictRun = scenario.services.conflicts ? new ConflictRun(bus, scenario.services.conflicts, host) : null;
  const weatherRun = scenario.weather ? new WeatherRun(bus, scenario.weather.cells.map((c) => ({ ...c, center: toEnu(c.center, origin) })), { margin: scenario.weather.margin, predict: scenario.weather.predict }, host) : null;

  const vertiportRun = scenario.vertiports ? new VertiportRun(bus, scenario.vertiports, scenario.seed, host) : null;
  for (const a of scenario.agents) {
    const position = toEnu(a.position, origin);
    host.spawn({ id: a.id, type: a.type, position, velocity: a.velocity, yaw: a.yaw, mode: a.mode });
    if (a.command) host.command(a.id, a.command);
    if (a.command) conflictRun?.commanded(a.id, a.command, 'scenario', position);
  }
  if (scenario.traffic) {
    for (const t of makeTraffic(scenario.traffic, toEnu(scenario.traffic.center, origin), scenario.seed)) {
      host.spawn({ id: t.id, type: t.type, position: t.position, mode: 'hold' });
      host.command(t.id, { kind: 'waypoints', waypoints: t.waypoints, loop: true });
      conflictRun?.commanded(t.id, { kind: 'waypoints', waypoints: t.waypoints, loop: true }, 'scenario', t.position);
    }
  }

  const svc = scenario.services;
  const convoyService = new ConvoyService(bus, { buffer: svc.convoy.buffer, approach: svc.convoy.approach, returnToNominal: svc.convoy.returnToNominal });
  const sarService = new SarService(bus, {
    ...svc.sar,
    spawn: svc.sar.spawn ? { count: svc.sar.spawn.count, base: toEnu(svc.sar.spawn.base, origin) } : undefined,
  });

  const sampleEvery = Math.max(1, Math.round(1 / (scenario.report.sampleHz * scenario.dt)));
  const metrics = new Metrics(scenario.report.separation, sampleEvery * scenario.dt, scenario.report.seriesPoints);
  const plans = new Map<string, ConvoyPlan>();
  const zones = new Map<string, NoFlyZone>();
  const activeZones = new Map<string, ActiveZone>();
  const operations = new Map<string, SarOperation>();

  // States as a live owner publishes them, each agent announced before its first state.
  const announced = new Set<string>();
  const publishStates = (states: AgentState[], publish: NonNullable<RunOptions['onPublish']>) => {
    for (const state of states) {
      if (!announced.has(state.id)) {
        announced.add(state.id);
        const value = { id: state.id, type: host.typeOf(state.id)!, ownerId: SERVICE_ID, ownerKind: 'service' as const, name: state.id, state };
        publish({ topic: 'AgentAnnouncement', value }, host.time);
      }
      publish({ topic: 'AgentState', value: state }, host.time);
    }
  };

  const drain = () => {
    // Handlers may publish more; keep going until the queue is empty.
    for (let guard = 0; bus.queue.length > 0; guard++) {
      if (guard > 100_000) throw new Error('runner: services keep publishing without end');
      const p = bus.queue.shift()!;
      if (options.onPublish && p.topic !== 'Spawn') options.onPublish(p, host.time);
      switch (p.topic) {
        case 'ConvoyPlan':
          plans.set(p.value.id, p.value);
          host.setConvoy(p.value);
          conflictRun?.onConvoyPlan(p.value);
          weatherRun?.onConvoyPlan(p.value);
          if (p.value.status === 'arrived') metrics.arrived(p.value.id, host.time);
          break;
        case 'AgentCommand':
          if (host.has(p.value.agentId)) host.command(p.value.agentId, p.value.command);
          if (host.has(p.value.agentId)) conflictRun?.onCommand(p.value);
          else bus.warn(`command for unknown agent ${p.value.agentId}`);
          break;
        case 'NoFlyZone': {
          const zone = p.value;
          zones.set(zone.id, zone);
          const exempt = sarService.exemptions().get(zone.id) ?? [];
          if (zone.active) activeZones.set(zone.id, { obstacle: zoneToObstacle(zone, origin), exempt: new Set(exempt) });
          else activeZones.delete(zone.id);
          metrics.zoneChanged(zone.id, host.time, zone.active, exempt);
          convoyService.onZone(zone);
          break;
        }
        case 'SarOperation':
          operations.set(p.value.id, p.value);
          sarService.onOperation(p.value);
          break;
        case 'VertiportSlotRequest':
          vertiportRun?.onRequest(p.value);
          break;
        case 'VertiportSlot':
          vertiportRun?.onSlot(p.value);
          break;
        case 'Vertiport':
        case 'Spawn':
          break;
      }
    }
  };

  for (const c of scenario.convoys) {
    convoyService.form({
      id: c.id,
      leaderId: c.leader,
      members: c.members,
      route: c.route.map((p) => toEnu(p, origin)),
      speed: c.speed,
      params: c.params,
      comms: convoyComms(scenario, c),
    });
  }
  drain();

  const events = [...scenario.events].map((e, i) => ({ e, i })).sort((a, b) => a.e.at - b.e.at || a.i - b.i);
  let next = 0;
  const ticks = Math.round(scenario.duration / scenario.dt);
  const progressEvery = Math.max(1, Math.floor(ticks / 200));
  for (let tick = 0; tick < ticks; tick++) {
    const t = host.time;
    while (next < events.length && events[next].e.at <= t + 1e-9) {
      const { e } = events[next++];
      if (e.sar) {
        const area = e.sar.area ?? { kind: 'circle' as const, center: e.sar.center!, radius: e.sar.radius! };
        bus.publishSarOperation({
          id: e.sar.id,
          name: e.sar.name ?? e.sar.id,
          area,
          status: 'announced',
          start: Math.round(t * 1000),
          end: Math.round((t + e.sar.minutes * 60) * 1000),
          issuedBy: 'scenario',
        });
      } else if (e.zone) bus.publishNoFlyZone(e.zone);
      else if (e.liftZone) {
        const z = zones.get(e.liftZone);
        if (z) bus.publishNoFlyZone({ ...z, active: false });
        else bus.warn(`liftZone: no zone ${e.liftZone}`);
      } else if (e.command) {
        if (host.has(e.command.agent)) host.command(e.command.agent, e.command.command);
        if (host.has(e.command.agent)) conflictRun?.commanded(e.command.agent, e.command.command, 'scenario');
        else bus.warn(`command event: unknown agent ${e.command.agent}`);
      }
    }
    drain();
    host.step();
    if ((tick + 1) % sampleEvery === 0) {
      convoyService.tick();
      sarService.tick();
      conflictRun?.sample(sampleEvery * scenario.dt);
      weatherRun?.sample(sampleEvery * scenario.dt);
      vertiportRun?.sample();
      drain();
      const due = host.takeDue();
      if (options.onPublish) publishStates(due, options.onPublish);
      metrics.sample(host.time, host.states(), [...plans.values()], [...activeZones.values()]);
    }
    if (options.onProgress && (tick + 1) % progressEvery === 0) options.onProgress(host.time, scenario.duration);
  }
  options.onProgress?.(host.time, scenario.duration);

  const report = buildReport({
    scenario,
    metrics,
    plans: scenario.convoys.map((c) => plans.get(c.id)!).filter(Boolean),
    replans: convoyService.replans,
    operations: sarService.operations,
    warnings: bus.warnings,
    agents: host.ids().length,
    endTime: host.time,
    links: new Map(scenario.convoys.map((c) => [c.id, host.linkStats(c.id)] as const)),
  });
  const wallSeconds = (performance.now() - started) / 1000;
  const extra = { ...(conflictRun ? { conflicts: conflictRun.figures() } : {}), ...(weatherRun ? { weather: weatherRun.figures(convoyService.replans) } : {}), ...(vertiportRun ? { vertiports: vertiportRun.figures(host.time) } : {}) };
  return { report: { ...report, ...extra }, wallSeconds, speedup: scenario.duration / Math.max(wallSeconds, 1e-9) };
}

