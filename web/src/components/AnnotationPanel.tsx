import { useMutation, useQuery, useQueryClient } from '@tanstack/react-query';
import { forwardRef, useImperativeHandle, useRef, useState } from 'react';
import {
  annotationsCreateAnnotationMutation,
  annotationsDeleteAnnotationMutation,
  annotationsReadAnnotationsOptions,
  annotationsReadAnnotationTagsOptions,
  annotationsUpdateAnnotationMutation,
} from '../client/@tanstack/react-query.gen';
import type { AnnotationPublic, SessionPublic } from '../client/types.gen';
import { errorMessage } from '../lib/api';

export interface AnnotationPanelHandle {
  /** Open the form and focus it (the "a" shortcut). */
  start: () => void;
}

interface Props {
  scenarioId: number;
  bagId: number;
  tS: number; // the scenario's t (s since the bag's first odometry)
  historyS: number;
  session: SessionPublic;
  enabled: boolean; // false while the page steps past this scenario
}

type Scope = 'scenario' | 'range';

/**
 * The scenario's annotations (its own, and its bag's time ranges covering t), and, for a role
 * that may annotate, a form: failure-reason tags from the vocabulary, a note, scenario or
 * time-range scope; the author (or an admin) edits and deletes.
 */
export const AnnotationPanel = forwardRef<AnnotationPanelHandle, Props>(function AnnotationPanel(
  { scenarioId, bagId, tS, historyS, session, enabled },
  ref,
) {
  const client = useQueryClient();
  const own = useQuery({
    ...annotationsReadAnnotationsOptions({ query: { scenario_id: scenarioId, limit: 200 } }),
    enabled,
  });
  const ofBag = useQuery({ ...annotationsReadAnnotationsOptions({ query: { bag_id: bagId, limit: 200 } }), enabled });
  const vocab = useQuery({ ...annotationsReadAnnotationTagsOptions(), staleTime: 300_000 });
  const [editing, setEditing] = useState<AnnotationPublic | 'new' | null>(null);
  const formRef = useRef<HTMLFormElement>(null);
  const refresh = () => client.invalidateQueries({ queryKey: [{ _id: 'annotationsReadAnnotations' }] });

  useImperativeHandle(ref, () => ({
    start: () => {
      if (!session.can_annotate) return;
      setEditing((e) => e ?? 'new');
      window.setTimeout(() => formRef.current?.querySelector<HTMLElement>('input, textarea')?.focus(), 0);
    },
  }));

  const ranges = (ofBag.data?.data ?? []).filter(
    (a) => a.scenario_id === null && a.t_start !== null && a.t_end !== null && a.t_start <= tS && tS <= a.t_end,
  );
  const items = [...(own.data?.data ?? []), ...ranges];
  const mine = (a: AnnotationPublic) => session.role === 'admin' || a.author === session.name;
  const del = useMutation({ ...annotationsDeleteAnnotationMutation(), onSuccess: refresh });

  return (
    <section className="annotations" aria-labelledby="annotations-title" data-testid="annotations">
      <h2 id="annotations-title">Annotations</h2>
      {(own.error || ofBag.error) && <p className="error">{errorMessage(own.error ?? ofBag.error)}</p>}
      {items.length === 0 && !own.isPending && <p className="muted">None yet.</p>}
      <ul className="annotation-list">
        {items.map((a) => (
          <li key={a.id} data-testid="annotation" data-id={a.id}>
            <strong>{a.tags.join(', ') || '(no tags)'}</strong> {a.note}{' '}
            <span className="muted">
              — {a.author}
              {a.scenario_id === null ? `, bag range ${a.t_start?.toFixed(1)}–${a.t_end?.toFixed(1)} s` : ''}
            </span>
            {session.can_annotate && mine(a) && (
              <>
                {' '}
                <button type="button" className="link" onClick={() => setEditing(a)}>
                  edit
                </button>{' '}
                <button
                  type="button"
                  className="link"
                  onClick={() => {
                    if (window.confirm('Delete this annotation?')) del.mutate({ path: { id: a.id } });
                  }}
                >
                  delete
                </button>
              </>
            )}
          </li>
        ))}
      </ul>
      {del.error && <p className="error">{errorMessage(del.error)}</p>}
      {session.can_annotate && editing === null && (
        <button type="button" data-testid="annotate" onClick={() => setEditing('new')}>
          Annotate (a)
        </button>
      )}
      {session.can_annotate && editing !== null && (
        <AnnotationForm
          key={editing === 'new' ? 'new' : editing.id}
          formRef={formRef}
          editing={editing === 'new' ? null : editing}
          vocabulary={vocab.data?.tags ?? []}
          open={vocab.data?.open ?? false}
          scenarioId={scenarioId}
          bagId={bagId}
          defaultRange={[Math.max(0, tS - historyS), tS]}
          onDone={() => {
            setEditing(null);
            void refresh();
          }}
        />
      )}
    </section>
  );
});

function AnnotationForm({
  formRef,
  editing,
  vocabulary,
  open,
  scenarioId,
  bagId,
  defaultRange,
  onDone,
}: {
  formRef: React.RefObject<HTMLFormElement | null>;
  editing: AnnotationPublic | null;
  vocabulary: string[];
  open: boolean;
  scenarioId: number;
  bagId: number;
  defaultRange: [number, number];
  onDone: () => void;
}) {
  const [tags, setTags] = useState<string[]>(editing?.tags ?? []);
  const [extra, setExtra] = useState('');
  const [note, setNote] = useState(editing?.note ?? '');
  const [scope, setScope] = useState<Scope>(editing && editing.scenario_id === null ? 'range' : 'scenario');
  const [t0, setT0] = useState(editing?.t_start ?? Number(defaultRange[0].toFixed(2)));
  const [t1, setT1] = useState(editing?.t_end ?? Number(defaultRange[1].toFixed(2)));
  const create = useMutation({ ...annotationsCreateAnnotationMutation(), onSuccess: onDone });
  const update = useMutation({ ...annotationsUpdateAnnotationMutation(), onSuccess: onDone });
  const error = create.error ?? update.error;
  const allTags = () => [...tags, ...extra.split(',').map((t) => t.trim()).filter(Boolean)];

  return (
    <form
      ref={formRef}
      className="annotation-form"
      aria-label={editing ? 'Edit annotation' : 'New annotation'}
      onSubmit={(e) => {
        e.preventDefault();
        if (editing) {
          update.mutate({ path: { id: editing.id }, body: { tags: allTags(), note } });
        } else if (scope === 'scenario') {
          create.mutate({ body: { scenario_id: scenarioId, tags: allTags(), note } });
        } else {
          create.mutate({ body: { bag_id: bagId, t_start: t0, t_end: t1, tags: allTags(), note } });
        }
      }}
    >
      <fieldset className="tag-choice">
        <legend>failure reasons</legend>
        {vocabulary.map((t) => (
          <label key={t}>
            <input
              type="checkbox"
              name="tag"
              value={t}
              checked={tags.includes(t)}
              onChange={(e) => setTags(e.target.checked ? [...tags, t] : tags.filter((x) => x !== t))}
            />
            {t}
          </label>
        ))}
        {open && (
          <label>
            other tags (comma-separated)
            <input name="extra_tags" value={extra} onChange={(e) => setExtra(e.target.value)} />
          </label>
        )}
      </fieldset>
      <label>
        note
        <textarea name="note" rows={2} value={note} onChange={(e) => setNote(e.target.value)} />
      </label>
      {!editing && (
        <fieldset className="scope">
          <legend>scope</legend>
          <label>
            <input type="radio" name="scope" checked={scope === 'scenario'} onChange={() => setScope('scenario')} />
            this scenario
          </label>
          <label>
            <input type="radio" name="scope" checked={scope === 'range'} onChange={() => setScope('range')} />
            a time range of the bag
          </label>
          {scope === 'range' && (
            <>
              <label>
                from (s)
                <input type="number" name="t_start" step={0.1} min={0} value={t0} onChange={(e) => setT0(Number(e.target.value))} />
              </label>
              <label>
                to (s)
                <input type="number" name="t_end" step={0.1} min={0} value={t1} onChange={(e) => setT1(Number(e.target.value))} />
              </label>
            </>
          )}
        </fieldset>
      )}
      <button type="submit" disabled={create.isPending || update.isPending}>
        {editing ? 'Save' : 'Add annotation'}
      </button>{' '}
      <button type="button" onClick={onDone}>
        Cancel
      </button>
      {error && (
        <p className="error" role="alert">
          {errorMessage(error)}
        </p>
      )}
    </form>
  );
}
