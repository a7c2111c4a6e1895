import type { PersonItem, ScenePublic, TypedArray } from '../client/types.gen';

/** One path drawn on the canvas: a stored plan, or one planned now ("plan now"). */
export interface CanvasPath {
  key: string; // unique on the page: the plan's label, or "now:<n>"
  label: string;
  colour: string;
  dashed: boolean;
  xy: Float32Array; // (N, 2) robot frame at t, metres
  pair: { path: [number, number]; demo: [number, number]; distance_m: number } | null;
}

/** The scene payload with its arrays decoded once (typed views over the bytes). */
export interface DecodedScene {
  raw: ScenePublic;
  id: number;
  demo: Float32Array; // (M, 2)
  history: Float32Array; // (H, 4) dt_s, x, y, yaw
  points: Int16Array | null; // (N, 3) cm
  pointScale: number; // m per unit
  pointScanDt: Float32Array | null; // (N,) each point's scan time minus t (s, <= 0)
  zRange: [number, number]; // m, of the points (for the height colours)
}

function bytesOf(b64: string): Uint8Array {
  const from = (Uint8Array as unknown as { fromBase64?: (s: string) => Uint8Array }).fromBase64;
  if (from) return from(b64);
  const bin = atob(b64);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}

function expectShape(a: TypedArray, dtype: string, cols: number, what: string): number {
  if (a.dtype !== dtype || a.shape.length !== 2 || a.shape[1] !== cols) {
    throw new Error(`scene payload: ${what} is ${a.dtype} ${JSON.stringify(a.shape)}, expected ${dtype} (N, ${cols})`);
  }
  return a.shape[0] ?? 0;
}

export function float32(a: TypedArray, cols: number, what: string): Float32Array {
  const n = expectShape(a, 'float32', cols, what);
  const bytes = bytesOf(a.b64);
  if (bytes.byteLength !== n * cols * 4) throw new Error(`scene payload: ${what} holds ${bytes.byteLength} bytes for ${n} rows`);
  return new Float32Array(bytes.buffer, bytes.byteOffset, n * cols);
}

/** Decode the payload's arrays (base64, little-endian: every browser we target is). */
export function decodeScene(raw: ScenePublic): DecodedScene {
  const demo = float32(raw.demo_xy, 2, 'demo_xy');
  const history = float32(raw.odom_history, 4, 'odom_history');
  let points: Int16Array | null = null;
  let scanDt: Float32Array | null = null;
  let zRange: [number, number] = [0, 1];
  let pointScale = 0.01;
  if (raw.lidar) {
    const n = expectShape(raw.lidar.xyz, 'int16', 3, 'lidar.xyz');
    const bytes = bytesOf(raw.lidar.xyz.b64);
    // A fresh buffer (bytesOf's) is 2-byte aligned at offset 0.
    points = new Int16Array(bytes.buffer, bytes.byteOffset, n * 3);
    pointScale = raw.lidar.xyz.scale_m ?? 0.01;
    scanDt = new Float32Array(n);
    const off = raw.lidar.scan_offsets;
    for (let s = 0; s + 1 < off.length; s++) {
      const dt = raw.lidar.scan_dt_s[s] ?? 0;
      scanDt.fill(dt, off[s] ?? 0, off[s + 1] ?? 0);
    }
    // Height colours span the 2nd..98th percentile, so a few stray returns do not flatten them.
    if (n > 0) {
      const step = Math.max(1, Math.floor(n / 4000));
      const zs: number[] = [];
      for (let i = 0; i < n; i += step) zs.push((points[3 * i + 2] ?? 0) * pointScale);
      zs.sort((a, b) => a - b);
      const lo = zs[Math.floor(zs.length * 0.02)] ?? 0;
      const hi = zs[Math.floor(zs.length * 0.98)] ?? 1;
      zRange = [lo, hi > lo ? hi : lo + 1];
    }
  }
  return { raw, id: raw.scenario.id, demo, history, points, pointScale, pointScanDt: scanDt, zRange };
}

/** The detected people when the payload embeds them (else null: fetch `people_detected.url`). */
export function readyPeople(raw: ScenePublic): PersonItem[] | null {
  return raw.people_detected.status === 'ready' ? (raw.people_detected.items ?? []) : null;
}

/**
 * The pair of points realising the Hausdorff distance between `path` and `demo` (both (N, 2)):
 * the larger of the two directed distances, as the server scores a plan.
 */
export function hausdorffPair(
  path: Float32Array | number[],
  demo: Float32Array,
): { path: [number, number]; demo: [number, number]; distance_m: number } | null {
  const np = Math.floor(path.length / 2);
  const nd = Math.floor(demo.length / 2);
  if (!np || !nd) return null;
  let best = { d2: -1, a: 0, b: 0 };
  const directed = (A: ArrayLike<number>, na: number, B: ArrayLike<number>, nb: number, flip: boolean) => {
    for (let i = 0; i < na; i++) {
      const ax = A[2 * i]!;
      const ay = A[2 * i + 1]!;
      let near = Infinity;
      let nj = 0;
      for (let j = 0; j < nb; j++) {
        const dx = ax - B[2 * j]!;
        const dy = ay - B[2 * j + 1]!;
        const d2 = dx * dx + dy * dy;
        if (d2 < near) {
          near = d2;
          nj = j;
        }
      }
      if (near > best.d2) best = flip ? { d2: near, a: nj, b: i } : { d2: near, a: i, b: nj };
    }
  };
  directed(path, np, demo, nd, false);
  directed(demo, nd, path, np, true);
  return {
    path: [path[2 * best.a]!, path[2 * best.a + 1]!],
    demo: [demo[2 * best.b]!, demo[2 * best.b + 1]!],
    distance_m: Math.sqrt(best.d2),
  };
}

/** Okabe–Ito, without black (the footprint's) and bluish green (the demonstration's). */
export const PLAN_COLOURS = ['#0072B2', '#D55E00', '#CC79A7', '#E69F00', '#56B4E9', '#F0E442'] as const;
export const DEMO_COLOUR = '#009E73';

export function planColour(i: number): string {
  return PLAN_COLOURS[i % PLAN_COLOURS.length] ?? '#0072B2';
}

/** The stored plans as canvas paths, coloured by their position in the payload. */
export function storedPaths(scene: DecodedScene): CanvasPath[] {
  const out: CanvasPath[] = [];
  scene.raw.plans.forEach((p, i) => {
    if (!p.path_xy) return;
    const pair = p.hausdorff_pair;
    out.push({
      key: p.label,
      label: p.label,
      colour: planColour(i),
      dashed: false,
      xy: float32(p.path_xy, 2, `plans[${i}].path_xy`),
      pair: pair
        ? {
            path: [pair.path_xy_m[0] ?? 0, pair.path_xy_m[1] ?? 0],
            demo: [pair.demo_xy_m[0] ?? 0, pair.demo_xy_m[1] ?? 0],
            distance_m: pair.distance_m,
          }
        : null,
    });
  });
  return out;
}
