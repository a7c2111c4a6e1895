import { Link, useLocation } from 'react-router';

export function NotFound() {
  const { pathname } = useLocation();
  return (
    <section>
      <h1>Not found</h1>
      <p>
        The dashboard has no page at <code>{pathname}</code>. Try the <Link to="/">overview</Link>,
        the <Link to="/scenarios">scenario list</Link> or the <Link to="/jobs">jobs</Link>; the REST
        API’s documentation is at <a href="/api/v1/docs">/api/v1/docs</a>.
      </p>
    </section>
  );
}
