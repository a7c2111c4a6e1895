/** SYNTHETIC or REAL, as the API reports the data: on every page that shows data. */
export function DataBadge({ synthetic }: { synthetic: boolean | undefined }) {
  if (synthetic === undefined) return null;
  return synthetic ? (
    <span className="badge synthetic" data-testid="data-kind" title="generated data, not a real robot's">
      SYNTHETIC
    </span>
  ) : (
    <span className="badge real" data-testid="data-kind" title="recorded on a real robot">
      REAL
    </span>
  );
}
