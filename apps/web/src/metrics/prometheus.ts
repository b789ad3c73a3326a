// The hub's /metrics (Prometheus text format): totals of the message counters, and rates from two
// readings.

/** Sum of every sample of the metric `name` (all label sets). Undefined if it is absent. */
export function sumMetric(text: string, name: string): number | undefined {
  let sum: number | undefined;
  for (const line of text.split('\n')) {
    if (line.startsWith('#') || !line.startsWith(name)) continue;
    const rest = line.slice(name.length);
    if (rest[0] !== '{' && rest[0] !== ' ') continue; // another metric sharing the prefix
    const value = Number(rest.slice(rest.lastIndexOf(rest[0] === '{' ? '}' : ' ') + 1).trim().split(/\s+/)[0]);
    if (Number.isFinite(value)) sum = (sum ?? 0) + value;
  }
  return sum;
}

export interface MessageTotals {
  in: number;
  out: number;
}

export function messageTotals(text: string): MessageTotals | undefined {
  const i = sumMetric(text, 'cam_messages_in_total') ?? sumMetric(text, 'cam_messages_in');
  const o = sumMetric(text, 'cam_messages_out_total') ?? sumMetric(text, 'cam_messages_out');
  if (i === undefined && o === undefined) return undefined;
  return { in: i ?? 0, out: o ?? 0 };
}

/** Messages per second between two readings `dt` seconds apart (a counter reset gives 0, not a negative rate). */
export function rates(previous: MessageTotals, current: MessageTotals, dt: number): MessageTotals {
  const rate = (a: number, b: number) => (dt > 0 && b >= a ? (b - a) / dt : 0);
  return { in: rate(previous.in, current.in), out: rate(previous.out, current.out) };
}
