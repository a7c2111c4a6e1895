import { useMutation } from '@tanstack/react-query';
import { useEffect, useState } from 'react';
import { scenesStartLiveViewMutation } from '../client/@tanstack/react-query.gen';
import type { CameraInfo } from '../client/types.gen';
import { ApiError, errorMessage, fetchBlob } from '../lib/api';

/**
 * A resource fetched with the tab's credentials as an object URL: an <img> or <iframe> cannot
 * send the bearer token a LAN server needs for every read.
 */
function useObjectUrl(url: string | null, type?: string): { src: string | null; error: unknown; done: boolean } {
  const [state, setState] = useState<{ url: string | null; src: string | null; error: unknown }>({
    url: null,
    src: null,
    error: null,
  });
  useEffect(() => {
    if (!url) return;
    let gone = false;
    let made: string | null = null;
    fetchBlob(url)
      .then((b) => {
        made = URL.createObjectURL(type ? new Blob([b], { type }) : b);
        if (!gone) setState({ url, src: made, error: null });
        else URL.revokeObjectURL(made);
      })
      .catch((error: unknown) => !gone && setState({ url, src: null, error }));
    return () => {
      gone = true;
      if (made) URL.revokeObjectURL(made);
    };
  }, [url, type]);
  const current = state.url === url;
  return { src: current ? state.src : null, error: current ? state.error : null, done: current };
}

/** The camera frame recorded nearest t, or a placeholder saying why there is none. */
export function CameraFrame({
  camera,
  scenarioId,
  enabled,
}: {
  camera: CameraInfo | null;
  scenarioId: number;
  enabled: boolean;
}) {
  const { src, error, done } = useObjectUrl(enabled ? (camera?.url ?? null) : null);
  let why: string | null = null;
  if (!camera) why = 'This bag has no camera topic.';
  else if (error instanceof ApiError && error.status === 404) why = `No camera frame: ${error.message}`;
  else if (error) why = `Could not load the camera frame: ${errorMessage(error)}`;
  return (
    <figure className="camera" data-testid="camera">
      {why ? (
        <div className="camera-placeholder" data-testid="camera-placeholder" role="note">
          {why}
        </div>
      ) : src ? (
        <img src={src} alt={`camera frame nearest t of scenario ${scenarioId}`} data-testid="camera-frame" />
      ) : (
        <div className="camera-placeholder" aria-busy={!done}>
          Loading the camera frame…
        </div>
      )}
      {camera && <figcaption className="muted">{camera.topics[0] ?? ''}, nearest t</figcaption>}
    </figure>
  );
}

/**
 * The 3-D tab: viser's self-contained page for the scenario in an iframe, and for an
 * experimenter the live viser server (loopback: it opens on the machine running Sidewalk).
 */
export function View3d({ scenarioId, canLive }: { scenarioId: number; canLive: boolean }) {
  const { src, error } = useObjectUrl(`/api/v1/scenarios/${scenarioId}/view3d.html`, 'text/html');
  const live = useMutation({
    ...scenesStartLiveViewMutation(),
    onSuccess: (r) => window.open(r.url, '_blank', 'noopener'),
  });
  return (
    <div className="view3d" data-testid="view3d">
      {canLive && (
        <p>
          <button
            type="button"
            data-testid="live-3d"
            disabled={live.isPending}
            onClick={() => live.mutate({ path: { id: scenarioId } })}
          >
            Live 3-D (viser, opens a new tab)
          </button>{' '}
          {live.data && (
            <a href={live.data.url} target="_blank" rel="noreferrer" data-testid="live-3d-url">
              {live.data.url}
            </a>
          )}
          {live.error && <span className="error">{errorMessage(live.error)}</span>}
        </p>
      )}
      {error ? (
        <p className="error" role="alert">
          Could not load the 3-D view: {errorMessage(error)}
        </p>
      ) : src ? (
        <iframe
          title={`3-D view of scenario ${scenarioId}`}
          src={src}
          data-testid="view3d-frame"
          className="view3d-frame"
        />
      ) : (
        <p className="muted" aria-busy="true">
          Building the 3-D view…
        </p>
      )}
    </div>
  );
}
