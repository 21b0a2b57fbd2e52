"""A fresh measurement against what a source stored in docs/numbers/<source>.json: the check
the tests of each area make (the docs show the stored numbers; the code must still produce
them). How close is close enough is the record's own: the `tolerance` its source declared
(docsgen/tolerance.py) and wrote beside the numbers."""
from __future__ import annotations

import json
from pathlib import Path
from .tolerance import Rule, Tolerances

NUMBERS = Path(__file__).resolve().parents[1] / "docs" / "numbers"


def record(source: str) -> dict:
    """The whole record `source` stored (numbers, tolerance, figures, command, generated)."""
    return json.loads((NUMBERS / f"{source}.json").read_text(encoding="utf-8"))


def stored(source: str) -> dict:
    """The numbers `source` stored."""
    return record(source)["numbers"]


def tolerances(source: str) -> Tolerances:
    """The tolerances `source` stored with its numbers."""
    return Tolerances.from_json(record(source)["tolerance"])


def rule(source: str, key: str) -> Rule:
    return tolerances(source).rule(key, stored(source)[key])


def mismatches(source: str, fresh: dict) -> list[str]:
    """One line per number of `fresh` that `source` did not store, or that disagrees with the
    stored one beyond the tolerance stored with it. Measurements of the tool (kind
    `measured`) are not compared."""
    rec = record(source)
    old, tol = rec["numbers"], Tolerances.from_json(rec["tolerance"])
    wrong = []
    for k, v in fresh.items():
        if k not in old:
            wrong.append(f"{k}: not in {source}.json")
            continue
        r = tol.rule(k, old[k])
        if r.reproduced and not r.agrees(v, old[k]):
            wrong.append(f"{k}: measured {v!r}, {source}.json {old[k]!r} "
                         f"(tolerance: {r.describe()})")
    return wrong


def assert_matches(source: str, fresh: dict) -> None:
    wrong = mismatches(source, fresh)
    assert not wrong, (f"fresh numbers differ from docs/numbers/{source}.json:\n"
                       + "\n".join(wrong) + f"\n(make docs, or python -m docsgen --only {source})")
