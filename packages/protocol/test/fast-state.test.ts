import { describe, expect, it } from 'vitest';
import { AgentState, isPlainAgentState, isPlainAgentStateList } from '../src/index';

// The fast state check must never accept what the schema refuses, and what it accepts must be
// exactly what the schema outputs. Seeded mutations of a valid state probe the boundary.

function rng(seed: number): () => number {
  let x = seed >>> 0;
  return () => {
    x = (x + 0x6d2b79f5) >>> 0;
    let t = x;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

const base = (): Record<string, unknown> => ({
  id: 'agent-1',
  seq: 3,
  t: 1.5,
  position: [1, 2, 3],
  velocity: [0, 0, 0],
  attitude: [0, 0.1, -3],
  mode: 'hold',
});

const ODD_VALUES: unknown[] = [
  undefined, null, 0, -1, 1.5, 2 ** 53, Number.NaN, Infinity, -Infinity, '', 'x', 'a b', 'x'.repeat(129),
  [], [1, 2], [1, 2, 3], [1, 2, 3, 4], [1, 'a', 3], [1, Number.NaN, 3], {}, true, 'hold', 'flying', 7,
];
const KEYS = ['id', 'seq', 't', 'position', 'velocity', 'attitude', 'mode', 'epoch', 'extra'];

describe('isPlainAgentState', () => {
  it('accepts a plain valid state as is, with or without epoch', () => {
    expect(isPlainAgentState(base())).toBe(true);
    expect(isPlainAgentState({ ...base(), epoch: 4 })).toBe(true);
  });

  it('never accepts what the schema refuses, and agrees with its output (seeded fuzz)', () => {
    const random = rng(20261213);
    let accepted = 0;
    for (let i = 0; i < 20_000; i++) {
      const value = base();
      const changes = 1 + Math.floor(random() * 3);
      for (let c = 0; c < changes; c++) {
        const key = KEYS[Math.floor(random() * KEYS.length)];
        const odd = ODD_VALUES[Math.floor(random() * ODD_VALUES.length)];
        if (random() < 0.15) delete value[key];
        else value[key] = Array.isArray(odd) ? [...odd] : odd;
      }
      if (!isPlainAgentState(value)) continue;
      accepted++;
      const parsed = AgentState.safeParse(value);
      expect(parsed.success, JSON.stringify(value)).toBe(true);
      expect(parsed.data).toEqual(value);
    }
    expect(accepted).toBeGreaterThan(100);
  });

  it('agrees with the schema on every character of an id (its table against the schema regex)', () => {
    for (let c = 0; c < 0x3000; c++) {
      const id = `a${String.fromCharCode(c)}b`;
      const value = { ...base(), id };
      expect(isPlainAgentState(value), `char ${c}`).toBe(AgentState.safeParse(value).success);
    }
    expect(isPlainAgentState({ ...base(), id: 'x'.repeat(128) })).toBe(true);
    expect(isPlainAgentState({ ...base(), id: 'x'.repeat(129) })).toBe(false);
    expect(isPlainAgentState({ ...base(), id: '' })).toBe(false);
    expect(isPlainAgentState({ ...base(), id: 'a\u{1F681}' })).toBe(false);
  });

  it('checks batch bounds', () => {
    expect(isPlainAgentStateList([])).toBe(false);
    expect(isPlainAgentStateList([base()])).toBe(true);
    expect(isPlainAgentStateList([base(), { ...base(), extra: 1 }])).toBe(false);
    expect(isPlainAgentStateList(Array.from({ length: 5_001 }, base))).toBe(false);
  });
});
