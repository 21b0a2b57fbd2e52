"""Checks on the output samples: the contact past its hemisphere's rim, the friction the
rolling needs above the user's limit (docs/model.md §12; the manifest's `output_checks`).

Unlike the validity functions, which the compiled integrator locates exactly, these are
compared with their bound at each output sample; a crossing's time is interpolated linearly
between the last sample inside the bound and the first one outside (so it is located to the
output grid, integrator.dt_out). `checks.<kind>` says what a crossing does: "warn" records it
and the run goes on, "stop" ends the run with the check's status, "off" ignores it.
"""
from __future__ import annotations

import math

import numpy as np

from ..base.errors import CacheError
from ..compiled.model import cache_dir
from ..config.paramtypes import CheckOptions


def crossing(t: np.ndarray, values: np.ndarray, limit: float) -> tuple[int, float] | None:
    """(index, time) of the first sample whose value exceeds `limit`, the time interpolated
    linearly from the sample before; None if no sample does (NaN is never a crossing)."""
    over = np.flatnonzero(values > limit)
    if not len(over):
        return None
    i = int(over[0])
    if i == 0:
        return 0, float(t[0])
    v0, v1 = float(values[i - 1]), float(values[i])
    s = (limit - v0) / (v1 - v0)
    return i, float(t[i - 1] + s * (t[i] - t[i - 1]))


class Monitor:
    """The first crossing of each active output check, fed chunk by chunk."""

    def __init__(self, model, options: CheckOptions) -> None:
        self.active = [c for c in model.output_checks if options.mode(c["check"]) != "off"]
        self.options = options
        self.slots = {c["name"]: model.outputs[c["output"]].offset for c in self.active}
        self.crossed: dict[str, dict] = {}
        self._last: tuple[float, np.ndarray] | None = None

    def update(self, t: np.ndarray, y: np.ndarray) -> tuple[int, dict] | None:
        """Record first crossings in the samples (t, y) (rows after those seen before).
        Returns (index into these rows, record) of the earliest crossing of a check in "stop"
        mode, else None."""
        if not len(t):
            return None
        tt, yy, shift = t, y, 0
        if self._last is not None:
            tt = np.concatenate([[self._last[0]], t])
            yy = np.vstack([self._last[1][None, :], y])
            shift = 1
        self._last = (float(t[-1]), y[-1].copy())
        stop: tuple[int, dict] | None = None
        for c in self.active:
            if c["name"] in self.crossed:
                continue
            limit = self.options.limit(c["limit"])
            hit = crossing(tt, yy[:, self.slots[c["name"]]], limit)
            if hit is None or hit[0] < shift:
                continue
            i, t_cross = hit
            mode = self.options.mode(c["check"])
            record = {"check": c["name"], "kind": c["check"], "finger": c["finger"],
                      "output": c["output"], "quantity": c["quantity"], "t": t_cross,
                      "limit": limit, "unit": c["unit"], "mode": mode,
                      "status": c["status"]}
            self.crossed[c["name"]] = record
            if mode == "stop" and (stop is None or t_cross < stop[1]["t"]):
                stop = (i - shift, record)
        return stop

    def warnings(self) -> list[dict]:
        """The crossings recorded in "warn" mode, in time order."""
        return sorted((r for r in self.crossed.values() if r["mode"] == "warn"),
                      key=lambda r: r["t"])


def _limit(record: dict) -> str:
    limit = record["limit"]
    return f"{math.degrees(limit):g}°" if record["unit"] == "rad" else f"{limit:g}"


def describe(record: dict) -> str:
    """One line for a crossing, e.g. "middle: contact past the hemisphere's rim ... at t = ..."."""
    return (f"{record['finger']}: {record['quantity']} (limit {_limit(record)}) from t = "
            f"{record['t']:.4g} s")


def explain_once(kind: str) -> bool:
    """True the first time this user is warned of a crossing of check `kind` (a marker file
    in the compile cache, "explained-<kind>", remembers it); False afterwards. Where the cache
    cannot record it, always True: the explanation is then shown each time."""
    try:
        marker = cache_dir() / f"explained-{kind}"
        if marker.exists():
            return False
        marker.touch()
    except (OSError, CacheError):
        pass
    return True


def warning_line(record: dict, explain: bool) -> str:
    """The one stderr line of a crossing in "warn" mode; with `explain`, what the check's
    settings do (said once per user: explain_once)."""
    line = describe(record)
    if explain:
        line += (f'; checks.{record["kind"]} = "stop" ends the run there, "off" silences '
                 "this (docs/model.md §12; said once)")
    return line


def over_runs(warnings: list[list[dict]]) -> list[dict]:
    """The crossings of many runs (each run's `warnings`) per check: the first record of each
    check, with `runs` (how many runs crossed it) and `t` the earliest crossing among them."""
    out: dict[str, dict] = {}
    for run in warnings:
        for w in run:
            rec = out.setdefault(w["check"], {**w, "runs": 0})
            rec["runs"] += 1
            rec["t"] = min(rec["t"], w["t"])
    return sorted(out.values(), key=lambda r: (r["kind"], r["finger"]))


def describe_over_runs(record: dict, n_runs: int, what: str) -> str:
    """One line for a check crossed in several of `n_runs` runs ("spin runs", "runs")."""
    return (f"{record['finger']}: {record['quantity']} (limit {_limit(record)}) in "
            f"{record['runs']} of {n_runs} {what}, the earliest from t = {record['t']:.4g} s")
