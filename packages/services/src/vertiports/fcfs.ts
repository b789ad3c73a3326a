import { byStart, GroupGate, type PadState, type Slot, type SlotRequestInput, type SlotScheduler } from './schedule';

// First come, first served: each request is assigned once, in the order the requests arrive, to the pad
// where it can start soonest; slot start = max(eta, now, the pad's last release), never filling a gap before
// the last slot of a pad. A slot never moves once given (it is frozen at once); a late arrival asks again
// and is assigned anew behind everyone already scheduled. A group (convoy) gets consecutive slots: the
// members in eta order, each starting no earlier than the one before.

export class FcfsScheduler implements SlotScheduler {
  readonly policy = 'fcfs' as const;
  private readonly assigned = new Map<string, Slot>();
  private readonly gate = new GroupGate();

  constructor(private readonly pads: readonly PadState[]) {
    if (pads.length === 0) throw new Error('FcfsScheduler: pads: at least one pad is needed');
  }

  request(input: SlotRequestInput, now: number): Slot[] {
    const old = this.assigned.get(input.requestId);
    if (old) this.assigned.delete(input.requestId);
    else this.gate.drop(input.requestId);
    const changed: Slot[] = [];
    let previousStart = -Infinity;
    for (const r of this.gate.admit(input)) {
      const slot = this.place(r, Math.max(r.eta, now, previousStart));
      if (!slot) continue;
      previousStart = slot.start;
      const before = r.requestId === old?.requestId ? old : undefined;
      slot.revision = before ? before.revision + 1 : 0;
      this.assigned.set(r.requestId, slot);
      changed.push(slot);
    }
    return changed;
  }

  cancel(requestId: string, _now?: number): Slot[] {
    this.assigned.delete(requestId);
    this.gate.drop(requestId);
    return [];
  }

  tick(): Slot[] {
    return [];
  }

  slots(): Slot[] {
    return [...this.assigned.values()].sort(byStart);
  }

  slot(requestId: string): Slot | undefined {
    return this.assigned.get(requestId);
  }

  waiting(): string[] {
    return this.gate.waiting();
  }

  forget(before: number): Slot[] {
    const gone = [...this.assigned.values()].filter((s) => s.end < before);
    for (const s of gone) this.assigned.delete(s.requestId);
    return gone;
  }

  /** The pad that frees soonest after `from`; ties go to the pad listed first. */
  private place(r: SlotRequestInput, from: number): Slot | undefined {
    let best: { pad: string; start: number } | undefined;
    for (const pad of this.pads) {
      if (pad.closed) continue;
      let release = -Infinity;
      for (const s of this.assigned.values()) if (s.padId === pad.id && s.end > release) release = s.end;
      const start = Math.max(from, release);
      if (!best || start < best.start) best = { pad: pad.id, start };
    }
    if (!best) return undefined;
    return { requestId: r.requestId, agentId: r.agentId, operation: r.operation, padId: best.pad, start: best.start, end: best.start + r.occupancy, eta: r.eta, revision: 0, frozen: true };
  }
}
