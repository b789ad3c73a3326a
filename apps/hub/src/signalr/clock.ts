// Time as a dependency. The SignalR layer and the CAM hub read the time and arm timers only
// through a Clock, so keep-alives, timeouts, grace periods and TTLs can be driven by a test clock
// that moves only when the test says so.

/** A timer armed through a Clock; cancel() is idempotent. */
export interface Timer {
  cancel(): void;
}

export interface Clock {
  /** Milliseconds since the Unix epoch. */
  now(): number;
  /** Runs `fn` once after `ms`. Real timers are unref'd: a pending timer never keeps the process alive. */
  setTimeout(fn: () => void, ms: number): Timer;
  /** Runs `fn` every `ms` until cancelled. */
  setInterval(fn: () => void, ms: number): Timer;
}

/** The real clock: Date.now and Node's timers. */
export const systemClock: Clock = {
  now: () => Date.now(),
  setTimeout(fn, ms) {
    const handle = setTimeout(fn, ms);
    handle.unref?.();
    return { cancel: () => clearTimeout(handle) };
  },
  setInterval(fn, ms) {
    const handle = setInterval(fn, ms);
    handle.unref?.();
    return { cancel: () => clearInterval(handle) };
  },
};

interface Pending {
  at: number;
  seq: number;
  every: number | undefined;
  fn: () => void;
  cancelled: boolean;
}

/**
 * A clock for tests: time stands still until advance() moves it. Timers fire in order of their
 * due time (ties in the order they were armed), each seeing now() equal to its due time.
 */
export class ManualClock implements Clock {
  private time: number;
  private seq = 0;
  private pending: Pending[] = [];

  constructor(start = 1_700_000_000_000) {
    this.time = start;
  }

  now(): number {
    return this.time;
  }

  setTimeout(fn: () => void, ms: number): Timer {
    return this.arm(fn, ms, undefined);
  }

  setInterval(fn: () => void, ms: number): Timer {
    return this.arm(fn, ms, Math.max(1, ms));
  }

  /** Timers not yet fired or cancelled. */
  get pendingTimers(): number {
    return this.pending.filter((p) => !p.cancelled).length;
  }

  /** Moves time forward by `ms`, firing every timer that falls due on the way. */
  advance(ms: number): void {
    if (!(ms >= 0)) throw new RangeError(`ManualClock.advance: ms must be >= 0, got ${ms}`);
    const end = this.time + ms;
    for (;;) {
      const next = this.nextDue(end);
      if (!next) break;
      this.time = next.at;
      if (next.every !== undefined) {
        next.at += next.every;
      } else {
        next.cancelled = true;
      }
      next.fn();
      this.pending = this.pending.filter((p) => !p.cancelled);
    }
    this.time = end;
  }

  private nextDue(end: number): Pending | undefined {
    let best: Pending | undefined;
    for (const p of this.pending) {
      if (p.cancelled || p.at > end) continue;
      if (!best || p.at < best.at || (p.at === best.at && p.seq < best.seq)) best = p;
    }
    return best;
  }

  private arm(fn: () => void, ms: number, every: number | undefined): Timer {
    const entry: Pending = { at: this.time + Math.max(0, ms), seq: this.seq++, every, fn, cancelled: false };
    this.pending.push(entry);
    return {
      cancel: () => {
        entry.cancelled = true;
      },
    };
  }
}

/**
 * Runs `fn` on a later turn of the event loop, after the I/O already waiting. Not a reading of time
 * (no Clock, ManualClock included, holds it back): it is how the layer yields between one
 * connection's queued invocations so that other connections are served in between.
 */
export function nextTurn(fn: () => void): void {
  setImmediate(fn);
}
