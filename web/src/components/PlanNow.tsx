import { useMutation, useQuery } from '@tanstack/react-query';
import { useState } from 'react';
import { plannersCreatePlanMutation, plannersReadPlannersOptions } from '../client/@tanstack/react-query.gen';
import type { ParameterPublic, PlannersCreatePlanResponse as PlanPublic } from '../client/types.gen';
import { errorMessage } from '../lib/api';

/** A planner's parameter as typed in a form field, back to its JSON value (or an error). */
function parseParam(p: ParameterPublic, text: string): { value: unknown } | { error: string } {
  const t = text.trim();
  switch (p.type) {
    case 'bool':
      return { value: t === 'true' };
    case 'int': {
      const v = Number(t);
      return Number.isInteger(v) ? { value: v } : { error: `${p.name}: “${text}” is not an integer` };
    }
    case 'float': {
      const v = Number(t);
      return t !== '' && Number.isFinite(v) ? { value: v } : { error: `${p.name}: “${text}” is not a number` };
    }
    case 'str':
      return { value: text };
    default:
      try {
        return { value: JSON.parse(t) as unknown };
      } catch {
        return { error: `${p.name}: “${text}” is not JSON (a ${p.type})` };
      }
  }
}

function shown(v: unknown): string {
  return typeof v === 'string' ? v : JSON.stringify(v);
}

/**
 * "Plan now": run a planner on this scenario with edited parameters (experimenter role; the
 * server refuses others anyway). Only parameters changed from their defaults are sent.
 */
export function PlanNow({
  scenarioId,
  onPlanned,
}: {
  scenarioId: number;
  onPlanned: (plan: PlanPublic, changed: Record<string, unknown>) => void;
}) {
  const planners = useQuery({ ...plannersReadPlannersOptions(), staleTime: 300_000 });
  const [name, setName] = useState('');
  const [edits, setEdits] = useState<Record<string, string>>({});
  const [bad, setBad] = useState<string | null>(null);
  const plan = useMutation({ ...plannersCreatePlanMutation() });
  const list = planners.data?.data ?? [];
  const planner = list.find((p) => p.name === name) ?? list.find((p) => p.name === 'move_base') ?? list[0];

  return (
    <details className="plan-now" data-testid="plan-now">
      <summary>Plan now with edited parameters</summary>
      <form
        onSubmit={(e) => {
          e.preventDefault();
          if (!planner) return;
          const changed: Record<string, unknown> = {};
          for (const p of planner.parameters) {
            const text = edits[p.name];
            if (text === undefined || text === shown(p.default)) continue;
            const r = parseParam(p, text);
            if ('error' in r) {
              setBad(r.error);
              return;
            }
            changed[p.name] = r.value;
          }
          setBad(null);
          plan.mutate(
            { path: { name: planner.name }, body: { scenario_id: scenarioId, parameters: changed } },
            { onSuccess: (result) => onPlanned(result, changed) },
          );
        }}
      >
        <label>
          planner{' '}
          <select
            name="plan_planner"
            value={planner?.name ?? ''}
            onChange={(e) => {
              setName(e.target.value);
              setEdits({});
            }}
          >
            {list.map((p) => (
              <option key={p.name} value={p.name}>
                {p.name}
              </option>
            ))}
          </select>
        </label>
        <div className="params">
          {planner?.parameters.map((p) => (
            <label key={p.name} className="param">
              <span>
                {p.name} <span className="muted">({p.type})</span>
              </span>
              {p.type === 'bool' ? (
                <select
                  name={p.name}
                  value={edits[p.name] ?? shown(p.default)}
                  onChange={(e) => setEdits({ ...edits, [p.name]: e.target.value })}
                >
                  <option value="true">true</option>
                  <option value="false">false</option>
                </select>
              ) : (
                <input
                  name={p.name}
                  value={edits[p.name] ?? shown(p.default)}
                  onChange={(e) => setEdits({ ...edits, [p.name]: e.target.value })}
                />
              )}
            </label>
          ))}
        </div>
        <button type="submit" disabled={!planner || plan.isPending}>
          {plan.isPending ? 'Planning…' : 'Plan now'}
        </button>
        {bad && <p className="error">{bad}</p>}
        {plan.error && (
          <p className="error" role="alert">
            {errorMessage(plan.error)}
          </p>
        )}
      </form>
    </details>
  );
}
