import { keepPreviousData, useQueries, useQuery } from '@tanstack/react-query';
import { useVirtualizer } from '@tanstack/react-virtual';
import { useMemo, useRef, useState } from 'react';
import { Link, useNavigate, useSearchParams } from 'react-router';
import {
  annotationsReadAnnotationTagsOptions,
  bagsReadBagsOptions,
  plannersReadPlannersOptions,
  resultsReadComplianceOptions,
  reviewReadQueueOptions,
  reviewReadSampleOptions,
} from '../client/@tanstack/react-query.gen';
import type { QueueItemPublic, ReviewQueuePublic, ReviewSamplePublic } from '../client/types.gen';
import { DataBadge } from '../components/DataBadge';
import { ErrorBox, Loading } from '../components/ErrorBox';
import { download, errorMessage, fetchBlob } from '../lib/api';
import { useDataset } from '../lib/dataset';
import { metres } from '../lib/format';
import { useShortcut } from '../lib/keys';
import { apiQuery, parseQueue, type QueueQuery, withQueue } from '../lib/queue';
import { encodeList, scenarioHref } from '../lib/reviewList';

const PAGE = 100;
const ROW_PX = 34;

/** The failure queue: filters (all in the URL), a virtual list, and seeded samples. */
export function Scenarios() {
  const [params, setParams] = useSearchParams();
  const { name: defaultDataset, dataset } = useDataset();
  const parsed = useMemo(() => parseQueue(params), [params]);
  const q: QueueQuery = { ...parsed, dataset: parsed.dataset ?? defaultDataset };
  const setQuery = (next: QueueQuery, replace = false) => {
    const p = withQueue(params, next);
    p.delete('i'); // a new filter is a new sample
    setParams(p, { replace });
  };
  const sampleN = Number.parseInt(params.get('sample') ?? '', 10);
  const seed = Number.parseInt(params.get('seed') ?? '1', 10) || 1;

  return (
    <section>
      <h1>
        Scenarios {q.planner ? `of ${q.planner}` : ''}{' '}
        <DataBadge synthetic={dataset?.synthetic} />
      </h1>
      <Filters q={q} onChange={setQuery} />
      <SamplePanelControls
        n={Number.isFinite(sampleN) ? sampleN : null}
        seed={seed}
        onSample={(n, s) => {
          const p = new URLSearchParams(params);
          p.set('sample', String(n));
          p.set('seed', String(s));
          p.set('i', '0');
          setParams(p);
        }}
        onClose={() => {
          const p = new URLSearchParams(params);
          for (const k of ['sample', 'seed', 'i']) p.delete(k);
          setParams(p);
        }}
      />
      {Number.isFinite(sampleN) && sampleN > 0 && <Sample q={q} n={sampleN} seed={seed} />}
      <QueueList q={q} />
    </section>
  );
}

function Filters({ q, onChange }: { q: QueueQuery; onChange: (q: QueueQuery, replace?: boolean) => void }) {
  const planners = useQuery({ ...plannersReadPlannersOptions(), staleTime: 300_000 });
  const tags = useQuery({ ...annotationsReadAnnotationTagsOptions(), staleTime: 300_000 });
  const bags = useQuery({
    ...bagsReadBagsOptions({ query: { dataset: q.dataset ?? '' } }),
    enabled: Boolean(q.dataset),
  });
  const compliance = useQuery({
    ...resultsReadComplianceOptions({ query: { dataset: q.dataset ?? '' } }),
    enabled: Boolean(q.dataset),
    retry: false,
  });
  const labels = [
    ...new Set(
      (compliance.data?.data ?? []).flatMap((r) => [
        ...Object.keys(r.per_tag),
        ...Object.keys(r.per_situation),
      ]),
    ),
  ].sort();
  // The URL's planners are options before the list arrives, so a deep link shows its filter.
  const plannerNames = [
    ...new Set([
      ...(planners.data?.data ?? []).map((p) => p.name),
      ...[q.planner, q.vs_planner].filter((n): n is string => Boolean(n)),
    ]),
  ];
  const set = <K extends keyof QueueQuery>(k: K, v: QueueQuery[K] | undefined, replace = false) => {
    const next: QueueQuery = { ...q, [k]: v };
    if (k === 'planner') delete next.planner_config_id; // the config was of the old planner
    onChange(next, replace);
  };
  const num = (v: string): number | undefined => (v === '' ? undefined : Math.max(0, Number(v)));

  return (
    <form className="filters" aria-label="Filters" onSubmit={(e) => e.preventDefault()}>
      <label>
        bag
        <select
          name="bag_id"
          value={q.bag_id ?? ''}
          onChange={(e) => set('bag_id', e.target.value ? Number(e.target.value) : undefined)}
        >
          <option value="">any</option>
          {(bags.data?.data ?? []).map((b) => (
            <option key={b.id} value={b.id}>
              {b.file_name}
            </option>
          ))}
        </select>
      </label>
      <label>
        robot
        <select name="robot" value={q.robot ?? ''} onChange={(e) => set('robot', e.target.value || undefined)}>
          <option value="">any</option>
          <option value="jackal">jackal</option>
          <option value="spot">spot</option>
        </select>
      </label>
      <label>
        planner
        <select
          name="planner"
          value={q.planner ?? ''}
          onChange={(e) => set('planner', e.target.value || undefined)}
        >
          <option value="">none (bag order)</option>
          {plannerNames.map((n) => (
            <option key={n} value={n}>
              {n}
            </option>
          ))}
        </select>
      </label>
      <label>
        Hausdorff ≥ (m)
        <input
          name="hausdorff_min"
          type="number"
          min={0}
          step={0.1}
          value={q.hausdorff_min ?? ''}
          disabled={!q.planner}
          onChange={(e) => set('hausdorff_min', num(e.target.value), true)}
        />
      </label>
      <label>
        Hausdorff ≤ (m)
        <input
          name="hausdorff_max"
          type="number"
          min={0}
          step={0.1}
          value={q.hausdorff_max ?? ''}
          disabled={!q.planner}
          onChange={(e) => set('hausdorff_max', num(e.target.value), true)}
        />
      </label>
      <label>
        outcome
        <select
          name="outcome"
          value={q.outcome ?? ''}
          disabled={!q.planner}
          onChange={(e) => set('outcome', (e.target.value || undefined) as QueueQuery['outcome'])}
        >
          <option value="">any</option>
          <option value="compliant">compliant (≤ ε)</option>
          <option value="not_compliant">not compliant (&gt; ε)</option>
          <option value="deviation">deviation (&gt; 3 m)</option>
        </select>
      </label>
      <label>
        tag or situation
        <select name="label" value={q.label ?? ''} onChange={(e) => set('label', e.target.value || undefined)}>
          <option value="">any</option>
          {[...new Set([...labels, ...(q.label ? [q.label] : [])])].map((l) => (
            <option key={l} value={l}>
              {l}
            </option>
          ))}
        </select>
      </label>
      <label>
        annotated
        <select
          name="annotated"
          value={q.annotated === undefined || q.annotated === null ? '' : String(q.annotated)}
          onChange={(e) => set('annotated', e.target.value === '' ? undefined : e.target.value === 'true')}
        >
          <option value="">any</option>
          <option value="true">yes</option>
          <option value="false">no</option>
        </select>
      </label>
      <label>
        annotation tag
        <select
          name="annotation_tag"
          value={q.annotation_tag ?? ''}
          onChange={(e) => set('annotation_tag', e.target.value || undefined)}
        >
          <option value="">any</option>
          {(tags.data?.tags ?? []).map((t) => (
            <option key={t} value={t}>
              {t}
            </option>
          ))}
        </select>
      </label>
      <fieldset className="disagreement">
        <legend>disagreement: and another planner…</legend>
        <select
          name="vs_planner"
          aria-label="other planner"
          value={q.vs_planner ?? ''}
          onChange={(e) => set('vs_planner', e.target.value || undefined)}
        >
          <option value="">none</option>
          {plannerNames.map((n) => (
            <option key={n} value={n}>
              {n}
            </option>
          ))}
        </select>
        <label>
          ≥ (m)
          <input
            name="vs_hausdorff_min"
            type="number"
            min={0}
            step={0.1}
            value={q.vs_hausdorff_min ?? ''}
            disabled={!q.vs_planner}
            onChange={(e) => set('vs_hausdorff_min', num(e.target.value), true)}
          />
        </label>
        <label>
          ≤ (m)
          <input
            name="vs_hausdorff_max"
            type="number"
            min={0}
            step={0.1}
            value={q.vs_hausdorff_max ?? ''}
            disabled={!q.vs_planner}
            onChange={(e) => set('vs_hausdorff_max', num(e.target.value), true)}
          />
        </label>
      </fieldset>
      <label>
        sort
        <select
          name="sort"
          value={q.sort ?? ''}
          onChange={(e) => set('sort', (e.target.value || undefined) as QueueQuery['sort'])}
        >
          <option value="">default (worst first with a planner)</option>
          <option value="worst" disabled={!q.planner}>
            worst first
          </option>
          <option value="best" disabled={!q.planner}>
            best first
          </option>
          <option value="time">bag and time</option>
        </select>
      </label>
      <button type="button" onClick={() => onChange({ dataset: q.dataset })}>
        Clear filters
      </button>
    </form>
  );
}

/** Server-side pages of PAGE rows, fetched as the virtual list scrolls to them. */
function QueueList({ q }: { q: QueueQuery }) {
  const scroller = useRef<HTMLDivElement>(null);
  const first = useQuery({
    ...reviewReadQueueOptions({ query: { ...q, limit: PAGE, offset: 0 } }),
    placeholderData: keepPreviousData,
    retry: false,
  });
  const count = first.data?.count ?? 0;
  const virtual = useVirtualizer({
    count,
    getScrollElement: () => scroller.current,
    estimateSize: () => ROW_PX,
    overscan: 20,
  });
  const rows = virtual.getVirtualItems();
  const pageIds = [...new Set(rows.map((r) => Math.floor(r.index / PAGE)))].filter((p) => p > 0);
  const pages = useQueries({
    queries: pageIds.map((p) => ({
      ...reviewReadQueueOptions({ query: { ...q, limit: PAGE, offset: p * PAGE } }),
      staleTime: 30_000,
    })),
  });
  const byPage = new Map<number, ReviewQueuePublic>();
  if (first.data) byPage.set(0, first.data);
  pageIds.forEach((p, k) => {
    const d = pages[k]?.data;
    if (d) byPage.set(p, d);
  });
  const item = (i: number): QueueItemPublic | undefined =>
    byPage.get(Math.floor(i / PAGE))?.data[i % PAGE];
  const meta = first.data;

  if (first.isPending) return <Loading what="the scenarios" />;
  if (first.error) return <ErrorBox error={first.error} what="the scenarios" />;
  return (
    <div className="queue">
      <p data-testid="queue-count">
        {count} scenario{count === 1 ? '' : 's'}
        {meta?.planner ? `, ${meta.planner} (config ${meta.planner_config_id ?? '–'})` : ''}, sorted{' '}
        {meta?.sort === 'worst' ? 'worst first' : meta?.sort === 'best' ? 'best first' : 'by bag and time'}
      </p>
      {/* An ARIA table: the header's names reach screen readers with each cell, and
          aria-rowcount/rowindex say where the virtual window's rows sit in the whole list. */}
      <div role="table" aria-label="Scenarios" aria-rowcount={count + 1}>
        <div role="rowgroup">
          <div className="queue-head" role="row" aria-rowindex={1}>
            <span role="columnheader">scenario</span>
            <span role="columnheader">bag</span>
            <span role="columnheader">t</span>
            <span role="columnheader">Hausdorff</span>
            {meta?.vs_planner && <span role="columnheader">{meta.vs_planner}</span>}
            <span role="columnheader">tags / situations</span>
            <span role="columnheader">annotations</span>
          </div>
        </div>
        <div ref={scroller} className="queue-scroll" data-testid="queue-scroll">
          <div role="rowgroup" style={{ height: virtual.getTotalSize(), position: 'relative' }} className="queue-rows">
            {rows.map((r) => {
              const it = item(r.index);
              return (
                <div
                  key={r.key}
                  role="row"
                  aria-rowindex={r.index + 2}
                  className="queue-row"
                  data-testid="queue-row"
                  data-index={r.index}
                  style={{ position: 'absolute', top: 0, left: 0, right: 0, height: ROW_PX, transform: `translateY(${r.start}px)` }}
                >
                  {it ? <Row item={it} vs={Boolean(meta?.vs_planner)} href={scenarioHref(it.id, encodeList(q), r.index)} /> : <span role="cell" className="muted">…</span>}
                </div>
              );
            })}
          </div>
        </div>
      </div>
    </div>
  );
}

function Row({ item, vs, href }: { item: QueueItemPublic; vs: boolean; href: string }) {
  return (
    <>
      <span role="cell">
        <Link to={href}>#{item.id}</Link>
      </span>
      <span role="cell" className="ellipsis">
        <Link to={`/bags/${item.bag_id}`} title={item.bag}>
          {item.bag}
        </Link>
      </span>
      <span role="cell">{item.t.toFixed(1)} s</span>
      <span role="cell" data-testid="hausdorff" data-value={item.hausdorff ?? 'inf'} className={item.compliant === false ? 'bad' : ''}>
        {item.status === null ? '–' : metres(item.hausdorff)}
      </span>
      {vs && <span role="cell">{metres(item.vs_hausdorff)}</span>}
      <span role="cell" className="ellipsis">{item.labels.join(', ')}</span>
      <span role="cell" className="ellipsis">
        {item.n_annotations ? `${item.n_annotations}: ${item.annotation_tags.join(', ')}` : ''}
      </span>
    </>
  );
}

function SamplePanelControls({
  n,
  seed,
  onSample,
  onClose,
}: {
  n: number | null;
  seed: number;
  onSample: (n: number, seed: number) => void;
  onClose: () => void;
}) {
  const [size, setSize] = useState(n ?? 50);
  const [s, setS] = useState(seed);
  return (
    <form
      className="sample-controls"
      aria-label="Sample"
      onSubmit={(e) => {
        e.preventDefault();
        onSample(Math.min(1000, Math.max(1, size)), Math.max(0, s));
      }}
    >
      <label>
        Sample N
        <input name="sample_n" type="number" min={1} max={1000} value={size} onChange={(e) => setSize(Number(e.target.value))} />
      </label>
      <label>
        seed
        <input name="seed" type="number" min={0} value={s} onChange={(e) => setS(Number(e.target.value))} />
      </label>
      <button type="submit">Sample</button>
      {n !== null && (
        <button type="button" onClick={onClose}>
          Close sample
        </button>
      )}
    </form>
  );
}

/** A seeded random sample of the filter, stepped with j/k; its annotation-tag tally. */
function Sample({ q, n, seed }: { q: QueueQuery; n: number; seed: number }) {
  const [params, setParams] = useSearchParams();
  const navigate = useNavigate();
  const sample = useQuery({
    ...reviewReadSampleOptions({ query: { ...filterOnly(q), n, seed } }),
    retry: false,
  });
  const [exportError, setExportError] = useState<string | null>(null);
  const total = sample.data?.n ?? 0;
  const i = Math.min(Math.max(0, Number.parseInt(params.get('i') ?? '0', 10) || 0), Math.max(0, total - 1));
  const go = (to: number) => {
    if (!total) return;
    const p = new URLSearchParams(params);
    p.set('i', String((to + total) % total));
    setParams(p, { replace: true });
  };
  useShortcut('j', () => go(i + 1), total > 0);
  useShortcut('k', () => go(i - 1), total > 0);
  const current = sample.data?.data[i];
  const currentHref = current ? scenarioHref(current.id, encodeList(filterOnly(q), { n, seed }), i) : '';
  useShortcut('Enter', () => current && navigate(currentHref), Boolean(current));

  if (sample.isPending) return <Loading what="the sample" />;
  if (sample.error) return <ErrorBox error={sample.error} what="the sample" />;
  const data: ReviewSamplePublic = sample.data;
  const exportCsv = async () => {
    setExportError(null);
    try {
      const blob = await fetchBlob(`/api/v1/review/sample/tally.csv?${apiQuery(filterOnly(q), { n, seed })}`);
      download(blob, `${q.dataset ?? 'all'}-sample-${data.n}-seed-${seed}-tally.csv`);
    } catch (err) {
      setExportError(errorMessage(err));
    }
  };
  return (
    <aside className="sample" aria-label="Sample" data-testid="sample">
      <h2>
        Sample: {data.n} of {data.population} (seed {data.seed}) <DataBadge synthetic={data.synthetic} />
      </h2>
      {current ? (
        <div className="sample-current" data-testid="sample-current" data-scenario={current.id}>
          <p>
            <strong data-testid="sample-position">
              {i + 1} / {data.n}
            </strong>{' '}
            <Link to={currentHref}>scenario #{current.id}</Link> · {current.bag} at{' '}
            {current.t.toFixed(1)} s · Hausdorff {current.status === null ? '–' : metres(current.hausdorff)}
          </p>
          <p className="muted">
            {current.annotation_tags.length ? `annotated: ${current.annotation_tags.join(', ')}` : 'not annotated'}
            {' · '}
            <kbd>j</kbd>/<kbd>k</kbd> next/previous, <kbd>Enter</kbd> opens it
          </p>
          <button type="button" onClick={() => go(i - 1)}>
            ← previous (k)
          </button>{' '}
          <button type="button" onClick={() => go(i + 1)}>
            next (j) →
          </button>
        </div>
      ) : (
        <p>The filter matches no scenario.</p>
      )}
      <table className="data" data-testid="tally">
        <caption>Annotation tags over the sample ({data.n_annotated} of {data.n} annotated)</caption>
        <thead>
          <tr>
            <th scope="col">tag</th>
            <th scope="col">scenarios</th>
            <th scope="col">% of sample</th>
          </tr>
        </thead>
        <tbody>
          {data.tally.map((t) => (
            <tr key={t.tag}>
              <th scope="row">{t.tag}</th>
              <td>{t.n}</td>
              <td>{t.pct.toFixed(1)}</td>
            </tr>
          ))}
        </tbody>
      </table>
      <button type="button" onClick={() => void exportCsv()}>
        Export tally as CSV
      </button>
      {exportError && <p className="error">{exportError}</p>}
    </aside>
  );
}

function filterOnly(q: QueueQuery): Omit<QueueQuery, 'sort'> {
  const { sort: _sort, ...rest } = q;
  return rest;
}
