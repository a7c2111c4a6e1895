import { useEffect, useRef, useState } from 'react';
import { Navigate, NavLink, Outlet, useLocation, useNavigate } from 'react-router';
import { HelpOverlay } from './components/HelpOverlay';
import { useDataset } from './lib/dataset';
import { useShortcut } from './lib/keys';
import { useSession } from './lib/session';

/** The app shell: navigation, dataset selector, who is signed in, and the "?" help. */
export function App() {
  const [help, setHelp] = useState(false);
  const navigate = useNavigate();
  const location = useLocation();
  const { session, needsSignIn } = useSession();
  const { datasets, name, select } = useDataset();
  const pendingG = useRef(false);

  useShortcut('?', () => setHelp((h) => !h));
  useShortcut('Escape', () => setHelp(false), help);
  useShortcut('g', () => {
    pendingG.current = true;
    window.setTimeout(() => (pendingG.current = false), 1000);
  });
  const goto = (path: string) => () => {
    if (!pendingG.current) return;
    pendingG.current = false;
    navigate(path + (name ? `?dataset=${encodeURIComponent(name)}` : ''));
  };
  useShortcut('o', goto('/'));
  useShortcut('s', goto('/scenarios'));
  useShortcut('j', goto('/jobs'));

  useEffect(() => {
    document.title = `Sidewalk review${name ? ` · ${name}` : ''}`;
  }, [name]);

  if (needsSignIn && location.pathname !== '/sign-in') {
    const next = encodeURIComponent(location.pathname + location.search);
    return <Navigate to={`/sign-in?next=${next}`} replace />;
  }
  const withDataset = (path: string) => (name ? `${path}?dataset=${encodeURIComponent(name)}` : path);
  return (
    <>
      <a className="skip" href="#main">
        Skip to content
      </a>
      <header className="shell">
        <nav aria-label="Main">
          <span className="brand">Sidewalk</span>
          <NavLink to={withDataset('/')} end>
            Overview
          </NavLink>
          <NavLink to={withDataset('/scenarios')}>Scenarios</NavLink>
          <NavLink to="/jobs">Jobs</NavLink>
        </nav>
        <label className="dataset-select">
          dataset
          <select
            name="dataset-selector"
            value={name ?? ''}
            onChange={(e) => select(e.target.value)}
            disabled={datasets.length === 0}
          >
            {datasets.length === 0 && <option value="">none</option>}
            {datasets.map((d) => (
              <option key={d.name} value={d.name}>
                {d.name} ({d.synthetic ? 'SYNTHETIC' : 'REAL'})
              </option>
            ))}
          </select>
        </label>
        <span className="who" data-testid="who">
          {session.authenticated ? (
            <NavLink to="/sign-in">
              {session.name} ({session.role})
            </NavLink>
          ) : (
            <NavLink to="/sign-in">Sign in</NavLink>
          )}
        </span>
        <button type="button" className="help-button" aria-label="Keyboard shortcuts" onClick={() => setHelp(true)}>
          ?
        </button>
      </header>
      <main id="main">
        <Outlet />
      </main>
      {help && <HelpOverlay onClose={() => setHelp(false)} />}
    </>
  );
}
