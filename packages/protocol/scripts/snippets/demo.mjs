// npm install @microsoft/signalr
// Connects to the CAM hub, says Hello, subscribes to AgentState and prints every state.
import * as signalR from '@microsoft/signalr';

const PROTOCOL_VERSION = 1;
const url = process.argv[2] ?? 'http://localhost:8080/hub';

const connection = new signalR.HubConnectionBuilder().withUrl(url).withAutomaticReconnect().build();

connection.on('AgentState', (state) => {
  const [east, north, up] = state.position;
  console.log(`${state.id} seq=${state.seq} at [${east.toFixed(1)}, ${north.toFixed(1)}, ${up.toFixed(1)}] m, ${state.mode}`);
});

async function join() {
  const hello = { protocolVersion: PROTOCOL_VERSION, ownerId: 'js-demo', ownerKind: 'external', name: 'JS demo' };
  const welcome = await connection.invoke('Hello', hello);
  console.log(`connected to world ${welcome.world.name}`);
  const snapshot = await connection.invoke('Subscribe', { topics: ['AgentState'] });
  console.log(`${snapshot.agents.length} agents in the world now`);
}

// A reconnect is a new connection to the hub: say Hello and subscribe again.
connection.onreconnected(() => join().catch((err) => console.error(err.message)));
await connection.start();
await join();
