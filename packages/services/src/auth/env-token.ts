import { TOKEN_ENV } from './mint';

// The bearer token of the CLI's hub clients: CAM_TOKEN (printed by `cam token`, or given by the hub
// to its embedded children). Absent: the client connects without one (anonymous).

/** `{ accessToken }` for options that take the token itself, or nothing. */
export function envToken(env: NodeJS.ProcessEnv = process.env): { accessToken?: string } {
  const token = env[TOKEN_ENV];
  return token ? { accessToken: token } : {};
}

/** `{ accessToken }` for CamClient options (a factory, asked at every connect), or nothing. */
export function envAccessToken(env: NodeJS.ProcessEnv = process.env): { accessToken?: () => string } {
  const token = env[TOKEN_ENV];
  return token ? { accessToken: () => token } : {};
}
