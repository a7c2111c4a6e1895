import { errorMessage } from '../lib/api';

export function ErrorBox({ error, what }: { error: unknown; what: string }) {
  if (!error) return null;
  return (
    <div className="error" role="alert">
      Could not load {what}: {errorMessage(error)}
    </div>
  );
}

export function Loading({ what }: { what: string }) {
  return (
    <p className="muted" aria-busy="true">
      Loading {what}…
    </p>
  );
}
