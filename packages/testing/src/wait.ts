// Bounded waits for tests: every wait has a limit and, when it runs out, says what it waited for.
// Await an event where there is one (within); poll (until) only for a state that has no event.

/** Rejects when `promise` does not settle within `ms`, naming what was awaited. */
export function within<T>(promise: Promise<T>, ms: number, what: string): Promise<T> {
  let timer: ReturnType<typeof setTimeout> | undefined;
  const timeout = new Promise<never>((_, reject) => {
    timer = setTimeout(() => reject(new Error(`timed out after ${ms} ms waiting for ${what}`)), ms);
  });
  return Promise.race([promise, timeout]).finally(() => clearTimeout(timer));
}

export interface UntilOptions {
  /** Pause between two checks, ms (default 10). */
  everyMs?: number;
}

/**
 * Checks `check` until it returns something other than undefined or false, and resolves with that
 * value; rejects after `ms`, naming what was awaited. A check may be async.
 */
export async function until<T>(
  check: () => T | undefined | false | Promise<T | undefined | false>,
  ms: number,
  what: string,
  options: UntilOptions = {},
): Promise<T> {
  const deadline = Date.now() + ms;
  const every = options.everyMs ?? 10;
  for (;;) {
    const value = await check();
    if (value !== undefined && value !== false) return value;
    if (Date.now() > deadline) throw new Error(`timed out after ${ms} ms waiting until ${what}`);
    await new Promise((resolve) => setTimeout(resolve, every));
  }
}
