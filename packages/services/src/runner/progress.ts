// A progress bar on stderr: redrawn in place on a terminal, a line every 10% otherwise (logs, CI).

export interface ProgressBar {
  update(t: number, duration: number): void;
  done(): void;
}

export function progressBar(stream: NodeJS.WriteStream = process.stderr, label = 'run'): ProgressBar {
  const tty = Boolean(stream.isTTY);
  const started = performance.now();
  let lastDecile = -1;
  let lastDraw = 0;
  const line = (t: number, duration: number) => {
    const f = duration > 0 ? Math.min(1, t / duration) : 1;
    const wall = (performance.now() - started) / 1000;
    const speed = wall > 0 ? t / wall : 0;
    const width = 30;
    const filled = Math.round(f * width);
    return `${label} [${'#'.repeat(filled)}${'.'.repeat(width - filled)}] ${(f * 100).toFixed(0).padStart(3)}%  t=${t.toFixed(1)}/${duration} s  ${speed.toFixed(1)}x real time`;
  };
  return {
    update(t, duration) {
      if (tty) {
        const now = performance.now();
        if (now - lastDraw < 100 && t < duration) return;
        lastDraw = now;
        stream.write(`\r${line(t, duration)}`);
      } else {
        const decile = Math.floor((10 * t) / Math.max(duration, 1e-9));
        if (decile === lastDecile) return;
        lastDecile = decile;
        stream.write(`${line(t, duration)}\n`);
      }
    },
    done() {
      if (tty) stream.write('\n');
    },
  };
}
