import type { ReviewReadQueueData } from '../client/types.gen';

/** The failure queue's filter and sort: exactly the /review/queue query, minus paging. */
export type QueueQuery = Omit<NonNullable<ReviewReadQueueData['query']>, 'limit' | 'offset'>;

const TEXT = ['dataset', 'robot', 'label', 'planner', 'annotation_tag', 'vs_planner'] as const;
const INTS = ['bag_id', 'planner_config_id'] as const;
const FLOATS = ['hausdorff_min', 'hausdorff_max', 'vs_hausdorff_min', 'vs_hausdorff_max'] as const;
const OUTCOMES = ['compliant', 'not_compliant', 'deviation'] as const;
const SORTS = ['worst', 'best', 'time'] as const;

/** Every URL parameter the queue's filter owns (the page's own, like sample=, are apart). */
export const QUEUE_KEYS: readonly string[] = [
  ...TEXT,
  ...INTS,
  ...FLOATS,
  'outcome',
  'annotated',
  'sort',
];

function oneOf<T extends string>(values: readonly T[], v: string | null): T | undefined {
  return values.find((x) => x === v);
}

/** The filter in a URL's query string (unknown or malformed values are left out). */
export function parseQueue(params: URLSearchParams): QueueQuery {
  const q: QueueQuery = {};
  for (const k of TEXT) {
    const v = params.get(k);
    if (v) q[k] = v;
  }
  for (const k of INTS) {
    const v = Number.parseInt(params.get(k) ?? '', 10);
    if (Number.isFinite(v) && v > 0) q[k] = v;
  }
  for (const k of FLOATS) {
    const raw = params.get(k);
    const v = raw === null || raw === '' ? Number.NaN : Number(raw);
    if (Number.isFinite(v) && v >= 0) q[k] = v;
  }
  const outcome = oneOf(OUTCOMES, params.get('outcome'));
  if (outcome) q.outcome = outcome;
  const sort = oneOf(SORTS, params.get('sort'));
  if (sort) q.sort = sort;
  const annotated = params.get('annotated');
  if (annotated === 'true' || annotated === 'false') q.annotated = annotated === 'true';
  return q;
}

/** `base` with the queue's keys replaced by `q` (other parameters kept). */
export function withQueue(base: URLSearchParams, q: QueueQuery): URLSearchParams {
  const out = new URLSearchParams(base);
  for (const k of QUEUE_KEYS) out.delete(k);
  for (const [k, v] of Object.entries(q)) {
    if (v !== undefined && v !== null && v !== '') out.set(k, String(v));
  }
  return out;
}

/** A link to the scenario list for this filter. */
export function queueHref(q: QueueQuery): string {
  const s = withQueue(new URLSearchParams(), q).toString();
  return s ? `/scenarios?${s}` : '/scenarios';
}

/** The query string of an API call for this filter (for CSV downloads). */
export function apiQuery(q: QueueQuery, extra: Record<string, string | number> = {}): string {
  const p = withQueue(new URLSearchParams(), q);
  for (const [k, v] of Object.entries(extra)) p.set(k, String(v));
  return p.toString();
}
