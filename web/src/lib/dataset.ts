import { useQuery } from '@tanstack/react-query';
import { useSearchParams } from 'react-router';
import { datasetsReadDatasetsOptions } from '../client/@tanstack/react-query.gen';
import type { DatasetPublic } from '../client/types.gen';

/** The datasets, and the one this page is about: ?dataset= in the URL, else the first. */
export function useDataset(): {
  datasets: DatasetPublic[];
  dataset: DatasetPublic | undefined;
  name: string | undefined;
  loading: boolean;
  error: unknown;
  select: (name: string) => void;
} {
  const [params, setParams] = useSearchParams();
  const q = useQuery({ ...datasetsReadDatasetsOptions(), staleTime: 30_000 });
  const datasets = q.data?.data ?? [];
  const wanted = params.get('dataset');
  const dataset = wanted ? datasets.find((d) => d.name === wanted) : datasets[0];
  const select = (name: string) => {
    const next = new URLSearchParams(params);
    next.set('dataset', name);
    setParams(next);
  };
  return {
    datasets,
    dataset,
    name: wanted ?? dataset?.name,
    loading: q.isPending,
    error: q.error,
    select,
  };
}
