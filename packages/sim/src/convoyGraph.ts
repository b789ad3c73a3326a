import type { ConvoyGraph } from '@cam/protocol';

// The connection graph zeta_ij of the N-convoy model, as a dense N x N 0/1 matrix over the agents a
// convoy step sees: zeta[i * n + j] = 1 when i hears j. The leader hears nobody under every graph (it
// follows the route). The graph gates the information-borne terms (consensus and the spacing spring);
// repulsion acts between every pair within range, connected or not, so no graph can let two members
// fly into each other. 'all' needs no matrix (callers skip it: that is the fast path).

/** Why `graph` does not fit the convoy, or null. `field` prefixes the message (e.g. 'params.graph'). */
export function convoyGraphProblem(graph: ConvoyGraph | undefined, members: readonly string[], leaderId: string, field = 'params.graph'): string | null {
  if (!graph || graph.kind !== 'edges') return null;
  const set = new Set(members);
  for (let e = 0; e < graph.edges.length; e++) {
    const [from, to] = graph.edges[e];
    if (!set.has(from)) return `${field}.edges.${e}.0: '${from}' is not a member`;
    if (!set.has(to)) return `${field}.edges.${e}.1: '${to}' is not a member`;
    if (from === to) return `${field}.edges.${e}: an agent cannot hear itself`;
    if (to === leaderId) return `${field}.edges.${e}.1: the leader '${to}' hears nobody`;
  }
  return null;
}

/**
 * Fills `out` (at least n * n) with zeta over the agents `ids[0..n)` at positions `pos` (flat xyz);
 * `leader` is the leader's index among them (-1: not known here). 'chain' follows `members` with the
 * leader first; a member not among `ids` (unknown here) breaks its links. Returns false for 'all'
 * (nothing written: every pair is connected).
 */
export function fillZeta(
  graph: ConvoyGraph | undefined,
  ids: readonly string[],
  n: number,
  leader: number,
  members: readonly string[],
  leaderId: string,
  pos: Float64Array,
  out: Uint8Array,
): boolean {
  if (!graph || graph.kind === 'all') return false;
  const order = graph.kind === 'chain' ? chainOrder(members, leaderId) : members;
  out.fill(0, 0, n * n);
  const index = new Map<string, number>();
  for (let i = 0; i < n; i++) index.set(ids[i], i);
  switch (graph.kind) {
    case 'leader':
      if (leader >= 0) for (let i = 0; i < n; i++) if (i !== leader) out[i * n + leader] = 1;
      break;
    case 'chain':
      for (let c = 1; c < order.length; c++) {
        const i = index.get(order[c]);
        const j = index.get(order[c - 1]);
        if (i !== undefined && j !== undefined && i !== leader) out[i * n + j] = 1;
      }
      break;
    case 'nearest': {
      const d2 = new Float64Array(n);
      const cand: number[] = [];
      for (let i = 0; i < n; i++) {
        if (i === leader) continue;
        cand.length = 0;
        for (let j = 0; j < n; j++) {
          if (j === i) continue;
          const dx = pos[3 * j] - pos[3 * i];
          const dy = pos[3 * j + 1] - pos[3 * i + 1];
          const dz = pos[3 * j + 2] - pos[3 * i + 2];
          d2[j] = dx * dx + dy * dy + dz * dz;
          cand.push(j);
        }
        cand.sort((a, b) => d2[a] - d2[b] || a - b);
        for (let c = 0; c < Math.min(graph.k, cand.length); c++) out[i * n + cand[c]] = 1;
      }
      break;
    }
    case 'edges':
      for (const [from, to] of graph.edges) {
        const i = index.get(to);
        const j = index.get(from);
        if (i !== undefined && j !== undefined && i !== leader && i !== j) out[i * n + j] = 1;
      }
      break;
  }
  return true;
}

/** The convoy's members with the leader first, the others in plan order: the chain's order. */
export function chainOrder(members: readonly string[], leaderId: string): string[] {
  return [leaderId, ...members.filter((m) => m !== leaderId)];
}
