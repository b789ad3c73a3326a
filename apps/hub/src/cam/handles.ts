import { randomInt } from 'node:crypto';

// Numeric handles for agent ids, named in compact state frames. Handles are given in order from 1
// and never taken back, so a handle names one id for as long as this process runs. `space` names
// this numbering: a restarted process (or another hub of a cluster) numbers under another space.

export class AgentHandles {
  readonly space: number;
  private readonly byId = new Map<string, number>();
  private next = 1;

  constructor(space = randomInt(1, 2 ** 32 - 1)) {
    this.space = space >>> 0;
  }

  /** The handle of an agent id, given now if it has none yet. */
  of(id: string): number {
    let handle = this.byId.get(id);
    if (handle === undefined) {
      handle = this.next++;
      this.byId.set(id, handle);
    }
    return handle;
  }

  /** The handle of an agent id, if it has one (none is given). */
  get(id: string): number | undefined {
    return this.byId.get(id);
  }

  /** One more than the highest handle given: every handle is below it. */
  get end(): number {
    return this.next;
  }

  /** How many ids have a handle. */
  get size(): number {
    return this.byId.size;
  }
}
