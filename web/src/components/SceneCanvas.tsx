import { useEffect, useRef } from 'react';
import type { PersonItem } from '../client/types.gen';
import { type CanvasPath, DEMO_COLOUR, type DecodedScene } from '../lib/scene';

/** The canvas's layers (besides the paths, toggled per planner). */
export const LAYERS = ['lidar', 'costmap', 'people', 'truth', 'footprint', 'goal', 'demo', 'history', 'pairs'] as const;
export type Layer = (typeof LAYERS)[number];
export const LAYER_NAMES: Record<Layer, string> = {
  lidar: 'LiDAR points',
  costmap: 'costmap (move_base)',
  people: 'detected people',
  truth: 'ground-truth people',
  footprint: 'footprint',
  goal: 'goal',
  demo: 'demonstration',
  history: 'odometry trail (2 s)',
  pairs: 'Hausdorff pairs',
};

/** Where the canvas looks: its centre (m, robot frame at t) and scale (CSS px per metre). */
export interface View {
  cx: number;
  cy: number;
  ppm: number;
}

export type ColourBy = 'time' | 'height';

/** A decoded costmap, ready to draw: cost as translucent grey, free and unknown clear. */
export interface CostmapImage {
  image: CanvasImageSource;
  originXy: [number, number];
  resolution: number;
  width: number;
  height: number;
}

interface Props {
  scene: DecodedScene;
  paths: CanvasPath[];
  layers: ReadonlySet<Layer>;
  colourBy: ColourBy;
  people: PersonItem[] | null;
  costmap: CostmapImage | null;
  view: View | null; // null: fit the scene
  onViewChange?: (v: View) => void; // after a pan or zoom settles
  onDrawn?: (scenarioId: number) => void;
  heightPx?: number;
  label: string;
}

// viridis, 256 entries packed as little-endian RGBA (ImageData's Uint32 view).
const VIRIDIS_ANCHORS: readonly [number, number, number][] = [
  [68, 1, 84], [72, 40, 120], [62, 74, 137], [49, 104, 142], [38, 130, 142],
  [31, 158, 137], [53, 183, 121], [109, 205, 89], [180, 222, 44], [253, 231, 37],
];
const LUT = (() => {
  const out = new Uint32Array(256);
  for (let i = 0; i < 256; i++) {
    const x = (i / 255) * (VIRIDIS_ANCHORS.length - 1);
    const k = Math.min(VIRIDIS_ANCHORS.length - 2, Math.floor(x));
    const f = x - k;
    const a = VIRIDIS_ANCHORS[k]!;
    const b = VIRIDIS_ANCHORS[k + 1]!;
    const c = [0, 1, 2].map((j) => Math.round(a[j]! + (b[j]! - a[j]!) * f));
    out[i] = (255 << 24) | (c[2]! << 16) | (c[1]! << 8) | c[0]!;
  }
  return out;
})();

export function viridisCss(t: number): string {
  const v = LUT[Math.max(0, Math.min(255, Math.round(t * 255)))]!;
  return `rgb(${v & 255}, ${(v >> 8) & 255}, ${(v >> 16) & 255})`;
}

/** A view that shows the demonstration, the goal, the plans and the robot. */
export function fitView(scene: DecodedScene, paths: CanvasPath[], w: number, h: number): View {
  let x0 = -1.5, x1 = 1.5, y0 = -1.5, y1 = 1.5; // prettier-ignore
  const take = (x: number, y: number) => {
    if (!Number.isFinite(x) || !Number.isFinite(y)) return;
    x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); // prettier-ignore
  };
  const d = scene.demo;
  for (let i = 0; i + 1 < d.length; i += 2) take(d[i]!, d[i + 1]!);
  take(scene.raw.goal_xy_m[0] ?? 0, scene.raw.goal_xy_m[1] ?? 0);
  for (const p of paths) for (let i = 0; i + 1 < p.xy.length; i += 2) take(p.xy[i]!, p.xy[i + 1]!);
  const m = 1.5; // m of margin
  const ppm = Math.max(2, Math.min(400, Math.min(w / (x1 - x0 + 2 * m), h / (y1 - y0 + 2 * m))));
  return { cx: (x0 + x1) / 2, cy: (y0 + y1) / 2, ppm };
}

function niceLength(m: number): number {
  const p = 10 ** Math.floor(Math.log10(m));
  for (const k of [1, 2, 5, 10]) if (k * p >= m) return k * p;
  return 10 * p;
}

/**
 * The bird's-eye view of one scenario, drawn with canvas 2D at the device's pixel ratio:
 * costmap, LiDAR (one ImageData pass, so 10^5 points cost milliseconds), odometry trail,
 * demonstration, plans with their Hausdorff pairs, people with velocity arrows, footprint,
 * goal and a scale bar. Wheel or pinch zooms about the pointer, drag pans.
 */
export function SceneCanvas(props: Props) {
  const canvasRef = useRef<HTMLCanvasElement>(null);
  const propsRef = useRef(props);
  propsRef.current = props;
  const viewRef = useRef<View | null>(props.view);
  const sizeRef = useRef({ w: 0, h: 0 });
  const frame = useRef(0);
  const drawnFor = useRef<number | null>(null);
  const pixels = useRef<{ w: number; h: number; data: ImageData; canvas: HTMLCanvasElement } | null>(null);
  const settle = useRef(0);

  // A new scene or a view from the URL replaces the live view.
  const sceneId = props.scene.id;
  const v = props.view;
  useEffect(() => {
    viewRef.current = v;
    schedule();
  }, [sceneId, v?.cx, v?.cy, v?.ppm]);

  useEffect(() => {
    schedule();
  });

  function schedule() {
    if (frame.current) return;
    frame.current = requestAnimationFrame(() => {
      frame.current = 0;
      draw();
    });
  }

  function currentView(): View {
    const { w, h } = sizeRef.current;
    if (!viewRef.current) viewRef.current = fitView(propsRef.current.scene, propsRef.current.paths, w, h);
    return viewRef.current;
  }

  function settled() {
    window.clearTimeout(settle.current);
    settle.current = window.setTimeout(() => {
      const view = viewRef.current;
      if (view) propsRef.current.onViewChange?.(view);
    }, 250);
  }

  useEffect(() => {
    const canvas = canvasRef.current;
    if (!canvas) return;
    const resize = () => {
      const w = canvas.clientWidth;
      const h = canvas.clientHeight;
      if (w === sizeRef.current.w && h === sizeRef.current.h) return;
      sizeRef.current = { w, h };
      const dpr = window.devicePixelRatio || 1;
      canvas.width = Math.max(1, Math.round(w * dpr));
      canvas.height = Math.max(1, Math.round(h * dpr));
      schedule();
    };
    resize();
    const ro = new ResizeObserver(resize);
    ro.observe(canvas);

    const zoomAt = (sx: number, sy: number, factor: number) => {
      const view = currentView();
      const { w, h } = sizeRef.current;
      const wx = view.cx + (sx - w / 2) / view.ppm;
      const wy = view.cy - (sy - h / 2) / view.ppm;
      const ppm = Math.max(1, Math.min(2000, view.ppm * factor));
      viewRef.current = { ppm, cx: wx - (sx - w / 2) / ppm, cy: wy + (sy - h / 2) / ppm };
      schedule();
      settled();
    };
    const onWheel = (e: WheelEvent) => {
      e.preventDefault();
      const r = canvas.getBoundingClientRect();
      zoomAt(e.clientX - r.left, e.clientY - r.top, Math.exp(-e.deltaY * 0.0015));
    };
    const pointers = new Map<number, { x: number; y: number }>();
    let pinch = 0;
    const onDown = (e: PointerEvent) => {
      canvas.setPointerCapture(e.pointerId);
      pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
      if (pointers.size === 2) {
        const [a, b] = [...pointers.values()];
        pinch = Math.hypot(a!.x - b!.x, a!.y - b!.y);
      }
    };
    const onMove = (e: PointerEvent) => {
      const last = pointers.get(e.pointerId);
      if (!last) return;
      const now = { x: e.clientX, y: e.clientY };
      pointers.set(e.pointerId, now);
      if (pointers.size === 1) {
        const view = currentView();
        viewRef.current = {
          ...view,
          cx: view.cx - (now.x - last.x) / view.ppm,
          cy: view.cy + (now.y - last.y) / view.ppm,
        };
        schedule();
        settled();
      } else if (pointers.size === 2) {
        const [a, b] = [...pointers.values()];
        const dist = Math.hypot(a!.x - b!.x, a!.y - b!.y);
        if (pinch > 0 && dist > 0) {
          const r = canvas.getBoundingClientRect();
          zoomAt((a!.x + b!.x) / 2 - r.left, (a!.y + b!.y) / 2 - r.top, dist / pinch);
        }
        pinch = dist;
      }
    };
    const onUp = (e: PointerEvent) => {
      pointers.delete(e.pointerId);
      pinch = 0;
    };
    canvas.addEventListener('wheel', onWheel, { passive: false });
    canvas.addEventListener('pointerdown', onDown);
    canvas.addEventListener('pointermove', onMove);
    canvas.addEventListener('pointerup', onUp);
    canvas.addEventListener('pointercancel', onUp);
    return () => {
      ro.disconnect();
      canvas.removeEventListener('wheel', onWheel);
      canvas.removeEventListener('pointerdown', onDown);
      canvas.removeEventListener('pointermove', onMove);
      canvas.removeEventListener('pointerup', onUp);
      canvas.removeEventListener('pointercancel', onUp);
      if (frame.current) cancelAnimationFrame(frame.current);
      frame.current = 0;
      window.clearTimeout(settle.current);
    };
  }, []);

  function drawPoints(ctx: CanvasRenderingContext2D, view: View, dpr: number) {
    const { scene, colourBy } = propsRef.current;
    const pts = scene.points;
    if (!pts) return;
    const canvas = ctx.canvas;
    const W = canvas.width;
    const H = canvas.height;
    let buf = pixels.current;
    if (!buf || buf.w !== W || buf.h !== H) {
      const off = document.createElement('canvas');
      off.width = W;
      off.height = H;
      buf = { w: W, h: H, data: new ImageData(W, H), canvas: off };
      pixels.current = buf;
    }
    const px = new Uint32Array(buf.data.data.buffer);
    px.fill(0);
    const { w, h } = sizeRef.current;
    const k = view.ppm * dpr * scene.pointScale;
    const ox = (w / 2 - view.cx * view.ppm) * dpr;
    const oy = (h / 2 + view.cy * view.ppm) * dpr;
    const size = Math.max(1, Math.round(1.6 * dpr));
    const dt = scene.pointScanDt;
    const [z0, z1] = scene.zRange;
    const zs = 255 / ((z1 - z0) / scene.pointScale);
    const zoff = z0 / scene.pointScale;
    const tspan = Math.max(1e-3, scene.raw.scenario.history_s);
    const n = pts.length / 3;
    for (let i = 0; i < n; i++) {
      const x = Math.round(ox + pts[3 * i]! * k);
      const y = Math.round(oy - pts[3 * i + 1]! * k);
      if (x < 0 || y < 0 || x + size > W || y + size > H) continue;
      let c: number;
      if (colourBy === 'time') c = Math.round(255 * (1 + (dt ? dt[i]! : 0) / tspan));
      else c = Math.round((pts[3 * i + 2]! - zoff) * zs);
      const col = LUT[c < 0 ? 0 : c > 255 ? 255 : c]!;
      for (let dy = 0; dy < size; dy++) {
        const row = (y + dy) * W + x;
        for (let dx = 0; dx < size; dx++) px[row + dx] = col;
      }
    }
    const octx = buf.canvas.getContext('2d');
    if (!octx) return;
    octx.putImageData(buf.data, 0, 0);
    ctx.save();
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.globalAlpha = 0.85;
    ctx.drawImage(buf.canvas, 0, 0);
    ctx.restore();
  }

  function draw() {
    const canvas = canvasRef.current;
    const ctx = canvas?.getContext('2d');
    if (!canvas || !ctx) return;
    const { scene, paths, layers, people, costmap } = propsRef.current;
    const { w, h } = sizeRef.current;
    if (!w || !h) return;
    const dpr = canvas.width / w;
    const view = currentView();
    const sx = (x: number) => w / 2 + (x - view.cx) * view.ppm;
    const sy = (y: number) => h / 2 - (y - view.cy) * view.ppm;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = '#ffffff';
    ctx.fillRect(0, 0, w, h);

    if (layers.has('costmap') && costmap) {
      const [ox, oy] = costmap.originXy;
      const top = oy + costmap.height * costmap.resolution;
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(
        costmap.image,
        sx(ox),
        sy(top),
        costmap.width * costmap.resolution * view.ppm,
        costmap.height * costmap.resolution * view.ppm,
      );
    }
    // A metre grid (5 m when zoomed out), light enough to stay behind everything.
    const step = view.ppm < 12 ? 5 : 1;
    ctx.strokeStyle = '#eeeeee';
    ctx.lineWidth = 1;
    ctx.beginPath();
    const gx0 = Math.floor((view.cx - w / 2 / view.ppm) / step) * step;
    const gy0 = Math.floor((view.cy - h / 2 / view.ppm) / step) * step;
    for (let x = gx0; sx(x) < w; x += step) {
      ctx.moveTo(Math.round(sx(x)) + 0.5, 0);
      ctx.lineTo(Math.round(sx(x)) + 0.5, h);
    }
    for (let y = gy0; sy(y) > 0; y += step) {
      ctx.moveTo(0, Math.round(sy(y)) + 0.5);
      ctx.lineTo(w, Math.round(sy(y)) + 0.5);
    }
    ctx.stroke();

    if (layers.has('lidar')) drawPoints(ctx, view, dpr);

    const polyline = (xy: ArrayLike<number>, stride: number, off: number) => {
      ctx.beginPath();
      for (let i = 0; i * stride + off + 1 < xy.length; i++) {
        const x = sx(xy[i * stride + off]!);
        const y = sy(xy[i * stride + off + 1]!);
        if (i === 0) ctx.moveTo(x, y);
        else ctx.lineTo(x, y);
      }
      ctx.stroke();
    };
    ctx.lineJoin = 'round';
    ctx.lineCap = 'round';
    if (layers.has('history')) {
      ctx.strokeStyle = '#8a8a8a';
      ctx.lineWidth = 2;
      ctx.setLineDash([2, 3]);
      polyline(scene.history, 4, 1);
      ctx.setLineDash([]);
    }
    if (layers.has('demo')) {
      ctx.strokeStyle = DEMO_COLOUR;
      ctx.lineWidth = 4;
      polyline(scene.demo, 2, 0);
    }
    for (const p of paths) {
      ctx.strokeStyle = p.colour;
      ctx.lineWidth = 2.5;
      ctx.setLineDash(p.dashed ? [7, 5] : []);
      polyline(p.xy, 2, 0);
      ctx.setLineDash([]);
      if (layers.has('pairs') && p.pair) {
        const [ax, ay] = [sx(p.pair.path[0]), sy(p.pair.path[1])];
        const [bx, by] = [sx(p.pair.demo[0]), sy(p.pair.demo[1])];
        ctx.lineWidth = 1.5;
        ctx.setLineDash([3, 3]);
        ctx.beginPath();
        ctx.moveTo(ax, ay);
        ctx.lineTo(bx, by);
        ctx.stroke();
        ctx.setLineDash([]);
        ctx.fillStyle = p.colour;
        for (const [x, y] of [[ax, ay], [bx, by]] as const) {
          ctx.beginPath();
          ctx.arc(x, y, 3.5, 0, 2 * Math.PI);
          ctx.fill();
        }
        ctx.font = '12px system-ui, sans-serif';
        ctx.fillStyle = '#1b1b1b';
        ctx.fillText(`H ${p.pair.distance_m.toFixed(2)} m`, (ax + bx) / 2 + 5, (ay + by) / 2 - 5);
      }
    }
    const drawPeople = (items: PersonItem[], truth: boolean) => {
      for (const q of items) {
        const x = sx(q.x_m);
        const y = sy(q.y_m);
        const r = Math.max(3, (q.radius_m ?? 0.3) * view.ppm);
        ctx.beginPath();
        ctx.arc(x, y, r, 0, 2 * Math.PI);
        if (truth) {
          ctx.strokeStyle = '#000000';
          ctx.lineWidth = 1.5;
          ctx.setLineDash([3, 2]);
          ctx.stroke();
          ctx.setLineDash([]);
        } else {
          ctx.fillStyle = 'rgba(60, 60, 60, 0.35)';
          ctx.fill();
          ctx.strokeStyle = '#3c3c3c';
          ctx.lineWidth = 1.5;
          ctx.stroke();
        }
        // Velocity: the arrow shows where the person is in 1 s.
        const ex = sx(q.x_m + q.vx_mps);
        const ey = sy(q.y_m + q.vy_mps);
        if (Math.hypot(ex - x, ey - y) > 2) {
          const a = Math.atan2(ey - y, ex - x);
          ctx.strokeStyle = truth ? '#000000' : '#3c3c3c';
          ctx.lineWidth = 1.5;
          ctx.beginPath();
          ctx.moveTo(x, y);
          ctx.lineTo(ex, ey);
          ctx.lineTo(ex - 7 * Math.cos(a - 0.45), ey - 7 * Math.sin(a - 0.45));
          ctx.moveTo(ex, ey);
          ctx.lineTo(ex - 7 * Math.cos(a + 0.45), ey - 7 * Math.sin(a + 0.45));
          ctx.stroke();
        }
      }
    };
    if (layers.has('truth') && scene.raw.people_truth) drawPeople(scene.raw.people_truth.items, true);
    if (layers.has('people') && people) drawPeople(people, false);
    if (layers.has('footprint')) {
      const poly = (pts: number[][], dash: number[], colour: string) => {
        ctx.strokeStyle = colour;
        ctx.lineWidth = 1.5;
        ctx.setLineDash(dash);
        ctx.beginPath();
        pts.forEach(([x, y], i) => (i ? ctx.lineTo(sx(x ?? 0), sy(y ?? 0)) : ctx.moveTo(sx(x ?? 0), sy(y ?? 0))));
        ctx.closePath();
        ctx.stroke();
        ctx.setLineDash([]);
      };
      poly(scene.raw.robot.footprint_padded_xy_m, [4, 3], '#777777');
      poly(scene.raw.robot.footprint_xy_m, [], '#000000');
      // Heading: x forward.
      ctx.beginPath();
      ctx.moveTo(sx(0), sy(0));
      ctx.lineTo(sx(0.6), sy(0));
      ctx.stroke();
    }
    if (layers.has('goal')) {
      const gx = sx(scene.raw.goal_xy_m[0] ?? 0);
      const gy = sy(scene.raw.goal_xy_m[1] ?? 0);
      ctx.strokeStyle = '#000000';
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.arc(gx, gy, 7, 0, 2 * Math.PI);
      ctx.moveTo(gx - 10, gy);
      ctx.lineTo(gx + 10, gy);
      ctx.moveTo(gx, gy - 10);
      ctx.lineTo(gx, gy + 10);
      ctx.stroke();
    }
    // Scale bar, bottom left.
    const len = niceLength(90 / view.ppm);
    const bar = len * view.ppm;
    ctx.fillStyle = 'rgba(255, 255, 255, 0.85)';
    ctx.fillRect(8, h - 32, bar + 16, 26);
    ctx.strokeStyle = '#000000';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(16, h - 14);
    ctx.lineTo(16 + bar, h - 14);
    ctx.moveTo(16, h - 19);
    ctx.lineTo(16, h - 9);
    ctx.moveTo(16 + bar, h - 19);
    ctx.lineTo(16 + bar, h - 9);
    ctx.stroke();
    ctx.fillStyle = '#000000';
    ctx.font = '12px system-ui, sans-serif';
    ctx.fillText(`${len} m`, 20, h - 20);
    canvas.dataset.scale = `${len} m`;

    canvas.dataset.drawnScenario = String(scene.id);
    canvas.dataset.view = `${view.cx.toFixed(2)},${view.cy.toFixed(2)},${view.ppm.toFixed(2)}`;
    if (drawnFor.current !== scene.id) {
      drawnFor.current = scene.id;
      propsRef.current.onDrawn?.(scene.id);
    }
  }

  return (
    <canvas
      ref={canvasRef}
      className="scene-canvas"
      data-testid="scene-canvas"
      role="img"
      aria-label={props.label}
      style={{ height: props.heightPx ?? 560 }}
    />
  );
}
