"""How closely a fresh run must reproduce each number a source stored: the rule, declared by
the source beside the code that makes the numbers and written into its
docs/numbers/<source>.json record (`"tolerance"`), so the freshness checks of the tests read
it from there and docs/dev/ can say how close each number is guaranteed.

A source declares a `Tolerances`: a `default` rule for its numbers, an `integers` rule for
its integer numbers (counts: exact unless said otherwise), and `overrides`, an ordered
{pattern: rule} where a pattern is a key name or an fnmatch glob (`*_residual`), or several
of them separated by spaces; the first matching pattern wins over both defaults. Every rule
carries a one-line reason (`why`).
Text always agrees only exactly. The rules:

    close(rel, abs)       |fresh − stored| ≤ max(rel·|stored|, abs)
    exact()               fresh == stored
    decade(floor, bound)  the same order of magnitude: same sign and each within a factor 10
                          of the other (+ floor; both below floor, or both 0, also agree),
                          both ≤ bound
    below(bound)          only the size: both |fresh| and |stored| ≤ bound
    measured()            not reproduced: a measurement of the tool (a wall time, a load),
                          which the freshness checks skip and the docs say is one
"""
from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field
from typing import Any

from .markers import format_number

KINDS = ("close", "exact", "decade", "below", "measured")


@dataclass(frozen=True)
class Rule:
    kind: str
    why: str
    rel: float = 0.0
    abs: float = 0.0
    bound: float | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"tolerance kind {self.kind!r}: one of {', '.join(KINDS)}")
        if not self.why.strip():
            raise ValueError("a tolerance says why")
        if min(self.rel, self.abs) < 0 or (self.bound is not None and self.bound < 0):
            raise ValueError(f"negative tolerance: {self}")
        if self.kind == "below" and self.bound is None:
            raise ValueError("below(bound) needs its bound")

    @property
    def reproduced(self) -> bool:
        return self.kind != "measured"

    def agrees(self, fresh: Any, stored: Any) -> bool:
        if isinstance(fresh, str) or isinstance(stored, str):
            return fresh == stored
        if self.kind == "measured":
            raise ValueError("a measurement of the tool is not compared (see reproduced())")
        if self.kind == "exact":
            return fresh == stored
        if self.bound is not None and not (abs(fresh) <= self.bound and abs(stored) <= self.bound):
            return False
        if self.kind == "below":
            return True
        if self.kind == "close":
            return abs(fresh - stored) <= max(self.rel * abs(stored), self.abs)
        a, b = abs(fresh), abs(stored)      # decade; abs is the floor
        if a == b == 0 or (a < self.abs and b < self.abs):
            return True
        return fresh * stored > 0 and a <= 10 * b + self.abs and b <= 10 * a + self.abs

    def describe(self) -> str:
        """The rule in words and symbols, as docs/dev/ prints it."""
        def g(x: float) -> str:
            return format_number(x, ".3g")
        if self.kind == "exact":
            return "exact"
        if self.kind == "measured":
            return "not reproduced (a measurement of the tool)"
        if self.kind == "below":
            return f"only its size: ≤ {g(self.bound)}"
        if self.kind == "close":
            parts = ([f"rel {g(self.rel)}"] if self.rel else []) + (
                [f"abs {g(self.abs)}"] if self.abs else [])
            return " or ".join(parts) + (" (the larger)" if len(parts) > 1 else "") if parts \
                else "exact"
        s = "within a factor 10"
        if self.abs:
            s += f" (+{g(self.abs)})"
        if self.bound is not None:
            s += f", ≤ {g(self.bound)}"
        return s

    def to_json(self) -> dict:
        d = {"kind": self.kind}
        if self.rel:
            d["rel"] = self.rel
        if self.abs:
            d["abs"] = self.abs
        if self.bound is not None:
            d["bound"] = self.bound
        d["why"] = self.why
        return d

    @classmethod
    def from_json(cls, d: dict) -> Rule:
        return cls(d["kind"], d["why"], d.get("rel", 0.0), d.get("abs", 0.0), d.get("bound"))


def close(rel: float, why: str, abs: float = 0.0, bound: float | None = None) -> Rule:
    return Rule("close", why, rel=rel, abs=abs, bound=bound)


def exact(why: str) -> Rule:
    return Rule("exact", why)


def decade(why: str, floor: float = 0.0, bound: float | None = None) -> Rule:
    return Rule("decade", why, abs=floor, bound=bound)


def below(bound: float, why: str) -> Rule:
    return Rule("below", why, bound=bound)


def measured(why: str) -> Rule:
    return Rule("measured", why)


COUNTS_EXACT = exact("a count or an integer setting: deterministic, no rounding in it")


@dataclass(frozen=True)
class Tolerances:
    default: Rule
    overrides: dict[str, Rule] = field(default_factory=dict)
    integers: Rule = COUNTS_EXACT

    def rule(self, key: str, stored: Any) -> Rule:
        """The rule for `key`, whose stored value is `stored`."""
        pattern = self.pattern(key)
        if pattern is not None:
            return self.overrides[pattern]
        if isinstance(stored, int) and not isinstance(stored, bool):
            return self.integers
        return self.default

    def pattern(self, key: str) -> str | None:
        """The first override whose pattern (or one of its space-separated globs) matches."""
        return next((p for p in self.overrides
                     if any(fnmatch.fnmatchcase(key, g) for g in p.split())), None)

    def agrees(self, key: str, fresh: Any, stored: Any) -> bool:
        return self.rule(key, stored).agrees(fresh, stored)

    def unused_patterns(self, keys) -> list[str]:
        """Overrides that no key of `keys` reaches (dead or shadowed by an earlier pattern)."""
        reached = {self.pattern(k) for k in keys}
        return [p for p in self.overrides if p not in reached]

    def to_json(self) -> dict:
        return {"default": self.default.to_json(), "integers": self.integers.to_json(),
                "overrides": {p: r.to_json() for p, r in self.overrides.items()}}

    @classmethod
    def from_json(cls, d: dict) -> Tolerances:
        return cls(Rule.from_json(d["default"]),
                   {p: Rule.from_json(r) for p, r in d.get("overrides", {}).items()},
                   Rule.from_json(d["integers"]))


def markdown(records: dict[str, dict]) -> str:
    """Every source's stored tolerances as one markdown table (docs/dev/ shows it between
    `<!--tolerances-->` and `<!--/tolerances-->`): which numbers, the rule, why."""
    rows = ["| source | numbers | reproduced to | why |", "|---|---|---|---|"]
    for source, rec in sorted(records.items()):
        tol = Tolerances.from_json(rec["tolerance"])
        keys = rec["numbers"]
        if not keys:
            continue
        ints = any(isinstance(v, int) and not isinstance(v, bool) for v in keys.values())
        entries = [(" ".join(f"`{g}`" for g in p.split()), r) for p, r in tol.overrides.items()]
        other = "every other" if tol.overrides else "every"
        entries.append((f"{other} {'non-integer' if ints else 'number'}", tol.default))
        if ints:
            entries.append((f"{other} integer", tol.integers))
        for what, r in entries:
            why = r.why.replace("|", "\\|")
            rows.append(f"| {source} | {what} | {r.describe()} | {why} |")
    return "\n".join(rows) + "\n"
