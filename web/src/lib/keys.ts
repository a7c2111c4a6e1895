import { useLayoutEffect, useRef } from 'react';

/** Whether a key event is typing into a field (shortcuts stay out of its way). */
function typing(e: KeyboardEvent): boolean {
  const t = e.target;
  if (!(t instanceof HTMLElement)) return false;
  return t.isContentEditable || ['INPUT', 'TEXTAREA', 'SELECT'].includes(t.tagName);
}

/** Calls `handler` on each press of `key` (e.key) outside text fields, while mounted. */
export function useShortcut(key: string, handler: () => void, enabled = true): void {
  const ref = useRef(handler);
  ref.current = handler;
  // Before paint: once a page shows what a key acts on, the key already works.
  useLayoutEffect(() => {
    if (!enabled) return;
    const onKey = (e: KeyboardEvent) => {
      if (e.key !== key || e.ctrlKey || e.metaKey || e.altKey || typing(e)) return;
      e.preventDefault();
      ref.current();
    };
    window.addEventListener('keydown', onKey);
    return () => window.removeEventListener('keydown', onKey);
  }, [key, enabled]);
}

/** The keyboard shortcuts, as the help overlay lists them. */
export const SHORTCUTS: readonly { keys: string; what: string }[] = [
  { keys: '?', what: 'show or hide this help' },
  { keys: 'g o', what: 'go to the overview' },
  { keys: 'g s', what: 'go to the scenario list (failure queue)' },
  { keys: 'g j', what: 'go to the jobs' },
  { keys: 'j / k', what: 'next / previous scenario of the sample (scenario list)' },
  { keys: 'Enter', what: 'open the sample’s current scenario (scenario list)' },
  { keys: 'j, k', what: 'next / previous scenario of the list it was opened from (scenario page)' },
  { keys: '1 … 9', what: 'show or hide the n-th planner’s path (scenario page)' },
  { keys: '0', what: 'fit the bird’s-eye view (scenario page)' },
  { keys: 'a', what: 'annotate the scenario (scenario page, experimenter)' },
  { keys: 'Esc', what: 'close this help' },
];
