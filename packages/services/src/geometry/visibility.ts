import { clipSegmentConvex, dist, insideConvex, type P2 } from './plane';

// Shortest paths among convex polygonal obstacles on a visibility graph: the shortest obstacle-avoiding path
// between two points bends only at obstacle vertices, so the graph of mutually visible vertices holds it.

export interface VisibilityGraph {
  /** Node 0 is the start, node 1 the goal, the rest are obstacle vertices (pushed out by a few centimetres). */
  nodes: [number, number][];
  /** adjacency[i] = [j, length] for every node j visible from i. */
  adjacency: [number, number][][];
}

/** How far obstacle vertices are pushed outward, metres: keeps edges along a boundary strictly outside it. */
const PAD = 0.01;
/** A segment may touch an obstacle over at most this length, metres (numerical slack, not clearance). */
const TOUCH = 1e-6;

function padded(hull: readonly P2[]): [number, number][] {
  let cx = 0;
  let cy = 0;
  for (const [x, y] of hull) {
    cx += x;
    cy += y;
  }
  cx /= hull.length;
  cy /= hull.length;
  return hull.map(([x, y]) => {
    const d = Math.hypot(x - cx, y - cy) || 1;
    return [x + ((x - cx) / d) * PAD, y + ((y - cy) / d) * PAD];
  });
}

/** Whether segment ab crosses the interior of the convex polygon. */
export function segmentBlocked(a: P2, b: P2, hull: readonly P2[]): boolean {
  const t = clipSegmentConvex(a, b, hull);
  return t !== null && (t[1] - t[0]) * dist(a, b) > TOUCH;
}

/**
 * Builds the visibility graph for start, goal and convex CCW obstacles. Obstacles that contain the start (or
 * the goal) are ignored for edges leaving the start (or reaching the goal), so a vehicle caught inside can
 * still find the way out.
 */
export function buildVisibilityGraph(start: P2, goal: P2, hulls: readonly (readonly P2[])[]): VisibilityGraph {
  const nodes: [number, number][] = [[start[0], start[1]], [goal[0], goal[1]]];
  const owner: number[] = [-1, -1];
  hulls.forEach((hull, h) => {
    for (const v of padded(hull)) {
      if (hulls.some((other) => insideConvex(v, other))) continue; // buried in an overlapping obstacle
      nodes.push(v);
      owner.push(h);
    }
  });
  const containsStart = hulls.map((hull) => insideConvex(start, hull));
  const containsGoal = hulls.map((hull) => insideConvex(goal, hull));
  const adjacency: [number, number][][] = nodes.map(() => []);
  for (let i = 0; i < nodes.length; i++) {
    for (let j = i + 1; j < nodes.length; j++) {
      const visible = hulls.every((hull, h) => {
        if ((i === 0 || j === 0) && containsStart[h]) return true;
        if ((i === 1 || j === 1) && containsGoal[h]) return true;
        return !segmentBlocked(nodes[i], nodes[j], hull);
      });
      if (!visible) continue;
      const w = dist(nodes[i], nodes[j]);
      adjacency[i].push([j, w]);
      adjacency[j].push([i, w]);
    }
  }
  return { nodes, adjacency };
}

/** Dijkstra from node 0 to node 1. Returns the node indices of the path and its length, or null. */
export function shortestPath(graph: VisibilityGraph): { path: number[]; length: number } | null {
  const n = graph.nodes.length;
  const best = new Float64Array(n).fill(Infinity);
  const prev = new Int32Array(n).fill(-1);
  const done = new Uint8Array(n);
  best[0] = 0;
  for (;;) {
    let u = -1;
    for (let i = 0; i < n; i++) if (!done[i] && best[i] < Infinity && (u < 0 || best[i] < best[u])) u = i;
    if (u < 0) return null;
    if (u === 1) break;
    done[u] = 1;
    for (const [v, w] of graph.adjacency[u]) {
      if (best[u] + w < best[v]) {
        best[v] = best[u] + w;
        prev[v] = u;
      }
    }
  }
  const path: number[] = [];
  for (let v = 1; v >= 0; v = prev[v]) path.unshift(v);
  return { path, length: best[1] };
}

/** The shortest path from start to goal around the obstacles, as points (start and goal included). */
export function detour(start: P2, goal: P2, hulls: readonly (readonly P2[])[]): { points: [number, number][]; length: number } | null {
  const graph = buildVisibilityGraph(start, goal, hulls);
  const found = shortestPath(graph);
  if (!found) return null;
  return { points: found.path.map((i) => graph.nodes[i]), length: found.length };
}
