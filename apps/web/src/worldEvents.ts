import type { ConvoyPlan, NoFlyZone, SarOperation } from '@cam/protocol';

// What happened in the world, newest last, for the events panel and __cam.events().

export interface WorldEvent {
  at: number; // Date.now()
  kind: 'agent' | 'ownership' | 'command' | 'zone' | 'sar' | 'convoy' | 'connection' | 'error';
  text: string;
}

const LIMIT = 200;

export class EventLog {
  readonly items: WorldEvent[] = [];
  private readonly listeners = new Set<() => void>();
  version = 0;

  add(kind: WorldEvent['kind'], text: string): void {
    this.items.push({ at: Date.now(), kind, text });
    if (this.items.length > LIMIT) this.items.splice(0, this.items.length - LIMIT);
    this.version++;
    for (const l of this.listeners) l();
  }

  on(l: () => void): () => void {
    this.listeners.add(l);
    return () => this.listeners.delete(l);
  }
}

/** The latest version of every zone, operation and convoy plan, keyed by id. */
export class WorldState {
  readonly zones = new Map<string, NoFlyZone>();
  readonly operations = new Map<string, SarOperation>();
  readonly convoys = new Map<string, ConvoyPlan>();
  version = 0;

  clear(): void {
    this.zones.clear();
    this.operations.clear();
    this.convoys.clear();
    this.version++;
  }
}
