import { useQuery } from '@tanstack/react-query';
import { Link, useNavigate } from 'react-router';
import {
  resultsReadCdfOptions,
  resultsReadComplianceOptions,
} from '../client/@tanstack/react-query.gen';
import type { PlannerCompliancePublic, SummaryPublic } from '../client/types.gen';
import { Cdf } from '../components/Cdf';
import { DataBadge } from '../components/DataBadge';
import { ErrorBox, Loading } from '../components/ErrorBox';
import { useDataset } from '../lib/dataset';
import { inkOnViridis, metres, pct, viridis } from '../lib/format';
import { queueHref, type QueueQuery } from '../lib/queue';

function configQuery(dataset: string, row: { planner: string; planner_config_id: number }): QueueQuery {
  return { dataset, planner: row.planner, planner_config_id: row.planner_config_id };
}

/** Per dataset: the planner table, the CDF and the planner × tag/situation grid. */
export function Overview() {
  const { dataset, name, loading, error } = useDataset();
  const navigate = useNavigate();
  const enabled = Boolean(dataset);
  const compliance = useQuery({
    ...resultsReadComplianceOptions({ query: { dataset: name ?? '' } }),
    enabled,
  });
  const cdf = useQuery({ ...resultsReadCdfOptions({ query: { dataset: name ?? '' } }), enabled });

  if (loading) return <Loading what="datasets" />;
  if (error) return <ErrorBox error={error} what="datasets" />;
  if (!dataset) {
    return (
      <section>
        <h1>Overview</h1>
        <p>
          {name ? `There is no dataset called “${name}”.` : 'No dataset is ingested yet.'} Ingest
          bags with <code>sidewalk ingest</code> (or <code>make demo</code>), then score them with{' '}
          <code>sidewalk evaluate</code> or a job.
        </p>
      </section>
    );
  }
  const rows = compliance.data?.data ?? [];
  const first = rows[0]?.total;
  return (
    <section>
      <h1>
        Overview: {dataset.name} <DataBadge synthetic={compliance.data?.synthetic ?? dataset.synthetic} />
      </h1>
      <p className="muted">
        {dataset.n_bags} bags, {dataset.n_scenarios} scenarios. Compliant: Hausdorff ≤{' '}
        {first?.eps ?? 1} m; a deviation: &gt; {first?.deviation ?? 3} m.
      </p>
      {compliance.isPending && <Loading what="the compliance table" />}
      <ErrorBox error={compliance.error} what="the compliance table" />
      {rows.length > 0 && <PlannerTable dataset={dataset.name} rows={rows} />}
      <h2>CDF of Hausdorff distance</h2>
      {cdf.isPending && <Loading what="the CDF" />}
      <ErrorBox error={cdf.error} what="the CDF" />
      {cdf.data && (
        <Cdf
          cdf={cdf.data}
          eps={first?.eps ?? 1}
          deviation={first?.deviation ?? 3}
          onOpen={(s, q) => navigate(queueHref({ ...configQuery(dataset.name, s), ...q }))}
        />
      )}
      {rows.length > 0 && <TagGrid dataset={dataset.name} rows={rows} />}
    </section>
  );
}

function PlannerTable({ dataset, rows }: { dataset: string; rows: PlannerCompliancePublic[] }) {
  const t = rows[0]?.total;
  return (
    <table className="data" data-testid="planner-table">
      <caption>Planners on {dataset}</caption>
      <thead>
        <tr>
          <th scope="col">planner</th>
          <th scope="col">n</th>
          <th scope="col">% ≤ {t?.eps ?? 1} m</th>
          <th scope="col">% &gt; {t?.deviation ?? 3} m</th>
          <th scope="col">median</th>
          <th scope="col">p90</th>
          <th scope="col">review</th>
        </tr>
      </thead>
      <tbody>
        {rows.map((r) => (
          <tr key={r.label}>
            <th scope="row">{r.label}</th>
            <td>{r.total.n}</td>
            <td>{pct(r.total.pct_compliant)}</td>
            <td>{pct(r.total.pct_deviation)}</td>
            <td>{metres(r.total.median, '–')}</td>
            <td>{metres(r.total.p90, '–')}</td>
            <td>
              <Link to={queueHref(configQuery(dataset, r))} data-testid={`worst-${r.label}`}>
                worst failures
              </Link>
            </td>
          </tr>
        ))}
      </tbody>
    </table>
  );
}

function TagGrid({ dataset, rows }: { dataset: string; rows: PlannerCompliancePublic[] }) {
  const tags = [...new Set(rows.flatMap((r) => Object.keys(r.per_tag)))].sort();
  const situations = [...new Set(rows.flatMap((r) => Object.keys(r.per_situation)))].sort();
  const columns: { label: string; kind: 'tag' | 'situation' }[] = [
    ...tags.map((label) => ({ label, kind: 'tag' as const })),
    ...situations.map((label) => ({ label, kind: 'situation' as const })),
  ];
  if (!columns.length) return <p className="muted">No SCAND tags or situations in this dataset.</p>;
  const cell = (r: PlannerCompliancePublic, c: (typeof columns)[number]): SummaryPublic | undefined =>
    c.kind === 'tag' ? r.per_tag[c.label] : r.per_situation[c.label];
  return (
    <>
      <h2>% compliant per tag and situation</h2>
      <div className="scroll-x">
        <table className="data grid" data-testid="tag-grid">
          <thead>
            <tr>
              <th scope="col">planner</th>
              {columns.map((c) => (
                <th scope="col" key={`${c.kind}-${c.label}`} title={c.kind}>
                  {c.label}
                  {c.kind === 'situation' && <span className="muted"> (situation)</span>}
                </th>
              ))}
            </tr>
          </thead>
          <tbody>
            {rows.map((r) => (
              <tr key={r.label}>
                <th scope="row">{r.label}</th>
                {columns.map((c) => {
                  const s = cell(r, c);
                  const v = s?.pct_compliant;
                  if (!s || v === null || v === undefined) return <td key={c.label}>–</td>;
                  const bg = viridis(v / 100);
                  return (
                    <td key={c.label} style={{ background: bg, color: inkOnViridis(v / 100) }}>
                      <Link
                        className="cell-link"
                        to={queueHref({ ...configQuery(dataset, r), label: c.label })}
                        title={`${r.label} on ${c.label}: ${pct(v)} compliant of ${s.n}`}
                      >
                        {v.toFixed(0)}%<span className="muted-cell"> n={s.n}</span>
                      </Link>
                    </td>
                  );
                })}
              </tr>
            ))}
          </tbody>
        </table>
      </div>
    </>
  );
}
