// Where adopted agents go: spread over the workers by free capacity. Pure, so the rule is tested alone.

export interface WorkerLoad {
  readonly connectionId: string;
  /** Agents it will take in all (Hello.capacity). */
  readonly capacity: number;
  /** Agents it holds now. */
  readonly load: number;
}

export interface Placement {
  /** connectionId -> agent ids given to that worker, in input order. */
  readonly assigned: Map<string, string[]>;
  /** Agents no worker had room for (the hub holds them until one has). */
  readonly unplaced: string[];
}

/**
 * Each agent goes to the worker with the most free capacity at that moment (ties: the worker listed
 * first), so a burst is spread evenly and a worker is never given more than its capacity.
 */
export function placeAgents(agentIds: readonly string[], workers: readonly WorkerLoad[]): Placement {
  const free = workers.map((w) => Math.max(0, w.capacity - w.load));
  const assigned = new Map<string, string[]>();
  const unplaced: string[] = [];
  for (const id of agentIds) {
    let best = -1;
    for (let i = 0; i < free.length; i++) if (free[i] > 0 && (best < 0 || free[i] > free[best])) best = i;
    if (best < 0) {
      unplaced.push(id);
      continue;
    }
    free[best]--;
    const connectionId = workers[best].connectionId;
    let list = assigned.get(connectionId);
    if (!list) assigned.set(connectionId, (list = []));
    list.push(id);
  }
  return { assigned, unplaced };
}
