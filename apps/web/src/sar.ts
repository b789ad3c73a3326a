import { SarOperation as SarOperationSchema, validate, type GeoPoint, type SarOperation, type Vec3 } from '@cam/protocol';
import { enuToGeodetic } from '@cam/sim';
import type { App } from './app';

// The SAR operator's actions from this tab: announce an operation over a circle (the SAR service
// activates it, closes the airspace and tasks quadrotors) and end one. Also what the tab knows of
// each unit's search track: the waypoint command the SAR service sent it, which reaches this tab
// on the AgentCommand topic (or in a snapshot, as the agent's active command).

export interface SarRequest {
  /** The centre on Earth, or `position`: ENU metres [east, north] around the world origin. */
  center?: { lat: number; lon: number };
  position?: [number, number] | [number, number, number];
  /** Metres. */
  radius: number;
  /** Length of the time window, minutes from now. */
  minutes: number;
  name?: string;
  id?: string;
  /** Quadrotors the operator asks the SAR service to task (it prefers them to its own units). */
  units?: string[];
}

export const SAR_LIMITS = { radius: [1, 50_000], minutes: [0.1, 24 * 60] } as const;

function inRange(field: string, value: unknown, [min, max]: readonly [number, number], unit: string): number {
  if (typeof value !== 'number' || !Number.isFinite(value) || value < min || value > max) {
    throw new Error(`announceSar: ${field}: must be ${unit} from ${min} to ${max}, got ${JSON.stringify(value)}`);
  }
  return value;
}

/** The centre as a geodetic point, from either form of the request; errors name the field. */
export function sarCenter(req: SarRequest, origin: GeoPoint): { lat: number; lon: number } {
  if (req.center && req.position) throw new Error('announceSar: give either center ({lat, lon}) or position ([east, north]), not both');
  if (req.center) {
    const { lat, lon } = req.center;
    inRange('center.lat', lat, [-90, 90], 'degrees');
    inRange('center.lon', lon, [-180, 180], 'degrees');
    return { lat, lon };
  }
  const p = req.position;
  if (!Array.isArray(p) || p.length < 2 || !Number.isFinite(p[0]) || !Number.isFinite(p[1])) {
    throw new Error(`announceSar: position: must be [east, north] in metres (or give center: {lat, lon}), got ${JSON.stringify(p)}`);
  }
  const g = enuToGeodetic([p[0], p[1], 0], origin);
  return { lat: g.lat, lon: g.lon };
}

/** Builds the 'announced' operation (checked against the protocol schema). */
export function buildAnnouncement(req: SarRequest, origin: GeoPoint, hubNowMs: number, issuedBy: string): SarOperation {
  const radius = inRange('radius', req.radius, SAR_LIMITS.radius, 'metres');
  const minutes = inRange('minutes', req.minutes, SAR_LIMITS.minutes, 'minutes');
  const center = sarCenter(req, origin);
  const start = Math.round(hubNowMs);
  const op: SarOperation = {
    id: req.id ?? `sar-${issuedBy.replace(/^tab-/, '')}-${start.toString(36)}`,
    name: req.name?.trim() || `SAR at ${center.lat.toFixed(4)}, ${center.lon.toFixed(4)}`,
    area: { kind: 'circle', center, radius },
    status: 'announced',
    start,
    end: Math.round(start + minutes * 60_000),
    ...(req.units && req.units.length > 0 ? { units: [...req.units] } : {}),
    issuedBy,
  };
  const checked = validate('SarOperation', SarOperationSchema, op);
  if (!checked.ok) throw new Error(checked.error);
  return checked.value;
}

/** Publishes a new operation through the hub; resolves to its id. */
export async function announceSar(app: App, req: SarRequest): Promise<string> {
  const client = app.link.require();
  const op = buildAnnouncement(req, app.worldDescription.origin, client.hubNow(), app.ownerId);
  await client.publishSarOperation(op);
  return op.id;
}

/** Ends an operation as its operator: the SAR service lifts the zone and sends the units to hold. */
export async function endSar(app: App, id: string): Promise<void> {
  const op = app.world.operations.get(id);
  if (!op) throw new Error(`endSar: id: no SAR operation '${id}'`);
  if (op.status === 'ended') throw new Error(`endSar: operation '${id}' has already ended`);
  await app.link.require().publishSarOperation({ ...op, status: 'ended', issuedBy: app.ownerId });
}

export interface SearchTrack {
  operationId: string;
  unitId: string;
  /** The unit's search waypoints (ENU metres), as commanded by the SAR service. */
  waypoints: Vec3[];
}

/** Search tracks of the active operations' units whose waypoint command this tab has seen. */
export function searchTracks(app: App): SearchTrack[] {
  const out: SearchTrack[] = [];
  for (const op of app.world.operations.values()) {
    if (op.status !== 'active') continue;
    for (const unitId of op.units ?? []) {
      const command = app.store.get(unitId)?.command;
      if (command?.kind === 'waypoints') out.push({ operationId: op.id, unitId, waypoints: command.waypoints });
    }
  }
  return out;
}
