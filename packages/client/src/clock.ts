// Hub clock estimate, NTP-like: each sample brackets the hub's reply between two local readings;
// the hub's time is assumed to be read half-way. The median offset resists one slow round trip.

export interface ClockSample {
  /** Local time just before the request, ms. */
  sentAt: number;
  /** Hub time in the reply, ms. */
  hubTime: number;
  /** Local time just after the reply, ms. */
  receivedAt: number;
}

export interface ClockEstimate {
  /** hub time = local time + offset, ms. */
  offset: number;
  /** Median round trip, ms. */
  roundTrip: number;
}

function median(values: number[]): number {
  const sorted = [...values].sort((a, b) => a - b);
  const middle = sorted.length >> 1;
  return sorted.length % 2 === 1 ? sorted[middle] : (sorted[middle - 1] + sorted[middle]) / 2;
}

export function estimateClock(samples: readonly ClockSample[]): ClockEstimate {
  if (samples.length === 0) throw new Error('estimateClock: needs at least one sample');
  const offsets = samples.map((s) => s.hubTime - (s.sentAt + s.receivedAt) / 2);
  const trips = samples.map((s) => s.receivedAt - s.sentAt);
  return { offset: median(offsets), roundTrip: median(trips) };
}

/** Takes `count` samples one after another with `askHub` (the hub's Time method). */
export async function measureClock(
  askHub: () => Promise<number>,
  count: number,
  localNow: () => number = Date.now,
): Promise<ClockEstimate> {
  const samples: ClockSample[] = [];
  for (let i = 0; i < count; i++) {
    const sentAt = localNow();
    const hubTime = await askHub();
    samples.push({ sentAt, hubTime, receivedAt: localNow() });
  }
  return estimateClock(samples);
}
