import { el, toast } from '../ui/dom';
import type { ReplayController } from './controller';

// The replay bar: open a recording (file picker, or drop a file anywhere on the page), then play,
// pause, seek, speed, the time shown, and close (back to live).

const SPEEDS = [0.25, 0.5, 1, 2, 4, 8, 16];

export function fmtTime(t: number): string {
  const m = Math.floor(t / 60);
  const s = t - m * 60;
  return `${m}:${s.toFixed(1).padStart(4, '0')}`;
}

export function installTimelineBar(replay: ReplayController): HTMLElement {
  const picker = el('input', { type: 'file', accept: '.mcap', id: 'replay-file', 'aria-label': 'Open a recording (.mcap)' });
  const openLabel = el('label', { class: 'replay-open', for: 'replay-file', text: 'Open recording…' });
  const play = el('button', { type: 'button', id: 'replay-play', text: 'Play' });
  const slider = el('input', { type: 'range', id: 'replay-seek', min: '0', max: '1', step: '0.1', value: '0', 'aria-label': 'Replay time' });
  const time = el('span', { id: 'replay-time', text: '' });
  const speed = el('select', { id: 'replay-speed', 'aria-label': 'Replay speed' });
  for (const s of SPEEDS) speed.append(el('option', { value: String(s), text: `${s}×` }));
  speed.value = '1';
  const close = el('button', { type: 'button', id: 'replay-close', text: 'Close' });
  const controls = el('span', { class: 'replay-controls' }, play, slider, time, speed, close);
  const bar = el('div', { id: 'replay-bar' }, openLabel, picker, controls);
  document.body.append(bar);

  let dragging = false;
  const render = () => {
    const p = replay.player;
    controls.hidden = !p;
    bar.classList.toggle('active', !!p);
    if (!p) return;
    slider.max = String(p.duration);
    if (!dragging) slider.value = String(p.time);
    time.textContent = `${fmtTime(p.time)} / ${fmtTime(p.duration)}`;
    play.textContent = p.playing ? 'Pause' : 'Play';
    speed.value = String(p.speed);
  };
  let unsubscribe: (() => void) | undefined;
  replay.onChange(() => {
    unsubscribe?.();
    unsubscribe = replay.player?.onChange(render);
    render();
  });
  render();

  const open = (file: File) => replay.open(file, file.name).catch((err: unknown) => toast((err as Error).message, 'error'));
  picker.addEventListener('change', () => {
    const file = picker.files?.[0];
    if (file) void open(file);
    picker.value = '';
  });
  play.addEventListener('click', () => {
    const p = replay.player;
    if (p) (p.playing ? p.pause() : p.play());
  });
  slider.addEventListener('input', () => {
    dragging = true;
    replay.player?.seek(Number(slider.value));
  });
  slider.addEventListener('change', () => (dragging = false));
  speed.addEventListener('change', () => replay.player?.setSpeed(Number(speed.value)));
  close.addEventListener('click', () => replay.close());

  window.addEventListener('dragover', (e) => {
    if (e.dataTransfer?.types.includes('Files')) e.preventDefault();
  });
  window.addEventListener('drop', (e) => {
    const file = e.dataTransfer?.files[0];
    if (!file) return;
    e.preventDefault();
    void open(file);
  });
  return bar;
}
