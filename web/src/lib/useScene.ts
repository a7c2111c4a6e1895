import { keepPreviousData, type QueryClient, useQuery, useQueryClient } from '@tanstack/react-query';
import { useEffect, useState } from 'react';
import { scenesReadSceneOptions, scenesReadScenePeopleOptions } from '../client/@tanstack/react-query.gen';
import type { PersonItem, ScenePublic } from '../client/types.gen';
import { authHeaders } from './auth';
import { type DecodedScene, decodeScene, readyPeople } from './scene';

// Decoded once per payload object: a revisit (k after j) draws without decoding again.
const decoded = new WeakMap<ScenePublic, DecodedScene>();

export function decodedScene(raw: ScenePublic): DecodedScene {
  let d = decoded.get(raw);
  if (!d) {
    d = decodeScene(raw);
    decoded.set(raw, d);
  }
  return d;
}

// A page loaded at /scenarios/<id> asks for its payload as soon as this module runs, not
// after React has rendered the app shell (a few hundred ms on a slow machine): the query
// then takes the response already under way. A failed early request is simply redone by the
// generated client, so errors keep its shape.
// index.html's inline script starts it even before the bundle has been parsed.
const early = new Map<number, Promise<ScenePublic | null>>();
const landing = /^\/scenarios\/(\d+)\/?$/.exec(window.location.pathname);
if (landing) {
  const id = Number(landing[1]);
  const started = (window as { __swScene?: { id: number; response: Promise<Response> } }).__swScene;
  const response =
    started && started.id === id
      ? started.response
      : fetch(`/api/v1/scenarios/${id}/scene`, { headers: authHeaders(), credentials: 'same-origin' });
  early.set(
    id,
    response.then((r) => (r.ok ? (r.json() as Promise<ScenePublic>) : null)).catch(() => null),
  );
}

export function sceneOptions(id: number) {
  const base = scenesReadSceneOptions({ path: { id } });
  const queryFn: typeof base.queryFn = async (ctx) => {
    const got = early.get(id);
    early.delete(id);
    const body = got ? await got : null;
    if (body) return body;
    if (!base.queryFn || typeof base.queryFn !== 'function') throw new Error('no scene query function');
    return base.queryFn(ctx);
  };
  // A payload changes only when a planner is scored again: minutes of staleness are fine,
  // and gcTime bounds memory when stepping through a long list (about 1 MB each).
  return { ...base, queryFn, staleTime: 5 * 60_000, gcTime: 60_000 };
}

/**
 * True once `key` has stayed the same for `ms`: the costly extras of a scenario (detected
 * people, the costmap, annotations) wait for it, so stepping through a list with j/k asks the
 * server for the payloads alone, and the extras of a scenario passed over are never computed.
 */
export function useSettled(key: unknown, ms: number): boolean {
  const [settled, setSettled] = useState<unknown>(undefined);
  useEffect(() => {
    const t = window.setTimeout(() => setSettled(key), ms);
    return () => window.clearTimeout(t);
  }, [key, ms]);
  return settled === key;
}

/** One scenario's scene payload, decoded; `keepPrevious` shows the last one until it loads. */
export function useScene(
  id: number,
  enabled = true,
  keepPrevious = false,
): {
  scene: DecodedScene | undefined;
  error: unknown;
  pending: boolean;
} {
  const q = useQuery({
    ...sceneOptions(id),
    enabled: enabled && id > 0,
    retry: false,
    ...(keepPrevious ? { placeholderData: keepPreviousData } : {}),
  });
  let scene: DecodedScene | undefined;
  let error: unknown = q.error;
  if (q.data) {
    try {
      scene = decodedScene(q.data);
    } catch (err) {
      error = err;
    }
  }
  return { scene, error, pending: q.isPending };
}

/** Fetch (and decode, when idle) the payloads of the scenarios j/k will open next. */
export function usePrefetchScenes(ids: (number | undefined)[]): void {
  const client = useQueryClient();
  const key = ids.filter((i): i is number => i !== undefined && i > 0).join(',');
  useEffect(() => {
    if (!key) return;
    const handle = window.setTimeout(() => void prefetch(client, key.split(',').map(Number)), 0);
    return () => window.clearTimeout(handle);
  }, [client, key]);
}

async function prefetch(client: QueryClient, ids: number[]): Promise<void> {
  for (const id of ids) {
    await client.prefetchQuery(sceneOptions(id));
    const raw = client.getQueryData<ScenePublic>(sceneOptions(id).queryKey);
    if (raw) {
      try {
        decodedScene(raw);
      } catch {
        // The page that opens it shows the error.
      }
    }
  }
}

/** The detected people: embedded in the payload, or fetched from its deferred URL. */
export function usePeople(scene: DecodedScene | undefined, enabled: boolean): PersonItem[] | null {
  const ready = scene ? readyPeople(scene.raw) : null;
  const q = useQuery({
    ...scenesReadScenePeopleOptions({ path: { id: scene?.id ?? 0 } }),
    enabled: enabled && Boolean(scene) && ready === null,
    staleTime: 5 * 60_000,
    retry: false,
  });
  return ready ?? q.data?.items ?? null;
}
