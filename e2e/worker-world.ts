import { HubConnectionBuilder, LogLevel } from '@microsoft/signalr';

// With the headless worker, agents outlive the tabs that spawned them: they leave the world only when
// removed on purpose. What earlier specs left behind (by now flown by the worker: their tabs are closed)
// is ended here by an operator (ownerKind 'external', RemoveAgent with reason 'operator'); agents of
// tabs still open are left alone.

// Each clean-up is an owner of its own: an ownerId the hub knows needs its ownerToken, and a clean-up
// keeps none.
let cleanups = 0;

/** Removes every agent a worker flies in the world of the hub at `baseUrl`; returns how many. */
export async function clearWorld(baseUrl: string): Promise<number> {
  const connection = new HubConnectionBuilder().withUrl(`${baseUrl}/hub?v=1`).configureLogging(LogLevel.None).build();
  await connection.start();
  try {
    await connection.invoke('Hello', { protocolVersion: 1, ownerId: `e2e-operator-${process.pid}-${++cleanups}`, ownerKind: 'external', name: 'e2e clean-up' });
    const snapshot = (await connection.invoke('GetSnapshot')) as { agents: { announcement: { id: string; ownerKind: string } }[] };
    const leftovers = snapshot.agents.filter((a) => a.announcement.ownerKind === 'worker');
    for (const { announcement } of leftovers) {
      await connection.invoke('RemoveAgent', { id: announcement.id, reason: 'operator' }).catch(() => undefined);
    }
    return leftovers.length;
  } finally {
    await connection.stop();
  }
}
