import { loadScenario } from '@cam/services';
import { AgentHost } from '@cam/sim';
import { ConflictRun } from './packages/services/src/services/conflictRun';
import { InProcessBus } from './packages/services/src/runner/world';
import { toEnu } from './packages/services/src/runner/places';
const s = await loadScenario('scenarios/crossing-flows.json');
const host = new AgentHost({ dt: s.dt, publishHz: 10, seed: 1 });
const bus = new InProcessBus('svc', s.world.origin, host);
const run = new ConflictRun(bus, s.services.conflicts!, host);
for (const a of s.agents) { const p = toEnu(a.position, s.world.origin); host.spawn({ id: a.id, type: a.type, position: p }); host.command(a.id, a.command!); run.commanded(a.id, a.command!, 'scenario', p); }
for (let tick = 0; tick < 300 / s.dt; tick++) {
  host.step();
  if ((tick + 1) % 5 === 0) {
    run.sample(0.1);
    for (const p of bus.queue.splice(0)) if (p.topic === 'AgentCommand') { host.command(p.value.agentId, p.value.command); run.onCommand(p.value); }
  }
}
for (const a of run.advisories.slice(0, 400)) if (a.resolutions.some(r => r.agentId.startsWith('north-0'))|| a.resuming.some(r=>r.startsWith('north-0'))) console.log(a.t, JSON.stringify(a.conflicts.map(c=>[c.a,c.b,+c.tcpa.toFixed(1),+c.dcpa.toFixed(1)])), JSON.stringify(a.resolutions.map(r=>[r.agentId, r.velocity, r.against])), a.resuming);
for (const id of ['north-01','north-02','north-07','north-08','east-01']) console.log(id, host.state(id)!.position.map(x=>x.toFixed(0)), host.state(id)!.mode);
