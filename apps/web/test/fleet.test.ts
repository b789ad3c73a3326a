import { describe, expect, it } from 'vitest';
import * as THREE from 'three';
import type { AgentAnnouncement, AgentState, VehicleType } from '@cam/protocol';
import { drawnColor, Fleet, FULL_MODEL_LEAVE_PX, FULL_MODEL_PX, OWNER_COLORS, SIZE, STALE_MIN_SCALE } from '../src/scene/fleet';
import { pickAgent } from '../src/scene/picking';
import type { MergedLayer } from '../src/scene/fleetLayers';
import { AgentStore, STALE_MS } from '../src/store';

// The instanced fleet drawer without a GPU: what it writes into the instance buffers, and when.

const state = (id: string, seq: number, x: number, y = 0): AgentState => ({ id, seq, t: seq * 0.1, position: [x, y, 100], velocity: [10, 0, 0], attitude: [0, 0, 0.5], mode: 'waypoint' });
const ann = (id: string, x: number, type: VehicleType = 'vtol'): AgentAnnouncement => ({ id, type, ownerId: 'tab-other', ownerKind: 'tab', name: id, state: state(id, 0, x) });

const camera = new THREE.PerspectiveCamera(50, 1.6, 1, 50_000);
camera.position.set(0, -2000, 1000);
camera.lookAt(0, 0, 0);
camera.updateMatrixWorld();

function setup(ids: string[], nowMs = 1000) {
  const store = new AgentStore('tab-me');
  ids.forEach((id, i) => store.announce(ann(id, i * 100), 1, nowMs));
  const fleet = new Fleet();
  const selected = new Set<string>();
  let hovered: string | undefined;
  const frame = (now: number) => {
    fleet.sync(store, store.membership);
    fleet.update(now, camera, 800, selected, hovered);
  };
  return { store, fleet, selected, frame, hover: (id: string | undefined) => (hovered = id) };
}

/** The 16 matrix floats, the 3 colour floats and the drawn position of an agent's instance. */
function instance(fleet: Fleet, id: string) {
  const at = fleet.instanceOf(id)!;
  const m = Array.from(at.matrix);
  const c = Array.from(at.color);
  const p: [number, number, number] = [0, 0, 0];
  fleet.positionOf(id, p);
  return { ...at, m, c, p };
}

const rgb = (c: THREE.Color) => [c.r, c.g, c.b].map((v) => Math.fround(v));

describe('Fleet', () => {
  it('rewrites an instance only when its agent has a new state or still interpolates', () => {
    const { store, fleet, frame } = setup(['a', 'b', 'c']);
    frame(1016);
    expect(fleet.written).toBe(3); // each drawn once from its announcement
    frame(1033);
    expect(fleet.written).toBe(0); // one state each: settled
    // Mark b's instance: a rewrite would overwrite it.
    fleet.instanceOf('b')!.matrix[3] = 42;
    store.applyState(state('a', 1, 10), 1100);
    frame(1116);
    expect(fleet.written).toBe(1);
    expect(instance(fleet, 'b').m[3]).toBe(42);
    // a interpolates and then extrapolates (for at most 500 ms) towards its newest state, then settles.
    const written: number[] = [];
    for (let t = 1133; t <= 2000; t += 50) {
      frame(t);
      written.push(fleet.written);
    }
    expect(written.slice(0, 3)).toEqual([1, 1, 1]);
    expect(written.slice(-3)).toEqual([0, 0, 0]);
    expect(instance(fleet, 'a').p[0]).toBeCloseTo(10 + 10 * 0.5, 4); // its newest state, extrapolated 500 ms at 10 m/s
  });

  it('moving the camera rewrites nothing: the minimum on-screen size is applied on the GPU', () => {
    const { fleet, frame } = setup(['a', 'b']);
    frame(1016);
    frame(1033);
    const before = instance(fleet, 'a').m;
    camera.position.set(500, -800, 300);
    camera.updateMatrixWorld();
    frame(1050);
    expect(fleet.written).toBe(0);
    expect(instance(fleet, 'a').m).toEqual(before);
    expect(before[0] ** 2 + before[1] ** 2 + before[2] ** 2).toBeCloseTo(1, 5); // unit scale in the matrix
  });

  it('keeps an agent whose states stopped drawn at its last pose, as a dimmed marker, until a state comes again', () => {
    const { store, fleet, frame } = setup(['a', 'b']);
    let now = 1000;
    for (let seq = 1; seq <= 5; seq++) {
      now = 1000 + seq * 100;
      store.applyState(state('a', seq, seq), now);
      store.applyState(state('b', seq, 100 + seq), now);
      frame(now + 16);
    }
    // b's states stop (it left the region); a's go on.
    for (let seq = 6; now < 1500 + STALE_MS + 500; seq++) {
      now = 1000 + seq * 100;
      store.applyState(state('a', seq, seq), now);
      frame(now + 16);
    }
    expect(fleet.drawnCount()).toBe(2);
    expect(fleet.liveCount()).toBe(1);
    expect(fleet.isLive('a')).toBe(true);
    expect(fleet.isLive('b')).toBe(false);
    const b = instance(fleet, 'b');
    expect(b.mesh.name).toBe('fleet-vtol-stale');
    expect(b.c).toEqual(rgb(drawnColor(store.get('b')!, false, false, false)));
    expect(b.c).not.toEqual(rgb(OWNER_COLORS.tab));
    // Last pose: its newest state (x = 105), extrapolated for at most 500 ms at 10 m/s.
    expect(b.p[0]).toBeGreaterThanOrEqual(105);
    expect(b.p[0]).toBeLessThanOrEqual(110.001);
    const frozen = b.m;
    frame(now + 500);
    expect(instance(fleet, 'b').m).toEqual(frozen);
    // Live again with its first new state, in its owner's colour.
    store.applyState(state('b', 200, 300), now + 600);
    frame(now + 616);
    expect(fleet.isLive('b')).toBe(true);
    expect(instance(fleet, 'b').c).toEqual(rgb(OWNER_COLORS.tab));
    expect(instance(fleet, 'b').p[0]).toBeCloseTo(300, 3);
  });

  it('moves agents between the live and the stale layer as single instances, uploading only what moved', () => {
    const ids = Array.from({ length: 200 }, (_, i) => `x${i}`);
    const { store, fleet, frame } = setup(ids);
    frame(1016);
    frame(1000 + STALE_MS + 100); // all stale now
    expect(fleet.liveCount()).toBe(0);
    const stale = fleet.instanceOf('x0')!.layer as MergedLayer;
    expect(stale.mesh.name).toBe('fleet-vtol-stale');
    expect(stale.count).toBe(200);
    const k = stale.verticesPerAgent;
    expect(k).toBe(4);
    // Its minimum on-screen size is STALE_MIN_SCALE of a live one's: the shader takes it for a model that much larger.
    expect(STALE_MIN_SCALE).toBeLessThan(1);
    expect((stale.mesh.material as THREE.Material).userData.camSize).toBeCloseTo(SIZE.vtol / STALE_MIN_SCALE, 9);
    const vertices = (l: MergedLayer) => l.attribute('position');
    vertices(stale).clearUpdateRanges(); // as the renderer does once it uploaded them
    const holes = ['x150', 'x7', 'x99'].map((id) => fleet.instanceOf(id)!.index);
    for (const id of ['x150', 'x7', 'x99']) store.applyState(state(id, 1, 5), 1000 + STALE_MS + 150);
    frame(1000 + STALE_MS + 166);
    expect(fleet.liveCount()).toBe(3);
    const live = fleet.instanceOf('x7')!.layer as MergedLayer;
    expect(live.mesh.name).toBe('fleet-vtol-far'); // 2 km from the camera: the far model
    expect((live.mesh.material as THREE.Material).userData.camSize).toBe(SIZE.vtol);
    expect(['x150', 'x7', 'x99'].map((id) => fleet.instanceOf(id)!.index).sort()).toEqual([0, 1, 2]);
    expect(stale.count).toBe(197);
    // The stale layer filled the three holes from its end: one range over the holes' vertices, nothing else.
    const range = vertices(stale).updateRanges;
    expect(range).toHaveLength(1);
    expect(range[0].start).toBe(Math.min(...holes) * k * 3);
    expect(range[0].start + range[0].count).toBe((Math.max(...holes) + 1) * k * 3);
    vertices(live).clearUpdateRanges();
    vertices(stale).clearUpdateRanges();
    store.applyState(state('x7', 2, 6), 1000 + STALE_MS + 250);
    frame(1000 + STALE_MS + 266);
    expect(vertices(stale).updateRanges).toHaveLength(0);
    const r = vertices(live).updateRanges[0];
    expect(r.start + r.count).toBeLessThanOrEqual(3 * live.verticesPerAgent * 3);
    expect(fleet.drawnCount()).toBe(200);
    // Drawn where its matrix says: each vertex is the centre plus the rotated model offset.
    const at = fleet.instanceOf('x7')!;
    const centre = live.attribute('camCenter');
    expect([centre.getX(at.index * live.verticesPerAgent), centre.getY(at.index * live.verticesPerAgent)]).toEqual([at.matrix[12], at.matrix[13]]);
  });

  it('keeps counts, positions and colours right after removals (instances moved into the holes)', () => {
    const { store, fleet, frame } = setup(['a', 'b', 'c', 'd', 'e']);
    store.announce(ann('q', 900, 'quadrotor'), 1, 1000);
    frame(1016);
    frame(1000 + STALE_MS + 100); // all stale
    store.applyState(state('b', 1, 111), 1000 + STALE_MS + 150);
    store.applyState(state('d', 1, 333), 1000 + STALE_MS + 150);
    frame(1000 + STALE_MS + 166);
    const before = Object.fromEntries(['a', 'c', 'd', 'e', 'q'].map((id) => [id, instance(fleet, id)]));
    store.remove('b', 'left');
    store.remove('a', 'left');
    frame(1000 + STALE_MS + 183);
    expect(fleet.drawnCount()).toBe(4);
    expect(fleet.liveCount()).toBe(1);
    expect(fleet.instanceOf('a')).toBeUndefined();
    expect(fleet.positionOf('b', [0, 0, 0])).toBe(false);
    expect(fleet.instanceOf('d')!.layer.count).toBe(1); // live vtol: d
    expect(fleet.instanceOf('c')!.layer.count).toBe(2); // stale vtol: c, e
    expect(fleet.instanceOf('q')!.layer.count).toBe(1); // stale quadrotor: q
    for (const id of ['c', 'd', 'e', 'q']) {
      const now = instance(fleet, id);
      expect(now.index).toBeLessThan(now.layer.count);
      expect(now.m).toEqual(before[id].m);
      expect(now.c).toEqual(before[id].c);
      expect(now.p).toEqual(before[id].p);
    }
    const seen: string[] = [];
    fleet.forEachDrawn((r) => seen.push(r.id));
    expect(seen.sort()).toEqual(['c', 'd', 'e', 'q']);
    const live: string[] = [];
    fleet.forEachLive((r) => live.push(r.id));
    expect(live).toEqual(['d']);
  });

  it('draws an agent removed and announced again (same id) from its new record', () => {
    const { store, fleet, frame } = setup(['a']);
    frame(1016);
    store.remove('a', 'gone');
    store.announce(ann('a', 777, 'quadrotor'), 1, 1100);
    frame(1116);
    expect(fleet.drawnCount()).toBe(1);
    expect(instance(fleet, 'a').p[0]).toBe(777);
    expect(instance(fleet, 'a').mesh.name).toBe('fleet-quadrotor-far');
  });

  it('recolours only the agents whose selection or hover changed, live or not', () => {
    const { store, fleet, selected, frame, hover } = setup(['a', 'b', 'c']);
    frame(1016);
    frame(1000 + STALE_MS + 100);
    const dim = rgb(drawnColor(store.get('a')!, false, false, false));
    selected.add('b');
    hover('c');
    frame(1000 + STALE_MS + 116);
    expect(fleet.written).toBe(0); // no pose rewritten for a colour change
    expect(instance(fleet, 'a').c).toEqual(dim);
    expect(instance(fleet, 'b').c).toEqual(rgb(OWNER_COLORS.selected));
    expect(instance(fleet, 'c').c).toEqual(rgb(OWNER_COLORS.hovered));
    hover('b'); // selected wins over hovered
    selected.delete('b');
    frame(1000 + STALE_MS + 133);
    expect(instance(fleet, 'b').c).toEqual(rgb(OWNER_COLORS.hovered));
    expect(instance(fleet, 'c').c).toEqual(dim);
    hover(undefined);
    frame(1000 + STALE_MS + 150);
    expect(instance(fleet, 'b').c).toEqual(dim);
  });

  it('follows an owner change with its colour', () => {
    const { store, fleet, frame } = setup(['a']);
    frame(1016);
    store.setOwner('a', 'worker-1', 'worker', 2, 'owner-left');
    frame(1033);
    expect(instance(fleet, 'a').c).toEqual(rgb(OWNER_COLORS.worker));
  });

  it('grows past its first capacity keeping what is drawn', () => {
    const ids = Array.from({ length: 300 }, (_, i) => `g${i}`);
    const { fleet, frame, store } = setup(ids.slice(0, 10));
    frame(1016);
    const first = instance(fleet, 'g3');
    for (const id of ids.slice(10)) store.announce(ann(id, 5), 1, 1020);
    frame(1033);
    expect(fleet.drawnCount()).toBe(300);
    const now = instance(fleet, 'g3');
    expect(now.m).toEqual(first.m);
    expect(now.p).toEqual(first.p);
    expect(now.layer.count).toBe(300);
    // The merged buffers grew with it: g3's vertices still sit around its centre.
    const layer = now.layer as MergedLayer;
    expect(layer.attribute('camCenter').count).toBeGreaterThanOrEqual(300 * layer.verticesPerAgent);
    expect(layer.attribute('camCenter').getX(now.index * layer.verticesPerAgent)).toBe(now.m[12]);
  });
});

describe('Fleet level of detail', () => {
  const H = 800;
  const W = 1280;
  /** Distance at which a VTOL is drawn `px` pixels large (true size) by a 50° camera on an 800 px viewport. */
  const distanceFor = (px: number) => (SIZE.vtol * H) / (2 * Math.tan((25 * Math.PI) / 180) * px);

  function world(agents: [string, number, number][], type: VehicleType = 'vtol') {
    const store = new AgentStore('tab-me');
    for (const [id, x, y] of agents) store.announce({ ...ann(id, x, type), state: state(id, 0, x, y) }, 1, 1000);
    const fleet = new Fleet();
    const cam = new THREE.PerspectiveCamera(50, W / H, 1, 50_000);
    cam.up.set(0, 0, 1);
    const look = (from: [number, number, number], at: [number, number, number]) => {
      cam.position.set(...from);
      cam.lookAt(...at);
      cam.updateMatrixWorld();
    };
    const frame = (now: number) => {
      fleet.sync(store, store.membership);
      fleet.update(now, cam, H, new Set(), undefined);
    };
    /** Picks where the agent is drawn on screen. */
    const pickAt = (id: string) => {
      const p: [number, number, number] = [0, 0, 0];
      fleet.positionOf(id, p);
      const v = new THREE.Vector3(...p).project(cam);
      return pickAgent(fleet, cam, ((v.x + 1) / 2) * W, ((1 - v.y) / 2) * H, W, H);
    };
    return { store, fleet, look, frame, pickAt };
  }

  it('draws a far agent with the far model and a near one with the full model, and swaps them when the camera moves, rewriting no pose', () => {
    const { fleet, look, frame, pickAt } = world([['near', 0, 0], ['far', 5000, 0]]);
    look([0, -100, 100], [0, 0, 100]); // near is 100 m away (about 98 px), far 5 km (2 px: drawn at the 14 px minimum)
    frame(1016);
    expect(fleet.detailOf('near')).toBe('full');
    expect(fleet.detailOf('far')).toBe('far');
    expect(fleet.instanceOf('near')!.mesh.name).toBe('fleet-vtol');
    expect(fleet.instanceOf('far')!.mesh.name).toBe('fleet-vtol-far');
    expect(fleet.liveCount()).toBe(2);
    expect(fleet.fullCount()).toBe(1);
    expect(pickAt('near')).toBe('near');
    const before = { near: instance(fleet, 'near'), far: instance(fleet, 'far') };
    frame(1033);
    expect(fleet.written).toBe(0);
    look([5000, -100, 100], [5000, 0, 100]);
    frame(1050);
    expect(fleet.written).toBe(0); // moved between layers as drawn, not sampled again
    expect(fleet.rebinned).toBe(2);
    expect(fleet.detailOf('near')).toBe('far');
    expect(fleet.detailOf('far')).toBe('full');
    for (const id of ['near', 'far'] as const) {
      const now = instance(fleet, id);
      expect(now.m).toEqual(before[id].m);
      expect(now.c).toEqual(before[id].c);
      expect(now.p).toEqual(before[id].p);
      expect(fleet.isLive(id)).toBe(true);
    }
    expect(pickAt('far')).toBe('far');
    expect(pickAt('near')).toBe('near'); // 5 km away and drawn with the far model: still pickable
  });

  it('chooses the detail of an agent with a new state at once, and moves at most rebinPerFrame still ones a frame', () => {
    const ids = Array.from({ length: 10 }, (_, i) => `s${i}`);
    const { store, fleet, look, frame } = world(ids.map((id, i) => [id, i * 20, 0]));
    fleet.rebinPerFrame = 3;
    look([90, -5000, 100], [90, 0, 100]);
    frame(1016);
    expect(fleet.fullCount()).toBe(0);
    frame(1033); // settled
    look([90, -60, 100], [90, 0, 100]); // every agent within about 110 m: full size
    frame(1050);
    expect(fleet.fullCount()).toBe(3);
    expect(fleet.detailOf('s0')).toBe('far'); // the layer is walked from its end: s0 comes last
    store.applyState(state('s0', 1, 0), 1060); // a new state: its detail is chosen when it is drawn, outside the budget
    frame(1066);
    expect(fleet.detailOf('s0')).toBe('full');
    expect(fleet.fullCount()).toBe(7);
    frame(1083);
    frame(1100);
    expect(fleet.fullCount()).toBe(10);
    expect(fleet.liveCount()).toBe(10);
  });

  it('keeps the detail it has between the two thresholds (no flicker), and caps the full models of a type', () => {
    expect(FULL_MODEL_LEAVE_PX).toBeLessThan(FULL_MODEL_PX);
    const between = distanceFor((FULL_MODEL_PX + FULL_MODEL_LEAVE_PX) / 2);
    const { fleet, look, frame } = world([['a', 0, 0]]);
    look([0, -between, 100], [0, 0, 100]);
    frame(1016);
    expect(fleet.detailOf('a')).toBe('far'); // from the far layer it takes FULL_MODEL_PX
    look([0, -distanceFor(FULL_MODEL_PX + 4), 100], [0, 0, 100]);
    frame(1033);
    expect(fleet.detailOf('a')).toBe('full');
    look([0, -between, 100], [0, 0, 100]);
    frame(1050);
    expect(fleet.detailOf('a')).toBe('full'); // and keeps it down to FULL_MODEL_LEAVE_PX
    look([0, -distanceFor(FULL_MODEL_LEAVE_PX - 4), 100], [0, 0, 100]);
    frame(1066);
    expect(fleet.detailOf('a')).toBe('far');

    const many = world(Array.from({ length: 6 }, (_, i) => [`c${i}`, i * 5, 0] as [string, number, number]), 'quadrotor');
    many.fleet.maxFull = 2;
    many.look([12, -3, 100], [12, 0, 100]); // quadrotors a few metres away: all large
    many.frame(1016);
    expect(many.fleet.fullCount()).toBe(2);
    expect(many.fleet.liveCount()).toBe(6);
    expect(many.fleet.drawnCount()).toBe(6);
  });

  it('with lod off draws every live agent with its full model, and re-bins them all at once when it changes', () => {
    const ids = Array.from({ length: 600 }, (_, i) => `l${i}`);
    const { fleet, look, frame } = world(ids.map((id, i) => [id, (i % 30) * 50, Math.floor(i / 30) * 50]));
    look([700, -3000, 800], [700, 500, 100]);
    frame(1016);
    expect(fleet.fullCount()).toBe(0);
    frame(1033);
    fleet.lod = false;
    frame(1050);
    expect(fleet.fullCount()).toBe(600); // past the per-frame budget and the cap: it is the baseline
    fleet.lod = true;
    frame(1066);
    expect(fleet.fullCount()).toBe(0);
    expect(fleet.liveCount()).toBe(600);
  });
});

describe('far and stale models', () => {
  it('are 8 shared vertices at most, against about a thousand for the full models; the tetrahedron is wound outwards', async () => {
    const g = await import('../src/scene/vehicleGeometry');
    for (const far of [g.vtolFarGeometry(), g.quadrotorFarGeometry()]) {
      expect(far.getAttribute('position').count).toBeLessThanOrEqual(8);
      expect(far.index!.count).toBe(24); // 8 faces
    }
    expect(g.vtolGeometry().getAttribute('position').count).toBeGreaterThan(1000);
    expect(g.quadrotorGeometry().getAttribute('position').count).toBeGreaterThan(700);
    // Front faces (counter-clockwise from outside) face away from the centre, so none is culled from outside.
    const o = g.tetrahedron(2, 1, 0.5);
    const pos = o.getAttribute('position');
    const idx = o.index!;
    expect(pos.count).toBe(4);
    expect(idx.count).toBe(12);
    o.computeBoundingBox();
    expect(o.boundingBox!.min.toArray()).toEqual([-1, -0.5, -0.25]);
    expect(o.boundingBox!.max.toArray()).toEqual([1, 0.5, 0.25]);
    const [a, b, c] = [new THREE.Vector3(), new THREE.Vector3(), new THREE.Vector3()];
    for (let f = 0; f < idx.count; f += 3) {
      a.fromBufferAttribute(pos, idx.getX(f));
      b.fromBufferAttribute(pos, idx.getX(f + 1));
      c.fromBufferAttribute(pos, idx.getX(f + 2));
      const normal = new THREE.Vector3().subVectors(b, a).cross(new THREE.Vector3().subVectors(c, a));
      const centroid = new THREE.Vector3().addVectors(a, b).add(c);
      expect(normal.dot(centroid)).toBeGreaterThan(0);
    }
  });
});
