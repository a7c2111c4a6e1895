"""JSON-safe values: JSON has no infinity or NaN."""

from __future__ import annotations

import math
from typing import Any


def finite(value: float | None) -> float | None:
    """``value``, or None where it is not a finite number (a failed plan's Hausdorff, inf)."""
    return None if value is None or not math.isfinite(value) else float(value)


def finite_dict(values: dict[str, Any]) -> dict[str, Any]:
    """``values`` with every non-finite float replaced by None."""
    return {k: finite(v) if isinstance(v, float) else v for k, v in values.items()}
