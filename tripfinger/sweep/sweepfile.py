"""The sweep file (TOML): reading and checking it into a `Sweep` (docs/README-sweep.md)."""
from __future__ import annotations

import difflib
from typing import Any
from pathlib import Path

from ..base.errors import ConfigError
from ..config.params import MAX_C_LONG, from_dict, load_toml
from ..run.simulate import check_sample_count
from .design import (FINGERS, HARD_MAX_RUNS, MAP_KEYS, MAX_RUNS, SPEC_KEYS, STEPS_PER_SECOND, SWEEP_KEYS,
                     THRESHOLD, T_END, Target, _axis, _bounded, _count, _flatten_axes, _float, _fmt, _int,
                     expand)
from .overrides import _Bases, _check_axis_values, run_overrides
from .spec import Sweep


def override(data: dict, sets: dict[str, Any], base_dir: Path) -> dict:
    """The sweep-file data with dotted-key overrides applied (`--set samples=20`,
    `--set axes.control.f_d.num=3`, `--set base.model.name=two_finger`): each key names a
    table path of the file; a `base` given as a file name is read first. The result is checked
    by parse_sweep like the file itself."""
    data = dict(data)
    for key, value in sets.items():
        if key.startswith("axes."):
            data["axes"] = _override_axis(data.get("axes", {}), key, value)
            continue
        parts = key.split(".")
        if parts[0] == "base" and isinstance(data.get("base"), str):
            bpath = Path(data["base"])
            data["base"] = load_toml(bpath if bpath.is_absolute() else base_dir / bpath)
        table = data
        for k in parts[:-1]:
            nxt = table.get(k, {})
            if not isinstance(nxt, dict):
                raise ConfigError(f"--set {key}: {k!r} is a value in the sweep file, not a table")
            table[k] = nxt = dict(nxt)
            table = nxt
        table[parts[-1]] = value
    return data


def _override_axis(axes: Any, key: str, value: Any) -> dict:
    """`axes.<axis>.<spec key>` (e.g. axes.object.xd0[0].num) or `axes.<axis>` (the whole
    axis, e.g. axes.control.f_d=[0.5, 1])."""
    if not isinstance(axes, dict):
        raise ConfigError(f"--set {key}: the sweep file's axes must be a table")
    flat = _flatten_axes(axes)
    name, _, last = key[len("axes."):].rpartition(".")
    if last in SPEC_KEYS and name:
        spec = flat.get(name)
        if spec is None:
            raise ConfigError(f"--set {key}: the sweep file has no axis {name!r} (axes: "
                              f"{', '.join(flat) or 'none'})")
        if not isinstance(spec, dict):
            raise ConfigError(f"--set {key}: axis {name!r} is a list of values; give the whole "
                              f"axis, e.g. --set axes.{name}=[...]")
        flat[name] = {**spec, last: value}
    else:
        flat[key[len("axes."):]] = value
    return flat


def load_sweep(path: str | Path, sets: dict[str, Any] | None = None) -> Sweep:
    """Read and check a sweep file, with dotted-key overrides `sets` (see override); expand its
    runs. Raises ConfigError (one line)."""
    path = Path(path)
    data = override(load_toml(path), sets or {}, path.parent)
    sw = parse_sweep(data, name=path.stem, base_dir=path.parent)
    sw.source = str(path)
    return sw


def parse_sweep(data: dict, name: str = "sweep", base_dir: Path | None = None) -> Sweep:
    """A Sweep from sweep-file data (see the module docstring and docs/README-sweep.md)."""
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
    axes = [_axis(k, v, design, seed, max_runs, base_params.model)
            for k, v in _flatten_axes(raw_axes).items()]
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
    sw.fingers = run_fingers(sw, bases)
    if any(2 == bases.fingers_of(o) for o in sw.overrides):
        index_axes = [a.name for a in axes if any(_is_index_key(t) for t in a.targets)]
        if index_axes:
            sw.notes.append("two-finger runs ignore the index axes: " + ", ".join(index_axes))
    return sw


def run_fingers(sw: Sweep, bases: _Bases) -> tuple[str, ...]:
    """The fingers of every model the sweep's runs use (each run's model from its overrides
    and the base), in order of first appearance: the runs table's per-finger columns."""
    out: list[str] = []
    for n in dict.fromkeys(bases.fingers_of(o) for o in sw.overrides):
        out += [f.name for f in bases.params(n).hand if f.name not in out]
    return tuple([f for f in FINGERS if f in out] + [f for f in out if f not in FINGERS])


def _is_index_key(t: Target) -> bool:
    return t.key.startswith("index.") or t.key == "grasp.index" or (
        t.key == "grasp.delta_r" and t.index == (0,))
