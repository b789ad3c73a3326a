import type { ConvoyPlan, GeoPoint, NoFlyZone, SarOperation, Vec3 } from '@cam/protocol';
import { CamClient } from '@cam/client';
import { enuToGeodetic, geodeticToEnu } from '@cam/sim';
import { convoyComms, type Scenario } from '../scenario/schema';
import type { ReplanRecord } from '../services/convoy';
import type { OperationRecord } from '../services/sar';
import { zoneToObstacle } from '../services/zones';
import { Metrics, type ActiveZone } from '../runner/metrics';
import { toEnu } from '../scenario/places';
import { buildReport, type Report } from '../runner/report';
import { makeTraffic } from '../runner/traffic';
import { LiveHost } from './host';
import { startServices, type RunningServices } from './services';
import { envAccessToken, envToken } from '../auth/env-token';

// A scenario live against a hub, in real time: this runner owns the agents (ownerKind 'service'), the
// services run as their own hub client (here, or in another process with `cam services`), and browsers
// connected to the same hub watch it happen. The report is measured from what the hub delivered.

export interface LiveRunOptions {
  url: string;
  /** Run the convoy and SAR services in this process as their own client (default true). */
  services?: boolean;
  /** Leave the agents in the world at the end (a worker adopts them); default: remove them. */
  keep?: boolean;
  onProgress?: (t: number, duration: number) => void;
  log?: (message: string) => void;
}

export async function runLive(scenario: Scenario, options: LiveRunOptions): Promise<{ report: Report; wallSeconds: number }> {
  const log = options.log ?? ((m: string) => process.stderr.write(`cam run: ${m}\n`));
  const ownerId = `cam-run-${scenario.name.toLowerCase().replace(/[^a-z0-9]+/g, '-').replace(/^-|-$/g, '').slice(0, 60) || 'scenario'}`;
  const client = await CamClient.connect({ url: options.url, ownerId, ownerKind: 'service', name: `Scenario: ${scenario.name}`.slice(0, 80), ...envAccessToken() });
  const hubOrigin = client.world.origin;
  const place = rebaser(scenario.world.origin, hubOrigin, log);
  const live = await LiveHost.start({ client, ownerId, dt: scenario.dt, publishHz: scenario.report.sampleHz, seed: scenario.seed, warn: log });
  // Every owner flies in the hub's wind (the world it describes); a scenario's own wind cannot change it live.
  const scenarioWind = scenario.weather?.wind;
  if (scenarioWind && JSON.stringify(scenarioWind) !== JSON.stringify({ ...client.world.wind, epoch: undefined })) {
    log(`the scenario's wind is not the hub's (${client.world.wind ? JSON.stringify(client.world.wind) : 'still air'}): live, every owner flies in the hub's; start the hub with CAM_WIND to match`);
  }

  const plans = new Map<string, ConvoyPlan>();
  const zones = new Map<string, NoFlyZone>();
  const activeZones = new Map<string, ActiveZone>();
  const operations = new Map<string, SarOperation>();
  const replans: ReplanRecord[] = [];
  const records = new Map<string, OperationRecord>();
  const sampleMs = 1000 / scenario.report.sampleHz;
  const metrics = new Metrics(scenario.report.separation, sampleMs / 1000, scenario.report.seriesPoints);
  let t0 = performance.now();
  const elapsed = () => (performance.now() - t0) / 1000;

  client.on('ConvoyPlan', (plan) => {
    if (!scenario.convoys.some((c) => c.id === plan.id)) return;
    plans.set(plan.id, plan);
    const len = plan.route.reduce((s, p, i) => (i === 0 ? 0 : s + Math.hypot(p[0] - plan.route[i - 1][0], p[1] - plan.route[i - 1][1])), 0);
    replans.push({ convoyId: plan.id, t: elapsed(), revision: plan.revision, status: plan.status, avoiding: plan.avoiding ?? [], routeLength: len });
    if (plan.status === 'arrived') metrics.arrived(plan.id, elapsed());
  });
  client.on('SarOperation', (op) => {
    operations.set(op.id, op);
    const known = records.get(op.id);
    if (op.status === 'active' && !known) {
      const units = op.units ?? [];
      records.set(op.id, { id: op.id, units, pattern: units.length === 1 ? 'expanding-square' : 'parallel', spacing: 0, trackLengths: [], activatedAt: elapsed(), coverage: op.coverage ?? 0 });
      const zone = zones.get(op.id);
      if (zone?.active) activeZones.set(zone.id, { obstacle: zoneToObstacle(zone, hubOrigin), exempt: new Set(units) });
      metrics.zoneChanged(op.id, elapsed(), Boolean(zone?.active), units);
    } else if (known) {
      known.coverage = op.coverage ?? known.coverage;
      if (op.status === 'ended' && known.endedAt === undefined) {
        known.endedAt = elapsed();
        known.endReason = known.coverage >= 0.9999 ? 'covered' : 'tracks-flown';
      }
    }
  });
  client.on('NoFlyZone', (zone) => {
    zones.set(zone.id, zone);
    const exempt = operations.get(zone.id)?.units ?? [];
    if (zone.active) activeZones.set(zone.id, { obstacle: zoneToObstacle(zone, hubOrigin), exempt: new Set(exempt) });
    else activeZones.delete(zone.id);
    metrics.zoneChanged(zone.id, elapsed(), zone.active, exempt);
  });
  await client.subscribe({ topics: ['ConvoyPlan', 'SarOperation', 'NoFlyZone'] });

  // The agents, announced under this runner's identity.
  for (const a of scenario.agents) {
    await live.spawn({ id: a.id, type: a.type, position: place(toEnu(a.position, scenario.world.origin)), velocity: a.velocity, yaw: a.yaw, mode: a.mode }, a.name ?? a.id);
    if (a.command) live.command(a.id, a.command);
  }
  if (scenario.traffic) {
    const traffic = makeTraffic(scenario.traffic, toEnu(scenario.traffic.center, scenario.world.origin), scenario.seed);
    for (let i = 0; i < traffic.length; i += 100) {
      await Promise.all(
        traffic.slice(i, i + 100).map(async (t) => {
          await live.spawn({ id: t.id, type: t.type, position: place(t.position), mode: 'hold' }, t.id);
          live.command(t.id, { kind: 'waypoints', waypoints: t.waypoints.map(place), loop: true });
        }),
      );
    }
  }

  let services: RunningServices | null = null;
  const svc = scenario.services;
  if (options.services ?? true) {
    services = await startServices({
      url: options.url,
      ownerId: `${ownerId}-services`.slice(0, 128),
      adoptPlans: false,
      convoy: { buffer: svc.convoy.buffer, approach: svc.convoy.approach, returnToNominal: svc.convoy.returnToNominal },
      sar: { ...svc.sar, spawn: svc.sar.spawn ? { count: svc.sar.spawn.count, base: place(toEnu(svc.sar.spawn.base, scenario.world.origin)) } : undefined },
      log,
      ...envToken(),
    });
  }
  for (const c of scenario.convoys) {
    const route = c.route.map((p) => place(toEnu(p, scenario.world.origin)));
    const comms = convoyComms(scenario, c);
    if (services) services.convoy.form({ id: c.id, leaderId: c.leader, members: c.members, route, speed: c.speed, params: c.params, comms });
    else {
      // No services here: publish the plan ourselves; a `cam services` process adopts and replans it.
      const plan: ConvoyPlan = {
        id: c.id, leaderId: c.leader, members: c.members, nominalRoute: route, route, revision: 0,
        params: { beta: 1, sigma: 250, spacing: 80, minSeparation: 30, ...c.params }, speed: c.speed, status: 'enroute',
        ...(comms ? { comms } : {}),
      };
      await client.publishConvoyPlan(plan);
      for (const agentId of c.members) await client.sendCommand({ agentId, command: { kind: 'convoy', convoyId: c.id }, issuedBy: ownerId });
    }
  }

  t0 = performance.now();
  const timers: NodeJS.Timeout[] = [];
  for (const e of scenario.events) {
    timers.push(
      setTimeout(() => {
        const fail = (err: Error) => log(`event at ${e.at} s: ${err.message}`);
        if (e.sar) {
          const now = client.hubNow();
          const area = e.sar.area ?? { kind: 'circle' as const, center: e.sar.center!, radius: e.sar.radius! };
          // The scenario's SAR quadrotors are named, so services running elsewhere (the hub's embedded ones) task them.
          const units = scenario.services.sar.units;
          client.publishSarOperation({ id: e.sar.id, name: e.sar.name ?? e.sar.id, area, status: 'announced', start: Math.round(now), end: Math.round(now + e.sar.minutes * 60_000), ...(units.length > 0 ? { units } : {}), issuedBy: ownerId }).catch(fail);
        } else if (e.zone) client.publishNoFlyZone({ ...e.zone, issuedBy: ownerId }).catch(fail);
        else if (e.liftZone) {
          const z = zones.get(e.liftZone);
          if (z) client.publishNoFlyZone({ ...z, active: false }).catch(fail);
          else log(`liftZone: no zone ${e.liftZone}`);
        } else if (e.command) client.sendCommand({ agentId: e.command.agent, command: e.command.command, issuedBy: ownerId }).catch(fail);
      }, e.at * 1000),
    );
  }
  const sampler = setInterval(() => metrics.sample(elapsed(), live.allStates(), [...plans.values()], [...activeZones.values()]), sampleMs);
  const progress = setInterval(() => options.onProgress?.(Math.min(elapsed(), scenario.duration), scenario.duration), 250);
  await new Promise((resolve) => setTimeout(resolve, scenario.duration * 1000));
  clearInterval(sampler);
  clearInterval(progress);
  timers.forEach(clearTimeout);
  options.onProgress?.(scenario.duration, scenario.duration);

  const report = buildReport({
    scenario,
    metrics,
    plans: scenario.convoys.map((c) => plans.get(c.id)).filter((p): p is ConvoyPlan => p !== undefined),
    replans,
    operations: [...records.values()].map((r) => {
      const own = services?.sar.operations.find((o) => o.id === r.id);
      return own ? { ...r, pattern: own.pattern, spacing: own.spacing, trackLengths: own.trackLengths, endReason: own.endReason ?? r.endReason } : r;
    }),
    warnings: [],
    agents: live.host.ids().length,
    endTime: elapsed(),
  });
  await services?.close({ removeUnits: !options.keep });
  await live.stop(!options.keep);
  await client.close();
  return { report, wallSeconds: elapsed() };
}

/** Maps ENU metres around the scenario's origin to ENU around the hub's (the identity when they agree). */
function rebaser(from: GeoPoint, to: GeoPoint, log: (m: string) => void): (v: Vec3) => Vec3 {
  const offset = geodeticToEnu(from, to);
  if (Math.hypot(offset[0], offset[1], offset[2]) < 0.01) return (v) => v;
  log(`the hub's world origin differs from the scenario's by ${Math.hypot(offset[0], offset[1]).toFixed(0)} m; positions are converted`);
  return (v) => {
    const g = enuToGeodetic(v, from);
    const e = geodeticToEnu(g, to);
    return [e[0], e[1], v[2]];
  };
}
