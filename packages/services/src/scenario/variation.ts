import { Rng } from '@cam/sim';
import { toEnu } from './places';
import type { Scenario } from './schema';

// The scenario's `variation`, drawn from its seed once at load time, so that every runner (headless, live) flies
// the same varied scenario and a seed means the same run everywhere: agents' start points scattered in a disc,
// events moved earlier or later. Without `variation` the scenario is returned as it is.

export function applyVariation(s: Scenario): Scenario {
  const v = s.variation;
  if (!v || (v.position === 0 && v.eventTime === 0)) return s;
  // Own streams, so that adding agents does not change the events' draws and the other way round.
  const places = new Rng((s.seed ^ 0x9e3779b9) >>> 0);
  const times = new Rng((s.seed ^ 0x7f4a7c15) >>> 0);
  const agents = s.agents.map((a) => {
    if (v.position === 0) return a;
    const [x, y, z] = toEnu(a.position, s.world.origin);
    const angle = places.range(0, 2 * Math.PI);
    const d = v.position * Math.sqrt(places.next());
    return { ...a, position: [x + d * Math.cos(angle), y + d * Math.sin(angle), z] as [number, number, number] };
  });
  const events = s.events.map((e) => (v.eventTime === 0 ? e : { ...e, at: Math.min(s.duration, Math.max(0, e.at + times.range(-v.eventTime, v.eventTime))) }));
  return { ...s, agents, events };
}
