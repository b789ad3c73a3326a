import type { AgentState, ConvoyPlan, SarOperation } from '@cam/protocol';
import { Track } from '../interpolation';
import { MetricsSeries } from '../metrics/series';
import { AgentStore, sampleOf } from '../store';
import { WorldState } from '../worldEvents';
import type { LoadedRecording } from './recording';
import { indexAt, stateAt, worldAt } from './timeline';

// Plays a loaded recording: a clock (play, pause, seek, speed) and, at its time, the agents in a
// store and the world in a WorldState of their own, which the renderer draws instead of the live
// ones. Every frame each agent's pose is the recording's state at the clock's time, interpolated
// between the bracketing states; nothing is sent anywhere.

export const REPLAY_OWNER = 'replay-viewer';
export const SPEED_LIMITS = { min: 0.1, max: 64 } as const;

export class ReplayPlayer {
  readonly store = new AgentStore(REPLAY_OWNER, Infinity); // a paused recording is not a lost feed: never drawn as stale
  readonly world = new WorldState();
  /** The convoy and SAR figures over the whole recording, sampled on its own state grid. */
  readonly metrics: MetricsSeries;
  /** Bumped by every seek: drawings that accumulate over time (flown paths) start again. */
  seeks = 0;
  private clock = 0;
  private rate = 1;
  private running = false;
  private lastMs: number | undefined;
  private worldCount = -1;
  private readonly worldTimes: number[];
  private readonly listeners = new Set<() => void>();

  constructor(readonly recording: LoadedRecording) {
    this.worldTimes = recording.world.map((m) => m.t);
    this.metrics = sampleRecording(recording);
    this.apply(performance.now());
  }

  get duration(): number {
    return this.recording.duration;
  }
  get time(): number {
    return this.clock;
  }
  get playing(): boolean {
    return this.running;
  }
  get speed(): number {
    return this.rate;
  }

  /** Called on every change of time, speed or play state (the timeline UI). */
  onChange(l: () => void): () => void {
    this.listeners.add(l);
    return () => this.listeners.delete(l);
  }
  private changed(): void {
    for (const l of this.listeners) l();
  }

  play(): void {
    if (this.clock >= this.duration) this.clock = 0;
    this.running = true;
    this.lastMs = undefined;
    this.changed();
  }

  pause(): void {
    this.running = false;
    this.changed();
  }

  setSpeed(x: number): void {
    if (!Number.isFinite(x) || x < SPEED_LIMITS.min || x > SPEED_LIMITS.max) throw new Error(`replay.speed: must be a factor from ${SPEED_LIMITS.min} to ${SPEED_LIMITS.max}, got ${x}`);
    this.rate = x;
    this.changed();
  }

  seek(t: number): void {
    if (!Number.isFinite(t)) throw new Error(`replay.seek: time: must be seconds from 0 to ${this.duration.toFixed(2)}, got ${t}`);
    this.clock = Math.min(Math.max(t, 0), this.duration);
    this.seeks++;
    this.apply(performance.now());
    this.changed();
  }

  /** The render loop's per-frame call (the same slot as the live App's tick). */
  tick(nowMs: number): void {
    if (this.running) {
      if (this.lastMs !== undefined) this.clock += ((nowMs - this.lastMs) / 1000) * this.rate;
      this.lastMs = nowMs;
      if (this.clock >= this.duration) {
        this.clock = this.duration;
        this.running = false;
      }
      this.apply(nowMs);
      this.changed();
    }
  }

  private apply(nowMs: number): void {
    const t = this.clock;
    for (const [id, track] of this.recording.agents) {
      const s = stateAt(track, t);
      const record = this.store.get(id);
      if (!s) {
        if (record) this.store.remove(id, 'not in the recording at this time');
        continue;
      }
      if (!record) {
        this.store.announce({ ...track.announcement, state: s }, track.announcement.epoch ?? 0, nowMs);
      } else {
        record.state = s;
        if (record.mode !== s.mode) {
          record.mode = s.mode;
          record.version++;
        }
      }
      // One sample, drawn as is: the interpolation was done on the recording's time line.
      const r = this.store.get(id)!;
      r.track = new Track(0, 0);
      r.track.push(sampleOf(s), nowMs);
      this.store.touch(r, nowMs);
    }
    const count = indexAt(this.worldTimes, t) + 1;
    if (count !== this.worldCount) {
      this.worldCount = count;
      const w = worldAt(this.recording.world, count);
      this.world.zones.clear();
      this.world.operations.clear();
      this.world.convoys.clear();
      for (const [k, z] of w.zones) this.world.zones.set(k, z);
      for (const [k, o] of w.operations) this.world.operations.set(k, o);
      for (const [k, p] of w.convoys) this.world.convoys.set(k, p);
      for (const [id, c] of w.commands) {
        const r = this.store.get(id);
        if (r) r.command = c.value.command;
      }
      this.world.version++;
    }
  }

  /** Agents at the current time: id, type, position (ENU m), velocity, mode. */
  agents(): { id: string; type: string; name: string; position: [number, number, number]; velocity: [number, number, number]; mode: string }[] {
    return [...this.store.all()].map((r) => ({ id: r.id, type: r.type, name: r.name, position: [...r.state.position], velocity: [...r.state.velocity], mode: r.mode }));
  }
}

/**
 * The figures at every time the recording has states, from the latest state of each agent at or
 * before it (not interpolated): on a headless recording that is the runner's own sampling grid.
 */
export function sampleRecording(rec: LoadedRecording): MetricsSeries {
  const series = new MetricsSeries(Math.max(2, rec.stateTimes.length));
  const tracks = [...rec.agents.values()];
  const next = tracks.map(() => 0);
  const latest = new Map<string, AgentState>();
  const convoys = new Map<string, ConvoyPlan>();
  const operations = new Map<string, SarOperation>();
  let w = 0;
  for (const t of rec.stateTimes) {
    for (let k = 0; k < tracks.length; k++) {
      const tr = tracks[k];
      while (next[k] < tr.times.length && tr.times[next[k]] <= t) latest.set(tr.announcement.id, tr.states[next[k]++]);
      if (tr.removedAt !== undefined && tr.removedAt <= t) latest.delete(tr.announcement.id);
    }
    while (w < rec.world.length && rec.world[w].t <= t) {
      const m = rec.world[w++];
      if (m.topic === 'ConvoyPlan') convoys.set(m.value.id, m.value);
      else if (m.topic === 'SarOperation') operations.set(m.value.id, m.value);
    }
    series.sample(t, latest, convoys.values(), operations.values());
  }
  return series;
}
