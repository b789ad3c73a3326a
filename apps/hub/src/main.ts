// Entry point: `node --import tsx apps/hub/src/main.ts`. Reads PORT (default 8080), HOST and CAM_DIAG.
import { startHub } from './server';

function parsePort(raw: string | undefined): number {
  if (raw === undefined || raw === '') return 8080;
  const port = Number(raw);
  if (!Number.isInteger(port) || port < 0 || port > 65535) {
    console.error(`PORT must be an integer between 0 and 65535, got '${raw}'.`);
    process.exit(2);
  }
  return port;
}

const hub = await startHub({
  port: parsePort(process.env.PORT),
  host: process.env.HOST || undefined,
  diag: process.env.CAM_DIAG === '1',
});
console.log(`CAM hub listening on ${hub.url}`);

let stopping = false;
async function shutdown(signal: string): Promise<void> {
  if (stopping) return;
  stopping = true;
  console.log(`CAM hub stopping (${signal})`);
  const force = setTimeout(() => process.exit(1), 5000);
  force.unref();
  await hub.close();
  process.exit(0);
}
process.on('SIGINT', () => void shutdown('SIGINT'));
process.on('SIGTERM', () => void shutdown('SIGTERM'));
