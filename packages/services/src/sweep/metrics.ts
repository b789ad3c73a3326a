// A report as flat metric columns: every number (and boolean, as 0/1) under a dotted path; lists of objects
// with an id (convoys, zones, SAR operations) keyed by that id; other lists (time series, routes) left out, as
// are the report's echo of its inputs (`parameters`, `seed`, `scenario`).

const SKIP = new Set(['parameters', 'seed', 'scenario']);

export function flattenReport(report: unknown): Map<string, number> {
  const out = new Map<string, number>();
  const walk = (x: unknown, path: string) => {
    if (typeof x === 'number') {
      if (Number.isFinite(x)) out.set(path, x);
    } else if (typeof x === 'boolean') out.set(path, x ? 1 : 0);
    else if (Array.isArray(x)) {
      for (const item of x) {
        if (typeof item === 'object' && item !== null && typeof (item as { id?: unknown }).id === 'string') walk(item, `${path}.${(item as { id: string }).id}`);
      }
    } else if (typeof x === 'object' && x !== null) {
      for (const [k, v] of Object.entries(x)) if (!(path === '' && SKIP.has(k))) walk(v, path ? `${path}.${k}` : k);
    }
  };
  walk(report, '');
  return out;
}
