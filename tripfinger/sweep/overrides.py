"""Per-run overrides: derived axes (box size, fingertip radius, gain scales) and grasp axes
solved by inverse kinematics."""
from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

from ..base.errors import ConfigError, InitialStateError
from ..config.ik import current_grasp
from ..config.params import flatten, from_dict
from .design import Axis, DERIVED, FINGERS, GEOMETRY, _fmt
from .spec import Sweep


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
        self._order: dict[int, list[str]] = {}

    def fingers_of(self, ov: dict) -> int:
        return int(ov.get("fingers", self.default_fingers))

    def params(self, fingers: int) -> Any:
        if fingers not in self._params:
            self._params[fingers] = from_dict(self.data, {"fingers": fingers})
        return self._params[fingers]

    def values(self, fingers: int) -> dict[str, Any]:
        if fingers not in self._values:
            self._values[fingers] = flatten(self.params(fingers).to_dict())
        return self._values[fingers]

    def grasp_order(self, fingers: int) -> list[str]:
        """The fingers of the base's grasp.delta_r list (grasp())."""
        self.grasp(fingers)
        return self._order[fingers]

    def grasp(self, fingers: int) -> dict[str, Any]:
        """The base's grasp as grasp.* values; delta_r in the order of the model's fingers, or
        for the paper's two-finger model in (index, middle, thumb) order (the index entry
        from the three-finger base)."""
        from scipy.spatial.transform import Rotation
        if fingers not in self._grasp:
            P = self.params(fingers)
            names = [f.name for f in P.hand]
            if P.grasp is not None:
                g = P.grasp.to_dict()
                dr = {f.name: f.delta_r for f in P.grasp.fingers}
            else:
                cg = current_grasp(P)
                g = {"x": cg["x"].tolist(), "R": cg["R"].tolist(),
                     **{f: cg[f].tolist() for f in names}}
                dr = cg["delta_r"]
            order = names
            missing = [f for f in FINGERS if f not in dr]
            if missing and set(names) < set(FINGERS):
                # the paper's two-finger run: its other fingers from the three-finger base
                g3 = self.grasp(3)
                dr = {**{f: g3["grasp.delta_r"][FINGERS.index(f)] for f in missing}, **dr}
                g.update({f: g3[f"grasp.{f}"] for f in missing})
                order = list(FINGERS)
            self._order[fingers] = order
            g["delta_r"] = [float(dr[f]) for f in order]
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
    return {"scale.C": 1.0, "scale.Gamma_N": 1.0, "box.width": o.block("W_m") + o.block("W_t"),
            "box.depth": o.block("D_i") + o.block("d"),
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
            if bases.params(fingers).finger(f).get(what) is None:
                continue  # no such gain (the pair controller has no adaptive term)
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
            order = bases.grasp_order(fingers)
            ov["grasp.delta_r"] = [g["grasp.delta_r"][order.index(f)] for f in names]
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
