import { useQuery } from '@tanstack/react-query';
import { useEffect, useMemo, useRef, useState } from 'react';
import { Link, useParams, useSearchParams } from 'react-router';
import { bagsReadBagOptions, bagsReadBagTimelineOptions } from '../client/@tanstack/react-query.gen';
import type { BagTimelinePublic } from '../client/types.gen';
import { DataBadge } from '../components/DataBadge';
import { ErrorBox, Loading } from '../components/ErrorBox';
import { LAYERS, SceneCanvas } from '../components/SceneCanvas';
import { useCostmap } from '../lib/costmap';
import { metres, seconds } from '../lib/format';
import { storedPaths } from '../lib/scene';
import { usePeople, usePrefetchScenes, useScene, useSettled } from '../lib/useScene';
import '../review.css';

/** Hausdorff bins of the map, in Okabe–Ito: compliant, off, deviating, failed, unscored. */
const BINS = [
  { key: 'ok', colour: '#0072B2', name: (eps: number) => `≤ ε (${eps} m)` },
  { key: 'off', colour: '#E69F00', name: (eps: number, dev: number) => `${eps}–${dev} m` },
  { key: 'dev', colour: '#D55E00', name: (_eps: number, dev: number) => `> ${dev} m` },
  { key: 'failed', colour: '#000000', name: () => 'no path (failed)' },
  { key: 'none', colour: '#BBBBBB', name: () => 'not scored' },
] as const;

function binOf(h: number | null, status: string | null, eps: number, dev: number): number {
  if (status === null) return 4;
  if (h === null) return 3;
  return h <= eps ? 0 : h <= dev ? 1 : 2;
}

const SPEEDS = [1, 4] as const;

/**
 * A bag's timeline: its whole path (odom) coloured by the chosen planner's Hausdorff, a strip
 * chart of Hausdorff over time per planner with the ε and deviation lines, and a scrubber
 * (or 1×/4× playback) that moves the embedded bird's-eye canvas through its scenarios.
 * `?planner=` and `?s=<scenario id>` are the deep link.
 */
export function BagTimeline() {
  const raw = useParams().id ?? '';
  const id = Number(raw);
  const valid = Number.isInteger(id) && id > 0;
  const [params, setParams] = useSearchParams();
  const tl = useQuery({ ...bagsReadBagTimelineOptions({ path: { id } }), enabled: valid, retry: false });
  const bag = useQuery({ ...bagsReadBagOptions({ path: { id } }), enabled: valid, retry: false });
  if (!valid) return <p className="error">“{raw}” is not a bag id.</p>;
  if (tl.isPending) return <Loading what={`bag ${id}`} />;
  if (tl.error) return <ErrorBox error={tl.error} what={`bag ${id}`} />;
  const data = tl.data;
  const b = bag.data;
  return (
    <section className="timeline">
      <h1>
        Bag {data.file_name} <DataBadge synthetic={data.synthetic} />
      </h1>
      <p>
        {data.dataset}, {data.robot}, {seconds(data.duration_s)}, {data.scenario_ids.length} scenarios
        {b ? `, ${b.has_lidar ? 'with LiDAR' : 'no LiDAR'}; tags: ${b.tags.join(', ') || 'none'}` : ''}.
      </p>
      {b && b.situations.length > 0 && (
        <p className="muted">
          Situations: {b.situations.map((s) => `${s.label} ${s.t_start_s.toFixed(1)}–${s.t_end_s.toFixed(1)} s`).join('; ')}
        </p>
      )}
      {data.scenario_ids.length === 0 ? (
        <p className="muted">This bag has no scenarios.</p>
      ) : (
        <Timeline data={data} params={params} setParams={setParams} />
      )}
    </section>
  );
}

function Timeline({
  data,
  params,
  setParams,
}: {
  data: BagTimelinePublic;
  params: URLSearchParams;
  setParams: (p: URLSearchParams, o?: { replace?: boolean }) => void;
}) {
  const n = data.scenario_ids.length;
  const labels = data.planners.map((p) => p.label);
  const wanted = params.get('planner');
  const planner =
    data.planners.find((p) => p.label === wanted) ??
    data.planners.find((p) => p.planner === 'move_base') ??
    data.planners[0];
  const sParam = Number(params.get('s'));
  const fromUrl = data.scenario_ids.indexOf(sParam);
  const [index, setIndex] = useState(fromUrl >= 0 ? fromUrl : 0);
  const [speed, setSpeed] = useState<number | null>(null);
  const current = data.scenario_ids[index] ?? data.scenario_ids[0]!;

  // The URL follows the scrubber (replace: scrubbing is not navigation).
  useEffect(() => {
    if (Number(params.get('s')) === current) return;
    const p = new URLSearchParams(params);
    p.set('s', String(current));
    setParams(p, { replace: true });
  }, [current]);

  // Playback: bag time advances at `speed` × real time; the scrubber follows the scenarios' t.
  useEffect(() => {
    if (speed === null) return;
    const t0 = data.t_s[index] ?? 0;
    const start = performance.now();
    let k = index;
    const timer = window.setInterval(() => {
      const t = t0 + ((performance.now() - start) / 1000) * speed;
      while (k + 1 < n && (data.t_s[k + 1] ?? Infinity) <= t) k++;
      setIndex(k);
      if (k + 1 >= n) setSpeed(null);
    }, 40);
    return () => window.clearInterval(timer);
  }, [speed]);

  const ahead = speed === null ? 1 : 2 + speed;
  usePrefetchScenes(Array.from({ length: ahead }, (_, k) => data.scenario_ids[index + 1 + k]));

  const setPlanner = (label: string) => {
    const p = new URLSearchParams(params);
    p.set('planner', label);
    setParams(p, { replace: true });
  };
  const scrub = (i: number) => {
    setSpeed(null);
    setIndex(Math.max(0, Math.min(n - 1, i)));
  };

  const h = planner?.hausdorff_m[index] ?? null;
  return (
    <>
      <div className="timeline-controls">
        <label>
          colour the path by{' '}
          <select name="planner" value={planner?.label ?? ''} onChange={(e) => setPlanner(e.target.value)}>
            {labels.map((l) => (
              <option key={l} value={l}>
                {l}
              </option>
            ))}
          </select>
        </label>
        <span className="play">
          {SPEEDS.map((s) => (
            <button
              key={s}
              type="button"
              aria-pressed={speed === s}
              data-testid={`play-${s}x`}
              onClick={() => setSpeed(speed === s ? null : s)}
            >
              {speed === s ? '❚❚ pause' : `▶ ${s}×`}
            </button>
          ))}
        </span>
        <label className="scrubber">
          scenario {index + 1} / {n}
          <input
            type="range"
            data-testid="scrubber"
            aria-label="scenario in the bag"
            min={0}
            max={n - 1}
            step={1}
            value={index}
            onChange={(e) => scrub(Number(e.target.value))}
          />
        </label>
        <span data-testid="timeline-current" data-scenario={current}>
          <Link to={`/scenarios/${current}`}>#{current}</Link> at {(data.t_s[index] ?? 0).toFixed(1)} s
          {planner ? ` · ${planner.label}: ${planner.status[index] === null ? 'not scored' : metres(h)}` : ''}
        </span>
      </div>
      <div className="timeline-grid">
        <PathMap data={data} plannerIndex={planner ? data.planners.indexOf(planner) : -1} index={index} onPick={scrub} />
        <CurrentScene id={current} planner={planner?.label ?? null} />
      </div>
      <Strips data={data} index={index} onPick={scrub} />
    </>
  );
}

/** The embedded canvas: the current scenario, its demonstration and the planners' paths. */
function CurrentScene({ id, planner }: { id: number; planner: string | null }) {
  const { scene, error } = useScene(id, true, true);
  const paths = useMemo(() => (scene ? storedPaths(scene) : []), [scene]);
  const layers = useMemo(() => new Set(LAYERS.filter((l) => l !== 'costmap')), []);
  const people = usePeople(scene, useSettled(id, 300)); // not for each scenario played past
  const costmap = useCostmap(scene?.raw.costmap, false);
  if (error) return <ErrorBox error={error} what={`scenario ${id}`} />;
  if (!scene) return <Loading what={`scenario ${id}`} />;
  return (
    <div className="timeline-scene">
      <SceneCanvas
        scene={scene}
        paths={planner ? paths.filter((p) => p.label === planner) : paths}
        layers={layers}
        colourBy="time"
        people={people}
        costmap={costmap.image}
        view={null}
        heightPx={380}
        label={`bird's-eye view of scenario ${scene.id}`}
      />
      <p className="muted">
        Scenario <Link to={`/scenarios/${scene.id}`}>#{scene.id}</Link>: demonstration (green)
        {planner ? ` and ${planner}` : ''}.
      </p>
    </div>
  );
}

/** The bag's whole odom path, each step coloured by the planner's Hausdorff there. */
function PathMap({
  data,
  plannerIndex,
  index,
  onPick,
}: {
  data: BagTimelinePublic;
  plannerIndex: number;
  index: number;
  onPick: (i: number) => void;
}) {
  const ref = useRef<HTMLCanvasElement>(null);
  const fit = useRef<{ s: number; ox: number; oy: number; w: number; h: number } | null>(null);
  const pl = plannerIndex >= 0 ? data.planners[plannerIndex] : undefined;
  useEffect(() => {
    const canvas = ref.current;
    const ctx = canvas?.getContext('2d');
    if (!canvas || !ctx) return;
    const w = canvas.clientWidth;
    const h = canvas.clientHeight;
    const dpr = window.devicePixelRatio || 1;
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    const xs = data.x_odom_m;
    const ys = data.y_odom_m;
    const x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys); // prettier-ignore
    const m = 16;
    const s = Math.min((w - 2 * m) / Math.max(1, x1 - x0), (h - 2 * m) / Math.max(1, y1 - y0));
    const ox = m + (w - 2 * m - (x1 - x0) * s) / 2 - x0 * s;
    const oy = h - m - (h - 2 * m - (y1 - y0) * s) / 2 + y0 * s;
    fit.current = { s, ox, oy, w, h };
    const px = (i: number) => ox + (xs[i] ?? 0) * s;
    const py = (i: number) => oy - (ys[i] ?? 0) * s;
    ctx.fillStyle = '#fff';
    ctx.fillRect(0, 0, w, h);
    ctx.lineWidth = 4;
    ctx.lineCap = 'round';
    for (let i = 0; i + 1 < xs.length; i++) {
      const bin = pl ? binOf(pl.hausdorff_m[i] ?? null, pl.status[i] ?? null, data.eps_m, data.deviation_m) : 4;
      ctx.strokeStyle = BINS[bin]!.colour;
      ctx.beginPath();
      ctx.moveTo(px(i), py(i));
      ctx.lineTo(px(i + 1), py(i + 1));
      ctx.stroke();
    }
    // The robot now: a disc with its heading.
    const yaw = data.yaw_odom_rad[index] ?? 0;
    ctx.fillStyle = '#000';
    ctx.beginPath();
    ctx.arc(px(index), py(index), 6, 0, 2 * Math.PI);
    ctx.fill();
    ctx.strokeStyle = '#000';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(px(index), py(index));
    ctx.lineTo(px(index) + 16 * Math.cos(yaw), py(index) - 16 * Math.sin(yaw));
    ctx.stroke();
    // A scale bar.
    const len = [1, 2, 5, 10, 20, 50, 100, 200, 500].find((l) => l * s >= 60) ?? 1000;
    ctx.beginPath();
    ctx.moveTo(12, h - 10);
    ctx.lineTo(12 + len * s, h - 10);
    ctx.stroke();
    ctx.font = '12px system-ui, sans-serif';
    ctx.fillText(`${len} m`, 14, h - 14);
    canvas.dataset.current = String(data.scenario_ids[index]);
  }, [data, pl, index]);

  return (
    <figure className="path-map">
      <canvas
        ref={ref}
        data-testid="bag-map"
        role="img"
        aria-label={`the bag's path in odom, coloured by ${pl?.label ?? 'no planner'}'s Hausdorff; click to jump`}
        onClick={(e) => {
          const f = fit.current;
          if (!f) return;
          const r = e.currentTarget.getBoundingClientRect();
          const x = (e.clientX - r.left - f.ox) / f.s;
          const y = (f.oy - (e.clientY - r.top)) / f.s;
          let best = 0;
          let bd = Infinity;
          data.x_odom_m.forEach((xi, i) => {
            const d = (xi - x) ** 2 + ((data.y_odom_m[i] ?? 0) - y) ** 2;
            if (d < bd) {
              bd = d;
              best = i;
            }
          });
          onPick(best);
        }}
      />
      <figcaption>
        <ul className="legend">
          {BINS.map((b) => (
            <li key={b.key}>
              <span className="swatch" style={{ background: b.colour }} />
              {b.name(data.eps_m, data.deviation_m)}
            </li>
          ))}
        </ul>
      </figcaption>
    </figure>
  );
}

/** Hausdorff over the bag's time, one strip per planner, with the ε and deviation lines. */
function Strips({ data, index, onPick }: { data: BagTimelinePublic; index: number; onPick: (i: number) => void }) {
  const W = 760;
  const H = 90;
  const L = 44;
  const R = 10;
  const t = data.t_s;
  const tmax = Math.max(data.duration_s, t[t.length - 1] ?? 0, 1e-6);
  const sx = (v: number) => L + (v / tmax) * (W - L - R);
  const pick = (e: React.PointerEvent<SVGSVGElement>) => {
    const r = e.currentTarget.getBoundingClientRect();
    const tv = (((e.clientX - r.left) / r.width) * W - L) / (W - L - R) * tmax;
    let best = 0;
    t.forEach((ti, i) => {
      if (Math.abs(ti - tv) < Math.abs((t[best] ?? 0) - tv)) best = i;
    });
    onPick(best);
  };
  return (
    <div className="strips" data-testid="strips">
      {data.planners.map((p, k) => {
        const finite = p.hausdorff_m.filter((v): v is number => v !== null);
        const top = Math.max(data.deviation_m * 1.3, ...finite);
        const sy = (v: number) => 8 + (1 - Math.min(v, top) / top) * (H - 24);
        let d = '';
        p.hausdorff_m.forEach((v, i) => {
          if (v === null) {
            d += ' ';
            return;
          }
          d += `${d === '' || d.endsWith(' ') ? 'M' : 'L'}${sx(t[i] ?? 0).toFixed(1)},${sy(v).toFixed(1)}`;
        });
        return (
          <svg
            key={p.label}
            viewBox={`0 0 ${W} ${H}`}
            className="strip"
            role="img"
            aria-label={`${p.label}: Hausdorff over time`}
            data-testid={`strip-${p.label}`}
            onPointerDown={(e) => {
              e.currentTarget.setPointerCapture(e.pointerId);
              pick(e);
            }}
            onPointerMove={(e) => e.buttons && pick(e)}
          >
            <text x={L} y={10} className="axis-label">
              {p.label}
            </text>
            {[data.eps_m, data.deviation_m].map((v) => (
              <g key={v}>
                <line x1={L} x2={W - R} y1={sy(v)} y2={sy(v)} className="threshold" />
                <text x={L - 4} y={sy(v) + 4} textAnchor="end" className="tick">
                  {v} m
                </text>
              </g>
            ))}
            <path d={d.replace(/ /g, '')} fill="none" stroke={['#0072B2', '#D55E00', '#CC79A7', '#E69F00', '#56B4E9'][k % 5]} strokeWidth={1.6} />
            {p.hausdorff_m.map((v, i) =>
              v === null && p.status[i] === 'failed' ? (
                <line key={i} x1={sx(t[i] ?? 0)} x2={sx(t[i] ?? 0)} y1={H - 16} y2={H - 8} stroke="#000" />
              ) : null,
            )}
            <line x1={sx(t[index] ?? 0)} x2={sx(t[index] ?? 0)} y1={4} y2={H - 14} className="cursor" />
            <text x={W / 2} y={H - 2} textAnchor="middle" className="tick">
              t (s), 0–{tmax.toFixed(0)}; ticks below: failed plans
            </text>
          </svg>
        );
      })}
    </div>
  );
}
