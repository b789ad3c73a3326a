import type { AgentState } from '@cam/protocol';
import type { AgentHost } from '../src/agentHost';
import { type VehicleParams, horizontalAccelLimit, maxClimb, maxDescent } from '../src/vehicles';

/** Worst observed limit excess over a flight (0 or less = every tick within limits). */
export interface LimitReport {
  speedExcess: number;
  climbExcess: number;
  accelExcess: number;
  verticalAccelExcess: number;
  maxHorizontalAccel: number;
}

/**
 * Steps `host` until `until(state)` or `maxSeconds`, checking one agent's limits every tick.
 * The horizontal acceleration bound is the largest limit over the last 3 s (the attitude lag blends
 * in earlier, higher limits for a few time constants). Returns seconds flown and the report.
 */
export function flyChecked(
  host: AgentHost,
  id: string,
  p: Readonly<VehicleParams>,
  maxSeconds: number,
  until: (s: AgentState) => boolean = () => false,
  onTick?: (s: AgentState) => void,
): { seconds: number; done: boolean; report: LimitReport } {
  const report: LimitReport = { speedExcess: -Infinity, climbExcess: -Infinity, accelExcess: -Infinity, verticalAccelExcess: -Infinity, maxHorizontalAccel: 0 };
  const window: number[] = [];
  const windowLen = Math.round(3 / host.dt);
  let prev = host.state(id)!;
  const ticks = Math.round(maxSeconds / host.dt);
  for (let t = 1; t <= ticks; t++) {
    host.step();
    const s = host.state(id)!;
    onTick?.(s);
    const speedPrev = Math.hypot(prev.velocity[0], prev.velocity[1]);
    const speed = Math.hypot(s.velocity[0], s.velocity[1]);
    window.push(horizontalAccelLimit(p, Math.max(speedPrev, speed)));
    if (window.length > windowLen) window.shift();
    const bound = Math.max(...window);
    const ah = Math.hypot(s.velocity[0] - prev.velocity[0], s.velocity[1] - prev.velocity[1]) / host.dt;
    const av = Math.abs(s.velocity[2] - prev.velocity[2]) / host.dt;
    report.maxHorizontalAccel = Math.max(report.maxHorizontalAccel, ah);
    report.accelExcess = Math.max(report.accelExcess, ah - bound);
    if (!(s.position[2] === 0 && prev.velocity[2] < 0)) {
      report.verticalAccelExcess = Math.max(report.verticalAccelExcess, av - p.maxVerticalAccel);
    }
    report.speedExcess = Math.max(report.speedExcess, speed - p.maxSpeed);
    report.climbExcess = Math.max(report.climbExcess, s.velocity[2] - maxClimb(p, speed), -s.velocity[2] - maxDescent(p, speed));
    prev = s;
    if (until(s)) return { seconds: t * host.dt, done: true, report };
  }
  return { seconds: maxSeconds, done: false, report };
}

export const dist = (a: readonly number[], b: readonly number[]): number => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
