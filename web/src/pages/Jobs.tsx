import { useMutation, useQuery, useQueryClient } from '@tanstack/react-query';
import { useEffect, useState } from 'react';
import { Link, useNavigate, useParams } from 'react-router';
import {
  jobsCancelJobMutation,
  jobsCreateJobMutation,
  jobsReadJobOptions,
  jobsReadJobResultsOptions,
  jobsReadJobsOptions,
  jobsReadJobsQueryKey,
  plannersReadPlannersOptions,
} from '../client/@tanstack/react-query.gen';
import type { JobPublic, PlannerPublic } from '../client/types.gen';
import { DataBadge } from '../components/DataBadge';
import { ErrorBox, Loading } from '../components/ErrorBox';
import { errorMessage, streamEvents } from '../lib/api';
import { useDataset } from '../lib/dataset';
import { metres, pct, seconds } from '../lib/format';
import { queueHref } from '../lib/queue';
import { useSession } from '../lib/session';

const FINAL = new Set(['cancelled', 'done', 'failed']);

/** A job kept current by its event stream (GET /jobs/{id}/events) while it runs. */
function useLiveJob(job: JobPublic): JobPublic {
  const [live, setLive] = useState<JobPublic>(job);
  const client = useQueryClient();
  useEffect(() => setLive(job), [job]);
  const active = !FINAL.has(job.status);
  useEffect(() => {
    if (!active) return;
    const abort = new AbortController();
    streamEvents(
      `/api/v1/jobs/${job.id}/events?interval_s=0.5`,
      (e) => {
        if (e.event !== 'progress' && e.event !== 'end') return;
        setLive(JSON.parse(e.data) as JobPublic);
        if (e.event === 'end') void client.invalidateQueries({ queryKey: jobsReadJobsQueryKey() });
      },
      abort.signal,
    ).catch(() => {
      // The stream dropped (server restart, network): the list's polling still updates it.
    });
    return () => abort.abort();
  }, [job.id, active, client]);
  return live;
}

export function Jobs() {
  const { session } = useSession();
  const jobs = useQuery({ ...jobsReadJobsOptions({ query: { limit: 100 } }), refetchInterval: 5000 });
  return (
    <section>
      <h1>Jobs</h1>
      {session.can_run_jobs ? (
        <StartEvaluation />
      ) : (
        <p className="muted" data-testid="jobs-readonly">
          Starting and cancelling jobs needs an admin token (<Link to="/sign-in">sign in</Link>).
        </p>
      )}
      <h2>Recent jobs</h2>
      {jobs.isPending && <Loading what="jobs" />}
      <ErrorBox error={jobs.error} what="jobs" />
      {jobs.data && jobs.data.data.length === 0 && <p>No jobs yet.</p>}
      {jobs.data && jobs.data.data.length > 0 && (
        <table className="data" data-testid="jobs-table">
          <thead>
            <tr>
              <th scope="col">job</th>
              <th scope="col">kind</th>
              <th scope="col">dataset</th>
              <th scope="col">status</th>
              <th scope="col">progress</th>
              <th scope="col">rate / ETA</th>
              <th scope="col">by</th>
              <th scope="col">actions</th>
            </tr>
          </thead>
          <tbody>
            {jobs.data.data.map((j) => (
              <JobRow key={j.id} job={j} canCancel={session.can_run_jobs} />
            ))}
          </tbody>
        </table>
      )}
    </section>
  );
}

function JobRow({ job, canCancel }: { job: JobPublic; canCancel: boolean }) {
  const live = useLiveJob(job);
  const client = useQueryClient();
  const cancel = useMutation({
    ...jobsCancelJobMutation(),
    onSuccess: () => client.invalidateQueries({ queryKey: jobsReadJobsQueryKey() }),
  });
  const dataset = typeof live.params.dataset === 'string' ? live.params.dataset : '–';
  return (
    <tr data-testid={`job-${live.id}`} data-status={live.status}>
      <th scope="row">
        <Link to={`/jobs/${live.id}`}>#{live.id}</Link>
      </th>
      <td>{live.kind}</td>
      <td>
        {dataset} <DataBadge synthetic={live.synthetic} />
      </td>
      <td data-testid="job-status">{live.status}</td>
      <td>
        <progress max={1} value={live.fraction} aria-label={`job ${live.id} progress`} />{' '}
        <span data-testid="job-progress">
          {live.n_done} / {live.n_total}
        </span>
      </td>
      <td>
        {live.rate_per_s ? `${live.rate_per_s.toFixed(1)}/s` : '–'} {live.eta_s ? `· ${seconds(live.eta_s)}` : ''}
      </td>
      <td>{live.created_by ?? '–'}</td>
      <td>
        {canCancel && !FINAL.has(live.status) && live.status !== 'cancelling' && (
          <button
            type="button"
            disabled={cancel.isPending}
            onClick={() => cancel.mutate({ path: { id: live.id } })}
          >
            Cancel
          </button>
        )}
        {live.kind === 'evaluate' && (live.status === 'done' || live.n_done > 0) && (
          <Link to={`/jobs/${live.id}`}>results</Link>
        )}
        {cancel.error && <span className="error">{errorMessage(cancel.error)}</span>}
        {live.error && <span className="error">{live.error}</span>}
      </td>
    </tr>
  );
}

/** Parse one edited parameter by the planner's declared type. */
function parseParam(type: string, raw: string): unknown {
  if (type === 'bool') return raw === 'true';
  if (type === 'int') return Number.parseInt(raw, 10);
  if (type === 'float') return Number(raw);
  return raw;
}

function StartEvaluation() {
  const { datasets, name } = useDataset();
  const planners = useQuery({ ...plannersReadPlannersOptions(), staleTime: 300_000 });
  const [dataset, setDataset] = useState<string>('');
  const [chosen, setChosen] = useState<Record<string, boolean>>({});
  const [params, setParams] = useState<Record<string, Record<string, string>>>({});
  const client = useQueryClient();
  const navigate = useNavigate();
  const create = useMutation({
    ...jobsCreateJobMutation(),
    onSuccess: () => client.invalidateQueries({ queryKey: jobsReadJobsQueryKey() }),
  });
  const ds = dataset || name || '';
  const list: PlannerPublic[] = planners.data?.data ?? [];
  const selected = list.filter((p) => chosen[p.name]);
  const submit = (e: React.FormEvent) => {
    e.preventDefault();
    create.mutate({
      body: {
        dataset: ds,
        planners: selected.map((p) => ({
          name: p.name,
          params: Object.fromEntries(
            p.parameters
              .filter((k) => (params[p.name]?.[k.name] ?? '') !== '')
              .map((k) => [k.name, parseParam(k.type, params[p.name]?.[k.name] ?? '')]),
          ),
        })),
      },
    });
  };
  return (
    <form className="start-job" aria-label="Start an evaluation" onSubmit={submit}>
      <h2>Start an evaluation</h2>
      <label>
        dataset
        <select name="dataset" value={ds} onChange={(e) => setDataset(e.target.value)}>
          {datasets.map((d) => (
            <option key={d.name} value={d.name}>
              {d.name} ({d.synthetic ? 'SYNTHETIC' : 'REAL'}, {d.n_scenarios} scenarios)
            </option>
          ))}
        </select>
      </label>
      <fieldset>
        <legend>planners</legend>
        {list.map((p) => (
          <div key={p.name} className="planner-choice">
            <label title={p.doc}>
              <input
                type="checkbox"
                name="planner"
                value={p.name}
                checked={Boolean(chosen[p.name])}
                onChange={(e) => setChosen({ ...chosen, [p.name]: e.target.checked })}
              />
              {p.name}
            </label>
            {chosen[p.name] && p.parameters.length > 0 && (
              <details>
                <summary>parameters of {p.name} (blank: default)</summary>
                {p.parameters.map((k) => (
                  <label key={k.name} className="param">
                    {k.name} ({k.type})
                    <input
                      name={`${p.name}.${k.name}`}
                      placeholder={String(k.default)}
                      value={params[p.name]?.[k.name] ?? ''}
                      onChange={(e) =>
                        setParams({ ...params, [p.name]: { ...params[p.name], [k.name]: e.target.value } })
                      }
                    />
                  </label>
                ))}
              </details>
            )}
          </div>
        ))}
      </fieldset>
      <button type="submit" disabled={!ds || selected.length === 0 || create.isPending}>
        Start evaluation
      </button>
      {create.error && (
        <p className="error" role="alert">
          {errorMessage(create.error)}
        </p>
      )}
      {create.data && (
        <p role="status">
          Job <Link to={`/jobs/${create.data.id}`}>#{create.data.id}</Link> queued.{' '}
          <button type="button" className="link" onClick={() => navigate(`/jobs/${create.data.id}`)}>
            follow it
          </button>
        </p>
      )}
    </form>
  );
}

/** One job: its state (live while it runs) and, for an evaluation, its compliance table. */
export function JobPage() {
  const id = Number(useParams().id);
  const job = useQuery({ ...jobsReadJobOptions({ path: { id } }), enabled: Number.isFinite(id) });
  if (job.isPending) return <Loading what={`job ${id}`} />;
  if (job.error) return <ErrorBox error={job.error} what={`job ${id}`} />;
  return <JobDetail job={job.data} />;
}

function JobDetail({ job }: { job: JobPublic }) {
  const live = useLiveJob(job);
  const results = useQuery({
    ...jobsReadJobResultsOptions({ path: { id: job.id } }),
    enabled: live.kind === 'evaluate' && live.n_done > 0,
    retry: false,
  });
  const dataset = typeof live.params.dataset === 'string' ? live.params.dataset : '';
  return (
    <section>
      <h1>
        Job #{live.id}: {live.kind} <DataBadge synthetic={live.synthetic} />
      </h1>
      <p>
        Status <strong data-testid="job-status">{live.status}</strong>,{' '}
        <progress max={1} value={live.fraction} aria-label="progress" /> {live.n_done} / {live.n_total}
        {live.error && <span className="error"> {live.error}</span>}
      </p>
      <p>
        <Link to="/jobs">all jobs</Link>
      </p>
      <ErrorBox error={results.error} what="the job's results" />
      {results.data && (
        <table className="data" data-testid="job-results">
          <caption>Compliance of the job’s configurations on {results.data.dataset}</caption>
          <thead>
            <tr>
              <th scope="col">configuration</th>
              <th scope="col">n</th>
              <th scope="col">% compliant</th>
              <th scope="col">% deviation</th>
              <th scope="col">median</th>
              <th scope="col">p90</th>
              <th scope="col">review</th>
            </tr>
          </thead>
          <tbody>
            {results.data.data.map((r) => (
              <tr key={r.label}>
                <th scope="row">{r.label}</th>
                <td>{r.total.n}</td>
                <td>{pct(r.total.pct_compliant)}</td>
                <td>{pct(r.total.pct_deviation)}</td>
                <td>{metres(r.total.median, '–')}</td>
                <td>{metres(r.total.p90, '–')}</td>
                <td>
                  <Link to={queueHref({ dataset, planner: r.planner, planner_config_id: r.planner_config_id })}>
                    worst first
                  </Link>
                </td>
              </tr>
            ))}
          </tbody>
        </table>
      )}
    </section>
  );
}
