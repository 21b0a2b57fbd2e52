"""A parsed sweep: its base configuration, axes, points and per-run overrides, and its digest."""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..base.version import __version__
from ..compiled.model import load
from .design import FINGERS, Axis


@dataclass
class Sweep:
    """An expanded sweep: the base configuration, its axes and one entry per run."""

    name: str
    source: str
    base_data: dict
    axes: list[Axis]
    design: str
    samples: int | None
    seed: int
    max_runs: int
    t_end: float
    threshold: float
    batch_size: int | None
    steps_per_second: float
    map_axes: tuple[str | None, str | None]
    points: list[dict[str, Any]] = field(default_factory=list)     # run → {axis: value}
    overrides: list[dict[str, Any]] = field(default_factory=list)  # run → dotted keys
    notes: list[str] = field(default_factory=list)
    # the fingers of the models its runs use, in order (their result columns)
    fingers: tuple[str, ...] = FINGERS
    # `sweep --analyze [--analyze-mu MU]`: grasp analysis of each run's final state
    analyze: bool = False
    analyze_mu: float | None = None

    @property
    def n(self) -> int:
        return len(self.points)

    def context(self) -> dict[str, Any]:
        """What a worker needs besides the runs (plain data)."""
        return {"base_data": self.base_data, "threshold": self.threshold,
                "axes": [a.name for a in self.axes], "analyze": self.analyze,
                "analyze_mu": self.analyze_mu}

    def digest(self) -> str:
        """Identifies the sweep: same digest ⇔ same runs (so --resume may continue it)."""
        body = {"base": self.base_data, "overrides": self.overrides, "points": self.points,
                "threshold": self.threshold, "version": __version__,
                # the compiled libraries' build keys: generated C, integrator C, compiler, flags
                "models": sorted(load(m).library.name for m in ("three_finger", "two_finger"))}
        if self.analyze:   # only then: the digests of sweeps without it stay as they were
            body["analyze"] = {"mu": self.analyze_mu}
        return hashlib.sha256(json.dumps(body, sort_keys=True, default=_json_default)
                              .encode()).hexdigest()


def _json_default(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(type(v))


MANIFEST = "sweep.json"
PARTS = "parts"
TABLE = "runs.parquet"
SUMMARY = "summary.json"
MAX_PART_BYTES = 256 << 20  # a part holds at most a batch of rows (a few kB each)
