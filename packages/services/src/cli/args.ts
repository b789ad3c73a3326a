import { parseArgs as nodeParseArgs } from 'node:util';

// The loose reading of `--name value` used by the worker's own entry point (src/worker/main.ts), on top of
// node:util's tokenizer. The `cam` commands do not use it: they declare their options (./command.ts) and are
// parsed strictly, so an unknown flag is an error there.

export interface Parsed {
  positional: string[];
  options: Map<string, string | true>;
}

export function parseArgs(argv: readonly string[], flags: readonly string[] = []): Parsed {
  const { tokens } = nodeParseArgs({ args: [...argv], strict: false, allowPositionals: true, tokens: true });
  const positional: string[] = [];
  const options = new Map<string, string | true>();
  for (let i = 0; i < tokens.length; i++) {
    const t = tokens[i];
    if (t.kind === 'positional') positional.push(t.value);
    if (t.kind !== 'option') continue;
    if (t.value !== undefined) options.set(t.name, t.value);
    else {
      // Without a declared type node:util cannot know that the next word is this option's value.
      const next = tokens[i + 1];
      if (!flags.includes(t.name) && next?.kind === 'positional') {
        options.set(t.name, next.value);
        i++;
      } else options.set(t.name, true);
    }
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
