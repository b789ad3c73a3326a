import type { SlotOperation } from '@cam/protocol';

// The scheduling core of one vertiport: requests in, pad slots out. Pure and clock-free: every call says
// what time it is (seconds), so the same calls give the same schedule in a headless run and live.
//
// The one rule no policy may break: two slots on one pad never overlap (half-open intervals [start, end)).
// A slot is [start, start + occupancy), occupancy being the vertiport's landing or departure occupancy.

export interface SlotRequestInput {
  requestId: string;
  agentId: string;
  operation: SlotOperation;
  /** Earliest time the vehicle can take the pad, s. */
  eta: number;
  /** How long the operation holds the pad, s. */
  occupancy: number;
  /** Vehicles arriving together (a convoy): consecutive slots once `size` members have asked. */
  group?: { id: string; size: number };
}

export interface Slot {
  requestId: string;
  agentId: string;
  operation: SlotOperation;
  padId: string;
  start: number;
  end: number;
  eta: number;
  /** Grows each time the slot moves (pad or start). */
  revision: number;
  /** Will not move any more. */
  frozen: boolean;
}

export interface SlotScheduler {
  readonly policy: SchedulingPolicy;
  /** A new request, or the same requestId again with a new eta (a late arrival). Returns the slots that changed. */
  request(input: SlotRequestInput, now: number): Slot[];
  /** Withdraws a request; its slot is freed. Returns the slots that changed (the cancelled one is no longer listed). */
  cancel(requestId: string, now: number): Slot[];
  /** Time passes: slots freeze, a policy may re-sequence. Returns the slots that changed. */
  tick(now: number): Slot[];
  /** Every slot assigned and not cancelled, ended ones too (until `forget`), by start. */
  slots(): Slot[];
  /** The slot of a request, if it has one. */
  slot(requestId: string): Slot | undefined;
  /** Requests waiting for the rest of their group. */
  waiting(): string[];
  /** Drops slots that ended before `before` (they can no longer constrain anything). */
  forget(before: number): Slot[];
}

export type SchedulingPolicy = 'fcfs' | 'rolling-horizon';

export interface PadState {
  id: string;
  /** Closed pads take no new slots. */
  closed?: boolean;
}

/** Requests held back until their whole group has asked, then released together in eta order. */
export class GroupGate {
  private readonly groups = new Map<string, Map<string, SlotRequestInput>>();

  /** The requests ready to schedule: this one alone, or its whole group once complete. */
  admit(input: SlotRequestInput): SlotRequestInput[] {
    if (!input.group || input.group.size <= 1) return [input];
    const members = this.groups.get(input.group.id) ?? new Map<string, SlotRequestInput>();
    members.set(input.requestId, input);
    if (members.size < input.group.size) {
      this.groups.set(input.group.id, members);
      return [];
    }
    this.groups.delete(input.group.id);
    return [...members.values()].sort(byEta);
  }

  drop(requestId: string): boolean {
    for (const [id, members] of this.groups) {
      if (members.delete(requestId)) {
        if (members.size === 0) this.groups.delete(id);
        return true;
      }
    }
    return false;
  }

  waiting(): string[] {
    return [...this.groups.values()].flatMap((m) => [...m.keys()]);
  }
}

export const byEta = (a: { eta: number; requestId: string }, b: { eta: number; requestId: string }): number =>
  a.eta - b.eta || (a.requestId < b.requestId ? -1 : a.requestId > b.requestId ? 1 : 0);

export const byStart = (a: Slot, b: Slot): number => a.start - b.start || (a.padId < b.padId ? -1 : a.padId > b.padId ? 1 : 0);

/** Intervals [start, end) of one pad, kept sorted by start. */
export type Busy = { start: number; end: number }[];

/** Earliest t >= from at which [t, t + length) fits between the busy intervals (sorted by start). */
export function earliestFit(busy: Busy, from: number, length: number): number {
  let t = from;
  for (const b of busy) {
    if (b.end <= t) continue;
    if (b.start >= t + length) break;
    t = b.end;
  }
  return t;
}

export function insertBusy(busy: Busy, interval: { start: number; end: number }): void {
  let i = busy.length;
  while (i > 0 && busy[i - 1].start > interval.start) i--;
  busy.splice(i, 0, interval);
}

/**
 * The pad-occupancy invariant over a set of slots: a description of each pair of slots on one pad that
 * overlap (none, for a correct scheduler).
 */
export function overlaps(slots: readonly Slot[]): string[] {
  const byPad = new Map<string, Slot[]>();
  for (const s of slots) byPad.set(s.padId, [...(byPad.get(s.padId) ?? []), s]);
  const out: string[] = [];
  for (const [pad, list] of byPad) {
    list.sort(byStart);
    for (let i = 1; i < list.length; i++) {
      if (list[i].start < list[i - 1].end - 1e-9) out.push(`${pad}: ${list[i - 1].requestId} [${list[i - 1].start}, ${list[i - 1].end}) and ${list[i].requestId} [${list[i].start}, ${list[i].end})`);
    }
  }
  return out;
}
