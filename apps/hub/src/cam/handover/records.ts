import type { WorldStore } from '../store';

// The hand-over's records (who an adopted agent goes back to, which agents the hub holds) live in the
// WorldStore, so another hub process, or this one after a restart, carries on with them. The policy
// reads and changes them synchronously inside its one-at-a-time decisions; these mirrors answer from
// this process's copy and write every change through to the store in order. `load` merges what other
// processes recorded (a shared store) before a decision that needs it.

type OnError = (error: unknown) => void;

/** A write-through chain: changes reach the store in the order they were made. */
class Writes {
  private chain: Promise<void> = Promise.resolve();
  constructor(private readonly onError: OnError) {}
  push(write: () => Promise<void>): void {
    this.chain = this.chain.then(write).catch(this.onError);
  }
  idle(): Promise<void> {
    return this.chain;
  }
}

/** agentId -> the owner it returns to (AgentRecord.home in the store). */
export class HomeRecords {
  private readonly local = new Map<string, string>();
  private readonly writes: Writes;
  constructor(private readonly store: WorldStore, onError: OnError) {
    this.writes = new Writes(onError);
  }
  get(agentId: string): string | undefined {
    return this.local.get(agentId);
  }
  set(agentId: string, ownerId: string): void {
    this.local.set(agentId, ownerId);
    this.writes.push(() => this.store.setHome(agentId, ownerId));
  }
  delete(agentId: string): void {
    this.local.delete(agentId);
    this.writes.push(() => this.store.setHome(agentId, undefined));
  }
  idle(): Promise<void> {
    return this.writes.idle();
  }
}

/** agentId -> hub time since which the hub holds it. */
export class HeldRecords {
  private readonly local = new Map<string, number>();
  private readonly writes: Writes;
  constructor(private readonly store: WorldStore, onError: OnError) {
    this.writes = new Writes(onError);
  }
  get size(): number {
    return this.local.size;
  }
  has(agentId: string): boolean {
    return this.local.has(agentId);
  }
  keys(): IterableIterator<string> {
    return this.local.keys();
  }
  [Symbol.iterator](): IterableIterator<[string, number]> {
    return this.local[Symbol.iterator]();
  }
  set(agentId: string, since: number): void {
    this.local.set(agentId, since);
    this.writes.push(() => this.store.holdAgents(new Map([[agentId, since]])));
  }
  delete(agentId: string): void {
    if (!this.local.delete(agentId)) return;
    this.writes.push(() => this.store.unholdAgents([agentId]));
  }
  clear(): void {
    const ids = [...this.local.keys()];
    this.local.clear();
    if (ids.length > 0) this.writes.push(() => this.store.unholdAgents(ids));
  }
  /** Takes in the agents held in the store (by any process), after this process's writes landed. */
  async load(): Promise<void> {
    await this.writes.idle();
    for (const [id, since] of await this.store.heldAgents()) if (!this.local.has(id)) this.local.set(id, since);
  }
  idle(): Promise<void> {
    return this.writes.idle();
  }
}
