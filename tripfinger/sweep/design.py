"""The axes of a sweep and its design: grid, zip or Latin-hypercube points
(docs/README-sweep.md)."""
from __future__ import annotations

import difflib
import itertools
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..base.errors import ConfigError
from ..config.params import all_keys
from ..run.settling import THRESHOLD
from ..config.schema import DEFAULT_MODEL, schema
from ..run.statuses import STATUSES


# ---------------------------------------------------------------------------------------------
# Defaults and names

T_END = 10.0           # s: Table I itself settles below 1e-3 only after ~5.6 s
# THRESHOLD: |v| of "settled" (tripfinger/run/settling.py), the default of a sweep file's threshold
MAX_RUNS = 1000
HARD_MAX_RUNS = 200_000  # max_runs may be raised up to this (the points are held in memory)
# integrator.max_steps per simulated second of a sweep's run (the sweep file's
# steps_per_second): tighter than a single run's paramtypes.STEPS_PER_SECOND (200,000) so that
# a run whose step size collapses costs a sweep seconds, not minutes; Table I needs about 1,600.
STEPS_PER_SECOND = 40_000
RETRIES = 2
SWEEP_KEYS = ("name", "base", "max_runs", "design", "samples", "seed", "t_end", "threshold",
              "batch_size", "steps_per_second", "axes", "map")
MAP_KEYS = ("x", "y")
SPEC_KEYS = ("start", "stop", "num", "step", "low", "high", "samples", "seed", "values",
             "relative")
DERIVED = {
    "scale.C": "multiplies every finger's joint damping C_j (the base's)",
    "scale.Gamma_N": "multiplies every finger's adaptive gain Gamma_Nj (three fingers)",
    "box.width": "object.W_m = object.W_t = width / 2",
    "box.depth": "object.D_i = object.d = depth / 2",
    "fingertip.r": "every finger's fingertip radius r",
}
# Axes that change where the faces or fingertips are: the base's grasp (contact coordinates
# and penetrations) is kept by inverse kinematics.
GEOMETRY = ("box.width", "box.depth", "fingertip.r")
# A run's class: converged or not settled when it succeeded, else its status
# (tripfinger/run/statuses.py), or one of the endings only a sweep has (its initial state or
# configuration refused, an error).
SWEEP_ONLY = ("invalid_initial", "unreachable", "invalid_config", "error")
CLASSES = ("converged", "not_settled") + tuple(s for s in STATUSES if s != "success") + SWEEP_ONLY
COLOURS = {"converged": "#2ca02c", "not_settled": "#e6c229", "contact_lost": "#d62728",
           "left_face": "#ff7f0e", "penetration_limit": "#9467bd", "nonfinite": "#111111",
           "integrator_failed": "#8c564b", "certificate_failed": "#e377c2",
           "past_rim": "#bcbd22", "friction_limit": "#aec7e8",
           "interrupted": "#7f7f7f", "invalid_initial": "#c7c7c7", "unreachable": "#6f6f6f",
           "invalid_config": "#17becf", "error": "#1f77b4", "chattering": "#9edae5"}
# The paper's hand's fingers (its manifest): the order of grasp.delta_r and result columns.
FINGERS = schema(DEFAULT_MODEL).fingers
_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_.]*)((?:\[\d+\])*)$")


def _fmt(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


# ---------------------------------------------------------------------------------------------
# The sweep file

@dataclass(frozen=True)
class Target:
    """One key an axis sets: a parameter or grasp key, a derived key, and component indices."""

    key: str
    index: tuple[int, ...] = ()

    def __str__(self) -> str:
        return self.key + "".join(f"[{i}]" for i in self.index)


@dataclass(frozen=True)
class Axis:
    """A varied quantity: its column name, the keys it sets (several when linked with ","),
    its grid values, or (Latin hypercube) its bounds; `relative` values add to the base's."""

    name: str
    targets: tuple[Target, ...]
    values: tuple[Any, ...] | None
    bounds: tuple[float, float] | None = None
    relative: bool = False

    @property
    def scalar(self) -> bool:
        vals = self.values if self.values is not None else self.bounds
        return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals or ())


def _int(where: str, v: Any, low: int = 1) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        raise ConfigError(f"{where} = {_fmt(v)}: expected an integer >= {low}")
    return v


def _float(where: str, v: Any, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(f"{where} = {_fmt(v)}: expected a finite number")
    if positive and not v > 0:
        raise ConfigError(f"{where} = {_fmt(v)}: must be > 0")
    return float(v)


def _known_axis_keys(model: str | None = None) -> list[str]:
    """The keys an axis may set: every shipped model's, the sweep's own model's (a derived
    hand's fingers, by name) and the derived axes."""
    own = [] if model is None else [k for k in all_keys(model) if k not in all_keys()]
    return list(all_keys()) + own + list(DERIVED)


def _target(axis: str, text: str, model: str | None = None) -> Target:
    m = _KEY.match(text.strip())
    known = _known_axis_keys(model)
    if not m:
        raise ConfigError(f"sweep axis {axis!r}: {text!r} is not a key (write e.g. "
                          "\"grasp.x[0]\" or \"control.f_d\")")
    key, idx = m.group(1), tuple(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    if key not in known:
        close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ConfigError(f"sweep axis {axis!r}: unknown key {key!r}{hint}")
    if idx and key in DERIVED:
        raise ConfigError(f"sweep axis {axis!r}: {key} is a number, it has no components")
    return Target(key, idx)


def _flatten_axes(axes: dict, prefix: str = "") -> dict[str, Any]:
    """[axes] entries as {"dotted.key": spec}; unquoted dotted keys arrive nested in TOML."""
    out: dict[str, Any] = {}
    for k, v in axes.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict) and v and not (set(v) & set(SPEC_KEYS)):
            out.update(_flatten_axes(v, f"{name}."))
        else:
            out[name] = v
    return out


def _axis(name: str, spec: Any, design: str, seed: int, max_runs: int = MAX_RUNS,
          model: str | None = None) -> Axis:
    """One [axes] entry: a list, a range {start, stop, num | step}, seeded uniform samples
    {low, high, samples, seed}, or (Latin hypercube) bounds {start, stop} or {low, high}.
    `model` is the base's model (its keys are known too)."""
    targets = tuple(_target(name, t, model) for t in name.split(","))
    where = f"sweep axis {name!r}"
    relative = False
    if isinstance(spec, dict):
        unknown = sorted(set(spec) - set(SPEC_KEYS))
        if unknown:
            close = difflib.get_close_matches(unknown[0], SPEC_KEYS, n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(f"{where}: unknown option {unknown[0]!r}{hint} (allowed: "
                              f"{', '.join(SPEC_KEYS)})")
        relative = spec.get("relative", False)
        if not isinstance(relative, bool):
            raise ConfigError(f"{where}: relative = {_fmt(relative)}: expected true or false")
        if "values" in spec:
            spec = spec["values"]
    if isinstance(spec, list):
        if not spec:
            raise ConfigError(f"{where}: no values (empty list)")
        return Axis(name, targets, tuple(spec), relative=relative)
    if not isinstance(spec, dict):
        raise ConfigError(f"{where} = {_fmt(spec)}: expected a list of values, a range "
                          "{start, stop, num} or samples {low, high, samples, seed}")
    lo_key, hi_key = ("start", "stop") if "start" in spec or "stop" in spec else ("low", "high")
    if lo_key not in spec or hi_key not in spec:
        raise ConfigError(f"{where}: give both {lo_key} and {hi_key}")
    lo, hi = _float(f"{where}: {lo_key}", spec[lo_key]), _float(f"{where}: {hi_key}", spec[hi_key])
    if design == "lhs" and not ({"num", "step", "samples"} & set(spec)):
        if not hi > lo:
            raise ConfigError(f"{where}: empty interval [{lo:g}, {hi:g}] ({hi_key} must be > "
                              f"{lo_key})")
        return Axis(name, targets, None, bounds=(lo, hi), relative=relative)
    if lo_key == "start":
        if "num" in spec:
            num = _int(f"{where}: num", spec["num"], low=0)
            if num == 0:
                raise ConfigError(f"{where}: no values (num = 0)")
            _bounded(where, "num", num, max_runs)
            vals = np.linspace(lo, hi, num) if num > 1 else np.array([lo])
        elif "step" in spec:
            step = _float(f"{where}: step", spec["step"], positive=True)
            if hi < lo:
                raise ConfigError(f"{where}: no values (stop {hi:g} < start {lo:g})")
            count = (hi - lo) / step * (1 + 1e-12)
            _bounded(where, "(stop - start) / step", count + 1 if math.isfinite(count)
                     else math.inf, max_runs)
            vals = lo + step * np.arange(int(math.floor(count)) + 1)
        else:
            raise ConfigError(f"{where}: a range needs num or step (or design = \"lhs\")")
    else:
        n = _int(f"{where}: samples", spec.get("samples", 0), low=0)
        if n == 0:
            raise ConfigError(f"{where}: no values (samples = 0)")
        _bounded(where, "samples", n, max_runs)
        s = _int(f"{where}: seed", spec.get("seed", seed), low=0)
        vals = np.random.default_rng(s).uniform(lo, hi, n)
    return Axis(name, targets, tuple(float(v) for v in vals), relative=relative)


def _bounded(where: str, what: str, n: float, max_runs: int) -> None:
    """Refuse an axis longer than max_runs before its values are made."""
    if n > max_runs:
        raise ConfigError(f"{where}: {what} = {n:.6g} values, more than max_runs = {max_runs}; "
                          "shrink the axis or raise max_runs")


def _lhs(n: int, d: int, seed: int) -> np.ndarray:
    from scipy.stats import qmc
    try:
        sampler = qmc.LatinHypercube(d=d, rng=seed)
    except TypeError:  # scipy < 1.15
        sampler = qmc.LatinHypercube(d=d, seed=seed)
    return sampler.random(n)


def expand(axes: list[Axis], design: str, samples: int | None, seed: int) -> list[dict]:
    """The runs: a grid (the last axis varies fastest) or Latin-hypercube samples of the
    bounded axes, each crossed with every combination of the listed axes."""
    listed = [a for a in axes if a.values is not None]
    combos = list(itertools.product(*(a.values for a in listed)))
    if design == "grid":
        return [dict(zip((a.name for a in listed), c)) for c in combos]
    dims = [a for a in axes if a.bounds is not None]
    u = _lhs(samples or 0, len(dims), seed) if dims else np.zeros((samples or 0, 0))
    runs = []
    for row in u:
        sample = {a.name: float(a.bounds[0] + x * (a.bounds[1] - a.bounds[0]))
                  for a, x in zip(dims, row)}
        for c in combos:
            point = {**sample, **dict(zip((a.name for a in listed), c))}
            runs.append({a.name: point[a.name] for a in axes})
    return runs


def _count(axes: list[Axis], design: str, samples: int | None) -> int:
    n = math.prod(len(a.values) for a in axes if a.values is not None)
    return n * (samples or 0) if design == "lhs" else n
