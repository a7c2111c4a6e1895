import { useQueries } from '@tanstack/react-query';
import { reviewReadQueueOptions, reviewReadSampleOptions } from '../client/@tanstack/react-query.gen';
import type { ReviewQueuePublic, ReviewSamplePublic } from '../client/types.gen';
import { parseQueue, type QueueQuery, withQueue } from './queue';

/**
 * The list a scenario page steps through with j/k: the failure queue's filter (or a seeded
 * sample of it), carried in the scenario page's URL as `?list=<the list page's query>&at=<i>`.
 * `list` holds exactly the scenario list page's own parameters (lib/queue.ts, plus sample=
 * and seed= for a sample), so a deep link reopens the same list at the same place.
 */
export interface ReviewList {
  query: QueueQuery;
  sample: { n: number; seed: number } | null;
}

const PAGE = 200;

export function encodeList(query: QueueQuery, sample: { n: number; seed: number } | null = null): string {
  const p = withQueue(new URLSearchParams(), query);
  if (sample) {
    p.set('sample', String(sample.n));
    p.set('seed', String(sample.seed));
  }
  return p.toString();
}

export function decodeList(value: string | null): ReviewList | null {
  if (value === null) return null;
  const p = new URLSearchParams(value);
  const n = Number.parseInt(p.get('sample') ?? '', 10);
  const seed = Number.parseInt(p.get('seed') ?? '1', 10);
  return {
    query: parseQueue(p),
    sample: Number.isFinite(n) && n > 0 ? { n, seed: Number.isFinite(seed) ? seed : 1 } : null,
  };
}

/** The scenario page's URL for scenario `id` at position `at` of the list `list` (encoded). */
export function scenarioHref(id: number, list?: string | null, at?: number | null): string {
  if (list === undefined || list === null || at === undefined || at === null) return `/scenarios/${id}`;
  const p = new URLSearchParams();
  p.set('list', list);
  p.set('at', String(at));
  return `/scenarios/${id}?${p.toString()}`;
}

function withoutSort(q: QueueQuery): Omit<QueueQuery, 'sort'> {
  const { sort: _sort, ...rest } = q;
  return rest;
}

/**
 * The scenario ids around position `at` of the list: the page holding it and, at a page's
 * edge, its neighbour, so j/k never waits for a list request.
 */
export function useListNeighbours(
  list: ReviewList | null,
  at: number,
): { total: number | null; idAt: (i: number) => number | undefined; error: unknown } {
  const sample = list?.sample ?? null;
  const page = Math.floor(Math.max(0, at) / PAGE);
  const pages = list && !sample ? [...new Set([page - 1, page, page + 1])].filter((p) => p >= 0) : [];
  const results = useQueries({
    queries: [
      {
        ...reviewReadSampleOptions({
          query: { ...withoutSort(list?.query ?? {}), n: sample?.n ?? 1, seed: sample?.seed ?? 1 },
        }),
        enabled: Boolean(sample),
        staleTime: 60_000,
      },
      ...pages.map((p) => ({
        ...reviewReadQueueOptions({ query: { ...(list?.query ?? {}), limit: PAGE, offset: p * PAGE } }),
        staleTime: 60_000,
      })),
    ],
  });
  const [sampled, ...paged] = results;
  if (!list) return { total: null, idAt: () => undefined, error: null };
  if (sample) {
    const drawn = sampled?.data as ReviewSamplePublic | undefined;
    const ids = drawn?.data.map((d) => d.id) ?? [];
    return { total: drawn?.n ?? null, idAt: (i) => ids[i], error: sampled?.error };
  }
  const byPage = new Map<number, number[]>();
  let total: number | null = null;
  pages.forEach((p, k) => {
    const d = paged[k]?.data as ReviewQueuePublic | undefined;
    if (d) {
      byPage.set(p, d.data.map((x) => x.id));
      total = d.count;
    }
  });
  return {
    total,
    idAt: (i) => byPage.get(Math.floor(i / PAGE))?.[i % PAGE],
    error: paged.find((r) => r.error)?.error,
  };
}
