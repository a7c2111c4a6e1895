// Performance marks the browser tests and bench/bench_dashboard.py read: 'sw:canvas-drawn' when
// a scenario's canvas is first drawn (detail.scenario says which), and the measure
// 'sw:page-to-canvas' from the page's navigation (first scenario) or from the route change
// (j/k, links) to that draw.
const started = new Map<number, number>();
let firstRoute = true;

/** A scenario page began showing scenario `id` (call on route change, before fetching). */
export function scenarioRouteStarted(id: number): void {
  // The first scenario of a page load counts from navigation start (0), so the measure
  // includes loading the page itself; later ones from the route change.
  started.set(id, firstRoute ? 0 : performance.now());
  firstRoute = false;
}

/** The canvas has drawn scenario `id` for the first time since its route started. */
export function scenarioCanvasDrawn(id: number): void {
  const start = started.get(id);
  if (start === undefined) return;
  started.delete(id);
  performance.mark('sw:canvas-drawn', { detail: { scenario: id } });
  performance.measure('sw:page-to-canvas', { start, end: performance.now(), detail: { scenario: id } });
}
