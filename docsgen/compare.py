"""A fresh measurement against what a source stored in docs/numbers/<source>.json: the check
the tests of each area make (the docs show the stored numbers; the code must still produce
them). Each area says how close is close enough with its own `agrees(key, fresh, stored)`."""
from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

NUMBERS = Path(__file__).resolve().parents[1] / "docs" / "numbers"

Agrees = Callable[[str, Any, Any], bool]


def record(source: str) -> dict:
    """The whole record `source` stored (numbers, figures, command, generated)."""
    return json.loads((NUMBERS / f"{source}.json").read_text(encoding="utf-8"))


def stored(source: str) -> dict:
    """The numbers `source` stored."""
    return record(source)["numbers"]


def mismatches(source: str, fresh: dict, agrees: Agrees) -> list[str]:
    """One line per number of `fresh` that `source` did not store, or stored so that
    `agrees(key, fresh value, stored value)` is false."""
    old = stored(source)
    return [f"{k}: not in {source}.json" if k not in old
            else f"{k}: measured {v!r}, {source}.json {old[k]!r}"
            for k, v in fresh.items() if k not in old or not agrees(k, v, old[k])]


def assert_matches(source: str, fresh: dict, agrees: Agrees) -> None:
    wrong = mismatches(source, fresh, agrees)
    assert not wrong, (f"fresh numbers differ from docs/numbers/{source}.json:\n"
                       + "\n".join(wrong) + f"\n(make docs, or python -m docsgen --only {source})")


def within(rel: float, abs_tol: Callable[[str], float] = lambda key: 0.0,
           residual_bound: float | None = None) -> Agrees:
    """The usual rule: text exactly; numbers within max(rel·|value|, abs_tol(key)). With
    `residual_bound`, a key naming a certificate residual (accumulated rounding: its size
    reproduces, not its digits) must instead be within a factor 10 of the stored one, both at
    most the bound."""
    def agrees(k: str, v: Any, old: Any) -> bool:
        if isinstance(v, str) or isinstance(old, str):
            return v == old
        if residual_bound is not None and "residual" in k:
            return (v <= residual_bound and old <= residual_bound
                    and v <= 10 * old + 1e-15 and old <= 10 * v + 1e-15)
        return math.isclose(v, old, rel_tol=rel, abs_tol=abs_tol(k))
    return agrees
