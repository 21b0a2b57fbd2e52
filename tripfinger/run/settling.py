"""What "settled" means (docs/model.md §9): |v| below a threshold from some sample on.

|v| never reaches zero (Table I keeps a creep of about 3e-5), so a run has settled when its
speed stays below a threshold well above that (1e-3 by default) until the end of the run.
"""
from __future__ import annotations

import numpy as np

THRESHOLD = 1e-3   # |v| of "settled" (|v| mixes rad/s and m/s, docs/model.md §9)


def settling_time(t: np.ndarray, speed: np.ndarray, threshold: float = THRESHOLD) -> float | None:
    """The first sample time after which |v| stays below `threshold` until the end, or None
    if |v| is at or above it (or not a number) at the last sample."""
    above = np.flatnonzero(~(np.asarray(speed) < threshold))
    if len(above) == 0:
        return float(t[0])
    if above[-1] == len(speed) - 1:
        return None
    return float(t[above[-1] + 1])
