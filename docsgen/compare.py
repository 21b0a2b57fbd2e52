"""A fresh measurement against what a source stored in docs/numbers/<source>.json: the check
the tests of each area make (the docs show the stored numbers; the code must still produce
them)."""
from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

NUMBERS = Path(__file__).resolve().parents[1] / "docs" / "numbers"


def stored(source: str) -> dict:
    """The numbers `source` stored."""
    return json.loads((NUMBERS / f"{source}.json").read_text(encoding="utf-8"))["numbers"]


def mismatches(source: str, fresh: dict, rel: float,
               abs_tol: Callable[[str], float] = lambda key: 0.0,
               residual_bound: float | None = None) -> list[str]:
    """One line per number of `fresh` that `source` did not store or stored differently:
    text exactly; numbers within max(rel·|value|, abs_tol(key)). With `residual_bound`, a key
    naming a certificate residual (accumulated rounding: its size reproduces, not its digits)
    must instead be within a factor 10 of the stored one, both at most the bound."""
    old = stored(source)
    wrong = []
    for k, v in fresh.items():
        if k not in old:
            wrong.append(f"{k}: not in {source}.json (python -m docsgen --only {source})")
        elif isinstance(v, str) or isinstance(old[k], str):
            if v != old[k]:
                wrong.append(f"{k}: {v!r}, stored {old[k]!r}")
        elif residual_bound is not None and "residual" in k:
            if not (v <= residual_bound and old[k] <= residual_bound
                    and v <= 10 * old[k] + 1e-15 and old[k] <= 10 * v + 1e-15):
                wrong.append(f"{k}: {v:.3g}, stored {old[k]:.3g}")
        elif not math.isclose(v, old[k], rel_tol=rel, abs_tol=abs_tol(k)):
            wrong.append(f"{k}: {v!r}, stored {old[k]!r}")
    return wrong
