import type { Vec3 } from '@cam/protocol';

// The reference right-hand side of the N-convoy model's eq. (1) with l_i = 0:
//
//   v_i' = beta * sum_j zeta_ij * phi(|x_i - x_j|) * (v_j - v_i)
//   phi(s) = 1 (s <= sigma/2), exp(-((s - sigma/2)^2 / (sigma^2 - s^2))) (sigma/2 < s < sigma), 0 (s >= sigma)
//
// written straight from the formula: every pair, phi evaluated here (not the shared phi.ts, so a
// bug there shows up against this), no spatial hash, no table, no normalisation. It is the yardstick
// that ConvoySwarm and AgentHost are tested against; it is O(N^2) and not meant for large swarms.

export interface ConvoyRhsInput {
  positions: readonly (readonly number[])[];
  velocities: readonly (readonly number[])[];
  /** Consensus gain, 1/s. */
  beta: number;
  /** Support radius of phi, metres. */
  sigma: number;
  /** N x N, zeta[i][j] = 1 when j connects to i (i hears j), else 0. The diagonal is ignored. */
  zeta: readonly (readonly number[])[];
}

/** Each agent's acceleration [x, y, z] under eq. (1) with l_i = 0. Throws on malformed input, naming the field. */
export function convoyRhs(input: ConvoyRhsInput): Vec3[] {
  const { positions, velocities, beta, sigma, zeta } = input;
  const n = positions.length;
  if (!Number.isFinite(beta)) throw new Error(`convoyRhs: beta must be a finite number, got ${beta}`);
  if (!(sigma > 0) || !Number.isFinite(sigma)) throw new Error(`convoyRhs: sigma must be a positive finite number, got ${sigma}`);
  if (velocities.length !== n) throw new Error(`convoyRhs: velocities has ${velocities.length} rows, positions has ${n}`);
  if (zeta.length !== n) throw new Error(`convoyRhs: zeta has ${zeta.length} rows, expected ${n}`);
  for (let i = 0; i < n; i++) {
    if (positions[i].length !== 3) throw new Error(`convoyRhs: positions.${i} must be [x, y, z]`);
    if (velocities[i].length !== 3) throw new Error(`convoyRhs: velocities.${i} must be [x, y, z]`);
    if (zeta[i].length !== n) throw new Error(`convoyRhs: zeta.${i} has ${zeta[i].length} entries, expected ${n}`);
  }
  const out: Vec3[] = [];
  for (let i = 0; i < n; i++) {
    const a: Vec3 = [0, 0, 0];
    for (let j = 0; j < n; j++) {
      if (j === i || zeta[i][j] === 0) continue;
      const s = Math.hypot(positions[i][0] - positions[j][0], positions[i][1] - positions[j][1], positions[i][2] - positions[j][2]);
      let w: number;
      if (s <= sigma / 2) w = 1;
      else if (s >= sigma) w = 0;
      else w = Math.exp(-((s - sigma / 2) ** 2) / (sigma ** 2 - s ** 2));
      for (let d = 0; d < 3; d++) a[d] += beta * zeta[i][j] * w * (velocities[j][d] - velocities[i][d]);
    }
    out.push(a);
  }
  return out;
}
