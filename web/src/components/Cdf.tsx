import { useMemo, useRef, useState } from 'react';
import type { CdfPublic } from '../client/types.gen';
import { seriesColour } from '../lib/format';
import type { QueueQuery } from '../lib/queue';

const W = 640;
const H = 320;
const M = { left: 48, right: 16, top: 12, bottom: 40 };
const PW = W - M.left - M.right;
const PH = H - M.top - M.bottom;

export interface Band {
  label: string;
  lo: number;
  hi: number;
  query: Pick<QueueQuery, 'outcome' | 'hausdorff_min' | 'hausdorff_max'>;
}

/** The three regions the paper reads off the curve: compliant, in between, deviation. */
export function bands(eps: number, deviation: number, xMax: number): Band[] {
  return [
    { label: `≤ ${eps} m (compliant)`, lo: 0, hi: eps, query: { outcome: 'compliant' } },
    {
      label: `${eps}–${deviation} m`,
      lo: eps,
      hi: deviation,
      query: { outcome: 'not_compliant', hausdorff_max: deviation },
    },
    { label: `> ${deviation} m (deviation)`, lo: deviation, hi: xMax, query: { outcome: 'deviation' } },
  ];
}

interface Props {
  cdf: CdfPublic;
  eps: number;
  deviation: number;
  /** Open the scenario list of one series' configuration, narrowed to a Hausdorff region. */
  onOpen: (series: CdfPublic['series'][number], q: QueueQuery) => void;
}

/**
 * The CDF of Hausdorff per planner configuration (% of scenarios ≤ x), drawn in SVG.
 * Hover reads every curve at x; a click opens the clicked region (≤ ε, ε–3 m, > 3 m) of
 * the curve nearest the pointer; a drag opens the dragged Hausdorff range.
 */
export function Cdf({ cdf, eps, deviation, onOpen }: Props) {
  const xs = cdf.thresholds;
  const xMax = xs[xs.length - 1] ?? 10;
  const sx = (x: number) => M.left + (x / xMax) * PW;
  const sy = (p: number) => M.top + PH - (p / 100) * PH;
  const svg = useRef<SVGSVGElement>(null);
  const [hover, setHover] = useState<number | null>(null); // threshold index
  const [drag, setDrag] = useState<{ x0: number; x1: number; series: number } | null>(null);
  const regions = bands(eps, deviation, xMax);

  const paths = useMemo(
    () =>
      cdf.series.map((s) => {
        let d = '';
        s.pct.forEach((p, i) => {
          const x = xs[i];
          if (p === null || p === undefined || x === undefined) return;
          d += `${d ? 'L' : 'M'}${sx(x).toFixed(1)},${sy(p).toFixed(1)}`;
        });
        return d;
      }),
    [cdf],
  );

  const toData = (e: React.PointerEvent): { x: number; y: number } => {
    const r = svg.current?.getBoundingClientRect();
    if (!r) return { x: 0, y: 0 };
    const px = ((e.clientX - r.left) / r.width) * W;
    const py = ((e.clientY - r.top) / r.height) * H;
    return {
      x: Math.min(xMax, Math.max(0, ((px - M.left) / PW) * xMax)),
      y: Math.min(100, Math.max(0, ((M.top + PH - py) / PH) * 100)),
    };
  };
  const indexAt = (x: number) => {
    let best = 0;
    xs.forEach((t, i) => {
      if (Math.abs(t - x) < Math.abs((xs[best] ?? 0) - x)) best = i;
    });
    return best;
  };
  const nearestSeries = (x: number, y: number) => {
    const i = indexAt(x);
    let best = 0;
    let dist = Infinity;
    cdf.series.forEach((s, k) => {
      const p = s.pct[i];
      if (p === null || p === undefined) return;
      if (Math.abs(p - y) < dist) {
        dist = Math.abs(p - y);
        best = k;
      }
    });
    return best;
  };

  const onUp = (e: React.PointerEvent) => {
    if (!drag) return;
    const { x } = toData(e);
    const series = cdf.series[drag.series];
    setDrag(null);
    if (!series) return;
    const lo = Math.min(drag.x0, x);
    const hi = Math.max(drag.x0, x);
    if ((hi - lo) / xMax > 0.02) {
      onOpen(series, { hausdorff_min: round(lo), hausdorff_max: round(hi) });
    } else {
      const band = regions.find((b) => x <= b.hi) ?? regions[regions.length - 1];
      if (band) onOpen(series, band.query);
    }
  };

  const hx = hover === null ? null : xs[hover];
  return (
    <figure className="cdf">
      <svg
        ref={svg}
        viewBox={`0 0 ${W} ${H}`}
        role="img"
        aria-label={`CDF of Hausdorff distance per planner, ${cdf.dataset}`}
        data-testid="cdf"
        onPointerMove={(e) => {
          const { x } = toData(e);
          setHover(indexAt(x));
          if (drag) setDrag({ ...drag, x1: x });
        }}
        onPointerLeave={() => {
          setHover(null);
          setDrag(null);
        }}
        onPointerDown={(e) => {
          const { x, y } = toData(e);
          setDrag({ x0: x, x1: x, series: nearestSeries(x, y) });
        }}
        onPointerUp={onUp}
      >
        {regions.map((b, i) => (
          <rect
            key={b.label}
            x={sx(b.lo)}
            y={M.top}
            width={Math.max(0, sx(b.hi) - sx(b.lo))}
            height={PH}
            className={`band band-${i}`}
          >
            <title>{`${b.label}: click to open these scenarios`}</title>
          </rect>
        ))}
        {[0, 25, 50, 75, 100].map((p) => (
          <g key={p}>
            <line x1={M.left} x2={M.left + PW} y1={sy(p)} y2={sy(p)} className="grid" />
            <text x={M.left - 6} y={sy(p) + 4} textAnchor="end" className="tick">
              {p}%
            </text>
          </g>
        ))}
        {Array.from({ length: Math.floor(xMax) + 1 }, (_, x) => (
          <text key={x} x={sx(x)} y={M.top + PH + 16} textAnchor="middle" className="tick">
            {x}
          </text>
        ))}
        <text x={M.left + PW / 2} y={H - 4} textAnchor="middle" className="axis-label">
          Hausdorff distance to the human’s path (m)
        </text>
        {[eps, deviation].map((t) => (
          <line key={t} x1={sx(t)} x2={sx(t)} y1={M.top} y2={M.top + PH} className="threshold" />
        ))}
        {paths.map((d, k) => (
          <path key={cdf.series[k]?.label ?? k} d={d} fill="none" stroke={seriesColour(k)} strokeWidth={2.2} />
        ))}
        {drag && Math.abs(drag.x1 - drag.x0) > 0 && (
          <rect
            x={sx(Math.min(drag.x0, drag.x1))}
            y={M.top}
            width={Math.abs(sx(drag.x1) - sx(drag.x0))}
            height={PH}
            className="brush"
          />
        )}
        {hx !== null && hx !== undefined && (
          <line x1={sx(hx)} x2={sx(hx)} y1={M.top} y2={M.top + PH} className="crosshair" />
        )}
      </svg>
      <figcaption>
        <ul className="legend">
          {cdf.series.map((s, k) => (
            <li key={s.label}>
              <span className="swatch" style={{ background: seriesColour(k) }} aria-hidden="true" />
              {s.label} (n = {s.n})
              {hover !== null && <strong> {fmt(s.pct[hover])} ≤ {hx?.toFixed(2)} m</strong>}
            </li>
          ))}
        </ul>
        <details>
          <summary>Open a region of a curve</summary>
          <ul className="region-links">
            {cdf.series.map((s) =>
              regions.map((b) => (
                <li key={`${s.label}-${b.label}`}>
                  <button type="button" className="link" onClick={() => onOpen(s, b.query)}>
                    {s.label}: {b.label}
                  </button>
                </li>
              )),
            )}
          </ul>
        </details>
      </figcaption>
    </figure>
  );
}

function round(x: number): number {
  return Math.round(x * 100) / 100;
}

function fmt(p: number | null | undefined): string {
  return p === null || p === undefined ? '–' : `${p.toFixed(1)} %`;
}
