import type { ConvoyPlan } from '@cam/protocol';
import type { LinkStats } from '@cam/sim';
import { routeLength } from '../geometry/route';
import type { Scenario } from '../scenario/schema';
import type { ReplanRecord } from '../services/convoy';
import type { OperationRecord } from '../services/sar';
import type { Metrics } from './metrics';

// The scenario report: plain JSON, numbers rounded so that it reads well and compares byte for byte.

const r = (x: number, d = 3): number => Math.round(x * 10 ** d) / 10 ** d;

export interface ReportInput {
  scenario: Scenario;
  metrics: Metrics;
  plans: ConvoyPlan[];
  replans: ReplanRecord[];
  operations: OperationRecord[];
  warnings: string[];
  agents: number;
  endTime: number;
  /** What the links of each convoy did (absent or undefined: perfect links, nothing simulated). */
  links?: ReadonlyMap<string, LinkStats | undefined>;
}

/** The report's figures of a convoy's links: fraction delivered, and the age of the neighbour states used, seconds. */
function linkFigures(stats: LinkStats | undefined) {
  if (!stats) return null;
  return {
    sent: stats.sent,
    delivered: stats.delivered,
    deliveredFraction: stats.sent > 0 ? r(stats.delivered / stats.sent, 4) : null,
    statesUsed: stats.used,
    meanAge: r(stats.meanAge, 3),
    p95Age: r(stats.p95Age, 3),
  };
}

export function buildReport(input: ReportInput) {
  const { scenario, metrics, plans } = input;
  const convoys = plans.map((plan) => {
    const spec = scenario.convoys.find((c) => c.id === plan.id);
    const figures = metrics.convoyFigures(plan.id);
    const nominalLength = routeLength(plan.nominalRoute);
    // Time to reach the arrival circle along the nominal route at cruise speed: what the reroute is compared with.
    const arrivalRadius = spec?.arrivalRadius ?? 0;
    const nominalTime = Math.max(0, nominalLength - arrivalRadius) / plan.speed;
    const arrivedAt = figures?.arrivedAt ?? null;
    return {
      id: plan.id,
      leader: plan.leaderId,
      members: plan.members,
      speed: plan.speed,
      params: plan.params,
      comms: plan.comms ?? null,
      links: linkFigures(input.links?.get(plan.id)),
      status: plan.status,
      cohesion: figures?.cohesion ?? null,
      polarisation: figures?.polarisation ?? null,
      minSeparation: figures?.minSeparation ?? null,
      separationOk: figures ? figures.minSeparation.value >= plan.params.minSeparation : null,
      route: {
        nominalLength: r(nominalLength, 1),
        nominalTime: r(nominalTime, 2),
        leaderFlown: figures?.leaderFlown ?? null,
        extraDistance: figures && arrivedAt !== null ? r(figures.leaderFlown - Math.max(0, nominalLength - arrivalRadius), 1) : null,
        arrivedAt,
        delay: arrivedAt === null ? null : r(arrivedAt - nominalTime, 2),
        arrivalRadius,
        revisions: plan.revision,
        /** The route of the last plan, metres ENU (rounded to 0.1 m). */
        lastRoute: plan.route.map((p) => p.map((x) => r(x, 1))),
        replans: input.replans
          .filter((p) => p.convoyId === plan.id)
          .map((p) => ({ t: r(p.t, 2), revision: p.revision, status: p.status, avoiding: p.avoiding, remainingLength: r(p.routeLength, 1) })),
      },
    };
  });
  const zones = metrics.zoneFigures();
  return {
    scenario: scenario.name,
    seed: scenario.seed,
    duration: scenario.duration,
    simulated: r(input.endTime, 3),
    dt: scenario.dt,
    agents: input.agents,
    convoys,
    separation: metrics.separationFigures(),
    zones: zones.zones,
    intrusions: { count: zones.intrusions, seconds: zones.intrusionSeconds },
    sar: input.operations.map((o) => ({
      id: o.id,
      units: o.units,
      pattern: o.pattern,
      trackSpacing: r(o.spacing, 2),
      trackLengths: o.trackLengths.map((x) => r(x, 1)),
      activatedAt: r(o.activatedAt, 2),
      endedAt: o.endedAt === undefined ? null : r(o.endedAt, 2),
      endReason: o.endReason ?? null,
      coverage: r(o.coverage, 4),
      coverageTime: o.endedAt === undefined ? null : r(o.endedAt - o.activatedAt, 2),
    })),
    warnings: input.warnings,
    parameters: { services: scenario.services, report: scenario.report, world: scenario.world, traffic: scenario.traffic ?? null },
  };
}

export type Report = ReturnType<typeof buildReport>;
