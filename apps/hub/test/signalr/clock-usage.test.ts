// The SignalR layer reads the time and arms timers only through its Clock (so every timeout can run
// on a ManualClock): no source file but clock.ts may call the global timers or Date.
import { readdirSync, readFileSync } from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';

const ROOT = fileURLToPath(new URL('../../src/signalr/', import.meta.url));
// A call of a global timer (not a method such as clock.setTimeout), or of the wall clock.
const FORBIDDEN = /(?<![.\w])(?:setTimeout|setInterval|setImmediate|clearTimeout|clearInterval)\s*\(|\bDate\.now\s*\(|\bnew Date\s*\(|\bperformance\.now\s*\(/g;

function sources(dir: string): string[] {
  return readdirSync(dir, { withFileTypes: true }).flatMap((e) =>
    e.isDirectory() ? sources(path.join(dir, e.name)) : e.name.endsWith('.ts') ? [path.join(dir, e.name)] : [],
  );
}

/** The code without its comments (a comment may name what the code must not call). */
function code(text: string): string {
  return text.replace(/\/\*[\s\S]*?\*\//g, '').replace(/(^|[^:])\/\/.*$/gm, '$1');
}

describe('time in the SignalR layer', () => {
  it('goes through the Clock everywhere but clock.ts', () => {
    const files = sources(ROOT).filter((f) => path.basename(f) !== 'clock.ts');
    expect(files.length).toBeGreaterThan(10);
    const found = files.flatMap((f) =>
      [...code(readFileSync(f, 'utf8')).matchAll(FORBIDDEN)].map((m) => `${path.relative(ROOT, f)}: ${m[0]}`),
    );
    expect(found).toEqual([]);
  });

  it('the check itself catches a bare call', () => {
    expect(code('const t = setTimeout(() => 1, 5); // clock.setTimeout is fine').match(FORBIDDEN)).toEqual(['setTimeout(']);
    expect('this.clock.setTimeout(f, 1); x = Date.now();'.match(FORBIDDEN)).toEqual(['Date.now(']);
  });
});
