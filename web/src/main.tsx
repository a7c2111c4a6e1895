import { QueryClient, QueryClientProvider } from '@tanstack/react-query';
import { StrictMode } from 'react';
import { createRoot } from 'react-dom/client';
import { createBrowserRouter, RouterProvider } from 'react-router';
import { App } from './App';
import { configureClient, isUnauthorized } from './lib/api';
import { onTokenChange } from './lib/auth';
import { BagTimeline } from './pages/BagTimeline';
import { JobPage, Jobs } from './pages/Jobs';
import { NotFound } from './pages/NotFound';
import { Overview } from './pages/Overview';
import { ScenarioReview } from './pages/ScenarioReview';
import { Scenarios } from './pages/Scenarios';
import { SignIn } from './pages/SignIn';
import './styles.css';

configureClient();

const queryClient = new QueryClient({
  defaultOptions: {
    queries: {
      staleTime: 10_000,
      refetchOnWindowFocus: false,
      // A 401 will not pass on retry: the shell sends the user to sign in instead.
      retry: (n, err) => !isUnauthorized(err) && n < 2,
    },
  },
});
onTokenChange(() => void queryClient.resetQueries());

// Every route is a deep link: the server answers index.html for any path outside /api/v1.
const router = createBrowserRouter([
  {
    path: '/',
    element: <App />,
    children: [
      { index: true, element: <Overview /> },
      { path: 'scenarios', element: <Scenarios /> },
      { path: 'scenarios/:id', element: <ScenarioReview /> },
      { path: 'bags/:id', element: <BagTimeline /> },
      { path: 'jobs', element: <Jobs /> },
      { path: 'jobs/:id', element: <JobPage /> },
      { path: 'sign-in', element: <SignIn /> },
      { path: '*', element: <NotFound /> },
    ],
  },
]);

const root = document.getElementById('root');
if (!root) throw new Error('index.html has no #root element');
createRoot(root).render(
  <StrictMode>
    <QueryClientProvider client={queryClient}>
      <RouterProvider router={router} />
    </QueryClientProvider>
  </StrictMode>,
);
