import { useLayoutEffect, useMemo, useRef, useState } from 'react';
import { Link, useNavigate, useParams, useSearchParams } from 'react-router';
import type { PlannersCreatePlanResponse as PlanPublic } from '../client/types.gen';
import { AnnotationPanel, type AnnotationPanelHandle } from '../components/AnnotationPanel';
import { DataBadge } from '../components/DataBadge';
import { ErrorBox, Loading } from '../components/ErrorBox';
import { PlanNow } from '../components/PlanNow';
import { CameraFrame, View3d } from '../components/ScenarioMedia';
import {
  type ColourBy,
  LAYER_NAMES,
  LAYERS,
  type Layer,
  SceneCanvas,
  type View,
  viridisCss,
} from '../components/SceneCanvas';
import { useCostmap } from '../lib/costmap';
import { metres } from '../lib/format';
import { useShortcut } from '../lib/keys';
import { scenarioCanvasDrawn, scenarioRouteStarted } from '../lib/perf';
import { decodeList, useListNeighbours } from '../lib/reviewList';
import { type CanvasPath, DEMO_COLOUR, type DecodedScene, hausdorffPair, PLAN_COLOURS, storedPaths } from '../lib/scene';
import { useSession } from '../lib/session';
import { usePeople, usePrefetchScenes, useScene, useSettled } from '../lib/useScene';
import '../review.css';

/** A path planned on this page ("plan now"): drawn as a dashed layer until the page changes. */
interface PlannedNow {
  scenarioId: number;
  path: CanvasPath;
  plan: PlanPublic;
  changed: Record<string, unknown>;
}

function csv(v: string | null): string[] | null {
  return v === null ? null : v.split(',').map((s) => s.trim()).filter(Boolean);
}

function num(v: string | null): number | null {
  if (v === null || v === '') return null;
  const x = Number(v);
  return Number.isFinite(x) ? x : null;
}

/**
 * The scenario review page: the bird's-eye canvas from the scene payload, its layers and
 * legend, the camera frame, every planner's scores, "plan now", annotations and a 3-D tab.
 * Planners shown, layers, colouring, zoom and the list being stepped through all live in
 * the URL, so the address is the deep link.
 */
export function ScenarioReview() {
  const raw = useParams().id ?? '';
  const id = Number(raw);
  const valid = Number.isInteger(id) && id > 0;
  const [params, setParams] = useSearchParams();
  const navigate = useNavigate();
  const { session } = useSession();

  // Before the first fetch starts, so the measure covers the whole route change.
  useLayoutEffect(() => {
    if (valid) scenarioRouteStarted(id);
  }, [id, valid]);

  const { scene, error, pending } = useScene(id, valid);
  const list = useMemo(() => decodeList(params.get('list')), [params]);
  const at = Math.max(0, Number.parseInt(params.get('at') ?? '0', 10) || 0);
  const neighbours = useListNeighbours(list, at);
  const nextId = neighbours.idAt(at + 1);
  const prevId = neighbours.idAt(at - 1);
  usePrefetchScenes([nextId, neighbours.idAt(at + 2), prevId]);

  const step = (to: number) => {
    const target = neighbours.idAt(to);
    if (target === undefined) return;
    const p = new URLSearchParams(params);
    for (const k of ['zoom', 'cx', 'cy']) p.delete(k); // a new scene is fitted afresh
    p.set('at', String(to));
    navigate(`/scenarios/${target}?${p.toString()}`);
  };
  useShortcut('j', () => step(at + 1), Boolean(list));
  useShortcut('k', () => step(at - 1), Boolean(list));

  const tab = params.get('tab') === '3d' ? '3d' : '2d';
  const setParam = (k: string, v: string | null) => {
    const p = new URLSearchParams(params);
    if (v === null) p.delete(k);
    else p.set(k, v);
    setParams(p, { replace: true });
  };

  if (!valid) return <p className="error">“{raw}” is not a scenario id.</p>;
  return (
    <section className="review">
      <ReviewHeader
        id={id}
        scene={scene}
        listTotal={list ? neighbours.total : null}
        at={at}
        onStep={list ? step : null}
        hasPrev={prevId !== undefined}
        hasNext={nextId !== undefined}
      />
      <div className="tabs" role="tablist" aria-label="View">
        <button type="button" role="tab" aria-selected={tab === '2d'} onClick={() => setParam('tab', null)}>
          Bird’s-eye view
        </button>
        <button type="button" role="tab" aria-selected={tab === '3d'} data-testid="tab-3d" onClick={() => setParam('tab', '3d')}>
          3-D
        </button>
      </div>
      {error ? <ErrorBox error={error} what={`scenario ${id}`} /> : null}
      {pending && !scene && !error && <Loading what={`scenario ${id}`} />}
      {scene && tab === '3d' && <View3d scenarioId={id} canLive={session.can_plan} />}
      {scene && (
        <ReviewBody
          scene={scene}
          hidden2d={tab === '3d'}
          params={params}
          setParams={setParams}
          canPlan={session.can_plan}
          session={session}
        />
      )}
    </section>
  );
}

function ReviewHeader({
  id,
  scene,
  listTotal,
  at,
  onStep,
  hasPrev,
  hasNext,
}: {
  id: number;
  scene: DecodedScene | undefined;
  listTotal: number | null;
  at: number;
  onStep: ((to: number) => void) | null;
  hasPrev: boolean;
  hasNext: boolean;
}) {
  const [copied, setCopied] = useState<string | null>(null);
  const s = scene?.raw.scenario;
  const copy = async () => {
    const url = window.location.href;
    try {
      await navigator.clipboard.writeText(url);
      setCopied('Link copied');
    } catch {
      // No clipboard outside a secure context (a LAN http:// address): show it to copy by hand.
      window.prompt('Copy this link', url);
      setCopied(null);
    }
  };
  return (
    <header className="review-head">
      <h1>
        Scenario #{id} {scene && <DataBadge synthetic={scene.raw.synthetic} />}
      </h1>
      {s && (
        <p>
          <Link to={`/bags/${s.bag_id}?s=${id}`}>{s.bag}</Link> ({s.dataset}, {s.robot}) at t = {s.t_s.toFixed(2)} s
          {s.labels.length ? ` · ${s.labels.join(', ')}` : ''}
        </p>
      )}
      <div className="review-actions">
        {onStep && (
          <span className="list-nav" data-testid="list-position">
            <button type="button" disabled={!hasPrev} onClick={() => onStep(at - 1)}>
              ← previous (k)
            </button>{' '}
            {at + 1} / {listTotal ?? '…'}{' '}
            <button type="button" disabled={!hasNext} onClick={() => onStep(at + 1)}>
              next (j) →
            </button>
          </span>
        )}
        <button type="button" data-testid="copy-link" onClick={() => void copy()}>
          Copy link
        </button>
        <span role="status" className="muted">
          {copied}
        </span>
      </div>
    </header>
  );
}

function ReviewBody({
  scene,
  hidden2d,
  params,
  setParams,
  canPlan,
  session,
}: {
  scene: DecodedScene;
  hidden2d: boolean;
  params: URLSearchParams;
  setParams: (p: URLSearchParams, o?: { replace?: boolean }) => void;
  canPlan: boolean;
  session: ReturnType<typeof useSession>['session'];
}) {
  const annotate = useRef<AnnotationPanelHandle>(null);
  const [now, setNow] = useState<PlannedNow[]>([]);
  const id = scene.id;
  const stored = useMemo(() => storedPaths(scene), [scene]);
  const plannedHere = now.filter((n) => n.scenarioId === id);
  const allPaths = [...stored, ...plannedHere.map((n) => n.path)];
  const labels = scene.raw.plans.map((p) => p.label);

  const shownLabels = csv(params.get('planners'));
  const isShown = (label: string) => shownLabels === null || shownLabels.includes(label);
  const layerList = csv(params.get('layers'));
  const layers = new Set<Layer>(layerList === null ? LAYERS : LAYERS.filter((l) => layerList.includes(l)));
  const colourBy: ColourBy = params.get('color') === 'height' ? 'height' : 'time';
  const zoom = num(params.get('zoom'));
  const cx = num(params.get('cx'));
  const cy = num(params.get('cy'));
  const view: View | null = zoom !== null && cx !== null && cy !== null ? { ppm: zoom, cx, cy } : null;

  const update = (f: (p: URLSearchParams) => void) => {
    const p = new URLSearchParams(params);
    f(p);
    setParams(p, { replace: true });
  };
  const togglePlanner = (label: string) =>
    update((p) => {
      const all = [...labels, ...plannedHere.map((n) => n.path.label)];
      const cur = shownLabels === null ? all : shownLabels;
      const next = cur.includes(label) ? cur.filter((l) => l !== label) : [...cur, label];
      p.set('planners', next.join(','));
    });
  const toggleLayer = (layer: Layer) =>
    update((p) => {
      const next = layers.has(layer) ? [...layers].filter((l) => l !== layer) : [...layers, layer];
      p.set('layers', LAYERS.filter((l) => next.includes(l)).join(','));
    });

  const rowLabels = [...labels, ...plannedHere.map((n) => n.path.label)];
  for (let d = 1; d <= 9; d++) {
    // Nine calls on every render, in the same order: a fixed list of hooks.
    useShortcut(String(d), () => {
      const label = rowLabels[d - 1];
      if (label) togglePlanner(label);
    });
  }
  useShortcut('0', () => update((p) => ['zoom', 'cx', 'cy'].forEach((k) => p.delete(k))));
  useShortcut('a', () => annotate.current?.start(), session.can_annotate);

  const settled = useSettled(id, 250);
  const people = usePeople(scene, layers.has('people') && settled);
  const costmap = useCostmap(scene.raw.costmap, layers.has('costmap') && settled);
  const visible = allPaths.filter((p) => isShown(p.label));

  const addPlan = (plan: PlanPublic, changed: Record<string, unknown>) => {
    const n = now.length + 1;
    const xy = new Float32Array(plan.path_robot.flat());
    const label = `${plan.planner} now #${n}`;
    const colour = PLAN_COLOURS[(scene.raw.plans.length + n - 1) % PLAN_COLOURS.length] ?? '#0072B2';
    setNow([
      ...now,
      {
        scenarioId: id,
        plan,
        changed,
        path: { key: `now:${n}`, label, colour, dashed: true, xy, pair: hausdorffPair(xy, scene.demo) },
      },
    ]);
    if (shownLabels !== null) update((p) => p.set('planners', [...shownLabels, label].join(',')));
  };

  return (
    <div className="review-body" hidden={hidden2d}>
      <div className="review-grid">
        <div className="canvas-col">
          <SceneCanvas
            scene={scene}
            paths={visible}
            layers={layers}
            colourBy={colourBy}
            people={people}
            costmap={costmap.image}
            view={view}
            label={`bird's-eye view of scenario ${id}: demonstration and ${visible.length} planned paths`}
            onViewChange={(v) =>
              update((p) => {
                p.set('zoom', v.ppm.toFixed(2));
                p.set('cx', v.cx.toFixed(2));
                p.set('cy', v.cy.toFixed(2));
              })
            }
            onDrawn={scenarioCanvasDrawn}
          />
          <p className="muted canvas-help">
            Robot frame at t (x forward, to the right; y left, up). Drag to pan, wheel or pinch to zoom,{' '}
            <kbd>0</kbd> to fit.
            {costmap.error && <span className="error"> Costmap: {costmap.error}</span>}
          </p>
        </div>
        <aside className="side-col">
          <Legend scene={scene} paths={visible} layers={layers} colourBy={colourBy} people={people} />
          <fieldset className="layers" data-testid="layers">
            <legend>layers</legend>
            {LAYERS.map((l) => (
              <label key={l}>
                <input type="checkbox" name={`layer-${l}`} checked={layers.has(l)} onChange={() => toggleLayer(l)} />
                {LAYER_NAMES[l]}
              </label>
            ))}
            <label>
              LiDAR colour{' '}
              <select name="color" value={colourBy} onChange={(e) => update((p) => p.set('color', e.target.value))}>
                <option value="time">by time</option>
                <option value="height">by height</option>
              </select>
            </label>
          </fieldset>
          <CameraFrame camera={scene.raw.camera} scenarioId={id} enabled={settled} />
        </aside>
      </div>
      <PlanTable scene={scene} paths={allPaths} planned={plannedHere} isShown={isShown} onToggle={togglePlanner} />
      {canPlan && <PlanNow scenarioId={id} onPlanned={addPlan} />}
      <AnnotationPanel
        ref={annotate}
        scenarioId={id}
        bagId={scene.raw.scenario.bag_id}
        tS={scene.raw.scenario.t_s}
        historyS={scene.raw.scenario.history_s}
        session={session}
        enabled={settled}
      />
    </div>
  );
}

function Legend({
  scene,
  paths,
  layers,
  colourBy,
  people,
}: {
  scene: DecodedScene;
  paths: CanvasPath[];
  layers: ReadonlySet<Layer>;
  colourBy: ColourBy;
  people: unknown[] | null;
}) {
  const gradient = `linear-gradient(to right, ${[0, 0.25, 0.5, 0.75, 1].map(viridisCss).join(', ')})`;
  const span = colourBy === 'time' ? `−${scene.raw.scenario.history_s.toFixed(1)} s … t` : `${scene.zRange[0].toFixed(1)} … ${scene.zRange[1].toFixed(1)} m`;
  return (
    <ul className="legend review-legend" data-testid="legend" aria-label="Legend">
      {layers.has('demo') && (
        <li data-key="demo">
          <span className="line-swatch" style={{ borderColor: DEMO_COLOUR }} /> demonstration (human)
        </li>
      )}
      {paths.map((p) => (
        <li key={p.key} data-key={`plan:${p.label}`}>
          <span className="line-swatch" style={{ borderColor: p.colour, borderTopStyle: p.dashed ? 'dashed' : 'solid' }} />{' '}
          {p.label}
          {p.pair && layers.has('pairs') ? ` (H ${p.pair.distance_m.toFixed(2)} m)` : ''}
        </li>
      ))}
      {layers.has('lidar') && scene.points && (
        <li data-key="lidar">
          <span className="ramp-swatch" style={{ background: gradient }} /> LiDAR by {colourBy} ({span}),{' '}
          {scene.points.length / 3} points
        </li>
      )}
      {layers.has('people') && (
        <li data-key="people">
          <span className="person-swatch" /> detected people, arrow = 1 s of motion{people ? ` (${people.length})` : ' (loading)'}
        </li>
      )}
      {layers.has('truth') && scene.raw.people_truth && (
        <li data-key="truth">
          <span className="person-swatch truth" /> ground-truth people (simulator, {scene.raw.people_truth.items.length})
        </li>
      )}
      {layers.has('footprint') && <li data-key="footprint">▭ robot footprint (dashed: padded)</li>}
      {layers.has('goal') && <li data-key="goal">⊕ goal</li>}
      {layers.has('costmap') && <li data-key="costmap">▒ costmap: darker = costlier</li>}
    </ul>
  );
}

function PlanTable({
  scene,
  paths,
  planned,
  isShown,
  onToggle,
}: {
  scene: DecodedScene;
  paths: CanvasPath[];
  planned: PlannedNow[];
  isShown: (label: string) => boolean;
  onToggle: (label: string) => void;
}) {
  const colour = new Map(paths.map((p) => [p.label, p.colour]));
  const rows = [
    ...scene.raw.plans.map((p) => ({
      label: p.label,
      title: p.config_hash,
      hausdorff: p.hausdorff_m,
      frechet: p.frechet_m,
      ade: p.ade_m,
      fde: p.fde_m,
      status: p.status,
      reason: p.reason,
      ms: p.duration_s * 1000,
      note: p.path_stored ? '' : 'path not stored',
    })),
    ...planned.map((n) => ({
      label: n.path.label,
      title: `planned now; changed: ${JSON.stringify(n.changed)}`,
      hausdorff: n.plan.hausdorff,
      frechet: null,
      ade: null,
      fde: null,
      status: n.plan.status,
      reason: n.plan.reason,
      ms: n.plan.duration_s * 1000,
      note: Object.keys(n.changed).length ? `changed ${Object.keys(n.changed).join(', ')}` : 'defaults',
    })),
  ];
  return (
    <div className="scroll-x">
      <table className="data" data-testid="planner-scores">
        <caption>
          Every scored planner (ε = {scene.raw.eps_m} m); digits 1–9 show or hide a path
        </caption>
        <thead>
          <tr>
            <th scope="col">show</th>
            <th scope="col">planner</th>
            <th scope="col">Hausdorff</th>
            <th scope="col">Fréchet</th>
            <th scope="col">ADE</th>
            <th scope="col">FDE</th>
            <th scope="col">status</th>
            <th scope="col">planning time</th>
          </tr>
        </thead>
        <tbody>
          {rows.map((r, i) => (
            <tr key={r.label} data-testid="plan-row" data-label={r.label}>
              <td>
                <label>
                  <input
                    type="checkbox"
                    name={`show-${r.label}`}
                    aria-label={`show ${r.label}`}
                    checked={isShown(r.label)}
                    disabled={!colour.has(r.label)}
                    onChange={() => onToggle(r.label)}
                  />
                  {i < 9 && <kbd>{i + 1}</kbd>}
                </label>
              </td>
              <th scope="row" title={r.title}>
                <span className="swatch" style={{ background: colour.get(r.label) ?? 'transparent' }} />
                {r.label} {r.note && <span className="muted">({r.note})</span>}
              </th>
              <td className={r.hausdorff !== null && r.hausdorff > scene.raw.eps_m ? 'bad' : ''}>{metres(r.hausdorff)}</td>
              <td>{metres(r.frechet, '–')}</td>
              <td>{metres(r.ade, '–')}</td>
              <td>{metres(r.fde, '–')}</td>
              <td title={r.reason}>
                {r.status}
                {r.reason ? `: ${r.reason}` : ''}
              </td>
              <td>{r.ms.toFixed(1)} ms</td>
            </tr>
          ))}
        </tbody>
      </table>
      {rows.length === 0 && <p className="muted">No planner has been scored on this scenario yet.</p>}
    </div>
  );
}
