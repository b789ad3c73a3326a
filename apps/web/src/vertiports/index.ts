import type { CamClient } from '@cam/client';
import type { Vertiport, VertiportSlot, VertiportSlotRequest } from '@cam/protocol';
import type { App } from '../app';
import type { Renderer } from '../render';
import { VertiportPanel, type NewVertiport } from './panel';
import { PadScene, type DrawnVertiport } from './padScene';
import './vertiports.css';

// Vertiports in the tab: what the vertiport service publishes (Vertiport, VertiportSlot) drawn as 3-D pads
// with their status and queue, a panel section listing them with a form to announce a new one, and
// `window.__cam.vertiports` for tests and scripts. The hub keeps no vertiport; the service republishes each
// every few seconds, so a tab that joins late draws them within that.

export interface CamVertiportsHook {
  /** Every vertiport as last received. */
  list(): Vertiport[];
  /** What the scene draws: pads with status and colour, queue boxes. */
  drawn(): DrawnVertiport[];
  /** The latest slot message of each request. */
  slots(): VertiportSlot[];
  /** Announces a new vertiport (operator role), as the panel's form does; resolves with its id. */
  spawn(v: NewVertiport): Promise<string>;
  /** Asks for a slot (a pilot for its own agents; an operator for any). */
  request(r: VertiportSlotRequest): Promise<void>;
}

declare global {
  interface Window {
    __camVertiports?: CamVertiportsHook;
  }
}

const slug = (name: string) => name.toLowerCase().replace(/[^a-z0-9]+/g, '-').replace(/^-|-$/g, '').slice(0, 60) || 'vertiport';

export function installVertiports(app: App, renderer: Renderer): CamVertiportsHook {
  const vertiports = new Map<string, Vertiport>();
  const slots = new Map<string, VertiportSlot>();
  const scene = new PadScene(app.toEnu);
  renderer.stage.scene.add(scene.group);
  const panel = new VertiportPanel((v) => hook.spawn(v).then(() => undefined));
  document.getElementById('panels')?.append(panel.root);
  let dirty = false;

  const client = (): CamClient => {
    const c = app.link.client;
    if (!c) throw new Error('vertiports: not connected to the hub');
    return c;
  };
  app.clientListeners.add((c) => {
    c.on('Vertiport', (v) => {
      if (v.active) vertiports.set(v.id, v);
      else vertiports.delete(v.id);
      scene.set(v);
      dirty = true;
    });
    c.on('VertiportSlot', (s) => slots.set(s.requestId, s));
  });
  // The panel follows at most twice a second.
  setInterval(() => {
    if (!dirty) return;
    dirty = false;
    panel.show([...vertiports.values()]);
  }, 500);

  const hook: CamVertiportsHook = {
    list: () => [...vertiports.values()],
    drawn: () => scene.info(),
    slots: () => [...slots.values()],
    async spawn(v) {
      const id = `vp-${slug(v.name)}`;
      const pads = Array.from({ length: v.pads }, (_, i) => ({ id: `${id}-pad-${i + 1}`, position: [(i - (v.pads - 1) / 2) * 40, 0, 0] as [number, number, number], status: 'free' as const }));
      await client().call('PublishVertiport', {
        id, name: v.name, position: { lat: v.lat, lon: v.lon, alt: 0 }, pads,
        approachFix: [600, 0, 120], departureFix: [0, -600, 150], holding: { radius: 150, spacing: 30, levels: 6 },
        landingOccupancy: 90, departureOccupancy: 60, capacity: Math.round((v.pads * 3600) / 75), status: 'open', queue: [], active: true,
      });
      return id;
    },
    request: (r) => client().call('RequestVertiportSlot', r),
  };
  window.__camVertiports = hook;
  return hook;
}
