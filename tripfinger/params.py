"""Parameters and initial state as frozen, typed dataclasses (Table I by default).

The model's manifest is the schema: its fingers, and every parameter block with shape, unit
and constraint. Defaults come from the model folder's `table1.toml` (the hand file's values);
a user's TOML or `--set KEY=VALUE` overrides any subset with dotted keys (`object.m`,
`index.C`, `integrator.rtol`, `t_end`, `model.name`). `model.name` selects the model (a
shipped model's name or a folder `tripfinger derive` wrote); `fingers = 2|3` is an alias of
`model.name = "two_finger"|"three_finger"`. Values are checked against the manifest's
constraints; every error names the key, the value and what is allowed. Matrices may be given
in full or, where diagonal, as their diagonal. Units: SI throughout (m, kg, kg·m², s, rad, N).
"""
from __future__ import annotations

import ctypes
import difflib
import functools
import math
import os
import stat
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError
from .model import MODELS, model_dir, read_manifest

Vec = tuple[float, ...]
Mat = tuple[tuple[float, ...], ...]
# `fingers = n` in a configuration: an alias of the shipped model with n fingers.
FINGERS_ALIAS = {3: "three_finger", 2: "two_finger"}
DEFAULT_MODEL = "three_finger"


def _fmt(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 80 else s[:77] + "..."


def _number(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
        raise ConfigError(f"{key} = {_fmt(v)}: expected a number")
    x = float(v)
    if not math.isfinite(x):
        raise ConfigError(f"{key} = {_fmt(v)}: must be a finite number")
    return x


def _vector(key: str, v: Any, n: int) -> Vec:
    if not isinstance(v, (list, tuple, np.ndarray)):
        raise ConfigError(f"{key} = {_fmt(v)}: expected a list of {n} numbers")
    if len(v) != n:
        raise ConfigError(f"{key} = {_fmt(v)}: expected {n} numbers, got {len(v)}")
    return tuple(_number(f"{key}[{i}]", x) for i, x in enumerate(v))


def _matrix(key: str, v: Any, n: int) -> Mat:
    """An n×n matrix, given in full or as its diagonal."""
    if isinstance(v, (list, tuple, np.ndarray)) and len(v) == n and all(
            not isinstance(x, (list, tuple, np.ndarray)) for x in v):
        d = _vector(key, v, n)
        return tuple(tuple(d[i] if i == j else 0.0 for j in range(n)) for i in range(n))
    if not isinstance(v, (list, tuple, np.ndarray)) or len(v) != n:
        raise ConfigError(f"{key} = {_fmt(v)}: expected a {n}x{n} matrix or its {n} diagonal "
                          "entries")
    return tuple(_vector(f"{key}[{i}]", row, n) for i, row in enumerate(v))


def _positive(key: str, x: float) -> float:
    if not x > 0:
        raise ConfigError(f"{key} = {x!r}: must be > 0")
    return x


def _nonnegative(key: str, x: float) -> float:
    if not x >= 0:
        raise ConfigError(f"{key} = {x!r}: must be >= 0 (zero switches it off)")
    return x


def _symmetric(key: str, M: Mat) -> np.ndarray:
    A = np.array(M)
    if not np.allclose(A, A.T, rtol=1e-12, atol=1e-15 * max(1.0, np.abs(A).max())):
        raise ConfigError(f"{key} = {_fmt(M)}: must be symmetric")
    return A


def _spd(key: str, M: Mat, semi: bool = False) -> None:
    A = _symmetric(key, M)
    ev = np.linalg.eigvalsh(A)
    scale = max(np.abs(ev).max(), 1e-300)
    if semi and ev.min() < -1e-12 * scale:
        raise ConfigError(f"{key} = {_fmt(M)}: must be positive semi-definite (smallest "
                          f"eigenvalue {ev.min():.3g})")
    if not semi and not ev.min() > 0:
        raise ConfigError(f"{key} = {_fmt(M)}: must be positive definite (smallest "
                          f"eigenvalue {ev.min():.3g})")


def _inertia(key: str, M: Mat) -> None:
    _spd(key, M)
    a, b, c = np.sort(np.linalg.eigvalsh(np.array(M)))
    if a + b < c * (1 - 1e-9):
        raise ConfigError(f"{key} = {_fmt(M)}: principal moments {a:.3g}, {b:.3g}, {c:.3g} break "
                          "the triangle inequality (no rigid body has them)")


@dataclass(frozen=True)
class FingerParams:
    """One finger: Table I's links, fingertip and gains, and its initial state.

    root [m], l (link lengths) [m], lg (mass-centre distances) [m], m [kg],
    I1..I3 (centroidal, link frame) [kg m²], r [m], k [N/m²], xi [N s/m³], eta [N s/m]
    (ξ_j = xi·π(2rΔr − Δr²), η_j = eta·π(2rΔr − Δr²)), C [N m s/rad], Gamma_N [N/m],
    q0 [rad], qd0 [rad/s], N_hat0 [m] (the manifest's units, checked by tests/test_units.py).
    Gamma_N and N_hat0 are None for a model without the adaptive law (pair).
    """

    name: str
    root: Vec
    l: Vec
    lg: Vec
    m: Vec
    I1: Mat
    I2: Mat
    I3: Mat
    r: float
    k: float
    xi: float
    eta: float
    C: Mat
    Gamma_N: Mat | None   # None: the model has no adaptive law (pair controller)
    q0: Vec
    qd0: Vec
    N_hat0: Vec | None
    # The finger's face on a polyhedral object (tripfinger/polyhedron.py), object frame at the
    # centre of mass: outward unit normal, tangents, plane offset [m] and the polygon's edge
    # half-planes face_a u + face_b v <= face_c [m]. None on the box models.
    face_normal: Vec | None = None
    face_u: Vec | None = None
    face_v: Vec | None = None
    face_offset: float | None = None
    face_a: Vec | None = None
    face_b: Vec | None = None
    face_c: Vec | None = None

    def __post_init__(self) -> None:
        n, p = len(self.C), self.name
        if len(self.q0) != n or len(self.qd0) != n:
            raise ConfigError(f"{p}.q0/qd0: expected {n} values for the {n}-joint {p}")


@dataclass(frozen=True)
class ObjectParams:
    """The object: m [kg], I [kg m²], its initial pose and velocity: x0 [m], R0 (object→world),
    xd0 [m/s], w0 [rad/s, object frame]; and the box's D_i, d, W_m, W_t (centre-to-face
    distances) [m], h [m] (None on a polyhedral model, whose faces are its fingers' face_*
    parameters, tripfinger/polyhedron.py)."""

    m: float
    I: Mat
    x0: Vec
    R0: Mat
    xd0: Vec
    w0: Vec
    D_i: float | None = None
    d: float | None = None
    W_m: float | None = None
    W_t: float | None = None
    h: float | None = None

    def __post_init__(self) -> None:
        R = np.array(self.R0)
        if not (np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0):
            raise ConfigError(f"object.R0 = {_fmt(self.R0)}: must be a rotation matrix "
                              "(orthonormal, det +1)")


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
        for k in ("rim", "friction"):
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


# --- initial grasp by inverse kinematics (issue 7, docs/model.md §9; see tripfinger/ik.py) --------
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
class Params:
    """A whole run: the model, its hand, object, controller and integrator.

    `model` is a shipped model's name or a model folder; f_d [N] (>= 0; zero turns the
    controller's grasp off), alpha [1/s] (constraint drift damping), gravity [m/s²]. `notes`
    records what the configuration implied (e.g. an inertia from the uniform-box formula,
    ignored keys).
    """

    model: str
    hand: tuple[FingerParams, ...]
    object: ObjectParams
    f_d: float = 1.0
    alpha: float = 100.0
    gravity: Vec = (0.0, 0.0, 0.0)
    t_end: float = 5.0
    integrator: IntegratorOptions = field(default_factory=IntegratorOptions)
    notes: tuple[str, ...] = ()
    checks: CheckOptions = field(default_factory=CheckOptions)  # docs/model.md §12
    grasp: GraspParams | None = None  # initial grasp (issue 7): q0 then solved by IK

    def __post_init__(self) -> None:
        _nonnegative("control.f_d", self.f_d)
        _nonnegative("model.alpha", self.alpha)
        _positive("t_end", self.t_end)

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
            out[f.name] = {k.name: _plain(getattr(f, k.name)) for k in fields(f)
                           if k.name != "name" and getattr(f, k.name) is not None}
        out["object"] = {k.name: _plain(getattr(self.object, k.name)) for k in fields(self.object)
                         if getattr(self.object, k.name) is not None}
        out["control"] = {"f_d": self.f_d}
        out["model"] = {"name": self.model, "alpha": self.alpha, "gravity": list(self.gravity)}
        out["integrator"] = {k.name: getattr(self.integrator, k.name)
                             for k in fields(self.integrator)
                             if getattr(self.integrator, k.name) is not None}
        out["checks"] = {k: getattr(self.checks, k) for k in _CHECK_KEYS
                         if getattr(self.checks, k) is not None}
        # --- initial grasp (issue 7): the request, with q0 as the IK's reference posture ---
        if self.grasp is not None:
            out["grasp"] = self.grasp.to_dict()
            for g in self.grasp.fingers:
                out[g.name]["q0"] = list(g.q_ref)
        return out

    def with_values(self, **overrides: Any) -> "Params":
        """A copy with dotted-key overrides, e.g. with_values(**{"object.m": 0.06})."""
        return from_dict(self.to_dict(), overrides)


def _plain(v):
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


# ---------------------------------------------------------------------------------------------
# From configuration data: the model's manifest is the schema

FINGER_KEYS = [f.name for f in fields(FingerParams) if f.name != "name"]
_INTEGRATOR_KEYS = [f.name for f in fields(IntegratorOptions)]
# Keys of the configuration that are not parameter blocks of the generated model.
INITIAL_KEYS = {"finger": ["q0", "qd0"], "object": ["x0", "R0", "xd0", "w0"]}
TOP_LEVEL = ["fingers", "t_end"]
GRASP_POSE_KEYS = ["x", "R", "rotvec", "delta_r"]


@dataclass(frozen=True)
class Schema:
    """One model's configuration keys, from its manifest: fingers, parameter blocks, state."""

    ref: str
    folder: Path
    manifest: dict
    fingers: tuple[str, ...]
    dof: dict[str, int]
    adaptive: bool
    sections: dict[str, list[str]]

    @property
    def keys(self) -> list[str]:
        return TOP_LEVEL + [f"{s}.{k}" for s, ks in self.sections.items() for k in ks]

    def defaults(self) -> dict:
        """The model's default configuration (table1.toml of its folder)."""
        return tomllib.loads((self.folder / "table1.toml").read_text())


@functools.lru_cache(maxsize=None)
def schema(ref: str = DEFAULT_MODEL) -> Schema:
    """The configuration schema of model `ref` (read from its manifest, nothing compiled)."""
    try:
        folder = model_dir(ref)
        m = read_manifest(folder)
    except ConfigError as exc:  # unknown model, bad model folder (exit 2)
        raise ConfigError(f"model.name = {ref!r}: {exc}") from None
    fingers = tuple(f["name"] for f in m["fingers"])
    state = {e["name"] for e in m["state"]["layout"]}
    adaptive = m["controller"] == "tahara"
    sections: dict[str, list[str]] = {f: [] for f in fingers}
    sections.update(object=[], control=[], model=["name"])
    for b in m["parameters"]["layout"]:
        sec, key = b["name"].split(".", 1)
        sections[sec].append(key)
    for f in fingers:
        sections[f] += INITIAL_KEYS["finger"] + (["N_hat0"] if f"{f}.N_hat" in state else [])
    sections["object"] += INITIAL_KEYS["object"]
    if m.get("object") == "polyhedron":
        from .polyhedron import KEYS
        sections["object"] += KEYS
    sections["integrator"] = list(_INTEGRATOR_KEYS)
    sections["checks"] = list(_CHECK_KEYS)
    # --- initial grasp (issue 7): [grasp] keys, resolved by ik.resolve_grasp ---------------
    sections["grasp"] = GRASP_POSE_KEYS[:3] + list(fingers) + GRASP_POSE_KEYS[3:]
    return Schema(ref=str(ref), folder=folder, manifest=m, fingers=fingers,
                  dof={f["name"]: f["dof"] for f in m["fingers"]}, adaptive=adaptive,
                  sections=sections)


def shipped_keys() -> list[str]:
    """Every key of any shipped model (a key of another shipped hand is ignored with a note)."""
    out: list[str] = []
    for name in MODELS:
        out += [k for k in schema(name).keys if k not in out]
    return out


def all_keys(ref: str | None = None) -> list[str]:
    """The configuration keys of model `ref` (default: of every shipped model)."""
    return shipped_keys() if ref is None else schema(ref).keys


def _unknown(key: str, keys: list[str] | None = None) -> ConfigError:
    close = difflib.get_close_matches(key, keys or all_keys(), n=1, cutoff=0.6)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return ConfigError(f"unknown key {key!r}{hint}")


def table1_data() -> dict:
    """Table I (three fingers) as configuration data, from the generated model."""
    return schema(DEFAULT_MODEL).defaults()


def _raw_flatten(data: dict, sections: set[str]) -> dict[str, Any]:
    """{"object": {"m": 1}} → {"object.m": 1}, without checking the keys."""
    out: dict[str, Any] = {}
    for k, v in data.items():
        if isinstance(v, dict):
            for kk, vv in v.items():
                out[f"{k}.{kk}"] = vv
        elif k in sections:
            raise ConfigError(f"{k} = {_fmt(v)}: expected a table [{k}]")
        else:
            out[k] = v
    return out


def _model_of(layer: dict[str, Any]) -> str | None:
    """The model a configuration layer selects: model.name, or the `fingers` alias."""
    name = layer.get("model.name")
    if name is not None and (not isinstance(name, str) or not name):
        raise ConfigError(f"model.name = {_fmt(name)}: expected a model name or folder")
    alias = None
    if "fingers" in layer:
        n = layer["fingers"]
        if isinstance(n, bool) or n not in FINGERS_ALIAS:
            raise ConfigError(f"fingers = {_fmt(n)}: must be 2 or 3 (an alias of model.name "
                              f"{FINGERS_ALIAS[2]!r} or {FINGERS_ALIAS[3]!r}; another hand is "
                              "selected by model.name)")
        alias = FINGERS_ALIAS[n]
    if name is not None and alias is not None and model_dir(name) != model_dir(alias):
        raise ConfigError(f"fingers = {layer['fingers']!r} and model.name = {name!r} disagree: "
                          "give one")
    return name if name is not None else alias


def flatten(data: dict, prefix: str = "") -> dict[str, Any]:
    """{"object": {"m": 1}} → {"object.m": 1}; keys are checked against the model's schema
    (the model that `data` selects, or any shipped model's keys)."""
    flat = _raw_flatten(data, set(shipped_keys_sections()))
    ref = _model_of(flat)
    keys = set(schema(ref).keys) | set(shipped_keys()) if ref else set(shipped_keys())
    for k in flat:
        if k not in keys:
            raise _unknown(k)
    return flat


def shipped_keys_sections() -> list[str]:
    return sorted({k.split(".", 1)[0] for k in shipped_keys() if "." in k})


def box_inertia(m: float, depth: float, width: float, h: float) -> Mat:
    """The uniform box's inertia diag(m/12·(w² + h²), m/12·(d² + h²), m/12·(d² + w²))."""
    return ((m / 12 * (width**2 + h**2), 0.0, 0.0), (0.0, m / 12 * (depth**2 + h**2), 0.0),
            (0.0, 0.0, m / 12 * (depth**2 + width**2)))


def _parse(key: str, v: Any, shape: list[int]) -> Any:
    """A configuration value of a manifest block's shape (a matrix may be its diagonal)."""
    if not shape:
        return _number(key, v)
    if len(shape) == 1:
        return _vector(key, v, shape[0])
    return _matrix(key, v, shape[0])


def _entries(key: str, value: Any) -> list[tuple[str, float]]:
    if isinstance(value, tuple):
        return [(f"{key}[{i}]", float(x)) for i, x in enumerate(value)]
    return [(key, value)]


def check_constraint(key: str, value: Any, constraint: str, finger: dict[str, Any]) -> None:
    """Check one parameter block against its manifest constraint (derive/parameters.py)."""
    if constraint == "finite":
        return
    if constraint in ("positive", "mass_centre"):
        for k, x in _entries(key, value):
            _positive(k, x)
        if constraint == "mass_centre":
            sec = key.rsplit(".", 1)[0]
            for i, (lg, l) in enumerate(zip(value, finger[f"{sec}.l"])):
                if lg > l:
                    raise ConfigError(f"{key}[{i}] = {lg!r}: the mass centre must lie on the "
                                      f"link (<= l[{i}] = {l!r})")
    elif constraint == "nonnegative":
        for k, x in _entries(key, value):
            _nonnegative(k, x)
    elif constraint in ("spd", "psd"):
        _spd(key, value, semi=constraint == "psd")
    elif constraint == "inertia":
        _inertia(key, value)
    elif constraint in ("unit", "tangent"):
        sec = key.rsplit(".", 1)[0]
        if constraint == "unit":
            _unit_vector(key, value)
        elif key.endswith("face_v"):
            from .polyhedron import check_frame
            check_frame(f"{sec}.face_normal, face_u, face_v", finger[f"{sec}.face_normal"],
                        finger[f"{sec}.face_u"], value)
    else:
        raise ConfigError(f"{key}: the model's manifest names an unknown constraint "
                          f"{constraint!r}; update tripfinger")


def _polyhedral_only(key: str) -> bool:
    """A key only a polyhedral model has (tripfinger/polyhedron.py's object keys, face_*)."""
    from .polyhedron import KEYS
    sec, _, name = key.partition(".")
    return (sec == "object" and name in KEYS) or name.startswith("face_")


def _unit_vector(key: str, v: Vec) -> None:
    norm = float(np.linalg.norm(v))
    if abs(norm - 1) > 1e-9:
        raise ConfigError(f"{key} = {_fmt(v)}: must be a unit vector (|v| = {norm:.12g})")


def _fingers_word(n: int) -> str:
    return {2: "two", 3: "three", 4: "four", 5: "five"}.get(n, str(n))


def from_dict(data: dict | None = None, overrides: dict[str, Any] | None = None) -> Params:
    """Params from the model's defaults, updated by nested `data` (a TOML table) and dotted
    `overrides`. The model is selected by `model.name` (or `fingers`), overrides first."""
    sections = set(shipped_keys_sections())
    user_data = _raw_flatten(data or {}, sections)
    user_over = dict(overrides or {})
    ref = _model_of(user_over) or _model_of(user_data) or DEFAULT_MODEL
    sch = schema(ref)
    user = {k: v for k, v in {**user_data, **user_over}.items()
            if k not in ("fingers", "model.name")}
    known, other = set(sch.keys), set(shipped_keys())
    ignored = []
    for k in list(user):
        if k in known:
            continue
        if k in other and _polyhedral_only(k):
            shapes = [n for n in MODELS if schema(n).manifest.get("object") == "polyhedron"]
            raise ConfigError(f"{k}: the model {sch.ref!r} grasps the box; a polyhedral object "
                              f"needs a polyhedral model (model.name = {shapes[0]!r})")
        if k in other:
            ignored.append(k)
            del user[k]
        else:
            raise _unknown(k, sch.keys)
    notes: list[str] = []
    if ignored:
        notes.append(f"{_fingers_word(len(sch.fingers))} fingers: ignored "
                     + ", ".join(sorted(ignored)))
    values = {**_raw_flatten(sch.defaults(), sections), **user}
    obj_geometry = {"object.D_i", "object.d", "object.W_m", "object.W_t", "object.h", "object.m"}
    polyhedral = sch.manifest.get("object") == "polyhedron"
    if polyhedral:
        from . import polyhedron
        shape = polyhedron.resolve(values, sch.manifest, set(user))
        if shape is not None:
            values.update(shape.values)
            notes += shape.notes
    elif obj_geometry & set(user) and "object.I" not in user:
        values["object.I"] = box_inertia(
            _number("object.m", values["object.m"]),
            _number("object.D_i", values["object.D_i"]) + _number("object.d", values["object.d"]),
            _number("object.W_m", values["object.W_m"]) + _number("object.W_t", values["object.W_t"]),
            _number("object.h", values["object.h"]))
        notes.append("object.I from the uniform-box formula (size or mass changed, no inertia "
                     "given)")

    blocks: dict[str, Any] = {}
    for b in sch.manifest["parameters"]["layout"]:
        key = b["name"]
        blocks[key] = _parse(key, values[key], b["shape"])
        check_constraint(key, blocks[key], b["constraint"], blocks)

    def finger(name: str) -> FingerParams:
        n = sch.dof[name]
        own = {k.split(".", 1)[1]: v for k, v in blocks.items() if k.split(".", 1)[0] == name}
        n_hat = _vector(f"{name}.N_hat0", values[f"{name}.N_hat0"], 3) \
            if f"{name}.N_hat0" in known else None
        return FingerParams(name=name, **{"Gamma_N": None, **own},
                            q0=_vector(f"{name}.q0", values[f"{name}.q0"], n),
                            qd0=_vector(f"{name}.qd0", values[f"{name}.qd0"], n), N_hat0=n_hat)

    o = {k.split(".", 1)[1]: v for k, v in blocks.items() if k.startswith("object.")}
    obj = ObjectParams(**o, x0=_vector("object.x0", values["object.x0"], 3),
                       R0=_matrix("object.R0", values["object.R0"], 3),
                       xd0=_vector("object.xd0", values["object.xd0"], 3),
                       w0=_vector("object.w0", values["object.w0"], 3))
    integ = {}
    for k in _INTEGRATOR_KEYS:
        key = f"integrator.{k}"
        if key in values:
            if k == "max_steps":
                v = values[key]
                if isinstance(v, bool) or not isinstance(v, int):
                    raise ConfigError(f"{key} = {_fmt(v)}: expected an integer")
                integ[k] = v
            elif k == "method":
                integ[k] = values[key]
            else:
                integ[k] = _number(key, values[key])
    checks = {}
    for k in _CHECK_KEYS:
        key = f"checks.{k}"
        if key in values:
            checks[k] = _number(key, values[key]) if k == "mu_max" else values[key]
    params = Params(
        model=sch.ref, hand=tuple(finger(n) for n in sch.fingers), object=obj,
        f_d=blocks["control.f_d"], alpha=blocks["model.alpha"], gravity=blocks["model.gravity"],
        t_end=_number("t_end", values.get("t_end", 5.0)),
        integrator=IntegratorOptions(**integ), notes=tuple(notes), checks=CheckOptions(**checks))
    # --- initial grasp (issue 7): joint angles by inverse kinematics when grasp.* is given ---
    grasp_user = {k: v for k, v in user.items() if k.startswith("grasp.")}
    if grasp_user:
        from .ik import resolve_grasp
        params = resolve_grasp(params, grasp_user)
    return params


def load_toml(path: str | Path) -> dict:
    """Read a TOML file (a regular file of at most MAX_CONFIG_BYTES, UTF-8 with or without a
    BOM); errors name the file: syntax errors with line and column."""
    p = Path(path)
    where = f"config file {str(p)!r}"
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO must not block the open
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise ConfigError(f"{where}: not a regular file (a pipe, device or folder); "
                              "give the file itself")
        with open(fd, "rb") as f:
            data = f.read(MAX_CONFIG_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{where}: cannot be read ({exc.strerror or exc})") from None
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigError(f"{where}: larger than {MAX_CONFIG_BYTES >> 10} KiB; a configuration "
                          "is a few kB")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{where}: not UTF-8 text (byte {exc.start}: "
                          f"{data[exc.start:exc.start + 1]!r}); save it as UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: TOML syntax error: {exc}") from None


def table1() -> Params:
    """Table I (three fingers), the default run."""
    return from_dict()


def block_value(params: Params, name: str) -> Any:
    """The value of the manifest's parameter block `name` ("index.C", "object.m", ...)."""
    sec, key = name.split(".", 1)
    if sec == "object":
        return getattr(params.object, key)
    top = {"control.f_d": params.f_d, "model.alpha": params.alpha, "model.gravity": params.gravity}
    if name in top:
        return top[name]
    return getattr(params.finger(sec), key)


def pack(params: Params, manifest: dict) -> np.ndarray:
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
    return p


__all__ = ["Params", "FingerParams", "ObjectParams", "IntegratorOptions", "GraspParams",
           "GraspFinger", "from_dict",
           "load_toml", "table1", "pack", "replace", "box_inertia"]
