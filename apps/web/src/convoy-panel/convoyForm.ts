import { ConvoyPlan as ConvoyPlanSchema, validate, type ConvoyParams, type ConvoyPlan, type Vec3 } from '@cam/protocol';

// Building the convoy plan a tab publishes (PublishConvoyPlan): members from the selection, a
// leader among them, the route drawn on the map (from the leader's position through the clicked
// waypoints), speed and the N-convoy parameters. Errors name the field and its limit; the plan is
// checked against the protocol schema before it leaves. Pure: no DOM, no network.

export interface FormConvoyRequest {
  /** Default: `convoy-<n>` unused in the world. */
  id?: string;
  /** Agent ids, leader included (default: the selection). */
  members?: string[];
  /** Default: the first member. */
  leaderId?: string;
  /** Waypoints, ENU metres; the route starts at the leader's position. */
  route: Vec3[];
  /** Cruise speed, m/s. */
  speed: number;
  params?: Partial<ConvoyParams>;
}

/** Where the defaults come from: the paper's values used by the Oracle Park scenario. */
export const CONVOY_DEFAULTS: Required<Pick<ConvoyParams, 'beta' | 'sigma' | 'spacing' | 'minSeparation' | 'coupling'>> = {
  beta: 1,
  sigma: 250,
  spacing: 80,
  minSeparation: 30,
  coupling: 'mean',
};

export const CONVOY_LIMITS = {
  speed: [1, 150],
  beta: [0, 20],
  sigma: [10, 5_000],
  spacing: [5, 2_000],
  minSeparation: [1, 1_000],
  altitude: [5, 3_000],
  waypoints: [1, 200],
} as const;

/** What each parameter means, shown beside its field in the panel. */
export const CONVOY_HELP: Record<string, string> = {
  beta: 'β, alignment (consensus) gain, 1/s: how strongly each member matches its neighbours’ velocity',
  coupling: 'mean: the consensus term is averaged over the connected members within σ; sum: eq. (1) as written, summed',
  sigma: 'σ, m: support radius of φ; members farther apart than σ do not influence each other (φ = 1 below σ/2)',
  spacing: 'm: the distance the attraction and repulsion terms keep between neighbours',
  minSeparation: 'm: members closer than this repel each other strongly',
  speed: 'm/s: the leader’s cruise speed along the route',
};

function checkNumber(field: string, value: unknown, [min, max]: readonly [number, number], unit: string): number {
  if (typeof value !== 'number' || !Number.isFinite(value) || value < min || value > max) {
    throw new Error(`formConvoy: ${field}: must be ${unit} from ${min} to ${max}, got ${JSON.stringify(value)}`);
  }
  return value;
}

export interface ConvoyWorld {
  /** Latest known position of an agent, undefined when the tab does not know it. */
  position(id: string): Vec3 | undefined;
  /** Ids of convoys in the world (for a free default id). */
  convoyIds(): Iterable<string>;
}

export function freeConvoyId(world: ConvoyWorld, prefix = 'convoy'): string {
  const taken = new Set(world.convoyIds());
  for (let n = 1; ; n++) if (!taken.has(`${prefix}-${n}`)) return `${prefix}-${n}`;
}

export function buildConvoyPlan(req: FormConvoyRequest, world: ConvoyWorld): ConvoyPlan {
  const members = [...new Set(req.members ?? [])];
  if (members.length < 2) throw new Error(`formConvoy: members: a convoy needs at least 2 members (select them first), got ${members.length}`);
  if (members.length > 200) throw new Error(`formConvoy: members: at most 200, got ${members.length}`);
  for (const m of members) if (!world.position(m)) throw new Error(`formConvoy: members: no agent '${m}'`);
  const leaderId = req.leaderId ?? members[0];
  if (!members.includes(leaderId)) throw new Error(`formConvoy: leaderId: '${leaderId}' is not one of the members`);
  if (!Array.isArray(req.route) || req.route.length < CONVOY_LIMITS.waypoints[0] || req.route.length > CONVOY_LIMITS.waypoints[1]) {
    throw new Error(`formConvoy: route: must be ${CONVOY_LIMITS.waypoints[0]} to ${CONVOY_LIMITS.waypoints[1]} waypoints [east, north, up] (draw it on the map), got ${Array.isArray(req.route) ? req.route.length : JSON.stringify(req.route)}`);
  }
  req.route.forEach((p, i) => {
    if (!Array.isArray(p) || p.length !== 3 || !p.every(Number.isFinite)) throw new Error(`formConvoy: route.${i}: must be [east, north, up] metres, got ${JSON.stringify(p)}`);
    checkNumber(`route.${i}.2`, p[2], CONVOY_LIMITS.altitude, 'an altitude in metres');
  });
  const speed = checkNumber('speed', req.speed, CONVOY_LIMITS.speed, 'm/s');
  const p = { ...CONVOY_DEFAULTS, ...req.params };
  const params: ConvoyParams = {
    beta: checkNumber('params.beta', p.beta, CONVOY_LIMITS.beta, '1/s'),
    sigma: checkNumber('params.sigma', p.sigma, CONVOY_LIMITS.sigma, 'metres'),
    spacing: checkNumber('params.spacing', p.spacing, CONVOY_LIMITS.spacing, 'metres'),
    minSeparation: checkNumber('params.minSeparation', p.minSeparation, CONVOY_LIMITS.minSeparation, 'metres'),
    coupling: p.coupling,
    ...(p.graph ? { graph: p.graph } : {}),
  };
  if (params.coupling !== 'sum' && params.coupling !== 'mean') throw new Error(`formConvoy: params.coupling: must be 'sum' or 'mean', got ${JSON.stringify(params.coupling)}`);
  if (params.minSeparation >= params.spacing) throw new Error(`formConvoy: params.minSeparation: must be below spacing (${params.spacing} m), got ${params.minSeparation}`);
  if (params.spacing >= params.sigma) throw new Error(`formConvoy: params.spacing: must be below sigma (${params.sigma} m) or neighbours never see each other, got ${params.spacing}`);
  const start = world.position(leaderId)!;
  const route: Vec3[] = [[start[0], start[1], start[2]], ...req.route.map((q) => [q[0], q[1], q[2]] as Vec3)];
  const plan: ConvoyPlan = {
    id: req.id ?? freeConvoyId(world),
    leaderId,
    members,
    nominalRoute: route,
    route: route.map((q) => [...q] as Vec3),
    revision: 0,
    params,
    speed,
    status: 'enroute',
  };
  const checked = validate('ConvoyPlan', ConvoyPlanSchema, plan);
  if (!checked.ok) throw new Error(checked.error);
  return checked.value;
}

/** The same convoy on a new route from where its leader is now: the service replans from this one. */
export function reroutedPlan(plan: ConvoyPlan, waypoints: Vec3[], world: ConvoyWorld): ConvoyPlan {
  if (plan.status === 'disbanded') throw new Error(`rerouteConvoy: id: convoy '${plan.id}' is disbanded`);
  const next = buildConvoyPlan({ id: plan.id, members: plan.members, leaderId: plan.leaderId, route: waypoints, speed: plan.speed, params: plan.params }, world);
  return { ...next, revision: plan.revision + 1, ...(plan.comms ? { comms: plan.comms } : {}) };
}

export function disbandedPlan(plan: ConvoyPlan): ConvoyPlan {
  if (plan.status === 'disbanded') throw new Error(`disbandConvoy: id: convoy '${plan.id}' is already disbanded`);
  return { ...plan, status: 'disbanded', revision: plan.revision + 1 };
}
