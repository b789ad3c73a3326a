import { parseArgs, type ParseArgsConfig } from 'node:util';

// One `cam` command: its options, declared once, drive the parser (node:util parseArgs, strict), the
// `--help` text and the types of the values a command's run() receives.

export interface OptionSpec {
  type: 'string' | 'boolean';
  /** One line for --help. */
  help: string;
  /** The value's placeholder in --help, e.g. 'URL' or 'm/s'. */
  value?: string;
  short?: string;
  /** May be given more than once (string options): run() gets every value, in order. */
  multiple?: boolean;
}
export type OptionSpecs = Record<string, OptionSpec>;

/** What run() gets: each string option as string | undefined, each flag as boolean. */
export type Values<O extends OptionSpecs> = {
  [K in keyof O]: O[K]['type'] extends 'boolean' ? boolean : O[K]['multiple'] extends true ? string[] : string | undefined;
};

export interface CommandSpec<O extends OptionSpecs> {
  name: string;
  /** One line for `cam help`. */
  summary: string;
  /** Positional arguments as shown in usage, e.g. ['<scenario>']; a name in [brackets] is optional. */
  args?: string[];
  /** Further lines of help after the options. */
  details?: string;
  options: O;
  run(values: Values<O>, positionals: string[]): Promise<number>;
}

export interface Command {
  name: string;
  summary: string;
  help(): string;
  /** Parses argv (errors are CliError naming the flag) and runs; --help prints help and returns 0. */
  main(argv: string[]): Promise<number>;
}

/** A mistake in how the command was called (exit code 1): the message names the flag and the limit. */
export class CliError extends Error {
  override name = 'CliError';
}

const HELP: OptionSpec = { type: 'boolean', short: 'h', help: 'show this help' };

export function defineCommand<const O extends OptionSpecs>(spec: CommandSpec<O>): Command {
  const options = { ...spec.options, help: HELP };
  const positionals = spec.args ?? [];
  const required = positionals.filter((a) => !a.startsWith('[')).length;
  const variadic = positionals.some((a) => a.includes('...'));
  const help = () => {
    const rows = Object.entries(options).map(([name, o]) => {
      const flag = `${o.short ? `-${o.short}, ` : '    '}--${name}${o.type === 'string' ? ` ${o.value ?? 'value'}` : ''}`;
      return `  ${flag.padEnd(30)} ${o.help}${o.multiple ? ' (repeatable)' : ''}`;
    });
    const usage = ['cam', spec.name, ...positionals, '[options]'].join(' ');
    return `usage: ${usage}\n\n${spec.summary}\n\noptions:\n${rows.join('\n')}\n${spec.details ? `\n${spec.details.trimEnd()}\n` : ''}`;
  };
  return {
    name: spec.name,
    summary: spec.summary,
    help,
    async main(argv) {
      const end = argv.indexOf('--');
      const before = end < 0 ? argv : argv.slice(0, end);
      if (before.includes('--help') || before.includes('-h')) {
        process.stdout.write(help());
        return 0;
      }
      const config: ParseArgsConfig = { args: argv, options: toNodeOptions(options), strict: true, allowPositionals: true };
      let parsed: { values: Record<string, unknown>; positionals: string[] };
      try {
        parsed = parseArgs(config) as typeof parsed;
      } catch (err) {
        throw new CliError(explain(err as Error & { code?: string }, options));
      }
      const given = parsed.positionals.length;
      if (given < required) throw new CliError(`missing ${positionals.slice(given, required).join(' ')} (usage: cam ${spec.name} ${positionals.join(' ')})`);
      if (!variadic && given > positionals.length) {
        throw new CliError(`unexpected argument '${parsed.positionals[positionals.length]}' (usage: cam ${spec.name} ${positionals.join(' ')})`);
      }
      const values: Record<string, unknown> = {};
      for (const [name, o] of Object.entries(spec.options)) {
        values[name] = o.type === 'boolean' ? parsed.values[name] === true : o.multiple ? (parsed.values[name] ?? []) : parsed.values[name];
      }
      return spec.run(values as Values<O>, parsed.positionals);
    },
  };
}

function toNodeOptions(options: OptionSpecs): NonNullable<ParseArgsConfig['options']> {
  const out: NonNullable<ParseArgsConfig['options']> = {};
  for (const [name, o] of Object.entries(options)) out[name] = { type: o.type, ...(o.short ? { short: o.short } : {}), ...(o.multiple ? { multiple: true } : {}) };
  return out;
}

/** node:util's errors, reworded to name the flag the way the user typed it and say what is wrong. */
function explain(err: Error & { code?: string }, options: OptionSpecs): string {
  const flag = /'(-[^' ]+)/.exec(err.message)?.[1];
  switch (err.code) {
    case 'ERR_PARSE_ARGS_UNKNOWN_OPTION':
      return `unknown option ${flag ?? err.message}`;
    case 'ERR_PARSE_ARGS_INVALID_OPTION_VALUE': {
      const name = flag?.replace(/^-+/, '');
      const spec = name ? (options[name] ?? Object.values(options).find((o) => o.short === name)) : undefined;
      if (spec?.type === 'boolean') return `${flag} is a flag and takes no value`;
      return `${flag ?? 'an option'} needs a value${spec?.value ? ` (${spec.value})` : ''}`;
    }
    default:
      return err.message;
  }
}

// Value checks: each error names the flag and the limit.

export function required(name: string, value: string | undefined, what = 'value'): string {
  if (value === undefined || value === '') throw new CliError(`missing --${name} ${what}`);
  return value;
}

export function number(name: string, value: string | undefined, limits: { min: number; max: number; integer?: boolean }, fallback?: number): number {
  if (value === undefined) {
    if (fallback !== undefined) return fallback;
    throw new CliError(`missing --${name} (a number from ${limits.min} to ${limits.max})`);
  }
  const x = value.trim() === '' ? Number.NaN : Number(value);
  if (!Number.isFinite(x)) throw new CliError(`--${name}: '${value}' is not a number`);
  if (limits.integer && !Number.isInteger(x)) throw new CliError(`--${name}: ${x} is not a whole number`);
  if (x < limits.min || x > limits.max) throw new CliError(`--${name}: ${x} is out of range [${limits.min}, ${limits.max}]`);
  return x;
}

export function oneOf<const T extends string>(name: string, value: string | undefined, choices: readonly T[], fallback: T): T {
  if (value === undefined) return fallback;
  if (!(choices as readonly string[]).includes(value)) throw new CliError(`--${name}: must be one of ${choices.join(', ')}, got '${value}'`);
  return value as T;
}

/** Waits for SIGINT or SIGTERM (a long-running command's clean stop). */
export function untilSignal(): Promise<NodeJS.Signals> {
  return new Promise((resolve) => {
    const on = (s: NodeJS.Signals) => {
      process.off('SIGINT', on);
      process.off('SIGTERM', on);
      resolve(s);
    };
    process.on('SIGINT', on);
    process.on('SIGTERM', on);
  });
}
