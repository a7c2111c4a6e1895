import { client } from '../client/client.gen';
import { authHeaders, getToken } from './auth';

/** The API's one error shape: {"error": {"code", "message", "detail"}}. */
export interface ApiErrorBody {
  error: { code: string; message: string; detail?: unknown };
}

export class ApiError extends Error {
  constructor(
    readonly status: number,
    readonly code: string,
    message: string,
    readonly detail?: unknown,
  ) {
    super(message);
  }
}

function isErrorBody(v: unknown): v is ApiErrorBody {
  if (typeof v !== 'object' || v === null || !('error' in v)) return false;
  const e = (v as { error: unknown }).error;
  return typeof e === 'object' && e !== null && 'message' in e && 'code' in e;
}

/** A readable message for anything a request can throw. */
export function errorMessage(err: unknown): string {
  if (err instanceof ApiError) return `${err.message} (${err.status} ${err.code})`;
  if (isErrorBody(err)) return `${err.error.message} (${err.error.code})`;
  if (err instanceof Error) return err.message;
  return String(err);
}

export function isUnauthorized(err: unknown): boolean {
  return (
    (err instanceof ApiError && err.status === 401) ||
    (isErrorBody(err) && err.error.code === 'unauthorized')
  );
}

/** Point the generated client at this origin, with the tab's token (when there is one). */
export function configureClient(): void {
  client.setConfig({
    baseUrl: '',
    credentials: 'same-origin',
    auth: () => getToken() ?? undefined,
    throwOnError: true,
  });
}

/** GET a non-JSON resource (CSV, PNG) with the tab's credentials, as a Blob. */
export async function fetchBlob(url: string): Promise<Blob> {
  const r = await fetch(url, { headers: authHeaders(), credentials: 'same-origin' });
  if (!r.ok) {
    const body: unknown = await r.json().catch(() => null);
    if (isErrorBody(body)) throw new ApiError(r.status, body.error.code, body.error.message);
    throw new ApiError(r.status, 'error', `${url}: HTTP ${r.status}`);
  }
  return r.blob();
}

/** Save a Blob as a file (a CSV export). */
export function download(blob: Blob, fileName: string): void {
  const url = URL.createObjectURL(blob);
  const a = document.createElement('a');
  a.href = url;
  a.download = fileName;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

export interface SseEvent {
  event: string;
  data: string;
}

/**
 * Server-Sent Events over fetch, not EventSource: EventSource cannot send an Authorization
 * header, and a LAN server needs one for every read. Calls onEvent per event until the
 * stream ends or `signal` aborts.
 */
export async function streamEvents(
  url: string,
  onEvent: (e: SseEvent) => void,
  signal: AbortSignal,
): Promise<void> {
  const r = await fetch(url, {
    headers: { Accept: 'text/event-stream', ...authHeaders() },
    credentials: 'same-origin',
    signal,
  });
  if (!r.ok || !r.body) throw new ApiError(r.status, 'error', `${url}: HTTP ${r.status}`);
  const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
  let buf = '';
  for (;;) {
    const { value, done } = await reader.read();
    if (done) return;
    buf += value.replace(/\r\n/g, '\n');
    let cut: number;
    while ((cut = buf.indexOf('\n\n')) >= 0) {
      const block = buf.slice(0, cut);
      buf = buf.slice(cut + 2);
      let event = 'message';
      const data: string[] = [];
      for (const line of block.split('\n')) {
        if (line.startsWith('event:')) event = line.slice(6).trim();
        else if (line.startsWith('data:')) data.push(line.slice(5).trimStart());
      }
      if (data.length) onEvent({ event, data: data.join('\n') });
    }
  }
}
