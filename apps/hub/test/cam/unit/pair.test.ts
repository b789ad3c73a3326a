// The in-memory pair itself: nothing moves until delivered, the same hooks as a socket, and the
// ends of a connection (clean close, abrupt drop, server abort) as the hub sees them.
import { afterEach, describe, expect, it } from 'vitest';
import { PROTOCOL_VERSION } from '@cam/protocol';
import { CamTestHub, announcement } from './support/cam-hub';

let hub: CamTestHub;
afterEach(async () => {
  await hub?.close();
});

describe('in-memory pair', () => {
  it('delivers nothing until the test delivers it', async () => {
    hub = CamTestHub.create();
    const raw = await hub.rawClient();
    let done = false;
    void raw.start().then(() => (done = true));
    expect(raw.link.pendingToServer).toBe(1);
    expect(hub.cam.context.connectionIds()).toEqual([]);
    raw.link.deliverToServer();
    expect(raw.link.pendingToClient).toBe(1); // the handshake answer waits for the client
    await new Promise((r) => setImmediate(r));
    expect(done).toBe(false);
    raw.link.deliverToClient();
    await new Promise((r) => setImmediate(r));
    expect(done).toBe(true);
    expect(hub.cam.context.connectionIds()).toEqual([raw.connectionId]);
  });

  it('answers an invocation with its result, and a refusal with the hub error text', async () => {
    hub = CamTestHub.create();
    const tab = await hub.connect('tab-1', 'tab', { hello: false });
    await expect(tab.call('Time')).rejects.toThrow(/^Time: call Hello/);
    const welcome = await tab.call('Hello', { protocolVersion: PROTOCOL_VERSION, ownerId: 'tab-1', ownerKind: 'tab' });
    expect(welcome).toMatchObject({ protocolVersion: PROTOCOL_VERSION, connectionId: tab.connectionId, hubTime: hub.clock.now() });
    hub.clock.advance(1234);
    expect(await tab.call('Time')).toBe(hub.clock.now());
  });

  it('a send gets no answer, and a refused send leaves the connection open', async () => {
    hub = CamTestHub.create();
    const tab = await hub.connect('tab-1');
    tab.send('Announce', announcement('a1', 'tab-1'));
    tab.send('Announce', announcement('a2', 'someone-else'));
    await hub.settle();
    expect(tab.raw.received).toEqual([]);
    expect((await hub.cam.store.getAgent('a1'))?.ownerId).toBe('tab-1');
    expect(await hub.cam.store.getAgent('a2')).toBeUndefined();
    expect(tab.raw.ended).toBeUndefined();
    expect(await tab.call('Time')).toBe(hub.clock.now());
  });

  it('runs the authenticate hook with the token and query, and refuses as it says', async () => {
    const seen: { token: string | undefined; url: string | undefined }[] = [];
    hub = CamTestHub.create({
      hubOptions: {
        authenticate: (token, req) => {
          seen.push({ token, url: req.url });
          return token === 'good' ? { sub: 'u', roles: ['pilot'], anonymous: false } : false;
        },
      },
    });
    await expect(hub.rawClient({ query: { access_token: 'bad' } })).rejects.toThrow(/Unauthorized/);
    const ok = await hub.connect('tab-1', 'tab', { request: { headers: { authorization: 'Bearer good' }, query: { v: String(PROTOCOL_VERSION) } } });
    expect(seen[1]).toEqual({ token: 'good', url: `/hub?v=${PROTOCOL_VERSION}` });
    expect(await ok.call('Time')).toBe(hub.clock.now());
  });

  it('a ?v= of another protocol version is turned away through the same onConnected hook as a socket', async () => {
    hub = CamTestHub.create();
    const raw = await hub.rawClient({ query: { v: '999' } });
    const started = raw.start();
    await hub.settle();
    await started;
    expect(raw.ended?.error).toMatch(/CAM protocol version mismatch.*v=999/);
  });

  it('clean close, abrupt drop and server abort each end the connection once', async () => {
    hub = CamTestHub.create();
    const a = await hub.connect('tab-a');
    const b = await hub.connect('tab-b');
    const c = await hub.connect('tab-c');
    expect(hub.cam.context.connectionIds()).toHaveLength(3);
    a.close();
    b.drop();
    hub.cam.context.abort(c.connectionId, 'go away');
    await hub.settle();
    expect(hub.cam.context.connectionIds()).toEqual([]);
    expect(a.raw.ended).toEqual({ clean: true });
    expect(b.raw.ended).toEqual({ clean: false });
    expect(c.raw.ended).toEqual({ clean: true, error: 'go away' });
    expect(await hub.cam.store.listSessions()).toEqual([]);
    await expect(c.invoke('Time')).rejects.toThrow(/ended/);
  });

  it('a blocked link queues in the connection and drains in order when unblocked', async () => {
    hub = CamTestHub.create();
    const tab = await hub.connect('tab-1');
    const watcher = await hub.connect('watcher', 'external');
    await watcher.call('Subscribe', { topics: ['AgentAnnouncement'] });
    watcher.link.block();
    for (const id of ['a1', 'a2', 'a3']) await tab.call('Announce', announcement(id, 'tab-1'));
    expect(watcher.received('AgentAnnouncement')).toEqual([]);
    watcher.link.unblock();
    await hub.settle();
    expect(watcher.received('AgentAnnouncement').map((a) => a.id)).toEqual(['a1', 'a2', 'a3']);
  });
});
