// The compact-support interaction function of the N-convoy model.
//
//   phi(s) = 1                                         for s <= sigma/2
//          = exp(-((s - sigma/2)^2 / (sigma^2 - s^2)))  for sigma/2 < s < sigma
//          = 0                                          for s >= sigma
//
// C1: at sigma/2 the exponent and its slope are 0, so phi = 1 with slope 0 on both sides; towards sigma
// the exponent tends to -infinity, so phi and every derivative tend to 0.

export function phi(s: number, sigma: number): number {
  const half = 0.5 * sigma;
  if (s <= half) return 1;
  if (s >= sigma) return 0;
  const u = s - half;
  return Math.exp(-(u * u) / (sigma * sigma - s * s));
}

// Tabulated phi for large swarms (ConvoySwarm), where exp dominates the step. AgentHost keeps the exact
// phi above. Over the middle band phi is a function of q = s^2 / sigma^2 alone:
//
//   g(q) = exp(-((sqrt(q) - 1/2)^2 / (1 - q)))   for 1/4 < q < 1
//
// so one table serves every sigma, and the caller needs no sqrt to look it up. Linear interpolation
// between nodes h apart errs by at most h^2 / 8 * max |g''| (the classic bound, g being smooth inside
// the band). With e = -N / D, N = (sqrt q - 1/2)^2, D = 1 - q:  g'' = g (e'' + e'^2),
// e' = -(N' D + N) / D^2, e'' = -(N'' D^2 + 2 (N' D + N)) / D^3; sampled densely, max |g''| is about
// 66.5 near q = 0.947 (test/phi.test.ts recomputes it). With 4096 intervals over [1/4, 1]:
// 0.75^2 / (8 * 4096^2) * 66.5 = 2.8e-7, so PHI_TABLE_ERROR = 3e-7 bounds |table - phi| everywhere.

/** Intervals of the phi table over q in [1/4, 1]. */
export const PHI_TABLE_INTERVALS = 4096;
/** Bound on |phiOfSquared(q) - phi(sqrt(q) sigma, sigma)| for every q (see the derivation above). */
export const PHI_TABLE_ERROR = 3e-7;

/** Interleaved [value, slope per interval] at the nodes q_k = 1/4 + k * 0.75 / PHI_TABLE_INTERVALS. */
export const PHI_TABLE: Float64Array = (() => {
  const m = PHI_TABLE_INTERVALS;
  const values = new Float64Array(m + 1);
  for (let k = 0; k <= m; k++) {
    const q = 0.25 + (0.75 * k) / m;
    values[k] = phi(Math.sqrt(q), 1);
  }
  const table = new Float64Array(2 * (m + 1));
  for (let k = 0; k <= m; k++) {
    table[2 * k] = values[k];
    table[2 * k + 1] = k < m ? values[k + 1] - values[k] : 0;
  }
  return table;
})();

/** Scale from q - 1/4 to table intervals. */
export const PHI_TABLE_SCALE = PHI_TABLE_INTERVALS / 0.75;

/** phi from q = s^2 / sigma^2 by the table: 1 for q <= 1/4, 0 for q >= 1, within PHI_TABLE_ERROR. */
export function phiOfSquared(q: number): number {
  if (q <= 0.25) return 1;
  if (q >= 1) return 0;
  const t = (q - 0.25) * PHI_TABLE_SCALE;
  const k = t | 0;
  const o = 2 * k;
  return PHI_TABLE[o] + (t - k) * PHI_TABLE[o + 1];
}


// The same table for lookups without a test for q <= 1/4 (the neighbour-list sweep in ConvoySwarm):
// one node in front (value 1, slope 0) and PHI_TABLE after it. With t = q * PHI_TABLE_SCALE +
// PHI_CLAMPED_BIAS and k = max(t | 0, 0), phi ~ table[2k] + (t - k) table[2k + 1] for q in [0, 1]:
// q <= 1/4 gives k = 0 (t <= 1), so exactly 1; inside the band it is PHI_TABLE's interpolation
// (the error bound holds); at q = 1 the last node gives exactly 0. Zero nodes follow up to
// PHI_CLAMPED_LAST: with k also clamped to at most PHI_CLAMPED_LAST, every q >= 1 (t | 0 exact,
// i.e. q below about 390,000) gives exactly 0, so a sweep may run the pair terms on pairs beyond
// sigma without a branch: they add exact zeros.

/** t = q * PHI_TABLE_SCALE + PHI_CLAMPED_BIAS indexes PHI_CLAMPED (after clamping below at 0). */
export const PHI_CLAMPED_BIAS = 1 - 0.25 * PHI_TABLE_SCALE;

/** Last node of PHI_CLAMPED: nodes after q = 1 (node PHI_TABLE_INTERVALS + 1) up to it are zero. */
export const PHI_CLAMPED_LAST = PHI_TABLE_INTERVALS + 64;

/** [1, 0] then PHI_TABLE then zeros up to node PHI_CLAMPED_LAST: see above. */
export const PHI_CLAMPED: Float64Array = (() => {
  const table = new Float64Array(2 * (PHI_CLAMPED_LAST + 1));
  table[0] = 1;
  table.set(PHI_TABLE, 2);
  return table;
})();
