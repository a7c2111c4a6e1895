/** Metres with 2 decimals; a failed plan (Hausdorff inf, sent as null) reads "failed". */
export function metres(v: number | null | undefined, failed = 'failed'): string {
  return v === null || v === undefined ? failed : `${v.toFixed(2)} m`;
}

export function pct(v: number | null | undefined): string {
  return v === null || v === undefined ? '–' : `${v.toFixed(1)} %`;
}

export function seconds(v: number | null | undefined): string {
  if (v === null || v === undefined) return '–';
  if (v < 60) return `${v.toFixed(1)} s`;
  const m = Math.floor(v / 60);
  return `${m} min ${Math.round(v - 60 * m)} s`;
}

/**
 * A colour-blind-safe sequential scale (viridis, 0..1): for "% compliant" cells.
 * Anchors from matplotlib's viridis at 0, .25, .5, .75, 1.
 */
const VIRIDIS: readonly [number, number, number][] = [
  [68, 1, 84],
  [59, 82, 139],
  [33, 145, 140],
  [94, 201, 98],
  [253, 231, 37],
];

function viridisRgb(t: number): number[] {
  const x = Math.min(1, Math.max(0, t)) * (VIRIDIS.length - 1);
  const i = Math.min(VIRIDIS.length - 2, Math.floor(x));
  const f = x - i;
  const a = VIRIDIS[i] ?? VIRIDIS[0]!;
  const b = VIRIDIS[i + 1] ?? a;
  return a.map((v, k) => Math.round(v + (b[k]! - v) * f));
}

export function viridis(t: number): string {
  const c = viridisRgb(t);
  return `rgb(${c[0]}, ${c[1]}, ${c[2]})`;
}

/**
 * Black or white, whichever contrasts more with viridis(t) (WCAG relative luminance). The
 * worse of the two best choices over the whole scale is about 4.6:1, so small text on any
 * cell meets WCAG AA (4.5:1); a fixed threshold on t left mid-scale cells near 3.8:1.
 */
export function inkOnViridis(t: number): '#000' | '#fff' {
  const lin = viridisRgb(t).map((v) => {
    const s = v / 255;
    return s <= 0.04045 ? s / 12.92 : ((s + 0.055) / 1.055) ** 2.4;
  });
  const lum = 0.2126 * lin[0]! + 0.7152 * lin[1]! + 0.0722 * lin[2]!;
  return (lum + 0.05) / 0.05 >= 1.05 / (lum + 0.05) ? '#000' : '#fff';
}

/** Okabe–Ito: eight colours distinguishable with the common colour-vision deficiencies. */
export const OKABE_ITO = [
  '#0072B2',
  '#D55E00',
  '#009E73',
  '#CC79A7',
  '#E69F00',
  '#56B4E9',
  '#000000',
  '#F0E442',
] as const;

export function seriesColour(i: number): string {
  return OKABE_ITO[i % OKABE_ITO.length] ?? '#000000';
}
