"""A run's parameters as frozen, typed dataclasses, and their packing into the generated
model's parameter vector (the manifest's order).

The configuration side (defaults, TOML, `--set` overrides) is tripfinger/config/params.py, which
builds these from tripfinger/config/schema.py's keys; its `Params` adds `with_values`. Below it (ik,
state) the run's parameters are typed as `ParamValues`. Units: SI (m, kg, kg·m², s, rad, N).
"""
from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from .contact_options import ContactOptions, pack_modes
from .shapes import Polyhedron, Shape, TouchedFaces
from ..base.errors import ConfigError
from ..base.values import Mat, Vec, _fmt, _positive

@dataclass(frozen=True)
class FingerParams:
    """One finger: its run-time parameter blocks exactly as the model's manifest declares them
    (by key, e.g. `r`, `C`, `Gamma_N`, a format-1 finger's `l` and `I1`), and its initial state:
    q0 [rad], qd0 [rad/s], N_hat0 [m] (None without the adaptive law). Nothing about a
    finger's links or joints is typed here: `f.r` or `f.get("Gamma_N")` reads a block, whose
    unit and meaning the manifest gives (checked by tests/test_units.py)."""

    name: str
    blocks: dict[str, Any]
    q0: Vec
    qd0: Vec
    N_hat0: Vec | None = None

    def __post_init__(self) -> None:
        C, n, p = self.blocks.get("C"), len(self.q0), self.name
        if len(self.qd0) != n or (C is not None and len(C) != n):
            raise ConfigError(f"{p}.q0/qd0: expected {len(C) if C is not None else n} values "
                              f"for the {n}-joint {p}")

    def __getattr__(self, key: str) -> Any:
        if key.startswith("__") or key == "blocks":
            raise AttributeError(key)
        try:
            return self.blocks[key]
        except KeyError:
            raise AttributeError(f"finger {self.name!r} has no parameter block {key!r}") from None

    def get(self, key: str, default: Any = None) -> Any:
        """The block `key`, or `default` where the model has none (e.g. Gamma_N of a pair)."""
        return self.blocks.get(key, default)


@dataclass(frozen=True)
class ObjectParams:
    """The object: m [kg], I [kg m²], its initial pose and velocity: x0 [m], R0 (object→world),
    xd0 [m/s], w0 [rad/s, object frame]; and its geometry, `shape` (tripfinger/config/shapes.py:
    the box, a configured polyhedron, or only the faces the fingers touch)."""

    m: float
    I: Mat
    x0: Vec
    R0: Mat
    xd0: Vec
    w0: Vec
    shape: Shape = field(default_factory=TouchedFaces)

    def block(self, key: str) -> Any:
        """An object.* parameter block (without "object."): a field, else the shape's."""
        if key in _OBJECT_FIELDS:
            return getattr(self, key)
        try:
            return self.shape.blocks()[key]
        except KeyError:
            raise AttributeError(f"the object ({self.shape.kind}) has no parameter block "
                                 f"object.{key}") from None

    def __post_init__(self) -> None:
        R = np.array(self.R0)
        if not (np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0):
            raise ConfigError(f"object.R0 = {_fmt(self.R0)}: must be a rotation matrix "
                              "(orthonormal, det +1)")


_OBJECT_FIELDS = ("m", "I", "x0", "R0", "xd0", "w0")
METHODS = ("dop853", "dopri5")
# Default step budget: Table I needs ~1,600 DOP853 steps per simulated second; a run that
# needs 100× that is stopped as integrator_failed rather than left running for hours.
STEPS_PER_SECOND = 200_000
MAX_C_LONG = 2 ** (8 * ctypes.sizeof(ctypes.c_long) - 1) - 1   # max_steps is a C long
MAX_CONFIG_BYTES = 1 << 20   # a config or sweep file is a few kB; refuse anything over 1 MiB


@dataclass(frozen=True)
class IntegratorOptions:
    """rtol, atol (in (0, 1)), dt_out [s] between output samples, max_steps, h_max [s], and
    method: "dop853" (Dormand–Prince 8(5,3), the default: fewest evaluations, measured in
    `make bench`) or "dopri5" (Dormand–Prince 5(4))."""

    rtol: float = 1e-8
    atol: float = 1e-10
    dt_out: float = 1e-3
    max_steps: int | None = None   # None: STEPS_PER_SECOND per simulated second
    h_max: float = 1e-2
    method: str = "dop853"

    def __post_init__(self) -> None:
        for k in ("rtol", "atol"):
            x = getattr(self, k)
            if not 0 < x < 1:
                raise ConfigError(f"integrator.{k} = {x!r}: must lie in (0, 1)")
        _positive("integrator.dt_out", self.dt_out)
        _positive("integrator.h_max", self.h_max)
        if self.max_steps is not None and not 1 <= self.max_steps <= MAX_C_LONG:
            raise ConfigError(f"integrator.max_steps = {self.max_steps!r}: must be an integer "
                              f"in [1, {MAX_C_LONG}] (a C long)")
        if self.method not in METHODS:
            raise ConfigError(f"integrator.method = {self.method!r}: must be one of "
                              f"{', '.join(METHODS)}")


CHECK_MODES = ("warn", "stop", "off")
CHECK_KINDS = ("rim", "friction")   # the output checks of docs/model.md §12


@dataclass(frozen=True)
class CheckOptions:
    """What a run does when a contact passes its hemisphere's rim (`rim`) or needs more
    friction than `mu_max` (`friction`), docs/model.md §12: "warn" (the default) records the
    first crossing and says so, "stop" ends the run with status past_rim / friction_limit,
    "off" ignores it. mu_max (> 0) is the friction coefficient the surfaces can supply; None:
    no limit."""

    rim: str = "warn"
    friction: str = "warn"
    mu_max: float | None = None

    def __post_init__(self) -> None:
        for k in CHECK_KINDS:
            if getattr(self, k) not in CHECK_MODES:
                raise ConfigError(f"checks.{k} = {getattr(self, k)!r}: must be one of "
                                  f"{', '.join(CHECK_MODES)}")
        if self.mu_max is not None:
            _positive("checks.mu_max", self.mu_max)

    def mode(self, check: str) -> str:
        """The mode of a check kind ("rim", "friction"); friction without a limit is off."""
        if check == "friction" and self.mu_max is None:
            return "off"
        return getattr(self, check)

    def limit(self, name: str) -> float:
        """A check record's bound by its manifest name ("pi/2", "checks.mu_max")."""
        if name == "pi/2":
            return math.pi / 2
        if name == "checks.mu_max":
            return math.inf if self.mu_max is None else self.mu_max
        raise ConfigError(f"the model's output check bound {name!r} is unknown to this runtime")


_CHECK_KEYS = [f.name for f in fields(CheckOptions)]


# --- initial grasp by inverse kinematics (docs/model.md §9; see tripfinger/config/ik.py) --------
@dataclass(frozen=True)
class GraspFinger:
    """One finger's requested contact: coords on its face [m] (along the face's tangents, the
    manifest's finger "face"), penetration delta_r [m], the reference posture q_ref [rad] the IK
    stayed closest to, and the fingertip-centre residual [m] of the solved joint angles."""

    name: str
    coords: Vec
    delta_r: float
    q_ref: Vec
    residual: float


@dataclass(frozen=True)
class GraspParams:
    """An initial grasp: object pose x [m], R (object→world) and one GraspFinger per finger."""

    x: Vec
    R: Mat
    fingers: tuple[GraspFinger, ...]

    def to_dict(self) -> dict:
        """The [grasp] section that reproduces this grasp."""
        out: dict[str, Any] = {"x": list(self.x), "R": _plain(self.R)}
        for f in self.fingers:
            out[f.name] = list(f.coords)
        out["delta_r"] = [f.delta_r for f in self.fingers]
        return out
# --- end initial grasp -------------------------------------------------------------------------


@dataclass(frozen=True)
class ParamValues:
    """A whole run: the model, its hand, object, controller and integrator.

    `model` is a shipped model's name or a model folder. `blocks` holds the model's own
    parameter blocks, those of neither a finger nor the object, by their dotted keys exactly
    as the manifest declares them (e.g. "control.f_d", "model.alpha", "model.gravity"; their
    units and constraints are the manifest's, checked when the configuration is read):
    `block(name)` reads any block. `notes` records what the configuration implied (e.g. an
    inertia from the uniform-box formula, ignored keys).
    """

    model: str
    hand: tuple[FingerParams, ...]
    object: ObjectParams
    blocks: dict[str, Any] = field(default_factory=dict)
    t_end: float = 5.0
    integrator: IntegratorOptions = field(default_factory=IntegratorOptions)
    notes: tuple[str, ...] = ()
    checks: CheckOptions = field(default_factory=CheckOptions)  # docs/model.md §12
    grasp: GraspParams | None = None  # initial grasp: q0 then solved by IK
    contact: ContactOptions = field(default_factory=ContactOptions)  # docs/model.md §15

    def __post_init__(self) -> None:
        _positive("t_end", self.t_end)

    def block(self, name: str) -> Any:
        """The value of the manifest's parameter block `name` ("index.C", "object.m", ...)."""
        return block_value(self, name)

    @property
    def model_name(self) -> str:
        """The model reference to load (a shipped model's name or a model folder)."""
        return self.model

    @property
    def fingers(self) -> int:
        """How many fingers the hand has."""
        return len(self.hand)

    def finger(self, name: str) -> FingerParams:
        for f in self.hand:
            if f.name == name:
                return f
        raise KeyError(name)

    def to_dict(self) -> dict:
        """The configuration as nested plain data (TOML/JSON), enough to rebuild it."""
        out: dict[str, Any] = {"t_end": self.t_end}
        for f in self.hand:
            out[f.name] = {**{k: _plain(v) for k, v in f.blocks.items()}, "q0": list(f.q0),
                           "qd0": list(f.qd0)}
            if f.N_hat0 is not None:
                out[f.name]["N_hat0"] = list(f.N_hat0)
        out["object"] = {k: _plain(getattr(self.object, k)) for k in _OBJECT_FIELDS}
        out["object"].update({k: _plain(v) for k, v in self.object.shape.blocks().items()})
        if isinstance(self.object.shape, Polyhedron):  # the faces are in the object frame already
            out["object"]["com"] = [0.0, 0.0, 0.0]
        top: dict[str, dict] = {}
        for key, v in self.blocks.items():
            sec, name = key.split(".", 1)
            top.setdefault(sec, {})[name] = _plain(v)
        out["control"] = top.pop("control", {})
        out["model"] = {"name": self.model, **top.pop("model", {})}
        out.update(top)
        out["integrator"] = {k.name: getattr(self.integrator, k.name)
                             for k in fields(self.integrator)
                             if getattr(self.integrator, k.name) is not None}
        out["checks"] = {k: getattr(self.checks, k) for k in _CHECK_KEYS
                         if getattr(self.checks, k) is not None}
        if self.contact != ContactOptions():
            out["contact"] = self.contact.to_dict()
            for f in self.hand:
                out[f.name].update(self.contact.finger_dict(f.name))
        # --- initial grasp: the request, with q0 as the IK's reference posture ---
        if self.grasp is not None:
            out["grasp"] = self.grasp.to_dict()
            for g in self.grasp.fingers:
                out[g.name]["q0"] = list(g.q_ref)
        return out


def _plain(v):
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def block_value(params: ParamValues, name: str) -> Any:
    """The value of the manifest's parameter block `name` ("index.C", "object.m", ...)."""
    sec, key = name.split(".", 1)
    if sec == "object":
        return params.object.block(key)
    if name in params.blocks:
        return params.blocks[name]
    return getattr(params.finger(sec), key)


def pack(params: ParamValues, manifest: dict) -> np.ndarray:
    """The generated parameter vector, in the manifest's order."""
    layout = manifest["parameters"]["layout"]
    p = np.empty(manifest["parameters"]["size"])
    for b in layout:
        try:
            value = block_value(params, b["name"])
        except (KeyError, AttributeError):
            raise ConfigError(f"{b['name']}: the model {manifest['model']!r} needs it but the "
                              f"parameters (model {params.model!r}) have none") from None
        arr = np.asarray(value, dtype=float).ravel()
        if arr.size != b["size"]:
            raise ConfigError(f"{b['name']}: expected {b['size']} values, got {arr.size}")
        p[b["offset"]:b["offset"] + b["size"]] = arr
    if "mode_inputs" in manifest:  # a Coulomb model: every contact sticking at first
        p = np.concatenate([p, pack_modes(params.contact, manifest)])
    return p
