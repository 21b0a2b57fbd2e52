"""`tripfinger sweep`: maps of the stable region of blind grasping, run on Dask (issue 7).

A sweep file (TOML) names a base configuration (Table I by default) and the axes to vary;
every combination is one closed-loop run, classified by how it ends (docs/model.md §9):

    converged     |v| fell below `threshold` (1e-3) and stayed below until t_end (10 s);
                  its settling time is the first sample after which it stays below
    not_settled   the run succeeded but |v| was still above the threshold at t_end
    contact_lost, left_face, penetration_limit, nonfinite, integrator_failed,
    certificate_failed, past_rim, friction_limit
                                the simulator's statuses (finger and time recorded; the last
                                two only under checks.rim / checks.friction = "stop")
    invalid_initial, unreachable  the initial grasp is outside the model / out of reach
    invalid_config              a combination of axis values that params refuses
    error                       an unexpected exception inside the run (a bug; reported)

Runs are batched into Dask tasks (each worker process loads the compiled library once).
Each finished batch is written at once as a small Parquet part file (atomically), so an
interrupted sweep continues with `--resume`; the final table `runs.parquet` is assembled from
the parts, one row per run, ordered by run number. The sweep file format is documented in
docs/README-sweep.md.
"""
from __future__ import annotations

import argparse
import copy
import difflib
import hashlib
import itertools
import json
import math
import os
import re
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import (ConfigError, EnvironmentFailure, InitialStateError, Interrupted,
                     RunFailed, UnreachableGraspError)
from .params import DEFAULT_MODEL, schema

# ---------------------------------------------------------------------------------------------
# Defaults and names

T_END = 10.0           # s: Table I itself settles below 1e-3 only after ~5.6 s
THRESHOLD = 1e-3       # |v| threshold of "settled" (docs/model.md §9)
MAX_RUNS = 1000
HARD_MAX_RUNS = 200_000  # max_runs may be raised up to this (the points are held in memory)
STEPS_PER_SECOND = 40_000  # integrator.max_steps per simulated second (Table I needs ~4000)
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
CLASSES = ("converged", "not_settled", "contact_lost", "left_face", "penetration_limit",
           "nonfinite", "integrator_failed", "certificate_failed", "past_rim", "friction_limit",
           "interrupted", "invalid_initial", "unreachable", "invalid_config", "error")
COLOURS = {"converged": "#2ca02c", "not_settled": "#e6c229", "contact_lost": "#d62728",
           "left_face": "#ff7f0e", "penetration_limit": "#9467bd", "nonfinite": "#111111",
           "integrator_failed": "#8c564b", "certificate_failed": "#e377c2",
           "past_rim": "#bcbd22", "friction_limit": "#aec7e8",
           "interrupted": "#7f7f7f", "invalid_initial": "#c7c7c7", "unreachable": "#6f6f6f",
           "invalid_config": "#17becf", "error": "#1f77b4"}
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

    @property
    def n(self) -> int:
        return len(self.points)

    def context(self) -> dict[str, Any]:
        """What a worker needs besides the runs (plain data)."""
        return {"base_data": self.base_data, "threshold": self.threshold,
                "axes": [a.name for a in self.axes]}

    def digest(self) -> str:
        """Identifies the sweep: same digest ⇔ same runs (so --resume may continue it)."""
        from .model import load
        from . import __version__
        body = {"base": self.base_data, "overrides": self.overrides, "points": self.points,
                "threshold": self.threshold, "version": __version__,
                # the compiled libraries' build keys: generated C, integrator C, compiler, flags
                "models": sorted(load(m).library.name for m in ("three_finger", "two_finger"))}
        return hashlib.sha256(json.dumps(body, sort_keys=True, default=_json_default)
                              .encode()).hexdigest()


def _json_default(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(type(v))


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


def _known_axis_keys() -> list[str]:
    from .params import all_keys
    return list(all_keys()) + list(DERIVED)


def _target(axis: str, text: str) -> Target:
    m = _KEY.match(text.strip())
    known = _known_axis_keys()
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


def _axis(name: str, spec: Any, design: str, seed: int, max_runs: int = MAX_RUNS) -> Axis:
    """One [axes] entry: a list, a range {start, stop, num | step}, seeded uniform samples
    {low, high, samples, seed}, or (Latin hypercube) bounds {start, stop} or {low, high}."""
    targets = tuple(_target(name, t) for t in name.split(","))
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


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; expand its runs. Raises ConfigError (one line)."""
    from .params import load_toml
    path = Path(path)
    data = load_toml(path)
    sw = parse_sweep(data, name=path.stem, base_dir=path.parent)
    sw.source = str(path)
    return sw


def parse_sweep(data: dict, name: str = "sweep", base_dir: Path | None = None) -> Sweep:
    """A Sweep from sweep-file data (see the module docstring and docs/README-sweep.md)."""
    from .params import from_dict, load_toml
    unknown = sorted(set(data) - set(SWEEP_KEYS))
    if unknown:
        close = difflib.get_close_matches(unknown[0], SWEEP_KEYS, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ConfigError(f"sweep file: unknown key {unknown[0]!r}{hint} (axes go in [axes])")
    name = str(data.get("name", name))
    base = data.get("base", {})
    if isinstance(base, str):
        bpath = Path(base) if Path(base).is_absolute() else (base_dir or Path.cwd()) / base
        base = load_toml(bpath)
    elif not isinstance(base, dict):
        raise ConfigError(f"sweep file: base = {_fmt(base)}: expected a file name or a table "
                          "[base] with configuration sections")
    try:
        base_params = from_dict(base)
    except ConfigError as exc:
        raise type(exc)(f"sweep base: {exc}") from None
    design = data.get("design", "grid")
    if design not in ("grid", "lhs"):
        raise ConfigError(f"sweep file: design = {_fmt(design)}: must be \"grid\" or \"lhs\"")
    samples = None
    if design == "lhs":
        if "samples" not in data:
            raise ConfigError("sweep file: design = \"lhs\" needs samples = N (the number of "
                              "Latin-hypercube points)")
        samples = _int("sweep file: samples", data["samples"])
        _bounded("sweep file", "samples", samples, HARD_MAX_RUNS)
    elif "samples" in data:
        raise ConfigError("sweep file: samples is for design = \"lhs\"; a grid's size comes "
                          "from its axes")
    seed = _int("sweep file: seed", data.get("seed", 0), low=0)
    max_runs = _int("sweep file: max_runs", data.get("max_runs", MAX_RUNS))
    if max_runs > HARD_MAX_RUNS:
        raise ConfigError(f"sweep file: max_runs = {max_runs}: at most {HARD_MAX_RUNS} (every "
                          "run's point is held in memory); split the sweep")
    t_end = _float("sweep file: t_end", data.get("t_end", base.get("t_end", T_END)),
                   positive=True)
    threshold = _float("sweep file: threshold", data.get("threshold", THRESHOLD), positive=True)
    batch = data.get("batch_size")
    batch = None if batch is None else _int("sweep file: batch_size", batch)
    sps = _float("sweep file: steps_per_second", data.get("steps_per_second", STEPS_PER_SECOND),
                 positive=True)
    from .params import MAX_C_LONG
    from .simulate import check_sample_count
    if not sps * t_end < MAX_C_LONG:
        raise ConfigError(f"sweep file: steps_per_second x t_end = {sps * t_end:.3g} steps is "
                          f"more than a C long holds ({MAX_C_LONG})")
    try:
        check_sample_count(t_end, base_params.integrator.dt_out)
    except ConfigError as exc:
        raise ConfigError(f"sweep file: {exc}") from None
    raw_axes = data.get("axes")
    if not isinstance(raw_axes, dict) or not raw_axes:
        raise ConfigError("sweep file: no [axes] table (name at least one quantity to vary)")
    axes = [_axis(k, v, design, seed, max_runs) for k, v in _flatten_axes(raw_axes).items()]
    if design == "lhs" and not any(a.bounds is not None for a in axes):
        raise ConfigError("sweep file: design = \"lhs\" needs at least one axis given as "
                          "bounds {low, high} or {start, stop}")
    mp = data.get("map", {})
    if not isinstance(mp, dict) or set(mp) - set(MAP_KEYS):
        raise ConfigError(f"sweep file: [map] takes x and y (axis names), got {_fmt(mp)}")
    for k, v in mp.items():
        if v not in [a.name for a in axes]:
            raise ConfigError(f"sweep file: map.{k} = {_fmt(v)}: not one of the axes "
                              f"({', '.join(a.name for a in axes)})")
    n = _count(axes, design, samples)
    if n > max_runs:
        sizes = " x ".join(str(len(a.values)) for a in axes if a.values is not None)
        raise ConfigError(f"sweep file: {n} runs ({'samples ' + str(samples) + ' x ' if samples else ''}"
                          f"{sizes or '1'}) is more than max_runs = {max_runs}; raise max_runs "
                          "or shrink the axes")
    sw = Sweep(name=name, source="", base_data=base, axes=axes, design=design, samples=samples,
               seed=seed, max_runs=max_runs, t_end=t_end, threshold=threshold,
               batch_size=batch, steps_per_second=sps,
               map_axes=(mp.get("x"), mp.get("y")))
    sw.points = expand(axes, design, samples, seed)
    bases = _Bases(base, base_params)
    sw.overrides = [run_overrides(p, axes, bases, t_end, sps) for p in sw.points]
    _check_axis_values(sw, bases)
    if any(2 == bases.fingers_of(o) for o in sw.overrides):
        index_axes = [a.name for a in axes if any(_is_index_key(t) for t in a.targets)]
        if index_axes:
            sw.notes.append("two-finger runs ignore the index axes: " + ", ".join(index_axes))
    return sw


def _is_index_key(t: Target) -> bool:
    return t.key.startswith("index.") or t.key == "grasp.index" or (
        t.key == "grasp.delta_r" and t.index == (0,))


# ---------------------------------------------------------------------------------------------
# From a point of the sweep to configuration overrides

class _Bases:
    """The base configuration per finger count: its resolved values and its grasp."""

    def __init__(self, data: dict, params: Any) -> None:
        self.data = data
        self.default_fingers = params.fingers
        self._params = {params.fingers: params}
        self._values: dict[int, dict] = {}
        self._grasp: dict[int, dict] = {}

    def fingers_of(self, ov: dict) -> int:
        return int(ov.get("fingers", self.default_fingers))

    def params(self, fingers: int) -> Any:
        from .params import from_dict
        if fingers not in self._params:
            self._params[fingers] = from_dict(self.data, {"fingers": fingers})
        return self._params[fingers]

    def values(self, fingers: int) -> dict[str, Any]:
        from .params import flatten
        if fingers not in self._values:
            self._values[fingers] = flatten(self.params(fingers).to_dict())
        return self._values[fingers]

    def grasp(self, fingers: int) -> dict[str, Any]:
        """The base's grasp as grasp.* values; delta_r in (index, middle, thumb) order (the
        index entry from the three-finger base when the run has two fingers)."""
        from scipy.spatial.transform import Rotation
        from .ik import current_grasp
        if fingers not in self._grasp:
            P = self.params(fingers)
            if P.grasp is not None:
                g = P.grasp.to_dict()
                dr = {f.name: f.delta_r for f in P.grasp.fingers}
            else:
                cg = current_grasp(P)
                g = {"x": cg["x"].tolist(), "R": cg["R"].tolist(),
                     **{f: cg[f].tolist() for f in FINGERS if f in cg}}
                dr = cg["delta_r"]
            missing = [f for f in FINGERS if f not in dr]
            if missing:  # a two-finger run: the paper's other fingers from the three-finger base
                g3 = self.grasp(3)
                dr = {**{f: g3["grasp.delta_r"][FINGERS.index(f)] for f in missing}, **dr}
                g.update({f: g3[f"grasp.{f}"] for f in missing})
            g["delta_r"] = [float(dr[f]) for f in FINGERS]
            g["rotvec"] = Rotation.from_matrix(np.array(g["R"])).as_rotvec().tolist()
            self._grasp[fingers] = {f"grasp.{k}": v for k, v in g.items()}
        return self._grasp[fingers]

    def value(self, key: str, fingers: int) -> Any:
        if key.startswith("grasp."):
            return self.grasp(fingers)[key]
        vals = self.values(fingers)
        if key not in vals:  # an index key in a two-finger run
            vals = self.values(3)
        return vals[key]


def _derived_base(key: str, bases: _Bases, fingers: int) -> float:
    o = bases.params(fingers).object
    return {"scale.C": 1.0, "scale.Gamma_N": 1.0, "box.width": o.W_m + o.W_t,
            "box.depth": o.D_i + o.d,
            "fingertip.r": bases.params(fingers).hand[0].r}[key]


def _set_derived(ov: dict, key: str, v: float, bases: _Bases, fingers: int) -> None:
    names = [f.name for f in bases.params(fingers).hand]
    if key == "box.width":
        ov["object.W_m"] = ov["object.W_t"] = v / 2
    elif key == "box.depth":
        ov["object.D_i"] = ov["object.d"] = v / 2
    elif key == "fingertip.r":
        for f in names:
            ov[f"{f}.r"] = v
    else:
        what = key.split(".")[1]
        for f in names:
            if what == "Gamma_N" and fingers == 2:
                continue  # the two-finger controller has no adaptive term (nothing to scale)
            ov[f"{f}.{what}"] = (np.asarray(bases.value(f"{f}.{what}", fingers)) * v).tolist()


def run_overrides(point: dict[str, Any], axes: list[Axis], bases: _Bases, t_end: float,
                  steps_per_second: float) -> dict[str, Any]:
    """Dotted-key overrides (for params.from_dict over the base) of one run."""
    ov: dict[str, Any] = {}
    for a in axes:  # the finger count first: the other axes' base values depend on it
        for t in a.targets:
            if t.key == "fingers":
                ov["fingers"] = point[a.name]
    fingers = bases.fingers_of(ov)
    for a in axes:
        for t in a.targets:
            if t.key == "fingers":
                continue
            v = point[a.name]
            if t.key in DERIVED:
                if a.relative:
                    v = _derived_base(t.key, bases, fingers) + v
                _set_derived(ov, t.key, v, bases, fingers)
                continue
            if t.index:
                cur = np.array(ov.get(t.key, bases.value(t.key, fingers)), dtype=float)
                if len(t.index) > cur.ndim or any(
                        i >= n for i, n in zip(t.index, cur.shape)):
                    raise ConfigError(f"sweep axis {a.name!r}: {t} is out of range ({t.key} "
                                      f"has shape {list(cur.shape)})")
                cur[t.index] = (cur[t.index] + v) if a.relative else v
                ov[t.key] = cur.tolist()
            else:
                ov[t.key] = (np.asarray(bases.value(t.key, fingers)) + v).tolist() \
                    if a.relative else v
    if "grasp.rotvec" in ov:
        ov.pop("grasp.R", None)
    varied = {t.key for a in axes for t in a.targets}
    if varied & set(GEOMETRY):  # keep the base's contacts and penetrations on the new geometry
        g = bases.grasp(fingers)
        names = [f.name for f in bases.params(fingers).hand]
        for f in names:
            ov.setdefault(f"grasp.{f}", g[f"grasp.{f}"])
        if "grasp.delta_r" not in ov:
            ov["grasp.delta_r"] = [g["grasp.delta_r"][FINGERS.index(f)] for f in names]
    ov["t_end"] = t_end
    if "integrator.max_steps" not in ov and "max_steps" not in bases.data.get("integrator", {}):
        ov["integrator.max_steps"] = int(math.ceil(steps_per_second * t_end))
    return ov


def _run_data(base: dict, ov: dict) -> dict:
    """The base data with the grasp orientation the overrides replace removed."""
    data = copy.deepcopy(base)
    g = data.get("grasp")
    if isinstance(g, dict):
        if "grasp.rotvec" in ov:
            g.pop("R", None)
        if "grasp.R" in ov:
            g.pop("rotvec", None)
    return data


def _check_axis_values(sw: Sweep, bases: _Bases) -> None:
    """Each value of each axis, with the other axes at their first value, must make a valid
    configuration; a bad value is a bad sweep file (exit 2). An initial grasp that is
    invalid or out of reach is not: that run becomes a classified row."""
    from .params import from_dict
    first = {a.name: (a.values[0] if a.values is not None else a.bounds[0]) for a in sw.axes}
    for a in sw.axes:
        for v in (a.values if a.values is not None else a.bounds):
            point = {**first, a.name: v}
            try:
                ov = run_overrides(point, sw.axes, bases, sw.t_end, sw.steps_per_second)
                from_dict(_run_data(sw.base_data, ov), ov)
            except InitialStateError:
                pass
            except ConfigError as exc:
                raise ConfigError(f"sweep axis {a.name!r} = {_fmt(v)}: {exc}") from None


# ---------------------------------------------------------------------------------------------
# One run, classified (executed on the workers)

def settling_time(t: np.ndarray, speed: np.ndarray, threshold: float) -> float | None:
    """The first sample time after which |v| stays below `threshold` until the end, or None
    if |v| is at or above it at the last sample."""
    above = np.flatnonzero(~(np.asarray(speed) < threshold))
    if len(above) == 0:
        return float(t[0])
    if above[-1] == len(speed) - 1:
        return None
    return float(t[above[-1] + 1])


def _blank_row(run: int, point: dict, fingers: int) -> dict[str, Any]:
    row: dict[str, Any] = {"run": run}
    for k, v in point.items():
        row[k] = v if isinstance(v, (int, float, str)) else json.dumps(v)
    row.update({c: None for c, _ in RESULT_COLUMNS})
    row["fingers"] = fingers
    return row


# Result columns and their dtypes (the axis columns come first, in the sweep's order).
RESULT_COLUMNS = [
    ("fingers", "int64"), ("class", "string"), ("status", "string"), ("message", "string"),
    ("event_finger", "string"), ("event_time", "float64"), ("settling_time", "float64"),
    ("t_final", "float64"), ("speed_initial", "float64"), ("speed_final", "float64"),
    *[(f"xd_initial_{c}", "float64") for c in "XYZ"],
    *[(f"w_initial_{c}", "float64") for c in "XYZ"],
    *[(f"x_final_{c}", "float64") for c in "XYZ"],
    *[(f"rotvec_final_{c}", "float64") for c in "XYZ"],
    *[(f"f_{f}_final", "float64") for f in FINGERS],
    *[(f"delta_r_{f}_initial", "float64") for f in FINGERS],
    *[(f"delta_r_{f}_final", "float64") for f in FINGERS],
    ("cert_passed", "boolean"), ("cert_max_dE_dt", "float64"),
    ("cert_balance_residual", "float64"), ("cert_max_energy_increase", "float64"),
    ("cert_max_constraint_residual", "float64"), ("E0", "float64"), ("steps", "Int64"),
    ("notes", "string"),
]


def run_one(run: int, point: dict, ov: dict, ctx: dict) -> dict[str, Any]:
    """Build, simulate and classify one run; a bad initial grasp is a row, not an error."""
    from scipy.spatial.transform import Rotation
    from .params import from_dict
    from .simulate import simulate
    from .state import R_from_quat
    fingers = int(ov.get("fingers", ctx["base_data"].get("fingers", 3)))
    row = _blank_row(run, point, fingers)
    try:
        P = from_dict(_run_data(ctx["base_data"], ov), ov)
        row["notes"] = "; ".join(P.notes)
        res = simulate(P)
    except UnreachableGraspError as exc:
        row.update({"class": "unreachable", "status": "unreachable", "message": str(exc)})
        return row
    except InitialStateError as exc:
        row.update({"class": "invalid_initial", "status": "invalid_initial",
                    "message": str(exc)})
        return row
    except ConfigError as exc:
        row.update({"class": "invalid_config", "status": "invalid_config", "message": str(exc)})
        return row
    except Exception as exc:  # noqa: BLE001 - one broken run must not end a sweep of thousands
        row.update({"class": "error", "status": "error",
                    "message": f"{type(exc).__name__}: {exc}"})
        return row
    speed = res.speed
    ts = settling_time(res.t, speed, ctx["threshold"]) if len(res.t) else None
    cls = res.status if res.status != "success" else ("converged" if ts is not None
                                                      else "not_settled")
    ev = res.event or {}
    row.update({"class": cls, "status": res.status, "message": res.message,
                "event_finger": ev.get("finger"), "event_time": ev.get("t"),
                "settling_time": ts if cls == "converged" else None,
                "steps": res.stats["steps"]})
    if len(res.t):
        row.update({"t_final": float(res.t[-1]), "speed_initial": float(speed[0]),
                    "speed_final": float(speed[-1])})
        xf = res.state("object.x")[-1]
        xd0, w0 = res.state("object.xd")[0], res.state("object.w")[0]  # achieved (§9)
        rv = Rotation.from_matrix(R_from_quat(res.state("object.quat")[-1])).as_rotvec()
        for i, c in enumerate("XYZ"):
            row[f"x_final_{c}"] = float(xf[i])
            row[f"rotvec_final_{c}"] = float(rv[i])
            row[f"xd_initial_{c}"] = float(xd0[i])
            row[f"w_initial_{c}"] = float(w0[i])
        for f in res.model.fingers:
            row[f"f_{f}_final"] = float(res.output(f"f_{f}")[-1])
            row[f"delta_r_{f}_initial"] = float(res.output(f"delta_r_{f}")[0])
            row[f"delta_r_{f}_final"] = float(res.output(f"delta_r_{f}")[-1])
    c = res.certificate
    row.update({"cert_passed": bool(c.passed), "cert_max_dE_dt": c.max_dE_dt,
                "cert_balance_residual": c.balance_residual,
                "cert_max_energy_increase": c.max_energy_increase,
                "cert_max_constraint_residual": c.max_constraint_residual, "E0": c.E0})
    return row


def run_batch(batch: list[tuple[int, dict, dict]], ctx: dict) -> list[dict[str, Any]]:
    """A Dask task: several runs in one worker process (the compiled library loads once)."""
    return [run_one(i, point, ov, ctx) for i, point, ov in batch]


def frame(rows: list[dict], axes: list[str]) -> Any:
    """Rows as a DataFrame with fixed column order and dtypes (so parts concatenate)."""
    import pandas as pd
    cols = ["run"] + [a for a in axes if a != "fingers"] + [c for c, _ in RESULT_COLUMNS]
    df = pd.DataFrame([{c: r.get(c) for c in cols} for r in rows], columns=cols)
    df["run"] = df["run"].astype("int64")
    for c, dt in RESULT_COLUMNS:
        df[c] = df[c].astype(dt) if dt in ("int64", "Int64", "string", "boolean") \
            else pd.to_numeric(df[c], errors="coerce").astype("float64")
    return df


def run_serial(sw: Sweep, runs: list[int] | None = None) -> Any:
    """The sweep's runs one by one in this process (no Dask): the reference table."""
    ids = range(sw.n) if runs is None else runs
    ctx = sw.context()
    rows = [run_one(i, sw.points[i], sw.overrides[i], ctx) for i in ids]
    return frame(rows, [a.name for a in sw.axes])


# ---------------------------------------------------------------------------------------------
# Running on Dask, streaming parts to disk

MANIFEST = "sweep.json"
PARTS = "parts"
TABLE = "runs.parquet"
SUMMARY = "summary.json"
MAX_PART_BYTES = 256 << 20  # a part holds at most a batch of rows (a few kB each)


@dataclass
class Outcome:
    out: Path
    table: Any
    summary: dict
    files: list[Path]
    resumed: int = 0   # runs found done in the part files when the sweep started


def check_out(out: Path, sw: Sweep, resume: bool, overwrite: bool) -> int:
    """Refuse an output folder before anything is written; returns the number of runs done
    (with --resume). --overwrite replaces only a folder tripfinger wrote."""
    from .resultdir import check_replaceable
    from .results import check_writable, read_json
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r}: is a file, not a folder")
    if not out.exists() or not any(out.iterdir()):
        check_writable(out)
        return 0
    man = out / MANIFEST
    if resume:
        if not man.is_file():
            raise ConfigError(f"--out {str(out)!r}: no {MANIFEST} here, nothing to resume")
        old = read_json(man)
        if not isinstance(old, dict) or "digest" not in old:
            raise ConfigError(f"{str(man)!r}: not a tripfinger sweep manifest (no digest)")
        if old.get("digest") != sw.digest():
            raise ConfigError(f"--out {str(out)!r}: holds a different sweep (its runs, base or "
                              "model differ); use another --out, or --overwrite")
        return len(_done_ids(out))
    if overwrite:
        check_replaceable(out, overwrite=True)
        return 0
    raise ConfigError(f"--out {str(out)!r}: exists and is not empty; use --resume to continue "
                      "the sweep in it, --overwrite to replace it, or another --out")


def _part_files(out: Path) -> list[Path]:
    return sorted((out / PARTS).glob("part-*.parquet"))


def _read_part(path: Path, columns: list[str] | None = None) -> Any:
    """A part file as a pyarrow Table; a corrupt one is a ConfigError naming it."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    if path.stat().st_size > MAX_PART_BYTES:
        raise ConfigError(f"part file {str(path)!r}: larger than {MAX_PART_BYTES >> 20} MiB; not "
                          "one of this sweep's parts")
    try:
        return pq.read_table(path, columns=columns)
    except (OSError, ValueError, KeyError, pa.ArrowException) as exc:
        why = " ".join(str(exc).split())[:200]
        raise ConfigError(f"part file {str(path)!r}: unreadable ({why}); delete it and "
                          "--resume to run its runs again") from None


def _done_ids(out: Path) -> set[int]:
    done: set[int] = set()
    for p in _part_files(out):
        ids = _read_part(p, ["run"]).column("run").to_pylist()
        if not all(isinstance(i, int) for i in ids):
            raise ConfigError(f"part file {str(p)!r}: its run column is not integers")
        done.update(ids)
    return done


def _write_part(out: Path, df: Any) -> Path:
    from .results import atomic_write
    ids = df["run"].tolist()
    tag = hashlib.sha256(json.dumps(ids).encode()).hexdigest()[:10]
    path = out / PARTS / f"part-{min(ids):06d}-{max(ids):06d}-{tag}.parquet"
    return atomic_write(path, lambda tmp: df.to_parquet(tmp, index=False))


def assemble(out: Path, sw: Sweep) -> Any:
    """The final table from the part files: one row per run, ordered by run number."""
    import pandas as pd
    parts = [_read_part(p).to_pandas() for p in _part_files(out)]
    df = pd.concat(parts, ignore_index=True) if parts else frame([], [a.name for a in sw.axes])
    dup = df["run"][df["run"].duplicated()].tolist()
    if dup:  # cannot happen by construction; never hand back a table with doubled runs
        raise ConfigError(f"{out / PARTS}: runs {dup[:5]} appear in more than one part file")
    missing = sorted(set(range(sw.n)) - set(df["run"]))
    if missing:
        raise ConfigError(f"{out / PARTS}: runs {missing[:5]} are missing")
    extra = sorted(set(df["run"]) - set(range(sw.n)))
    if extra or list(df.columns) != list(frame([], [a.name for a in sw.axes]).columns):
        raise ConfigError(f"{out / PARTS}: part files that do not belong to this sweep (runs "
                          f"{extra[:5]} or other columns); use --overwrite")
    return df.sort_values("run", kind="stable").reset_index(drop=True)


def batches(ids: list[int], size: int) -> list[list[int]]:
    return [ids[i:i + size] for i in range(0, len(ids), size)]


def _batch_size(sw: Sweep, n_todo: int, workers: int) -> int:
    if sw.batch_size:
        return sw.batch_size
    return max(1, min(16, math.ceil(n_todo / (4 * max(1, workers)))))


def check_scheduler(address: str) -> None:
    """Refuse a malformed --scheduler address (ConfigError) before anything is written."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port
    try:
        scheme, loc = parse_address(address, strict=True)
        if scheme in ("tcp", "tls"):
            host, port = parse_host_port(loc)
            if not host or not 0 < int(port) < 65536:
                raise ValueError("host and port 1-65535 needed")
        elif scheme not in ("inproc", "ucx", "ws", "wss"):
            raise ValueError(f"unknown protocol {scheme!r}")
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"--scheduler {address!r}: not a scheduler address ({exc}); write "
                          "e.g. tcp://host:8786") from None


def _client(scheduler: str | None, workers: int | None) -> tuple[Any, Any]:
    import logging
    from distributed import Client, LocalCluster
    if scheduler:
        check_scheduler(scheduler)
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise EnvironmentFailure(f"--scheduler {scheduler!r}: cannot connect "
                                     f"({' '.join(str(exc).split())[:200]}); nothing "
                                     "written") from None
    n = workers or os.cpu_count() or 1
    # CRITICAL: a Ctrl-C reaches the workers too, and their nannies log the shutdown as errors
    # dashboard on a free port (":0"): None still means 8787, and a busy 8787 warns
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.CRITICAL)
    return Client(cluster), cluster


def run(sw: Sweep, out: str | Path, *, client: Any = None, scheduler: str | None = None,
        workers: int | None = None, resume: bool = False, overwrite: bool = False,
        progress: bool = True, maps: bool = True,
        on_part: Callable[[Any, Path], None] | None = None, figures: Any = None) -> Outcome:
    """Run the sweep on Dask (a LocalCluster of `workers` processes, an existing `client`, or
    the cluster at `scheduler`), streaming each finished batch to OUT/parts; then assemble
    OUT/runs.parquet, OUT/summary.json and the maps. `on_part(client, path)` is called after
    each part is written (tests use it to kill a worker). `figures` (a figures.FigureOutput):
    the maps' format and resolution.

    Under OUT's lock (`resultdir.locked`). A new sweep, or a resumed one, writes its parts
    into OUT itself (the parts folder is the resumable unit); --overwrite builds the new
    sweep beside OUT and renames it into place at the end, so the old one stays whole until
    the new one is complete (an interrupted overwrite keeps the old sweep)."""
    from .resultdir import building, locked
    out = Path(out)
    check_out(out, sw, resume, overwrite)  # before the lock: nothing written on bad input
    with locked(out):
        done_before = check_out(out, sw, resume, overwrite)
        replacing = overwrite and not resume and out.is_dir() and any(out.iterdir())
        if not replacing:
            return _run_in(sw, out, out, client, scheduler, workers, resume, progress, maps,
                           on_part, done_before, figures)
        try:
            with building(out) as staged:
                res = _run_in(sw, staged, out, client, scheduler, workers, False, progress,
                              maps, on_part, 0, figures)
        except Interrupted as exc:
            raise Interrupted(f"sweep interrupted; the old sweep in {out}/ is unchanged, the "
                              "new one is discarded (run it again with --overwrite)") from exc
    res.out = out
    res.files = [out / p.name for p in res.files]
    return res


def _run_in(sw: Sweep, work: Path, out: Path, client: Any, scheduler: str | None,
            workers: int | None, resume: bool, progress: bool, maps: bool,
            on_part: Callable[[Any, Path], None] | None, done_before: int,
            figures: Any) -> Outcome:
    """The sweep written into `work` (OUT itself, or its stage); `out` names it for users."""
    from tqdm import tqdm
    from distributed import as_completed
    from .model import load
    from .phases import pause_point
    from .resultdir import SWEEP_FORMAT
    from .results import atomic_write_text, versions
    done = _done_ids(work) if resume else set()
    todo = [i for i in range(sw.n) if i not in done]
    own = own_client = None
    if todo and client is None:  # connect before anything is written
        client, own = _client(scheduler, workers)
        own_client = client
    t0 = time.perf_counter()
    ctx = sw.context()
    axes = [a.name for a in sw.axes]
    bar = None
    try:
        (work / PARTS).mkdir(parents=True, exist_ok=True)
        atomic_write_text(work / MANIFEST, json.dumps({
            "format": SWEEP_FORMAT, "name": sw.name, "source": sw.source, "digest": sw.digest(),
            "runs": sw.n, "design": sw.design,
            "axes": [a.name for a in sw.axes], "base": sw.base_data, "threshold": sw.threshold,
            "t_end": sw.t_end, "points": sw.points, "overrides": sw.overrides, "notes": sw.notes,
            "versions": versions(load("three_finger").manifest)}, indent=1,
            default=_json_default))
        bar = tqdm(total=sw.n, initial=len(done), unit="run", desc=f"sweep {sw.name}",
                   file=sys.stderr, disable=not progress, dynamic_ncols=True)
        if todo:
            n_workers = max(1, len(client.scheduler_info().get("workers", {})) or 1)
            size = _batch_size(sw, len(todo), n_workers)
            digest = sw.digest()[:12]
            futures = [client.submit(run_batch, [(i, sw.points[i], sw.overrides[i]) for i in b],
                                     ctx, key=f"tripfinger-sweep-{digest}-{b[0]}-{b[-1]}",
                                     retries=RETRIES, pure=False)
                       for b in batches(todo, size)]
            for fut in as_completed(futures):
                try:
                    rows = fut.result()
                except Exception as exc:  # noqa: BLE001
                    n = len(_done_ids(work))
                    raise EnvironmentFailure(
                        f"a sweep task failed after {RETRIES} retries ({type(exc).__name__}: "
                        f"{' '.join(str(exc).split())[:300]}); {n} of {sw.n} runs are stored in "
                        f"{out / PARTS}, continue with --resume") from exc
                path = _write_part(work, frame(rows, axes))
                bar.update(len(rows))
                pause_point("sweep.part")
                if on_part is not None:
                    on_part(client, path)
    except KeyboardInterrupt:
        n = len(_done_ids(work)) if (work / PARTS).is_dir() else 0
        raise Interrupted(f"sweep interrupted; {n} of {sw.n} runs are stored in {out / PARTS}, "
                          "each part complete; continue with --resume") from None
    finally:
        if bar is not None:
            bar.close()
        _close_quietly(own_client, own)
    wall = time.perf_counter() - t0
    table = assemble(work, sw)
    files = [atomic_write_bytes_parquet(work / TABLE, table)]
    map_files = write_maps(table, sw, work, figures=figures) if maps else []
    summ = summarise(table, sw)
    summ.update({"wall_time_s": round(wall, 2), "resumed_runs": done_before,
                 "maps": [p.name for p in map_files],
                 "versions": versions(load("three_finger").manifest)})
    files.append(atomic_write_text(work / SUMMARY, json.dumps(summ, indent=1,
                                                              default=_json_default)))
    return Outcome(out=work, table=table, summary=summ, files=files + map_files,
                   resumed=done_before)


def _close_quietly(client: Any, cluster: Any) -> None:
    """Close our own client and cluster; after Ctrl-C their shutdown must not print."""
    import contextlib
    import io
    import logging
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    with contextlib.redirect_stderr(io.StringIO()):
        for thing in (client, cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:  # noqa: BLE001 - already shutting down after an error
                    pass


def atomic_write_bytes_parquet(path: Path, df: Any) -> Path:
    from .results import atomic_write
    return atomic_write(path, lambda tmp: df.to_parquet(tmp, index=False))


# ---------------------------------------------------------------------------------------------
# Summary and maps

def _paired(df: Any, axes: list[str]) -> dict[str, int] | None:
    """Points run with both two and three fingers: where each converges."""
    others = [a for a in axes if a != "fingers"]
    if set(df["fingers"].unique()) != {2, 3}:
        return None
    conv = df.assign(ok=df["class"] == "converged")
    if others:
        piv = conv.pivot_table(index=others, columns="fingers", values="ok", aggfunc="first")
    else:
        piv = conv.set_index("fingers")[["ok"]].T
    piv = piv.dropna()
    two, three = piv[2].astype(bool), piv[3].astype(bool)
    return {"points": int(len(piv)), "three_only": int((three & ~two).sum()),
            "two_only": int((two & ~three).sum()), "both": int((two & three).sum()),
            "neither": int((~two & ~three).sum())}


def summarise(df: Any, sw: Sweep) -> dict[str, Any]:
    axes = [a.name for a in sw.axes]
    by: dict[str, Any] = {}
    for f, g in df.groupby("fingers"):
        counts = {c: int(n) for c, n in g["class"].value_counts().items()}
        st = g["settling_time"].dropna()
        conv = g[g["class"] == "converged"]
        spread = None if conv.empty else {  # where the converged runs came to rest
            "x_mm": [round(1e3 * float(np.ptp(conv[f"x_final_{c}"])), 4) for c in "XYZ"],
            "rotvec_rad": [round(float(np.ptp(conv[f"rotvec_final_{c}"])), 5) for c in "XYZ"]}
        by[str(f)] = {"runs": int(len(g)), "classes": counts, "final_pose_range": spread,
                      "converged_fraction": round(counts.get("converged", 0) / len(g), 4),
                      "settling_time_s": None if st.empty else {
                          "median": float(st.median()), "min": float(st.min()),
                          "max": float(st.max())}}
    events = df[df["event_finger"].notna()].groupby(["fingers", "class", "event_finger"]).size()
    return {"sweep": sw.name, "runs": sw.n, "design": sw.design, "axes": axes,
            "t_end": sw.t_end, "threshold": sw.threshold, "by_fingers": by,
            "events": {f"{k[0]} fingers, {k[1]}, {k[2]}": int(v) for k, v in events.items()},
            "paired": _paired(df, axes), "notes": sw.notes}


def summary_text(s: dict, out: Path) -> str:
    lines = [f"sweep {s['sweep']!r}: {s['runs']} runs ({s['design']}), t_end {s['t_end']:g} s, "
             f"|v| threshold {s['threshold']:g}; {s.get('wall_time_s', 0):.1f} s"
             + (f" ({s['resumed_runs']} runs resumed from part files)"
                if s.get("resumed_runs") else "")]
    for f, b in s["by_fingers"].items():
        cl = ", ".join(f"{c} {n}" for c, n in sorted(b["classes"].items(), key=lambda x: -x[1]))
        st = b["settling_time_s"]
        lines.append(f"  {f} fingers: {b['runs']} runs, converged {100 * b['converged_fraction']:.1f}%"
                     f" ({cl})" + (f"; settling median {st['median']:.2f} s" if st else ""))
        sp = b.get("final_pose_range")
        if sp:
            lines.append("    converged runs rest within a range of "
                         + " x ".join(f"{v:.3g}" for v in sp["x_mm"]) + " mm (centre), "
                         + " x ".join(f"{v:.3g}" for v in sp["rotvec_rad"]) + " rad (rotation "
                         "vector)")
    p = s.get("paired")
    if p:
        lines.append(f"  paired points ({p['points']}): three converge and two do not "
                     f"{p['three_only']}, two and not three {p['two_only']}, both {p['both']}, "
                     f"neither {p['neither']}")
    lines += [f"  note: {n}" for n in s.get("notes", [])]
    lines.append(f"  wrote {out / TABLE}, {out / SUMMARY}"
                 + "".join(f", {out / m}" for m in s.get("maps", [])))
    return "\n".join(lines)


def _map_axes(sw: Sweep, df: Any) -> tuple[str | None, str | None]:
    cand = [a.name for a in sw.axes if a.name != "fingers" and a.scalar
            and df[a.name].nunique() > 1]
    mx, my = sw.map_axes
    rest = [c for c in cand if c not in (mx, my)]
    mx = mx or (rest.pop(0) if rest else None)
    my = my or (rest.pop(0) if rest else None)
    return mx, my


def _label(sw: Sweep, name: str) -> str:
    a = next(a for a in sw.axes if a.name == name)
    return f"{name} (offset from the base)" if a.relative else name


def _edges(v: np.ndarray) -> np.ndarray:
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def write_maps(df: Any, sw: Sweep, out: Path, max_slices: int = 8,
               figures: Any = None) -> list[Path]:
    """Maps (PNG at 150 dpi, or as `figures` says): for each slice (the other axes fixed),
    class and settling time over the two map axes, one column per finger count."""
    from .figures import FigureOutput
    figures = figures or FigureOutput()
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch
    mx, my = _map_axes(sw, df)
    if mx is None:
        return []
    if my is None:
        df = df.assign(_y=0.0)
        my_col = "_y"
    else:
        my_col = my
    others = [a.name for a in sw.axes if a.name not in (mx, my, "fingers")]
    grid = sw.design == "grid"
    slices = list(df.groupby(others, sort=False)) if (grid and others) else [((), df)]
    fingers = sorted(df["fingers"].unique())
    present = [c for c in CLASSES if c in set(df["class"])]
    cmap = ListedColormap([COLOURS[c] for c in CLASSES])
    files = []
    for k, (key, sl) in enumerate(slices[:max_slices]):
        fig = Figure(figsize=(4.2 * len(fingers) + 1.2, 7.4), layout="constrained")
        axs = fig.subplots(2, len(fingers), squeeze=False)
        st_max = float(np.nanmax(df["settling_time"].to_numpy(dtype=float))) \
            if df["settling_time"].notna().any() else 1.0
        for j, f in enumerate(fingers):
            g = sl[sl["fingers"] == f]
            cls_idx = g["class"].map({c: i for i, c in enumerate(CLASSES)}).to_numpy(float)
            st = g["settling_time"].to_numpy(dtype=float)
            for row, (vals, kw) in enumerate(((cls_idx, dict(cmap=cmap, vmin=-0.5,
                                                             vmax=len(CLASSES) - 0.5)),
                                              (st, dict(cmap="viridis", vmin=0, vmax=st_max)))):
                ax = axs[row][j]
                ax.set_facecolor("white" if row == 0 else "#d9d9d9")
                if grid:
                    xs = np.unique(g[mx].to_numpy(float))
                    ys = np.unique(g[my_col].to_numpy(float))
                    Z = np.full((len(ys), len(xs)), np.nan)
                    ix = np.searchsorted(xs, g[mx].to_numpy(float))
                    iy = np.searchsorted(ys, g[my_col].to_numpy(float))
                    Z[iy, ix] = vals
                    im = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(Z), **kw)
                else:
                    ok = ~np.isnan(vals)
                    ax.scatter(g[mx][~ok], g[my_col][~ok], s=16, c="#777777", marker="x")
                    im = ax.scatter(g[mx][ok], g[my_col][ok], c=vals[ok], s=22, **kw)
                ax.set_xlabel(_label(sw, mx))
                ax.set_ylabel(_label(sw, my) if my else "")
                n_conv = int((g["class"] == "converged").sum())
                ax.set_title(f"{f} fingers: " + (f"class ({n_conv}/{len(g)} converged)" if row == 0
                                                 else "settling time [s] (grey: not converged)"),
                             fontsize=9)
            if j == len(fingers) - 1:
                fig.colorbar(im, ax=axs[1][j], label="settling time [s]")
        fig.legend(handles=[Patch(color=COLOURS[c], label=c) for c in present],
                   loc="outside lower center", ncol=min(len(present), 6), fontsize=8)
        desc = ", ".join(f"{o} = {v:g}" if isinstance(v, float) else f"{o} = {v}"
                         for o, v in zip(others, key if isinstance(key, tuple) else (key,))) \
            if (grid and others) else ("projection of all samples" if others else "")
        fig.suptitle(f"sweep {sw.name}: |v| < {sw.threshold:g} by t_end = {sw.t_end:g} s"
                     + (f" ({desc})" if desc else ""), fontsize=10)
        name = figures.name("map" if len(slices) == 1 else f"map-{k + 1:02d}")
        files.append(figures.save(fig, out / name))
    return files


# ---------------------------------------------------------------------------------------------
# Command line

def cmd_sweep(args: argparse.Namespace) -> int:
    from .figures import from_args
    figures = from_args(args)  # a bad --dpi is refused before any run
    try:
        with np.errstate(over="raise"):
            sw = load_sweep(args.config)
    except (OverflowError, FloatingPointError) as exc:
        raise ConfigError(f"sweep file {args.config!r}: a value is so large that a derived "
                          f"quantity overflows ({exc}); give physical values") from None
    out = Path(args.out) if args.out else Path("results") / f"sweep-{sw.name}"
    if args.scheduler:
        check_scheduler(args.scheduler)
    quiet = getattr(args, "quiet", False)
    res = run(sw, out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
              overwrite=args.overwrite, progress=not quiet and sys.stderr.isatty(), figures=figures)
    if not quiet:
        print(summary_text(res.summary, out))
    errors = int((res.table["class"] == "error").sum())
    if errors:
        raise RunFailed(f"sweep {sw.name!r}: {errors} of {sw.n} runs failed with an unexpected "
                        f"error (class \"error\" in {out / TABLE}); the table is complete")
    return 0


def register(subparsers: Any) -> None:
    """Add `tripfinger sweep` to an argparse subparsers object (called by tripfinger.cli)."""
    p = subparsers.add_parser(
        "sweep", help="map the stable region: many runs on Dask, classified",
        description="Run every combination of a sweep file's axes (a grid or a Latin "
        "hypercube) on Dask, classify each run (converged with its settling time, not "
        "settled, contact lost, ...), and write runs.parquet, summary.json and maps. "
        "See docs/README-sweep.md for the sweep-file format.")
    p.add_argument("--config", required=True, metavar="SWEEP.toml", help="the sweep file")
    p.add_argument("--out", metavar="DIR", help="output folder (default results/sweep-NAME)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://host:8786 (default: a "
                   "LocalCluster over the local cores)")
    from .cli import _positive_int
    from .figures import add_arguments
    p.add_argument("--workers", type=_positive_int, metavar="N",
                   help="LocalCluster worker processes (default: the number of cores)")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted sweep in --out (finished runs are kept)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    add_arguments(p)
    # SUPPRESS: as tripfinger.cli's common options, given before or after the command
    p.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                   help="no progress bar, no summary")
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors")
    p.set_defaults(func=cmd_sweep)


def main(argv: list[str] | None = None) -> int:
    """`python -m tripfinger.sweep ...` (the same as `tripfinger sweep ...`)."""
    from .cli import main as cli_main
    return cli_main(["sweep", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
