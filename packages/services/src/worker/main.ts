// `cam worker --hub URL` or `node --import tsx packages/services/src/worker/main.ts --hub URL`:
// one headless worker until SIGINT/SIGTERM, when it closes cleanly and the hub hands its agents on.
// Options: --capacity N (default 1000), --id ownerId, --name text, --protocol json|messagepack.
// CAM_HUB_URL stands in for --hub; CAM_TOKEN is the bearer token for a hub that authenticates.
import { hubUrl } from '../cli/commands';
import { num, parseArgs, str } from '../cli/args';
import { TOKEN_ENV } from '../auth/mint';
import { HeadlessWorker } from './worker';

async function main(argv: string[]): Promise<void> {
  const args = parseArgs(argv);
  const hub = args.options.get('hub') ?? process.env.CAM_HUB_URL;
  if (typeof hub !== 'string' || hub === '') throw new Error('give the hub: --hub http://localhost:8080 (or CAM_HUB_URL)');
  const protocol = str(args, 'protocol', 'json');
  if (protocol !== 'json' && protocol !== 'messagepack') throw new Error(`--protocol: must be json or messagepack, got '${protocol}'`);
  const id = args.options.get('id');
  if (id === true) throw new Error('--id needs a value');
  const name = args.options.get('name');
  const worker = await HeadlessWorker.start({
    url: hubUrl(hub),
    capacity: num(args, 'capacity', 1, 100_000, 1_000),
    protocol,
    ...(typeof id === 'string' ? { ownerId: id } : {}),
    ...(typeof name === 'string' ? { name } : {}),
    ...(process.env[TOKEN_ENV] ? { accessToken: process.env[TOKEN_ENV] } : {}),
  });
  process.stderr.write(`cam worker: ${worker.ownerId} ready on ${hubUrl(hub)} (capacity ${worker.capacity})\n`);
  const stop = async () => {
    await worker.close().catch(() => undefined);
    process.exit(0);
  };
  process.once('SIGINT', () => void stop());
  process.once('SIGTERM', () => void stop());
}

main(process.argv.slice(2)).catch((error: unknown) => {
  process.stderr.write(`cam worker: ${(error as Error).message}\n`);
  process.exit(1);
});
