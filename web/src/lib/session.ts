import { useQuery } from '@tanstack/react-query';
import { sessionReadSessionOptions } from '../client/@tanstack/react-query.gen';
import type { SessionPublic } from '../client/types.gen';

const NOBODY: SessionPublic = {
  authenticated: false,
  name: null,
  role: null,
  reads_open: false,
  can_annotate: false,
  can_plan: false,
  can_run_jobs: false,
  auth: 'none',
};

/** Who this tab is (GET /session): what to show, and whether to ask for a token. */
export function useSession(): {
  session: SessionPublic;
  loading: boolean;
  needsSignIn: boolean;
  error: unknown;
} {
  const q = useQuery({ ...sessionReadSessionOptions(), retry: false, staleTime: 60_000 });
  const unauthorized =
    q.isError &&
    typeof q.error === 'object' &&
    q.error !== null &&
    'error' in q.error &&
    (q.error as { error: { code?: string } }).error.code === 'unauthorized';
  return {
    session: q.data ?? NOBODY,
    loading: q.isPending,
    needsSignIn: unauthorized,
    error: unauthorized ? null : q.error,
  };
}
