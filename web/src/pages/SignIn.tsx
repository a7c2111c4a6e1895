import { useQueryClient } from '@tanstack/react-query';
import { useState } from 'react';
import { useNavigate, useSearchParams } from 'react-router';
import { errorMessage } from '../lib/api';
import { authHeaders, setToken } from '../lib/auth';
import { useSession } from '../lib/session';

/** Paste a token once; it is checked against /session and kept for this tab only. */
export function SignIn() {
  const [token, setValue] = useState('');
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
      const r = await fetch('/api/v1/session', {
        headers: authHeaders(token.trim()),
        credentials: 'same-origin',
      });
      const body: unknown = await r.json();
      if (!r.ok) {
        const msg = (body as { error?: { message?: string } }).error?.message ?? `HTTP ${r.status}`;
        throw new Error(msg);
      }
      setToken(token.trim());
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
              setToken(null);
              void client.resetQueries();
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
        <button type="submit" disabled={busy || !token.trim()}>
          Sign in
        </button>
      </form>
      <p className="muted">
        The token is kept in this tab only (sessionStorage): closing the tab signs you out.
      </p>
      {error && (
        <p className="error" role="alert">
          {error}
        </p>
      )}
    </section>
  );
}
