// Mean, sample standard deviation and a 95% confidence interval of the mean (Student's t), per metric.

export interface Stat {
  n: number;
  mean: number;
  sd: number;
  /** 95% interval of the mean: mean -+ t(0.975, n - 1) * sd / sqrt(n); [mean, mean] for a single run. */
  ci95: [number, number];
}

// t(0.975, df) for df = 1..30; beyond, the values for 40, 60, 120 and the normal limit, interpolated in 1/df.
const T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.16, 2.145, 2.131, 2.12, 2.11, 2.101, 2.093, 2.086, 2.08, 2.074, 2.069, 2.064, 2.06, 2.056, 2.052, 2.048, 2.045, 2.042];
const TAIL: [number, number][] = [[30, 2.042], [40, 2.021], [60, 2.0], [120, 1.98], [Infinity, 1.96]];

export function t975(df: number): number {
  if (df < 1) return Number.NaN;
  if (df <= 30) return T975[Math.round(df) - 1];
  for (let i = 1; i < TAIL.length; i++) {
    const [d1, t1] = TAIL[i - 1];
    const [d2, t2] = TAIL[i];
    if (df <= d2) {
      const f = (1 / d1 - 1 / df) / (1 / d1 - (d2 === Infinity ? 0 : 1 / d2));
      return t1 + f * (t2 - t1);
    }
  }
  return 1.96;
}

export function stat(values: number[]): Stat {
  const n = values.length;
  const mean = values.reduce((a, b) => a + b, 0) / n;
  if (n < 2) return { n, mean, sd: 0, ci95: [mean, mean] };
  const sd = Math.sqrt(values.reduce((a, x) => a + (x - mean) ** 2, 0) / (n - 1));
  const half = (t975(n - 1) * sd) / Math.sqrt(n);
  return { n, mean, sd, ci95: [mean - half, mean + half] };
}
