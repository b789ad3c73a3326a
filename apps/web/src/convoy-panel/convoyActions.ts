import type { ConvoyPlan, Vec3 } from '@cam/protocol';
import type { App } from '../app';
import { buildConvoyPlan, disbandedPlan, reroutedPlan, type ConvoyWorld, type FormConvoyRequest } from './convoyForm';

// What the convoy panel (and __cam) does over the hub: publish the plan (PublishConvoyPlan, an
// operator's method), then put every member under convoy control with a `convoy` command
// (SendCommand). The convoy service (embedded with `npm start`) sees the plan on its topic, adopts
// it and replans it around no-fly zones; the members' owners fly the N-convoy model.

export function convoyWorld(app: App): ConvoyWorld {
  return {
    position: (id) => {
      const r = app.store.get(id);
      if (!r) return undefined;
      const s = r.track.latest();
      const p = s ? s.p : r.state.position;
      return [p[0], p[1], p[2]];
    },
    convoyIds: () => app.world.convoys.keys(),
  };
}

async function commandAll(app: App, plan: ConvoyPlan, build: (id: string) => Parameters<App['command']>[1]): Promise<void> {
  const results = await Promise.allSettled(plan.members.map((id) => app.command(id, build(id))));
  const failed = results.filter((r): r is PromiseRejectedResult => r.status === 'rejected');
  if (failed.length > 0) throw new Error(`${failed.length} of ${plan.members.length} members refused: ${(failed[0].reason as Error).message}`);
}

export async function formConvoy(app: App, req: FormConvoyRequest): Promise<string> {
  const client = app.link.require();
  const plan = buildConvoyPlan({ ...req, id: req.id ?? undefined }, convoyWorld(app));
  if (app.world.convoys.get(plan.id) && app.world.convoys.get(plan.id)!.status !== 'disbanded') throw new Error(`formConvoy: id: convoy '${plan.id}' already exists (disband it first, or re-route it)`);
  const previous = app.world.convoys.get(plan.id);
  const published = previous ? { ...plan, revision: previous.revision + 1 } : plan;
  await client.publishConvoyPlan(published);
  await commandAll(app, published, () => ({ kind: 'convoy', convoyId: published.id }));
  app.events.add('convoy', `formed convoy ${published.id}: ${published.members.length} members, leader ${published.leaderId}`);
  return published.id;
}

function planOf(app: App, id: string, what: string): ConvoyPlan {
  const plan = app.world.convoys.get(id);
  if (!plan) throw new Error(`${what}: id: no convoy '${id}'`);
  return plan;
}

/** Disbands a convoy: the plan is published as disbanded and its members hold where they are. */
export async function disbandConvoy(app: App, id: string): Promise<void> {
  const client = app.link.require();
  const plan = disbandedPlan(planOf(app, id, 'disbandConvoy'));
  await client.publishConvoyPlan(plan);
  await commandAll(app, plan, () => ({ kind: 'hold' }));
}

/** A new route from where the leader is now through the waypoints; the members stay in the convoy. */
export async function rerouteConvoy(app: App, id: string, waypoints: Vec3[]): Promise<void> {
  const client = app.link.require();
  const plan = reroutedPlan(planOf(app, id, 'rerouteConvoy'), waypoints, convoyWorld(app));
  await client.publishConvoyPlan(plan);
}
