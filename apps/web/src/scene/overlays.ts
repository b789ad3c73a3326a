import * as THREE from 'three';
import type { ConvoyPlan, GeoArea, GeoPoint, NoFlyZone, SarOperation } from '@cam/protocol';

// World events drawn in the airspace: no-fly zones as translucent volumes (a cylinder for a
// circle, an extruded prism for a polygon), SAR areas as tinted ground patches with a fence,
// convoy routes as lines (nominal dashed, current solid).

export type ToEnu = (p: GeoPoint) => [number, number, number];

/** Outline of an area in ENU metres (x, y), closed implicitly. */
export function areaOutline(area: GeoArea, toEnu: ToEnu, segments = 64): THREE.Vector2[] {
  if (area.kind === 'polygon') return area.points.map((p) => {
    const [x, y] = toEnu({ lat: p.lat, lon: p.lon, alt: 0 });
    return new THREE.Vector2(x, y);
  });
  const [cx, cy] = toEnu({ lat: area.center.lat, lon: area.center.lon, alt: 0 });
  const out: THREE.Vector2[] = [];
  for (let i = 0; i < segments; i++) {
    const a = (i / segments) * Math.PI * 2;
    out.push(new THREE.Vector2(cx + area.radius * Math.cos(a), cy + area.radius * Math.sin(a)));
  }
  return out;
}

function disposeObject(o: THREE.Object3D): void {
  o.traverse((c) => {
    const m = c as THREE.Mesh;
    m.geometry?.dispose();
    const mat = m.material as THREE.Material | THREE.Material[] | undefined;
    if (Array.isArray(mat)) mat.forEach((x) => x.dispose());
    else mat?.dispose();
  });
}

function volume(outline: THREE.Vector2[], floor: number, ceiling: number, color: number, opacity: number): THREE.Group {
  const g = new THREE.Group();
  const geometry = new THREE.ExtrudeGeometry(new THREE.Shape(outline), { depth: ceiling - floor, bevelEnabled: false, curveSegments: 1 });
  geometry.translate(0, 0, floor);
  const mesh = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({ color, transparent: true, opacity, depthWrite: false, side: THREE.DoubleSide }));
  mesh.renderOrder = 2;
  const edges = new THREE.LineSegments(new THREE.EdgesGeometry(geometry, 30), new THREE.LineBasicMaterial({ color, transparent: true, opacity: 0.9 }));
  g.add(mesh, edges);
  return g;
}

export class Overlays {
  readonly group = new THREE.Group();
  private readonly zones = new Map<string, { zone: NoFlyZone; obj: THREE.Object3D }>();
  private readonly operations = new Map<string, { op: SarOperation; obj: THREE.Object3D }>();
  private readonly convoys = new Map<string, { plan: ConvoyPlan; obj: THREE.Object3D }>();

  constructor(private readonly toEnu: ToEnu) {
    this.group.name = 'world-events';
  }

  private replace<T>(map: Map<string, { obj: THREE.Object3D } & T>, id: string, entry: ({ obj: THREE.Object3D } & T) | undefined): void {
    const old = map.get(id);
    if (old) {
      this.group.remove(old.obj);
      disposeObject(old.obj);
      map.delete(id);
    }
    if (entry) {
      map.set(id, entry);
      this.group.add(entry.obj);
    }
  }

  setZone(zone: NoFlyZone): void {
    if (!zone.active) return this.replace(this.zones, zone.id, undefined);
    const obj = volume(areaOutline(zone.area, this.toEnu), zone.floor, zone.ceiling, 0xe0403a, 0.18);
    obj.name = `zone-${zone.id}`;
    this.replace(this.zones, zone.id, { zone, obj });
  }

  setOperation(op: SarOperation): void {
    if (op.status === 'ended') return this.replace(this.operations, op.id, undefined);
    const outline = areaOutline(op.area, this.toEnu);
    const color = op.status === 'active' ? 0xff9f1a : 0xffd36b;
    const obj = volume(outline, 0, 25, color, op.status === 'active' ? 0.28 : 0.16);
    obj.name = `sar-${op.id}`;
    this.replace(this.operations, op.id, { op, obj });
  }

  setConvoy(plan: ConvoyPlan): void {
    if (plan.status === 'disbanded') return this.replace(this.convoys, plan.id, undefined);
    const obj = new THREE.Group();
    obj.name = `convoy-${plan.id}`;
    const nominal = new THREE.Line(
      new THREE.BufferGeometry().setFromPoints(plan.nominalRoute.map((p) => new THREE.Vector3(p[0], p[1], p[2]))),
      new THREE.LineDashedMaterial({ color: 0x5c6b7a, dashSize: 25, gapSize: 15 }),
    );
    nominal.computeLineDistances();
    const current = new THREE.Line(
      new THREE.BufferGeometry().setFromPoints(plan.route.map((p) => new THREE.Vector3(p[0], p[1], p[2]))),
      new THREE.LineBasicMaterial({ color: plan.status === 'rerouted' ? 0x00c2a8 : 0x1f9d55 }),
    );
    const marks = new THREE.Points(
      new THREE.BufferGeometry().setFromPoints(plan.route.map((p) => new THREE.Vector3(p[0], p[1], p[2]))),
      new THREE.PointsMaterial({ color: 0x1f9d55, size: 6, sizeAttenuation: false }),
    );
    obj.add(nominal, current, marks);
    this.replace(this.convoys, plan.id, { plan, obj });
  }

  clear(): void {
    for (const id of [...this.zones.keys()]) this.replace(this.zones, id, undefined);
    for (const id of [...this.operations.keys()]) this.replace(this.operations, id, undefined);
    for (const id of [...this.convoys.keys()]) this.replace(this.convoys, id, undefined);
  }

  zoneList(): NoFlyZone[] {
    return [...this.zones.values()].map((z) => z.zone);
  }
  operationList(): SarOperation[] {
    return [...this.operations.values()].map((o) => o.op);
  }
  convoyList(): ConvoyPlan[] {
    return [...this.convoys.values()].map((c) => c.plan);
  }
}
