// The tab's access token for a hub that authenticates: given once as `?token=` in the page address
// (then dropped from the address bar and kept in localStorage) or typed into the panel. Shared by
// the tabs of one browser, like a login. No token: the tab connects anonymously.

const TOKEN_KEY = 'cam.token';

export function storedToken(): string | undefined {
  try {
    return localStorage.getItem(TOKEN_KEY) || undefined;
  } catch {
    return undefined;
  }
}

/** Keeps a token (or forgets it, for '' or undefined). */
export function storeToken(token: string | undefined): void {
  const t = token?.trim();
  try {
    if (t) localStorage.setItem(TOKEN_KEY, t);
    else localStorage.removeItem(TOKEN_KEY);
  } catch {
    // Storage refused (private mode): the token lives as long as the page.
  }
  memory = t || undefined;
}

let memory: string | undefined;

/** Takes `?token=` from the page address once, so it is neither bookmarked nor shared by copying the URL. */
export function takeTokenFromUrl(): void {
  const url = new URL(location.href);
  const t = url.searchParams.get('token');
  if (t === null) return;
  storeToken(t);
  url.searchParams.delete('token');
  history.replaceState(history.state, '', url.toString());
}

export function currentToken(): string | undefined {
  return storedToken() ?? memory;
}
