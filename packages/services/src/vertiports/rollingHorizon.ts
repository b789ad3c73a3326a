import { byEta, byStart, earliestFit, GroupGate, insertBusy, type Busy, type PadState, type Slot, type SlotRequestInput, type SlotScheduler } from './schedule';

// Rolling-horizon sequencing with constrained position shifting (CPS).
//
// Slots whose start is within `horizon` seconds are frozen: they never move again. Every other request
// stays open, and on each change (a request, a late arrival, a cancellation, a slot freezing) the open
// requests are sequenced again to minimise their total delay sum(start - eta), each placed in sequence order
// on the pad where it fits soonest (gaps between frozen slots included). The search is exhaustive over the
// sequences in which no request moves more than `maxShift` positions from its eta order, as in the
// constrained position shifting of Dear (1976, "The dynamic scheduling of aircraft in the near terminal
// area", MIT Flight Transportation Laboratory R76-9) and the exact CPS algorithms of Balakrishnan and Chandran
// (2010, "Algorithms for scheduling runway operations under constrained position shifting", Operations
// Research 58(6)); the vertiport setting (pads as parallel servers, landings and departures with different
// occupancy) follows Kleinbekman, Mitici and Wei (2018, "eVTOL arrival sequencing and scheduling for
// on-demand urban air mobility", IEEE/AIAA DASC). Only the first `window` open requests are searched (a
// branch and bound, pruned on the delay so far); the rest follow in eta order, and are searched as the
// horizon rolls on. The eta order itself is one of the sequences searched, and is tried first, so a tie
// keeps it. A group (convoy) is one unit of the sequence: its members take consecutive slots.

export interface RollingHorizonOptions {
  /** Seconds before its start at which a slot freezes (default 120). */
  horizon?: number;
  /** Open requests searched per re-sequencing (default 8). */
  window?: number;
  /** Positions a request may move from its eta order (default 2). */
  maxShift?: number;
}

interface Unit {
  members: SlotRequestInput[];
  eta: number;
  key: string;
}

export class RollingHorizonScheduler implements SlotScheduler {
  readonly policy = 'rolling-horizon' as const;
  private readonly frozen = new Map<string, Slot>();
  /** Open requests (not frozen), and the slot each has now. */
  private readonly open = new Map<string, { input: SlotRequestInput; unit: string; slot?: Slot }>();
  private readonly gate = new GroupGate();
  /** Slots frozen since the last report of changes (a freeze is news to the vehicle). */
  private readonly newlyFrozen = new Set<string>();
  private readonly horizon: number;
  private readonly window: number;
  private readonly maxShift: number;

  constructor(private readonly pads: readonly PadState[], options: RollingHorizonOptions = {}) {
    if (pads.length === 0) throw new Error('RollingHorizonScheduler: pads: at least one pad is needed');
    this.horizon = options.horizon ?? 120;
    this.window = options.window ?? 8;
    this.maxShift = options.maxShift ?? 2;
  }

  request(input: SlotRequestInput, now: number): Slot[] {
    const before = new Map<string, Slot>();
    const frozen = this.frozen.get(input.requestId);
    const open = this.open.get(input.requestId);
    if (frozen) {
      // A late arrival (or an earlier one): its frozen slot is given up and it is sequenced again.
      before.set(input.requestId, frozen);
      this.frozen.delete(input.requestId);
    } else if (open) {
      if (open.slot) before.set(input.requestId, open.slot);
      this.open.delete(input.requestId);
    } else this.gate.drop(input.requestId);
    const admitted = frozen || open ? [{ ...input, group: undefined }] : this.gate.admit(input);
    const unit = admitted.length > 1 ? `group:${input.group!.id}` : input.requestId;
    for (const r of admitted) this.open.set(r.requestId, { input: r, unit });
    return this.resequence(now, before);
  }

  cancel(requestId: string, now: number): Slot[] {
    const had = this.frozen.delete(requestId) || this.open.delete(requestId);
    this.gate.drop(requestId);
    return had ? this.resequence(now, new Map()) : [];
  }

  tick(now: number): Slot[] {
    let froze = false;
    for (const [id, o] of this.open) {
      if (o.slot && o.slot.start - now <= this.horizon) {
        froze = true;
        this.freeze(id, o.slot);
      }
    }
    return froze ? this.resequence(now, new Map()) : [];
  }

  slots(): Slot[] {
    const open = [...this.open.values()].flatMap((o) => (o.slot ? [o.slot] : []));
    return [...this.frozen.values(), ...open].sort(byStart);
  }

  slot(requestId: string): Slot | undefined {
    return this.frozen.get(requestId) ?? this.open.get(requestId)?.slot;
  }

  waiting(): string[] {
    return this.gate.waiting();
  }

  forget(before: number): Slot[] {
    const gone = [...this.frozen.values()].filter((s) => s.end < before);
    for (const s of gone) this.frozen.delete(s.requestId);
    return gone;
  }

  private freeze(id: string, slot: Slot): void {
    const unit = this.open.get(id)?.unit;
    this.frozen.set(id, { ...slot, frozen: true });
    this.newlyFrozen.add(id);
    this.open.delete(id);
    // A group freezes whole: its members stay consecutive.
    if (unit) for (const [other, o] of this.open) if (o.unit === unit && o.slot) this.freeze(other, o.slot);
  }

  /** Sequences the open requests again; returns every slot that is new or moved (previous slots in `before`). */
  private resequence(now: number, before: Map<string, Slot>): Slot[] {
    for (const [id, o] of this.open) if (o.slot && !before.has(id)) before.set(id, o.slot);
    const busy = new Map<string, Busy>(this.pads.map((p) => [p.id, []]));
    for (const s of [...this.frozen.values()].sort(byStart)) busy.get(s.padId)?.push({ start: s.start, end: s.end });

    const units = this.units();
    const head = units.slice(0, this.window);
    const order = this.search(head, busy, now);
    const sequence = [...order, ...units.slice(this.window)];

    const changed: Slot[] = [];
    const placements = new Map<string, { pad: string; start: number }>();
    for (const u of sequence) for (const [id, p] of this.placeUnit(u, busy, now)) placements.set(id, p);
    for (const [id, o] of this.open) {
      const p = placements.get(id);
      if (!p) {
        o.slot = undefined;
        continue;
      }
      const old = before.get(id);
      const moved = !old || old.padId !== p.pad || Math.abs(old.start - p.start) > 1e-6;
      o.slot = moved
        ? { requestId: id, agentId: o.input.agentId, operation: o.input.operation, padId: p.pad, start: p.start, end: p.start + o.input.occupancy, eta: o.input.eta, revision: old ? old.revision + 1 : 0, frozen: false }
        : { ...old, eta: o.input.eta };
      if (moved) changed.push(o.slot);
    }
    // Slots already within the horizon freeze at once (the vehicle must know its slot by then).
    for (const [id, o] of [...this.open]) if (o.slot && o.slot.start - now <= this.horizon && this.open.has(id)) this.freeze(id, o.slot);
    const ids = new Set([...changed.map((c) => c.requestId), ...this.newlyFrozen]);
    this.newlyFrozen.clear();
    return [...ids].flatMap((id) => {
      const slot = this.slot(id);
      return slot ? [slot] : [];
    }).sort(byStart);
  }

  private units(): Unit[] {
    const byUnit = new Map<string, SlotRequestInput[]>();
    for (const o of this.open.values()) byUnit.set(o.unit, [...(byUnit.get(o.unit) ?? []), o.input]);
    return [...byUnit.entries()]
      .map(([key, members]) => {
        members.sort(byEta);
        return { key, members, eta: members[0].eta };
      })
      .sort((a, b) => a.eta - b.eta || (a.key < b.key ? -1 : a.key > b.key ? 1 : 0));
  }

  /** Places a unit's members one after another (each no earlier than the one before), on the pad that fits soonest. */
  private placeUnit(u: Unit, busy: Map<string, Busy>, now: number): [string, { pad: string; start: number }][] {
    const out: [string, { pad: string; start: number }][] = [];
    let previous = -Infinity;
    for (const r of u.members) {
      let best: { pad: string; start: number } | undefined;
      for (const pad of this.pads) {
        if (pad.closed) continue;
        const start = earliestFit(busy.get(pad.id)!, Math.max(r.eta, now, previous), r.occupancy);
        if (!best || start < best.start) best = { pad: pad.id, start };
      }
      if (!best) continue;
      insertBusy(busy.get(best.pad)!, { start: best.start, end: best.start + r.occupancy });
      previous = best.start;
      out.push([r.requestId, best]);
    }
    return out;
  }

  /** The least-total-delay order of `units` (given in eta order) with no unit more than maxShift from its place. */
  private search(units: Unit[], busy: Map<string, Busy>, now: number): Unit[] {
    const n = units.length;
    if (n <= 1) return units;
    const used = new Array<boolean>(n).fill(false);
    const current: number[] = [];
    let best: number[] = units.map((_, i) => i);
    let bestCost = Infinity;
    const k = this.maxShift;

    const visit = (position: number, cost: number) => {
      if (cost >= bestCost - 1e-9) return;
      if (position === n) {
        bestCost = cost;
        best = [...current];
        return;
      }
      // The unit whose last allowed position this is must go now.
      const forced = position - k >= 0 && !used[position - k] ? position - k : -1;
      const from = forced >= 0 ? forced : Math.max(0, position - k);
      const to = forced >= 0 ? forced : Math.min(n - 1, position + k);
      for (let j = from; j <= to; j++) {
        if (used[j]) continue;
        const placed = this.placeUnit(units[j], busy, now);
        let delay = 0;
        const members = new Map(units[j].members.map((m) => [m.requestId, m]));
        for (const [id, p] of placed) delay += p.start - members.get(id)!.eta;
        used[j] = true;
        current.push(j);
        visit(position + 1, cost + delay);
        current.pop();
        used[j] = false;
        for (const [id, p] of placed) {
          const list = busy.get(p.pad)!;
          const occupancy = members.get(id)!.occupancy;
          const at = list.findIndex((b) => b.start === p.start && b.end === p.start + occupancy);
          list.splice(at, 1);
        }
      }
    };
    visit(0, 0);
    return best.map((i) => units[i]);
  }
}
