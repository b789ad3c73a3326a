import { CliError } from './command';

// The hub's address as users give it.

/** Accepts the hub's base URL or its /hub endpoint. */
export const hubUrl = (url: string): string => {
  const trimmed = url.replace(/\/+$/, '');
  return trimmed.endsWith('/hub') ? trimmed : `${trimmed}/hub`;
};

/** The --hub option: required, an http(s) URL. */
export function hubOption(value: string | undefined, name = 'hub'): string {
  if (value === undefined || value === '') throw new CliError(`missing --${name} URL (e.g. --${name} http://localhost:8080)`);
  let url: URL;
  try {
    url = new URL(value);
  } catch {
    throw new CliError(`--${name}: '${value}' is not a URL (e.g. http://localhost:8080)`);
  }
  if (url.protocol !== 'http:' && url.protocol !== 'https:') throw new CliError(`--${name}: '${value}' must be an http:// or https:// URL`);
  return hubUrl(value);
}
