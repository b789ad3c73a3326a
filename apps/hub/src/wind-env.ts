import { DEFAULT_WORLD, WindSpec, validate, type WorldDescription } from '@cam/protocol';

// CAM_WIND: the world's wind, as JSON (a WindSpec). The hub sends it with the world to every client,
// and every owner flies its agents in it; it is set when the hub starts and holds for its life.

/** The default world with the wind of `raw` (undefined when unset); its epoch defaults to `nowMs`. Throws naming the field. */
export function windFromEnv(raw: string | undefined, nowMs: number): WorldDescription | undefined {
  if (raw === undefined || raw.trim() === '') return undefined;
  let value: unknown;
  try {
    value = JSON.parse(raw);
  } catch (error) {
    throw new Error(`CAM_WIND must be a JSON wind spec like {"steady":[5,0,0]}: ${(error as Error).message}`);
  }
  const result = validate('CAM_WIND', WindSpec, value);
  if (!result.ok) throw new Error(result.error);
  return { ...DEFAULT_WORLD, wind: { ...result.value, epoch: result.value.epoch ?? Math.round(nowMs) } };
}
