// A client-to-server stream argument: StreamItem messages feed it, a Completion ends it.
// It is consumed once, as an AsyncIterable, by the hub method.

export class ClientStream implements AsyncIterableIterator<unknown> {
  private readonly items: unknown[] = [];
  private ended = false;
  private error: Error | undefined;
  private waiter: { resolve: (r: IteratorResult<unknown>) => void; reject: (e: Error) => void } | undefined;

  constructor(
    readonly id: string,
    /** Called when more than `max` items wait unread (the connection is then closed). */
    private readonly onOverflow: (stream: ClientStream) => void,
    private readonly max: number,
  ) {}

  push(item: unknown): void {
    if (this.ended) return;
    const w = this.waiter;
    if (w) {
      this.waiter = undefined;
      w.resolve({ value: item, done: false });
      return;
    }
    this.items.push(item);
    if (this.items.length > this.max) this.onOverflow(this);
  }

  end(error?: Error): void {
    if (this.ended) return;
    this.ended = true;
    this.error = error;
    const w = this.waiter;
    if (!w) return;
    this.waiter = undefined;
    if (error && this.items.length === 0) w.reject(error);
    else w.resolve({ value: undefined, done: true });
  }

  next(): Promise<IteratorResult<unknown>> {
    if (this.items.length > 0) return Promise.resolve({ value: this.items.shift(), done: false });
    if (this.ended) {
      if (this.error) {
        const e = this.error;
        this.error = undefined;
        return Promise.reject(e);
      }
      return Promise.resolve({ value: undefined, done: true });
    }
    return new Promise((resolve, reject) => {
      this.waiter = { resolve, reject };
    });
  }

  return(): Promise<IteratorResult<unknown>> {
    this.items.length = 0;
    this.end();
    return Promise.resolve({ value: undefined, done: true });
  }

  [Symbol.asyncIterator](): AsyncIterableIterator<unknown> {
    return this;
  }
}
