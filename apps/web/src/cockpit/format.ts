// Number formats shared by the cockpit's readouts.

export function fmt(n: number, digits = 1): string {
  return Number.isFinite(n) ? n.toFixed(digits) : '–';
}

export function enuText(p: readonly number[]): string {
  return `E ${fmt(p[0])} N ${fmt(p[1])}${p.length > 2 ? ` U ${fmt(p[2])}` : ''} m`;
}

export function latLonText(lat: number, lon: number): string {
  return `${Math.abs(lat).toFixed(6)}° ${lat >= 0 ? 'N' : 'S'} ${Math.abs(lon).toFixed(6)}° ${lon >= 0 ? 'E' : 'W'}`;
}

/** Hub time of day, UTC, to the tenth of a second. */
export function clockText(ms: number): string {
  const d = new Date(ms);
  return `${d.toISOString().slice(11, 21)} UTC`;
}

/** m:ss.s */
export function durationText(s: number): string {
  const m = Math.floor(s / 60);
  return `${m}:${(s - m * 60).toFixed(1).padStart(4, '0')}`;
}

export function distanceText(m: number): string {
  return m >= 1000 ? `${(m / 1000).toFixed(3)} km` : `${m.toFixed(1)} m`;
}
