// The bearer token lives in sessionStorage: this tab only, gone when it closes. Requests also
// go out with credentials 'same-origin', so a cookie session (the token exchanged once for
// an HttpOnly cookie) needs no change here: without a stored token, the cookie speaks.
const KEY = 'sidewalk.token';

type Listener = () => void;
const listeners = new Set<Listener>();

export function getToken(): string | null {
  try {
    return window.sessionStorage.getItem(KEY);
  } catch {
    return null; // storage disabled: no token, reads still work where they are open
  }
}

export function setToken(token: string | null): void {
  if (token) window.sessionStorage.setItem(KEY, token);
  else window.sessionStorage.removeItem(KEY);
  listeners.forEach((l) => l());
}

export function onTokenChange(listener: Listener): () => void {
  listeners.add(listener);
  return () => listeners.delete(listener);
}

export function authHeaders(token: string | null = getToken()): Record<string, string> {
  return token ? { Authorization: `Bearer ${token}` } : {};
}
