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
