import * as exported from './cli/commands';
import { CliError, type Command } from './cli/command';
import { ScenarioError } from './scenario/load';

// The `cam` command line: dispatches to the commands of ./cli/commands.ts.

const isCommand = (x: unknown): x is Command => typeof x === 'object' && x !== null && 'main' in x && 'help' in x;
export const COMMANDS: Command[] = Object.values(exported).filter(isCommand);

function usage(): string {
  const rows = COMMANDS.map((c) => `  ${c.name.padEnd(10)} ${c.summary}`);
  return `usage: cam <command> [options]\n\ncommands:\n${rows.join('\n')}\n\n\`cam <command> --help\` gives a command's options.\n`;
}

/** Runs one command; returns the exit code: 0 done, 1 failed or a bad option or value (the message names it), 2 no such command. */
export async function main(argv: string[]): Promise<number> {
  const [name, ...rest] = argv;
  if (name === undefined || name === 'help' || name === '--help' || name === '-h') {
    const topic = name === 'help' ? COMMANDS.find((c) => c.name === rest[0]) : undefined;
    process.stdout.write(topic ? topic.help() : usage());
    return name === undefined ? 2 : 0;
  }
  const command = COMMANDS.find((c) => c.name === name);
  if (!command) {
    process.stderr.write(`cam: unknown command '${name}'\n\n${usage()}`);
    return 2;
  }
  try {
    return await command.main(rest);
  } catch (err) {
    if (err instanceof CliError) {
      process.stderr.write(`cam ${name}: ${err.message}\nsee: cam ${name} --help\n`);
      return 1;
    }
    process.stderr.write(`cam ${name}: ${err instanceof ScenarioError ? err.message : (err as Error).message}\n`);
    return 1;
  }
}
