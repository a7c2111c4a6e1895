"""Scoring planned paths against human demonstrations.

What lives in ``server.eval``:

* :mod:`server.eval.hausdorff`: the paper's metric, the exact undirected Hausdorff
  distance between a planned path and the demonstration (numba early-break kernel), plus a
  batched, parallel variant. ``server.eval.hausdorff(a, b) -> float`` is the project's
  public entry point.
* :mod:`server.eval.compliance`: per-scenario distances turned into the paper's numbers:
  % compliant (d <= 1.0 m), % significant deviation (d > 3.0 m), median / p90, the CDF
  over thresholds, and per-tag breakdowns.
* :mod:`server.eval.trajectory_metrics`: secondary, NOT-the-paper metrics (discrete
  Fréchet, arc-length ADE/FDE, arc-length resampling) for diagnosis.

All distances are in metres; paths are (N, 2) arrays of (x, y).
"""

from server.eval.compliance import ComplianceSummary, breakdown, cdf, default_thresholds, summarise
from server.eval.hausdorff import directed_hausdorff, hausdorff, hausdorff_many
from server.eval.trajectory_metrics import (
    ade_fde,
    discrete_frechet,
    frechet_resampled,
    resample_by_arc_length,
)

__all__ = [
    "ComplianceSummary",
    "ade_fde",
    "breakdown",
    "cdf",
    "default_thresholds",
    "directed_hausdorff",
    "discrete_frechet",
    "frechet_resampled",
    "hausdorff",
    "hausdorff_many",
    "resample_by_arc_length",
    "summarise",
]
