// A small argument parser: `--name value`, `--name=value`, `--flag`, and positional arguments.

export interface Parsed {
  positional: string[];
  options: Map<string, string | true>;
}

export function parseArgs(argv: readonly string[], flags: readonly string[] = []): Parsed {
  const positional: string[] = [];
  const options = new Map<string, string | true>();
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    if (!a.startsWith('--')) {
      positional.push(a);
      continue;
    }
    const eq = a.indexOf('=');
    const name = eq > 0 ? a.slice(2, eq) : a.slice(2);
    if (eq > 0) options.set(name, a.slice(eq + 1));
    else if (flags.includes(name) || i + 1 >= argv.length || argv[i + 1].startsWith('--')) options.set(name, true);
    else options.set(name, argv[++i]);
  }
  return { positional, options };
}

/** A string option, or the default; an error names the option when it is missing. */
export function str(p: Parsed, name: string, fallback?: string): string {
  const v = p.options.get(name);
  if (typeof v === 'string') return v;
  if (fallback !== undefined) return fallback;
  throw new Error(`missing --${name}`);
}

/** A number option within [min, max]; the error names the option and the limit. */
export function num(p: Parsed, name: string, min: number, max: number, fallback?: number): number {
  const v = p.options.get(name);
  if (v === undefined && fallback !== undefined) return fallback;
  if (v === undefined || v === true) throw new Error(`missing --${name} (a number from ${min} to ${max})`);
  const x = Number(v);
  if (!Number.isFinite(x)) throw new Error(`--${name}: '${v}' is not a number`);
  if (x < min || x > max) throw new Error(`--${name}: ${x} is out of range [${min}, ${max}]`);
  return x;
}
