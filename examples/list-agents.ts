// Lists the agents of a running CAM hub and sends the first one a waypoint command.
//
//   node --import tsx examples/list-agents.ts http://localhost:8080/hub [agent-id]
//
// An external program is an ordinary client: it says who it is (Hello), reads the world from a
// snapshot, and may command any agent; the command goes to whoever owns the agent now.
import { CamClient } from '@cam/client';

const url = process.argv[2] ?? 'http://localhost:8080/hub';
const wanted = process.argv[3];

const client = await CamClient.connect({ url, ownerId: `list-agents-${process.pid}`, ownerKind: 'external', reconnect: false });
try {
  const snapshot = await client.getSnapshot();
  console.log(`${snapshot.world.name}: ${snapshot.agents.length} agent(s), ${snapshot.zones.length} no-fly zone(s), ${snapshot.convoys.length} convoy(s)`);
  for (const { announcement: a, state: s, command, epoch } of snapshot.agents) {
    const [e, n, u] = s.position.map((v) => v.toFixed(0));
    console.log(
      `  ${a.id.padEnd(24)} ${a.type.padEnd(9)} owner ${a.ownerId} (${a.ownerKind}, epoch ${epoch})  ` +
        `at E${e} N${n} U${u} m  ${s.mode}${command ? `  command: ${command.kind}` : ''}`,
    );
  }
  const target = wanted ? snapshot.agents.find((a) => a.announcement.id === wanted) : snapshot.agents[0];
  if (!target) {
    console.log(wanted ? `no agent '${wanted}'` : 'no agent to command');
  } else {
    // 200 m north-east of where the agent is now, at 80 m, then back.
    const [e, n] = target.state.position;
    await client.sendCommand({
      agentId: target.announcement.id,
      issuedBy: `list-agents-${process.pid}`,
      command: { kind: 'waypoints', waypoints: [[e + 200, n + 200, 80], [e, n, 80]], speed: 12 },
    });
    console.log(`sent ${target.announcement.id} a waypoint command (to its owner ${target.announcement.ownerId})`);
  }
} finally {
  await client.close();
}
