import { messageTotals, rates, type MessageTotals } from './prometheus';

// Reads the hub's /metrics and turns two readings into message rates. A hub that guards /metrics
// with CAM_METRICS_TOKEN answers 401 to a browser (which has no such token): that is said, not hidden.

export type HubReading = { ok: true; totals: MessageTotals; at: number } | { ok: false; reason: string };

export async function readHub(url: string, fetchFn: typeof fetch = fetch, now: () => number = () => performance.now()): Promise<HubReading> {
  try {
    const res = await fetchFn(url, { cache: 'no-store' });
    if (res.status === 401 || res.status === 403) return { ok: false, reason: 'cannot read the hub\'s /metrics: it needs a token (CAM_METRICS_TOKEN is set on the hub)' };
    if (!res.ok) return { ok: false, reason: `cannot read the hub's /metrics: HTTP ${res.status}` };
    const totals = messageTotals(await res.text());
    if (!totals) return { ok: false, reason: 'the hub\'s /metrics has no cam_messages_in/out counters' };
    return { ok: true, totals, at: now() };
  } catch (err) {
    return { ok: false, reason: `cannot read the hub's /metrics: ${(err as Error).message}` };
  }
}

/** Rates (messages/s) from the previous reading to this one, or undefined for the first. */
export function ratesSince(previous: { totals: MessageTotals; at: number } | undefined, current: { totals: MessageTotals; at: number }): MessageTotals | undefined {
  return previous ? rates(previous.totals, current.totals, (current.at - previous.at) / 1000) : undefined;
}
