import { useEffect, useState } from 'react';
import type { CostmapLayer } from '../client/types.gen';
import type { CostmapImage } from '../components/SceneCanvas';
import { fetchBlob } from './api';

const cache = new Map<string, Promise<CostmapImage>>();
const MAX_CACHED = 24;

/**
 * The greyscale cost PNG (pixel = cost: 0 free, 253 inscribed, 254 lethal, 255 unknown) as
 * a translucent overlay: free and unknown cells clear, cost as darkening grey, lethal darkest.
 */
async function decode(layer: CostmapLayer): Promise<CostmapImage> {
  const blob = layer.png_data_url ? await (await fetch(layer.png_data_url)).blob() : await fetchBlob(layer.url);
  const bitmap = await createImageBitmap(blob);
  const canvas = document.createElement('canvas');
  canvas.width = bitmap.width;
  canvas.height = bitmap.height;
  const ctx = canvas.getContext('2d');
  if (!ctx) throw new Error('no 2-D canvas context for the costmap');
  ctx.drawImage(bitmap, 0, 0);
  const img = ctx.getImageData(0, 0, canvas.width, canvas.height);
  const d = img.data;
  for (let i = 0; i < d.length; i += 4) {
    const cost = d[i]!;
    const alpha = cost === 0 || cost === 255 ? 0 : cost >= 253 ? 150 : 20 + Math.round((cost / 252) * 90);
    d[i] = cost >= 253 ? 40 : 90;
    d[i + 1] = cost >= 253 ? 40 : 90;
    d[i + 2] = cost >= 253 ? 40 : 110;
    d[i + 3] = alpha;
  }
  ctx.putImageData(img, 0, 0);
  bitmap.close();
  return {
    image: canvas,
    originXy: [layer.origin_xy_m[0] ?? 0, layer.origin_xy_m[1] ?? 0],
    resolution: layer.resolution_m,
    width: canvas.width,
    height: canvas.height,
  };
}

/** The scene's costmap once fetched and decoded (null until then, or when `enabled` is off). */
export function useCostmap(
  layer: CostmapLayer | undefined,
  enabled: boolean,
): { image: CostmapImage | null; error: string | null } {
  const [state, setState] = useState<{ key: string; image: CostmapImage | null; error: string | null }>({
    key: '',
    image: null,
    error: null,
  });
  const key = layer ? layer.url : '';
  useEffect(() => {
    if (!layer || !enabled) return;
    let gone = false;
    let p = cache.get(key);
    if (!p) {
      p = decode(layer);
      cache.set(key, p);
      p.catch(() => cache.delete(key));
      // Stepping through a long list must not keep every costmap: the newest few suffice.
      while (cache.size > MAX_CACHED) cache.delete(cache.keys().next().value ?? '');
    }
    p.then(
      (image) => !gone && setState({ key, image, error: null }),
      (err: unknown) => !gone && setState({ key, image: null, error: err instanceof Error ? err.message : String(err) }),
    );
    return () => {
      gone = true;
    };
  }, [key, enabled]);
  return state.key === key ? { image: state.image, error: state.error } : { image: null, error: null };
}
