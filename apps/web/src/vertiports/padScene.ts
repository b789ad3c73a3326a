import * as THREE from 'three';
import type { PadStatus, Vertiport } from '@cam/protocol';

// Vertiports in the 3-D scene: each pad a low disc coloured by its status, with a ring; the approach fix
// a small sphere with the holding circle around it; the queue a column of boxes beside the pads, one per
// vehicle with a slot (orange while it holds, blue otherwise), highest = latest. Positions are the
// vertiport's offsets added to its place in the world frame (ENU metres, z up).

export const PAD_COLOURS: Record<PadStatus, number> = { free: 0x2e9e4f, reserved: 0xe0b000, occupied: 0xd6402b, closed: 0x666666 };
const QUEUE_BOX = 8;
const PAD_RADIUS = 12;

export interface DrawnVertiport {
  id: string;
  pads: { id: string; status: PadStatus; colour: number }[];
  queueBoxes: number;
  holding: number;
}

type ToEnu = (p: { lat: number; lon: number; alt?: number }) => [number, number, number];

interface Drawn {
  group: THREE.Group;
  pads: Map<string, THREE.Mesh<THREE.CylinderGeometry, THREE.MeshLambertMaterial>>;
  queue: THREE.Group;
  key: string;
  info: DrawnVertiport;
}

export class PadScene {
  readonly group = new THREE.Group();
  private readonly drawn = new Map<string, Drawn>();
  private readonly padGeometry = new THREE.CylinderGeometry(PAD_RADIUS, PAD_RADIUS, 1.2, 32).rotateX(Math.PI / 2);
  private readonly ringGeometry = new THREE.RingGeometry(PAD_RADIUS + 1, PAD_RADIUS + 2.5, 32);
  private readonly boxGeometry = new THREE.BoxGeometry(QUEUE_BOX, QUEUE_BOX, QUEUE_BOX);
  private readonly holdMaterial = new THREE.MeshLambertMaterial({ color: 0xff9900 });
  private readonly waitMaterial = new THREE.MeshLambertMaterial({ color: 0x3a7bd5 });

  constructor(private readonly toEnu: ToEnu) {
    this.group.name = 'vertiports';
  }

  /** Draws a vertiport as it is now (a new one, or changes to pads and queue). */
  set(v: Vertiport): void {
    if (!v.active) return this.remove(v.id);
    let d = this.drawn.get(v.id);
    if (!d) d = this.create(v);
    const key = JSON.stringify([v.pads.map((p) => p.status), v.queue]);
    if (key === d.key) return;
    d.key = key;
    for (const p of v.pads) {
      const mesh = d.pads.get(p.id);
      mesh?.material.color.setHex(PAD_COLOURS[p.status]);
    }
    d.queue.clear();
    v.queue.forEach((q, i) => {
      const box = new THREE.Mesh(this.boxGeometry, q.holding ? this.holdMaterial : this.waitMaterial);
      box.position.set(0, 0, QUEUE_BOX / 2 + i * (QUEUE_BOX + 2));
      box.name = `queue-${q.agentId}`;
      d.queue.add(box);
    });
    d.info = {
      id: v.id,
      pads: v.pads.map((p) => ({ id: p.id, status: p.status, colour: d.pads.get(p.id)?.material.color.getHex() ?? 0 })),
      queueBoxes: d.queue.children.length,
      holding: v.queue.filter((q) => q.holding).length,
    };
  }

  remove(id: string): void {
    const d = this.drawn.get(id);
    if (!d) return;
    this.group.remove(d.group);
    for (const m of d.pads.values()) m.material.dispose();
    this.drawn.delete(id);
  }

  /** What is drawn, for the test hook. */
  info(): DrawnVertiport[] {
    return [...this.drawn.values()].map((d) => d.info);
  }

  private create(v: Vertiport): Drawn {
    const [x, y] = this.toEnu(v.position);
    const group = new THREE.Group();
    group.name = `vertiport-${v.id}`;
    group.position.set(x, y, v.position.alt ?? 0);
    const pads = new Map<string, THREE.Mesh<THREE.CylinderGeometry, THREE.MeshLambertMaterial>>();
    for (const p of v.pads) {
      const mesh = new THREE.Mesh(this.padGeometry, new THREE.MeshLambertMaterial({ color: PAD_COLOURS[p.status] }));
      mesh.position.set(p.position[0], p.position[1], p.position[2] + 0.6);
      mesh.name = `pad-${p.id}`;
      const ring = new THREE.Mesh(this.ringGeometry, new THREE.MeshBasicMaterial({ color: 0xffffff, side: THREE.DoubleSide }));
      ring.position.set(p.position[0], p.position[1], p.position[2] + 1.3);
      group.add(mesh, ring);
      pads.set(p.id, mesh);
    }
    const fix = new THREE.Mesh(new THREE.SphereGeometry(6, 12, 8), new THREE.MeshBasicMaterial({ color: 0x9fd3ff }));
    fix.position.set(...v.approachFix);
    const circle = new THREE.LineLoop(
      new THREE.BufferGeometry().setFromPoints(Array.from({ length: 48 }, (_, i) => {
        const a = (i / 48) * 2 * Math.PI;
        return new THREE.Vector3(v.approachFix[0] + v.holding.radius * Math.cos(a), v.approachFix[1] + v.holding.radius * Math.sin(a), v.approachFix[2]);
      })),
      new THREE.LineBasicMaterial({ color: 0x9fd3ff }),
    );
    const queue = new THREE.Group();
    // The queue column stands west of the westernmost pad.
    const west = Math.min(...v.pads.map((p) => p.position[0]));
    queue.position.set(west - 30, 0, 0);
    group.add(fix, circle, queue);
    this.group.add(group);
    const d: Drawn = { group, pads, queue, key: '', info: { id: v.id, pads: [], queueBoxes: 0, holding: 0 } };
    this.drawn.set(v.id, d);
    return d;
  }
}
