import { useQueryClient } from '@tanstack/react-query';
import { useState } from 'react';
import { useNavigate, useSearchParams } from 'react-router';
import { errorMessage } from '../lib/api';
import { authHeaders, setToken } from '../lib/auth';
import { useSession } from '../lib/session';

/**
 * Paste a token once. Kept for this tab only (sessionStorage, sent as a bearer header), or
 * exchanged for an HttpOnly, SameSite=Strict session cookie (POST /session) that this browser
 * keeps until sign-out or expiry; the page never sees the cookie.
 */
export function SignIn() {
  const [token, setValue] = useState('');
  const [remember, setRemember] = useState(false);
  const [error, setError] = useState<string | null>(null);
  const [busy, setBusy] = useState(false);
  const navigate = useNavigate();
  const [params] = useSearchParams();
  const client = useQueryClient();
  const { session } = useSession();
  const next = params.get('next');

  const submit = async (e: React.FormEvent) => {
    e.preventDefault();
    setBusy(true);
    setError(null);
    try {
      const r = remember
        ? await fetch('/api/v1/session', {
            method: 'POST',
            headers: { 'Content-Type': 'application/json' },
            body: JSON.stringify({ token: token.trim() }),
            credentials: 'same-origin',
          })
        : await fetch('/api/v1/session', {
            headers: authHeaders(token.trim()),
            credentials: 'same-origin',
          });
      const body: unknown = await r.json();
      if (!r.ok) {
        const msg = (body as { error?: { message?: string } }).error?.message ?? `HTTP ${r.status}`;
        throw new Error(msg);
      }
      // With a cookie session no token stays in the page: the cookie speaks for this browser.
      setToken(remember ? null : token.trim());
      await client.resetQueries();
      // Only same-site paths: never an open redirect.
      navigate(next && next.startsWith('/') && !next.startsWith('//') ? next : '/');
    } catch (err) {
      setError(errorMessage(err));
    } finally {
      setBusy(false);
    }
  };

  return (
    <section className="narrow">
      <h1>Sign in</h1>
      {session.authenticated ? (
        <p data-testid="signed-in-as">
          Signed in as <strong>{session.name}</strong> ({session.role}).{' '}
          <button
            type="button"
            onClick={() => {
              const ended =
                session.auth === 'cookie'
                  ? fetch('/api/v1/session', { method: 'DELETE', credentials: 'same-origin' })
                  : Promise.resolve();
              void ended
                .catch((err: unknown) => setError(errorMessage(err)))
                .finally(() => {
                  setToken(null);
                  void client.resetQueries();
                });
            }}
          >
            Sign out
          </button>
        </p>
      ) : (
        <p>
          {session.reads_open
            ? 'This server lets anyone on this machine read; a token unlocks annotating (experimenter) and jobs (admin).'
            : 'This server needs a token for every page.'}{' '}
          Ask an admin for one (<code>sidewalk token create NAME --role experimenter</code>).
        </p>
      )}
      <form onSubmit={(e) => void submit(e)} aria-label="Sign in">
        <label>
          API token
          <input
            name="token"
            type="password"
            autoComplete="off"
            required
            value={token}
            onChange={(e) => setValue(e.target.value)}
          />
        </label>
        <label>
          <input
            name="remember"
            type="checkbox"
            checked={remember}
            onChange={(e) => setRemember(e.target.checked)}
          />{' '}
          Stay signed in on this device (session cookie)
        </label>
        <button type="submit" disabled={busy || !token.trim()}>
          Sign in
        </button>
      </form>
      <p className="muted">
        {remember
          ? 'The token is exchanged once for an HttpOnly session cookie; it ends when you sign out, when it expires, or when the token is revoked.'
          : 'The token is kept in this tab only (sessionStorage): closing the tab signs you out.'}
      </p>
      {error && (
        <p className="error" role="alert">
          {error}
        </p>
      )}
    </section>
  );
}
